//! Run-time choice of instruction set for the innermost sums.
//!
//! The sums of squared differences are compute-bound once the fused sweep
//! keeps their data in cache, so the vector width decides their speed. The
//! same generic body ([`super::kernels`]) is compiled for the baseline
//! (SSE2 on x86-64) and, on x86-64, for AVX2 with FMA; the processor is
//! asked once which it has. Results may differ between the two in the last
//! bits (FMA rounds once where the baseline rounds twice); on one machine
//! they are always the same.
//!
//! This is the crate's only `unsafe`: calling a `#[target_feature]`
//! function is `unsafe` because it is undefined on a processor without the
//! feature, and the call is made only after the run-time check says the
//! processor has it.
#![allow(unsafe_code)]

use super::kernels::{second_body, third_body};

#[cfg(target_arch = "x86_64")]
fn has_avx2_fma() -> bool {
    use std::sync::OnceLock;
    static HAS: OnceLock<bool> = OnceLock::new();
    *HAS.get_or_init(|| is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma"))
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn second_avx2(a: &[f64], b: &[f64], c: &[f64]) -> f64 {
    second_body::<true>(a, b, c)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn third_avx2(a: &[f64], b: &[f64], c: &[f64], d: &[f64]) -> f64 {
    third_body::<true>(a, b, c, d)
}

/// `sum (c - 2b + a)^2` on the best instruction set available.
pub(crate) fn dispatch_second(a: &[f64], b: &[f64], c: &[f64]) -> f64 {
    #[cfg(target_arch = "x86_64")]
    if has_avx2_fma() {
        // SAFETY: the processor reported AVX2 and FMA just above.
        return unsafe { second_avx2(a, b, c) };
    }
    second_body::<false>(a, b, c)
}

/// `sum (d - 3c + 3b - a)^2` on the best instruction set available.
pub(crate) fn dispatch_third(a: &[f64], b: &[f64], c: &[f64], d: &[f64]) -> f64 {
    #[cfg(target_arch = "x86_64")]
    if has_avx2_fma() {
        // SAFETY: the processor reported AVX2 and FMA just above.
        return unsafe { third_avx2(a, b, c, d) };
    }
    third_body::<false>(a, b, c, d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_instruction_set_gives_the_same_sums() {
        let x: Vec<f64> = (0..10_003)
            .map(|i| (f64::from(i) * 0.37).cos() * 3.0)
            .collect();
        let (a, b, c, d) = (&x[..9000], &x[1..9001], &x[2..9002], &x[3..9003]);
        let base2 = second_body::<false>(a, b, c);
        let base3 = third_body::<false>(a, b, c, d);
        assert!((dispatch_second(a, b, c) - base2).abs() <= 1e-13 * base2);
        assert!((dispatch_third(a, b, c, d) - base3).abs() <= 1e-13 * base3);
    }
}
