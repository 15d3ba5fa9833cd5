//! One pass over each channel of a log for what the analysis checks first:
//! mean, extremes, the first non-finite sample, and the averages over
//! fixed windows (the static check's 1 s averages).
//!
//! The channels are summarised in parallel; within a channel every window
//! is summed in lanes and the window sums are added with compensation, so
//! the mean of 1e8 samples with a large offset keeps its digits.

use ndarray::{ArrayView1, ArrayView2, Axis};
use rayon::prelude::*;

use crate::sum::Neumaier;

/// What one pass over a channel finds.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// Mean of all samples (NaN when one is not finite).
    pub mean: f64,
    /// Smallest sample (meaningful only when all are finite).
    pub min: f64,
    /// Largest sample (meaningful only when all are finite).
    pub max: f64,
    /// Index of the first NaN or infinite sample, if any.
    pub first_nonfinite: Option<usize>,
    /// Mean of each whole window of `window` samples, in order; the
    /// samples after the last whole window are in `mean` only.
    pub window_means: Vec<f64>,
}

/// Lanes of the window sums: lets the compiler vectorise them without
/// reassociating one running sum.
const LANES: usize = 4;

/// `(sum, min, max, finite)` of a run of samples.
fn run(v: &[f64]) -> (f64, f64, f64, bool) {
    let mut sum = [0.0f64; LANES];
    let mut lo = [f64::INFINITY; LANES];
    let mut hi = [f64::NEG_INFINITY; LANES];
    // v * 0 is 0 for a finite v and NaN otherwise: one NaN poisons `nan`.
    let mut nan = [0.0f64; LANES];
    let chunks = v.chunks_exact(LANES);
    let rest = chunks.remainder();
    for c in chunks {
        for l in 0..LANES {
            sum[l] += c[l];
            lo[l] = if c[l] < lo[l] { c[l] } else { lo[l] };
            hi[l] = if c[l] > hi[l] { c[l] } else { hi[l] };
            nan[l] += c[l] * 0.0;
        }
    }
    let mut s: f64 = sum.iter().sum();
    let mut mn = lo.iter().copied().fold(f64::INFINITY, f64::min);
    let mut mx = hi.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let mut poison: f64 = nan.iter().sum();
    for &x in rest {
        s += x;
        mn = mn.min(x);
        mx = mx.max(x);
        poison += x * 0.0;
    }
    (s, mn, mx, poison == 0.0)
}

/// Summary of one channel with averages over windows of `window` samples
/// (`window >= 1`).
///
/// ```
/// use imunoise_core::columns::summarize;
/// use ndarray::array;
/// let s = summarize(array![1.0, 3.0, 2.0, 6.0, 4.0].view(), 2);
/// assert_eq!((s.mean, s.min, s.max), (3.2, 1.0, 6.0));
/// assert_eq!(s.window_means, vec![2.0, 4.0]);
/// assert_eq!(s.first_nonfinite, None);
/// ```
///
/// # Panics
/// When `window` is 0.
#[must_use]
pub fn summarize(col: ArrayView1<'_, f64>, window: usize) -> Summary {
    assert!(window > 0, "a window of 0 samples");
    let owned: Vec<f64>;
    let v: &[f64] = if let Some(s) = col.as_slice() {
        s
    } else {
        owned = col.iter().copied().collect();
        &owned
    };
    let mut total = Neumaier::default();
    let (mut mn, mut mx, mut finite) = (f64::INFINITY, f64::NEG_INFINITY, true);
    let whole = v.len() / window * window;
    let mut window_means = Vec::with_capacity(v.len() / window);
    let mut take = |part: &[f64]| {
        let (s, a, b, ok) = run(part);
        total.add(s);
        mn = mn.min(a);
        mx = mx.max(b);
        finite &= ok;
        s
    };
    for w in v[..whole].chunks_exact(window) {
        window_means.push(take(w) / window as f64);
    }
    take(&v[whole..]);
    let first_nonfinite = if finite {
        None
    } else {
        v.iter().position(|x| !x.is_finite())
    };
    Summary {
        mean: if finite {
            total.value() / v.len() as f64
        } else {
            f64::NAN
        },
        min: mn,
        max: mx,
        first_nonfinite,
        window_means,
    }
}

/// [`summarize`] of every column of `(n_samples, n_channels)` data, the
/// columns in parallel.
///
/// # Panics
/// When `window` is 0.
#[must_use]
pub fn summarize_columns(data: ArrayView2<'_, f64>, window: usize) -> Vec<Summary> {
    let cols: Vec<ArrayView1<'_, f64>> = data.axis_iter(Axis(1)).collect();
    cols.into_par_iter().map(|c| summarize(c, window)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::{array, Array2};

    #[test]
    fn finds_the_first_nonfinite_sample() {
        let s = summarize(array![1.0, 2.0, f64::INFINITY, f64::NAN, 5.0].view(), 2);
        assert_eq!(s.first_nonfinite, Some(2));
        assert!(s.mean.is_nan());
    }

    #[test]
    fn mean_keeps_its_digits_under_a_large_offset() {
        // 1e6 samples of 1e9 + 0.1 k (k = 0..9 repeating): mean 1e9 + 0.45.
        let v: Vec<f64> = (0..1_000_000)
            .map(|k| 1e9 + 0.1 * f64::from(k % 10))
            .collect();
        let s = summarize(ndarray::ArrayView1::from(&v), 100);
        assert!((s.mean - (1e9 + 0.45)).abs() < 1e-6, "{}", s.mean);
        assert_eq!(s.window_means.len(), 10_000);
        assert_eq!((s.min, s.max), (1e9, 1e9 + 0.9));
    }

    #[test]
    fn columns_of_a_row_major_table_match_each_column_alone() {
        let t = Array2::from_shape_fn((1003, 3), |(i, j)| ((i * 7 + j * 13) % 17) as f64 - 8.0);
        let all = summarize_columns(t.view(), 10);
        for (j, s) in all.iter().enumerate() {
            let col: Vec<f64> = t.column(j).to_vec();
            assert_eq!(*s, summarize(ndarray::ArrayView1::from(&col), 10));
            let want = col.iter().sum::<f64>() / 1003.0;
            assert!((s.mean - want).abs() < 1e-12);
            assert_eq!(s.window_means.len(), 100);
            let w0 = col[..10].iter().sum::<f64>() / 10.0;
            assert_eq!(s.window_means[0], w0);
        }
    }
}
