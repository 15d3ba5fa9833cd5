//! The Kalman filter (Joseph-form update), its steady state and the
//! Rauch-Tung-Striebel smoother.
//!
//! For each step `t` (the measurement `z_t` is of `X_{t+1}` in the model's
//! numbering, see [`super::model`]):
//!
//! ```text
//! predict   x- = A x,            P- = A P A' + Q
//! innovate  v  = z - H x-,       S  = H P- H' + R,      K = P- H' S^-1
//! update    x  = x- + K v,       P  = (I - K H) P- (I - K H)' + K R K'   (Joseph)
//! loglik   += -1/2 (p ln 2 pi + ln det S + v' S^-1 v)
//! ```
//!
//! The Joseph form keeps `P` symmetric positive semi-definite whatever the
//! rounding of `K`. A missing measurement (a NaN row, when skipping is asked
//! for) leaves `x = x-`, `P = P-` and adds nothing to the log-likelihood.
//!
//! The one-state, one-measurement model takes a fast path: once the
//! covariance recursion repeats itself bit for bit (the Riccati recursion
//! has reached its fixed point in floating point), the gain, `S` and its
//! logarithm are reused, which changes no digit of the result.
//!
//! The smoother runs backwards over the filter's output (Rauch, Tung &
//! Striebel 1965):
//!
//! ```text
//! C_t  = P_t A' (P-_{t+1})^-1
//! xs_t = x_t + C_t (xs_{t+1} - x-_{t+1})
//! Ps_t = P_t + C_t (Ps_{t+1} - P-_{t+1}) C_t'
//! ```

use super::dense;
use super::model::{self, Model};
use crate::sum::Neumaier;
use crate::Error;

/// `ln(2 pi)`.
pub(crate) const LN_2PI: f64 = 1.837_877_066_409_345_5;

/// Options of [`filter`] and [`smooth`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Options {
    /// Predict through a NaN measurement instead of failing.
    pub skip_missing: bool,
    /// Use the steady-state gain and covariances from the first step (see
    /// [`steady_state`]) instead of the time-varying recursion.
    pub steady_state: bool,
}

/// What a filter run gives, per step (`n` steps, `k` states, `p`
/// measurements), all row-major.
#[derive(Debug, Clone, Default)]
pub struct Output {
    /// Steps.
    pub n: usize,
    /// States.
    pub k: usize,
    /// Measurements per step.
    pub p: usize,
    /// Filtered means `E[X | z_0..z_t]`, `n x k`.
    pub x: Vec<f64>,
    /// Filtered covariances, `n x k x k`.
    pub cov: Vec<f64>,
    /// Predicted means `E[X | z_0..z_{t-1}]`, `n x k` (empty unless kept).
    pub x_pred: Vec<f64>,
    /// Predicted covariances, `n x k x k` (empty unless kept).
    pub cov_pred: Vec<f64>,
    /// Innovations `z - H x-`, `n x p` (NaN where the measurement is
    /// missing).
    pub innovations: Vec<f64>,
    /// Innovation covariances `S`, `n x p x p`.
    pub innovation_var: Vec<f64>,
    /// Log-likelihood of the measurements, `sum ln N(v_t; 0, S_t)`.
    pub loglik: f64,
    /// Steps whose measurement was missing and skipped.
    pub missing: Vec<bool>,
}

impl Output {
    fn new(n: usize, k: usize, p: usize, keep_predicted: bool) -> Output {
        let pred = if keep_predicted { n } else { 0 };
        Output {
            n,
            k,
            p,
            x: vec![0.0; n * k],
            cov: vec![0.0; n * k * k],
            x_pred: vec![0.0; pred * k],
            cov_pred: vec![0.0; pred * k * k],
            innovations: vec![0.0; n * p],
            innovation_var: vec![0.0; n * p * p],
            loglik: 0.0,
            missing: vec![false; n],
        }
    }
}

/// The state of a running filter and its scratch, so that no step
/// allocates. The adaptive filters drive it with their own `Q` and `R`.
#[derive(Debug, Clone)]
pub(crate) struct Work {
    k: usize,
    p: usize,
    /// Filtered mean and covariance.
    pub x: Vec<f64>,
    pub cov: Vec<f64>,
    /// Predicted mean and covariance.
    pub xp: Vec<f64>,
    pub covp: Vec<f64>,
    /// Innovation, its covariance and that covariance's Cholesky factor.
    pub v: Vec<f64>,
    pub s: Vec<f64>,
    pub ls: Vec<f64>,
    /// Gain `K`, `k x p`.
    pub gain: Vec<f64>,
    pht: Vec<f64>,
    kt: Vec<f64>,
    ikh: Vec<f64>,
    t1: Vec<f64>,
    kr: Vec<f64>,
    col: Vec<f64>,
}

impl Work {
    pub fn new(model: &Model) -> Work {
        let (k, p) = (model.k, model.p);
        Work {
            k,
            p,
            x: model.x0.clone(),
            cov: model.p0.clone(),
            xp: vec![0.0; k],
            covp: vec![0.0; k * k],
            v: vec![0.0; p],
            s: vec![0.0; p * p],
            ls: vec![0.0; p * p],
            gain: vec![0.0; k * p],
            pht: vec![0.0; k * p],
            kt: vec![0.0; p * k],
            ikh: vec![0.0; k * k],
            t1: vec![0.0; k * k],
            kr: vec![0.0; k * p],
            col: vec![0.0; k.max(p)],
        }
    }

    /// `x- = A x`, `P- = A P A' + Q`.
    pub fn predict(&mut self, a: &[f64], q: &[f64]) {
        let k = self.k;
        dense::mul_vec(a, &self.x, k, k, &mut self.xp);
        dense::mul(a, &self.cov, k, k, k, &mut self.t1);
        dense::mul_bt(&self.t1, a, k, k, k, &mut self.covp);
        for (c, qq) in self.covp.iter_mut().zip(q) {
            *c += qq;
        }
        dense::symmetrize(&mut self.covp, k);
    }

    /// No measurement: `x = x-`, `P = P-`.
    pub fn skip(&mut self) {
        self.x.copy_from_slice(&self.xp);
        self.cov.copy_from_slice(&self.covp);
    }

    /// `S = H P- H' + R` and its factor; `false` when `S` is not positive
    /// definite.
    pub fn innovation_cov(&mut self, h: &[f64], r: &[f64]) -> bool {
        let (k, p) = (self.k, self.p);
        dense::mul_bt(&self.covp, h, k, k, p, &mut self.pht);
        dense::mul(h, &self.pht, p, k, p, &mut self.s);
        for (s, rr) in self.s.iter_mut().zip(r) {
            *s += rr;
        }
        dense::symmetrize(&mut self.s, p);
        dense::cholesky(&self.s, p, &mut self.ls)
    }

    /// `v = z - H x-`.
    pub fn innovation(&mut self, h: &[f64], z: &[f64]) {
        dense::mul_vec(h, &self.xp, self.p, self.k, &mut self.v);
        for (v, zz) in self.v.iter_mut().zip(z) {
            *v = zz - *v;
        }
    }

    /// `K = P- H' S^-1` (after [`Work::innovation_cov`]).
    pub fn compute_gain(&mut self) {
        let (k, p) = (self.k, self.p);
        // K' = S^-1 (P- H')'  (S symmetric).
        for i in 0..k {
            for j in 0..p {
                self.kt[j * k + i] = self.pht[i * p + j];
            }
        }
        dense::chol_solve(&self.ls, p, &mut self.kt, k, &mut self.col);
        for i in 0..k {
            for j in 0..p {
                self.gain[i * p + j] = self.kt[j * k + i];
            }
        }
    }

    /// `x = x- + K v` and the Joseph-form covariance, with the `R` used.
    pub fn update(&mut self, h: &[f64], r: &[f64]) {
        let (k, p) = (self.k, self.p);
        dense::mul_vec(&self.gain, &self.v, k, p, &mut self.x);
        for (x, xp) in self.x.iter_mut().zip(&self.xp) {
            *x += xp;
        }
        // I - K H
        dense::mul(&self.gain, h, k, p, k, &mut self.ikh);
        for (i, e) in self.ikh.iter_mut().enumerate() {
            *e = if i % (k + 1) == 0 { 1.0 - *e } else { -*e };
        }
        dense::mul(&self.ikh, &self.covp, k, k, k, &mut self.t1);
        dense::mul_bt(&self.t1, &self.ikh, k, k, k, &mut self.cov);
        dense::mul(&self.gain, r, k, p, p, &mut self.kr);
        dense::mul_bt(&self.kr, &self.gain, k, p, k, &mut self.t1);
        for (c, t) in self.cov.iter_mut().zip(&self.t1) {
            *c += t;
        }
        dense::symmetrize(&mut self.cov, k);
    }

    /// `-1/2 (p ln 2 pi + ln det S + v' S^-1 v)`.
    pub fn loglik_term(&mut self) -> f64 {
        let p = self.p;
        self.col[..p].copy_from_slice(&self.v);
        dense::forward(&self.ls, p, &mut self.col[..p]);
        let d2: f64 = self.col[..p].iter().map(|c| c * c).sum();
        -0.5 * (p as f64 * LN_2PI + dense::chol_logdet(&self.ls, p) + d2)
    }
}

pub(crate) fn singular_s(step: usize) -> Error {
    Error::NotPositiveDefinite(format!(
        "the innovation covariance S = H P H' + R at step {step} is not positive \
         definite (R is singular and the predicted state covariance lost rank along H); \
         give R positive definite"
    ))
}

/// The steady state of the Riccati recursion: the gain and covariances the
/// time-varying filter tends to when the model is detectable and
/// stabilisable.
#[derive(Debug, Clone, PartialEq)]
pub struct SteadyState {
    /// Gain `K`, `k x p`.
    pub gain: Vec<f64>,
    /// Predicted covariance `P-` (the solution of the discrete algebraic
    /// Riccati equation), `k x k`.
    pub cov_pred: Vec<f64>,
    /// Filtered covariance `P`, `k x k`.
    pub cov: Vec<f64>,
    /// Innovation covariance `S`, `p x p`.
    pub s: Vec<f64>,
    /// Riccati iterations taken.
    pub iterations: usize,
}

/// Iterates the covariance recursion from `P0` until `P-` changes by no
/// more than `1e-14` of its size (at most 100 000 steps). `None` when it does
/// not settle, diverges or `S` loses definiteness: no steady state.
#[must_use]
pub fn steady_state(model: &Model) -> Option<SteadyState> {
    const MAX_ITER: usize = 100_000;
    let mut w = Work::new(model);
    let mut last = vec![f64::NAN; model.k * model.k];
    for it in 0..MAX_ITER {
        w.predict(&model.a, &model.q);
        if !w.innovation_cov(&model.h, &model.r) {
            return None;
        }
        w.compute_gain();
        w.v.fill(0.0);
        w.update(&model.h, &model.r);
        let scale = w.covp.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if !scale.is_finite() || scale > 1e300 {
            return None;
        }
        let change = w
            .covp
            .iter()
            .zip(&last)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        if it > 0 && change <= 1e-14 * scale {
            return Some(SteadyState {
                gain: w.gain,
                cov_pred: w.covp,
                cov: w.cov,
                s: w.s,
                iterations: it + 1,
            });
        }
        last.copy_from_slice(&w.covp);
    }
    None
}

/// Runs the Kalman filter over `z` (`n` rows of `p` measurements).
///
/// `keep_predicted` keeps the predicted means and covariances (the smoother
/// needs them).
pub fn filter(
    model: &Model,
    z: &[f64],
    opts: Options,
    keep_predicted: bool,
) -> Result<Output, Error> {
    let n = model::check_measurements(z, model.p)?;
    if opts.steady_state {
        return filter_steady(model, z, n, opts, keep_predicted);
    }
    if model.is_scalar() {
        return filter_scalar(model, z, n, opts.skip_missing, keep_predicted);
    }
    let (k, p) = (model.k, model.p);
    let missing = model::missing_mask(z, p, opts.skip_missing)?;
    let mut out = Output::new(n, k, p, keep_predicted);
    let mut w = Work::new(model);
    let mut ll = Neumaier::default();
    for t in 0..n {
        w.predict(&model.a, &model.q);
        if keep_predicted {
            out.x_pred[t * k..(t + 1) * k].copy_from_slice(&w.xp);
            out.cov_pred[t * k * k..(t + 1) * k * k].copy_from_slice(&w.covp);
        }
        if !w.innovation_cov(&model.h, &model.r) {
            return Err(singular_s(t));
        }
        if missing[t] {
            w.skip();
            out.innovations[t * p..(t + 1) * p].fill(f64::NAN);
        } else {
            w.innovation(&model.h, &z[t * p..(t + 1) * p]);
            w.compute_gain();
            w.update(&model.h, &model.r);
            ll.add(w.loglik_term());
            out.innovations[t * p..(t + 1) * p].copy_from_slice(&w.v);
        }
        out.innovation_var[t * p * p..(t + 1) * p * p].copy_from_slice(&w.s);
        out.x[t * k..(t + 1) * k].copy_from_slice(&w.x);
        out.cov[t * k * k..(t + 1) * k * k].copy_from_slice(&w.cov);
    }
    out.loglik = ll.value();
    out.missing = missing;
    Ok(out)
}

/// The one-state, one-measurement filter, written out in scalars.
fn filter_scalar(
    model: &Model,
    z: &[f64],
    n: usize,
    skip_missing: bool,
    keep_predicted: bool,
) -> Result<Output, Error> {
    let (a, h, q, r) = (model.a[0], model.h[0], model.q[0], model.r[0]);
    let mut out = Output::new(n, 1, 1, keep_predicted);
    let mut x = model.x0[0];
    let mut pc = model.p0[0];
    // The covariance recursion's values at the last update, reused while the
    // predicted covariance repeats exactly.
    let mut last_pp = f64::NAN;
    let (mut s, mut inv_s, mut gain, mut p_new, mut half_log) = (0.0, 0.0, 0.0, 0.0, 0.0);
    let mut ll = Neumaier::default();
    for t in 0..n {
        let xp = a * x;
        let pp = a * pc * a + q;
        if keep_predicted {
            out.x_pred[t] = xp;
            out.cov_pred[t] = pp;
        }
        let zt = z[t];
        // Exact comparison on purpose: a bit-identical P- gives bit-identical
        // S, K and P, so reusing them changes no digit.
        #[allow(clippy::float_cmp)]
        let changed = pp != last_pp;
        if changed {
            s = h * pp * h + r;
            if !(s > 0.0 && s.is_finite()) {
                return Err(singular_s(t));
            }
            inv_s = 1.0 / s;
            gain = pp * h * inv_s;
            let f = 1.0 - gain * h;
            p_new = f * pp * f + gain * r * gain;
            half_log = 0.5 * (LN_2PI + s.ln());
            last_pp = pp;
        }
        out.innovation_var[t] = s;
        if zt.is_finite() {
            let v = zt - h * xp;
            x = xp + gain * v;
            pc = p_new;
            ll.add(-half_log - 0.5 * v * v * inv_s);
            out.innovations[t] = v;
        } else if zt.is_nan() && skip_missing {
            x = xp;
            pc = pp;
            out.innovations[t] = f64::NAN;
            out.missing[t] = true;
        } else {
            return Err(Error::NonFiniteMeasurement {
                index: t,
                value: zt,
            });
        }
        out.x[t] = x;
        out.cov[t] = pc;
    }
    out.loglik = ll.value();
    Ok(out)
}

/// The filter with the steady-state gain from the first step: `P-`, `P` and
/// `S` are constant, only the means move.
fn filter_steady(
    model: &Model,
    z: &[f64],
    n: usize,
    opts: Options,
    keep_predicted: bool,
) -> Result<Output, Error> {
    let ss = steady_state(model).ok_or_else(|| {
        Error::InvalidParameter(
            "the Riccati recursion of this model does not settle, so there is no \
             steady-state gain (the model is not detectable or not stabilisable); \
             use the time-varying filter (steady_state=False)"
                .to_string(),
        )
    })?;
    let (k, p) = (model.k, model.p);
    let missing = model::missing_mask(z, p, opts.skip_missing)?;
    let mut out = Output::new(n, k, p, keep_predicted);
    let mut w = Work::new(model);
    w.s.copy_from_slice(&ss.s);
    if !dense::cholesky(&ss.s, p, &mut w.ls) {
        return Err(singular_s(0));
    }
    w.gain.copy_from_slice(&ss.gain);
    let mut ll = Neumaier::default();
    let mut hx = vec![0.0; p];
    let mut kv = vec![0.0; k];
    for t in 0..n {
        dense::mul_vec(&model.a, &w.x, k, k, &mut w.xp);
        if keep_predicted {
            out.x_pred[t * k..(t + 1) * k].copy_from_slice(&w.xp);
            out.cov_pred[t * k * k..(t + 1) * k * k].copy_from_slice(&ss.cov_pred);
        }
        let cov = if missing[t] {
            w.x.copy_from_slice(&w.xp);
            out.innovations[t * p..(t + 1) * p].fill(f64::NAN);
            &ss.cov_pred
        } else {
            dense::mul_vec(&model.h, &w.xp, p, k, &mut hx);
            for j in 0..p {
                w.v[j] = z[t * p + j] - hx[j];
            }
            dense::mul_vec(&w.gain, &w.v, k, p, &mut kv);
            for i in 0..k {
                w.x[i] = w.xp[i] + kv[i];
            }
            ll.add(w.loglik_term());
            out.innovations[t * p..(t + 1) * p].copy_from_slice(&w.v);
            &ss.cov
        };
        out.innovation_var[t * p * p..(t + 1) * p * p].copy_from_slice(&ss.s);
        out.x[t * k..(t + 1) * k].copy_from_slice(&w.x);
        out.cov[t * k * k..(t + 1) * k * k].copy_from_slice(cov);
    }
    out.loglik = ll.value();
    out.missing = missing;
    Ok(out)
}

/// The filter's output and the smoothed means and covariances.
#[derive(Debug, Clone)]
pub struct Smoothed {
    /// The forward pass (with its predicted moments).
    pub filtered: Output,
    /// Smoothed means `E[X | all z]`, `n x k`.
    pub x: Vec<f64>,
    /// Smoothed covariances, `n x k x k`.
    pub cov: Vec<f64>,
}

/// The Rauch-Tung-Striebel smoother over `z`: the filter forwards, then the
/// backward recursion of the module documentation.
pub fn smooth(model: &Model, z: &[f64], opts: Options) -> Result<Smoothed, Error> {
    let f = filter(model, z, opts, true)?;
    let (n, k) = (f.n, f.k);
    let mut xs = f.x.clone();
    let mut ps = f.cov.clone();
    if n < 2 {
        return Ok(Smoothed {
            filtered: f,
            x: xs,
            cov: ps,
        });
    }
    if k == 1 {
        let a = model.a[0];
        for t in (0..n - 1).rev() {
            let pp = f.cov_pred[t + 1];
            let c = if pp > 0.0 { f.cov[t] * a / pp } else { 0.0 };
            xs[t] = f.x[t] + c * (xs[t + 1] - f.x_pred[t + 1]);
            ps[t] = f.cov[t] + c * (ps[t + 1] - pp) * c;
        }
        return Ok(Smoothed {
            filtered: f,
            x: xs,
            cov: ps,
        });
    }
    let kk = k * k;
    let mut l = vec![0.0; kk];
    let mut ct = vec![0.0; kk];
    let mut c = vec![0.0; kk];
    let mut d = vec![0.0; kk];
    let mut t1 = vec![0.0; kk];
    let mut col = vec![0.0; k];
    let mut dx = vec![0.0; k];
    let mut cdx = vec![0.0; k];
    for t in (0..n - 1).rev() {
        let covp = &f.cov_pred[(t + 1) * kk..(t + 2) * kk];
        if !dense::cholesky(covp, k, &mut l) {
            return Err(Error::NotPositiveDefinite(format!(
                "the predicted state covariance at step {} is singular, so the \
                 Rauch-Tung-Striebel smoother cannot invert it; give Q (or P0) \
                 positive definite",
                t + 1
            )));
        }
        // C' = (P-)^-1 A P_t
        dense::mul(&model.a, &f.cov[t * kk..(t + 1) * kk], k, k, k, &mut ct);
        dense::chol_solve(&l, k, &mut ct, k, &mut col);
        for i in 0..k {
            for j in 0..k {
                c[i * k + j] = ct[j * k + i];
            }
        }
        for i in 0..k {
            dx[i] = xs[(t + 1) * k + i] - f.x_pred[(t + 1) * k + i];
        }
        dense::mul_vec(&c, &dx, k, k, &mut cdx);
        for i in 0..k {
            xs[t * k + i] = f.x[t * k + i] + cdx[i];
        }
        for i in 0..kk {
            d[i] = ps[(t + 1) * kk + i] - covp[i];
        }
        dense::mul(&c, &d, k, k, k, &mut t1);
        dense::mul_bt(&t1, &c, k, k, k, &mut d);
        dense::symmetrize(&mut d, k);
        for i in 0..kk {
            ps[t * kk + i] = f.cov[t * kk + i] + d[i];
        }
    }
    Ok(Smoothed {
        filtered: f,
        x: xs,
        cov: ps,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ar2() -> Model {
        Model::new(
            2,
            1,
            vec![0.5, -0.2, 1.0, 0.0],
            vec![1.0, 0.0],
            vec![2.0, 0.0, 0.0, 0.1],
            vec![0.5],
            vec![0.3, -0.1],
            vec![3.0, 0.5, 0.5, 2.0],
        )
        .unwrap()
    }

    fn series(n: usize) -> Vec<f64> {
        (0..n)
            .map(|i| ((i * 7919) % 13) as f64 * 0.3 - 1.8)
            .collect()
    }

    #[test]
    fn scalar_path_equals_the_general_path() {
        // A 1-state model given as the first state of an uncoupled 2-state
        // model runs the general code on the same numbers.
        let m1 = Model::new(
            1,
            1,
            vec![0.9],
            vec![1.0],
            vec![0.3],
            vec![0.7],
            vec![0.2],
            vec![1.5],
        )
        .unwrap();
        let m2 = Model::new(
            2,
            1,
            vec![0.9, 0.0, 0.0, 0.5],
            vec![1.0, 0.0],
            vec![0.3, 0.0, 0.0, 1.0],
            vec![0.7],
            vec![0.2, 0.0],
            vec![1.5, 0.0, 0.0, 1.0],
        )
        .unwrap();
        let z = series(200);
        let a = filter(&m1, &z, Options::default(), false).unwrap();
        let b = filter(&m2, &z, Options::default(), false).unwrap();
        for t in 0..200 {
            assert!((a.x[t] - b.x[2 * t]).abs() < 1e-13);
            assert!((a.cov[t] - b.cov[4 * t]).abs() < 1e-13);
        }
        assert!((a.loglik - b.loglik).abs() < 1e-10 * a.loglik.abs());
    }

    #[test]
    fn first_step_by_hand() {
        let m = Model::ar1(0.5, 1.0, 1.0).unwrap(); // P0 = 4/3
        let out = filter(&m, &[2.0], Options::default(), false).unwrap();
        let pp = 0.25 * 4.0 / 3.0 + 1.0; // 4/3
        let s = pp + 1.0;
        let k = pp / s;
        assert!((out.x[0] - k * 2.0).abs() < 1e-15);
        assert!((out.cov[0] - pp * (1.0 - k)).abs() < 1e-15);
        let ll = -0.5 * (LN_2PI + s.ln() + 4.0 / s);
        assert!((out.loglik - ll).abs() < 1e-15);
    }

    #[test]
    fn steady_state_gain_solves_the_riccati_equation() {
        let m = Model::ar1(0.174, 1.0, 1.0).unwrap();
        let ss = steady_state(&m).unwrap();
        // Scalar DARE: P = a^2 P r / (P + r) + q.
        let p = ss.cov_pred[0];
        assert!((p - (0.174f64.powi(2) * p / (p + 1.0) + 1.0)).abs() < 1e-14);
        assert!((ss.gain[0] - p / (p + 1.0)).abs() < 1e-15);
        // A random walk seen through no measurement has none.
        let blind = Model::new(
            1,
            1,
            vec![1.1],
            vec![0.0],
            vec![1.0],
            vec![1.0],
            vec![0.0],
            vec![1.0],
        )
        .unwrap();
        assert!(steady_state(&blind).is_none());
    }

    #[test]
    fn steady_mode_equals_time_varying_once_settled() {
        let m = ar2();
        let z = series(400);
        let a = filter(&m, &z, Options::default(), false).unwrap();
        let b = filter(
            &m,
            &z,
            Options {
                steady_state: true,
                ..Options::default()
            },
            false,
        )
        .unwrap();
        for t in 300..400 {
            assert!((a.x[2 * t] - b.x[2 * t]).abs() < 1e-10);
        }
    }

    #[test]
    fn missing_measurement_predicts_through() {
        let m = ar2();
        let mut z = series(50);
        z[10] = f64::NAN;
        assert!(filter(&m, &z, Options::default(), false).is_err());
        let o = filter(
            &m,
            &z,
            Options {
                skip_missing: true,
                ..Options::default()
            },
            true,
        )
        .unwrap();
        assert!(o.missing[10] && o.innovations[10].is_nan());
        assert_eq!(&o.x[20..22], &o.x_pred[20..22]);
        assert_eq!(&o.cov[40..44], &o.cov_pred[40..44]);
        // The skipped step adds no loglik term: a filter over the first ten
        // steps and one restarted from step 10's prediction add up.
        let head = filter(&m, &z[..10], Options::default(), false).unwrap();
        let mut rest = m.clone();
        rest.x0 = o.x[20..22].to_vec();
        rest.p0 = o.cov[40..44].to_vec();
        let tail = filter(&rest, &z[11..], Options::default(), false).unwrap();
        assert!((o.loglik - head.loglik - tail.loglik).abs() < 1e-10);
    }

    #[test]
    fn smoother_ends_at_the_filter_and_shrinks_variance() {
        let m = ar2();
        let z = series(100);
        let s = smooth(&m, &z, Options::default()).unwrap();
        assert_eq!(&s.x[198..200], &s.filtered.x[198..200]);
        for t in 0..99 {
            assert!(s.cov[4 * t] <= s.filtered.cov[4 * t] + 1e-12);
        }
    }
}
