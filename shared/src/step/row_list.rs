//! The rows of a step problem, stored flat.
//!
//! A step problem has a couple of hundred short rows (two to five terms). One vector per
//! row made allocation most of the cost of building a problem, and most of a fresh
//! process's first build; here the terms of every row share one vector.

use super::mld::Var;

/// One linear row `terms . x (<= or =) rhs` of a [`RowList`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Row<'a> {
    /// (variable index, coefficient), sorted by index, no duplicates, no zeros.
    pub terms: &'a [(usize, f64)],
    /// Right-hand side.
    pub rhs: f64,
}

/// Rows `terms . x (<= or =) rhs`, the terms of all rows in one vector.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RowList {
    terms: Vec<(usize, f64)>,
    /// Row `i` is `terms[end[i - 1]..end[i]]` (from 0 for the first row).
    end: Vec<usize>,
    rhs: Vec<f64>,
}

impl RowList {
    /// An empty list with room for `rows` rows of `terms` terms in all.
    pub fn with_capacity(rows: usize, terms: usize) -> Self {
        Self {
            terms: Vec::with_capacity(terms),
            end: Vec::with_capacity(rows),
            rhs: Vec::with_capacity(rows),
        }
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.rhs.len()
    }

    /// Whether there is no row.
    pub fn is_empty(&self) -> bool {
        self.rhs.is_empty()
    }

    /// Row `i` (panics if `i >= len()`, like a slice).
    pub fn row(&self, i: usize) -> Row<'_> {
        let start = if i == 0 { 0 } else { self.end[i - 1] };
        Row {
            terms: &self.terms[start..self.end[i]],
            rhs: self.rhs[i],
        }
    }

    /// The rows in order.
    pub fn iter(&self) -> RowIter<'_> {
        self.into_iter()
    }

    /// Appends `sign (terms . x) (<= or =) sign rhs` with the constants moved to the
    /// right-hand side and the terms of one variable merged (summed in the order given,
    /// zeros dropped). A row with no variable left is not appended: `Err` carries its
    /// right-hand side, for the caller to check `0 (<= or =) rhs`.
    pub(crate) fn push(&mut self, terms: &[(Var, f64)], rhs: f64, sign: f64) -> Result<(), f64> {
        let mut rhs = sign * rhs;
        let first = self.terms.len();
        for &(v, c) in terms {
            let c = sign * c;
            match v {
                Var::Free(i) => self.terms.push((i, c)),
                Var::Const(x) => rhs -= c * x,
            }
        }
        // Stable: the terms of one variable keep their order, and are summed in it. Most
        // rows come in index order already; checking is cheaper than sorting them.
        if !self.terms[first..].is_sorted_by_key(|t| t.0) {
            self.terms[first..].sort_by_key(|t| t.0);
        }
        // One pass merges and drops zeros: a variable's sum is final when the next
        // variable starts, and only then is a zero (terms that cancel) dropped.
        let mut kept = first;
        for k in first..self.terms.len() {
            let t = self.terms[k];
            if kept > first && self.terms[kept - 1].0 == t.0 {
                self.terms[kept - 1].1 += t.1;
                continue;
            }
            if kept > first && self.terms[kept - 1].1 == 0.0 {
                kept -= 1;
            }
            self.terms[kept] = t;
            kept += 1;
        }
        if kept > first && self.terms[kept - 1].1 == 0.0 {
            kept -= 1;
        }
        self.terms.truncate(kept);
        if kept == first {
            return Err(rhs);
        }
        self.end.push(kept);
        self.rhs.push(rhs);
        Ok(())
    }
}

impl<'a> IntoIterator for &'a RowList {
    type Item = Row<'a>;
    type IntoIter = RowIter<'a>;

    fn into_iter(self) -> RowIter<'a> {
        RowIter {
            list: self,
            next: 0,
        }
    }
}

/// Iterator over the rows of a [`RowList`].
#[derive(Clone, Debug)]
pub struct RowIter<'a> {
    list: &'a RowList,
    next: usize,
}

impl<'a> Iterator for RowIter<'a> {
    type Item = Row<'a>;

    fn next(&mut self) -> Option<Row<'a>> {
        (self.next < self.list.len()).then(|| {
            self.next += 1;
            self.list.row(self.next - 1)
        })
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        let left = self.list.len() - self.next;
        (left, Some(left))
    }
}

impl ExactSizeIterator for RowIter<'_> {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_merge_their_terms_and_fold_constants() {
        let mut rows = RowList::default();
        let (x, y) = (Var::Free(3), Var::Free(1));
        // 2x + y + 1.5 (const 2 * 0.75) - x <= 4, as >=: -(x + y) >= -(4 - 1.5)
        rows.push(
            &[(x, 2.0), (y, 1.0), (Var::Const(2.0), 0.75), (x, -1.0)],
            4.0,
            -1.0,
        )
        .unwrap();
        // y - y = 3: no term left, rhs handed back.
        assert_eq!(rows.push(&[(y, 1.0), (y, -1.0)], 3.0, 1.0), Err(3.0));
        rows.push(&[(y, 5.0)], 1.0, 1.0).unwrap();
        assert_eq!(rows.len(), 2);
        let first = rows.row(0);
        assert_eq!(first.terms, &[(1, -1.0), (3, -1.0)]);
        assert_eq!(first.rhs, -(4.0 - 1.5));
        assert_eq!(rows.row(1).terms, &[(1, 5.0)]);
        let rhs: Vec<f64> = rows.iter().map(|r| r.rhs).collect();
        assert_eq!(rhs, vec![-2.5, 1.0]);
    }

    /// Against the plain three-pass reference (stable sort, merge, then drop zeros) on
    /// random rows with repeated variables, cancelling terms and explicit zeros.
    #[test]
    fn one_pass_merge_matches_sort_merge_then_filter() {
        let mut rng = crate::corpus::Rng(7);
        let mut rows = RowList::default();
        for case in 0..2000 {
            let len = rng.below(7) as usize;
            let terms: Vec<(Var, f64)> = (0..len)
                .map(|_| {
                    let v = Var::Free(rng.below(4) as usize);
                    // Small integers, so that sums cancel exactly and zeros occur.
                    (v, rng.below(5) as f64 - 2.0)
                })
                .collect();
            let mut expected: Vec<(usize, f64)> = terms
                .iter()
                .map(|&(v, c)| match v {
                    Var::Free(i) => (i, c),
                    Var::Const(_) => unreachable!(),
                })
                .collect();
            expected.sort_by_key(|t| t.0);
            let mut merged: Vec<(usize, f64)> = Vec::new();
            for (i, c) in expected {
                match merged.last_mut() {
                    Some(last) if last.0 == i => last.1 += c,
                    _ => merged.push((i, c)),
                }
            }
            merged.retain(|t| t.1 != 0.0);
            let pushed = rows.push(&terms, 1.0, 1.0);
            if merged.is_empty() {
                assert_eq!(pushed, Err(1.0), "case {case}: {terms:?}");
            } else {
                pushed.unwrap();
                assert_eq!(rows.row(rows.len() - 1).terms, &merged[..], "case {case}");
            }
        }
    }
}
