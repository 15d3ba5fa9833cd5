//! The refits of a parametric bootstrap: many curves, one design, in
//! parallel.
//!
//! The intervals of the noise terms come from curves drawn around the
//! fitted model (each point from its own chi-squared law) and refitted.
//! Every refit is the maximum-likelihood fit of [`irls`](super::irls) with
//! the same basis and degrees of freedom, warm-started from the fitted
//! model; [`refit`] runs them over the rows of a `(draws, points)` array on
//! the rayon pool, each draw independent of the others, so the result does
//! not depend on the number of threads.

use ndarray::{Array2, ArrayView1, ArrayView2, Axis};
use rayon::prelude::*;

use super::irls::Design;
use crate::Error;

/// The fits of every row of `draws` (`(draws, points)`) on the basis `f`
/// (`(points, terms)`) with degrees of freedom `edf` and the first weights
/// from the model curve `start` (both `(points,)`): `(draws, terms)`.
pub fn refit(
    f: ArrayView2<'_, f64>,
    draws: ArrayView2<'_, f64>,
    edf: ArrayView1<'_, f64>,
    start: ArrayView1<'_, f64>,
    iterations: usize,
) -> Result<Array2<f64>, Error> {
    let design = Design::new(f, edf)?;
    design.check_curve(start, "start")?;
    for (b, row) in draws.axis_iter(Axis(0)).enumerate() {
        design
            .check_curve(row, "draw")
            .map_err(|e| Error::InvalidParameter(format!("bootstrap draw {b}: {e}")))?;
    }
    let fits: Vec<Vec<f64>> = (0..draws.nrows())
        .into_par_iter()
        .map(|b| design.fit(draws.row(b), Some(start), iterations))
        .collect();
    let mut out = Array2::zeros((draws.nrows(), design.cols()));
    for (mut row, c) in out.axis_iter_mut(Axis(0)).zip(&fits) {
        row.assign(&ArrayView1::from(c.as_slice()));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::noise_fit::irls::{tests::basis, wnnls, ITERATIONS};
    use ndarray::Array1;

    #[test]
    fn batch_equals_one_fit_per_draw() {
        let taus: Vec<f64> = (-4..=10).map(|e| 2f64.powi(e)).collect();
        let f = basis(&taus).select(Axis(1), &[1, 2, 3]);
        let model = f.dot(&Array1::from(vec![1e-8, 4e-10, 4e-12]));
        let edf = Array1::from_shape_fn(taus.len(), |i| 5e3 / 2f64.powi(i as i32) + 1.0);
        let draws = Array2::from_shape_fn((9, taus.len()), |(b, i)| {
            model[i] * (1.0 + 0.3 * ((b * 7 + i * 3) as f64).sin())
        });
        let out = refit(f.view(), draws.view(), edf.view(), model.view(), ITERATIONS).unwrap();
        assert_eq!(out.dim(), (9, 3));
        for b in 0..9 {
            let one = wnnls(
                f.view(),
                draws.row(b),
                edf.view(),
                Some(model.view()),
                ITERATIONS,
            )
            .unwrap();
            assert_eq!(out.row(b).to_vec(), one);
        }
    }

    #[test]
    fn a_bad_draw_is_named() {
        let f = basis(&[1.0, 2.0, 4.0]);
        let edf = Array1::from_elem(3, 10.0);
        let start = Array1::from_elem(3, 1.0);
        let mut draws = Array2::from_elem((4, 3), 1.0);
        draws[(2, 1)] = f64::INFINITY;
        let e = refit(f.view(), draws.view(), edf.view(), start.view(), 5).unwrap_err();
        assert!(
            e.to_string().contains("bootstrap draw 2: draw[1] is inf"),
            "{e}"
        );
    }
}
