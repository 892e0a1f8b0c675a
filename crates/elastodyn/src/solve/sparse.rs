//! Sparse symmetric factorizations on top of faer 0.24: the Cholesky factorization
//! `P A Pᵀ = L Lᵀ` of a symmetric positive definite matrix (fill-reducing ordering `P`: METIS
//! nested dissection by default, AMD as an option, see [`FillOrdering`];
//! simplicial or supernodal storage chosen by faer from the flop/fill ratio), the shifted
//! operator `K − σ M` of the eigenproblem `K φ = λ M φ` (method.md, Eq. (1) for `k`, `m`),
//! and the inertia of a symmetric matrix from an unpivoted `P A Pᵀ = L D Lᵀ`.
//!
//! **Inertia and Sturm counts.** By Sylvester's law of inertia, `A = L D Lᵀ` with `L`
//! non-singular has as many negative, zero and positive eigenvalues as `D` has negative, zero
//! and positive entries. Applied to `A = K − σ M` with `M` SPD, the number of negative pivots
//! equals the number of eigenvalues of the pencil `(K, M)` below `σ` (the Sturm count; see
//! Parlett, *The Symmetric Eigenvalue Problem*, SIAM 1998, §3.3, and Bathe, *Finite Element
//! Procedures*, 2nd ed., 2014, §11.4.3). faer's sparse LDLᵀ is unpivoted (static pivoting
//! order from the fill-reducing ordering), so a pivot that is exactly zero stops the factorization
//! ([`SolveError::ZeroPivot`]); the caller then moves the shift slightly.
//!
//! **Symbolic reuse.** [`CholeskySymbolic`] keeps the ordering and the symbolic structure
//! of `L`; every numeric factorization (`LLᵀ` or `LDLᵀ`) of a matrix with the same pattern
//! (e.g. `K − σ₁ M`, `K − σ₂ M` when `K` and `M` share their pattern, as the assembly
//! guarantees) reuses it.
//!
//! **Factor buffers.** The value buffers of dropped factors are kept (two at most, 1 GiB in
//! all) for the next numeric factorizations of the process, which then write into memory
//! already mapped instead of memory fresh from the kernel (page faults and page clearing at
//! the first touch); [`release_factor_buffers`] frees them.
//!
//! All matrices here store **both triangles** (see [`crate::SparseMat`]); only the lower one
//! is read by the factorizations.

use std::sync::Arc;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::ldlt::factor::LdltError;
use faer::linalg::cholesky::llt::factor::LltError;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, supernodal::SupernodalLdltRef, CholeskySymbolicParams, LltRef,
    SymbolicCholesky, SymbolicCholeskyRaw, SymmetricOrdering,
};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat, SymbolicSparseColMatRef};
use faer::{Conj, Mat, MatMut, MatRef, Par, Side};

use crate::SparseMat;

/// Errors of the solvers in [`crate::solve`] (sparse factorizations, Lanczos, dense pencils).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SolveError {
    /// A matrix that must be square is not.
    #[error("matrix `{what}` is {nrows}×{ncols}, expected square")]
    NotSquare {
        /// Which operand.
        what: &'static str,
        /// Number of rows.
        nrows: usize,
        /// Number of columns.
        ncols: usize,
    },
    /// Operand dimensions do not agree.
    #[error("dimension mismatch for `{what}`: expected {expected}, found {found}")]
    Dimension {
        /// Which operand / dimension.
        what: &'static str,
        /// Expected size.
        expected: usize,
        /// Actual size.
        found: usize,
    },
    /// Two sparse matrices that must share their pattern (`K`, `M`, or a matrix and the
    /// symbolic factorization built for another) do not.
    #[error("sparsity patterns differ (first difference in column {column})")]
    PatternMismatch {
        /// First column (0-based) where the patterns differ (`n` if only the sizes differ).
        column: usize,
    },
    /// The Cholesky factorization met a non-positive pivot: the matrix is not (numerically)
    /// positive definite.
    #[error("matrix is not positive definite (non-positive pivot at column {column})")]
    NotPositiveDefinite {
        /// Column (0-based, original numbering) whose pivot was not positive.
        column: usize,
    },
    /// The unpivoted LDLᵀ factorization met an exactly zero (or non-finite) pivot.
    #[error("zero pivot in LDLᵀ at column {index}")]
    ZeroPivot {
        /// Column (0-based, original numbering) whose pivot vanished.
        index: usize,
    },
    /// A value is NaN or infinite.
    #[error("non-finite value in `{what}`")]
    NonFinite {
        /// Which operand.
        what: &'static str,
    },
    /// Invalid solver parameters.
    #[error("invalid parameter `{name}`: {reason}")]
    InvalidParameter {
        /// Parameter name.
        name: &'static str,
        /// Why it is invalid.
        reason: String,
    },
    /// The eigensolver did not converge all requested pairs to the tolerance.
    #[error(
        "the eigensolver did not converge: {converged} of {requested} modes reached the relative \
         residual tolerance {tolerance:.1e} (worst {worst_residual:.3e}); ask for fewer modes, \
         loosen the tolerance (--tol, or `tol` in the model file) or check the mesh for \
         degenerate elements"
    )]
    NotConverged {
        /// The residual tolerance applied (with its round-off floor).
        tolerance: f64,
        /// Number of pairs requested.
        requested: usize,
        /// Number of pairs whose residual met the tolerance.
        converged: usize,
        /// Largest relative residual among the requested pairs (estimate if not computed).
        worst_residual: f64,
    },
    /// The Sturm check found a different number of eigenvalues below a shift than computed.
    #[error(
        "Sturm check failed: {expected} eigenvalues below σ = {shift:.6e}, but {found} were \
         computed there"
    )]
    MissedEigenvalues {
        /// Eigenvalue count below `shift` from the inertia of `K − shift·M`.
        expected: usize,
        /// Number of computed eigenvalues below `shift`.
        found: usize,
        /// The shift of the check.
        shift: f64,
    },
    /// A dense eigen-decomposition failed to converge.
    #[error("dense symmetric eigen-decomposition did not converge")]
    DenseEigenNoConvergence,
    /// faer reported a non-numeric failure (out of memory, index overflow).
    #[error("faer failure: {reason}")]
    Faer {
        /// faer's message.
        reason: String,
    },
}

/// Inertia of a symmetric matrix: numbers of negative, positive and zero eigenvalues.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Inertia {
    /// Number of negative eigenvalues (negative pivots of `D`).
    pub negative: usize,
    /// Number of positive eigenvalues.
    pub positive: usize,
    /// Number of zero eigenvalues (always 0 when returned: a zero pivot is an error).
    pub zero: usize,
}

/// Checks that `a` is square and finite; returns its order.
fn check_square(
    a: SparseColMatRef<'_, usize, f64>,
    what: &'static str,
) -> Result<usize, SolveError> {
    if a.nrows() != a.ncols() {
        return Err(SolveError::NotSquare { what, nrows: a.nrows(), ncols: a.ncols() });
    }
    let n = a.ncols();
    for j in 0..n {
        if a.val_of_col(j).iter().any(|v| !v.is_finite()) {
            return Err(SolveError::NonFinite { what });
        }
    }
    Ok(n)
}

/// FNV-1a fingerprint of a pattern (column ranges and row indices), used to check that a
/// matrix matches a symbolic factorization without storing a copy of its row indices.
fn pattern_fingerprint(a: SymbolicSparseColMatRef<'_, usize>) -> (usize, u64) {
    const PRIME: u64 = 0x0000_0100_0000_01b3;
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut nnz = 0usize;
    for j in 0..a.ncols() {
        let rows = a.row_idx_of_col_raw(j);
        nnz += rows.len();
        h = (h ^ rows.len() as u64).wrapping_mul(PRIME);
        for &i in rows {
            h = (h ^ i as u64).wrapping_mul(PRIME);
        }
    }
    (nnz, h)
}

/// Maps a pivot position of faer's factor (elimination order) to the original column.
fn original_column(symbolic: &SymbolicCholesky<usize>, pos: usize) -> usize {
    let n = symbolic.nrows();
    let pos = pos.min(n.saturating_sub(1));
    match symbolic.perm() {
        Some(p) => p.arrays().0[pos],
        None => pos,
    }
}

fn faer_err(e: impl std::fmt::Debug) -> SolveError {
    SolveError::Faer { reason: format!("{e:?}") }
}

/// Fill-reducing ordering used by the symbolic analysis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FillOrdering {
    /// faer's approximate minimum degree (Amestoy, Davis & Duff, *SIAM J. Matrix Anal.
    /// Appl.* 17 (1996) 886–905).
    Amd,
    /// METIS multilevel nested dissection (Karypis & Kumar, *SIAM J. Sci. Comput.* 20 (1998)
    /// 359–392) of the graph of supervariables (runs of consecutive columns with identical
    /// patterns: the 3 DOFs of a node), weighted by their sizes. Falls back on AMD for
    /// graphs METIS cannot take (no off-diagonal entry, indices beyond `i32`). Default: on
    /// 3-D solid meshes it gives a sparser and more balanced factor than AMD.
    #[default]
    NestedDissection,
}

/// A permutation as `(forward, inverse)` index arrays.
type PermutationPair = (Vec<usize>, Vec<usize>);

/// Serializes calls into METIS, whose random-number state (GKlib `random.c`) is global.
static METIS_LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// METIS nested-dissection permutation `(forward, inverse)` of the pattern (`forward[new] =
/// old`), or `None` when METIS is not applicable (then AMD is used).
fn nested_dissection(
    pattern: SymbolicSparseColMatRef<'_, usize>,
) -> Result<Option<PermutationPair>, SolveError> {
    let n = pattern.ncols();
    if n < 2 || n >= i32::MAX as usize {
        return Ok(None);
    }
    // Supervariables: maximal runs of consecutive columns with identical row lists.
    let mut group_of = vec![0usize; n];
    let mut first = vec![0usize];
    for (j, g) in group_of.iter_mut().enumerate().skip(1) {
        if pattern.row_idx_of_col_raw(j) != pattern.row_idx_of_col_raw(j - 1) {
            first.push(j);
        }
        *g = first.len() - 1;
    }
    let ng = first.len();
    first.push(n);
    // Quotient graph in CSR (symmetric because the pattern is), no self loops, no duplicates.
    let mut xadj: Vec<i32> = Vec::with_capacity(ng + 1);
    let mut adjncy: Vec<i32> = Vec::new();
    let mut stamp = vec![usize::MAX; ng];
    xadj.push(0);
    for g in 0..ng {
        stamp[g] = g;
        for &i in pattern.row_idx_of_col_raw(first[g]) {
            let h = group_of[i];
            if stamp[h] != g {
                stamp[h] = g;
                adjncy.push(h as i32);
            }
        }
        if adjncy.len() >= i32::MAX as usize {
            return Ok(None);
        }
        xadj.push(adjncy.len() as i32);
    }
    if adjncy.is_empty() || ng < 2 {
        return Ok(None);
    }
    let mut vwgt: Vec<i32> = (0..ng).map(|g| (first[g + 1] - first[g]) as i32).collect();
    let mut perm = vec![0i32; ng];
    let mut iperm = vec![0i32; ng];
    let mut options = [0i32; metis_sys::METIS_NOPTIONS as usize];
    let mut nv = ng as i32;
    let status = {
        let _guard = METIS_LOCK.lock().unwrap_or_else(|e| e.into_inner());
        // SAFETY: every array has the length METIS_NodeND expects (xadj ng+1, adjncy
        // xadj[ng], vwgt/perm/iperm ng, options METIS_NOPTIONS) and outlives the call; the
        // graph is a valid symmetric CSR graph without self loops (built above).
        unsafe {
            metis_sys::METIS_SetDefaultOptions(options.as_mut_ptr());
            metis_sys::METIS_NodeND(
                &mut nv,
                xadj.as_mut_ptr(),
                adjncy.as_mut_ptr(),
                vwgt.as_mut_ptr(),
                options.as_mut_ptr(),
                perm.as_mut_ptr(),
                iperm.as_mut_ptr(),
            )
        }
    };
    if status != metis_sys::rstatus_et_METIS_OK {
        return Err(SolveError::Faer {
            reason: format!("METIS_NodeND failed with status {status}"),
        });
    }
    // METIS: row `new` of the reordered matrix is row perm[new] of the original one.
    let mut fwd = Vec::with_capacity(n);
    for &g in &perm {
        let g = usize::try_from(g).map_err(faer_err)?;
        if g >= ng {
            return Err(SolveError::Faer {
                reason: "METIS returned an invalid permutation".into(),
            });
        }
        fwd.extend(first[g]..first[g + 1]);
    }
    let mut inv = vec![usize::MAX; n];
    for (new, &old) in fwd.iter().enumerate() {
        inv[old] = new;
    }
    if fwd.len() != n || inv.contains(&usize::MAX) {
        return Err(SolveError::Faer { reason: "METIS returned an invalid permutation".into() });
    }
    Ok(Some((fwd, inv)))
}

/// Symbolic Cholesky / LDLᵀ analysis of a symmetric sparsity pattern: fill-reducing ordering
/// ([`FillOrdering`], METIS nested dissection by default) and the structure of `L`
/// (simplicial or supernodal). Cheap to clone (shared).
#[derive(Debug, Clone)]
pub struct CholeskySymbolic {
    inner: Arc<SymbolicCholesky<usize>>,
    n: usize,
    nnz: usize,
    fingerprint: u64,
}

impl CholeskySymbolic {
    /// Analyses the pattern of the `n × n` matrix `pattern` (both triangles stored; the
    /// lower one is used); faer chooses simplicial or supernodal storage.
    pub fn new(pattern: SymbolicSparseColMatRef<'_, usize>) -> Result<Self, SolveError> {
        Self::with_threshold(pattern, SupernodalThreshold::AUTO)
    }

    /// As [`CholeskySymbolic::new`] with an explicit supernodal threshold
    /// (`SupernodalThreshold::FORCE_SIMPLICIAL` / `FORCE_SUPERNODAL` / `AUTO`) and ordering.
    pub fn with_options(
        pattern: SymbolicSparseColMatRef<'_, usize>,
        threshold: SupernodalThreshold,
        ordering: FillOrdering,
    ) -> Result<Self, SolveError> {
        if pattern.nrows() != pattern.ncols() {
            return Err(SolveError::NotSquare {
                what: "pattern",
                nrows: pattern.nrows(),
                ncols: pattern.ncols(),
            });
        }
        let nd = match ordering {
            FillOrdering::Amd => None,
            FillOrdering::NestedDissection => nested_dissection(pattern)?,
        };
        let params = CholeskySymbolicParams {
            supernodal_flop_ratio_threshold: threshold,
            ..Default::default()
        };
        let inner = match &nd {
            Some((fwd, inv)) => {
                let perm = faer::perm::PermRef::new_checked(fwd, inv, pattern.ncols());
                factorize_symbolic_cholesky(
                    pattern,
                    Side::Lower,
                    SymmetricOrdering::Custom(perm),
                    params,
                )
            }
            None => {
                factorize_symbolic_cholesky(pattern, Side::Lower, SymmetricOrdering::Amd, params)
            }
        }
        .map_err(faer_err)?;
        let (nnz, fingerprint) = pattern_fingerprint(pattern);
        Ok(Self { inner: Arc::new(inner), n: pattern.ncols(), nnz, fingerprint })
    }

    /// As [`CholeskySymbolic::new`] with an explicit supernodal threshold
    /// (`SupernodalThreshold::FORCE_SIMPLICIAL` / `FORCE_SUPERNODAL` / `AUTO`).
    pub fn with_threshold(
        pattern: SymbolicSparseColMatRef<'_, usize>,
        threshold: SupernodalThreshold,
    ) -> Result<Self, SolveError> {
        Self::with_options(pattern, threshold, FillOrdering::default())
    }

    /// Order `n` of the analysed matrix.
    pub fn dim(&self) -> usize {
        self.n
    }

    /// Whether `self` and `other` are the same analysis (clones of one
    /// [`CholeskySymbolic::new`]), not merely equal ones.
    pub fn same_analysis(&self, other: &CholeskySymbolic) -> bool {
        Arc::ptr_eq(&self.inner, &other.inner)
    }

    /// Number of stored entries of the factor `L` (for supernodal storage this includes the
    /// dense diagonal blocks).
    pub fn nnz_factor(&self) -> usize {
        self.inner.len_val()
    }

    /// `true` if faer chose the supernodal storage.
    pub fn is_supernodal(&self) -> bool {
        matches!(self.inner.raw(), SymbolicCholeskyRaw::Supernodal(_))
    }

    fn check_matches(&self, a: SparseColMatRef<'_, usize, f64>) -> Result<(), SolveError> {
        // Cheap mismatches first (a matrix of another pattern, e.g. the next pose's machine,
        // usually differs in its order or its number of stored entries).
        if a.nrows() == a.ncols() && a.ncols() == self.n && a.compute_nnz() != self.nnz {
            return Err(SolveError::PatternMismatch { column: self.n });
        }
        let n = check_square(a, "matrix")?;
        if n != self.n {
            return Err(SolveError::Dimension {
                what: "matrix order vs symbolic factorization",
                expected: self.n,
                found: n,
            });
        }
        let (nnz, fp) = pattern_fingerprint(a.symbolic());
        if nnz != self.nnz || fp != self.fingerprint {
            return Err(SolveError::PatternMismatch { column: n });
        }
        Ok(())
    }

    /// The original column of a failed pivot as faer reports it: its simplicial kernels give a
    /// 1-based position, the supernodal ones a 0-based one (faer 0.24.4,
    /// sparse/linalg/cholesky.rs), both in the permuted order.
    fn pivot_column(&self, index: usize) -> usize {
        let pos = if self.is_supernodal() { index } else { index.saturating_sub(1) };
        original_column(&self.inner, pos)
    }

    /// Numeric `LLᵀ` of `a`, which must have the analysed pattern and be SPD.
    pub fn factor_numeric(
        &self,
        a: SparseColMatRef<'_, usize, f64>,
        par: Par,
    ) -> Result<Cholesky, SolveError> {
        self.check_matches(a)?;
        let mut values = zeroed_buffer(self.inner.len_val());
        let req = self.inner.factorize_numeric_llt_scratch::<f64>(par, Default::default());
        let mut mem = MemBuffer::try_new(req).map_err(faer_err)?;
        let res = self.inner.factorize_numeric_llt(
            &mut values,
            a,
            Side::Lower,
            Default::default(),
            par,
            MemStack::new(&mut mem),
            Default::default(),
        );
        match res {
            Ok(_) => {}
            Err(LltError::NonPositivePivot { index }) => {
                return Err(SolveError::NotPositiveDefinite { column: self.pivot_column(index) });
            }
        }
        Ok(Cholesky { symbolic: self.clone(), values, par })
    }

    /// Inertia of the symmetric matrix `a` (analysed pattern) from an unpivoted `L D Lᵀ`.
    pub fn inertia(
        &self,
        a: SparseColMatRef<'_, usize, f64>,
        par: Par,
    ) -> Result<Inertia, SolveError> {
        self.check_matches(a)?;
        let mut values = zeroed_buffer(self.inner.len_val());
        let req = self.inner.factorize_numeric_ldlt_scratch::<f64>(par, Default::default());
        let mut mem = MemBuffer::try_new(req).map_err(faer_err)?;
        let res = self.inner.factorize_numeric_ldlt(
            &mut values,
            a,
            Side::Lower,
            Default::default(),
            par,
            MemStack::new(&mut mem),
            Default::default(),
        );
        if let Err(LdltError::ZeroPivot { index }) = res {
            return Err(SolveError::ZeroPivot { index: self.pivot_column(index) });
        }
        let mut inertia = Inertia { negative: 0, positive: 0, zero: 0 };
        let mut count = |d: f64| {
            if d < 0.0 {
                inertia.negative += 1;
            } else if d > 0.0 {
                inertia.positive += 1;
            } else {
                inertia.zero += 1;
            }
        };
        match self.inner.raw() {
            SymbolicCholeskyRaw::Simplicial(s) => {
                // Column j of L stores its diagonal entry first; for LDLᵀ that entry is D_j.
                let col_ptr = s.col_ptr();
                for j in 0..self.n {
                    count(values[col_ptr[j]]);
                }
            }
            SymbolicCholeskyRaw::Supernodal(s) => {
                // Each supernode stores [diagonal block; below-diagonal rows] column-major;
                // after LDLᵀ the diagonal of the diagonal block is D.
                let f = SupernodalLdltRef::new(s, &values);
                for sn in 0..s.n_supernodes() {
                    let val = f.supernode(sn).val();
                    for j in 0..val.ncols() {
                        count(val[(j, j)]);
                    }
                }
            }
        }
        recycle(values);
        Ok(inertia)
    }
}

/// Numeric sparse Cholesky factor `P A Pᵀ = L Lᵀ` of an SPD matrix `A` (`n × n`). Its value
/// buffer goes to the factor pool when it is dropped (module documentation, "Factor buffers").
#[derive(Debug, Clone)]
pub struct Cholesky {
    symbolic: CholeskySymbolic,
    values: Vec<f64>,
    par: Par,
}

impl Drop for Cholesky {
    fn drop(&mut self) {
        recycle(std::mem::take(&mut self.values));
    }
}

impl Cholesky {
    /// Symbolic analysis and numeric factorization of the SPD matrix `a` (both triangles
    /// stored). `par` is also used by later solves.
    pub fn factor(a: SparseColMatRef<'_, usize, f64>, par: Par) -> Result<Self, SolveError> {
        check_square(a, "matrix")?;
        CholeskySymbolic::new(a.symbolic())?.factor_numeric(a, par)
    }

    /// The symbolic analysis, to refactor a matrix with the same pattern
    /// ([`CholeskySymbolic::factor_numeric`]).
    pub fn symbolic(&self) -> &CholeskySymbolic {
        &self.symbolic
    }

    /// Order `n`.
    pub fn dim(&self) -> usize {
        self.symbolic.n
    }

    /// Sets the parallelism of later solves (e.g. `Par::Seq` inside a rayon sweep).
    pub fn set_par(&mut self, par: Par) {
        self.par = par;
    }

    /// Stored entries of `L`.
    pub fn nnz_factor(&self) -> usize {
        self.symbolic.nnz_factor()
    }

    /// Overwrites the `n × k` block `rhs` with `A⁻¹ rhs` (all `k` columns in one sweep).
    pub fn solve_in_place(&self, rhs: MatMut<'_, f64>) -> Result<(), SolveError> {
        self.solve_in_place_with(rhs, self.par)
    }

    /// [`Cholesky::solve_in_place`] with the parallelism `par` instead of the factor's own
    /// (a borrowed factor solved on one thread).
    pub fn solve_in_place_with(&self, rhs: MatMut<'_, f64>, par: Par) -> Result<(), SolveError> {
        if rhs.nrows() != self.dim() {
            return Err(SolveError::Dimension {
                what: "right-hand side rows",
                expected: self.dim(),
                found: rhs.nrows(),
            });
        }
        let inner = &self.symbolic.inner;
        let req = inner.solve_in_place_scratch::<f64>(rhs.ncols(), par);
        let mut mem = MemBuffer::try_new(req).map_err(faer_err)?;
        LltRef::new(inner, &self.values).solve_in_place_with_conj(
            Conj::No,
            rhs,
            par,
            MemStack::new(&mut mem),
        );
        Ok(())
    }

    /// Returns `A⁻¹ rhs` for an `n × k` block `rhs`.
    pub fn solve(&self, rhs: MatRef<'_, f64>) -> Result<Mat<f64>, SolveError> {
        let mut x = rhs.to_owned();
        self.solve_in_place(x.as_mut())?;
        Ok(x)
    }
}

/// Checks that `k` and `m` have identical patterns (same column ranges and row indices).
pub fn check_same_pattern(
    k: SparseColMatRef<'_, usize, f64>,
    m: SparseColMatRef<'_, usize, f64>,
) -> Result<(), SolveError> {
    let n = check_square(k, "k")?;
    let nm = check_square(m, "m")?;
    if n != nm {
        return Err(SolveError::Dimension { what: "order of m vs k", expected: n, found: nm });
    }
    for j in 0..n {
        if k.symbolic().row_idx_of_col_raw(j) != m.symbolic().row_idx_of_col_raw(j) {
            return Err(SolveError::PatternMismatch { column: j });
        }
    }
    Ok(())
}

/// `K − σ M` for `K`, `M` with identical patterns (checked: [`SolveError::PatternMismatch`]
/// otherwise); the result has the same pattern.
pub fn shifted(
    k: SparseColMatRef<'_, usize, f64>,
    m: SparseColMatRef<'_, usize, f64>,
    sigma: f64,
) -> Result<SparseMat, SolveError> {
    check_same_pattern(k, m)?;
    if !sigma.is_finite() {
        return Err(SolveError::NonFinite { what: "sigma" });
    }
    let n = k.ncols();
    let mut col_ptr = Vec::with_capacity(n + 1);
    let mut row_idx = Vec::with_capacity(k.compute_nnz());
    let mut val = Vec::with_capacity(k.compute_nnz());
    col_ptr.push(0usize);
    for j in 0..n {
        row_idx.extend_from_slice(k.symbolic().row_idx_of_col_raw(j));
        val.extend(k.val_of_col(j).iter().zip(m.val_of_col(j)).map(|(a, b)| a - sigma * b));
        col_ptr.push(row_idx.len());
    }
    // SAFETY-free construction: the pattern is copied from a valid matrix.
    let sym = SymbolicSparseColMat::new_unsorted_checked(n, n, col_ptr, None, row_idx);
    Ok(SparseMat::new(sym, val))
}

/// The values of `K − σ M` in the pattern of `K` (`K`, `M` with identical patterns, checked
/// by the caller): with `k.symbolic()` they form the shifted matrix without a copy of the
/// pattern (see [`shifted`]).
pub fn shifted_values(
    k: SparseColMatRef<'_, usize, f64>,
    m: SparseColMatRef<'_, usize, f64>,
    sigma: f64,
) -> Result<Vec<f64>, SolveError> {
    if !sigma.is_finite() {
        return Err(SolveError::NonFinite { what: "sigma" });
    }
    let mut val = Vec::with_capacity(k.compute_nnz());
    for j in 0..k.ncols() {
        val.extend(k.val_of_col(j).iter().zip(m.val_of_col(j)).map(|(a, b)| a - sigma * b));
    }
    Ok(val)
}

/// Value buffers of dropped factors ([`Cholesky`]) and finished inertia counts, kept for the
/// next numeric factorizations of the process: a factor of a 10⁵-DOF model is hundreds of
/// megabytes, and memory fresh from the kernel costs a page fault and a page clearing per
/// page at its first touch (on the development VM ≈ 1–3 ms per MB, measured on the TriMule's
/// full reference: most of its Sturm `LDLᵀ`'s time), where a reused buffer costs a `memset`.
/// Poses of a full reference factor matrices of nearly one size one after the other, so each
/// takes the buffers of the previous one. At most [`POOL_BUFFERS`] buffers of at least
/// [`POOL_MIN_LEN`] values, [`POOL_MAX_BYTES`] in all; [`release_factor_buffers`] frees them.
static FACTOR_POOL: std::sync::Mutex<Vec<Vec<f64>>> = std::sync::Mutex::new(Vec::new());

/// Buffers kept by the factor pool (an `LLᵀ` and an `LDLᵀ`).
pub const POOL_BUFFERS: usize = 2;
/// Smallest buffer (values) the pool keeps (8 MiB).
pub const POOL_MIN_LEN: usize = 1 << 20;
/// Most memory the pool keeps (1 GiB).
pub const POOL_MAX_BYTES: usize = 1 << 30;

fn pool() -> std::sync::MutexGuard<'static, Vec<Vec<f64>>> {
    FACTOR_POOL.lock().unwrap_or_else(|e| e.into_inner())
}

/// Gives a factor's value buffer to the pool (or frees it, see [`FACTOR_POOL`]).
fn recycle(v: Vec<f64>) {
    if v.capacity() < POOL_MIN_LEN || v.capacity() * 8 > POOL_MAX_BYTES {
        return;
    }
    let mut pool = pool();
    pool.push(v);
    // Keep the largest buffers within the limits.
    pool.sort_by_key(|b| std::cmp::Reverse(b.capacity()));
    pool.truncate(POOL_BUFFERS);
    while pool.iter().map(|b| b.capacity() * 8).sum::<usize>() > POOL_MAX_BYTES {
        pool.pop();
    }
}

/// Frees the factor buffers the process keeps for its next factorizations (see
/// module documentation, "Factor buffers"; e.g. before a memory-hungry step after a full
/// reference).
pub fn release_factor_buffers() {
    pool().clear();
}

/// Bytes the factor pool holds now.
pub fn pooled_factor_bytes() -> usize {
    pool().iter().map(|b| b.capacity() * 8).sum()
}

/// A zeroed buffer of `len` values for a numeric factor: a pooled one where one fits (at most
/// twice `len`; [`FACTOR_POOL`]), else a fresh one. (Transparent huge pages for fresh buffers,
/// `madvise(MADV_HUGEPAGE)`, were tried on the 36k-DOF bracket's modes: system time 0.36 →
/// 0.65 s, user time 0.2 s less, no gain, and a risk of compaction stalls; not kept.)
pub(crate) fn zeroed_buffer(len: usize) -> Vec<f64> {
    if len >= POOL_MIN_LEN {
        let mut pool = pool();
        let fit = (0..pool.len())
            .filter(|&i| pool[i].capacity() >= len && pool[i].capacity() <= 2 * len)
            .min_by_key(|&i| pool[i].capacity());
        if let Some(i) = fit {
            let mut v = pool.swap_remove(i);
            drop(pool);
            v.clear();
            v.resize(len, 0.0);
            return v;
        }
    }
    vec![0.0; len]
}

/// Inertia of the symmetric matrix `a` by sparse LDLᵀ (default ordering, no pivoting). Used as
/// `inertia(K − σM).negative` = number of eigenvalues of `(K, M)` below `σ`.
pub fn inertia(a: SparseColMatRef<'_, usize, f64>, par: Par) -> Result<Inertia, SolveError> {
    check_square(a, "matrix")?;
    CholeskySymbolic::new(a.symbolic())?.inertia(a, par)
}

/// Small matrices with closed-form spectra, shared by the tests of [`crate::solve`].
#[cfg(test)]
pub(crate) mod testing {
    use crate::SparseMat;
    use faer::sparse::Triplet;

    /// Builds a symmetric sparse matrix from upper-or-diagonal entries `(i, j, v)`, `i ≤ j`,
    /// mirroring the off-diagonal ones (duplicates are summed).
    pub fn sym_from_entries(n: usize, entries: &[(usize, usize, f64)]) -> SparseMat {
        let mut t = Vec::with_capacity(2 * entries.len());
        for &(i, j, v) in entries {
            t.push(Triplet::new(i, j, v));
            if i != j {
                t.push(Triplet::new(j, i, v));
            }
        }
        SparseMat::try_new_from_triplets(n, n, &t).expect("valid test triplets")
    }

    /// Stiffness of a chain of `n` masses joined by `n` equal springs `k`, the first spring
    /// fixed to the ground (fixed–free), or of `n` masses joined by `n − 1` springs (free–free).
    pub fn chain_stiffness(n: usize, k: f64, fixed: bool) -> Vec<(usize, usize, f64)> {
        let mut e = Vec::new();
        for i in 0..n {
            let mut d = 0.0;
            if i > 0 || fixed {
                d += k;
            }
            if i + 1 < n {
                d += k;
                e.push((i, i + 1, -k));
            }
            e.push((i, i, d));
        }
        e
    }

    /// Diagonal (lumped) masses `m` on the chain pattern (explicit zeros off the diagonal so
    /// that the pattern equals the stiffness pattern).
    pub fn chain_lumped_mass(n: usize, m: f64) -> Vec<(usize, usize, f64)> {
        let mut e = Vec::new();
        for i in 0..n {
            e.push((i, i, m));
            if i + 1 < n {
                e.push((i, i + 1, 0.0));
            }
        }
        e
    }

    /// Fixed–free chain eigenvalues `λ_j = (4k/m) sin²((2j−1)π/(2(2n+1)))`, `j = 1..n`.
    pub fn chain_fixed_free_eigs(n: usize, k: f64, m: f64) -> Vec<f64> {
        (1..=n)
            .map(|j| {
                let s =
                    ((2 * j - 1) as f64 * std::f64::consts::PI / (2.0 * (2 * n + 1) as f64)).sin();
                4.0 * k / m * s * s
            })
            .collect()
    }

    /// Free–free chain eigenvalues `λ_j = (4k/m) sin²(jπ/(2n))`, `j = 0..n−1`.
    pub fn chain_free_free_eigs(n: usize, k: f64, m: f64) -> Vec<f64> {
        (0..n)
            .map(|j| {
                let s = (j as f64 * std::f64::consts::PI / (2.0 * n as f64)).sin();
                4.0 * k / m * s * s
            })
            .collect()
    }

    /// Graph Laplacian-like stiffness of an `nx × ny × nz` grid with `dofs` uncoupled
    /// components per node, fixed at one face per direction ("fixed–free" chain in each
    /// direction): `K = Σ_d I ⊗ … ⊗ K_chain(n_d) ⊗ … ⊗ I`, repeated for each component.
    /// Its eigenvalues are sums of fixed–free chain eigenvalues (unit masses), each with
    /// multiplicity `dofs` (times the symmetry multiplicity when sizes coincide).
    pub fn lattice(dims: [usize; 3], dofs: usize, k: f64, fixed: bool) -> (SparseMat, SparseMat) {
        let [nx, ny, nz] = dims;
        let node = |x: usize, y: usize, z: usize| (z * ny + y) * nx + x;
        let n = nx * ny * nz * dofs;
        let mut ke = Vec::new();
        let mut me = Vec::new();
        for z in 0..nz {
            for y in 0..ny {
                for x in 0..nx {
                    let p = node(x, y, z);
                    let mut diag = 0.0;
                    let coords = [x, y, z];
                    for d in 0..3 {
                        let nd = dims[d];
                        if nd == 1 {
                            continue;
                        }
                        let c = coords[d];
                        if c > 0 || fixed {
                            diag += k;
                        }
                        if c + 1 < nd {
                            diag += k;
                            let mut nb = coords;
                            nb[d] += 1;
                            let q = node(nb[0], nb[1], nb[2]);
                            for a in 0..dofs {
                                ke.push((p * dofs + a, q * dofs + a, -k));
                                me.push((p * dofs + a, q * dofs + a, 0.0));
                            }
                        }
                    }
                    for a in 0..dofs {
                        ke.push((p * dofs + a, p * dofs + a, diag));
                        me.push((p * dofs + a, p * dofs + a, 1.0));
                    }
                }
            }
        }
        (sym_from_entries(n, &ke), sym_from_entries(n, &me))
    }
}

/// The principal submatrix of `a` (both triangles stored, rows sorted within each column) on
/// the rows and columns `keep` (increasing), with the same storage conventions: column `k` of
/// the result is column `keep[k]` of `a` without the rows not kept.
pub fn principal_submatrix(a: &crate::SparseMat, keep: &[usize]) -> crate::SparseMat {
    let mut map = vec![usize::MAX; a.nrows()];
    for (k, &i) in keep.iter().enumerate() {
        map[i] = k;
    }
    let (sym, v) = a.parts();
    let mut ptr = Vec::with_capacity(keep.len() + 1);
    ptr.push(0);
    let (mut rows, mut vals) = (Vec::new(), Vec::new());
    for &j in keep {
        for p in sym.col_ptr()[j]..sym.col_ptr()[j + 1] {
            let r = map[sym.row_idx()[p]];
            if r != usize::MAX {
                rows.push(r);
                vals.push(v[p]);
            }
        }
        ptr.push(rows.len());
    }
    let n = keep.len();
    crate::SparseMat::new(SymbolicSparseColMat::new_checked(n, n, ptr, None, rows), vals)
}

#[cfg(test)]
mod tests {
    use super::testing::*;
    use super::*;
    use faer::sparse::Triplet;

    fn diag(values: &[f64]) -> SparseMat {
        let e: Vec<_> = values.iter().enumerate().map(|(i, &v)| (i, i, v)).collect();
        sym_from_entries(values.len(), &e)
    }

    // ---- error cases -------------------------------------------------------------------

    #[test]
    fn cholesky_rejects_indefinite_simplicial_and_supernodal() {
        // diag(1, 1, −1, 1): the only non-positive pivot is column 2 whatever the ordering.
        let a = diag(&[1.0, 1.0, -1.0, 1.0]);
        for th in [SupernodalThreshold::FORCE_SIMPLICIAL, SupernodalThreshold::FORCE_SUPERNODAL] {
            let s = CholeskySymbolic::with_threshold(a.symbolic(), th).unwrap();
            assert_eq!(
                s.factor_numeric(a.as_ref(), Par::Seq).unwrap_err(),
                SolveError::NotPositiveDefinite { column: 2 }
            );
        }
        // An indefinite coupled matrix [[1, 2], [2, 1]] (eigenvalues 3, −1).
        let b = sym_from_entries(2, &[(0, 0, 1.0), (0, 1, 2.0), (1, 1, 1.0)]);
        assert!(matches!(
            Cholesky::factor(b.as_ref(), Par::Seq),
            Err(SolveError::NotPositiveDefinite { .. })
        ));
    }

    #[test]
    fn pattern_and_dimension_errors() {
        let k = sym_from_entries(3, &chain_stiffness(3, 1.0, true));
        let m_diag = diag(&[1.0, 1.0, 1.0]);
        assert_eq!(
            shifted(k.as_ref(), m_diag.as_ref(), 1.0).unwrap_err(),
            SolveError::PatternMismatch { column: 0 }
        );
        let m4 = sym_from_entries(4, &chain_lumped_mass(4, 1.0));
        assert!(matches!(shifted(k.as_ref(), m4.as_ref(), 1.0), Err(SolveError::Dimension { .. })));
        // A symbolic factorization refuses a matrix with another pattern.
        let s = CholeskySymbolic::new(k.symbolic()).unwrap();
        assert_eq!(
            s.factor_numeric(m_diag.as_ref(), Par::Seq).unwrap_err(),
            SolveError::PatternMismatch { column: 3 }
        );
        // Wrong right-hand side size.
        let f = Cholesky::factor(k.as_ref(), Par::Seq).unwrap();
        assert!(matches!(
            f.solve(Mat::<f64>::zeros(2, 1).as_ref()),
            Err(SolveError::Dimension { .. })
        ));
        // Rectangular input.
        let r = SparseMat::try_new_from_triplets(2, 3, &[Triplet::new(0, 0, 1.0)]).unwrap();
        assert!(matches!(
            Cholesky::factor(r.as_ref(), Par::Seq),
            Err(SolveError::NotSquare { .. })
        ));
        // Non-finite shift.
        let m = sym_from_entries(3, &chain_lumped_mass(3, 1.0));
        assert!(matches!(
            shifted(k.as_ref(), m.as_ref(), f64::NAN),
            Err(SolveError::NonFinite { .. })
        ));
    }

    #[test]
    fn ldlt_zero_pivot_is_reported() {
        // diag(1, 0, 2): the zero pivot is column 1 in any ordering.
        let a = diag(&[1.0, 0.0, 2.0]);
        assert_eq!(inertia(a.as_ref(), Par::Seq).unwrap_err(), SolveError::ZeroPivot { index: 1 });
    }

    // ---- invariants / reference values -------------------------------------------------

    #[test]
    fn cholesky_solves_known_solution_multiple_rhs() {
        // Manufactured solution: x_j(i) = sin(i + j) for three columns; b = A x with A the
        // fixed–free chain (SPD). Tolerance: cond(A) ≈ 4(2n+1)²/π² ≈ 1.6e4 for n = 200, so
        // backward-stable solves give relative error ≲ 1e4 · 1e-16 · small factor; 1e-10.
        let n = 200;
        let a = sym_from_entries(n, &chain_stiffness(n, 3.0, true));
        let x = Mat::from_fn(n, 3, |i, j| ((i + j) as f64).sin());
        let mut b = Mat::<f64>::zeros(n, 3);
        faer::sparse::linalg::matmul::sparse_dense_matmul(
            b.as_mut(),
            faer::Accum::Replace,
            a.as_ref(),
            x.as_ref(),
            1.0,
            Par::Seq,
        );
        for th in [SupernodalThreshold::FORCE_SIMPLICIAL, SupernodalThreshold::FORCE_SUPERNODAL] {
            let s = CholeskySymbolic::with_threshold(a.symbolic(), th).unwrap();
            let f = s.factor_numeric(a.as_ref(), Par::Seq).unwrap();
            assert_eq!(f.dim(), n);
            assert!(f.nnz_factor() >= n);
            let y = f.solve(b.as_ref()).unwrap();
            let err = (&y - &x).norm_l2() / x.norm_l2();
            assert!(err < 1e-10, "relative error {err}");
        }
    }

    #[test]
    fn symbolic_is_reused_for_another_shift() {
        // K − σ₂M with the symbolic of K − σ₁M: solve against a known solution (as above).
        let n = 50;
        let k = sym_from_entries(n, &chain_stiffness(n, 1.0, false));
        let m = sym_from_entries(n, &chain_lumped_mass(n, 2.0));
        let a1 = shifted(k.as_ref(), m.as_ref(), -1.0).unwrap();
        let a2 = shifted(k.as_ref(), m.as_ref(), -0.01).unwrap();
        let s = CholeskySymbolic::new(a1.symbolic()).unwrap();
        let f2 = s.factor_numeric(a2.as_ref(), Par::Seq).unwrap();
        let x = Mat::from_fn(n, 1, |i, _| 1.0 + i as f64);
        let mut b = Mat::<f64>::zeros(n, 1);
        faer::sparse::linalg::matmul::sparse_dense_matmul(
            b.as_mut(),
            faer::Accum::Replace,
            a2.as_ref(),
            x.as_ref(),
            1.0,
            Par::Seq,
        );
        // cond(K + 0.01 M) ≈ (8 + 0.02)/0.02 ≈ 400: 1e-11 is ample.
        let y = f2.solve(b.as_ref()).unwrap();
        assert!((&y - &x).norm_l2() / x.norm_l2() < 1e-11);
    }

    /// The factor pool (module documentation, "Factor buffers"): a dropped factor's buffer
    /// is taken by the next factorization of a like size, and the refactored values equal a
    /// fresh factorization's bit for bit (the buffer is zeroed before use: no stale values).
    /// A 24³ lattice with 3 DOFs a node, large enough for the pool's 8 MiB floor. Other
    /// tests may use the pool at the same time, so only what this test owns is asserted.
    #[test]
    fn factor_buffers_are_reused_and_clean() {
        let (k, _) = lattice([24, 24, 24], 3, 1.0, true);
        let first = Cholesky::factor(k.as_ref(), Par::Seq).unwrap();
        let len = first.values.len();
        assert!(len >= POOL_MIN_LEN, "{len}");
        let reference = first.values.clone();
        let ptr = first.values.as_ptr();
        drop(first);
        let again = first_symbolic_refactor(&k);
        assert_eq!(again.values, reference);
        // Taken from the pool unless another test took it in between.
        if again.values.as_ptr() != ptr {
            eprintln!("buffer not reused (pool shared with a concurrent test)");
        }
        release_factor_buffers();
    }

    fn first_symbolic_refactor(k: &SparseMat) -> Cholesky {
        CholeskySymbolic::new(k.symbolic()).unwrap().factor_numeric(k.as_ref(), Par::Seq).unwrap()
    }

    /// Sturm counts on the fixed–free chain (closed-form eigenvalues, see
    /// [`chain_fixed_free_eigs`]; e.g. Gantmacher & Krein, *Oscillation Matrices and Kernels*,
    /// or any text on the discrete string): shifts placed midway between consecutive exact
    /// eigenvalues, so the counts are exact integers with no tolerance involved.
    #[test]
    fn sturm_counts_match_closed_form_both_paths() {
        let (n, kk, mm) = (300, 2.0, 0.5);
        let k = sym_from_entries(n, &chain_stiffness(n, kk, true));
        let m = sym_from_entries(n, &chain_lumped_mass(n, mm));
        let eigs = chain_fixed_free_eigs(n, kk, mm);
        for th in [SupernodalThreshold::FORCE_SIMPLICIAL, SupernodalThreshold::FORCE_SUPERNODAL] {
            let s = CholeskySymbolic::with_threshold(k.symbolic(), th).unwrap();
            assert_eq!(s.is_supernodal(), th == SupernodalThreshold::FORCE_SUPERNODAL);
            for &j in &[0usize, 1, 7, 150, 299] {
                let sigma = if j == 0 { 0.5 * eigs[0] } else { 0.5 * (eigs[j - 1] + eigs[j]) };
                let a = shifted(k.as_ref(), m.as_ref(), sigma).unwrap();
                let ine = s.inertia(a.as_ref(), Par::Seq).unwrap();
                assert_eq!(ine.negative, j, "shift between λ_{j} and λ_{}", j + 1);
                assert_eq!(ine.positive, n - j);
                assert_eq!(ine.zero, 0);
            }
        }
    }

    /// Both orderings on a 3-D lattice with 3 DOFs per node (supervariables of size 3): the
    /// METIS permutation is a valid permutation, the factor of `K + M` solves a manufactured
    /// solution (its eigenvalues lie in [1, 13] by Gershgorin: cond ≤ 13, 1e-10 is ample), the Sturm
    /// count is the same exact integer as with AMD (eigenvalues: sums of three chain
    /// eigenvalues, a gap-centred shift), and nested dissection does not fill more than AMD
    /// on this regular grid (George, *SIAM J. Numer. Anal.* 10 (1973) 345–363: ND is
    /// asymptotically optimal on grids). A diagonal matrix (no graph) falls back on AMD.
    #[test]
    fn nested_dissection_matches_amd() {
        let (k, m) = lattice([14, 13, 12], 3, 1.0, true);
        let n = k.ncols();
        let a = shifted(k.as_ref(), m.as_ref(), -1.0).unwrap();
        let (fwd, inv) = nested_dissection(a.symbolic()).unwrap().unwrap();
        let mut seen = vec![false; n];
        for (new, &old) in fwd.iter().enumerate() {
            assert!(!seen[old]);
            seen[old] = true;
            assert_eq!(inv[old], new);
        }
        let nd = CholeskySymbolic::with_options(
            a.symbolic(),
            SupernodalThreshold::AUTO,
            FillOrdering::NestedDissection,
        )
        .unwrap();
        let amd = CholeskySymbolic::with_options(
            a.symbolic(),
            SupernodalThreshold::AUTO,
            FillOrdering::Amd,
        )
        .unwrap();
        assert!(nd.nnz_factor() <= amd.nnz_factor(), "{} vs {}", nd.nnz_factor(), amd.nnz_factor());
        let x = Mat::from_fn(n, 2, |i, j| ((i * (j + 2)) as f64 * 0.01).cos());
        let mut b = Mat::<f64>::zeros(n, 2);
        faer::sparse::linalg::matmul::sparse_dense_matmul(
            b.as_mut(),
            faer::Accum::Replace,
            a.as_ref(),
            x.as_ref(),
            1.0,
            Par::Seq,
        );
        let f = nd.factor_numeric(a.as_ref(), Par::Seq).unwrap();
        let y = f.solve(b.as_ref()).unwrap();
        assert!((&y - &x).norm_l2() / x.norm_l2() < 1e-10);
        let c = chain_fixed_free_eigs(14, 1.0, 1.0)[0]
            + chain_fixed_free_eigs(13, 1.0, 1.0)[0]
            + chain_fixed_free_eigs(12, 1.0, 1.0)[0];
        // λ_1 ≈ 0.041 (multiplicity 3, one per component) < σ = 1.02 λ_1 < λ_2 = λ_1 + a₂ − a₁
        // of the 14-chain ≈ 0.134.
        let sigma = 1.02 * c;
        let s_mat = shifted(k.as_ref(), m.as_ref(), sigma).unwrap();
        let count_nd = nd.inertia(s_mat.as_ref(), Par::Seq).unwrap().negative;
        let count_amd = amd.inertia(s_mat.as_ref(), Par::Seq).unwrap().negative;
        assert_eq!(count_nd, 3);
        assert_eq!(count_amd, 3);
        let d = diag(&[1.0, 2.0, 3.0]);
        assert!(nested_dissection(d.symbolic()).unwrap().is_none());
        let sd = CholeskySymbolic::new(d.symbolic()).unwrap();
        assert_eq!(sd.inertia(d.as_ref(), Par::Seq).unwrap().positive, 3);
    }

    /// Sturm counts on a 3-D lattice large enough for faer to pick the supernodal path by
    /// itself; eigenvalues are sums of chain eigenvalues (Kronecker sum), counted exactly.
    #[test]
    fn sturm_counts_on_lattice_auto_path() {
        let dims = [12, 11, 10];
        let (k, m) = lattice(dims, 1, 1.0, true);
        let s = CholeskySymbolic::new(k.symbolic()).unwrap();
        assert!(s.is_supernodal(), "expected faer to choose supernodal for a 3-D grid");
        let cx = chain_fixed_free_eigs(dims[0], 1.0, 1.0);
        let cy = chain_fixed_free_eigs(dims[1], 1.0, 1.0);
        let cz = chain_fixed_free_eigs(dims[2], 1.0, 1.0);
        let mut all = Vec::new();
        for a in &cx {
            for b in &cy {
                for c in &cz {
                    all.push(a + b + c);
                }
            }
        }
        all.sort_by(f64::total_cmp);
        for &j in &[1usize, 10, 100, 700] {
            // Pick a shift in a gap of at least 1e-6 (distinct sums are well separated here).
            let mut jj = j;
            while all[jj] - all[jj - 1] < 1e-6 {
                jj += 1;
            }
            let sigma = 0.5 * (all[jj - 1] + all[jj]);
            let a = shifted(k.as_ref(), m.as_ref(), sigma).unwrap();
            let ine = s.inertia(a.as_ref(), Par::Seq).unwrap();
            assert_eq!(ine.negative, jj);
            assert_eq!(ine.negative + ine.positive, k.ncols());
        }
    }
}
