//! The engines behind the operations beyond one loss (losses together, a lost link,
//! augmentation, merging, splitting): the cheapest basis of the rigidity matroid over a
//! list of candidate links, *contracted* by the links that are kept.
//!
//! Given kept links K and candidates C sorted by cost, the candidates accepted are
//! {c_i : c_i is not spanned by K and c_1, ..., c_{i-1}}: the matroid greedy on
//! (M/K)|C, a minimum-cost basis for any additive cost. Three engines compute it:
//!
//! - [`greedy_extension`] (any dimension): one sparse elimination over F_p of the rows of
//!   K (one priority class: the elimination keeps its fill-reducing order inside it)
//!   then the rows of C (one class each, in order). The C pivot rows are the greedy's
//!   choice (see `EliminationOptions::priority`). Randomised like `generic`: an accepted
//!   candidate is certainly independent, a refused one wrongly refused with probability
//!   at most `d n / p`.
//! - [`greedy_extension_2d`] (the plane, exact): a (2,3) pebble game of its own on K then
//!   C (the pebbles and searches of `crate::pebbling`), with *rigid-component labels*:
//!   when the test of (u, v) fails, the maximal rigid component containing u and v is
//!   found (the slots that reach no free pebble besides the three held on u and v) and
//!   labelled; it stays rigid as links are added, so a later candidate whose ends carry
//!   the same label is dependent without a search.
//!   Exact (labels only ever reject implied pairs), O(1) per filtered candidate.
//! - [`body_greedy`] (any dimension, rigid parts): when every part is rigid, a link
//!   between two parts acts on their relative rigid motions only, by the Plücker
//!   coordinates of its line; candidates are independent iff those rows are (over F_p
//!   at random coordinates). Cost per candidate O(D^2 (parts - 1)^2), independent of the
//!   size of the parts.

use crate::elimination::{Elimination, EliminationOptions};
use crate::error::{CoreError, Result};
use crate::field;
use crate::generic::{check_edge, coord, diff, n_slots, rigidity_rows};
use crate::interrupt::Interrupt;
use crate::memory::{filled, with_capacity};
use crate::pebbling::{Adjacency, Marks, Pebbling, NONE};

/// What a greedy over candidates found.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Extension {
    /// Per candidate, in the given order: accepted (independent of K and the accepted
    /// candidates before it).
    pub accepted: Vec<bool>,
    /// Rank of the kept links.
    pub kept_rank: usize,
    /// Rank of the kept links and all candidates (= kept_rank + accepted ones).
    pub rank: usize,
}

/// The greedy over `candidates` (sorted by cost) contracted by `kept`, by one
/// elimination at `coords` (`dim` per slot, slot-major); see the module notes.
pub fn greedy_extension(
    dim: usize,
    coords: &[u64],
    kept: &[(u32, u32)],
    candidates: &[(u32, u32)],
    stop: &Interrupt,
) -> Result<Extension> {
    let c = u32::try_from(candidates.len())
        .ok()
        .and_then(|c| c.checked_add(1))
        .ok_or_else(|| CoreError::Invalid("too many candidates for 32-bit priorities".into()))?;
    let mut all = with_capacity(kept.len() + candidates.len())?;
    all.extend_from_slice(kept);
    all.extend_from_slice(candidates);
    let (n, rows) = rigidity_rows(dim, coords, &all)?;
    drop(all);
    let mut priority = filled(kept.len(), 0u32)?;
    priority.extend(1..c);
    let e = Elimination::new(
        dim,
        n,
        rows,
        EliminationOptions {
            priority: Some(priority),
            stop: Some(stop),
            ..Default::default()
        },
    )?;
    let independent = e.independent();
    let kept_rank = independent[..kept.len()].iter().filter(|&&b| b).count();
    Ok(Extension {
        accepted: independent[kept.len()..].to_vec(),
        kept_rank,
        rank: e.rank(),
    })
}

/// A (2,3) pebble game on slots with rigid-component labels, for one greedy run.
struct Plane {
    pebbles: Pebbling,
    /// Independent links at each slot (both directions), for growing components.
    adj: Links,
    /// Label of the last rigid component found through each slot (NONE: none yet).
    block: Vec<u32>,
    blocks: u32,
    /// Classification while growing component `blocks` (round `blocks + 1`).
    marks: Marks,
    rank: usize,
}

/// The independent links of a [`Plane`], per slot: the graph its components grow in.
struct Links(Vec<Vec<u32>>);

impl Adjacency for Links {
    fn degree(&self, v: u32) -> usize {
        self.0[v as usize].len()
    }
    fn neighbors(&self, v: u32) -> impl Iterator<Item = u32> + '_ {
        self.0[v as usize].iter().copied()
    }
}

impl Plane {
    fn new(n: usize) -> Result<Self> {
        let mut adj = with_capacity(n)?;
        adj.resize_with(n, Vec::new);
        let mut pebbles = Pebbling::default();
        pebbles.add_slots(n)?;
        Ok(Plane {
            pebbles,
            adj: Links(adj),
            block: filled(n, NONE)?,
            blocks: 0,
            marks: Marks::new(n)?,
            rank: 0,
        })
    }

    /// After a failed test of (u, v), with three free pebbles held on u and v: labels
    /// the maximal rigid component containing u and v (Lee & Streinu's component
    /// detection, grown through the independent links from u, v).
    fn label_component(&mut self, u: u32, v: u32) {
        let id = self.blocks;
        self.blocks += 1;
        if self.blocks == NONE {
            // labels and rounds run out after 2^32 components: forget them all
            self.block.iter_mut().for_each(|b| *b = NONE);
            self.marks.clear();
            self.blocks = 1;
            return;
        }
        let comp = self
            .pebbles
            .grow_component(&self.adj, u, v, id + 1, &mut self.marks);
        for &x in &comp {
            self.block[x as usize] = id;
        }
    }

    /// Would the link (u, v) raise the rank? Four pebbles on u and v, unless a label
    /// already says they lie in one rigid component.
    fn independent(&mut self, u: u32, v: u32) -> bool {
        let (bu, bv) = (self.block[u as usize], self.block[v as usize]);
        if bu != NONE && bu == bv {
            return false;
        }
        // A failure leaves three on u and v, as component detection wants.
        if self.pebbles.gather(u, v, 4) {
            return true;
        }
        self.label_component(u, v);
        false
    }

    /// Covers the independent link (u, v) with a free pebble of u.
    fn insert(&mut self, u: u32, v: u32) {
        self.pebbles.cover(u, v);
        self.adj.0[u as usize].push(v);
        self.adj.0[v as usize].push(u);
        self.rank += 1;
    }

    fn offer(&mut self, (u, v): (u32, u32)) -> bool {
        // A link at a slot with at most one independent link lies in no circuit (every
        // slot of a plane rigidity circuit has degree >= 3 in it): no search needed.
        // That slot covers it: it has a free pebble.
        if self.adj.degree(u) <= 1 {
            self.insert(u, v);
            return true;
        }
        if self.adj.degree(v) <= 1 {
            self.insert(v, u);
            return true;
        }
        if self.independent(u, v) {
            self.insert(u, v);
            true
        } else {
            false
        }
    }
}

/// The greedy over `candidates` (sorted by cost) contracted by `kept`, in the plane,
/// exactly (pebble game with rigid-component labels; see the module notes). `n_slots`
/// bounds the slots; the run stops early once the rank reaches `target` (the rank of a
/// rigid formation on the live slots), since nothing after that can be accepted.
pub fn greedy_extension_2d(
    n_slots: usize,
    kept: &[(u32, u32)],
    candidates: &[(u32, u32)],
    target: usize,
    stop: &Interrupt,
) -> Result<Extension> {
    for &e in kept.iter().chain(candidates) {
        check_edge(n_slots, e)?;
    }
    let mut plane = Plane::new(n_slots)?;
    for &e in kept {
        stop.check()?;
        plane.offer(e);
    }
    let kept_rank = plane.rank;
    let mut accepted = filled(candidates.len(), false)?;
    for (i, &e) in candidates.iter().enumerate() {
        if plane.rank >= target {
            break;
        }
        stop.check()?;
        accepted[i] = plane.offer(e);
    }
    Ok(Extension {
        accepted,
        kept_rank,
        rank: plane.rank,
    })
}

/// Dimension of the rigid motions of a body in `dim` dimensions (3 in the plane, 6 in
/// space).
pub fn body_motions(dim: usize) -> usize {
    dim * (dim + 1) / 2
}

/// The greedy over `candidates` (sorted by cost) between rigid parts: `body[slot]` is
/// the part of each slot (`u32::MAX` for none), parts `0..n_bodies`, each rigid with
/// at least `dim` vehicles in general position. Part 0 is held fixed; a candidate
/// (a, b) acts on the relative motions by ±(p_a - p_b, m) with m the moment of its line
/// (2D: the scalar p_a.y p_b.x - p_a.x p_b.y; 3D: p_b × p_a). Stops once the
/// `body_motions(dim) * (n_bodies - 1)` relative motions are all fixed.
pub fn body_greedy(
    dim: usize,
    coords: &[u64],
    body: &[u32],
    n_bodies: usize,
    candidates: &[(u32, u32)],
    stop: &Interrupt,
) -> Result<Vec<bool>> {
    if dim != 2 && dim != 3 {
        return Err(CoreError::BadDimension(dim));
    }
    let n = n_slots(dim, coords)?;
    if body.len() != n {
        return Err(CoreError::Invalid(format!(
            "{} part labels for {n} slots",
            body.len()
        )));
    }
    let d = body_motions(dim);
    let width = d * n_bodies.saturating_sub(1);
    let mut accepted = filled(candidates.len(), false)?;
    let mut basis = field::Echelon::default();
    for (i, &(a, b)) in candidates.iter().enumerate() {
        if basis.len() >= width {
            break;
        }
        stop.check()?;
        check_edge(n, (a, b))?;
        let (ba, bb) = (body[a as usize], body[b as usize]);
        if ba as usize >= n_bodies || bb as usize >= n_bodies || ba == bb {
            return Err(CoreError::Invalid(format!(
                "candidate ({a}, {b}) does not join two different parts"
            )));
        }
        let line = bar_line(dim, coords, a, b);
        let mut row = vec![0u64; width];
        for (part, sign) in [(ba, false), (bb, true)] {
            if part == 0 {
                continue;
            }
            let off = (part as usize - 1) * d;
            for k in 0..d {
                row[off + k] = if sign { field::neg(line[k]) } else { line[k] };
            }
        }
        accepted[i] = basis.insert(row);
    }
    Ok(accepted)
}

/// Plücker coordinates of the line through `a` and `b` at `coords`: the constraint a
/// bar between two bodies puts on their relative motion (direction, then moment:
/// `p_b × p_a` in 3D, one component in 2D).
fn bar_line(dim: usize, coords: &[u64], a: u32, b: u32) -> [u64; 6] {
    let at = |v: u32, k: usize| coord(dim, coords, v, k);
    let mut line = [0u64; 6];
    for (k, x) in line.iter_mut().enumerate().take(dim) {
        *x = diff(dim, coords, a, b, k);
    }
    if dim == 2 {
        line[2] = field::sub(
            field::mul(at(a, 1), at(b, 0)),
            field::mul(at(a, 0), at(b, 1)),
        );
    } else {
        let (pa, pb) = (
            [at(a, 0), at(a, 1), at(a, 2)],
            [at(b, 0), at(b, 1), at(b, 2)],
        );
        for k in 0..3 {
            let (i1, i2) = ((k + 1) % 3, (k + 2) % 3);
            line[3 + k] = field::sub(field::mul(pb[i1], pa[i2]), field::mul(pb[i2], pa[i1]));
        }
    }
    line
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::random_coords;
    use crate::generic::testutil::{henneberg, random_graph};
    use crate::generic::{rigidity_rank, trivial_motions};
    use rand::seq::SliceRandom;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn rank(dim: usize, coords: &[u64], edges: &[(u32, u32)]) -> usize {
        rigidity_rank(dim, coords, edges, &Interrupt::never())
            .unwrap()
            .rank
    }

    /// The greedy by prefix ranks: the definition.
    fn reference(
        dim: usize,
        coords: &[u64],
        kept: &[(u32, u32)],
        cand: &[(u32, u32)],
    ) -> Vec<bool> {
        let mut have = kept.to_vec();
        let mut r = rank(dim, coords, &have);
        cand.iter()
            .map(|&c| {
                have.push(c);
                let r2 = rank(dim, coords, &have);
                if r2 > r {
                    r = r2;
                    true
                } else {
                    have.pop();
                    false
                }
            })
            .collect()
    }

    fn non_edges(n: usize, edges: &[(u32, u32)], rng: &mut ChaCha8Rng) -> Vec<(u32, u32)> {
        let mut out = Vec::new();
        for a in 0..n as u32 {
            for b in a + 1..n as u32 {
                if !edges.contains(&(a, b)) && !edges.contains(&(b, a)) {
                    out.push((a, b));
                }
            }
        }
        out.shuffle(rng);
        out
    }

    #[test]
    fn both_engines_are_the_greedy_of_the_contraction() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for trial in 0..40 {
            let dim = if trial % 2 == 0 { 2 } else { 3 };
            let n = 6 + trial % 9;
            let coords = random_coords(n, dim, 1000 + trial as u64);
            let mut kept = if trial % 3 == 0 {
                random_graph(n, n + trial % 7, &mut rng)
            } else {
                henneberg(dim, n, 0.3, &mut rng)
            };
            // lose some links and a vehicle's worth of structure
            kept.shuffle(&mut rng);
            kept.truncate(kept.len().saturating_sub(1 + trial % 4));
            let cand = non_edges(n, &kept, &mut rng);
            let want = reference(dim, &coords, &kept, &cand);
            let got = greedy_extension(dim, &coords, &kept, &cand, &Interrupt::never()).unwrap();
            assert_eq!(got.accepted, want, "elimination, trial {trial}");
            assert_eq!(got.kept_rank, rank(dim, &coords, &kept));
            if dim == 2 {
                let full = 2 * n - trivial_motions(2, n);
                let p = greedy_extension_2d(n, &kept, &cand, full, &Interrupt::never()).unwrap();
                assert_eq!(p.accepted, want, "pebble game, trial {trial}");
                assert_eq!(p.kept_rank, got.kept_rank);
                assert_eq!(p.rank, got.rank);
            }
        }
    }

    #[test]
    fn component_labels_only_reject_implied_pairs() {
        // A long run over every pair of a random point-like graph: labels fire often.
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let n = 40;
        let coords = random_coords(n, 2, 77);
        let mut cand = non_edges(n, &[], &mut rng);
        cand.truncate(400);
        let want = reference(2, &coords, &[], &cand);
        let got = greedy_extension_2d(n, &[], &cand, 2 * n - 3, &Interrupt::never()).unwrap();
        assert_eq!(got.accepted, want);
    }

    #[test]
    fn bodies_need_three_links_in_the_plane_and_six_in_space() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for dim in [2usize, 3] {
            let (n1, n2) = (7, 6);
            let n = n1 + n2;
            let coords = random_coords(n, dim, 9 + dim as u64);
            let a = henneberg(dim, n1, 0.3, &mut rng);
            let b: Vec<(u32, u32)> = henneberg(dim, n2, 0.3, &mut rng)
                .into_iter()
                .map(|(x, y)| (x + n1 as u32, y + n1 as u32))
                .collect();
            let body: Vec<u32> = (0..n).map(|v| u32::from(v >= n1)).collect();
            let mut cross: Vec<(u32, u32)> = (0..n1 as u32)
                .flat_map(|x| (n1 as u32..n as u32).map(move |y| (x, y)))
                .collect();
            cross.shuffle(&mut rng);
            let got = body_greedy(dim, &coords, &body, 2, &cross, &Interrupt::never()).unwrap();
            let kept: Vec<(u32, u32)> = a.iter().chain(&b).copied().collect();
            let want = reference(dim, &coords, &kept, &cross);
            assert_eq!(got, want, "{dim}D");
            assert_eq!(got.iter().filter(|&&x| x).count(), body_motions(dim));
        }
    }
}
