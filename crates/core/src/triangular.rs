//! Sparse triangular factors and their solves with a block of right-hand sides: the
//! inner loop of inverse iteration on a framework's rigidity matrix, whose LU is
//! computed elsewhere. A block of `k` vectors is stored row-major (`x[i * k + c]`), so a
//! solve reads each entry of a factor once for the whole block (a column-at-a-time
//! solve reads the factor `k` times, and that memory traffic is its cost).

use crate::error::{CoreError, Result};

/// A triangular matrix as its strictly triangular part, column by column (compressed
/// sparse columns), and its diagonal.
#[derive(Debug, Clone)]
pub struct Triangular {
    lower: bool,
    indptr: Vec<usize>,
    indices: Vec<u32>,
    values: Vec<f64>,
    diagonal: Vec<f64>,
}

/// Columns of a block solved together: `[f64; LANES]` rows, one vector operation each.
const LANES: usize = 4;
type Lanes = [f64; LANES];

impl Triangular {
    /// The `n x n` factor with columns `indptr[j]..indptr[j + 1]` of `indices` /
    /// `values`, the diagonal among them (with `unit`, a diagonal of ones whatever is
    /// stored); refused if an entry is on the wrong side of the diagonal or a diagonal
    /// entry is missing or zero.
    pub fn from_csc(
        lower: bool,
        unit: bool,
        indptr: &[usize],
        indices: &[u32],
        values: &[f64],
    ) -> Result<Self> {
        let invalid = |what: &str| Err(CoreError::Invalid(format!("triangular factor: {what}")));
        let n = indptr.len().saturating_sub(1);
        if indptr.is_empty()
            || indptr[0] != 0
            || indptr[n] != indices.len()
            || values.len() != indices.len()
        {
            return invalid("column pointers, row indices and values do not match");
        }
        let mut out = Self {
            lower,
            indptr: Vec::with_capacity(n + 1),
            indices: Vec::with_capacity(indices.len()),
            values: Vec::with_capacity(indices.len()),
            diagonal: vec![if unit { 1.0 } else { 0.0 }; n],
        };
        out.indptr.push(0);
        for j in 0..n {
            if indptr[j] > indptr[j + 1] {
                return invalid("column pointers must not decrease");
            }
            for p in indptr[j]..indptr[j + 1] {
                let i = indices[p] as usize;
                if i == j {
                    if !unit {
                        out.diagonal[j] = values[p];
                    }
                } else if (i > j) == lower && i < n {
                    out.indices.push(indices[p]);
                    out.values.push(values[p]);
                } else {
                    return invalid("an entry is on the wrong side of the diagonal");
                }
            }
            out.indptr.push(out.indices.len());
        }
        if out.diagonal.contains(&0.0) {
            return invalid("a diagonal entry is missing or zero (singular)");
        }
        Ok(out)
    }

    /// Number of rows (and columns).
    pub fn order(&self) -> usize {
        self.diagonal.len()
    }

    fn column(&self, j: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let span = self.indptr[j]..self.indptr[j + 1];
        self.indices[span.clone()]
            .iter()
            .zip(&self.values[span])
            .map(|(&i, &v)| (i as usize, v))
    }

    /// The sweep order of a solve: forward for `L` and `U^T`, backward for `U` and `L^T`.
    fn columns(&self, forward: bool) -> Box<dyn Iterator<Item = usize>> {
        if forward {
            Box::new(0..self.order())
        } else {
            Box::new((0..self.order()).rev())
        }
    }

    /// Column sweep: each solved row is subtracted from the rows it reaches.
    fn solve_lanes(&self, x: &mut [Lanes]) {
        for j in self.columns(self.lower) {
            let d = self.diagonal[j];
            let xj = x[j].map(|v| v / d);
            x[j] = xj;
            for (i, v) in self.column(j) {
                let xi = &mut x[i];
                for c in 0..LANES {
                    xi[c] -= v * xj[c];
                }
            }
        }
    }

    /// Row sweep of the transpose: a column of `A` is a row of `A^T`.
    fn solve_transposed_lanes(&self, x: &mut [Lanes]) {
        for j in self.columns(!self.lower) {
            let mut s = x[j];
            for (i, v) in self.column(j) {
                let xi = x[i];
                for c in 0..LANES {
                    s[c] -= v * xi[c];
                }
            }
            let d = self.diagonal[j];
            x[j] = s.map(|v| v / d);
        }
    }

    /// `x <- A^-1 x` (or `A^-T x`) for a row-major block of `k` vectors, `LANES`
    /// columns at a time.
    fn by_lanes(&self, x: &mut [f64], k: usize, transposed: bool) -> Result<()> {
        let n = self.order();
        if x.len() != n * k {
            return Err(CoreError::Invalid(format!(
                "a block of {k} vectors of {n} entries has {} entries, not {}",
                n * k,
                x.len()
            )));
        }
        let mut lanes = vec![[0.0; LANES]; n];
        for first in (0..k).step_by(LANES) {
            let width = LANES.min(k - first);
            for (i, row) in lanes.iter_mut().enumerate() {
                row[..width].copy_from_slice(&x[i * k + first..i * k + first + width]);
            }
            if transposed {
                self.solve_transposed_lanes(&mut lanes);
            } else {
                self.solve_lanes(&mut lanes);
            }
            for (i, row) in lanes.iter().enumerate() {
                x[i * k + first..i * k + first + width].copy_from_slice(&row[..width]);
            }
        }
        Ok(())
    }

    /// `x <- A^-1 x` for a row-major block of `k` vectors (`x[i * k + c]`).
    pub fn solve(&self, x: &mut [f64], k: usize) -> Result<()> {
        self.by_lanes(x, k, false)
    }

    /// `x <- A^-T x` for a row-major block of `k` vectors.
    pub fn solve_transposed(&self, x: &mut [f64], k: usize) -> Result<()> {
        self.by_lanes(x, k, true)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // L = [[2, 0, 0], [1, 1, 0], [0, 3, 4]] and its transpose U = L^T.
    fn lower() -> Triangular {
        let values = [2.0, 1.0, 1.0, 3.0, 4.0];
        Triangular::from_csc(true, false, &[0, 2, 4, 5], &[0, 1, 1, 2, 2], &values).unwrap()
    }

    fn upper() -> Triangular {
        let values = [2.0, 1.0, 1.0, 3.0, 4.0];
        Triangular::from_csc(false, false, &[0, 1, 3, 5], &[0, 0, 1, 1, 2], &values).unwrap()
    }

    fn dense_lower() -> [[f64; 3]; 3] {
        [[2.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 3.0, 4.0]]
    }

    fn times(a: &[[f64; 3]; 3], transposed: bool, x: &[f64], k: usize) -> Vec<f64> {
        let mut out = vec![0.0; 3 * k];
        for i in 0..3 {
            for j in 0..3 {
                let aij = if transposed { a[j][i] } else { a[i][j] };
                for c in 0..k {
                    out[i * k + c] += aij * x[j * k + c];
                }
            }
        }
        out
    }

    fn close(a: &[f64], b: &[f64]) -> bool {
        a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12)
    }

    #[test]
    fn every_solve_inverts_its_product() {
        let b = [1.0, -2.0, 0.5, 3.0, 4.0, -1.0];
        let l = dense_lower();
        for (factor, transposed_matrix) in [(lower(), false), (upper(), true)] {
            let mut x = b.to_vec();
            factor.solve(&mut x, 2).unwrap();
            assert!(close(&times(&l, transposed_matrix, &x, 2), &b));
            let mut y = b.to_vec();
            factor.solve_transposed(&mut y, 2).unwrap();
            assert!(close(&times(&l, !transposed_matrix, &y, 2), &b));
        }
    }

    #[test]
    fn blocks_wider_than_the_lanes_and_unit_diagonals() {
        // Six vectors: a group of four and one of two.
        let b: Vec<f64> = (0..18).map(|v| f64::from(v) - 7.5).collect();
        let mut x = b.clone();
        lower().solve(&mut x, 6).unwrap();
        assert!(close(&times(&dense_lower(), false, &x, 6), &b));
        // A unit factor ignores its stored diagonal.
        let unit =
            Triangular::from_csc(true, true, &[0, 2, 3, 3], &[0, 1, 2], &[9.0, 1.0, 3.0]).unwrap();
        let mut y = vec![1.0, 1.0, 1.0];
        unit.solve(&mut y, 1).unwrap();
        assert!(close(&y, &[1.0, 0.0, 1.0]));
    }

    #[test]
    fn malformed_factors_and_blocks_are_refused() {
        let one = [1.0, 1.0, 1.0];
        // Wrong side of the diagonal, a missing diagonal, mismatched lengths, decreasing pointers.
        assert!(Triangular::from_csc(true, false, &[0, 1, 3, 3], &[0, 0, 1], &one).is_err());
        assert!(Triangular::from_csc(false, false, &[0, 1, 2, 2], &[0, 1], &one[..2]).is_err());
        assert!(Triangular::from_csc(true, true, &[0, 1, 1], &[1], &one).is_err());
        assert!(Triangular::from_csc(true, true, &[0, 2, 1, 2], &[0, 1], &one[..2]).is_err());
        assert!(Triangular::from_csc(true, true, &[0, 1, 1, 5], &[0], &one[..1]).is_err());
        assert!(lower().solve(&mut [1.0; 5], 2).is_err());
    }
}
