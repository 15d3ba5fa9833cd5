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

/// Independent accumulators of [`partial`]'s sums: the products are added
/// in `LANES` interleaved sums, one vector of four, so the loop is bound by
/// loads rather than by the latency of one running addition.
const LANES: usize = 4;

/// Mean of `u^(d)` (length `len`) without a pass of its own: the sum of a
/// differenced series telescopes, `sum_k u^(d)_k = u^(d-1)_len - u^(d-1)_0`
/// (and `x_{len m} - x_0` at `d = 0`), so one pass over the data then gives
/// the centred sums, without the cancellation of a one-pass raw-moment
/// formula.
fn mean_of(x: &[f64], m: usize, d: usize, len: usize) -> f64 {
    let total = if d == 0 {
        x[len * m] - x[0]
    } else {
        differenced(x, m, d - 1, len) - differenced(x, m, d - 1, 0)
    };
    total / len as f64
}

/// The lag-1 sums of the centred `u^(d)` over the indices `ka..kb`:
/// `(sum u_{k-1} u_k for k in max(ka, 1)..kb, sum u_k^2 for k in ka..kb)`.
/// Every product is counted at its later index, so sums over adjacent
/// ranges add up to the sums over their union. On the widest vector unit
/// the processor has (see [`super::simd`]).
fn partial(x: &[f64], m: usize, d: usize, mean: f64, ka: usize, kb: usize) -> (f64, f64) {
    super::simd::dispatch_lag1(x, m, d, mean, (ka, kb))
}

/// The body of [`partial`] at differencing `D`, compiled once per
/// instruction set (`FMA`: fused multiply-adds, only where the hardware
/// has them). A step forms `LANES` consecutive `u_k` from the block
/// boundaries `p_k = x_{km}` (as in [`differenced`]), each lane from its
/// own loads, so that the lanes are one vector and the sums advance
/// `LANES` products at a time; the first lane pairs with the previous
/// step's last.
// Always inlined: the body must be compiled inside each #[target_feature]
// wrapper to get that wrapper's instruction set.
#[allow(clippy::inline_always)]
#[inline(always)]
pub(super) fn lag1_body<const D: usize, const FMA: bool>(
    x: &[f64],
    m: usize,
    mean: f64,
    (ka, kb): (usize, usize),
) -> (f64, f64) {
    let madd = |a: f64, b: f64, c: f64| if FMA { a.mul_add(b, c) } else { a * b + c };
    let (mut num, mut den) = ([0.0; LANES], [0.0; LANES]);
    let mut k = ka.max(1);
    let mut prev = differenced(x, m, D, k - 1) - mean;
    let (mut tail_num, mut tail_den) = (0.0, if ka == 0 { prev * prev } else { 0.0 });
    while k + LANES <= kb {
        let mut p = [0.0f64; LANES + D_MAX + 1];
        for (l, slot) in p.iter_mut().take(LANES + D + 1).enumerate() {
            *slot = x[(k + l) * m];
        }
        let cur: [f64; LANES] = std::array::from_fn(|l| {
            let u = match D {
                0 => p[l + 1] - p[l],
                1 => p[l + 2] - 2.0 * p[l + 1] + p[l],
                _ => p[l + 3] - 3.0 * p[l + 2] + 3.0 * p[l + 1] - p[l],
            };
            u - mean
        });
        let before: [f64; LANES] = std::array::from_fn(|l| if l == 0 { prev } else { cur[l - 1] });
        for l in 0..LANES {
            num[l] = madd(before[l], cur[l], num[l]);
            den[l] = madd(cur[l], cur[l], den[l]);
        }
        prev = cur[LANES - 1];
        k += LANES;
    }
    for k in k..kb {
        let cur = differenced(x, m, D, k) - mean;
        tail_num += prev * cur;
        tail_den += cur * cur;
        prev = cur;
    }
    (
        num.iter().sum::<f64>() + tail_num,
        den.iter().sum::<f64>() + tail_den,
    )
}

/// `num / den`, 0 for a series with no variation.
fn ratio(num: f64, den: f64) -> f64 {
    if den > 0.0 {
        num / den
    } else {
        0.0
    }
}

/// Lag-1 autocorrelation of `u^(d)` (length `len`), mean removed.
fn lag1(x: &[f64], m: usize, d: usize, len: usize) -> f64 {
    let (num, den) = partial(x, m, d, mean_of(x, m, d, len), 0, len);
    ratio(num, den)
}

/// Factors up to this many samples are evaluated together, tile by tile:
/// their series touch every cache line of the phase, so one pass each
/// would read the whole record from memory once per factor. Longer factors
/// touch a fraction of the lines and go one by one.
const FUSED_MAX_M: usize = 64;
/// Phase samples of one parallel task of the fused pass.
const TASK: usize = 1 << 16;
/// Phase samples of one tile: every fused factor's indices in the tile are
/// summed while the tile is in cache.
const TILE: usize = 1 << 11;

/// One lag-1 autocorrelation to compute: factor, differencing, length.
#[derive(Clone, Copy)]
struct Job {
    m: usize,
    d: usize,
    len: usize,
}

/// Lag-1 autocorrelations of several short factors in one pass over `x`,
/// tile by tile (see [`FUSED_MAX_M`]); the same sums as [`lag1`], added in
/// a fixed order of tasks, so the result does not depend on the threads.
fn fused_lag1(x: &[f64], jobs: &[Job]) -> Vec<f64> {
    use rayon::prelude::*;
    let means: Vec<f64> = jobs.iter().map(|j| mean_of(x, j.m, j.d, j.len)).collect();
    let span = jobs.iter().map(|j| j.len * j.m).max().unwrap_or(0);
    let starts: Vec<usize> = (0..span).step_by(TASK).collect();
    let parts: Vec<Vec<(f64, f64)>> = starts
        .par_iter()
        .map(|&t0| {
            let t1 = (t0 + TASK).min(span);
            let mut acc = vec![(0.0, 0.0); jobs.len()];
            let mut i0 = t0;
            while i0 < t1 {
                let i1 = (i0 + TILE).min(t1);
                for ((job, &mean), a) in jobs.iter().zip(&means).zip(acc.iter_mut()) {
                    let ka = i0.div_ceil(job.m).min(job.len);
                    let kb = i1.div_ceil(job.m).min(job.len);
                    if ka < kb {
                        let (n, d) = partial(x, job.m, job.d, mean, ka, kb);
                        a.0 += n;
                        a.1 += d;
                    }
                }
                i0 = i1;
            }
            acc
        })
        .collect();
    (0..jobs.len())
        .map(|j| {
            let num = crate::sum::sum(parts.iter().map(|p| p[j].0));
            let den = crate::sum::sum(parts.iter().map(|p| p[j].1));
            ratio(num, den)
        })
        .collect()
}

/// The exponent from the lag-1 autocorrelation at differencing `d`, or
/// `None` when the series must be differenced once more.
fn decided(r1: f64, d: usize) -> Option<i32> {
    let delta = r1 / (1.0 + r1);
    if delta < 0.25 || d >= D_MAX {
        let alpha = -(2.0 * delta).round_ties_even() - 2.0 * d as f64;
        Some(alpha as i32)
    } else {
        None
    }
}

/// [`identify`] at every factor of `ms`, in order: the short factors
/// together, one pass over memory for each level of differencing, the long
/// ones in parallel. Equal to calling [`identify`] factor by factor, but
/// for the order in which the sums are added.
///
/// ```
/// use imunoise_core::allan::noise_id::{identify, identify_many};
/// let mut s: u64 = 7;
/// let mut x = vec![0.0];
/// for _ in 0..20000 {
///     s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
///     let y = (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
///     x.push(x.last().unwrap() + y);
/// }
/// let ms = [1, 2, 3, 50, 100, 1000];
/// let each: Vec<_> = ms.iter().map(|&m| identify(&x, m)).collect();
/// assert_eq!(identify_many(&x, &ms), each);
/// ```
#[must_use]
pub fn identify_many(x: &[f64], ms: &[usize]) -> Vec<Option<i32>> {
    use rayon::prelude::*;
    let mut out = vec![None; ms.len()];
    let blocks = |m: usize| (x.len().saturating_sub(1)) / m;
    let mut pending: Vec<(usize, usize)> = ms
        .iter()
        .enumerate()
        .filter(|&(_, &m)| m > 0 && blocks(m) >= MIN_POINTS)
        .map(|(i, _)| (i, 0))
        .collect();
    while !pending.is_empty() {
        let jobs: Vec<Job> = pending
            .iter()
            .map(|&(i, d)| Job {
                m: ms[i],
                d,
                len: blocks(ms[i]) - d,
            })
            .collect();
        let short: Vec<usize> = (0..jobs.len())
            .filter(|&j| jobs[j].m <= FUSED_MAX_M)
            .collect();
        let mut r1 = vec![0.0; jobs.len()];
        let together = fused_lag1(x, &short.iter().map(|&j| jobs[j]).collect::<Vec<_>>());
        for (&j, r) in short.iter().zip(together) {
            r1[j] = r;
        }
        let long: Vec<(usize, f64)> = (0..jobs.len())
            .into_par_iter()
            .filter(|&j| jobs[j].m > FUSED_MAX_M)
            .map(|j| (j, lag1(x, jobs[j].m, jobs[j].d, jobs[j].len)))
            .collect();
        for (j, r) in long {
            r1[j] = r;
        }
        let mut next = Vec::new();
        for (&(i, d), r) in pending.iter().zip(r1) {
            match decided(r, d) {
                Some(a) => out[i] = Some(a),
                None => next.push((i, d + 1)),
            }
        }
        pending = next;
    }
    out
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
        if let Some(alpha) = decided(lag1(x, m, d, blocks - d), d) {
            return Some(alpha);
        }
        d += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Uniform deviates in (-0.5, 0.5) from a fixed LCG.
    fn uniforms(n: usize, seed: u64) -> Vec<f64> {
        let mut s = seed;
        (0..n)
            .map(|_| {
                s = s
                    .wrapping_mul(6_364_136_223_846_793_005)
                    .wrapping_add(1_442_695_040_888_963_407);
                (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
            })
            .collect()
    }

    fn integrated(y: &[f64]) -> Vec<f64> {
        let mut x = vec![0.0];
        for v in y {
            x.push(x.last().unwrap() + v);
        }
        x
    }

    #[test]
    fn many_equals_one_by_one_across_the_fused_limit() {
        // White phase (alpha 2), white rate (0) and random-walk rate (-2):
        // every level of differencing is reached, on a record that is not a
        // whole number of tasks or tiles.
        let n = 3 * TASK + 777;
        let white = uniforms(n, 3);
        let rw = integrated(&uniforms(n, 5));
        let series = [white.clone(), integrated(&white), integrated(&rw)];
        let ms: Vec<usize> = (1..=FUSED_MAX_M + 3).chain([100, 999, 5000]).collect();
        for (s, want) in series.iter().zip([2, 0, -2]) {
            let each: Vec<Option<i32>> = ms.iter().map(|&m| identify(s, m)).collect();
            assert_eq!(identify_many(s, &ms), each);
            assert_eq!(each[0], Some(want));
        }
    }

    #[test]
    fn many_skips_factors_too_long_and_zero() {
        let x = integrated(&uniforms(1000, 9));
        assert_eq!(
            identify_many(&x, &[0, 1, 40, 1000]),
            vec![None, Some(0), None, None]
        );
    }
}
