//! Thin wrappers of `imunoise_core::noise_fit`: the maximum-likelihood fit
//! of the noise terms, the BIC subset selection and the bootstrap refits.
//! numpy arrays in and out, the GIL released around every fit, core errors
//! mapped by [`crate::to_py`].

use imunoise_core::noise_fit::{bootstrap, irls, select};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;

use crate::to_py;

/// `c >= 0` maximising the likelihood of `avar ~ (f c) chi2(edf) / edf`;
/// `f` is `(points, terms)`, the others `(points,)`.
#[pyfunction]
#[pyo3(signature = (f, avar, edf, start=None, iterations=irls::ITERATIONS))]
pub fn noise_wnnls<'py>(
    py: Python<'py>,
    f: PyReadonlyArray2<'py, f64>,
    avar: PyReadonlyArray1<'py, f64>,
    edf: PyReadonlyArray1<'py, f64>,
    start: Option<PyReadonlyArray1<'py, f64>>,
    iterations: usize,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let (f, avar, edf) = (f.as_array(), avar.as_array(), edf.as_array());
    let start = start.as_ref().map(PyReadonlyArray1::as_array);
    let c = py
        .detach(|| irls::wnnls(f, avar, edf, start, iterations))
        .map_err(|e| to_py(&e))?;
    Ok(c.into_pyarray(py))
}

/// The BIC choice among every subset of the columns of `f`: `(coef, used,
/// bic)` with `coef` and `used` of length `terms`.
#[pyfunction]
#[allow(clippy::type_complexity)]
pub fn noise_select<'py>(
    py: Python<'py>,
    f: PyReadonlyArray2<'py, f64>,
    avar: PyReadonlyArray1<'py, f64>,
    edf: PyReadonlyArray1<'py, f64>,
    infl: f64,
) -> PyResult<(Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<bool>>, f64)> {
    let (f, avar, edf) = (f.as_array(), avar.as_array(), edf.as_array());
    let s = py
        .detach(|| select::select(f, avar, edf, infl))
        .map_err(|e| to_py(&e))?;
    Ok((s.coef.into_pyarray(py), s.used.into_pyarray(py), s.bic))
}

/// The fit of every row of `draws` (`(draws, points)`), warm-started from
/// the model curve `start`: `(draws, terms)`, the rows in parallel.
#[pyfunction]
#[pyo3(signature = (f, draws, edf, start, iterations=irls::ITERATIONS))]
pub fn noise_refit<'py>(
    py: Python<'py>,
    f: PyReadonlyArray2<'py, f64>,
    draws: PyReadonlyArray2<'py, f64>,
    edf: PyReadonlyArray1<'py, f64>,
    start: PyReadonlyArray1<'py, f64>,
    iterations: usize,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let (f, draws) = (f.as_array(), draws.as_array());
    let (edf, start) = (edf.as_array(), start.as_array());
    let out = py
        .detach(|| bootstrap::refit(f, draws, edf, start, iterations))
        .map_err(|e| to_py(&e))?;
    Ok(out.into_pyarray(py))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(noise_wnnls, m)?)?;
    m.add_function(wrap_pyfunction!(noise_select, m)?)?;
    m.add_function(wrap_pyfunction!(noise_refit, m)?)?;
    Ok(())
}
