//! Dense factorisations of the dual active-set method.
//!
//! - [`cholesky_inverse`]: `H = L L'` and the explicit inverse factor `L^{-1}`, which is
//!   also the starting `J = L^{-T}` (a row-major `L^{-1}` has the memory layout of a
//!   column-major `L^{-T}`).
//! - [`Factor`]: the pair `(J, R)` of Goldfarb and Idnani for the `q` active normals
//!   `N` (columns): `L^{-1} N = Q [R; 0]` with `Q` orthogonal and `R` upper triangular,
//!   and `J = L^{-T} Q`, so that `J' H J = I`. `J = [J1 | J2]` splits after column `q`:
//!   `J2` spans the null space of `N'` in the `H` metric and `J1 R^{-T}` maps
//!   active-row residuals to primal corrections. Adding a normal rotates `J` with
//!   Givens rotations from the bottom of `d = J' a` up to row `q`; dropping the normal
//!   in position `k` deletes column `k` of `R` and restores its triangle with Givens
//!   rotations on rows `k..q`, applied to the same columns of `J`. Both are `O(n^2)`.
//!
//! Storage is column-major (`m[col * n + row]`) so that every rotation of `J` and every
//! triangular solve with `R` runs over contiguous memory.

use super::simd::multiversion;

/// Why [`cholesky_inverse`] failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum CholeskyError {
    /// A pivot was not safely positive.
    NotPositiveDefinite,
    /// A non-finite number appeared.
    NonFinite,
}

/// Factors the symmetric `n×n` matrix `h` (row-major; only its lower triangle is read)
/// as `L L'` and returns `L^{-1}` row-major (lower triangular, zeros above).
///
/// A pivot must exceed `n * eps * max_k h_kk` (and be positive): matrices that are
/// singular to working precision are refused rather than factored into garbage.
pub(crate) fn cholesky_inverse(h: &[f64], n: usize) -> Result<Vec<f64>, CholeskyError> {
    if h.len() != n * n {
        return Err(CholeskyError::NonFinite);
    }
    let mut l = vec![0.0; n * n];
    let max_diag = (0..n).map(|k| h[k * n + k]).fold(0.0_f64, f64::max);
    if !(max_diag > 0.0) || !max_diag.is_finite() {
        return Err(CholeskyError::NotPositiveDefinite);
    }
    let pivot_floor = (n as f64) * f64::EPSILON * max_diag;
    // The envelope: row i of L is zero left of row i's first non-zero in H (Cholesky
    // fills in only to the right of it). Condensed step problems have many columns
    // whose only Hessian entry is the diagonal (the binaries' regularisation), so the
    // products below skip most of the triangle. Skipping exact zeros does not change
    // any non-zero result.
    let first: Vec<usize> = (0..n)
        .map(|i| (0..i).find(|&k| h[i * n + k] != 0.0).unwrap_or(i))
        .collect();
    // Column by column: the entries below a pivot depend on earlier columns only, so
    // their sums run side by side (row by row, each entry would wait for the division
    // of its left neighbour). Each entry is the same sum in the same order either way.
    for j in 0..n {
        let dot_before = |l: &[f64], i: usize| {
            let from = first[i].max(first[j]);
            let (row_i, row_j) = (&l[i * n + from..i * n + j], &l[j * n + from..j * n + j]);
            row_i
                .iter()
                .zip(row_j)
                .fold(h[i * n + j], |s, (a, b)| s - a * b)
        };
        let s = dot_before(&l, j);
        if !s.is_finite() {
            return Err(CholeskyError::NonFinite);
        }
        if !(s > pivot_floor) {
            return Err(CholeskyError::NotPositiveDefinite);
        }
        let pivot = s.sqrt();
        l[j * n + j] = pivot;
        for i in (j + 1..n).filter(|&i| first[i] <= j) {
            l[i * n + j] = dot_before(&l, i) / pivot;
        }
    }
    // Invert the lower triangle row by row: L X = I, X lower triangular, so
    // `X_i = (e_i - sum_k L_ik X_k) / L_ii` over the rows k < i of X, from `first[i]`
    // (row i of L is zero left of it). Each entry's sum runs over k in increasing
    // order, as an entry-by-entry loop would; as row updates the products are
    // independent across the entries of a row (they vectorise) and the loads are
    // contiguous. Row k of X is zero right of k, so only its first k + 1 entries take
    // part.
    let mut inv = vec![0.0; n * n];
    for i in 0..n {
        let (done, rest) = inv.split_at_mut(i * n);
        let row = &mut rest[..=i];
        row[i] = 1.0;
        // Every update runs over the whole row (one loop length per row, which the
        // branch predictor learns): row k of X is stored with zeros right of k, so the
        // extra entries lose exact zeros.
        for k in first[i]..i {
            let lik = l[i * n + k];
            for (x, y) in row.iter_mut().zip(&done[k * n..=k * n + i]) {
                *x -= lik * y;
            }
        }
        let pivot = l[i * n + i];
        for x in row.iter_mut() {
            *x /= pivot;
        }
    }
    if super::simd::any_non_finite(&inv) {
        return Err(CholeskyError::NonFinite);
    }
    Ok(inv)
}

/// A Givens rotation `(c, s)` with `c x + s y = hypot(x, y)` and `-s x + c y = 0`.
/// The plain formula is used unless squaring could over- or underflow.
#[inline(always)]
fn givens(x: f64, y: f64) -> (f64, f64, f64) {
    let big = x.abs().max(y.abs());
    let h = if big > 1e-150 && big < 1e150 {
        (x * x + y * y).sqrt()
    } else {
        x.hypot(y)
    };
    let inv = 1.0 / h;
    (x * inv, y * inv, h)
}

/// `(x, y) <- (c x + s y, c y - s x)` elementwise over two equal-length slices.
#[inline(always)]
fn rotate(x: &mut [f64], y: &mut [f64], c: f64, s: f64) {
    for (xi, yi) in x.iter_mut().zip(y.iter_mut()) {
        let a = *xi;
        let b = *yi;
        *xi = c * a + s * b;
        *yi = c * b - s * a;
    }
}

/// The `(J, R)` factorisation of the active normals (see the module docs).
///
/// `nz[c]` bounds the non-zero rows of column `c` of `J` (rows `nz[c]..n` are exactly
/// zero). `J0 = L^{-T}` is upper triangular, and a rotation of two columns only fills
/// the rows where one of them is non-zero, so the first updates after a reset touch
/// only part of each column. The bound is exact bookkeeping, not an approximation.
#[derive(Clone, Debug)]
pub(crate) struct Factor {
    n: usize,
    q: usize,
    j: Vec<f64>,
    nz: Vec<usize>,
    r: Vec<f64>,
    /// `1 / R[k, k]`.
    r_inv_diag: Vec<f64>,
}

impl Factor {
    /// An empty factorisation (`q = 0`) with `J = j0` (column-major `n×n`).
    pub(crate) fn new(j0: &[f64], n: usize) -> Self {
        let nz = (0..n)
            .map(|c| {
                let col = &j0[c * n..(c + 1) * n];
                col.iter().rposition(|&v| v != 0.0).map_or(0, |k| k + 1)
            })
            .collect();
        Self {
            n,
            q: 0,
            j: j0.to_vec(),
            nz,
            r: vec![0.0; n * n],
            r_inv_diag: vec![0.0; n],
        }
    }

    /// Forgets every active normal: `q = 0`, `J = j0`, whose column bounds are `nz0`
    /// (what [`Factor::new`] made of `j0`: [`Factor::nz`] before any update). The
    /// caller keeps both, so that the copies warm starts make of a factorisation carry
    /// no `J0` of their own.
    pub(crate) fn reset(&mut self, j0: &[f64], nz0: &[usize]) {
        self.j.copy_from_slice(j0);
        self.nz.copy_from_slice(nz0);
        self.q = 0;
    }

    /// Becomes an exact copy of `other` (same dimension).
    pub(crate) fn copy_from(&mut self, other: &Factor) {
        self.q = other.q;
        self.j.copy_from_slice(&other.j);
        self.nz.copy_from_slice(&other.nz);
        self.r.copy_from_slice(&other.r);
        self.r_inv_diag.copy_from_slice(&other.r_inv_diag);
    }

    /// Number of variables.
    pub(crate) fn n(&self) -> usize {
        self.n
    }

    /// Number of active normals.
    pub(crate) fn q(&self) -> usize {
        self.q
    }

    /// `J`, column-major `n×n`.
    #[inline]
    pub(crate) fn j(&self) -> &[f64] {
        &self.j
    }

    /// Row bounds of the columns of `J` (see the type docs).
    #[inline]
    pub(crate) fn nz(&self) -> &[usize] {
        &self.nz
    }

    /// Column `c` of `J` (all `n` rows).
    #[cfg(test)]
    #[inline]
    pub(crate) fn j_col(&self, c: usize) -> &[f64] {
        &self.j[c * self.n..(c + 1) * self.n]
    }

    /// Column `c` of `J`, its possibly non-zero rows only.
    #[inline(always)]
    fn j_col_nz(&self, c: usize) -> &[f64] {
        &self.j[c * self.n..c * self.n + self.nz[c]]
    }

    /// `R[row, col]`.
    #[inline]
    fn r_at(&self, row: usize, col: usize) -> f64 {
        self.r[col * self.n + row]
    }

    /// Rotates columns `a < b` of `J` over their non-zero rows.
    #[inline(always)]
    fn rotate_columns(&mut self, a: usize, b: usize, c: f64, s: f64) {
        let n = self.n;
        let len = self.nz[a].max(self.nz[b]);
        self.nz[a] = len;
        self.nz[b] = len;
        // Over whole columns: rotations of one length are loops the branch predictor
        // knows (the rows from `len` on are zeros in both columns, and stay zeros,
        // possibly -0, which no kernel reads: they all stop at `nz`).
        let (left, right) = self.j.split_at_mut(b * n);
        rotate(&mut left[a * n..(a + 1) * n], &mut right[..n], c, s);
    }

    /// Swaps columns `a < b` of `J`.
    #[inline(always)]
    fn swap_columns(&mut self, a: usize, b: usize) {
        let n = self.n;
        let len = self.nz[a].max(self.nz[b]);
        self.nz.swap(a, b);
        let (left, right) = self.j.split_at_mut(b * n);
        left[a * n..a * n + len].swap_with_slice(&mut right[..len]);
    }

    multiversion! {
        /// `zstep = J2 d2`: the primal direction of a constraint with `d = J' a`.
        pub(crate) fn primal_direction / primal_direction_avx = primal_direction_impl(&self, d: &[f64], zstep: &mut [f64])
    }

    #[inline(always)]
    fn primal_direction_impl<const AVX: bool>(&self, d: &[f64], zstep: &mut [f64]) {
        zstep.fill(0.0);
        for c in self.q..self.n {
            let dc = d[c];
            if dc != 0.0 {
                let col = self.j_col_nz(c);
                for (zi, ji) in zstep[..col.len()].iter_mut().zip(col) {
                    *zi += dc * ji;
                }
            }
        }
    }

    /// `out = R^{-1} x[..q]` (back substitution, column oriented); `out` has length `>= q`.
    pub(crate) fn solve_r(&self, x: &[f64], out: &mut [f64]) {
        let q = self.q;
        out[..q].copy_from_slice(&x[..q]);
        // Every column's update runs over all q entries, not over the c above its
        // diagonal: a loop of one length for the whole solve has an exit the branch
        // predictor knows, where q lengths would each be mispredicted once. Below the
        // diagonal R is stored as zeros, so the entries after c (final already) lose
        // `0 v`; the diagonal's own product is undone by writing `v` after the loop.
        for c in (0..q).rev() {
            let col = &self.r[c * self.n..c * self.n + q];
            let v = out[c] * self.r_inv_diag[c];
            for (oi, ri) in out[..q].iter_mut().zip(col) {
                *oi -= ri * v;
            }
            out[c] = v;
        }
    }

    /// `out = R^{-T} x[..q]` (forward substitution); `out` has length `>= q`.
    pub(crate) fn solve_rt(&self, x: &[f64], out: &mut [f64]) {
        let q = self.q;
        for k in 0..q {
            let col = &self.r[k * self.n..k * self.n + k + 1];
            let s: f64 = col[..k].iter().zip(&out[..k]).map(|(r, w)| r * w).sum();
            out[k] = (x[k] - s) * self.r_inv_diag[k];
        }
    }

    multiversion! {
        /// `z += J1 w[..q]`.
        pub(crate) fn add_j1_times / add_j1_times_avx = add_j1_times_impl(&self, w: &[f64], z: &mut [f64])
    }

    #[inline(always)]
    fn add_j1_times_impl<const AVX: bool>(&self, w: &[f64], z: &mut [f64]) {
        for (c, &wc) in w[..self.q].iter().enumerate() {
            if wc != 0.0 {
                let col = self.j_col_nz(c);
                for (zi, ji) in z[..col.len()].iter_mut().zip(col) {
                    *zi += wc * ji;
                }
            }
        }
    }

    /// `out = J' x` (all `n` columns).
    pub(crate) fn jt_times(&self, x: &[f64], out: &mut [f64]) {
        for (c, oc) in out[..self.n].iter_mut().enumerate() {
            *oc = super::simd::dot(self.j_col_nz(c), x);
        }
    }

    /// Squared norms of a projection `d = J' a`: returns `(|d|^2, |d2|^2)`.
    pub(crate) fn split_norms(&self, d: &[f64]) -> (f64, f64) {
        let d1: f64 = d[..self.q].iter().map(|v| v * v).sum();
        let d2: f64 = d[self.q..self.n].iter().map(|v| v * v).sum();
        (d1 + d2, d2)
    }

    multiversion! {
        /// Appends the normal whose projection is `d = J' a` (clobbered): rotates the
        /// columns of `J2` so that `d[q+1..]` vanishes and stores `d[..=q]` as the new
        /// column of `R`. The caller has checked that `d[q..]` is not negligible. Returns
        /// `false` without change when the factor is full or `d[q..]` is zero.
        ///
        /// The rotations pair each non-zero entry of `d2` with the next non-zero entry above
        /// it (bottom up), collecting `|d2|` in the first non-zero position, which is then
        /// swapped into position `q`: zeros of `d2` cost nothing.
        pub(crate) fn add / add_avx = add_impl(&mut self, d: &mut [f64]) -> bool
    }

    #[inline(always)]
    fn add_impl<const AVX: bool>(&mut self, d: &mut [f64]) -> bool {
        let (n, q) = (self.n, self.q);
        if q >= n {
            return false;
        }
        let Some(first) = (q..n).find(|&c| d[c] != 0.0) else {
            return false;
        };
        let mut lower = n;
        for c in (first..n).rev() {
            if d[c] == 0.0 {
                continue;
            }
            if lower < n {
                let (cs, sn, h) = givens(d[c], d[lower]);
                d[c] = h;
                d[lower] = 0.0;
                self.rotate_columns(c, lower, cs, sn);
            }
            lower = c;
        }
        if first != q {
            self.swap_columns(q, first);
            d.swap(q, first);
        }
        self.r[q * n..q * n + q + 1].copy_from_slice(&d[..=q]);
        self.r_inv_diag[q] = 1.0 / d[q];
        self.q = q + 1;
        true
    }

    multiversion! {
        /// Removes the normal in position `k < q` and restores the factorisation.
        pub(crate) fn drop / drop_avx = drop_impl(&mut self, k: usize)
    }

    #[inline(always)]
    fn drop_impl<const AVX: bool>(&mut self, k: usize) {
        let (n, q) = (self.n, self.q);
        if k >= q {
            return;
        }
        // Delete column k of R: columns k+1..q move one place left (rows 0..=col+1).
        for c in k..q - 1 {
            let (dst, src) = self.r.split_at_mut((c + 1) * n);
            dst[c * n..c * n + c + 2].copy_from_slice(&src[..c + 2]);
        }
        // R is now upper Hessenberg in columns k..q-1; rotate rows (jj, jj+1) back.
        for jj in k..q - 1 {
            let x = self.r_at(jj, jj);
            let y = self.r_at(jj + 1, jj);
            if y == 0.0 {
                continue;
            }
            let (c, s, h) = givens(x, y);
            self.r[jj * n + jj] = h;
            self.r[jj * n + jj + 1] = 0.0;
            for col in jj + 1..q - 1 {
                let base = col * n + jj;
                let a = self.r[base];
                let b = self.r[base + 1];
                self.r[base] = c * a + s * b;
                self.r[base + 1] = c * b - s * a;
            }
            self.rotate_columns(jj, jj + 1, c, s);
        }
        for c in k..q - 1 {
            self.r_inv_diag[c] = 1.0 / self.r[c * n + c];
        }
        self.q = q - 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spd(n: usize) -> Vec<f64> {
        let mut h = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                let v = 1.0 / (1.0 + (i as f64 - j as f64).abs());
                h[i * n + j] = v + if i == j { n as f64 } else { 0.0 };
            }
        }
        h
    }

    fn normals(n: usize, count: usize) -> Vec<Vec<f64>> {
        (0..count)
            .map(|k| {
                if k % 2 == 1 {
                    // Unit rows exercise the zero-skipping and the swap.
                    let mut e = vec![0.0; n];
                    e[(k * 5 + 1) % n] = if k % 4 == 1 { 1.0 } else { -2.0 };
                    return e;
                }
                (0..n)
                    .map(|i| (((k * 7 + i * 3) % 11) as f64 - 5.0) * 0.3 + (i == k) as u8 as f64)
                    .collect()
            })
            .collect()
    }

    fn project(f: &Factor, a: &[f64]) -> Vec<f64> {
        for c in 0..f.n {
            assert!(f.j_col(c)[f.nz[c]..].iter().all(|&v| v == 0.0));
        }
        (0..f.n)
            .map(|c| f.j_col(c).iter().zip(a).map(|(x, y)| x * y).sum())
            .collect()
    }

    /// Checks J'HJ = I and that J1 R^{-T}... i.e. J' a_k equals column k of R.
    fn check(f: &Factor, h: &[f64], rows: &[&Vec<f64>]) {
        let n = f.n;
        for a in 0..n {
            for b in 0..n {
                let mut s = 0.0;
                for i in 0..n {
                    for j in 0..n {
                        s += f.j_col(a)[i] * h[i * n + j] * f.j_col(b)[j];
                    }
                }
                let want = if a == b { 1.0 } else { 0.0 };
                assert!((s - want).abs() < 1e-12, "J'HJ[{a},{b}] = {s}");
            }
        }
        assert_eq!(f.q, rows.len());
        for (k, a) in rows.iter().enumerate() {
            let d = project(f, a);
            for (i, di) in d.iter().enumerate() {
                let want = if i <= k { f.r_at(i, k) } else { 0.0 };
                assert!((di - want).abs() < 1e-12, "J'a_{k}[{i}] = {di} vs {want}");
            }
        }
    }

    #[test]
    fn cholesky_inverse_inverts() {
        let n = 6;
        let h = spd(n);
        let inv = cholesky_inverse(&h, n).unwrap();
        // (L^{-1})' L^{-1} = H^{-1}: check H * that = I.
        for i in 0..n {
            for j in 0..n {
                let mut s = 0.0;
                for k in 0..n {
                    let mut hinv_kj = 0.0;
                    for l in 0..n {
                        hinv_kj += inv[l * n + k] * inv[l * n + j];
                    }
                    s += h[i * n + k] * hinv_kj;
                }
                let want = if i == j { 1.0 } else { 0.0 };
                assert!((s - want).abs() < 1e-12);
            }
        }
        let mut bad = h.clone();
        bad[0] = -1.0;
        assert_eq!(
            cholesky_inverse(&bad, n),
            Err(CholeskyError::NotPositiveDefinite)
        );
    }

    /// A Hessian like a condensed step problem's: some columns hold only their diagonal
    /// (the envelope skips them), others couple to everything before them.
    #[test]
    fn cholesky_inverse_inverts_a_matrix_with_an_envelope() {
        let n = 9;
        let dense = spd(n);
        let mut h = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..n {
                let coupled = (i % 3 != 1 && j % 3 != 1) || i == j;
                h[i * n + j] = if coupled { dense[i * n + j] } else { 0.0 };
            }
        }
        let inv = cholesky_inverse(&h, n).unwrap();
        for i in 0..n {
            for j in 0..n {
                // (X' X)_ij with X = L^{-1}; H (X' X) = I.
                let s: f64 = (0..n)
                    .map(|k| {
                        let hinv_kj: f64 = (0..n).map(|l| inv[l * n + k] * inv[l * n + j]).sum();
                        h[i * n + k] * hinv_kj
                    })
                    .sum();
                let want = if i == j { 1.0 } else { 0.0 };
                assert!((s - want).abs() < 1e-12, "[{i},{j}] = {s}");
                if j > i {
                    assert_eq!(inv[i * n + j], 0.0, "X is lower triangular");
                }
            }
        }
    }

    #[test]
    fn add_and_drop_keep_the_invariants() {
        let n = 6;
        let h = spd(n);
        let j0 = cholesky_inverse(&h, n).unwrap();
        let mut f = Factor::new(&j0, n);
        let rows = normals(n, 5);
        for a in &rows {
            let mut d = project(&f, a);
            assert!(f.add(&mut d));
        }
        check(&f, &h, &rows.iter().collect::<Vec<_>>());
        f.drop(1);
        check(&f, &h, &[&rows[0], &rows[2], &rows[3], &rows[4]]);
        f.drop(3);
        check(&f, &h, &[&rows[0], &rows[2], &rows[3]]);
        f.drop(0);
        check(&f, &h, &[&rows[2], &rows[3]]);
        let mut d = project(&f, &rows[1]);
        assert!(f.add(&mut d));
        check(&f, &h, &[&rows[2], &rows[3], &rows[1]]);
        // Triangular solves agree with R.
        let x = [1.0, -2.0, 0.5];
        let mut y = [0.0; 3];
        f.solve_r(&x, &mut y);
        for i in 0..3 {
            let s: f64 = (i..3).map(|c| f.r_at(i, c) * y[c]).sum();
            assert!((s - x[i]).abs() < 1e-12);
        }
        f.solve_rt(&x, &mut y);
        for k in 0..3 {
            let s: f64 = (0..=k).map(|i| f.r_at(i, k) * y[i]).sum();
            assert!((s - x[k]).abs() < 1e-12);
        }
    }

    /// The triangular solves read whole columns: below the diagonal of R, and below
    /// row `nz[c]` of column c of J, the storage must hold exact zeros, whatever
    /// sequence of adds and drops came before.
    #[test]
    fn storage_outside_the_factors_stays_zero() {
        for n in [5, 9, 17] {
            let h = spd(n);
            let j0 = cholesky_inverse(&h, n).unwrap();
            let mut f = Factor::new(&j0, n);
            let rows = normals(n, 2 * n);
            for (k, a) in rows.iter().enumerate() {
                let mut d = project(&f, a);
                f.add(&mut d);
                if k % 3 == 2 {
                    f.drop((k * 7) % f.q.max(1));
                }
                for c in 0..n {
                    for row in c + 1..n {
                        assert_eq!(f.r[c * n + row], 0.0, "R below the diagonal, n {n}");
                    }
                    for row in f.nz[c]..n {
                        assert_eq!(f.j[c * n + row], 0.0, "J below nz, n {n}");
                    }
                }
            }
        }
    }

    fn bits(v: &[f64]) -> Vec<u64> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    /// The AVX copies of the updates give the same bits as the baseline ones.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn avx_and_baseline_updates_are_bit_identical() {
        if !crate::simd::avx() {
            return;
        }
        for n in [3, 9, 17, 40] {
            let h = spd(n);
            let j0 = cholesky_inverse(&h, n).unwrap();
            let mut base = Factor::new(&j0, n);
            let mut avx = base.clone();
            let rows = normals(n, n + 3);
            let (mut z1, mut z2) = (vec![0.0; n], vec![0.0; n]);
            for (k, a) in rows.iter().enumerate() {
                let mut d1 = project(&base, a);
                let mut d2 = d1.clone();
                base.primal_direction_impl::<false>(&d1, &mut z1);
                // SAFETY: AVX was detected above.
                unsafe { avx.primal_direction_avx(&d2, &mut z2) };
                assert_eq!(bits(&z1), bits(&z2));
                base.add_j1_times_impl::<false>(&d1, &mut z1);
                // SAFETY: as above.
                unsafe { avx.add_j1_times_avx(&d2, &mut z2) };
                assert_eq!(bits(&z1), bits(&z2));
                let added = base.add_impl::<false>(&mut d1);
                // SAFETY: as above.
                assert_eq!(added, unsafe { avx.add_avx(&mut d2) });
                if k % 3 == 2 {
                    base.drop_impl::<false>(k % base.q.max(1));
                    // SAFETY: as above.
                    unsafe { avx.drop_avx(k % avx.q.max(1)) };
                }
                assert_eq!(base.q, avx.q);
                assert_eq!(bits(&base.j), bits(&avx.j), "n {n} step {k}");
                assert_eq!(bits(&base.r), bits(&avx.r), "n {n} step {k}");
                assert_eq!(base.nz, avx.nz);
            }
        }
    }
}
