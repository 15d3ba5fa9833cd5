//! Flicker (1/f) rate noise: the bias-instability process.
//!
//! The target is the power spectral density `S(f) = B^2 / (2 pi f)` for
//! `f_lo <= f <= f_hi` (IEEE Std 952, annex C, whose densities are
//! two-sided: the one-sided density is `B^2 / (pi f)`),
//! whose Allan deviation is flat at `sqrt(2 ln 2 / pi) B = 0.6643 B` for
//! `1/(2 pi f_hi) << tau << 1/(2 pi f_lo)`.
//!
//! It is built as a sum of first-order Gauss-Markov (AR(1)) processes with
//! corner frequencies spaced evenly in `ln f`, `POLES_PER_DECADE` a decade,
//! from `f_lo` to `f_hi`. A Gauss-Markov process of variance `s^2` and
//! corner `f_c` has the one-sided `f S(f) = (2 s^2 / pi) (f/f_c) / (1 +
//! (f/f_c)^2)`, whose integral over `ln f` is `s^2`; with spacing `d =
//! ln(10) / POLES_PER_DECADE` the sum approximates `f S(f) = s^2 / d`, so
//! each pole gets `s^2 = B^2 d / pi`. Four poles a decade keep the ripple of the
//! Allan deviation under one percent. One update per pole per sample:
//! memory is the pole count, whatever the length.

use rand_xoshiro::Xoshiro256PlusPlus;

use crate::Error;

/// Corner frequencies a decade.
pub const POLES_PER_DECADE: f64 = 4.0;

/// The running state of a flicker generator.
#[derive(Debug, Clone)]
pub struct Flicker {
    phi: Vec<f64>,
    drive: Vec<f64>,
    state: Vec<f64>,
    sd: Vec<f64>,
}

impl Flicker {
    /// A generator of bias instability `b` (rate unit) over `(f_lo, f_hi)`
    /// Hz at sample rate `fs`.
    pub fn new(b: f64, band: (f64, f64), fs: f64) -> Result<Flicker, Error> {
        let (lo, hi) = band;
        if !(lo > 0.0 && hi > lo && hi <= fs / 2.0) {
            return Err(Error::InvalidParameter(format!(
                "flicker band ({lo} Hz, {hi} Hz) must satisfy 0 < f_lo < f_hi <= rate/2 = {} Hz",
                fs / 2.0
            )));
        }
        let d = std::f64::consts::LN_10 / POLES_PER_DECADE;
        let count = ((hi / lo).ln() / d).ceil().max(1.0) as usize + 1;
        let step = (hi / lo).ln() / (count - 1).max(1) as f64;
        let s2 = b * b * step / std::f64::consts::PI;
        let dt = 1.0 / fs;
        let mut f = Flicker {
            phi: Vec::with_capacity(count),
            drive: Vec::with_capacity(count),
            state: vec![0.0; count],
            sd: Vec::with_capacity(count),
        };
        for k in 0..count {
            let fc = lo * (step * k as f64).exp();
            let phi = (-2.0 * std::f64::consts::PI * fc * dt).exp();
            f.phi.push(phi);
            f.drive.push((s2 * (1.0 - phi * phi)).sqrt());
            f.sd.push(s2.sqrt());
        }
        Ok(f)
    }

    /// Starts every pole from its stationary distribution.
    pub fn warm_up(&mut self, g: &mut Xoshiro256PlusPlus) {
        for (x, s) in self.state.iter_mut().zip(&self.sd) {
            *x = s * super::gauss(g);
        }
    }

    /// The next sample.
    #[inline]
    pub fn next(&mut self, g: &mut Xoshiro256PlusPlus) -> f64 {
        let mut total = 0.0;
        for ((x, phi), drive) in self.state.iter_mut().zip(&self.phi).zip(&self.drive) {
            total += *x;
            *x = phi * *x + drive * super::gauss(g);
        }
        total
    }
}
