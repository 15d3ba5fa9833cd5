//! Resampling: draw `M` ancestor indices from `N` weighted particles so
//! that particle `i` has `M w_i / sum(w)` offspring in expectation. Each
//! scheme is O(N + M) (Douc, Cappé & Moulines 2005; Hol, Schön & Gustafsson
//! 2006):
//!
//! * **multinomial**: `M` independent draws, done as one ordered walk over
//!   the cumulative weights with sorted uniforms made in O(M) from
//!   normalised cumulative sums of exponentials (the order statistics of
//!   uniforms, Devroye 1986 ch. V.3);
//! * **stratified**: one uniform in each stratum `[i/M, (i+1)/M)`;
//! * **systematic**: one uniform `U`, the points `(i + U)/M`;
//! * **residual**: `floor(M w_i)` copies of each, the remaining draws
//!   multinomial on the fractional parts.
//!
//! Weights need not be normalised: the walk scales the points by the
//! weights' own total, and never steps past the last particle with positive
//! weight, so a cumulative sum that rounds below 1 (or below the total)
//! cannot give an index out of range or an ancestor of zero weight.

use rand::Rng;
use rand_distr::{Distribution, Exp1};

use crate::Error;

/// A resampling scheme.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Resampler {
    /// Independent draws.
    Multinomial,
    /// One uniform per stratum.
    Stratified,
    /// One uniform for all strata.
    Systematic,
    /// Deterministic copies, then multinomial on the remainders.
    Residual,
}

impl Resampler {
    /// Every scheme with its name.
    pub const ALL: [(Resampler, &'static str); 4] = [
        (Resampler::Multinomial, "multinomial"),
        (Resampler::Stratified, "stratified"),
        (Resampler::Systematic, "systematic"),
        (Resampler::Residual, "residual"),
    ];

    /// Parses a scheme's name; an unknown one gets the list of valid names.
    pub fn from_name(name: &str) -> Result<Resampler, Error> {
        Self::ALL
            .iter()
            .find(|(_, n)| *n == name)
            .map(|(r, _)| *r)
            .ok_or_else(|| {
                Error::InvalidParameter(format!(
                    "unknown resampler {name:?}; choose one of {}",
                    Self::ALL.map(|(_, n)| n).join(", ")
                ))
            })
    }
}

/// Reusable buffers of the resamplers.
#[derive(Debug, Clone, Default)]
pub struct Scratch {
    a: Vec<f64>,
    b: Vec<f64>,
    starts: Vec<usize>,
    counts: Vec<u32>,
}

/// Index of the last positive weight (0 when there is none).
fn last_positive(w: &[f64]) -> usize {
    w.iter().rposition(|&v| v > 0.0).unwrap_or(0)
}

/// The ordered walk: for sorted points `pos(i)` in `[0, 1)`, the first
/// index whose cumulative weight exceeds `pos(i) * total`, never past
/// `last`.
#[inline]
fn walk(w: &[f64], total: f64, last: usize, out: &mut [usize], mut pos: impl FnMut(usize) -> f64) {
    let mut j = 0;
    let mut c = w[0];
    for (i, o) in out.iter_mut().enumerate() {
        let target = pos(i) * total;
        while c <= target && j < last {
            j += 1;
            c += w[j];
        }
        *o = j;
    }
}

/// Systematic resampling without data-dependent branches. Particle `j`
/// (cumulative weight `C_j`) is the ancestor of the points
/// `(i + u) / M * total` in `[C_{j-1}, C_j)`: the `a_j - a_{j-1}` indices
/// `i` from `a_{j-1}`, with `a_j = ceil(M C_j / total - u)`. Each particle
/// writes its index at its first position (or into a spare slot when it
/// has no offspring), and a running maximum fills the blocks, since the
/// ancestors are non-decreasing.
fn systematic(w: &[f64], total: f64, u: f64, out: &mut [usize], starts: &mut Vec<usize>) {
    let m = out.len();
    let last = last_positive(w);
    starts.clear();
    starts.resize(m + 1, 0);
    let scale = m as f64 / total;
    let mut c = 0.0;
    let mut prev = 0usize;
    for (j, &wj) in w[..=last].iter().enumerate() {
        c += wj;
        let y = c * scale - u;
        let t = y as i64;
        let mut a = (t + i64::from(y > t as f64)).clamp(0, m as i64) as usize;
        if j == last {
            // The last particle of positive weight takes whatever rounding
            // left over.
            a = m;
        }
        let slot = if a > prev { prev } else { m };
        starts[slot] = j;
        prev = a;
    }
    let mut run = 0;
    for (o, &b) in out.iter_mut().zip(starts.iter()) {
        run = run.max(b);
        *o = run;
    }
}

/// Spare slots at the end of [`systematic_values`]' output.
pub const SPARE: usize = 4;

/// Systematic resampling of scalar particles `xs` straight into `out`
/// (`xs.len() + SPARE` long; the last [`SPARE`] are scratch): particle `j`
/// fills `out[a_{j-1} .. a_j]` (see [`systematic`]). Three passes, the
/// first two without branches: the cumulative weights in four interleaved
/// chains (one per quarter of the particles, then offset), the counts `a_j`
/// in an element-wise loop that vectorises, and the copies. Each particle
/// writes its value four times unconditionally (one vector store) and loops
/// only beyond four offspring; later particles overwrite the surplus
/// writes, and only the owner of a position writes it last.
#[inline(always)]
pub fn systematic_values(
    w: &[f64],
    total: f64,
    u: f64,
    xs: &[f64],
    out: &mut [f64],
    scratch: &mut Scratch,
) {
    let m = xs.len();
    debug_assert!(out.len() >= m + SPARE && w.len() == m);
    let last = last_positive(w);
    let cum = &mut scratch.a;
    cum.resize(m, 0.0);
    let q = m / 4;
    let mut run = [0.0f64; 4];
    for i in 0..q {
        for (l, r) in run.iter_mut().enumerate() {
            *r += w[l * q + i];
            cum[l * q + i] = *r;
        }
    }
    let mut off = [0.0f64; 4];
    for l in 1..4 {
        off[l] = off[l - 1] + run[l - 1];
    }
    let mut tail = off[3] + run[3];
    for i in 4 * q..m {
        tail += w[i];
        cum[i] = tail;
    }
    let counts = &mut scratch.counts;
    counts.resize(m, 0);
    let scale = m as f64 / total;
    let mf = m as f64;
    // ceil(c M / total - u), clamped to [0, M], as round(y + 1/2) by the
    // 2^52 shift (exact for y < 2^31; an exact integer y, a tie of
    // probability zero, may round up).
    let count = |c: f64| -> u32 {
        const SHIFT: f64 = 4_503_599_627_370_496.0; // 2^52
        let y = (c * scale - u).max(0.0).min(mf);
        (y + 0.5 + SHIFT).to_bits() as u32
    };
    for l in 0..4 {
        let o = off[l];
        for (a, &c) in counts[l * q..(l + 1) * q]
            .iter_mut()
            .zip(&cum[l * q..(l + 1) * q])
        {
            *a = count(c + o);
        }
    }
    for (a, &c) in counts[4 * q..].iter_mut().zip(&cum[4 * q..]) {
        *a = count(c);
    }
    counts[last] = m as u32;
    let mut prev = 0usize;
    for (&a, &xj) in counts[..=last].iter().zip(xs) {
        let a = (a as usize).max(prev);
        out[prev..prev + SPARE].copy_from_slice(&[xj; SPARE]);
        if a > prev + SPARE {
            out[prev + SPARE..a].fill(xj);
        }
        prev = a;
    }
}

fn multinomial<R: Rng + ?Sized>(
    w: &[f64],
    total: f64,
    out: &mut [usize],
    rng: &mut R,
    e: &mut Vec<f64>,
) {
    let m = out.len();
    e.clear();
    let mut s = 0.0;
    for _ in 0..=m {
        let x: f64 = Exp1.sample(rng);
        s += x;
        e.push(s);
    }
    let inv = 1.0 / s;
    walk(w, total, last_positive(w), out, |i| e[i] * inv);
}

/// Draws `out.len()` ancestors of the particles weighted `w` (non-negative,
/// finite, positive `total = sum(w)`; not checked here, see [`resample`]).
pub fn resample_into<R: Rng + ?Sized>(
    method: Resampler,
    w: &[f64],
    total: f64,
    out: &mut [usize],
    rng: &mut R,
    scratch: &mut Scratch,
) {
    let m = out.len();
    if m == 0 {
        return;
    }
    let inv_m = 1.0 / m as f64;
    match method {
        Resampler::Multinomial => multinomial(w, total, out, rng, &mut scratch.a),
        Resampler::Stratified => {
            walk(w, total, last_positive(w), out, |i| {
                (i as f64 + rng.random::<f64>()) * inv_m
            });
        }
        Resampler::Systematic => {
            let u: f64 = rng.random();
            systematic(w, total, u, out, &mut scratch.starts);
        }
        Resampler::Residual => {
            let scale = m as f64 / total;
            let frac = &mut scratch.b;
            frac.clear();
            let mut filled = 0;
            let mut frac_total = 0.0;
            for (j, &wj) in w.iter().enumerate() {
                let e = wj * scale;
                let whole = e.floor();
                // Rounding can push the copies past m by one in pathological
                // cases: never write beyond the output.
                let copies = (whole as usize).min(m - filled);
                out[filled..filled + copies].fill(j);
                filled += copies;
                let f = (e - whole).max(0.0);
                frac.push(f);
                frac_total += f;
            }
            if filled < m {
                let rest = &mut out[filled..];
                if frac_total > 0.0 {
                    multinomial(frac, frac_total, rest, rng, &mut scratch.a);
                } else {
                    multinomial(w, total, rest, rng, &mut scratch.a);
                }
            }
        }
    }
}

/// Checked [`resample_into`]: `m` ancestors of the particles weighted `w`.
/// The weights must be finite, non-negative and not all zero.
pub fn resample<R: Rng + ?Sized>(
    method: Resampler,
    w: &[f64],
    m: usize,
    rng: &mut R,
) -> Result<Vec<usize>, Error> {
    if w.is_empty() {
        return Err(Error::Shape(
            "no weights given: resampling needs at least one particle".to_string(),
        ));
    }
    if let Some(i) = w.iter().position(|v| !(v.is_finite() && *v >= 0.0)) {
        return Err(Error::InvalidParameter(format!(
            "weight {i} is {}: weights must be finite and non-negative",
            w[i]
        )));
    }
    let total: f64 = w.iter().sum();
    if !(total > 0.0 && total.is_finite()) {
        return Err(Error::InvalidParameter(format!(
            "the weights add up to {total}: at least one must be positive and their sum finite"
        )));
    }
    let mut out = vec![0; m];
    resample_into(method, w, total, &mut out, rng, &mut Scratch::default());
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::filter::rng::stream;
    use rand::Rng;

    #[test]
    fn unknown_name_lists_the_valid_ones() {
        let e = Resampler::from_name("bogus").unwrap_err().to_string();
        assert_eq!(
            e,
            "unknown resampler \"bogus\"; choose one of multinomial, stratified, systematic, residual"
        );
    }

    #[test]
    fn offspring_means_match_m_times_the_weights() {
        let w = [0.05, 0.3, 0.0, 0.15, 0.4, 0.1];
        let runs = 20_000usize;
        for (method, name) in Resampler::ALL {
            let mut rng = stream(11, 0, 0);
            let mut counts = [0usize; 6];
            for _ in 0..runs {
                for i in resample(method, &w, 10, &mut rng).unwrap() {
                    counts[i] += 1;
                }
            }
            for (c, wi) in counts.iter().zip(w) {
                let mean = *c as f64 / runs as f64;
                // Offspring variance is at most 10 w (1 - w) <= 2.5, so the
                // standard error of the mean is below 0.0112: 5 of them.
                assert!(
                    (mean - 10.0 * wi).abs() < 0.056,
                    "{name}: {mean} vs {}",
                    10.0 * wi
                );
            }
            assert_eq!(counts[2], 0, "{name} drew a particle of zero weight");
        }
    }

    #[test]
    fn a_cumulative_sum_rounding_below_one_is_harmless() {
        // Ten weights of 0.1 add up to 0.9999999999999999; trailing zeros.
        let mut w = vec![0.1; 10];
        w.extend([0.0, 0.0]);
        let total: f64 = w.iter().sum();
        assert!(total < 1.0);
        for (method, _) in Resampler::ALL {
            let mut rng = stream(3, 0, 0);
            let mut out = vec![0; 10];
            // Points as close to 1 as a float gets (scaled by 1.0, not total).
            walk(&w, 1.0, last_positive(&w), &mut out, |_| {
                1.0 - f64::EPSILON / 2.0
            });
            assert!(out.iter().all(|&i| i == 9));
            resample_into(method, &w, 1.0, &mut out, &mut rng, &mut Scratch::default());
            assert!(out.iter().all(|&i| i < 10));
        }
    }

    #[test]
    fn systematic_values_equal_systematic_indices() {
        let mut rng = stream(8, 0, 0);
        for trial in 0..200 {
            let n = 1 + trial % 37;
            let mut w: Vec<f64> = (0..n).map(|_| rng.random::<f64>().powi(3)).collect();
            if trial % 3 == 0 {
                w[n - 1] = 0.0; // trailing zero weight
            }
            if trial % 5 == 0 {
                w[0] = 50.0; // one particle takes nearly all the offspring
            }
            let total: f64 = w.iter().sum();
            if total == 0.0 {
                continue;
            }
            let xs: Vec<f64> = (0..n).map(|i| i as f64).collect();
            let u: f64 = rng.random();
            let mut idx = vec![0; n];
            systematic(&w, total, u, &mut idx, &mut Vec::new());
            let mut vals = vec![f64::NAN; n + SPARE];
            systematic_values(&w, total, u, &xs, &mut vals, &mut Scratch::default());
            let from_idx: Vec<f64> = idx.iter().map(|&i| xs[i]).collect();
            assert_eq!(&vals[..n], &from_idx[..]);
            assert!(idx.iter().all(|&i| w[i] > 0.0));
        }
    }

    #[test]
    fn systematic_and_residual_give_whole_copies_exactly() {
        // w * M integer: both are deterministic.
        let w = [0.25, 0.5, 0.25];
        let mut rng = stream(5, 0, 0);
        for method in [Resampler::Systematic, Resampler::Residual] {
            let mut out = resample(method, &w, 4, &mut rng).unwrap();
            out.sort_unstable();
            assert_eq!(out, vec![0, 1, 1, 2]);
        }
    }
}
