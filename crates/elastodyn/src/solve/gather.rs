//! Sparse matrix pairs built column by column from a gather: the kernel shared by the sparse
//! assembly of a machine (method.md §4, Eq. 22–27: the bodies' blocks scattered to global
//! DOFs, plus the joint springs) and the congruences `Tᵀ k T`, `Tᵀ m T` of the full reference's
//! patch coordinates. Both produce two matrices on one pattern (`K` and `M`) whose column `j`
//! is a sum of contributions that a [`ColumnGather`] lists; written by hand because faer's
//! sparse products form one matrix at a time, with a sort, and cannot fuse the pair.

use rayon::prelude::*;

use crate::SparseMat;

/// The contributions to the columns of a matrix pair `(A, B)` on one pattern.
pub trait ColumnGather: Sync {
    /// Calls `f(i, a, b)` for every contribution `a` to `A[i, j]` and `b` to `B[i, j]`
    /// (a row may repeat: contributions are summed).
    fn column(&self, j: usize, f: impl FnMut(usize, f64, f64));
}

/// The `n × n` pair `(A, B)` that `gather` describes, both triangles stored, rows sorted.
///
/// Two passes over column ranges in parallel (many small ranges: columns at junctions are
/// much denser than the rest): the first counts each column's distinct rows, the second
/// writes the sorted rows and both sums in place, each task into its own slices.
pub fn gather_pair(n: usize, gather: &impl ColumnGather) -> (SparseMat, SparseMat) {
    let n_tasks = (16 * rayon::current_num_threads()).clamp(1, n.max(1));
    let ranges: Vec<(usize, usize)> =
        (0..n_tasks).map(|t| (t * n / n_tasks, (t + 1) * n / n_tasks)).collect();
    // pass 1: the number of distinct rows of every column
    let counts: Vec<Vec<usize>> = ranges
        .par_iter()
        .map_init(
            || vec![usize::MAX; n],
            |mark, &(c0, c1)| {
                (c0..c1)
                    .map(|j| {
                        let mut count = 0usize;
                        gather.column(j, |i, _, _| {
                            if mark[i] != j {
                                mark[i] = j;
                                count += 1;
                            }
                        });
                        count
                    })
                    .collect()
            },
        )
        .collect();
    let mut col_ptr = Vec::with_capacity(n + 1);
    col_ptr.push(0usize);
    for c in counts.iter().flatten() {
        col_ptr.push(col_ptr[col_ptr.len() - 1] + c);
    }
    drop(counts);
    let nnz = col_ptr[n];
    // pass 2: sorted rows and both sums, written in place (each task its own slices)
    let (mut rows, mut a_val, mut b_val) = (vec![0usize; nnz], vec![0.0f64; nnz], vec![0.0; nnz]);
    let mut tasks = Vec::with_capacity(n_tasks);
    {
        let (mut r, mut a, mut b) = (&mut rows[..], &mut a_val[..], &mut b_val[..]);
        for &(c0, c1) in &ranges {
            let len = col_ptr[c1] - col_ptr[c0];
            let (r1, r2) = std::mem::take(&mut r).split_at_mut(len);
            let (a1, a2) = std::mem::take(&mut a).split_at_mut(len);
            let (b1, b2) = std::mem::take(&mut b).split_at_mut(len);
            (r, a, b) = (r2, a2, b2);
            tasks.push((c0, c1, r1, a1, b1));
        }
    }
    tasks.into_par_iter().for_each_init(
        || (vec![usize::MAX; n], vec![0.0f64; n], vec![0.0f64; n], Vec::<usize>::new()),
        |(mark, acc_a, acc_b, touched), (c0, c1, r, a, b)| {
            let base = col_ptr[c0];
            for (j, &start) in (c0..c1).zip(&col_ptr[c0..c1]) {
                touched.clear();
                gather.column(j, |i, wa, wb| {
                    if mark[i] != j {
                        mark[i] = j;
                        acc_a[i] = 0.0;
                        acc_b[i] = 0.0;
                        touched.push(i);
                    }
                    acc_a[i] += wa;
                    acc_b[i] += wb;
                });
                if !touched.is_sorted() {
                    touched.sort_unstable();
                }
                for (p, &i) in (start - base..).zip(touched.iter()) {
                    r[p] = i;
                    a[p] = acc_a[i];
                    b[p] = acc_b[i];
                }
            }
        },
    );
    let sym =
        |rows| faer::sparse::SymbolicSparseColMat::new_checked(n, n, col_ptr.clone(), None, rows);
    (SparseMat::new(sym(rows.clone()), a_val), SparseMat::new(sym(rows), b_val))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A pair gathered from repeated, unsorted contributions equals the dense sums entry by
    /// entry (the reference: the contributions added into dense arrays), rows sorted.
    #[test]
    fn repeated_unsorted_contributions_are_summed_in_sorted_rows() {
        struct Lists(Vec<Vec<(usize, f64, f64)>>);
        impl ColumnGather for Lists {
            fn column(&self, j: usize, mut f: impl FnMut(usize, f64, f64)) {
                for &(i, a, b) in &self.0[j] {
                    f(i, a, b);
                }
            }
        }
        let n = 7;
        let lists = Lists(
            (0..n)
                .map(|j| {
                    (0..3 * j + 1)
                        .map(|t| ((5 * t + 3 * j) % n, (t + j) as f64, 0.5 * t as f64 - j as f64))
                        .collect()
                })
                .collect(),
        );
        let (a, b) = gather_pair(n, &lists);
        let mut dense = vec![[0.0f64; 2]; n * n];
        for (j, list) in lists.0.iter().enumerate() {
            for &(i, wa, wb) in list {
                dense[i + n * j][0] += wa;
                dense[i + n * j][1] += wb;
            }
        }
        for j in 0..n {
            let rows = a.symbolic().row_idx_of_col_raw(j);
            assert!(rows.windows(2).all(|w| w[0] < w[1]), "column {j}: {rows:?}");
            assert_eq!(rows, b.symbolic().row_idx_of_col_raw(j));
            let touched: Vec<usize> =
                (0..n).filter(|&i| lists.0[j].iter().any(|&(r, _, _)| r == i)).collect();
            assert_eq!(rows, &touched[..]);
            for (p, &i) in rows.iter().enumerate() {
                assert_eq!(a.val_of_col(j)[p], dense[i + n * j][0]);
                assert_eq!(b.val_of_col(j)[p], dense[i + n * j][1]);
            }
        }
    }
}
