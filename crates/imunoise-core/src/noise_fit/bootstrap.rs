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
//!
//! [`parametric`] does the whole bootstrap: from one uniform per group of
//! points (an octave of tau) and repetition it draws each point from its
//! own law, `model_i chi2_inv(u, nu_i) / nu_i` (the
//! [`special::inverse::chi2_quantile`](crate::special::inverse::chi2_quantile)),
//! so that the points of a group move together, and refits, each
//! repetition on its own thread of the pool.

use ndarray::{Array2, ArrayView1, ArrayView2, Axis};
use rayon::prelude::*;

use super::irls::Design;
use crate::special::inverse::chi2_quantiles_sorted;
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

/// The chi-squared quantiles of a parametric bootstrap: element `(b, i)`
/// is `chi2_inv(u[b, group[i]], edf[i])`, for the uniforms `u`
/// (`(repetitions, groups)`, each in `[0, 1)`) and one group and degrees
/// of freedom per point (`(points,)`): `(repetitions, points)`.
///
/// The points run in parallel; each walks through the repetitions in the
/// order of its group's uniforms
/// ([`chi2_quantiles_sorted`]),
/// which is sorted once per group.
pub fn quantiles(
    u: ArrayView2<'_, f64>,
    group: &[usize],
    edf: ArrayView1<'_, f64>,
) -> Result<Array2<f64>, Error> {
    if group.len() != edf.len() {
        return Err(Error::Shape(format!(
            "group has {} values for {} degrees of freedom; give one per point",
            group.len(),
            edf.len()
        )));
    }
    if let Some((i, g)) = group.iter().enumerate().find(|(_, g)| **g >= u.ncols()) {
        return Err(Error::InvalidParameter(format!(
            "group[{i}] is {g}, but the uniforms have {} columns (groups); \
             give one column per group",
            u.ncols()
        )));
    }
    if let Some(((b, j), v)) = u.indexed_iter().find(|(_, v)| !(**v >= 0.0 && **v < 1.0)) {
        return Err(Error::InvalidParameter(format!(
            "uniform [{b}, {j}] is {v}; give uniforms in [0, 1)"
        )));
    }
    if let Some((i, v)) = edf
        .iter()
        .enumerate()
        .find(|(_, v)| !(v.is_finite() && **v > 0.0))
    {
        return Err(Error::InvalidParameter(format!(
            "edf[{i}] is {v}; give finite degrees of freedom > 0"
        )));
    }
    let columns: Vec<Vec<f64>> = u.columns().into_iter().map(|c| c.to_vec()).collect();
    let orders: Vec<Vec<usize>> = columns
        .iter()
        .map(|c| {
            let mut order: Vec<usize> = (0..c.len()).collect();
            order.sort_unstable_by(|&i, &j| c[i].total_cmp(&c[j]));
            order
        })
        .collect();
    let per_point: Vec<Vec<f64>> = (0..group.len())
        .into_par_iter()
        .map(|i| {
            let mut out = vec![0.0; u.nrows()];
            chi2_quantiles_sorted(edf[i], &columns[group[i]], &orders[group[i]], &mut out);
            out
        })
        .collect();
    Ok(Array2::from_shape_fn((u.nrows(), group.len()), |(b, i)| {
        per_point[i][b]
    }))
}

/// The parametric bootstrap of the fit `model = f c` (`(points,)`): row `b`
/// of the uniforms `u` (`(repetitions, groups)`, each in `[0, 1)`) gives
/// the curve `model_i chi2_inv(u[b, group_i], edf_i) / edf_i` (see
/// [`quantiles`]), which is refitted as in [`refit`] (warm-started from
/// `model`): `(repetitions, terms)`. `group` (`(points,)`) names each
/// point's group, `< groups`.
pub fn parametric(
    f: ArrayView2<'_, f64>,
    model: ArrayView1<'_, f64>,
    edf: ArrayView1<'_, f64>,
    group: &[usize],
    u: ArrayView2<'_, f64>,
    iterations: usize,
) -> Result<Array2<f64>, Error> {
    let design = Design::new(f, edf)?;
    design.check_curve(model, "model")?;
    let mut draws = quantiles(u, group, edf)?;
    for mut row in draws.axis_iter_mut(Axis(0)) {
        for ((d, m), nu) in row.iter_mut().zip(model).zip(edf) {
            *d = m * *d / nu;
        }
    }
    refit(f, draws.view(), edf, model, iterations)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::noise_fit::irls::{tests::basis, wnnls, ITERATIONS};
    use crate::special::inverse::chi2_quantile;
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
    fn parametric_equals_refit_of_its_draws() {
        let taus: Vec<f64> = (-4..=10).map(|e| 2f64.powi(e)).collect();
        let f = basis(&taus).select(Axis(1), &[1, 3]);
        let model = f.dot(&Array1::from(vec![1e-8, 4e-12]));
        let edf = Array1::from_shape_fn(taus.len(), |i| 5e3 / 2f64.powi(i as i32) + 1.0);
        let group: Vec<usize> = (0..taus.len()).map(|i| i / 2).collect();
        let u = Array2::from_shape_fn((7, 8), |(b, g)| {
            (((b * 8 + g) as f64 + 0.5) * 0.618).fract()
        });
        let got = parametric(f.view(), model.view(), edf.view(), &group, u.view(), 40).unwrap();
        let q = quantiles(u.view(), &group, edf.view()).unwrap();
        let draws = Array2::from_shape_fn((7, taus.len()), |(b, i)| {
            let one = chi2_quantile(u[(b, group[i])], edf[i]);
            assert!((q[(b, i)] / one - 1.0).abs() < 4e-14, "{b} {i}");
            model[i] * q[(b, i)] / edf[i]
        });
        let want = refit(f.view(), draws.view(), edf.view(), model.view(), 40).unwrap();
        assert_eq!(got, want);
        // The points of a group move together: same quantile of their law.
        assert_eq!(
            draws[(3, 0)] / model[0] > 1.0,
            draws[(3, 1)] / model[1] > 1.0
        );
    }

    #[test]
    fn parametric_names_a_bad_group_or_uniform() {
        let f = basis(&[1.0, 2.0, 4.0]);
        let edf = Array1::from_elem(3, 10.0);
        let model = Array1::from_elem(3, 1.0);
        let mut u = Array2::from_elem((2, 2), 0.5);
        let e = parametric(f.view(), model.view(), edf.view(), &[0, 1, 2], u.view(), 5);
        assert!(e.unwrap_err().to_string().contains("group[2] is 2"));
        u[(1, 0)] = 1.0;
        let e = parametric(f.view(), model.view(), edf.view(), &[0, 1, 1], u.view(), 5);
        assert!(e.unwrap_err().to_string().contains("uniform [1, 0] is 1"));
        u[(1, 0)] = 0.5;
        let e = quantiles(u.view(), &[0, 1], edf.view());
        assert!(e
            .unwrap_err()
            .to_string()
            .contains("group has 2 values for 3"));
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
