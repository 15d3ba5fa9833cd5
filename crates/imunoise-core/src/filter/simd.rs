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
