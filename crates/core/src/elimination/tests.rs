//! Tests of the elimination against plain dense Gaussian elimination.

use super::*;
use crate::field::{random_element, random_nonzero};
use rand::seq::SliceRandom;

/// The reference rank (plain dense elimination), here for other modules' tests too.
pub(crate) use crate::instance::dense_rank;

/// The rows of `dense` that `e` found independent.
fn independent_rows(dense: &[Vec<u64>], e: &Elimination) -> Vec<Vec<u64>> {
    dense
        .iter()
        .zip(e.independent())
        .filter(|(_, &b)| b)
        .map(|(r, _)| r.clone())
        .collect()
}

fn to_dense(dim: usize, n: usize, rows: &[SparseRow]) -> Vec<Vec<u64>> {
    rows.iter()
        .map(|row| {
            let mut d = vec![0u64; n * dim];
            for (j, &u) in row.verts.iter().enumerate() {
                d[u as usize * dim..(u as usize + 1) * dim]
                    .copy_from_slice(&row.vals[j * dim..(j + 1) * dim]);
            }
            d
        })
        .collect()
}

fn random_rows(dim: usize, n: usize, m: usize, max_blocks: usize, seed: u64) -> Vec<SparseRow> {
    use rand::RngExt;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..m)
        .map(|_| {
            let nb = rng.random_range(1..=max_blocks.min(n));
            let mut verts: Vec<u32> = (0..nb).map(|_| rng.random_range(0..n as u32)).collect();
            verts.sort();
            verts.dedup();
            let vals = (0..verts.len() * dim)
                .map(|_| {
                    if rng.random_range(0..4) == 0 {
                        0
                    } else {
                        random_element(&mut rng)
                    }
                })
                .collect();
            SparseRow { verts, vals }
        })
        .collect()
}

/// Sparse only, dense from the start, and a switch part-way; the dense ones also
/// with their trailing updates split over 3 and 2 threads on every panel.
pub(crate) const POLICIES: [DenseSwitch; 5] = [
    DenseSwitch::NEVER,
    DenseSwitch {
        min_rows: 0,
        fill: 0.0,
        threads: 0,
    },
    DenseSwitch {
        min_rows: 6,
        fill: 0.3,
        threads: 0,
    },
    DenseSwitch {
        min_rows: 0,
        fill: 0.0,
        threads: 3,
    },
    DenseSwitch {
        min_rows: 6,
        fill: 0.3,
        threads: 2,
    },
];

fn opts(
    record: bool,
    priority: Option<Vec<u32>>,
    dense: DenseSwitch,
) -> EliminationOptions<'static> {
    EliminationOptions {
        record,
        priority,
        dense: Some(dense),
        stop: None,
    }
}

/// `rows` eliminated with the pivot priorities `priority`, not recorded.
fn with_priority(
    dim: usize,
    n: usize,
    rows: &[SparseRow],
    priority: &[u32],
    policy: DenseSwitch,
) -> Elimination {
    let options = opts(false, Some(priority.to_vec()), policy);
    Elimination::new(dim, n, rows.to_vec(), options).unwrap()
}

#[test]
fn rank_matches_dense_reference_and_basis_is_independent() {
    for seed in 0..80 {
        let dim = 1 + (seed as usize % 3);
        let n = 3 + (seed as usize % 7) + if seed >= 60 { 20 } else { 0 };
        let m = 2 + (seed as usize * 7) % 25 + if seed >= 60 { 40 } else { 0 };
        let rows = random_rows(dim, n, m, 3, seed);
        let dense = to_dense(dim, n, &rows);
        let want = dense_rank(dense.clone());
        for policy in POLICIES {
            let e = Elimination::new(dim, n, rows.clone(), opts(false, None, policy)).unwrap();
            assert_eq!(e.rank(), want, "seed {seed} {policy:?}");
            let basis = independent_rows(&dense, &e);
            assert_eq!(basis.len(), e.rank());
            assert_eq!(dense_rank(basis), e.rank());
        }
    }
}

#[test]
fn priority_rows_give_a_basis_of_their_class() {
    for seed in 0..40 {
        let dim = 2 + (seed as usize % 2);
        let n = 4 + (seed as usize % 5);
        let rows = random_rows(dim, n, 3 * n, 2, 100 + seed);
        let class: Vec<u32> = (0..rows.len()).map(|i| (i % 3 == 0) as u32).collect();
        let dense = to_dense(dim, n, &rows);
        let class0: Vec<Vec<u64>> = dense
            .iter()
            .zip(&class)
            .filter(|(_, &c)| c == 0)
            .map(|(r, _)| r.clone())
            .collect();
        let want0 = dense_rank(class0);
        let want = dense_rank(dense);
        for policy in POLICIES {
            let e = with_priority(dim, n, &rows, &class, policy);
            let piv0 = (0..rows.len())
                .filter(|&r| class[r] == 0 && e.independent()[r])
                .count();
            assert_eq!(piv0, want0, "seed {seed} {policy:?}");
            assert_eq!(e.rank(), want, "seed {seed} {policy:?}");
        }
    }
}

#[test]
fn total_order_priority_gives_the_lexicographically_first_basis() {
    // The default (shortest-row) pivoting must differ from the greedy somewhere, or
    // this test would not tell the two apart.
    let mut differs = 0;
    for seed in 0..60u64 {
        let dim = 1 + (seed as usize % 3);
        let n = 3 + (seed as usize % 6) + if seed >= 45 { 25 } else { 0 };
        let m = 2 * n * dim;
        let rows = random_rows(dim, n, m, 3, 500 + seed);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut order: Vec<u32> = (0..m as u32).collect();
        order.shuffle(&mut rng);
        // rank_of[r]: position of row r in the order.
        let mut rank_of = vec![0u32; m];
        for (pos, &r) in order.iter().enumerate() {
            rank_of[r as usize] = pos as u32;
        }
        let dense = to_dense(dim, n, &rows);
        let mut want = vec![false; m];
        let mut prefix: Vec<Vec<u64>> = Vec::new();
        let mut rank = 0;
        for &r in &order {
            prefix.push(dense[r as usize].clone());
            let next = dense_rank(prefix.clone());
            want[r as usize] = next > rank;
            rank = next;
        }
        let plain = Elimination::new(dim, n, rows.clone(), opts(false, None, POLICIES[0])).unwrap();
        differs += (plain.independent() != &want[..]) as usize;
        for policy in POLICIES {
            let e = with_priority(dim, n, &rows, &rank_of, policy);
            assert_eq!(e.independent(), &want[..], "seed {seed} {policy:?}");
        }
    }
    assert!(differs > 10, "{differs}");
}

/// Rigidity matrices as the check builds them (`generic::rigidity_row` at random
/// coordinates) of random Henneberg formations: uniform (random vehicles, the fill-in
/// worst case: these end on a dense block) and geometric, each as built (isostatic),
/// over-braced (random extra links, repeated ones included: dependent rows),
/// flexible and over-braced (links removed, others added), and with every vehicle in
/// the plane z = 0 (special positions: many dependent rows inside the dense block).
/// Every policy and thread count gives the rank of plain Gaussian elimination, its
/// independent rows are a basis, and threads do not change which rows those are.
#[test]
fn rigidity_matrices_match_the_dense_reference_on_every_family() {
    use crate::generic::rigidity_row;
    use crate::henneberg::random_henneberg;
    use rand::RngExt;
    let mut default_dense = 0;
    for seed in 0..3u64 {
        for (dim, n) in [(3usize, 90usize), (2, 80)] {
            for geometric in [false, true] {
                let built =
                    random_henneberg(n, dim, 0.3, geometric, seed, &Interrupt::never()).unwrap();
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                let mut extra = |k: usize| -> Vec<(u32, u32)> {
                    (0..k)
                        .map(|_| {
                            let a = rng.random_range(0..n as u32 - 1);
                            (a, rng.random_range(a + 1..n as u32))
                        })
                        .collect()
                };
                let braced = [built.edges.clone(), extra(n / 4)].concat();
                let flexible = [built.edges[n / 8..].to_vec(), extra(n / 16)].concat();
                let coords = field::random_coords(n, dim, seed + 11);
                let mut flat = coords.clone();
                flat.iter_mut()
                    .skip(dim - 1)
                    .step_by(dim)
                    .for_each(|z| *z = 0);
                for (edges, xy) in [
                    (&built.edges, &coords),
                    (&braced, &coords),
                    (&flexible, &coords),
                    (&braced, &flat),
                ] {
                    let rows: Vec<SparseRow> = edges
                        .iter()
                        .map(|&(a, b)| rigidity_row(dim, xy, a, b))
                        .collect();
                    let dense = to_dense(dim, n, &rows);
                    let want = dense_rank(dense.clone());
                    let mut bases: Vec<Vec<bool>> = Vec::new();
                    for (p, policy) in [DenseSwitch::DEFAULT].iter().chain(&POLICIES).enumerate() {
                        let e = Elimination::new(dim, n, rows.clone(), opts(false, None, *policy))
                            .unwrap();
                        let case = format!("seed {seed} dim {dim} {policy:?}");
                        assert_eq!(e.rank(), want, "{case}");
                        if p == 0 || p == 4 {
                            let basis = independent_rows(&dense, &e);
                            assert_eq!(dense_rank(basis), want, "{case}");
                        }
                        if p == 0 && !geometric && dim == 3 {
                            default_dense += e.dense_block().is_some() as usize;
                        }
                        bases.push(e.independent().to_vec());
                    }
                    // POLICIES[3] and [4] are [1] and [2] with threads.
                    assert_eq!(bases[2], bases[4]);
                    assert_eq!(bases[3], bases[5]);
                }
            }
        }
    }
    // The default switch goes dense on the over-braced uniform formations in 3D (both
    // positions; at this size not on the sparser two), so its dense finish is checked
    // too; the forced policies always end dense.
    assert_eq!(default_dense, 3 * 2);
}

fn row_times(dim: usize, row: &SparseRow, x: &[u64]) -> u64 {
    let mut s = 0;
    for (j, &u) in row.verts.iter().enumerate() {
        for k in 0..dim {
            s = field::add(
                s,
                field::mul(row.vals[j * dim + k], x[u as usize * dim + k]),
            );
        }
    }
    s
}

#[test]
fn solve_square_pinned_system() {
    for seed in 0..20u64 {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (dim, n) = (2 + seed as usize % 2, 6 + seed as usize);
        let pinned = [(0u32, 0u32), (3, 1)];
        let free = n * dim - pinned.len();
        let mut rows = random_rows(dim, n, free, 3, 77 + seed);
        // A random entry in a distinct free column of each row makes the system
        // nonsingular with high probability.
        let mut cols: Vec<usize> = (0..n * dim)
            .filter(|&c| c != 0 && c != 3 * dim + 1)
            .collect();
        cols.shuffle(&mut rng);
        for (row, &col) in rows.iter_mut().zip(&cols) {
            let (u, k) = ((col / dim) as u32, col % dim);
            match row.verts.binary_search(&u) {
                Ok(j) => row.vals[j * dim + k] = random_nonzero(&mut rng),
                Err(j) => {
                    row.verts.insert(j, u);
                    let mut block = vec![0; dim];
                    block[k] = random_nonzero(&mut rng);
                    row.vals.splice(j * dim..j * dim, block);
                }
            }
        }
        let b: Vec<u64> = (0..free).map(|_| random_element(&mut rng)).collect();
        let mut pinned_rows = rows.clone();
        for row in pinned_rows.iter_mut() {
            for (j, &u) in row.verts.iter().enumerate() {
                for (pv, pk) in pinned {
                    if u == pv {
                        row.vals[j * dim + pk as usize] = 0;
                    }
                }
            }
        }
        let mut sols = Vec::new();
        for policy in POLICIES {
            let Ok(e) = factor_square_with(dim, n, rows.clone(), &pinned, Some(policy)) else {
                // Singular by bad luck: the reference must agree.
                assert!(
                    dense_rank(to_dense(dim, n, &pinned_rows)) < free,
                    "seed {seed}"
                );
                continue;
            };
            let x = e.solve(&b).unwrap();
            assert_eq!(x[0], 0);
            assert_eq!(x[3 * dim + 1], 0);
            for (row, &bi) in pinned_rows.iter().zip(&b) {
                assert_eq!(row_times(dim, row, &x), bi, "seed {seed} {policy:?}");
            }
            sols.push(x);
        }
        // The solution is unique.
        assert!(sols.windows(2).all(|w| w[0] == w[1]));
        // Not square / singular are errors, not panics.
        assert!(factor_square(dim, n, rows[..free - 1].to_vec(), &pinned).is_err());
        let mut sing = rows.clone();
        sing[free - 1] = sing[free - 2].clone();
        assert!(factor_square(dim, n, sing, &pinned).is_err());
    }
}

#[test]
fn solve_on_pivot_rows_of_a_rank_deficient_system() {
    for seed in 0..20u64 {
        let (dim, n) = (2usize, 12usize);
        let rows = random_rows(dim, n, 30, 3, 900 + seed);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let b: Vec<u64> = (0..rows.len()).map(|_| random_element(&mut rng)).collect();
        for policy in POLICIES {
            let e = Elimination::new(dim, n, rows.clone(), opts(true, None, policy)).unwrap();
            let x = e.solve(&b).unwrap();
            let piv_cols = e.pivot_columns();
            for (c, &xc) in x.iter().enumerate() {
                assert!(piv_cols[c] || xc == 0);
            }
            for (r, row) in rows.iter().enumerate() {
                if e.independent()[r] {
                    assert_eq!(row_times(dim, row, &x), b[r], "seed {seed} {policy:?}");
                }
            }
        }
    }
}

#[test]
fn left_null_witness_is_a_left_null_vector() {
    for seed in 0..30 {
        let dim = 2;
        let n = 5 + seed as usize % 10;
        let rows = random_rows(dim, n, 3 * n, 2, 300 + seed);
        let dense = to_dense(dim, n, &rows);
        for policy in POLICIES {
            let e = Elimination::new(dim, n, rows.clone(), opts(true, None, policy)).unwrap();
            let y = e.left_null_witness(seed).unwrap();
            for c in 0..n * dim {
                let mut s = 0;
                for (r, row) in dense.iter().enumerate() {
                    s = field::add(s, field::mul(y[r], row[c]));
                }
                assert_eq!(s, 0);
            }
            let nonzero = y.iter().filter(|&&x| x != 0).count();
            assert_eq!(nonzero > 0, e.rank() < rows.len());
        }
    }
}

#[test]
fn bad_rows_are_errors() {
    let bad =
        |rows: Vec<SparseRow>| Elimination::new(2, 3, rows, EliminationOptions::default()).is_err();
    assert!(bad(vec![SparseRow {
        verts: vec![0, 5],
        vals: vec![1; 4]
    }]));
    assert!(bad(vec![SparseRow {
        verts: vec![1, 0],
        vals: vec![1; 4]
    }]));
    assert!(bad(vec![SparseRow {
        verts: vec![0],
        vals: vec![1; 3]
    }]));
    assert!(bad(vec![SparseRow {
        verts: vec![0],
        vals: vec![P, 1]
    }]));
    let e = Elimination::new(
        2,
        3,
        vec![SparseRow {
            verts: vec![0],
            vals: vec![1, 1],
        }],
        EliminationOptions::default(),
    )
    .unwrap();
    assert!(e.solve(&[1]).is_err());
    assert!(e.left_null_witness(1).is_err());
}
