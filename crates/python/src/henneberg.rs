//! Random Henneberg formations and the recovery of a Henneberg sequence (2D).

use closeranks_core::henneberg::{self, Step};
use closeranks_core::memory::check_fits;
use closeranks_core::CoreError;
use numpy::{PyArray2, PyArrayMethods, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyTuple;

use crate::{detached, empty, pairs, pairs_array, to_py};

/// (points, links, steps).
type BuiltTuple<'py> = (
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<u32>>,
    Vec<Bound<'py, PyTuple>>,
);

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

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(random_henneberg, m)?)?;
    m.add_function(wrap_pyfunction!(recover_sequence_2d, m)?)
}
