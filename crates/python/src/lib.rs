//! Thin PyO3 binding of closeranks-core: argument conversion, error mapping, and
//! Ctrl-C. Core errors become the `closeranks.errors` exceptions, whose classes are
//! bound once when the module loads (a renamed class fails the import). Long work runs
//! without the GIL and polls for signals every few milliseconds, so Ctrl-C gives
//! KeyboardInterrupt (transactional operations roll back first). NumPy's C API is
//! initialised at import and output arrays come from `numpy.empty`, so no lookup or
//! allocation can panic later. Calls on one `Framework` from several threads take turns
//! (a lock inside it, waited for without the GIL).

use std::cell::RefCell;

mod operations;

mod analysis;

mod text;

mod scan;

mod numeric;

mod framework;

mod henneberg;

use framework::Framework;

use closeranks_core::memory::with_capacity;
use closeranks_core::{CoreError, Interrupt};
use numpy::{
    dtype, Element, PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyKeyboardInterrupt, PyRuntimeError, PyTypeError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::PyType;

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

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    let classes = ErrorClasses::load(py)?;
    let _ = ERRORS.set(py, classes);
    warm_up_numpy(py)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<Framework>()?;
    henneberg::register(m)?;
    operations::register(m)?;
    analysis::register(m)?;
    text::register(m)?;
    scan::register(m)?;
    numeric::register(m)?;
    Ok(())
}
