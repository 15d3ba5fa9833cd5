//! Sums of squared phase differences: the inner loops of every kind.
//!
//! Each function takes the phase `x` (length `N`) and the averaging factor
//! `m` and returns `sum(d_i^2) / n` for the kind's difference `d_i`, with
//! `n` the kind's term count. The caller divides by the kind's constant
//! (`2 m^2`, `6 m^2`, `2 m^4`) and by `tau0^2` where the phase is in time
//! units. One pass over memory per call; no allocation.

use rayon::prelude::*;

use crate::sum::Neumaier;

use super::Kind;

/// Lanes of independent accumulators: lets the compiler vectorise the
/// reduction without reassociating a single sum.
const LANES: usize = 8;
/// Elements summed in lanes before the block total is added, compensated,
/// to the grand total: keeps the rounding error of 1e8-term sums near 1 ulp.
pub(crate) const BLOCK: usize = 1 << 12;

/// `sum_i (c_i - 2 b_i + a_i)^2` over equal-length slices, on the widest
/// vector unit the processor has (see [`super::simd`]).
fn sum_sq_second(a: &[f64], b: &[f64], c: &[f64]) -> f64 {
    super::simd::dispatch_second(a, b, c)
}

/// `sum_i (d_i - 3 c_i + 3 b_i - a_i)^2` over equal-length slices.
fn sum_sq_third(a: &[f64], b: &[f64], c: &[f64], d: &[f64]) -> f64 {
    super::simd::dispatch_third(a, b, c, d)
}

/// The body of [`sum_sq_second`], compiled once per instruction set.
/// `FMA` selects fused multiply-adds (only where the hardware has them:
/// elsewhere `mul_add` is a slow library call).
// Always inlined: the body must be compiled inside each #[target_feature]
// wrapper to get that wrapper's instruction set.
#[allow(clippy::inline_always)]
#[inline(always)]
pub(super) fn second_body<const FMA: bool>(a: &[f64], b: &[f64], c: &[f64]) -> f64 {
    let mut total = Neumaier::default();
    for ((ab, bb), cb) in a.chunks(BLOCK).zip(b.chunks(BLOCK)).zip(c.chunks(BLOCK)) {
        let mut acc = [0.0f64; LANES];
        let (ac, bc, cc) = (
            ab.chunks_exact(LANES),
            bb.chunks_exact(LANES),
            cb.chunks_exact(LANES),
        );
        let (ar, br, cr) = (ac.remainder(), bc.remainder(), cc.remainder());
        for ((ai, bi), ci) in ac.zip(bc).zip(cc) {
            for l in 0..LANES {
                if FMA {
                    let d = (-2.0f64).mul_add(bi[l], ci[l] + ai[l]);
                    acc[l] = d.mul_add(d, acc[l]);
                } else {
                    let d = ci[l] - 2.0 * bi[l] + ai[l];
                    acc[l] += d * d;
                }
            }
        }
        let mut block: f64 = acc.iter().sum();
        for ((ai, bi), ci) in ar.iter().zip(br).zip(cr) {
            let d = ci - 2.0 * bi + ai;
            block += d * d;
        }
        total.add(block);
    }
    total.value()
}

/// The body of [`sum_sq_third`], compiled once per instruction set.
#[allow(clippy::inline_always)]
#[inline(always)]
pub(super) fn third_body<const FMA: bool>(a: &[f64], b: &[f64], c: &[f64], d: &[f64]) -> f64 {
    let mut total = Neumaier::default();
    let blocks = a
        .chunks(BLOCK)
        .zip(b.chunks(BLOCK))
        .zip(c.chunks(BLOCK))
        .zip(d.chunks(BLOCK));
    for (((ab, bb), cb), db) in blocks {
        let mut acc = [0.0f64; LANES];
        let (ac, bc, cc, dc) = (
            ab.chunks_exact(LANES),
            bb.chunks_exact(LANES),
            cb.chunks_exact(LANES),
            db.chunks_exact(LANES),
        );
        let (ar, br, cr, dr) = (
            ac.remainder(),
            bc.remainder(),
            cc.remainder(),
            dc.remainder(),
        );
        for (((ai, bi), ci), di) in ac.zip(bc).zip(cc).zip(dc) {
            for l in 0..LANES {
                if FMA {
                    let v = 3.0f64.mul_add(bi[l] - ci[l], di[l] - ai[l]);
                    acc[l] = v.mul_add(v, acc[l]);
                } else {
                    let v = di[l] - 3.0 * ci[l] + 3.0 * bi[l] - ai[l];
                    acc[l] += v * v;
                }
            }
        }
        let mut block: f64 = acc.iter().sum();
        for (((ai, bi), ci), di) in ar.iter().zip(br).zip(cr).zip(dr) {
            let v = di - 3.0 * ci + 3.0 * bi - ai;
            block += v * v;
        }
        total.add(block);
    }
    total.value()
}

/// Second differences `x_{i+2m} - 2 x_{i+m} + x_i`, every `i` from 0 to `n-1`.
fn overlapping(x: &[f64], m: usize, n: usize) -> f64 {
    sum_sq_second(&x[..n], &x[m..m + n], &x[2 * m..2 * m + n]) / n as f64
}

/// Second differences at `i = 0, m, 2m, ...` (`n` of them).
fn standard(x: &[f64], m: usize, n: usize) -> f64 {
    let mut s = Neumaier::default();
    for k in 0..n {
        let i = k * m;
        let d = x[i + 2 * m] - 2.0 * x[i + m] + x[i];
        s.add(d * d);
    }
    s.value() / n as f64
}

/// Third differences `x_{i+3m} - 3x_{i+2m} + 3x_{i+m} - x_i`, every `i`.
fn overlapping_hadamard(x: &[f64], m: usize, n: usize) -> f64 {
    sum_sq_third(
        &x[..n],
        &x[m..m + n],
        &x[2 * m..2 * m + n],
        &x[3 * m..3 * m + n],
    ) / n as f64
}

/// Third differences at `i = 0, m, 2m, ...`.
fn hadamard(x: &[f64], m: usize, n: usize) -> f64 {
    let mut s = Neumaier::default();
    for k in 0..n {
        let i = k * m;
        let d = x[i + 3 * m] - 3.0 * x[i + 2 * m] + 3.0 * x[i + m] - x[i];
        s.add(d * d);
    }
    s.value() / n as f64
}

/// Squares of the moving sum of `m` consecutive second differences.
///
/// The window sum slides in O(1) per step: adding the difference that
/// enters and removing the one that leaves is a third difference,
/// `x_{j+3m} - 3x_{j+2m} + 3x_{j+m} - x_j`. Each slide adds the rounding
/// error of that third difference (a random walk over the slides), so the
/// window is recomputed from its definition every `4m` steps: the error
/// stays within a small factor of the direct sum's (sqrt(4m) slides against
/// m terms) for 25 % more work.
fn modified(x: &[f64], m: usize, n: usize) -> f64 {
    let window_at = |j0: usize| {
        let mut w = Neumaier::default();
        for j in j0..j0 + m {
            w.add(x[j + 2 * m] - 2.0 * x[j + m] + x[j]);
        }
        w
    };
    let refresh = 4 * m;
    let mut window = window_at(0);
    let mut total = Neumaier::default();
    let mut block = 0.0;
    for j in 0..n {
        if j > 0 {
            if j % refresh == 0 {
                window = window_at(j);
            } else {
                let k = j - 1;
                window.add(x[k + 3 * m] - 3.0 * x[k + 2 * m] + 3.0 * x[k + m] - x[k]);
            }
        }
        let w = window.value();
        block += w * w;
        if j % BLOCK == BLOCK - 1 {
            total.add(block);
            block = 0.0;
        }
    }
    total.add(block);
    total.value() / n as f64
}

/// Second differences of the reflected series (SP 1065 eq. 25).
///
/// The phase is extended at both ends by point reflection,
/// `x*_{-k} = 2 x_0 - x_k` and `x*_{N-1+k} = 2 x_{N-1} - x_{N-1-k}`, and the
/// overlapping second difference is taken at every interior point
/// `i = 1 .. N-2`. The reflected values are computed on the fly.
fn total(x: &[f64], m: usize) -> f64 {
    let mid = x.len() - 2 * m;
    let middle = sum_sq_second(&x[..mid], &x[m..m + mid], &x[2 * m..2 * m + mid]);
    total_with_middle(x, m, middle)
}

/// The total variance's mean square given the sum over the middle points
/// `i = m .. N-1-m` (which need no reflection): adds the reflected edges.
fn total_with_middle(x: &[f64], m: usize, middle: f64) -> f64 {
    total_edges(x.len(), m, middle, |i| x[i])
}

/// [`total_with_middle`] of a phase series of `n_phase` points read through
/// `x(i)`, which is asked only for the first and the last `2 m` points.
pub(crate) fn total_edges(n_phase: usize, m: usize, middle: f64, x: impl Fn(usize) -> f64) -> f64 {
    let last = n_phase - 1;
    let at = |k: isize| -> f64 {
        if k < 0 {
            2.0 * x(0) - x(k.unsigned_abs())
        } else if k as usize > last {
            2.0 * x(last) - x(2 * last - k as usize)
        } else {
            x(k as usize)
        }
    };
    let mut s = Neumaier::default();
    // Left edge: i = 1 .. m-1 reach below 0.
    for i in 1..m {
        let d = at(i as isize - m as isize) - 2.0 * x(i) + x(i + m);
        s.add(d * d);
    }
    s.add(middle);
    // Right edge: i = N-m .. N-2 reach beyond N-1.
    for i in (n_phase - m)..last {
        let d = x(i - m) - 2.0 * x(i) + at((i + m) as isize);
        s.add(d * d);
    }
    s.value() / (n_phase - 2) as f64
}

/// Elements of `i` one parallel task covers in [`fused`].
const TASK: usize = 1 << 16;
/// Elements of `i` processed for every `m` before moving on: the windows
/// `x[i..]`, `x[i+m..]`, `x[i+2m..]` of all factors stay in cache together.
const TILE: usize = 1 << 10;

/// Overlapping sums `sum_i d_i^2` of difference order 2 or 3 for several
/// factors at once, over `i < n_j` for factor `ms[j]`.
///
/// One sweep over `i` serves every factor: in each tile of `i` the windows
/// of all factors are read while they are in cache, so the base window
/// `x[i..]` is fetched from memory once instead of once per factor, and on
/// an octave grid `x[i + 2m]` is the next factor's `x[i + m]`. The sweep is
/// cut into fixed tasks that run in parallel and are added up in order, so
/// the result does not depend on the number of threads.
fn fused(x: &[f64], ms: &[usize], ns: &[usize], order: u32) -> Vec<f64> {
    let longest = ns.iter().copied().max().unwrap_or(0);
    let starts: Vec<usize> = (0..longest).step_by(TASK).collect();
    let partial: Vec<Vec<f64>> = starts
        .par_iter()
        .map(|&t0| {
            let t1 = (t0 + TASK).min(longest);
            let mut out = vec![0.0; ms.len()];
            let mut i0 = t0;
            while i0 < t1 {
                let i1 = (i0 + TILE).min(t1);
                for (j, (&m, &n)) in ms.iter().zip(ns).enumerate() {
                    if i0 >= n {
                        continue;
                    }
                    let len = i1.min(n) - i0;
                    let a = &x[i0..i0 + len];
                    let b = &x[i0 + m..i0 + m + len];
                    let c = &x[i0 + 2 * m..i0 + 2 * m + len];
                    out[j] += if order == 2 {
                        sum_sq_second(a, b, c)
                    } else {
                        sum_sq_third(a, b, c, &x[i0 + 3 * m..i0 + 3 * m + len])
                    };
                }
                i0 = i1;
            }
            out
        })
        .collect();
    (0..ms.len())
        .map(|j| crate::sum::sum(partial.iter().map(|p| p[j])))
        .collect()
}

/// [`mean_square`] at every factor of `ms` (each must have terms, see
/// [`Kind::terms`]), in parallel: the overlapping kinds and the middle of
/// the total variance in one fused sweep, the others factor by factor.
///
/// # Panics
///
/// When a factor has no terms for the data: filter with [`Kind::terms`].
#[must_use]
pub fn mean_squares(x: &[f64], ms: &[usize], kind: Kind) -> Vec<(f64, usize)> {
    let ns: Vec<usize> = ms
        .iter()
        .map(|&m| {
            kind.terms(x.len(), m)
                .expect("factors are filtered by terms()")
        })
        .collect();
    match kind {
        Kind::Overlapping | Kind::OverlappingHadamard => {
            let order = kind.difference_order();
            let sums = fused(x, ms, &ns, order);
            sums.iter()
                .zip(&ns)
                .map(|(s, &n)| (s / n as f64, n))
                .collect()
        }
        Kind::Total => {
            let mids: Vec<usize> = ms.iter().map(|&m| x.len() - 2 * m).collect();
            let middle = fused(x, ms, &mids, 2);
            ms.par_iter()
                .zip(middle.par_iter())
                .map(|(&m, &mid)| (total_with_middle(x, m, mid), x.len() - 2))
                .collect()
        }
        _ => ms
            .par_iter()
            .map(|&m| mean_square(x, m, kind).expect("factors are filtered by terms()"))
            .collect(),
    }
}

/// Mean squared difference of the kind at averaging factor `m`, with its
/// term count, or `None` when `m` is too large for the data.
///
/// Divide by [`normaliser`] to get the variance in (phase unit / sample)^2.
#[must_use]
pub fn mean_square(x: &[f64], m: usize, kind: Kind) -> Option<(f64, usize)> {
    let n = kind.terms(x.len(), m)?;
    let ms = match kind {
        Kind::Standard => standard(x, m, n),
        Kind::Overlapping => overlapping(x, m, n),
        Kind::Modified | Kind::Time => modified(x, m, n),
        Kind::Hadamard => hadamard(x, m, n),
        Kind::OverlappingHadamard => overlapping_hadamard(x, m, n),
        Kind::Total => total(x, m),
    };
    Some((ms, n))
}

/// The constant that turns [`mean_square`] into a variance for phase in
/// samples (`x = cumsum(y)`): `2 m^2` (Allan), `6 m^2` (Hadamard), `2 m^4`
/// (modified, whose inner sum has `m` terms).
#[must_use]
pub fn normaliser(kind: Kind, m: usize) -> f64 {
    let m2 = (m as f64) * (m as f64);
    match kind {
        Kind::Standard | Kind::Overlapping | Kind::Total => 2.0 * m2,
        Kind::Modified | Kind::Time => 2.0 * m2 * m2,
        Kind::Hadamard | Kind::OverlappingHadamard => 6.0 * m2,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Direct, allocation-heavy transcription of the total variance's
    /// definition, to check the three-region kernel against.
    fn total_by_definition(x: &[f64], m: usize) -> f64 {
        let n = x.len();
        let mut ext: Vec<f64> = (1..n - 1).rev().map(|k| 2.0 * x[0] - x[k]).collect();
        let off = ext.len();
        ext.extend_from_slice(x);
        ext.extend((1..n - 1).map(|k| 2.0 * x[n - 1] - x[n - 1 - k]));
        let s: f64 = (1..n - 1)
            .map(|i| {
                let c = off + i;
                let d = ext[c - m] - 2.0 * ext[c] + ext[c + m];
                d * d
            })
            .sum();
        s / (n - 2) as f64
    }

    #[test]
    fn fused_sweep_equals_one_factor_at_a_time() {
        let x: Vec<f64> = (0..(3 * TASK + 777))
            .map(|i| (i as f64 * 0.013).sin() * 5.0)
            .collect();
        let ms = [1, 2, 3, 64, 1000, 7000, TASK + 5];
        for kind in [Kind::Overlapping, Kind::OverlappingHadamard, Kind::Total] {
            let ok: Vec<usize> = ms
                .iter()
                .copied()
                .filter(|&m| kind.terms(x.len(), m).is_some())
                .collect();
            let fused = mean_squares(&x, &ok, kind);
            for (&m, (v, n)) in ok.iter().zip(&fused) {
                let (w, k) = mean_square(&x, m, kind).unwrap();
                assert_eq!(*n, k);
                assert!((v - w).abs() <= 1e-12 * w, "{kind:?} m={m}: {v} vs {w}");
            }
        }
    }

    #[test]
    fn total_matches_definition() {
        let x: Vec<f64> = (0..57)
            .map(|i| f64::from((i * 7919) % 101) * 0.37)
            .collect();
        for m in 1..=28 {
            let (got, _) = mean_square(&x, m, Kind::Total).unwrap();
            let want = total_by_definition(&x, m);
            assert!((got - want).abs() <= 1e-12 * want, "m={m}: {got} vs {want}");
        }
    }

    #[test]
    fn modified_matches_direct_double_sum() {
        let x: Vec<f64> = (0..200).map(|i| f64::from((i * 31) % 17) - 8.0).collect();
        for m in [1, 2, 3, 7, 20, 66] {
            let (got, n) = mean_square(&x, m, Kind::Modified).unwrap();
            let mut s = 0.0;
            for j in 0..n {
                let w: f64 = (j..j + m)
                    .map(|i| x[i + 2 * m] - 2.0 * x[i + m] + x[i])
                    .sum();
                s += w * w;
            }
            let want = s / n as f64;
            assert!((got - want).abs() <= 1e-12 * want.max(1.0), "m={m}");
        }
    }

    #[test]
    fn lanes_and_remainders_agree_with_a_plain_loop() {
        let x: Vec<f64> = (0..BLOCK + 37).map(|i| (i as f64 * 0.7).sin()).collect();
        for m in [1, 3, 64] {
            let n = x.len() - 3 * m;
            let plain: f64 = (0..n)
                .map(|i| {
                    let v = x[i + 3 * m] - 3.0 * x[i + 2 * m] + 3.0 * x[i + m] - x[i];
                    v * v
                })
                .sum::<f64>()
                / n as f64;
            let (got, _) = mean_square(&x, m, Kind::OverlappingHadamard).unwrap();
            assert!((got - plain).abs() <= 1e-12 * plain);
        }
    }
}
