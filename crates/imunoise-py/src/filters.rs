//! Thin wrappers of `imunoise_core::filter`: numpy arrays in, flat numpy
//! arrays out (the Python side gives them their shapes), the GIL released
//! around every run, core errors mapped by [`crate::to_py`].
//!
//! Measurements arrive as `(n, channels, p)`; each channel is filtered on
//! its own, the channels in parallel.

use std::borrow::Cow;

use imunoise_core::filter::{
    self, adaptive, kalman,
    model::Model,
    particle::{self, Likelihood, Proposal},
    resample::{self, Resampler},
    rng,
};
use numpy::{IntoPyArray, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray3};
use pyo3::prelude::*;
use pyo3::types::PyTuple;

use crate::to_py;

/// The model's six arrays, as the Python `StateSpace` holds them.
type ModelArrays<'py> = (
    PyReadonlyArray2<'py, f64>,
    PyReadonlyArray2<'py, f64>,
    PyReadonlyArray2<'py, f64>,
    PyReadonlyArray2<'py, f64>,
    PyReadonlyArray1<'py, f64>,
    PyReadonlyArray2<'py, f64>,
);

fn model(m: &ModelArrays<'_>) -> PyResult<Model> {
    let a = m.0.as_array();
    let h = m.1.as_array();
    let (k, p) = (a.nrows(), h.nrows());
    let flat = |v: ndarray::ArrayView2<'_, f64>| v.iter().copied().collect::<Vec<f64>>();
    if a.ncols() != k || h.ncols() != k {
        return Err(to_py(&imunoise_core::Error::Shape(format!(
            "A is {}x{} and H is {}x{}: A must be square and H have as many columns",
            a.nrows(),
            a.ncols(),
            h.nrows(),
            h.ncols()
        ))));
    }
    Model::new(
        k,
        p,
        flat(a),
        flat(h),
        flat(m.2.as_array()),
        flat(m.3.as_array()),
        m.4.as_array().iter().copied().collect(),
        flat(m.5.as_array()),
    )
    .map_err(|e| to_py(&e))
}

/// Each channel's `n x p` measurements, contiguous (borrowed when they
/// already are).
fn channels<'a>(z: &'a PyReadonlyArray3<'_, f64>, p: usize) -> PyResult<Vec<Cow<'a, [f64]>>> {
    let v = z.as_array();
    let (_, c, q) = v.dim();
    if q != p {
        return Err(to_py(&imunoise_core::Error::Shape(format!(
            "the measurements have {q} values a step; the model has {p} (H has {p} rows)"
        ))));
    }
    if c == 1 {
        if let Some(s) = v.to_slice() {
            return Ok(vec![Cow::Borrowed(s)]);
        }
    }
    Ok((0..c)
        .map(|j| {
            Cow::Owned(
                v.index_axis(ndarray::Axis(1), j)
                    .iter()
                    .copied()
                    .collect::<Vec<f64>>(),
            )
        })
        .collect())
}

fn tuple<'py>(py: Python<'py>, items: Vec<Bound<'py, PyAny>>) -> PyResult<Bound<'py, PyTuple>> {
    PyTuple::new(py, items)
}

fn kalman_tuple(
    py: Python<'_>,
    o: kalman::Output,
    x: Vec<f64>,
    cov: Vec<f64>,
) -> PyResult<Bound<'_, PyTuple>> {
    tuple(
        py,
        vec![
            x.into_pyarray(py).into_any(),
            cov.into_pyarray(py).into_any(),
            o.innovations.into_pyarray(py).into_any(),
            o.innovation_var.into_pyarray(py).into_any(),
            o.loglik.into_pyobject(py)?.into_any(),
            o.missing.into_pyarray(py).into_any(),
        ],
    )
}

/// The Kalman filter (or, with `smooth`, the RTS smoother) of every channel
/// of `z` `(n, channels, p)`: per channel `(x, P, innovations, S, loglik,
/// missing)`, flat.
#[pyfunction]
#[pyo3(signature = (z, a, h, q, r, x0, p0, skip_missing=false, steady_state=false, smooth=false))]
#[allow(clippy::too_many_arguments)]
pub fn kalman_filter<'py>(
    py: Python<'py>,
    z: PyReadonlyArray3<'py, f64>,
    a: PyReadonlyArray2<'py, f64>,
    h: PyReadonlyArray2<'py, f64>,
    q: PyReadonlyArray2<'py, f64>,
    r: PyReadonlyArray2<'py, f64>,
    x0: PyReadonlyArray1<'py, f64>,
    p0: PyReadonlyArray2<'py, f64>,
    skip_missing: bool,
    steady_state: bool,
    smooth: bool,
) -> PyResult<Vec<Bound<'py, PyTuple>>> {
    let m = model(&(a, h, q, r, x0, p0))?;
    let zs = channels(&z, m.p)?;
    let refs: Vec<&[f64]> = zs.iter().map(AsRef::as_ref).collect();
    let opts = kalman::Options {
        skip_missing,
        steady_state,
    };
    let outs = py
        .detach(|| {
            filter::per_channel(&refs, |zc| {
                if smooth {
                    kalman::smooth(&m, zc, opts).map(|s| (s.filtered, s.x, s.cov))
                } else {
                    kalman::filter(&m, zc, opts, false).map(|mut o| {
                        let (x, cov) = (std::mem::take(&mut o.x), std::mem::take(&mut o.cov));
                        (o, x, cov)
                    })
                }
            })
        })
        .map_err(|e| to_py(&e))?;
    outs.into_iter()
        .map(|(o, x, cov)| kalman_tuple(py, o, x, cov))
        .collect()
}

/// The steady-state gain `K` (`k x p`, flat) of the model, `None` when the
/// Riccati recursion does not settle.
#[pyfunction]
pub fn kalman_gain(
    a: PyReadonlyArray2<'_, f64>,
    h: PyReadonlyArray2<'_, f64>,
    q: PyReadonlyArray2<'_, f64>,
    r: PyReadonlyArray2<'_, f64>,
    x0: PyReadonlyArray1<'_, f64>,
    p0: PyReadonlyArray2<'_, f64>,
) -> PyResult<Option<Vec<f64>>> {
    let m = model(&(a, h, q, r, x0, p0))?;
    Ok(kalman::steady_state(&m).map(|s| s.gain))
}

/// The adaptive Kalman filter of every channel: per channel `(x, P,
/// innovations, S, loglik, missing, R trace, Q trace)`, flat.
#[pyfunction]
#[pyo3(signature = (z, a, h, q, r, x0, p0, method, forgetting, window, estimate_r, estimate_q,
                    skip_missing=false))]
#[allow(clippy::too_many_arguments)]
pub fn adaptive_filter<'py>(
    py: Python<'py>,
    z: PyReadonlyArray3<'py, f64>,
    a: PyReadonlyArray2<'py, f64>,
    h: PyReadonlyArray2<'py, f64>,
    q: PyReadonlyArray2<'py, f64>,
    r: PyReadonlyArray2<'py, f64>,
    x0: PyReadonlyArray1<'py, f64>,
    p0: PyReadonlyArray2<'py, f64>,
    method: &str,
    forgetting: f64,
    window: usize,
    estimate_r: bool,
    estimate_q: bool,
    skip_missing: bool,
) -> PyResult<Vec<Bound<'py, PyTuple>>> {
    let m = model(&(a, h, q, r, x0, p0))?;
    let method = match method {
        "sage_husa" => adaptive::Method::SageHusa { forgetting },
        "innovation" => adaptive::Method::Innovation { window },
        other => {
            return Err(to_py(&imunoise_core::Error::InvalidParameter(format!(
                "unknown adaptive method {other:?}; choose one of sage_husa, innovation"
            ))))
        }
    };
    let opts = adaptive::Options {
        method,
        estimate_r,
        estimate_q,
        skip_missing,
    };
    let zs = channels(&z, m.p)?;
    let refs: Vec<&[f64]> = zs.iter().map(AsRef::as_ref).collect();
    let outs = py
        .detach(|| filter::per_channel(&refs, |zc| adaptive::filter(&m, zc, opts)))
        .map_err(|e| to_py(&e))?;
    outs.into_iter()
        .map(|mut o| {
            let (x, cov) = (
                std::mem::take(&mut o.filter.x),
                std::mem::take(&mut o.filter.cov),
            );
            let t = kalman_tuple(py, o.filter, x, cov)?;
            let mut items: Vec<Bound<'py, PyAny>> = t.iter().collect();
            items.push(o.r_trace.into_pyarray(py).into_any());
            items.push(o.q_trace.into_pyarray(py).into_any());
            tuple(py, items)
        })
        .collect()
}

/// The particle filter over every channel, `runs` times each with the
/// streams `(seed, channel, run)`: channel-major list of `(x, P,
/// innovations, S, ess, resampled, loglik, missing)`, flat.
#[pyfunction]
#[pyo3(signature = (z, a, h, q, r, x0, p0, particles, resampler, ess_threshold, proposal,
                    likelihood, df, seed, runs=1, skip_missing=false))]
#[allow(clippy::too_many_arguments)]
pub fn particle_filter<'py>(
    py: Python<'py>,
    z: PyReadonlyArray3<'py, f64>,
    a: PyReadonlyArray2<'py, f64>,
    h: PyReadonlyArray2<'py, f64>,
    q: PyReadonlyArray2<'py, f64>,
    r: PyReadonlyArray2<'py, f64>,
    x0: PyReadonlyArray1<'py, f64>,
    p0: PyReadonlyArray2<'py, f64>,
    particles: usize,
    resampler: &str,
    ess_threshold: f64,
    proposal: &str,
    likelihood: &str,
    df: f64,
    seed: u64,
    runs: usize,
    skip_missing: bool,
) -> PyResult<Vec<Bound<'py, PyTuple>>> {
    let m = model(&(a, h, q, r, x0, p0))?;
    let opts = particle::Options {
        particles,
        resampler: Resampler::from_name(resampler).map_err(|e| to_py(&e))?,
        ess_threshold,
        proposal: Proposal::from_name(proposal).map_err(|e| to_py(&e))?,
        likelihood: Likelihood::from_name(likelihood, df).map_err(|e| to_py(&e))?,
        skip_missing,
    };
    let zs = channels(&z, m.p)?;
    let refs: Vec<&[f64]> = zs.iter().map(AsRef::as_ref).collect();
    let outs = py
        .detach(|| particle::run_many(&m, &refs, runs, &opts, seed))
        .map_err(|e| to_py(&e))?;
    outs.into_iter()
        .map(|o| {
            tuple(
                py,
                vec![
                    o.x.into_pyarray(py).into_any(),
                    o.cov.into_pyarray(py).into_any(),
                    o.innovations.into_pyarray(py).into_any(),
                    o.innovation_var.into_pyarray(py).into_any(),
                    o.ess.into_pyarray(py).into_any(),
                    o.resampled.into_pyarray(py).into_any(),
                    o.loglik.into_pyobject(py)?.into_any(),
                    o.missing.into_pyarray(py).into_any(),
                ],
            )
        })
        .collect()
}

/// `m` ancestor indices of particles weighted `weights` with the named
/// scheme, from the stream `(seed, 0, 0)`.
#[pyfunction]
pub fn resample_indices<'py>(
    py: Python<'py>,
    weights: PyReadonlyArray1<'py, f64>,
    m: usize,
    method: &str,
    seed: u64,
) -> PyResult<Bound<'py, numpy::PyArray1<u64>>> {
    let method = Resampler::from_name(method).map_err(|e| to_py(&e))?;
    let w: Vec<f64> = weights.as_array().iter().copied().collect();
    let mut s = rng::stream(seed, 0, 0);
    let idx = py
        .detach(|| resample::resample(method, &w, m, &mut s))
        .map_err(|e| to_py(&e))?;
    Ok(idx
        .into_iter()
        .map(|i| i as u64)
        .collect::<Vec<u64>>()
        .into_pyarray(py))
}

/// Names of the resampling schemes.
#[pyfunction]
pub fn resamplers() -> Vec<&'static str> {
    Resampler::ALL.iter().map(|(_, n)| *n).collect()
}

/// Registers the filter functions in `_core`.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(kalman_filter, m)?)?;
    m.add_function(wrap_pyfunction!(kalman_gain, m)?)?;
    m.add_function(wrap_pyfunction!(adaptive_filter, m)?)?;
    m.add_function(wrap_pyfunction!(particle_filter, m)?)?;
    m.add_function(wrap_pyfunction!(resample_indices, m)?)?;
    m.add_function(wrap_pyfunction!(resamplers, m)?)?;
    Ok(())
}
