//! Binding of the whole-formation analyses: global rigidity, redundancy, rigid
//! components in any dimension, robustness maps. Every function takes the formation's
//! `Framework` (its slots and generic coordinates), copies what it needs and releases
//! the GIL for the work.

use closeranks_core::components::{self, Semantics};
use closeranks_core::framework::Oracle;
use closeranks_core::instance::Instance;
use closeranks_core::redundancy::{self, Kind, Method, Safety};
use closeranks_core::robustness::{self, LossRecord};
use closeranks_core::stress::{self, GlobalRigidity};
use closeranks_core::CoreError;
use numpy::{PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::framework::Framework;
use crate::{array1, detached, pairs, pairs_array, to_py};

fn instance(py: Python<'_>, fw: &Framework) -> PyResult<Instance> {
    let f = fw.lock(py)?;
    Instance::new(
        f.dim(),
        f.coords(),
        &f.graph().vertices(),
        &f.graph().edges(),
    )
    .map_err(to_py)
}

/// The option named `name` among `options`, or an error naming `what` and the choices.
fn choice<T: Copy>(what: &str, name: &str, options: &[(&str, T)]) -> PyResult<T> {
    match options.iter().find(|(n, _)| *n == name) {
        Some(&(_, value)) => Ok(value),
        None => {
            let names: Vec<String> = options.iter().map(|(n, _)| format!("'{n}'")).collect();
            Err(to_py(CoreError::Invalid(format!(
                "unknown {what} {name:?} (use {})",
                names.join(", ")
            ))))
        }
    }
}

fn method(name: &str) -> PyResult<Method> {
    choice(
        "method",
        name,
        &[
            ("auto", Method::Auto),
            ("stress", Method::Stress),
            ("pebble", Method::Pebble),
        ],
    )
}

type SafetyResult<'py> = (bool, Bound<'py, PyArray1<bool>>, f64, &'static str);

fn safety_result<'py>(py: Python<'py>, s: &Safety) -> PyResult<SafetyResult<'py>> {
    Ok((
        s.rigid,
        array1(py, &s.safe)?,
        s.error_bound,
        s.method.as_str(),
    ))
}

fn global_dict<'py>(
    py: Python<'py>,
    r: &GlobalRigidity,
    method: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("globally_rigid", r.globally_rigid)?;
    d.set_item("rigid", r.rigid)?;
    d.set_item("certain", r.certain)?;
    d.set_item("error_bound", r.error_bound)?;
    d.set_item("reason", r.reason.as_str())?;
    d.set_item("stress_rank", r.stress_rank)?;
    d.set_item("needed_stress_rank", r.needed_stress_rank)?;
    d.set_item("stress_dimension", r.stress_dimension)?;
    d.set_item("witness", r.witness.clone())?;
    d.set_item("method", method)?;
    Ok(d)
}

/// Global rigidity: method "stress" (Gortler–Healy–Thurston, any dimension) or
/// "combinatorial" (2D: 3-connected and redundantly rigid). Returns a dict.
#[pyfunction]
#[pyo3(signature = (fw, method = "stress", seed = 0))]
fn global_rigidity<'py>(
    py: Python<'py>,
    fw: PyRef<'py, Framework>,
    method: &str,
    seed: u64,
) -> PyResult<Bound<'py, PyDict>> {
    let g = instance(py, &fw)?;
    let combinatorial = choice(
        "method",
        method,
        &[("stress", false), ("combinatorial", true)],
    )?;
    let r = if combinatorial {
        detached(py, |stop| stress::global_rigidity_2d(&g, stop))?
    } else {
        detached(py, |_| stress::global_rigidity_stress(&g, seed))?
    };
    global_dict(py, &r, method)
}

/// Per live vertex (in `fw.vertices()` order): is the formation rigid without it?
/// Returns (rigid, safe (n,) bool, error_bound, method used).
#[pyfunction]
#[pyo3(signature = (fw, method = "auto", seed = 0))]
fn vertex_safety<'py>(
    py: Python<'py>,
    fw: PyRef<'py, Framework>,
    method: &str,
    seed: u64,
) -> PyResult<SafetyResult<'py>> {
    let m = self::method(method)?;
    let g = instance(py, &fw)?;
    let s = detached(py, |stop| redundancy::vertex_safety(&g, m, seed, stop))?;
    safety_result(py, &s)
}

/// Per link (in `fw.edges()` order): is the formation rigid without it?
/// Returns (rigid, safe (m,) bool, error_bound, method used).
#[pyfunction]
#[pyo3(signature = (fw, method = "auto"))]
fn link_safety<'py>(
    py: Python<'py>,
    fw: PyRef<'py, Framework>,
    method: &str,
) -> PyResult<SafetyResult<'py>> {
    let m = self::method(method)?;
    let g = instance(py, &fw)?;
    let s = detached(py, |stop| redundancy::link_safety(&g, m, stop))?;
    safety_result(py, &s)
}

/// Rigid after removing any at most `k` vertices (kind "vertex") or links ("link")?
/// Returns a dict: holds, witness (slots, or (w, 2) slot pairs; None when it holds),
/// nodes, error_bound, method, by_degree.
#[pyfunction]
#[pyo3(signature = (fw, k, kind, method = "auto", seed = 0))]
fn redundantly_rigid<'py>(
    py: Python<'py>,
    fw: PyRef<'py, Framework>,
    k: usize,
    kind: &str,
    method: &str,
    seed: u64,
) -> PyResult<Bound<'py, PyDict>> {
    let kind = choice(
        "kind",
        kind,
        &[("vertex", Kind::Vertex), ("link", Kind::Link)],
    )?;
    let m = self::method(method)?;
    let g = instance(py, &fw)?;
    let r = detached(py, |stop| {
        redundancy::redundantly_rigid(&g, k, kind, m, seed, stop)
    })?;
    let d = PyDict::new(py);
    d.set_item("holds", r.holds)?;
    match (&r.witness, kind) {
        (None, _) => d.set_item("witness", py.None())?,
        (Some(w), Kind::Vertex) => d.set_item(
            "witness",
            w.iter().map(|&v| g.slot(v)).collect::<Vec<u32>>(),
        )?,
        (Some(w), Kind::Link) => {
            let e: Vec<(u32, u32)> = w.iter().map(|&i| g.edge_slots(i as usize)).collect();
            d.set_item("witness", pairs_array(py, &e)?)?
        }
    }
    d.set_item("nodes", r.nodes)?;
    d.set_item("error_bound", r.error_bound)?;
    d.set_item("method", r.method.as_str())?;
    d.set_item("by_degree", r.by_degree)?;
    Ok(d)
}

/// Rigid components in any dimension (semantics "induced": maximal vertex sets inducing
/// rigid subgraphs, PyRigi's; "closure": maximal sets rigid within the formation), lone
/// vehicles included. Returns (list of slot arrays, error_bound).
#[pyfunction]
#[pyo3(signature = (fw, semantics = "induced", seed = 0))]
fn rigid_components<'py>(
    py: Python<'py>,
    fw: PyRef<'py, Framework>,
    semantics: &str,
    seed: u64,
) -> PyResult<(Vec<Bound<'py, PyArray1<u32>>>, f64)> {
    let sem = choice(
        "semantics",
        semantics,
        &[
            ("induced", Semantics::Induced),
            ("closure", Semantics::Closure),
        ],
    )?;
    let g = instance(py, &fw)?;
    let c = detached(py, |stop| components::rigid_components(&g, sem, seed, stop))?;
    let sets = c
        .sets
        .iter()
        .map(|s| array1(py, &s.iter().map(|&v| g.slot(v)).collect::<Vec<u32>>()))
        .collect::<PyResult<Vec<_>>>()?;
    Ok((sets, c.error_bound))
}

/// Candidate lists from a flat (K, 2) array of pairs and offsets (len + 1).
fn split_lists(
    flat: &PyReadonlyArray2<'_, u32>,
    offsets: &PyReadonlyArray1<'_, u64>,
    count: usize,
) -> PyResult<Vec<Vec<(u32, u32)>>> {
    let all = pairs(flat)?;
    let off = offsets.as_array();
    if off.len() != count + 1 {
        return Err(to_py(CoreError::Invalid(format!(
            "{} offsets for {} lists",
            off.len(),
            count
        ))));
    }
    let mut out = Vec::with_capacity(count);
    for i in 0..count {
        let (a, b) = (off[i] as usize, off[i + 1] as usize);
        if a > b || b > all.len() {
            return Err(to_py(CoreError::Invalid(format!(
                "offsets {a}..{b} out of range"
            ))));
        }
        out.push(all[a..b].to_vec());
    }
    Ok(out)
}

type MapResult<'py> = (
    Bound<'py, PyArray2<u32>>,
    Bound<'py, PyArray1<u64>>,
    Bound<'py, PyArray1<u64>>,
    Bound<'py, PyArray1<u64>>,
);

fn map_result<'py>(py: Python<'py>, recs: &[LossRecord]) -> PyResult<MapResult<'py>> {
    let mut added = Vec::new();
    let mut offsets = Vec::with_capacity(recs.len() + 1);
    offsets.push(0u64);
    for r in recs {
        added.extend_from_slice(&r.added);
        offsets.push(added.len() as u64);
    }
    let deficiency: Vec<u64> = recs.iter().map(|r| r.deficiency as u64).collect();
    let missing: Vec<u64> = recs.iter().map(|r| r.missing as u64).collect();
    Ok((
        pairs_array(py, &added)?,
        array1(py, &offsets)?,
        array1(py, &deficiency)?,
        array1(py, &missing)?,
    ))
}

/// What losing each vehicle alone would do (lose, record, undo on one working copy).
/// `candidates` (K, 2) with `offsets` (len(vehicles) + 1): each vehicle's candidate links
/// in cost order; `positions` (n_slots, 2), optional, orders the work (2D, see the core).
/// Returns (added (A, 2), added_offsets, deficiency, missing).
#[pyfunction]
#[pyo3(signature = (fw, vehicles, candidates, offsets, oracle = "auto", positions = None))]
fn vehicle_loss_map<'py>(
    py: Python<'py>,
    fw: PyRef<'py, Framework>,
    vehicles: PyReadonlyArray1<'py, u32>,
    candidates: PyReadonlyArray2<'py, u32>,
    offsets: PyReadonlyArray1<'py, u64>,
    oracle: &str,
    positions: Option<PyReadonlyArray2<'py, f64>>,
) -> PyResult<MapResult<'py>> {
    let oracle = choice(
        "oracle",
        oracle,
        &[("auto", Oracle::Auto), ("motions", Oracle::Motions)],
    )?;
    let v: Vec<u32> = vehicles.as_array().to_vec();
    let lists = split_lists(&candidates, &offsets, v.len())?;
    let pts: Option<Vec<f64>> = positions.map(|p| p.as_array().iter().copied().collect());
    let inner = fw.settled(py)?.clone();
    let recs = detached(py, |stop| {
        robustness::vehicle_loss_map(&inner, &v, &lists, oracle, pts.as_deref(), stop)
    })?;
    map_result(py, &recs)
}

/// What the failure of each link alone would need; as `vehicle_loss_map`.
#[pyfunction]
fn link_loss_map<'py>(
    py: Python<'py>,
    fw: PyRef<'py, Framework>,
    links: PyReadonlyArray2<'py, u32>,
    candidates: PyReadonlyArray2<'py, u32>,
    offsets: PyReadonlyArray1<'py, u64>,
) -> PyResult<MapResult<'py>> {
    let l = pairs(&links)?;
    let lists = split_lists(&candidates, &offsets, l.len())?;
    let inner = fw.settled(py)?.clone();
    let recs = detached(py, |stop| {
        robustness::link_loss_map(&inner, &l, &lists, stop)
    })?;
    map_result(py, &recs)
}

/// The probability bound of a wrong "not globally rigid" from the stress test.
#[pyfunction]
fn stress_test_error_bound(dim: usize, n: usize) -> f64 {
    stress::stress_test_error_bound(dim, n)
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(global_rigidity, m)?)?;
    m.add_function(wrap_pyfunction!(vertex_safety, m)?)?;
    m.add_function(wrap_pyfunction!(link_safety, m)?)?;
    m.add_function(wrap_pyfunction!(redundantly_rigid, m)?)?;
    m.add_function(wrap_pyfunction!(rigid_components, m)?)?;
    m.add_function(wrap_pyfunction!(vehicle_loss_map, m)?)?;
    m.add_function(wrap_pyfunction!(link_loss_map, m)?)?;
    m.add_function(wrap_pyfunction!(stress_test_error_bound, m)?)?;
    Ok(())
}
