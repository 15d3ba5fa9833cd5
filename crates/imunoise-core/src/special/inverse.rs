//! The inverse of the regularized incomplete gamma function and the
//! chi-squared quantile.
//!
//! `x` with `P(a, x) = u` (for `u <= 1/2`) or `Q(a, x) = q` (the upper
//! tail, so that `q` keeps its digits near `u = 1`) is found by steps from
//! a start, each step costing one evaluation of [`gamma::incomplete`]:
//!
//! * the start: Wilson and Hilferty's cube-root normal approximation
//!   `x = a (1 - 1/(9a) + z / (3 sqrt(a)))^3` for `a >= 1`; in the lower
//!   tail, where it is poor for small `a`, the inverse of the leading terms
//!   of the power series, `x^a e^-x (1 + x/(a+1) + ...) = u Gamma(a + 1)`;
//!   in the far upper tail of small `a`, the inverse of the leading term of
//!   the asymptotic series, `x^(a-1) e^-x = q Gamma(a)`;
//! * the step: with `P(x0)` and the density `p(x0)` known, the increment
//!   `P(x0 + h) - P(x0) = p(x0) int_0^h exp(psi(s)) ds`, where
//!   `psi(s) = (a - 1) ln(1 + s / x0) - s`, is a polynomial in `h` (degree
//!   [`ORDER`] + 1; `exp(psi)` solves a first-order linear equation, so its
//!   Taylor coefficients follow a three-term recurrence). Halley's method
//!   on that polynomial gives `h` with no further evaluation of `P`. Its
//!   last terms bound the truncation error: when that is below 1e-16 of
//!   `x` the step is the answer, otherwise the step is taken and `P`
//!   evaluated again. A start a few per cent out thus costs one or two
//!   evaluations. A bracket of the root guards every step, with bisection
//!   when a step leaves it.
//!
//! [`chi2_quantiles_sorted`] gives one law's quantiles at many sorted
//! probabilities (a bootstrap's uniforms) without evaluating `P` at
//! most of them: from a root, the next one is a step of the same series
//! (see there).
//!
//! ```
//! use imunoise_core::special::{gamma, inverse};
//!
//! let x = inverse::gamma_p_inv(3.5, 0.01);
//! assert!((gamma::p(3.5, x) / 0.01 - 1.0).abs() < 1e-14);
//! let x = inverse::gamma_q_inv(3.5, 1e-12);
//! assert!((gamma::q(3.5, x) / 1e-12 - 1.0).abs() < 1e-13);
//! ```

use super::gamma;

/// Degree of the Taylor series of `exp(psi)` used by a step.
pub const ORDER: usize = 12;
/// The most evaluations of `P` for one quantile (bisection halves the
/// bracket at least every other one).
const MAX_EVALUATIONS: usize = 300;

/// `x` with `P(a, x) = u`, for `a > 0` and `0 <= u <= 1` (NaN otherwise).
#[must_use]
pub fn gamma_p_inv(a: f64, u: f64) -> f64 {
    solve(a, u, false)
}

/// `x` with `Q(a, x) = q`, for `a > 0` and `0 <= q <= 1` (NaN otherwise).
#[must_use]
pub fn gamma_q_inv(a: f64, q: f64) -> f64 {
    solve(a, q, true)
}

/// The `u`-quantile of the chi-squared law with `df > 0` degrees of freedom:
/// `2 P^{-1}(df / 2, u)`, the upper tail solved through `Q` when `u > 1/2`
/// (`1 - u` is then exact). Same conventions as `scipy.stats.chi2.ppf`: 0
/// at `u = 0`, infinity at `u = 1`, NaN for `u` outside `[0, 1]`, `df <= 0`
/// or NaN.
#[must_use]
pub fn chi2_quantile(u: f64, df: f64) -> f64 {
    2.0 * quantile(0.5 * df, u)
}

/// A normal quantile to about 4.5e-4 (Abramowitz and Stegun 26.2.23),
/// enough for a start.
fn normal_quantile(u: f64) -> f64 {
    let tail = u.min(1.0 - u);
    let t = (-2.0 * tail.ln()).sqrt();
    let z = t
        - (2.515_517 + t * (0.802_853 + t * 0.010_328))
            / (1.0 + t * (1.432_788 + t * (0.189_269 + t * 0.001_308)));
    if u < 0.5 {
        -z
    } else {
        z
    }
}

/// A first guess of the root (see the module notes).
fn start(a: f64, target: f64, upper: bool) -> f64 {
    let u = if upper { 1.0 - target } else { target };
    let lng1 = gamma::ln_gamma(a + 1.0);
    if !upper {
        // x^a = u Gamma(a + 1) e^x / (1 + x/(a+1) + x^2/((a+1)(a+2))).
        let xs = ((target.ln() + lng1) / a).exp();
        if a < 1.0 || xs < 0.1 * (a + 1.0) {
            let mut x = xs;
            for _ in 0..3 {
                let s = 1.0 + x / (a + 1.0) * (1.0 + x / (a + 2.0));
                x = xs * ((x - s.ln()) / a).exp();
            }
            return x;
        }
    } else if a < 1.0 && target < 0.05 {
        // x = (a - 1) ln x - ln(q Gamma(a)).
        let c = -(target.ln() + lng1 - a.ln());
        let mut x = c.max(1.0);
        for _ in 0..4 {
            x = c + (a - 1.0) * x.ln();
        }
        return x.max(f64::MIN_POSITIVE);
    }
    let z = normal_quantile(u);
    let base = 1.0 - 1.0 / (9.0 * a) + z / (3.0 * a.sqrt());
    if base > 0.0 {
        a * base * base * base
    } else {
        // Wilson-Hilferty fails in the lower tail of small a: the series.
        ((u.ln() + lng1) / a).exp()
    }
}

/// A step of the root: `h` with `P(x0 + h) - P(x0) = p(x0) delta`.
#[derive(Debug, Clone, Copy)]
struct Step {
    /// The step.
    h: f64,
    /// Bound on the truncation error of `h` (the series' last terms).
    err: f64,
    /// `I'(h) = p(x0 + h) / p(x0)` and `I''(h)`, from the same series.
    slope: f64,
    curve: f64,
}

/// `1 / n` for n = 0 (unused) ..= ORDER + 2.
const RECIPROCAL: [f64; ORDER + 3] = {
    let mut r = [0.0; ORDER + 3];
    let mut n = 1;
    while n < ORDER + 3 {
        r[n] = 1.0 / n as f64;
        n += 1;
    }
    r
};

/// The Taylor series at `x0` of `E(s) = exp(psi(s)) = p(x0 + s) / p(x0)`,
/// `psi(s) = (a - 1) ln(1 + s / x0) - s`, and of its integral `I`, so that
/// `P(x0 + h) = P(x0) + p(x0) I(h)` for `|h|` inside the radius.
///
/// `E` solves `(x0 + s) E' = (a - 1 - x0 - s) E`, so its coefficients
/// `E = sum e_n s^n` follow `e_0 = 1`,
/// `e_(n+1) = ((a - 1 - x0 - n) e_n - e_(n-1)) / (x0 (n + 1))`, and
/// `I(h) = sum_n e_n h^(n+1) / (n + 1)`.
#[derive(Debug, Clone, Copy)]
struct Expansion {
    x0: f64,
    /// e[ORDER + 1] is the first term left out.
    e: [f64; ORDER + 2],
    /// `e` without its last term: `E(h) = sum e_n h^n`.
    e_kept: [f64; ORDER + 1],
    /// `I(h) / h = sum c_n h^n`.
    c: [f64; ORDER + 1],
    /// `E'(h) = sum d_n h^n` (`d_n = (n + 1) e_(n+1)`, the last one 0).
    d: [f64; ORDER + 1],
    /// `|a - 1|`, for `psi''(s) = -(a - 1) / (x0 + s)^2`.
    curvature: f64,
}

/// `sum_n a_n h^n` (degree [`ORDER`] = 12) by Estrin's scheme: neighbours
/// paired with `h`, the pairs with `h^2`, the fours with `h^4`, then
/// `h^8`, so that the sums run side by side rather than one after
/// another as in Horner's rule.
fn estrin(a: &[f64; ORDER + 1], h: f64) -> f64 {
    const { assert!(ORDER == 12) };
    let h2 = h * h;
    let h4 = h2 * h2;
    let h8 = h4 * h4;
    let q0 = a[0] + a[1] * h;
    let q1 = a[2] + a[3] * h;
    let q2 = a[4] + a[5] * h;
    let q3 = a[6] + a[7] * h;
    let q4 = a[8] + a[9] * h;
    let q5 = a[10] + a[11] * h;
    let r0 = q0 + q1 * h2;
    let r1 = q2 + q3 * h2;
    let r2 = q4 + q5 * h2;
    let s0 = r0 + r1 * h4;
    let s1 = r2 + a[12] * h4;
    s0 + s1 * h8
}

impl Expansion {
    fn new(a: f64, x0: f64) -> Expansion {
        let inv_x = 1.0 / x0;
        let b = a - 1.0 - x0;
        let mut e = [0.0; ORDER + 2];
        e[0] = 1.0;
        e[1] = b * inv_x;
        for n in 1..=ORDER {
            e[n + 1] = ((b - n as f64) * e[n] - e[n - 1]) * (inv_x * RECIPROCAL[n + 1]);
        }
        let mut e_kept = [0.0; ORDER + 1];
        let mut c = [0.0; ORDER + 1];
        let mut d = [0.0; ORDER + 1];
        for n in 0..=ORDER {
            e_kept[n] = e[n];
            c[n] = e[n] * RECIPROCAL[n + 1];
            if n < ORDER {
                d[n] = (n + 1) as f64 * e[n + 1];
            }
        }
        Expansion {
            x0,
            e,
            e_kept,
            c,
            d,
            curvature: (a - 1.0).abs(),
        }
    }

    /// The third-order reversion of `I(h) = delta`: a start for [`solve`](Self::solve).
    fn guess(&self, delta: f64) -> f64 {
        let (c2, c3) = (self.c[1], self.c[2]);
        delta * (1.0 - delta * (c2 - delta * (2.0 * c2 * c2 - c3)))
    }

    /// The root of `I(h) = delta` by Halley's method from `h`, or None if
    /// it does not settle inside the radius (`|h| < x0 / 2`).
    fn solve(&self, delta: f64, mut h: f64) -> Option<Step> {
        let (e, c, d) = (&self.e, &self.c, &self.d);
        for _ in 0..8 {
            if h.is_nan() || h.abs() >= 0.5 * self.x0 {
                return None;
            }
            // I(h) / h, I'(h) = E(h) and I''(h) = E'(h).
            let i = estrin(c, h);
            let d1 = estrin(&self.e_kept, h);
            let d2 = estrin(d, h);
            if d1.is_nan() || d1 <= 0.0 {
                return None;
            }
            let f = i * h - delta;
            let change = 2.0 * f * d1 / (2.0 * d1 * d1 - f * d2);
            h -= change;
            // Halley's error after a step of size c is about K c^3 with
            // K ~ psi'^2 + |psi''| (psi' = E'/E = d2 / d1 and
            // psi'' = -(a - 1) / x^2 at x0 + h): stop when that is below
            // 1e-17 of x, once the step is well inside the region where
            // the estimate holds (K c^2 < 1e-4).
            let x = self.x0 + h;
            let k = (d2 / d1).powi(2) + self.curvature / (x * x);
            let c2 = change * change;
            if k * c2 <= 1e-4 && k * c2 * change.abs() <= 1e-17 * x {
                let hk = h.powi(ORDER as i32 + 1);
                let last = (e[ORDER] * hk).abs() * RECIPROCAL[ORDER + 1];
                let next = (e[ORDER + 1] * hk * h).abs() * RECIPROCAL[ORDER + 2];
                return Some(Step {
                    h,
                    err: last.max(next) / d1,
                    slope: d1 - d2 * change,
                    curve: d2,
                });
            }
        }
        None
    }
}

fn solve(a: f64, target: f64, upper: bool) -> f64 {
    if !(a > 0.0 && a.is_finite() && (0.0..=1.0).contains(&target)) {
        return f64::NAN;
    }
    // The root's ends: P = 0 (Q = 1) at x = 0, P = 1 (Q = 0) at infinity.
    let (at_zero, at_infinity) = if upper {
        (target >= 1.0, target <= 0.0)
    } else {
        (target <= 0.0, target >= 1.0)
    };
    if at_zero {
        return 0.0;
    }
    if at_infinity {
        return f64::INFINITY;
    }
    let (mut lo, mut hi) = (0.0f64, f64::INFINITY);
    let mut x = start(a, target, upper);
    if !(x > 0.0 && x.is_finite()) {
        x = a;
    }
    for _ in 0..MAX_EVALUATIONS {
        let r = gamma::incomplete(a, x);
        // g(x) = P(x) - u or q - Q(x): increasing in x, derivative p(x).
        let g = if upper { target - r.q } else { r.p - target };
        if g == 0.0 {
            return x;
        }
        if g < 0.0 {
            lo = x;
        } else {
            hi = x;
        }
        if hi - lo <= 4.0 * f64::EPSILON * lo {
            return 0.5 * (lo + hi);
        }
        let next = if r.density > 0.0 && r.density.is_finite() {
            let delta = -g / r.density;
            let ex = Expansion::new(a, x);
            ex.solve(delta, ex.guess(delta))
        } else {
            None
        };
        match next {
            Some(st) if x + st.h > lo && x + st.h < hi => {
                if st.err <= 1e-16 * (x + st.h) || st.h.abs() <= 1e-16 * x {
                    return x + st.h;
                }
                x += st.h;
            }
            _ => {
                x = if hi.is_infinite() {
                    4.0 * x.max(lo)
                } else if lo == 0.0 {
                    hi / 16.0
                } else if hi > 16.0 * lo {
                    (lo * hi).sqrt()
                } else {
                    0.5 * (lo + hi)
                };
            }
        }
    }
    x
}

/// `p(x) = x^(a-1) e^-x / Gamma(a)` from its formula.
fn density(a: f64, x: f64) -> f64 {
    gamma::ln_prefactor(a, x).exp() * a / x
}

/// The `u`-quantile of `Gamma(a, 1)`, through `Q` above the median.
fn quantile(a: f64, u: f64) -> f64 {
    if u > 0.5 {
        solve(a, 1.0 - u, true)
    } else {
        solve(a, u, false)
    }
}

/// Where a walk through sorted probabilities stands.
#[derive(Debug, Clone, Copy)]
struct Walk {
    /// The series at a root `x0` of `P(x0) = u0`, with `p0 = p(x0)`.
    ex: Expansion,
    u0: f64,
    p0: f64,
    /// The last root, `x0 + h` at `u`, of `I(h) = delta`, and `I'(h)` there.
    u: f64,
    h: f64,
    delta: f64,
    slope: f64,
    curve: f64,
    /// `min(u, 1 - u)` where the walk last solved in full.
    anchor: f64,
}

impl Walk {
    fn at(a: f64, x0: f64, u0: f64, anchor: f64) -> Option<Walk> {
        let p0 = density(a, x0);
        (p0 > 0.0 && p0.is_finite() && x0.is_finite()).then(|| Walk {
            ex: Expansion::new(a, x0),
            u0,
            p0,
            u: u0,
            h: 0.0,
            delta: 0.0,
            slope: 1.0,
            curve: 0.0,
            anchor,
        })
    }

    /// The root at `u` from this series, if its truncation error is
    /// below 1e-18 of it.
    fn reach(&mut self, u: f64, h0: Option<f64>) -> Option<f64> {
        let delta = (u - self.u0) / self.p0;
        let h0 = h0.unwrap_or_else(|| self.ex.guess(delta));
        // The series' last term at the start already tells a step that
        // cannot pass (with a margin of 4 for the start being off).
        let last = (self.ex.e[ORDER] * h0.powi(ORDER as i32 + 1)).abs() * RECIPROCAL[ORDER + 1];
        if last > 4e-18 * (self.ex.x0 + h0) {
            return None;
        }
        let st = self.ex.solve(delta, h0)?;
        let x = self.ex.x0 + st.h;
        (st.err <= 1e-18 * x && x > 0.0).then(|| {
            self.u = u;
            self.h = st.h;
            self.delta = delta;
            self.slope = st.slope;
            self.curve = st.curve;
            x
        })
    }
}

/// Solve afresh when the tail probability has fallen below this fraction
/// of the anchor's: the walk's absolute error in `P` (a few 1e-16 of the
/// anchor's tail) stays below about 1e-14 of the tail it has reached.
const ANCHOR: f64 = 0.05;

/// The quantile at `u` from the walk's series; from a new series at the
/// walk's last root when that one does not reach; or solved in full
/// (which starts a new walk).
fn walk_to(a: f64, walk: &mut Option<Walk>, u: f64) -> f64 {
    let tail = u.min(1.0 - u);
    if let Some(w) = walk.as_mut() {
        if tail >= ANCHOR * w.anchor && tail > 0.0 {
            // Second-order Taylor from the last root starts Halley's method.
            let delta = (u - w.u0) / w.p0;
            let t = (delta - w.delta) / w.slope;
            let h0 = w.h + t * (1.0 - 0.5 * t * w.curve / w.slope);
            if let Some(x) = w.reach(u, Some(h0)) {
                return x;
            }
            // A new series at the last root; where even that does not
            // reach, half way first (a few series cost less than a solve).
            for _ in 0..6 {
                let Some(mut fresh) = Walk::at(a, w.ex.x0 + w.h, w.u, w.anchor) else {
                    break;
                };
                if let Some(x) = fresh.reach(u, None) {
                    *w = fresh;
                    return x;
                }
                if fresh.reach(0.5 * (w.u + u), None).is_none() {
                    break;
                }
                *w = fresh;
            }
        }
    }
    let x = quantile(a, u);
    *walk = Walk::at(a, x, u, tail);
    x
}

/// The `u[i]`-quantiles of the chi-squared law with `df` degrees of
/// freedom into `out[i]`, for the `i` of `order`, which must list the
/// indices of `u` by increasing `u` (NaN-free).
///
/// The same numbers as [`chi2_quantile`] element by element (4e-14
/// apart at most; both carry the last digits of `P`), three to five times
/// faster on a bootstrap's 200 uniforms: from the root at the median of
/// `u`, each next root up and down comes from the Taylor series of `P`
/// about an earlier root (the polynomial of the module notes, solved by
/// Halley's method), with no evaluation of `P`. The series is rebuilt at
/// the last root (its density from the formula) when its truncation error
/// would pass 1e-18 of `x`, every five to ten roots; a full solve starts
/// the walk again where even that does not reach, and each time the tail
/// probability has fallen twentyfold, so that the walk's error in `P`
/// stays a few 1e-16 of the tail.
///
/// ```
/// use imunoise_core::special::inverse;
///
/// let u = [0.9, 0.1, 0.5, 0.35];
/// let mut out = [0.0; 4];
/// inverse::chi2_quantiles_sorted(7.5, &u, &[1, 3, 2, 0], &mut out);
/// for (x, u) in out.iter().zip(u) {
///     assert!((x / inverse::chi2_quantile(u, 7.5) - 1.0).abs() < 1e-14);
/// }
/// ```
///
/// # Panics
/// If `order` holds an index out of `u` or `out`.
pub fn chi2_quantiles_sorted(df: f64, u: &[f64], order: &[usize], out: &mut [f64]) {
    let a = 0.5 * df;
    let mid = order.len() / 2;
    let mut walk = None;
    for &i in &order[mid..] {
        out[i] = 2.0 * walk_to(a, &mut walk, u[i]);
    }
    walk = None;
    for &i in order[..mid].iter().rev() {
        out[i] = 2.0 * walk_to(a, &mut walk, u[i]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::special::gamma::{q, tests::close};

    const US: [f64; 11] = [
        1e-12,
        1e-6,
        0.001,
        0.05,
        0.3,
        0.5,
        0.7,
        0.95,
        0.999,
        1.0 - 1e-6,
        1.0 - 1e-12,
    ];

    #[test]
    fn two_degrees_of_freedom_is_exponential() {
        // chi2(2) has P = 1 - e^(-x/2): x = -2 ln(1 - u).
        for u in US {
            close(chi2_quantile(u, 2.0), -2.0 * (-u).ln_1p(), 1e-14);
        }
    }

    #[test]
    fn one_degree_of_freedom_against_exact_values() {
        // chi2(1) is the square of a normal: the 0.95 quantile is
        // 1.959963984540054^2 (z_0.975 to 16 digits).
        close(
            chi2_quantile(0.95, 1.0),
            1.959_963_984_540_054f64.powi(2),
            1e-14,
        );
        close(chi2_quantile(0.5, 1.0), 0.454_936_423_119_572_8, 1e-14);
    }

    #[test]
    fn the_quantile_inverts_p_and_q() {
        let mut a = 0.1;
        while a < 1e6 {
            for u in US {
                let x = if u > 0.5 {
                    gamma_q_inv(a, 1.0 - u)
                } else {
                    gamma_p_inv(a, u)
                };
                let r = gamma::incomplete(a, x);
                let (got, want) = if u > 0.5 { (r.q, 1.0 - u) } else { (r.p, u) };
                // The residual in units of the root, |P(x) - u| / (x p(x)),
                // is the relative error of x. P is good to about 2e-15 of
                // itself, and x p(x) / P tends to a in the lower tail, so
                // that x can be known to 2e-15 / a there.
                let err = (got - want).abs() / (x * r.density);
                assert!(
                    err < 1e-14 * a.recip().max(1.0),
                    "a = {a}, u = {u}: x = {x}, {err:.2e}"
                );
            }
            a *= 3.7;
        }
    }

    #[test]
    fn the_walk_equals_the_quantile() {
        // Uniforms in a scrambled order, with the extreme tails.
        let mut u: Vec<f64> = (0..400)
            .map(|i| ((f64::from(i) + 0.5) * 0.618_034).fract())
            .collect();
        u.extend([1e-12, 1e-7, 1e-3, 0.999, 1.0 - 1e-7, 1.0 - 1e-12, 0.0]);
        let mut order: Vec<usize> = (0..u.len()).collect();
        order.sort_by(|&i, &j| u[i].total_cmp(&u[j]));
        let mut out = vec![0.0; u.len()];
        for df in [0.5, 1.0, 2.0, 7.3, 40.0, 800.0, 1e5] {
            chi2_quantiles_sorted(df, &u, &order, &mut out);
            // Both carry the error of P (a few 1e-15 of itself, which is
            // 1e-14 of x where x p(x) / P is 0.3), the walk from its last
            // full solve: 4e-14 apart at most.
            for (x, &u) in out.iter().zip(&u) {
                let want = chi2_quantile(u, df);
                assert!(
                    (x - want).abs() <= 4e-14 * want,
                    "df = {df}, u = {u}: {x} vs {want}"
                );
            }
        }
    }

    #[test]
    fn outside_the_domain() {
        assert_eq!(chi2_quantile(0.0, 3.0), 0.0);
        assert_eq!(chi2_quantile(1.0, 3.0), f64::INFINITY);
        assert!(chi2_quantile(-0.1, 3.0).is_nan());
        assert!(chi2_quantile(0.5, 0.0).is_nan());
        assert!(chi2_quantile(f64::NAN, 3.0).is_nan());
        assert!(chi2_quantile(0.5, f64::NAN).is_nan());
        assert_eq!(gamma_q_inv(2.0, 1.0), 0.0);
        assert_eq!(gamma_q_inv(2.0, 0.0), f64::INFINITY);
        let x = gamma_q_inv(2.0, 1e-300);
        assert!(x.is_finite() && (q(2.0, x) / 1e-300 - 1.0).abs() < 1e-12);
    }
}
