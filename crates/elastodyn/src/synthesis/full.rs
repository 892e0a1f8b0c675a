//! Full (unreduced) FE body blocks for the reference model of a machine (method.md §4, Eq.
//! 15–18, and "Prismatic joints"): a part's sparse `k`, `m` (Eq. 1) in the attachment
//! coordinates of [`super::machine::BodyBlock`].
//!
//! Each attachment ties a surface group (or, for a sliding attachment, the group's facets
//! under the contact patch) to a 6-DOF virtual node at the attachment point by **the same**
//! relation the reduction uses for a [`crate::reduce::JunctionKind::Condensed`] junction:
//! lumped nodal weights (facet area / nodes per facet), least-squares RBE3 (Eq. 17–18 as
//! corrected in method.md §4) with the attachment point as reference, imposed exactly by an
//! invertible change of the body's coordinates `u = T z` in which the virtual node `U_V` is a
//! coordinate, `K = Tᵀ k T`, `M = Tᵀ m T`. The full and the reduced model of a part therefore
//! differ only by the modal truncation: statics through the attachments agree exactly with a
//! Craig–Bampton model whose junctions are condensed at the same points (tests).
//!
//! Two choices of `T` give the same model (statics through the attachments and eigenvalues
//! equal to round-off, tested): [`FullBody::block`] by **patch coordinates** (module
//! `patches`: the surface split into patches of a few nodes, six dependent DOFs per patch, the
//! patches' shares of `U_V` as coordinates; `K` about half as dense as below on the TriMule's
//! parts), and [`FullBody::block_eliminated`] by the single elimination of six pivoted nodal
//! DOFs per attachment of [`crate::reduce::junction`], whose rows of `T` are dense over the
//! surface (a dense block over each attachment's surface DOFs in `K` and `M`).
//!
//! **Block coordinates** of [`FullBody::block`]: the nodal DOFs `3a + c` that are not
//! dependent, ascending, then the patch shares (six each), then the six virtual DOFs `(ε, ξ)`
//! of each attachment in the order given (body frame; m, rad). [`BodyBlock::expand`] is the
//! sparse `T` (`3 n_nodes × n_block`), [`BodyBlock::rigid`] the six rigid motions about the
//! body-frame origin.
//!
//! **Sliding attachments.** The patch centred at `s = â · point` (`â` the normalised axis)
//! is the set of the group's facets whose centroid `c` has `â · c ∈ [s − L/2, s + L/2]`: the
//! rule of [`crate::reduce::ReducedComponent::sliding_patch`] (same function, same arithmetic),
//! so both models select the same nodes and weights. A [`FullBody`] assembles `k`, `m` once;
//! [`FullBody::block`] redoes only the change of coordinates, so a pose with another patch
//! position costs one transformation.

mod patches;

use faer::Mat;

use super::machine::{BlockMatrix, BodyBlock, Expansion};
use crate::constraint::rbe3::{lumped_weights, virtual_node, Rbe3Error, Rbe3Form, VirtualNode};
use crate::fe::assembly::{assemble, AssemblyError, AssemblyParams};
use crate::fe::Material;
use crate::kinematics::Vec3;
use crate::mesh::{Mesh, MeshError, TriKind};
use crate::reduce::junction::{
    condensed_facets, facets_in_range, transform_collected, unit_axis, Collected, Slot,
};
use crate::reduce::{JunctionKind, JunctionSpec, ReduceError};
use crate::SparseMat;
pub use patches::PATCH_NODES;
use patches::{patch_transform, PatchAttachment};

/// A sliding (prismatic-joint) contact patch moving along a surface.
#[derive(Clone, Debug, PartialEq)]
pub struct Sliding {
    /// Sliding direction, body frame (need not be normalised; finite, non-zero).
    pub axis: Vec3,
    /// Length `L` of the patch along the axis (m, finite, > 0).
    pub patch_length: f64,
}

/// One attachment of a full body: where its virtual node is and which surface it follows.
#[derive(Clone, Debug, PartialEq)]
pub struct FullAttachment {
    /// Surface group of the mesh.
    pub group: String,
    /// The virtual node's reference point, body frame (m).
    pub point: Vec3,
    /// For a sliding attachment: the patch, centred at `â · point`; `None`: the whole group.
    pub sliding: Option<Sliding>,
}

/// Errors of [`full_block`] and [`FullBody`].
#[derive(Debug, thiserror::Error)]
pub enum SynthesisFullError {
    /// Mesh-level problem (an unknown group: the message names it and lists the groups).
    #[error(transparent)]
    Mesh(#[from] MeshError),
    /// Assembly failed.
    #[error(transparent)]
    Assembly(#[from] AssemblyError),
    /// No attachment given.
    #[error("body `{body}`: a full body block needs at least one attachment")]
    NoAttachments {
        /// Body name.
        body: String,
    },
    /// A non-finite attachment point.
    #[error("body `{body}`, attachment {index} on `{group}`: point {point:?} is not finite")]
    InvalidPoint {
        /// Body name.
        body: String,
        /// Attachment index.
        index: usize,
        /// Group name.
        group: String,
        /// The point.
        point: Vec3,
    },
    /// Invalid sliding data, or no facet under the patch.
    #[error("body `{body}`, sliding attachment {index} on `{group}`: {reason}")]
    Sliding {
        /// Body name.
        body: String,
        /// Attachment index.
        index: usize,
        /// Group name.
        group: String,
        /// What is wrong.
        reason: String,
    },
    /// The virtual node cannot be built (too few or collinear nodes, degenerate facet, …).
    #[error("body `{body}`, attachment {index} on `{group}`: {source}")]
    Rbe3 {
        /// Body name.
        body: String,
        /// Attachment index.
        index: usize,
        /// Group name.
        group: String,
        /// Cause.
        source: Rbe3Error,
    },
    /// Two attachments share a node (their eliminations would conflict).
    #[error(
        "body `{body}`: attachments {first} (`{first_group}`) and {second} (`{second_group}`) \
         share node {tag} (index {node})"
    )]
    Overlap {
        /// Body name.
        body: String,
        /// Earlier attachment.
        first: usize,
        /// Its group.
        first_group: String,
        /// Later attachment.
        second: usize,
        /// Its group.
        second_group: String,
        /// Node index.
        node: usize,
        /// Node tag.
        tag: u64,
    },
    /// Any other failure of the junction transformation.
    #[error("body `{body}`: {source}")]
    Transform {
        /// Body name.
        body: String,
        /// Cause.
        source: ReduceError,
    },
}

/// A part's assembled FE model, kept to build its [`BodyBlock`] for any set of attachments
/// (e.g. a sliding patch at each pose) without re-assembling.
#[derive(Clone, Debug)]
pub struct FullBody {
    name: String,
    mesh: Mesh,
    k: SparseMat,
    m: SparseMat,
    /// Mass `ρ V` (kg).
    pub mass: f64,
    /// Volume (m³).
    pub volume: f64,
}

impl FullBody {
    /// Assembles `k`, `m` of `mesh` (copied into the body).
    pub fn new(
        mesh: &Mesh,
        material: &Material,
        name: &str,
        params: &AssemblyParams,
    ) -> Result<Self, SynthesisFullError> {
        let asm = assemble(mesh, material, params)?;
        Ok(FullBody {
            name: name.to_string(),
            mesh: mesh.clone(),
            k: asm.k,
            m: asm.m,
            mass: asm.mass,
            volume: asm.volume,
        })
    }

    /// Body name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The mesh.
    pub fn mesh(&self) -> &Mesh {
        &self.mesh
    }

    /// Nodal DOFs `3 n_nodes`.
    pub fn n_full(&self) -> usize {
        3 * self.mesh.n_nodes()
    }

    /// The facet nodes of attachment `index` ([`FullBody::attachment_facets`]) and its group's
    /// kind, claimed in `owner` (node → attachment): a node beyond the mesh is an RBE3 error
    /// (checked before `owner` is indexed), a node another attachment claimed an overlap.
    fn claim_facets(
        &self,
        index: usize,
        attachments: &[FullAttachment],
        owner: &mut [Option<usize>],
    ) -> Result<(Vec<usize>, TriKind), SynthesisFullError> {
        let a = &attachments[index];
        let facets = self.attachment_facets(index, a)?;
        let kind = self.mesh.group(&a.group)?.kind;
        if let Some(&node) = facets.iter().find(|&&i| i >= self.mesh.n_nodes()) {
            return Err(SynthesisFullError::Rbe3 {
                body: self.name.clone(),
                index,
                group: a.group.clone(),
                source: Rbe3Error::NodeOutOfRange { node, len: self.mesh.n_nodes() },
            });
        }
        for &node in &facets {
            match owner[node] {
                Some(prev) if prev != index => {
                    return Err(SynthesisFullError::Overlap {
                        body: self.name.clone(),
                        first: prev,
                        first_group: attachments[prev].group.clone(),
                        second: index,
                        second_group: a.group.clone(),
                        node,
                        tag: self.mesh.node_tags.get(node).copied().unwrap_or(node as u64 + 1),
                    })
                }
                _ => owner[node] = Some(index),
            }
        }
        Ok((facets, kind))
    }

    /// The facets (mesh node indices, flattened, the group's facet kind) that attachment
    /// `index` = `a` ties to its virtual node: the whole group, or the facets under the patch.
    pub fn attachment_facets(
        &self,
        index: usize,
        a: &FullAttachment,
    ) -> Result<Vec<usize>, SynthesisFullError> {
        let g = self.mesh.group(&a.group)?;
        if !a.point.iter().all(|x| x.is_finite()) {
            return Err(SynthesisFullError::InvalidPoint {
                body: self.name.clone(),
                index,
                group: a.group.clone(),
                point: a.point,
            });
        }
        let Some(sl) = &a.sliding else { return Ok(g.facets.clone()) };
        let bad = |reason: String| SynthesisFullError::Sliding {
            body: self.name.clone(),
            index,
            group: a.group.clone(),
            reason,
        };
        let axis = unit_axis(&a.group, sl.axis).map_err(|e| bad(e.to_string()))?;
        if !(sl.patch_length.is_finite() && sl.patch_length > 0.0) {
            return Err(bad(format!("patch_length {} must be finite and > 0", sl.patch_length)));
        }
        if let Some(&node) = g.facets.iter().find(|&&i| i >= self.mesh.n_nodes()) {
            return Err(SynthesisFullError::Rbe3 {
                body: self.name.clone(),
                index,
                group: a.group.clone(),
                source: Rbe3Error::NodeOutOfRange { node, len: self.mesh.n_nodes() },
            });
        }
        let s = axis[0] * a.point[0] + axis[1] * a.point[1] + axis[2] * a.point[2];
        let half = 0.5 * sl.patch_length;
        let nn = g.kind.nodes();
        let facets =
            facets_in_range(&g.facets, nn, |q| self.mesh.nodes[q], axis, s - half, s + half);
        if facets.is_empty() {
            return Err(bad(format!("no facet under the patch at s = {s} m")));
        }
        Ok(facets)
    }

    /// The body block for `attachments` (see the module docs for the coordinates): each
    /// attachment's virtual node made a coordinate by the sparse patch coordinates of
    /// [`patches`](self) (the same model as [`FullBody::block_eliminated`], with `K`, `M` of
    /// about the TET10 sparsity).
    pub fn block(&self, attachments: &[FullAttachment]) -> Result<BodyBlock, SynthesisFullError> {
        let body = || self.name.clone();
        if attachments.is_empty() {
            return Err(SynthesisFullError::NoAttachments { body: body() });
        }
        let mut nodes_of: Vec<(VirtualNode, Vec<Vec3>)> = Vec::with_capacity(attachments.len());
        let mut owner: Vec<Option<usize>> = vec![None; self.mesh.n_nodes()];
        for (index, a) in attachments.iter().enumerate() {
            let (facets, kind) = self.claim_facets(index, attachments, &mut owner)?;
            let rbe3 = |source| SynthesisFullError::Rbe3 {
                body: body(),
                index,
                group: a.group.clone(),
                source,
            };
            if facets.is_empty() {
                return Err(rbe3(Rbe3Error::EmptyGroup { group: a.group.clone() }));
            }
            let (nodes, weights) =
                lumped_weights(kind, &facets, |q| self.mesh.nodes[q], &a.group).map_err(rbe3)?;
            let points: Vec<Vec3> = nodes.iter().map(|&q| self.mesh.nodes[q]).collect();
            let vn = virtual_node(&points, &weights, nodes, Some(a.point), Rbe3Form::LeastSquares)
                .map_err(rbe3)?;
            nodes_of.push((vn, points));
        }
        let pa: Vec<PatchAttachment<'_>> = nodes_of
            .iter()
            .map(|(vn, points)| PatchAttachment { vn, points: points.clone() })
            .collect();
        let tr = patch_transform(self.mesh.n_nodes(), &self.k, &self.m, &pa);
        let n = tr.k.nrows();
        let att: Vec<[usize; 6]> = (0..attachments.len())
            .map(|a| std::array::from_fn(|d| tr.virtual_offset + 6 * a + d))
            .collect();
        // Rigid motions about the origin: node a, direction c: e_c + θ × x_a.
        let mut rigid = Mat::<f64>::zeros(n, 6);
        for (j, &f) in tr.kept.iter().enumerate() {
            rigid_row(&mut rigid, j, f % 3, self.mesh.nodes[f / 3]);
        }
        // A patch coordinate s_p = R_p u_{P_p} of the rigid field.
        for (ai, patch, first, r_p) in &tr.shares {
            let points = &nodes_of[*ai].1;
            for r in 0..6 {
                for i in 0..6 {
                    let mut s = 0.0;
                    for (l, &q) in patch.iter().enumerate() {
                        let u = rigid_field(r, points[q]);
                        for (c, uc) in u.into_iter().enumerate() {
                            s += r_p[(i, 3 * l + c)] * uc;
                        }
                    }
                    rigid[(first + i, r)] = s;
                }
            }
        }
        Ok(self.finish_block(attachments, att, rigid, tr.k, tr.m, tr.t))
    }

    /// The body block for `attachments` by the single elimination of
    /// [`crate::reduce::junction`] (six dependent DOFs per attachment; a dense block over each
    /// attachment's surface DOFs): the same model as [`FullBody::block`], kept as its reference.
    /// Coordinates: the nodal DOFs that are not dependent, ascending, then the six virtual DOFs
    /// of each attachment.
    pub fn block_eliminated(
        &self,
        attachments: &[FullAttachment],
    ) -> Result<BodyBlock, SynthesisFullError> {
        let body = || self.name.clone();
        if attachments.is_empty() {
            return Err(SynthesisFullError::NoAttachments { body: body() });
        }
        let mut collected: Vec<Collected> = Vec::with_capacity(attachments.len());
        let mut owner: Vec<Option<usize>> = vec![None; self.mesh.n_nodes()];
        for (index, a) in attachments.iter().enumerate() {
            let (facets, kind) = self.claim_facets(index, attachments, &mut owner)?;
            let c =
                condensed_facets(&self.mesh, &a.group, kind, facets, a.point).map_err(
                    |e| match e {
                        ReduceError::Rbe3 { source, .. } => SynthesisFullError::Rbe3 {
                            body: body(),
                            index,
                            group: a.group.clone(),
                            source,
                        },
                        other => SynthesisFullError::Transform { body: body(), source: other },
                    },
                )?;
            collected.push(c);
        }
        let specs: Vec<JunctionSpec> = attachments
            .iter()
            .map(|a| JunctionSpec {
                name: a.group.clone(),
                kind: JunctionKind::Condensed { reference: Some(a.point) },
            })
            .collect();
        let tr =
            transform_collected(&self.mesh, &self.k, &self.m, &specs, collected).map_err(|e| {
                match e {
                    ReduceError::Rbe3 { junction, source } => {
                        let index =
                            attachments.iter().position(|a| a.group == junction).unwrap_or(0);
                        SynthesisFullError::Rbe3 { body: body(), index, group: junction, source }
                    }
                    other => SynthesisFullError::Transform { body: body(), source: other },
                }
            })?;
        let n = tr.n_interior + tr.n_boundary;
        let att: Vec<[usize; 6]> = tr
            .geometry
            .iter()
            .map(|g| std::array::from_fn(|d| tr.n_interior + g.boundary_offset + d))
            .collect();
        // Rigid motions about the origin: node a, direction c: e_c + θ × x_a.
        let mut rigid = Mat::<f64>::zeros(n, 6);
        for (f, slot) in tr.slots.iter().enumerate() {
            if let Slot::Kept(j) = *slot {
                let (a, c) = (f / 3, f % 3);
                rigid_row(&mut rigid, j, c, self.mesh.nodes[a]);
            }
        }
        let expand = expansion(&tr.slots, &tr.blocks, n);
        Ok(self.finish_block(attachments, att, rigid, tr.k, tr.m, expand))
    }

    /// The body block of `attachments` with virtual DOFs `att`, stiffness `k`, mass `m` and
    /// expansion `expand` to the nodal DOFs: the virtual DOFs' rows of `rigid` (rigid motions
    /// about the origin, the other rows filled by the caller) are set here, each virtual node
    /// moving with its point.
    fn finish_block(
        &self,
        attachments: &[FullAttachment],
        att: Vec<[usize; 6]>,
        mut rigid: Mat<f64>,
        k: SparseMat,
        m: SparseMat,
        expand: SparseMat,
    ) -> BodyBlock {
        for (dofs, a) in att.iter().zip(attachments) {
            for c in 0..3 {
                rigid_row(&mut rigid, dofs[c], c, a.point);
                rigid[(dofs[3 + c], 3 + c)] = 1.0;
            }
        }
        BodyBlock {
            name: self.name.clone(),
            k: BlockMatrix::Sparse(k),
            m: BlockMatrix::Sparse(m),
            attachments: att,
            points: attachments.iter().map(|a| a.point).collect(),
            rigid,
            expand: Expansion::Sparse(expand),
        }
    }
}

/// Rigid motion `r` (translations x, y, z, rotations about x, y, z through the origin) at `x`.
fn rigid_field(r: usize, x: Vec3) -> [f64; 3] {
    match r {
        0 => [1.0, 0.0, 0.0],
        1 => [0.0, 1.0, 0.0],
        2 => [0.0, 0.0, 1.0],
        3 => [0.0, -x[2], x[1]],
        4 => [x[2], 0.0, -x[0]],
        _ => [-x[1], x[0], 0.0],
    }
}

/// Row `j` of the rigid motions for a translation component `c` at point `x`:
/// `e_c` and `(θ × x)_c`.
fn rigid_row(r: &mut Mat<f64>, j: usize, c: usize, x: Vec3) {
    r[(j, c)] = 1.0;
    let rot = match c {
        0 => [0.0, x[2], -x[1]],
        1 => [-x[2], 0.0, x[0]],
        _ => [x[1], -x[0], 0.0],
    };
    for (k, v) in rot.into_iter().enumerate() {
        r[(j, 3 + k)] = v;
    }
}

/// The sparse `T` (`n_full × n`) of the junction transformation.
fn expansion(
    slots: &[Slot],
    blocks: &[crate::reduce::junction::DependentBlock],
    n: usize,
) -> SparseMat {
    let mut cols: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n];
    for (f, slot) in slots.iter().enumerate() {
        match *slot {
            Slot::Kept(j) => cols[j].push((f, 1.0)),
            Slot::Dependent { block, row } => {
                let b = &blocks[block];
                for (s, &j) in b.support.iter().enumerate() {
                    cols[j].push((f, b.t[(row, s)]));
                }
            }
        }
    }
    let mut ptr = Vec::with_capacity(n + 1);
    ptr.push(0usize);
    let mut rows = Vec::new();
    let mut vals = Vec::new();
    for col in &mut cols {
        col.sort_unstable_by_key(|e| e.0);
        for &(r, v) in col.iter() {
            rows.push(r);
            vals.push(v);
        }
        ptr.push(rows.len());
    }
    let sym = faer::sparse::SymbolicSparseColMat::new_checked(slots.len(), n, ptr, None, rows);
    SparseMat::new(sym, vals)
}

/// Assembles the part and builds its block for `attachments` in one call (see [`FullBody`] to
/// build blocks for several attachment sets from one assembly).
pub fn full_block(
    mesh: &Mesh,
    material: &Material,
    name: &str,
    attachments: &[FullAttachment],
    params: &AssemblyParams,
) -> Result<BodyBlock, SynthesisFullError> {
    FullBody::new(mesh, material, name, params)?.block(attachments)
}

#[cfg(test)]
mod tests {
    //! References: rigid-body mass properties of a box (`m = ρ l_x l_y l_z`,
    //! `J_c = m/12 diag(l_y² + l_z², …)`, parallel-axis theorem); Saint-Venant's pure-bending
    //! solution and Timoshenko's cantilever (Timoshenko & Goodier, *Theory of Elasticity*,
    //! 3rd ed., 1970, §102; shear coefficient of a rectangle `κ = 10(1+ν)/(12+11ν)`, Cowper,
    //! *J. Appl. Mech.* 33 (1966) 335–340); exactness of Craig–Bampton statics through its
    //! boundary (Craig & Bampton, *AIAA J.* 6 (1968) 1313–1319).

    #![allow(clippy::needless_range_loop)]

    use faer::Mat;

    use super::*;
    use crate::mesh::primitive::{box_mesh, BoxParams};
    use crate::mesh::{SurfaceGroup, TetKind, TriKind};
    use crate::reduce::{reduce, ReduceParams};
    use crate::solve::dense::solve_spd;
    use crate::solve::sparse::Cholesky;

    fn beam(n: [usize; 3], size: [f64; 3]) -> Mesh {
        box_mesh(&BoxParams { size, origin: [0.0; 3], divisions: n, kind: TetKind::Tet10 })
            .expect("valid box")
    }

    fn att(group: &str, point: Vec3) -> FullAttachment {
        FullAttachment { group: group.into(), point, sliding: None }
    }

    fn sparse(b: &BlockMatrix) -> &SparseMat {
        match b {
            BlockMatrix::Sparse(s) => s,
            BlockMatrix::Dense(_) => panic!("full blocks are sparse"),
        }
    }

    /// `y = A x` for a sparse `A` and dense `x` (n × k).
    fn mul(a: &SparseMat, x: &Mat<f64>) -> Mat<f64> {
        let (sym, v) = a.parts();
        let mut y = Mat::<f64>::zeros(a.nrows(), x.ncols());
        for j in 0..a.ncols() {
            for p in sym.col_ptr()[j]..sym.col_ptr()[j + 1] {
                let i = sym.row_idx()[p];
                for c in 0..x.ncols() {
                    y[(i, c)] += v[p] * x[(j, c)];
                }
            }
        }
        y
    }

    /// Static solve of the block with the DOFs `fixed` held at zero and loads `f` (index,
    /// value): the local solve (the machine assembly is elsewhere).
    fn solve_fixed(a: &SparseMat, fixed: &[usize], f: &[(usize, f64)]) -> Vec<f64> {
        let n = a.nrows();
        let free: Vec<usize> = (0..n).filter(|i| !fixed.contains(i)).collect();
        let mut map = vec![None; n];
        for (r, &i) in free.iter().enumerate() {
            map[i] = Some(r);
        }
        let next = free.len();
        let k = restrict(a, fixed);
        let mut rhs = Mat::<f64>::zeros(next, 1);
        for &(i, val) in f {
            rhs[(map[i].unwrap(), 0)] += val;
        }
        let u = Cholesky::factor(k.as_ref(), faer::Par::Seq).unwrap().solve(rhs.as_ref()).unwrap();
        (0..n).map(|i| map[i].map_or(0.0, |r| u[(r, 0)])).collect()
    }

    // ---- errors --------------------------------------------------------------------------

    #[test]
    fn errors() {
        let mut mesh = beam([3, 1, 1], [0.6, 0.2, 0.2]);
        let mat = Material::default();
        let p = AssemblyParams::default();
        let body = FullBody::new(&mesh, &mat, "link", &p).unwrap();
        // unknown group: named in the message
        let e = body.block(&[att("nope", [0.0; 3])]).unwrap_err();
        assert!(matches!(e, SynthesisFullError::Mesh(MeshError::UnknownGroup { .. })), "{e:?}");
        assert!(e.to_string().contains("`nope`"), "{e}");
        // no attachment
        assert!(matches!(body.block(&[]), Err(SynthesisFullError::NoAttachments { .. })));
        // non-finite point
        let e = body.block(&[att("xmin", [f64::NAN, 0.0, 0.0])]).unwrap_err();
        assert!(matches!(e, SynthesisFullError::InvalidPoint { index: 0, .. }), "{e:?}");
        // overlap: xmin and ymin share an edge
        let e = body.block(&[att("xmin", [0.0; 3]), att("ymin", [0.3, 0.0, 0.1])]).unwrap_err();
        assert!(matches!(e, SynthesisFullError::Overlap { first: 0, second: 1, .. }), "{e:?}");
        // sliding: bad axis, bad length, empty patch
        let slide = |axis, patch_length, x| FullAttachment {
            group: "ymax".into(),
            point: [x, 0.2, 0.1],
            sliding: Some(Sliding { axis, patch_length }),
        };
        for a in [slide([0.0; 3], 0.2, 0.3), slide([1.0, 0.0, 0.0], -1.0, 0.3)] {
            let e = body.block(&[att("xmin", [0.0; 3]), a]).unwrap_err();
            assert!(matches!(e, SynthesisFullError::Sliding { index: 1, .. }), "{e:?}");
        }
        let e = body.block(&[att("xmin", [0.0; 3]), slide([1.0, 0.0, 0.0], 0.1, 5.0)]).unwrap_err();
        assert!(matches!(e, SynthesisFullError::Sliding { index: 1, .. }), "{e:?}");
        assert!(e.to_string().contains("ymax"), "{e}");
        // collinear "surface" (a sliver facet along an edge): the group is named
        let edge: Vec<usize> = (0..mesh.n_nodes())
            .filter(|&a| mesh.nodes[a][1] == 0.0 && mesh.nodes[a][2] == 0.0)
            .collect();
        mesh.groups.insert(
            "line".into(),
            SurfaceGroup::new("line", TriKind::Tri3, vec![edge[0], edge[1], edge[2]]),
        );
        let body = FullBody::new(&mesh, &mat, "link", &p).unwrap();
        let e = body.block(&[att("xmax", [0.6, 0.1, 0.1]), att("line", [0.0; 3])]).unwrap_err();
        assert!(matches!(e, SynthesisFullError::Rbe3 { index: 1, .. }), "{e:?}");
        assert!(e.to_string().contains("`line`"), "{e}");
    }

    // ---- invariants ----------------------------------------------------------------------

    /// Rigid motions: `K r = 0` (relative to `‖K‖ ‖r‖`; 1e-10 allows the round-off of
    /// `Tᵀ k T` with `cond` of the entries ~1e3) and `rᵀ M r` = the box's rigid-body mass
    /// matrix about the origin (exact integration of the consistent mass on rigid fields;
    /// 1e-10 relative). One attachment point is off the surface's centroid.
    #[test]
    fn rigid_motions_and_mass_properties() {
        let (lx, ly, lz) = (0.6, 0.2, 0.3);
        let mesh = beam([3, 1, 2], [lx, ly, lz]);
        let mat = Material::default();
        let blk = full_block(
            &mesh,
            &mat,
            "link",
            &[att("xmin", [0.0, 0.1, 0.15]), att("xmax", [0.7, 0.05, 0.2])],
            &AssemblyParams::default(),
        )
        .unwrap();
        let (k, m) = (sparse(&blk.k), sparse(&blk.m));
        assert_eq!(blk.rigid.nrows(), k.nrows());
        assert_eq!(blk.attachments.len(), 2);
        let kr = mul(k, &blk.rigid);
        let k_norm = k.parts().1.iter().fold(0.0f64, |a, &x| a.max(x.abs()));
        let r_norm = blk.rigid.norm_max();
        assert!(kr.norm_max() <= 1e-10 * k_norm * r_norm, "{:e}", kr.norm_max() / k_norm);
        let mr = blk.rigid.transpose() * mul(m, &blk.rigid);
        let mass = mat.density * lx * ly * lz;
        let c = [lx / 2.0, ly / 2.0, lz / 2.0];
        let jc = [
            mass * (ly * ly + lz * lz) / 12.0,
            mass * (lx * lx + lz * lz) / 12.0,
            mass * (lx * lx + ly * ly) / 12.0,
        ];
        let c2 = c[0] * c[0] + c[1] * c[1] + c[2] * c[2];
        let mut reference = Mat::<f64>::zeros(6, 6);
        for i in 0..3 {
            reference[(i, i)] = mass;
            for j in 0..3 {
                let d = if i == j { 1.0 } else { 0.0 };
                reference[(3 + i, 3 + j)] = d * jc[i] + mass * (d * c2 - c[i] * c[j]);
            }
        }
        // coupling: translation e_i against rotation θ_j: m (e_j × c)_i
        let cx = [[0.0, -c[2], c[1]], [c[2], 0.0, -c[0]], [-c[1], c[0], 0.0]];
        for i in 0..3 {
            for j in 0..3 {
                reference[(i, 3 + j)] = -mass * cx[i][j];
                reference[(3 + j, i)] = -mass * cx[i][j];
            }
        }
        let scale = mass * (lx * lx);
        let err = (&mr - &reference).norm_max();
        assert!(err <= 1e-10 * scale, "{err:e}\n{mr:?}\n{reference:?}");
        // expansion: T r is the rigid field at every node
        if let Expansion::Sparse(t) = &blk.expand {
            let u = mul(t, &blk.rigid);
            for (a, x) in mesh.nodes.iter().enumerate() {
                // rotation about z: (−y, x, 0)
                assert!((u[(3 * a, 5)] + x[1]).abs() < 1e-12);
                assert!((u[(3 * a + 1, 5)] - x[0]).abs() < 1e-12);
                assert!((u[(3 * a + 2, 2)] - 1.0).abs() < 1e-12);
            }
        } else {
            panic!("sparse expansion expected");
        }
    }

    /// A point mass on a full (sparse) block is added in place: the pattern is unchanged, the
    /// stored values change only in the attachment's 6×6 block, and the rigid-body mass
    /// matrix grows by the point mass's about the origin (mass `m`, inertia about the origin
    /// `I_c + m(|c|² 1 − c cᵀ)`, the parallel-axis theorem) to 1e-9 of the mass scale
    /// (round-off of `rᵀ M r` over the block's entries).
    #[test]
    fn point_mass_on_a_full_block() {
        let mesh = beam([3, 1, 2], [0.6, 0.2, 0.3]);
        let mat = Material::default();
        let mut blk = full_block(
            &mesh,
            &mat,
            "link",
            &[att("xmin", [0.0, 0.1, 0.15]), att("xmax", [0.6, 0.1, 0.15])],
            &AssemblyParams::default(),
        )
        .unwrap();
        let before = sparse(&blk.m).clone();
        let rigid_before = blk.rigid.transpose() * mul(&before, &blk.rigid);
        let (mass, c) = (3.0, [0.5, 0.12, 0.2]);
        let ic = [[0.1, 0.0, 0.0], [0.0, 0.2, 0.0], [0.0, 0.0, 0.3]];
        crate::synthesis::reduced::add_point_mass(&mut blk, 1, mass, c, ic).unwrap();
        let after = sparse(&blk.m);
        assert_eq!(after.symbolic().col_ptr(), before.symbolic().col_ptr());
        assert_eq!(after.symbolic().row_idx(), before.symbolic().row_idx());
        let dofs = blk.attachments[1];
        for j in 0..after.ncols() {
            let rows = after.symbolic().row_idx_of_col_raw(j);
            for ((&i, &a), &b) in rows.iter().zip(after.val_of_col(j)).zip(before.val_of_col(j)) {
                if !(dofs.contains(&i) && dofs.contains(&j)) {
                    assert_eq!(a, b, "entry ({i}, {j}) changed");
                }
            }
        }
        let rigid_after = blk.rigid.transpose() * mul(after, &blk.rigid);
        let cc = c[0] * c[0] + c[1] * c[1] + c[2] * c[2];
        let scale = mass * 0.6 * 0.6;
        for i in 0..3 {
            let d = rigid_after[(i, i)] - rigid_before[(i, i)];
            assert!((d - mass).abs() < 1e-9 * scale, "Δm {d}");
            for j in 0..3 {
                let io = ic[i][j] + mass * (if i == j { cc } else { 0.0 } - c[i] * c[j]);
                let d = rigid_after[(3 + i, 3 + j)] - rigid_before[(3 + i, 3 + j)];
                assert!((d - io).abs() < 1e-9 * scale, "ΔI_o[{i}][{j}] = {d} vs {io}");
            }
        }
    }

    /// `A` restricted to the DOFs not in `fixed` (a clamped attachment), sparse.
    fn restrict(a: &SparseMat, fixed: &[usize]) -> SparseMat {
        let free: Vec<usize> = (0..a.nrows()).filter(|i| !fixed.contains(i)).collect();
        crate::solve::sparse::principal_submatrix(a, &free)
    }

    /// The patch coordinates ([`FullBody::block`]) against the single elimination
    /// ([`FullBody::block_eliminated`]): the same model in other coordinates (an invertible
    /// change of the body's coordinates that keeps the virtual nodes), so on a TET10 bar
    /// 0.8 × 0.25 × 0.25 m whose end faces have 121 nodes (9–16 patches each), one end's
    /// virtual node clamped:
    /// - the 6 × 6 compliance at the other end's virtual node (six load cases, one of them a
    ///   general load) agrees to 1e-9 of its largest entry (two direct SPD solves of systems
    ///   with `cond ≈ 1e7`: round-off ~1e-10);
    /// - the nodal displacement fields `T u` agree to 1e-9 of their largest value;
    /// - the eight lowest eigenvalues agree to 1e-9 relative (both computed to relative
    ///   residuals 1e-8: eigenvalue errors ~ residual², far below);
    /// - the rigid motions are in the null space of `K` and give the same rigid-body mass
    ///   matrix (1e-10 relative);
    /// - the new `K` stores fewer entries (the dense surface blocks are gone).
    #[test]
    fn patch_coordinates_match_the_single_elimination() {
        let mesh = beam([4, 5, 5], [0.8, 0.25, 0.25]);
        let mat = Material::default();
        let body = FullBody::new(&mesh, &mat, "bar", &AssemblyParams::default()).unwrap();
        let atts = [att("xmin", [0.0, 0.125, 0.125]), att("xmax", [0.85, 0.1, 0.15])];
        let new = body.block(&atts).unwrap();
        let old = body.block_eliminated(&atts).unwrap();
        let (kn, ko) = (sparse(&new.k), sparse(&old.k));
        let (mn, mo) = (sparse(&new.m), sparse(&old.m));
        assert_eq!(kn.nrows(), ko.nrows());
        eprintln!(
            "nnz per row: raw {:.1}, single elimination {:.1}, patches {:.1}",
            body.k.compute_nnz() as f64 / body.n_full() as f64,
            ko.compute_nnz() as f64 / ko.nrows() as f64,
            kn.compute_nnz() as f64 / kn.nrows() as f64
        );
        assert!(kn.compute_nnz() < ko.compute_nnz());
        assert_eq!(kn.symbolic().row_idx(), mn.symbolic().row_idx());
        // statics: compliance at the second virtual node, the first clamped
        let loads: [[f64; 6]; 7] = std::array::from_fn(|c| {
            if c < 6 {
                std::array::from_fn(|d| if d == c { 1.0 } else { 0.0 })
            } else {
                [300.0, -1000.0, 500.0, 40.0, -25.0, 60.0]
            }
        });
        let (tn, to) = match (&new.expand, &old.expand) {
            (Expansion::Sparse(a), Expansion::Sparse(b)) => (a, b),
            _ => panic!("sparse expansions expected"),
        };
        for load in loads {
            let f = |b: &BodyBlock| -> Vec<(usize, f64)> {
                (0..6).map(|d| (b.attachments[1][d], load[d])).collect()
            };
            let un = solve_fixed(kn, &new.attachments[0], &f(&new));
            let uo = solve_fixed(ko, &old.attachments[0], &f(&old));
            let (an, ao) = (new.attachments[1], old.attachments[1]);
            let scale = (0..6).fold(0.0f64, |a, d| a.max(uo[ao[d]].abs()));
            for d in 0..6 {
                let e = (un[an[d]] - uo[ao[d]]).abs();
                assert!(e <= 1e-9 * scale, "load {load:?}, DOF {d}: {e:e} of {scale:e}");
            }
            let col = |x: &[f64]| Mat::<f64>::from_fn(x.len(), 1, |i, _| x[i]);
            let (xn, xo) = (mul(tn, &col(&un)), mul(to, &col(&uo)));
            let e = (&xn - &xo).norm_max();
            assert!(e <= 1e-9 * xo.norm_max(), "nodal field: {:e}", e / xo.norm_max());
        }
        // the lowest modes, the first attachment clamped
        let params =
            crate::solve::lanczos::EigenParams { count: 8, tolerance: 1e-8, ..Default::default() };
        let eig = |b: &BodyBlock| {
            let (k, m) = (
                restrict(sparse(&b.k), &b.attachments[0]),
                restrict(sparse(&b.m), &b.attachments[0]),
            );
            crate::solve::lanczos::lowest_eigenpairs(k.as_ref(), m.as_ref(), &params)
                .unwrap()
                .values
        };
        let (ln, lo) = (eig(&new), eig(&old));
        for (a, b) in ln.iter().zip(&lo) {
            assert!((a / b - 1.0).abs() <= 1e-9, "eigenvalue {a} vs {b}");
        }
        // rigid motions
        let kr = mul(kn, &new.rigid);
        let k_norm = kn.parts().1.iter().fold(0.0f64, |a, &x| a.max(x.abs()));
        assert!(kr.norm_max() <= 1e-10 * k_norm * new.rigid.norm_max());
        let rn = new.rigid.transpose() * mul(mn, &new.rigid);
        let ro = old.rigid.transpose() * mul(mo, &old.rigid);
        assert!((&rn - &ro).norm_max() <= 1e-10 * ro.norm_max());
    }

    /// The congruence kernel of the patch coordinates (`patches::congruence_pair`) against
    /// faer's general sparse products `Tᵀ (k T)`, `Tᵀ (m T)` (an independent implementation)
    /// on the bar of `patch_coordinates_match_the_single_elimination`: the same structural
    /// pattern, values to 1e-13 of the largest entry (the sums run in another order; each
    /// entry sums a few hundred terms of either sign, so round-off is ~1e-14 of the largest).
    #[test]
    fn congruence_matches_sparse_products() {
        use faer::sparse::linalg::matmul::sparse_sparse_matmul;
        let mesh = beam([4, 5, 5], [0.8, 0.25, 0.25]);
        let body =
            FullBody::new(&mesh, &Material::default(), "bar", &AssemblyParams::default()).unwrap();
        let atts = [att("xmin", [0.0, 0.125, 0.125]), att("xmax", [0.85, 0.1, 0.15])];
        let blk = body.block(&atts).unwrap();
        let Expansion::Sparse(t) = &blk.expand else { panic!("sparse expansion expected") };
        let tt = t.as_ref().transpose().to_col_major().unwrap();
        let par = faer::Par::Seq;
        for (what, a, got) in [("k", &body.k, sparse(&blk.k)), ("m", &body.m, sparse(&blk.m))] {
            let at = sparse_sparse_matmul(a.as_ref(), t.as_ref(), 1.0, par).unwrap();
            let want = sparse_sparse_matmul(tt.as_ref(), at.as_ref(), 1.0, par).unwrap();
            assert_eq!(got.compute_nnz(), want.compute_nnz(), "{what}: stored entries");
            let scale = want.val().iter().fold(0.0f64, |s, v| s.max(v.abs()));
            let mut col = vec![0.0f64; got.nrows()];
            for j in 0..got.ncols() {
                let (wr, wv) = (want.symbolic().row_idx_of_col_raw(j), want.val_of_col(j));
                for (&i, &v) in wr.iter().zip(wv) {
                    col[i] = v;
                }
                let gr = got.symbolic().row_idx_of_col_raw(j);
                assert!(gr.windows(2).all(|w| w[0] < w[1]), "{what}: column {j} not sorted");
                let mut seen = wr.to_vec();
                seen.sort_unstable();
                assert_eq!(gr, &seen[..], "{what}: pattern of column {j}");
                for (&i, &v) in gr.iter().zip(got.val_of_col(j)) {
                    assert!(
                        (v - col[i]).abs() <= 1e-13 * scale,
                        "{what}[{i}, {j}]: {v:e} vs {:e}",
                        col[i]
                    );
                }
                for &i in wr {
                    col[i] = 0.0;
                }
            }
        }
    }

    // ---- statics ---------------------------------------------------------------------------

    /// Cantilever 1.0 × 0.1 × 0.1 m (TET10 10 × 2 × 2), clamped at the virtual node of xmin,
    /// loaded at the virtual node of xmax (both at the face centres):
    /// - against the Craig–Bampton model with the same junctions condensed at the same points:
    ///   statics through the boundary is exact in CB, so the tip responses agree to 1e-8
    ///   relative (two direct SPD solves, cond ~1e7: ~1e-9 round-off);
    /// - against beam theory: tip moment `M_z` gives `θ = M L / EI`, `v = M L² / 2EI`
    ///   (Saint-Venant pure bending, exact in elasticity, its quadratic field is in the TET10
    ///   space; the error is the lumped (not consistent: Tri6 corners get A/6 instead of 0)
    ///   RBE3 traction at both ends, whose self-equilibrated part adds local compliance —
    ///   measured +1.9 % in θ and v alike, i.e. an extra length ~h/5): 3 %; tip force `F_y`
    ///   gives Timoshenko `v = F L³/3EI + F L/κGA`: 3 % (the same end effects, plus the
    ///   averaged clamp lets the root section warp, a fraction of the 0.8 % shear term).
    #[test]
    fn cantilever_statics() {
        let (l, h) = (1.0, 0.1);
        let mesh = beam([10, 2, 2], [l, h, h]);
        let mat = Material::default();
        let (p0, p1) = ([0.0, h / 2.0, h / 2.0], [l, h / 2.0, h / 2.0]);
        let blk = full_block(
            &mesh,
            &mat,
            "beam",
            &[att("xmin", p0), att("xmax", p1)],
            &AssemblyParams::default(),
        )
        .unwrap();
        let red = reduce(
            &mesh,
            &mat,
            &[
                JunctionSpec {
                    name: "xmin".into(),
                    kind: JunctionKind::Condensed { reference: Some(p0) },
                },
                JunctionSpec {
                    name: "xmax".into(),
                    kind: JunctionKind::Condensed { reference: Some(p1) },
                },
            ],
            &ReduceParams { modes: 5, ..ReduceParams::default() },
        )
        .unwrap();
        let k = sparse(&blk.k);
        let (a0, a1) = (blk.attachments[0], blk.attachments[1]);
        let ei = mat.youngs * h.powi(4) / 12.0;
        let g = mat.youngs / (2.0 * (1.0 + mat.poisson));
        let kappa = 10.0 * (1.0 + mat.poisson) / (12.0 + 11.0 * mat.poisson);
        let load = [300.0, -1000.0, 500.0, 40.0, -25.0, 60.0];
        // full vs reduced, general load
        let u = solve_fixed(k, &a0, &(0..6).map(|d| (a1[d], load[d])).collect::<Vec<_>>());
        let free: Vec<usize> = (6..red.n_reduced()).collect();
        let kr = Mat::<f64>::from_fn(free.len(), free.len(), |i, j| red.k_r[(free[i], free[j])]);
        let mut rhs = Mat::<f64>::zeros(free.len(), 1);
        for d in 0..6 {
            rhs[(d, 0)] = load[d];
        }
        let ur = solve_spd(kr.as_ref(), rhs.as_ref()).unwrap();
        for (lo, hi) in [(0, 3), (3, 6)] {
            let nf: f64 = (lo..hi).map(|d| u[a1[d]].powi(2)).sum::<f64>().sqrt();
            let ne: f64 = (lo..hi).map(|d| (u[a1[d]] - ur[(d, 0)]).powi(2)).sum::<f64>().sqrt();
            assert!(ne <= 1e-8 * nf, "full vs CB: {:e}", ne / nf);
        }
        // pure bending
        let m = 1000.0;
        let u = solve_fixed(k, &a0, &[(a1[5], m)]);
        let (theta, v) = (u[a1[5]], u[a1[1]]);
        let (theta_ref, v_ref) = (m * l / ei, m * l * l / (2.0 * ei));
        eprintln!(
            "pure bending: θ rel {:.2e}, v rel {:.2e}",
            theta / theta_ref - 1.0,
            v / v_ref - 1.0
        );
        assert!((theta / theta_ref - 1.0).abs() < 3e-2);
        assert!((v / v_ref - 1.0).abs() < 3e-2);
        // tip force
        let f = 1000.0;
        let u = solve_fixed(k, &a0, &[(a1[1], f)]);
        let v_ref = f * l.powi(3) / (3.0 * ei) + f * l / (kappa * g * h * h);
        eprintln!("tip force: v rel {:.2e}", u[a1[1]] / v_ref - 1.0);
        assert!((u[a1[1]] / v_ref - 1.0).abs() < 3e-2);
    }

    // ---- sliding -------------------------------------------------------------------------

    /// Sliding patch on the top face of a cantilever 1.6 × 0.2 × 0.2 m (xmin condensed and
    /// clamped), patch length 0.3 m at s = 0.5 and 1.2 m:
    /// - the facet selection equals the reduced model's (`sliding_patch` with the same
    ///   reference): the same nodes (both call `facets_in_range` on the same coordinates);
    /// - the patch's virtual-node response equals the CB model's with the strip kept (statics
    ///   through boundary DOFs is exact in CB; load `C_Vᵀ f`): 1e-8 relative;
    /// - the vertical compliance grows with the distance from the clamp as Timoshenko's
    ///   cantilever under a point load at `a` (`a³/3EI + a/κGA`) within 15 % — the load is a
    ///   0.3 m patch on the top surface, not a point on the axis, and its virtual node is the
    ///   patch's rigid fit (a local, mesh-level effect that this coarse mesh does not resolve).
    #[test]
    fn sliding_patch_positions() {
        let (l, h) = (1.6, 0.2);
        let mesh = beam([8, 2, 2], [l, h, h]);
        let mat = Material::default();
        let body = FullBody::new(&mesh, &mat, "column", &AssemblyParams::default()).unwrap();
        let p0 = [0.0, h / 2.0, h / 2.0];
        let (axis, patch_length) = ([2.0, 0.0, 0.0], 0.3);
        let red = reduce(
            &mesh,
            &mat,
            &[
                JunctionSpec {
                    name: "xmin".into(),
                    kind: JunctionKind::Condensed { reference: Some(p0) },
                },
                JunctionSpec {
                    name: "ymax".into(),
                    kind: JunctionKind::Sliding { axis, patch_length, stroke: (0.5, 1.2) },
                },
            ],
            &ReduceParams { modes: 4, ..ReduceParams::default() },
        )
        .unwrap();
        let ei = mat.youngs * h.powi(4) / 12.0;
        let g = mat.youngs / (2.0 * (1.0 + mat.poisson));
        let kappa = 10.0 * (1.0 + mat.poisson) / (12.0 + 11.0 * mat.poisson);
        let load = [300.0, -1000.0, 500.0, 40.0, -25.0, 60.0];
        let mut compliance = Vec::new();
        for s in [0.5, 1.2] {
            let point = [s, h, h / 2.0];
            let slide = FullAttachment {
                group: "ymax".into(),
                point,
                sliding: Some(Sliding { axis, patch_length }),
            };
            let blk = body.block(&[att("xmin", p0), slide.clone()]).unwrap();
            // same facets, nodes and weights as the reduced model's patch
            let (vn, index) = red.sliding_patch(1, s, Some(point)).unwrap();
            let facets = body.attachment_facets(1, &slide).unwrap();
            let mut nodes = facets;
            nodes.sort_unstable();
            nodes.dedup();
            assert_eq!(nodes, vn.nodes);
            // full block response at the patch's virtual node
            let k = sparse(&blk.k);
            let (a0, a1) = (blk.attachments[0], blk.attachments[1]);
            let u = solve_fixed(k, &a0, &(0..6).map(|d| (a1[d], load[d])).collect::<Vec<_>>());
            // reduced: xmin virtual node fixed, C_Vᵀ f on the strip DOFs, U_V = C_V u_b
            let forces = vn.distribute(load);
            let free: Vec<usize> = (6..red.n_reduced()).collect();
            let kr =
                Mat::<f64>::from_fn(free.len(), free.len(), |i, j| red.k_r[(free[i], free[j])]);
            let mut rhs = Mat::<f64>::zeros(free.len(), 1);
            for (&i, fq) in index.iter().zip(&forces) {
                for d in 0..3 {
                    rhs[(i + d - 6, 0)] += fq[d];
                }
            }
            let ur = solve_spd(kr.as_ref(), rhs.as_ref()).unwrap();
            let ub: Vec<[f64; 3]> =
                index.iter().map(|&i| std::array::from_fn(|d| ur[(i + d - 6, 0)])).collect();
            let uv = vn.apply(&ub).unwrap();
            for (lo, hi) in [(0, 3), (3, 6)] {
                let nf: f64 = (lo..hi).map(|d| u[a1[d]].powi(2)).sum::<f64>().sqrt();
                let ne: f64 = (lo..hi).map(|d| (u[a1[d]] - uv[d]).powi(2)).sum::<f64>().sqrt();
                assert!(ne <= 1e-8 * nf, "s = {s}: full vs CB {:e}", ne / nf);
            }
            let u = solve_fixed(k, &a0, &[(a1[1], 1.0)]);
            let reference = s.powi(3) / (3.0 * ei) + s / (kappa * g * h * h);
            eprintln!(
                "patch at s = {s}: {} nodes, v/F = {:.4e} m/N, Timoshenko {:.4e} ({:+.1} %)",
                vn.n_nodes(),
                u[a1[1]],
                reference,
                100.0 * (u[a1[1]] / reference - 1.0)
            );
            assert!((u[a1[1]] / reference - 1.0).abs() < 0.15);
            compliance.push(u[a1[1]]);
        }
        assert!(compliance[1] > 5.0 * compliance[0]);
    }
}
