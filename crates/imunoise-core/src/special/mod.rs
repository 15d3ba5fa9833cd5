//! Special functions the statistics need: the log gamma function, the
//! regularized incomplete gamma functions and the chi-squared quantile.
//!
//! * [`gamma`]: `ln Gamma(a)` by Stirling's series (shifted up by the
//!   recurrence below 10), and `P(a, x)`, `Q(a, x) = 1 - P(a, x)` by the
//!   power series below `x = a + 1` and Legendre's continued fraction
//!   above, with the prefactor `x^a e^-x / Gamma(a + 1)` written so that it
//!   keeps its digits at large `a`;
//! * [`inverse`]: `x` with `P(a, x) = u` (or `Q(a, x) = q`) by a
//!   high-order Newton step from a Wilson-Hilferty or power-series start,
//!   and the chi-squared quantile `2 P^{-1}(nu / 2, u)`.
//!
//! All are written here from the formulas (DLMF 5.11, 8.7, 8.9 and 8.11);
//! they agree with scipy's `gammaincinv` and `chi2.ppf` to about 1e-14
//! relative (see `tests/test_chi2.py`).
//!
//! ```
//! use imunoise_core::special::{gamma, inverse};
//!
//! // Two degrees of freedom: the chi-squared law is exponential.
//! let x = inverse::chi2_quantile(0.9, 2.0);
//! assert!((x / (-2.0 * 0.1f64.ln()) - 1.0).abs() < 1e-14);
//! assert!((gamma::p(1.0, x / 2.0) - 0.9).abs() < 1e-15);
//! ```

pub mod gamma;
pub mod inverse;
