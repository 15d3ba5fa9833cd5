//! Run-time choice of instruction set for the scalar particle filter.
//!
//! Its weighting pass (an `exp` per particle and four weighted sums) is
//! compute-bound, so vector width and fused multiply-add decide its speed.
//! The same body ([`super::particle::run_scalar_body`]) is compiled for the
//! baseline (SSE2 on x86-64) and, on x86-64, for AVX2 with FMA; the
//! processor is asked once which it has. The two may differ in the last
//! bits (FMA rounds once where the baseline rounds twice); on one machine a
//! seed always gives the same numbers.
//!
//! Calling a `#[target_feature]` function is `unsafe` because it is
//! undefined on a processor without the feature; the call is made only
//! after the run-time check says the processor has it (as in
//! `allan::simd`).
#![allow(unsafe_code)]

use super::model::Model;
use super::particle::{run_scalar_body, Options, Output, Prepared};
use super::rng::Stream;
use crate::Error;

#[cfg(target_arch = "x86_64")]
fn has_avx2_fma() -> bool {
    use std::sync::OnceLock;
    static HAS: OnceLock<bool> = OnceLock::new();
    *HAS.get_or_init(|| is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma"))
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn run_scalar_avx2(
    model: &Model,
    z: &[f64],
    n: usize,
    missing: Vec<bool>,
    opts: &Options,
    prep: &Prepared,
    rng: &mut Stream,
) -> Result<Output, Error> {
    run_scalar_body::<true>(model, z, n, missing, opts, prep, rng)
}

/// The scalar particle filter on the best instruction set available.
pub(super) fn run_scalar(
    model: &Model,
    z: &[f64],
    n: usize,
    missing: Vec<bool>,
    opts: &Options,
    prep: &Prepared,
    rng: &mut Stream,
) -> Result<Output, Error> {
    #[cfg(target_arch = "x86_64")]
    if has_avx2_fma() {
        // SAFETY: the processor reported AVX2 and FMA just above.
        return unsafe { run_scalar_avx2(model, z, n, missing, opts, prep, rng) };
    }
    run_scalar_body::<false>(model, z, n, missing, opts, prep, rng)
}

/// `sum w`, `sum w d`, `sum w d^2`, `sum w^2` (`d = x - c`) and `max l` in
/// AVX2 registers: the compiler does not vectorise these five reductions by
/// itself (it may not reorder a floating-point sum), so the four lanes are
/// written out. Same lane order as [`super::particle`]'s portable version.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn moments_avx2(w: &[f64], xs: &[f64], lw: &[f64], c: f64) -> (f64, f64, f64, f64, f64) {
    use std::arch::x86_64::{
        _mm256_add_pd, _mm256_fmadd_pd, _mm256_loadu_pd, _mm256_max_pd, _mm256_mul_pd,
        _mm256_set1_pd, _mm256_setzero_pd, _mm256_storeu_pd, _mm256_sub_pd,
    };
    let n = w.len().min(xs.len()).min(lw.len());
    let body = n - n % 4;
    let cv = _mm256_set1_pd(c);
    let (mut s0, mut s1, mut s2, mut s3) = (
        _mm256_setzero_pd(),
        _mm256_setzero_pd(),
        _mm256_setzero_pd(),
        _mm256_setzero_pd(),
    );
    let mut mx = _mm256_set1_pd(f64::NEG_INFINITY);
    let mut i = 0;
    while i < body {
        // SAFETY: i + 4 <= body <= the length of all three slices.
        let (wv, xv, lv) = unsafe {
            (
                _mm256_loadu_pd(w.as_ptr().add(i)),
                _mm256_loadu_pd(xs.as_ptr().add(i)),
                _mm256_loadu_pd(lw.as_ptr().add(i)),
            )
        };
        let d = _mm256_sub_pd(xv, cv);
        let wd = _mm256_mul_pd(wv, d);
        s0 = _mm256_add_pd(s0, wv);
        s1 = _mm256_add_pd(s1, wd);
        s2 = _mm256_fmadd_pd(wd, d, s2);
        s3 = _mm256_fmadd_pd(wv, wv, s3);
        mx = _mm256_max_pd(lv, mx);
        i += 4;
    }
    let lanes = |v| {
        let mut a = [0.0f64; 4];
        // SAFETY: `a` holds four f64.
        unsafe { _mm256_storeu_pd(a.as_mut_ptr(), v) };
        a
    };
    let (mut a0, mut a1, mut a2, mut a3, am) =
        (lanes(s0), lanes(s1), lanes(s2), lanes(s3), lanes(mx));
    let mut m = am[0].max(am[1]).max(am[2].max(am[3]));
    for k in body..n {
        let d = xs[k] - c;
        a0[0] += w[k];
        a1[0] += w[k] * d;
        a2[0] = (w[k] * d).mul_add(d, a2[0]);
        a3[0] = w[k].mul_add(w[k], a3[0]);
        m = m.max(lw[k]);
    }
    let sum = |a: [f64; 4]| (a[0] + a[1]) + (a[2] + a[3]);
    (sum(a0), sum(a1), sum(a2), sum(a3), m)
}

/// [`moments_avx2`] for the FMA instantiation of the scalar particle filter,
/// which runs only once [`run_scalar`] has found AVX2 and FMA.
#[inline(always)]
pub(super) fn moments_fma(w: &[f64], xs: &[f64], lw: &[f64], c: f64) -> (f64, f64, f64, f64, f64) {
    #[cfg(target_arch = "x86_64")]
    {
        debug_assert!(has_avx2_fma());
        // SAFETY: called only from `run_scalar_body::<true>`, which runs
        // only after `has_avx2_fma()` (see `run_scalar`).
        unsafe { moments_avx2(w, xs, lw, c) }
    }
    #[cfg(not(target_arch = "x86_64"))]
    super::particle::moments::<true>(w, xs, lw, c)
}
