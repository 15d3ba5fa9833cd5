//! The linear Gaussian state-space model every filter takes, small and dense:
//!
//! ```text
//! X_k = A X_{k-1} + w_k,   w_k ~ N(0, Q)        (k states)
//! Z_k = H X_k     + v_k,   v_k ~ N(0, R)        (p measurements)
//! X_0 ~ N(x0, P0)
//! ```
//!
//! Matrices are row-major. The first measurement `z[0]` is of `X_1`: every
//! filter predicts before its first update (the convention of statsmodels,
//! whose `a1 = A x0`, `P1 = A P0 A' + Q`).

use super::dense;
use crate::Error;

/// A validated model (see the module documentation).
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    /// Number of states.
    pub k: usize,
    /// Number of measurements per step.
    pub p: usize,
    /// State transition, `k x k`.
    pub a: Vec<f64>,
    /// Measurement matrix, `p x k`.
    pub h: Vec<f64>,
    /// Process-noise covariance, `k x k`, symmetric positive semi-definite.
    pub q: Vec<f64>,
    /// Measurement-noise covariance, `p x p`, symmetric positive
    /// semi-definite.
    pub r: Vec<f64>,
    /// Initial mean, length `k`.
    pub x0: Vec<f64>,
    /// Initial covariance, `k x k`, symmetric positive semi-definite.
    pub p0: Vec<f64>,
}

fn check_len(name: &str, v: &[f64], rows: usize, cols: usize) -> Result<(), Error> {
    if v.len() != rows * cols {
        return Err(Error::Shape(format!(
            "{name} has {} entries; a model with {rows} x {cols} {name} needs {}",
            v.len(),
            rows * cols
        )));
    }
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(Error::InvalidParameter(format!(
            "{name} entry ({}, {}) is {}: model matrices must be finite",
            i / cols.max(1),
            i % cols.max(1),
            v[i]
        )));
    }
    Ok(())
}

fn check_covariance(name: &str, c: &[f64], n: usize) -> Result<(), Error> {
    if dense::asymmetry(c, n) > 1e-10 {
        return Err(Error::NotPositiveDefinite(format!(
            "{name} is not symmetric; a covariance must equal its transpose"
        )));
    }
    let mut l = vec![0.0; n * n];
    if !dense::psd_factor(c, n, &mut l) {
        return Err(Error::NotPositiveDefinite(format!(
            "{name} is not positive semi-definite; a covariance must have \
             non-negative eigenvalues"
        )));
    }
    Ok(())
}

impl Model {
    /// Validates shapes (`a` `k x k`, `h` `p x k`, ...), finiteness,
    /// symmetry and positive semi-definiteness of `q`, `r`, `p0`.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        k: usize,
        p: usize,
        a: Vec<f64>,
        h: Vec<f64>,
        q: Vec<f64>,
        r: Vec<f64>,
        x0: Vec<f64>,
        p0: Vec<f64>,
    ) -> Result<Model, Error> {
        if k == 0 || p == 0 {
            return Err(Error::Shape(format!(
                "a model needs at least one state and one measurement (got {k} states, \
                 {p} measurements)"
            )));
        }
        check_len("A", &a, k, k)?;
        check_len("H", &h, p, k)?;
        check_len("Q", &q, k, k)?;
        check_len("R", &r, p, p)?;
        check_len("x0", &x0, k, 1)?;
        check_len("P0", &p0, k, k)?;
        check_covariance("Q", &q, k)?;
        check_covariance("R", &r, p)?;
        check_covariance("P0", &p0, k)?;
        Ok(Model {
            k,
            p,
            a,
            h,
            q,
            r,
            x0,
            p0,
        })
    }

    /// The scalar AR(1) + noise model `x_k = phi x_{k-1} + w`, `z = x + v`,
    /// started at its stationary variance when `|phi| < 1` (else `q`).
    pub fn ar1(phi: f64, q: f64, r: f64) -> Result<Model, Error> {
        let p0 = if phi.abs() < 1.0 {
            q / (1.0 - phi * phi)
        } else {
            q
        };
        Model::new(
            1,
            1,
            vec![phi],
            vec![1.0],
            vec![q],
            vec![r],
            vec![0.0],
            vec![p0],
        )
    }

    /// One state and one measurement: the filters' fast path.
    #[must_use]
    pub fn is_scalar(&self) -> bool {
        self.k == 1 && self.p == 1
    }
}

/// Whether each step's measurement is present, checking `z` (`n` rows of
/// `p`): a row with a NaN is missing when `skip_missing`, an error
/// otherwise; an infinite value is always an error.
pub fn missing_mask(z: &[f64], p: usize, skip_missing: bool) -> Result<Vec<bool>, Error> {
    let mut mask = vec![false; z.len() / p];
    for (i, row) in z.chunks_exact(p).enumerate() {
        for &v in row {
            if v.is_nan() && skip_missing {
                mask[i] = true;
            } else if !v.is_finite() {
                return Err(Error::NonFiniteMeasurement { index: i, value: v });
            }
        }
    }
    Ok(mask)
}

/// Checks that `z` holds whole rows of `p` measurements.
pub fn check_measurements(z: &[f64], p: usize) -> Result<usize, Error> {
    if !z.len().is_multiple_of(p) {
        return Err(Error::Shape(format!(
            "{} measurement values do not make whole rows of {p}; give (n, {p})",
            z.len()
        )));
    }
    Ok(z.len() / p)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_wrong_shapes_and_indefinite_covariances() {
        let e = Model::new(
            2,
            1,
            vec![1.0; 4],
            vec![1.0],
            vec![0.0; 4],
            vec![1.0],
            vec![0.0; 2],
            vec![0.0; 4],
        );
        assert!(matches!(e, Err(Error::Shape(ref m)) if m.contains("H has 1 entries")));
        let e = Model::new(
            1,
            1,
            vec![0.5],
            vec![1.0],
            vec![-1.0],
            vec![1.0],
            vec![0.0],
            vec![1.0],
        );
        assert!(matches!(e, Err(Error::NotPositiveDefinite(ref m)) if m.starts_with("Q is not")));
        let e = Model::new(
            2,
            1,
            vec![1.0, 0.0, 0.0, 1.0],
            vec![1.0, 0.0],
            vec![1.0, 0.5, 0.0, 1.0],
            vec![1.0],
            vec![0.0; 2],
            vec![0.0; 4],
        );
        assert!(matches!(e, Err(Error::NotPositiveDefinite(ref m)) if m.contains("symmetric")));
        assert!(Model::ar1(0.174, 1.0, 1.0).unwrap().is_scalar());
    }

    #[test]
    fn nan_is_missing_only_on_request_and_inf_never() {
        let z = [1.0, f64::NAN, 2.0];
        assert_eq!(missing_mask(&z, 1, true).unwrap(), vec![false, true, false]);
        assert!(matches!(
            missing_mask(&z, 1, false),
            Err(Error::NonFiniteMeasurement { index: 1, .. })
        ));
        assert!(matches!(
            missing_mask(&[0.0, f64::INFINITY], 1, true),
            Err(Error::NonFiniteMeasurement { index: 1, .. })
        ));
    }
}
