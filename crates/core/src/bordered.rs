//! The pinned rigidity system of an isostatic formation, kept from one loss to the next.
//!
//! A loss in 3D (and above) needs the motions u_f with R u_f = e_f for the lost
//! vertex's links f, R the formation's pinned square rigidity matrix (see
//! [`crate::motions`]). Eliminating R afresh for every loss costs a sparse elimination
//! of the whole formation. Instead, the elimination A0 of an earlier formation is kept
//! and the current system is A0 bordered by the changes since, as the simplex method
//! updates its basis (Bisschop & Meeraus 1977, the Schur-complement update):
//!
//! ```text
//! [A0 E] [x]   [b0]     E: a unit column (a slack) freeing each deleted row of A0,
//! [C  D] [z] = [b1]     C: the rows of the links added since; D: a unit entry
//!                          freeing each deleted row of C.
//! ```
//!
//! A lost vertex v keeps `dim` of its links' rows, unfreed ("ghost rows"): their
//! directions p_v - p_u are independent, so they fix v's coordinates whatever the
//! others are, and v's coordinates appear in no other live row (a vertex lost earlier
//! may hold one of its ghost rows towards v, which then fixes that vertex from v's). By
//! induction over the losses, latest first, the ghost rows determine the lost vertices'
//! coordinates from the live ones and constrain nothing else. So the system is square,
//! and it is nonsingular exactly when the live links form a basis of the formation's
//! rigidity matroid with the same pins; its solution on the live vertices is the
//! formation's. (Setting a lost vertex's columns to zero instead takes `dim` border rows
//! and `dim` slacks more per loss, so the border fills twice as fast.)
//!
//! With P = A0^{-1} E and the Schur complement S = D - C P (m x m, m the border's
//! size), a solve is one solve with A0 and one product with S^{-1}, kept dense and grown
//! by the block inverse; the motions are read at the lost vertex's neighbours only. The
//! loss of a vertex of degree k borders its k - dim new links and frees k - dim rows;
//! past [`Bordered::capacity`] (time and memory), or when a lost vertex holds one of
//! the pinned columns, the owner builds the system afresh.

use std::collections::HashMap;

use crate::elimination::{Elimination, EliminationOptions};
use crate::error::{CoreError, Result};
use crate::factors::Factors;
use crate::field;
use crate::generic::{diff, rigidity_rows};
use crate::graph::edge_key;
use crate::interrupt::Interrupt;
use crate::memory::filled;

/// Memory the slack columns of P may take, in bytes.
const SLACK_BYTES: usize = 64 << 20;

/// Where a link's equation is: a row of A0 or of the border C.
#[derive(Clone, Copy, Debug)]
enum Equation {
    Base(u32),
    Border(u32),
}

/// The kept system; see the module notes.
#[derive(Clone, Debug)]
pub struct Bordered {
    dim: usize,
    factors: Factors,
    /// The equation of each live link, by `edge_key`.
    rows: HashMap<(u32, u32), Equation>,
    /// The columns of P, one per slack (`None` for the slack of a border row: zero).
    slack_cols: Vec<Option<Vec<u64>>>,
    /// The rows of C over the unknown columns, as (column, value).
    border: Vec<Vec<(u32, u64)>>,
    /// S^{-1}, slacks x border rows, row-major with rows of length `capacity` (grown in
    /// place, so a loss allocates nothing for it).
    s_inv: Vec<u64>,
    capacity: usize,
}

/// The motions of one loss (at the lost vertex's neighbours) and what applying the loss
/// keeps of the solves.
#[derive(Clone, Debug)]
pub struct LossMotions {
    /// The links (v, u) that are freed, u in the order of the neighbours: all but the
    /// `dim` ghost rows. Their motions span the motions of the formation without v (the
    /// ghost links' differ from combinations of them only at v, as the ghost rows' `dim`
    /// directions at v are independent), so the oracle needs no others.
    pub freed: Vec<(u32, u32)>,
    /// `motions[(i * k' + f) * dim + c]`: coordinate c at neighbour i of the motion of
    /// freed link f (k' of them).
    pub motions: Vec<u64>,
    /// Per freed link: A0^{-1} e_i for a row i of A0 (the slack's column of P), or
    /// `None`.
    slack_cols: Vec<Option<Vec<u64>>>,
    /// Per freed link: S^{-1} times its slack's column of S over the border rows so far
    /// (the z of its solve), a column of S^{-1} S12 in the block inverse.
    z_cols: Vec<Vec<u64>>,
}

impl Bordered {
    /// The system of the formation with these `edges` (all live; `coords` has `dim`
    /// per slot), or `None` if the edges are not independent (the formation is not
    /// isostatic).
    pub fn build(
        dim: usize,
        coords: &[u64],
        edges: &[(u32, u32)],
        stop: &Interrupt,
    ) -> Result<Option<Self>> {
        let (n_slots, rows) = rigidity_rows(dim, coords, edges)?;
        let opts = EliminationOptions {
            record: true,
            stop: Some(stop),
            ..Default::default()
        };
        let elim = Elimination::new(dim, n_slots, rows, opts)?;
        if elim.rank() != edges.len() {
            return Ok(None);
        }
        let factors = Factors::new(&elim)?;
        let mut map = HashMap::new();
        map.try_reserve(edges.len())
            .map_err(|_| CoreError::TooLarge(format!("a map of {} links", edges.len())))?;
        for (i, &(a, b)) in edges.iter().enumerate() {
            map.insert(edge_key(a, b), Equation::Base(i as u32));
        }
        // A loss costs about 3 k m^2 field operations in S, and a rebuild about A0's
        // size every m_max / (k - dim) losses: the total is least near m_max ~
        // size^(1/3). 3 size^(1/3) is 130 at n = 3,000 in 3D, where bounds of 48, 80
        // and 256 each made half-attrition slower, and 2 and 4 times size^(1/3) were
        // no faster with ghost rows (measured). P's columns bound it too.
        let by_time = 3 * (factors.size() as f64).cbrt() as usize;
        let by_memory = SLACK_BYTES / (8 * factors.n_cols()).max(1);
        let capacity = by_time.min(by_memory).clamp(16, 512);
        Ok(Some(Bordered {
            dim,
            factors,
            rows: map,
            slack_cols: Vec::new(),
            border: Vec::new(),
            s_inv: filled(capacity * capacity, 0u64)?,
            capacity,
        }))
    }

    /// Most border rows before the system is built afresh.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Border rows so far.
    pub fn border_size(&self) -> usize {
        self.border.len()
    }

    /// Can the loss of `v` (degree `degree`) go through this system: every column of
    /// `v` is an unknown (not pinned) and the border has room.
    pub fn can_lose(&self, v: u32, degree: usize) -> bool {
        let base = v as usize * self.dim;
        self.border.len() + degree.saturating_sub(self.dim) <= self.capacity
            && (base..base + self.dim).all(|c| self.factors.is_pivot_col(c))
    }

    fn equation(&self, a: u32, b: u32) -> Result<Equation> {
        self.rows
            .get(&edge_key(a, b))
            .copied()
            .ok_or(CoreError::NoSuchEdge(a, b))
    }

    /// The motions of the freed links of `v` (see [`LossMotions`]), at `neighbors`.
    pub fn motions(
        &self,
        v: u32,
        neighbors: &[u32],
        coords: &[u64],
        stop: &Interrupt,
    ) -> Result<LossMotions> {
        let (dim, k) = (self.dim, neighbors.len());
        let ghosts = ghost_links(dim, coords, v, neighbors).ok_or_else(|| {
            CoreError::Invalid(
                "the lost vertex's links span fewer directions than its dimension".into(),
            )
        })?;
        let freed: Vec<(u32, u32)> = (0..k)
            .filter(|i| !ghosts.contains(i))
            .map(|i| (v, neighbors[i]))
            .collect();
        let k_freed = freed.len();
        let equations: Vec<Equation> = freed
            .iter()
            .map(|&(a, b)| self.equation(a, b))
            .collect::<Result<_>>()?;
        let mut out = LossMotions {
            freed,
            motions: filled(k * k_freed * dim, 0u64)?,
            slack_cols: Vec::with_capacity(k_freed),
            z_cols: Vec::with_capacity(k_freed),
        };
        let base_rows: Vec<usize> = equations
            .iter()
            .filter_map(|e| match *e {
                Equation::Base(i) => Some(i as usize),
                Equation::Border(_) => None,
            })
            .collect();
        stop.check()?;
        let mut solved = self.factors.solve_units(&base_rows)?.into_iter();
        for (f, eq) in equations.into_iter().enumerate() {
            stop.check()?;
            let (y0, z) = self.solve_link(eq, &mut solved)?;
            for (i, &w) in neighbors.iter().enumerate() {
                for c in 0..dim {
                    let q = w as usize * dim + c;
                    let mut acc = Acc::default();
                    for (s, col) in self.slack_cols.iter().enumerate() {
                        if let Some(p) = col {
                            acc.add(p[q], z[s]);
                        }
                    }
                    let base = y0.as_ref().map_or(0, |y| y[q]);
                    out.motions[(i * k_freed + f) * dim + c] = field::sub(base, acc.value());
                }
            }
            out.slack_cols.push(y0);
            out.z_cols.push(z);
        }
        Ok(out)
    }

    /// One link's solve of the bordered system for the unit right-hand side of its
    /// equation: y0 = A0^{-1} b0 (the next of `solved` for a row of A0) and z with
    /// S z = b1 - C y0; the motion is y0 - P z. The right-hand side of z is also the
    /// new slack's column of S (D - C P there).
    fn solve_link(
        &self,
        eq: Equation,
        solved: &mut impl Iterator<Item = Vec<u64>>,
    ) -> Result<(Option<Vec<u64>>, Vec<u64>)> {
        let (y0, rhs) = match eq {
            Equation::Base(_) => {
                let y0 = solved
                    .next()
                    .ok_or_else(|| CoreError::Invalid("a solve is missing".into()))?;
                let minus_cy: Vec<u64> = self
                    .border
                    .iter()
                    .map(|r| field::neg(sparse_dot(r, &y0)))
                    .collect();
                (Some(y0), minus_cy)
            }
            Equation::Border(j) => {
                let mut e = filled(self.border.len(), 0u64)?;
                e[j as usize] = 1;
                (None, e)
            }
        };
        Ok((y0, self.times_s_inv(&rhs)))
    }

    /// S^{-1} b for b over the border rows.
    fn times_s_inv(&self, b: &[u64]) -> Vec<u64> {
        let m = b.len();
        (0..m)
            .map(|s| dense_dot(&self.s_inv[s * self.capacity..s * self.capacity + m], b))
            .collect()
    }

    /// Records the loss of `v` (the links to `neighbors`, as `motions` solved them) and
    /// the links `added` for it, which must number `neighbors.len() - dim`.
    pub fn apply(
        &mut self,
        v: u32,
        neighbors: &[u32],
        solved: LossMotions,
        added: &[(u32, u32)],
        coords: &[u64],
    ) -> Result<()> {
        let (dim, k, m) = (self.dim, neighbors.len(), self.border.len());
        if added.len() + dim != k || solved.z_cols.len() != added.len() {
            return Err(CoreError::Invalid(format!(
                "a bordered update needs {} new links for a vertex of degree {k}, got {}",
                k.saturating_sub(dim),
                added.len()
            )));
        }
        if m + added.len() > self.capacity {
            return Err(CoreError::Invalid(format!(
                "a border of {m} rows has no room for {} more (at most {})",
                added.len(),
                self.capacity
            )));
        }
        let new_rows: Vec<Vec<(u32, u64)>> = added
            .iter()
            .map(|&(a, b)| self.link_row(coords, a, b))
            .collect();
        // The new blocks of S = D - C P: old rows x new slacks (from the solves), new
        // rows x every slack (D is zero there: new rows are not deleted).
        let row_times = |row: &[(u32, u64)], col: &Option<Vec<u64>>| {
            col.as_ref().map_or(0, |p| field::neg(sparse_dot(row, p)))
        };
        let s21: Vec<Vec<u64>> = new_rows
            .iter()
            .map(|r| self.slack_cols.iter().map(|p| row_times(r, p)).collect())
            .collect();
        let s22: Vec<Vec<u64>> = new_rows
            .iter()
            .map(|r| solved.slack_cols.iter().map(|p| row_times(r, p)).collect())
            .collect();
        grow_inverse(
            &mut self.s_inv,
            self.capacity,
            m,
            &solved.z_cols,
            &s21,
            &s22,
        )?;
        for &u in neighbors {
            self.rows.remove(&edge_key(v, u));
        }
        for (t, &(a, b)) in added.iter().enumerate() {
            self.rows
                .insert(edge_key(a, b), Equation::Border((m + t) as u32));
        }
        self.border.extend(new_rows);
        self.slack_cols.extend(solved.slack_cols);
        Ok(())
    }

    /// The rigidity row of (a, b) over the unknown columns (pinned ones are zero).
    fn link_row(&self, coords: &[u64], a: u32, b: u32) -> Vec<(u32, u64)> {
        let dim = self.dim;
        let mut row = Vec::with_capacity(2 * dim);
        for (x, y) in [(a, b), (b, a)] {
            for c in 0..dim {
                let col = x as usize * dim + c;
                if self.factors.is_pivot_col(col) {
                    row.push((col as u32, diff(dim, coords, x, y, c)));
                }
            }
        }
        row
    }
}

/// Which `dim` of the lost vertex v's links (indices into `neighbors`) stay in the
/// system as ghost rows: the first whose directions p_v - p_u are independent, so that
/// they fix v's coordinates given the rest, or `None` if there are not `dim` such.
fn ghost_links(dim: usize, coords: &[u64], v: u32, neighbors: &[u32]) -> Option<Vec<usize>> {
    let mut kept: Vec<usize> = Vec::with_capacity(dim);
    let mut directions = field::Echelon::default();
    for (i, &u) in neighbors.iter().enumerate() {
        if directions.insert((0..dim).map(|c| diff(dim, coords, v, u, c)).collect()) {
            kept.push(i);
            if kept.len() == dim {
                return Some(kept);
            }
        }
    }
    None
}

/// Grows S^{-1} (`m` x `m`, rows of length `ld` in `s_inv`) in place to the inverse of
/// [[S, S12], [S21, S22]] by the block inverse with T = S22 - S21 S^{-1} S12.
/// `g_cols` holds the columns of G = S^{-1} S12 (length m each), `s21` and `s22` the
/// new rows. If T is singular nothing is written.
fn grow_inverse(
    s_inv: &mut [u64],
    ld: usize,
    m: usize,
    g_cols: &[Vec<u64>],
    s21: &[Vec<u64>],
    s22: &[Vec<u64>],
) -> Result<()> {
    let k = g_cols.len();
    let row = |s: usize| s * ld..s * ld + m;
    // H = S21 S^{-1} (k x m), then T and its inverse, before anything is written.
    let h: Vec<Vec<u64>> = s21
        .iter()
        .map(|r| combine_rows(r.iter().enumerate().map(|(s, &x)| (x, &s_inv[row(s)])), m))
        .collect();
    let mut t = filled(k * k, 0u64)?;
    for r in 0..k {
        for c in 0..k {
            let sg = dense_dot_iter(s21[r].iter().copied().zip(g_cols[c].iter().copied()));
            t[r * k + c] = field::sub(s22[r][c], sg);
        }
    }
    let ti = invert(&t, k)
        .ok_or_else(|| CoreError::Invalid("the bordered rigidity system became singular".into()))?;
    // X21 = -T^{-1} H, X22 = T^{-1} (new rows); X12 = -G T^{-1}, X11 = S^{-1} - G X21.
    for a in 0..k {
        let x21 = combine_rows((0..k).map(|r| (field::neg(ti[a * k + r]), &h[r][..])), m);
        let dst = &mut s_inv[(m + a) * ld..(m + a) * ld + m + k];
        dst[..m].copy_from_slice(&x21);
        dst[m..].copy_from_slice(&ti[a * k..(a + 1) * k]);
    }
    let (old, new) = s_inv.split_at_mut(m * ld);
    for s in 0..m {
        let gs: Vec<u64> = g_cols.iter().map(|col| col[s]).collect();
        let x21_rows = (0..k).map(|a| (gs[a], &new[a * ld..a * ld + m]));
        let gx = combine_rows(x21_rows, m);
        let dst = &mut old[s * ld..s * ld + m + k];
        for (x, y) in dst[..m].iter_mut().zip(gx) {
            *x = field::sub(*x, y);
        }
        for r in 0..k {
            let col = (0..k).map(|c| ti[c * k + r]);
            dst[m + r] = field::neg(dense_dot_iter(gs.iter().copied().zip(col)));
        }
    }
    Ok(())
}

/// Sum of `coef * row` over the pairs (rows of length at least `m`, first `m` used).
fn combine_rows<'a>(pairs: impl Iterator<Item = (u64, &'a [u64])>, m: usize) -> Vec<u64> {
    let mut acc = vec![Acc::default(); m];
    for (c, row) in pairs {
        if c != 0 {
            for (a, &y) in acc.iter_mut().zip(&row[..m]) {
                a.add(c, y);
            }
        }
    }
    acc.iter().map(Acc::value).collect()
}

/// The inverse of the `k` x `k` row-major matrix `a` over F_p, or `None` if singular.
fn invert(a: &[u64], k: usize) -> Option<Vec<u64>> {
    let mut w: Vec<Vec<u64>> = (0..k)
        .map(|r| {
            let mut row = a[r * k..(r + 1) * k].to_vec();
            row.extend((0..k).map(|c| u64::from(c == r)));
            row
        })
        .collect();
    for col in 0..k {
        let p = (col..k).find(|&r| w[r][col] != 0)?;
        w.swap(col, p);
        let inv = field::inv(w[col][col])?;
        for x in w[col].iter_mut() {
            *x = field::mul(*x, inv);
        }
        let pivot = w[col].clone();
        for (r, row) in w.iter_mut().enumerate() {
            let f = row[col];
            if r != col && f != 0 {
                for (x, &y) in row.iter_mut().zip(&pivot) {
                    *x = field::sub_mul(*x, f, y);
                }
            }
        }
    }
    Some(w.into_iter().flat_map(|row| row[k..].to_vec()).collect())
}

/// A sum of products over F_p with the reduction delayed: a product of two reduced
/// values is below 2^122, so 32 of them fit in a u128.
#[derive(Clone, Copy, Debug, Default)]
struct Acc {
    sum: u128,
    terms: u32,
}

impl Acc {
    #[inline]
    fn add(&mut self, a: u64, b: u64) {
        self.sum += (a as u128) * (b as u128);
        self.terms += 1;
        if self.terms == 32 {
            self.sum = field::reduce_u128(self.sum) as u128;
            self.terms = 1;
        }
    }

    fn value(&self) -> u64 {
        field::reduce_u128(self.sum)
    }
}

fn dense_dot_iter(pairs: impl Iterator<Item = (u64, u64)>) -> u64 {
    let mut acc = Acc::default();
    for (a, b) in pairs {
        acc.add(a, b);
    }
    acc.value()
}

fn dense_dot(a: &[u64], b: &[u64]) -> u64 {
    dense_dot_iter(a.iter().copied().zip(b.iter().copied()))
}

fn sparse_dot(row: &[(u32, u64)], x: &[u64]) -> u64 {
    dense_dot_iter(row.iter().map(|&(c, a)| (a, x[c as usize])))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::random_coords;
    use crate::generic::testutil::henneberg;
    use crate::graph::Graph;
    use crate::motions::MotionOracle;
    use rand::seq::SliceRandom;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn graph(n: usize, edges: &[(u32, u32)]) -> Graph {
        let mut g = Graph::new();
        g.add_vertices(n).unwrap();
        for &(a, b) in edges {
            g.add_edge(a, b).unwrap();
        }
        g
    }

    fn candidates(g: &Graph, v: u32, rng: &mut ChaCha8Rng) -> Vec<(u32, u32)> {
        let nbrs = g.neighbors(v).to_vec();
        let mut out = Vec::new();
        for (i, &a) in nbrs.iter().enumerate() {
            for &b in &nbrs[i + 1..] {
                if !g.has_edge(a, b) {
                    out.push((a, b));
                }
            }
        }
        out.shuffle(rng); // a random cost order
        out
    }

    /// One loss judged by the kept system and by a fresh elimination of the formation
    /// (`MotionOracle::for_loss`): the same deficiency, the same verdict on every
    /// candidate at every step of the greedy, the same links added. Returns them.
    fn lose_both(
        kept: &Bordered,
        g: &Graph,
        coords: &[u64],
        v: u32,
        cands: &[(u32, u32)],
    ) -> (LossMotions, Vec<(u32, u32)>) {
        let never = Interrupt::never();
        let (dim, live) = (kept.dim, g.vertices());
        let nbrs = g.neighbors(v).to_vec();
        let solved = kept.motions(v, &nbrs, coords, &never).unwrap();
        let lost = solved.freed.clone();
        let kept_rank = g.n_edges() - nbrs.len();
        let motions = solved.motions.clone();
        let mut mine =
            MotionOracle::from_motions(dim, coords, &nbrs, v, kept_rank, lost, motions, live.len())
                .unwrap();
        let mut fresh = MotionOracle::for_loss(dim, coords, &live, &g.edges(), v, &never).unwrap();
        assert_eq!(mine.deficiency(), fresh.deficiency());
        assert_eq!(mine.deficiency(), nbrs.len() - dim);
        let mut added = Vec::new();
        for &(a, b) in cands {
            if added.len() == mine.deficiency() {
                break;
            }
            let want = fresh.is_independent(a, b).unwrap();
            assert_eq!(
                mine.is_independent(a, b).unwrap(),
                want,
                "candidate ({a}, {b})"
            );
            assert_eq!(mine.try_add(a, b).unwrap(), want);
            fresh.try_add(a, b).unwrap();
            if want {
                added.push((a, b));
            }
        }
        assert_eq!(added.len(), mine.deficiency());
        (solved, added)
    }

    #[test]
    fn a_200_loss_run_agrees_with_a_rebuild_after_every_loss() {
        for (dim, n, losses, seed) in [(3usize, 330usize, 200, 11u64), (4, 150, 60, 12)] {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let mut g = graph(n, &henneberg(dim, n, 0.3, &mut rng));
            let coords = random_coords(n, dim, seed);
            let never = Interrupt::never();
            let mut kept = Bordered::build(dim, &coords, &g.edges(), &never)
                .unwrap()
                .expect("a Henneberg formation is isostatic");
            // One system for the whole run, so the border grows to hundreds of rows.
            kept.capacity = 2000;
            kept.s_inv = vec![0; 2000 * 2000];
            // Each loss borders its new links only: `dim` of the lost links stay as the
            // rows that fix the lost vertex.
            let mut new_links = 0;
            for _ in 0..losses {
                let live: Vec<u32> = g
                    .vertices()
                    .into_iter()
                    .filter(|&v| kept.can_lose(v, g.degree(v)))
                    .collect();
                let v = live[rng.random_range(0..live.len())];
                let cands = candidates(&g, v, &mut rng);
                let (solved, added) = lose_both(&kept, &g, &coords, v, &cands);
                let nbrs = g.neighbors(v).to_vec();
                g.remove_vertex(v).unwrap();
                for &(a, b) in &added {
                    g.add_edge(a, b).unwrap();
                }
                kept.apply(v, &nbrs, solved, &added, &coords).unwrap();
                new_links += added.len();
            }
            assert_eq!(kept.border_size(), new_links);
            assert!(new_links > 2 * losses, "{new_links} new links");
        }
    }

    #[test]
    fn over_braced_formations_and_bad_updates_are_refused() {
        let (dim, n) = (3usize, 30usize);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut edges = henneberg(dim, n, 0.0, &mut rng);
        let coords = random_coords(n, dim, 3);
        let never = Interrupt::never();
        let g = graph(n, &edges);
        let kept = Bordered::build(dim, &coords, &edges, &never)
            .unwrap()
            .unwrap();
        let v = (0..n as u32)
            .find(|&v| kept.can_lose(v, g.degree(v)))
            .unwrap();
        let nbrs = g.neighbors(v).to_vec();
        // A wrong number of new links is an error and changes nothing.
        let solved = kept.motions(v, &nbrs, &coords, &never).unwrap();
        let mut copy = kept.clone();
        assert!(copy.apply(v, &nbrs, solved, &[], &coords).is_err() || nbrs.len() == dim);
        assert_eq!(copy.border_size(), 0);
        // A link that is not in the system is an error.
        let missing = (0..n as u32)
            .find(|&u| u != v && !g.has_edge(u, v))
            .unwrap();
        let with_missing: Vec<u32> = nbrs.iter().copied().chain([missing]).collect();
        assert!(kept.motions(v, &with_missing, &coords, &never).is_err());
        // An extra link makes the formation over-braced: no system.
        let extra = (1..n as u32).find(|&u| !g.has_edge(0, u)).unwrap();
        edges.push((0, extra));
        assert!(Bordered::build(dim, &coords, &edges, &never)
            .unwrap()
            .is_none());
    }

    #[test]
    fn dense_inverse() {
        let a = [2u64, 1, 1, 1];
        let ai = invert(&a, 2).unwrap();
        let prod = [
            dense_dot(&[2, 1], &[ai[0], ai[2]]),
            dense_dot(&[2, 1], &[ai[1], ai[3]]),
        ];
        assert_eq!(prod, [1, 0]);
        assert!(invert(&[1, 2, 2, 4], 2).is_none());
        let mut acc = Acc::default();
        for _ in 0..100 {
            acc.add(field::P - 1, field::P - 1);
        }
        assert_eq!(acc.value(), 100 % field::P);
    }
}
