//! Run-time choice of instruction set for the innermost sums.
//!
//! The sums of squared differences ([`super::kernels`]) and the lag-1 sums
//! of the noise identification ([`super::noise_id`]) are compute-bound once
//! their fused sweeps keep the data in cache, so the vector width decides
//! their speed. The same generic bodies are compiled for the baseline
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
use super::noise_id::lag1_body;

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

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn lag1_avx2<const D: usize>(x: &[f64], m: usize, mean: f64, range: (usize, usize)) -> (f64, f64) {
    lag1_body::<D, true>(x, m, mean, range)
}

/// The lag-1 sums of the `d`-times differenced block sums of `x` at factor
/// `m` over `range` (see [`super::noise_id`]) on the best instruction set
/// available.
pub(crate) fn dispatch_lag1(
    x: &[f64],
    m: usize,
    d: usize,
    mean: f64,
    range: (usize, usize),
) -> (f64, f64) {
    #[cfg(target_arch = "x86_64")]
    if has_avx2_fma() {
        // SAFETY: the processor reported AVX2 and FMA just above.
        return unsafe {
            match d {
                0 => lag1_avx2::<0>(x, m, mean, range),
                1 => lag1_avx2::<1>(x, m, mean, range),
                _ => lag1_avx2::<2>(x, m, mean, range),
            }
        };
    }
    match d {
        0 => lag1_body::<0, false>(x, m, mean, range),
        1 => lag1_body::<1, false>(x, m, mean, range),
        _ => lag1_body::<2, false>(x, m, mean, range),
    }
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

    #[test]
    fn every_instruction_set_gives_the_same_lag1_sums() {
        // Cumulative sums of a cosine, at factors that leave a tail of one
        // to three values after the steps of four, from a start of 0 and
        // from a later start.
        let mut x = vec![0.0];
        for i in 0..20_000 {
            x.push(x[i] + (f64::from(i as u32) * 0.61).cos());
        }
        for (m, ka, kb) in [(1, 0, 9_998), (3, 5, 6_000), (7, 0, 2_845), (64, 1, 300)] {
            let base = [
                lag1_body::<0, false>(&x, m, 0.1, (ka, kb)),
                lag1_body::<1, false>(&x, m, 0.0, (ka, kb)),
                lag1_body::<2, false>(&x, m, 0.0, (ka, kb)),
            ];
            for (d, (num, den)) in base.into_iter().enumerate() {
                let mean = if d == 0 { 0.1 } else { 0.0 };
                let (n2, d2) = dispatch_lag1(&x, m, d, mean, (ka, kb));
                assert!((n2 - num).abs() <= 1e-12 * den, "m {m} d {d}: {n2} {num}");
                assert!((d2 - den).abs() <= 1e-13 * den, "m {m} d {d}: {d2} {den}");
            }
        }
    }
}
