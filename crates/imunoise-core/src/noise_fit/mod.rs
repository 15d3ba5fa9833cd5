//! The fit of the IEEE Std 952 noise terms to an Allan variance curve.
//!
//! The Allan variance of the five classic error processes is linear in the
//! squared terms `c = (Q^2, N^2, B^2, K^2, R^2)`,
//!
//! ```text
//! avar(tau) = 3 Q^2 / tau^2 + N^2 / tau + (2 ln 2 / pi) B^2 + K^2 tau / 3 + R^2 tau^2 / 2
//! ```
//!
//! so that a curve is `F c` with `c >= 0` for the basis `F` (one row per
//! tau, one column per term; built by the caller, `imunoise.noise`). The
//! modules, from the bottom up:
//!
//! * [`nnls`]: Lawson-Hanson non-negative least squares of a small dense
//!   system;
//! * [`irls`]: the maximum likelihood of `c >= 0` under each point's
//!   chi-squared law, by reweighted NNLS ([`irls::wnnls`]);
//! * [`select`]: the subset of terms the data support, by BIC
//!   ([`select::select`]);
//! * [`bootstrap`]: the refits of many bootstrap curves in parallel
//!   ([`bootstrap::refit`]).
//!
//! ```
//! use imunoise_core::noise_fit::{irls, select};
//! use ndarray::{array, Array1, Array2};
//!
//! // White rate noise alone, N^2 = 1e-8 rad^2/s, at octave taus.
//! let tau = array![0.01, 0.02, 0.04, 0.08, 0.16, 0.32, 0.64, 1.28];
//! let f = Array2::from_shape_fn((8, 2), |(i, j)| [1.0 / tau[i], tau[i] / 3.0][j]);
//! let avar = tau.mapv(|t| 1e-8 / t);
//! let edf = Array1::from_elem(8, 100.0);
//! let c = irls::wnnls(f.view(), avar.view(), edf.view(), None, irls::ITERATIONS).unwrap();
//! assert!((c[0] / 1e-8 - 1.0).abs() < 1e-12 && c[1] == 0.0);
//! let s = select::select(f.view(), avar.view(), edf.view(), 1.0).unwrap();
//! assert_eq!(s.used, vec![true, false]);
//! ```

pub mod bootstrap;
pub mod irls;
pub mod nnls;
pub mod select;
