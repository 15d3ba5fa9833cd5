//! Maximum likelihood of non-negative coefficients under the chi-squared
//! law of Allan variance estimates, by iteratively reweighted NNLS.
//!
//! Each estimate is `avar_i ~ m_i chi2(nu_i) / nu_i` with the model
//! `m = F c`, `c >= 0`: a gamma law of mean `m_i` and variance
//! `2 m_i^2 / nu_i`. The log-likelihood (up to a constant) is
//!
//! ```text
//! l(c) = -sum_i (nu_i / 2) (avar_i / m_i + ln m_i)
//! ```
//!
//! and its score is `sum_i (nu_i / 2) (avar_i - m_i) / m_i^2 f_i = 0` on
//! the free coefficients. Weighted least squares with the weights
//! `nu_i / (2 m_i^2)` held at the current model has the same normal
//! equations, so iterating it (re-solving with the weights of the new
//! model) has the score equations as fixed point: the gamma GLM with
//! identity link, fitted as NNLS at every step so that the coefficients
//! stay non-negative. Each step scales the weighted columns to unit norm
//! (the five Allan basis functions span many decades) before the NNLS.
//! It stops when the model moves by less than [`TOLERANCE`] (relative, at
//! every point) or after the given number of steps.

use ndarray::{ArrayView1, ArrayView2};

use super::nnls;
use crate::Error;

/// Stop when no point of the model moves by more than this, relatively.
pub const TOLERANCE: f64 = 1e-7;
/// Default number of reweighting steps.
pub const ITERATIONS: usize = 40;
/// Floor of a model value (a weight is `1 / model`).
pub const TINY: f64 = 1e-300;

/// The validated design of a fit: the basis `F` (column-major copy, `rows`
/// points by `cols` terms) and the square roots of the half degrees of
/// freedom, `sqrt(nu_i / 2)`, and the degrees of freedom `nu_i`.
#[derive(Debug, Clone)]
pub struct Design {
    rows: usize,
    cols: usize,
    f: Vec<f64>,
    root: Vec<f64>,
    edf: Vec<f64>,
}

impl Design {
    /// Checks the shapes and values: `f` of shape `(points, terms)`, finite
    /// and `>= 0`, `edf` of length `points`, finite and `> 0`.
    pub fn new(f: ArrayView2<'_, f64>, edf: ArrayView1<'_, f64>) -> Result<Design, Error> {
        let (rows, cols) = f.dim();
        if rows == 0 || cols == 0 {
            return Err(Error::Shape(format!(
                "the basis has shape ({rows}, {cols}); give (points, terms) with both > 0"
            )));
        }
        if edf.len() != rows {
            return Err(Error::Shape(format!(
                "edf has {} values for {rows} points of the basis; give one per point",
                edf.len()
            )));
        }
        if let Some((i, v)) = edf
            .iter()
            .enumerate()
            .find(|(_, v)| !(v.is_finite() && **v > 0.0))
        {
            return Err(Error::InvalidParameter(format!(
                "edf[{i}] is {v}: degrees of freedom must be finite and > 0"
            )));
        }
        let mut col_major: Vec<f64> = Vec::with_capacity(rows * cols);
        for j in 0..cols {
            col_major.extend(f.column(j).iter());
        }
        if let Some(k) = col_major.iter().position(|v| !(v.is_finite() && *v >= 0.0)) {
            return Err(Error::InvalidParameter(format!(
                "basis entry ({}, {}) is {}: the basis must be finite and >= 0",
                k % rows,
                k / rows,
                col_major[k]
            )));
        }
        Ok(Design {
            rows,
            cols,
            f: col_major,
            root: edf.iter().map(|v| (v / 2.0).sqrt()).collect(),
            edf: edf.to_vec(),
        })
    }

    /// Number of points.
    #[must_use]
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Number of terms.
    #[must_use]
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// The design restricted to the terms `keep` (in that order).
    #[must_use]
    pub fn subset(&self, keep: &[usize]) -> Design {
        let mut f = Vec::with_capacity(self.rows * keep.len());
        for &j in keep {
            f.extend_from_slice(self.column(j));
        }
        Design {
            rows: self.rows,
            cols: keep.len(),
            f,
            root: self.root.clone(),
            edf: self.edf.clone(),
        }
    }

    fn column(&self, j: usize) -> &[f64] {
        &self.f[j * self.rows..(j + 1) * self.rows]
    }

    /// The model `F c`, floored at [`TINY`].
    #[must_use]
    pub fn model(&self, c: &[f64]) -> Vec<f64> {
        let mut m = vec![0.0; self.rows];
        self.model_into(c, &mut m);
        m
    }

    /// [`model`](Design::model) into `m` (length [`rows`](Design::rows)).
    fn model_into(&self, c: &[f64], m: &mut [f64]) {
        m.fill(0.0);
        for (j, &cj) in c.iter().enumerate() {
            for (mi, fi) in m.iter_mut().zip(self.column(j)) {
                *mi += fi * cj;
            }
        }
        for v in m {
            *v = v.max(TINY);
        }
    }

    /// Checks that `v` (named `what`) has one finite value `>= 0` a point.
    pub fn check_curve(&self, v: ArrayView1<'_, f64>, what: &str) -> Result<(), Error> {
        if v.len() != self.rows {
            return Err(Error::Shape(format!(
                "{what} has {} values for {} points of the basis; give one per point",
                v.len(),
                self.rows
            )));
        }
        match v
            .iter()
            .enumerate()
            .find(|(_, x)| !(x.is_finite() && **x >= 0.0))
        {
            Some((i, x)) => Err(Error::InvalidParameter(format!(
                "{what}[{i}] is {x}: Allan variances must be finite and >= 0"
            ))),
            None => Ok(()),
        }
    }

    /// The fit of the curve `avar`, warm-started from the model curve
    /// `start` (default: `avar` itself), at most `iterations` steps. Both
    /// must have passed [`check_curve`](Design::check_curve) (one finite
    /// value `>= 0` a point). Returns the coefficients `c` (length
    /// [`cols`](Design::cols)).
    #[must_use]
    pub fn fit(
        &self,
        avar: ArrayView1<'_, f64>,
        start: Option<ArrayView1<'_, f64>>,
        iterations: usize,
    ) -> Vec<f64> {
        let (rows, cols) = (self.rows, self.cols);
        debug_assert!(avar.len() == rows && start.is_none_or(|s| s.len() == rows));
        let mut model: Vec<f64> = start.unwrap_or(avar).iter().map(|v| v.max(TINY)).collect();
        let mut c = vec![0.0; cols];
        let mut a = vec![0.0; rows * cols];
        let mut b = vec![0.0; rows];
        let mut scale = vec![1.0; cols];
        let mut w = vec![0.0; rows];
        let mut new = vec![0.0; rows];
        // The free set of the last step's NNLS starts the next one's.
        let mut free: Vec<usize> = Vec::new();
        for _ in 0..iterations {
            for ((wi, r), m) in w.iter_mut().zip(&self.root).zip(&model) {
                *wi = r / m;
            }
            for ((bi, yi), wi) in b.iter_mut().zip(avar).zip(&w) {
                *bi = yi * wi;
            }
            for j in 0..cols {
                let aj = &mut a[j * rows..(j + 1) * rows];
                for ((ai, fi), wi) in aj.iter_mut().zip(self.column(j)).zip(&w) {
                    *ai = fi * wi;
                }
                let s = aj.iter().map(|v| v * v).sum::<f64>().sqrt();
                scale[j] = if s == 0.0 { 1.0 } else { s };
                for v in aj.iter_mut() {
                    *v /= scale[j];
                }
            }
            let (x, set) = nnls::solve_from(&a, rows, &b, 50 * cols, &free);
            free = set;
            for ((cj, xj), sj) in c.iter_mut().zip(&x).zip(&scale) {
                *cj = xj / sj;
            }
            self.model_into(&c, &mut new);
            let change = new
                .iter()
                .zip(&model)
                .map(|(n, m)| (n - m).abs() / m)
                .fold(0.0, f64::max);
            std::mem::swap(&mut model, &mut new);
            if change < TOLERANCE {
                break;
            }
        }
        c
    }

    /// Log-likelihood of `avar` under `avar_i ~ m_i chi2(nu_i) / nu_i` with
    /// `nu_i = edf_i / infl`: `-sum (nu_i / 2) (avar_i / m_i + ln m_i)`.
    #[must_use]
    pub fn loglik(&self, avar: ArrayView1<'_, f64>, model: &[f64], infl: f64) -> f64 {
        self.edf
            .iter()
            .zip(avar)
            .zip(model)
            .map(|((e, y), m)| -(e / infl / 2.0) * (y / m + m.ln()))
            .sum()
    }
}

/// The maximum-likelihood `c >= 0` of `avar ~ (F c) chi2(edf) / edf` (see
/// the module docs): `f` is `(points, terms)`, `avar` and `edf` are
/// `(points,)`, `start` an optional `(points,)` model curve for the first
/// weights.
pub fn wnnls(
    f: ArrayView2<'_, f64>,
    avar: ArrayView1<'_, f64>,
    edf: ArrayView1<'_, f64>,
    start: Option<ArrayView1<'_, f64>>,
    iterations: usize,
) -> Result<Vec<f64>, Error> {
    let design = Design::new(f, edf)?;
    design.check_curve(avar, "avar")?;
    if let Some(s) = start {
        design.check_curve(s, "start")?;
    }
    Ok(design.fit(avar, start, iterations))
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use ndarray::{Array1, Array2};

    /// The basis 3/t^2, 1/t, B-floor, t/3, t^2/2 at octave taus.
    pub(crate) fn basis(taus: &[f64]) -> Array2<f64> {
        let floor2 = 2.0 * 2f64.ln() / std::f64::consts::PI;
        Array2::from_shape_fn((taus.len(), 5), |(i, j)| {
            let t = taus[i];
            [3.0 / (t * t), 1.0 / t, floor2, t / 3.0, t * t / 2.0][j]
        })
    }

    #[test]
    fn exact_curve_is_recovered() {
        let taus: Vec<f64> = (-6..=11).map(|e| 2f64.powi(e)).collect();
        let f = basis(&taus);
        let truth = [0.0, 1e-8, 4e-10, 4e-12, 0.0];
        let avar = f.dot(&Array1::from(truth.to_vec()));
        let edf = Array1::from_shape_fn(taus.len(), |i| 1e4 / (1.0 + i as f64));
        let c = wnnls(f.view(), avar.view(), edf.view(), None, ITERATIONS).unwrap();
        for (ci, ti) in c.iter().zip(truth) {
            assert!((ci - ti).abs() <= 1e-9 * ti.max(1e-14), "{c:?}");
        }
    }

    #[test]
    fn fixed_point_solves_the_score_equations() {
        // A noisy curve: deterministic multiplicative wiggle of +-20 %. On
        // every free coefficient the score sum_i nu_i (avar_i - m_i) / m_i^2
        // f_ij is zero; on a coefficient held at zero it is <= 0 (moving it
        // up would lower the likelihood).
        let taus: Vec<f64> = (-6..=11).map(|e| 2f64.powi(e)).collect();
        let f = basis(&taus);
        let truth = Array1::from(vec![1e-9, 1e-8, 4e-10, 4e-12, 1e-16]);
        let wiggle = Array1::from_shape_fn(taus.len(), |i| 1.0 + 0.2 * (1.7 * i as f64).sin());
        let avar = f.dot(&truth) * &wiggle;
        let edf = Array1::from_shape_fn(taus.len(), |i| 2e4 / 2f64.powi(i as i32) + 1.0);
        let c = wnnls(f.view(), avar.view(), edf.view(), None, 200).unwrap();
        let m = f.dot(&Array1::from(c.clone()));
        let mut free = 0;
        for j in 0..5 {
            let terms: Vec<f64> = (0..taus.len())
                .map(|i| edf[i] * (avar[i] - m[i]) / (m[i] * m[i]) * f[(i, j)])
                .collect();
            let scale: f64 = terms.iter().map(|v| v.abs()).sum();
            let score: f64 = terms.iter().sum();
            if c[j] > 0.0 {
                assert!(
                    score.abs() <= 1e-6 * scale,
                    "term {j}: score {score} of {scale}"
                );
                free += 1;
            } else {
                assert!(score <= 1e-6 * scale, "term {j}: score {score} of {scale}");
            }
        }
        assert!(free >= 3, "{c:?}");
    }

    #[test]
    fn bad_shapes_and_values_are_named() {
        let f = basis(&[1.0, 2.0, 4.0]);
        let ok = Array1::from(vec![1.0, 1.0, 1.0]);
        let short = Array1::from(vec![1.0, 1.0]);
        let e = wnnls(f.view(), ok.view(), short.view(), None, 5).unwrap_err();
        assert!(
            e.to_string().contains("edf has 2 values for 3 points"),
            "{e}"
        );
        let bad = Array1::from(vec![1.0, f64::NAN, 1.0]);
        let e = wnnls(f.view(), bad.view(), ok.view(), None, 5).unwrap_err();
        assert!(e.to_string().contains("avar[1] is NaN"), "{e}");
        let neg = -&ok;
        let e = wnnls(f.view(), ok.view(), neg.view(), None, 5).unwrap_err();
        assert!(e.to_string().contains("edf[0] is -1"), "{e}");
    }
}
