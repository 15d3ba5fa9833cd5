//! Small dense linear algebra for the filters: row-major `f64` slices of a
//! few rows (states up to about 8), products into caller-owned buffers so
//! that no step of a filter allocates, and the Cholesky factor of a
//! symmetric positive (semi-)definite matrix.
//!
//! A matrix of `m` rows and `n` columns is a slice of `m * n` values, entry
//! `(i, j)` at `i * n + j`.

/// `out = a b`, with `a` `m x n`, `b` `n x l`, `out` `m x l`.
pub fn mul(a: &[f64], b: &[f64], m: usize, n: usize, l: usize, out: &mut [f64]) {
    for i in 0..m {
        for j in 0..l {
            let mut s = 0.0;
            for t in 0..n {
                s += a[i * n + t] * b[t * l + j];
            }
            out[i * l + j] = s;
        }
    }
}

/// `out = a b'`, with `a` `m x n`, `b` `l x n`, `out` `m x l`.
pub fn mul_bt(a: &[f64], b: &[f64], m: usize, n: usize, l: usize, out: &mut [f64]) {
    for i in 0..m {
        for j in 0..l {
            let mut s = 0.0;
            for t in 0..n {
                s += a[i * n + t] * b[j * n + t];
            }
            out[i * l + j] = s;
        }
    }
}

/// `out = a v`, with `a` `m x n` and `v` of length `n`.
pub fn mul_vec(a: &[f64], v: &[f64], m: usize, n: usize, out: &mut [f64]) {
    for i in 0..m {
        let mut s = 0.0;
        for t in 0..n {
            s += a[i * n + t] * v[t];
        }
        out[i] = s;
    }
}

/// `a = (a + a') / 2` for a square `n x n` matrix.
pub fn symmetrize(a: &mut [f64], n: usize) {
    for i in 0..n {
        for j in (i + 1)..n {
            let m = 0.5 * (a[i * n + j] + a[j * n + i]);
            a[i * n + j] = m;
            a[j * n + i] = m;
        }
    }
}

/// Largest `|a_ij - a_ji|` relative to the largest `|a_ij|` (0 for a zero
/// matrix).
#[must_use]
pub fn asymmetry(a: &[f64], n: usize) -> f64 {
    let scale = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if scale == 0.0 {
        return 0.0;
    }
    let mut worst = 0.0f64;
    for i in 0..n {
        for j in (i + 1)..n {
            worst = worst.max((a[i * n + j] - a[j * n + i]).abs());
        }
    }
    worst / scale
}

/// `a[i][j] - sum_{t < j} L[i][t] L[j][t]`: what column `j` of a Cholesky
/// factor still has to account for at row `i` (`i >= j`), summed in the
/// order the factorisations below always used.
#[inline]
fn residual(a: &[f64], l: &[f64], n: usize, i: usize, j: usize) -> f64 {
    let mut s = a[i * n + j];
    for t in 0..j {
        s -= l[i * n + t] * l[j * n + t];
    }
    s
}

/// Lower Cholesky factor `L` (`a = L L'`) of a symmetric positive definite
/// `n x n` matrix into `l` (its upper triangle zeroed). `false` when a pivot
/// is not positive and finite: `a` is not positive definite.
pub fn cholesky(a: &[f64], n: usize, l: &mut [f64]) -> bool {
    l[..n * n].fill(0.0);
    for j in 0..n {
        let d = residual(a, l, n, j, j);
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        let djj = d.sqrt();
        l[j * n + j] = djj;
        for i in (j + 1)..n {
            let s = residual(a, l, n, i, j);
            l[i * n + j] = s / djj;
        }
    }
    true
}

/// A lower factor `L` with `a = L L'` of a symmetric positive
/// *semi*-definite matrix: a pivot within `1e-12` of the largest diagonal
/// entry of zero (or below) is taken as an exact zero and its column left
/// zero. `false` when a pivot is clearly negative (`a` is not positive
/// semi-definite) or not finite. Used to draw `N(0, a)` samples as `L xi`
/// when `a` is singular, as the process noise of a companion-form AR(p)
/// model is.
pub fn psd_factor(a: &[f64], n: usize, l: &mut [f64]) -> bool {
    let scale = (0..n).fold(0.0f64, |m, i| m.max(a[i * n + i].abs()));
    let tol = 1e-12 * scale;
    l[..n * n].fill(0.0);
    for j in 0..n {
        let d = residual(a, l, n, j, j);
        if !d.is_finite() || d < -1e-10 * scale {
            return false;
        }
        if d <= tol {
            // A zero pivot: the rest of the column must vanish too.
            for i in (j + 1)..n {
                let s = residual(a, l, n, i, j);
                if s.abs() > 1e-6 * scale {
                    return false;
                }
            }
            continue;
        }
        let djj = d.sqrt();
        l[j * n + j] = djj;
        for i in (j + 1)..n {
            let s = residual(a, l, n, i, j);
            l[i * n + j] = s / djj;
        }
    }
    true
}

/// Solves `L y = b` in place (`L` lower triangular `n x n`, nonzero
/// diagonal).
pub fn forward(l: &[f64], n: usize, b: &mut [f64]) {
    for i in 0..n {
        let mut s = b[i];
        for t in 0..i {
            s -= l[i * n + t] * b[t];
        }
        b[i] = s / l[i * n + i];
    }
}

/// Solves `L' y = b` in place.
pub fn backward_t(l: &[f64], n: usize, b: &mut [f64]) {
    for i in (0..n).rev() {
        let mut s = b[i];
        for t in (i + 1)..n {
            s -= l[t * n + i] * b[t];
        }
        b[i] = s / l[i * n + i];
    }
}

/// Solves `(L L') X = B` in place for `B` of `n` rows and `m` columns, given
/// the Cholesky factor `L`; `col` is scratch of length `n`.
pub fn chol_solve(l: &[f64], n: usize, b: &mut [f64], m: usize, col: &mut [f64]) {
    for j in 0..m {
        for i in 0..n {
            col[i] = b[i * m + j];
        }
        forward(l, n, col);
        backward_t(l, n, col);
        for i in 0..n {
            b[i * m + j] = col[i];
        }
    }
}

/// `ln det(L L') = 2 sum ln L_ii`.
#[must_use]
pub fn chol_logdet(l: &[f64], n: usize) -> f64 {
    (0..n).map(|i| 2.0 * l[i * n + i].ln()).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_reproduces_the_matrix_and_solves() {
        let a = [4.0, 2.0, 0.4, 2.0, 5.0, 1.0, 0.4, 1.0, 3.0];
        let mut l = [0.0; 9];
        assert!(cholesky(&a, 3, &mut l));
        let mut back = [0.0; 9];
        mul_bt(&l, &l, 3, 3, 3, &mut back);
        for (x, y) in a.iter().zip(&back) {
            assert!((x - y).abs() < 1e-14);
        }
        // Solve A x = b and check A x - b.
        let b = [1.0, -2.0, 0.5];
        let mut x = b;
        let mut col = [0.0; 3];
        chol_solve(&l, 3, &mut x, 1, &mut col);
        let mut ax = [0.0; 3];
        mul_vec(&a, &x, 3, 3, &mut ax);
        for (u, v) in ax.iter().zip(&b) {
            assert!((u - v).abs() < 1e-14);
        }
        // det = 4 (15 - 1) - 2 (6 - 0.4) + 0.4 (2 - 2) = 44.8
        assert!((chol_logdet(&l, 3) - 44.8f64.ln()).abs() < 1e-13);
    }

    #[test]
    fn cholesky_rejects_indefinite_and_psd_factor_takes_singular() {
        let indefinite = [1.0, 2.0, 2.0, 1.0];
        let mut l = [0.0; 4];
        assert!(!cholesky(&indefinite, 2, &mut l));
        assert!(!psd_factor(&indefinite, 2, &mut l));
        // The process noise of an AR(2) in companion form: diag(q, 0).
        let singular = [2.0, 0.0, 0.0, 0.0];
        assert!(!cholesky(&singular, 2, &mut l));
        assert!(psd_factor(&singular, 2, &mut l));
        assert_eq!(l, [2f64.sqrt(), 0.0, 0.0, 0.0]);
    }
}
