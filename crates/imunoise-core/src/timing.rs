//! One pass over a time column (and one over the samples) for the timing
//! report of a recording.
//!
//! The report of a log sorts the steps `dt[i] = t[i+1] - t[i]` against the
//! nominal period (gaps, repeats, backward steps, jitter). For the usual
//! log, every step is positive and below 1.5 periods, and the report needs
//! only the extremes of the steps and their standard deviation; [`steps`]
//! gives those, the first non-finite stamp and the backward steps, in one
//! parallel pass over `t` with no array of steps made. The standard
//! deviation uses shifted sums: with `K = (t[n-1] - t[0]) / (n - 1)` (the
//! mean step, up to rounding), `s1 = sum(dt - K)` and `s2 = sum((dt - K)^2)`
//! give `var = s2 / m - (s1 / m)^2` over the `m = n - 1` steps with no
//! cancellation, as `K` is within rounding of the mean. [`all_finite`]
//! says whether a table of samples holds no NaN nor infinity.
//!
//! ```
//! use imunoise_core::timing::steps;
//!
//! let t: Vec<f64> = (0..1000).map(|i| f64::from(i) / 100.0).collect();
//! let s = steps(&t);
//! assert_eq!((s.steps, s.first_nonfinite, s.backward), (999, None, 0));
//! assert!((s.min - 0.01).abs() < 1e-12 && (s.max - 0.01).abs() < 1e-12);
//! assert!(s.std() < 1e-12);
//! ```

use rayon::prelude::*;

/// The exponent bits of an `f64`.
const EXPONENT: u64 = 0x7FF0_0000_0000_0000;

/// Steps a task of the parallel pass takes at least.
const CHUNK: usize = 1 << 16;

/// What one pass over a time column finds (times in its own unit).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Steps {
    /// Steps: `n - 1` for `n` stamps (0 for fewer than two).
    pub steps: usize,
    /// The first stamp that is NaN or infinite; the step figures below are
    /// meaningless when there is one.
    pub first_nonfinite: Option<usize>,
    /// The smallest step (`+inf` without steps).
    pub min: f64,
    /// The largest step (`-inf` without steps).
    pub max: f64,
    /// Steps below zero.
    pub backward: usize,
    /// The first of them: `i` for the step from `t[i]` to `t[i + 1]`.
    pub first_backward: Option<usize>,
    /// The shift `K` of the sums: `(t[n-1] - t[0]) / (n - 1)`.
    pub shift: f64,
    /// `sum(dt - K)`.
    pub sum: f64,
    /// `sum((dt - K)^2)`.
    pub sum_sq: f64,
}

impl Steps {
    /// The standard deviation of the steps (population: over `steps`), 0
    /// without steps.
    #[must_use]
    pub fn std(&self) -> f64 {
        if self.steps == 0 {
            return 0.0;
        }
        let m = self.steps as f64;
        let mean = self.sum / m;
        (self.sum_sq / m - mean * mean).max(0.0).sqrt()
    }

    fn empty(shift: f64) -> Steps {
        Steps {
            steps: 0,
            first_nonfinite: None,
            min: f64::INFINITY,
            max: f64::NEG_INFINITY,
            backward: 0,
            first_backward: None,
            shift,
            sum: 0.0,
            sum_sq: 0.0,
        }
    }

    /// Both parts of the column, `self`'s first.
    fn merge(self, other: Steps) -> Steps {
        Steps {
            steps: self.steps + other.steps,
            first_nonfinite: self.first_nonfinite.or(other.first_nonfinite),
            min: self.min.min(other.min),
            max: self.max.max(other.max),
            backward: self.backward + other.backward,
            first_backward: self.first_backward.or(other.first_backward),
            shift: self.shift,
            sum: self.sum + other.sum,
            sum_sq: self.sum_sq + other.sum_sq,
        }
    }
}

/// The [`Steps`] of the time column `t`, on all cores.
#[must_use]
pub fn steps(t: &[f64]) -> Steps {
    let n = t.len();
    let shift = if n > 1 {
        (t[n - 1] - t[0]) / (n - 1) as f64
    } else {
        0.0
    };
    if n < 2 {
        return Steps {
            first_nonfinite: t.iter().position(|v| !v.is_finite()),
            ..Steps::empty(shift)
        };
    }
    let m = n - 1;
    let parts: Vec<Steps> = (0..m.div_ceil(CHUNK))
        .into_par_iter()
        .map(|k| {
            let lo = k * CHUNK;
            let hi = (lo + CHUNK).min(m);
            part(&t[lo..=hi], lo, shift)
        })
        .collect();
    parts.into_iter().fold(Steps::empty(shift), Steps::merge)
}

/// The steps of `t` (its `len - 1` steps), the first being step `offset`
/// of the column.
fn part(t: &[f64], offset: usize, shift: f64) -> Steps {
    let mut out = Steps::empty(shift);
    out.steps = t.len() - 1;
    // Four lanes of sums, so that the additions do not wait on each other.
    let (mut s1, mut s2) = ([0.0; 4], [0.0; 4]);
    let (mut lo, mut hi) = ([f64::INFINITY; 4], [f64::NEG_INFINITY; 4]);
    let mut back = 0usize;
    let mut lane = |l: usize, d: f64| {
        let e = d - shift;
        s1[l] += e;
        s2[l] += e * e;
        lo[l] = lo[l].min(d);
        hi[l] = hi[l].max(d);
        back += usize::from(d < 0.0);
    };
    let quads = t.windows(5).step_by(4);
    let done = quads.len() * 4;
    for q in quads {
        for l in 0..4 {
            lane(l, q[l + 1] - q[l]);
        }
    }
    for p in t[done..].windows(2) {
        lane(0, p[1] - p[0]);
    }
    out.sum = (s1[0] + s1[1]) + (s1[2] + s1[3]);
    out.sum_sq = (s2[0] + s2[1]) + (s2[2] + s2[3]);
    out.min = lo.iter().copied().fold(f64::INFINITY, f64::min);
    out.max = hi.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    out.backward = back;
    // The stamps again, from the cache: an OR over them runs on vectors.
    let bad = t.iter().fold(0u64, |bad, v| {
        bad | u64::from(v.to_bits() & EXPONENT == EXPONENT)
    });
    if bad != 0 {
        out.first_nonfinite = t.iter().position(|v| !v.is_finite()).map(|i| i + offset);
    }
    if back > 0 {
        out.first_backward = t
            .windows(2)
            .position(|p| p[1] - p[0] < 0.0)
            .map(|i| i + offset);
    }
    out
}

/// True when every value of every column is finite (no NaN, no infinity),
/// on all cores.
#[must_use]
pub fn all_finite(columns: &[&[f64]]) -> bool {
    columns
        .par_iter()
        .flat_map(|c| c.par_chunks(CHUNK))
        .all(|c| {
            // A NaN or an infinity has every exponent bit set; an OR over
            // the chunk (no early exit) lets the loop run on vectors.
            c.iter().fold(0u64, |bad, v| {
                bad | u64::from(v.to_bits() & EXPONENT == EXPONENT)
            }) == 0
        })
}

#[cfg(test)]
mod tests {
    use super::{all_finite, steps};

    #[test]
    fn steps_of_a_clock_with_faults_where_they_are() {
        let mut t: Vec<f64> = (0..200_000).map(|i| f64::from(i) * 0.01).collect();
        let s = steps(&t);
        assert_eq!((s.steps, s.backward, s.first_backward), (199_999, 0, None));
        // Against the steps made one by one.
        let dt: Vec<f64> = t.windows(2).map(|p| p[1] - p[0]).collect();
        let lo = dt.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = dt.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        assert_eq!((s.min, s.max), (lo, hi));
        let mean = dt.iter().sum::<f64>() / dt.len() as f64;
        let var = dt.iter().map(|d| (d - mean) * (d - mean)).sum::<f64>() / dt.len() as f64;
        assert!((s.std() - var.sqrt()).abs() <= 1e-3 * var.sqrt() + 1e-18);
        t[70_000] -= 0.02; // two steps change: -0.01 into it, 0.03 out of it
        t[150_001] = t[150_000];
        t[190_000] = f64::NAN;
        let s = steps(&t);
        assert_eq!(s.first_nonfinite, Some(190_000));
        t[190_000] = 1900.0;
        let s = steps(&t);
        assert_eq!((s.backward, s.first_backward), (1, Some(69_999)));
        assert_eq!(s.min, t[70_000] - t[69_999]);
        assert!((s.max - 0.03).abs() < 1e-9);
    }

    #[test]
    fn jitter_is_the_standard_deviation_of_the_steps() {
        // Steps alternating 0.12 and 0.08 s: mean 0.1, std exactly 0.02 (to rounding).
        let t: Vec<f64> = (0..100_001)
            .map(|i| f64::from(i) * 0.1 + if i % 2 == 1 { 0.02 } else { 0.0 })
            .collect();
        let s = steps(&t);
        assert!((s.std() - 0.02).abs() < 1e-12, "{}", s.std());
    }

    #[test]
    fn short_columns() {
        assert_eq!(steps(&[]).steps, 0);
        let s = steps(&[f64::INFINITY]);
        assert_eq!((s.steps, s.first_nonfinite, s.std()), (0, Some(0), 0.0));
    }

    #[test]
    fn finite_tables() {
        let a = vec![1.0; 300_000];
        let mut b = vec![-2.5e300; 300_000];
        assert!(all_finite(&[&a, &b]));
        b[299_999] = f64::NEG_INFINITY;
        assert!(!all_finite(&[&a, &b]));
        b[299_999] = f64::NAN;
        assert!(!all_finite(&[&a, &b]));
        assert!(all_finite(&[]));
    }
}
