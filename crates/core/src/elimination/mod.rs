//! Sparse Gaussian elimination over F_p (p = 2^61 - 1) for matrices whose rows are
//! sparse over vertex *blocks* of `dim` columns (rigidity matrices and the like).
//!
//! The order is a dynamic minimum degree on vertex blocks: the next vertex eliminated is
//! one touched by the fewest active rows (lazy heap, ties by slot). Eliminating a vertex
//! reduces its `dim` columns among the rows touching it: up to `dim` of them become pivot
//! rows (rows of U, leaving the active set), preferring the shortest, which limits fill
//! (or the lowest priority, see `EliminationOptions::priority`); the others are updated
//! by the pivots (their support becomes the union of the supports) and rows that become
//! zero are dependent. All of them take the same pivot rows, gathered once per vertex
//! into a dense panel over the union of their supports. Once the active rows are dense
//! enough over the remaining vertices (see `DenseSwitch`), the rest is reduced as a
//! dense matrix, in panels of columns whose trailing updates are split over the
//! machine's cores. Threads and the grouping of the arithmetic do not change any
//! result: the pivots, U and the recorded operations are the same elements of F_p.
//!
//! The row operations can be recorded, which gives
//! - `solve`: x with R_P x = b_P on the pivot rows P, x supported on the pivot columns
//!   (for a square nonsingular system after pinning columns this is R^{-1} b);
//! - `left_null_witness`: a random combination of the self-stresses (left null vectors),
//!   found by sweeping the operations backwards from random weights on the dependent
//!   rows.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::error::{CoreError, Result};
use crate::field::{self, P};
use crate::interrupt::Interrupt;
use crate::memory::filled;

mod dense;
mod sparse;
#[cfg(test)]
pub(crate) mod tests;

use sparse::Work;

/// A row sparse over vertex blocks: `verts` strictly increasing, `vals[j * dim + k]` is
/// the entry in column `verts[j] * dim + k`.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct SparseRow {
    pub verts: Vec<u32>,
    pub vals: Vec<u64>,
}

impl SparseRow {
    pub fn nnz_blocks(&self) -> usize {
        self.verts.len()
    }
}

/// One recorded row operation: `row[target] -= factor * row[source]`.
#[derive(Clone, Copy, Debug)]
struct Op {
    target: u32,
    source: u32,
    factor: u64,
}

/// A pivot: `row` is the row of U whose entry in column `col` is the pivot, `inv` its
/// inverse.
#[derive(Clone, Copy, Debug)]
struct Pivot {
    row: u32,
    col: u32,
    inv: u64,
}

/// Options of an elimination.
#[derive(Clone, Debug, Default)]
pub struct EliminationOptions<'a> {
    /// Record the row operations (needed by `solve` and `left_null_witness`).
    pub record: bool,
    /// Per-row pivot priority, lower first; equal priorities prefer the shorter row.
    /// In both phases the pivot of a column is the first, in (priority, length, index)
    /// order, of the rows not yet pivots that are non-zero there, so every row operation
    /// adds a multiple of an earlier row to a later one and the span of every prefix of
    /// that order is preserved. Hence:
    /// - classes (few values): the pivots of class 0 are a row basis of the class-0 rows,
    ///   extended by the higher classes to a basis of all rows;
    /// - a total order (distinct values): the pivot rows are exactly the
    ///   lexicographically first basis, {r : r not in the span of the rows before it}
    ///   (the matroid greedy), whatever the vertex order.
    pub priority: Option<Vec<u32>>,
    /// When to finish on a dense matrix; `None` for the default policy.
    pub dense: Option<DenseSwitch>,
    /// Asked per vertex eliminated (and per column and per panel of dense work); `None`
    /// never stops.
    pub stop: Option<&'a Interrupt<'a>>,
}

/// The switch from sparse to dense elimination: once at least `min_rows` rows are active
/// and they fill at least `fill` of the (active row, live vertex) pairs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DenseSwitch {
    pub min_rows: usize,
    pub fill: f64,
    /// Threads of the dense phase's trailing updates: 0 for the machine's cores, on
    /// panels with enough work to pay for starting them; k > 0 for k on every panel.
    /// The result does not depend on it.
    pub threads: usize,
}

impl DenseSwitch {
    /// Measured on random Henneberg formations (the worst case for fill): finishing
    /// densely from 20% fill about halves the time of carrying on with sparse merges,
    /// and geometric formations never get there.
    pub const DEFAULT: DenseSwitch = DenseSwitch {
        min_rows: 64,
        fill: 0.2,
        threads: 0,
    };
    pub const NEVER: DenseSwitch = DenseSwitch {
        min_rows: usize::MAX,
        fill: f64::INFINITY,
        threads: 0,
    };
}

/// The result of an elimination: rank, pivots and (optionally) the factorisation.
#[derive(Clone, Debug)]
pub struct Elimination {
    dim: usize,
    n_vertices: usize,
    n_rows: usize,
    /// Final contents: rows of U for pivot rows, empty for dependent rows.
    rows: Vec<SparseRow>,
    pivots: Vec<Pivot>,
    is_pivot: Vec<bool>,
    ops: Vec<Op>,
    recorded: bool,
    dense_block: Option<(usize, usize)>,
}

impl Elimination {
    /// Eliminates `rows` (each over vertex slots `< n_vertices`, `dim` columns per slot).
    pub fn new(
        dim: usize,
        n_vertices: usize,
        rows: Vec<SparseRow>,
        options: EliminationOptions,
    ) -> Result<Self> {
        check_sizes(dim, n_vertices, rows.len())?;
        let n_rows = rows.len();
        let class = match options.priority {
            Some(c) if c.len() != n_rows => {
                return Err(CoreError::Invalid(format!(
                    "priority has {} entries for {} rows",
                    c.len(),
                    n_rows
                )))
            }
            Some(c) => c,
            None => filled(n_rows, 0)?,
        };
        let mut rows = rows;
        for (r, row) in rows.iter_mut().enumerate() {
            validate_row(dim, n_vertices, r, row)?;
            drop_zero_blocks(dim, row);
        }
        let never = Interrupt::never();
        let stop = options.stop.unwrap_or(&never);
        let dense = options.dense.unwrap_or(DenseSwitch::DEFAULT);
        let mut w = Work::new(dim, n_vertices, rows, class, options.record, dense, stop)?;
        w.run()?;
        Ok(Elimination {
            dim,
            n_vertices,
            n_rows,
            rows: w.rows,
            pivots: w.pivots,
            is_pivot: w.is_pivot,
            ops: w.ops,
            recorded: options.record,
            dense_block: w.dense_block,
        })
    }

    pub fn dim(&self) -> usize {
        self.dim
    }

    pub fn n_rows(&self) -> usize {
        self.n_rows
    }

    pub fn n_cols(&self) -> usize {
        self.n_vertices * self.dim
    }

    pub fn rank(&self) -> usize {
        self.pivots.len()
    }

    /// Per input row: is it a pivot row. The pivot rows form a row basis.
    pub fn independent(&self) -> &[bool] {
        &self.is_pivot
    }

    /// Per column (`slot * dim + k`): does it hold a pivot.
    pub fn pivot_columns(&self) -> Vec<bool> {
        let mut out = vec![false; self.n_cols()];
        for p in &self.pivots {
            out[p.col as usize] = true;
        }
        out
    }

    /// Pivot rows in elimination order.
    pub fn pivot_rows(&self) -> impl Iterator<Item = usize> + '_ {
        self.pivots.iter().map(|p| p.row as usize)
    }

    /// Number of stored non-zero vertex blocks of U (a measure of fill).
    pub fn u_blocks(&self) -> usize {
        self.rows.iter().map(|r| r.verts.len()).sum()
    }

    /// Rows and columns of the dense matrix the elimination finished on (`None`: it
    /// stayed sparse).
    pub fn dense_block(&self) -> Option<(usize, usize)> {
        self.dense_block
    }

    pub fn n_ops(&self) -> usize {
        self.ops.len()
    }

    /// The recorded row operations in order, as (target, source, factor), and the pivots
    /// in elimination order, as (row, column, inverse, row of U): what
    /// [`Factors`](crate::factors::Factors) lays out flat.
    #[allow(clippy::type_complexity)]
    pub(crate) fn recorded_parts(
        &self,
    ) -> Result<(
        impl Iterator<Item = (u32, u32, u64)> + '_,
        impl Iterator<Item = (u32, u32, u64, &SparseRow)> + '_,
    )> {
        self.require_recorded()?;
        let ops = self.ops.iter().map(|o| (o.target, o.source, o.factor));
        let pivots = self
            .pivots
            .iter()
            .map(|p| (p.row, p.col, p.inv, &self.rows[p.row as usize]));
        Ok((ops, pivots))
    }

    fn require_recorded(&self) -> Result<()> {
        if self.recorded {
            Ok(())
        } else {
            Err(CoreError::Invalid(
                "the elimination was run without recording its row operations".into(),
            ))
        }
    }

    /// Solves R_P x = b_P where P are the pivot rows, with x zero outside the pivot
    /// columns; entries of `rhs` at dependent rows are ignored. For a square nonsingular
    /// system (after pinning the columns that are not pivots) this is the solution.
    pub fn solve(&self, rhs: &[u64]) -> Result<Vec<u64>> {
        self.require_recorded()?;
        if rhs.len() != self.n_rows {
            return Err(CoreError::Invalid(format!(
                "right-hand side has {} entries for {} rows",
                rhs.len(),
                self.n_rows
            )));
        }
        let mut b: Vec<u64> = rhs.iter().map(|&x| field::reduce(x)).collect();
        for op in &self.ops {
            let s = b[op.source as usize];
            if s != 0 {
                let t = &mut b[op.target as usize];
                *t = field::sub_mul(*t, op.factor, s);
            }
        }
        Ok(self.back_substitute(&b))
    }

    /// Back substitution U x = b in reverse pivot order (b already forward-reduced).
    fn back_substitute(&self, b: &[u64]) -> Vec<u64> {
        let dim = self.dim;
        let mut x = vec![0u64; self.n_cols()];
        for piv in self.pivots.iter().rev() {
            let row = &self.rows[piv.row as usize];
            let mut s = b[piv.row as usize];
            // x[piv.col] is still zero, so the pivot term drops out of the sum.
            for (j, &u) in row.verts.iter().enumerate() {
                let base = u as usize * dim;
                let vals = &row.vals[j * dim..(j + 1) * dim];
                for (k, &a) in vals.iter().enumerate() {
                    let xv = x[base + k];
                    if xv != 0 && a != 0 {
                        s = field::sub_mul(s, a, xv);
                    }
                }
            }
            x[piv.col as usize] = field::mul(s, piv.inv);
        }
        x
    }

    /// A random left null vector y (y^T R = 0): E^T w for random non-zero weights w on
    /// the dependent rows, E the recorded operations. With probability at least
    /// 1 - m/p its support is the union of the supports of all left null vectors
    /// (the rows in some self-stress).
    pub fn left_null_witness(&self, seed: u64) -> Result<Vec<u64>> {
        self.require_recorded()?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut w = vec![0u64; self.n_rows];
        for (r, &piv) in self.is_pivot.iter().enumerate() {
            if !piv {
                w[r] = field::random_nonzero(&mut rng);
            }
        }
        // E = O_N ... O_1 with O = I - f e_t e_s^T, so E^T w applies O^T (w_s -= f w_t)
        // from the last operation to the first.
        for op in self.ops.iter().rev() {
            let t = w[op.target as usize];
            if t != 0 {
                let s = &mut w[op.source as usize];
                *s = field::sub_mul(*s, op.factor, t);
            }
        }
        Ok(w)
    }
}

/// Eliminates a system made square by pinning columns `(slot, coordinate)` (their entries
/// are ignored, their unknowns are zero). Errors unless the pinned system is square and
/// nonsingular; `solve` then gives its solution.
pub fn factor_square(
    dim: usize,
    n_vertices: usize,
    rows: Vec<SparseRow>,
    pinned: &[(u32, u32)],
) -> Result<Elimination> {
    factor_square_with(dim, n_vertices, rows, pinned, None)
}

fn factor_square_with(
    dim: usize,
    n_vertices: usize,
    mut rows: Vec<SparseRow>,
    pinned: &[(u32, u32)],
    dense: Option<DenseSwitch>,
) -> Result<Elimination> {
    if dim == 0 {
        return Err(CoreError::BadDimension(dim));
    }
    if (n_vertices as u64).saturating_mul(dim as u64) > u32::MAX as u64 {
        return Err(CoreError::Invalid(
            "too many columns for 32-bit indices".into(),
        ));
    }
    let mut pin = vec![false; n_vertices * dim];
    for &(v, k) in pinned {
        if v as usize >= n_vertices {
            return Err(CoreError::NoSuchVertex(v));
        }
        if k as usize >= dim {
            return Err(CoreError::Invalid(format!(
                "pinned coordinate {k} of slot {v} but dim is {dim}"
            )));
        }
        let c = v as usize * dim + k as usize;
        if pin[c] {
            return Err(CoreError::Invalid(format!(
                "coordinate {k} of slot {v} pinned twice"
            )));
        }
        pin[c] = true;
    }
    let free = n_vertices * dim - pinned.len();
    if rows.len() != free {
        return Err(CoreError::Invalid(format!(
            "pinned system is not square: {} rows, {} free columns",
            rows.len(),
            free
        )));
    }
    for (r, row) in rows.iter_mut().enumerate() {
        validate_row(dim, n_vertices, r, row)?;
        for (j, &u) in row.verts.iter().enumerate() {
            for k in 0..dim {
                if pin[u as usize * dim + k] {
                    row.vals[j * dim + k] = 0;
                }
            }
        }
    }
    let e = Elimination::new(
        dim,
        n_vertices,
        rows,
        EliminationOptions {
            record: true,
            dense,
            ..Default::default()
        },
    )?;
    if e.rank() != free {
        return Err(CoreError::Invalid(format!(
            "pinned system is singular (rank {} of {}); with random coordinates this has \
             probability about n/p, retry with other coordinates or pins",
            e.rank(),
            free
        )));
    }
    Ok(e)
}

fn check_sizes(dim: usize, n_vertices: usize, n_rows: usize) -> Result<()> {
    if dim == 0 {
        return Err(CoreError::BadDimension(dim));
    }
    if n_vertices > u32::MAX as usize || n_rows > u32::MAX as usize {
        return Err(CoreError::Invalid(
            "matrix too large for 32-bit indices".into(),
        ));
    }
    if (n_vertices as u64).saturating_mul(dim as u64) > u32::MAX as u64 {
        return Err(CoreError::Invalid(
            "too many columns for 32-bit indices".into(),
        ));
    }
    Ok(())
}

fn validate_row(dim: usize, n_vertices: usize, r: usize, row: &SparseRow) -> Result<()> {
    if row.vals.len() != row.verts.len() * dim {
        return Err(CoreError::Invalid(format!(
            "row {r}: {} values for {} blocks of {dim}",
            row.vals.len(),
            row.verts.len()
        )));
    }
    for (j, &u) in row.verts.iter().enumerate() {
        if u as usize >= n_vertices {
            return Err(CoreError::NoSuchVertex(u));
        }
        if j > 0 && row.verts[j - 1] >= u {
            return Err(CoreError::Invalid(format!(
                "row {r}: vertices not strictly increasing"
            )));
        }
    }
    if row.vals.iter().any(|&x| x >= P) {
        return Err(CoreError::Invalid(format!(
            "row {r}: value not reduced modulo p"
        )));
    }
    Ok(())
}

fn drop_zero_blocks(dim: usize, row: &mut SparseRow) {
    if row.vals.iter().all(|&x| x != 0) {
        return;
    }
    let mut keep = 0;
    for j in 0..row.verts.len() {
        if row.vals[j * dim..(j + 1) * dim].iter().any(|&x| x != 0) {
            row.verts[keep] = row.verts[j];
            row.vals.copy_within(j * dim..(j + 1) * dim, keep * dim);
            keep += 1;
        }
    }
    row.verts.truncate(keep);
    row.vals.truncate(keep * dim);
}
