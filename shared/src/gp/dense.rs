//! Fixed-size dense linear algebra on the stack, for the fast fit.
//!
//! Why: the fast fit ([`super::fast`]) evaluates the likelihood a few hundred times per
//! window, on windows of at most sixteen samples. Heap matrices would cost an
//! allocation per evaluation, which on a five-sample window is as dear as the arithmetic.
//! Arrays of a fixed size `M` on the stack (8 for
//! the default five-sample window, 16 for the longest a config allows) hold the window;
//! the loops run over the window's `n` only. The Cholesky factorisation and the triangular solves do
//! the operations of [`super::posterior`]'s in the same order, so a plain factorisation
//! succeeds or fails exactly where the reference's does, and the jitter rule of
//! [`super::posterior::JITTER_FACTORS`] is applied the same way.

// Index loops are the clearest way to write the small dense linear algebra below.
#![allow(clippy::needless_range_loop)]

use super::posterior::JITTER_FACTORS;

/// A square matrix of `M` rows, row-major, of which the leading `n x n` block is used.
pub(crate) type Square<const M: usize> = [[f64; M]; M];

/// A vector of `M` entries, of which the first `n` are used.
pub(crate) type Vector<const M: usize> = [f64; M];

/// The zero matrix.
pub(crate) const fn zero<const M: usize>() -> Square<M> {
    [[0.0; M]; M]
}

/// Plain lower Cholesky factor of the leading `n x n` block of `a` into `l` (lower
/// triangle); `false` unless every pivot is finite and strictly positive.
pub(crate) fn cholesky<const M: usize>(a: &Square<M>, n: usize, l: &mut Square<M>) -> bool {
    for j in 0..n {
        let mut d = a[j][j];
        for k in 0..j {
            d -= l[j][k] * l[j][k];
        }
        if !(d.is_finite() && d > 0.0) {
            return false;
        }
        let d = d.sqrt();
        l[j][j] = d;
        for i in (j + 1)..n {
            let mut s = a[i][j];
            for k in 0..j {
                s -= l[i][k] * l[j][k];
            }
            l[i][j] = s / d;
        }
    }
    true
}

/// Cholesky of `a` with the reference's jitter rule: plain first, then
/// [`JITTER_FACTORS`] times the mean diagonal, the first that succeeds. Returns the
/// jitter used, or `None` if even the largest fails.
pub(crate) fn cholesky_with_jitter<const M: usize>(
    a: &Square<M>,
    n: usize,
    l: &mut Square<M>,
) -> Option<f64> {
    if cholesky(a, n, l) {
        return Some(0.0);
    }
    let mean_diag = (0..n).map(|i| a[i][i]).sum::<f64>() / n as f64;
    if !mean_diag.is_finite() || mean_diag <= 0.0 {
        return None;
    }
    for factor in JITTER_FACTORS {
        let jitter = factor * mean_diag;
        let mut b = *a;
        for i in 0..n {
            b[i][i] += jitter;
        }
        if cholesky(&b, n, l) {
            return Some(jitter);
        }
    }
    None
}

/// Solves `L x = b` in place (forward substitution), `x` holding `b`.
pub(crate) fn solve_lower<const M: usize>(l: &Square<M>, n: usize, x: &mut Vector<M>) {
    for i in 0..n {
        let mut s = x[i];
        for k in 0..i {
            s -= l[i][k] * x[k];
        }
        x[i] = s / l[i][i];
    }
}

/// Solves `L^T x = b` in place (back substitution), `x` holding `b`.
pub(crate) fn solve_upper_transposed<const M: usize>(l: &Square<M>, n: usize, x: &mut Vector<M>) {
    for i in (0..n).rev() {
        let mut s = x[i];
        for k in (i + 1)..n {
            s -= l[k][i] * x[k];
        }
        x[i] = s / l[i][i];
    }
}

/// `(L L^T)^-1` from the lower Cholesky factor `L`, through `L^-1` (symmetric result,
/// both triangles written).
pub(crate) fn inverse_from_cholesky<const M: usize>(l: &Square<M>, n: usize, out: &mut Square<M>) {
    // Lower-triangular inverse, column by column.
    let mut li = zero::<M>();
    for j in 0..n {
        li[j][j] = 1.0 / l[j][j];
        for i in (j + 1)..n {
            let mut s = 0.0;
            for k in j..i {
                s -= l[i][k] * li[k][j];
            }
            li[i][j] = s / l[i][i];
        }
    }
    // (L L^T)^-1 = L^-T L^-1: entry (i, j) sums over k >= max(i, j).
    for i in 0..n {
        for j in 0..=i {
            let mut s = 0.0;
            for k in i..n {
                s += li[k][i] * li[k][j];
            }
            out[i][j] = s;
            out[j][i] = s;
        }
    }
}

/// `a b` of the leading `n x n` blocks.
pub(crate) fn mul<const M: usize>(a: &Square<M>, b: &Square<M>, n: usize, out: &mut Square<M>) {
    for i in 0..n {
        for j in 0..n {
            let mut s = 0.0;
            for k in 0..n {
                s += a[i][k] * b[k][j];
            }
            out[i][j] = s;
        }
    }
}

/// `a x` of the leading block and vector.
pub(crate) fn mul_vec<const M: usize>(a: &Square<M>, x: &Vector<M>, n: usize) -> Vector<M> {
    let mut out = [0.0; M];
    for i in 0..n {
        let mut s = 0.0;
        for k in 0..n {
            s += a[i][k] * x[k];
        }
        out[i] = s;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spd(n: usize) -> Square<16> {
        let mut a = zero::<16>();
        for i in 0..n {
            for j in 0..n {
                a[i][j] = (-0.3 * (i as f64 - j as f64).powi(2)).exp();
            }
            a[i][i] += 0.1;
        }
        a
    }

    #[test]
    fn inverse_times_matrix_is_identity() {
        for n in 1..=16 {
            let a = spd(n);
            let mut l = zero::<16>();
            assert_eq!(cholesky_with_jitter(&a, n, &mut l), Some(0.0));
            let mut inv = zero::<16>();
            inverse_from_cholesky(&l, n, &mut inv);
            let mut p = zero::<16>();
            mul(&a, &inv, n, &mut p);
            for i in 0..n {
                for j in 0..n {
                    let want = if i == j { 1.0 } else { 0.0 };
                    assert!(
                        (p[i][j] - want).abs() < 1e-9,
                        "n {n} ({i}, {j}) {}",
                        p[i][j]
                    );
                }
            }
            let mut x = [0.0; 16];
            x[..n]
                .iter_mut()
                .enumerate()
                .for_each(|(i, v)| *v = i as f64 - 2.0);
            let b = mul_vec(&a, &x, n);
            let mut y = b;
            solve_lower(&l, n, &mut y);
            solve_upper_transposed(&l, n, &mut y);
            assert!((0..n).all(|i| (y[i] - x[i]).abs() < 1e-9), "n {n}");
        }
    }

    #[test]
    fn singular_matrix_takes_the_jitter() {
        let mut a = zero::<16>();
        for i in 0..3 {
            for j in 0..3 {
                a[i][j] = 1.0;
            }
        }
        let mut l = zero::<16>();
        assert!(!cholesky(&a, 3, &mut l));
        let jitter = cholesky_with_jitter(&a, 3, &mut l).unwrap();
        assert!(jitter > 0.0 && jitter <= 1e-4);
    }
}
