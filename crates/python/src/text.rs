//! The big members of a formation file, between JSON and arrays, for
//! `closeranks.io`. Writing: `"vehicles"` (`[{"id":0,"position":[x,y]},...]`) and
//! `"links"` (`[[a,b],...]`) spliced from the JSON text of flat number arrays (which
//! orjson writes from NumPy in C, floats as the shortest text that reads back the same),
//! one pass over the bytes without a Python object per vehicle or link (the
//! per-vehicle records took most of a save at 10^6 vehicles); no number is parsed or
//! formatted here. Reading: the decoded lists of numbers as one array, in one pass that
//! checks every type exactly, or None for anything else (the Python layer then walks the
//! lists to name the problem).

use closeranks_core::memory::with_capacity;
use numpy::{PyArray2, PyArrayMethods};
use pyo3::intern;
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyFloat, PyInt, PyList};

use super::{empty, invalid, to_py};

/// The comma-separated numbers of a flat JSON array of numbers (`[1,2.5,3]`).
fn numbers<'a>(text: &'a [u8], what: &str) -> PyResult<Vec<&'a [u8]>> {
    let inner = match text {
        [b'[', inner @ .., b']'] => inner,
        _ => return Err(invalid(format!("{what}: expected a flat JSON array"))),
    };
    let mut out = with_capacity(inner.len() / 2 + 1).map_err(to_py)?;
    if !inner.is_empty() {
        out.extend(inner.split(|&b| b == b','));
    }
    Ok(out)
}

/// `[{"id":<id>,"position":[<dim coordinates>]},...]` from the flat JSON arrays `ids`
/// (n numbers) and `coords` (n * dim numbers, row by row).
#[pyfunction]
fn json_vehicles<'py>(
    py: Python<'py>,
    ids: &[u8],
    coords: &[u8],
    dim: usize,
) -> PyResult<Bound<'py, PyBytes>> {
    let (id_texts, xs) = (numbers(ids, "ids")?, numbers(coords, "coordinates")?);
    if dim == 0 || xs.len() != id_texts.len() * dim {
        return Err(invalid(format!(
            "{} coordinates for {} ids in dimension {dim}",
            xs.len(),
            id_texts.len()
        )));
    }
    let mut out =
        with_capacity::<u8>(ids.len() + coords.len() + 22 * id_texts.len()).map_err(to_py)?;
    py.detach(|| {
        out.push(b'[');
        for (i, (id, row)) in id_texts.iter().zip(xs.chunks_exact(dim)).enumerate() {
            if i > 0 {
                out.push(b',');
            }
            out.extend_from_slice(b"{\"id\":");
            out.extend_from_slice(id);
            out.extend_from_slice(b",\"position\":[");
            for (k, x) in row.iter().enumerate() {
                if k > 0 {
                    out.push(b',');
                }
                out.extend_from_slice(x);
            }
            out.extend_from_slice(b"]}");
        }
        out.push(b']');
    });
    Ok(PyBytes::new(py, &out))
}

/// `[[a,b],[c,d],...]` from the flat JSON array `[a,b,c,d,...]` (an even count).
#[pyfunction]
fn json_pairs<'py>(py: Python<'py>, values: &[u8]) -> PyResult<Bound<'py, PyBytes>> {
    let vs = numbers(values, "pairs")?;
    if vs.len() % 2 != 0 {
        return Err(invalid(format!("{} values do not make pairs", vs.len())));
    }
    let mut out = with_capacity::<u8>(values.len() + 2 * vs.len()).map_err(to_py)?;
    py.detach(|| {
        out.push(b'[');
        for (i, pair) in vs.chunks_exact(2).enumerate() {
            if i > 0 {
                out.push(b',');
            }
            out.push(b'[');
            out.extend_from_slice(pair[0]);
            out.push(b',');
            out.extend_from_slice(pair[1]);
            out.push(b']');
        }
        out.push(b']');
    });
    Ok(PyBytes::new(py, &out))
}

/// The rows of `rows` (a list of lists of `width` numbers) as one row-major vector, each
/// number read by `number` (None: not a number of the wanted kind); None when `rows`
/// or a row is not exactly a list of `width` such numbers.
fn rows_of<T>(
    rows: &Bound<'_, PyAny>,
    width: usize,
    number: impl Fn(&Bound<'_, PyAny>) -> Option<T>,
) -> PyResult<Option<Vec<T>>> {
    let Ok(rows) = rows.cast_exact::<PyList>() else {
        return Ok(None);
    };
    let mut out = with_capacity(rows.len().saturating_mul(width)).map_err(to_py)?;
    for row in rows.iter() {
        let Ok(row) = row.cast_exact::<PyList>() else {
            return Ok(None);
        };
        if row.len() != width {
            return Ok(None);
        }
        for x in row.iter() {
            match number(&x) {
                Some(v) => out.push(v),
                None => return Ok(None),
            }
        }
    }
    Ok(Some(out))
}

/// An (n, width) array of `values` (row-major).
pub(crate) fn table<'py, T: numpy::Element + Copy>(
    py: Python<'py>,
    values: &[T],
    width: usize,
) -> PyResult<Bound<'py, PyArray2<T>>> {
    let array = empty::<T, numpy::Ix2>(py, (values.len() / width.max(1), width))?;
    array
        .try_readwrite()?
        .as_slice_mut()?
        .copy_from_slice(values);
    Ok(array)
}

/// `rows` (lists of `width` Python floats and ints, nothing else: not bools) as an
/// (n, width) float64 array, ints rounded as `float()` does; None for anything else,
/// or an int too large for a float.
#[pyfunction]
fn float_rows<'py>(
    py: Python<'py>,
    rows: &Bound<'py, PyAny>,
    width: usize,
) -> PyResult<Option<Bound<'py, PyArray2<f64>>>> {
    rows_of(rows, width, coordinate)?
        .map(|values| table(py, &values, width))
        .transpose()
}

/// `rows` (lists of `width` Python ints within 64 bits, not bools) as an (n, width)
/// int64 array; None for anything else.
#[pyfunction]
fn int_rows<'py>(
    py: Python<'py>,
    rows: &Bound<'py, PyAny>,
    width: usize,
) -> PyResult<Option<Bound<'py, PyArray2<i64>>>> {
    let number = |x: &Bound<'_, PyAny>| {
        if x.is_exact_instance_of::<PyInt>() {
            x.extract::<i64>().ok()
        } else {
            None
        }
    };
    rows_of(rows, width, number)?
        .map(|values| table(py, &values, width))
        .transpose()
}

/// A float coordinate of a file (a Python float, or an int rounded as `float()` does);
/// None for anything else (a bool, a string, an int too large for a float).
fn coordinate(x: &Bound<'_, PyAny>) -> Option<f64> {
    if let Ok(f) = x.cast_exact::<PyFloat>() {
        Some(f.value())
    } else if x.is_exact_instance_of::<PyInt>() {
        x.extract::<f64>().ok()
    } else {
        None
    }
}

/// (the ids, the (n, dim) positions).
type VehicleTable<'py> = (Bound<'py, PyList>, Bound<'py, PyArray2<f64>>);

/// The `"id"`s (as they are) and the `"position"`s (an (n, dim) float64 array) of a
/// list of vehicle objects (dicts); None when anything is not exactly that: a vehicle
/// that is not a dict, a missing key, a position that is not a list of `dim` numbers.
#[pyfunction]
fn vehicle_table<'py>(
    py: Python<'py>,
    vehicles: &Bound<'py, PyAny>,
    dim: usize,
) -> PyResult<Option<VehicleTable<'py>>> {
    let Ok(vehicles) = vehicles.cast_exact::<PyList>() else {
        return Ok(None);
    };
    let mut ids = with_capacity(vehicles.len()).map_err(to_py)?;
    let mut rows = with_capacity(vehicles.len()).map_err(to_py)?;
    let (id_key, position_key) = (intern!(py, "id"), intern!(py, "position"));
    for v in vehicles.iter() {
        let Ok(v) = v.cast_exact::<PyDict>() else {
            return Ok(None);
        };
        match (v.get_item(id_key)?, v.get_item(position_key)?) {
            (Some(id), Some(p)) => {
                ids.push(id);
                rows.push(p);
            }
            _ => return Ok(None),
        }
    }
    let rows = PyList::new(py, rows)?;
    match rows_of(rows.as_any(), dim, coordinate)? {
        Some(values) => Ok(Some((PyList::new(py, ids)?, table(py, &values, dim)?))),
        None => Ok(None),
    }
}

/// Whether `values` is exactly the list `[0, 1, ..., n - 1]` of Python ints.
#[pyfunction]
fn is_index_range(values: &Bound<'_, PyAny>) -> bool {
    let Ok(values) = values.cast_exact::<PyList>() else {
        return false;
    };
    values.iter().enumerate().all(|(i, x)| {
        x.is_exact_instance_of::<PyInt>() && x.extract::<u64>().is_ok_and(|v| v == i as u64)
    })
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(json_vehicles, m)?)?;
    m.add_function(wrap_pyfunction!(json_pairs, m)?)?;
    m.add_function(wrap_pyfunction!(float_rows, m)?)?;
    m.add_function(wrap_pyfunction!(int_rows, m)?)?;
    m.add_function(wrap_pyfunction!(is_index_range, m)?)?;
    m.add_function(wrap_pyfunction!(vehicle_table, m)?)?;
    Ok(())
}
