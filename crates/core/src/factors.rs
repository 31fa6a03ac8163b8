//! The recorded factors of an [`Elimination`] laid out flat, for repeated solves.
//!
//! An elimination keeps U as one heap row per pivot and its operations as a list of
//! structs, which suits building them. A solve walks all of them once, and with rows
//! scattered over the heap that took 8 ms for a 3D formation of 10^4 vertices (30,000
//! operations, 90,000 blocks of U). Here the operations and U's entries are contiguous
//! arrays over pivot positions, U by column so that back substitution skips the
//! columns where the solution is zero; a unit right-hand side (the motion of one link)
//! then solves in 0.5-2 ms at that size.

use crate::elimination::Elimination;
use crate::error::{CoreError, Result};
use crate::field;
use crate::memory::{filled, with_capacity};

/// `x = R_P^{-1} e_r` (unit right-hand sides) for the pivot rows `P` of a recorded
/// elimination, as [`Elimination::solve`] computes it.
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
    /// U's entries above pivot `j`, by column (at earlier pivot positions):
    /// `rows[start[j]..start[j + 1]]`, `vals[..]`. By column, back substitution skips
    /// the columns where x is zero, and the motion of one link is zero on much of the
    /// formation (the vertices whose position does not depend on that link).
    start: Vec<usize>,
    rows: Vec<u32>,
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
            start: Vec::new(),
            rows: Vec::new(),
            vals: Vec::new(),
            is_pivot_col: col_pos.iter().map(|&p| p != u32::MAX).collect(),
            row_pos,
        };
        for (t, s, f) in ops {
            out.op_target.push(out.row_pos[t as usize]);
            out.op_source.push(out.row_pos[s as usize]);
            out.op_factor.push(f);
        }
        // U by rows, then transposed by a counting sort.
        let mut entries: Vec<(u32, u32, u64)> = Vec::new();
        for (i, &(_, col, inv, u)) in pivots.iter().enumerate() {
            for (j, &vertex) in u.verts.iter().enumerate() {
                for (k, &a) in u.vals[j * dim..(j + 1) * dim].iter().enumerate() {
                    let c = vertex as usize * dim + k;
                    // Pinned columns (no pivot) hold zeros of x: their entries drop out.
                    if a != 0 && c != col as usize && col_pos[c] != u32::MAX {
                        entries.push((col_pos[c], i as u32, a));
                    }
                }
            }
            out.pivot_col.push(col);
            out.pivot_inv.push(inv);
        }
        out.start = filled(rank + 1, 0usize)?;
        for &(c, _, _) in &entries {
            out.start[c as usize + 1] += 1;
        }
        for j in 0..rank {
            out.start[j + 1] += out.start[j];
        }
        out.rows = filled(entries.len(), 0u32)?;
        out.vals = filled(entries.len(), 0u64)?;
        let mut next = out.start.clone();
        for (c, r, a) in entries {
            let at = &mut next[c as usize];
            out.rows[*at] = r;
            out.vals[*at] = a;
            *at += 1;
        }
        Ok(out)
    }

    pub fn n_cols(&self) -> usize {
        self.n_cols
    }

    /// Stored operations and entries of U: the work of one solve.
    pub fn size(&self) -> usize {
        self.op_target.len() + self.rows.len()
    }

    /// Does column `c` hold a pivot (an unknown of the square system)?
    pub fn is_pivot_col(&self, c: usize) -> bool {
        self.is_pivot_col.get(c).copied().unwrap_or(false)
    }

    /// Solves with the unit right-hand side of `row`.
    pub fn solve_unit(&self, row: usize) -> Result<Vec<u64>> {
        let pos = self
            .row_pos
            .get(row)
            .ok_or_else(|| CoreError::Invalid(format!("row {row} of {}", self.n_rows)))?;
        let mut b = filled(self.n_rows, 0u64)?;
        b[*pos as usize] = 1;
        self.solve_positions(&mut b)
    }

    /// [`solve_unit`](Self::solve_unit) for each of `rows`. (Two threads, one solve
    /// each, were measured slower on 2 cores at 3,000 and 10^4 vertices in 3D: a solve
    /// of 0.5-2 ms does not pay for starting them.)
    pub fn solve_units(&self, rows: &[usize]) -> Result<Vec<Vec<u64>>> {
        rows.iter().map(|&r| self.solve_unit(r)).collect()
    }

    /// The solution for the right-hand side `b` by position (overwritten: the forward
    /// pass, then x in place), over the input columns.
    fn solve_positions(&self, b: &mut [u64]) -> Result<Vec<u64>> {
        for ((&t, &s), &f) in self
            .op_target
            .iter()
            .zip(&self.op_source)
            .zip(&self.op_factor)
        {
            let bs = b[s as usize];
            if bs != 0 {
                let bt = &mut b[t as usize];
                *bt = field::sub_mul(*bt, f, bs);
            }
        }
        for j in (0..self.pivot_col.len()).rev() {
            if b[j] == 0 {
                continue;
            }
            let xj = field::mul(b[j], self.pivot_inv[j]);
            b[j] = xj;
            let (lo, hi) = (self.start[j], self.start[j + 1]);
            for (&i, &a) in self.rows[lo..hi].iter().zip(&self.vals[lo..hi]) {
                let bi = &mut b[i as usize];
                *bi = field::sub_mul(*bi, a, xj);
            }
        }
        let mut out = filled(self.n_cols, 0u64)?;
        for (&xi, &c) in b.iter().zip(&self.pivot_col) {
            out[c as usize] = xi;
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
                assert_eq!(flat.solve_unit(r).unwrap(), elim.solve(&rhs).unwrap());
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
        assert!(flat.solve_unit(2).is_err());
        assert!(flat.solve_units(&[0, 5]).is_err());
    }
}
