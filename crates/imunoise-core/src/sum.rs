//! Compensated (Neumaier) summation.
//!
//! Integrating a rate log into an angle adds up millions of samples; a plain
//! running sum loses about `log10(n)` digits, and far more when the rate has a
//! large offset. [`Neumaier`] keeps a second word with the rounding error of
//! every addition, so the sum is as good as if it were done in about twice
//! the precision.

/// A running sum with Neumaier's compensation term.
///
/// ```
/// use imunoise_core::sum::Neumaier;
/// let mut s = Neumaier::default();
/// for v in [1e16, 1.0, -1e16] { s.add(v); }
/// assert_eq!(s.value(), 1.0); // a plain sum gives 0.0
/// ```
#[derive(Debug, Clone, Copy, Default)]
pub struct Neumaier {
    sum: f64,
    comp: f64,
}

impl Neumaier {
    /// Adds `v` to the sum.
    #[inline]
    pub fn add(&mut self, v: f64) {
        let t = self.sum + v;
        if self.sum.abs() >= v.abs() {
            self.comp += (self.sum - t) + v;
        } else {
            self.comp += (v - t) + self.sum;
        }
        self.sum = t;
    }

    /// The compensated value of the sum.
    #[inline]
    #[must_use]
    pub fn value(&self) -> f64 {
        self.sum + self.comp
    }
}

/// Compensated sum of a sequence.
#[must_use]
pub fn sum<I: IntoIterator<Item = f64>>(values: I) -> f64 {
    let mut s = Neumaier::default();
    for v in values {
        s.add(v);
    }
    s.value()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_what_a_plain_sum_loses() {
        // 1e6 copies of 0.1 on top of 1e12: the exact answer is 1e12 + 1e5.
        let mut s = Neumaier::default();
        s.add(1e12);
        for _ in 0..1_000_000 {
            s.add(0.1);
        }
        assert!((s.value() - (1e12 + 1e5)).abs() < 1e-3);
    }

    #[test]
    fn sum_of_cancelling_terms() {
        assert_eq!(sum([1e16, 1.0, -1e16]), 1.0);
    }
}
