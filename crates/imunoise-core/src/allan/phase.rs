//! From the samples handed in to the phase series the kernels difference.

use std::borrow::Cow;

use ndarray::ArrayView1;
use rayon::prelude::*;

use crate::sum::Neumaier;
use crate::Error;

/// First non-finite sample, as an error.
fn check_finite(data: ArrayView1<'_, f64>) -> Result<(), Error> {
    match data.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(Error::NonFinite {
            index,
            value: data[index],
        }),
        None => Ok(()),
    }
}

/// Samples per block of the blocked, parallel integration.
pub(super) const BLOCK: usize = 1 << 14;
/// Running sums advanced together within a block: the block is cut into
/// this many parts, each summed from its own start, so the additions of a
/// step are independent rather than one chain of latencies.
const CHAINS: usize = 4;
/// Samples of one part: the unit of the compensated starting phases (and
/// of the streamed integration, which must form the same numbers).
pub(super) const PART: usize = BLOCK / CHAINS;

/// Integrates a rate series into phase in samples: `x_0 = 0`,
/// `x_{k+1} = x_k + (y_k - mean(y))`, length `len(y) + 1`.
///
/// The mean is removed first and the integration is blocked: each part's
/// sum of `y - mean` is formed on its own, the part sums are added up with
/// compensation into each part's starting phase, and within a part the
/// running sum starts from zero, so every partial sum is small and the
/// phase is accurate to about one rounding of its own value. A 1000 deg/s
/// offset integrated over 1e8 samples keeps its digits. Removing the mean
/// subtracts a straight line from the phase, which every difference
/// estimator of order >= 2 is blind to, so no result changes. Multiply by
/// `tau0` for phase in time units. The blocks run in parallel; the result
/// does not depend on the number of threads.
///
/// ```
/// use imunoise_core::allan::phase::integrate_rate;
/// use ndarray::array;
/// let x = integrate_rate(array![1.0, 3.0, 2.0].view()).unwrap();
/// assert_eq!(x, vec![0.0, -1.0, 0.0, 0.0]);
/// ```
pub fn integrate_rate(y: ArrayView1<'_, f64>) -> Result<Vec<f64>, Error> {
    let mut x = Vec::new();
    integrate_rate_into(y, &mut x)?;
    Ok(x)
}

/// [`integrate_rate`] into `x`, whose memory is reused: a buffer that has
/// the length already is overwritten, not cleared, so a series of
/// channels of one length costs one allocation.
pub fn integrate_rate_into(y: ArrayView1<'_, f64>, x: &mut Vec<f64>) -> Result<(), Error> {
    let contiguous: Cow<'_, [f64]> = match y.to_slice() {
        Some(s) => Cow::Borrowed(s),
        None => Cow::Owned(y.iter().copied().collect()),
    };
    let y = &*contiguous;
    // Pass 1: part sums of y - y[0] (the first sample stands in for the
    // mean, so a large offset is gone before anything is added up), with a
    // finiteness check folded in (v * 0 is 0 for finite v, NaN otherwise).
    let shift = y.first().copied().unwrap_or(0.0);
    let parts: Vec<(f64, f64)> = y
        .par_chunks(PART)
        .map(|b| (lane_sum(b, |v| v - shift), lane_sum(b, |v| v * 0.0)))
        .collect();
    if parts.iter().any(|p| !p.1.is_finite() || !p.0.is_finite()) {
        if let Some(index) = y.iter().position(|v| !v.is_finite()) {
            return Err(Error::NonFinite {
                index,
                value: y[index],
            });
        }
        return Err(Error::InvalidParameter(
            "samples are so large that their sum overflows; rescale the data".into(),
        ));
    }
    let excess = if y.is_empty() {
        0.0
    } else {
        crate::sum::sum(parts.iter().map(|p| p.0)) / y.len() as f64
    };
    let mean = shift + excess;
    // Each part's starting phase: compensated prefix of its sum of y - mean.
    let mut start = Vec::with_capacity(parts.len());
    let mut acc = Neumaier::default();
    for (k, p) in parts.iter().enumerate() {
        start.push(acc.value());
        let len = PART.min(y.len() - k * PART) as f64;
        acc.add(p.0 - len * excess);
    }
    // Pass 2: the phase, block by block, the parts of a block side by side.
    if x.len() != y.len() + 1 {
        x.clear();
        x.resize(y.len() + 1, 0.0);
    }
    x[0] = 0.0;
    x[1..]
        .par_chunks_mut(BLOCK)
        .zip(y.par_chunks(BLOCK))
        .zip(start.par_chunks(CHAINS))
        .for_each(|((out, inp), base)| {
            if inp.len() == BLOCK {
                let mut local = [0.0; CHAINS];
                for i in 0..PART {
                    for c in 0..CHAINS {
                        local[c] += inp[c * PART + i] - mean;
                        out[c * PART + i] = base[c] + local[c];
                    }
                }
            } else {
                for ((o, v), &b) in out.chunks_mut(PART).zip(inp.chunks(PART)).zip(base) {
                    let mut local = 0.0;
                    for (oi, vi) in o.iter_mut().zip(v) {
                        local += vi - mean;
                        *oi = b + local;
                    }
                }
            }
        });
    Ok(())
}

/// Sum of `f(v)` over a slice, in independent lanes (vectorisable).
#[inline]
pub(super) fn lane_sum(b: &[f64], f: impl Fn(f64) -> f64) -> f64 {
    const LANES: usize = 8;
    let mut acc = [0.0f64; LANES];
    let chunks = b.chunks_exact(LANES);
    let rest = chunks.remainder();
    for c in chunks {
        for l in 0..LANES {
            acc[l] += f(c[l]);
        }
    }
    acc.iter().sum::<f64>() + rest.iter().map(|&v| f(v)).sum::<f64>()
}

/// Phase given directly (`input = angle`): borrowed when contiguous,
/// copied otherwise, after a check that every sample is finite.
pub fn angle_series(x: ArrayView1<'_, f64>) -> Result<Cow<'_, [f64]>, Error> {
    check_finite(x)?;
    Ok(match x.to_slice() {
        Some(s) => Cow::Borrowed(s),
        None => Cow::Owned(x.iter().copied().collect()),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array1;

    #[test]
    fn reports_the_first_bad_sample() {
        let y = Array1::from(vec![0.0, 1.0, f64::NAN, f64::INFINITY]);
        match integrate_rate(y.view()) {
            Err(Error::NonFinite { index, value }) => {
                assert_eq!(index, 2);
                assert!(value.is_nan());
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_reused_buffer_gives_the_fresh_phase() {
        // Parts side by side within full blocks, one by one in the last:
        // the phase is the running sum of y - mean to 1e-12, and a buffer
        // reused across lengths (longer, then shorter, then equal) holds
        // exactly what a fresh one does.
        let series = |n: usize, seed: f64| -> Array1<f64> {
            Array1::from_iter((0..n).map(|k| (k as f64 * seed).sin() + 0.25))
        };
        let mut buf = Vec::new();
        for (n, seed) in [
            (3 * BLOCK + 5000, 0.37),
            (BLOCK + 17, 0.11),
            (BLOCK + 17, 0.73),
        ] {
            let y = series(n, seed);
            integrate_rate_into(y.view(), &mut buf).unwrap();
            assert_eq!(buf, integrate_rate(y.view()).unwrap());
            let mean = y.sum() / n as f64;
            let mut direct = 0.0;
            for (k, v) in y.iter().enumerate() {
                direct += v - mean;
                assert!(
                    (buf[k + 1] - direct).abs() < 1e-12 * (k as f64 + 1.0),
                    "{n} {k}"
                );
            }
        }
    }

    #[test]
    fn large_offset_keeps_its_digits() {
        // 1000 + a zero-mean alternating 1e-3 over 2e6 samples: the phase
        // must alternate 1e-3, 0, 1e-3, ... to 1e-12.
        let n = 2_000_000;
        let y = Array1::from_iter((0..n).map(|k| 1000.0 + if k % 2 == 0 { 1e-3 } else { -1e-3 }));
        let x = integrate_rate(y.view()).unwrap();
        let worst = x
            .iter()
            .enumerate()
            .map(|(k, v)| (v - if k % 2 == 1 { 1e-3 } else { 0.0 }).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-12, "worst error {worst}");
    }
}
