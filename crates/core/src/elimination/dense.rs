//! The dense finish: the active rows over the live vertices as one matrix, factored in
//! panels of columns whose trailing updates are split over threads; and the dot product
//! (one reduction per `ACC` products) that it shares with the sparse panel update.

use super::sparse::Work;
use super::{Op, Pivot, SparseRow};
use crate::error::Result;
use crate::field;
use crate::interrupt::Interrupt;
use crate::memory::filled;

impl Work<'_> {
    /// Finishes on a dense matrix: the active rows over the live vertices, reduced column
    /// by column with the same pivot preference (priority, then length, then index), the
    /// pivot being the first remaining row non-zero in the column. Blocked:
    /// a panel of `PANEL` columns is factored first, then the trailing columns take all
    /// its pivots at once, accumulating products in u128 and reducing once per entry.
    pub(super) fn dense_finish(&mut self) -> Result<()> {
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

/// Products a u128 accumulator takes before a reduction: each is below 2^122, so 32 of
/// them stay below 2^127.
const ACC: usize = 32;

/// `sum_k a[k] * b[k]` reduced, with one reduction per `ACC` products.
#[inline(always)]
pub(super) fn dot(a: &[u64], b: &[u64]) -> u64 {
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
