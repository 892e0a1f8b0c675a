//! Lowest eigenpairs of the generalized symmetric problem `K φ = λ M φ` (method.md, modal
//! analysis of Eq. (1); `K` symmetric positive semi-definite — a free–free part has up to six
//! rigid-body modes —, `M` SPD) by **shift-invert block Lanczos** with thick restarts.
//!
//! # Method
//! With a shift `σ` below the spectrum (`σ < 0`, so `A = K − σM` is SPD even with rigid modes,
//! and one sparse Cholesky `A = LLᵀ` suffices), the operator `Op = A⁻¹ M` is self-adjoint in
//! the `M` inner product with eigenvalues `θ = 1/(λ − σ)`; the lowest `λ` are the largest `θ`,
//! well separated (Ericsson & Ruhe, *Math. Comp.* 35 (1980) 1251–1268; Grimes, Lewis &
//! Simon, *SIAM J. Matrix Anal. Appl.* 15 (1994) 228–272). We build an `M`-orthonormal basis
//! `V` block by block (`b` right-hand sides per triangular solve: BLAS-3 friendly):
//!
//! - `W = Op V_j`, then two passes of classical Gram–Schmidt against the whole basis in the
//!   `M` inner product (`C = (MV)ᵀ W`, `W ← W − V C`; "twice is enough", Giraud et al.,
//!   *Numer. Math.* 101 (2005) 87–100) — full reorthogonalisation;
//! - `W = V_{j+1} R` by modified Gram–Schmidt (twice) inside the block with `M`-norms; a
//!   column that vanishes (invariant subspace, or exact multiplicity larger than `b`) is
//!   replaced by a random vector orthogonal to the basis, so multiple eigenvalues are found
//!   with full multiplicity (shift-invert Lanczos with random restarts of deflated vectors);
//! - the projected matrix `H = Vᵀ M Op V` is stored in full (so the relation
//!   `Op V = V H + V_next B` holds after restarts); Ritz pairs `(θ, V s)` come from the dense
//!   symmetric eigen-decomposition of `H`; the residual estimate is `‖B s‖₂` (exact `M`-norm
//!   of `Op y − θ y`), accepted when `≤ tol_int · θ`;
//! - thick restart (Wu & Simon, *SIAM J. Matrix Anal. Appl.* 22 (2000) 602–616): keep the
//!   best Ritz vectors and the unprocessed block, `H` becomes an arrow matrix.
//!
//! When the wanted Ritz estimates have converged, the **true** relative residuals are
//! computed for every returned pair; if one exceeds the tolerance the iteration continues with
//! a tighter internal tolerance; when the step budget is exhausted, [`SolveError::NotConverged`]
//! is returned (never unconverged numbers).
//!
//! **Internal tolerance.** The Ritz estimate `‖B s_i‖` decides when the true residuals are
//! computed (a product with `K` and `M` of the wanted vectors). Every wanted pair starts at
//! `min(100·tol, 10⁻³) · θ`; when a check fails, each failed pair's own estimate tolerance
//! becomes its estimate at the check times `½ t_i / r_i` (`r_i` its true residual, `t_i` its
//! tolerance; at least halved): the estimate and the true residual are two norms of the same
//! residual direction and shrink together, so the next check is usually the last. (A common
//! ×10⁻² step for all pairs needed four checks on the 40k-DOF bracket's 15 fixed-interface
//! modes, the worst pair starting 4·10³ above its tolerance; the per-pair step, two.)
//!
//! **Relative residual.** `r_i = ‖Kφ_i − λ_i Mφ_i‖₂ / max(‖Kφ_i‖₂, |σ|‖Mφ_i‖₂)`. For elastic
//! modes (`λ ≫ |σ|`) this is `‖Kφ − λMφ‖/‖Kφ‖`; for rigid-body modes (`Kφ ≈ 0`) the
//! denominator is floored at `|σ|‖Mφ‖`: their eigenvalue is then resolved to an absolute
//! accuracy of about `tol·|σ|`, i.e. at the scale of the first elastic eigenvalue (see the
//! automatic shift). The roundoff floor of either ratio is about `ε·λ_max/λ`.
//!
//! **Tolerance.** A pair is accepted when `r_i ≤ max(tol, c·ε·λ̂_max / max(|λ_i|, |σ|))`,
//! `λ̂_max = max_j K_jj / M_jj` (an estimate of the largest eigenvalue, within a small factor
//! for finite-element pencils), `c =` [`ROUNDOFF_FACTOR`]: a backward-stable solve leaves
//! errors of relative size `ε` in the high-frequency content of `φ`, which `K` amplifies by up
//! to `λ_max` while `‖Kφ‖ ≈ λ_i‖Mφ‖`; the ratio `λ_max/λ_i` (the conditioning of the pair) is
//! large for thin or finely meshed parts (a 1 mm plate of 100 mm: `λ̂_max/λ_1 ≈ 1e9`, floor
//! `≈ 2e-5`). Below that floor no solver can go, and asking for it is what failed before. The
//! tolerance applied is reported ([`EigenInfo::tolerance`]).
//!
//! **Automatic shift.** Let `ρ` be the median of `K_ii / M_ii` (a cheap scale of the upper
//! spectrum). A first factorization at `σ₀ = −10⁻⁸ρ` is always SPD with a wide margin (the
//! smallest eigenvalue of `K − σ₀M` is `≥ |σ₀|·λ_min(M)`, far above roundoff `ε‖K‖`) and
//! gives near-optimal convergence (`θ ≈ 1/λ`). Two block steps then estimate the spectrum:
//! Ritz values `|λ̃| < 10|σ₀|` are taken as rigid-body modes. If there are none, `σ₀` is
//! kept (one factorization) and the probe's basis is simply continued (its block solves are
//! not wasted). Otherwise `σ₀` is too close to the
//! rigid modes for their residual test (floor `ε·λ_max/|σ₀|`), and the problem is refactored
//! (same symbolic analysis) at `σ = −λ̃_e/2`, `λ̃_e` the lowest elastic Ritz value (an upper
//! bound of the first elastic eigenvalue, so the shift stays below the spectrum yet at its
//! scale).
//!
//! **Sturm check.** After convergence a few guard pairs beyond `count` are known; the check
//! shift `σ_c` is placed at the middle of the first relative gap `> 10⁻³` (or else the widest
//! gap) after the `count`-th eigenvalue — so a cluster straddling `count` is kept whole — and
//! the inertia of `K − σ_c M` ([`super::sparse::CholeskySymbolic::inertia`], Sylvester) must
//! equal the number of computed eigenvalues below `σ_c`. In exact arithmetic a block Krylov
//! space holds at most `b` copies of an eigenvalue; when the check shows missing eigenvalues,
//! the unprocessed block is widened with random directions `M`-orthogonal to the basis (their
//! coupling to the processed columns is exactly zero, so the Lanczos relation is kept) and the
//! iteration continues (at most three times), before [`SolveError::MissedEigenvalues`].
//! Without the Sturm check, eigenvalues of multiplicity `> b` may be returned with too small a
//! multiplicity: keep it on, or choose `b` above the expected multiplicity.
//!
//! **Early Sturm shift.** The check's `LDLᵀ` needs only its shift. Where the caller knows a
//! shift `σ_e` above the `count`-th eigenvalue in advance ([`EigenParams::early_sturm_shift`];
//! for the full FE reference of a machine: between the reduced machine's `count`-th and next
//! eigenvalue, upper bounds of the full ones since component mode synthesis is a
//! Rayleigh–Ritz method), the factorization of `K − σ_e M` runs on a second thread while the
//! iteration runs. Without such a shift, `σ_e` is placed as above (first relative gap
//! `> 10⁻³` after the `count`-th value) as soon as the Ritz values have settled — the
//! estimate `‖B s_i‖` of every wanted and guard pair within [`EARLY_SETTLE`] `= 10⁻¹` of its
//! `θ_i` —, several block steps before the wanted pairs pass their test, and its
//! factorization runs on the second core beside those steps (the iteration's block solves
//! run on one thread, so that core is otherwise idle but for the `M` products). Ritz values
//! are upper bounds of the eigenvalues (Poincaré), so every wanted eigenvalue lies below a
//! shift placed above the `count`-th Ritz value; an estimate of `10⁻¹ θ` bounds the Ritz
//! value's error by about `10⁻² λ` (its square), small against the gaps over the guard pairs.
//! Measured on bracket.msh (35,736 DOFs, 20 clamped modes; 40,497 DOFs, 15 fixed-interface
//! modes): the factorization starts at block step 8 of 17 and 7 of 14, where the earlier
//! threshold `√t = 10⁻³` waited for steps 11 and 10; on bracket_fine.msh (98,451 and
//! 108,546 DOFs) at steps 8 of 16 and 6 of 14; every early count was accepted. At convergence the
//! check passes with `σ_e` if every wanted pair lies below it, no computed value (guard pairs
//! included) lies within `10⁻⁴ σ_e` of it, and the inertia equals the number of computed
//! values below it; otherwise (a failed or mismatching early count) the check runs as above
//! at the computed gap, so no pair is accepted without a matching count.
//!
//! **Measured** (`lanczos_speed_lattice_40`, shared 2-core machine under a load of ~5, so
//! figures are pessimistic): 3-D lattice 40³ × 3 DOF (n = 192 000, nnz(L) = 8.0e7), 20 modes,
//! block 8: factor 9.9 s, iterate 29.7 s (34 block steps), Sturm 10.9 s.

// Index loops over (row, column) pairs read better than iterator chains in this numeric code.
#![allow(clippy::needless_range_loop)]

use std::time::Instant;

use faer::linalg::matmul::matmul;
use faer::sparse::SparseColMatRef;
use faer::{Accum, Mat, Par, Side};

use super::sparse::{
    check_same_pattern, shifted, shifted_values, Cholesky, CholeskySymbolic, Inertia, SolveError,
};
use super::spmm::{sym_mul, sym_mul_pair};
use crate::small::SplitMix64;

/// Parameters of [`lowest_eigenpairs`].
#[derive(Debug, Clone, Copy)]
pub struct EigenParams {
    /// Number of lowest eigenpairs wanted (`1 ≤ count ≤ n`).
    pub count: usize,
    /// Shift `σ` (rad²/s² like `λ`); must lie below the lowest eigenvalue (`K − σM` SPD).
    /// `None`: automatic (see the module documentation).
    pub shift: Option<f64>,
    /// Required relative residual of every returned pair (default `1e-8`).
    pub tolerance: f64,
    /// Budget of block Lanczos steps (each = one block triangular solve); default 500.
    pub max_iterations: usize,
    /// Block size `b` (right-hand sides per solve); default 8.
    pub block_size: usize,
    /// Extra pairs beyond `count` converged to locate the Sturm gap; `None`: `max(3, count/4)`.
    pub guard: Option<usize>,
    /// Maximum basis size; `None`: `max(3·(count+guard), count+guard+16b)`.
    pub max_basis: Option<usize>,
    /// Verify the count by the inertia of `K − σ_c M` (one LDLᵀ).
    pub sturm_check: bool,
    /// A Sturm-check shift known before the iteration (module documentation, "Early Sturm
    /// shift"): its `LDLᵀ` runs on a second thread while the iteration runs. `None`
    /// (default): the check's shift is placed after convergence only.
    pub early_sturm_shift: Option<f64>,
    /// Parallelism of the sparse factorizations (symbolic/numeric `LLᵀ`, `LDLᵀ`).
    pub par: Par,
    /// Parallelism of the iteration (block solves, sparse and dense products). Default
    /// `Par::Seq`: on the shared 2-core machine, faer's rayon path for tall-skinny products
    /// (`VᵀW`, 192k × 75 × 8) took 1.2 s against 0.02 s sequentially, and an 8-column
    /// supernodal solve 1.9 s against 0.41 s (measured under load, see the speed test).
    pub par_iterate: Par,
    /// Parallelism of the sparse products `M X`, `K X` of the iteration (blocked kernel of
    /// [`super::spmm`], parallel over rows). Default `Par::rayon(0)`.
    pub par_spmm: Par,
    /// Seed of the random start block.
    pub seed: u64,
}

impl Default for EigenParams {
    fn default() -> Self {
        Self {
            count: 10,
            shift: None,
            tolerance: 1e-8,
            max_iterations: 500,
            block_size: 8,
            guard: None,
            max_basis: None,
            sturm_check: true,
            early_sturm_shift: None,
            par: Par::rayon(0),
            par_iterate: Par::Seq,
            par_spmm: Par::rayon(0),
            seed: 0x5eed_1a9c_2b3d_4e5f,
        }
    }
}

impl EigenParams {
    /// Checks the parameters that do not depend on the matrices.
    pub fn validate(&self) -> Result<(), SolveError> {
        let bad = |name, reason: &str| {
            Err(SolveError::InvalidParameter { name, reason: reason.to_string() })
        };
        if self.count == 0 {
            return bad("count", "must be at least 1");
        }
        if !(self.tolerance > 0.0 && self.tolerance < 1.0) {
            return bad("tolerance", "must lie in (0, 1)");
        }
        if self.max_iterations == 0 {
            return bad("max_iterations", "must be at least 1");
        }
        if self.block_size == 0 {
            return bad("block_size", "must be at least 1");
        }
        if let Some(s) = self.shift {
            if !s.is_finite() {
                return bad("shift", "must be finite");
            }
        }
        if let Some(s) = self.early_sturm_shift {
            if !s.is_finite() {
                return bad("early_sturm_shift", "must be finite");
            }
        }
        Ok(())
    }
}

/// Diagnostics of [`lowest_eigenpairs`].
#[derive(Debug, Clone, PartialEq)]
pub struct EigenInfo {
    /// Shift `σ` of the final factorization.
    pub shift: f64,
    /// Largest residual tolerance applied to a returned pair: `params.tolerance`, or its
    /// round-off floor where that is higher (module documentation, "Tolerance").
    pub tolerance: f64,
    /// The estimate `λ̂_max = max K_jj / M_jj` of the largest eigenvalue used for that floor.
    pub lambda_max: f64,
    /// Block Lanczos steps (block solves) performed, including the start block(s).
    pub iterations: usize,
    /// Thick restarts.
    pub restarts: usize,
    /// Numeric Cholesky factorizations (1, or 2 when the automatic shift was refined).
    pub factorizations: usize,
    /// Maximum basis size (columns of the Lanczos basis).
    pub subspace: usize,
    /// Block size used.
    pub block_size: usize,
    /// Stored entries of the Cholesky factor.
    pub nnz_factor: usize,
    /// Negative pivots of `K − σ_c M` when the Sturm check ran.
    pub sturm_count: Option<usize>,
    /// The Sturm check shift `σ_c`.
    pub sturm_shift: Option<f64>,
    /// When the check's count is the early one (module documentation, "Early Sturm shift"):
    /// the block step at which its `LDLᵀ` started beside the iteration (0: a caller's shift,
    /// from the start). `None`: the check ran after convergence.
    pub sturm_started_at: Option<usize>,
    /// Seconds in symbolic + numeric factorizations.
    pub seconds_factor: f64,
    /// Seconds in the Lanczos iteration and residual checks.
    pub seconds_iterate: f64,
    /// Seconds in the Sturm check (with an early shift that passed: the wait for its
    /// factorization after convergence, the rest ran beside the iteration).
    pub seconds_sturm: f64,
}

/// Result of [`lowest_eigenpairs`].
#[derive(Debug, Clone)]
pub struct Eigen {
    /// Eigenvalues `λ = ω²` (rad²/s² for SI `K`, `M`), ascending, `count` of them.
    pub values: Vec<f64>,
    /// Eigenvectors, `n × count`, column `i` for `values[i]`, `M`-orthonormal (`ΦᵀMΦ = I`).
    pub vectors: Mat<f64>,
    /// `‖Kφ − λMφ‖₂ / max(‖Kφ‖₂, |σ|‖Mφ‖₂)` per pair (all `≤ tolerance`).
    pub relative_residuals: Vec<f64>,
    /// Diagnostics.
    pub info: EigenInfo,
}

/// Block shift-invert Lanczos state: `M`-orthonormal basis `V` (`n × cap`, first `cur`
/// columns used, first `p` processed), `MV = M V`, projected matrix `H` (`cap × cap`).
struct Lanczos<'a> {
    m: SparseColMatRef<'a, usize, f64>,
    chol: Factor<'a>,
    /// Parallelism of the dense block operations.
    par: Par,
    /// Parallelism of the sparse products `M X`.
    par_spmm: Par,
    n: usize,
    cap: usize,
    v: Mat<f64>,
    mv: Mat<f64>,
    h: Mat<f64>,
    p: usize,
    cur: usize,
    /// Deterministic start vectors.
    rng: SplitMix64,
    /// Columns whose `M v` was recomputed after a strong in-block cancellation.
    recomputed: usize,
}

/// The operator's factor: computed here, or the caller's (borrowed, not copied: a full
/// machine's factor is hundreds of megabytes).
enum Factor<'a> {
    Owned(Cholesky),
    Borrowed(&'a Cholesky),
}

impl std::ops::Deref for Factor<'_> {
    type Target = Cholesky;
    fn deref(&self) -> &Cholesky {
        match self {
            Factor::Owned(c) => c,
            Factor::Borrowed(c) => c,
        }
    }
}

/// An `n × 0` matrix with room for `cap` columns (reserved, not yet touched: see
/// `Lanczos::grow`).
fn basis_storage(n: usize, cap: usize) -> Mat<f64> {
    let mut a = Mat::<f64>::with_capacity(n, cap);
    a.resize_with(n, 0, |_, _| 0.0);
    a
}

/// In-block MGS cancellation `‖x₀‖_M / ‖x‖_M` above which `M v` of a new basis column is
/// recomputed by a product instead of being carried along (rounding amplified at most 8×).
const RECOMPUTE_CANCELLATION: f64 = 8.0;

/// Output of `Lanczos::verify`: Ritz values `λ` (`nev`), M-normalized vectors (`n × count`),
/// true relative residuals (`count`).
type Verified = (Vec<f64>, Mat<f64>, Vec<f64>);

/// Ritz pairs of the current basis, sorted by decreasing `θ` (increasing `λ`).
struct Ritz {
    theta: Vec<f64>,
    /// Eigenvectors of `H` (`p × p`), columns in the order of `theta`.
    s: Mat<f64>,
    /// `‖B s_i‖₂`.
    estimate: Vec<f64>,
}

impl<'a> Lanczos<'a> {
    fn new(
        m: SparseColMatRef<'a, usize, f64>,
        chol: Factor<'a>,
        par: Par,
        par_spmm: Par,
        cap: usize,
        seed: u64,
    ) -> Self {
        let n = m.ncols();
        Self {
            m,
            chol,
            par,
            par_spmm,
            n,
            cap,
            v: basis_storage(n, cap),
            mv: basis_storage(n, cap),
            h: Mat::zeros(cap, cap),
            p: 0,
            cur: 0,
            rng: SplitMix64::new(seed),
            recomputed: 0,
        }
    }

    /// Makes the first `cols` columns of `V` and `M V` addressable (zeros where new): the
    /// storage grows with the basis inside the capacity reserved for `cap` columns, so a
    /// basis that converges before it fills touches only the memory it uses.
    fn grow(&mut self, cols: usize) {
        if cols > self.v.ncols() {
            let cols = cols.min(self.cap);
            self.v.resize_with(self.n, cols, |_, _| 0.0);
            self.mv.resize_with(self.n, cols, |_, _| 0.0);
        }
    }

    /// `M x` by the blocked symmetric kernel ([`super::spmm`]).
    fn spmv(&self, x: faer::MatRef<'_, f64>) -> Result<Mat<f64>, SolveError> {
        sym_mul(self.m, x, self.par_spmm)
    }

    /// Orthogonalizes `w` (with `mw = M w`) against the first `cur` basis columns (two CGS
    /// passes); returns the coefficients (`cur × w`).
    fn project_out(&self, w: &mut Mat<f64>, mw: Option<&mut Mat<f64>>) -> Mat<f64> {
        let cur = self.cur;
        let mut total = Mat::<f64>::zeros(cur, w.ncols());
        if cur == 0 {
            return total;
        }
        let v = self.v.subcols(0, cur);
        let mv = self.mv.subcols(0, cur);
        let mut c = Mat::<f64>::zeros(cur, w.ncols());
        let mut mw = mw;
        for _ in 0..2 {
            matmul(c.as_mut(), Accum::Replace, mv.transpose(), w.as_ref(), 1.0, self.par);
            matmul(w.as_mut(), Accum::Add, v, c.as_ref(), -1.0, self.par);
            if let Some(mw) = mw.as_deref_mut() {
                matmul(mw.as_mut(), Accum::Add, mv, c.as_ref(), -1.0, self.par);
            }
            total += &c;
        }
        total
    }

    /// A random vector `M`-orthogonal to the basis and to `extra` (with `M extra`), normalized.
    fn random_orthogonal(
        &mut self,
        extra: &[(Vec<f64>, Vec<f64>)],
    ) -> Result<(Vec<f64>, Vec<f64>), SolveError> {
        let n = self.n;
        let mut x = Mat::<f64>::from_fn(n, 1, |_, _| self.rng.next_centered());
        for _ in 0..2 {
            let mut mx = self.spmv(x.as_ref())?;
            self.project_out(&mut x, Some(&mut mx));
            let mut xs: Vec<f64> = x.col_as_slice(0).to_vec();
            let mut mxs: Vec<f64> = mx.col_as_slice(0).to_vec();
            for (q, mq) in extra {
                let c = dot(mq, &xs);
                axpy(-c, q, &mut xs);
                axpy(-c, mq, &mut mxs);
            }
            x.col_as_slice_mut(0).copy_from_slice(&xs);
        }
        let mx = self.spmv(x.as_ref())?;
        let nrm = dot(x.col_as_slice(0), mx.col_as_slice(0)).max(0.0).sqrt();
        let inv = if nrm > 0.0 { 1.0 / nrm } else { 0.0 };
        Ok((
            x.col_as_slice(0).iter().map(|a| a * inv).collect(),
            mx.col_as_slice(0).iter().map(|a| a * inv).collect(),
        ))
    }

    /// `M`-orthonormalizes the block `w` (already orthogonal to the basis; `mw = M w`
    /// computed exactly) by MGS twice and appends it to the basis; `orig_norm2[j]` is the
    /// squared `M`-norm of column `j` before projection (deflation reference). Returns `R`
    /// (`w × w`, rows of appended columns) and the number of appended columns.
    ///
    /// `M V` of the new columns is carried along the MGS updates (the same linear
    /// combinations as `V`). Its rounding error relative to `‖M v‖` is amplified by the
    /// cancellation `‖x₀‖_M / ‖x‖_M` of the in-block MGS; for the columns where that exceeds
    /// [`RECOMPUTE_CANCELLATION`], `M v` is recomputed exactly by one (narrower) product,
    /// so `MV` stays at rounding level of the exact product for every column.
    fn append_block(
        &mut self,
        w: Mat<f64>,
        mw: Mat<f64>,
        orig_norm2: &[f64],
    ) -> Result<(Mat<f64>, usize), SolveError> {
        let n = self.n;
        let bw = w.ncols();
        let room = (self.cap - self.cur).min(n - self.cur);
        let mut r = Mat::<f64>::zeros(bw, bw);
        let mut kept: Vec<(Vec<f64>, Vec<f64>)> = Vec::with_capacity(bw);
        let mut recompute: Vec<usize> = Vec::new();
        for j in 0..bw {
            if kept.len() == room {
                break;
            }
            let mut x = w.col_as_slice(j).to_vec();
            let mut mx = mw.col_as_slice(j).to_vec();
            let nrm0 = dot(&x, &mx).max(0.0).sqrt();
            for _ in 0..2 {
                for (i, (q, mq)) in kept.iter().enumerate() {
                    let c = dot(mq, &x);
                    axpy(-c, q, &mut x);
                    axpy(-c, mq, &mut mx);
                    r[(i, j)] += c;
                }
            }
            let nrm = dot(&x, &mx).max(0.0).sqrt();
            let reference = orig_norm2[j].max(0.0).sqrt();
            if nrm > 1e-10 * reference && nrm > 0.0 {
                let inv = 1.0 / nrm;
                x.iter_mut().for_each(|a| *a *= inv);
                mx.iter_mut().for_each(|a| *a *= inv);
                r[(kept.len(), j)] = nrm;
                if nrm * RECOMPUTE_CANCELLATION < nrm0 {
                    recompute.push(kept.len());
                }
                // Move the coefficients of column j to row `kept.len()`: rows are indexed by
                // kept columns, which coincide with j while nothing has been deflated.
                kept.push((x, mx));
            } else {
                // Deflated: the Krylov block lost a direction; continue with a random one
                // (no coupling in R; its M v is exact).
                let fresh = self.random_orthogonal(&kept)?;
                kept.push(fresh);
            }
        }
        let nk = kept.len();
        self.grow(self.cur + nk);
        for (c, (q, mq)) in kept.iter().enumerate() {
            let col = self.cur + c;
            self.v.col_as_slice_mut(col).copy_from_slice(q);
            self.mv.col_as_slice_mut(col).copy_from_slice(mq);
        }
        if !recompute.is_empty() {
            let x = Mat::<f64>::from_fn(n, recompute.len(), |i, c| {
                self.v[(i, self.cur + recompute[c])]
            });
            let mx = self.spmv(x.as_ref())?;
            for (c, &col) in recompute.iter().enumerate() {
                self.mv.col_as_slice_mut(self.cur + col).copy_from_slice(mx.col_as_slice(c));
            }
            self.recomputed += recompute.len();
        }
        self.cur += nk;
        Ok((r, nk))
    }

    /// Start block `V_0 = orth(Op X)`, `X` random (so the basis lies in the range of `Op`).
    fn start(&mut self, b: usize) -> Result<(), SolveError> {
        let n = self.n;
        let x = Mat::<f64>::from_fn(n, b, |_, _| self.rng.next_centered());
        let mut w = self.spmv(x.as_ref())?;
        self.chol.solve_in_place_with(w.as_mut(), self.par)?;
        // Deflation reference: the M-norms of Op X themselves.
        let mw = self.spmv(w.as_ref())?;
        let norms: Vec<f64> = (0..b).map(|j| dot(w.col_as_slice(j), mw.col_as_slice(j))).collect();
        let (_, nk) = self.append_block(w, mw, &norms)?;
        self.p = 0;
        debug_assert!(nk > 0);
        Ok(())
    }

    /// One block step: applies `Op` to the unprocessed block `V[:, p..cur]`.
    /// Returns `false` if there was nothing to process (the basis spans an invariant space).
    fn step(&mut self) -> Result<bool, SolveError> {
        let (p, cur) = (self.p, self.cur);
        let bw = cur - p;
        if bw == 0 {
            return Ok(false);
        }
        let mut w = self.mv.subcols(p, bw).to_owned();
        self.chol.solve_in_place_with(w.as_mut(), self.par)?;
        let coef = self.project_out(&mut w, None);
        // squared M-norm of Op v before projection = ‖coef‖² + ‖w⊥‖²_M
        let mw = self.spmv(w.as_ref())?;
        let orig: Vec<f64> = (0..bw)
            .map(|j| {
                let c2: f64 = (0..cur).map(|i| coef[(i, j)] * coef[(i, j)]).sum();
                c2 + dot(w.col_as_slice(j), mw.col_as_slice(j))
            })
            .collect();
        for j in 0..bw {
            for i in 0..cur {
                self.h[(i, p + j)] = coef[(i, j)];
            }
        }
        let (r, nk) = self.append_block(w, mw, &orig)?;
        for i in 0..nk {
            for j in 0..bw {
                self.h[(cur + i, p + j)] = r[(i, j)];
            }
        }
        self.p = cur;
        Ok(true)
    }

    fn ritz(&self) -> Result<Ritz, SolveError> {
        let p = self.p;
        let hs = Mat::<f64>::from_fn(p, p, |i, j| 0.5 * (self.h[(i, j)] + self.h[(j, i)]));
        let evd =
            hs.self_adjoint_eigen(Side::Lower).map_err(|_| SolveError::DenseEigenNoConvergence)?;
        let vals = evd.S().column_vector();
        let mut order: Vec<usize> = (0..p).collect();
        order.sort_by(|&a, &b| vals[b].total_cmp(&vals[a]));
        let u = evd.U();
        let s = Mat::<f64>::from_fn(p, p, |i, j| u[(i, order[j])]);
        let theta: Vec<f64> = order.iter().map(|&j| vals[j]).collect();
        let bw = self.cur - p;
        let estimate = (0..p)
            .map(|j| {
                let mut acc = 0.0;
                for i in 0..bw {
                    let mut t = 0.0;
                    for l in 0..p {
                        t += self.h[(p + i, l)] * s[(l, j)];
                    }
                    acc += t * t;
                }
                acc.sqrt()
            })
            .collect();
        Ok(Ritz { theta, s, estimate })
    }

    /// Thick restart keeping the first `keep` Ritz vectors and the unprocessed block.
    fn restart(&mut self, ritz: &Ritz, keep: usize) {
        let (p, cur) = (self.p, self.cur);
        let bw = cur - p;
        let sk = ritz.s.subcols(0, keep);
        let mut y = Mat::<f64>::zeros(self.n, keep);
        let mut my = Mat::<f64>::zeros(self.n, keep);
        matmul(y.as_mut(), Accum::Replace, self.v.subcols(0, p), sk, 1.0, self.par);
        matmul(my.as_mut(), Accum::Replace, self.mv.subcols(0, p), sk, 1.0, self.par);
        let u = self.v.subcols(p, bw).to_owned();
        let mu = self.mv.subcols(p, bw).to_owned();
        // coupling of the unprocessed block to the kept Ritz vectors: B S_k
        let b_old = self.h.submatrix(p, 0, bw, p).to_owned();
        let mut bs = Mat::<f64>::zeros(bw, keep);
        matmul(bs.as_mut(), Accum::Replace, b_old.as_ref(), sk, 1.0, Par::Seq);
        self.v.subcols_mut(0, keep).copy_from(&y);
        self.mv.subcols_mut(0, keep).copy_from(&my);
        self.v.subcols_mut(keep, bw).copy_from(&u);
        self.mv.subcols_mut(keep, bw).copy_from(&mu);
        self.h.fill(0.0);
        for i in 0..keep {
            self.h[(i, i)] = ritz.theta[i];
        }
        for i in 0..bw {
            for j in 0..keep {
                self.h[(keep + i, j)] = bs[(i, j)];
            }
        }
        self.p = keep;
        self.cur = keep + bw;
    }

    /// Adds up to `extra` random columns, M-orthogonal to the basis, to the unprocessed block
    /// (their coupling to the processed columns is exactly zero). Returns how many were added.
    fn widen(&mut self, extra: usize) -> Result<usize, SolveError> {
        let mut added = 0;
        while added < extra && self.cur < self.cap && self.cur < self.n {
            let (x, mx) = self.random_orthogonal(&[])?;
            let col = self.cur;
            self.grow(col + 1);
            self.v.col_as_slice_mut(col).copy_from_slice(&x);
            self.mv.col_as_slice_mut(col).copy_from_slice(&mx);
            self.cur += 1;
            added += 1;
        }
        Ok(added)
    }

    /// Ritz values `λ` for the first `nev` Ritz values, the first `count` Ritz vectors `φ`
    /// exactly M-normalized, and their true relative residuals (module documentation). `K φ`
    /// and `M φ` come from one fused exact product (the guard pairs beyond `count` only
    /// place the Sturm shift: their vectors are not needed).
    fn verify(
        &self,
        k: SparseColMatRef<'_, usize, f64>,
        rz: &Ritz,
        nev: usize,
        count: usize,
        sigma: f64,
    ) -> Result<Verified, SolveError> {
        let mut phi = self.vectors(rz, count);
        let lam: Vec<f64> = rz.theta[..nev].iter().map(|t| sigma + 1.0 / t).collect();
        let (mut kphi, mut mphi) = sym_mul_pair(k, self.m, phi.as_ref(), self.par_spmm)?;
        let mut res = Vec::with_capacity(count);
        for j in 0..count {
            let nm = dot(phi.col_as_slice(j), mphi.col_as_slice(j)).max(0.0).sqrt();
            if nm > 0.0 {
                let s = 1.0 / nm;
                phi.col_as_slice_mut(j).iter_mut().for_each(|a| *a *= s);
                mphi.col_as_slice_mut(j).iter_mut().for_each(|a| *a *= s);
                kphi.col_as_slice_mut(j).iter_mut().for_each(|a| *a *= s);
            }
            if j < count {
                let (kc, mc) = (kphi.col_as_slice(j), mphi.col_as_slice(j));
                let r: f64 =
                    kc.iter().zip(mc).map(|(a, b)| (a - lam[j] * b).powi(2)).sum::<f64>().sqrt();
                let kn = dot(kc, kc).sqrt();
                let mn = dot(mc, mc).sqrt();
                res.push(r / kn.max(sigma.abs() * mn).max(f64::MIN_POSITIVE));
            }
        }
        Ok((lam, phi, res))
    }

    /// Ritz vectors `V[:, 0..p] S[:, 0..k]`.
    fn vectors(&self, ritz: &Ritz, k: usize) -> Mat<f64> {
        let mut y = Mat::<f64>::zeros(self.n, k);
        matmul(
            y.as_mut(),
            Accum::Replace,
            self.v.subcols(0, self.p),
            ritz.s.subcols(0, k),
            1.0,
            self.par,
        );
        y
    }
}

/// Dot product with four partial sums (vectorizes; ordering differs from a plain sum only
/// at rounding level).
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0f64; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for l in 0..4 {
            acc[l] += x[l] * y[l];
        }
    }
    let tail: f64 = ra.iter().zip(rb).map(|(x, y)| x * y).sum();
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    y.iter_mut().zip(x).for_each(|(yi, xi)| *yi += alpha * xi);
}

/// Median of `K_ii / M_ii` (diagonals read from the full-storage matrices).
fn diagonal_ratio_median(
    k: SparseColMatRef<'_, usize, f64>,
    m: SparseColMatRef<'_, usize, f64>,
) -> f64 {
    diagonal_ratios(k, m).0
}

/// Median and largest of `K_jj / M_jj` over the columns with both positive (`(1, 1)` if none):
/// the largest is a cheap estimate of `λ_max` (within a small factor for finite-element
/// pencils), used for the round-off floor of the residual test.
fn diagonal_ratios(
    k: SparseColMatRef<'_, usize, f64>,
    m: SparseColMatRef<'_, usize, f64>,
) -> (f64, f64) {
    let n = k.ncols();
    let mut ratios = Vec::with_capacity(n);
    for j in 0..n {
        let rows = k.symbolic().row_idx_of_col_raw(j);
        if let Some(pos) = rows.iter().position(|&i| i == j) {
            let (kd, md) = (k.val_of_col(j)[pos], m.val_of_col(j)[pos]);
            if md > 0.0 && kd > 0.0 {
                ratios.push(kd / md);
            }
        }
    }
    if ratios.is_empty() {
        return (1.0, 1.0);
    }
    let max = ratios.iter().copied().fold(0.0, f64::max);
    let mid = ratios.len() / 2;
    let (_, med, _) = ratios.select_nth_unstable_by(mid, f64::total_cmp);
    (*med, max)
}

/// Memory budget of an eigensolver request (bytes) when the machine's available memory cannot
/// be read (4 GiB; see [`default_basis_budget`]).
pub const BASIS_BUDGET_FALLBACK_BYTES: usize = 4 << 30;

/// Share of the available memory an eigensolver request may use by default.
pub const BASIS_BUDGET_SHARE: f64 = 0.5;

/// The default memory budget of an eigensolver request (bytes): requests whose Lanczos basis
/// would need more ([`basis_bytes`]) are refused before any work. It is
/// [`BASIS_BUDGET_SHARE`] of the memory available now (`MemAvailable` of `/proc/meminfo`: free
/// memory plus what the kernel can reclaim, the assembly and the factor need the rest), or
/// [`BASIS_BUDGET_FALLBACK_BYTES`] where that cannot be read (not Linux). Callers may set
/// their own (the command line's `--max-memory`).
pub fn default_basis_budget() -> usize {
    basis_budget_for(available_memory())
}

/// The budget for `available` bytes of memory (`None`: unknown): [`BASIS_BUDGET_SHARE`] of it,
/// or [`BASIS_BUDGET_FALLBACK_BYTES`].
fn basis_budget_for(available: Option<usize>) -> usize {
    available
        .map(|b| (b as f64 * BASIS_BUDGET_SHARE) as usize)
        .unwrap_or(BASIS_BUDGET_FALLBACK_BYTES)
}

/// `MemAvailable` of `/proc/meminfo` in bytes, if readable.
pub fn available_memory() -> Option<usize> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    parse_mem_available(&text)
}

/// The `MemAvailable:   N kB` line of a `/proc/meminfo` text, in bytes.
fn parse_mem_available(text: &str) -> Option<usize> {
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let mut it = line["MemAvailable:".len()..].split_whitespace();
    let n: usize = it.next()?.parse().ok()?;
    match it.next() {
        Some("kB") => n.checked_mul(1024),
        None => Some(n),
        Some(_) => None,
    }
}

/// Approximate memory (bytes) of the Lanczos basis, its `M`-products and work blocks for
/// `count` pairs of an order-`n` problem with the default parameters (`8·n·(2·basis + 4·b)`).
pub fn basis_bytes(n: usize, count: usize) -> usize {
    let b = EigenParams::default().block_size.min(n);
    let nev = (count + (count / 4).max(3)).min(n);
    let cap = default_basis(nev, b).min(n);
    8usize.saturating_mul(n).saturating_mul(2 * cap + 4 * b)
}

/// Default maximum basis size for `nev` pairs (wanted and guard) with block size `b`:
/// `max(3·nev, nev + 16b)`. Room for about 16 block steps beyond the pairs before a thick
/// restart: the fixed-interface problems of the reductions and a part's 20 clamped modes
/// converge in 12–16 block steps of 8, so they run without a restart (each restart
/// discards Krylov information and costs block steps; on the 40k-DOF bracket, 15 modes:
/// 16 steps with 3 restarts at `nev + 6b`, 14 without). The storage grows with the basis
/// (`Lanczos::grow`), so the larger room costs memory only where it is used.
fn default_basis(nev: usize, b: usize) -> usize {
    (3 * nev).max(nev + 16 * b)
}

/// The largest `count` whose [`basis_bytes`] fits in `budget`, at most `n`.
pub fn max_count_within(n: usize, budget: usize) -> usize {
    let (mut lo, mut hi) = (0usize, n);
    while lo < hi {
        let mid = (lo + hi).div_ceil(2);
        if basis_bytes(n, mid) <= budget {
            lo = mid;
        } else {
            hi = mid - 1;
        }
    }
    lo
}

/// Relative Ritz estimate (`‖B s_i‖ / θ_i`) of every wanted and guard pair at which the Sturm
/// check's shift is placed and its `LDLᵀ` started beside the iteration (module documentation,
/// "Early Sturm shift").
pub const EARLY_SETTLE: f64 = 0.1;

/// Safety factor `c` of the round-off floor (module documentation, "Tolerance").
pub const ROUNDOFF_FACTOR: f64 = 10.0;

/// The residual tolerance actually required of a pair with eigenvalue `lambda`:
/// `max(tol, c·ε·λ̂_max / max(|λ|, |σ|))` (module documentation, "Tolerance").
pub fn effective_tolerance(tol: f64, lambda_max: f64, lambda: f64, sigma: f64) -> f64 {
    let floor = ROUNDOFF_FACTOR * f64::EPSILON * lambda_max / lambda.abs().max(sigma.abs());
    if floor.is_finite() {
        tol.max(floor)
    } else {
        tol
    }
}

/// Lowest `params.count` eigenpairs of `K φ = λ M φ` (`K` symmetric PSD, `M` SPD, both
/// `n × n` with both triangles stored and **identical patterns**).
///
/// Returns eigenvalues ascending, `M`-orthonormal vectors (`n × count`) and their relative
/// residuals, all `≤ params.tolerance`; errors: invalid parameters, pattern mismatch,
/// `K − σM` not SPD (shift not below the spectrum), [`SolveError::NotConverged`],
/// [`SolveError::MissedEigenvalues`] (Sturm check).
#[allow(non_snake_case)]
pub fn lowest_eigenpairs(
    k: SparseColMatRef<'_, usize, f64>,
    m: SparseColMatRef<'_, usize, f64>,
    params: &EigenParams,
) -> Result<Eigen, SolveError> {
    lowest_eigenpairs_impl(k, m, params, None)
}

/// [`lowest_eigenpairs`] with the operator's factorization supplied: `factor` is the Cholesky
/// factor of `K − shift·M` (for example of `K` itself, `shift = 0`, when `K` is positive
/// definite and already factored for static solves), so no factorization is computed for the
/// iteration; the Sturm check (if enabled) reuses its symbolic analysis. `params.shift` is
/// ignored. `factor` must have been computed from `k` and `m` with this `shift`: a factor of
/// another matrix gives wrong eigenpairs, which the residual check then rejects.
pub fn lowest_eigenpairs_with_factor(
    k: SparseColMatRef<'_, usize, f64>,
    m: SparseColMatRef<'_, usize, f64>,
    factor: Cholesky,
    shift: f64,
    params: &EigenParams,
) -> Result<Eigen, SolveError> {
    lowest_eigenpairs_with_factor_ref(k, m, &factor, shift, params)
}

/// [`lowest_eigenpairs_with_factor`] with a borrowed factor (not copied; its solves run with
/// `params.par_iterate`).
pub fn lowest_eigenpairs_with_factor_ref(
    k: SparseColMatRef<'_, usize, f64>,
    m: SparseColMatRef<'_, usize, f64>,
    factor: &Cholesky,
    shift: f64,
    params: &EigenParams,
) -> Result<Eigen, SolveError> {
    if !shift.is_finite() {
        return Err(SolveError::InvalidParameter {
            name: "shift",
            reason: "must be finite".to_string(),
        });
    }
    lowest_eigenpairs_impl(k, m, params, Some((Factor::Borrowed(factor), shift)))
}

/// The inertia of `K − sc·M` (the Sturm count: its negative eigenvalues are the pencil's
/// eigenvalues below `sc`), by an `LDLᵀ` on `symbolic`, the pattern of `K` (which `M` shares).
fn inertia_at(
    symbolic: &CholeskySymbolic,
    k: SparseColMatRef<'_, usize, f64>,
    m: SparseColMatRef<'_, usize, f64>,
    sc: f64,
    par: Par,
) -> Result<Inertia, SolveError> {
    let values = shifted_values(k, m, sc)?;
    symbolic.inertia(SparseColMatRef::new(k.symbolic(), &values), par)
}

fn lowest_eigenpairs_impl<'a>(
    k: SparseColMatRef<'_, usize, f64>,
    m: SparseColMatRef<'a, usize, f64>,
    params: &EigenParams,
    prefactored: Option<(Factor<'a>, f64)>,
) -> Result<Eigen, SolveError> {
    params.validate()?;
    check_same_pattern(k, m)?;
    let n = k.ncols();
    let count = params.count;
    if count > n {
        return Err(SolveError::InvalidParameter {
            name: "count",
            reason: format!("{count} pairs requested from a problem of order {n}"),
        });
    }
    let par = params.par;
    let guard = params.guard.unwrap_or((count / 4).max(3));
    let nev = (count + guard).min(n);
    let b = params.block_size.min(n);
    let cap = params.max_basis.unwrap_or(default_basis(nev, b)).max(nev + 2 * b).min(n);
    let tol = params.tolerance;

    // --- factorization(s) and shift ----------------------------------------------------------
    let t0 = Instant::now();
    let mut seconds_factor = 0.0;
    let mut factorizations = 0usize;
    let mut iterations = 0usize;
    let given_shift = prefactored.as_ref().map(|(_, s)| *s).or(params.shift);
    let (symbolic, mut sigma, chol) = match prefactored {
        Some((chol, sigma)) => {
            if chol.dim() != n {
                return Err(SolveError::Dimension {
                    what: "factor order",
                    expected: n,
                    found: chol.dim(),
                });
            }
            (chol.symbolic().clone(), sigma, chol)
        }
        None => {
            let symbolic = CholeskySymbolic::new(k.symbolic())?;
            let sigma = match params.shift {
                Some(s) => s,
                None => -1e-8 * diagonal_ratio_median(k, m),
            };
            let chol = symbolic.factor_numeric(shifted(k, m, sigma)?.as_ref(), par)?;
            factorizations += 1;
            (symbolic, sigma, Factor::Owned(chol))
        }
    };
    seconds_factor += t0.elapsed().as_secs_f64();

    // --- probe and iteration ------------------------------------------------------------------
    let t1 = Instant::now();
    let mut refactor_seconds = 0.0;
    let mut lz = Lanczos::new(m, chol, params.par_iterate, params.par_spmm, cap, params.seed);
    lz.start(b)?;
    iterations += 1;
    if given_shift.is_none() {
        // Probe: two block steps at σ₀; refine the shift if rigid-body modes are present,
        // else keep σ₀ and continue this very basis.
        let mut probe_steps = 0;
        while probe_steps < 2
            && lz.cur + (lz.cur - lz.p) <= cap
            && iterations < params.max_iterations
        {
            if !lz.step()? {
                break;
            }
            iterations += 1;
            probe_steps += 1;
        }
        let probe = if lz.p == 0 {
            None
        } else {
            let rz = lz.ritz()?;
            let lam: Vec<f64> = rz.theta.iter().map(|t| sigma + 1.0 / t).collect();
            let rigid = lam.iter().filter(|l| l.abs() < 10.0 * sigma.abs()).count();
            let elastic = lam
                .iter()
                .copied()
                .filter(|l| l.abs() >= 10.0 * sigma.abs())
                .fold(f64::INFINITY, f64::min);
            Some((rigid, elastic))
        };
        if let Some((rigid, elastic)) = probe {
            if rigid > 0 && elastic.is_finite() && elastic > 0.0 {
                let t2 = Instant::now();
                // Free the first factor before the second is built.
                drop(lz);
                sigma = -0.5 * elastic;
                let chol =
                    Factor::Owned(symbolic.factor_numeric(shifted(k, m, sigma)?.as_ref(), par)?);
                factorizations += 1;
                seconds_factor += t2.elapsed().as_secs_f64();
                refactor_seconds += t2.elapsed().as_secs_f64();
                lz = Lanczos::new(m, chol, params.par_iterate, params.par_spmm, cap, params.seed);
                lz.start(b)?;
                iterations += 1;
            }
        }
    }
    let mut restarts = 0usize;
    // Internal (Ritz-estimate) tolerance: starts loose; the wanted pairs' own tolerances are
    // tightened from the true residuals whenever the check fails (module documentation).
    let tol_int = (100.0 * tol).min(1e-3);
    // Per wanted pair: the Ritz estimate (relative to θ) its true residual check asks for,
    // tightened from the true residuals of a failed check (module documentation, "Internal
    // tolerance").
    let mut tol_pair = vec![tol_int; count];
    let lambda_max = diagonal_ratios(k, m).1;
    let mut tol_used = tol;
    let mut worst = f64::INFINITY;
    let mut converged_true = 0usize;
    let mut seconds_sturm = 0.0;
    let mut sturm_retries = 0usize;
    let mut skip_checks = 0usize;
    let mut sturm_started_at = None;
    // The early Sturm shift's LDLᵀ, on a second thread beside the iteration (module
    // documentation, "Early Sturm shift"); joined at the first Sturm check.
    let early_shift = params.early_sturm_shift.filter(|&s| params.sturm_check && s > sigma);
    let result = std::thread::scope(|scope| -> Result<_, SolveError> {
        let spawn = |sc: f64| {
            let symbolic = symbolic.clone();
            let thread = scope.spawn(move || inertia_at(&symbolic, k, m, sc, Par::Seq));
            (sc, thread)
        };
        let mut early = early_shift.map(spawn);
        let mut early_started = early.is_some();
        // Block step at which the early LDLᵀ started (0: before the iteration).
        let mut early_step = early.as_ref().map(|_| 0usize);
        let result = loop {
            let exhausted = lz.cur == lz.p;
            if lz.p >= nev {
                let rz = lz.ritz()?;
                // Wanted pairs to tol_int; guard pairs (used only to place the Sturm shift) to
                // sqrt(tol_int): their eigenvalue error ~ estimate² is then ~tol_int.
                let ok = (0..nev).all(|i| {
                    let t = if i < count { tol_pair[i] } else { tol_int.sqrt() };
                    rz.estimate[i] <= t * rz.theta[i].abs()
                });
                // Settled Ritz values (module documentation, "Early Sturm shift"): the shift they
                // place is known, its LDLᵀ runs beside the remaining steps.
                if !early_started && !ok && params.sturm_check {
                    let settled =
                        (0..nev).all(|i| rz.estimate[i] <= EARLY_SETTLE * rz.theta[i].abs());
                    if settled {
                        let lam: Vec<f64> =
                            rz.theta[..nev].iter().map(|t| sigma + 1.0 / t).collect();
                        early = Some(spawn(sturm_shift_for(&lam, count, sigma, n).0));
                        early_started = true;
                        early_step = Some(iterations);
                    }
                }
                if (ok && skip_checks == 0) || exhausted {
                    // True residuals of the wanted pairs.
                    let (lam, phi, res) = lz.verify(k, &rz, nev, count, sigma)?;
                    // Excess of each residual over its (floored) tolerance.
                    let tol_of = |j: usize| effective_tolerance(tol, lambda_max, lam[j], sigma);
                    worst = res.iter().copied().fold(0.0, f64::max);
                    converged_true = (0..count).filter(|&j| res[j] <= tol_of(j)).count();
                    tol_used = (0..count).map(tol_of).fold(tol, f64::max);
                    if converged_true == count {
                        if !params.sturm_check {
                            break Some((lam, phi, res, None));
                        }
                        let t4 = Instant::now();
                        if let Some((sc, thread)) = early.take() {
                            let ine =
                                thread.join().unwrap_or_else(|e| std::panic::resume_unwind(e));
                            // Accepted only if every wanted pair lies below the shift, no computed
                            // value is near it (a guard pair is converged more loosely), and the
                            // count matches; otherwise the check below at the computed gap.
                            let below = lam.iter().filter(|&&l| l < sc).count();
                            let clear = lam.iter().all(|&l| (l - sc).abs() > 1e-4 * sc.abs());
                            if let Ok(ine) = ine {
                                if clear && below >= count && ine.negative == below {
                                    seconds_sturm += t4.elapsed().as_secs_f64();
                                    sturm_started_at = early_step;
                                    break Some((lam, phi, res, Some((ine.negative, sc))));
                                }
                            }
                        }
                        let (sc, below) = sturm_shift_for(&lam, count, sigma, n);
                        let ine = inertia_at(&symbolic, k, m, sc, par)?;
                        seconds_sturm += t4.elapsed().as_secs_f64();
                        if ine.negative == below {
                            break Some((lam, phi, res, Some((ine.negative, sc))));
                        }
                        // Missed copies of a multiple eigenvalue (a block Krylov space holds at
                        // most b copies in exact arithmetic): widen the unprocessed block with
                        // random directions M-orthogonal to the basis and iterate on.
                        let missing = ine.negative.saturating_sub(below);
                        if missing == 0 || exhausted || sturm_retries >= 3 {
                            return Err(SolveError::MissedEigenvalues {
                                expected: ine.negative,
                                found: below,
                                shift: sc,
                            });
                        }
                        sturm_retries += 1;
                        let extra = missing.max(1);
                        let bw = lz.cur - lz.p;
                        if 2 * (lz.cur + extra) - lz.p > cap {
                            let keep =
                                cap.saturating_sub(2 * (bw + extra)).min(lz.p).max(nev.min(lz.p));
                            lz.restart(&rz, keep);
                            restarts += 1;
                        }
                        let avail = (cap + lz.p).saturating_sub(2 * lz.cur) / 2;
                        let added = lz.widen(extra.min(avail))?;
                        if added == 0 {
                            return Err(SolveError::MissedEigenvalues {
                                expected: ine.negative,
                                found: below,
                                shift: sc,
                            });
                        }
                        skip_checks = 2;
                    } else {
                        if exhausted || tighten(&mut tol_pair, &rz, &res, &tol_of) < 1e-20 {
                            break None;
                        }
                    }
                }
                if lz.cur + (lz.cur - lz.p) > cap && lz.cur > lz.p {
                    // Thick restart: keep nev Ritz vectors + a third of the free room.
                    let rz = lz.ritz()?;
                    let keep = (nev + (cap - nev).saturating_sub(lz.cur - lz.p) / 3).min(lz.p);
                    lz.restart(&rz, keep);
                    restarts += 1;
                }
            }
            if lz.cur == lz.p {
                break None;
            }
            if iterations >= params.max_iterations {
                if worst.is_infinite() && lz.p > 0 {
                    // estimate-based figure for the report
                    let rz = lz.ritz()?;
                    worst = (0..count.min(lz.p))
                        .map(|i| rz.estimate[i] / rz.theta[i].abs())
                        .fold(0.0, f64::max);
                }
                break None;
            }
            lz.step()?;
            iterations += 1;
            skip_checks = skip_checks.saturating_sub(1);
        };
        Ok(result)
    })?;
    let seconds_iterate = t1.elapsed().as_secs_f64() - refactor_seconds - seconds_sturm;
    let Some((lam, phi, res, sturm)) = result else {
        return Err(SolveError::NotConverged {
            requested: count,
            converged: converged_true,
            worst_residual: worst,
            tolerance: tol_used,
        });
    };
    let (sturm_count, sturm_shift) = match sturm {
        Some((c, s)) => (Some(c), Some(s)),
        None => (None, None),
    };

    let values = lam[..count].to_vec();
    let vectors = phi.subcols(0, count).to_owned();
    Ok(Eigen {
        values,
        vectors,
        relative_residuals: res,
        info: EigenInfo {
            shift: sigma,
            iterations,
            restarts,
            factorizations,
            subspace: cap,
            block_size: b,
            nnz_factor: lz.chol.nnz_factor(),
            sturm_count,
            sturm_shift,
            sturm_started_at,
            tolerance: tol_used,
            lambda_max,
            seconds_factor,
            seconds_iterate,
            seconds_sturm,
        },
    })
}

/// Safety factor of [`tighten`]: the Ritz estimate a failed pair is asked for is this share of
/// the one its measured residual-to-estimate ratio says is enough.
const TIGHTEN_SAFETY: f64 = 0.5;

/// After a failed true-residual check, tightens the Ritz-estimate tolerance of each failed
/// wanted pair `j` (module documentation, "Internal tolerance"): its true residual `r_j` and its
/// estimate `e_j = ‖B s_j‖/θ_j` shrink together as the pair converges (both are norms of the
/// same residual direction, one through `K`), so an estimate of `e_j · t_j / r_j` (`t_j` its
/// tolerance) meets the check; asked with [`TIGHTEN_SAFETY`], and at least halved, at most
/// divided by `10⁸` per check. Returns the tightest tolerance (the iteration gives up below
/// `10⁻²⁰`: the Ritz estimates are then at rounding level and the true residual stays above its
/// tolerance).
fn tighten(tol_pair: &mut [f64], rz: &Ritz, res: &[f64], tol_of: &dyn Fn(usize) -> f64) -> f64 {
    for (j, t) in tol_pair.iter_mut().enumerate() {
        if res[j] > tol_of(j) {
            let e = rz.estimate[j] / rz.theta[j].abs();
            let wanted = TIGHTEN_SAFETY * e * tol_of(j) / res[j];
            *t = wanted.clamp(*t * 1e-8, *t * TIGHTEN_SAFETY);
        }
    }
    tol_pair.iter().copied().fold(f64::INFINITY, f64::min)
}

/// Sturm check shift: middle of the first gap of relative width `> 10⁻³` at or after index
/// `count − 1` among the computed `lam` (ascending); if the computed values end inside a
/// cluster, the last such gap before it; `n_total == lam.len()` (whole spectrum computed):
/// just above the last value. Returns `(σ_c, number of computed values below σ_c)`.
fn sturm_shift_for(lam: &[f64], count: usize, sigma: f64, n_total: usize) -> (f64, usize) {
    let scale = |a: f64, b: f64| a.abs().max(b.abs()).max(sigma.abs());
    let gap = |j: usize| (lam[j + 1] - lam[j]) / scale(lam[j], lam[j + 1]);
    let last = lam[lam.len() - 1];
    for j in (count - 1)..lam.len().saturating_sub(1) {
        if gap(j) > 1e-3 {
            return (0.5 * (lam[j] + lam[j + 1]), j + 1);
        }
    }
    if lam.len() == n_total {
        return (last + 1e-3 * scale(last, last), lam.len());
    }
    for j in (0..count.min(lam.len()).saturating_sub(1)).rev() {
        if gap(j) > 1e-3 {
            return (0.5 * (lam[j] + lam[j + 1]), j + 1);
        }
    }
    (lam[0] - 1e-3 * scale(lam[0], lam[0]), 0)
}

#[cfg(test)]
mod tests {
    use super::super::sparse::testing::*;
    use super::*;
    use crate::SparseMat;
    use faer::sparse::linalg::matmul::sparse_dense_matmul;

    fn params(count: usize) -> EigenParams {
        EigenParams { count, par: Par::Seq, ..Default::default() }
    }

    /// The default memory budget reads `MemAvailable` (kB, as the kernel writes it; proc(5));
    /// a text without it gives `None` (then the 4 GiB fallback); the budget is positive.
    #[test]
    fn memory_budget_from_meminfo() {
        let text = "MemTotal:       24683768 kB\nMemFree:         6650712 kB\n\
                    MemAvailable:   12608812 kB\nBuffers:          123 kB\n";
        assert_eq!(parse_mem_available(text), Some(12608812 * 1024));
        assert_eq!(parse_mem_available("MemTotal: 1 kB\n"), None);
        assert_eq!(parse_mem_available("MemAvailable: x kB\n"), None);
        assert_eq!(parse_mem_available("MemAvailable: 5 MB\n"), None);
        // The budget from a given amount (the live MemAvailable changes between two reads, so
        // the rule is checked on fixed amounts and the live value only for sense).
        assert_eq!(
            basis_budget_for(Some(1 << 30)),
            ((1u64 << 30) as f64 * BASIS_BUDGET_SHARE) as usize
        );
        assert_eq!(basis_budget_for(None), BASIS_BUDGET_FALLBACK_BYTES);
        assert!(default_basis_budget() > 0);
    }

    fn fixed_free(n: usize, k: f64, m: f64) -> (SparseMat, SparseMat) {
        (
            sym_from_entries(n, &chain_stiffness(n, k, true)),
            sym_from_entries(n, &chain_lumped_mass(n, m)),
        )
    }

    /// `‖ΦᵀMΦ − I‖_max`.
    fn m_orthonormality_defect(m: &SparseMat, phi: &Mat<f64>) -> f64 {
        let mut mphi = Mat::<f64>::zeros(phi.nrows(), phi.ncols());
        sparse_dense_matmul(mphi.as_mut(), Accum::Replace, m.as_ref(), phi.as_ref(), 1.0, Par::Seq);
        let g = phi.transpose() * &mphi;
        let mut worst = 0.0f64;
        for i in 0..g.nrows() {
            for j in 0..g.ncols() {
                let e = if i == j { 1.0 } else { 0.0 };
                worst = worst.max((g[(i, j)] - e).abs());
            }
        }
        worst
    }

    // ---- error cases -------------------------------------------------------------------

    #[test]
    fn rejects_bad_counts_and_params() {
        let (k, m) = fixed_free(10, 1.0, 1.0);
        for count in [0usize, 11] {
            assert!(matches!(
                lowest_eigenpairs(k.as_ref(), m.as_ref(), &params(count)),
                Err(SolveError::InvalidParameter { name: "count", .. })
            ));
        }
        let bad_tol = EigenParams { tolerance: 0.0, ..params(2) };
        assert!(matches!(
            bad_tol.validate(),
            Err(SolveError::InvalidParameter { name: "tolerance", .. })
        ));
        let bad_shift = EigenParams { shift: Some(f64::NAN), ..params(2) };
        assert!(bad_shift.validate().is_err());
    }

    #[test]
    fn rejects_pattern_mismatch() {
        let (k, _) = fixed_free(10, 1.0, 1.0);
        let m = sym_from_entries(10, &(0..10).map(|i| (i, i, 1.0)).collect::<Vec<_>>());
        assert!(matches!(
            lowest_eigenpairs(k.as_ref(), m.as_ref(), &params(2)),
            Err(SolveError::PatternMismatch { .. })
        ));
    }

    #[test]
    fn shift_above_lowest_eigenvalue_is_not_positive_definite() {
        // λ_1 of the fixed–free chain (k = m = 1, n = 20) ≈ 5.9e-3 < 0.1.
        let (k, m) = fixed_free(20, 1.0, 1.0);
        let p = EigenParams { shift: Some(0.1), ..params(2) };
        assert!(matches!(
            lowest_eigenpairs(k.as_ref(), m.as_ref(), &p),
            Err(SolveError::NotPositiveDefinite { .. })
        ));
    }

    #[test]
    fn tiny_budget_is_not_converged_not_numbers() {
        let (k, m) = fixed_free(400, 1.0, 1.0);
        let p = EigenParams { max_iterations: 2, block_size: 2, ..params(10) };
        match lowest_eigenpairs(k.as_ref(), m.as_ref(), &p) {
            Err(SolveError::NotConverged { requested, converged, worst_residual, .. }) => {
                assert_eq!(requested, 10);
                assert!(converged < 10);
                assert!(worst_residual > p.tolerance);
            }
            other => panic!("expected NotConverged, got {other:?}"),
        }
    }

    // ---- reference values --------------------------------------------------------------

    /// Fixed–free chain of n equal springs k and masses m: λ_j = (4k/m) sin²((2j−1)π/(2(2n+1)))
    /// (closed form of the tridiagonal Toeplitz matrix with one modified corner; e.g. Yueh,
    /// *Appl. Math. E-Notes* 5 (2005) 66–74). Tolerance: a relative residual ≤ 1e-8 with
    /// M-normalized φ bounds the eigenvalue error by 1e-8·‖Kφ‖_{M⁻¹} ≈ 1e-8·λ (Bauer–Fike for
    /// the symmetric pencil), so 2e-8 relative is guaranteed.
    #[test]
    fn fixed_free_chain_closed_form() {
        let (n, kk, mm) = (300, 5.0e6, 2.0);
        let (k, m) = fixed_free(n, kk, mm);
        let exact = chain_fixed_free_eigs(n, kk, mm);
        for shift in [None, Some(-0.5 * exact[0])] {
            let p = EigenParams { shift, ..params(12) };
            let e = lowest_eigenpairs(k.as_ref(), m.as_ref(), &p).unwrap();
            assert_eq!(e.values.len(), 12);
            for j in 0..12 {
                let rel = (e.values[j] - exact[j]).abs() / exact[j];
                assert!(rel < 2e-8, "λ_{j}: {} vs {} ({rel:e})", e.values[j], exact[j]);
                assert!(e.relative_residuals[j] <= 1e-8);
            }
            assert!(m_orthonormality_defect(&m, &e.vectors) < 1e-10);
            assert_eq!(e.info.sturm_count.map(|c| c >= 12), Some(true));
            assert_eq!(e.info.factorizations, 1);
        }
    }

    /// A supplied factor of K (shift 0) gives the same closed-form eigenvalues with no
    /// factorization of its own; a factor of the wrong order is refused. Closed form and
    /// tolerance as in `fixed_free_chain_closed_form`.
    #[test]
    fn supplied_factor_of_k_is_reused() {
        let (n, kk, mm) = (300, 5.0e6, 2.0);
        let (k, m) = fixed_free(n, kk, mm);
        let exact = chain_fixed_free_eigs(n, kk, mm);
        let chol = Cholesky::factor(k.as_ref(), Par::Seq).unwrap();
        let e =
            lowest_eigenpairs_with_factor(k.as_ref(), m.as_ref(), chol, 0.0, &params(12)).unwrap();
        assert_eq!(e.info.factorizations, 0);
        assert_eq!(e.info.shift, 0.0);
        for j in 0..12 {
            let rel = (e.values[j] - exact[j]).abs() / exact[j];
            assert!(rel < 2e-8, "λ_{j}: {} vs {} ({rel:e})", e.values[j], exact[j]);
            assert!(e.relative_residuals[j] <= 1e-8);
        }
        assert_eq!(e.info.sturm_count.map(|c| c >= 12), Some(true));
        let (k2, _) = fixed_free(n - 1, kk, mm);
        let wrong = Cholesky::factor(k2.as_ref(), Par::Seq).unwrap();
        let err = lowest_eigenpairs_with_factor(k.as_ref(), m.as_ref(), wrong, 0.0, &params(4));
        assert!(matches!(err, Err(SolveError::Dimension { .. })));
    }

    /// The early Sturm shift (module documentation, "Early Sturm shift") on the fixed–free
    /// chain, with a borrowed factor of `K`: a shift between the closed-form `λ_12` and
    /// `λ_13` is the check's shift and its count is 12; a shift below `λ_12` (not above every
    /// wanted pair), and one within `10⁻⁴` of `λ_13`, are not used: the check runs at the
    /// computed gap instead, with the same pairs. Eigenvalue tolerance as in
    /// `fixed_free_chain_closed_form`; the counts are exact integers.
    #[test]
    fn early_sturm_shift_is_used_or_replaced() {
        let (n, kk, mm) = (300, 5.0e6, 2.0);
        let (k, m) = fixed_free(n, kk, mm);
        let exact = chain_fixed_free_eigs(n, kk, mm);
        let chol = Cholesky::factor(k.as_ref(), Par::Seq).unwrap();
        let run = |early: Option<f64>| {
            let p = EigenParams { early_sturm_shift: early, ..params(12) };
            lowest_eigenpairs_with_factor_ref(k.as_ref(), m.as_ref(), &chol, 0.0, &p).unwrap()
        };
        let reference = run(None);
        let mid = 0.5 * (exact[11] + exact[12]);
        for (early, used) in
            [(mid, true), (0.5 * (exact[10] + exact[11]), false), (exact[12] * (1.0 + 1e-6), false)]
        {
            let e = run(Some(early));
            assert_eq!(e.info.factorizations, 0);
            assert_eq!(e.info.sturm_shift == Some(early), used, "early {early:e}: {:?}", e.info);
            if used {
                assert_eq!(e.info.sturm_count, Some(12));
            }
            assert_eq!(e.info.sturm_count.map(|c| c >= 12), Some(true));
            for j in 0..12 {
                let rel = (e.values[j] - exact[j]).abs() / exact[j];
                assert!(rel < 2e-8, "λ_{j}: {} vs {} ({rel:e})", e.values[j], exact[j]);
                assert!(e.relative_residuals[j] <= 1e-8);
                assert_eq!(e.values[j], reference.values[j]);
            }
        }
        let bad = EigenParams { early_sturm_shift: Some(f64::NAN), ..params(12) };
        let err = lowest_eigenpairs_with_factor_ref(k.as_ref(), m.as_ref(), &chol, 0.0, &bad);
        assert!(matches!(err, Err(SolveError::InvalidParameter { name: "early_sturm_shift", .. })));
    }

    /// The early Sturm shift placed by the iteration itself (module documentation, "Early
    /// Sturm shift", no caller shift) on the fixed–free chain: its `LDLᵀ` starts at a block
    /// step before the last, its count is accepted (12 below the shift, between the
    /// closed-form `λ_12` and `λ_13`), and the pairs meet the closed form as in
    /// `fixed_free_chain_closed_form`. The counts are exact integers.
    #[test]
    fn early_sturm_shift_placed_by_the_iteration() {
        let (n, kk, mm) = (3000, 5.0e6, 2.0);
        let (k, m) = fixed_free(n, kk, mm);
        let exact = chain_fixed_free_eigs(n, kk, mm);
        let p = EigenParams { block_size: 2, ..params(12) };
        let e = lowest_eigenpairs(k.as_ref(), m.as_ref(), &p).unwrap();
        let started = e.info.sturm_started_at.expect("early count used");
        assert!(started > 0 && started < e.info.iterations, "{:?}", e.info);
        assert_eq!(e.info.sturm_count, Some(12));
        let sc = e.info.sturm_shift.unwrap();
        assert!(sc > exact[11] && sc < exact[12], "{sc:e}");
        for j in 0..12 {
            let rel = (e.values[j] - exact[j]).abs() / exact[j];
            assert!(rel < 2e-8, "λ_{j}: {} vs {} ({rel:e})", e.values[j], exact[j]);
        }
    }

    /// The per-pair tightening after a failed check ("Internal tolerance"): a pair whose true
    /// residual is 10³ above its tolerance is asked for half its estimate times 10⁻³; a pair
    /// that passed keeps its tolerance; one that barely fails is asked for half its estimate
    /// over the excess; the step is at most 10⁻⁸. The formula's own values, up to rounding.
    #[test]
    fn tightening_follows_each_pairs_residual() {
        let rz = Ritz {
            theta: vec![2.0, 1.0, 0.5, 0.25],
            s: Mat::zeros(4, 4),
            estimate: vec![2e-9, 1e-10, 5e-11, 2.5e-30],
        };
        let tol_of = |_: usize| 1e-8;
        let mut t = vec![1e-8; 4];
        let res = [1e-5, 1e-9, 1.01e-8, 1e-3];
        let min = tighten(&mut t, &rz, &res, &tol_of);
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b;
        assert!(close(t[0], 0.5 * 1e-9 * 1e-3), "{}", t[0]);
        assert_eq!(t[1], 1e-8);
        assert!(close(t[2], 0.5 * 1e-10 / 1.01), "{}", t[2]);
        assert!(close(t[3], 1e-16), "{}", t[3]);
        assert_eq!(min, t[3]);
    }

    /// A basis large enough for the whole iteration (no thick restart) gives the same
    /// closed-form eigenvalues as the default one; closed form and tolerance as in
    /// `fixed_free_chain_closed_form`.
    #[test]
    fn basis_without_restart_matches_closed_form() {
        let (n, kk, mm) = (300, 5.0e6, 2.0);
        let (k, m) = fixed_free(n, kk, mm);
        let exact = chain_fixed_free_eigs(n, kk, mm);
        for (max_basis, block_size) in [(Some(n), 8), (Some(40), 4), (None, 2)] {
            let p = EigenParams { max_basis, block_size, ..params(12) };
            let e = lowest_eigenpairs(k.as_ref(), m.as_ref(), &p).unwrap();
            if max_basis == Some(n) {
                assert_eq!(e.info.restarts, 0);
            }
            for j in 0..12 {
                let rel = (e.values[j] - exact[j]).abs() / exact[j];
                assert!(rel < 2e-8, "λ_{j}: {} vs {} ({rel:e})", e.values[j], exact[j]);
                assert!(e.relative_residuals[j] <= 1e-8);
            }
            assert!(m_orthonormality_defect(&m, &e.vectors) < 1e-10);
        }
    }

    /// Whole spectrum of a tiny problem (count = n): the basis fills the space (exhausted
    /// Krylov space) and every eigenvalue is exact; closed form and tolerance as above.
    #[test]
    fn whole_spectrum_of_tiny_chain() {
        let (n, kk, mm) = (6, 2.0, 3.0);
        let (k, m) = fixed_free(n, kk, mm);
        let exact = chain_fixed_free_eigs(n, kk, mm);
        let e = lowest_eigenpairs(k.as_ref(), m.as_ref(), &params(n)).unwrap();
        for j in 0..n {
            assert!((e.values[j] - exact[j]).abs() / exact[j] < 2e-8);
        }
        assert_eq!(e.info.sturm_count, Some(n));
    }

    /// Free–free chain: λ_j = (4k/m) sin²(jπ/(2n)), j = 0..n−1 (one zero, rigid mode). The
    /// automatic shift must detect the rigid mode and refine the shift (2 factorizations).
    /// Tolerances: the rigid eigenvalue is resolved to ~tol·|σ| absolute (module doc), so
    /// |λ_0| ≤ 1e-8·λ_1; elastic ones as in the fixed–free test.
    #[test]
    fn free_free_chain_with_rigid_mode() {
        let (n, kk, mm) = (200, 1.0e3, 0.1);
        let k = sym_from_entries(n, &chain_stiffness(n, kk, false));
        let m = sym_from_entries(n, &chain_lumped_mass(n, mm));
        let exact = chain_free_free_eigs(n, kk, mm);
        let e = lowest_eigenpairs(k.as_ref(), m.as_ref(), &params(8)).unwrap();
        assert_eq!(e.info.factorizations, 2);
        assert!(e.info.shift < 0.0 && e.info.shift > -exact[1]);
        assert!(e.values[0].abs() <= 1e-8 * exact[1], "λ_0 = {}", e.values[0]);
        for j in 1..8 {
            let rel = (e.values[j] - exact[j]).abs() / exact[j];
            assert!(rel < 2e-8, "λ_{j}: {} vs {}", e.values[j], exact[j]);
        }
        assert!(m_orthonormality_defect(&m, &e.vectors) < 1e-10);
    }

    /// 3-D lattice (fixed–free chains in x, y, z, 3 uncoupled components per node, unit
    /// springs and masses): eigenvalues are sums a_i + a_j + a_k of chain eigenvalues with
    /// exact multiplicities — 3 for (1,1,1), 9 for the permutations of (1,1,2). With a block
    /// size 4 < 9 a block Krylov space cannot hold all copies in exact arithmetic; the Sturm
    /// check must detect the missing ones and the widened block recover them. Tolerance as in
    /// the chain tests.
    #[test]
    fn lattice_multiplicities() {
        let nd = 7;
        let (k, m) = lattice([nd, nd, nd], 3, 1.0, true);
        let a = chain_fixed_free_eigs(nd, 1.0, 1.0);
        let l111 = 3.0 * a[0];
        let l112 = 2.0 * a[0] + a[1];
        for b in [4usize, 8] {
            let p = EigenParams { block_size: b, ..params(12) };
            let e = lowest_eigenpairs(k.as_ref(), m.as_ref(), &p).unwrap();
            for j in 0..12 {
                let exact = if j < 3 { l111 } else { l112 };
                let rel = (e.values[j] - exact).abs() / exact;
                assert!(rel < 2e-8, "b = {b}, λ_{j}: {} vs {exact}", e.values[j]);
            }
            assert_eq!(e.info.sturm_count, Some(12));
            assert!(m_orthonormality_defect(&m, &e.vectors) < 1e-10);
        }
    }

    /// Consistent-mass fixed–free bar of n linear elements (element stiffness k[1 −1; −1 1],
    /// mass (m_e/6)[2 1; 1 2]): u_i = sin(iθ) solves every row for
    /// λ = (6k/m_e)(1 − cos θ)/(2 + cos θ), θ_j = (2j − 1)π/(2n) (the free end is the mirror
    /// of a fixed–fixed bar of 2n elements). Derived by substitution; cross-checked with the
    /// dense solver. Tolerance as in the chain tests.
    #[test]
    fn consistent_mass_bar_closed_form() {
        let (n, kk, me) = (120, 2.0e5, 0.3);
        let k = sym_from_entries(n, &chain_stiffness(n, kk, true));
        let mut ment = Vec::new();
        for i in 0..n {
            // unknown i is node i+1 (node 0 fixed); element i joins nodes i and i+1
            let d = if i + 1 < n { 4.0 } else { 2.0 };
            ment.push((i, i, d * me / 6.0));
            if i + 1 < n {
                ment.push((i, i + 1, me / 6.0));
            }
        }
        let m = sym_from_entries(n, &ment);
        let e = lowest_eigenpairs(k.as_ref(), m.as_ref(), &params(10)).unwrap();
        for j in 0..10 {
            let th = (2 * j + 1) as f64 * std::f64::consts::PI / (2.0 * n as f64);
            let exact = 6.0 * kk / me * (1.0 - th.cos()) / (2.0 + th.cos());
            let rel = (e.values[j] - exact).abs() / exact;
            assert!(rel < 2e-8, "λ_{j}: {} vs {exact}", e.values[j]);
        }
        // Cross-check with the dense pencil solver.
        let kd = k.as_ref().to_dense();
        let md = m.as_ref().to_dense();
        let d = super::super::dense::generalized_eigen(kd.as_ref(), md.as_ref()).unwrap();
        for j in 0..10 {
            assert!((d.values[j] - e.values[j]).abs() / d.values[j] < 2e-8);
        }
        assert!(m_orthonormality_defect(&m, &e.vectors) < 1e-10);
    }

    /// Speed figures (not a timed assertion): 3-D lattice 40×40×40, 3 DOF per node
    /// (192 000 DOF), 20 lowest modes. Run with
    /// `cargo test --release -p elastodyn --lib lanczos_speed -- --ignored --nocapture`.
    #[test]
    #[ignore]
    fn lanczos_speed_lattice_40() {
        let cases: Vec<([usize; 3], usize, usize, Option<usize>)> =
            match std::env::var("LANCZOS_SPEED") {
                Ok(v) if v == "extra" => {
                    vec![([40, 40, 40], 3, 8, Some(150)), ([64, 56, 52], 1, 8, None)]
                }
                _ => vec![([40, 40, 40], 3, 4, None), ([40, 40, 40], 3, 8, None)],
            };
        for (dims, dofs, b, max_basis) in cases {
            let t = Instant::now();
            let (k, m) = lattice(dims, dofs, 1.0, true);
            let build = t.elapsed().as_secs_f64();
            let p = EigenParams {
                count: 20,
                block_size: b,
                max_basis,
                par: Par::rayon(2),
                ..Default::default()
            };
            let e = lowest_eigenpairs(k.as_ref(), m.as_ref(), &p).unwrap();
            let worst = e.relative_residuals.iter().copied().fold(0.0, f64::max);
            println!(
                "{dims:?}×{dofs}: n = {}, build {build:.2} s, block {b}, basis {}: factor {:.2} s, \
                 iterate {:.2} s, sturm {:.2} s; steps {}, restarts {}, factorizations {}, \
                 nnz(L) {}, worst residual {worst:.1e}, λ_1 = {:.6e}, λ_20 = {:.6e}",
                k.ncols(),
                e.info.subspace,
                e.info.seconds_factor,
                e.info.seconds_iterate,
                e.info.seconds_sturm,
                e.info.iterations,
                e.info.restarts,
                e.info.factorizations,
                e.info.nnz_factor,
                e.values[0],
                e.values[19]
            );
        }
    }
}
