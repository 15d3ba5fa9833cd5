//! `imunoise._core`: thin `PyO3` wrappers over `imunoise-core`.
//!
//! Each function converts numpy arrays to views, releases the GIL around
//! the core call, and maps the core's `Error` onto the exception classes of
//! `imunoise.errors`. No numerics live here.

use imunoise_core::allan::{
    self as core_allan, grid::Grid, Input, Kind, NoiseChoice, Options, Point,
};
use imunoise_core::simulate::Spec;
use imunoise_core::Error;
use numpy::{IntoPyArray, PyReadonlyArrayDyn};
use pyo3::prelude::*;

mod columns;
mod filters;
mod noise;
mod stream;
mod text;
mod timing;

mod errors {
    pyo3::import_exception!(imunoise.errors, NonFiniteError);
    pyo3::import_exception!(imunoise.errors, TooShortError);
    pyo3::import_exception!(imunoise.errors, InvalidParameterError);
    pyo3::import_exception!(imunoise.errors, ShapeError);
    pyo3::import_exception!(imunoise.errors, TextParseError);
}

/// The exception class for a core error, keeping its kind through the
/// channel wrapper.
pub(crate) fn to_py(err: &Error) -> PyErr {
    let msg = err.to_string();
    let mut inner = err;
    while let Error::InChannel { source, .. } = inner {
        inner = source;
    }
    match inner {
        Error::NonFinite { .. } | Error::NonFiniteMeasurement { .. } => {
            errors::NonFiniteError::new_err(msg)
        }
        Error::Shape(_) => errors::ShapeError::new_err(msg),
        Error::NotANumber {
            line,
            column,
            field,
        } => errors::TextParseError::new_err((msg, *line, Some(*column), field.clone())),
        Error::FieldCount { line, text, .. } => {
            errors::TextParseError::new_err((msg, *line, None::<usize>, text.clone()))
        }
        Error::TooShort { .. } => errors::TooShortError::new_err(msg),
        Error::InvalidParameter(_) | Error::NotPositiveDefinite(_) | Error::InChannel { .. } => {
            errors::InvalidParameterError::new_err(msg)
        }
    }
}

/// Per-channel columns of the result: m, tau, n, var, alpha, edf.
type Columns = (Vec<u64>, Vec<f64>, Vec<u64>, Vec<f64>, Vec<i64>, Vec<f64>);

fn columns(points: &[Point]) -> Columns {
    (
        points.iter().map(|p| p.m as u64).collect(),
        points.iter().map(|p| p.tau).collect(),
        points.iter().map(|p| p.n as u64).collect(),
        points.iter().map(|p| p.var).collect(),
        points
            .iter()
            .map(|p| p.alpha.map_or(i64::MIN, i64::from))
            .collect(),
        points.iter().map(|p| p.edf.unwrap_or(f64::NAN)).collect(),
    )
}

/// Allan-family variance of 1-D `(n,)` or 2-D `(n, channels)` float64 data.
///
/// Returns one tuple of arrays `(m, tau, n, var, alpha, edf)` per channel;
/// `alpha` is `i64::MIN` and `edf` NaN where no EDF was computed.
#[pyfunction]
#[pyo3(signature = (data, factors, kind, input, rate, alpha=None, edf=true))]
#[allow(clippy::too_many_arguments)]
fn allan<'py>(
    py: Python<'py>,
    data: PyReadonlyArrayDyn<'py, f64>,
    factors: Vec<usize>,
    kind: &str,
    input: &str,
    rate: f64,
    alpha: Option<i32>,
    edf: bool,
) -> PyResult<Vec<Bound<'py, pyo3::types::PyTuple>>> {
    let opts = Options {
        kind: Kind::from_name(kind).map_err(|e| to_py(&e))?,
        input: Input::from_name(input).map_err(|e| to_py(&e))?,
        rate,
        noise: alpha.map_or(NoiseChoice::Auto, NoiseChoice::Fixed),
        edf,
    };
    let view = data.as_array();
    let result = match view.ndim() {
        1 => {
            let v = view
                .into_dimensionality::<ndarray::Ix1>()
                .expect("ndim is 1");
            py.detach(|| core_allan::analyze(v, &factors, &opts).map(|p| vec![p]))
        }
        2 => {
            let v = view
                .into_dimensionality::<ndarray::Ix2>()
                .expect("ndim is 2");
            py.detach(|| core_allan::analyze_columns(v, &factors, &opts))
        }
        n => {
            return Err(errors::ShapeError::new_err(format!(
                "data has {n} dimensions; give (n_samples,) or (n_samples, n_channels)"
            )))
        }
    }
    .map_err(|e| to_py(&e))?;
    result.iter().map(|pts| columns_tuple(py, pts)).collect()
}

/// One channel's points as the tuple of arrays `(m, tau, n, var, alpha, edf)`.
fn columns_tuple<'py>(
    py: Python<'py>,
    pts: &[Point],
) -> PyResult<Bound<'py, pyo3::types::PyTuple>> {
    let (m, tau, n, var, a, e) = columns(pts);
    let items = [
        m.into_pyarray(py).into_any(),
        tau.into_pyarray(py).into_any(),
        n.into_pyarray(py).into_any(),
        var.into_pyarray(py).into_any(),
        a.into_pyarray(py).into_any(),
        e.into_pyarray(py).into_any(),
    ];
    pyo3::types::PyTuple::new(py, items)
}

/// Averaging factors of a named grid (`octave`, `decade`, `log`, `all`) for
/// a phase series of `n_phase` points.
#[pyfunction]
#[pyo3(signature = (grid, n_phase, per_decade=10))]
fn tau_factors(grid: &str, n_phase: usize, per_decade: u32) -> PyResult<Vec<usize>> {
    let g = match Grid::from_name(grid).map_err(|e| to_py(&e))? {
        Grid::Log { .. } => Grid::Log { per_decade },
        g => g,
    };
    Ok(g.factors(n_phase))
}

/// Greenhall EDF (see `imunoise_core::allan::edf::greenhall`); `None` when
/// the noise exponent is out of range for `d` or the record is too short.
#[pyfunction]
fn edf_greenhall(
    alpha: i32,
    d: u32,
    m: usize,
    n_phase: usize,
    overlapping: bool,
    modified: bool,
) -> Option<f64> {
    core_allan::edf::greenhall(alpha, d, m, n_phase, overlapping, modified)
}

/// Simulated channels as an `(samples, channels)` array (see
/// `imunoise_core::simulate::Spec` for the terms and their units).
#[pyfunction]
#[pyo3(signature = (rate, samples, seed, channels=1, bias=0.0, white=0.0, flicker=0.0,
                    flicker_band=None, random_walk=0.0, quantization=0.0, ramp=0.0,
                    ar=Vec::new(), ar_sigma=0.0, gauss_markov=None))]
#[allow(clippy::too_many_arguments)]
fn simulate(
    py: Python<'_>,
    rate: f64,
    samples: usize,
    seed: u64,
    channels: usize,
    bias: f64,
    white: f64,
    flicker: f64,
    flicker_band: Option<(f64, f64)>,
    random_walk: f64,
    quantization: f64,
    ramp: f64,
    ar: Vec<f64>,
    ar_sigma: f64,
    gauss_markov: Option<(f64, f64)>,
) -> PyResult<Bound<'_, numpy::PyArray2<f64>>> {
    let spec = Spec {
        rate,
        samples,
        bias,
        white,
        flicker,
        flicker_band,
        random_walk,
        quantization,
        ramp,
        ar,
        ar_sigma,
        gauss_markov,
    };
    let cols = py
        .detach(|| imunoise_core::simulate::generate(&spec, seed, channels))
        .map_err(|e| to_py(&e))?;
    let mut out = ndarray::Array2::<f64>::zeros((samples, channels));
    for (c, col) in cols.iter().enumerate() {
        out.column_mut(c)
            .assign(&ndarray::ArrayView1::from(col.as_slice()));
    }
    Ok(out.into_pyarray(py))
}

/// Names of the Allan kinds, in documentation order.
#[pyfunction]
fn allan_kinds() -> Vec<&'static str> {
    Kind::ALL.iter().map(|(_, n)| *n).collect()
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(allan, m)?)?;
    m.add_function(wrap_pyfunction!(tau_factors, m)?)?;
    m.add_function(wrap_pyfunction!(edf_greenhall, m)?)?;
    m.add_function(wrap_pyfunction!(allan_kinds, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_class::<stream::AllanStream>()?;
    m.add_function(wrap_pyfunction!(text::parse_text, m)?)?;
    m.add_function(wrap_pyfunction!(columns::column_summary, m)?)?;
    m.add_function(wrap_pyfunction!(timing::step_summary, m)?)?;
    m.add_function(wrap_pyfunction!(timing::all_finite, m)?)?;
    filters::register(m)?;
    noise::register(m)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
