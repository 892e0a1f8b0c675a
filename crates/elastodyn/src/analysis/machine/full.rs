//! The full FE reference at a pose ([`MachineModel::evaluate_full`]): the unreduced parts with the
//! same joints and virtual-node relations, and mode shapes on the meshes.

use std::time::Instant;

use crate::fe::assembly::AssemblyParams;
use crate::joint::Joint;
use crate::kinematics::Pose;
use crate::reduce::JunctionKind;
use crate::synthesis::full::{FullAttachment, FullBody, Sliding};
use crate::synthesis::machine::MachineFactor;

use super::*;

impl MachineModel {
    /// The full FE reference at `poses`: the same machine with unreduced parts (module docs).
    /// The parts' stiffness and mass are assembled at the first call and kept.
    pub fn evaluate_full(&self, poses: &[Pose]) -> Result<PoseResult, MachineError> {
        self.evaluate_full_modes(poses, self.params.modes)
    }

    /// [`Self::evaluate_full`] with the `modes` lowest modes instead of `params.modes`.
    pub fn evaluate_full_modes(
        &self,
        poses: &[Pose],
        modes: usize,
    ) -> Result<PoseResult, MachineError> {
        Ok(self.evaluate_full_with(poses, modes)?.0)
    }

    /// [`MachineModel::evaluate_full`] with the factor of `K` and the posed joints.
    pub(crate) fn evaluate_full_with(
        &self,
        poses: &[Pose],
        modes: usize,
    ) -> Result<(PoseResult, MachineFactor, Vec<Joint>), MachineError> {
        // Refused before the full model is built: its size is about the parts' DOFs.
        let full_dofs: usize = self.info.iter().map(|b| b.full_dofs).sum();
        crate::analysis::part::check_mode_request(
            modes,
            full_dofs,
            self.params.max_memory,
            "the full machine",
            "",
        )?;
        self.check_strokes(poses)?;
        let t0 = Instant::now();
        let early_sturm_shift = self.early_sturm_shift(poses, modes);
        let full = self
            .full
            .get_or_init(|| {
                self.model
                    .bodies
                    .iter()
                    .zip(&self.meshes)
                    .map(|(b, mesh)| {
                        let material = &self.model.materials[b.material].material;
                        FullBody::new(mesh, material, &b.name, &AssemblyParams::default())
                            .map_err(|e| e.to_string())
                    })
                    .collect()
            })
            .as_ref()
            .map_err(|e| MachineError::Unsupported(format!("full model: {e}")))?;
        let mut blocks = Vec::with_capacity(full.len());
        for (b, plan) in self.plans.iter().enumerate() {
            let body = &self.model.bodies[b];
            let attachments: Vec<FullAttachment> = plan
                .attachments
                .iter()
                .map(|p| {
                    let spec = &body.junctions[p.junction];
                    let sliding = match spec.kind {
                        JunctionKind::Sliding { axis, patch_length, .. } => {
                            Some(Sliding { axis, patch_length })
                        }
                        _ => None,
                    };
                    FullAttachment {
                        group: spec.name.clone(),
                        point: self.place(b, p, poses),
                        sliding,
                    }
                })
                .collect();
            let mut block = full[b].block(&attachments)?;
            add_masses(&mut block, &plan.masses, &body.masses)?;
            blocks.push(block);
        }
        let joints = self.posed_joints(poses, None)?;
        let connections = self.connections_of(&joints)?;
        let t_blocks = t0.elapsed().as_secs_f64();
        let (r, f) = self.solve_blocks(
            poses,
            blocks.into_iter().map(std::sync::Arc::new).collect(),
            &connections,
            t_blocks,
            super::evaluate::ModeRequest {
                tolerance: self.params.full_mode_tolerance,
                count: modes,
                warm: None,
                early_sturm_shift,
            },
        )?;
        Ok((r, f, joints))
    }

    /// The full reference's Sturm shift, known before its modes: the reduced machine's
    /// eigenvalues at the same poses are upper bounds of the full machine's (component mode
    /// synthesis is a Rayleigh–Ritz method on the same joints and attachment relations), so
    /// the midpoint of the reduced `λ_n`, `λ_{n+1}` lies above the full `λ_n`; its `LDLᵀ` then
    /// runs beside the full Lanczos iteration (solve::lanczos, "Early Sturm shift", where the
    /// count is checked and the usual check runs if it does not match). `None` where the
    /// reduced machine has fewer than `n + 1` modes or fails (the usual check then).
    fn early_sturm_shift(&self, poses: &[Pose], modes: usize) -> Option<f64> {
        let r = self.evaluate_modes(poses, Shapes::Skip, modes + 1).ok()?;
        let l = &r.modes.eigenvalues;
        if l.len() < modes + 1 || modes == 0 {
            return None;
        }
        let (a, b) = (l[modes - 1], l[modes]);
        (a > 0.0 && b > a).then_some(0.5 * (a + b))
    }

    /// Nodal displacements (global frame, m) of every body for mode `k` of `result`, and the
    /// posed node coordinates, body by body: `(coordinates, displacements)`.
    pub fn mode_shape(
        &self,
        result: &PoseResult,
        k: usize,
        full: bool,
    ) -> Result<Vec<BodyShape>, MachineError> {
        let n = result.machine.n_dof;
        if k >= result.modes.vectors.ncols() {
            return Err(MachineError::Unsupported(format!("mode {k} was not computed")));
        }
        let phi: Vec<f64> = (0..n).map(|i| result.modes.vectors[(i, k)]).collect();
        let mut out = Vec::with_capacity(self.meshes.len());
        for (b, mesh) in self.meshes.iter().enumerate() {
            let x = result.machine.body_coordinates(b, &phi)?;
            let model = result.blocks[b].to_model(&x)?;
            let disp: Vec<[f64; 3]> = if full {
                (0..mesh.n_nodes())
                    .map(|a| [model[3 * a], model[3 * a + 1], model[3 * a + 2]])
                    .collect()
            } else {
                // The recovery matrix, or for a body cached for its poses only one sparse
                // solve on its factor of k_ii (ReducedStore::recover).
                let body = &self.model.bodies[b];
                self.store.recover(self.store_index[b].0, &self.request(b), &model).map_err(
                    |e| MachineError::Unsupported(format!("body `{}`: mode shape: {e}", body.name)),
                )?
            };
            let pose = &result.poses[b];
            let coords = mesh.nodes.iter().map(|&x| pose.apply_point(x)).collect();
            let disp = disp.iter().map(|&u| pose.apply_vector(u)).collect();
            out.push((coords, disp));
        }
        Ok(out)
    }
}
