//! The particle filter (sequential importance resampling) on the linear
//! state-space model, with log-weights throughout.
//!
//! With `N` particles `x^i` and log-weights `l^i` (normalised so that
//! `ln sum exp l^i = 0`), each step `t`:
//!
//! 1. **propagate**: `x^i ~ q(x | x^i_{t-1}, z_t)`: the transition
//!    `N(A x, Q)` (`bootstrap`), or for the linear Gaussian model the
//!    optimal proposal `p(x | x_{t-1}, z_t) = N(A x + K (z - H A x), Q - K H Q)`,
//!    `K = Q H' S^-1`, `S = H Q H' + R` (Doucet, Godsill & Andrieu 2000);
//! 2. **weight**: `l^i += ln g(z_t | x^i)` (bootstrap; Gaussian `N(H x, R)` or
//!    Student t with `df` degrees of freedom and scale `R`), or
//!    `ln N(z_t; H A x^i_{t-1}, S)` (optimal);
//! 3. **estimate** before resampling: the weighted mean and covariance;
//!    the log-likelihood increment `ln sum exp l^i` (an unbiased estimate of
//!    `p(z_t | z_0..z_{t-1})` in the exponential, Del Moral 2004);
//! 4. **resample** when the effective sample size
//!    `ESS = (sum w)^2 / sum w^2` falls below `ess_threshold * N` (always
//!    when the threshold is 1: the study's filter), resetting `l^i = -ln N`.
//!
//! The one-state, one-measurement model takes a fast path written in
//! scalars, which draws each step's normals in one batch by a vectorised
//! Box-Muller transform (module `normal`) from eight Xoshiro256++
//! generators seeded from the run's stream ([`rng::Lanes`]). Randomness
//! comes from one [`Stream`] per run; [`run_many`] gives channel `c`, run
//! `r` the stream `(seed, c, r)`, so results do not depend on the thread
//! count.

use rand::Rng;
use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;

use super::dense;
use super::kalman::LN_2PI;
use super::model::{self, Model};
use super::normal;
use super::resample::{self, Resampler, Scratch};
use super::rng::{self, Stream};
use crate::Error;

/// How particles are moved.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Proposal {
    /// The transition density `p(x_t | x_{t-1})`.
    Bootstrap,
    /// `p(x_t | x_{t-1}, z_t)`, exact for the linear Gaussian model.
    Optimal,
}

impl Proposal {
    /// Parses `bootstrap` or `optimal`.
    pub fn from_name(name: &str) -> Result<Proposal, Error> {
        match name {
            "bootstrap" => Ok(Proposal::Bootstrap),
            "optimal" => Ok(Proposal::Optimal),
            _ => Err(Error::InvalidParameter(format!(
                "unknown proposal {name:?}; choose one of bootstrap, optimal"
            ))),
        }
    }
}

/// The measurement density `g(z | x)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Likelihood {
    /// `N(H x, R)`.
    Gaussian,
    /// Multivariate Student t centred on `H x` with scale matrix `R` and
    /// `df` degrees of freedom (its covariance is `R df / (df - 2)`).
    StudentT {
        /// Degrees of freedom, > 0.
        df: f64,
    },
}

impl Likelihood {
    /// Parses `gaussian` or `student_t` (with `df`).
    pub fn from_name(name: &str, df: f64) -> Result<Likelihood, Error> {
        match name {
            "gaussian" => Ok(Likelihood::Gaussian),
            "student_t" => {
                if df > 0.0 && df.is_finite() {
                    Ok(Likelihood::StudentT { df })
                } else {
                    Err(Error::InvalidParameter(format!(
                        "df {df} is not a positive finite number of degrees of freedom"
                    )))
                }
            }
            _ => Err(Error::InvalidParameter(format!(
                "unknown likelihood {name:?}; choose one of gaussian, student_t"
            ))),
        }
    }
}

/// Options of [`run`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Options {
    /// Number of particles, >= 1.
    pub particles: usize,
    /// The resampling scheme.
    pub resampler: Resampler,
    /// Resample when `ESS < ess_threshold * particles`; 1 resamples every
    /// step, 0 never. In `[0, 1]`.
    pub ess_threshold: f64,
    /// How particles move.
    pub proposal: Proposal,
    /// The measurement density.
    pub likelihood: Likelihood,
    /// Predict through a NaN measurement instead of failing.
    pub skip_missing: bool,
}

/// One run's output per step (`n` steps, `k` states, `p` measurements).
#[derive(Debug, Clone, Default)]
pub struct Output {
    /// Steps.
    pub n: usize,
    /// States.
    pub k: usize,
    /// Measurements per step.
    pub p: usize,
    /// Weighted means of the particles, `n x k`.
    pub x: Vec<f64>,
    /// Weighted covariances, `n x k x k`.
    pub cov: Vec<f64>,
    /// `z - H A x_{t-1}`, with `x_{t-1}` the previous estimate (NaN where
    /// missing), `n x p`.
    pub innovations: Vec<f64>,
    /// `H (A P_{t-1} A' + Q) H' + cov(v)`, `n x p x p` (infinite for a
    /// Student t with `df <= 2`).
    pub innovation_var: Vec<f64>,
    /// Effective sample size after weighting, before resampling.
    pub ess: Vec<f64>,
    /// Whether the step resampled.
    pub resampled: Vec<bool>,
    /// Estimate of the log-likelihood `sum ln p(z_t | z_0..z_{t-1})`.
    pub loglik: f64,
    /// Steps whose measurement was missing and skipped.
    pub missing: Vec<bool>,
}

/// `ln Gamma(x)` for `x > 0` (Lanczos, g = 7, 9 terms; about 1e-15
/// relative).
fn ln_gamma(x: f64) -> f64 {
    const G: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection: Gamma(x) Gamma(1 - x) = pi / sin(pi x).
        return (std::f64::consts::PI / (std::f64::consts::PI * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut a = G[0];
    let t = x + 7.5;
    for (i, g) in G.iter().enumerate().skip(1) {
        a += g / (x + i as f64);
    }
    0.5 * LN_2PI + (x + 0.5) * t.ln() - t + a.ln()
}

/// `ln Gamma(b + h) - ln Gamma(b)` for `b > 0`, `h >= 0`, without the
/// cancellation of two large logarithms: for `b > 100` from the Stirling
/// series, `(b + h - 1/2) ln(b + h) - (b - 1/2) ln b - h` written with
/// `ln_1p(h / b)`, plus the differences of its `1/(12x) - 1/(360x^3) +
/// 1/(1260x^5)` tails (truncation below 1e-17).
fn ln_gamma_ratio(b: f64, h: f64) -> f64 {
    if b <= 100.0 {
        return ln_gamma(b + h) - ln_gamma(b);
    }
    let a = b + h;
    let tail = |x: f64| {
        let x2 = x * x;
        (1.0 / 12.0 - (1.0 / 360.0 - 1.0 / (1260.0 * x2)) / x2) / x
    };
    (b - 0.5) * (h / b).ln_1p() + h * a.ln() - h + (tail(a) - tail(b))
}

/// Constants of a run, checked once.
pub(super) struct Prepared {
    k: usize,
    p: usize,
    /// Factor of Q (bootstrap moves, and every move of a missing step).
    lq: Vec<f64>,
    /// Factor of P0.
    l0: Vec<f64>,
    /// Cholesky factor of R.
    lr: Vec<f64>,
    /// `ln g = c0 + ...`: the density's constant.
    c0: f64,
    /// Student t: `(df + p) / 2` and `df`; 0 for Gaussian.
    half_dfp: f64,
    df: f64,
    /// Covariance of the measurement noise (`R`, or `R df/(df-2)`).
    r_cov: Vec<f64>,
    /// Optimal proposal: gain `K = Q H' S^-1` (`k x p`), factor of `S`,
    /// factor of `Q - K H Q`, constant `-1/2 (p ln 2 pi + ln det S)`.
    ko: Vec<f64>,
    lso: Vec<f64>,
    lsig: Vec<f64>,
    co: f64,
}

#[allow(clippy::too_many_lines)]
fn prepare(model: &Model, opts: &Options) -> Result<Prepared, Error> {
    if opts.particles == 0 {
        return Err(Error::InvalidParameter(
            "particles is 0: the particle filter needs at least 1 particle (hundreds to \
             thousands for a useful estimate)"
                .to_string(),
        ));
    }
    if !(0.0..=1.0).contains(&opts.ess_threshold) {
        return Err(Error::InvalidParameter(format!(
            "ess_threshold {} is outside [0, 1]: resample when ESS < threshold x particles \
             (1 every step, 0 never)",
            opts.ess_threshold
        )));
    }
    let (k, p) = (model.k, model.p);
    let mut lq = vec![0.0; k * k];
    let mut l0 = vec![0.0; k * k];
    let mut lr = vec![0.0; p * p];
    if !dense::psd_factor(&model.q, k, &mut lq) {
        return Err(Error::NotPositiveDefinite(
            "Q is not positive semi-definite".to_string(),
        ));
    }
    if !dense::psd_factor(&model.p0, k, &mut l0) {
        return Err(Error::NotPositiveDefinite(
            "P0 is not positive semi-definite".to_string(),
        ));
    }
    if !dense::cholesky(&model.r, p, &mut lr) {
        return Err(Error::NotPositiveDefinite(
            "R is not positive definite: the particle filter weighs particles by the \
             measurement density, which needs R positive definite"
                .to_string(),
        ));
    }
    let logdet_r = dense::chol_logdet(&lr, p);
    let pf = p as f64;
    let (c0, half_dfp, df, r_cov) = match opts.likelihood {
        Likelihood::Gaussian => (-0.5 * (pf * LN_2PI + logdet_r), 0.0, 0.0, model.r.clone()),
        Likelihood::StudentT { df } => {
            let c = ln_gamma_ratio(0.5 * df, 0.5 * pf)
                - 0.5 * pf * (df * std::f64::consts::PI).ln()
                - 0.5 * logdet_r;
            let scale = if df > 2.0 {
                df / (df - 2.0)
            } else {
                f64::INFINITY
            };
            (
                c,
                0.5 * (df + pf),
                df,
                model.r.iter().map(|v| v * scale).collect(),
            )
        }
    };
    let (mut ko, mut lso, mut lsig, mut co) = (Vec::new(), Vec::new(), Vec::new(), 0.0);
    if opts.proposal == Proposal::Optimal {
        if opts.likelihood != Likelihood::Gaussian {
            return Err(Error::InvalidParameter(
                "the optimal proposal is exact for a Gaussian likelihood only; use \
                 proposal=\"bootstrap\" with likelihood=\"student_t\""
                    .to_string(),
            ));
        }
        // S = H Q H' + R, K = Q H' S^-1, Sigma = Q - K H Q.
        let mut qht = vec![0.0; k * p];
        dense::mul_bt(&model.q, &model.h, k, k, p, &mut qht);
        let mut s = vec![0.0; p * p];
        dense::mul(&model.h, &qht, p, k, p, &mut s);
        for (a, b) in s.iter_mut().zip(&model.r) {
            *a += b;
        }
        dense::symmetrize(&mut s, p);
        lso = vec![0.0; p * p];
        if !dense::cholesky(&s, p, &mut lso) {
            return Err(Error::NotPositiveDefinite(
                "H Q H' + R is not positive definite".to_string(),
            ));
        }
        let mut kt = vec![0.0; p * k];
        for i in 0..k {
            for j in 0..p {
                kt[j * k + i] = qht[i * p + j];
            }
        }
        let mut col = vec![0.0; p];
        dense::chol_solve(&lso, p, &mut kt, k, &mut col);
        ko = vec![0.0; k * p];
        for i in 0..k {
            for j in 0..p {
                ko[i * p + j] = kt[j * k + i];
            }
        }
        // Sigma = Q - K (H Q) = Q - K (Q H')'.
        let mut sig = model.q.clone();
        for i in 0..k {
            for j in 0..k {
                let mut v = 0.0;
                for t in 0..p {
                    v += ko[i * p + t] * qht[j * p + t];
                }
                sig[i * k + j] -= v;
            }
        }
        dense::symmetrize(&mut sig, k);
        lsig = vec![0.0; k * k];
        if !dense::psd_factor(&sig, k, &mut lsig) {
            return Err(Error::NotPositiveDefinite(
                "the optimal proposal's covariance Q - K H Q is not positive \
                 semi-definite (rounding); use proposal=\"bootstrap\""
                    .to_string(),
            ));
        }
        co = -0.5 * (pf * LN_2PI + dense::chol_logdet(&lso, p));
    }
    Ok(Prepared {
        k,
        p,
        lq,
        l0,
        lr,
        c0,
        half_dfp,
        df,
        r_cov,
        ko,
        lso,
        lsig,
        co,
    })
}

/// [`prepare`] for the tests of [`super::simd`].
#[cfg(test)]
pub(super) fn prepare_for_test(model: &Model, opts: &Options) -> Prepared {
    prepare(model, opts).unwrap()
}

fn vanished(t: usize) -> Error {
    Error::InvalidParameter(format!(
        "the particle weights became NaN at step {t} (the particles diverged: is the \
         model stable and are R and Q of the data's scale?)"
    ))
}

/// Runs the particle filter over `z` (`n` rows of `p`) with the random
/// stream `rng`.
pub fn run(model: &Model, z: &[f64], opts: &Options, rng: &mut Stream) -> Result<Output, Error> {
    let prep = prepare(model, opts)?;
    let n = model::check_measurements(z, model.p)?;
    let missing = model::missing_mask(z, model.p, opts.skip_missing)?;
    if model.is_scalar() {
        super::simd::run_scalar(model, z, n, missing, opts, &prep, rng)
    } else {
        run_general(model, z, n, missing, opts, &prep, rng)
    }
}

/// The per-step predicted moments used for the innovations, shared by both
/// paths: `m = A x`, `P- = A P A' + Q`, `v = z - H m`, `H P- H' + cov(v)`.
struct Predicted {
    m: Vec<f64>,
    pp: Vec<f64>,
    t1: Vec<f64>,
    hp: Vec<f64>,
}

impl Predicted {
    fn new(k: usize, p: usize) -> Predicted {
        Predicted {
            m: vec![0.0; k],
            pp: vec![0.0; k * k],
            t1: vec![0.0; k * k],
            hp: vec![0.0; p * k],
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn step(
        &mut self,
        model: &Model,
        r_cov: &[f64],
        x: &[f64],
        cov: &[f64],
        z: &[f64],
        v: &mut [f64],
        s: &mut [f64],
        is_missing: bool,
    ) {
        let (k, p) = (model.k, model.p);
        dense::mul_vec(&model.a, x, k, k, &mut self.m);
        dense::mul(&model.a, cov, k, k, k, &mut self.t1);
        dense::mul_bt(&self.t1, &model.a, k, k, k, &mut self.pp);
        for (a, b) in self.pp.iter_mut().zip(&model.q) {
            *a += b;
        }
        dense::mul(&model.h, &self.pp, p, k, k, &mut self.hp);
        dense::mul_bt(&self.hp, &model.h, p, k, p, s);
        for (a, b) in s.iter_mut().zip(r_cov) {
            *a += b;
        }
        if is_missing {
            v.fill(f64::NAN);
        } else {
            dense::mul_vec(&model.h, &self.m, p, k, v);
            for (vi, zi) in v.iter_mut().zip(z) {
                *vi = zi - *vi;
            }
        }
    }
}

#[inline]
fn normal(rng: &mut Stream) -> f64 {
    StandardNormal.sample(rng)
}

/// The scalar path: every quantity of the general one, in `f64`s; `F`:
/// compiled for FMA (see [`super::simd`]).
#[allow(clippy::too_many_lines)]
#[inline(always)]
pub(super) fn run_scalar_body<const F: bool>(
    model: &Model,
    z: &[f64],
    n: usize,
    missing: Vec<bool>,
    opts: &Options,
    prep: &Prepared,
    rng: &mut Stream,
) -> Result<Output, Error> {
    let np = opts.particles;
    let (a, h, q) = (model.a[0], model.h[0], model.q[0]);
    let inv_r = 1.0 / model.r[0];
    let sq = prep.lq[0];
    let student = matches!(opts.likelihood, Likelihood::StudentT { .. });
    let optimal = opts.proposal == Proposal::Optimal;
    let (ko, ssig, so) = if optimal {
        (prep.ko[0], prep.lsig[0], prep.lso[0] * prep.lso[0])
    } else {
        (0.0, 0.0, 1.0)
    };
    let inv_so = 1.0 / so;
    let inv_df = if student { 1.0 / prep.df } else { 0.0 };
    let always = opts.ess_threshold >= 1.0;
    let ess_min = opts.ess_threshold * np as f64;
    let ln_np = (np as f64).ln();

    let mut out = Output {
        n,
        k: 1,
        p: 1,
        x: vec![0.0; n],
        cov: vec![0.0; n],
        innovations: vec![0.0; n],
        innovation_var: vec![0.0; n],
        ess: vec![0.0; n],
        resampled: vec![false; n],
        loglik: 0.0,
        missing,
    };
    let mut words = Vec::new();
    let mut lanes = rng::Lanes::from_stream(rng);
    let mut xs = vec![0.0; np];
    normal::fill::<F>(&mut lanes, &mut words, &mut xs);
    for x in &mut xs {
        *x = fma::<F>(prep.l0[0], *x, model.x0[0]);
    }
    // Spare slots for resample::systematic_values (both buffers, as they
    // are swapped).
    xs.extend([0.0; resample::SPARE]);
    let mut xs_new = vec![0.0; np + resample::SPARE];
    let mut lw = vec![-ln_np; np];
    let mut w = vec![0.0; np];
    let mut idx = vec![0usize; np];
    let mut scratch = Scratch::default();
    let mut shift = 0.0;
    let mut lw_max = -ln_np;
    let mut noise = vec![0.0; np];
    let (mut x_prev, mut p_prev) = (model.x0[0], model.p0[0]);
    let mut loglik = 0.0;
    for t in 0..n {
        let zt = z[t];
        let is_missing = out.missing[t];
        // Predicted moments for the innovation.
        let m = a * x_prev;
        let pp = a * p_prev * a + q;
        out.innovation_var[t] = h * pp * h + prep.r_cov[0];
        out.innovations[t] = if is_missing { f64::NAN } else { zt - h * m };

        // 1. The step's normal draws, in one batch that vectorises.
        normal::fill::<F>(&mut lanes, &mut words, &mut noise);
        // 2-3. Propagate, weight and sum in one pass that vectorises. Every
        // log-density term is <= its constant, so `m0` (the previous largest
        // log-weight, shifted) bounds the new ones and scales the weights
        // without a pass for the maximum.
        let m0 = lw_max - shift;
        let sums = if is_missing {
            propagate_weigh::<F>(&mut xs, &mut lw, &mut w, &noise, shift, m0, m, |x, e| {
                (fma::<F>(sq, e, a * x), 0.0)
            })
        } else if optimal {
            let c = -0.5 * inv_so;
            propagate_weigh::<F>(&mut xs, &mut lw, &mut w, &noise, shift, m0, m, |x, e| {
                let xp = a * x;
                let d = zt - h * xp;
                (fma::<F>(ssig, e, fma::<F>(ko, d, xp)), c * d * d)
            })
        } else if student {
            let (half, scale) = (prep.half_dfp, inv_r * inv_df);
            propagate_weigh::<F>(&mut xs, &mut lw, &mut w, &noise, shift, m0, m, |x, e| {
                let xn = fma::<F>(sq, e, a * x);
                let d = zt - h * xn;
                (xn, -half * (d * d * scale).ln_1p())
            })
        } else {
            let c = -0.5 * inv_r;
            propagate_weigh::<F>(&mut xs, &mut lw, &mut w, &noise, shift, m0, m, |x, e| {
                let xn = fma::<F>(sq, e, a * x);
                let d = zt - h * xn;
                (xn, c * d * d)
            })
        };
        let (mut sw, mut swx, mut swxx, mut sww, mx) = sums;
        let mut scale_ref = m0;
        if mx - m0 <= -300.0 || mx.is_nan() {
            // Every particle far below the bound (or NaN): weigh again
            // against the actual largest log-weight, so nothing underflows.
            (sw, swx, swxx, sww) = weigh_scalar::<F>(&lw, &xs, mx, m, &mut w);
            scale_ref = mx;
        }
        let lse = scale_ref + sw.ln();
        let mean_d = swx / sw;
        if !(lse.is_finite() && mean_d.is_finite()) {
            return Err(vanished(t));
        }
        if !is_missing {
            loglik += lse + if optimal { prep.co } else { prep.c0 };
        }
        let x_hat = m + mean_d;
        let var = (swxx / sw - mean_d * mean_d).max(0.0);
        out.x[t] = x_hat;
        out.cov[t] = var;
        x_prev = x_hat;
        p_prev = var;
        let ess = sw * sw / sww;
        out.ess[t] = ess;

        // 4. Resample.
        if always || ess < ess_min {
            if opts.resampler == Resampler::Systematic {
                let u: f64 = rng.random();
                resample::systematic_values(&w, sw, u, &xs[..np], &mut xs_new, &mut scratch);
            } else {
                resample::resample_into(opts.resampler, &w, sw, &mut idx, rng, &mut scratch);
                for (dst, &j) in xs_new.iter_mut().zip(&idx) {
                    *dst = xs[j];
                }
            }
            std::mem::swap(&mut xs, &mut xs_new);
            lw.fill(-ln_np);
            lw_max = -ln_np;
            shift = 0.0;
            out.resampled[t] = true;
        } else {
            lw_max = mx;
            shift = lse;
        }
    }
    out.loglik = loglik;
    Ok(out)
}

/// The particles' move and weight: `(x_i, g_i) = step(x_i, noise_i)` moves
/// a particle and gives its log-density term; `l_i += g_i - shift`,
/// `w_i = exp(l_i - m0)`. Then [`moments`] of the result. The first loop is
/// element-wise and the second sums in four lanes, so that both vectorise.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn propagate_weigh<const F: bool>(
    xs: &mut [f64],
    lw: &mut [f64],
    w: &mut [f64],
    noise: &[f64],
    shift: f64,
    m0: f64,
    c: f64,
    step: impl Fn(f64, f64) -> (f64, f64),
) -> (f64, f64, f64, f64, f64) {
    let n = lw.len();
    for (((xi, li), wi), &e) in xs[..n]
        .iter_mut()
        .zip(lw.iter_mut())
        .zip(w.iter_mut())
        .zip(noise)
    {
        let (x, g) = step(*xi, e);
        *xi = x;
        let l = *li - shift + g;
        *li = l;
        *wi = fast_exp::<F>(l - m0);
    }
    if F {
        super::simd::moments_fma(&w[..n], &xs[..n], &lw[..n], c)
    } else {
        moments::<F>(&w[..n], &xs[..n], &lw[..n], c)
    }
}

/// `sum w`, `sum w d`, `sum w d^2`, `sum w^2` (`d = x - c`) and `max l`,
/// each in eight lanes of straight-line code (two AVX2 registers) so that
/// the sums vectorise without reassociating a single chain.
#[inline(always)]
pub(super) fn moments<const F: bool>(
    w: &[f64],
    xs: &[f64],
    lw: &[f64],
    c: f64,
) -> (f64, f64, f64, f64, f64) {
    const L: usize = 8;
    let mut s0 = [0.0f64; L];
    let mut s1 = [0.0f64; L];
    let mut s2 = [0.0f64; L];
    let mut s3 = [0.0f64; L];
    let mut mx = [f64::NEG_INFINITY; L];
    let n = w.len();
    let body = n - n % L;
    let mut i = 0;
    while i < body {
        let (wv, xv, lv) = (&w[i..i + L], &xs[i..i + L], &lw[i..i + L]);
        for j in 0..L {
            let d = xv[j] - c;
            let wd = wv[j] * d;
            s0[j] += wv[j];
            s1[j] += wd;
            s2[j] = fma::<F>(wd, d, s2[j]);
            s3[j] = fma::<F>(wv[j], wv[j], s3[j]);
            mx[j] = mx[j].max(lv[j]);
        }
        i += L;
    }
    for k in body..n {
        let d = xs[k] - c;
        s0[0] += w[k];
        s1[0] += w[k] * d;
        s2[0] = fma::<F>(w[k] * d, d, s2[0]);
        s3[0] = fma::<F>(w[k], w[k], s3[0]);
        mx[0] = mx[0].max(lw[k]);
    }
    let sum = |a: [f64; L]| ((a[0] + a[1]) + (a[2] + a[3])) + ((a[4] + a[5]) + (a[6] + a[7]));
    let m = mx.iter().fold(f64::NEG_INFINITY, |a, &b| a.max(b));
    (sum(s0), sum(s1), sum(s2), sum(s3), m)
}

/// `w_i = exp(l_i - mx)` and the sums `sum w`, `sum w d`, `sum w d^2`,
/// `sum w^2` with `d = x - c`: the exponentials in one element-wise loop,
/// the sums in four lanes each, so that both vectorise.
#[inline(always)]
fn weigh_scalar<const F: bool>(
    lw: &[f64],
    xs: &[f64],
    mx: f64,
    c: f64,
    w: &mut [f64],
) -> (f64, f64, f64, f64) {
    const L: usize = 4;
    let n = lw.len();
    let (w, xs) = (&mut w[..n], &xs[..n]);
    for (wi, &li) in w.iter_mut().zip(lw) {
        *wi = fast_exp::<F>(li - mx);
    }
    let (mut s0, mut s1, mut s2, mut s3) = ([0.0f64; L], [0.0f64; L], [0.0f64; L], [0.0f64; L]);
    let body = n - n % L;
    for (wc, xc) in w[..body].chunks_exact(L).zip(xs[..body].chunks_exact(L)) {
        for j in 0..L {
            let wi = wc[j];
            let d = xc[j] - c;
            let wd = wi * d;
            s0[j] += wi;
            s1[j] += wd;
            s2[j] = fma::<F>(wd, d, s2[j]);
            s3[j] = fma::<F>(wi, wi, s3[j]);
        }
    }
    let lanes = |a: [f64; L]| (a[0] + a[1]) + (a[2] + a[3]);
    let (mut t0, mut t1, mut t2, mut t3) = (lanes(s0), lanes(s1), lanes(s2), lanes(s3));
    for i in body..n {
        let wi = w[i];
        let d = xs[i] - c;
        t0 += wi;
        t1 += wi * d;
        t2 += wi * d * d;
        t3 += wi * wi;
    }
    (t0, t1, t2, t3)
}

/// `a b + c`, fused when the caller is compiled for FMA.
#[inline(always)]
pub(crate) fn fma<const F: bool>(a: f64, b: f64, c: f64) -> f64 {
    if F {
        a.mul_add(b, c)
    } else {
        a * b + c
    }
}

/// `exp(x)` for `x <= 0` to about 2 ulp, in straight-line code that
/// vectorises: `x = k ln 2 + r`, `|r| <= ln 2 / 2`, `exp(r)` by its Taylor
/// polynomial to degree 13, scaled by `2^k` through the exponent bits. `k`
/// is rounded with the `1.5 * 2^52` shift, which needs no SSE4.1 `round`.
/// Returns 0 below `-708` (where `exp` is subnormal or 0); the weights this
/// feeds are relative to the largest, which is `exp(0) = 1`.
#[inline(always)]
pub(crate) fn fast_exp<const F: bool>(x: f64) -> f64 {
    const LN2_HI: f64 = 6.931_471_803_691_238e-1;
    const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
    const SHIFT: f64 = 6_755_399_441_055_744.0; // 1.5 * 2^52
    let xc = x.max(-708.0);
    let shifted = xc * std::f64::consts::LOG2_E + SHIFT;
    let kf = shifted - SHIFT;
    let r = fma::<F>(-kf, LN2_LO, fma::<F>(-kf, LN2_HI, xc));
    // Horner, 1/13! .. 1.
    let mut pe = 1.0 / 6_227_020_800.0;
    for c in [
        1.0 / 479_001_600.0,
        1.0 / 39_916_800.0,
        1.0 / 3_628_800.0,
        1.0 / 362_880.0,
        1.0 / 40_320.0,
        1.0 / 5_040.0,
        1.0 / 720.0,
        1.0 / 120.0,
        1.0 / 24.0,
        1.0 / 6.0,
        0.5,
        1.0,
        1.0,
    ] {
        pe = fma::<F>(pe, r, c);
    }
    // The mantissa of `shifted` is 2^51 + k: adding the bias and shifting
    // the low 12 bits into the exponent field gives 2^k (k in -1022..=0).
    let scale = f64::from_bits(shifted.to_bits().wrapping_add(1023) << 52);
    if x < -708.0 {
        0.0
    } else {
        pe * scale
    }
}

/// The general path: particles are rows of `k` states.
#[allow(clippy::too_many_lines)]
fn run_general(
    model: &Model,
    z: &[f64],
    n: usize,
    missing: Vec<bool>,
    opts: &Options,
    prep: &Prepared,
    rng: &mut Stream,
) -> Result<Output, Error> {
    let (k, p) = (prep.k, prep.p);
    let np = opts.particles;
    let optimal = opts.proposal == Proposal::Optimal;
    let student = matches!(opts.likelihood, Likelihood::StudentT { .. });
    let always = opts.ess_threshold >= 1.0;
    let ess_min = opts.ess_threshold * np as f64;
    let ln_np = (np as f64).ln();
    let mut out = Output {
        n,
        k,
        p,
        x: vec![0.0; n * k],
        cov: vec![0.0; n * k * k],
        innovations: vec![0.0; n * p],
        innovation_var: vec![0.0; n * p * p],
        ess: vec![0.0; n],
        resampled: vec![false; n],
        loglik: 0.0,
        missing,
    };
    let mut xi = vec![0.0; k];
    let mut xs = vec![0.0; np * k];
    for row in xs.chunks_exact_mut(k) {
        for v in &mut xi {
            *v = normal(rng);
        }
        dense::mul_vec(&prep.l0, &xi, k, k, row);
        for (r, m) in row.iter_mut().zip(&model.x0) {
            *r += m;
        }
    }
    let mut xs_new = vec![0.0; np * k];
    let mut lw = vec![-ln_np; np];
    let mut w = vec![0.0; np];
    let mut idx = vec![0usize; np];
    let mut scratch = Scratch::default();
    let mut shift = 0.0;
    let mut x_prev = model.x0.clone();
    let mut p_prev = model.p0.clone();
    let mut pred = Predicted::new(k, p);
    let (mut xp, mut noise, mut d, mut hx) =
        (vec![0.0; k], vec![0.0; k], vec![0.0; p], vec![0.0; p]);
    let mut kd = vec![0.0; k];
    let mut mean = vec![0.0; k];
    let mut cov = vec![0.0; k * k];
    let mut dx = vec![0.0; k];
    let mut loglik = 0.0;
    for t in 0..n {
        let zt = &z[t * p..(t + 1) * p];
        let is_missing = out.missing[t];
        pred.step(
            model,
            &prep.r_cov,
            &x_prev,
            &p_prev,
            zt,
            &mut out.innovations[t * p..(t + 1) * p],
            &mut out.innovation_var[t * p * p..(t + 1) * p * p],
            is_missing,
        );
        let mut mx = f64::NEG_INFINITY;
        for (row, li) in xs.chunks_exact_mut(k).zip(lw.iter_mut()) {
            dense::mul_vec(&model.a, row, k, k, &mut xp);
            for v in &mut xi {
                *v = normal(rng);
            }
            let mut l = *li - shift;
            if is_missing {
                dense::mul_vec(&prep.lq, &xi, k, k, &mut noise);
                for j in 0..k {
                    row[j] = xp[j] + noise[j];
                }
            } else if optimal {
                dense::mul_vec(&model.h, &xp, p, k, &mut hx);
                for j in 0..p {
                    d[j] = zt[j] - hx[j];
                }
                dense::mul_vec(&prep.ko, &d, k, p, &mut kd);
                dense::mul_vec(&prep.lsig, &xi, k, k, &mut noise);
                for j in 0..k {
                    row[j] = xp[j] + kd[j] + noise[j];
                }
                dense::forward(&prep.lso, p, &mut d);
                l += prep.co - 0.5 * d.iter().map(|v| v * v).sum::<f64>();
            } else {
                dense::mul_vec(&prep.lq, &xi, k, k, &mut noise);
                for j in 0..k {
                    row[j] = xp[j] + noise[j];
                }
                dense::mul_vec(&model.h, row, p, k, &mut hx);
                for j in 0..p {
                    d[j] = zt[j] - hx[j];
                }
                dense::forward(&prep.lr, p, &mut d);
                let d2: f64 = d.iter().map(|v| v * v).sum();
                l += if student {
                    prep.c0 - prep.half_dfp * (d2 / prep.df).ln_1p()
                } else {
                    prep.c0 - 0.5 * d2
                };
            }
            *li = l;
            if l > mx {
                mx = l;
            }
        }
        // Weights and the weighted moments about the predicted mean.
        let (mut sw, mut sww) = (0.0, 0.0);
        mean.fill(0.0);
        cov.fill(0.0);
        for ((row, li), wi) in xs.chunks_exact(k).zip(&lw).zip(w.iter_mut()) {
            let e = fast_exp::<false>(li - mx);
            *wi = e;
            sw += e;
            sww += e * e;
            for j in 0..k {
                dx[j] = row[j] - pred.m[j];
                mean[j] += e * dx[j];
            }
            for a in 0..k {
                for b in 0..=a {
                    cov[a * k + b] += e * dx[a] * dx[b];
                }
            }
        }
        let lse = mx + sw.ln();
        if !(lse.is_finite() && mean.iter().all(|v| v.is_finite())) {
            return Err(vanished(t));
        }
        if !is_missing {
            loglik += lse;
        }
        for j in 0..k {
            mean[j] /= sw;
        }
        for a in 0..k {
            for b in 0..=a {
                let v = cov[a * k + b] / sw - mean[a] * mean[b];
                cov[a * k + b] = v;
                cov[b * k + a] = v;
            }
        }
        for j in 0..k {
            mean[j] += pred.m[j];
        }
        out.x[t * k..(t + 1) * k].copy_from_slice(&mean);
        out.cov[t * k * k..(t + 1) * k * k].copy_from_slice(&cov);
        x_prev.copy_from_slice(&mean);
        p_prev.copy_from_slice(&cov);
        let ess = sw * sw / sww;
        out.ess[t] = ess;
        if always || ess < ess_min {
            resample::resample_into(opts.resampler, &w, sw, &mut idx, rng, &mut scratch);
            for (dst, &j) in xs_new.chunks_exact_mut(k).zip(&idx) {
                dst.copy_from_slice(&xs[j * k..(j + 1) * k]);
            }
            std::mem::swap(&mut xs, &mut xs_new);
            lw.fill(-ln_np);
            shift = 0.0;
            out.resampled[t] = true;
        } else {
            shift = lse;
        }
    }
    out.loglik = loglik;
    Ok(out)
}

/// Runs every (channel, run) pair in parallel: `channels` each hold `n`
/// rows of `p`; the output is channel-major (`c * runs + r`), and run `r` of
/// channel `c` draws from [`rng::stream`]`(seed, c, r)`.
pub fn run_many(
    model: &Model,
    channels: &[&[f64]],
    runs: usize,
    opts: &Options,
    seed: u64,
) -> Result<Vec<Output>, Error> {
    prepare(model, opts)?;
    if runs == 0 {
        return Err(Error::InvalidParameter(
            "runs is 0: ask for at least one Monte Carlo run".to_string(),
        ));
    }
    let many = channels.len() > 1;
    let jobs: Vec<(usize, usize)> = (0..channels.len())
        .flat_map(|c| (0..runs).map(move |r| (c, r)))
        .collect();
    jobs.par_iter()
        .map(|&(c, r)| {
            let mut s = rng::stream(seed, c as u64, r as u64);
            run(model, channels[c], opts, &mut s).map_err(|e| {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::filter::kalman;

    fn opts(n: usize) -> Options {
        Options {
            particles: n,
            resampler: Resampler::Systematic,
            ess_threshold: 1.0,
            proposal: Proposal::Bootstrap,
            likelihood: Likelihood::Gaussian,
            skip_missing: false,
        }
    }

    fn data(n: usize) -> Vec<f64> {
        let mut s = rng::stream(99, 0, 0);
        let mut x = 0.0;
        (0..n)
            .map(|_| {
                x = 0.9 * x + 0.5 * normal(&mut s);
                x + normal(&mut s)
            })
            .collect()
    }

    #[test]
    fn fast_exp_is_exp() {
        for i in 0..=20_000 {
            let x = -f64::from(i) * 0.0354;
            let (a, b) = (fast_exp::<false>(x), x.exp());
            let c = fast_exp::<true>(x);
            assert!((c - b).abs() <= 4.0 * f64::EPSILON * b, "{x}: {c} vs {b}");
            assert!((a - b).abs() <= 4.0 * f64::EPSILON * b, "{x}: {a} vs {b}");
        }
        assert_eq!(fast_exp::<false>(-800.0), 0.0);
        assert_eq!(fast_exp::<false>(0.0), 1.0);
    }

    #[test]
    fn ln_gamma_matches_known_values() {
        assert!((ln_gamma(1.0)).abs() < 1e-14);
        assert!((ln_gamma(0.5) - std::f64::consts::PI.sqrt().ln()).abs() < 1e-14);
        assert!((ln_gamma(10.0) - 362_880f64.ln()).abs() < 1e-12);
        assert!((ln_gamma(2.5) - (0.75 * std::f64::consts::PI.sqrt()).ln()).abs() < 1e-14);
        // Both branches of the ratio agree where they meet, and the large-b
        // form tends to (h) ln b: Gamma(b + 1/2) / Gamma(b) ~ sqrt(b).
        let (direct, stirling) = (
            ln_gamma(150.5) - ln_gamma(150.0),
            ln_gamma_ratio(150.0, 0.5),
        );
        assert!((direct - stirling).abs() < 1e-11, "{direct} vs {stirling}");
        let b: f64 = 5e6;
        let want = 0.5 * b.ln() - 1.0 / (8.0 * b);
        assert!((ln_gamma_ratio(b, 0.5) - want).abs() < 1e-15);
    }

    #[test]
    fn tracks_the_kalman_filter_on_a_linear_gaussian_model() {
        let m = Model::ar1(0.9, 0.25, 1.0).unwrap();
        let z = data(300);
        let kf = kalman::filter(&m, &z, kalman::Options::default(), false).unwrap();
        for (proposal, tol) in [(Proposal::Bootstrap, 0.05), (Proposal::Optimal, 0.03)] {
            let o = Options {
                proposal,
                ..opts(5_000)
            };
            let pf = run(&m, &z, &o, &mut rng::stream(1, 0, 0)).unwrap();
            let rms = (kf
                .x
                .iter()
                .zip(&pf.x)
                .map(|(a, b)| (a - b).powi(2))
                .sum::<f64>()
                / 300.0)
                .sqrt();
            // The posterior sd is about 0.6; N = 5000 gives about 0.6/71 = 0.008.
            assert!(rms < tol * 0.6, "{proposal:?}: rms {rms}");
            assert!(
                (pf.loglik - kf.loglik).abs() < 1.0,
                "{} vs {}",
                pf.loglik,
                kf.loglik
            );
        }
    }

    #[test]
    fn general_path_equals_scalar_path_in_law() {
        // A 2-state model with an uncoupled second state tracks the first
        // state like the scalar model does (not the same numbers: the draws
        // differ).
        let m1 = Model::ar1(0.9, 0.25, 1.0).unwrap();
        let m2 = Model::new(
            2,
            1,
            vec![0.9, 0.0, 0.0, 0.5],
            vec![1.0, 0.0],
            vec![0.25, 0.0, 0.0, 1.0],
            vec![1.0],
            vec![0.0; 2],
            vec![m1.p0[0], 0.0, 0.0, 1.0 / 0.75],
        )
        .unwrap();
        let z = data(200);
        let kf = kalman::filter(&m1, &z, kalman::Options::default(), false).unwrap();
        let pf = run(&m2, &z, &opts(5_000), &mut rng::stream(2, 0, 0)).unwrap();
        let rms = ((0..200)
            .map(|t| (pf.x[2 * t] - kf.x[t]).powi(2))
            .sum::<f64>()
            / 200.0)
            .sqrt();
        assert!(rms < 0.03, "rms {rms}");
    }

    #[test]
    fn same_seed_same_numbers_any_thread_count() {
        let m = Model::ar1(0.5, 1.0, 1.0).unwrap();
        let z = data(100);
        let chans: Vec<&[f64]> = vec![&z, &z];
        let a = run_many(&m, &chans, 3, &opts(100), 7).unwrap();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        let b = pool.install(|| run_many(&m, &chans, 3, &opts(100), 7).unwrap());
        for (x, y) in a.iter().zip(&b) {
            assert_eq!(x.x, y.x);
        }
        assert_ne!(a[0].x, a[1].x);
        assert_ne!(a[0].x, a[3].x);
    }

    #[test]
    fn a_far_measurement_rescales_instead_of_underflowing() {
        // z = 200 sigma away from every particle: every log-weight is about
        // -2e4 below the bound, which the second weighing pass handles.
        let m = Model::ar1(0.5, 1.0, 1.0).unwrap();
        for ess_threshold in [1.0, 0.0] {
            let o = Options {
                ess_threshold,
                ..opts(500)
            };
            let pf = run(&m, &[0.0, 200.0, 0.0], &o, &mut rng::stream(4, 0, 0)).unwrap();
            assert!(pf.x.iter().all(|v| v.is_finite()));
            // Pulled to the particle nearest z (about 3 sd out), not left at 0.
            assert!(pf.x[1] > 1.5, "{}", pf.x[1]);
            assert!(pf.loglik < -1e4 && pf.loglik.is_finite());
        }
    }

    #[test]
    fn rejects_bad_options() {
        let m = Model::ar1(0.5, 1.0, 1.0).unwrap();
        let mut s = rng::stream(0, 0, 0);
        assert!(run(&m, &[0.0], &opts(0), &mut s).is_err());
        let o = Options {
            ess_threshold: 1.5,
            ..opts(10)
        };
        assert!(run(&m, &[0.0], &o, &mut s).is_err());
        let o = Options {
            proposal: Proposal::Optimal,
            likelihood: Likelihood::StudentT { df: 3.0 },
            ..opts(10)
        };
        assert!(run(&m, &[0.0], &o, &mut s).is_err());
        let singular = Model::ar1(0.5, 1.0, 0.0).unwrap();
        assert!(matches!(
            run(&singular, &[0.0], &opts(10), &mut s),
            Err(Error::NotPositiveDefinite(_))
        ));
    }
}
