//! Standard normal draws in batches, by the Box-Muller transform written in
//! straight-line code so that the compiler runs it on SIMD lanes.
//!
//! The particle filter needs one normal per particle per step. A ziggurat
//! (`rand_distr`'s `StandardNormal`) draws them one at a time with a table
//! look-up and a rare rejection branch, which does not vectorise. Box and
//! Muller (1958) turn two independent uniforms into two independent
//! standard normals without rejection:
//!
//! ```text
//! r = sqrt(-2 ln u1),   theta = 2 pi u2,   (z1, z2) = (r cos theta, r sin theta)
//! ```
//!
//! Both uniforms come from 64-bit words of the run's Xoshiro256++
//! generators, drawn first into a buffer by [`Lanes`] (eight generators
//! seeded from the run's stream and stepped together: one generator is a
//! serial recurrence that would cost more than the transform). Per pair:
//!
//! * `u1 = 2 - 1.m` with `m` the word's top 52 bits: in `(0, 1]`, so the
//!   logarithm is finite; the largest `|z|` is `sqrt(104 ln 2) = 8.49`, and
//!   `P(|Z| > 8.49) = 2e-17` (the radii are discrete only where `u1` is a
//!   few multiples of `2^-52`, `|z| > 8.3`), far beyond what a filter can
//!   see;
//! * the angle: the word's top 2 bits pick the quadrant `q`, its next 52 the
//!   offset `a` in `[-pi/4, pi/4)`, `theta = q pi/2 + a`, uniform on the
//!   circle; `sin a`, `cos a` by their Taylor polynomials (to degree 15 and
//!   16: the remainders are below 5e-17 there), rotated to the quadrant by
//!   swapping and negating bits;
//! * `ln u1 = k ln 2 + ln m'` with `m'` in `[sqrt(1/2), sqrt 2)` taken from
//!   the bits, `ln m' = 2 atanh s`, `s = (m' - 1)/(m' + 1)`, `|s| <= 0.172`,
//!   by the odd series to `s^23` (remainder below 1e-17 relative).
//!
//! The functions agree with `f64::ln`, `sin` and `cos` to a few units in
//! the last place (see the tests); the draws' law is checked by moments, a
//! Kolmogorov-Smirnov test and the tail frequencies.

use super::particle::fma;
use super::rng::{Lanes, LANES};

/// `ln x` for `x` in `(0, 1]` (normal, positive), in branch-free code.
#[inline(always)]
pub(crate) fn ln_unit<const F: bool>(x: f64) -> f64 {
    const LN2_HI: f64 = 6.931_471_803_691_238e-1;
    const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
    // x = 2^e m, m in [1, 2). Adding the bits of 1 minus those of sqrt(1/2)
    // carries into the exponent field exactly when m >= sqrt 2 (the two
    // mantissa fields sum to 2^52), so the shifted exponent is k with
    // x = 2^k m', m' in [sqrt(1/2), sqrt 2); adding sqrt(1/2)'s bits back to
    // the mantissa field gives m'.
    const SQRT_HALF_BITS: u64 = 0x3FE6_A09E_667F_3BCD;
    const ONE_BITS: u64 = 0x3FF0_0000_0000_0000;
    let b = x.to_bits().wrapping_add(ONE_BITS - SQRT_HALF_BITS);
    // k = exponent of the shifted bits, as f64 by the 2^52 trick (no
    // 64-bit integer conversion in AVX2).
    let kf = f64::from_bits((b >> 52) | 0x4330_0000_0000_0000) - (4_503_599_627_370_496.0 + 1023.0);
    let m = f64::from_bits((b & 0x000F_FFFF_FFFF_FFFF) + SQRT_HALF_BITS);
    let s = (m - 1.0) / (m + 1.0);
    let s2 = s * s;
    // 2 atanh s = 2 (s + s^3/3 + ... + s^23/23).
    let mut p = 2.0 / 23.0;
    for c in [
        2.0 / 21.0,
        2.0 / 19.0,
        2.0 / 17.0,
        2.0 / 15.0,
        2.0 / 13.0,
        2.0 / 11.0,
        2.0 / 9.0,
        2.0 / 7.0,
        2.0 / 5.0,
        2.0 / 3.0,
    ] {
        p = fma::<F>(p, s2, c);
    }
    // ln m = 2 s + s^3 p.
    let lm = fma::<F>(s * s2, p, 2.0 * s);
    fma::<F>(kf, LN2_HI, fma::<F>(kf, LN2_LO, lm))
}

/// `(sin a, cos a)` for `|a| <= pi/4` by Taylor polynomials.
#[inline(always)]
pub(crate) fn sin_cos_octant<const F: bool>(a: f64) -> (f64, f64) {
    let a2 = a * a;
    // sin a = a (1 - a^2/3! + ... - a^14/15!).
    let mut s = -1.0 / 1_307_674_368_000.0;
    for c in [
        1.0 / 6_227_020_800.0,
        -1.0 / 39_916_800.0,
        1.0 / 362_880.0,
        -1.0 / 5_040.0,
        1.0 / 120.0,
        -1.0 / 6.0,
    ] {
        s = fma::<F>(s, a2, c);
    }
    let sin = fma::<F>(a * a2, s, a);
    // cos a = 1 - a^2/2! + ... + a^16/16!.
    let mut c = 1.0 / 20_922_789_888_000.0;
    for k in [
        -1.0 / 87_178_291_200.0,
        1.0 / 479_001_600.0,
        -1.0 / 3_628_800.0,
        1.0 / 40_320.0,
        -1.0 / 720.0,
        1.0 / 24.0,
        -0.5,
        1.0,
    ] {
        c = fma::<F>(c, a2, k);
    }
    (sin, c)
}

/// Two independent standard normals from two uniform 64-bit words: `a` for
/// the radius, `b` for the angle (see the module's notes).
#[inline(always)]
pub(crate) fn box_muller<const F: bool>(a: u64, b: u64) -> (f64, f64) {
    const ONE_BITS: u64 = 0x3FF0_0000_0000_0000;
    const MANT: u64 = 0x000F_FFFF_FFFF_FFFF;
    let u1 = 2.0 - f64::from_bits((a >> 12) | ONE_BITS);
    let r = (-2.0 * ln_unit::<F>(u1)).sqrt();
    let q = b >> 62;
    let t = f64::from_bits(((b >> 10) & MANT) | ONE_BITS) - 1.5;
    let (s, c) = sin_cos_octant::<F>(t * std::f64::consts::FRAC_PI_2);
    // theta = q pi/2 + a: (cos, sin) = (c, s), (-s, c), (-c, -s), (s, -c).
    let swap = (q & 1).wrapping_neg();
    let (sb, cb) = (s.to_bits(), c.to_bits());
    let xb = ((cb & !swap) | (sb & swap)) ^ (((q ^ (q >> 1)) & 1) << 63);
    let yb = ((sb & !swap) | (cb & swap)) ^ ((q >> 1) << 63);
    (r * f64::from_bits(xb), r * f64::from_bits(yb))
}

/// Fills `out` with independent standard normals from the generators
/// `lanes`, through the word buffer `words` (resized as needed):
/// `ceil(len / 2)` pairs, the radii from the first `pairs` words and the
/// angles from the next `pairs` (the words are drawn in whole rounds of the
/// lanes; the rest of the last round is dropped); the cosines fill the
/// front of `out` and the sines the back (an odd last pair's sine is
/// dropped). `F`: compiled for FMA.
#[inline(always)]
pub(crate) fn fill<const F: bool>(lanes: &mut Lanes, words: &mut Vec<u64>, out: &mut [f64]) {
    let n = out.len();
    let pairs = n.div_ceil(2);
    words.resize((2 * pairs).next_multiple_of(LANES), 0);
    lanes.fill(words);
    let (ra, rb) = words[..2 * pairs].split_at(pairs);
    let half = n / 2;
    let (lo, hi) = out.split_at_mut(pairs);
    for (((c, s), &a), &b) in lo.iter_mut().zip(hi.iter_mut()).zip(ra).zip(rb) {
        (*c, *s) = box_muller::<F>(a, b);
    }
    if pairs > half {
        lo[half] = box_muller::<F>(ra[half], rb[half]).0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::filter::rng;
    use rand::RngCore;

    fn ulps(a: f64, b: f64) -> f64 {
        (a - b).abs() / (b.abs().max(f64::MIN_POSITIVE) * f64::EPSILON)
    }

    #[test]
    fn ln_sin_cos_are_the_library_functions() {
        // 2e5 points spread over (0, 1], with the ends and the renormalisation
        // point sqrt(1/2) on both sides.
        let mut xs: Vec<f64> = (1..=200_000).map(|i| f64::from(i) / 200_000.0).collect();
        xs.extend([
            f64::EPSILON,
            2.0f64.powi(-52),
            1e-300,
            std::f64::consts::FRAC_1_SQRT_2,
            std::f64::consts::FRAC_1_SQRT_2.next_up(),
            std::f64::consts::FRAC_1_SQRT_2.next_down(),
            1.0f64.next_down(),
        ]);
        for x in xs {
            for (got, fma) in [(ln_unit::<false>(x), false), (ln_unit::<true>(x), true)] {
                let want = x.ln();
                let err = if want == 0.0 {
                    got.abs()
                } else {
                    ulps(got, want)
                };
                assert!(err <= 2.0, "ln({x}) fma={fma}: {got} vs {want}");
            }
        }
        assert_eq!(ln_unit::<false>(1.0), 0.0);
        let q = std::f64::consts::FRAC_PI_4;
        for i in -100_000..=100_000 {
            let a = q * f64::from(i) / 100_000.0;
            for (s, c) in [sin_cos_octant::<false>(a), sin_cos_octant::<true>(a)] {
                assert!(
                    a == 0.0 && s == 0.0 || ulps(s, a.sin()) <= 2.0,
                    "sin {a}: {s}"
                );
                assert!(ulps(c, a.cos()) <= 2.0, "cos {a}: {c}");
            }
        }
    }

    #[test]
    fn box_muller_quadrants_are_the_angle() {
        // Exact words: quadrant q with offset 0 is the angle q pi/2, and a
        // given (u1, u2) gives r (cos, sin) of 2 pi u2.
        let a = 0x8000_0000_0000_0000u64; // u1 = 1/2, r = sqrt(2 ln 2)
        let r = (2.0 * std::f64::consts::LN_2).sqrt();
        for q in 0..4u64 {
            // Offset field 2^51 is t = 0: the angle is exactly q pi/2.
            let b = (q << 62) | (1u64 << 61);
            let (x, y) = box_muller::<false>(a, b);
            let theta = q as f64 * std::f64::consts::FRAC_PI_2;
            assert!((x - r * theta.cos()).abs() < 1e-15, "q {q}: x {x}");
            assert!((y - r * theta.sin()).abs() < 1e-15, "q {q}: y {y}");
        }
        let mut s = rng::stream(5, 0, 0);
        for _ in 0..10_000 {
            let (a, b) = (s.next_u64(), s.next_u64());
            let u1 = 2.0 - f64::from_bits((a >> 12) | 0x3FF0_0000_0000_0000);
            let q = (b >> 62) as f64;
            let t = f64::from_bits(((b >> 10) & 0x000F_FFFF_FFFF_FFFF) | 0x3FF0_0000_0000_0000);
            let theta = (q + t - 1.5) * std::f64::consts::FRAC_PI_2;
            let r = (-2.0 * u1.ln()).sqrt();
            let (x, y) = box_muller::<true>(a, b);
            assert!((x - r * theta.cos()).abs() < 1e-14 * r.max(1.0));
            assert!((y - r * theta.sin()).abs() < 1e-14 * r.max(1.0));
        }
    }

    /// Standard normal CDF by the everywhere-convergent series
    /// `Phi(x) = 1/2 + phi(x) (x + x^3/3 + x^5/(3 5) + ...)` (Marsaglia
    /// 2004), summed until the terms stop mattering: absolute error about
    /// 1e-16 on `|x| <= 8.5`.
    fn phi(x: f64) -> f64 {
        let (mut term, mut sum, x2) = (x, x, x * x);
        let mut k = 1.0;
        while term.abs() > 1e-17 * sum.abs() {
            k += 2.0;
            term *= x2 / k;
            sum += term;
        }
        0.5 + sum * (-0.5 * x2).exp() / (2.0 * std::f64::consts::PI).sqrt()
    }

    fn draws(n: usize, seed: u64, fma: bool) -> Vec<f64> {
        let mut s = Lanes::from_stream(&mut rng::stream(seed, 0, 0));
        let mut words = Vec::new();
        let mut out = vec![0.0; n];
        // Odd and even batch sizes, as the filter uses them.
        let mut i = 0;
        for len in [1usize, 999, 1000, 7].iter().cycle() {
            if i >= n {
                break;
            }
            let j = (i + len).min(n);
            if fma {
                fill::<true>(&mut s, &mut words, &mut out[i..j]);
            } else {
                fill::<false>(&mut s, &mut words, &mut out[i..j]);
            }
            i = j;
        }
        out
    }

    #[test]
    fn draws_are_standard_normal() {
        let n = 1_000_000;
        for (seed, fma) in [(1, false), (2, true)] {
            let mut x = draws(n, seed, fma);
            let nf = n as f64;
            // Moments: the sample mean has sd 1/sqrt(n) = 1e-3, the variance
            // sqrt(2/n), the third moment sqrt(15/n), the fourth (mean 3)
            // sqrt(96/n); 5 sd bounds (two-sided false alarm 6e-7 each).
            let m1 = x.iter().sum::<f64>() / nf;
            let m2 = x.iter().map(|v| v * v).sum::<f64>() / nf;
            let m3 = x.iter().map(|v| v.powi(3)).sum::<f64>() / nf;
            let m4 = x.iter().map(|v| v.powi(4)).sum::<f64>() / nf;
            assert!(m1.abs() < 5.0 / nf.sqrt(), "mean {m1}");
            assert!((m2 - 1.0).abs() < 5.0 * (2.0 / nf).sqrt(), "var {m2}");
            assert!(m3.abs() < 5.0 * (15.0 / nf).sqrt(), "m3 {m3}");
            assert!((m4 - 3.0).abs() < 5.0 * (96.0 / nf).sqrt(), "m4 {m4}");
            // Neighbours are uncorrelated (cosines and sines of one pair sit
            // half a batch apart; lag 1 pairs different words): sd 1/sqrt(n).
            let lag1 = x.windows(2).map(|p| p[0] * p[1]).sum::<f64>() / nf;
            assert!(lag1.abs() < 5.0 / nf.sqrt(), "lag-1 {lag1}");
            // Kolmogorov-Smirnov: sqrt(n) D > 1.95 has probability 0.001
            // under the null (Kolmogorov's limit law; n = 1e6 is deep in
            // the asymptotic regime). The CDF approximation's 1.2e-7 error
            // moves sqrt(n) D by at most 1.2e-4.
            x.sort_by(f64::total_cmp);
            let d = x
                .iter()
                .enumerate()
                .map(|(i, &v)| {
                    let f = phi(v);
                    (f - i as f64 / nf).max((i + 1) as f64 / nf - f)
                })
                .fold(0.0, f64::max);
            assert!(nf.sqrt() * d < 1.95, "KS sqrt(n) D = {}", nf.sqrt() * d);
            // Tails: the counts beyond |z| > 3 and > 4 are binomial(n, p)
            // with p = 2.6998e-3 (mean 2700, sd 52) and 6.3342e-5 (mean
            // 63.3, sd 8.0); 5 sd bounds both ways (false alarm 6e-7 in the
            // normal limit; for the second the exact Poisson tails beyond
            // the bounds are 5e-9 below and 2e-6 above).
            let beyond = |c: f64| x.iter().filter(|v| v.abs() > c).count() as f64;
            for (c, p) in [(3.0, 2.699_796e-3), (4.0, 6.334_248e-5)] {
                let t = beyond(c);
                assert!(
                    (t - nf * p).abs() < 5.0 * (nf * p * (1.0 - p)).sqrt(),
                    "beyond {c}: {t}, expected {}",
                    nf * p
                );
            }
            // Both signs in each tail, and nothing past the 8.49 bound.
            assert!(x[0] < -3.0 && x[n - 1] > 3.0);
            assert!(x[0] >= -8.5 && x[n - 1] <= 8.5);
        }
    }

    #[test]
    fn fill_repeats_with_the_seed_and_handles_odd_lengths() {
        assert_eq!(draws(2001, 3, false), draws(2001, 3, false));
        assert_ne!(draws(2001, 3, false), draws(2001, 4, false));
        let mut s = Lanes::from_stream(&mut rng::stream(0, 0, 0));
        let mut one = [f64::NAN];
        fill::<false>(&mut s, &mut Vec::new(), &mut one);
        assert!(one[0].is_finite());
        fill::<false>(&mut s, &mut Vec::new(), &mut []);
    }
}
