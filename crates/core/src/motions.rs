//! The motion-vector independence oracle for closing ranks in any dimension.
//!
//! G is a rigid formation, v the lost vertex, K the links not incident to v, F the
//! links of v. One elimination of [K; F] with the rows of K preferred as pivots gives a
//! row basis B of K extended by F' ⊆ F to a basis B_G of G, and pins: the columns that
//! hold no pivot (d(d+1)/2 of them, complementary to the trivial motions). On the
//! pinned system R_{B_G} is square and nonsingular by construction, so for each f in F'
//! the motion u_f with R_{B_G} u_f = e_f exists. They span the infinitesimal motions of
//! K modulo the trivial ones, so a candidate e = (a, b) acts on them by
//! w_e = (r_e · u_f)_{f ∈ F'} = ((p_a - p_b)·(u_f[a] - u_f[b]))_f, and a set of
//! candidates is independent of K iff their w_e are linearly independent (docs/design.md §4).
//!
//! Cost: one sparse elimination plus k' = |F'| solves; each candidate then costs
//! O(d k' + k'^2).

use crate::elimination::{Elimination, EliminationOptions};
use crate::error::{CoreError, Result};
use crate::factors::Factors;
use crate::field::{self, Echelon};
use crate::generic::{check_edge, diff, error_bound, n_slots, rigidity_row, trivial_motions};
use crate::interrupt::Interrupt;
use crate::memory::{filled, with_capacity};

#[derive(Clone, Debug)]
pub struct MotionOracle {
    dim: usize,
    coords: Vec<u64>,
    /// Slot -> index into `motions`, u32::MAX for slots not in the formation.
    index: Vec<u32>,
    lost_vertex: Option<u32>,
    kept_rank: usize,
    deficiency: usize,
    lost_basis: Vec<(u32, u32)>,
    /// `motions[(index * k' + f) * dim + k]`: coordinate k of u_f at a vertex.
    motions: Vec<u64>,
    /// Echelon basis of the accepted w's.
    basis: Echelon,
    accepted: Vec<(u32, u32)>,
    error_bound: f64,
}

impl MotionOracle {
    /// `vertices`: live slots (including the lost vertex v); `kept`: all links not
    /// incident to v; `lost`: v's links as (v, u). Errors with `CoreError::NotRigid` if
    /// the formation before the loss is not generically rigid (at these coordinates).
    pub fn new(
        dim: usize,
        coords: &[u64],
        vertices: &[u32],
        kept: &[(u32, u32)],
        lost: &[(u32, u32)],
        stop: &Interrupt,
    ) -> Result<Self> {
        let slots = n_slots(dim, coords)?;
        let index = slot_index(slots, vertices)?;
        let lost_vertex = lost.first().map(|&(v, _)| v);
        check_links(slots, &index, kept, lost, lost_vertex)?;
        let elim = eliminate_kept_first(dim, coords, slots, kept, lost, stop)?;
        let n = vertices.len();
        let full = dim * n - trivial_motions(dim, n);
        let bound = error_bound(dim, n);
        if elim.rank() != full {
            return Err(CoreError::NotRigid(format!(
                "rigidity-matrix rank {} < {} needed for {} vehicles in {}D (a flexible verdict \
                 is wrong with probability <= {:.1e})",
                elim.rank(),
                full,
                n,
                dim,
                bound
            )));
        }
        let indep = elim.independent();
        let kept_rank = indep[..kept.len()].iter().filter(|&&b| b).count();
        let lost_rows: Vec<usize> = (kept.len()..kept.len() + lost.len())
            .filter(|&r| indep[r])
            .collect();
        let lost_basis: Vec<(u32, u32)> = lost_rows.iter().map(|&r| lost[r - kept.len()]).collect();
        let deficiency = deficiency_after_loss(dim, n, kept_rank);
        let motions = solve_motions(dim, &elim, vertices, &lost_rows, stop)?;
        Ok(MotionOracle {
            dim,
            coords: coords.iter().map(|&x| field::reduce(x)).collect(),
            index,
            lost_vertex,
            kept_rank,
            deficiency,
            lost_basis,
            motions,
            basis: Echelon::default(),
            accepted: Vec::new(),
            error_bound: bound,
        })
    }

    /// The oracle for a loss whose motions are already known (by a kept system, see
    /// [`crate::bordered`]): `motions[(i * k' + f) * dim + c]` at the listed `vertices`
    /// for the lost links `lost_basis` (independent of the kept ones, and enough of them
    /// that these motions span the kept links' motions: see
    /// [`crate::bordered::LossMotions`]), `n` the live vertices before the loss.
    #[allow(clippy::too_many_arguments)]
    pub fn from_motions(
        dim: usize,
        coords: &[u64],
        vertices: &[u32],
        lost_vertex: u32,
        kept_rank: usize,
        lost_basis: Vec<(u32, u32)>,
        motions: Vec<u64>,
        n: usize,
    ) -> Result<Self> {
        let index = slot_index(n_slots(dim, coords)?, vertices)?;
        if motions.len() != vertices.len() * lost_basis.len() * dim {
            return Err(CoreError::Invalid(format!(
                "{} motion values for {} vertices and {} links",
                motions.len(),
                vertices.len(),
                lost_basis.len()
            )));
        }
        Ok(MotionOracle {
            dim,
            coords: coords.iter().map(|&x| field::reduce(x)).collect(),
            index,
            lost_vertex: Some(lost_vertex),
            kept_rank,
            deficiency: deficiency_after_loss(dim, n, kept_rank),
            lost_basis,
            motions,
            basis: Echelon::default(),
            accepted: Vec::new(),
            error_bound: error_bound(dim, n),
        })
    }

    /// The oracle for losing `v` from the framework with live `vertices` and `edges`:
    /// the edges split into those kept and v's own, as [`new`](Self::new) takes them.
    pub fn for_loss(
        dim: usize,
        coords: &[u64],
        vertices: &[u32],
        edges: &[(u32, u32)],
        v: u32,
        stop: &Interrupt,
    ) -> Result<Self> {
        let (lost, kept): (Vec<_>, Vec<_>) =
            edges.iter().copied().partition(|&(a, b)| a == v || b == v);
        let lost: Vec<(u32, u32)> = lost
            .into_iter()
            .map(|(a, b)| if a == v { (v, b) } else { (v, a) })
            .collect();
        Self::new(dim, coords, vertices, &kept, &lost, stop)
    }

    /// Number of links the repair must add: (d(n-1) - trivial) - rank(kept).
    pub fn deficiency(&self) -> usize {
        self.deficiency
    }

    /// Rank of the kept links.
    pub fn kept_rank(&self) -> usize {
        self.kept_rank
    }

    /// The lost links in the basis of the whole formation (F'; k' of them).
    pub fn lost_basis(&self) -> &[(u32, u32)] {
        &self.lost_basis
    }

    pub fn lost_vertex(&self) -> Option<u32> {
        self.lost_vertex
    }

    /// Candidates accepted so far, in order.
    pub fn accepted(&self) -> &[(u32, u32)] {
        &self.accepted
    }

    /// Number of links still needed.
    pub fn remaining(&self) -> usize {
        self.deficiency - self.accepted.len()
    }

    /// Probability bound that the formation was wrongly found not rigid or a candidate
    /// wrongly found dependent (one trial, d n / p).
    pub fn error_bound(&self) -> f64 {
        self.error_bound
    }

    fn check_candidate(&self, a: u32, b: u32) -> Result<()> {
        for x in [a, b] {
            if self.index.get(x as usize).is_none_or(|&i| i == u32::MAX) {
                return Err(CoreError::NoSuchVertex(x));
            }
            if Some(x) == self.lost_vertex {
                return Err(CoreError::Invalid(format!("slot {x} is the lost vehicle")));
            }
        }
        if a == b {
            return Err(CoreError::SelfLoop(a));
        }
        Ok(())
    }

    /// w_(a,b) reduced against the accepted ones; zero iff dependent.
    fn reduced_w(&self, a: u32, b: u32) -> Vec<u64> {
        let (dim, kp) = (self.dim, self.lost_basis.len());
        let ia = self.index[a as usize] as usize;
        let ib = self.index[b as usize] as usize;
        let d: Vec<u64> = (0..dim).map(|k| diff(dim, &self.coords, a, b, k)).collect();
        let mut w = vec![0u64; kp];
        for (f, wf) in w.iter_mut().enumerate() {
            let ua = &self.motions[(ia * kp + f) * dim..(ia * kp + f + 1) * dim];
            let ub = &self.motions[(ib * kp + f) * dim..(ib * kp + f + 1) * dim];
            let mut s = 0;
            for k in 0..dim {
                s = field::add(s, field::mul(d[k], field::sub(ua[k], ub[k])));
            }
            *wf = s;
        }
        self.basis.reduce(&mut w);
        w
    }

    /// Is the candidate (a, b) independent of the kept links and those accepted so far?
    /// Does not accept it.
    pub fn is_independent(&self, a: u32, b: u32) -> Result<bool> {
        self.check_candidate(a, b)?;
        Ok(self.reduced_w(a, b).iter().any(|&x| x != 0))
    }

    /// Candidate (a, b): if independent of the kept links and the links accepted so
    /// far, accept it and return true.
    pub fn try_add(&mut self, a: u32, b: u32) -> Result<bool> {
        self.check_candidate(a, b)?;
        if !self.basis.insert(self.reduced_w(a, b)) {
            return Ok(false);
        }
        self.accepted.push((a, b));
        Ok(true)
    }
}

/// Links a repair must add after one of `n` vertices is lost, `kept_rank` the rank of
/// the links kept: (d(n-1) - trivial) - rank(kept).
fn deficiency_after_loss(dim: usize, n: usize, kept_rank: usize) -> usize {
    let after = n.saturating_sub(1);
    (dim * after - trivial_motions(dim, after)).saturating_sub(kept_rank)
}

/// Slot -> position in `vertices` (u32::MAX for slots not listed); each once.
fn slot_index(slots: usize, vertices: &[u32]) -> Result<Vec<u32>> {
    let mut index = filled(slots, u32::MAX)?;
    for (i, &v) in vertices.iter().enumerate() {
        if v as usize >= slots {
            return Err(CoreError::NoSuchVertex(v));
        }
        if index[v as usize] != u32::MAX {
            return Err(CoreError::Invalid(format!(
                "slot {v} listed twice among the vertices"
            )));
        }
        index[v as usize] = i as u32;
    }
    Ok(index)
}

/// Lost links all start at the lost vertex, kept links avoid it, every end is listed.
fn check_links(
    slots: usize,
    index: &[u32],
    kept: &[(u32, u32)],
    lost: &[(u32, u32)],
    lost_vertex: Option<u32>,
) -> Result<()> {
    let member = |x: u32| -> Result<()> {
        match index.get(x as usize) {
            Some(&i) if i != u32::MAX => Ok(()),
            _ => Err(CoreError::NoSuchVertex(x)),
        }
    };
    for &(v, u) in lost {
        check_edge(slots, (v, u))?;
        if Some(v) != lost_vertex {
            return Err(CoreError::Invalid(format!(
                "lost links must all start at the lost vehicle: ({v}, {u}) after {:?}",
                lost_vertex
            )));
        }
        member(v)?;
        member(u)?;
    }
    for &(a, b) in kept {
        check_edge(slots, (a, b))?;
        member(a)?;
        member(b)?;
        if Some(a) == lost_vertex || Some(b) == lost_vertex {
            return Err(CoreError::Invalid(format!(
                "kept link ({a}, {b}) is incident to the lost vehicle"
            )));
        }
    }
    Ok(())
}

/// One recorded elimination of [K; F] with the rows of K preferred as pivots.
fn eliminate_kept_first(
    dim: usize,
    coords: &[u64],
    slots: usize,
    kept: &[(u32, u32)],
    lost: &[(u32, u32)],
    stop: &Interrupt,
) -> Result<Elimination> {
    let mut rows = with_capacity(kept.len() + lost.len())?;
    rows.extend(kept.iter().map(|&(a, b)| rigidity_row(dim, coords, a, b)));
    rows.extend(lost.iter().map(|&(a, b)| rigidity_row(dim, coords, a, b)));
    let mut priority = filled(kept.len(), 0u32)?;
    priority.resize(kept.len() + lost.len(), 1);
    Elimination::new(
        dim,
        slots,
        rows,
        EliminationOptions {
            record: true,
            priority: Some(priority),
            dense: None,
            stop: Some(stop),
        },
    )
}

/// The motions u_f (R_{B_G} u_f = e_f) for the lost links in the basis, at each listed
/// vertex: `motions[(index * k' + f) * dim + k]`.
fn solve_motions(
    dim: usize,
    elim: &Elimination,
    vertices: &[u32],
    lost_rows: &[usize],
    stop: &Interrupt,
) -> Result<Vec<u64>> {
    let kp = lost_rows.len();
    let mut motions = filled(vertices.len() * kp * dim, 0u64)?;
    let factors = Factors::new(elim)?;
    stop.check()?;
    for (f, x) in factors.solve_units(lost_rows)?.iter().enumerate() {
        for (i, &v) in vertices.iter().enumerate() {
            let src = &x[v as usize * dim..(v as usize + 1) * dim];
            motions[(i * kp + f) * dim..(i * kp + f + 1) * dim].copy_from_slice(src);
        }
    }
    Ok(motions)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::random_coords;
    use crate::generic::testutil::{dense_rigidity_rank, henneberg, is_rigid};
    use crate::generic::{rigidity_rank, trivial_motions};
    use rand::seq::SliceRandom;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    struct Split {
        kept: Vec<(u32, u32)>,
        lost: Vec<(u32, u32)>,
        nbrs: Vec<u32>,
    }

    fn split(edges: &[(u32, u32)], v: u32) -> Split {
        let mut kept = Vec::new();
        let mut lost = Vec::new();
        for &(a, b) in edges {
            if a == v {
                lost.push((v, b));
            } else if b == v {
                lost.push((v, a));
            } else {
                kept.push((a, b));
            }
        }
        let nbrs = lost.iter().map(|&(_, u)| u).collect();
        Split { kept, lost, nbrs }
    }

    fn has(edges: &[(u32, u32)], a: u32, b: u32) -> bool {
        edges
            .iter()
            .any(|&(x, y)| (x, y) == (a, b) || (x, y) == (b, a))
    }

    #[derive(Clone, Copy, PartialEq, Eq)]
    enum Check {
        Dense,
        Sparse,
        Final,
    }

    /// Loses a random vertex, runs greedy over all neighbour pairs in random order and
    /// checks the answers against an independent rank at other coordinates: every answer
    /// with `Check::Dense` (dense reference) or `Check::Sparse`, only the result with
    /// `Check::Final`. Returns the number of accepted links and the vertex degree.
    fn close_ranks_case(
        dim: usize,
        n: usize,
        edges: &[(u32, u32)],
        rng: &mut ChaCha8Rng,
        mode: Check,
    ) -> (usize, usize) {
        let v = rng.random_range(0..n as u32);
        let s = split(edges, v);
        let vertices: Vec<u32> = (0..n as u32).collect();
        let coords = random_coords(n, dim, rng.random());
        let check = random_coords(n, dim, rng.random());
        let rank_of = |e: &[(u32, u32)]| {
            if mode == Check::Dense {
                dense_rigidity_rank(dim, &check, e)
            } else {
                rigidity_rank(dim, &check, e, &Interrupt::never())
                    .unwrap()
                    .rank
            }
        };
        let mut oracle = MotionOracle::new(
            dim,
            &coords,
            &vertices,
            &s.kept,
            &s.lost,
            &Interrupt::never(),
        )
        .unwrap();
        let mut cands: Vec<(u32, u32)> = Vec::new();
        for (i, &a) in s.nbrs.iter().enumerate() {
            for &b in &s.nbrs[i + 1..] {
                if !has(&s.kept, a, b) {
                    cands.push((a, b));
                }
            }
        }
        cands.shuffle(rng);
        let mut current = s.kept.clone();
        let mut rank = rank_of(&current);
        assert_eq!(rank, oracle.kept_rank());
        for &(a, b) in &cands {
            let indep = oracle.is_independent(a, b).unwrap();
            let acc = oracle.try_add(a, b).unwrap();
            assert_eq!(indep, acc);
            if mode == Check::Final {
                if acc {
                    current.push((a, b));
                }
                continue;
            }
            current.push((a, b));
            let r2 = rank_of(&current);
            assert_eq!(acc, r2 == rank + 1, "candidate ({a}, {b})");
            if acc {
                rank = r2;
            } else {
                current.pop();
            }
        }
        assert_eq!(oracle.accepted().len(), oracle.deficiency());
        // The repaired formation (v gone) is rigid by an independent rank computation.
        let mut remap = vec![u32::MAX; n];
        let mut next = 0;
        for u in 0..n as u32 {
            if u != v {
                remap[u as usize] = next;
                next += 1;
            }
        }
        let ren: Vec<(u32, u32)> = current
            .iter()
            .map(|&(a, b)| (remap[a as usize], remap[b as usize]))
            .collect();
        let other = random_coords(n - 1, dim, rng.random());
        assert!(is_rigid(dim, &other, n - 1, &ren));
        (oracle.accepted().len(), s.lost.len())
    }

    #[test]
    fn greedy_on_isostatic_henneberg_gives_k_minus_d() {
        let mut rng = ChaCha8Rng::seed_from_u64(31);
        for trial in 0..160 {
            let dim = 2 + trial % 2;
            let n = rng.random_range(dim + 2..26);
            let edges = henneberg(dim, n, 0.5, &mut rng);
            let (acc, k) = close_ranks_case(dim, n, &edges, &mut rng, Check::Dense);
            assert_eq!(acc, k - dim, "trial {trial}");
        }
    }

    #[test]
    fn greedy_in_4d_and_larger_formations() {
        let mut rng = ChaCha8Rng::seed_from_u64(32);
        for trial in 0..20 {
            let dim = 4;
            let n = rng.random_range(7..20);
            let edges = henneberg(dim, n, 0.5, &mut rng);
            let (acc, k) = close_ranks_case(dim, n, &edges, &mut rng, Check::Dense);
            assert_eq!(acc, k - dim, "trial {trial}");
        }
        // Large enough for the elimination to finish densely.
        for trial in 0..6 {
            let dim = 2 + trial % 2;
            let edges = henneberg(dim, 400, 0.5, &mut rng);
            let (acc, k) = close_ranks_case(dim, 400, &edges, &mut rng, Check::Sparse);
            assert_eq!(acc, k - dim, "large trial {trial}");
        }
    }

    /// Large formations; slow in debug builds, so run with
    /// `cargo test --release -p closeranks-core -- --ignored`.
    #[test]
    #[ignore]
    fn large_formations_release() {
        let mut rng = ChaCha8Rng::seed_from_u64(35);
        // Uniform Henneberg choices: the worst case for fill.
        for (dim, n) in [(3usize, 10_000usize), (2, 30_000), (4, 2_000)] {
            let edges = henneberg(dim, n, 0.3, &mut rng);
            let coords = random_coords(n, dim, 36);
            let r = rigidity_rank(dim, &coords, &edges, &Interrupt::never()).unwrap();
            assert_eq!(r.rank, dim * n - trivial_motions(dim, n));
            for _ in 0..2 {
                let (acc, k) = close_ranks_case(dim, n, &edges, &mut rng, Check::Final);
                assert_eq!(acc, k - dim);
            }
        }
    }

    #[test]
    fn rigid_but_not_minimal_adds_the_deficiency() {
        let mut rng = ChaCha8Rng::seed_from_u64(33);
        for trial in 0..60 {
            let dim = 2 + trial % 2;
            let n = rng.random_range(dim + 3..20);
            let mut edges = henneberg(dim, n, 0.5, &mut rng);
            for _ in 0..rng.random_range(1..6) {
                let a = rng.random_range(0..n as u32);
                let b = rng.random_range(0..n as u32);
                if a != b && !has(&edges, a, b) {
                    edges.push((a, b));
                }
            }
            let (acc, k) = close_ranks_case(dim, n, &edges, &mut rng, Check::Dense);
            assert!(acc <= k - dim, "trial {trial}");
        }
    }

    #[test]
    fn tiny_formations() {
        // K4 in 3D minus a vertex: a triangle, already rigid.
        let k4 = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)];
        let s = split(&k4, 0);
        let c = random_coords(4, 3, 1);
        let mut o =
            MotionOracle::new(3, &c, &[0, 1, 2, 3], &s.kept, &s.lost, &Interrupt::never()).unwrap();
        assert_eq!(o.deficiency(), 0);
        assert!(!o.try_add(1, 2).unwrap());
        // A triangle in 2D minus a vertex: one link, rigid.
        let tri = [(0, 1), (1, 2), (0, 2)];
        let s = split(&tri, 2);
        let c = random_coords(3, 2, 2);
        let o =
            MotionOracle::new(2, &c, &[0, 1, 2], &s.kept, &s.lost, &Interrupt::never()).unwrap();
        assert_eq!(o.deficiency(), 0);
        // A single link in 2D, one end lost: a single vertex remains.
        let c = random_coords(2, 2, 3);
        let o = MotionOracle::new(2, &c, &[0, 1], &[], &[(1, 0)], &Interrupt::never()).unwrap();
        assert_eq!(o.deficiency(), 0);
        // K5 in 3D (overbraced) minus a vertex: K4, rigid.
        let k5: Vec<(u32, u32)> = (0..5)
            .flat_map(|i| (i + 1..5).map(move |j| (i, j)))
            .collect();
        let s = split(&k5, 4);
        let c = random_coords(5, 3, 4);
        let o = MotionOracle::new(
            3,
            &c,
            &[0, 1, 2, 3, 4],
            &s.kept,
            &s.lost,
            &Interrupt::never(),
        )
        .unwrap();
        assert_eq!(
            (o.deficiency(), o.kept_rank(), o.lost_basis().len()),
            (0, 6, 3)
        );
        // Dead slots in between are fine: octahedron on slots 0..12 step 2.
        let oct: Vec<(u32, u32)> = (0..6u32)
            .flat_map(|i| (i + 1..6).map(move |j| (i, j)))
            .filter(|&(i, j)| !(i % 2 == 0 && j == i + 1))
            .map(|(i, j)| (2 * i, 2 * j))
            .collect();
        let s = split(&oct, 4);
        let c = random_coords(12, 3, 5);
        let verts: Vec<u32> = (0..6).map(|i| 2 * i).collect();
        let mut o =
            MotionOracle::new(3, &c, &verts, &s.kept, &s.lost, &Interrupt::never()).unwrap();
        assert_eq!(o.deficiency(), 1);
        // Octahedron minus a vertex: its four neighbours form a 4-cycle whose two
        // diagonals are the candidates; exactly one of them is needed.
        let nb = s.nbrs.clone();
        let mut added = 0;
        for (i, &a) in nb.iter().enumerate() {
            for &b in &nb[i + 1..] {
                if !has(&s.kept, a, b) && o.try_add(a, b).unwrap() {
                    added += 1;
                }
            }
        }
        assert_eq!(added, 1);
        let mut all = s.kept.clone();
        all.extend_from_slice(o.accepted());
        assert_eq!(
            rigidity_rank(3, &random_coords(12, 3, 6), &all, &Interrupt::never())
                .unwrap()
                .rank,
            3 * 5 - 6
        );
    }

    #[test]
    fn flexible_formation_is_not_rigid_error() {
        let mut rng = ChaCha8Rng::seed_from_u64(34);
        let mut edges = henneberg(3, 12, 0.3, &mut rng);
        edges.pop();
        let s = split(&edges, 0);
        let c = random_coords(12, 3, 7);
        let verts: Vec<u32> = (0..12).collect();
        assert!(matches!(
            MotionOracle::new(3, &c, &verts, &s.kept, &s.lost, &Interrupt::never()),
            Err(CoreError::NotRigid(_))
        ));
        // An isolated extra vertex also makes it flexible.
        let edges = henneberg(2, 6, 0.3, &mut rng);
        let s = split(&edges, 1);
        let c = random_coords(7, 2, 8);
        assert!(matches!(
            MotionOracle::new(
                2,
                &c,
                &[0, 1, 2, 3, 4, 5, 6],
                &s.kept,
                &s.lost,
                &Interrupt::never()
            ),
            Err(CoreError::NotRigid(_))
        ));
    }

    #[test]
    fn bad_input_is_an_error() {
        let c = random_coords(4, 2, 9);
        let v = [0, 1, 2, 3];
        let kept = [(1, 2), (2, 3), (1, 3)];
        let lost = [(0, 1), (0, 2)];
        assert!(MotionOracle::new(2, &c, &v, &kept, &lost, &Interrupt::never()).is_ok());
        assert_eq!(
            MotionOracle::new(2, &c, &[0, 1, 2, 9], &kept, &lost, &Interrupt::never()).err(),
            Some(CoreError::NoSuchVertex(9))
        );
        assert!(matches!(
            MotionOracle::new(2, &c, &[0, 1, 1, 2, 3], &kept, &lost, &Interrupt::never()),
            Err(CoreError::Invalid(_))
        ));
        assert_eq!(
            MotionOracle::new(2, &c, &[0, 1, 2], &kept, &lost, &Interrupt::never()).err(),
            Some(CoreError::NoSuchVertex(3))
        );
        assert!(matches!(
            MotionOracle::new(2, &c, &v, &kept, &[(0, 1), (2, 0)], &Interrupt::never()),
            Err(CoreError::Invalid(_))
        ));
        assert!(matches!(
            MotionOracle::new(2, &c, &v, &[(1, 2), (0, 3)], &lost, &Interrupt::never()),
            Err(CoreError::Invalid(_))
        ));
        assert_eq!(
            MotionOracle::new(2, &c, &v, &[(2, 2)], &lost, &Interrupt::never()).err(),
            Some(CoreError::SelfLoop(2))
        );
        assert_eq!(
            MotionOracle::new(1, &c, &v, &kept, &lost, &Interrupt::never()).err(),
            Some(CoreError::BadDimension(1))
        );
        let mut o = MotionOracle::new(2, &c, &v, &kept, &lost, &Interrupt::never()).unwrap();
        assert_eq!(o.try_add(1, 1), Err(CoreError::SelfLoop(1)));
        assert_eq!(o.try_add(1, 7), Err(CoreError::NoSuchVertex(7)));
        assert!(matches!(o.try_add(0, 1), Err(CoreError::Invalid(_))));
        assert_eq!(o.deficiency(), 0);
        assert_eq!(o.remaining(), 0);
    }
}
