//! Linear-algebra solvers: a block-arrowhead dense Cholesky (groups coupled through an
//! interface), sparse Cholesky and LDLᵀ (with Sturm counts), shift-invert Lanczos
//! for the lowest eigenpairs of `K φ = λ M φ`, the dense block-Krylov solver of the lowest
//! eigenpairs on a Cholesky factor, dense symmetric-definite pencils, and blocked symmetric
//! sparse × dense products.

pub mod arrowhead;
pub mod block_krylov;
pub mod dense;
pub mod gather;
pub mod lanczos;
pub mod sparse;
pub mod spmm;
