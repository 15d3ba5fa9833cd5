//! Kalman, adaptive Kalman and particle filters on the small dense linear
//! Gaussian state-space model of [`model`].
//!
//! * [`kalman`]: the Kalman filter (Joseph-form update, a fast scalar
//!   path), its steady state and the Rauch-Tung-Striebel smoother;
//! * [`adaptive`]: Sage-Husa and innovation-based adaptive Kalman filters
//!   that estimate `R` (and `Q`) online;
//! * [`particle`]: the bootstrap / optimal-proposal particle filter with
//!   log-weights, ESS-triggered resampling and a log-likelihood estimate;
//! * [`resample`]: multinomial, stratified, systematic and residual
//!   resampling, each O(N);
//! * [`rng`]: one seeded Xoshiro256++ stream per (seed, channel, run);
//! * [`dense`]: the few matrix operations they need.
//!
//! ```
//! use imunoise_core::filter::{kalman, model::Model};
//!
//! // The study's AR(1) (phi = 0.174) with equal Q and R: the steady-state
//! // gain solves the scalar Riccati equation P = phi^2 P R / (P + R) + Q.
//! let m = Model::ar1(0.174, 1.0, 1.0).unwrap();
//! let ss = kalman::steady_state(&m).unwrap();
//! let p = ss.cov_pred[0];
//! assert!((p - (0.174f64.powi(2) * p / (p + 1.0) + 1.0)).abs() < 1e-12);
//! let out = kalman::filter(&m, &[0.5, -0.2, 0.1], kalman::Options::default(), false).unwrap();
//! assert_eq!(out.x.len(), 3);
//! ```

// Dense-matrix loops index several arrays with the same `i`, `j` as the
// formulas do; iterator chains would hide the maths.
#![allow(clippy::needless_range_loop)]
// `#[inline(always)]` marks the bodies that must be compiled inside the
// `#[target_feature]` functions of `simd` to get their instruction set.
#![allow(clippy::inline_always)]

pub mod adaptive;
pub mod dense;
pub mod kalman;
pub mod model;
mod normal;
pub mod particle;
pub mod resample;
pub mod rng;
mod simd;

use rayon::prelude::*;

use crate::Error;

/// Runs `f` on every channel in parallel, in order; an error names its
/// channel when there is more than one.
pub fn per_channel<T, F>(channels: &[&[f64]], f: F) -> Result<Vec<T>, Error>
where
    T: Send,
    F: Fn(&[f64]) -> Result<T, Error> + Sync,
{
    let many = channels.len() > 1;
    channels
        .par_iter()
        .enumerate()
        .map(|(c, z)| {
            f(z).map_err(|e| {
                if many {
                    Error::InChannel {
                        channel: c,
                        source: Box::new(e),
                    }
                } else {
                    e
                }
            })
        })
        .collect()
}
