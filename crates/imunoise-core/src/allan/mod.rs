//! The Allan family of variances over a tau grid, with the noise type and
//! the equivalent degrees of freedom at every tau.
//!
//! [`analyze`] is the entry point: it integrates a rate series into phase
//! once (compensated, mean removed), then evaluates the chosen [`Kind`] at
//! every averaging factor in parallel, one pass over memory each. Memory
//! beyond the input is the phase series (one `f64` per sample); a phase
//! (angle) input that is contiguous is used in place.

pub mod edf;
pub mod grid;
pub mod kernels;
mod kind;
pub mod noise_id;
pub mod phase;
pub(crate) mod simd;
pub mod stream;

use ndarray::{ArrayView1, ArrayView2, Axis};
use rayon::prelude::*;

pub use kind::Kind;

use crate::Error;

/// What the samples are.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Input {
    /// Rate samples `y` (gyro rate, specific force, fractional frequency),
    /// each the average over one sample period.
    Rate,
    /// Integrated samples `x` (angle, velocity, phase in time units).
    Angle,
}

impl Input {
    /// Parses `rate` or `angle`.
    pub fn from_name(name: &str) -> Result<Input, Error> {
        match name {
            "rate" => Ok(Input::Rate),
            "angle" => Ok(Input::Angle),
            _ => Err(Error::InvalidParameter(format!(
                "unknown input {name:?}; choose rate (gyro rate, acceleration) \
                 or angle (integrated: angle, velocity, phase)"
            ))),
        }
    }
}

/// How the noise type behind each point's EDF is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NoiseChoice {
    /// Identified at every tau by the lag-1 autocorrelation.
    Auto,
    /// Given: the exponent `alpha` of the rate's power spectrum (2 .. -2).
    Fixed(i32),
}

/// Options of [`analyze`].
#[derive(Debug, Clone, Copy)]
pub struct Options {
    /// The variance to compute.
    pub kind: Kind,
    /// What the samples are.
    pub input: Input,
    /// Sample rate in Hz (`tau0 = 1/rate`).
    pub rate: f64,
    /// The noise type for the EDF.
    pub noise: NoiseChoice,
    /// Whether to identify the noise and compute the EDF at all.
    pub edf: bool,
}

/// One tau of the result.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Point {
    /// Averaging factor.
    pub m: usize,
    /// `m / rate`, seconds.
    pub tau: f64,
    /// Terms averaged.
    pub n: usize,
    /// The variance, in (input unit)^2 for rate input, (input unit / s)^2
    /// for angle input; for [`Kind::Time`] the time variance, in
    /// (angle unit)^2.
    pub var: f64,
    /// Noise exponent used for the EDF (`None` when no EDF was asked for).
    pub alpha: Option<i32>,
    /// Equivalent degrees of freedom (`None` when not asked for, or when
    /// the record is too short for the estimate).
    pub edf: Option<f64>,
}

fn check_rate(rate: f64) -> Result<(), Error> {
    if rate.is_finite() && rate > 0.0 {
        Ok(())
    } else {
        Err(Error::InvalidParameter(format!(
            "sample rate {rate} Hz is not a positive finite number; give the log's rate in Hz"
        )))
    }
}

/// The noise exponent at each factor: identified where the data allow,
/// otherwise carried over from the nearest shorter tau that had one
/// (Stable32 does the same with its B1 fallback), and 0 (white rate) when
/// none had; then clamped to the range where the estimator converges.
fn noise_exponents(x: &[f64], ms: &[usize], opts: &Options) -> Vec<i32> {
    let d = opts.kind.difference_order() as i32;
    let lowest = 2 - 2 * d;
    let raw: Vec<Option<i32>> = match opts.noise {
        NoiseChoice::Fixed(a) => vec![Some(a); ms.len()],
        NoiseChoice::Auto => noise_id::identify_many(x, ms),
    };
    let mut last = 0;
    raw.into_iter()
        .map(|a| {
            if let Some(a) = a {
                last = a;
            }
            last.clamp(lowest, 2)
        })
        .collect()
}

/// EDF of `kind` at factor `m` for noise exponent `alpha`.
pub(crate) fn edf_for(kind: Kind, alpha: i32, m: usize, n_phase: usize) -> Option<f64> {
    let d = kind.difference_order();
    match kind {
        Kind::Standard | Kind::Hadamard => edf::greenhall(alpha, d, m, n_phase, false, false),
        Kind::Overlapping | Kind::OverlappingHadamard => {
            edf::greenhall(alpha, d, m, n_phase, true, false)
        }
        Kind::Modified | Kind::Time => edf::greenhall(alpha, d, m, n_phase, true, true),
        Kind::Total => edf::total(alpha, m, n_phase),
    }
}

/// Evaluates the variance on a phase series at the given factors.
fn on_phase(x: &[f64], scale: f64, ms: &[usize], opts: &Options) -> Result<Vec<Point>, Error> {
    let tau0 = 1.0 / opts.rate;
    let mut ms: Vec<usize> = ms
        .iter()
        .copied()
        .filter(|&m| opts.kind.terms(x.len(), m).is_some())
        .collect();
    ms.sort_unstable();
    ms.dedup();
    if ms.is_empty() {
        let needed = match opts.kind {
            Kind::Hadamard | Kind::OverlappingHadamard => 4,
            _ => 3,
        };
        return Err(Error::TooShort {
            samples: x
                .len()
                .saturating_sub(usize::from(opts.input == Input::Rate)),
            needed,
            what: format!(
                "the {} variance at the shortest tau asked for",
                opts.kind.name()
            ),
        });
    }
    let sums = kernels::mean_squares(x, &ms, opts.kind);
    let points: Vec<Point> = ms
        .iter()
        .zip(sums)
        .map(|(&m, (ms_, n))| {
            let mut var = ms_ * scale / kernels::normaliser(opts.kind, m);
            let tau = m as f64 * tau0;
            if opts.kind == Kind::Time {
                var *= tau * tau / 3.0;
            }
            Point {
                m,
                tau,
                n,
                var,
                alpha: None,
                edf: None,
            }
        })
        .collect();
    let mut points = points;
    if opts.edf {
        let alphas = noise_exponents(x, &ms, opts);
        for (p, a) in points.iter_mut().zip(alphas) {
            p.alpha = Some(a);
            p.edf = edf_for(opts.kind, a, p.m, x.len());
        }
    }
    Ok(points)
}

/// Allan-family variance of one series at the averaging factors `ms`.
///
/// `ms` need not be sorted; duplicates are merged and factors too large for
/// the data are dropped (see [`Kind::terms`]). It is an error when none
/// remains.
pub fn analyze(
    data: ArrayView1<'_, f64>,
    ms: &[usize],
    opts: &Options,
) -> Result<Vec<Point>, Error> {
    with_phase_buffer(|buf| analyze_in(data, ms, opts, buf))
}

/// [`analyze`] with `buf` for the phase of rate input (reused from channel
/// to channel, see [`phase::integrate_rate_into`]).
fn analyze_in(
    data: ArrayView1<'_, f64>,
    ms: &[usize],
    opts: &Options,
    buf: &mut Vec<f64>,
) -> Result<Vec<Point>, Error> {
    check_rate(opts.rate)?;
    if ms.contains(&0) {
        return Err(Error::InvalidParameter(
            "an averaging factor of 0 samples was asked for; taus must be at least 1/rate".into(),
        ));
    }
    match opts.input {
        Input::Rate => {
            phase::integrate_rate_into(data, buf)?;
            on_phase(buf, 1.0, ms, opts)
        }
        Input::Angle => {
            let x = phase::angle_series(data)?;
            on_phase(&x, opts.rate * opts.rate, ms, opts)
        }
    }
}

/// [`analyze`] for every column of `(n_samples, n_channels)` data, the
/// channels in parallel. The first failing channel's error is returned,
/// wrapped with its index.
pub fn analyze_columns(
    data: ArrayView2<'_, f64>,
    ms: &[usize],
    opts: &Options,
) -> Result<Vec<Vec<Point>>, Error> {
    let cols: Vec<ArrayView1<'_, f64>> = data.axis_iter(Axis(1)).collect();
    cols.into_par_iter()
        .enumerate()
        .map(|(c, col)| {
            with_phase_buffer(|buf| analyze_in(col, ms, opts, buf)).map_err(|e| Error::InChannel {
                channel: c,
                source: Box::new(e),
            })
        })
        .collect()
}

/// Largest phase buffer a thread keeps between calls, bytes: a log of up
/// to 8e6 samples a channel reuses its memory from call to call.
const KEEP_PHASE: usize = 64 << 20;

std::thread_local! {
    /// Each thread's phase buffer, kept for the next channel and call.
    static PHASE: std::cell::RefCell<Vec<f64>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// `f` with this thread's phase buffer: memory already mapped and written
/// (fresh memory costs a page fault every 4 KiB, and on a virtual machine
/// often the host's work too). A thread that is inside `f` already (rayon
/// runs another channel on a thread waiting in a nested parallel loop)
/// gets a fresh buffer instead; one above [`KEEP_PHASE`] is let go after.
fn with_phase_buffer<T>(f: impl FnOnce(&mut Vec<f64>) -> T) -> T {
    PHASE.with(|cell| match cell.try_borrow_mut() {
        Ok(mut buf) => {
            let out = f(&mut buf);
            if buf.capacity() * std::mem::size_of::<f64>() > KEEP_PHASE {
                *buf = Vec::new();
            }
            out
        }
        Err(_) => f(&mut Vec::new()),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array2;

    #[test]
    fn kept_phase_buffers_give_the_fresh_results() {
        // Calls of several lengths in a row, on the rayon pool (each
        // thread's kept buffer grows, shrinks and is reused) and on this
        // thread: every result equals that of a fresh buffer, bit for bit.
        let opts = Options {
            kind: Kind::Overlapping,
            input: Input::Rate,
            rate: 100.0,
            noise: NoiseChoice::Auto,
            edf: true,
        };
        let ms = [1, 2, 4, 10, 100];
        for (n, seed) in [
            (40_000, 0.37),
            (9_000, 0.11),
            (40_000, 0.73),
            (40_000, 0.29),
        ] {
            let data = Array2::from_shape_fn((n, 3), |(i, j)| {
                (i as f64 * seed + j as f64).sin() + 0.01 * (i % 7) as f64
            });
            let all = analyze_columns(data.view(), &ms, &opts).unwrap();
            for (j, got) in all.iter().enumerate() {
                let want = analyze_in(data.column(j), &ms, &opts, &mut Vec::new()).unwrap();
                assert_eq!(*got, want, "n {n} channel {j}");
                assert_eq!(analyze(data.column(j), &ms, &opts).unwrap(), want);
            }
        }
    }
}
