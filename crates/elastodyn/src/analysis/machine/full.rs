//! The full FE reference at a pose ([`MachineModel::evaluate_full`]): the unreduced parts with the
//! same joints and virtual-node relations, and mode shapes on the meshes.
//!
//! The parts' `k`, `m` are assembled at the first call and kept. A body's block
//! ([`crate::synthesis::full::FullBody::block`], body frame) depends on the pose only through
//! its attachment points: the block of a body without a sliding attachment is kept with the
//! attachments it was built for and reused at the next pose with the same attachments (its
//! rotation is applied at assembly); a sliding body's patch moves with the pose, so its block
//! is rebuilt. The blocks are shared with the [`PoseResult`] (`Arc`), not copied.

use std::sync::Arc;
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
            blocks.push(self.full_block(b, &full[b], attachments)?);
        }
        let joints = self.posed_joints(poses, None)?;
        let connections = self.connections_of(&joints)?;
        let t_blocks = t0.elapsed().as_secs_f64();
        let (r, f) = self.solve_blocks(
            poses,
            blocks,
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

    /// Body `b`'s full block for `attachments` (point masses added): the cached one where the
    /// body has no sliding attachment and the cache holds its block for the same attachments
    /// (the body-frame block of such a body does not change with the pose), else built (and
    /// cached for a body without a sliding attachment).
    fn full_block(
        &self,
        b: usize,
        body: &FullBody,
        attachments: Vec<FullAttachment>,
    ) -> Result<Arc<BodyBlock>, MachineError> {
        let fixed = attachments.iter().all(|a| a.sliding.is_none());
        let lock = || self.full_blocks.lock().unwrap_or_else(|e| e.into_inner());
        if fixed {
            if let Some(Some((atts, block))) = lock().get(b) {
                if *atts == attachments {
                    return Ok(Arc::clone(block));
                }
            }
        }
        let mut block = body.block(&attachments)?;
        add_masses(&mut block, &self.plans[b].masses, &self.model.bodies[b].masses)?;
        let block = Arc::new(block);
        if fixed {
            let mut cache = lock();
            if cache.len() < self.plans.len() {
                cache.resize(self.plans.len(), None);
            }
            cache[b] = Some((attachments, Arc::clone(&block)));
        }
        Ok(block)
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

#[cfg(test)]
mod tests {
    //! Reference: blocks built afresh for the same attachments, and a machine model that
    //! evaluates only the second pose (the cache of pose-independent blocks may save work only).

    use std::path::{Path, PathBuf};

    use super::*;
    use crate::synthesis::machine::{BlockMatrix, Expansion};

    fn examples() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models/examples")
    }

    fn load() -> MachineModel {
        let cache = std::env::temp_dir().join("elastodyn-test-full-block-cache");
        let params = MachineParams { modes: 4, cache_dir: Some(cache), ..Default::default() };
        MachineModel::from_file(&examples().join("two_links.toml"), params).unwrap()
    }

    fn same_sparse(a: &BlockMatrix, b: &BlockMatrix) {
        let (BlockMatrix::Sparse(a), BlockMatrix::Sparse(b)) = (a, b) else {
            panic!("full blocks are sparse")
        };
        assert_eq!(a.symbolic().col_ptr(), b.symbolic().col_ptr());
        assert_eq!(a.symbolic().row_idx(), b.symbolic().row_idx());
        assert_eq!(a.val(), b.val());
    }

    /// two_links (no sliding attachment) at two poses: the second full pose shares the
    /// first's blocks (the same allocation), which equal blocks built afresh for the second
    /// pose's attachments entry for entry (same arithmetic); the first pose evaluated twice
    /// factors its `K` the second time on the symbolic analysis kept from the first (the
    /// second pose's pattern differs: a turned joint spring has other zero entries), with the
    /// same eigenvalues; and the second pose's compliance and
    /// eigenvalues equal those of a fresh machine model evaluating that pose alone (fresh
    /// blocks, fresh analysis) to 1e-12 relative (the same computation; the bound allows the
    /// order of parallel sums).
    #[test]
    fn full_blocks_are_reused_across_poses() {
        let m = load();
        let p1 = m.solve_pose([0.71, 0.0, 0.09], [0.0, 0.0, 1.0], None).unwrap();
        // two_links has no free joint coordinate (one pose per tool point); the second pose
        // turns the whole machine by 0.3 rad about z (the ground joints' springs then act in
        // other directions of the bodies: another machine, still a valid evaluation).
        let (c, s) = (0.3f64.cos(), 0.3f64.sin());
        let turn = Pose::new([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]], [0.0; 3]);
        let p2: Vec<Pose> = p1.iter().map(|p| turn.compose(p)).collect();
        let (r1, f1, _) = m.evaluate_full_with(&p1, 4).unwrap();
        // the first pose again: its K (the same pattern) factored on the symbolic analysis
        // kept from the previous evaluation, with the same results (a fresh analysis of the
        // same pattern gives the same ordering; 1e-12 for the order of parallel sums)
        let (r3, f3, _) = m.evaluate_full_with(&p1, 4).unwrap();
        assert!(f3.symbolic().unwrap().same_analysis(f1.symbolic().unwrap()), "not reused");
        for (a, b) in r3.modes.eigenvalues.iter().zip(&r1.modes.eigenvalues) {
            assert!((a / b - 1.0).abs() <= 1e-12, "eigenvalue {a} vs {b}");
        }
        let r2 = m.evaluate_full(&p2).unwrap();
        let full = m.full.get().unwrap().as_ref().unwrap();
        for (b, (x, y)) in r1.blocks.iter().zip(&r2.blocks).enumerate() {
            assert!(Arc::ptr_eq(x, y), "body {b}: block rebuilt");
            let plan = &m.plans[b];
            let attachments: Vec<FullAttachment> = plan
                .attachments
                .iter()
                .map(|p| FullAttachment {
                    group: m.model.bodies[b].junctions[p.junction].name.clone(),
                    point: m.place(b, p, &p2),
                    sliding: None,
                })
                .collect();
            let mut fresh = full[b].block(&attachments).unwrap();
            add_masses(&mut fresh, &plan.masses, &m.model.bodies[b].masses).unwrap();
            same_sparse(&y.k, &fresh.k);
            same_sparse(&y.m, &fresh.m);
            assert_eq!(y.attachments, fresh.attachments);
            assert_eq!(y.points, fresh.points);
            assert_eq!(y.rigid, fresh.rigid);
            let (Expansion::Sparse(ey), Expansion::Sparse(ef)) = (&y.expand, &fresh.expand) else {
                panic!("sparse expansions expected")
            };
            assert_eq!(ey.val(), ef.val());
        }
        let alone = load().evaluate_full(&p2).unwrap();
        let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
        for i in 0..6 {
            for j in 0..6 {
                let (a, b) = (r2.compliance.c[i][j], alone.compliance.c[i][j]);
                let scale = alone.compliance.c[i][i].abs().max(alone.compliance.c[j][j].abs());
                assert!((a - b).abs() <= 1e-12 * scale, "c[{i}][{j}]: {a:e} vs {b:e}");
            }
        }
        for (a, b) in r2.modes.eigenvalues.iter().zip(&alone.modes.eigenvalues) {
            assert!(rel(*a, *b) <= 1e-12, "eigenvalue {a} vs {b}");
        }
    }
}
