//! Binding of the numerical kernels of the margin: the nested dissection order of
//! `closeranks_core::dissection`, and the sparse triangular solves of
//! `closeranks_core::triangular` that the inverse iteration runs on the LU factors
//! SuperLU computed, a whole block of vectors per pass over the factors.

use closeranks_core::dissection;
use closeranks_core::triangular::Triangular;
use numpy::{
    PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods,
};
use pyo3::prelude::*;

use super::{array1, detached, empty, invalid, pairs, to_py};

/// An elimination order of the vertices by geometric nested dissection, parts of at
/// most `leaf` vertices left whole.
#[pyfunction]
fn nested_dissection<'py>(
    py: Python<'py>,
    points: PyReadonlyArray2<'py, f64>,
    edges: PyReadonlyArray2<'py, u32>,
    leaf: usize,
) -> PyResult<Bound<'py, PyArray1<u32>>> {
    let dim = points.shape()[1];
    let coords = points.as_array().iter().copied().collect::<Vec<f64>>();
    let e = pairs(&edges)?;
    let order = detached(py, |_| {
        dissection::nested_dissection(dim, &coords, &e, leaf)
    })?;
    array1(py, &order)
}

/// The factors `L` (unit lower triangular) and `U` (upper triangular) of an LU.
#[pyclass(frozen, module = "closeranks._core")]
pub struct LUFactors {
    lower: Triangular,
    upper: Triangular,
}

fn triangular(
    lower: bool,
    indptr: &PyReadonlyArray1<'_, i64>,
    indices: &PyReadonlyArray1<'_, u32>,
    values: &PyReadonlyArray1<'_, f64>,
) -> PyResult<Triangular> {
    let pointers = indptr
        .as_slice()?
        .iter()
        .map(|&p| {
            usize::try_from(p).map_err(|_| invalid("triangular factor: a negative column pointer"))
        })
        .collect::<PyResult<Vec<usize>>>()?;
    Triangular::from_csc(
        lower,
        lower,
        &pointers,
        indices.as_slice()?,
        values.as_slice()?,
    )
    .map_err(to_py)
}

impl LUFactors {
    fn apply<'py>(
        &self,
        py: Python<'py>,
        b: &PyReadonlyArray2<'py, f64>,
        transposed: bool,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let (n, k) = (b.shape()[0], b.shape()[1]);
        let mut x = b.as_slice()?.to_vec();
        py.detach(|| {
            if transposed {
                self.upper.solve_transposed(&mut x, k)?;
                self.lower.solve_transposed(&mut x, k)
            } else {
                self.lower.solve(&mut x, k)?;
                self.upper.solve(&mut x, k)
            }
        })
        .map_err(to_py)?;
        let out = empty::<f64, numpy::Ix2>(py, (n, k))?;
        out.try_readwrite()?.as_slice_mut()?.copy_from_slice(&x);
        Ok(out)
    }
}

#[pymethods]
impl LUFactors {
    /// `L` (its diagonal taken as ones) and `U` in compressed sparse columns
    /// (`indptr` int64, `indices` uint32, `values` float64), diagonals included.
    #[new]
    fn new(
        l_indptr: PyReadonlyArray1<'_, i64>,
        l_indices: PyReadonlyArray1<'_, u32>,
        l_values: PyReadonlyArray1<'_, f64>,
        u_indptr: PyReadonlyArray1<'_, i64>,
        u_indices: PyReadonlyArray1<'_, u32>,
        u_values: PyReadonlyArray1<'_, f64>,
    ) -> PyResult<Self> {
        let lower = triangular(true, &l_indptr, &l_indices, &l_values)?;
        let upper = triangular(false, &u_indptr, &u_indices, &u_values)?;
        if lower.order() != upper.order() {
            return Err(invalid("L and U must have the same order"));
        }
        Ok(Self { lower, upper })
    }

    /// `(L U)^-1 B` for a C-contiguous block `B` of shape `(n, k)`.
    fn solve<'py>(
        &self,
        py: Python<'py>,
        b: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.apply(py, &b, false)
    }

    /// `(L U)^-T B` for a C-contiguous block `B` of shape `(n, k)`.
    fn solve_transposed<'py>(
        &self,
        py: Python<'py>,
        b: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        self.apply(py, &b, true)
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<LUFactors>()?;
    m.add_function(wrap_pyfunction!(nested_dissection, m)?)
}
