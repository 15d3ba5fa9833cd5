//! Which noise terms the data support: the fit of every subset of the
//! terms, kept by the Bayesian information criterion.
//!
//! For each non-empty subset `S` of the `k` terms (`2^k - 1` of them) the
//! maximum-likelihood fit of [`irls`](super::irls) is made on the columns
//! of `S` alone. A subset one of whose coefficients comes out zero is that
//! smaller subset again and is skipped. The others are scored by
//!
//! ```text
//! BIC = -2 l(c; nu / infl) + |S| ln(max(points / infl, 2))
//! ```
//!
//! where the log-likelihood takes each point's degrees of freedom divided
//! by `infl`, the number of points sharing the same data (neighbouring taus
//! of an Allan curve overlap; about the points per octave), and the
//! penalty counts `points / infl` independent observations. The lowest BIC
//! wins; on a tie, the subset whose bit mask (bit `j` for term `j`) is the
//! smallest. The subsets are fitted in parallel.

use ndarray::{ArrayView1, ArrayView2};
use rayon::prelude::*;

use super::irls::{Design, ITERATIONS};
use crate::Error;

/// Most terms [`select`] takes: `2^16 - 1` subsets.
pub const MAX_TERMS: usize = 16;

/// The chosen subset.
#[derive(Debug, Clone, PartialEq)]
pub struct Selection {
    /// Coefficients of every term (zero for those left out), length `k`.
    pub coef: Vec<f64>,
    /// Which terms are in the subset (each with a coefficient `> 0`).
    pub used: Vec<bool>,
    /// Its BIC.
    pub bic: f64,
}

/// The BIC choice among all subsets of the columns of `f` (`(points,
/// terms)`, at most [`MAX_TERMS`] terms) for the curve `avar` with degrees
/// of freedom `edf` (both `(points,)`) and the overlap `infl >= 1`.
pub fn select(
    f: ArrayView2<'_, f64>,
    avar: ArrayView1<'_, f64>,
    edf: ArrayView1<'_, f64>,
    infl: f64,
) -> Result<Selection, Error> {
    let design = Design::new(f, edf)?;
    design.check_curve(avar, "avar")?;
    let k = design.cols();
    if k > MAX_TERMS {
        return Err(Error::Shape(format!(
            "the basis has {k} terms; subset selection takes at most {MAX_TERMS}"
        )));
    }
    if !(infl.is_finite() && infl >= 1.0) {
        return Err(Error::InvalidParameter(format!(
            "infl is {infl}: the points sharing one point's data must be a finite number >= 1"
        )));
    }
    let penalty = (design.rows() as f64 / infl).max(2.0).ln();
    let scored: Vec<Option<(f64, Vec<f64>)>> = (1u32..1 << k)
        .into_par_iter()
        .map(|bits| {
            let keep: Vec<usize> = (0..k).filter(|j| bits >> j & 1 == 1).collect();
            let sub = design.subset(&keep).fit(avar, None, ITERATIONS);
            if sub.iter().any(|&v| v <= 0.0) {
                return None; // a smaller subset, fitted on its own
            }
            let mut coef = vec![0.0; k];
            for (&j, &v) in keep.iter().zip(&sub) {
                coef[j] = v;
            }
            let bic = -2.0 * design.loglik(avar, &design.model(&coef), infl)
                + keep.len() as f64 * penalty;
            Some((bic, coef))
        })
        .collect();
    let mut best: Option<(f64, Vec<f64>)> = None;
    for (bic, coef) in scored.into_iter().flatten() {
        if best.as_ref().is_none_or(|b| bic < b.0) {
            best = Some((bic, coef));
        }
    }
    // A single term fitted alone is zero only when the curve is
    // orthogonal to it everywhere (all of avar zero).
    let (bic, coef) = best.ok_or_else(|| {
        Error::InvalidParameter(
            "no term fits: the Allan variance is zero at every tau (a constant channel)".into(),
        )
    })?;
    let used = coef.iter().map(|&v| v > 0.0).collect();
    Ok(Selection { coef, used, bic })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::noise_fit::irls::tests::basis;
    use ndarray::Array1;

    #[test]
    fn terms_of_the_truth_are_chosen_on_a_clean_curve() {
        // The exact curve of N and K with large EDF: BIC keeps exactly
        // those two (adding a term cannot raise the likelihood of an exact
        // fit, and costs the penalty).
        let taus: Vec<f64> = (-6..=11).map(|e| 2f64.powi(e)).collect();
        let f = basis(&taus);
        let truth = Array1::from(vec![0.0, 1e-8, 0.0, 4e-12, 0.0]);
        let avar = f.dot(&truth);
        let edf = Array1::from_elem(taus.len(), 1e3);
        let s = select(f.view(), avar.view(), edf.view(), 1.0).unwrap();
        assert_eq!(s.used, vec![false, true, false, true, false]);
        assert!((s.coef[1] / 1e-8 - 1.0).abs() < 1e-9);
        assert!((s.coef[3] / 4e-12 - 1.0).abs() < 1e-9);
        assert!(s.bic.is_finite());
    }

    #[test]
    fn zero_curve_and_bad_infl_are_refused() {
        let f = basis(&[1.0, 2.0, 4.0, 8.0]);
        let edf = Array1::from_elem(4, 10.0);
        let zero = Array1::zeros(4);
        let e = select(f.view(), zero.view(), edf.view(), 1.0).unwrap_err();
        assert!(e.to_string().contains("zero at every tau"), "{e}");
        let one = Array1::from_elem(4, 1.0);
        let e = select(f.view(), one.view(), edf.view(), 0.5).unwrap_err();
        assert!(e.to_string().contains("infl is 0.5"), "{e}");
    }
}
