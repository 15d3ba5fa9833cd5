//! Power-law noise identification by the lag-1 autocorrelation
//! (W. Riley and C. Greenhall, "Power law noise identification using the
//! lag 1 autocorrelation", EFTF 2004; NIST SP 1065 section 5.6).
//!
//! For averaging factor `m` the rate is averaged over blocks of `m` samples
//! (`z_k ~ x_{(k+1)m} - x_{km}`). Its lag-1 autocorrelation `r1` gives
//! `delta = r1 / (1 + r1)`; while `delta >= 0.25` the series is differenced
//! again (up to `D_MAX` times). The noise exponent of the rate's power
//! spectrum `S_y(f) ~ f^alpha` is then `alpha = -round(2 delta) - 2 d`:
//!
//! | alpha | rate (frequency) noise | gyro term |
//! |---|---|---|
//! | 2 | white phase | quantization |
//! | 1 | flicker phase | |
//! | 0 | white rate | angle random walk |
//! | -1 | flicker rate | bias instability |
//! | -2 | random-walk rate | rate random walk |
//!
//! The series is built from the phase on the fly (no copy), so memory stays
//! at the size of the phase however small `m` is.

/// Fewest block averages the method is trusted on (as in Stable32 and
/// allantools).
pub const MIN_POINTS: usize = 30;
/// Most differencings tried: enough to reach random-walk rate (alpha = -2).
pub const D_MAX: usize = 2;

/// `u^(d)_k`: the `d`-times differenced block sums, from the phase.
#[inline]
fn differenced(x: &[f64], m: usize, d: usize, k: usize) -> f64 {
    let p = |j: usize| x[(k + j) * m];
    match d {
        0 => p(1) - p(0),
        1 => p(2) - 2.0 * p(1) + p(0),
        _ => p(3) - 3.0 * p(2) + 3.0 * p(1) - p(0),
    }
}

/// Lag-1 autocorrelation of `u^(d)` (length `len`), mean removed.
///
/// The mean needs no pass of its own: the sum of a differenced series
/// telescopes, `sum_k u^(d)_k = u^(d-1)_len - u^(d-1)_0` (and
/// `x_{len m} - x_0` at `d = 0`), so one pass over the data gives the
/// centred sums, without the cancellation of a one-pass raw-moment formula.
fn lag1(x: &[f64], m: usize, d: usize, len: usize) -> f64 {
    let total = if d == 0 {
        x[len * m] - x[0]
    } else {
        differenced(x, m, d - 1, len) - differenced(x, m, d - 1, 0)
    };
    let mean = total / len as f64;
    let (mut num, mut den) = (0.0, 0.0);
    let mut prev = differenced(x, m, d, 0) - mean;
    den += prev * prev;
    for k in 1..len {
        let cur = differenced(x, m, d, k) - mean;
        num += prev * cur;
        den += cur * cur;
        prev = cur;
    }
    if den > 0.0 {
        num / den
    } else {
        0.0
    }
}

/// Noise exponent `alpha` of the rate at averaging factor `m`, from the
/// phase `x`; `None` when fewer than [`MIN_POINTS`] block averages exist.
///
/// ```
/// use imunoise_core::allan::noise_id::identify;
/// // A random walk in phase with a constant step is white rate noise only
/// // in the limit; here a pseudo-random white rate:
/// let mut s: u64 = 1;
/// let mut x = vec![0.0];
/// for _ in 0..4000 {
///     s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
///     let y = (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
///     x.push(x.last().unwrap() + y);
/// }
/// assert_eq!(identify(&x, 1), Some(0));
/// assert_eq!(identify(&x, 4000), None);
/// ```
#[must_use]
pub fn identify(x: &[f64], m: usize) -> Option<i32> {
    if m == 0 || x.is_empty() {
        return None;
    }
    let blocks = (x.len() - 1) / m;
    if blocks < MIN_POINTS {
        return None;
    }
    let mut d = 0;
    loop {
        let len = blocks - d;
        let r1 = lag1(x, m, d, len);
        let delta = r1 / (1.0 + r1);
        if delta < 0.25 || d >= D_MAX {
            let alpha = -(2.0 * delta).round_ties_even() - 2.0 * d as f64;
            return Some(alpha as i32);
        }
        d += 1;
    }
}
