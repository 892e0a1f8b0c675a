//! The reduced machine at a pose ([`MachineModel::evaluate`]): joint stiffnesses, blocks of the
//! sliding bodies, assembly (Eq. 10–11, 15–20), tool-point compliance and the lowest modes.

use std::sync::Arc;
use std::time::Instant;

use faer::Mat;

use crate::analysis::budget::Scales;
use crate::joint::Joint;
use crate::kinematics::Pose;
use crate::reduce::junction::unit_axis;
use crate::reduce::sliding::SlidingCondensation;
use crate::reduce::JunctionKind;
use crate::synthesis::budget::{scaled_block, PointMassTerm};
use crate::synthesis::machine::{
    assemble, modes_warm, tool_compliance_with, BlockMatrix, BodyBlock, Connection, Expansion,
    MachineFactor, ModeParams, WarmStart,
};
use crate::synthesis::reduced::{rigid_at, rigid_mass_matrix};

use super::*;

/// The modes asked of [`MachineModel::solve`]: their tolerance, their count and the mode
/// solver's start (a map's [`WarmStart`], or none: a cold start).
pub(super) struct ModeRequest<'a> {
    pub tolerance: f64,
    pub count: usize,
    pub warm: Option<&'a mut WarmStart>,
    /// A Sturm-check shift known in advance (sparse machines: the full reference; see
    /// [`crate::solve::lanczos::EigenParams::early_sturm_shift`]).
    pub early_sturm_shift: Option<f64>,
}

impl MachineModel {
    /// The reduced machine at `poses` (module docs). `shapes`: whether to build the expansions
    /// of the sliding bodies' blocks (needed only to expand mode shapes to the meshes).
    pub fn evaluate(&self, poses: &[Pose], shapes: Shapes) -> Result<PoseResult, MachineError> {
        self.evaluate_modes(poses, shapes, self.params.modes)
    }

    /// [`Self::evaluate`] with the `modes` lowest modes instead of `params.modes` (for callers
    /// sharing one loaded machine between evaluations of different mode counts).
    pub fn evaluate_modes(
        &self,
        poses: &[Pose],
        shapes: Shapes,
        modes: usize,
    ) -> Result<PoseResult, MachineError> {
        Ok(self.evaluate_with(poses, None, shapes, modes, None)?.0)
    }

    /// [`Self::evaluate_modes`] for one pose of a map walked in order: the mode solver starts
    /// from `warm` (the previous pose's subspace, [`WarmStart`]; empty: a cold start) and
    /// leaves this pose's in it. The stopping tests are those of a cold start (every pair's
    /// true residual), so the results agree with [`Self::evaluate_modes`]'s to the mode
    /// tolerance (the compliance is the same computation); only the work differs.
    pub fn evaluate_warm(
        &self,
        poses: &[Pose],
        shapes: Shapes,
        modes: usize,
        warm: &mut WarmStart,
    ) -> Result<PoseResult, MachineError> {
        let r = self.evaluate_with(poses, None, shapes, modes, Some(&mut *warm));
        if r.is_err() {
            warm.clear();
        }
        Ok(r?.0)
    }

    /// [`MachineModel::evaluate`] with scale factors of the parts' stiffness and mass, the
    /// point masses and the joint elements' compliances (a design study): no new reduction
    /// (a Craig–Bampton or ICMS basis is unchanged when a part's `K` or `M` is scaled, so the
    /// reduced blocks scale exactly; [`crate::synthesis::budget`]).
    pub fn evaluate_scaled(
        &self,
        poses: &[Pose],
        scales: &Scales,
        shapes: Shapes,
    ) -> Result<PoseResult, MachineError> {
        self.evaluate_scaled_modes(poses, scales, shapes, self.params.modes)
    }

    /// [`Self::evaluate_scaled`] with the `modes` lowest modes instead of `params.modes`.
    pub fn evaluate_scaled_modes(
        &self,
        poses: &[Pose],
        scales: &Scales,
        shapes: Shapes,
        modes: usize,
    ) -> Result<PoseResult, MachineError> {
        Ok(self.evaluate_with(poses, Some(scales), shapes, modes, None)?.0)
    }

    /// The reduced machine at `poses` with optional scales and `modes` lowest modes: the
    /// result, the factor of `K` and the posed joints (for [`crate::analysis::budget`]).
    pub(crate) fn evaluate_with(
        &self,
        poses: &[Pose],
        scales: Option<&Scales>,
        shapes: Shapes,
        modes: usize,
        warm: Option<&mut WarmStart>,
    ) -> Result<(PoseResult, MachineFactor, Vec<Joint>), MachineError> {
        let t0 = Instant::now();
        if let Some(s) = scales {
            s.check(self)?;
        }
        self.check_strokes(poses)?;
        if shapes == Shapes::Expand {
            self.prefetch_shapes();
        }
        // A body's own block at this pose (sliding, or scaled); the others share the plan's.
        let mut owned: Vec<Option<BodyBlock>> = Vec::with_capacity(self.plans.len());
        for (b, plan) in self.plans.iter().enumerate() {
            let block = match &plan.sliding {
                None => None,
                Some((s, cond)) => {
                    Some(self.sliding_block(b, *s, cond, poses, shapes == Shapes::Expand).map_err(
                        |e| e.at_body(&self.model, b, Some(plan.attachments[*s].junction)),
                    )?)
                }
            };
            owned.push(match scales {
                Some(s) if !s.is_identity_for(b) => {
                    let base = block.as_ref().or(plan.fixed.as_deref()).expect("a block per body");
                    Some(self.scale_body(b, base, s)?)
                }
                _ => block,
            });
        }
        let joints = self.posed_joints(poses, scales)?;
        let connections = self.connections_of(&joints)?;
        let blocks: Vec<Arc<BodyBlock>> = self
            .plans
            .iter()
            .zip(owned)
            .map(|(p, o)| match o {
                Some(b) => Arc::new(b),
                None => Arc::clone(p.fixed.as_ref().expect("a block per body")),
            })
            .collect();
        let t_blocks = t0.elapsed().as_secs_f64();
        let (r, f) = self.solve_blocks(
            poses,
            blocks,
            &connections,
            t_blocks,
            ModeRequest {
                tolerance: self.params.mode_params.tolerance,
                count: modes,
                warm,
                early_sturm_shift: None,
            },
        )?;
        Ok((r, f, joints))
    }

    /// Body `b`'s block with its scale factors applied.
    pub(super) fn scale_body(
        &self,
        b: usize,
        block: &BodyBlock,
        s: &Scales,
    ) -> Result<BodyBlock, MachineError> {
        let masses: Vec<_> = self
            .point_mass_terms()
            .into_iter()
            .zip(self.mass_index())
            .filter(|(t, _)| t.body == b)
            .map(|(t, (_, mi))| (t.attachment, t.m, s.point_mass[b][mi]))
            .collect();
        Ok(scaled_block(block, s.part_stiffness[b], s.part_mass[b], &masses)?)
    }

    /// `(body, mass index)` of every point mass, in the order of
    /// [`MachineModel::point_mass_terms`].
    pub fn mass_index(&self) -> Vec<(usize, usize)> {
        self.plans
            .iter()
            .enumerate()
            .flat_map(|(b, p)| p.masses.iter().map(move |&(_, mi)| (b, mi)))
            .collect()
    }

    /// Every point mass as it enters its body's block: body, attachment and 6×6 rigid mass
    /// (body frame, about the attachment point), bodies in model order, masses in file order.
    pub fn point_mass_terms(&self) -> Vec<PointMassTerm> {
        let mut out = Vec::new();
        for (b, plan) in self.plans.iter().enumerate() {
            for &(at, mi) in &plan.masses {
                let m = &self.model.bodies[b].masses[mi];
                let p = match plan.attachments[at].place {
                    Place::Fixed(x) => x,
                    Place::Under { .. } => unreachable!("point masses sit on fixed attachments"),
                };
                let m6 = rigid_mass_matrix(m.mass, m.center, &m.inertia, p);
                out.push(PointMassTerm { body: b, attachment: at, m: m6 });
            }
        }
        out
    }

    /// The machine of `owned` at `poses`: assembly, factor, tool compliance and modes. The
    /// result takes the blocks over (shared: the full reference's sparse blocks, hundreds of
    /// megabytes, and the fixed bodies' blocks are moved or shared, not copied).
    pub(super) fn solve_blocks(
        &self,
        poses: &[Pose],
        owned: Vec<Arc<BodyBlock>>,
        connections: &[Connection],
        t_blocks: f64,
        request: ModeRequest<'_>,
    ) -> Result<(PoseResult, MachineFactor), MachineError> {
        let refs: Vec<&BodyBlock> = owned.iter().map(|b| &**b).collect();
        let blocks = &refs[..];
        let ModeRequest { tolerance, count: modes, warm, early_sturm_shift } = request;
        let t0 = Instant::now();
        let machine = assemble(blocks, poses, connections)?;
        let t_assemble = t0.elapsed().as_secs_f64();
        let t0 = Instant::now();
        let factor = if machine.k.is_dense() {
            machine.factor()?
        } else {
            // The full reference: the previous pose's symbolic analysis where the pattern is
            // the same (the same pose again; a machine whose blocks and joint springs keep
            // their patterns).
            let lock = || self.full_symbolic.lock().unwrap_or_else(|e| e.into_inner());
            let previous = lock().clone();
            let f = machine.factor_reusing(previous.as_ref())?;
            *lock() = f.symbolic().cloned();
            f
        };
        let compliance = tool_compliance_with(&machine, &factor, self.tool)?;
        let t_static = t0.elapsed().as_secs_f64();
        // A `--full` request is evaluated on the reduced machine first, and compared with it:
        // the message says which machine limits it and what sets that machine's size.
        crate::analysis::part::check_mode_request(
            modes,
            machine.n_dof,
            Some(self.params.max_memory.unwrap_or_else(reduced_basis_budget)),
            "the reduced machine",
            "its parts' junction nodes and retained modes; a body's `modes` in the model file \
             sets the latter",
        )?;
        let t0 = Instant::now();
        let mut mp = ModeParams {
            count: modes.min(machine.n_dof),
            tolerance,
            ..self.params.mode_params.clone()
        };
        mp.eigen.early_sturm_shift = early_sturm_shift;
        let modes = modes_warm(&machine, Some(&factor), &mp, warm)?;
        let t_modes = t0.elapsed().as_secs_f64();
        let r = PoseResult {
            poses: poses.to_vec(),
            joint_values: self.joint_values(poses)?,
            compliance,
            modes,
            n_dof: machine.n_dof,
            seconds: [t_blocks, t_assemble, t_static, t_modes],
            machine,
            blocks: {
                drop(refs);
                owned
            },
        };
        Ok((r, factor))
    }

    /// The block of body `b` whose attachment `s` slides, at `poses`.
    pub(super) fn sliding_block(
        &self,
        b: usize,
        s: usize,
        cond: &SlidingCondensation,
        poses: &[Pose],
        shapes: bool,
    ) -> Result<BodyBlock, MachineError> {
        let rc = &self.reduced[b];
        let plan = &self.plans[b];
        let name = &self.model.bodies[b].name;
        let point = self.place(b, &plan.attachments[s], poses);
        let g = &rc.junctions[plan.attachments[s].junction];
        let JunctionKind::Sliding { axis, .. } = g.kind else {
            return Err(MachineError::Unsupported(format!(
                "body `{name}`: junction `{}` of a P joint's sliding side is not sliding",
                g.name
            )));
        };
        let axis = unit_axis(&g.name, axis)
            .map_err(|source| MachineError::Sliding { body: name.clone(), source })?;
        let pos = axis[0] * point[0] + axis[1] * point[1] + axis[2] * point[2];
        let patch = cond
            .at(rc, pos, Some(point))
            .map_err(|source| MachineError::Sliding { body: name.clone(), source })?;
        // z = [U; y; η]: U the patch node; the other attachments' DOFs are in y.
        let others = cond.others();
        let mut attachments = Vec::with_capacity(plan.attachments.len());
        let mut points = Vec::with_capacity(plan.attachments.len());
        for (i, p) in plan.attachments.iter().enumerate() {
            if i == s {
                attachments.push([0, 1, 2, 3, 4, 5]);
                points.push(point);
                continue;
            }
            let gj = &rc.junctions[p.junction];
            let x = self.place(b, p, poses);
            let reference = gj.reference.unwrap_or(gj.centroid);
            let d = ((x[0] - reference[0]).powi(2)
                + (x[1] - reference[1]).powi(2)
                + (x[2] - reference[2]).powi(2))
            .sqrt();
            if !matches!(gj.kind, JunctionKind::Condensed { .. }) || d > 1e-9 {
                return Err(MachineError::Unsupported(format!(
                    "body `{name}` slides on `{}`: its other attachments must be condensed \
                     junctions with their virtual node at the attachment point (`{}` is {:?}, \
                     {d:.3e} m away)",
                    g.name, gj.name, gj.kind
                )));
            }
            let mut dofs = [0usize; 6];
            for (k, dof) in dofs.iter_mut().enumerate() {
                let q = gj.boundary_offset + k;
                *dof = 6 + others.iter().position(|&o| o == q).expect("a non-strip coordinate");
            }
            attachments.push(dofs);
            points.push(x);
        }
        // Rigid motions in z: U at `point`, y from the component's, η zero.
        let dim = patch.k.nrows();
        let r_y = cond.rigid_others(rc);
        let mut rigid = Mat::<f64>::zeros(dim, 6);
        for (a, row) in rigid_at(point).iter().enumerate() {
            for (c, &v) in row.iter().enumerate() {
                rigid[(a, c)] = v;
            }
        }
        for r in 0..others.len() {
            for c in 0..6 {
                rigid[(6 + r, c)] = r_y[(r, c)];
            }
        }
        let expand = if shapes {
            let e = self
                .store
                .expansion(self.store_index[b].0, &self.request(b), cond, &patch)
                .map_err(|source| MachineError::Sliding { body: name.clone(), source })?;
            Expansion::Dense(e)
        } else {
            Expansion::Dense(Mat::zeros(0, 0))
        };
        let mut block = BodyBlock {
            name: name.clone(),
            k: BlockMatrix::Dense(patch.k),
            m: BlockMatrix::Dense(patch.m),
            attachments,
            points,
            rigid,
            expand,
        };
        add_masses(&mut block, &plan.masses, &self.model.bodies[b].masses)?;
        Ok(block)
    }
}

/// The mode solver's default memory budget for the reduced machine
/// ([`crate::solve::lanczos::default_basis_budget`]), read once per process: the reduced
/// machine's basis is a few hundred kilobytes, and reading `/proc/meminfo` at every pose was
/// 3 % of a pose.
fn reduced_basis_budget() -> usize {
    static BUDGET: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
    *BUDGET.get_or_init(crate::solve::lanczos::default_basis_budget)
}
