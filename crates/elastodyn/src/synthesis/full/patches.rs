//! Patch coordinates of a full body's attachments: the exact change of coordinates that makes
//! each attachment's virtual node `U_V = C_V u_s` (least-squares RBE3, method.md §4, Eq. 17–18)
//! a coordinate of the body while keeping `K = Tᵀ k T` and `M = Tᵀ m T` sparse.
//!
//! # Why not one elimination per attachment
//! [`crate::reduce::junction`] picks six dependent surface DOFs `d` and writes
//! `u_d = C_d⁻¹ (U_V − C_r u_r)`: each of the six rows of `T` is dense over the whole surface,
//! so `Tᵀ k T` carries a dense block over every attachment's surface DOFs (for the TriMule's
//! full parts ≈ 200 stored entries a row against ≈ 70 for TET10 alone, and a dense clique per
//! attachment in the Cholesky factor).
//!
//! # Patches
//! `C_V = [C_{P_0} … C_{P_m}]` by the columns of a partition of the surface's nodes, so
//! `U_V = Σ_p C_{P_p} u_{P_p}`. The **hub** `P_0` is the set of nodes holding the six DOFs
//! that complete pivoting over the whole surface picks (rotation rows scaled by the surface's
//! radius of gyration `ℓ`, as [`crate::reduce::junction`] does: its `6 × 6` block is as well
//! conditioned as the surface allows); the other nodes are split into patches of at most
//! [`PATCH_NODES`] nodes by recursive coordinate bisection (a patch of one node joins its
//! nearest neighbour). Each patch `p ≥ 1` gets six coordinates `s_p = R_p u_{P_p}`,
//! `R_p = V_pᵀ` of the thin SVD `C_{P_p} = U_p Σ_p V_pᵀ` (orthonormal rows, whatever the
//! patch's shape), and six dependent DOFs `d_p` by pivoting on `R_p`:
//! `u_{d_p} = R_{p,d}⁻¹ (s_p − R_{p,r} u_{r_p})`. The hub's six dependent DOFs carry the
//! virtual node: `u_{d_0} = C_{0,d}⁻¹ (U_V − Σ_{p≥1} B_p s_p − C_{0,r} u_{r_0})`,
//! `B_p = U_p Σ_p`. Pivots are chosen among the candidates within [`PIVOT_THRESHOLD`] of the
//! largest, the cheapest first (a node already dependent, else the lowest degree in `k`).
//!
//! That is a square, invertible, sparse `T` (each nodal row touches one patch; the hub's six
//! rows also the other patches' coordinates): the same model as the single elimination, in
//! other coordinates. Statics through the attachments and the eigenvalues are those of the
//! single elimination to round-off (the tests), while `Tᵀ k T` couples only neighbouring
//! patches and the hub (a dense block of `6m`, not `3n`, coordinates).
//!
//! # Numbering
//! Nodal DOFs `3a + c` that are not dependent, ascending; then the patch coordinates `s_p` (six each,
//! attachment by attachment, patch by patch, hub excluded); then the six virtual DOFs
//! `(ε, ξ)` of each attachment in the order given.

use faer::linalg::solvers::Solve;
use faer::sparse::Triplet;
use faer::Mat;

use crate::constraint::rbe3::VirtualNode;
use crate::solve::gather::{gather_pair, ColumnGather};
use crate::SparseMat;

/// Largest number of nodes of a patch before it is split (see the module docs): a patch's
/// dense block has `(3 · PATCH_NODES)²` entries, the hub's `(6 m)²`, balanced at a few dozen.
pub const PATCH_NODES: usize = 16;

/// Pivots within this fraction of the largest candidate may be chosen for a sparser `T`
/// (fewer distinct dependent nodes, of lower degree): the growth of the elimination stays
/// below `1 / PIVOT_THRESHOLD` per step.
const PIVOT_THRESHOLD: f64 = 0.5;

/// One attachment for [`patch_transform`]: its virtual node (nodes = mesh node indices).
pub(crate) struct PatchAttachment<'a> {
    pub(crate) vn: &'a VirtualNode,
    /// Node coordinates, parallel to `vn.nodes`.
    pub(crate) points: Vec<[f64; 3]>,
}

/// The result of [`patch_transform`].
pub(crate) struct PatchTransform {
    /// `T`, `n_full × n` (module docs).
    pub(crate) t: SparseMat,
    /// `Tᵀ k T`, `Tᵀ m T` (both triangles, identical patterns, sorted rows).
    pub(crate) k: SparseMat,
    pub(crate) m: SparseMat,
    /// For every new coordinate below `n_kept`: its nodal DOF.
    pub(crate) kept: Vec<usize>,
    /// The shares: `(attachment, patch nodes (local indices into vn.nodes), first coordinate,
    /// the coordinate rows R (6 × 3|P|, s = R u_P))`.
    pub(crate) shares: Vec<(usize, Vec<usize>, usize, Mat<f64>)>,
    /// First coordinate of the virtual DOFs (attachment `a` at `virtual_offset + 6a`).
    pub(crate) virtual_offset: usize,
}

/// Splits the nodes `idx` (local indices into `points`) by recursive coordinate bisection.
fn bisect(points: &[[f64; 3]], mut idx: Vec<usize>, out: &mut Vec<Vec<usize>>) {
    if idx.len() <= PATCH_NODES {
        out.push(idx);
        return;
    }
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for &q in &idx {
        for a in 0..3 {
            lo[a] = lo[a].min(points[q][a]);
            hi[a] = hi[a].max(points[q][a]);
        }
    }
    let axis = (0..3).fold(0, |b, a| if hi[a] - lo[a] > hi[b] - lo[b] { a } else { b });
    idx.sort_by(|&p, &q| points[p][axis].total_cmp(&points[q][axis]).then(p.cmp(&q)));
    let right = idx.split_off(idx.len() / 2);
    bisect(points, idx, out);
    bisect(points, right, out);
}

/// Complete pivoting on the 6 × 3|P| block of `c_v` over the patch's nodes (rotation rows
/// scaled by `ell`): the six pivot columns (local DOFs `3i + c`, `i` indexing `patch`) and the
/// ratio of the sixth pivot to the first (0 if fewer than six columns).
fn pivot(mut a: Mat<f64>, degree: &[usize]) -> ([usize; 6], f64) {
    let ncols = a.ncols();
    if ncols < 6 {
        return ([0; 6], 0.0);
    }
    let mut rows_left: Vec<usize> = (0..6).collect();
    let mut used = vec![false; ncols];
    let mut picked = [0usize; 6];
    let (mut first, mut last) = (0.0f64, 0.0f64);
    for step in 0..6 {
        let mut best = 0.0f64;
        for &i in &rows_left {
            for j in 0..ncols {
                if !used[j] {
                    best = best.max(a[(i, j)].abs());
                }
            }
        }
        // Threshold pivoting: among the entries within `PIVOT_THRESHOLD` of the largest,
        // the cheapest column (a node already dependent costs nothing, else its degree in
        // `k`: every dependent node's neighbours couple to the whole patch), then the largest.
        let cost = |j: usize| {
            let node = j / 3;
            if (0..step).any(|s| picked[s] / 3 == node) {
                0
            } else {
                degree[node]
            }
        };
        let (mut bi, mut bj, mut key) = (0usize, 0usize, (usize::MAX, 0.0f64));
        for (ri, &i) in rows_left.iter().enumerate() {
            for j in 0..ncols {
                let v = a[(i, j)].abs();
                if used[j] || v < PIVOT_THRESHOLD * best || v == 0.0 {
                    continue;
                }
                let c = cost(j);
                if c < key.0 || (c == key.0 && v > key.1) {
                    key = (c, v);
                    bi = ri;
                    bj = j;
                }
            }
        }
        let best = key.1;
        if step == 0 {
            first = best;
        }
        last = best;
        let pi = rows_left.swap_remove(bi);
        used[bj] = true;
        picked[step] = bj;
        let piv = a[(pi, bj)];
        if piv == 0.0 {
            return (picked, 0.0);
        }
        for &i in &rows_left {
            let f = a[(i, bj)] / piv;
            if f != 0.0 {
                for j in 0..ncols {
                    let v = a[(pi, j)];
                    a[(i, j)] -= f * v;
                }
            }
        }
    }
    (picked, if first > 0.0 { last / first } else { 0.0 })
}

/// One patch: its nodes (local indices into the attachment's nodes), its six pivot columns
/// (local DOFs `3i + c`), its coordinate rows `R` (6 × 3|P|, `s = R u_P`) and `B` with
/// `C_P = B R` (the hub: `R = C_P`, `B = I`).
struct Patch {
    nodes: Vec<usize>,
    piv: [usize; 6],
    r: Mat<f64>,
    b: Mat<f64>,
}

/// The columns of `c_v` over `nodes` (6 × 3|P|).
fn columns(c_v: &Mat<f64>, nodes: &[usize]) -> Mat<f64> {
    Mat::from_fn(6, 3 * nodes.len(), |i, j| c_v[(i, 3 * nodes[j / 3] + j % 3)])
}

/// The patches of one attachment (module docs): the hub first, made of the nodes of the six
/// DOFs a complete pivoting over the whole surface picks (as the single elimination does, so
/// the hub's block is as well conditioned as the surface allows), then the other nodes split
/// by bisection, each patch with orthonormal coordinate rows `R = Vᵀ` (thin SVD
/// `C_P = U Σ Vᵀ`, `B = U Σ`), a patch of one node merged into its nearest neighbour.
fn patches(points: &[[f64; 3]], c_v: &Mat<f64>, ell: f64, degree: &[usize]) -> Vec<Patch> {
    let all: Vec<usize> = (0..points.len()).collect();
    let scaled = |nodes: &[usize]| {
        let mut a = columns(c_v, nodes);
        for i in 3..6 {
            for j in 0..a.ncols() {
                a[(i, j)] *= ell;
            }
        }
        a
    };
    let deg = |nodes: &[usize]| -> Vec<usize> { nodes.iter().map(|&q| degree[q]).collect() };
    let (gpiv, _) = pivot(scaled(&all), &deg(&all));
    let mut hub: Vec<usize> = gpiv.iter().map(|&c| c / 3).collect();
    hub.sort_unstable();
    hub.dedup();
    let rest: Vec<usize> = all.iter().copied().filter(|q| hub.binary_search(q).is_err()).collect();
    let mut leaves = Vec::new();
    if !rest.is_empty() {
        bisect(points, rest, &mut leaves);
    }
    // patches of one node join their nearest neighbour (or the hub)
    let centre = |p: &[usize]| -> [f64; 3] {
        let mut c = [0.0; 3];
        for &q in p {
            for a in 0..3 {
                c[a] += points[q][a] / p.len() as f64;
            }
        }
        c
    };
    while let Some(small) = leaves.iter().position(|p| p.len() < 2) {
        let p = leaves.swap_remove(small);
        let cw = centre(&p);
        let dist = |l: &[usize]| {
            let c = centre(l);
            (0..3).map(|a| (c[a] - cw[a]).powi(2)).sum::<f64>()
        };
        match (0..leaves.len()).min_by(|&i, &j| dist(&leaves[i]).total_cmp(&dist(&leaves[j]))) {
            Some(near) => leaves[near].extend(p),
            None => hub.extend(p),
        }
    }
    hub.sort_unstable();
    let (hpiv, _) = pivot(scaled(&hub), &deg(&hub));
    let mut out =
        vec![Patch { r: columns(c_v, &hub), b: Mat::identity(6, 6), piv: hpiv, nodes: hub }];
    for mut nodes in leaves {
        nodes.sort_unstable();
        let c = columns(c_v, &nodes);
        let (r, b) = match faer::linalg::solvers::Svd::new_thin(c.as_ref()) {
            Ok(svd) => {
                let (u, sv, v) = (svd.U(), svd.S().column_vector(), svd.V());
                let r = Mat::from_fn(6, c.ncols(), |i, j| v[(j, i)]);
                let b = Mat::from_fn(6, 6, |i, j| u[(i, j)] * sv[j]);
                (r, b)
            }
            Err(_) => unreachable!("SVD of a finite 6 × n matrix"),
        };
        let (piv, _) = pivot(r.clone(), &deg(&nodes));
        out.push(Patch { nodes, piv, r, b });
    }
    out
}

/// Builds `T` and `Tᵀ k T`, `Tᵀ m T` for the attachments (module docs). `k`, `m`: the body's
/// `3 n_nodes` square matrices with one pattern. The attachments' nodes must be disjoint
/// (checked by the caller).
pub(crate) fn patch_transform(
    n_nodes: usize,
    k: &SparseMat,
    m: &SparseMat,
    attachments: &[PatchAttachment<'_>],
) -> PatchTransform {
    let n_full = 3 * n_nodes;
    // Per attachment: its patches (local node lists, pivots) and the hub.
    struct Plan {
        patches: Vec<Patch>,
        hub: usize,
    }
    let plans: Vec<Plan> = attachments
        .iter()
        .map(|a| {
            let w_sum: f64 = a.vn.weights.iter().sum();
            let ell = (a.vn.inertia_eigenvalues.iter().sum::<f64>() / w_sum).sqrt();
            let degree: Vec<usize> =
                a.vn.nodes
                    .iter()
                    .map(|&q| k.symbolic().col_ptr()[3 * q + 1] - k.symbolic().col_ptr()[3 * q])
                    .collect();
            Plan { hub: 0, patches: patches(&a.points, &a.vn.c_v, ell, &degree) }
        })
        .collect();
    // Dependent nodal DOFs: (attachment, patch, row).
    let mut dependent: Vec<Option<(usize, usize, usize)>> = vec![None; n_full];
    for (ai, (a, plan)) in attachments.iter().zip(&plans).enumerate() {
        for (pi, pt) in plan.patches.iter().enumerate() {
            for (row, &col) in pt.piv.iter().enumerate() {
                let f = 3 * a.vn.nodes[pt.nodes[col / 3]] + col % 3;
                dependent[f] = Some((ai, pi, row));
            }
        }
    }
    let mut new_of: Vec<usize> = vec![usize::MAX; n_full];
    let mut kept = Vec::with_capacity(n_full);
    for f in 0..n_full {
        if dependent[f].is_none() {
            new_of[f] = kept.len();
            kept.push(f);
        }
    }
    let mut next = kept.len();
    // share coordinates: share_of[attachment][patch] = first coordinate (hub: usize::MAX)
    let mut share_of: Vec<Vec<usize>> = Vec::with_capacity(plans.len());
    let mut shares = Vec::new();
    for (ai, plan) in plans.iter().enumerate() {
        let mut s = vec![usize::MAX; plan.patches.len()];
        for (pi, pt) in plan.patches.iter().enumerate() {
            if pi != plan.hub {
                s[pi] = next;
                shares.push((ai, pt.nodes.clone(), next, pt.r.clone()));
                next += 6;
            }
        }
        share_of.push(s);
    }
    let virtual_offset = next;
    let n = next + 6 * attachments.len();
    // Triplets of T.
    let mut trip: Vec<Triplet<usize, usize, f64>> = Vec::with_capacity(n_full + 64 * n_full / 10);
    for (j, &f) in kept.iter().enumerate() {
        trip.push(Triplet::new(f, j, 1.0));
    }
    for (ai, (a, plan)) in attachments.iter().zip(&plans).enumerate() {
        for (pi, pt) in plan.patches.iter().enumerate() {
            let (p, piv) = (&pt.nodes, &pt.piv);
            let cp = |i: usize, col: usize| pt.r[(i, col)];
            let ncols = 3 * p.len();
            let c_d = Mat::<f64>::from_fn(6, 6, |i, j| cp(i, piv[j]));
            // D_p [−C_r, I]: rows = dependent DOFs, columns = the patch's DOFs then s_p.
            let mut rhs = Mat::<f64>::zeros(6, ncols + 6);
            for col in 0..ncols {
                if !piv.contains(&col) {
                    for i in 0..6 {
                        rhs[(i, col)] = -cp(i, col);
                    }
                }
            }
            for i in 0..6 {
                rhs[(i, ncols + i)] = 1.0;
            }
            let t = c_d.full_piv_lu().solve(&rhs);
            for (row, &dcol) in piv.iter().enumerate() {
                let f = 3 * a.vn.nodes[p[dcol / 3]] + dcol % 3;
                for col in 0..ncols {
                    let v = t[(row, col)];
                    if !piv.contains(&col) && v != 0.0 {
                        let g = 3 * a.vn.nodes[p[col / 3]] + col % 3;
                        trip.push(Triplet::new(f, new_of[g], v));
                    }
                }
                // s_p: its own coordinates, or for the hub U − Σ_{q≠h} B_q s_q.
                let d: [f64; 6] = std::array::from_fn(|i| t[(row, ncols + i)]);
                if pi == plan.hub {
                    for (i, &v) in d.iter().enumerate() {
                        trip.push(Triplet::new(f, virtual_offset + 6 * ai + i, v));
                    }
                    for (qi, &s) in share_of[ai].iter().enumerate() {
                        if qi == plan.hub {
                            continue;
                        }
                        let b = &plan.patches[qi].b;
                        for j in 0..6 {
                            let v: f64 = (0..6).map(|i| d[i] * b[(i, j)]).sum();
                            trip.push(Triplet::new(f, s + j, -v));
                        }
                    }
                } else {
                    for (i, &v) in d.iter().enumerate() {
                        trip.push(Triplet::new(f, share_of[ai][pi] + i, v));
                    }
                }
            }
        }
    }
    let t = SparseMat::try_new_from_triplets(n_full, n, &trip)
        .unwrap_or_else(|_| unreachable!("triplets of T are in range"));
    drop(trip);
    let tt =
        t.as_ref().transpose().to_col_major().unwrap_or_else(|_| unreachable!("transpose of T"));
    let (k_new, m_new) = congruence_pair(k, m, &t, &tt);
    PatchTransform { t, k: k_new, m: m_new, kept, shares, virtual_offset }
}

/// `(Tᵀ k T, Tᵀ m T)` for `k`, `m` sharing one pattern (both triangles stored), `T` given by
/// columns (`t`, CSC) and by rows (`tt`, the CSC of `Tᵀ`): both results on one pattern with
/// sorted rows.
///
/// `T` is the identity on the kept DOFs plus six dense-ish rows per patch, so the general
/// sparse product `Tᵀ (k T)` (two products per matrix, an intermediate `k T` and a sort) does
/// much more work than needed. Here column `b` of the result is gathered directly:
/// `Σ_g T[g, b] Σ_f T[f, ·]ᵀ k[f, g]` over the rows `g` of column `b` of `T`, the stored entries
/// `f` of column `g` of `k` and the row `f` of `T` (one entry for a kept DOF), so every stored
/// entry of `k` is read once per image pair, for `k` and `m` in the same traversal, by the
/// kernel the machine's sparse assembly uses ([`crate::solve::gather::gather_pair`]: two
/// parallel passes over the columns, counting rows, then summing and writing them sorted). The pattern is
/// the structural one of the product (a cancellation leaves an explicit zero), as faer's
/// symbolic product gives; the values equal it up to the order of the sums (test
/// `congruence_matches_sparse_products`).
pub(crate) fn congruence_pair(
    k: &SparseMat,
    m: &SparseMat,
    t: &SparseMat,
    tt: &SparseMat,
) -> (SparseMat, SparseMat) {
    let n = t.ncols();
    debug_assert_eq!(k.symbolic().col_ptr(), m.symbolic().col_ptr());
    debug_assert_eq!(k.symbolic().row_idx(), m.symbolic().row_idx());
    let (kcp, krow, kv, mv) = (k.symbolic().col_ptr(), k.symbolic().row_idx(), k.val(), m.val());
    let (tcp, trow, tv) = (t.symbolic().col_ptr(), t.symbolic().row_idx(), t.val());
    let (rcp, rcol, rv) = (tt.symbolic().col_ptr(), tt.symbolic().row_idx(), tt.val());
    // compressed storage (no per-column counts): column j is `ptr[j]..ptr[j + 1]`
    assert!(
        k.symbolic().col_nnz().is_none()
            && t.symbolic().col_nnz().is_none()
            && tt.symbolic().col_nnz().is_none(),
        "congruence_pair: compressed matrices expected"
    );
    let g = Gather { tcp, trow, tv, kcp, krow, kv, mv, rcp, rcol, rv };
    gather_pair(n, &g)
}

/// The arrays [`congruence_pair`] reads: `T` by columns (`tcp`, `trow`, `tv`), `k` and `m` on
/// one pattern (`kcp`, `krow`, `kv`, `mv`), `T` by rows (`rcp`, `rcol`, `rv`).
struct Gather<'a> {
    tcp: &'a [usize],
    trow: &'a [usize],
    tv: &'a [f64],
    kcp: &'a [usize],
    krow: &'a [usize],
    kv: &'a [f64],
    mv: &'a [f64],
    rcp: &'a [usize],
    rcol: &'a [usize],
    rv: &'a [f64],
}

impl ColumnGather for Gather<'_> {
    /// Calls `f(a, w_k, w_m)` for every term `T[f, a] k[f, g] T[g, b]` (and `m`'s) of column
    /// `b` of the congruence.
    #[inline(always)]
    fn column(&self, b: usize, mut f: impl FnMut(usize, f64, f64)) {
        for p in self.tcp[b]..self.tcp[b + 1] {
            let (g, tgb) = (self.trow[p], self.tv[p]);
            for q in self.kcp[g]..self.kcp[g + 1] {
                let row = self.krow[q];
                let (wk, wm) = (self.kv[q] * tgb, self.mv[q] * tgb);
                for r in self.rcp[row]..self.rcp[row + 1] {
                    let c = self.rv[r];
                    f(self.rcol[r], c * wk, c * wm);
                }
            }
        }
    }
}
