//! The elimination of one vertex's columns: the pivots of its block, their rows (final)
//! as one dense panel, and the other rows at the vertex updated by that panel.

use super::Work;
use crate::elimination::dense::dot;
use crate::elimination::{Op, Pivot, SparseRow};
use crate::field;

/// Buffers of `eliminate`, kept between vertices to avoid allocating per vertex.
#[derive(Default)]
pub(super) struct Scratch {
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

impl Work<'_> {
    /// Eliminates the `dim` columns of vertex `v` among the active rows touching it:
    /// a small dense elimination on their v-blocks chooses the pivots, whose rows take
    /// their final content and leave; the other rows are updated and lose v's block.
    pub(super) fn eliminate(&mut self, v: u32) {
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
