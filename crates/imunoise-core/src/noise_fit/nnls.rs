//! Lawson-Hanson non-negative least squares for small dense problems.
//!
//! Minimises `|A x - b|_2` subject to `x >= 0` for an `m x n` matrix with a
//! few columns (`n` up to about 16) and up to a few thousand rows, by the
//! active-set method of Lawson & Hanson (*Solving Least Squares Problems*,
//! 1974, ch. 23). The columns are split into a free set `P` (`x_j > 0`) and
//! an active set `Z` (`x_j = 0`). Each outer step moves into `P` the column
//! of `Z` with the largest dual `w_j = a_j . (b - A x)` (the steepest
//! descent of the objective), solves the unconstrained least squares on
//! `P`, and, while that solution has a non-positive entry, steps back along
//! the segment towards it to the first boundary and moves the columns that
//! reach zero to `Z`. It stops when every dual of `Z` is `<= 0`: the
//! Karush-Kuhn-Tucker conditions (gradient zero on `P`, `A' (A x - b) >= 0`
//! on `Z`). Each least-squares solve is a fresh Householder QR of the free
//! columns (at most `n` of them; no normal equations, whose condition number
//! is the square of the matrix's).
//!
//! A matrix is a column-major slice: entry `(i, j)` of an `m`-row matrix is
//! `a[j * m + i]`.
//!
//! ```
//! use imunoise_core::noise_fit::nnls;
//!
//! // Columns (1, 1, 0) and (0, 0, 1); b = (2, 1, 1): x = (1.5, 1).
//! let a = [1.0, 1.0, 0.0, 0.0, 0.0, 1.0];
//! let x = nnls::solve(&a, 3, &[2.0, 1.0, 1.0], 10);
//! assert!((x[0] - 1.5).abs() < 1e-15 && (x[1] - 1.0).abs() < 1e-15);
//! // b = (-1, -1, -1): every column points away, x = 0.
//! assert_eq!(nnls::solve(&a, 3, &[-1.0, -1.0, -1.0], 10), vec![0.0, 0.0]);
//! ```

/// A candidate column whose Householder diagonal is below this fraction of
/// its norm is taken as dependent on the free columns and not moved in.
const DEPENDENT: f64 = 1e-12;

/// The non-negative least-squares solution `x` (length `a.len() / rows`) of
/// the column-major `rows x n` matrix `a` and the `rows`-vector `b`.
///
/// `max_iter` bounds the number of least-squares solves (outer and inner
/// steps together); the method ends in finitely many steps, so the bound
/// is only a guard, and on reaching it the current feasible iterate is
/// returned.
///
/// # Panics
///
/// When `a.len()` is not a multiple of `rows` or `b.len() != rows`.
#[must_use]
pub fn solve(a: &[f64], rows: usize, b: &[f64], max_iter: usize) -> Vec<f64> {
    solve_from(a, rows, b, max_iter, &[]).0
}

/// [`solve`] started from a guess of the free set, `guess` (column
/// indices, each once): the solution and its free set, in the order the
/// columns entered.
///
/// A sequence of close problems (the steps of a reweighted fit) usually
/// ends each with the same free set; started from it, the method makes one
/// least-squares solve and checks the duals instead of building the set
/// column by column. The guess is taken only when the unconstrained
/// solution on it is positive (a feasible start with zero gradient on the
/// free set, where the method's invariant holds); otherwise the solve
/// starts from `x = 0` as [`solve`] does. The solution is the same either
/// way, up to rounding: the free set's columns are factored in another
/// order.
///
/// # Panics
///
/// As [`solve`].
#[must_use]
pub fn solve_from(
    a: &[f64],
    rows: usize,
    b: &[f64],
    max_iter: usize,
    guess: &[usize],
) -> (Vec<f64>, Vec<usize>) {
    assert!(rows > 0 && a.len().is_multiple_of(rows) && b.len() == rows);
    let n = a.len() / rows;
    let col = |j: usize| &a[j * rows..(j + 1) * rows];
    let b_norm = norm(b);
    let col_max = (0..n).map(|j| norm(col(j))).fold(0.0, f64::max);
    // Duals below this are rounding: A' r carries errors of about
    // eps |a_j| |b| per row.
    let tol = 10.0 * f64::EPSILON * rows.max(n) as f64 * b_norm * col_max;
    let mut x = vec![0.0; n];
    let mut free: Vec<usize> = Vec::with_capacity(n);
    let mut residual = b.to_vec();
    let mut work = Work::new(rows, n);
    let mut steps = 0;
    if !guess.is_empty() && guess.len() <= n && guess.iter().all(|&j| j < n) {
        steps += 1;
        if let Some(s) =
            least_squares(&mut work, a, rows, guess, b).filter(|s| s.iter().all(|&v| v > 0.0))
        {
            free.extend_from_slice(guess);
            for (&j, &sj) in free.iter().zip(&s) {
                x[j] = sj;
                axpy(-sj, col(j), &mut residual);
            }
        }
    }
    while free.len() < n && steps < max_iter {
        // Duals of the active set, best first.
        let mut cand: Vec<(usize, f64)> = (0..n)
            .filter(|j| !free.contains(j))
            .map(|j| (j, dot(col(j), &residual)))
            .filter(|&(_, w)| w > tol)
            .collect();
        cand.sort_by(|p, q| q.1.total_cmp(&p.1));
        // The first candidate whose least-squares coefficient comes out
        // positive enters (in exact arithmetic the best one always does).
        let mut entered = None;
        for &(j, _) in &cand {
            free.push(j);
            steps += 1;
            match least_squares(&mut work, a, rows, &free, b) {
                Some(s) if *s.last().expect("free is not empty") > 0.0 => {
                    entered = Some(s);
                    break;
                }
                _ => {
                    free.pop();
                }
            }
        }
        let Some(mut s) = entered else { break };
        // Step back towards s until every free coefficient is positive.
        while s.iter().any(|&v| v <= 0.0) && steps < max_iter {
            let (mut alpha, mut hit) = (f64::INFINITY, 0);
            for (k, (&j, &sk)) in free.iter().zip(&s).enumerate() {
                if sk <= 0.0 {
                    let t = x[j] / (x[j] - sk);
                    if t < alpha {
                        (alpha, hit) = (t, k);
                    }
                }
            }
            for (&j, &sk) in free.iter().zip(&s) {
                x[j] += alpha * (sk - x[j]);
            }
            x[free[hit]] = 0.0;
            free.retain(|&j| {
                let keep = x[j] > 0.0;
                if !keep {
                    x[j] = 0.0;
                }
                keep
            });
            steps += 1;
            s = least_squares(&mut work, a, rows, &free, b)
                .expect("a subset of independent columns");
        }
        for (&j, &sk) in free.iter().zip(&s) {
            x[j] = sk;
        }
        residual.copy_from_slice(b);
        for &j in &free {
            axpy(-x[j], col(j), &mut residual);
        }
    }
    (x, free)
}

/// Buffers of [`least_squares`], kept across the solves of one NNLS: the
/// columns being factored, the transformed right-hand side, the
/// reflector and the diagonal of `R`.
struct Work {
    q: Vec<f64>,
    y: Vec<f64>,
    v: Vec<f64>,
    diag: Vec<f64>,
}

impl Work {
    fn new(rows: usize, n: usize) -> Work {
        Work {
            q: Vec::with_capacity(rows * n),
            y: Vec::with_capacity(rows),
            v: vec![0.0; rows],
            diag: Vec::with_capacity(n),
        }
    }
}

/// Unconstrained least squares on the columns `cols` of `a` (in that
/// order), by Householder QR; `None` when a column is dependent on the
/// ones before it.
fn least_squares(
    work: &mut Work,
    a: &[f64],
    rows: usize,
    cols: &[usize],
    b: &[f64],
) -> Option<Vec<f64>> {
    let k = cols.len();
    if k > rows {
        return None;
    }
    let Work { q, y, v, diag } = work;
    q.clear();
    for &j in cols {
        q.extend_from_slice(&a[j * rows..(j + 1) * rows]);
    }
    y.clear();
    y.extend_from_slice(b);
    diag.clear();
    for j in 0..k {
        let c = &q[j * rows..(j + 1) * rows];
        let full = norm(c);
        let sub = norm(&c[j..]);
        if sub <= DEPENDENT * full || full == 0.0 {
            return None;
        }
        // Reflector v = c[j..] - alpha e_1 with alpha of the sign opposite
        // to c[j] (no cancellation), mapping c[j..] onto alpha e_1.
        let alpha = if c[j] > 0.0 { -sub } else { sub };
        let v = &mut v[j..];
        v.copy_from_slice(&c[j..]);
        v[0] -= alpha;
        let vv = dot(v, v);
        diag.push(alpha);
        let reflect = |z: &mut [f64]| {
            let t = 2.0 * dot(v, z) / vv;
            axpy(-t, v, z);
        };
        for l in j + 1..k {
            reflect(&mut q[l * rows + j..(l + 1) * rows]);
        }
        reflect(&mut y[j..]);
    }
    // Back substitution R s = (Q' b)[..k], R[i][l] = q[l * rows + i].
    let mut s = vec![0.0; k];
    for i in (0..k).rev() {
        let mut t = y[i];
        for l in i + 1..k {
            t -= q[l * rows + i] * s[l];
        }
        s[i] = t / diag[i];
    }
    Some(s)
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The 2-norm: the plain sum of squares where it is safely inside the
/// range of normal numbers (every square that matters is then exact to
/// rounding), else scaled by the largest entry, so that squares of 1e-200
/// or 1e200 do not under/overflow.
fn norm(a: &[f64]) -> f64 {
    let plain: f64 = a.iter().map(|v| v * v).sum();
    if plain.is_finite() && plain > 1e-290 {
        return plain.sqrt();
    }
    let big = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if big == 0.0 || !big.is_finite() {
        return big;
    }
    big * a.iter().map(|v| (v / big) * (v / big)).sum::<f64>().sqrt()
}

fn axpy(t: f64, x: &[f64], y: &mut [f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += t * xi;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_xoshiro::Xoshiro256PlusPlus;

    fn matvec(a: &[f64], rows: usize, x: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; rows];
        for (j, &xj) in x.iter().enumerate() {
            axpy(xj, &a[j * rows..(j + 1) * rows], &mut out);
        }
        out
    }

    /// Gradient of `|A x - b|^2 / 2`: `A' (A x - b)`.
    fn gradient(a: &[f64], rows: usize, b: &[f64], x: &[f64]) -> Vec<f64> {
        let mut r = matvec(a, rows, x);
        axpy(-1.0, b, &mut r);
        (0..x.len())
            .map(|j| dot(&a[j * rows..(j + 1) * rows], &r))
            .collect()
    }

    fn random(rng: &mut Xoshiro256PlusPlus, len: usize) -> Vec<f64> {
        (0..len).map(|_| rng.random::<f64>() * 2.0 - 1.0).collect()
    }

    #[test]
    fn positive_unconstrained_solution_is_returned() {
        // b = A x0 + small noise with x0 > 0: the unconstrained solution
        // (from the normal equations, solved independently by Cramer's
        // rule on 2 x 2) is positive and must be what NNLS returns.
        let rows = 7;
        let a: Vec<f64> = (0..rows)
            .map(|i| 1.0 + i as f64)
            .chain((0..rows).map(|i| ((i * i) as f64).sqrt()))
            .collect();
        let x0 = [0.7, 2.5];
        let mut b = matvec(&a, rows, &x0);
        for (i, bi) in b.iter_mut().enumerate() {
            *bi += 1e-3 * if i % 2 == 0 { 1.0 } else { -1.0 };
        }
        let (c0, c1) = (&a[..rows], &a[rows..]);
        let (g00, g01, g11) = (dot(c0, c0), dot(c0, c1), dot(c1, c1));
        let (r0, r1) = (dot(c0, &b), dot(c1, &b));
        let det = g00 * g11 - g01 * g01;
        let ls = [(r0 * g11 - r1 * g01) / det, (g00 * r1 - g01 * r0) / det];
        assert!(ls[0] > 0.0 && ls[1] > 0.0);
        let x = solve(&a, rows, &b, 20);
        for (xi, li) in x.iter().zip(ls) {
            assert!((xi - li).abs() <= 1e-12 * li, "{x:?} vs {ls:?}");
        }
    }

    #[test]
    fn kkt_conditions_hold_on_random_problems() {
        // Free set: gradient zero (to rounding); active set: gradient >= 0.
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
        let mut some_active = 0;
        for trial in 0..300 {
            let n = 1 + trial % 5;
            let rows = n + 2 + trial % 40;
            let a = random(&mut rng, rows * n);
            let b = random(&mut rng, rows);
            let x = solve(&a, rows, &b, 50 * n);
            let g = gradient(&a, rows, &b, &x);
            let scale = norm(&b)
                * (0..n)
                    .map(|j| norm(&a[j * rows..(j + 1) * rows]))
                    .sum::<f64>();
            for (xj, gj) in x.iter().zip(&g) {
                assert!(*xj >= 0.0);
                if *xj > 0.0 {
                    assert!(
                        gj.abs() <= 1e-12 * scale,
                        "trial {trial}: free gradient {gj}"
                    );
                } else {
                    assert!(*gj >= -1e-12 * scale, "trial {trial}: active gradient {gj}");
                    some_active += 1;
                }
            }
        }
        // Random signs put about half the coefficients on the boundary.
        assert!(some_active > 200, "{some_active}");
    }

    #[test]
    fn a_warm_start_gives_the_cold_solution() {
        // From the solution's own free set (in reverse order: it is taken
        // as it is, and kept, when the warm start is used), from a wrong
        // set, from all columns (refused where their least squares has a
        // negative entry: cold start) and from an out-of-range guess: the
        // same solution to rounding.
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
        let (rows, n) = (30, 5);
        let mut warm_taken = 0;
        for trial in 0..200 {
            let a = random(&mut rng, rows * n);
            let b = random(&mut rng, rows);
            let (cold, set) = solve_from(&a, rows, &b, 200, &[]);
            let on: Vec<usize> = (0..n).filter(|&j| cold[j] > 0.0).collect();
            let mut sorted = set.clone();
            sorted.sort_unstable();
            assert_eq!(sorted, on, "trial {trial}");
            let reversed: Vec<usize> = set.iter().rev().copied().collect();
            let off: Vec<usize> = (0..n).filter(|&j| cold[j] == 0.0).collect();
            for guess in [reversed.clone(), off, vec![0, 1, 2, 3, 4], vec![7]] {
                let (warm, free) = solve_from(&a, rows, &b, 200, &guess);
                for (w, c) in warm.iter().zip(&cold) {
                    assert!(
                        (w - c).abs() <= 1e-12 * (1.0 + c.abs()),
                        "trial {trial} {guess:?}"
                    );
                }
                if guess == reversed && set.len() > 1 {
                    assert_eq!(free, reversed, "trial {trial}: the warm start was not used");
                    warm_taken += 1;
                }
            }
        }
        assert!(warm_taken > 100, "{warm_taken}");
    }

    #[test]
    fn nnls_is_the_best_over_every_support() {
        // The solution beats (or ties) the clipped least squares of every
        // subset of columns: exhaustive check on 4 columns.
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        let (rows, n) = (12, 4);
        for _ in 0..50 {
            let a = random(&mut rng, rows * n);
            let b = random(&mut rng, rows);
            let x = solve(&a, rows, &b, 200);
            let obj = |x: &[f64]| {
                let mut r = matvec(&a, rows, x);
                axpy(-1.0, &b, &mut r);
                dot(&r, &r)
            };
            let best = obj(&x);
            for bits in 1u32..16 {
                let cols: Vec<usize> = (0..n).filter(|j| bits >> j & 1 == 1).collect();
                let s = least_squares(&mut Work::new(rows, n), &a, rows, &cols, &b).unwrap();
                if s.iter().all(|&v| v >= 0.0) {
                    let mut full = vec![0.0; n];
                    for (&j, &v) in cols.iter().zip(&s) {
                        full[j] = v;
                    }
                    assert!(best <= obj(&full) * (1.0 + 1e-12));
                }
            }
        }
    }

    #[test]
    fn columns_spanning_decades_and_dependent_columns() {
        // Allan-like basis 3/t^2, 1/t, 1, t/3, t^2/2 over t = 2^-5 .. 2^12,
        // scaled to unit columns: b from known positive x is recovered.
        let t: Vec<f64> = (-5..=12).map(|e| 2f64.powi(e)).collect();
        let rows = t.len();
        let mut a: Vec<f64> = Vec::new();
        for j in 0..5 {
            let c: Vec<f64> = t
                .iter()
                .map(|&t| [3.0 / (t * t), 1.0 / t, 1.0, t / 3.0, t * t / 2.0][j])
                .collect();
            let s = norm(&c);
            a.extend(c.iter().map(|v| v / s));
        }
        let x0 = [0.3, 1.0, 0.2, 0.05, 0.01];
        let b = matvec(&a, rows, &x0);
        let x = solve(&a, rows, &b, 250);
        for (xi, x0i) in x.iter().zip(x0) {
            assert!((xi - x0i).abs() < 1e-8, "{x:?}");
        }
        // A repeated column: the solution is still optimal and finite.
        let mut dup = a[..2 * rows].to_vec();
        dup.extend_from_slice(&a[rows..2 * rows]);
        let x = solve(&dup, rows, &b, 150);
        let g = gradient(&dup, rows, &b, &x);
        assert!(x.iter().all(|v| v.is_finite() && *v >= 0.0));
        assert!(g.iter().all(|&gj| gj >= -1e-9 * norm(&b)), "{g:?}");
    }

    #[test]
    fn zero_right_hand_side_gives_zero() {
        assert_eq!(solve(&[1.0, 2.0, 3.0], 3, &[0.0; 3], 3), vec![0.0]);
    }
}
