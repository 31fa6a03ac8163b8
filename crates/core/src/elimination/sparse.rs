//! The sparse phase: the working state of an elimination, the minimum-degree order of
//! the vertices (a lazy heap of their active-row counts) and the switch to the dense
//! finish.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use super::{DenseSwitch, Op, Pivot, SparseRow};
use crate::error::Result;
use crate::interrupt::Interrupt;
use crate::memory::{filled, with_capacity};

mod vertex;

use vertex::Scratch;

/// Working state of one elimination run (the fields the dense finish and the result
/// take are `pub(super)`).
pub(super) struct Work<'a> {
    pub(super) dim: usize,
    pub(super) rows: Vec<SparseRow>,
    pub(super) class: Vec<u32>,
    pub(super) active: Vec<bool>,
    /// Rows that touch each vertex; lazy (may hold rows that left or no longer touch it).
    vrows: Vec<Vec<u32>>,
    pub(super) deg: Vec<u32>,
    pub(super) eliminated: Vec<bool>,
    pub(super) heap: BinaryHeap<Reverse<(u32, u32)>>,
    row_stamp: Vec<u32>,
    vert_stamp: Vec<u32>,
    stamp: u32,
    touched: Vec<u32>,
    pub(super) pivots: Vec<Pivot>,
    pub(super) is_pivot: Vec<bool>,
    pub(super) ops: Vec<Op>,
    pub(super) record: bool,
    pub(super) dense: DenseSwitch,
    pub(super) stop: &'a Interrupt<'a>,
    pub(super) active_rows: usize,
    /// Sum of the support sizes of the active rows.
    pub(super) active_nnz: usize,
    /// Vertices not eliminated that some active row touches.
    pub(super) live_vertices: usize,
    scratch: Scratch,
    /// Rows and columns of the dense finish, once it ran.
    pub(super) dense_block: Option<(usize, usize)>,
}

impl<'a> Work<'a> {
    /// The state before the first vertex, over rows already validated (no zero blocks).
    pub(super) fn new(
        dim: usize,
        n_vertices: usize,
        rows: Vec<SparseRow>,
        class: Vec<u32>,
        record: bool,
        dense: DenseSwitch,
        stop: &'a Interrupt<'a>,
    ) -> Result<Self> {
        let n_rows = rows.len();
        Ok(Work {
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
            record,
            dense,
            stop,
            rows,
            active_rows: 0,
            active_nnz: 0,
            live_vertices: 0,
            scratch: Scratch::default(),
            dense_block: None,
        })
    }
}

/// Largest dense block (entries of 8 bytes) the switch may allocate.
const DENSE_MAX_ENTRIES: usize = 1 << 26;

impl Work<'_> {
    pub(super) fn run(&mut self) -> Result<()> {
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
}
