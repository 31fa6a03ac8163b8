//! Binding of the sparse triangular solves of `closeranks_core::triangular`: the
//! margin's inverse iteration runs them on the LU factors SuperLU computed, a whole
//! block of vectors per pass over the factors.

use closeranks_core::triangular::Triangular;
use numpy::{PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;

use super::{empty, invalid, to_py};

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
    m.add_class::<LUFactors>()
}
