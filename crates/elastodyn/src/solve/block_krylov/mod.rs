//! The lowest eigenpairs of a dense symmetric-definite pencil `K φ = λ M φ` on a Cholesky
//! factor of `K` (method.md §5, the machine's modes at a pose): a block Krylov space of the
//! inverted pencil `A = L⁻¹ M L⁻ᵀ` with full reorthogonalisation and Rayleigh–Ritz, stopped on
//! the true residual `‖Kφ − λMφ‖ / ‖Kφ‖` of every returned pair ([`dense_lowest`]).
//!
//! One file per step: [`orthonormalise`] (block Gram–Schmidt, twice; random restart columns
//! from [`crate::small::SplitMix64`]), [`mod@lowest`] (the iteration, its Rayleigh–Ritz and its residual tests) on any
//! [`CholeskyPencil`].

pub mod lowest;
pub mod orthonormalise;

pub use lowest::{
    dense_lowest, lowest, lowest_from, lowest_in, DenseModes, Workspace, WARM_RANDOM_COLUMNS,
    WARM_START_VECTORS,
};

use faer::{MatMut, MatRef};

use super::sparse::SolveError;

/// The operators of the inverted pencil in symmetric form, `A = L⁻¹ M L⁻ᵀ` with `K = L Lᵀ`,
/// and the products with `K` and `M` for the true residuals, all in one fixed ordering of the
/// unknowns (a dense Cholesky factor, or a reordered one such as
/// [`crate::solve::arrowhead::ArrowheadCholesky`] with `P K Pᵀ`, `P M Pᵀ`).
pub trait CholeskyPencil {
    /// Number of unknowns.
    fn dim(&self) -> usize;
    /// `x ← L⁻ᵀ x`.
    fn solve_lt(&self, x: MatMut<'_, f64>);
    /// `x ← L⁻¹ x`.
    fn solve_l(&self, x: MatMut<'_, f64>);
    /// `w ← M x`.
    fn mul_m(&self, w: MatMut<'_, f64>, x: MatRef<'_, f64>);
    /// `w ← K x`.
    fn mul_k(&self, w: MatMut<'_, f64>, x: MatRef<'_, f64>);
}

/// Failures of [`dense_lowest`].
#[derive(Debug, thiserror::Error)]
pub enum BlockKrylovError {
    /// The start block has no independent column.
    #[error("empty start block")]
    EmptyStart,
    /// The Rayleigh–Ritz eigenproblem failed.
    #[error("Rayleigh–Ritz: {0}")]
    RayleighRitz(SolveError),
    /// The residual tolerance was not reached within the largest basis.
    #[error(
        "{converged} of {wanted} converged with a basis of {basis} vectors (worst relative \
         residual {worst:e}, tolerance {tolerance:e})"
    )]
    NotConverged {
        /// Leading pairs that passed.
        converged: usize,
        /// Pairs wanted.
        wanted: usize,
        /// Basis size reached.
        basis: usize,
        /// Worst relative residual of the last check (Ritz or true).
        worst: f64,
        /// Tolerance.
        tolerance: f64,
    },
}
