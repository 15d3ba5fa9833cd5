//! `ln Gamma(a)` and the regularized incomplete gamma functions.
//!
//! ```text
//! P(a, x) = (1 / Gamma(a)) int_0^x t^(a-1) e^-t dt,   Q(a, x) = 1 - P(a, x)
//! ```
//!
//! Both are `D(a, x)` times a sum, with the prefactor
//! `D(a, x) = x^a e^-x / Gamma(a + 1)`:
//!
//! * for `x < a + 1`, the power series (DLMF 8.7.1)
//!   `P = D (1 + x / (a + 1) + x^2 / ((a + 1)(a + 2)) + ...)`, whose terms
//!   fall once `n > x - a`;
//! * otherwise Legendre's continued fraction (DLMF 8.9.2)
//!   `Q = a D / x * 1 / (1 + (1 - a) / x / (1 + 1 / x / (1 + ...)))`, in the
//!   even form `x^a e^-x / Gamma(a) / (x + 1 - a - 1 (1 - a) / (x + 3 - a - ...))`,
//!   evaluated forwards by the modified Lentz method.
//!
//! The other function is one minus the first, which keeps its relative
//! accuracy because the first is then below about 0.6.
//!
//! At large `a` the prefactor is written with Stirling's series (DLMF
//! 5.11.1) as `D = exp(-a phi(x / a - 1) - S(a)) / sqrt(2 pi a)`, where
//! `phi(t) = t - ln(1 + t)` is summed from its own series near `t = 0`, so
//! that no huge logarithms cancel: `P(5e5, x)` keeps 14 digits.
//!
//! ```
//! use imunoise_core::special::gamma;
//!
//! // Gamma(1/2) = sqrt(pi); P(1, x) = 1 - e^-x.
//! assert!((gamma::ln_gamma(0.5) - 0.5 * std::f64::consts::PI.ln()).abs() < 4e-15);
//! assert!((gamma::p(1.0, 2.0) - (1.0 - (-2.0f64).exp())).abs() < 4e-15);
//! ```

/// `ln sqrt(2 pi)`.
const LN_SQRT_2PI: f64 = 0.918_938_533_204_672_8;
/// Where Stirling's series is used directly (its eighth term is then
/// below 1e-16 of the result).
const STIRLING_FROM: f64 = 10.0;
/// Relative size of the last term kept by the series and the fraction.
const EPS: f64 = 1e-17;
/// The most terms of the series or the fraction: enough for `a` up to
/// about 1e9 (both need a few times `sqrt(a)` terms near `x = a`).
const MAX_TERMS: usize = 1_000_000;

/// `B_2k / (2k (2k - 1))` for k = 1..8 (the Bernoulli numbers 1/6,
/// -1/30, 1/42, -1/30, 5/66, -691/2730, 7/6, -3617/510).
const STIRLING: [f64; 8] = [
    1.0 / 12.0,
    -1.0 / 360.0,
    1.0 / 1260.0,
    -1.0 / 1680.0,
    1.0 / 1188.0,
    -691.0 / 360_360.0,
    1.0 / 156.0,
    -3617.0 / 122_400.0,
];

/// Stirling's correction `S(a) = ln Gamma(a) - ((a - 1/2) ln a - a + ln sqrt(2 pi))`
/// for `a >= 10`: `sum_k B_2k / (2k (2k - 1) a^(2k - 1))`.
fn stirling(a: f64) -> f64 {
    let r = 1.0 / a;
    let r2 = r * r;
    r * STIRLING.iter().rev().fold(0.0, |acc, c| acc * r2 + c)
}

/// `ln Gamma(a)` for `a > 0` (NaN otherwise), to about 1e-15 absolute.
///
/// Stirling's series at `a >= 10`; below, the recurrence
/// `Gamma(a) = Gamma(a + k) / (a (a + 1) ... (a + k - 1))` lifts `a` there.
#[must_use]
pub fn ln_gamma(a: f64) -> f64 {
    if a.is_nan() || a <= 0.0 {
        return f64::NAN;
    }
    if a.is_infinite() {
        return f64::INFINITY;
    }
    let mut z = a;
    let mut prod = 1.0;
    while z < STIRLING_FROM {
        prod *= z;
        z += 1.0;
    }
    (z - 0.5) * z.ln() - z + LN_SQRT_2PI + stirling(z) - prod.ln()
}

/// `phi(t) = t - ln(1 + t)` for `t > -1`, without cancellation near 0.
///
/// With `r = t / (2 + t)`, `ln(1 + t) = 2 atanh(r)` and `t - 2r = r t`, so
/// `phi = r t - 2 (r^3 / 3 + r^5 / 5 + ...)`, summed while `|t| < 1/2`.
#[must_use]
pub fn phi(t: f64) -> f64 {
    if t.abs() >= 0.5 {
        return t - t.ln_1p();
    }
    let r = t / (2.0 + t);
    let r2 = r * r;
    let mut power = r * r2;
    let mut tail = 0.0;
    let mut k = 3.0;
    loop {
        let term = power / k;
        tail += term;
        if term.abs() <= 1e-17 * tail.abs() {
            break;
        }
        power *= r2;
        k += 2.0;
    }
    r * t - 2.0 * tail
}

/// `ln(x^a e^-x / Gamma(a + 1))` for `a > 0`, `x > 0`.
#[must_use]
pub fn ln_prefactor(a: f64, x: f64) -> f64 {
    if a >= STIRLING_FROM {
        // Gamma(a + 1) = sqrt(2 pi a) a^a e^-a e^S(a).
        -a * phi((x - a) / a) - stirling(a) - LN_SQRT_2PI - 0.5 * a.ln()
    } else {
        a * x.ln() - x - ln_gamma(a + 1.0)
    }
}

/// The regularized incomplete gamma functions at one point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Incomplete {
    /// `P(a, x)`.
    pub p: f64,
    /// `Q(a, x) = 1 - P(a, x)`.
    pub q: f64,
    /// The density of `P` in `x`: `x^(a-1) e^-x / Gamma(a)`.
    pub density: f64,
}

/// `P(a, x)`, `Q(a, x)` and `dP/dx` for `a > 0`, `x >= 0` (NaNs outside).
#[must_use]
pub fn incomplete(a: f64, x: f64) -> Incomplete {
    let nan = Incomplete {
        p: f64::NAN,
        q: f64::NAN,
        density: f64::NAN,
    };
    if !(a > 0.0 && a.is_finite()) || x.is_nan() || x < 0.0 {
        return nan;
    }
    if x == 0.0 {
        // x^(a-1) at x = 0: infinite below a = 1, zero above, 1 at a = 1.
        let density = match a.partial_cmp(&1.0) {
            Some(std::cmp::Ordering::Less) => f64::INFINITY,
            Some(std::cmp::Ordering::Equal) => 1.0,
            _ => 0.0,
        };
        return Incomplete {
            p: 0.0,
            q: 1.0,
            density,
        };
    }
    if x.is_infinite() {
        return Incomplete {
            p: 1.0,
            q: 0.0,
            density: 0.0,
        };
    }
    let d = ln_prefactor(a, x).exp();
    let density = d * a / x;
    if x < a + 1.0 {
        let p = d * series(a, x);
        Incomplete {
            p,
            q: 1.0 - p,
            density,
        }
    } else {
        let q = density * x * fraction(a, x);
        Incomplete {
            p: 1.0 - q,
            q,
            density,
        }
    }
}

/// `P(a, x)`.
#[must_use]
pub fn p(a: f64, x: f64) -> f64 {
    incomplete(a, x).p
}

/// `Q(a, x) = 1 - P(a, x)`.
#[must_use]
pub fn q(a: f64, x: f64) -> f64 {
    incomplete(a, x).q
}

/// `1 + x / (a + 1) + x^2 / ((a + 1)(a + 2)) + ...` (for `x < a + 1`).
fn series(a: f64, x: f64) -> f64 {
    let mut term = 1.0;
    let mut sum = 1.0;
    let mut n = a;
    for _ in 0..MAX_TERMS {
        n += 1.0;
        term *= x / n;
        sum += term;
        if term <= EPS * sum {
            break;
        }
    }
    sum
}

/// `1 / (x + 1 - a - 1 (1 - a) / (x + 3 - a - 2 (2 - a) / (x + 5 - a - ...)))`
/// by the modified Lentz method (for `x >= a + 1`, where every partial
/// denominator is positive).
fn fraction(a: f64, x: f64) -> f64 {
    const TINY: f64 = 1e-300;
    let mut b = x + 1.0 - a;
    let mut c = 1.0 / TINY;
    let mut d = 1.0 / b;
    let mut h = d;
    for i in 1..MAX_TERMS {
        let i = i as f64;
        let an = -i * (i - a);
        b += 2.0;
        d = an * d + b;
        if d.abs() < TINY {
            d = TINY;
        }
        c = b + an / c;
        if c.abs() < TINY {
            c = TINY;
        }
        d = 1.0 / d;
        let step = d * c;
        h *= step;
        if (step - 1.0).abs() <= EPS {
            break;
        }
    }
    h
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// `got` within `rtol` of `want`, relatively.
    pub(crate) fn close(got: f64, want: f64, rtol: f64) {
        assert!(
            (got - want).abs() <= rtol * want.abs(),
            "{got} vs {want}: {:.2e}",
            (got / want - 1.0).abs()
        );
    }

    #[test]
    fn ln_gamma_of_integers_and_halves() {
        // ln (n - 1)! and Gamma(n + 1/2) = (2n)! sqrt(pi) / (4^n n!).
        let mut fact = 1.0f64;
        for n in 1..=40 {
            let want = fact.ln();
            assert!((ln_gamma(f64::from(n)) - want).abs() <= 4e-15 * want.max(1.0));
            fact *= f64::from(n);
        }
        let sqrt_pi = std::f64::consts::PI.sqrt();
        let mut g = sqrt_pi; // Gamma(1/2)
        for n in 0..30 {
            let a = f64::from(n) + 0.5;
            assert!((ln_gamma(a) - g.ln()).abs() <= 4e-15 * g.ln().abs().max(1.0));
            g *= a;
        }
        // Large a: the recurrence ln Gamma(a + 1) = ln Gamma(a) + ln a.
        for a in [12.3, 1e3, 7.7e5, 1e9] {
            close(ln_gamma(a + 1.0), ln_gamma(a) + f64::ln(a), 1e-15);
        }
        assert!(ln_gamma(0.0).is_nan() && ln_gamma(-1.0).is_nan());
    }

    #[test]
    fn phi_agrees_with_its_definition() {
        // Where the definition itself loses no digits.
        for t in [-0.9, -0.49, -0.3, 0.3, 0.499, 0.5, 3.0] {
            close(phi(t), t - f64::ln_1p(t), 1e-15);
        }
        // Near zero: t^2/2 - t^3/3 + t^4/4 - t^5/5 + ... (t^6 / 6 < 1e-17 of it).
        for t in [1e-4f64, -1e-3] {
            let series: f64 = (2..=6).map(|k| (-t).powi(k) / f64::from(k)).sum();
            close(phi(t), series, 1e-15);
        }
    }

    #[test]
    fn exponential_and_erf_cases() {
        // a = 1: P = 1 - e^-x on both sides of x = a + 1.
        // The function got as one minus the other carries the other's
        // absolute error: its relative error grows by their ratio.
        for x in [1e-8, 0.3, 1.9, 2.0, 7.5, 40.0] {
            let r = incomplete(1.0, x);
            let (p, q) = (-(-x).exp_m1(), (-x).exp());
            close(r.q, q, 4e-15 * (p / q).max(1.0));
            close(r.p, p, 4e-15 * (q / p).max(1.0));
            close(r.density, (-x).exp(), 4e-15);
        }
        // a = 2: Q = (1 + x) e^-x.
        for x in [0.5, 2.9, 3.1, 30.0] {
            let r = incomplete(2.0, x);
            let want = (1.0 + x) * (-x).exp();
            close(r.q, want, 4e-15 * (r.p / want).max(1.0));
        }
        // Integer a: Q(n, x) = e^-x sum_{k<n} x^k / k! (Poisson).
        for (n, x) in [(20u32, 15.0f64), (20, 25.0), (50, 49.0), (50, 52.0)] {
            let mut term = 1.0;
            let mut sum = 1.0;
            for k in 1..n {
                term *= x / f64::from(k);
                sum += term;
            }
            close(q(f64::from(n), x), sum * (-x).exp(), 2e-14);
        }
    }

    #[test]
    fn recurrence_in_a() {
        // P(a + 1, x) = P(a, x) - x^a e^-x / Gamma(a + 1), at large a too.
        for (a, x) in [(0.3, 0.2), (3.5, 4.0), (40.0, 38.0), (5e5, 5e5 - 700.0)] {
            let lhs = p(a + 1.0, x);
            let rhs = p(a, x) - ln_prefactor(a, x).exp();
            close(lhs, rhs, 1e-12);
        }
    }

    #[test]
    fn edges() {
        assert_eq!(incomplete(2.0, 0.0).p, 0.0);
        assert_eq!(incomplete(2.0, f64::INFINITY).q, 0.0);
        assert!(incomplete(0.0, 1.0).p.is_nan());
        assert!(incomplete(1.0, -1.0).p.is_nan());
    }
}
