//! JSON text of a formation file's two big members, spliced from the JSON text of flat
//! number arrays (which orjson writes from NumPy in C, floats as the shortest text that
//! reads back the same): `"vehicles"` (`[{"id":0,"position":[x,y]},...]`) and `"links"`
//! (`[[a,b],...]`). One pass over the bytes, without a Python object per vehicle or link
//! (the per-vehicle records took most of a save at 10^6 vehicles). No number is
//! parsed or formatted here; `closeranks.io.writer` chooses when to use these.

use closeranks_core::memory::with_capacity;
use pyo3::prelude::*;
use pyo3::types::PyBytes;

use super::{invalid, to_py};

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

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(json_vehicles, m)?)?;
    m.add_function(wrap_pyfunction!(json_pairs, m)?)?;
    Ok(())
}
