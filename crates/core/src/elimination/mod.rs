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

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::error::{CoreError, Result};
use crate::field::{self, P};
use crate::interrupt::Interrupt;
use crate::memory::{filled, with_capacity};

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

/// Working state of one elimination run.
struct Work<'a> {
    dim: usize,
    rows: Vec<SparseRow>,
    class: Vec<u32>,
    active: Vec<bool>,
    /// Rows that touch each vertex; lazy (may hold rows that left or no longer touch it).
    vrows: Vec<Vec<u32>>,
    deg: Vec<u32>,
    eliminated: Vec<bool>,
    heap: BinaryHeap<Reverse<(u32, u32)>>,
    row_stamp: Vec<u32>,
    vert_stamp: Vec<u32>,
    stamp: u32,
    touched: Vec<u32>,
    pivots: Vec<Pivot>,
    is_pivot: Vec<bool>,
    ops: Vec<Op>,
    record: bool,
    dense: DenseSwitch,
    stop: &'a Interrupt<'a>,
    active_rows: usize,
    /// Sum of the support sizes of the active rows.
    active_nnz: usize,
    /// Vertices not eliminated that some active row touches.
    live_vertices: usize,
    scratch: Scratch,
    /// Rows and columns of the dense finish, once it ran.
    dense_block: Option<(usize, usize)>,
}

/// Buffers of `eliminate`, kept between vertices to avoid allocating per vertex.
#[derive(Default)]
struct Scratch {
    /// The active rows at the vertex, in pivot preference order.
    set: Vec<u32>,
    /// Their blocks at the vertex, `set.len() x dim`, reduced in place.
    block: Vec<u64>,
    /// Per row of `set`: chosen as a pivot.
    is_piv: Vec<bool>,
    /// Rows of `set` that became pivots, in order.
    piv_order: Vec<usize>,
    /// Block operations (target, source, factor) on indices into `set`, in order.
    ops: Vec<(u32, u32, u64)>,
    /// The same grouped by target: `by_target[start[t]..start[t + 1]]`.
    start: Vec<u32>,
    by_target: Vec<(u32, u64)>,
    sources: Vec<(u32, u64)>,
    gained: Vec<u32>,
    lost: Vec<u32>,
    /// Per row of `set` that is a pivot: its place in `piv_order`.
    piv_index: Vec<u32>,
    /// The vertices of the vertex's pivot rows (without the vertex), sorted.
    union: Vec<u32>,
    /// The pivot rows over `union`: `panel[(j * dim + c) * dim + k]` is pivot k's entry
    /// in column c of `union[j]` (zero for k beyond the pivots, so that every dot product
    /// has `dim` terms).
    panel: Vec<u64>,
    /// Multipliers of one updated row, per pivot (`dim` of them, zero beyond the pivots).
    factors: Vec<u64>,
    /// The updated row being built.
    out: SparseRow,
}

impl Scratch {
    /// (source row, factor) of the operations on `set[t]`, as global rows.
    fn sources_of(&mut self, t: usize) {
        let ops = &self.by_target[self.start[t] as usize..self.start[t + 1] as usize];
        self.sources.clear();
        self.sources
            .extend(ops.iter().map(|&(src, f)| (self.set[src as usize], f)));
    }

    /// Groups `ops` by target (stable: execution order within a target).
    fn group_by_target(&mut self) {
        let s = self.set.len();
        self.start.clear();
        self.start.resize(s + 1, 0);
        for &(t, _, _) in &self.ops {
            self.start[t as usize + 1] += 1;
        }
        for i in 0..s {
            self.start[i + 1] += self.start[i];
        }
        let mut fill: Vec<u32> = self.start[..s].to_vec();
        self.by_target.clear();
        self.by_target.resize(self.ops.len(), (0, 0));
        for &(t, i, f) in &self.ops {
            self.by_target[fill[t as usize] as usize] = (i, f);
            fill[t as usize] += 1;
        }
    }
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
        let mut w = Work {
            dim,
            class,
            active: filled(n_rows, true)?,
            vrows: {
                let mut v = with_capacity(n_vertices)?;
                v.resize_with(n_vertices, Vec::new);
                v
            },
            deg: filled(n_vertices, 0)?,
            eliminated: filled(n_vertices, false)?,
            heap: BinaryHeap::new(),
            row_stamp: filled(n_rows, 0)?,
            vert_stamp: filled(n_vertices, 0)?,
            stamp: 0,
            touched: Vec::new(),
            pivots: Vec::new(),
            is_pivot: filled(n_rows, false)?,
            ops: Vec::new(),
            record: options.record,
            dense: options.dense.unwrap_or(DenseSwitch::DEFAULT),
            stop: options.stop.unwrap_or(&never),
            rows,
            active_rows: 0,
            active_nnz: 0,
            live_vertices: 0,
            scratch: Scratch::default(),
            dense_block: None,
        };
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

/// Largest dense block (entries of 8 bytes) the switch may allocate.
const DENSE_MAX_ENTRIES: usize = 1 << 26;

impl Work<'_> {
    fn run(&mut self) -> Result<()> {
        self.index_rows();
        loop {
            if self.should_go_dense() {
                return self.dense_finish();
            }
            let Some(Reverse((d, v))) = self.heap.pop() else {
                return Ok(());
            };
            let vi = v as usize;
            if self.eliminated[vi] || self.deg[vi] != d || d == 0 {
                continue;
            }
            self.stop.check()?;
            self.eliminate(v);
        }
    }

    /// Rows per vertex, degrees, and the heap of vertices by degree.
    fn index_rows(&mut self) {
        for r in 0..self.rows.len() {
            if self.rows[r].verts.is_empty() {
                self.active[r] = false;
                continue;
            }
            self.active_rows += 1;
            self.active_nnz += self.rows[r].verts.len();
            for jj in 0..self.rows[r].verts.len() {
                let u = self.rows[r].verts[jj];
                self.vrows[u as usize].push(r as u32);
                self.inc_deg(u);
            }
        }
        for v in 0..self.deg.len() {
            if self.deg[v] > 0 {
                let key = self.key(v as u32);
                self.heap.push(Reverse(key));
            }
        }
    }

    fn should_go_dense(&self) -> bool {
        let (a, l) = (self.active_rows, self.live_vertices);
        a > 0
            && a >= self.dense.min_rows
            && a.saturating_mul(l).saturating_mul(self.dim) <= DENSE_MAX_ENTRIES
            && (self.active_nnz as f64) >= self.dense.fill * (a as f64) * (l as f64)
    }

    fn key(&self, v: u32) -> (u32, u32) {
        (self.deg[v as usize], v)
    }

    #[inline]
    fn inc_deg(&mut self, u: u32) {
        let d = &mut self.deg[u as usize];
        if *d == 0 {
            self.live_vertices += 1;
        }
        *d += 1;
    }

    #[inline]
    fn dec_deg(&mut self, u: u32) {
        let d = &mut self.deg[u as usize];
        *d -= 1;
        if *d == 0 {
            self.live_vertices -= 1;
        }
    }

    fn next_stamp(&mut self) -> u32 {
        self.stamp = self.stamp.wrapping_add(1);
        if self.stamp == 0 {
            self.row_stamp.iter_mut().for_each(|s| *s = 0);
            self.vert_stamp.iter_mut().for_each(|s| *s = 0);
            self.stamp = 1;
        }
        self.stamp
    }

    #[inline]
    fn touch(&mut self, u: u32, stamp: u32) {
        if self.vert_stamp[u as usize] != stamp {
            self.vert_stamp[u as usize] = stamp;
            self.touched.push(u);
        }
    }

    /// Eliminates the `dim` columns of vertex `v` among the active rows touching it:
    /// a small dense elimination on their v-blocks chooses the pivots, whose rows take
    /// their final content and leave; the other rows are updated and lose v's block.
    fn eliminate(&mut self, v: u32) {
        let stamp = self.next_stamp();
        let mut sc = std::mem::take(&mut self.scratch);
        self.rows_at(v, stamp, &mut sc.set);
        self.retire(v);
        self.reduce_block(v, &mut sc);
        if self.record {
            self.ops.extend(sc.ops.iter().map(|&(t, i, f)| Op {
                target: sc.set[t as usize],
                source: sc.set[i as usize],
                factor: f,
            }));
        }
        sc.group_by_target();
        self.touched.clear();
        for k in 0..sc.piv_order.len() {
            self.finish_pivot_row(v, sc.piv_order[k], &mut sc, stamp);
        }
        self.pivot_panel(v, &mut sc);
        for t in 0..sc.set.len() {
            if !sc.is_piv[t] {
                self.update_row(v, t, &mut sc, stamp);
            }
        }
        self.requeue_touched();
        self.scratch = sc;
    }

    /// The active rows touching `v`, in pivot preference: low priority, then short rows
    /// (less fill in the others), then index. The pivot of each column is the first such
    /// row non-zero there: this is what makes the priority order exact (see
    /// `EliminationOptions::priority`).
    fn rows_at(&mut self, v: u32, stamp: u32, set: &mut Vec<u32>) {
        let list = std::mem::take(&mut self.vrows[v as usize]);
        set.clear();
        for &r in &list {
            let ri = r as usize;
            if self.active[ri] && self.row_stamp[ri] != stamp {
                self.row_stamp[ri] = stamp;
                if self.rows[ri].verts.binary_search(&v).is_ok() {
                    set.push(r);
                }
            }
        }
        set.sort_unstable_by_key(|&r| {
            (self.class[r as usize], self.rows[r as usize].verts.len(), r)
        });
    }

    /// `v` is gone: it no longer counts as live, whatever rows still name it.
    fn retire(&mut self, v: u32) {
        let vi = v as usize;
        self.eliminated[vi] = true;
        if self.deg[vi] > 0 {
            self.deg[vi] = 0;
            self.live_vertices -= 1;
        }
    }

    /// Small dense elimination on the v-blocks of `sc.set` (`s x dim`): records the
    /// pivots and the block operations in `sc`.
    fn reduce_block(&mut self, v: u32, sc: &mut Scratch) {
        let dim = self.dim;
        let s = sc.set.len();
        let m = &mut sc.block;
        m.clear();
        m.resize(s * dim, 0);
        for (i, &r) in sc.set.iter().enumerate() {
            let row = &self.rows[r as usize];
            if let Ok(j) = row.verts.binary_search(&v) {
                m[i * dim..(i + 1) * dim].copy_from_slice(&row.vals[j * dim..(j + 1) * dim]);
            }
        }
        sc.is_piv.clear();
        sc.is_piv.resize(s, false);
        sc.piv_order.clear();
        sc.ops.clear();
        for c in 0..dim {
            let Some(i) = (0..s).find(|&i| !sc.is_piv[i] && m[i * dim + c] != 0) else {
                continue;
            };
            sc.is_piv[i] = true;
            sc.piv_order.push(i);
            let inv = field::inv(m[i * dim + c]).unwrap_or(0);
            self.pivots.push(Pivot {
                row: sc.set[i],
                col: (v as usize * dim + c) as u32,
                inv,
            });
            for t in 0..s {
                let a = m[t * dim + c];
                if sc.is_piv[t] || a == 0 {
                    continue;
                }
                let f = field::mul(a, inv);
                for c2 in c..dim {
                    m[t * dim + c2] = field::sub_mul(m[t * dim + c2], f, m[i * dim + c2]);
                }
                sc.ops.push((t as u32, i as u32, f));
            }
        }
    }

    /// Pivot row `set[i]`: final content (updated by the earlier pivots of this block),
    /// then it leaves the active set.
    fn finish_pivot_row(&mut self, v: u32, i: usize, sc: &mut Scratch, stamp: u32) {
        let r = sc.set[i];
        let ri = r as usize;
        // The support before the update is what counted this row.
        self.active_rows -= 1;
        self.active_nnz -= self.rows[ri].verts.len();
        for jj in 0..self.rows[ri].verts.len() {
            let u = self.rows[ri].verts[jj];
            if u != v {
                self.dec_deg(u);
                self.touch(u, stamp);
            }
        }
        sc.sources_of(i);
        if !sc.sources.is_empty() {
            self.rows[ri] = self.combine(r, &sc.sources);
        }
        self.active[ri] = false;
        self.is_pivot[ri] = true;
    }

    /// The pivot rows of `v` (final) as one dense panel over the union of their vertices
    /// without `v`: every other row at `v` takes the same rows, each with its own
    /// multipliers.
    fn pivot_panel(&self, v: u32, sc: &mut Scratch) {
        let dim = self.dim;
        sc.piv_index.clear();
        sc.piv_index.resize(sc.set.len(), u32::MAX);
        for (k, &i) in sc.piv_order.iter().enumerate() {
            sc.piv_index[i] = k as u32;
        }
        sc.union.clear();
        for &i in &sc.piv_order {
            let row = &self.rows[sc.set[i] as usize];
            sc.union
                .extend(row.verts.iter().copied().filter(|&u| u != v));
        }
        sc.union.sort_unstable();
        sc.union.dedup();
        sc.panel.clear();
        sc.panel.resize(sc.union.len() * dim * dim, 0);
        for (k, &i) in sc.piv_order.iter().enumerate() {
            let row = &self.rows[sc.set[i] as usize];
            let mut j = 0;
            for (b, &u) in row.verts.iter().enumerate() {
                if u == v {
                    continue;
                }
                while sc.union[j] < u {
                    j += 1;
                }
                for c in 0..dim {
                    sc.panel[(j * dim + c) * dim + k] = row.vals[b * dim + c];
                }
            }
        }
    }

    /// Row `set[t]`, not a pivot: subtract the pivots, drop v's (now zero) block, and
    /// move the row between the vertices it gained and lost.
    fn update_row(&mut self, v: u32, t: usize, sc: &mut Scratch, stamp: u32) {
        let r = sc.set[t];
        let ri = r as usize;
        sc.factors.clear();
        sc.factors.resize(self.dim, 0);
        for &(i, f) in &sc.by_target[sc.start[t] as usize..sc.start[t + 1] as usize] {
            sc.factors[sc.piv_index[i as usize] as usize] = f;
        }
        let mut out = std::mem::take(&mut sc.out);
        panel_update(self.dim, &self.rows[ri], v, sc, &mut out);
        let row = &mut self.rows[ri];
        self.active_nnz = self.active_nnz + out.verts.len() - row.verts.len();
        replace_contents(&mut row.verts, &out.verts);
        replace_contents(&mut row.vals, &out.vals);
        sc.out = out;
        if row.verts.is_empty() {
            self.active[ri] = false;
            self.active_rows -= 1;
        }
        for &u in &sc.lost {
            if u != v {
                self.dec_deg(u);
                self.touch(u, stamp);
            }
        }
        for &u in &sc.gained {
            self.inc_deg(u);
            self.vrows[u as usize].push(r);
            self.touch(u, stamp);
        }
    }

    /// Vertices whose degree changed go back on the heap with their new key.
    fn requeue_touched(&mut self) {
        for idx in 0..self.touched.len() {
            let u = self.touched[idx];
            if !self.eliminated[u as usize] && self.deg[u as usize] > 0 {
                let key = self.key(u);
                self.heap.push(Reverse(key));
            }
        }
    }

    /// `rows[target] - sum f * rows[source]` by a merge of the sorted supports, without
    /// zero blocks.
    fn combine(&self, target: u32, sources: &[(u32, u64)]) -> SparseRow {
        let dim = self.dim;
        let t = &self.rows[target as usize];
        let srcs: Vec<&SparseRow> = sources
            .iter()
            .map(|&(s, _)| &self.rows[s as usize])
            .collect();
        let cap = t.verts.len() + srcs.iter().map(|r| r.verts.len()).sum::<usize>();
        let mut out = SparseRow {
            verts: Vec::with_capacity(cap),
            vals: Vec::with_capacity(cap * dim),
        };
        let mut ct = 0usize;
        let mut cs = vec![0usize; srcs.len()];
        loop {
            let mut u = t.verts.get(ct).copied().unwrap_or(u32::MAX);
            for (i, r) in srcs.iter().enumerate() {
                if let Some(&x) = r.verts.get(cs[i]) {
                    u = u.min(x);
                }
            }
            if u == u32::MAX {
                break;
            }
            let base = out.vals.len();
            if t.verts.get(ct) == Some(&u) {
                out.vals
                    .extend_from_slice(&t.vals[ct * dim..(ct + 1) * dim]);
                ct += 1;
            } else {
                out.vals.resize(base + dim, 0);
            }
            for (i, r) in srcs.iter().enumerate() {
                let j = cs[i];
                if r.verts.get(j) == Some(&u) {
                    let f = sources[i].1;
                    let dst = &mut out.vals[base..base + dim];
                    for (x, &y) in dst.iter_mut().zip(&r.vals[j * dim..(j + 1) * dim]) {
                        *x = field::sub_mul(*x, f, y);
                    }
                    cs[i] = j + 1;
                }
            }
            if out.vals[base..].iter().all(|&x| x == 0) {
                out.vals.truncate(base);
            } else {
                out.verts.push(u);
            }
        }
        out
    }

    /// Finishes on a dense matrix: the active rows over the live vertices, reduced column
    /// by column with the same pivot preference (priority, then length, then index), the
    /// pivot being the first remaining row non-zero in the column. Blocked:
    /// a panel of `PANEL` columns is factored first, then the trailing columns take all
    /// its pivots at once, accumulating products in u128 and reducing once per entry.
    fn dense_finish(&mut self) -> Result<()> {
        let mut d = Dense::gather(self)?;
        self.dense_block = Some((d.rows.len(), d.c));
        let mut panel_start = 0;
        while panel_start < d.c {
            let panel_end = (panel_start + PANEL).min(d.c);
            let ppiv = d.factor_panel(self, panel_start, panel_end)?;
            if !ppiv.is_empty() && panel_end < d.c {
                d.pivot_row_tails(&ppiv, panel_end);
                d.update_trailing(&ppiv, panel_end, self.stop)?;
            }
            for &(pk, col) in &ppiv {
                self.finish_dense_pivot(&d, pk, col);
            }
            d.clear_multipliers(&ppiv);
            panel_start = panel_end;
        }
        for &i in &d.remaining {
            self.active[d.rows[i as usize] as usize] = false;
        }
        for &u in &d.verts {
            self.eliminated[u as usize] = true;
            self.deg[u as usize] = 0;
        }
        self.active_rows = 0;
        self.active_nnz = 0;
        self.live_vertices = 0;
        self.heap.clear();
        Ok(())
    }

    /// Stores dense row `pk` (pivot in column `col`) as its row of U: the blocks from the
    /// pivot's on (earlier columns are zero), sorted by vertex.
    fn finish_dense_pivot(&mut self, d: &Dense, pk: usize, col: usize) {
        let dim = self.dim;
        let dense = &d.m[pk * d.c..(pk + 1) * d.c];
        let mut blocks: Vec<(u32, usize)> = (col / dim..d.verts.len())
            .filter(|&b| dense[b * dim..(b + 1) * dim].iter().any(|&x| x != 0))
            .map(|b| (d.verts[b], b))
            .collect();
        blocks.sort_unstable();
        let mut row = SparseRow {
            verts: Vec::with_capacity(blocks.len()),
            vals: Vec::with_capacity(blocks.len() * dim),
        };
        for &(u, b) in &blocks {
            row.verts.push(u);
            row.vals.extend_from_slice(&dense[b * dim..(b + 1) * dim]);
        }
        let r = d.rows[pk] as usize;
        self.rows[r] = row;
        self.is_pivot[r] = true;
        self.active[r] = false;
    }
}

/// `row - sum_k factors[k] * (pivot k)` into `out`, with the pivots as `sc.panel` over
/// `sc.union`, without the block of `v` and without zero blocks; the vertices it lost
/// and gained into `sc.lost` and `sc.gained`.
fn panel_update(dim: usize, row: &SparseRow, v: u32, sc: &mut Scratch, out: &mut SparseRow) {
    // A literal dimension lets the compiler unroll the block loops.
    match dim {
        2 => panel_update_in(2, row, v, sc, out),
        3 => panel_update_in(3, row, v, sc, out),
        _ => panel_update_in(dim, row, v, sc, out),
    }
}

/// `panel_update`; each entry takes its products in a u128 and is reduced once.
#[inline(always)]
fn panel_update_in(dim: usize, row: &SparseRow, v: u32, sc: &mut Scratch, out: &mut SparseRow) {
    let (tv, un) = (&row.verts, &sc.union);
    out.verts.clear();
    out.vals.clear();
    out.vals.resize((tv.len() + un.len()) * dim, 0);
    sc.gained.clear();
    sc.lost.clear();
    let (mut a, mut b) = (0usize, 0usize);
    while a < tv.len() || b < un.len() {
        let ut = tv.get(a).copied().unwrap_or(u32::MAX);
        let uu = un.get(b).copied().unwrap_or(u32::MAX);
        let u = ut.min(uu);
        let (in_t, in_u) = (ut == u, uu == u);
        let dst = &mut out.vals[out.verts.len() * dim..(out.verts.len() + 1) * dim];
        let mut nonzero = false;
        for (c, x) in dst.iter_mut().enumerate() {
            let mut y = if in_t { row.vals[a * dim + c] } else { 0 };
            if in_u {
                let col = &sc.panel[(b * dim + c) * dim..(b * dim + c + 1) * dim];
                y = field::sub(y, dot(&sc.factors[..dim], col));
            }
            *x = y;
            nonzero |= y != 0;
        }
        a += in_t as usize;
        b += in_u as usize;
        // v's block is not computed (the panel has none): the pivots span v's columns,
        // so it is zero after them, and it is dropped with the other zero blocks.
        debug_assert!(u != v || !in_u, "the pivot panel holds no block of v");
        if u != v && nonzero {
            out.verts.push(u);
            if !in_t {
                sc.gained.push(u);
            }
        } else if in_t {
            sc.lost.push(u);
        }
    }
    out.vals.truncate(out.verts.len() * dim);
}

/// `dst = src`, in `dst`'s allocation when it is big enough (no copy of the old
/// contents when it is not).
fn replace_contents<T: Copy>(dst: &mut Vec<T>, src: &[T]) {
    if dst.capacity() < src.len() {
        *dst = Vec::with_capacity(src.len());
    } else {
        dst.clear();
    }
    dst.extend_from_slice(src);
}

/// Products a u128 accumulator takes before a reduction: each is below 2^122, so 32 of
/// them stay below 2^127.
const ACC: usize = 32;

/// `sum_k a[k] * b[k]` reduced, with one reduction per `ACC` products.
#[inline(always)]
fn dot(a: &[u64], b: &[u64]) -> u64 {
    if a.len() <= ACC {
        let mut acc: u128 = 0;
        for (&x, &y) in a.iter().zip(b) {
            acc += (x as u128) * (y as u128);
        }
        return field::reduce_u128(acc);
    }
    let mut total = 0u64;
    for (ca, cb) in a.chunks(ACC).zip(b.chunks(ACC)) {
        let mut acc: u128 = 0;
        for (&x, &y) in ca.iter().zip(cb) {
            acc += (x as u128) * (y as u128);
        }
        total = field::add(total, field::reduce_u128(acc));
    }
    total
}

/// Columns per panel of the dense phase.
const PANEL: usize = 32;

/// The cores this process may use, asked once (the question reads the scheduler's
/// affinity and the cgroup limits).
fn machine_threads() -> usize {
    static THREADS: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
    *THREADS.get_or_init(|| std::thread::available_parallelism().map_or(1, |t| t.get()))
}

/// Products of a trailing update per thread, at least (about a millisecond: a thread
/// costs tens of microseconds to start).
const THREAD_WORK: usize = 1 << 20;

/// `row -= l * ut` for one row of the trailing block: `ut[j * kp + k]`, `kp = l.len()`
/// (at most `PANEL = ACC`: one reduction per entry), for the columns `cols[j]` (all
/// columns in order when `None`).
fn row_update(row: &mut [u64], l: &[u64], ut: &[u64], cols: Option<&[u32]>) {
    let kp = l.len();
    match cols {
        None => {
            for (x, col) in row.iter_mut().zip(ut.chunks_exact(kp)) {
                *x = field::sub(*x, dot(l, col));
            }
        }
        Some(cols) => {
            for (&j, col) in cols.iter().zip(ut.chunks_exact(kp)) {
                let x = &mut row[j as usize];
                *x = field::sub(*x, dot(l, col));
            }
        }
    }
}

/// The dense phase: the active rows over the live vertices as one matrix.
struct Dense {
    dim: usize,
    /// `a x c`, row-major.
    m: Vec<u64>,
    c: usize,
    /// Live vertices in column-block order (by degree, then slot).
    verts: Vec<u32>,
    /// Global row of each dense row, in preference order.
    rows: Vec<u32>,
    /// Dense rows not yet pivots, in preference order (`remove` keeps it).
    remaining: Vec<u32>,
    /// Multipliers of the current panel: `lmul[row * PANEL + k]` for its k-th pivot.
    lmul: Vec<u64>,
    seg: Vec<u64>,
    ut: Vec<u64>,
    /// The trailing columns some pivot row of the panel is non-zero in.
    cols: Vec<u32>,
    /// Threads the trailing updates may use, and the products a panel needs per thread.
    threads: usize,
    thread_work: usize,
}

impl Dense {
    /// Moves the active rows of `w` into a dense matrix.
    fn gather(w: &mut Work) -> Result<Dense> {
        let dim = w.dim;
        let mut verts: Vec<u32> = (0..w.deg.len() as u32)
            .filter(|&u| !w.eliminated[u as usize] && w.deg[u as usize] > 0)
            .collect();
        verts.sort_unstable_by_key(|&u| (w.deg[u as usize], u));
        let mut pos = filled(w.deg.len(), u32::MAX)?;
        for (i, &u) in verts.iter().enumerate() {
            pos[u as usize] = i as u32;
        }
        let mut rows: Vec<u32> = (0..w.rows.len() as u32)
            .filter(|&r| w.active[r as usize])
            .collect();
        rows.sort_unstable_by_key(|&r| (w.class[r as usize], w.rows[r as usize].verts.len(), r));
        let a = rows.len();
        let c = verts.len() * dim;
        let mut m = filled(a * c, 0u64)?;
        for (i, &r) in rows.iter().enumerate() {
            let row = std::mem::take(&mut w.rows[r as usize]);
            for (j, &u) in row.verts.iter().enumerate() {
                let b = pos[u as usize] as usize;
                m[i * c + b * dim..i * c + (b + 1) * dim]
                    .copy_from_slice(&row.vals[j * dim..(j + 1) * dim]);
            }
        }
        Ok(Dense {
            dim,
            m,
            c,
            verts,
            rows,
            remaining: (0..a as u32).collect(),
            lmul: filled(a * PANEL, 0)?,
            seg: Vec::with_capacity(c),
            ut: Vec::new(),
            cols: Vec::new(),
            threads: match w.dense.threads {
                0 => machine_threads(),
                k => k,
            },
            thread_work: if w.dense.threads == 0 { THREAD_WORK } else { 0 },
        })
    }

    /// Factors columns `start..end`: each pivot is the first remaining row non-zero in
    /// its column, and the remaining rows are reduced within the panel. Returns the
    /// (dense row, column) of the panel's pivots in order.
    fn factor_panel(
        &mut self,
        w: &mut Work,
        start: usize,
        end: usize,
    ) -> Result<Vec<(usize, usize)>> {
        let (c, dim) = (self.c, self.dim);
        let mut ppiv: Vec<(usize, usize)> = Vec::with_capacity(PANEL);
        for col in start..end {
            w.stop.check()?;
            let Some(ix) = self
                .remaining
                .iter()
                .position(|&i| self.m[i as usize * c + col] != 0)
            else {
                continue;
            };
            let pi = self.remaining.remove(ix) as usize;
            let inv = field::inv(self.m[pi * c + col]).unwrap_or(0);
            let u = self.verts[col / dim];
            w.pivots.push(Pivot {
                row: self.rows[pi],
                col: u * dim as u32 + (col % dim) as u32,
                inv,
            });
            let k = ppiv.len();
            ppiv.push((pi, col));
            self.seg.clear();
            self.seg
                .extend_from_slice(&self.m[pi * c + col + 1..pi * c + end]);
            for &t in &self.remaining {
                let t = t as usize;
                let trow = &mut self.m[t * c..(t + 1) * c];
                let a0 = trow[col];
                if a0 == 0 {
                    continue;
                }
                let f = field::mul(a0, inv);
                trow[col] = 0;
                for (x, &y) in trow[col + 1..end].iter_mut().zip(&self.seg) {
                    *x = field::sub_mul(*x, f, y);
                }
                self.lmul[t * PANEL + k] = f;
                if w.record {
                    w.ops.push(Op {
                        target: self.rows[t],
                        source: self.rows[pi],
                        factor: f,
                    });
                }
            }
        }
        Ok(ppiv)
    }

    /// Trailing parts of the panel's pivot rows, in order (each takes the earlier ones).
    fn pivot_row_tails(&mut self, ppiv: &[(usize, usize)], end: usize) {
        let c = self.c;
        for k in 1..ppiv.len() {
            let pk = ppiv[k].0;
            for (k2, &(p2, _)) in ppiv[..k].iter().enumerate() {
                let f = self.lmul[pk * PANEL + k2];
                if f == 0 {
                    continue;
                }
                self.seg.clear();
                self.seg
                    .extend_from_slice(&self.m[p2 * c + end..(p2 + 1) * c]);
                for (x, &y) in self.m[pk * c + end..(pk + 1) * c].iter_mut().zip(&self.seg) {
                    *x = field::sub_mul(*x, f, y);
                }
            }
        }
    }

    /// The remaining rows take all the panel's pivots at once on the trailing columns,
    /// split over the machine's cores when the panel is big enough (the rows are
    /// independent; the interruption is asked once per panel).
    fn update_trailing(
        &mut self,
        ppiv: &[(usize, usize)],
        end: usize,
        stop: &Interrupt,
    ) -> Result<()> {
        stop.check()?;
        let (c, kp) = (self.c, ppiv.len());
        let sparse = self.panel_columns(ppiv, end);
        let mut take = vec![false; self.rows.len()];
        for &t in &self.remaining {
            let l = &self.lmul[t as usize * PANEL..t as usize * PANEL + kp];
            take[t as usize] = l.iter().any(|&x| x != 0);
        }
        let mut jobs: Vec<(&mut [u64], &[u64])> = self
            .m
            .chunks_exact_mut(c)
            .zip(self.lmul.chunks_exact(PANEL))
            .zip(&take)
            .filter(|(_, &t)| t)
            .map(|((row, l), _)| (&mut row[end..], &l[..kp]))
            .collect();
        let (ut, cols) = (&self.ut, sparse.then_some(&self.cols[..]));
        let work = jobs.len() * ut.len();
        let threads = self
            .threads
            .min(work.checked_div(self.thread_work).unwrap_or(usize::MAX))
            .max(1);
        if threads == 1 {
            jobs.iter_mut()
                .for_each(|(row, l)| row_update(row, l, ut, cols));
        } else {
            let per = jobs.len().div_ceil(threads).max(1);
            std::thread::scope(|s| {
                for chunk in jobs.chunks_mut(per) {
                    s.spawn(move || {
                        chunk
                            .iter_mut()
                            .for_each(|(row, l)| row_update(row, l, ut, cols))
                    });
                }
            });
        }
        Ok(())
    }

    /// The trailing block of the panel's pivot rows, transposed: `ut[x * kp + k]`. The
    /// columns where all of them are zero do not change; when they are a quarter or more
    /// (the first panels, over low-degree vertices, are sparse) they are left out:
    /// `ut[j * kp + k]` is then column `cols[j]`, and the result is `true`.
    fn panel_columns(&mut self, ppiv: &[(usize, usize)], end: usize) -> bool {
        let (c, kp) = (self.c, ppiv.len());
        let trail = c - end;
        self.ut.clear();
        self.ut.resize(trail * kp, 0);
        for (k, &(pk, _)) in ppiv.iter().enumerate() {
            for (x, &y) in self.m[pk * c + end..(pk + 1) * c].iter().enumerate() {
                self.ut[x * kp + k] = y;
            }
        }
        self.cols.clear();
        for (x, col) in self.ut.chunks_exact(kp).enumerate() {
            if col.iter().any(|&y| y != 0) {
                self.cols.push(x as u32);
            }
        }
        if self.cols.len() * 4 >= trail * 3 {
            return false;
        }
        for (j, &x) in self.cols.iter().enumerate() {
            let x = x as usize;
            self.ut.copy_within(x * kp..(x + 1) * kp, j * kp);
        }
        self.ut.truncate(self.cols.len() * kp);
        true
    }

    fn clear_multipliers(&mut self, ppiv: &[(usize, usize)]) {
        for &t in &self.remaining {
            self.lmul[t as usize * PANEL..t as usize * PANEL + PANEL].fill(0);
        }
        for &(pk, _) in ppiv {
            self.lmul[pk * PANEL..pk * PANEL + PANEL].fill(0);
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::field::{random_element, random_nonzero};
    use rand::seq::SliceRandom;

    /// Dense reference rank by plain Gaussian elimination mod p.
    #[allow(clippy::needless_range_loop)] // indices read like the textbook algorithm
    pub(crate) fn dense_rank(mut a: Vec<Vec<u64>>) -> usize {
        let m = a.len();
        if m == 0 {
            return 0;
        }
        let n = a[0].len();
        let mut rank = 0;
        for c in 0..n {
            let Some(pr) = (rank..m).find(|&r| a[r][c] != 0) else {
                continue;
            };
            a.swap(rank, pr);
            let inv = field::inv(a[rank][c]).unwrap();
            for r in 0..m {
                if r != rank && a[r][c] != 0 {
                    let f = field::mul(a[r][c], inv);
                    for cc in c..n {
                        a[r][cc] = field::sub_mul(a[r][cc], f, a[rank][cc]);
                    }
                }
            }
            rank += 1;
        }
        rank
    }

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
                let e = Elimination::new(
                    dim,
                    n,
                    rows.clone(),
                    opts(false, Some(class.clone()), policy),
                )
                .unwrap();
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
            let plain =
                Elimination::new(dim, n, rows.clone(), opts(false, None, POLICIES[0])).unwrap();
            differs += (plain.independent() != &want[..]) as usize;
            for policy in POLICIES {
                let e = Elimination::new(
                    dim,
                    n,
                    rows.clone(),
                    opts(false, Some(rank_of.clone()), policy),
                )
                .unwrap();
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
                    let built = random_henneberg(n, dim, 0.3, geometric, seed, &Interrupt::never())
                        .unwrap();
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
                        for (p, policy) in
                            [DenseSwitch::DEFAULT].iter().chain(&POLICIES).enumerate()
                        {
                            let e =
                                Elimination::new(dim, n, rows.clone(), opts(false, None, *policy))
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
        let bad = |rows: Vec<SparseRow>| {
            Elimination::new(2, 3, rows, EliminationOptions::default()).is_err()
        };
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
}
