//! `step_summary` and `all_finite`: the core's one-pass figures for the
//! timing report of a recording.

use imunoise_core::timing;
use numpy::{PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;

/// The steps of the time column `t` ((n,) float64, contiguous), in one pass
/// on all cores: `(steps, first_nonfinite, min, max, backward,
/// first_backward, std)`, the indices `None` when there is none (see
/// `imunoise_core::timing::Steps`).
#[pyfunction]
#[allow(clippy::type_complexity)]
pub fn step_summary(
    py: Python<'_>,
    t: PyReadonlyArray1<'_, f64>,
) -> PyResult<(usize, Option<usize>, f64, f64, usize, Option<usize>, f64)> {
    let t = t.as_slice()?;
    let s = py.detach(|| timing::steps(t));
    Ok((
        s.steps,
        s.first_nonfinite,
        s.min,
        s.max,
        s.backward,
        s.first_backward,
        s.std(),
    ))
}

/// True when the 2-D float64 `values` hold no NaN nor infinity, on all
/// cores (any memory order).
#[pyfunction]
pub fn all_finite(py: Python<'_>, values: PyReadonlyArray2<'_, f64>) -> bool {
    let view = values.as_array();
    if let Some(flat) = view.as_slice_memory_order() {
        return py.detach(|| timing::all_finite(&[flat]));
    }
    let columns: Option<Vec<&[f64]>> = view.columns().into_iter().map(|c| c.to_slice()).collect();
    match columns {
        Some(columns) => py.detach(|| timing::all_finite(&columns)),
        None => view.iter().all(|v| v.is_finite()),
    }
}
