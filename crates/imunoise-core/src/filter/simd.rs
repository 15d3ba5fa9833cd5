//! Run-time choice of instruction set for the scalar particle filter.
//!
//! Its passes over the particles (the normal draws, an `exp` per particle,
//! four weighted sums) are compute-bound, so vector width and fused
//! multiply-add decide its speed. The same body
//! ([`super::particle::run_scalar_body`]) is compiled for the baseline
//! (SSE2 on x86-64) and, on x86-64, for AVX2 with FMA and for AVX-512 (F,
//! DQ) with FMA; the processor is asked once which it has. The baseline may
//! differ from the FMA builds in the last bits (FMA rounds once where the
//! baseline rounds twice); the two FMA builds give the same numbers (the
//! element-wise loops do the same operations in any register width and the
//! sums go through the same four AVX2 lanes; a test checks it). On one
//! machine a seed always gives the same numbers.
//!
//! Calling a `#[target_feature]` function is `unsafe` because it is
//! undefined on a processor without the feature; the call is made only
//! after the run-time check says the processor has it (as in
//! `allan::simd`).
#![allow(unsafe_code)]

use super::model::Model;
use super::particle::{run_scalar_body, Options, Output, Prepared};
use super::rng::{Lanes, Stream, LANES};
use crate::Error;

#[cfg(target_arch = "x86_64")]
fn has_avx2_fma() -> bool {
    use std::sync::OnceLock;
    static HAS: OnceLock<bool> = OnceLock::new();
    *HAS.get_or_init(|| is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma"))
}

/// The FMA body compiled for the instruction set `$features` (the caller
/// checks the processor has it).
macro_rules! fma_build {
    ($(#[$doc:meta])* $name:ident, $features:literal) => {
        $(#[$doc])*
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = $features)]
        fn $name(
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
    };
}

fma_build!(
    /// Four lanes.
    run_scalar_avx2,
    "avx2,fma"
);
fma_build!(
    /// 512-bit registers: eight lanes for the normal draws, the
    /// exponentials and the propagation.
    run_scalar_avx512,
    "avx512f,avx512dq,avx2,fma"
);

#[cfg(target_arch = "x86_64")]
fn has_avx512() -> bool {
    use std::sync::OnceLock;
    static HAS: OnceLock<bool> = OnceLock::new();
    *HAS.get_or_init(|| {
        has_avx2_fma()
            && is_x86_feature_detected!("avx512f")
            && is_x86_feature_detected!("avx512dq")
    })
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
    if has_avx512() {
        // SAFETY: the processor reported AVX-512 F and DQ, AVX2 and FMA.
        return unsafe { run_scalar_avx512(model, z, n, missing, opts, prep, rng) };
    }
    #[cfg(target_arch = "x86_64")]
    if has_avx2_fma() {
        // SAFETY: the processor reported AVX2 and FMA just above.
        return unsafe { run_scalar_avx2(model, z, n, missing, opts, prep, rng) };
    }
    run_scalar_body::<false>(model, z, n, missing, opts, prep, rng)
}

/// [`Lanes::fill`]: the eight Xoshiro256++ generators in one AVX-512
/// register per state word, or two AVX2 registers (rotations as two shifts),
/// or portable code.
pub(super) fn fill_lanes(lanes: &mut Lanes, out: &mut [u64]) {
    #[cfg(target_arch = "x86_64")]
    if has_avx512() {
        // SAFETY: the processor reported AVX-512 F.
        return unsafe { fill_lanes_avx512(&mut lanes.s, out) };
    }
    #[cfg(target_arch = "x86_64")]
    if has_avx2_fma() {
        // SAFETY: the processor reported AVX2.
        return unsafe { fill_lanes_avx2(&mut lanes.s, out) };
    }
    lanes.fill_portable(out);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn fill_lanes_avx512(s: &mut [[u64; LANES]; 4], out: &mut [u64]) {
    use std::arch::x86_64::{
        _mm512_add_epi64, _mm512_loadu_si512, _mm512_rol_epi64, _mm512_slli_epi64,
        _mm512_storeu_si512, _mm512_xor_si512,
    };
    // SAFETY: each row holds eight u64, one 512-bit vector.
    let [mut s0, mut s1, mut s2, mut s3] =
        s.map(|row| unsafe { _mm512_loadu_si512(row.as_ptr().cast()) });
    for chunk in out.chunks_exact_mut(LANES) {
        let r = _mm512_add_epi64(_mm512_rol_epi64::<23>(_mm512_add_epi64(s0, s3)), s0);
        // SAFETY: the chunk holds eight u64.
        unsafe { _mm512_storeu_si512(chunk.as_mut_ptr().cast(), r) };
        let t = _mm512_slli_epi64::<17>(s1);
        s2 = _mm512_xor_si512(s2, s0);
        s3 = _mm512_xor_si512(s3, s1);
        s1 = _mm512_xor_si512(s1, s2);
        s0 = _mm512_xor_si512(s0, s3);
        s2 = _mm512_xor_si512(s2, t);
        s3 = _mm512_rol_epi64::<45>(s3);
    }
    for (row, v) in s.iter_mut().zip([s0, s1, s2, s3]) {
        // SAFETY: as for the loads.
        unsafe { _mm512_storeu_si512(row.as_mut_ptr().cast(), v) };
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn fill_lanes_avx2(s: &mut [[u64; LANES]; 4], out: &mut [u64]) {
    use std::arch::x86_64::{
        __m256i, _mm256_add_epi64, _mm256_loadu_si256, _mm256_or_si256, _mm256_slli_epi64,
        _mm256_srli_epi64, _mm256_storeu_si256, _mm256_xor_si256,
    };
    #[inline]
    #[target_feature(enable = "avx2")]
    fn rol<const K: i32, const R: i32>(x: __m256i) -> __m256i {
        _mm256_or_si256(_mm256_slli_epi64::<K>(x), _mm256_srli_epi64::<R>(x))
    }
    for half in 0..2 {
        let o = 4 * half;
        // SAFETY: o + 4 <= 8, the length of each row.
        let [mut s0, mut s1, mut s2, mut s3] =
            s.map(|row| unsafe { _mm256_loadu_si256(row[o..].as_ptr().cast()) });
        for chunk in out.chunks_exact_mut(LANES) {
            let r = _mm256_add_epi64(rol::<23, 41>(_mm256_add_epi64(s0, s3)), s0);
            // SAFETY: o + 4 <= 8, the chunk's length.
            unsafe { _mm256_storeu_si256(chunk[o..].as_mut_ptr().cast(), r) };
            let t = _mm256_slli_epi64::<17>(s1);
            s2 = _mm256_xor_si256(s2, s0);
            s3 = _mm256_xor_si256(s3, s1);
            s1 = _mm256_xor_si256(s1, s2);
            s0 = _mm256_xor_si256(s0, s3);
            s2 = _mm256_xor_si256(s2, t);
            s3 = rol::<45, 19>(s3);
        }
        for (row, v) in s.iter_mut().zip([s0, s1, s2, s3]) {
            // SAFETY: as for the loads.
            unsafe { _mm256_storeu_si256(row[o..].as_mut_ptr().cast(), v) };
        }
    }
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

#[cfg(all(test, target_arch = "x86_64"))]
mod tests {
    use super::*;
    use crate::filter::model::Model;
    use crate::filter::particle::{Likelihood, Proposal};
    use crate::filter::resample::Resampler;
    use crate::filter::rng;

    #[test]
    fn vector_lanes_equal_the_portable_lanes() {
        let base = Lanes::from_stream(&mut rng::stream(21, 0, 0));
        let mut want = vec![0u64; 8 * 50];
        let mut a = base.clone();
        a.fill_portable(&mut want);
        let mut got = vec![0u64; 8 * 50];
        let mut b = base.clone();
        if has_avx2_fma() {
            // SAFETY: the processor reported AVX2.
            unsafe { fill_lanes_avx2(&mut b.s, &mut got) };
            assert_eq!(got, want);
            assert_eq!(a.s, b.s);
        }
        if has_avx512() {
            let mut c = base.clone();
            // SAFETY: the processor reported AVX-512 F.
            unsafe { fill_lanes_avx512(&mut c.s, &mut got) };
            assert_eq!(got, want);
            assert_eq!(a.s, c.s);
        }
    }

    #[test]
    fn avx512_and_avx2_builds_give_the_same_numbers() {
        // CI's debug build does not vectorise the loops; `cargo test
        // --release` checks the vectorised code the same way.
        if !has_avx512() {
            return; // nothing to compare on this processor
        }
        let m = Model::ar1(0.9, 0.25, 1.0).unwrap();
        let z: Vec<f64> = (0..300)
            .map(|i| (f64::from(i) * 0.37).sin() * 2.0)
            .collect();
        for resampler in [Resampler::Systematic, Resampler::Residual] {
            let o = Options {
                particles: 1001,
                resampler,
                ess_threshold: 0.7,
                proposal: Proposal::Bootstrap,
                likelihood: Likelihood::Gaussian,
                skip_missing: false,
            };
            let prep = super::super::particle::prepare_for_test(&m, &o);
            let miss = vec![false; z.len()];
            // SAFETY: has_avx512() implies AVX2 and FMA too.
            let (a, b) = unsafe {
                (
                    run_scalar_avx2(
                        &m,
                        &z,
                        z.len(),
                        miss.clone(),
                        &o,
                        &prep,
                        &mut rng::stream(3, 0, 0),
                    ),
                    run_scalar_avx512(&m, &z, z.len(), miss, &o, &prep, &mut rng::stream(3, 0, 0)),
                )
            };
            let (a, b) = (a.unwrap(), b.unwrap());
            assert_eq!(a.x, b.x);
            assert_eq!(a.cov, b.cov);
            assert_eq!(a.ess, b.ess);
            assert_eq!(a.loglik.to_bits(), b.loglik.to_bits());
        }
    }
}
