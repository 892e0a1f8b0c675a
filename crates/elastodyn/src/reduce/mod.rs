//! Component modal reduction (method.md §2, Eq. 1–9, and §4 "Condensing interfaces at the
//! component level", "Prismatic joints"): from a part's mesh and its junctions to a small
//! reduced model `m_R q̈ + k_R q = f_R` (Eq. 3) in the body frame, reusable at every pose.
//!
//! Steps of [`reduce`]:
//!
//! 1. assemble `k`, `m` (Eq. 1; [`crate::fe::assembly`]);
//! 2. turn the junctions into boundary DOFs ([`junction`]): Surface and Sliding junctions keep
//!    their nodes; Condensed junctions are tied before reduction to 6-DOF virtual nodes by
//!    least-squares RBE3 (Eq. 17–18 corrected), imposed by exact elimination `u = T [u; U_V]`,
//!    giving `K' = Tᵀ k T`, `M' = Tᵀ m T`;
//! 3. split into interior and boundary (Eq. 4), factor `k_ii` once (sparse Cholesky);
//! 4. static part: Guyan constraint modes `T_S = −k_ii⁻¹ k_ib` (Craig–Bampton, Eq. 5) or the
//!    ICMS-improved ones (Eq. 6–9) ([`craig_bampton`]);
//! 5. `p` lowest fixed-interface modes `Φ_ip` of `(k_ii, m_ii)`, mass-normalised;
//! 6. `m_R = Tᵀ m T`, `k_R = Tᵀ k T` (dense, symmetrised), the recovery matrix (full-mesh
//!    displacements from `q`), and a conditioning check of `m_R`.
//!
//! **Reduced coordinates** `q = [u_b; q_p]`: the boundary DOFs first (ordered as in
//! [`ReducedComponent::boundary`], junction by junction), then the `p` modal coordinates.
//! Units: metres and radians for `u_b` (virtual-node rotations), `kg^½·m` for `q_p`;
//! `k_R` in N/m (and N, N·m/rad on rotation rows/columns), `m_R` in kg (kg·m, kg·m²).
//!
//! **Conditioning.** The basis `[[T_S, Φ], [I, 0]]` always has full column rank (its boundary
//! rows are the identity and `Φ` has independent columns), so `m_R` is SPD whatever `T_S` is;
//! ICMS columns can still be nearly parallel to modes in the interior. We report
//! `cond(D^{-½} m_R D^{-½})`, `D = diag(m_R)`, in [`ReductionInfo::mass_condition`] and refuse
//! (error) a model whose value exceeds [`ReduceParams::max_mass_condition`].
//!
//! **ICMS and statics.** Craig–Bampton is exact for static loads entering through the boundary
//! (the reduced span contains `[T_G; I]`). An ICMS basis of the same size replaces `T_G` by
//! `T_G + Δ`; its span contains the static shapes only if `Δ ⊂ span Φ`, in which case it spans
//! the same space as CB (same model). Hence ICMS at equal size is **not** statically exact: it
//! is stiffer (Rayleigh–Ritz: the reduced compliance `fᵀu_R ≤ fᵀu` for every load), and the
//! tests measure by how much. [`ReductionMethod::IcmsAugmented`] keeps the corrections as
//! extra coordinates instead, `[T_G, Φ, D]` with `D = T_ICMS − T_G` orthonormalised: its span
//! contains both the CB and the ICMS spans, so it is statically exact and, by Rayleigh–Ritz on
//! nested spaces, never worse than either in any eigenvalue, at the price of `n_d ≤ n_b` more
//! coordinates (12 for three condensed junctions: the six rigid directions add nothing).
//!
//! # Measured (tests in `tests.rs`)
//! Free steel beam 1.2 × 0.2 × 0.2 m, TET10 6 × 2 × 2 cells (975 DOFs), three condensed
//! junctions (both ends, a pad on the top face; 18 boundary DOFs); relative error of the
//! eigenvalues `λ = ω²` of the first six elastic modes against the full model:
//!
//! | p  | CB                                   | ICMS (10 iterations)                 | ICMS/CB static compliance |
//! |----|--------------------------------------|--------------------------------------|------|
//! | 5  | 1.2e-2 1.3e-2 8.9e-2 5.8e-2 5.9e-2 2.6e-1 | 3e-11 3e-11 4e-8 2e-7 2e-7 2e-10 | 0.862 |
//! | 10 | 6.1e-3 1.1e-2 1.5e-3 2.1e-2 5.6e-2 1.9e-2 | 2e-11 2e-11 4e-8 2e-7 2e-7 2e-10 | 0.877 |
//! | 15 | 1.1e-3 9.5e-4 1.4e-3 3.0e-3 2.5e-3 8.4e-3 | 8e-12 7e-12 3e-8 1e-7 2e-7 3e-11 | 0.930 |
//!
//! ICMS makes the lowest `n_b − 6` elastic modes essentially exact (it converges to them,
//! Friswell et al. 1998) but, at equal size, loses 7–14 % of static compliance through the
//! junctions (CB: exact, 1e-11). With a 75-DOF Surface junction clamped and a condensed one
//! loaded, ICMS (10 iterations) is 16 % too stiff. For stiffness maps use CB or the augmented
//! form, which on the same beam is statically exact (1.9e-11) with eigenvalue errors
//!
//! | p  | IcmsAugmented (n_d = 12)                                 | coordinates |
//! |----|----------------------------------------------------------|------|
//! | 5  | 2.1e-12 2.1e-12 1.1e-10 1.6e-9 1.7e-9 2.6e-12            | 35 (CB p = 15: 33, errors 9e-4 … 8e-3) |
//! | 15 | 2.1e-12 2.1e-12 1.2e-11 1.6e-10 1.7e-10 5.0e-13          | 45 |
//!
//! ~17k-DOF beam 1.6 × 0.3 × 0.3 m (TET10 16 × 6 × 6 cells, 16 731 DOFs), free, four
//! junctions (ends + two top pads), p = 15, shared 2-core machine at load ≈ 6 (figures ~3×
//! pessimistic): condensed CB 24 + 15 = 39 DOFs in 10.4 s (factor 1.35, Lanczos 7.7 with its own
//! factorization and Sturm check; nnz(L) = 1.2e7), elastic eigenvalue errors 9e-4 … 1.9e-2;
//! condensed ICMS 33 s (30 iterations at 0.7 s, one 24-column solve each) with errors ≤ 1.5e-10;
//! Surface CB 1404 + 15 = 1419 DOFs in 25 s (static modes 6.9 s, projection 11.8 s), errors
//! 8e-4 … 1.7e-2 — condensed junctions cost no accuracy in these modes at 1/36 of the size.
//!
//! **Two cores.** Steps 4 and 5 of Craig–Bampton share only the factor of `k_ii` (read-only),
//! so the static modes' `n_b`-column solve runs beside (`rayon::join`, on the pool's second worker) the fixed-interface
//! Lanczos iteration, whose block solves run on one thread (the iteration's own second thread,
//! the Sturm check's `LDLᵀ`, starts only once its Ritz values have settled,
//! [`crate::solve::lanczos`], "Early Sturm shift"). ICMS needs the static modes first and
//! runs the steps one after the other. The result is the same bit for bit.

pub mod craig_bampton;
pub mod file;
pub mod junction;
pub mod recovery;
pub mod sliding;
pub mod store;

use std::time::Instant;

use faer::Mat;

pub use junction::{BoundaryDof, JunctionGeometry, JunctionKind, JunctionSpec};

use crate::constraint::rbe3::{lumped_weights, virtual_node, Rbe3Error, Rbe3Form, VirtualNode};
use crate::fe::assembly::{assemble, AssemblyError, AssemblyParams};
use crate::fe::Material;
use crate::mesh::{Mesh, MeshError};
use crate::small::mat3::{column, skew, sub};
use crate::solve::lanczos::{lowest_eigenpairs_with_factor_ref, EigenParams};
use crate::solve::sparse::{Cholesky, SolveError};

/// Errors of [`reduce`] and of the reduced component's methods.
#[derive(Debug, thiserror::Error)]
pub enum ReduceError {
    /// Mesh-level problem (unknown group, …).
    #[error(transparent)]
    Mesh(#[from] MeshError),
    /// Assembly failed.
    #[error(transparent)]
    Assembly(#[from] AssemblyError),
    /// A solver failed.
    #[error(transparent)]
    Solve(#[from] SolveError),
    /// No junction given: the interior problem would be the free part itself, whose stiffness
    /// is singular, and a model without boundary DOFs cannot be connected to anything.
    #[error("no junctions given: a component needs at least one junction (boundary)")]
    NoJunctions,
    /// A node belongs to two junctions.
    #[error(
        "junctions `{first}` and `{second}` overlap: node {tag} (index {node}) belongs to both"
    )]
    Overlap {
        /// The earlier junction.
        first: String,
        /// The later junction.
        second: String,
        /// Node index.
        node: usize,
        /// Node tag in the mesh file.
        tag: u64,
    },
    /// The virtual node (or rigid fit) of a junction cannot be built.
    #[error("junction `{junction}`: {source}")]
    Rbe3 {
        /// Junction name.
        junction: String,
        /// Cause.
        source: Rbe3Error,
    },
    /// Invalid sliding-junction data or patch position.
    #[error("sliding junction `{junction}`: {reason}")]
    InvalidSliding {
        /// Junction name.
        junction: String,
        /// What is wrong.
        reason: String,
    },
    /// More modes than interior DOFs.
    #[error(
        "{requested} fixed-interface modes requested, but the interior has only {available} DOFs"
    )]
    TooManyModes {
        /// Requested `p`.
        requested: usize,
        /// Interior DOFs.
        available: usize,
    },
    /// Every DOF is a boundary DOF.
    #[error("the junctions cover every node: no interior DOFs remain")]
    NoInterior,
    /// `k_ii` not positive definite: the junctions do not restrain the part.
    #[error("the fixed-interface stiffness is singular: the junctions do not restrain the part")]
    InteriorNotRestrained,
    /// The reduced mass matrix is too ill-conditioned.
    #[error("reduced mass matrix condition {condition:e} exceeds the limit {limit:e}")]
    IllConditioned {
        /// Measured condition.
        condition: f64,
        /// Limit.
        limit: f64,
    },
    /// Invalid parameter.
    #[error("invalid reduction parameter `{name}`: {reason}")]
    Params {
        /// Parameter name.
        name: &'static str,
        /// Why.
        reason: String,
    },
    /// A cached reduction kept without its matrices could not be recomputed from the mesh.
    #[error("{0}")]
    Recompute(String),
    /// Wrong length of a reduced vector or index.
    #[error("{what}: expected {expected}, got {got}")]
    Dimension {
        /// What.
        what: &'static str,
        /// Expected.
        expected: usize,
        /// Got.
        got: usize,
    },
}

/// Static part of the reduction basis.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum ReductionMethod {
    /// Craig–Bampton: Guyan static constraint modes (Eq. 5). The default.
    #[default]
    CraigBampton,
    /// ICMS-improved static modes (Eq. 6–9), then the fixed-interface modes: the paper's basis,
    /// `n_b + p` coordinates. Not statically exact (see the module docs).
    Icms,
    /// Craig–Bampton augmented by the ICMS corrections: the basis `[T_G, Φ, D]` with
    /// `D = T_ICMS − T_G` made `m_ii`-orthonormal to `Φ` and to itself (dependent columns
    /// dropped), `n_b + p + n_d` coordinates (`n_d ≤ n_b`). It contains the Craig–Bampton space,
    /// so it is statically exact through the junctions and every eigenvalue is at most CB's
    /// (Rayleigh–Ritz), and it contains the ICMS space, so it is at least as good as ICMS on
    /// the modes ICMS converges to.
    IcmsAugmented,
}

/// Parameters of [`reduce`].
#[derive(Clone, Debug)]
pub struct ReduceParams {
    /// Number `p` of fixed-interface modes (default 15, as in the paper); 0 is Guyan.
    pub modes: usize,
    /// Static part of the basis.
    pub method: ReductionMethod,
    /// ICMS convergence: relative change of the boundary model's elastic eigenvalues
    /// (default 1e-6).
    pub icms_tolerance: f64,
    /// ICMS iteration budget (default 10: the lowest boundary-model eigenvalues converge first,
    /// the highest ones slowly — see [`craig_bampton`]); reaching it is reported, not an error.
    pub icms_max_iterations: usize,
    /// Eigensolver settings for `Φ_ip` (`count` is overwritten by `modes`).
    pub eigen: EigenParams,
    /// Assembly settings.
    pub assembly: AssemblyParams,
    /// Largest accepted `cond(D^{-½} m_R D^{-½})` (default 1e12).
    pub max_mass_condition: f64,
}

impl Default for ReduceParams {
    fn default() -> Self {
        ReduceParams {
            modes: 15,
            method: ReductionMethod::CraigBampton,
            icms_tolerance: 1e-6,
            icms_max_iterations: 10,
            eigen: EigenParams { tolerance: 1e-10, ..EigenParams::default() },
            assembly: AssemblyParams::default(),
            max_mass_condition: 1e12,
        }
    }
}

impl ReduceParams {
    /// Checks the parameters that do not depend on the mesh.
    pub fn validate(&self) -> Result<(), ReduceError> {
        if !(self.icms_tolerance > 0.0 && self.icms_tolerance < 1.0) {
            return Err(ReduceError::Params {
                name: "icms_tolerance",
                reason: format!("must lie in (0, 1), got {}", self.icms_tolerance),
            });
        }
        if self.icms_max_iterations == 0 {
            return Err(ReduceError::Params {
                name: "icms_max_iterations",
                reason: "must be at least 1".into(),
            });
        }
        if self.max_mass_condition.is_nan() || self.max_mass_condition <= 1.0 {
            return Err(ReduceError::Params {
                name: "max_mass_condition",
                reason: format!("must exceed 1, got {}", self.max_mass_condition),
            });
        }
        let eigen = EigenParams { count: self.modes.max(1), ..self.eigen };
        eigen.validate()?;
        Ok(())
    }
}

/// Diagnostics of a reduction: sizes, times (s), iterations, conditioning.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct ReductionInfo {
    /// Full DOFs `3 n_nodes`.
    pub n_full: usize,
    /// Interior DOFs after the junction transformation.
    pub n_interior: usize,
    /// Boundary DOFs.
    pub n_boundary: usize,
    /// Fixed-interface modes `p`.
    pub n_modes: usize,
    /// ICMS corrections kept by [`ReductionMethod::IcmsAugmented`] (0 otherwise).
    pub n_augmented: usize,
    /// Method used.
    pub method: ReductionMethod,
    /// ICMS iterations done (0 for CB).
    pub icms_iterations: usize,
    /// Last relative eigenvalue change of the ICMS iteration (0 for CB).
    pub icms_change: f64,
    /// Whether ICMS met its tolerance (true for CB).
    pub icms_converged: bool,
    /// `cond(D^{-½} m_R D^{-½})`.
    pub mass_condition: f64,
    /// Fixed-interface eigenvalues `λ = ω²` (rad²/s²).
    pub fixed_interface_eigenvalues: Vec<f64>,
    /// Seconds: assembly.
    pub seconds_assemble: f64,
    /// Seconds: junction transformation `Tᵀ k T`, `Tᵀ m T`.
    pub seconds_transform: f64,
    /// Seconds: Cholesky of `k_ii`.
    pub seconds_factor: f64,
    /// Seconds: static constraint modes.
    pub seconds_static: f64,
    /// Seconds: ICMS iteration.
    pub seconds_icms: f64,
    /// Seconds: fixed-interface modes (Lanczos on the factor of `k_ii`, with its Sturm check).
    pub seconds_modes: f64,
    /// Seconds: projections and recovery matrix.
    pub seconds_project: f64,
    /// Nonzeros of the Cholesky factor of `k_ii`.
    pub nnz_factor: usize,
}

/// A reduced component in its body frame: `m_R q̈ + k_R q = f_R` (Eq. 3), `q = [u_b; q_p]`.
#[derive(Clone, Debug)]
pub struct ReducedComponent {
    /// Reduced mass `(n_b + p)²` (see the module docs for ordering and units).
    pub m_r: Mat<f64>,
    /// Reduced stiffness `(n_b + p)²`.
    pub k_r: Mat<f64>,
    /// Meaning of the first `n_b` coordinates.
    pub boundary: Vec<BoundaryDof>,
    /// Junction geometry (body frame), in the order given to [`reduce`].
    pub junctions: Vec<JunctionGeometry>,
    /// Number of interior (generalised) coordinates after the boundary ones: the `p`
    /// fixed-interface modes, plus the `n_d` ICMS corrections for
    /// [`ReductionMethod::IcmsAugmented`].
    pub n_modes: usize,
    /// Recovery matrix `3 n_nodes × (n_b + p)`: full-mesh displacements `u = R q`, row
    /// `3a + c` (node `a`, direction `c`).
    pub recovery: Mat<f64>,
    /// Mass of the part `ρ V` (kg).
    pub mass: f64,
    /// Diagnostics.
    pub info: ReductionInfo,
}

impl ReducedComponent {
    /// Number of reduced coordinates `n_b + p`.
    pub fn n_reduced(&self) -> usize {
        self.boundary.len() + self.n_modes
    }

    /// Whether `m_r`, `k_r` are present (a component read from a
    /// [`file::Stored::PoseOnly`] file has neither: its poses use its sliding condensation).
    pub fn has_matrices(&self) -> bool {
        let n = self.n_reduced();
        self.k_r.nrows() == n && self.k_r.ncols() == n && self.m_r.nrows() == n
    }

    /// Whether one of the junctions is sliding.
    pub fn has_sliding_junction(&self) -> bool {
        self.junctions.iter().any(|g| matches!(g.kind, JunctionKind::Sliding { .. }))
    }

    /// Number of boundary coordinates `n_b`.
    pub fn n_boundary(&self) -> usize {
        self.boundary.len()
    }

    /// Full-mesh nodal displacements (m) from reduced coordinates `q` (`n_b + p`). A component
    /// read by [`file::load_core`] has no recovery matrix (an error here): use
    /// [`recover_with`] with the one [`file::load_recovery`] reads.
    pub fn recover(&self, q: &[f64]) -> Result<Vec<[f64; 3]>, ReduceError> {
        if self.recovery.nrows() != self.info.n_full && self.info.n_full > 0 {
            return Err(ReduceError::Dimension {
                what: "rows of the recovery matrix (not loaded)",
                expected: self.info.n_full,
                got: self.recovery.nrows(),
            });
        }
        recover_with(self.recovery.as_ref(), q)
    }

    /// Reduced coordinates of the six rigid motions about `point` (columns: translations x, y,
    /// z, then small rotations about x, y, z through `point`): `n_reduced × 6`, modal
    /// coordinates zero (the static part of the basis reproduces rigid motions exactly).
    pub fn rigid_body_vectors(&self, point: [f64; 3]) -> Mat<f64> {
        let mut r = Mat::<f64>::zeros(self.n_reduced(), 6);
        for (row, b) in self.boundary.iter().enumerate() {
            let g = &self.junctions[b.junction];
            let d = b.direction as usize;
            match b.node {
                Some(node) => {
                    let q = g.nodes.binary_search(&node).unwrap_or(0);
                    let x = sub(g.coords[q], point);
                    r[(row, d)] = 1.0;
                    // θ × x, component d
                    for (k, rk) in rotation_row(x, d).into_iter().enumerate() {
                        r[(row, 3 + k)] = rk;
                    }
                }
                None => {
                    let x = sub(g.reference.unwrap_or(g.centroid), point);
                    if d < 3 {
                        r[(row, d)] = 1.0;
                        for (k, rk) in rotation_row(x, d).into_iter().enumerate() {
                            r[(row, 3 + k)] = rk;
                        }
                    } else {
                        r[(row, d)] = 1.0;
                    }
                }
            }
        }
        r
    }

    /// The strip facets under a sliding junction's contact patch centred at joint coordinate
    /// `s` (`axis · x`, m): those whose centroid lies within `[s − L/2, s + L/2]`, as node
    /// lists of the junction's strip. Errors: not a sliding junction, `s` outside the stroke,
    /// no facet there.
    pub fn patch_facets(&self, junction: usize, s: f64) -> Result<Vec<usize>, ReduceError> {
        let g = self.junctions.get(junction).ok_or(ReduceError::Dimension {
            what: "junction index",
            expected: self.junctions.len(),
            got: junction,
        })?;
        let JunctionKind::Sliding { axis, patch_length, stroke } = g.kind else {
            return Err(ReduceError::InvalidSliding {
                junction: g.name.clone(),
                reason: "not a sliding junction".into(),
            });
        };
        if !(s.is_finite() && s >= stroke.0 && s <= stroke.1) {
            return Err(ReduceError::InvalidSliding {
                junction: g.name.clone(),
                reason: format!("patch position {s} outside the stroke {stroke:?}"),
            });
        }
        let axis = junction::unit_axis(&g.name, axis)?;
        let nn = g.facet_kind.nodes();
        let half = 0.5 * patch_length;
        let facets =
            junction::facets_in_range(&g.facets, nn, |q| g.coords[q], axis, s - half, s + half);
        if facets.is_empty() {
            return Err(ReduceError::InvalidSliding {
                junction: g.name.clone(),
                reason: format!("no facet under the patch at s = {s}"),
            });
        }
        Ok(facets)
    }

    /// The virtual node of a sliding junction's contact patch centred at joint coordinate `s`
    /// (`axis · x`, m), built by least-squares RBE3 (reference point: the patch's weighted
    /// centroid unless `reference` is given) over the strip facets whose centroid lies within
    /// `[s − L/2, s + L/2]` ([`ReducedComponent::patch_facets`]). Returns the virtual node (its
    /// `nodes` are mesh node indices; `c_v` acts on their x, y, z) and, for each of its nodes,
    /// the reduced coordinate of its x DOF (y, z follow).
    pub fn sliding_patch(
        &self,
        junction: usize,
        s: f64,
        reference: Option<[f64; 3]>,
    ) -> Result<(VirtualNode, Vec<usize>), ReduceError> {
        let facets = self.patch_facets(junction, s)?;
        let g = &self.junctions[junction];
        let (local, weights) = lumped_weights(g.facet_kind, &facets, |q| g.coords[q], &g.name)
            .map_err(|source| ReduceError::Rbe3 { junction: g.name.clone(), source })?;
        let points: Vec<[f64; 3]> = local.iter().map(|&q| g.coords[q]).collect();
        let nodes: Vec<usize> = local.iter().map(|&q| g.nodes[q]).collect();
        let vn = virtual_node(&points, &weights, nodes, reference, Rbe3Form::LeastSquares)
            .map_err(|source| ReduceError::Rbe3 { junction: g.name.clone(), source })?;
        let index = local.iter().map(|&q| g.boundary_offset + 3 * q).collect();
        Ok((vn, index))
    }
}

/// Row `d` of the map θ ↦ θ × x, i.e. the coefficients of (θx, θy, θz) in (θ × x)_d: column
/// `d` of `[x]×` (since `θ × x = −[x]× θ = [x]×ᵀ θ`).
fn rotation_row(x: [f64; 3], d: usize) -> [f64; 3] {
    column(&skew(x), d)
}

/// Full-mesh nodal displacements (m) `u = R q` from a recovery matrix `R` (`3 n_nodes × n_R`,
/// row `3a + c` node `a`, direction `c`) and reduced coordinates `q` (`n_R`).
pub fn recover_with(
    recovery: faer::MatRef<'_, f64>,
    q: &[f64],
) -> Result<Vec<[f64; 3]>, ReduceError> {
    if q.len() != recovery.ncols() {
        return Err(ReduceError::Dimension {
            what: "reduced coordinates",
            expected: recovery.ncols(),
            got: q.len(),
        });
    }
    let n_nodes = recovery.nrows() / 3;
    let mut out = vec![[0.0; 3]; n_nodes];
    for (j, &qj) in q.iter().enumerate() {
        if qj == 0.0 {
            continue;
        }
        let col = recovery.col(j);
        for (a, o) in out.iter_mut().enumerate() {
            for (c, oc) in o.iter_mut().enumerate() {
                *oc += col[3 * a + c] * qj;
            }
        }
    }
    Ok(out)
}

/// Reduces a component (see the module docs for the steps): `junctions` name surface groups
/// of `mesh` (disjoint node sets), `params.modes` fixed-interface modes are kept.
pub fn reduce(
    mesh: &Mesh,
    material: &Material,
    junctions: &[JunctionSpec],
    params: &ReduceParams,
) -> Result<ReducedComponent, ReduceError> {
    params.validate()?;
    if junctions.is_empty() {
        return Err(ReduceError::NoJunctions);
    }
    for j in junctions {
        mesh.group(&j.name)?;
    }
    let mut info = ReductionInfo { method: params.method, ..Default::default() };
    let t0 = Instant::now();
    let asm = assemble(mesh, material, &params.assembly)?;
    info.seconds_assemble = t0.elapsed().as_secs_f64();
    info.n_full = 3 * mesh.n_nodes();

    let t0 = Instant::now();
    let tr = junction::transform(mesh, &asm.k, &asm.m, junctions)?;
    drop(asm.k);
    drop(asm.m);
    let (ni, nb, p) = (tr.n_interior, tr.n_boundary, params.modes);
    info.n_interior = ni;
    info.n_boundary = nb;
    info.n_modes = p;
    if ni == 0 {
        return Err(ReduceError::NoInterior);
    }
    if p > ni {
        return Err(ReduceError::TooManyModes { requested: p, available: ni });
    }
    let blocks = craig_bampton::split(&tr);
    info.seconds_transform = t0.elapsed().as_secs_f64();

    let t0 = Instant::now();
    let chol = Cholesky::factor(blocks.k_ii.as_ref(), params.eigen.par).map_err(|e| match e {
        SolveError::NotPositiveDefinite { .. } => ReduceError::InteriorNotRestrained,
        other => ReduceError::Solve(other),
    })?;
    info.nnz_factor = chol.nnz_factor();
    info.seconds_factor = t0.elapsed().as_secs_f64();

    // The p lowest fixed-interface modes: (k_ii − ω² m_ii) φ = 0 by shift-invert at σ = 0 with
    // the factor of k_ii already computed for the static modes.
    let fixed_modes = |chol: &Cholesky| -> Result<(Mat<f64>, Vec<f64>, f64), ReduceError> {
        let t0 = Instant::now();
        if p == 0 {
            return Ok((Mat::<f64>::zeros(ni, 0), Vec::new(), 0.0));
        }
        let eig = lowest_eigenpairs_with_factor_ref(
            blocks.k_ii.as_ref(),
            blocks.m_ii.as_ref(),
            chol,
            0.0,
            &EigenParams { count: p, ..params.eigen },
        )
        .map_err(|e| match e {
            SolveError::NotPositiveDefinite { .. } => ReduceError::InteriorNotRestrained,
            other => ReduceError::Solve(other),
        })?;
        Ok((eig.vectors, eig.values, t0.elapsed().as_secs_f64()))
    };
    let static_modes = || -> Result<(Mat<f64>, f64), ReduceError> {
        let t0 = Instant::now();
        let t_g = craig_bampton::static_modes(&chol, &blocks)?;
        Ok((t_g, t0.elapsed().as_secs_f64()))
    };

    // `t_s`: the static part of the basis; `t_icms`: the ICMS modes kept as corrections.
    let (t_s, t_icms, phi) = match params.method {
        ReductionMethod::CraigBampton => {
            // The static modes' solve beside the Lanczos iteration, whose block solves run on
            // one thread (module documentation, "Two cores"). `rayon::join`, not a plain
            // thread: the static modes' products run on rayon's pool, and a pool worker (parts
            // reduced in parallel) blocked on a plain thread that waits for that pool would
            // deadlock it; a worker waiting in `join` works on the pool's jobs meanwhile.
            let (statics, modes) = rayon::join(static_modes, || fixed_modes(&chol));
            let (t_g, seconds_static) = statics?;
            let (phi, values, seconds_modes) = modes?;
            info.seconds_static = seconds_static;
            info.seconds_modes = seconds_modes;
            info.fixed_interface_eigenvalues = values;
            info.icms_converged = true;
            (t_g, None, phi)
        }
        ReductionMethod::Icms | ReductionMethod::IcmsAugmented => {
            let (t_g, seconds_static) = static_modes()?;
            info.seconds_static = seconds_static;
            let t0 = Instant::now();
            let out = craig_bampton::icms(
                &chol,
                &blocks,
                &t_g,
                params.icms_tolerance,
                params.icms_max_iterations,
            )?;
            info.icms_iterations = out.iterations;
            info.icms_change = out.last_change;
            info.icms_converged = out.converged;
            info.seconds_icms = t0.elapsed().as_secs_f64();
            let (phi, values, seconds_modes) = fixed_modes(&chol)?;
            info.seconds_modes = seconds_modes;
            info.fixed_interface_eigenvalues = values;
            if params.method == ReductionMethod::IcmsAugmented {
                (t_g, Some(out.t_s), phi)
            } else {
                (out.t_s, None, phi)
            }
        }
    };
    drop(chol);

    let t0 = Instant::now();
    let d = match &t_icms {
        Some(t_icms) => craig_bampton::augmentation(&blocks.m_ii, t_icms, &t_s, &phi)?,
        None => Mat::<f64>::zeros(ni, 0),
    };
    drop(t_icms);
    info.n_augmented = d.ncols();
    let q = nb + p + d.ncols();
    let x = Mat::<f64>::from_fn(ni, q, |i, j| {
        if j < nb {
            t_s[(i, j)]
        } else if j < nb + p {
            phi[(i, j - nb)]
        } else {
            d[(i, j - nb - p)]
        }
    });
    drop(t_s);
    drop(phi);
    drop(d);
    let k_r = if params.method == ReductionMethod::CraigBampton {
        craig_bampton::project_stiffness_cb(&blocks.k_ii, &blocks.k_ib, &blocks.k_bb, &x, nb)?
    } else {
        craig_bampton::project(&blocks.k_ii, &blocks.k_ib, &blocks.k_bb, &x)?
    };
    let m_r = craig_bampton::project(&blocks.m_ii, &blocks.m_ib, &blocks.m_bb, &x)?;
    // Recovery: u_full = T_junction · [x q; q_b].
    let n_full = info.n_full;
    let mut recovery = Mat::<f64>::zeros(n_full, q);
    let mut u_new = vec![0.0; ni + nb];
    let mut u_full = vec![0.0; n_full];
    for j in 0..q {
        for i in 0..ni {
            u_new[i] = x[(i, j)];
        }
        for b in 0..nb {
            u_new[ni + b] = if b == j { 1.0 } else { 0.0 };
        }
        tr.expand(&u_new, &mut u_full);
        for (f, &v) in u_full.iter().enumerate() {
            recovery[(f, j)] = v;
        }
    }
    info.mass_condition = scaled_condition(&m_r)?;
    info.seconds_project = t0.elapsed().as_secs_f64();
    if info.mass_condition > params.max_mass_condition {
        return Err(ReduceError::IllConditioned {
            condition: info.mass_condition,
            limit: params.max_mass_condition,
        });
    }
    Ok(ReducedComponent {
        m_r,
        k_r,
        boundary: tr.boundary,
        junctions: tr.geometry,
        n_modes: q - nb,
        recovery,
        mass: asm.mass,
        info,
    })
}

/// `λ_max / λ_min` of `D^{-½} A D^{-½}`, `D = diag(A)`.
fn scaled_condition(a: &Mat<f64>) -> Result<f64, ReduceError> {
    let n = a.nrows();
    let d: Vec<f64> = (0..n).map(|i| 1.0 / a[(i, i)].abs().sqrt()).collect();
    let s = Mat::<f64>::from_fn(n, n, |i, j| a[(i, j)] * d[i] * d[j]);
    let ev = s
        .self_adjoint_eigenvalues(faer::Side::Lower)
        .map_err(|_| ReduceError::Solve(SolveError::DenseEigenNoConvergence))?;
    let max = ev.iter().fold(f64::MIN, |x, &y| x.max(y));
    let min = ev.iter().fold(f64::MAX, |x, &y| x.min(y));
    Ok(if min > 0.0 { max / min } else { f64::INFINITY })
}

#[cfg(test)]
mod tests;
