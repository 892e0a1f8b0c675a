//! Statics of the machine at a pose (method.md §5): the Cholesky factor of `K`, reused by the
//! modes, and the compliance at the tool point.

use faer::linalg::solvers::Solve;
use std::sync::Arc;

use faer::{Mat, MatRef, Par};

use super::assembly::{Machine, MachineMatrix, Site};
use super::by_bodies::BodyFactor;
use super::constraints::Constraints;
use super::error::SynthesisError;
use crate::solve::sparse::{Cholesky, CholeskySymbolic, SolveError};

/// Factor of the machine stiffness `K = L Lᵀ`, reused by statics and modes.
pub enum MachineFactor {
    /// Dense Cholesky.
    Dense(faer::linalg::solvers::Llt<f64>),
    /// Dense `K` factored by bodies ([`super::by_bodies`]): what [`Machine::factor`] gives for
    /// a dense machine.
    Bodies(Box<BodyFactor>),
    /// Sparse Cholesky.
    Sparse(Cholesky),
    /// A machine with exact constraints ([`super::constraints`]): the factor of `Tᵀ K T`
    /// (dense Cholesky or sparse), with `T` to map loads and displacements.
    Constrained {
        /// Factor of `K̃ = Tᵀ K T` ([`MachineFactor::Dense`] or [`MachineFactor::Sparse`]).
        inner: Box<MachineFactor>,
        /// The elimination (`x = T y`), the machine's own.
        t: Arc<Constraints>,
    },
}

impl MachineFactor {
    /// Solves `K X = B` (`B`: `n_dof × k`).
    pub fn solve(&self, b: MatRef<'_, f64>) -> Result<Mat<f64>, SynthesisError> {
        match self {
            MachineFactor::Dense(l) => Ok(l.solve(b)),
            MachineFactor::Bodies(f) => Ok(f.solve(b)),
            MachineFactor::Sparse(c) => {
                c.solve(b).map_err(|source| SynthesisError::Solve { what: "static solve", source })
            }
            MachineFactor::Constrained { inner, t } => {
                let y = inner.solve(t.restrict(b).as_ref())?;
                Ok(t.expand(y.as_ref()))
            }
        }
    }
}

/// Cholesky factor of a dense or sparse `K` on its own (no body structure); a sparse one on
/// `symbolic` where that matches.
fn plain_factor(
    k: &MachineMatrix,
    symbolic: Option<&CholeskySymbolic>,
) -> Result<MachineFactor, SynthesisError> {
    match k {
        MachineMatrix::Dense(k) => match k.llt(faer::Side::Lower) {
            Ok(l) => Ok(MachineFactor::Dense(l)),
            Err(e) => Err(SynthesisError::NotPositiveDefinite {
                dof: match e {
                    faer::linalg::solvers::LltError::NonPositivePivot { index } => index,
                },
            }),
        },
        MachineMatrix::Sparse(k) => sparse_factor(k, symbolic),
    }
}

/// The sparse Cholesky factor of `k` (all threads: a sparse machine's poses are solved one
/// after the other), on `symbolic` where it matches `k`'s pattern, else on a fresh analysis.
fn sparse_factor(
    k: &crate::SparseMat,
    symbolic: Option<&CholeskySymbolic>,
) -> Result<MachineFactor, SynthesisError> {
    let reused = symbolic.map(|s| s.factor_numeric(k.as_ref(), Par::rayon(0)));
    let result = match reused {
        Some(Err(SolveError::PatternMismatch { .. } | SolveError::Dimension { .. })) | None => {
            Cholesky::factor(k.as_ref(), Par::rayon(0))
        }
        Some(r) => r,
    };
    match result {
        Ok(c) => Ok(MachineFactor::Sparse(c)),
        Err(SolveError::NotPositiveDefinite { column }) => {
            Err(SynthesisError::NotPositiveDefinite { dof: column })
        }
        Err(source) => Err(SynthesisError::Solve { what: "machine Cholesky", source }),
    }
}

impl Machine {
    /// Cholesky factor of `K` (error if `K` is not positive definite): by bodies for a dense
    /// machine ([`super::by_bodies`]), sparse supernodal otherwise.
    pub fn factor(&self) -> Result<MachineFactor, SynthesisError> {
        self.factor_reusing(None)
    }

    /// [`Machine::factor`] where a sparse `K` (or constrained `K̃`) is factored on `symbolic`
    /// (e.g. the symbolic analysis of the previous pose's factor, [`MachineFactor::symbolic`])
    /// if that matches its pattern — checked by [`CholeskySymbolic::factor_numeric`]: order,
    /// stored entries and a fingerprint of the pattern —, else on a fresh analysis (ordering,
    /// elimination tree, supernodes). The numeric factor is the same either way: the analysis
    /// depends on the pattern only.
    pub fn factor_reusing(
        &self,
        symbolic: Option<&CholeskySymbolic>,
    ) -> Result<MachineFactor, SynthesisError> {
        if let Some(t) = &self.constraints {
            // The constrained machine: its own K̃ (dense Cholesky or sparse), the by-bodies
            // path being laid out for the unconstrained DOFs.
            let inner = plain_factor(&t.k, symbolic)?;
            return Ok(MachineFactor::Constrained { inner: Box::new(inner), t: Arc::clone(t) });
        }
        if let Some(pair) = &self.by_bodies {
            return Ok(MachineFactor::Bodies(Box::new(BodyFactor::new(Arc::clone(pair))?)));
        }
        match (&*self.k, &*self.m) {
            (MachineMatrix::Dense(_), MachineMatrix::Dense(_)) => plain_factor(&self.k, None),
            (MachineMatrix::Dense(_), MachineMatrix::Sparse(_)) => Err(SynthesisError::Params {
                name: "machine",
                reason: "K and M must both be dense or both sparse".into(),
            }),
            // The sparse (full FE) machine: its poses are solved one after the other, so
            // the factorization uses every thread.
            (MachineMatrix::Sparse(k), _) => sparse_factor(k, symbolic),
        }
    }
}

impl MachineFactor {
    /// The symbolic analysis of a sparse factor (of `K`, or of `K̃` for a constrained
    /// machine), to factor the next pose's matrix with ([`Machine::factor_reusing`]).
    pub fn symbolic(&self) -> Option<&CholeskySymbolic> {
        match self {
            MachineFactor::Sparse(c) => Some(c.symbolic()),
            MachineFactor::Constrained { inner, .. } => inner.symbolic(),
            MachineFactor::Dense(_) | MachineFactor::Bodies(_) => None,
        }
    }
}

/// Compliance at the tool point.
#[derive(Clone, Debug, PartialEq)]
pub struct ToolCompliance {
    /// 6×6 compliance (global frame, at the tool attachment point): column `j` is the
    /// displacement `(ε, ξ)` under a unit force (N, `j < 3`) or moment (N·m) `j`. Units m/N,
    /// rad/N, m/(N·m), rad/(N·m).
    pub c: [[f64; 6]; 6],
    /// `[1/c_xx, 1/c_yy, 1/c_zz] · 10⁻⁶` (N/µm): the paper's `k_x, k_y, k_z`.
    pub k_n_per_um: [f64; 3],
}

/// Tool-point compliance (method.md §5): unit forces and moments at the tool site's virtual
/// node, one Cholesky of `K`, six solves. Error if `K` is not positive definite. A fixed tool
/// DOF has zero compliance.
pub fn tool_compliance(machine: &Machine, tool: Site) -> Result<ToolCompliance, SynthesisError> {
    let f = machine.factor()?;
    tool_compliance_with(machine, &f, tool)
}

/// [`tool_compliance`] with a factor of `K` already computed.
pub fn tool_compliance_with(
    machine: &Machine,
    factor: &MachineFactor,
    tool: Site,
) -> Result<ToolCompliance, SynthesisError> {
    let (dofs, u) = tool_unit_displacements(machine, factor, tool)?;
    let c: [[f64; 6]; 6] = std::array::from_fn(|i| {
        std::array::from_fn(|j| match dofs[i] {
            Some(g) => u[(g, j)],
            None => 0.0,
        })
    });
    let k_n_per_um = std::array::from_fn(|i| 1e-6 / c[i][i]);
    Ok(ToolCompliance { c, k_n_per_um })
}

/// The displacements `u = K⁻¹ e_j` (`n_dof × 6`) under unit forces (`j < 3`) and moments at
/// the tool site's virtual node, with the site's global DOFs (`None`: fixed, zero column).
pub fn tool_unit_displacements(
    machine: &Machine,
    factor: &MachineFactor,
    tool: Site,
) -> Result<([Option<usize>; 6], Mat<f64>), SynthesisError> {
    let dofs = machine.site_dofs(tool)?;
    let mut rhs = Mat::<f64>::zeros(machine.n_dof, 6);
    for (j, g) in dofs.iter().enumerate() {
        if let Some(g) = g {
            rhs[(*g, j)] = 1.0;
        }
    }
    Ok((dofs, factor.solve(rhs.as_ref())?))
}
