//! Adaptive Kalman filters: the Kalman filter of [`super::kalman`] with `R`
//! (and optionally `Q`) estimated online from the innovations `v`.
//!
//! **Sage-Husa** with forgetting factor `b` (Sage & Husa 1969; the fading
//! memory form of e.g. Yang & Gao 2006): at update `j = 1, 2, ...`, with
//! `d_j = (1 - b) / (1 - b^(j+1))`,
//!
//! ```text
//! R_j = (1 - d_j) R_{j-1} + d_j (v v' - H P- H')
//! Q_j = (1 - d_j) Q_{j-1} + d_j (K v v' K' + P - A P_{j-1} A')
//! ```
//!
//! a weighted average of single-step estimates whose weights fall by `b`
//! per step (memory about `1 / (1 - b)` steps). When an estimate is not
//! positive (semi-)definite, the biased but safe `(1 - d) R + d v v'` (and
//! `(1 - d) Q + d K v v' K'`) is used instead.
//!
//! **Innovation-based** (Mehra 1970; Mohamed & Schwarz 1999): over the
//! last `W` innovations, `C_v = (1/W) sum v v'`, then
//!
//! ```text
//! R = C_v - H P- H'        Q = K C_v K'
//! ```
//!
//! from the step the window is full; an `R` estimate that is not positive
//! definite is not taken (the previous `R` stays).
//!
//! Both report the `R` (and `Q`) in force at every step.

use super::dense;
use super::kalman::{self, singular_s, Work};
use super::model::{self, Model};
use crate::sum::Neumaier;
use crate::Error;

/// Which estimator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Method {
    /// Sage-Husa with forgetting factor `forgetting` in `(0, 1)`.
    SageHusa {
        /// Forgetting factor `b`.
        forgetting: f64,
    },
    /// Windowed innovation covariance over `window` steps (>= 1).
    Innovation {
        /// Window length `W`, steps.
        window: usize,
    },
}

/// Options of [`filter`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Options {
    /// The estimator.
    pub method: Method,
    /// Estimate `R`.
    pub estimate_r: bool,
    /// Estimate `Q`.
    pub estimate_q: bool,
    /// Predict through a NaN measurement instead of failing.
    pub skip_missing: bool,
}

/// The filter's output and the noise covariances at every step.
#[derive(Debug, Clone)]
pub struct Output {
    /// Means, covariances, innovations, log-likelihood (with the estimated
    /// `R`, `Q` of each step).
    pub filter: kalman::Output,
    /// `R` in force at each step, `n x p x p`.
    pub r_trace: Vec<f64>,
    /// `Q` in force at each step (after its update), `n x k x k`.
    pub q_trace: Vec<f64>,
}

fn check(opts: &Options) -> Result<(), Error> {
    match opts.method {
        Method::SageHusa { forgetting } if !(forgetting > 0.0 && forgetting < 1.0) => {
            Err(Error::InvalidParameter(format!(
                "forgetting factor {forgetting} is outside (0, 1); 0.95 to 0.999 remembers \
                 about 20 to 1000 steps"
            )))
        }
        Method::Innovation { window: 0 } => Err(Error::InvalidParameter(
            "window is 0: the innovation-based estimate needs a window of at least 1 step \
             (tens to hundreds for a useful estimate)"
                .to_string(),
        )),
        _ => Ok(()),
    }
}

/// `candidate` if it is positive definite (`strict`) or semi-definite.
fn accept(candidate: &[f64], n: usize, strict: bool, scratch: &mut [f64]) -> bool {
    if strict {
        dense::cholesky(candidate, n, scratch)
    } else {
        dense::psd_factor(candidate, n, scratch)
    }
}

/// Runs the adaptive filter over `z` (`n` rows of `p`).
#[allow(clippy::too_many_lines)]
pub fn filter(model: &Model, z: &[f64], opts: Options) -> Result<Output, Error> {
    check(&opts)?;
    let (k, p) = (model.k, model.p);
    let (kk, pp) = (k * k, p * p);
    let n = model::check_measurements(z, p)?;
    let missing = model::missing_mask(z, p, opts.skip_missing)?;
    let mut out = kalman::Output {
        n,
        k,
        p,
        x: vec![0.0; n * k],
        cov: vec![0.0; n * kk],
        x_pred: Vec::new(),
        cov_pred: Vec::new(),
        innovations: vec![0.0; n * p],
        innovation_var: vec![0.0; n * pp],
        loglik: 0.0,
        missing,
    };
    let mut r_trace = vec![0.0; n * pp];
    let mut q_trace = vec![0.0; n * kk];
    let mut r = model.r.clone();
    let mut q = model.q.clone();
    let mut w = Work::new(model);
    let mut ll = Neumaier::default();
    let mut updates = 0i32;
    // Scratch.
    let mut hph = vec![0.0; pp];
    let mut vv = vec![0.0; pp];
    let mut cand_r = vec![0.0; pp];
    let mut cand_q = vec![0.0; kk];
    let mut kvvk = vec![0.0; kk];
    let mut kv = vec![0.0; k];
    let mut lr = vec![0.0; pp];
    let mut lq = vec![0.0; kk];
    let mut kc = vec![0.0; k * p];
    let mut pht = vec![0.0; k * p];
    // Innovation window: a ring of innovations and their running sum of
    // outer products, recomputed every `window` pushes against drift.
    let window = match opts.method {
        Method::Innovation { window } => window,
        Method::SageHusa { .. } => 0,
    };
    let mut ring = vec![0.0; window * p];
    let mut pushed = 0usize;
    let mut sum_vv = vec![0.0; pp];
    let mut cv = vec![0.0; pp];
    for t in 0..n {
        w.predict(&model.a, &q);
        if out.missing[t] {
            if !w.innovation_cov(&model.h, &r) {
                return Err(singular_s(t));
            }
            w.skip();
            out.innovations[t * p..(t + 1) * p].fill(f64::NAN);
        } else {
            w.innovation(&model.h, &z[t * p..(t + 1) * p]);
            // H P- H'
            dense::mul_bt(&w.covp, &model.h, k, k, p, &mut pht);
            dense::mul(&model.h, &pht, p, k, p, &mut hph);
            for i in 0..p {
                for j in 0..p {
                    vv[i * p + j] = w.v[i] * w.v[j];
                }
            }
            let mut d = 0.0;
            let mut window_full = false;
            match opts.method {
                Method::SageHusa { forgetting: b } => {
                    updates += 1;
                    d = (1.0 - b) / (1.0 - b.powi(updates + 1));
                    if opts.estimate_r {
                        for i in 0..pp {
                            cand_r[i] = (1.0 - d) * r[i] + d * (vv[i] - hph[i]);
                        }
                        if accept(&cand_r, p, true, &mut lr) {
                            r.copy_from_slice(&cand_r);
                        } else {
                            for i in 0..pp {
                                cand_r[i] = (1.0 - d) * r[i] + d * vv[i];
                            }
                            if accept(&cand_r, p, true, &mut lr) {
                                r.copy_from_slice(&cand_r);
                            }
                        }
                    }
                }
                Method::Innovation { window } => {
                    let slot = pushed % window;
                    if pushed >= window {
                        let old = &ring[slot * p..(slot + 1) * p];
                        for i in 0..p {
                            for j in 0..p {
                                sum_vv[i * p + j] -= old[i] * old[j];
                            }
                        }
                    }
                    ring[slot * p..(slot + 1) * p].copy_from_slice(&w.v);
                    for i in 0..pp {
                        sum_vv[i] += vv[i];
                    }
                    pushed += 1;
                    if pushed.is_multiple_of(window) {
                        // Recompute the sum exactly from the ring.
                        sum_vv.fill(0.0);
                        for row in ring.chunks_exact(p) {
                            for i in 0..p {
                                for j in 0..p {
                                    sum_vv[i * p + j] += row[i] * row[j];
                                }
                            }
                        }
                    }
                    if pushed >= window {
                        window_full = true;
                        for i in 0..pp {
                            cv[i] = sum_vv[i] / window as f64;
                        }
                        if opts.estimate_r {
                            for i in 0..pp {
                                cand_r[i] = cv[i] - hph[i];
                            }
                            dense::symmetrize(&mut cand_r, p);
                            if accept(&cand_r, p, true, &mut lr) {
                                r.copy_from_slice(&cand_r);
                            }
                        }
                    }
                }
            }
            if !w.innovation_cov(&model.h, &r) {
                return Err(singular_s(t));
            }
            w.compute_gain();
            w.update(&model.h, &r);
            ll.add(w.loglik_term());
            out.innovations[t * p..(t + 1) * p].copy_from_slice(&w.v);
            if opts.estimate_q {
                match opts.method {
                    Method::SageHusa { .. } => {
                        dense::mul_vec(&w.gain, &w.v, k, p, &mut kv);
                        for i in 0..k {
                            for j in 0..k {
                                kvvk[i * k + j] = kv[i] * kv[j];
                            }
                        }
                        // A P_{j-1} A' = P- - Q (the Q of this step's predict).
                        for i in 0..kk {
                            let apa = w.covp[i] - q[i];
                            cand_q[i] = (1.0 - d) * q[i] + d * (kvvk[i] + w.cov[i] - apa);
                        }
                        dense::symmetrize(&mut cand_q, k);
                        if accept(&cand_q, k, false, &mut lq) {
                            q.copy_from_slice(&cand_q);
                        } else {
                            for i in 0..kk {
                                cand_q[i] = (1.0 - d) * q[i] + d * kvvk[i];
                            }
                            q.copy_from_slice(&cand_q);
                        }
                    }
                    Method::Innovation { .. } => {
                        if window_full {
                            dense::mul(&w.gain, &cv, k, p, p, &mut kc);
                            dense::mul_bt(&kc, &w.gain, k, p, k, &mut cand_q);
                            dense::symmetrize(&mut cand_q, k);
                            q.copy_from_slice(&cand_q);
                        }
                    }
                }
            }
        }
        out.innovation_var[t * pp..(t + 1) * pp].copy_from_slice(&w.s);
        out.x[t * k..(t + 1) * k].copy_from_slice(&w.x);
        out.cov[t * kk..(t + 1) * kk].copy_from_slice(&w.cov);
        r_trace[t * pp..(t + 1) * pp].copy_from_slice(&r);
        q_trace[t * kk..(t + 1) * kk].copy_from_slice(&q);
    }
    out.loglik = ll.value();
    Ok(Output {
        filter: out,
        r_trace,
        q_trace,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::filter::rng;
    use rand_distr::{Distribution, StandardNormal};

    fn data(n: usize, phi: f64, q: f64, r: f64) -> Vec<f64> {
        let mut s = rng::stream(42, 0, 0);
        let mut x = 0.0;
        (0..n)
            .map(|_| {
                let a: f64 = StandardNormal.sample(&mut s);
                let b: f64 = StandardNormal.sample(&mut s);
                x = phi * x + q.sqrt() * a;
                x + r.sqrt() * b
            })
            .collect()
    }

    #[test]
    fn both_recover_r_from_a_tenfold_wrong_start() {
        let z = data(40_000, 0.9, 0.1, 1.0);
        let wrong = Model::ar1(0.9, 0.1, 10.0).unwrap();
        for method in [
            Method::SageHusa { forgetting: 0.999 },
            Method::Innovation { window: 2000 },
        ] {
            let o = filter(
                &wrong,
                &z,
                Options {
                    method,
                    estimate_r: true,
                    estimate_q: false,
                    skip_missing: false,
                },
            )
            .unwrap();
            let tail = &o.r_trace[30_000..];
            let mean = tail.iter().sum::<f64>() / tail.len() as f64;
            assert!((mean - 1.0).abs() < 0.1, "{method:?}: R -> {mean}");
        }
    }

    #[test]
    fn without_estimation_it_is_the_kalman_filter() {
        let m = Model::ar1(0.9, 0.1, 1.0).unwrap();
        let z = data(500, 0.9, 0.1, 1.0);
        let kf = kalman::filter(&m, &z, kalman::Options::default(), false).unwrap();
        let o = filter(
            &m,
            &z,
            Options {
                method: Method::SageHusa { forgetting: 0.99 },
                estimate_r: false,
                estimate_q: false,
                skip_missing: false,
            },
        )
        .unwrap();
        for (a, b) in kf.x.iter().zip(&o.filter.x) {
            assert!((a - b).abs() < 1e-12);
        }
        assert!((kf.loglik - o.filter.loglik).abs() < 1e-9);
    }

    #[test]
    fn rejects_bad_options() {
        let m = Model::ar1(0.9, 0.1, 1.0).unwrap();
        for method in [
            Method::SageHusa { forgetting: 1.0 },
            Method::Innovation { window: 0 },
        ] {
            assert!(filter(
                &m,
                &[0.0],
                Options {
                    method,
                    estimate_r: true,
                    estimate_q: false,
                    skip_missing: false
                }
            )
            .is_err());
        }
    }
}
