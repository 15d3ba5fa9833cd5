//! `column_summary`: the analysis's first pass over every channel.

use imunoise_core::columns::summarize_columns;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray2};
use pyo3::prelude::*;

use crate::errors;

/// The arrays of `column_summary`: mean, min, max, first non-finite index
/// (-1 for none), window means `(windows, channels)`.
type Arrays<'py> = (
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<i64>>,
    Bound<'py, PyArray2<f64>>,
);

/// Mean, extremes, first non-finite sample and `window`-sample averages of
/// every column of `(n_samples, n_channels)` float64 data, in parallel.
#[pyfunction]
#[allow(clippy::needless_pass_by_value)]
pub fn column_summary<'py>(
    py: Python<'py>,
    data: PyReadonlyArray2<'py, f64>,
    window: usize,
) -> PyResult<Arrays<'py>> {
    if window == 0 {
        return Err(errors::InvalidParameterError::new_err(
            "a window of 0 samples; give at least 1",
        ));
    }
    let view = data.as_array();
    let all = py.detach(|| summarize_columns(view, window));
    let k = all.len();
    let windows = all.first().map_or(0, |s| s.window_means.len());
    let means = Array2::from_shape_fn((windows, k), |(i, j)| all[j].window_means[i]);
    let pick = |f: fn(&imunoise_core::columns::Summary) -> f64| {
        all.iter().map(f).collect::<Vec<f64>>().into_pyarray(py)
    };
    let first: Vec<i64> = all
        .iter()
        .map(|s| s.first_nonfinite.map_or(-1, |i| i as i64))
        .collect();
    Ok((
        pick(|s| s.mean),
        pick(|s| s.min),
        pick(|s| s.max),
        first.into_pyarray(py),
        means.into_pyarray(py),
    ))
}
