//! # imunoise-core
//!
//! The pure-Rust kernels behind imunoise: everything that runs once per
//! sample. No Python here; the `imunoise-py` crate wraps these functions for
//! the `imunoise._core` extension module.
//!
//! * [`allan`]: the Allan family of variances (standard, overlapping,
//!   modified, time, Hadamard, overlapping Hadamard, total) over a tau grid,
//!   with the lag-1 autocorrelation noise identification and the Greenhall
//!   equivalent degrees of freedom used for confidence intervals.
//! * [`columns`]: one pass over each channel for its mean, extremes,
//!   first non-finite sample and window averages.
//! * [`filter`]: Kalman (with RTS smoother and steady state), adaptive
//!   Kalman (Sage-Husa, innovation-based) and particle filters, and the
//!   resamplers, on a small dense linear Gaussian model.
//! * [`noise_fit`]: the constrained maximum-likelihood fit of the IEEE 952
//!   noise terms to an Allan variance curve (NNLS, reweighting, BIC term
//!   selection, bootstrap refits).
//! * [`sum`]: compensated summation, so that long logs keep their digits.
//! * [`text`]: delimited text of numbers parsed in parallel into columns.
//! * [`timing`]: one pass over a time column for a recording's timing report.
//!
//! ```
//! use imunoise_core::allan::{self, Input, Kind, NoiseChoice, Options};
//! use ndarray::Array1;
//!
//! // An alternating rate +1, -1, ...: OADEV(1) = sqrt(2) exactly.
//! let y = Array1::from_iter((0..1000).map(|k| if k % 2 == 0 { 1.0 } else { -1.0 }));
//! let opts = Options { kind: Kind::Overlapping, input: Input::Rate, rate: 1.0,
//!                      noise: NoiseChoice::Auto, edf: false };
//! let points = allan::analyze(y.view(), &[1, 2], &opts).unwrap();
//! assert!((points[0].var.sqrt() - 2f64.sqrt()).abs() < 1e-12);
//! assert_eq!(points[1].var, 0.0);
//! ```

// Tests assert exact identities (0 for even m of an alternating series, ...).
#![cfg_attr(test, allow(clippy::float_cmp))]

pub mod allan;
pub mod columns;
pub mod error;
pub mod filter;
pub mod noise_fit;
pub mod simulate;
pub mod special;
pub mod sum;
pub mod text;
pub mod timing;

pub use error::Error;
