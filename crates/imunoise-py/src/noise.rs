//! Thin wrappers of `imunoise_core::noise_fit`: the maximum-likelihood fit
//! of the noise terms, the BIC subset selection, the bootstrap refits and
//! the whole parametric bootstrap; and of the chi-squared quantile of
//! `imunoise_core::special`.
//! numpy arrays in and out, the GIL released around every fit, core errors
//! mapped by [`crate::to_py`].

use imunoise_core::noise_fit::{bootstrap, irls, select};
use imunoise_core::special::inverse;
use imunoise_core::Error;
use ndarray::Zip;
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

/// The parametric bootstrap: curves drawn from each point's chi-squared
/// law around `model` by the uniforms `u` (`(repetitions, groups)`, one a
/// group of points named by `group`), refitted on `f`: `(repetitions,
/// terms)`, the repetitions in parallel.
#[pyfunction]
#[pyo3(signature = (f, model, edf, group, u, iterations=irls::ITERATIONS))]
pub fn noise_bootstrap<'py>(
    py: Python<'py>,
    f: PyReadonlyArray2<'py, f64>,
    model: PyReadonlyArray1<'py, f64>,
    edf: PyReadonlyArray1<'py, f64>,
    group: PyReadonlyArray1<'py, i64>,
    u: PyReadonlyArray2<'py, f64>,
    iterations: usize,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let (f, model, edf, u) = (f.as_array(), model.as_array(), edf.as_array(), u.as_array());
    let group = groups(&group)?;
    let out = py
        .detach(|| bootstrap::parametric(f, model, edf, &group, u, iterations))
        .map_err(|e| to_py(&e))?;
    Ok(out.into_pyarray(py))
}

/// The chi-squared quantiles of a parametric bootstrap, `(repetitions,
/// points)`: `chi2_inv(u[b, group[i]], edf[i])` for the uniforms `u`
/// (`(repetitions, groups)`).
#[pyfunction]
pub fn noise_quantiles<'py>(
    py: Python<'py>,
    u: PyReadonlyArray2<'py, f64>,
    group: PyReadonlyArray1<'py, i64>,
    edf: PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let group = groups(&group)?;
    let (u, edf) = (u.as_array(), edf.as_array());
    let out = py
        .detach(|| bootstrap::quantiles(u, &group, edf))
        .map_err(|e| to_py(&e))?;
    Ok(out.into_pyarray(py))
}

/// Group numbers as indices, a negative one named.
fn groups(group: &PyReadonlyArray1<'_, i64>) -> PyResult<Vec<usize>> {
    group
        .as_array()
        .iter()
        .enumerate()
        .map(|(i, &g)| {
            usize::try_from(g).map_err(|_| {
                to_py(&Error::InvalidParameter(format!(
                    "group[{i}] is {g}; give group numbers >= 0"
                )))
            })
        })
        .collect()
}

/// The `u`-quantiles of the chi-squared laws with `df` degrees of freedom,
/// element by element (both `(n,)`); the conventions of
/// `scipy.stats.chi2.ppf` (NaN outside the domain).
#[pyfunction]
pub fn chi2_ppf<'py>(
    py: Python<'py>,
    u: PyReadonlyArray1<'py, f64>,
    df: PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let (u, df) = (u.as_array(), df.as_array());
    if u.len() != df.len() {
        return Err(to_py(&Error::Shape(format!(
            "df has {} values for {} probabilities; give one per probability",
            df.len(),
            u.len()
        ))));
    }
    let x = py.detach(|| {
        Zip::from(&u)
            .and(&df)
            .map_collect(|&u, &df| inverse::chi2_quantile(u, df))
    });
    Ok(x.into_pyarray(py))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(noise_wnnls, m)?)?;
    m.add_function(wrap_pyfunction!(noise_select, m)?)?;
    m.add_function(wrap_pyfunction!(noise_refit, m)?)?;
    m.add_function(wrap_pyfunction!(noise_bootstrap, m)?)?;
    m.add_function(wrap_pyfunction!(noise_quantiles, m)?)?;
    m.add_function(wrap_pyfunction!(chi2_ppf, m)?)?;
    Ok(())
}
