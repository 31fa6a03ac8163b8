//! Generic rigidity in any dimension d >= 2 by randomised exact rank: the rigidity
//! matrix at random coordinates in F_p (p = 2^61 - 1) reduced by sparse elimination.
//!
//! The rank at random coordinates never exceeds the generic rank, and is smaller with
//! probability at most rank/p <= d n / p (Schwartz–Zippel: a maximal non-vanishing minor
//! is a polynomial of degree <= rank in the coordinates). So "rigid"/"independent"
//! verdicts are certain and "flexible"/"dependent" ones are wrong with probability at
//! most `error_bound`.

use crate::elimination::{Elimination, EliminationOptions, SparseRow};
use crate::error::{CoreError, Result};
use crate::field;
use crate::interrupt::Interrupt;

/// Rank of the rigidity matrix at the given coordinates.
#[derive(Clone, Debug, PartialEq)]
pub struct GenericRank {
    pub rank: usize,
    /// Per input edge: in the row basis found (a maximal independent set of edges).
    pub independent: Vec<bool>,
    /// Probability bound d n / p that the rank is below the generic rank (one trial),
    /// n the number of vertices incident to an edge.
    pub error_bound: f64,
}

/// Dimension of the trivial (rigid-body) motions of n points in general position in R^d:
/// d(d+1)/2 if n >= d+1, else d n - n(n-1)/2.
pub fn trivial_motions(dim: usize, n: usize) -> usize {
    if n > dim {
        dim * (dim + 1) / 2
    } else {
        dim * n - n * n.saturating_sub(1) / 2
    }
}

/// `dim * n / p`.
pub fn error_bound(dim: usize, n: usize) -> f64 {
    (dim as f64) * (n as f64) / (field::P as f64)
}

pub(crate) fn check_dim(dim: usize) -> Result<()> {
    if dim < 2 {
        Err(CoreError::BadDimension(dim))
    } else {
        Ok(())
    }
}

/// Number of slots described by `coords` (slot-major, `dim` per slot).
pub(crate) fn n_slots(dim: usize, coords: &[u64]) -> Result<usize> {
    check_dim(dim)?;
    if !coords.len().is_multiple_of(dim) {
        return Err(CoreError::Invalid(format!(
            "{} coordinates is not a multiple of dim {dim}",
            coords.len()
        )));
    }
    let n = coords.len() / dim;
    if n > u32::MAX as usize {
        return Err(CoreError::Invalid("too many slots".into()));
    }
    Ok(n)
}

pub(crate) fn check_edge(n_slots: usize, (i, j): (u32, u32)) -> Result<()> {
    for v in [i, j] {
        if v as usize >= n_slots {
            return Err(CoreError::NoSuchVertex(v));
        }
    }
    if i == j {
        return Err(CoreError::SelfLoop(i));
    }
    Ok(())
}

/// Coordinate `k` of slot `v`, reduced modulo p (callers may pass any u64).
#[inline]
pub(crate) fn coord(dim: usize, coords: &[u64], v: u32, k: usize) -> u64 {
    field::reduce(coords[v as usize * dim + k])
}

/// `(p_a - p_b)_k`, reduced.
#[inline]
pub(crate) fn diff(dim: usize, coords: &[u64], a: u32, b: u32, k: usize) -> u64 {
    field::sub(coord(dim, coords, a, k), coord(dim, coords, b, k))
}

/// Rigidity-matrix row of edge (i, j): p_i - p_j in the columns of i, p_j - p_i in
/// those of j. Endpoints must be valid and distinct.
pub(crate) fn rigidity_row(dim: usize, coords: &[u64], i: u32, j: u32) -> SparseRow {
    let (lo, hi) = if i < j { (i, j) } else { (j, i) };
    let mut vals = Vec::with_capacity(2 * dim);
    for k in 0..dim {
        vals.push(diff(dim, coords, lo, hi, k));
    }
    for k in 0..dim {
        vals.push(diff(dim, coords, hi, lo, k));
    }
    SparseRow {
        verts: vec![lo, hi],
        vals,
    }
}

pub(crate) fn rigidity_rows(
    dim: usize,
    coords: &[u64],
    edges: &[(u32, u32)],
) -> Result<(usize, Vec<SparseRow>)> {
    let n = n_slots(dim, coords)?;
    let mut rows = crate::memory::with_capacity(edges.len())?;
    for &e in edges {
        check_edge(n, e)?;
        rows.push(rigidity_row(dim, coords, e.0, e.1));
    }
    Ok((n, rows))
}

fn incident_vertices(n_slots: usize, edges: &[(u32, u32)]) -> usize {
    let mut seen = vec![false; n_slots];
    let mut count = 0;
    for &(i, j) in edges {
        for v in [i, j] {
            if !seen[v as usize] {
                seen[v as usize] = true;
                count += 1;
            }
        }
    }
    count
}

/// Rank of the rigidity matrix of `edges` at `coords` (`n_slots * dim` values, slot
/// major; use `field::random_coords` for generic ones), and a maximal independent set.
///
/// A graph on n vertices is generically rigid iff `rank == dim*n - trivial_motions(dim, n)`
/// (with probability at least `1 - error_bound` when the coordinates are random).
pub fn rigidity_rank(
    dim: usize,
    coords: &[u64],
    edges: &[(u32, u32)],
    stop: &Interrupt,
) -> Result<GenericRank> {
    let (n, rows) = rigidity_rows(dim, coords, edges)?;
    let e = Elimination::new(
        dim,
        n,
        rows,
        EliminationOptions {
            stop: Some(stop),
            ..Default::default()
        },
    )?;
    Ok(GenericRank {
        rank: e.rank(),
        independent: e.independent().to_vec(),
        error_bound: error_bound(dim, incident_vertices(n, edges)),
    })
}

/// Per edge, in the given order: is it in the lexicographically first basis, i.e. not
/// implied by the edges before it (the rank of each prefix grows at exactly the edges
/// marked). With edges sorted by weight this is the matroid greedy: a basis of minimum
/// total weight. One elimination whose pivot in every column is the earliest row
/// non-zero there (see `EliminationOptions::priority`), so it costs about one
/// `rigidity_rank`. At random coordinates an edge is wrongly marked dependent with
/// probability at most `error_bound` (an independent verdict is certain).
pub fn greedy_basis(
    dim: usize,
    coords: &[u64],
    edges: &[(u32, u32)],
    stop: &Interrupt,
) -> Result<Vec<bool>> {
    let m = u32::try_from(edges.len())
        .map_err(|_| CoreError::Invalid("too many edges for 32-bit indices".into()))?;
    let (n, rows) = rigidity_rows(dim, coords, edges)?;
    let e = Elimination::new(
        dim,
        n,
        rows,
        EliminationOptions {
            priority: Some((0..m).collect()),
            stop: Some(stop),
            ..Default::default()
        },
    )?;
    Ok(e.independent().to_vec())
}

/// Per edge: does it lie in the support of some self-stress (equivalently: removing it
/// does not lower the rank). The support of a random combination of the self-stresses;
/// an edge is missed with probability at most about m/p.
pub fn redundant_edges(
    dim: usize,
    coords: &[u64],
    edges: &[(u32, u32)],
    stop: &Interrupt,
) -> Result<Vec<bool>> {
    let (n, rows) = rigidity_rows(dim, coords, edges)?;
    let e = Elimination::new(
        dim,
        n,
        rows,
        EliminationOptions {
            record: true,
            stop: Some(stop),
            ..Default::default()
        },
    )?;
    if e.rank() == edges.len() {
        return Ok(vec![false; edges.len()]);
    }
    // The weights need only be independent of the matrix; a fixed seed keeps the answer
    // reproducible.
    let y = e.left_null_witness(0x636c_6f73_6572_616e)?;
    Ok(y.iter().map(|&x| x != 0).collect())
}

/// Helpers shared by the tests of this crate's rigidity modules.
#[cfg(test)]
pub(crate) mod testutil {
    use super::*;
    use rand::RngExt;
    use rand_chacha::ChaCha8Rng;

    /// Dense reference: rank of the rigidity matrix by plain Gaussian elimination mod p.
    pub fn dense_rigidity_rank(dim: usize, coords: &[u64], edges: &[(u32, u32)]) -> usize {
        let n = coords.len() / dim;
        let a: Vec<Vec<u64>> = edges
            .iter()
            .map(|&(i, j)| {
                let mut row = vec![0u64; n * dim];
                for k in 0..dim {
                    row[i as usize * dim + k] = diff(dim, coords, i, j, k);
                    row[j as usize * dim + k] = diff(dim, coords, j, i, k);
                }
                row
            })
            .collect();
        crate::elimination::tests::dense_rank(a)
    }

    /// A random isostatic graph on n >= dim vertices by Henneberg steps: start from K_dim,
    /// then vertex additions (d links) and, with probability `split`, link splits.
    pub fn henneberg(dim: usize, n: usize, split: f64, rng: &mut ChaCha8Rng) -> Vec<(u32, u32)> {
        let mut edges: Vec<(u32, u32)> = Vec::new();
        for i in 0..dim as u32 {
            for j in 0..i {
                edges.push((j, i));
            }
        }
        for v in dim as u32..n as u32 {
            let existing = v as usize;
            let do_split = existing > dim && !edges.is_empty() && rng.random_bool(split);
            let mut nbrs: Vec<u32> = Vec::new();
            if do_split {
                let idx = rng.random_range(0..edges.len());
                let (a, b) = edges.swap_remove(idx);
                nbrs.push(a);
                nbrs.push(b);
            }
            let want = if do_split { dim + 1 } else { dim };
            while nbrs.len() < want {
                let u = rng.random_range(0..v);
                if !nbrs.contains(&u) {
                    nbrs.push(u);
                }
            }
            edges.extend(nbrs.iter().map(|&u| (u, v)));
        }
        edges
    }

    /// A random simple graph with m edges on n vertices.
    pub fn random_graph(n: usize, m: usize, rng: &mut ChaCha8Rng) -> Vec<(u32, u32)> {
        let mut edges = Vec::new();
        let max = n * (n - 1) / 2;
        while edges.len() < m.min(max) {
            let a = rng.random_range(0..n as u32);
            let b = rng.random_range(0..n as u32);
            if a == b {
                continue;
            }
            let e = (a.min(b), a.max(b));
            if !edges.contains(&e) {
                edges.push(e);
            }
        }
        edges
    }

    pub fn is_rigid(dim: usize, coords: &[u64], n: usize, edges: &[(u32, u32)]) -> bool {
        rigidity_rank(dim, coords, edges, &Interrupt::never())
            .unwrap()
            .rank
            == dim * n - trivial_motions(dim, n)
    }
}

#[cfg(test)]
mod tests {
    use super::testutil::*;
    use super::*;
    use crate::field::random_coords;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn complete(n: u32) -> Vec<(u32, u32)> {
        (0..n)
            .flat_map(|i| (i + 1..n).map(move |j| (i, j)))
            .collect()
    }

    fn rank(dim: usize, n: usize, edges: &[(u32, u32)]) -> usize {
        rigidity_rank(dim, &random_coords(n, dim, 11), edges, &Interrupt::never())
            .unwrap()
            .rank
    }

    #[test]
    fn trivial_motion_counts() {
        assert_eq!(trivial_motions(2, 0), 0);
        assert_eq!(trivial_motions(2, 1), 2);
        assert_eq!(trivial_motions(2, 2), 3);
        assert_eq!(trivial_motions(2, 5), 3);
        assert_eq!(trivial_motions(3, 1), 3);
        assert_eq!(trivial_motions(3, 2), 5);
        assert_eq!(trivial_motions(3, 3), 6);
        assert_eq!(trivial_motions(3, 10), 6);
        assert_eq!(trivial_motions(4, 3), 9);
        assert_eq!(trivial_motions(4, 7), 10);
    }

    #[test]
    fn small_known_cases() {
        // Triangle: rigid in 2D and 3D.
        assert_eq!(rank(2, 3, &complete(3)), 3);
        assert_eq!(rank(3, 3, &complete(3)), 3);
        assert_eq!(3 * 3 - trivial_motions(3, 3), 3);
        // K4 is rigid in 3D, overbraced in 2D.
        assert_eq!(rank(3, 4, &complete(4)), 6);
        assert_eq!(rank(2, 4, &complete(4)), 5);
        // Complete graphs on <= d+1 vertices are rigid: K2 in 3D.
        assert_eq!(rank(3, 2, &complete(2)), 3 * 2 - trivial_motions(3, 2));
        // K5 in 4D is rigid.
        assert_eq!(rank(4, 5, &complete(5)), 10);
        // Octahedron: 6 vertices, 12 edges, isostatic in 3D.
        let oct: Vec<(u32, u32)> = complete(6)
            .into_iter()
            .filter(|&(i, j)| !((i, j) == (0, 1) || (i, j) == (2, 3) || (i, j) == (4, 5)))
            .collect();
        assert_eq!(oct.len(), 12);
        assert_eq!(rank(3, 6, &oct), 12);
        // Double banana: two copies of K5 minus the hinge edge {0,1}; 3n-6 = 18 edges but
        // flexible (rotation about the hinge axis), with a self-stress in each banana.
        let mut db = Vec::new();
        for banana in [[0u32, 1, 2, 3, 4], [0, 1, 5, 6, 7]] {
            for a in 0..5 {
                for b in a + 1..5 {
                    if (a, b) != (0, 1) {
                        db.push((banana[a], banana[b]));
                    }
                }
            }
        }
        assert_eq!(db.len(), 18);
        let coords = random_coords(8, 3, 5);
        let r = rigidity_rank(3, &coords, &db, &Interrupt::never()).unwrap();
        assert_eq!(r.rank, 17);
        assert_eq!(r.independent.iter().filter(|&&b| b).count(), 17);
        assert!(r.error_bound > 0.0 && r.error_bound < 1e-16);
        // Every edge is in a self-stress.
        assert!(redundant_edges(3, &coords, &db, &Interrupt::never())
            .unwrap()
            .iter()
            .all(|&b| b));
        // K_{3,3} is generically rigid (and isostatic) in 2D.
        let k33: Vec<(u32, u32)> = (0..3).flat_map(|i| (3..6).map(move |j| (i, j))).collect();
        assert_eq!(rank(2, 6, &k33), 9);
        // A 4-cycle is flexible in 2D.
        assert_eq!(rank(2, 4, &[(0, 1), (1, 2), (2, 3), (3, 0)]), 4);
        assert_eq!(rank(2, 0, &[]), 0);
    }

    #[test]
    fn bad_input_is_an_error() {
        let c = random_coords(3, 2, 1);
        assert_eq!(
            rigidity_rank(2, &c, &[(0, 3)], &Interrupt::never()),
            Err(CoreError::NoSuchVertex(3))
        );
        assert_eq!(
            rigidity_rank(2, &c, &[(1, 1)], &Interrupt::never()),
            Err(CoreError::SelfLoop(1))
        );
        assert_eq!(
            rigidity_rank(1, &c, &[(0, 1)], &Interrupt::never()),
            Err(CoreError::BadDimension(1))
        );
        assert!(matches!(
            rigidity_rank(2, &c[..5], &[(0, 1)], &Interrupt::never()),
            Err(CoreError::Invalid(_))
        ));
        assert_eq!(
            redundant_edges(2, &c, &[(2, 2)], &Interrupt::never()),
            Err(CoreError::SelfLoop(2))
        );
        // Unreduced coordinates are reduced, not rejected.
        let big: Vec<u64> = c.iter().map(|&x| x + field::P).collect();
        assert_eq!(
            rigidity_rank(2, &big, &complete(3), &Interrupt::never())
                .unwrap()
                .rank,
            3
        );
    }

    #[test]
    fn rank_agrees_with_dense_reference_on_random_graphs() {
        let mut rng = ChaCha8Rng::seed_from_u64(2024);
        for trial in 0..120 {
            let dim = 2 + trial % 3;
            let n = rng.random_range(2..14usize);
            let m = rng.random_range(0..(n * (n - 1) / 2 + 1));
            let edges = random_graph(n, m, &mut rng);
            let coords = random_coords(n, dim, trial as u64);
            let r = rigidity_rank(dim, &coords, &edges, &Interrupt::never()).unwrap();
            assert_eq!(
                r.rank,
                dense_rigidity_rank(dim, &coords, &edges),
                "trial {trial}"
            );
            let basis: Vec<(u32, u32)> = edges
                .iter()
                .zip(&r.independent)
                .filter(|(_, &b)| b)
                .map(|(&e, _)| e)
                .collect();
            assert_eq!(basis.len(), r.rank);
            assert_eq!(dense_rigidity_rank(dim, &coords, &basis), r.rank);
        }
    }

    #[test]
    fn henneberg_graphs_are_isostatic() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        for trial in 0..40 {
            let dim = 2 + trial % 3;
            let n = rng.random_range(dim..40);
            let edges = henneberg(dim, n, 0.4, &mut rng);
            assert_eq!(edges.len(), dim * n - trivial_motions(dim, n));
            let coords = random_coords(n, dim, 1000 + trial as u64);
            let r = rigidity_rank(dim, &coords, &edges, &Interrupt::never()).unwrap();
            assert_eq!(r.rank, edges.len(), "trial {trial}");
            assert!(r.independent.iter().all(|&b| b));
        }
    }

    /// Prefix-rank greedy: edge i is kept iff rank(E[..=i]) > rank(E[..i]).
    fn brute_greedy(dim: usize, coords: &[u64], edges: &[(u32, u32)]) -> Vec<bool> {
        let mut prev = 0;
        (1..=edges.len())
            .map(|i| {
                let r = dense_rigidity_rank(dim, coords, &edges[..i]);
                let up = r > prev;
                prev = r;
                up
            })
            .collect()
    }

    #[test]
    fn greedy_basis_is_the_prefix_rank_greedy() {
        let mut rng = ChaCha8Rng::seed_from_u64(4242);
        // The unordered basis must differ from the greedy somewhere, or this test would
        // not tell them apart.
        let mut differs = 0;
        for trial in 0..90 {
            let dim = 2 + trial % 3;
            let n = rng.random_range(3..16usize);
            let m = rng.random_range(1..(n * (n - 1) / 2 + 1));
            let mut edges = random_graph(n, m, &mut rng);
            if trial % 5 == 0 {
                // A repeated edge is always implied by its first copy.
                let e = edges[rng.random_range(0..edges.len())];
                edges.push((e.1, e.0));
            }
            let coords = random_coords(n, dim, 700 + trial as u64);
            let got = greedy_basis(dim, &coords, &edges, &Interrupt::never()).unwrap();
            assert_eq!(got, brute_greedy(dim, &coords, &edges), "trial {trial}");
            differs += (rigidity_rank(dim, &coords, &edges, &Interrupt::never())
                .unwrap()
                .independent
                != got) as usize;
        }
        assert!(differs > 10, "{differs}");
        // Larger, sparse and over-braced: the dense finish takes part.
        for trial in 0..6u64 {
            let dim = 2 + trial as usize % 2;
            let n = 40;
            let edges = random_graph(n, 4 * n, &mut rng);
            let coords = random_coords(n, dim, 900 + trial);
            let got = greedy_basis(dim, &coords, &edges, &Interrupt::never()).unwrap();
            assert_eq!(
                got,
                brute_greedy(dim, &coords, &edges),
                "large trial {trial}"
            );
        }
    }

    #[test]
    fn greedy_basis_in_2d_is_the_pebble_game_greedy() {
        let mut rng = ChaCha8Rng::seed_from_u64(31);
        for trial in 0..30u64 {
            let n = rng.random_range(4..120usize);
            let m = rng.random_range(n..(3 * n).min(n * (n - 1) / 2) + 1);
            let edges = random_graph(n, m, &mut rng);
            let mut pg = crate::pebble::PebbleGame::new();
            let mut g = crate::graph::Graph::new();
            pg.add_vertices(n).unwrap();
            g.add_vertices(n).unwrap();
            let want: Vec<bool> = edges
                .iter()
                .map(|&(a, b)| {
                    g.add_edge(a, b).unwrap();
                    pg.add_edge(&g, a, b).unwrap()
                })
                .collect();
            let coords = random_coords(n, 2, 40 + trial);
            assert_eq!(
                greedy_basis(2, &coords, &edges, &Interrupt::never()).unwrap(),
                want,
                "trial {trial}"
            );
        }
        assert_eq!(
            greedy_basis(2, &[], &[], &Interrupt::never()).unwrap(),
            Vec::<bool>::new()
        );
        let c = random_coords(3, 3, 1);
        assert_eq!(
            greedy_basis(3, &c, &[(0, 3)], &Interrupt::never()),
            Err(CoreError::NoSuchVertex(3))
        );
        assert_eq!(
            greedy_basis(3, &c, &[(1, 1)], &Interrupt::never()),
            Err(CoreError::SelfLoop(1))
        );
    }

    #[test]
    fn redundant_edges_agree_with_brute_force() {
        let mut rng = ChaCha8Rng::seed_from_u64(77);
        for trial in 0..80 {
            let dim = 2 + trial % 2;
            let n = rng.random_range(3..11usize);
            let m = rng.random_range(1..(n * (n - 1) / 2 + 1));
            let edges = random_graph(n, m, &mut rng);
            let coords = random_coords(n, dim, 500 + trial as u64);
            let red = redundant_edges(dim, &coords, &edges, &Interrupt::never()).unwrap();
            let full = dense_rigidity_rank(dim, &coords, &edges);
            for (i, &is_red) in red.iter().enumerate() {
                let mut rest = edges.clone();
                rest.remove(i);
                let brute = dense_rigidity_rank(dim, &coords, &rest) == full;
                assert_eq!(is_red, brute, "trial {trial} edge {i}");
            }
        }
    }
}
