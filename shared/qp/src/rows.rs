//! The constraint rows: dense row-major storage plus a sparse copy of the short rows.
//!
//! Half of the rows of a branch-and-bound node are simple bounds `±e_j`; their products
//! with the iterate and with `J` cost one entry instead of `n`. A row is kept sparse
//! when at most a quarter of its entries are non-zero.

pub(crate) use super::simd::dot;
use super::simd::{dot_with, multiversion};

/// The row matrix `A` (`m×n`) with norms and sparse views.
#[derive(Clone, Debug)]
pub(crate) struct Rows {
    n: usize,
    dense: Vec<f64>,
    /// `start[i]..start[i + 1]` indexes `idx`/`val` for row `i` (all rows).
    start: Vec<usize>,
    idx: Vec<usize>,
    val: Vec<f64>,
    sparse: Vec<bool>,
    norm: Vec<f64>,
    /// `1 / norm` (zero for zero rows).
    inv_norm: Vec<f64>,
    /// Rows with one non-zero: `(row, column, value)`.
    unit: Vec<(usize, usize, f64)>,
    /// Other sparse rows (zero rows included).
    multi: Vec<usize>,
    /// The `multi` rows padded to `multi_width` entries each (column, value), in column
    /// order; a padding entry repeats the row's last column with the value zero (or
    /// column 0 for a zero row). Their products then run without a per-row loop of
    /// unknown length; a padding term adds a zero, which changes at most the sign of
    /// a zero sum.
    multi_terms: Vec<(usize, f64)>,
    multi_width: usize,
    /// Dense rows.
    full: Vec<usize>,
    /// The dense rows transposed: column `k` (contiguous, `full.len()` long) holds
    /// entry `k` of every dense row, so `A z` is a sum of scaled columns (no
    /// horizontal reductions).
    full_t: Vec<f64>,
}

/// The non-zeros of every row (`start[i]..start[i + 1]` indexes `idx`/`val`), and each
/// row's norm and sparsity.
struct Gathered {
    start: Vec<usize>,
    idx: Vec<usize>,
    val: Vec<f64>,
    sparse: Vec<bool>,
    norm: Vec<f64>,
}

/// Gathers the non-zeros of `a` (row-major `m×n`) row by row.
fn gather(a: &[f64], m: usize, n: usize) -> Gathered {
    let mut start = Vec::with_capacity(m + 1);
    // The non-zeros are gathered without a branch per entry (the pattern of zeros
    // is irregular, so a branch would be mispredicted often): every entry is
    // written at the cursor, which advances only past non-zeros (so it never passes
    // the count of non-zeros, and one slot beyond them is enough).
    let nnz = a.iter().filter(|v| **v != 0.0).count();
    let (mut idx, mut val) = (vec![0; nnz + 1], vec![0.0; nnz + 1]);
    let mut cursor = 0;
    let mut sparse = Vec::with_capacity(m);
    let mut norm = Vec::with_capacity(m);
    start.push(0);
    for i in 0..m {
        let row = &a[i * n..(i + 1) * n];
        for (k, &v) in row.iter().enumerate() {
            // SAFETY: `cursor` counts the non-zeros before this entry, at most
            // `nnz`, and both vectors hold `nnz + 1` slots.
            unsafe {
                *idx.get_unchecked_mut(cursor) = k;
                *val.get_unchecked_mut(cursor) = v;
            }
            cursor += usize::from(v != 0.0);
        }
        let sq = val[start[i]..cursor].iter().fold(0.0, |s, v| s + v * v);
        let nnz = cursor - start[i];
        start.push(cursor);
        sparse.push(4 * nnz <= n);
        norm.push(row_norm(row, sq));
    }
    idx.truncate(cursor);
    val.truncate(cursor);
    Gathered {
        start,
        idx,
        val,
        sparse,
        norm,
    }
}

/// The norm of `row`, whose squares sum to `sq`: a row whose squares overflow still has
/// a finite norm.
fn row_norm(row: &[f64], sq: f64) -> f64 {
    if sq.is_finite() {
        sq.sqrt()
    } else {
        let scale = row.iter().fold(0.0_f64, |s, v| s.max(v.abs()));
        let s2: f64 = row.iter().map(|v| (v / scale) * (v / scale)).sum();
        scale * s2.sqrt()
    }
}

/// The `multi` rows padded to one width (see `Rows::multi_terms`), and the width.
fn pad_multi(g: &Gathered, multi: &[usize]) -> (Vec<(usize, f64)>, usize) {
    let (start, idx, val) = (&g.start, &g.idx, &g.val);
    // At least one entry per row, so that zero rows get their residual `-b_i` too.
    let multi_width = multi
        .iter()
        .map(|&i| (start[i + 1] - start[i]).max(1))
        .max()
        .unwrap_or(0);
    let mut multi_terms = Vec::with_capacity(multi.len() * multi_width);
    for &i in multi {
        let (s, e) = (start[i], start[i + 1]);
        multi_terms.extend(idx[s..e].iter().copied().zip(val[s..e].iter().copied()));
        let pad = idx[s..e].last().copied().unwrap_or(0);
        multi_terms.extend(std::iter::repeat_n((pad, 0.0), multi_width - (e - s)));
    }
    (multi_terms, multi_width)
}

/// The dense rows `full` of `a` transposed (see `Rows::full_t`).
fn transpose_full(a: &[f64], n: usize, full: &[usize]) -> Vec<f64> {
    let nf = full.len();
    let mut full_t = vec![0.0; n * nf];
    for (r, &i) in full.iter().enumerate() {
        for k in 0..n {
            full_t[k * nf + r] = a[i * n + k];
        }
    }
    full_t
}

impl Rows {
    /// Wraps `a` (row-major `m×n`, finite).
    pub(crate) fn new(a: Vec<f64>, m: usize, n: usize) -> Self {
        let g = gather(&a, m, n);
        let inv_norm = g
            .norm
            .iter()
            .map(|&v| if v > 0.0 { 1.0 / v } else { 0.0 })
            .collect();
        let (mut unit, mut multi, mut full) = (
            Vec::with_capacity(m),
            Vec::with_capacity(m),
            Vec::with_capacity(m),
        );
        for i in 0..m {
            let (s, e) = (g.start[i], g.start[i + 1]);
            if e == s + 1 {
                unit.push((i, g.idx[s], g.val[s]));
            } else if g.sparse[i] {
                multi.push(i);
            } else {
                full.push(i);
            }
        }
        let (multi_terms, multi_width) = pad_multi(&g, &multi);
        let full_t = transpose_full(&a, n, &full);
        let Gathered {
            start,
            idx,
            val,
            sparse,
            norm,
        } = g;
        Self {
            n,
            dense: a,
            start,
            idx,
            val,
            sparse,
            norm,
            inv_norm,
            unit,
            multi,
            multi_terms,
            multi_width,
            full,
            full_t,
        }
    }

    /// `1 / |a_i|` (zero for a zero row).
    #[inline]
    pub(crate) fn inv_norm(&self, i: usize) -> f64 {
        self.inv_norm[i]
    }

    multiversion! {
        /// `out_i = a_i' z - b_i` for every row, grouped by row kind (no per-row
        /// branching); `scratch` needs one entry per dense row. For a dense row the
        /// products are summed in column order, `((a_0 z_0 + a_1 z_1) + a_2 z_2) + ...`.
        pub(crate) fn residuals / residuals_avx = residuals_impl(&self, z: &[f64], b: &[f64], out: &mut [f64], scratch: &mut [f64])
    }

    #[inline(always)]
    fn residuals_impl<const AVX: bool>(
        &self,
        z: &[f64],
        b: &[f64],
        out: &mut [f64],
        scratch: &mut [f64],
    ) {
        let m = self.norm.len();
        assert!(z.len() >= self.n && b.len() >= m && out.len() >= m);
        for &(i, k, v) in &self.unit {
            // SAFETY: `new` stores only row indices below m and column indices below n,
            // and the lengths were checked above (this loop runs once per iteration of
            // the active-set method over most rows: the checks cost more than the work).
            unsafe { *out.get_unchecked_mut(i) = v * *z.get_unchecked(k) - *b.get_unchecked(i) };
        }
        let nf = self.full.len();
        if nf > 0 {
            let acc = &mut scratch[..nf];
            acc.fill(0.0);
            let mut cols = self.full_t.chunks_exact(nf);
            let mut zs = z[..self.n].iter();
            // Four columns per pass keep the running sums in registers; the order of
            // the additions is the same as one column at a time.
            while let (Some(c0), Some(c1), Some(c2), Some(c3)) =
                (cols.next(), cols.next(), cols.next(), cols.next())
            {
                let (z0, z1, z2, z3) = (
                    *zs.next().unwrap_or(&0.0),
                    *zs.next().unwrap_or(&0.0),
                    *zs.next().unwrap_or(&0.0),
                    *zs.next().unwrap_or(&0.0),
                );
                for r in 0..nf {
                    let mut s = acc[r];
                    s += z0 * c0[r];
                    s += z1 * c1[r];
                    s += z2 * c2[r];
                    s += z3 * c3[r];
                    acc[r] = s;
                }
            }
            for (col, &zk) in self
                .full_t
                .chunks_exact(nf)
                .skip(self.n / 4 * 4)
                .zip(&z[self.n / 4 * 4..])
            {
                for (a, c) in acc.iter_mut().zip(col) {
                    *a += zk * c;
                }
            }
            for (&i, &v) in self.full.iter().zip(acc.iter()) {
                out[i] = v - b[i];
            }
        }
        // A width known at compile time unrolls each row's sum completely.
        let terms = &self.multi_terms;
        match self.multi_width {
            0 => {}
            2 => self.short_residuals(terms.as_chunks::<2>().0.iter().map(|r| &r[..]), z, b, out),
            3 => self.short_residuals(terms.as_chunks::<3>().0.iter().map(|r| &r[..]), z, b, out),
            4 => self.short_residuals(terms.as_chunks::<4>().0.iter().map(|r| &r[..]), z, b, out),
            5 => self.short_residuals(terms.as_chunks::<5>().0.iter().map(|r| &r[..]), z, b, out),
            6 => self.short_residuals(terms.as_chunks::<6>().0.iter().map(|r| &r[..]), z, b, out),
            w => self.short_residuals(terms.chunks_exact(w), z, b, out),
        }
    }

    /// The `multi` rows' residuals, their padded terms given row by row (lengths checked
    /// by the caller).
    #[inline(always)]
    fn short_residuals<'t>(
        &self,
        rows: impl Iterator<Item = &'t [(usize, f64)]>,
        z: &[f64],
        b: &[f64],
        out: &mut [f64],
    ) {
        for (&i, terms) in self.multi.iter().zip(rows) {
            let mut sum = -0.0;
            for &(k, v) in terms {
                // SAFETY: `new` stores column indices below n only (padding repeats a
                // stored column); z.len() >= n.
                sum += v * unsafe { *z.get_unchecked(k) };
            }
            // SAFETY: row indices are below m <= out.len(), b.len().
            unsafe { *out.get_unchecked_mut(i) = sum - *b.get_unchecked(i) };
        }
    }

    multiversion! {
        /// `out_i = a_i' z` for every row, each exactly as [`Rows::dot`] computes it
        /// (the AVX copy of the dense rows' product is the same operations, lane for
        /// lane).
        pub(crate) fn products / products_avx = products_impl(&self, z: &[f64], out: &mut [f64])
    }

    #[inline(always)]
    fn products_impl<const AVX: bool>(&self, z: &[f64], out: &mut [f64]) {
        for (i, slot) in out.iter_mut().enumerate() {
            *slot = if self.sparse[i] {
                self.dot(i, z)
            } else {
                dot_with::<AVX>(self.dense_row(i), z)
            };
        }
    }

    /// Euclidean norm of row `i`.
    #[inline]
    pub(crate) fn norm(&self, i: usize) -> f64 {
        self.norm[i]
    }

    /// Row `i` as a dense slice.
    #[inline]
    pub(crate) fn dense_row(&self, i: usize) -> &[f64] {
        &self.dense[i * self.n..(i + 1) * self.n]
    }

    /// `a_i' z`.
    #[inline(always)]
    pub(crate) fn dot(&self, i: usize, z: &[f64]) -> f64 {
        if self.sparse[i] {
            let (s, e) = (self.start[i], self.start[i + 1]);
            if e == s + 1 {
                return self.val[s] * z[self.idx[s]];
            }
            self.idx[s..e]
                .iter()
                .zip(&self.val[s..e])
                .map(|(&k, &v)| v * z[k])
                .sum()
        } else {
            dot(self.dense_row(i), z)
        }
    }

    /// `out += alpha a_i`.
    pub(crate) fn add_scaled(&self, i: usize, alpha: f64, out: &mut [f64]) {
        let (s, e) = (self.start[i], self.start[i + 1]);
        for (&k, &v) in self.idx[s..e].iter().zip(&self.val[s..e]) {
            out[k] += alpha * v;
        }
    }

    multiversion! {
        /// `d = J' a_i` for the column-major `n×n` matrix `j` whose column `c` is zero
        /// below row `nz[c]`.
        pub(crate) fn project / project_avx = project_impl(&self, i: usize, j: &[f64], nz: &[usize], d: &mut [f64])
    }

    #[inline(always)]
    fn project_impl<const AVX: bool>(&self, i: usize, j: &[f64], nz: &[usize], d: &mut [f64]) {
        let n = self.n;
        if self.sparse[i] {
            let (s, e) = (self.start[i], self.start[i + 1]);
            let (idx, val) = (&self.idx[s..e], &self.val[s..e]);
            if let ([k], [v]) = (idx, val) {
                for (c, dc) in d.iter_mut().enumerate() {
                    *dc = if *k < nz[c] { v * j[c * n + k] } else { 0.0 };
                }
                return;
            }
            for (c, dc) in d.iter_mut().enumerate() {
                let col = &j[c * n..c * n + nz[c]];
                *dc = idx
                    .iter()
                    .zip(val)
                    .filter(|(&k, _)| k < col.len())
                    .map(|(&k, &v)| v * col[k])
                    .sum();
            }
        } else {
            let row = self.dense_row(i);
            for (c, dc) in d.iter_mut().enumerate() {
                *dc = dot_with::<AVX>(&j[c * n..c * n + nz[c]], row);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bits(v: &[f64]) -> Vec<u64> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    fn sample(m: usize, n: usize) -> Rows {
        let mut a = vec![0.0; m * n];
        for i in 0..m {
            for k in 0..n {
                let v = (((i * 31 + k * 17) % 13) as f64 - 6.0) * 0.37;
                a[i * n + k] = match i % 4 {
                    0 => ((k == i % n) as u8 as f64) * if i % 8 == 0 { 1.0 } else { -2.5 },
                    1 if k < 3 => v,
                    1 => 0.0,
                    2 if i == 6 => 0.0,
                    _ => v * 10f64.powi((i % 5) as i32 - 2),
                };
            }
        }
        Rows::new(a, m, n)
    }

    #[test]
    fn kinds_and_residuals_are_consistent() {
        let (m, n) = (23, 13);
        let rows = sample(m, n);
        let z: Vec<f64> = (0..n).map(|k| (k as f64 * 0.7).cos()).collect();
        let b: Vec<f64> = (0..m).map(|i| (i as f64 * 0.37).sin()).collect();
        let mut out = vec![0.0; m];
        let mut scratch = vec![0.0; m];
        rows.residuals(&z, &b, &mut out, &mut scratch);
        for i in 0..m {
            let row = rows.dense_row(i);
            let exact: f64 = row.iter().zip(&z).map(|(a, b)| a * b).sum::<f64>() - b[i];
            assert!(
                (out[i] - exact).abs() <= 1e-12 * (1.0 + exact.abs()),
                "row {i}"
            );
            assert!((rows.dot(i, &z) - b[i] - exact).abs() <= 1e-12 * (1.0 + exact.abs()));
            let nrm = row.iter().map(|v| v * v).sum::<f64>().sqrt();
            assert!((rows.norm(i) - nrm).abs() <= 1e-14 * nrm);
        }
        assert_eq!(rows.norm(6), 0.0);
        assert_eq!(rows.inv_norm(6), 0.0);
    }

    /// Short rows of every padded width (a lone zero row, two to seven non-zeros) get
    /// the residual of their plain dot product.
    #[test]
    fn short_rows_of_every_width_have_exact_residuals() {
        let n = 32;
        for width in 0..=7 {
            // A unit row, a short row of `width` non-zeros (a zero row for 0), a dense row.
            let mut a = vec![0.0; 3 * n];
            a[3] = -2.0;
            for k in 0..width {
                a[n + 3 * k + 1] = 0.5 + k as f64;
            }
            for k in 0..n {
                a[2 * n + k] = 1.0 + (k % 3) as f64;
            }
            let rows = Rows::new(a.clone(), 3, n);
            let z: Vec<f64> = (0..n).map(|k| (k as f64 * 0.3).sin()).collect();
            let b = [0.25, -0.75, 1.5];
            let (mut out, mut scratch) = (vec![f64::NAN; 3], vec![0.0; 3]);
            rows.residuals(&z, &b, &mut out, &mut scratch);
            for i in 0..3 {
                let exact: f64 = a[i * n..(i + 1) * n]
                    .iter()
                    .zip(&z)
                    .map(|(x, y)| x * y)
                    .sum::<f64>()
                    - b[i];
                assert!((out[i] - exact).abs() <= 1e-12, "width {width}, row {i}");
            }
        }
    }

    /// The AVX copies give the same bits as the baseline ones.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn avx_and_baseline_products_are_bit_identical() {
        if !crate::simd::avx() {
            return;
        }
        for (m, n) in [(23, 13), (40, 40), (9, 3), (50, 64)] {
            let rows = sample(m, n);
            let z: Vec<f64> = (0..n).map(|k| (k as f64 * 0.7).cos() * 3.0).collect();
            let b: Vec<f64> = (0..m).map(|i| (i as f64 * 0.37).sin()).collect();
            let (mut o1, mut o2, mut s) = (vec![0.0; m], vec![0.0; m], vec![0.0; m]);
            rows.residuals_impl::<false>(&z, &b, &mut o1, &mut s);
            // SAFETY: AVX was detected above.
            unsafe { rows.residuals_avx(&z, &b, &mut o2, &mut s) };
            assert_eq!(bits(&o1), bits(&o2));
            let (mut p1, mut p2) = (vec![0.0; m], vec![0.0; m]);
            rows.products_impl::<false>(&z, &mut p1);
            // SAFETY: AVX was detected above.
            unsafe { rows.products_avx(&z, &mut p2) };
            let by_row: Vec<f64> = (0..m).map(|i| rows.dot(i, &z)).collect();
            assert_eq!(bits(&p1), bits(&by_row));
            assert_eq!(bits(&p2), bits(&by_row));
            let j: Vec<f64> = (0..n * n)
                .map(|k| ((k * 7 % 19) as f64 - 9.0) / 7.0)
                .collect();
            let nz: Vec<usize> = (0..n).map(|c| (c + 3).min(n)).collect();
            for i in 0..m {
                let (mut d1, mut d2) = (vec![0.0; n], vec![0.0; n]);
                rows.project_impl::<false>(i, &j, &nz, &mut d1);
                // SAFETY: as above.
                unsafe { rows.project_avx(i, &j, &nz, &mut d2) };
                assert_eq!(bits(&d1), bits(&d2), "row {i}");
            }
        }
    }
}
