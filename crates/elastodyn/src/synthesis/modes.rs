//! The lowest modes of the machine at a pose (method.md §5): dense machines by a block Krylov
//! space of the inverted pencil on the Cholesky factor of statics
//! ([`crate::solve::block_krylov`]), sparse ones by shift-invert Lanczos; every returned pair's
//! residual checked.

use faer::Mat;

use super::assembly::{Machine, MachineMatrix};
use super::by_bodies::BodyFactor;
use super::error::SynthesisError;
use super::statics::MachineFactor;
use crate::solve::block_krylov::{dense_lowest, lowest_in, BlockKrylovError, Workspace};
use crate::solve::lanczos::{
    effective_tolerance, lowest_eigenpairs, lowest_eigenpairs_with_factor_ref, EigenParams,
};
use crate::solve::spmm::sym_mul_pair;

/// Parameters of [`modes`].
#[derive(Clone, Debug)]
pub struct ModeParams {
    /// Number of lowest modes (≥ 1, ≤ `n_dof`).
    pub count: usize,
    /// Largest accepted relative residual `‖Kφ − λMφ‖ / ‖Kφ‖` (default 1e-6). A backward-stable
    /// solver reaches `~ε λ_max / λ` in this measure (`Kφ` of a soft mode is a cancellation of
    /// entries of size `‖K‖`): ~1e-13 for a balanced machine, 4e-8 measured for stiff bodies
    /// (E × 1000) on soft springs, `λ_max / λ ≈ 1e9`. Lanczos pairs are computed to this
    /// tolerance in their own measure.
    pub tolerance: f64,
    /// Largest basis of the dense mode solver (columns; `None`: `n_dof`, where the
    /// Rayleigh–Ritz problem is the whole pencil). Typical use is 3–5 × `count`.
    pub max_basis: Option<usize>,
    /// Settings of the sparse Lanczos solver (`count`, `tolerance` overwritten).
    pub eigen: EigenParams,
}

impl Default for ModeParams {
    fn default() -> Self {
        ModeParams {
            count: 10,
            tolerance: 1e-6,
            max_basis: None,
            // Used by sparse (full FE) machines only, solved one pose at a time: all threads
            // for the factorizations and the sparse products.
            eigen: EigenParams::default(),
        }
    }
}

/// Lowest modes of a machine.
#[derive(Clone, Debug)]
pub struct Modes {
    /// `λ = ω²` (rad²/s²), ascending.
    pub eigenvalues: Vec<f64>,
    /// `f = √λ / 2π` (Hz).
    pub frequencies_hz: Vec<f64>,
    /// `‖Kφ − λMφ‖₂ / ‖Kφ‖₂` per mode.
    pub relative_residuals: Vec<f64>,
    /// The tolerance each mode's residual was checked against: the requested one, or, for a
    /// sparse (full FE) machine, the pair's round-off floor `10 ε λ̂_max / λ` where that is
    /// larger (solve::lanczos, "Tolerance"; near-rigid joint entries put it near `1e-5`).
    pub residual_tolerances: Vec<f64>,
    /// Shapes in global DOFs, `n_dof × count`, mass-normalised (`ΦᵀMΦ = I`). Per body:
    /// [`Machine::body_coordinates`], then [`BodyBlock::to_model`](crate::synthesis::block::BodyBlock::to_model).
    pub vectors: Mat<f64>,
}

/// The start of the next pose's mode solver in a map ([`modes_warm`]): the last pose's modes,
/// global DOF order. Consecutive poses of a map are close, so
/// their modes are: started from these the Krylov space of the next pose needs a few blocks
/// where a random start needs many (method.md §5). Empty at first (a cold start); a pose of
/// another DOF count, or a failed one, starts cold again.
#[derive(Clone, Debug, Default)]
pub struct WarmStart {
    vectors: Option<Mat<f64>>,
    /// The mode solver's buffers, reused from pose to pose (the same bits as fresh ones).
    workspace: Workspace,
}

impl WarmStart {
    /// An empty start (the first pose starts cold).
    pub fn new() -> Self {
        Self::default()
    }

    /// Whether the next pose starts cold.
    pub fn is_empty(&self) -> bool {
        self.vectors.is_none()
    }

    /// Forgets the vectors (the next pose starts cold).
    pub fn clear(&mut self) {
        self.vectors = None;
    }
}

/// `‖Kφ − λMφ‖ / ‖Kφ‖` for a dense or sparse pair.
fn residual(k: &MachineMatrix, m: &MachineMatrix, phi: &[f64], lambda: f64) -> f64 {
    residual_of(&k.mul_vec(phi), &m.mul_vec(phi), lambda)
}

/// `‖kp − λ mp‖ / ‖kp‖` for the products `kp = Kφ`, `mp = Mφ`.
fn residual_of(kp: &[f64], mp: &[f64], lambda: f64) -> f64 {
    let r: f64 = kp.iter().zip(mp).map(|(a, b)| (a - lambda * b).powi(2)).sum::<f64>().sqrt();
    let d: f64 = kp.iter().map(|a| a * a).sum::<f64>().sqrt();
    r / d.max(f64::MIN_POSITIVE)
}

/// The `count` lowest modes (method.md §5). Dense `K`, `M`: Krylov space of the inverted
/// pencil on the Cholesky factor of `K` ([`dense_lowest`]; the factor of statics is reused by
/// [`modes_with`]), stopped on the true residual `‖Kφ − λMφ‖ / ‖Kφ‖ ≤ params.tolerance` of
/// every returned pair, [`SynthesisError::NotConverged`] otherwise. Sparse: shift-invert
/// Lanczos ([`crate::solve::lanczos::lowest_eigenpairs`]), every pair's residual checked
/// against `params.tolerance` or the pair's round-off floor where that is higher
/// ([`crate::solve::lanczos::effective_tolerance`]; [`SynthesisError::Residual`]). Errors also for `count` outside
/// `1..=n_dof`, a tolerance outside `(0, 1)`, `max_basis < count`, `K` not positive definite.
pub fn modes(machine: &Machine, params: &ModeParams) -> Result<Modes, SynthesisError> {
    modes_with(machine, None, params)
}

/// [`modes`] reusing a factor of `K`: dense machines start their Krylov space on it; sparse
/// ones (the full FE reference, grounded, so `K` is SPD) run the shift-invert Lanczos at
/// `σ = 0` on it ([`crate::solve::lanczos::lowest_eigenpairs_with_factor`]) instead of
/// factoring `K − σM` again (the Sturm check still factors once).
pub fn modes_with(
    machine: &Machine,
    factor: Option<&MachineFactor>,
    params: &ModeParams,
) -> Result<Modes, SynthesisError> {
    modes_warm(machine, factor, params, None)
}

/// [`modes_with`] started from `warm` (a map's previous pose, [`WarmStart`]) and updating it
/// with this pose's subspace; the same stopping tests, so the same pairs to the tolerance.
/// Dense machines factored by bodies only (the map's case); other machines start cold and
/// clear `warm`. On an error `warm` is cleared.
pub fn modes_warm(
    machine: &Machine,
    factor: Option<&MachineFactor>,
    params: &ModeParams,
    mut warm: Option<&mut WarmStart>,
) -> Result<Modes, SynthesisError> {
    let start = warm.as_mut().and_then(|w| w.vectors.take());
    let own: MachineFactor;
    if let Some(t) = &machine.constraints {
        // Exact constraints (super::constraints): the pencil (Tᵀ K T, Tᵀ M T) on the
        // independent DOFs, its residuals checked there, the shapes mapped back by T.
        let f = match factor {
            Some(f @ MachineFactor::Constrained { .. }) => f,
            _ => {
                own = machine.factor()?;
                &own
            }
        };
        let MachineFactor::Constrained { inner, .. } = f else {
            unreachable!("Machine::factor of a constrained machine")
        };
        let mut out =
            pencil_modes(&t.k, &t.m, t.n_free(), Some(inner.as_ref()), params, None, None)?;
        out.vectors = t.expand(out.vectors.as_ref());
        return Ok(out);
    }
    let n = machine.n_dof;
    if machine.k.is_dense() {
        check_params(params, n)?;
        let f = match factor {
            Some(f @ (MachineFactor::Dense(_) | MachineFactor::Bodies(_))) => f,
            _ => {
                own = machine.factor()?;
                &own
            }
        };
        if let MachineFactor::Bodies(f) = f {
            // by bodies: the pencil's products by blocks, the dense K, M never built
            return body_modes(f, n, params, start, warm);
        }
        return pencil_modes(&machine.k, &machine.m, n, Some(f), params, start, warm);
    }
    pencil_modes(&machine.k, &machine.m, n, factor, params, start, warm)
}

/// The checks of [`modes`]' parameters for a pencil of `n` unknowns.
fn check_params(params: &ModeParams, n: usize) -> Result<(), SynthesisError> {
    if params.count == 0 || params.count > n {
        return Err(SynthesisError::Params {
            name: "count",
            reason: format!("{} modes requested from {n} DOFs", params.count),
        });
    }
    if !(params.tolerance > 0.0 && params.tolerance < 1.0) {
        return Err(SynthesisError::Params {
            name: "tolerance",
            reason: format!("must lie in (0, 1), got {}", params.tolerance),
        });
    }
    let max_basis = params.max_basis.unwrap_or(n);
    if max_basis < params.count {
        return Err(SynthesisError::Params {
            name: "max_basis",
            reason: format!("{max_basis} is fewer than the {} modes wanted", params.count),
        });
    }
    Ok(())
}

/// The modes of a machine factored by bodies ([`BodyFactor`]: the pencil's products by
/// blocks), started from `start` where given and of size `n`, leaving the subspace in `warm`.
fn body_modes(
    f: &BodyFactor,
    n: usize,
    params: &ModeParams,
    start: Option<Mat<f64>>,
    mut warm: Option<&mut WarmStart>,
) -> Result<Modes, SynthesisError> {
    check_params(params, n)?;
    let start = start.filter(|s| s.nrows() == n).map(|s| f.from_global(s.as_ref()));
    let mut fresh = Workspace::default();
    let ws = match warm.as_deref_mut() {
        Some(w) => &mut w.workspace,
        None => &mut fresh,
    };
    let (values, y, relative_residuals) = lowest_in(
        f,
        params.count,
        params.tolerance,
        params.max_basis.unwrap_or(n),
        start.as_ref().map(|s| s.as_ref()),
        ws,
    )
    .map_err(krylov_error)?;
    let vectors = f.to_global(y.as_ref());
    if let Some(w) = warm {
        w.vectors = Some(vectors.clone());
    }
    let frequencies_hz =
        values.iter().map(|&l| l.max(0.0).sqrt() / (2.0 * std::f64::consts::PI)).collect();
    let residual_tolerances = vec![params.tolerance; values.len()];
    Ok(Modes {
        eigenvalues: values,
        frequencies_hz,
        relative_residuals,
        residual_tolerances,
        vectors,
    })
}

/// The `count` lowest modes of the pencil `(k, m)` (`n × n`) with `factor` of `k` (needed for
/// a dense pencil: [`MachineFactor::Dense`] or [`MachineFactor::Bodies`]; optional for a
/// sparse one), every pair's residual checked (see [`modes`]). A by-bodies factor starts from
/// `start` where given and of size `n`, and leaves its subspace in `warm` ([`modes_warm`]).
fn pencil_modes(
    k: &MachineMatrix,
    m: &MachineMatrix,
    n: usize,
    factor: Option<&MachineFactor>,
    params: &ModeParams,
    start: Option<Mat<f64>>,
    warm: Option<&mut WarmStart>,
) -> Result<Modes, SynthesisError> {
    check_params(params, n)?;
    let count = params.count;
    let (values, vectors, tolerances) = match (k, m) {
        (MachineMatrix::Dense(kd), MachineMatrix::Dense(md)) => {
            let max_basis = params.max_basis.unwrap_or(n);
            let (values, vectors, relative_residuals) = match factor {
                Some(MachineFactor::Dense(f)) => {
                    dense_lowest(kd, md, f, count, params.tolerance, max_basis)
                        .map_err(krylov_error)?
                }
                Some(MachineFactor::Bodies(f)) => return body_modes(f, n, params, start, warm),
                _ => {
                    return Err(SynthesisError::Params {
                        name: "factor",
                        reason: "a dense machine needs a dense factor of its stiffness".into(),
                    })
                }
            };
            let frequencies_hz =
                values.iter().map(|&l| l.max(0.0).sqrt() / (2.0 * std::f64::consts::PI)).collect();
            let residual_tolerances = vec![params.tolerance; values.len()];
            return Ok(Modes {
                eigenvalues: values,
                frequencies_hz,
                relative_residuals,
                residual_tolerances,
                vectors,
            });
        }
        (MachineMatrix::Sparse(ks), MachineMatrix::Sparse(ms)) => {
            // Lanczos measures convergence in its own (shift-invert, M-norm) terms; the true
            // residual checked below comes out a few times larger for soft modes of a stiff
            // machine (TriMule full model: 5.5e-6 at Lanczos 1e-6), and Lanczos stalls near
            // 2e-7 in its measure there, so it is asked for a tenth of the tolerance.
            let p = EigenParams {
                count,
                tolerance: (0.1 * params.tolerance).max(1e-13),
                ..params.eigen
            };
            let e = match factor {
                Some(MachineFactor::Sparse(c)) => {
                    lowest_eigenpairs_with_factor_ref(ks.as_ref(), ms.as_ref(), c, 0.0, &p)
                }
                _ => lowest_eigenpairs(ks.as_ref(), ms.as_ref(), &p),
            }
            .map_err(|source| SynthesisError::Solve { what: "sparse modes", source })?;
            // The pair's own round-off floor, as Lanczos applied it (solve::lanczos,
            // "Tolerance"): a full model with near-rigid joint entries has λ̂_max/λ ≈ 1e10, so
            // a pair Lanczos accepted at its floor must not be refused here at the bare
            // tolerance.
            let tolerances = e
                .values
                .iter()
                .map(|&l| effective_tolerance(params.tolerance, e.info.lambda_max, l, e.info.shift))
                .collect::<Vec<f64>>();
            (e.values, e.vectors, tolerances)
        }
        _ => {
            return Err(SynthesisError::Params {
                name: "machine",
                reason: "K and M must both be dense or both sparse".into(),
            })
        }
    };
    finish_modes(k, m, values, vectors, &tolerances)
}

/// Checks every pair's true residual against its tolerance (`tolerances[j]` for pair `j`).
fn finish_modes(
    k: &MachineMatrix,
    m: &MachineMatrix,
    values: Vec<f64>,
    vectors: Mat<f64>,
    tolerances: &[f64],
) -> Result<Modes, SynthesisError> {
    // Sparse: `KΦ`, `MΦ` of all pairs in one blocked product (on all threads; a full machine's
    // twenty single products were ~5 % of its pose).
    let products = match (k, m) {
        (MachineMatrix::Sparse(ks), MachineMatrix::Sparse(ms))
            if ks.symbolic().col_ptr() == ms.symbolic().col_ptr()
                && ks.symbolic().row_idx() == ms.symbolic().row_idx() =>
        {
            sym_mul_pair(ks.as_ref(), ms.as_ref(), vectors.as_ref(), faer::Par::rayon(0)).ok()
        }
        _ => None,
    };
    let mut relative_residuals = Vec::with_capacity(values.len());
    for (j, (&l, &tolerance)) in values.iter().zip(tolerances).enumerate() {
        let r = match &products {
            Some((kp, mp)) => residual_of(kp.col_as_slice(j), mp.col_as_slice(j), l),
            None => {
                let phi: Vec<f64> = vectors.col(j).iter().copied().collect();
                residual(k, m, &phi, l)
            }
        };
        if r.is_nan() || r > tolerance {
            return Err(SynthesisError::Residual { mode: j, residual: r, tolerance });
        }
        relative_residuals.push(r);
    }
    let frequencies_hz =
        values.iter().map(|&l| l.max(0.0).sqrt() / (2.0 * std::f64::consts::PI)).collect();
    Ok(Modes {
        eigenvalues: values,
        frequencies_hz,
        relative_residuals,
        residual_tolerances: tolerances.to_vec(),
        vectors,
    })
}

/// The block-Krylov solver's failures in synthesis terms.
fn krylov_error(e: BlockKrylovError) -> SynthesisError {
    match e {
        BlockKrylovError::EmptyStart => {
            SynthesisError::Params { name: "count", reason: "empty start block".into() }
        }
        BlockKrylovError::RayleighRitz(source) => {
            SynthesisError::Solve { what: "Rayleigh–Ritz", source }
        }
        BlockKrylovError::NotConverged { converged, wanted, basis, worst, tolerance } => {
            SynthesisError::NotConverged { converged, wanted, basis, worst, tolerance }
        }
    }
}
