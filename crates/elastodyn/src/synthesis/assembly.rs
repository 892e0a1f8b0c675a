//! Assembly of the machine at a pose (method.md §4, Eq. 10–11 and 15–21, by the elimination
//! route) from its [`BodyBlock`]s and joints.
//!
//! # At a pose (Eq. 10–11, 16–20 with the joint nodes eliminated)
//! Body `b` has pose `(R_b, t_b)` (body → global). Each attachment's six DOFs are rotated to
//! global, `U = blockdiag(R_b, R_b) u` (Eq. 10: the frame change of the junction DOFs; modal
//! and interior coordinates untouched). A [`Connection::Spring`] between sites `a` and `b`
//! (both at the joint point) adds `[[k, −k], [−k, k]]` (Eq. 14) on their global DOFs; a site on
//! the ground is fixed, so only `k` on the other site's DOFs is added. A [`Connection::Rigid`]
//! makes the two sites' global DOFs one (or fixes the site when the other side is the ground).
//! The result is symmetric, positive definite for a properly supported machine; a machine with
//! an unrestrained motion is reported by the bodies that move freely.
// Index loops over small fixed ranges (6×6 blocks) read better than iterator chains here.
#![allow(clippy::needless_range_loop)]

use std::ops::Deref;
use std::sync::{Arc, OnceLock};

use faer::Mat;

use super::assembly_sparse::assemble_sparse;
use super::block::{rotate_vector, BlockMatrix, BodyBlock};
use super::by_bodies::{assemble_by_bodies, BodyMatrices, PairPart};
use super::constraints::{ConstraintRow, Constraints};
use super::error::SynthesisError;
use crate::joint::Mat6;
use crate::kinematics::{Pose, Vec3};
use crate::small::mat3::{add, cross, norm, scale, skew, sub};
use crate::SparseMat;

/// An attachment of a body: `body` indexes the body list, `attachment` that body's
/// [`BodyBlock::attachments`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Site {
    /// Body index.
    pub body: usize,
    /// Attachment index within the body.
    pub attachment: usize,
}

/// A joint at a pose. `None` on a side is the ground (fixed).
// The spring's inline 6×6 `k_J` makes the variants unequal in size; a few dozen connections
// per machine make boxing pointless.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug)]
pub enum Connection {
    /// A joint spring `k_J` (global frame, at the joint point, N/m, N/rad, N·m/rad), Eq. (14).
    Spring {
        /// Joint name (for messages).
        name: String,
        /// First side.
        a: Option<Site>,
        /// Second side.
        b: Option<Site>,
        /// `k_J`, 6×6 symmetric positive semi-definite, global frame.
        k: Mat6,
    },
    /// An exact rigid connection: the two sites move together.
    Rigid {
        /// Joint name (for messages).
        name: String,
        /// First side.
        a: Option<Site>,
        /// Second side.
        b: Option<Site>,
    },
    /// A partly rigid joint: the spring `k` on some relative motions and the exact constraints
    /// `gᵀ (U_b − U_a) = 0` for every `g` of `rigid` (global, at the joint point), eliminated
    /// by [`super::constraints`].
    Constrained {
        /// Joint name (for messages).
        name: String,
        /// First side.
        a: Option<Site>,
        /// Second side.
        b: Option<Site>,
        /// `k_J` on the directions that are not rigid (6×6 symmetric positive semi-definite,
        /// global frame, zero along `rigid`).
        k: Mat6,
        /// The rigid directions `G` (global 6-vectors `(ε, ξ)`, orthonormal).
        rigid: Vec<[f64; 6]>,
    },
}

impl Connection {
    /// Joint name.
    pub fn name(&self) -> &str {
        match self {
            Connection::Spring { name, .. }
            | Connection::Rigid { name, .. }
            | Connection::Constrained { name, .. } => name,
        }
    }

    /// The two sides.
    pub fn sides(&self) -> (Option<Site>, Option<Site>) {
        match self {
            Connection::Spring { a, b, .. }
            | Connection::Rigid { a, b, .. }
            | Connection::Constrained { a, b, .. } => (*a, *b),
        }
    }

    /// The spring `k_J` of a spring or of a partly rigid joint (its finite part); `None` for a
    /// rigid connection.
    pub fn spring(&self) -> Option<&Mat6> {
        match self {
            Connection::Spring { k, .. } | Connection::Constrained { k, .. } => Some(k),
            Connection::Rigid { .. } => None,
        }
    }

    /// The exact constraint directions of a partly rigid joint (empty otherwise).
    pub fn rigid_directions(&self) -> &[[f64; 6]] {
        match self {
            Connection::Constrained { rigid, .. } => rigid,
            _ => &[],
        }
    }
}

// ================================================================================================
// Assembly at a pose
// ================================================================================================

/// Assembled stiffness or mass of a machine.
#[derive(Clone, Debug)]
pub enum MachineMatrix {
    /// Dense `n_dof × n_dof` (every body block dense).
    Dense(Mat<f64>),
    /// Sparse, both triangles (some body block sparse); `K` and `M` share one pattern.
    Sparse(SparseMat),
}

/// `K` or `M` of a [`Machine`] as a [`MachineMatrix`] (it dereferences to one). A dense
/// machine is assembled by bodies ([`Machine::by_bodies`], what its factor and mode solver
/// use); its dense `n_dof × n_dof` matrix is built from those blocks the first time it is
/// read, and kept.
#[derive(Clone, Debug)]
pub struct LazyMatrix {
    cell: OnceLock<MachineMatrix>,
    from: Option<(Arc<BodyMatrices>, PairPart)>,
}

impl LazyMatrix {
    /// A matrix built already.
    pub fn ready(a: MachineMatrix) -> Self {
        LazyMatrix { cell: OnceLock::from(a), from: None }
    }

    /// `K` or `M` of `pair`, dense when first read.
    pub fn by_bodies(pair: Arc<BodyMatrices>, part: PairPart) -> Self {
        LazyMatrix { cell: OnceLock::new(), from: Some((pair, part)) }
    }

    /// Whether the matrix is dense (without building it).
    pub fn is_dense(&self) -> bool {
        self.from.is_some() || matches!(self.cell.get(), Some(MachineMatrix::Dense(_)))
    }

    /// Whether the matrix has been built (read as a [`MachineMatrix`]).
    pub fn is_built(&self) -> bool {
        self.cell.get().is_some()
    }
}

impl Deref for LazyMatrix {
    type Target = MachineMatrix;
    fn deref(&self) -> &MachineMatrix {
        self.cell.get_or_init(|| match &self.from {
            Some((pair, part)) => MachineMatrix::Dense(pair.dense(*part)),
            None => unreachable!("a LazyMatrix is either built or has its blocks"),
        })
    }
}

/// A machine assembled at a pose by elimination (module docs): `M Ü + K U = F`.
#[derive(Clone, Debug)]
pub struct Machine {
    /// Stiffness `n_dof × n_dof` (a dense one built on first read, [`LazyMatrix`]).
    pub k: LazyMatrix,
    /// Mass `n_dof × n_dof` (a dense one built on first read, [`LazyMatrix`]).
    pub m: LazyMatrix,
    /// A dense machine's `K` and `M` by bodies ([`super::by_bodies`]): what its factor and
    /// mode solver work on. `None` for a sparse machine.
    pub by_bodies: Option<Arc<BodyMatrices>>,
    /// Number of global DOFs.
    pub n_dof: usize,
    /// Per body, per block DOF: its global DOF, or `None` if fixed (rigidly grounded).
    /// Attachment DOFs are global-frame `(ε, ξ)` at the attachment point; other block DOFs are
    /// the body's own (modal, frame-free; or body-frame nodal).
    pub dof_map: Vec<Vec<Option<usize>>>,
    /// Body names.
    pub names: Vec<String>,
    /// Body poses used.
    pub poses: Vec<Pose>,
    /// Per body, its distinct attachment DOF sets (the rotated ones).
    pub rotated: Vec<Vec<[usize; 6]>>,
    /// Per body, per attachment: the local DOFs (as in [`BodyBlock::attachments`]).
    pub attachments: Vec<Vec<[usize; 6]>>,
    /// Per body, per attachment: the global position of the attachment point (m).
    pub points: Vec<Vec<Vec3>>,
    /// Machine size: diagonal of the bounding box of all attachment points (m; 1 if they all
    /// coincide).
    pub size: f64,
    /// The exact constraints of partly rigid joints, eliminated ([`super::constraints`]):
    /// displacements on the DOFs above are `x = T y`, and statics and modes solve `Tᵀ K T`,
    /// `Tᵀ M T` on `y`. `None` when no connection is [`Connection::Constrained`]. Shared
    /// with the machine's factor ([`super::statics::MachineFactor::Constrained`]).
    pub constraints: Option<Arc<Constraints>>,
}

fn find(parent: &mut [usize], mut i: usize) -> usize {
    while parent[i] != i {
        parent[i] = parent[parent[i]];
        i = parent[i];
    }
    i
}

fn connection_parts(c: &Connection) -> (&str, Option<Site>, Option<Site>, Option<&Mat6>) {
    let (a, b) = c.sides();
    (c.name(), a, b, c.spring())
}

/// Relative tolerance of the coincidence check of a joint's two sites (times the machine size).
pub const SITE_TOLERANCE: f64 = 1e-6;

/// Relative tolerance on the eigenvalues of the rigid-motion energy (see [`assemble`]).
pub const FREE_MOTION_TOLERANCE: f64 = 1e-12;

/// Relative tolerance below which an eigenvalue of one spring `k_J` (rotations scaled by the
/// machine size) counts as a free direction of that spring in the free-motion check (see
/// [`assemble`]): relative to the spring's own largest eigenvalue, 50× above the round-off of
/// forming, rotating and decomposing a 6×6 (a few ε).
pub const SPRING_RANK_TOLERANCE: f64 = 1e-14;

/// Assembles the machine at a pose (module docs): body `b` is `bodies[b]` at `poses[b]`
/// (body → global), joined by `connections`.
///
/// Steps: the attachment DOFs of each body are rotated to global (Eq. 10–11); rigid
/// connections merge their two sites' global DOFs (or fix them, to ground); springs add
/// `[[k, −k], [−k, k]]` (Eq. 14; `k` alone on a site joined to the ground).
///
/// **Checks.** Every connection's two sites must be within [`SITE_TOLERANCE`] × machine size
/// of each other. **Free motions:** a null vector of `K` has zero energy in every body, so it
/// is a rigid motion `α_b` of each body (a reduced or full free part has exactly its six rigid
/// motions as null space), with zero energy in every spring and satisfying every rigid
/// connection. These are the null vectors of the small quadratic form
/// `Q(α) = Σ_springs ΔUᵀ P_k ΔU + Σ_rigid |ΔU|²` (`ΔU` the difference of the two sites'
/// rigid-motion displacements, a grounded side contributing zero; each body's motion taken
/// about the mean of its attachment points, rotations scaled by the machine size; `P_k` the
/// orthogonal projector onto the range of the scaled `k`, its eigenvalues below
/// [`SPRING_RANK_TOLERANCE`] × its largest counting as zero). Only the springs' null spaces
/// enter, not their magnitudes: a drive's torsion of 1e5 N·m/rad beside near-rigid tilts of
/// 1e17 is a constraint, not a free motion. Eigenvalues of `Q`
/// (`6 n_bodies` square) below [`FREE_MOTION_TOLERANCE`] × its largest one are free motions;
/// the error names the bodies taking part and each motion (translation direction, or rotation
/// axis and a point on it).
///
/// Output dense if every block is dense, sparse otherwise.
pub fn assemble(
    bodies: &[&BodyBlock],
    poses: &[Pose],
    connections: &[Connection],
) -> Result<Machine, SynthesisError> {
    let nb = bodies.len();
    if poses.len() != nb {
        return Err(SynthesisError::PoseCount { bodies: nb, poses: poses.len() });
    }
    let mut sets = Vec::with_capacity(nb);
    for (b, p) in bodies.iter().zip(poses) {
        p.check("pose")
            .map_err(|source| SynthesisError::InvalidPose { body: b.name.clone(), source })?;
        sets.push(b.distinct_sets()?);
    }
    // global points and machine size
    let points: Vec<Vec<Vec3>> = bodies
        .iter()
        .zip(poses)
        .map(|(b, p)| b.points.iter().map(|&x| p.apply_point(x)).collect())
        .collect();
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for x in points.iter().flatten() {
        for c in 0..3 {
            lo[c] = lo[c].min(x[c]);
            hi[c] = hi[c].max(x[c]);
        }
    }
    let diag = if lo[0].is_finite() { norm(sub(hi, lo)) } else { 0.0 };
    let size = if diag > 0.0 { diag } else { 1.0 };
    // connection checks
    let site_ok = |joint: &str, s: Site| -> Result<(), SynthesisError> {
        let body = bodies.get(s.body).ok_or_else(|| SynthesisError::BadBody {
            joint: joint.to_string(),
            body: s.body,
            count: nb,
        })?;
        if s.attachment >= body.attachments.len() {
            return Err(SynthesisError::BadAttachment {
                body: body.name.clone(),
                attachment: s.attachment,
                count: body.attachments.len(),
            });
        }
        Ok(())
    };
    for c in connections {
        let (name, a, b, k) = connection_parts(c);
        if a.is_none() && b.is_none() {
            return Err(SynthesisError::InvalidJoint {
                joint: name.to_string(),
                reason: "both sides are the ground".into(),
            });
        }
        for s in [a, b].into_iter().flatten() {
            site_ok(name, s)?;
        }
        if let (Some(a), Some(b)) = (a, b) {
            let distance = norm(sub(points[a.body][a.attachment], points[b.body][b.attachment]));
            let tolerance = SITE_TOLERANCE * size;
            if distance > tolerance {
                return Err(SynthesisError::SitesApart {
                    joint: name.to_string(),
                    distance,
                    tolerance,
                });
            }
        }
        let rigid = c.rigid_directions();
        let unit = |g: &[f64; 6]| {
            let n2: f64 = g.iter().map(|v| v * v).sum();
            g.iter().all(|v| v.is_finite()) && (n2 - 1.0).abs() < 1e-9
        };
        if rigid.len() > 6 || !rigid.iter().all(unit) {
            return Err(SynthesisError::InvalidJoint {
                joint: name.to_string(),
                reason: "rigid directions must be at most six finite unit vectors".into(),
            });
        }
        if let Some(k) = k {
            let scale = k.iter().flatten().fold(0.0f64, |s, x| s.max(x.abs()));
            let finite = k.iter().flatten().all(|x| x.is_finite());
            let symmetric =
                (0..6).all(|i| (0..6).all(|j| (k[i][j] - k[j][i]).abs() <= 1e-9 * scale));
            if !(finite && symmetric) {
                return Err(SynthesisError::InvalidJoint {
                    joint: name.to_string(),
                    reason: "k_J must be finite and symmetric".into(),
                });
            }
        }
    }
    free_motion_check(bodies, &points, size, connections)?;

    // union-find over all block DOFs
    let offsets: Vec<usize> = bodies
        .iter()
        .scan(0usize, |acc, b| {
            let o = *acc;
            *acc += b.k.dim();
            Some(o)
        })
        .collect();
    let total: usize = bodies.iter().map(|b| b.k.dim()).sum();
    let mut parent: Vec<usize> = (0..total).collect();
    let mut fixed = vec![false; total];
    let gid = |s: Site, c: usize| offsets[s.body] + bodies[s.body].attachments[s.attachment][c];
    for c in connections {
        if let Connection::Rigid { a, b, .. } = c {
            match (a, b) {
                (Some(a), Some(b)) => {
                    for d in 0..6 {
                        let (ra, rb) =
                            (find(&mut parent, gid(*a, d)), find(&mut parent, gid(*b, d)));
                        if ra != rb {
                            parent[ra] = rb;
                            fixed[rb] |= fixed[ra];
                        }
                    }
                }
                (Some(s), None) | (None, Some(s)) => {
                    for d in 0..6 {
                        let r = find(&mut parent, gid(*s, d));
                        fixed[r] = true;
                    }
                }
                (None, None) => {}
            }
        }
    }
    let mut index = vec![usize::MAX; total];
    let mut n_dof = 0usize;
    let mut dof_map: Vec<Vec<Option<usize>>> = Vec::with_capacity(nb);
    for (b, body) in bodies.iter().enumerate() {
        let mut map = Vec::with_capacity(body.k.dim());
        for i in 0..body.k.dim() {
            let r = find(&mut parent, offsets[b] + i);
            if fixed[r] {
                map.push(None);
            } else {
                if index[r] == usize::MAX {
                    index[r] = n_dof;
                    n_dof += 1;
                }
                map.push(Some(index[r]));
            }
        }
        dof_map.push(map);
    }
    let site_dofs = |s: Site| -> [Option<usize>; 6] {
        let d = bodies[s.body].attachments[s.attachment];
        std::array::from_fn(|c| dof_map[s.body][d[c]])
    };
    // springs as (row, col, value) in global numbering
    let mut springs: Vec<(usize, usize, f64)> = Vec::new();
    let mut constraint_rows: Vec<ConstraintRow> = Vec::new();
    for c in connections {
        let (a, b) = c.sides();
        let (da, db) = (a.map(site_dofs), b.map(site_dofs));
        // exact constraints gᵀ (U_b − U_a) = 0 ([`super::constraints`])
        for g in c.rigid_directions() {
            let mut entries = Vec::with_capacity(12);
            for (d, sign) in [(&da, -1.0), (&db, 1.0)] {
                if let Some(d) = d {
                    for (col, dof) in d.iter().enumerate() {
                        if let Some(i) = dof {
                            if g[col] != 0.0 {
                                entries.push((*i, sign * g[col]));
                            }
                        }
                    }
                }
            }
            constraint_rows.push(ConstraintRow { joint: c.name().to_string(), entries });
        }
        if let Some(k) = c.spring() {
            for i in 0..6 {
                for j in 0..6 {
                    let v = k[i][j];
                    if v == 0.0 {
                        continue;
                    }
                    for (x, y, sgn) in
                        [(&da, &da, 1.0), (&db, &db, 1.0), (&da, &db, -1.0), (&db, &da, -1.0)]
                    {
                        if let (Some(x), Some(y)) = (x, y) {
                            if let (Some(gi), Some(gj)) = (x[i], y[j]) {
                                springs.push((gi, gj, sgn * v));
                            }
                        }
                    }
                }
            }
        }
    }
    let all_dense = bodies
        .iter()
        .all(|b| matches!((&b.k, &b.m), (BlockMatrix::Dense(_), BlockMatrix::Dense(_))));
    let (k, m, by_bodies) = if all_dense {
        let pair = Arc::new(assemble_by_bodies(bodies, poses, &sets, &dof_map, n_dof, &springs)?);
        (
            LazyMatrix::by_bodies(Arc::clone(&pair), PairPart::Stiffness),
            LazyMatrix::by_bodies(Arc::clone(&pair), PairPart::Mass),
            Some(pair),
        )
    } else {
        let (ks, ms) = assemble_sparse(bodies, poses, &sets, &dof_map, n_dof, &springs)?;
        (
            LazyMatrix::ready(MachineMatrix::Sparse(ks)),
            LazyMatrix::ready(MachineMatrix::Sparse(ms)),
            None,
        )
    };
    let constraints = if constraint_rows.is_empty() {
        None
    } else {
        Some(Arc::new(Constraints::new(&k, &m, n_dof, &constraint_rows)?))
    };
    Ok(Machine {
        k,
        m,
        by_bodies,
        n_dof,
        dof_map,
        names: bodies.iter().map(|b| b.name.clone()).collect(),
        poses: poses.to_vec(),
        rotated: sets,
        attachments: bodies.iter().map(|b| b.attachments.clone()).collect(),
        points,
        size,
        constraints,
    })
}

impl Machine {
    /// Global DOFs of a site's six `(ε, ξ)` (global frame); `None` = fixed.
    pub fn site_dofs(&self, site: Site) -> Result<[Option<usize>; 6], SynthesisError> {
        let map = self
            .dof_map
            .get(site.body)
            .ok_or(SynthesisError::SiteOutOfRange { site, count: self.dof_map.len() })?;
        let d = self.attachments[site.body].get(site.attachment).ok_or_else(|| {
            SynthesisError::BadAttachment {
                body: self.names[site.body].clone(),
                attachment: site.attachment,
                count: self.attachments[site.body].len(),
            }
        })?;
        Ok(std::array::from_fn(|c| map[d[c]]))
    }

    /// Block coordinates of body `body` (body frame, as in its [`BodyBlock`]) from a global
    /// vector `x` (`n_dof`): fixed DOFs are zero, attachment DOFs rotated back by `R_bᵀ`.
    /// Expand them with [`BodyBlock::to_model`].
    pub fn body_coordinates(&self, body: usize, x: &[f64]) -> Result<Vec<f64>, SynthesisError> {
        if x.len() != self.n_dof {
            return Err(SynthesisError::Params {
                name: "x",
                reason: format!("length {} but the machine has {} DOFs", x.len(), self.n_dof),
            });
        }
        let map = self
            .dof_map
            .get(body)
            .ok_or(SynthesisError::BodyOutOfRange { body, count: self.dof_map.len() })?;
        let mut out: Vec<f64> = map.iter().map(|g| g.map_or(0.0, |g| x[g])).collect();
        rotate_vector(&mut out, &self.rotated[body], &self.poses[body].r, true);
        Ok(out)
    }
}

impl MachineMatrix {
    /// `y = A x` (`x` of length `n_dof`).
    pub fn mul_vec(&self, x: &[f64]) -> Vec<f64> {
        let n = x.len();
        let mut y = vec![0.0; n];
        match self {
            MachineMatrix::Dense(a) => {
                for (j, &p) in x.iter().enumerate() {
                    let c = a.col(j);
                    for i in 0..n {
                        y[i] += c[i] * p;
                    }
                }
            }
            MachineMatrix::Sparse(a) => {
                for (j, &p) in x.iter().enumerate() {
                    let rows = a.symbolic().row_idx_of_col_raw(j);
                    for (&i, &v) in rows.iter().zip(a.val_of_col(j)) {
                        y[i] += v * p;
                    }
                }
            }
        }
        y
    }
}

/// The free-motion check of [`assemble`].
fn free_motion_check(
    bodies: &[&BodyBlock],
    points: &[Vec<Vec3>],
    size: f64,
    connections: &[Connection],
) -> Result<(), SynthesisError> {
    let nb = bodies.len();
    if nb == 0 {
        return Ok(());
    }
    let l = size;
    // Reference point of each body: the mean of its attachment points (global).
    let centres: Vec<Vec3> = points
        .iter()
        .map(|p| {
            let n = p.len().max(1) as f64;
            p.iter().fold([0.0; 3], |a, x| [a[0] + x[0] / n, a[1] + x[1] / n, a[2] + x[2] / n])
        })
        .collect();
    // Site motion (scaled): U' = G α, α = [t; L θ] (rigid motion of body b about its centre
    // c_b, global directions), U' = [ε; L ξ] = [t − [x − c_b]× α_r / L; α_r].
    let g_of = |b: usize, x: Vec3| -> [[f64; 6]; 6] {
        let s = skew(sub(x, centres[b]));
        let mut g = [[0.0; 6]; 6];
        for a in 0..6 {
            g[a][a] = 1.0;
        }
        for a in 0..3 {
            for b in 0..3 {
                g[a][3 + b] = -s[a][b] / l;
            }
        }
        g
    };
    let scaled = |k: &Mat6| -> Mat6 {
        std::array::from_fn(|i| {
            std::array::from_fn(|j| {
                let di = if i < 3 { 1.0 } else { 1.0 / l };
                let dj = if j < 3 { 1.0 } else { 1.0 / l };
                k[i][j] * di * dj
            })
        })
    };
    // Each spring enters by the projector onto its range (eigenvalues above
    // SPRING_RANK_TOLERANCE × its largest), a rigid connection by the identity: whether a
    // motion is free depends on the springs' null spaces, not on how stiff they are, so the
    // spread between joints (and within one, e.g. a drive's torsion beside near-rigid tilts)
    // does not count.
    let range_projector = |k: &Mat6| -> Result<Mat6, SynthesisError> {
        let ks = scaled(k);
        let a = Mat::<f64>::from_fn(6, 6, |i, j| ks[i][j]);
        let evd = a.self_adjoint_eigen(faer::Side::Lower).map_err(|_| SynthesisError::Solve {
            what: "free-motion check",
            source: crate::solve::sparse::SolveError::DenseEigenNoConvergence,
        })?;
        let s = evd.S().column_vector();
        let u = evd.U();
        let smax = (0..6).fold(0.0f64, |m, i| m.max(s[i].abs()));
        let mut p = [[0.0; 6]; 6];
        for e in 0..6 {
            if s[e] > SPRING_RANK_TOLERANCE * smax {
                for i in 0..6 {
                    for j in 0..6 {
                        p[i][j] += u[(i, e)] * u[(j, e)];
                    }
                }
            }
        }
        Ok(p)
    };
    let mut pen = [[0.0; 6]; 6];
    for (i, row) in pen.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    let n = 6 * nb;
    let mut q = Mat::<f64>::zeros(n, n);
    for c in connections {
        let (_, a, b, k) = connection_parts(c);
        let mut kk = match k {
            Some(k) => range_projector(k)?,
            None => pen,
        };
        // A partly rigid joint's constraints: the projector onto each (scaled) rigid direction
        // is added, so the null space is that of the spring less the constrained motions.
        for g in c.rigid_directions() {
            let gs: [f64; 6] = std::array::from_fn(|i| if i < 3 { g[i] } else { g[i] / l });
            let n2: f64 = gs.iter().map(|v| v * v).sum();
            for i in 0..6 {
                for j in 0..6 {
                    kk[i][j] += gs[i] * gs[j] / n2;
                }
            }
        }
        let sides: Vec<(usize, [[f64; 6]; 6], f64)> = [(a, 1.0), (b, -1.0)]
            .into_iter()
            .filter_map(|(s, sg)| {
                s.map(|s| (s.body, g_of(s.body, points[s.body][s.attachment]), sg))
            })
            .collect();
        for (bi, gi, si) in &sides {
            for (bj, gj, sj) in &sides {
                // si sj Giᵀ k Gj
                for r in 0..6 {
                    for cc in 0..6 {
                        let mut v = 0.0;
                        for p in 0..6 {
                            if gi[p][r] == 0.0 {
                                continue;
                            }
                            for qq in 0..6 {
                                v += gi[p][r] * kk[p][qq] * gj[qq][cc];
                            }
                        }
                        q[(6 * bi + r, 6 * bj + cc)] += si * sj * v;
                    }
                }
            }
        }
    }
    if clearly_definite(&q) {
        return Ok(());
    }
    let evd = q.self_adjoint_eigen(faer::Side::Lower).map_err(|_| SynthesisError::Solve {
        what: "free-motion check",
        source: crate::solve::sparse::SolveError::DenseEigenNoConvergence,
    })?;
    let s = evd.S().column_vector();
    let lmax = (0..n).fold(0.0f64, |m, i| m.max(s[i].abs()));
    let u = evd.U();
    let mut free = vec![false; nb];
    let mut motions = Vec::new();
    for j in 0..n {
        if s[j] > FREE_MOTION_TOLERANCE * lmax && lmax > 0.0 {
            continue;
        }
        let v = u.col(j);
        let part: Vec<f64> =
            (0..nb).map(|b| (0..6).map(|c| v[6 * b + c] * v[6 * b + c]).sum()).collect();
        let pmax = part.iter().fold(0.0f64, |m, &x| m.max(x));
        let mut best = 0;
        for (b, &p) in part.iter().enumerate() {
            if p > 1e-6 * pmax {
                free[b] = true;
            }
            if p > part[best] {
                best = b;
            }
        }
        let t = [v[6 * best], v[6 * best + 1], v[6 * best + 2]];
        let th = [v[6 * best + 3], v[6 * best + 4], v[6 * best + 5]];
        let (nt, nth) = (norm(t), norm(th));
        let name = &bodies[best].name;
        // A null vector with any rotation content (beyond rounding) is a rotation (or screw)
        // about an axis; translations have θ = 0 to rounding.
        if nth > 1e-6 * nt {
            let axis = scale(1.0 / nth, th);
            // θ = th / L; the point of the axis nearest the centre: p = c + θ × t / |θ|²
            let theta = scale(1.0 / l, th);
            let p = add(centres[best], scale(1.0 / (nth / l).powi(2), cross(theta, t)));
            motions.push(format!(
                "`{name}` rotates about [{:.3}, {:.3}, {:.3}] through [{:.4}, {:.4}, {:.4}] m",
                axis[0], axis[1], axis[2], p[0], p[1], p[2]
            ));
        } else {
            let dir = scale(1.0 / nt, t);
            motions.push(format!(
                "`{name}` translates along [{:.3}, {:.3}, {:.3}]",
                dir[0], dir[1], dir[2]
            ));
        }
    }
    if motions.is_empty() {
        return Ok(());
    }
    Err(SynthesisError::FreeBodies {
        bodies: (0..nb).filter(|&b| free[b]).map(|b| bodies[b].name.clone()).collect(),
        motions,
    })
}

/// Margin of the free-motion check's fast path ([`clearly_definite`]) over
/// [`FREE_MOTION_TOLERANCE`].
const DEFINITE_MARGIN: f64 = 100.0;

/// Whether the rigid-motion energy `Q` (symmetric, positive semi-definite) certainly has no
/// eigenvalue below [`FREE_MOTION_TOLERANCE`] × its largest, by one Cholesky factorisation of
/// `Q − τ I` instead of an eigendecomposition (the check of every pose; the eigenvectors are
/// needed only to name free motions). `τ` = [`DEFINITE_MARGIN`] × the tolerance × `‖Q‖∞`
/// (`‖Q‖∞ ≥ λ_max`): if the factorisation succeeds, `λ_min(Q) ≥ τ` up to its backward error
/// (`O(n ε ‖Q‖)`, `n = 6 × bodies`: 1e-14 `‖Q‖` for a hundred bodies, a hundredth of the
/// margin), hence above the tolerance × `λ_max`; if it fails the eigendecomposition decides.
fn clearly_definite(q: &Mat<f64>) -> bool {
    let n = q.nrows();
    let norm = (0..n).map(|i| (0..n).map(|j| q[(i, j)].abs()).sum::<f64>()).fold(0.0, f64::max);
    if !(norm > 0.0 && norm.is_finite()) {
        return false;
    }
    let tau = DEFINITE_MARGIN * FREE_MOTION_TOLERANCE * norm;
    let shifted = Mat::<f64>::from_fn(n, n, |i, j| q[(i, j)] - if i == j { tau } else { 0.0 });
    shifted.llt(faer::Side::Lower).is_ok()
}
