//! Thin PyO3 binding of closeranks-core: argument conversion, error mapping, and
//! Ctrl-C. Core errors become the `closeranks.errors` exceptions, whose classes are
//! bound once when the module loads (a renamed class fails the import). Long work runs
//! without the GIL and polls for signals every few milliseconds, so Ctrl-C gives
//! KeyboardInterrupt (transactional operations roll back first). NumPy's C API is
//! initialised at import and output arrays come from `numpy.empty`, so no lookup or
//! allocation can panic later. Calls on one `Framework` from several threads take turns
//! (a lock inside it, waited for without the GIL).

use std::cell::RefCell;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Mutex, MutexGuard, TryLockError};

mod operations;

mod analysis;

mod text;

mod scan;

mod numeric;

use closeranks_core::framework::{Framework as CoreFramework, Oracle};
use closeranks_core::henneberg::{self, Step};
use closeranks_core::memory::{check_fits, with_capacity};
use closeranks_core::{generic, CoreError, Interrupt};
use numpy::{
    dtype, Element, PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyKeyboardInterrupt, PyRuntimeError, PyTypeError};
use pyo3::prelude::*;
use pyo3::sync::{MutexExt, PyOnceLock};
use pyo3::types::{PyTuple, PyType};

/// The exception classes of `closeranks.errors` the core's errors map to.
struct ErrorClasses {
    formation: Py<PyType>,
    unknown_vehicle: Py<PyType>,
    invalid_link: Py<PyType>,
    invalid_step: Py<PyType>,
    not_rigid: Py<PyType>,
}

static ERRORS: PyOnceLock<ErrorClasses> = PyOnceLock::new();
static NUMPY_EMPTY: PyOnceLock<Py<PyAny>> = PyOnceLock::new();

impl ErrorClasses {
    /// Looks the classes up in `closeranks.errors` (the one place they are defined);
    /// each must be a FormationError.
    fn load(py: Python<'_>) -> PyResult<Self> {
        let module = py.import("closeranks.errors")?;
        let formation = module.getattr("FormationError")?.cast_into::<PyType>()?;
        let class = |name: &str| -> PyResult<Py<PyType>> {
            let c = module.getattr(name)?.cast_into::<PyType>()?;
            if !c.is_subclass(&formation)? {
                return Err(PyTypeError::new_err(format!(
                    "closeranks.errors.{name} must be a subclass of FormationError"
                )));
            }
            Ok(c.unbind())
        };
        Ok(ErrorClasses {
            unknown_vehicle: class("UnknownVehicleError")?,
            invalid_link: class("InvalidLinkError")?,
            invalid_step: class("InvalidStepError")?,
            not_rigid: class("NotRigidError")?,
            formation: formation.unbind(),
        })
    }
}

fn to_py(err: CoreError) -> PyErr {
    Python::attach(|py| {
        let Some(classes) = ERRORS.get(py) else {
            return PyRuntimeError::new_err(format!("closeranks._core is not initialised: {err}"));
        };
        let class = match &err {
            CoreError::NoSuchVertex(_) => &classes.unknown_vehicle,
            CoreError::NoSuchEdge(..) | CoreError::DuplicateEdge(..) | CoreError::SelfLoop(_) => {
                &classes.invalid_link
            }
            CoreError::InvalidStep(_) => &classes.invalid_step,
            CoreError::NotRigid(_) => &classes.not_rigid,
            CoreError::Interrupted => return PyKeyboardInterrupt::new_err(()),
            _ => &classes.formation,
        };
        PyErr::from_type(class.bind(py).clone(), (err.to_string(),))
    })
}

fn invalid(message: impl Into<String>) -> PyErr {
    to_py(CoreError::Invalid(message.into()))
}

/// Runs `work` without the GIL, polling for signals every few milliseconds of work: a
/// pending KeyboardInterrupt (or whatever a signal handler raised) stops the work and
/// is raised here.
fn detached<T: Send>(
    py: Python<'_>,
    work: impl FnOnce(&Interrupt) -> Result<T, CoreError> + Send,
) -> PyResult<T> {
    let (outcome, raised) = py.detach(|| {
        let raised: RefCell<Option<PyErr>> = RefCell::new(None);
        let poll = || {
            Python::attach(|py| match py.check_signals() {
                Ok(()) => false,
                Err(e) => {
                    *raised.borrow_mut() = Some(e);
                    true
                }
            })
        };
        let stop = Interrupt::new(&poll);
        let outcome = work(&stop);
        (outcome, raised.into_inner())
    });
    match outcome {
        Ok(t) => Ok(t),
        Err(CoreError::Interrupted) => {
            Err(raised.unwrap_or_else(|| PyKeyboardInterrupt::new_err(())))
        }
        Err(e) => Err(to_py(e)),
    }
}

/// A new C-contiguous array from `numpy.empty` (MemoryError, not a panic, if it
/// cannot be had).
fn empty<'py, T: Element, D: numpy::ndarray::Dimension>(
    py: Python<'py>,
    shape: impl IntoPyObject<'py>,
) -> PyResult<Bound<'py, numpy::PyArray<T, D>>> {
    let np_empty = NUMPY_EMPTY
        .get(py)
        .ok_or_else(|| PyRuntimeError::new_err("closeranks._core is not initialised"))?;
    let array = np_empty.bind(py).call1((shape, dtype::<T>(py)))?;
    Ok(array.cast_into::<numpy::PyArray<T, D>>()?)
}

fn array1<'py, T: Element + Copy>(
    py: Python<'py>,
    data: &[T],
) -> PyResult<Bound<'py, PyArray1<T>>> {
    let array = empty::<T, numpy::Ix1>(py, (data.len(),))?;
    array.try_readwrite()?.as_slice_mut()?.copy_from_slice(data);
    Ok(array)
}

fn pairs_array<'py>(py: Python<'py>, e: &[(u32, u32)]) -> PyResult<Bound<'py, PyArray2<u32>>> {
    let array = empty::<u32, numpy::Ix2>(py, (e.len(), 2))?;
    {
        let mut rw = array.try_readwrite()?;
        let out = rw.as_slice_mut()?;
        for (dst, &(a, b)) in out.chunks_exact_mut(2).zip(e) {
            dst[0] = a;
            dst[1] = b;
        }
    }
    Ok(array)
}

/// The rows of an (m, 2) array of pairs.
fn pairs(arr: &PyReadonlyArray2<'_, u32>) -> PyResult<Vec<(u32, u32)>> {
    let a = arr.as_array();
    if a.ncols() != 2 && a.nrows() != 0 {
        return Err(invalid(format!(
            "expected an (m, 2) array of pairs, got shape {:?}",
            arr.shape()
        )));
    }
    let mut out = with_capacity(a.nrows()).map_err(to_py)?;
    out.extend(a.rows().into_iter().map(|r| (r[0], r[1])));
    Ok(out)
}

/// Initialises NumPy's C API and the shared borrow checking now, while importing, so
/// that their lazy lookups cannot fail later (e.g. while an interrupt is pending).
fn warm_up_numpy(py: Python<'_>) -> PyResult<()> {
    // A signal already pending is raised here rather than inside NumPy's lookups.
    py.check_signals()?;
    let np_empty = py.import("numpy")?.getattr("empty")?.unbind();
    let _ = NUMPY_EMPTY.set(py, np_empty);
    let probe = PyArray1::<u32>::zeros(py, 1, false);
    drop(probe.try_readonly()?);
    drop(probe.try_readwrite()?);
    for ty in [
        dtype::<u32>(py),
        dtype::<u64>(py),
        dtype::<f64>(py),
        dtype::<bool>(py),
    ] {
        drop(ty);
    }
    Ok(())
}

/// (added links, deficiency, missing, always None).
type LossTuple<'py> = (Bound<'py, PyArray2<u32>>, usize, usize, Option<u32>);
/// (points, links, steps).
type BuiltTuple<'py> = (
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<u32>>,
    Vec<Bound<'py, PyTuple>>,
);

/// Graph and rigidity state of a formation, on vertex slots.
///
/// Frozen, with the core framework behind a lock: long work runs without the GIL, so
/// the GIL alone does not keep a second thread out, and the calls of several threads on
/// one framework take turns instead (a borrow flag would refuse them).
#[pyclass(module = "closeranks._core", frozen)]
struct Framework {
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
    fn lock(&self, py: Python<'_>) -> PyResult<MutexGuard<'_, CoreFramework>> {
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

/// Steps converted between two looks for signals.
const STEPS_PER_CHECK: usize = 10_000;

fn steps_to_py<'py>(py: Python<'py>, steps: &[Step]) -> PyResult<Vec<Bound<'py, PyTuple>>> {
    let mut out = Vec::new();
    out.try_reserve(steps.len())
        .map_err(|_| to_py(CoreError::TooLarge(format!("{} steps", steps.len()))))?;
    for (i, s) in steps.iter().enumerate() {
        if i % STEPS_PER_CHECK == STEPS_PER_CHECK - 1 {
            py.check_signals()?;
        }
        out.push(step_to_py(py, s)?);
    }
    Ok(out)
}

fn step_to_py<'py>(py: Python<'py>, s: &Step) -> PyResult<Bound<'py, PyTuple>> {
    match s {
        Step::Start { vertices } => PyTuple::new(
            py,
            [
                ("start").into_pyobject(py)?.into_any(),
                vertices.clone().into_pyobject(py)?.into_any(),
            ],
        ),
        Step::Add { vertex, links } => PyTuple::new(
            py,
            [
                ("add").into_pyobject(py)?.into_any(),
                vertex.into_pyobject(py)?.into_any(),
                links.clone().into_pyobject(py)?.into_any(),
            ],
        ),
        Step::Split {
            vertex,
            link,
            links,
        } => PyTuple::new(
            py,
            [
                ("split").into_pyobject(py)?.into_any(),
                vertex.into_pyobject(py)?.into_any(),
                (*link).into_pyobject(py)?.into_any(),
                links.clone().into_pyobject(py)?.into_any(),
            ],
        ),
    }
}

/// About how many bytes the Python objects of `n` steps take (tuples, lists, ints).
const PY_BYTES_PER_STEP: u128 = 400;

/// Random Henneberg formation: (points (n, d), edges (m, 2), steps). With
/// `conditioned` (geometric only), the best-conditioned attachments among the nearest.
#[pyfunction]
#[pyo3(signature = (n, dim, split_probability, geometric, seed, conditioned = false))]
fn random_henneberg<'py>(
    py: Python<'py>,
    n: usize,
    dim: usize,
    split_probability: f64,
    geometric: bool,
    seed: u64,
    conditioned: bool,
) -> PyResult<BuiltTuple<'py>> {
    if dim >= 2 && n >= dim {
        let bytes =
            henneberg::estimated_bytes(n, dim).saturating_add(n as u128 * PY_BYTES_PER_STEP);
        check_fits(&format!("a Henneberg formation of {n} vehicles"), bytes).map_err(to_py)?;
    }
    let built = detached(py, |stop| {
        let choice = match (geometric, conditioned) {
            (false, _) => henneberg::Choice::Uniform,
            (true, false) => henneberg::Choice::Nearest,
            (true, true) => henneberg::Choice::Conditioned,
        };
        henneberg::random_henneberg_with(n, dim, split_probability, choice, seed, stop)
    })?;
    let pts = empty::<f64, numpy::Ix2>(py, (n, dim))?;
    pts.try_readwrite()?
        .as_slice_mut()?
        .copy_from_slice(&built.points);
    let edges = pairs_array(py, &built.edges)?;
    drop(built.edges);
    Ok((pts, edges, steps_to_py(py, &built.steps)?))
}

/// A Henneberg sequence that builds the given Laman graph (2D).
#[pyfunction]
fn recover_sequence_2d<'py>(
    py: Python<'py>,
    n_slots: usize,
    vertices: Vec<u32>,
    edges: PyReadonlyArray2<'_, u32>,
) -> PyResult<Vec<Bound<'py, PyTuple>>> {
    let e = pairs(&edges)?;
    let steps = detached(py, |stop| {
        henneberg::recover_sequence_2d(n_slots, &vertices, &e, stop)
    })?;
    steps_to_py(py, &steps)
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    let classes = ErrorClasses::load(py)?;
    let _ = ERRORS.set(py, classes);
    warm_up_numpy(py)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<Framework>()?;
    m.add_function(wrap_pyfunction!(random_henneberg, m)?)?;
    m.add_function(wrap_pyfunction!(recover_sequence_2d, m)?)?;
    operations::register(m)?;
    analysis::register(m)?;
    text::register(m)?;
    scan::register(m)?;
    numeric::register(m)?;
    Ok(())
}
