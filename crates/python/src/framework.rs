//! The `Framework` class: a formation's graph and rigidity state behind a lock, its
//! long calls run without the GIL.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Mutex, MutexGuard, TryLockError};

use closeranks_core::framework::{Framework as CoreFramework, Oracle};
use closeranks_core::memory::with_capacity;
use closeranks_core::{generic, CoreError, Interrupt};
use numpy::{PyArray1, PyArray2, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::sync::MutexExt;

use crate::{array1, detached, invalid, pairs, pairs_array, to_py};

/// (added links, deficiency, missing, always None).
type LossTuple<'py> = (Bound<'py, PyArray2<u32>>, usize, usize, Option<u32>);
/// Graph and rigidity state of a formation, on vertex slots.
///
/// Frozen, with the core framework behind a lock: long work runs without the GIL, so
/// the GIL alone does not keep a second thread out, and the calls of several threads on
/// one framework take turns instead (a borrow flag would refuse them).
#[pyclass(module = "closeranks._core", frozen)]
pub(crate) struct Framework {
    inner: Mutex<CoreFramework>,
    /// The thread holding `inner` for work without the GIL (0: none): a call from a
    /// signal handler that the work's polling runs on that thread is refused, where
    /// waiting for the lock would deadlock.
    holder: AtomicU64,
}

/// Source of the numbers that tell threads apart for [`Framework::holder`] (never 0).
static NEXT_THREAD: AtomicU64 = AtomicU64::new(1);

thread_local! {
    static THIS_THREAD: u64 = NEXT_THREAD.fetch_add(1, Ordering::Relaxed);
}

impl Framework {
    fn wrap(inner: CoreFramework) -> Self {
        Self {
            inner: Mutex::new(inner),
            holder: AtomicU64::new(0),
        }
    }

    /// The core framework, for this call. Uncontended, the lock costs one atomic step
    /// with the GIL held; contended, the wait releases the GIL, so that the thread
    /// holding the lock can take the GIL to poll for signals.
    pub(crate) fn lock(&self, py: Python<'_>) -> PyResult<MutexGuard<'_, CoreFramework>> {
        match self.inner.try_lock() {
            Ok(guard) => Ok(guard),
            Err(TryLockError::WouldBlock) => {
                // Only this thread ever stores its number, so reading it means the
                // lock is held by work further up this thread's own stack.
                if self.holder.load(Ordering::Relaxed) == THIS_THREAD.with(|t| *t) {
                    return Err(PyRuntimeError::new_err(
                        "closeranks._core.Framework called from within a call on it in the \
                         same thread (a signal handler?)",
                    ));
                }
                self.inner.lock_py_attached(py).map_err(|_| poisoned())
            }
            Err(TryLockError::Poisoned(_)) => Err(poisoned()),
        }
    }

    /// The core framework with its rigidity state up to date: a bulk load's pending
    /// pebble game runs first, without the GIL and interruptible
    /// ([`CoreFramework::settle`]), for the calls that change the game or copy it.
    pub(crate) fn settled(&self, py: Python<'_>) -> PyResult<MutexGuard<'_, CoreFramework>> {
        if !self.lock(py)?.is_settled() {
            self.detached_with(py, |fw, stop| fw.settle(stop))?;
        }
        self.lock(py)
    }

    /// Runs `work` on the core framework without the GIL, polling for signals (see
    /// [`detached`]), with the lock held by this thread.
    fn detached_with<T: Send>(
        &self,
        py: Python<'_>,
        work: impl FnOnce(&mut CoreFramework, &Interrupt) -> Result<T, CoreError> + Send,
    ) -> PyResult<T> {
        let mut fw = self.lock(py)?;
        self.holder
            .store(THIS_THREAD.with(|t| *t), Ordering::Relaxed);
        let inner = &mut *fw;
        let outcome = detached(py, |stop| work(inner, stop));
        self.holder.store(0, Ordering::Relaxed);
        outcome
    }
}

/// The core never panics on bad input (a panic is a bug), but if one ever did, a
/// framework it left half-changed is refused rather than used.
fn poisoned() -> PyErr {
    PyRuntimeError::new_err(
        "internal error: an earlier call on this closeranks._core.Framework panicked; \
         its state is unknown",
    )
}

#[pymethods]
impl Framework {
    #[new]
    fn new(dim: usize, seed: u64) -> PyResult<Self> {
        Ok(Self::wrap(CoreFramework::new(dim, seed).map_err(to_py)?))
    }
    fn copy(&self, py: Python<'_>) -> PyResult<Self> {
        Ok(Self::wrap(self.settled(py)?.clone()))
    }
    #[getter]
    fn n_vertices(&self, py: Python<'_>) -> PyResult<usize> {
        Ok(self.lock(py)?.graph().n_vertices())
    }
    #[getter]
    fn n_edges(&self, py: Python<'_>) -> PyResult<usize> {
        Ok(self.lock(py)?.graph().n_edges())
    }
    #[getter]
    fn n_slots(&self, py: Python<'_>) -> PyResult<usize> {
        Ok(self.lock(py)?.graph().n_slots())
    }
    fn add_vertices(&self, py: Python<'_>, count: usize) -> PyResult<u32> {
        self.settled(py)?.add_vertices(count).map_err(to_py)
    }
    fn add_edge(&self, py: Python<'_>, u: u32, v: u32) -> PyResult<()> {
        self.settled(py)?.add_edge(u, v).map_err(to_py)
    }
    /// All or nothing. `positions` (n_slots, 2), optional, only orders the pebble
    /// game's work.
    #[pyo3(signature = (edges, positions = None))]
    fn add_edges(
        &self,
        py: Python<'_>,
        edges: PyReadonlyArray2<'_, u32>,
        positions: Option<PyReadonlyArray2<'_, f64>>,
    ) -> PyResult<()> {
        let e = pairs(&edges)?;
        let pts: Option<Vec<f64>> = match positions {
            Some(p) => {
                let mut v = with_capacity(p.len()).map_err(to_py)?;
                v.extend(p.as_array().iter().copied());
                Some(v)
            }
            None => None,
        };
        self.detached_with(py, |fw, stop| fw.add_edges(&e, pts.as_deref(), stop))
    }
    fn remove_edge(&self, py: Python<'_>, u: u32, v: u32) -> PyResult<()> {
        self.settled(py)?.remove_edge(u, v).map_err(to_py)
    }
    fn remove_vertex(&self, py: Python<'_>, v: u32) -> PyResult<Vec<u32>> {
        self.settled(py)?.remove_vertex(v).map_err(to_py)
    }
    fn has_edge(&self, py: Python<'_>, u: u32, v: u32) -> PyResult<bool> {
        Ok(self.lock(py)?.graph().has_edge(u, v))
    }
    fn neighbors<'py>(&self, py: Python<'py>, v: u32) -> PyResult<Bound<'py, PyArray1<u32>>> {
        let fw = self.lock(py)?;
        fw.graph().check_vertex(v).map_err(to_py)?;
        array1(py, fw.graph().neighbors(v))
    }
    fn degree(&self, py: Python<'_>, v: u32) -> PyResult<usize> {
        let fw = self.lock(py)?;
        fw.graph().check_vertex(v).map_err(to_py)?;
        Ok(fw.graph().degree(v))
    }
    /// Degree per slot (0 for dead slots).
    fn degrees<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<u32>>> {
        let fw = self.lock(py)?;
        let g = fw.graph();
        let d: Vec<u32> = (0..g.n_slots() as u32)
            .map(|v| g.degree(v) as u32)
            .collect();
        array1(py, &d)
    }
    fn vertices<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<u32>>> {
        let vertices = self.lock(py)?.graph().vertices();
        array1(py, &vertices)
    }
    fn edges<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<u32>>> {
        let edges = self.lock(py)?.graph().edges();
        pairs_array(py, &edges)
    }
    fn coords<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<u64>>> {
        array1(py, self.lock(py)?.coords())
    }
    fn rank(&self, py: Python<'_>) -> PyResult<usize> {
        self.detached_with(py, |fw, stop| fw.rank(stop))
    }
    fn dof(&self, py: Python<'_>) -> PyResult<usize> {
        self.detached_with(py, |fw, stop| fw.dof(stop))
    }
    fn error_bound(&self, py: Python<'_>) -> PyResult<f64> {
        Ok(self.lock(py)?.error_bound())
    }
    fn is_independent(&self, py: Python<'_>, u: u32, v: u32) -> PyResult<bool> {
        self.detached_with(py, |fw, stop| fw.is_independent(u, v, stop))
    }
    /// Per pair, in the given order: not implied by the pairs before it (matroid greedy
    /// on `edges` alone, at this framework's generic coordinates; its links play no part).
    fn greedy_basis<'py>(
        &self,
        py: Python<'py>,
        edges: PyReadonlyArray2<'_, u32>,
    ) -> PyResult<Bound<'py, PyArray1<bool>>> {
        let e = pairs(&edges)?;
        let keep = self.detached_with(py, |fw, stop| {
            for &(a, b) in &e {
                fw.graph().check_vertex(a)?;
                fw.graph().check_vertex(b)?;
            }
            generic::greedy_basis(fw.dim(), fw.coords(), &e, stop)
        })?;
        array1(py, &keep)
    }
    fn rigid_components<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyArray1<u32>>>> {
        let comps = self.detached_with(py, |fw, stop| fw.rigid_components(stop))?;
        comps.iter().map(|c| array1(py, c)).collect()
    }
    fn redundant_edges<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<u32>>> {
        let e = self.detached_with(py, |fw, stop| fw.redundant_edges(stop))?;
        pairs_array(py, &e)
    }
    fn candidate_pairs<'py>(&self, py: Python<'py>, v: u32) -> PyResult<Bound<'py, PyArray2<u32>>> {
        let c = self.lock(py)?.candidate_pairs(v).map_err(to_py)?;
        pairs_array(py, &c)
    }
    /// (pairs (m, 2), lengths (m,)): the candidate pairs of `v`, shortest first at
    /// `positions` (n_slots, dim), ties in pair order.
    #[allow(clippy::type_complexity)]
    fn candidates_by_length<'py>(
        &self,
        py: Python<'py>,
        v: u32,
        positions: PyReadonlyArray2<'_, f64>,
    ) -> PyResult<(Bound<'py, PyArray2<u32>>, Bound<'py, PyArray1<f64>>)> {
        let pts = positions
            .as_slice()
            .map_err(|_| invalid("positions must be a C-contiguous float64 array"))?;
        let fw = self.lock(py)?;
        if positions.shape()[1] != fw.dim() {
            return Err(invalid(format!("positions must have {} columns", fw.dim())));
        }
        let rows = fw.candidates_by_length(v, pts).map_err(to_py)?;
        drop(fw);
        let (c, lengths): (Vec<(u32, u32)>, Vec<f64>) = rows.into_iter().unzip();
        Ok((pairs_array(py, &c)?, array1(py, &lengths)?))
    }
    /// Returns (added (s, 2), deficiency, missing, None). A refused repair (missing > 0)
    /// or an interrupted one leaves the framework exactly as it was: the vehicle keeps
    /// its slot, so the last item (once the slot it was re-created in) is always None.
    #[pyo3(signature = (v, candidates, oracle = "auto"))]
    fn lose<'py>(
        &self,
        py: Python<'py>,
        v: u32,
        candidates: PyReadonlyArray2<'_, u32>,
        oracle: &str,
    ) -> PyResult<LossTuple<'py>> {
        let oracle = match oracle {
            "auto" => Oracle::Auto,
            "motions" => Oracle::Motions,
            other => return Err(invalid(format!("unknown oracle {other:?}"))),
        };
        let c = pairs(&candidates)?;
        let loss = self.detached_with(py, |fw, stop| fw.lose(v, &c, oracle, stop))?;
        Ok((
            pairs_array(py, &loss.added)?,
            loss.deficiency,
            loss.missing,
            None,
        ))
    }
}
