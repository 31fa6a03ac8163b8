//! The recorded factors of an [`Elimination`] laid out flat, for repeated solves.
//!
//! An elimination keeps U as one heap row per pivot and its operations as a list of
//! structs, which suits building them. A solve walks all of them once, and with rows
//! scattered over the heap it is bound by cache misses: 8 ms for a 3D formation of
//! 10^4 vertices (30,000 operations, 90,000 blocks of U). Here the operations and U's
//! entries are contiguous arrays in the order a solve reads them, zero entries and the
//! pivot itself left out.

use crate::elimination::Elimination;
use crate::error::{CoreError, Result};
use crate::field;
use crate::memory::{filled, with_capacity};

/// Right-hand sides solved together.
const LANES: usize = 4;

/// `x = R_P^{-1} b` for the pivot rows `P` of a recorded elimination, as
/// [`Elimination::solve`] computes it.
///
/// Rows and columns are renumbered by pivot position (the pivot rows first, in
/// elimination order, then the dependent rows), so a solve sweeps its vectors in order
/// instead of jumping across the slots.
#[derive(Clone, Debug)]
pub struct Factors {
    n_rows: usize,
    n_cols: usize,
    /// Position of each input row.
    row_pos: Vec<u32>,
    /// The row operations on positions: `b[target] -= factor * b[source]`.
    op_target: Vec<u32>,
    op_source: Vec<u32>,
    op_factor: Vec<u64>,
    /// Per pivot position: its column and the inverse of its entry.
    pivot_col: Vec<u32>,
    pivot_inv: Vec<u64>,
    /// U's entries right of pivot `i`, at later pivot positions:
    /// `cols[start[i]..start[i + 1]]`, `vals[..]`.
    start: Vec<usize>,
    cols: Vec<u32>,
    vals: Vec<u64>,
    is_pivot_col: Vec<bool>,
}

impl Factors {
    /// The factors of `elim`, which must have recorded its operations.
    pub fn new(elim: &Elimination) -> Result<Self> {
        let (ops, pivots) = elim.recorded_parts()?;
        let (dim, rank, n_rows, n_cols) = (elim.dim(), elim.rank(), elim.n_rows(), elim.n_cols());
        let pivots: Vec<_> = pivots.collect();
        let mut row_pos = filled(n_rows, u32::MAX)?;
        let mut col_pos = filled(n_cols, u32::MAX)?;
        for (i, &(row, col, _, _)) in pivots.iter().enumerate() {
            row_pos[row as usize] = i as u32;
            col_pos[col as usize] = i as u32;
        }
        let dependent = row_pos.iter_mut().filter(|p| **p == u32::MAX);
        for (next, p) in (rank as u32..).zip(dependent) {
            *p = next;
        }
        let mut out = Factors {
            n_rows,
            n_cols,
            op_target: Vec::new(),
            op_source: Vec::new(),
            op_factor: Vec::new(),
            pivot_col: with_capacity(rank)?,
            pivot_inv: with_capacity(rank)?,
            start: with_capacity(rank + 1)?,
            cols: Vec::new(),
            vals: Vec::new(),
            is_pivot_col: col_pos.iter().map(|&p| p != u32::MAX).collect(),
            row_pos,
        };
        for (t, s, f) in ops {
            out.op_target.push(out.row_pos[t as usize]);
            out.op_source.push(out.row_pos[s as usize]);
            out.op_factor.push(f);
        }
        out.start.push(0);
        for (_, col, inv, u) in pivots {
            for (j, &vertex) in u.verts.iter().enumerate() {
                for (k, &a) in u.vals[j * dim..(j + 1) * dim].iter().enumerate() {
                    let c = vertex as usize * dim + k;
                    // Pinned columns (no pivot) hold zeros of x: their entries drop out.
                    if a != 0 && c != col as usize && col_pos[c] != u32::MAX {
                        out.cols.push(col_pos[c]);
                        out.vals.push(a);
                    }
                }
            }
            out.pivot_col.push(col);
            out.pivot_inv.push(inv);
            out.start.push(out.cols.len());
        }
        Ok(out)
    }

    pub fn n_rows(&self) -> usize {
        self.n_rows
    }

    pub fn n_cols(&self) -> usize {
        self.n_cols
    }

    /// Stored operations and entries of U: the work of one solve.
    pub fn size(&self) -> usize {
        self.op_target.len() + self.cols.len()
    }

    /// Does column `c` hold a pivot (an unknown of the square system)?
    pub fn is_pivot_col(&self, c: usize) -> bool {
        self.is_pivot_col.get(c).copied().unwrap_or(false)
    }

    /// Solves with right-hand side `b` (one entry per row); entries at dependent rows
    /// are ignored.
    pub fn solve(&self, b: &[u64]) -> Result<Vec<u64>> {
        if b.len() != self.n_rows {
            return Err(CoreError::Invalid(format!(
                "right-hand side has {} entries for {} rows",
                b.len(),
                self.n_rows
            )));
        }
        let mut lanes = filled(self.n_rows, [0u64; LANES])?;
        for (&x, &p) in b.iter().zip(&self.row_pos) {
            lanes[p as usize][0] = field::reduce(x);
        }
        Ok(self.solve_lanes(&mut lanes, 1)?.pop().unwrap_or_default())
    }

    /// Solves with the unit right-hand side of `row`.
    pub fn solve_unit(&self, row: usize) -> Result<Vec<u64>> {
        Ok(self.solve_units(&[row])?.pop().unwrap_or_default())
    }

    /// Solves with the unit right-hand sides of `rows`, four per pass over the factors
    /// (which are read from memory once for the four).
    pub fn solve_units(&self, rows: &[usize]) -> Result<Vec<Vec<u64>>> {
        if let Some(&r) = rows.iter().find(|&&r| r >= self.n_rows) {
            return Err(CoreError::Invalid(format!("row {r} of {}", self.n_rows)));
        }
        let mut out = with_capacity(rows.len())?;
        for chunk in rows.chunks(LANES) {
            let mut b = filled(self.n_rows, [0u64; LANES])?;
            for (l, &r) in chunk.iter().enumerate() {
                b[self.row_pos[r] as usize][l] = 1;
            }
            out.extend(self.solve_lanes(&mut b, chunk.len())?);
        }
        Ok(out)
    }

    /// The first `used` lanes of the solution for right-hand sides `b` (by position,
    /// overwritten), each over the input columns.
    fn solve_lanes(&self, b: &mut [[u64; LANES]], used: usize) -> Result<Vec<Vec<u64>>> {
        for ((&t, &s), &f) in self
            .op_target
            .iter()
            .zip(&self.op_source)
            .zip(&self.op_factor)
        {
            let bs = b[s as usize];
            if bs != [0; LANES] {
                let bt = &mut b[t as usize];
                for l in 0..LANES {
                    bt[l] = field::sub_mul(bt[l], f, bs[l]);
                }
            }
        }
        let rank = self.pivot_col.len();
        let mut x = filled(rank, [0u64; LANES])?;
        for i in (0..rank).rev() {
            let (lo, hi) = (self.start[i], self.start[i + 1]);
            let mut acc = [0u128; LANES];
            // Below 2^122 each, 63 products and a reduced value fit in a u128.
            for (cols, vals) in self.cols[lo..hi]
                .chunks(63)
                .zip(self.vals[lo..hi].chunks(63))
            {
                for (&c, &a) in cols.iter().zip(vals) {
                    let xc = x[c as usize];
                    for l in 0..LANES {
                        acc[l] += (a as u128) * (xc[l] as u128);
                    }
                }
                for a in acc.iter_mut() {
                    *a = field::reduce_u128(*a) as u128;
                }
            }
            for l in 0..LANES {
                let s = field::sub(b[i][l], acc[l] as u64);
                x[i][l] = field::mul(s, self.pivot_inv[i]);
            }
        }
        let mut out = with_capacity(used)?;
        for l in 0..used {
            let mut col = filled(self.n_cols, 0u64)?;
            for (xi, &c) in x.iter().zip(&self.pivot_col) {
                col[c as usize] = xi[l];
            }
            out.push(col);
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::elimination::{EliminationOptions, SparseRow};
    use crate::field::random_coords;
    use crate::generic::rigidity_row;
    use crate::generic::testutil::henneberg;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn flat_solves_equal_the_elimination_s() {
        for (dim, n, seed) in [(3usize, 40usize, 1u64), (3, 200, 2), (4, 60, 3), (2, 80, 4)] {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let edges = henneberg(dim, n, 0.3, &mut rng);
            let coords = random_coords(n, dim, seed);
            let rows: Vec<SparseRow> = edges
                .iter()
                .map(|&(a, b)| rigidity_row(dim, &coords, a, b))
                .collect();
            let opts = EliminationOptions {
                record: true,
                ..Default::default()
            };
            let elim = Elimination::new(dim, n, rows, opts).unwrap();
            let flat = Factors::new(&elim).unwrap();
            let cols = elim.pivot_columns();
            for (c, &pivot) in cols.iter().enumerate() {
                assert_eq!(flat.is_pivot_col(c), pivot);
            }
            for r in [0, edges.len() / 2, edges.len() - 1] {
                let mut rhs = vec![0u64; edges.len()];
                rhs[r] = 1;
                rhs[(r + 7) % edges.len()] = 12345;
                let want = elim.solve(&rhs).unwrap();
                assert_eq!(flat.solve(&rhs).unwrap(), want);
            }
            let rows: Vec<usize> = (0..6).map(|i| (i * 5 + 3) % edges.len()).collect();
            for (x, &r) in flat.solve_units(&rows).unwrap().iter().zip(&rows) {
                let mut e = vec![0u64; edges.len()];
                e[r] = 1;
                assert_eq!(*x, elim.solve(&e).unwrap());
            }
        }
    }

    #[test]
    fn bad_sizes_are_errors() {
        let coords = random_coords(3, 2, 5);
        let rows = vec![
            rigidity_row(2, &coords, 0, 1),
            rigidity_row(2, &coords, 1, 2),
        ];
        let unrecorded = Elimination::new(2, 3, rows.clone(), Default::default()).unwrap();
        assert!(Factors::new(&unrecorded).is_err());
        let opts = EliminationOptions {
            record: true,
            ..Default::default()
        };
        let flat = Factors::new(&Elimination::new(2, 3, rows, opts).unwrap()).unwrap();
        assert!(flat.solve(&[0u64; 3]).is_err());
        assert!(flat.solve_unit(2).is_err());
        assert!(flat.solve_units(&[0, 5]).is_err());
    }
}
