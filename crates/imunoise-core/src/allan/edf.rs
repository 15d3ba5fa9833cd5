//! Equivalent degrees of freedom (EDF) of the Allan-family estimators.
//!
//! An estimated variance `s^2` of a power-law noise is distributed
//! approximately as `sigma^2 chi^2_edf / edf`, so `edf` sets the width of
//! the confidence interval `[s^2 edf / chi^2_{1-p/2}, s^2 edf / chi^2_{p/2}]`
//! (SP 1065 eq. 45).
//!
//! [`greenhall`] follows C. Greenhall and W. Riley, "Uncertainty of
//! stability variances based on finite differences", 35th PTTI (2003): the
//! estimator is written as a filter of the phase with difference order `d`,
//! filter factor `F` (`m` unmodified, 1 modified) and stride factor `S`
//! (1 non-overlapped, `m` overlapped). The EDF is
//! `1/edf = BasicSum(J, M, S, F) / (M sz(0)^2)` (their eq. 13), with the
//! autocovariance `sz` of the filtered noise built from the generalised
//! structure function `sw(t)` of the power law (eqs. 7 to 10); when the sum
//! would be long (`J > 100`) the paper's large-`M` approximations and its
//! fitted constants (Tables 1 to 3) take over.
//!
//! [`total`] is the empirical fit of SP 1065 Table 7 for the total
//! variance.

/// Greenhall & Riley (2003) Table 1: `(a0, a1)` for modified variances,
/// rows alpha = 2 .. -4, columns d = 1 .. 3 (`None` where alpha + 2d <= 1).
const TABLE1: [[Option<(f64, f64)>; 3]; 7] = [
    [
        Some((2.0 / 3.0, 1.0 / 3.0)),
        Some((7.0 / 9.0, 1.0 / 2.0)),
        Some((22.0 / 25.0, 2.0 / 3.0)),
    ],
    [
        Some((0.840, 0.345)),
        Some((0.997, 0.616)),
        Some((1.141, 0.843)),
    ],
    [
        Some((1.079, 0.368)),
        Some((1.033, 0.607)),
        Some((1.184, 0.848)),
    ],
    [None, Some((1.048, 0.534)), Some((1.180, 0.816))],
    [None, Some((1.302, 0.535)), Some((1.175, 0.777))],
    [None, None, Some((1.194, 0.703))],
    [None, None, Some((1.489, 0.702))],
];

/// Greenhall & Riley (2003) Table 2: `(a0, a1)` for unmodified variances.
const TABLE2: [[Option<(f64, f64)>; 3]; 7] = [
    [
        Some((3.0 / 2.0, 1.0 / 2.0)),
        Some((35.0 / 18.0, 1.0)),
        Some((231.0 / 100.0, 3.0 / 2.0)),
    ],
    [
        Some((78.6, 25.2)),
        Some((790.0, 410.0)),
        Some((9950.0, 6520.0)),
    ],
    [
        Some((2.0 / 3.0, 1.0 / 6.0)),
        Some((2.0 / 3.0, 1.0 / 3.0)),
        Some((7.0 / 9.0, 1.0 / 2.0)),
    ],
    [None, Some((0.852, 0.375)), Some((0.997, 0.617))],
    [None, Some((1.079, 0.368)), Some((1.033, 0.607))],
    [None, None, Some((1.053, 0.553))],
    [None, None, Some((1.302, 0.535))],
];

/// Greenhall & Riley (2003) Table 3: `(b0, b1)` for flicker phase noise
/// (alpha = 1), unmodified variances, d = 1 .. 3.
const TABLE3: [(f64, f64); 3] = [(6.0, 4.0), (15.23, 12.0), (47.8, 40.0)];

/// Length beyond which the basic sum gives way to the approximations.
const J_MAX: f64 = 100.0;

fn table(t: &[[Option<(f64, f64)>; 3]; 7], alpha: i32, d: u32) -> (f64, f64) {
    t[(2 - alpha) as usize][(d - 1) as usize]
        .expect("alpha + 2d > 1 is checked before the tables are read")
}

/// Generalised structure function of the power law `f^alpha` (eq. 7).
fn sw(t: f64, alpha: i32) -> f64 {
    let a = t.abs();
    let tlog = |p: i32| if a == 0.0 { 0.0 } else { t.powi(p) * a.ln() };
    match alpha {
        2 => -a,
        1 => tlog(2),
        0 => a.powi(3),
        -1 => -tlog(4),
        -2 => -a.powi(5),
        -3 => tlog(6),
        _ => a.powi(7),
    }
}

/// The filter factor `F`: finite, or infinite (the limit `F -> inf`).
#[derive(Debug, Clone, Copy)]
enum Filter {
    Finite(f64),
    Infinite,
}

/// Structure function after the averaging filter (eq. 8).
fn sx(t: f64, f: Filter, alpha: i32) -> f64 {
    match f {
        Filter::Infinite => sw(t, alpha + 2),
        Filter::Finite(f) => {
            f * f * (2.0 * sw(t, alpha) - sw(t - 1.0 / f, alpha) - sw(t + 1.0 / f, alpha))
        }
    }
}

/// Autocovariance of the `d`-th difference of the filtered phase (eq. 9):
/// binomial weights of order `2d` applied to `sx`.
fn sz(t: f64, f: Filter, alpha: i32, d: u32) -> f64 {
    let w: &[f64] = match d {
        1 => &[2.0, -1.0],
        2 => &[6.0, -4.0, 1.0],
        _ => &[20.0, -15.0, 6.0, -1.0],
    };
    let mut s = w[0] * sx(t, f, alpha);
    for (k, wk) in w.iter().enumerate().skip(1) {
        let k = k as f64;
        s += wk * (sx(t - k, f, alpha) + sx(t + k, f, alpha));
    }
    s
}

/// The basic sum (eq. 10).
fn basic_sum(j: f64, big_m: f64, s: f64, f: Filter, alpha: i32, d: u32) -> f64 {
    let mut total = sz(0.0, f, alpha, d).powi(2);
    total += (1.0 - j / big_m) * sz(j / s, f, alpha, d).powi(2);
    let mut k = 1.0;
    while k < j {
        total += 2.0 * (1.0 - k / big_m) * sz(k / s, f, alpha, d).powi(2);
        k += 1.0;
    }
    total
}

/// `1/edf` from the basic sum (eq. 13).
fn inverse_edf(j: f64, big_m: f64, s: f64, f: Filter, alpha: i32, d: u32) -> f64 {
    basic_sum(j, big_m, s, f, alpha, d) / (sz(0.0, f, alpha, d).powi(2) * big_m)
}

/// Greenhall EDF for a difference-variance estimator.
///
/// * `alpha`: noise exponent of the rate, 2 (white phase) .. -4; the
///   estimator must converge for it, `alpha + 2d > 1`.
/// * `d`: difference order (2 Allan, 3 Hadamard).
/// * `m`: averaging factor; `n_phase`: number of phase points.
/// * `overlapping`, `modified`: the estimator's stride and filter.
///
/// Returns `None` when `alpha` is out of range for `d` or the record is too
/// short for any term.
///
/// ```
/// use imunoise_core::allan::edf::greenhall;
/// // PHASE.DAT, overlapping ADEV at m = 1 and white FM: 782.0 (Stable32).
/// let edf = greenhall(0, 2, 1, 1001, true, false).unwrap();
/// assert!((edf - 782.0).abs() < 0.5);
/// ```
#[must_use]
pub fn greenhall(
    alpha: i32,
    d: u32,
    m: usize,
    n_phase: usize,
    overlapping: bool,
    modified: bool,
) -> Option<f64> {
    if !(1..=3).contains(&d) || alpha > 2 || alpha + 2 * d as i32 <= 1 || m == 0 {
        return None;
    }
    let mf = m as f64;
    let df = f64::from(d);
    let f = if modified { 1.0 } else { mf };
    let s = if overlapping { mf } else { 1.0 };
    let l = mf / f + mf * df;
    let n = n_phase as f64;
    if n < l {
        return None;
    }
    let big_m = 1.0 + (s * (n - l) / mf).floor();
    let j = big_m.min((df + 1.0) * s);
    let r = big_m / s;
    let inv = if modified {
        if j <= J_MAX {
            inverse_edf(j, big_m, s, Filter::Finite(1.0), alpha, d)
        } else if r > df + 1.0 {
            let (a0, a1) = table(&TABLE1, alpha, d);
            (a0 - a1 / r) / r
        } else {
            let mp = J_MAX / r;
            inverse_edf(J_MAX, J_MAX, mp, Filter::Finite(1.0), alpha, d)
        }
    } else if alpha <= 0 {
        if j <= J_MAX {
            let filt = if mf * (df + 1.0) <= J_MAX {
                Filter::Finite(mf)
            } else {
                Filter::Infinite
            };
            inverse_edf(j, big_m, s, filt, alpha, d)
        } else if r > df + 1.0 {
            let (a0, a1) = table(&TABLE2, alpha, d);
            (a0 - a1 / r) / r
        } else {
            let mp = J_MAX / r;
            inverse_edf(J_MAX, J_MAX, mp, Filter::Infinite, alpha, d)
        }
    } else if alpha == 1 {
        let (b0, b1) = TABLE3[(d - 1) as usize];
        let norm = (b0 + b1 * mf.ln()).powi(2);
        if j <= J_MAX {
            inverse_edf(j, big_m, s, Filter::Finite(mf), alpha, d)
        } else if r > df + 1.0 {
            let (a0, a1) = table(&TABLE2, alpha, d);
            (a0 - a1 / r) / (norm * r)
        } else {
            let mp = J_MAX / r;
            basic_sum(J_MAX, J_MAX, mp, Filter::Finite(mp), alpha, d) / (norm * J_MAX)
        }
    } else if r.ceil() > df {
        // alpha = 2, unmodified: closed form (binomial ratio).
        let a0 = binomial(4 * d, 2 * d) / binomial(2 * d, d).powi(2);
        let a1 = df / 2.0;
        (a0 - a1 / r) / big_m
    } else {
        // Very few terms: the exact basic sum.
        inverse_edf(j, big_m, s, Filter::Finite(mf), alpha, d)
    };
    let edf = 1.0 / inv;
    (edf.is_finite() && edf > 0.0).then_some(edf)
}

fn binomial(n: u32, k: u32) -> f64 {
    (0..k).fold(1.0, |acc, i| acc * f64::from(n - i) / f64::from(i + 1))
}

/// EDF of the total variance (SP 1065 Table 7): `b N/m - c` for white,
/// flicker and random-walk rate noise. For the phase noises, which the
/// table does not cover, the overlapping Allan EDF is returned: the total
/// estimator has at least as many degrees of freedom, so the interval is
/// conservative.
#[must_use]
pub fn total(alpha: i32, m: usize, n_phase: usize) -> Option<f64> {
    let (b, c) = match alpha {
        0 => (1.50, 0.0),
        -1 => (1.17, 0.22),
        -2 => (0.93, 0.36),
        _ => return greenhall(alpha, 2, m, n_phase, true, false),
    };
    let edf = b * n_phase as f64 / m as f64 - c;
    (edf > 0.0).then_some(edf)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// EDF column of Stable32 1.60's OADEV octave run on PHASE.DAT
    /// (N = 1001, alpha = 0), as tabulated in VECTORS.md section 3.
    #[test]
    fn phase_dat_oadev_edf() {
        let want = [
            (1, 782.0),
            (2, 540.7),
            (4, 306.1),
            (8, 166.0),
            (16, 86.4),
            (32, 43.4),
            (64, 21.2),
            (128, 9.55),
        ];
        for (m, e) in want {
            let got = greenhall(0, 2, m, 1001, true, false).unwrap();
            assert!((got - e).abs() / e < 2e-3, "m={m}: {got} vs {e}");
        }
    }

    #[test]
    fn rejects_non_convergent_noise() {
        assert!(greenhall(-3, 2, 4, 1000, true, false).is_none());
        assert!(greenhall(-3, 3, 4, 1000, true, false).is_some());
        assert!(greenhall(3, 2, 4, 1000, true, false).is_none());
    }

    #[test]
    fn binomial_small() {
        assert_eq!(binomial(8, 4), 70.0);
        assert_eq!(binomial(4, 2), 6.0);
    }
}
