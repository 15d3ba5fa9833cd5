//! Seeded synthetic inertial-sensor errors with known truth.
//!
//! A [`Spec`] lists the IEEE Std 952 terms of one channel; [`generate`]
//! returns the rate samples, the sum of independent processes:
//!
//! | term | process | Allan deviation |
//! |---|---|---|
//! | `white` N | white rate, per-sample std `N sqrt(fs)` | `N / sqrt(tau)` |
//! | `flicker` B | 1/f rate over a band, sum of first-order Gauss-Markov processes ([`flicker`]) | `sqrt(2 ln 2 / pi) B = 0.6643 B` on the band |
//! | `random_walk` K | random walk of the rate, step std `K / sqrt(fs)` | `K sqrt(tau / 3)` |
//! | `quantization` Q | white angle noise of std Q, differenced | `sqrt(3) Q / tau` |
//! | `ramp` R | `R t` | `R tau / sqrt(2)` |
//! | `ar` | AR(p) with driving std `ar_sigma` | |
//! | `gauss_markov` | first-order, std `sigma`, correlation time `tau_c` | |
//!
//! Units: whatever rate unit `u` the caller uses (rad/s, deg/s, m/s^2): N
//! in `u sqrt(s)`, B in `u`, K in `u / sqrt(s)`, Q in `u s`, R in `u / s`.
//!
//! Randomness: Xoshiro256++ seeded from `seed`, one independent stream
//! (2^128 steps apart) per channel and per term, so the same seed gives the
//! same numbers on every run and thread count, and adding a term leaves
//! the others' samples as they were.

pub mod flicker;

use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;
use rand_xoshiro::Xoshiro256PlusPlus;
use rayon::prelude::*;

use crate::Error;

/// The noise terms of one simulated channel (see the module table).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Spec {
    /// Sample rate, Hz.
    pub rate: f64,
    /// Number of samples.
    pub samples: usize,
    /// Constant offset, `u`.
    pub bias: f64,
    /// Angle (velocity) random walk N, `u sqrt(s)`.
    pub white: f64,
    /// Bias instability B, `u`.
    pub flicker: f64,
    /// Band `(f_lo, f_hi)` in Hz over which the (two-sided) flicker PSD is `B^2/(2 pi f)`;
    /// `None`: from `0.1 / duration` to `rate / 4`.
    pub flicker_band: Option<(f64, f64)>,
    /// Rate random walk K, `u / sqrt(s)`.
    pub random_walk: f64,
    /// Angle quantization Q, `u s`.
    pub quantization: f64,
    /// Rate ramp R, `u / s`.
    pub ramp: f64,
    /// AR coefficients `phi_1 .. phi_p` (empty: none).
    pub ar: Vec<f64>,
    /// Standard deviation of the AR driving noise, `u`.
    pub ar_sigma: f64,
    /// First-order Gauss-Markov `(sigma [u], tau_c [s])`.
    pub gauss_markov: Option<(f64, f64)>,
}

/// Index of each term's random stream within a channel.
#[derive(Clone, Copy)]
enum Stream {
    White = 0,
    Flicker = 1,
    RandomWalk = 2,
    Quantization = 3,
    Ar = 4,
    GaussMarkov = 5,
}
const STREAMS_PER_CHANNEL: u64 = 8;

/// The generator of stream `index` of `seed`: `index` jumps of 2^128.
fn stream(seed: u64, index: u64) -> Xoshiro256PlusPlus {
    let mut g = Xoshiro256PlusPlus::seed_from_u64(seed);
    for _ in 0..index {
        g.jump();
    }
    g
}

fn gauss(g: &mut Xoshiro256PlusPlus) -> f64 {
    g.sample(StandardNormal)
}

fn check(spec: &Spec) -> Result<(), Error> {
    let bad = |what: &str| Err(Error::InvalidParameter(what.to_string()));
    if !(spec.rate.is_finite() && spec.rate > 0.0) {
        return bad("simulation rate must be a positive number of Hz");
    }
    if spec.samples < 2 {
        return bad("a simulation needs at least 2 samples; give a longer duration");
    }
    let terms = [
        ("white (N)", spec.white),
        ("flicker (B)", spec.flicker),
        ("random walk (K)", spec.random_walk),
        ("quantization (Q)", spec.quantization),
        ("AR driving std", spec.ar_sigma),
    ];
    for (name, v) in terms {
        if !(v.is_finite() && v >= 0.0) {
            return Err(Error::InvalidParameter(format!(
                "{name} = {v} must be a finite number >= 0"
            )));
        }
    }
    if !spec.bias.is_finite() || !spec.ramp.is_finite() || spec.ar.iter().any(|c| !c.is_finite()) {
        return bad("bias, rate ramp and AR coefficients must be finite");
    }
    if let Some((s, t)) = spec.gauss_markov {
        if !(s.is_finite() && s >= 0.0 && t.is_finite() && t > 0.0) {
            return bad("Gauss-Markov needs sigma >= 0 and a correlation time > 0 s");
        }
    }
    Ok(())
}

/// One channel of samples, `stream_base` selecting the channel's streams.
fn channel(spec: &Spec, seed: u64, channel_index: u64) -> Result<Vec<f64>, Error> {
    let n = spec.samples;
    let fs = spec.rate;
    let dt = 1.0 / fs;
    let base = channel_index * STREAMS_PER_CHANNEL;
    let sub = |s: Stream| stream(seed, base + s as u64);
    let mut y: Vec<f64> = (0..n)
        .map(|k| spec.bias + spec.ramp * k as f64 * dt)
        .collect();
    if spec.white > 0.0 {
        let s = spec.white * fs.sqrt();
        let mut g = sub(Stream::White);
        for v in &mut y {
            *v += s * gauss(&mut g);
        }
    }
    if spec.flicker > 0.0 {
        let band = spec.flicker_band.unwrap_or((0.1 * fs / n as f64, fs / 4.0));
        let mut f = flicker::Flicker::new(spec.flicker, band, fs)?;
        let mut g = sub(Stream::Flicker);
        f.warm_up(&mut g);
        for v in &mut y {
            *v += f.next(&mut g);
        }
    }
    if spec.random_walk > 0.0 {
        let s = spec.random_walk / fs.sqrt();
        let mut g = sub(Stream::RandomWalk);
        let mut walk = 0.0;
        for v in &mut y {
            walk += s * gauss(&mut g);
            *v += walk;
        }
    }
    if spec.quantization > 0.0 {
        let mut g = sub(Stream::Quantization);
        let mut prev = spec.quantization * gauss(&mut g);
        for v in &mut y {
            let e = spec.quantization * gauss(&mut g);
            *v += (e - prev) * fs;
            prev = e;
        }
    }
    if !spec.ar.is_empty() && spec.ar_sigma > 0.0 {
        let mut g = sub(Stream::Ar);
        let p = spec.ar.len();
        let mut hist = vec![0.0; p];
        let burn = 10_000 + 100 * p;
        for k in 0..burn + n {
            let mut x = spec.ar_sigma * gauss(&mut g);
            for (c, h) in spec.ar.iter().zip(&hist) {
                x += c * h;
            }
            hist.rotate_right(1);
            hist[0] = x;
            if k >= burn {
                y[k - burn] += x;
            }
        }
    }
    if let Some((sigma, tau_c)) = spec.gauss_markov {
        let mut g = sub(Stream::GaussMarkov);
        let phi = (-dt / tau_c).exp();
        let drive = sigma * (1.0 - phi * phi).sqrt();
        let mut x = sigma * gauss(&mut g);
        for v in &mut y {
            *v += x;
            x = phi * x + drive * gauss(&mut g);
        }
    }
    Ok(y)
}

/// `channels` independent channels of the same terms, in parallel.
///
/// ```
/// use imunoise_core::simulate::{generate, Spec};
/// let spec = Spec { rate: 100.0, samples: 1000, white: 0.01, ..Spec::default() };
/// let a = generate(&spec, 7, 2).unwrap();
/// let b = generate(&spec, 7, 2).unwrap();
/// assert_eq!(a, b);            // same seed, same numbers
/// assert_ne!(a[0], a[1]);      // channels are independent streams
/// ```
pub fn generate(spec: &Spec, seed: u64, channels: usize) -> Result<Vec<Vec<f64>>, Error> {
    check(spec)?;
    (0..channels as u64)
        .into_par_iter()
        .map(|c| channel(spec, seed, c))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec() -> Spec {
        Spec {
            rate: 100.0,
            samples: 200_000,
            ..Spec::default()
        }
    }

    fn var(v: &[f64]) -> f64 {
        let m = v.iter().sum::<f64>() / v.len() as f64;
        v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (v.len() - 1) as f64
    }

    #[test]
    fn white_noise_has_its_per_sample_std() {
        let s = Spec {
            white: 0.002,
            ..spec()
        };
        let y = &generate(&s, 1, 1).unwrap()[0];
        let want = (0.002f64 * 10.0).powi(2);
        // Relative sd of a variance estimate on 2e5 samples: sqrt(2/n) = 0.3 %.
        assert!((var(y) / want - 1.0).abs() < 0.015);
    }

    #[test]
    fn terms_do_not_disturb_each_other() {
        let a = Spec {
            white: 0.01,
            ..spec()
        };
        let b = Spec {
            random_walk: 1e-4,
            ..a.clone()
        };
        let ya = &generate(&a, 3, 1).unwrap()[0];
        let yb = &generate(&b, 3, 1).unwrap()[0];
        let rw = &generate(
            &Spec {
                random_walk: 1e-4,
                ..spec()
            },
            3,
            1,
        )
        .unwrap()[0];
        for k in [0, 1000, 199_999] {
            assert!((yb[k] - ya[k] - rw[k]).abs() < 1e-12);
        }
    }

    #[test]
    fn gauss_markov_is_stationary_with_its_variance() {
        let s = Spec {
            gauss_markov: Some((0.5, 0.2)),
            ..spec()
        };
        let y = &generate(&s, 11, 1).unwrap()[0];
        assert!((var(y) / 0.25 - 1.0).abs() < 0.05);
        // lag-1 correlation exp(-dt/tau_c).
        let m = y.iter().sum::<f64>() / y.len() as f64;
        let c1: f64 =
            y.windows(2).map(|w| (w[0] - m) * (w[1] - m)).sum::<f64>() / (y.len() - 1) as f64;
        assert!((c1 / var(y) - (-0.01f64 / 0.2).exp()).abs() < 0.01);
    }

    #[test]
    fn ar1_has_its_coefficient() {
        let s = Spec {
            ar: vec![0.174],
            ar_sigma: 1.0,
            ..spec()
        };
        let y = &generate(&s, 5, 1).unwrap()[0];
        let m = y.iter().sum::<f64>() / y.len() as f64;
        let c1: f64 =
            y.windows(2).map(|w| (w[0] - m) * (w[1] - m)).sum::<f64>() / (y.len() - 1) as f64;
        // sd of r1 ~ 1/sqrt(n) = 0.0022.
        assert!((c1 / var(y) - 0.174).abs() < 0.01);
    }

    #[test]
    fn bad_specs_are_refused() {
        assert!(generate(
            &Spec {
                rate: 0.0,
                ..spec()
            },
            0,
            1
        )
        .is_err());
        assert!(generate(
            &Spec {
                white: -1.0,
                ..spec()
            },
            0,
            1
        )
        .is_err());
        assert!(generate(
            &Spec {
                samples: 1,
                ..spec()
            },
            0,
            1
        )
        .is_err());
        assert!(generate(
            &Spec {
                gauss_markov: Some((1.0, 0.0)),
                ..spec()
            },
            0,
            1
        )
        .is_err());
    }
}
