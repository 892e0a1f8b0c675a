//! Sparse assembly of a machine at a pose (some body block sparse: the full FE reference):
//! the rotated blocks and the springs straight into compressed-column form (see
//! `assemble_sparse`).
// Index loops over small fixed ranges (6×6 blocks) read better than iterator chains here.
#![allow(clippy::needless_range_loop)]

use super::block::{rotation_roles, BlockMatrix, BodyBlock};
use super::error::SynthesisError;
use crate::kinematics::{Mat3, Pose};
use crate::solve::gather::{gather_pair, ColumnGather};
use crate::SparseMat;

/// Sparse assembly: the rotated blocks `T A Tᵀ` and the springs, built column by column in
/// compressed-column form; `K` and `M` get the union pattern (explicit zeros), as the Lanczos
/// solver requires.
///
/// Every local DOF `i` of body `b` has one or three global images `(g, T[g, i])`: its
/// `dof_map` entry with coefficient 1, or for a DOF of a rotated set (half `h`, position `p`)
/// the three DOFs of that half with `R[a][p]`; fixed DOFs have none. Global column `g_j`
/// gathers the local columns `j` that have `g_j` among their images (the inverse map,
/// built by counting) and scatters each stored entry `(i, j)` of `K_b` and `M_b` (one
/// traversal when they share a pattern, as full parts do) to the images of `i`, then adds the
/// springs of the column. Two passes over the columns, parallel over column ranges (rayon): the
/// first counts each column's distinct rows with a marker array, giving the column pointers;
/// the second accumulates the values in dense per-task accumulators and writes the sorted rows
/// and both values straight into the final arrays (no triplets, no intermediate copies).
///
/// The pattern is exactly that of summing one triplet per stored entry and image pair (a dense
/// block stores its nonzero entries; zero coefficients of `R` still give pattern entries), so
/// the result equals the triplet assembly up to the order of the sums (`tests_sparse.rs`).
/// On three 28,611-DOF TET10 bars (17.0 M stored entries) it takes ~0.5 s against ~5–8 s for
/// the triplets, on the shared 2-core machine under load.
pub(super) fn assemble_sparse(
    bodies: &[&BodyBlock],
    poses: &[Pose],
    sets: &[Vec<[usize; 6]>],
    dof_map: &[Vec<Option<usize>>],
    n_dof: usize,
    springs: &[(usize, usize, f64)],
) -> Result<(SparseMat, SparseMat), SynthesisError> {
    let images: Vec<Images> = bodies
        .iter()
        .enumerate()
        .map(|(b, body)| Images::new(body, &sets[b], &poses[b].r, &dof_map[b]))
        .collect();
    // inverse map: for each global column, the local columns (body, j, coefficient) it gathers
    let mut src_ptr = vec![0usize; n_dof + 1];
    for img in &images {
        for i in 0..img.direct.len() {
            img.for_each(i, |g, _| src_ptr[g + 1] += 1);
        }
    }
    for g in 0..n_dof {
        src_ptr[g + 1] += src_ptr[g];
    }
    let mut fill = src_ptr.clone();
    let mut sources = vec![(0usize, 0usize, 0.0f64); src_ptr[n_dof]];
    for (b, img) in images.iter().enumerate() {
        for j in 0..img.direct.len() {
            img.for_each(j, |g, c| {
                sources[fill[g]] = (b, j, c);
                fill[g] += 1;
            });
        }
    }
    // springs by column
    let mut spr_ptr = vec![0usize; n_dof + 1];
    for &(_, j, _) in springs {
        spr_ptr[j + 1] += 1;
    }
    for g in 0..n_dof {
        spr_ptr[g + 1] += spr_ptr[g];
    }
    let mut fill = spr_ptr.clone();
    let mut spr = vec![(0usize, 0.0f64); springs.len()];
    for &(i, j, v) in springs {
        spr[fill[j]] = (i, v);
        fill[j] += 1;
    }
    // Per body: do K and M share one stored pattern (full parts)? Then one traversal serves both.
    let shared: Vec<bool> = bodies
        .iter()
        .map(|body| match (&body.k, &body.m) {
            (BlockMatrix::Sparse(k), BlockMatrix::Sparse(m)) => {
                k.symbolic().col_ptr() == m.symbolic().col_ptr()
                    && k.symbolic().row_idx() == m.symbolic().row_idx()
            }
            _ => false,
        })
        .collect();
    let gather = Gather {
        bodies,
        images: &images,
        shared: &shared,
        src_ptr: &src_ptr,
        sources: &sources,
        spr_ptr: &spr_ptr,
        spr: &spr,
    };
    Ok(gather_pair(n_dof, &gather))
}

/// What global columns gather (see `assemble_sparse`).
struct Gather<'a> {
    bodies: &'a [&'a BodyBlock],
    images: &'a [Images],
    /// Per body: `K` and `M` share one stored pattern (one traversal serves both).
    shared: &'a [bool],
    /// Sources `(body, local column, coefficient)` of global column `g`:
    /// `sources[src_ptr[g]..src_ptr[g + 1]]`.
    src_ptr: &'a [usize],
    sources: &'a [(usize, usize, f64)],
    /// Spring entries `(row, value)` of global column `g`: `spr[spr_ptr[g]..spr_ptr[g + 1]]`.
    spr_ptr: &'a [usize],
    spr: &'a [(usize, f64)],
}

impl ColumnGather for Gather<'_> {
    /// Calls `f(g_i, w_k, w_m)` for every contribution to global column `gj`.
    #[inline(always)]
    fn column(&self, gj: usize, mut f: impl FnMut(usize, f64, f64)) {
        for &(b, j, cj) in &self.sources[self.src_ptr[gj]..self.src_ptr[gj + 1]] {
            let img = &self.images[b];
            match (&self.bodies[b].k, &self.bodies[b].m) {
                (BlockMatrix::Sparse(k), BlockMatrix::Sparse(m)) if self.shared[b] => {
                    let rows = k.symbolic().row_idx_of_col_raw(j);
                    for ((&i, &vk), &vm) in rows.iter().zip(k.val_of_col(j)).zip(m.val_of_col(j)) {
                        let (vk, vm) = (vk * cj, vm * cj);
                        img.for_each(i, |gi, ci| f(gi, ci * vk, ci * vm));
                    }
                }
                (k, m) => {
                    for_each_in_col(k, j, |i, v| {
                        let v = v * cj;
                        img.for_each(i, |gi, ci| f(gi, ci * v, 0.0))
                    });
                    for_each_in_col(m, j, |i, v| {
                        let v = v * cj;
                        img.for_each(i, |gi, ci| f(gi, 0.0, ci * v))
                    });
                }
            }
        }
        for &(gi, v) in &self.spr[self.spr_ptr[gj]..self.spr_ptr[gj + 1]] {
            f(gi, v, 0.0);
        }
    }
}

/// Flag of [`Images::direct`]: the DOF is rotated, the low bits index [`Images::rotated`].
const ROTATED: usize = 1 << (usize::BITS - 1);

/// The global images `(g, T[g, i])` of a body's local DOFs (see `assemble_sparse`).
struct Images {
    /// Per local DOF: its global DOF (coefficient 1), `usize::MAX` if fixed, or
    /// `ROTATED | r` for a rotated one.
    direct: Vec<usize>,
    /// Images of the rotated DOFs: up to three `(g, R[a][p])`, and how many.
    rotated: Vec<([(usize, f64); 3], usize)>,
}

impl Images {
    fn new(body: &BodyBlock, sets: &[[usize; 6]], r: &Mat3, map: &[Option<usize>]) -> Self {
        let n = body.k.dim();
        let role = rotation_roles(n, sets);
        let mut direct = vec![usize::MAX; n];
        let mut rotated = Vec::new();
        for i in 0..n {
            match role[i] {
                None => direct[i] = map[i].unwrap_or(usize::MAX),
                Some((s, h, p)) => {
                    let d = sets[s];
                    let mut img = [(0usize, 0.0f64); 3];
                    let mut cnt = 0;
                    for a in 0..3 {
                        if let Some(g) = map[d[3 * h + a]] {
                            img[cnt] = (g, r[a][p]);
                            cnt += 1;
                        }
                    }
                    direct[i] = ROTATED | rotated.len();
                    rotated.push((img, cnt));
                }
            }
        }
        Images { direct, rotated }
    }

    /// Calls `f(g, coefficient)` for each image of local DOF `i`.
    #[inline(always)]
    fn for_each(&self, i: usize, mut f: impl FnMut(usize, f64)) {
        let d = self.direct[i];
        if d & ROTATED == 0 {
            f(d, 1.0);
        } else if d != usize::MAX {
            let (img, cnt) = &self.rotated[d & !ROTATED];
            for &(g, c) in &img[..*cnt] {
                f(g, c);
            }
        }
    }
}

/// Calls `f(i, a_ij)` for each stored entry of column `j` (a dense block: its nonzeros).
#[inline(always)]
fn for_each_in_col(a: &BlockMatrix, j: usize, mut f: impl FnMut(usize, f64)) {
    match a {
        BlockMatrix::Dense(a) => {
            for (i, &v) in a.col_as_slice(j).iter().enumerate() {
                if v != 0.0 {
                    f(i, v);
                }
            }
        }
        BlockMatrix::Sparse(a) => {
            let rows = a.symbolic().row_idx_of_col_raw(j);
            for (&i, &v) in rows.iter().zip(a.val_of_col(j)) {
                f(i, v);
            }
        }
    }
}
