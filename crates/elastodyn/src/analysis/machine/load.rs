//! [`MachineModel::load`]: meshes read, checked and reduced once (content-addressed cache),
//! and what does not change with the pose prepared (attachments, fixed body blocks, sliding
//! condensations).

use std::path::{Path, PathBuf};
use std::sync::{Arc, OnceLock};
use std::time::Instant;

use crate::kinematics::closed_form::{self};
use crate::kinematics::mechanism::Mechanism;
use crate::mesh::gmsh::read_msh;
use crate::mesh::Mesh;
use crate::model::{BodyGeometry, KinematicsSolver, Model, Side};
use crate::reduce::file::{Provenance, ReducedFileError};
use crate::reduce::junction::shared_nodes;
use crate::reduce::store::{ReducedStore, Request};
use crate::reduce::{ReduceError, ReduceParams};
use crate::synthesis::machine::Site;
use crate::synthesis::reduced::{reduced_block, Attachment};

use super::*;

/// The junction (index into `body`'s junctions) a reduction error names, if one.
pub(super) fn junction_of(e: &ReduceError, body: &crate::model::Body) -> Option<usize> {
    let name = match e {
        ReduceError::Rbe3 { junction, .. } | ReduceError::InvalidSliding { junction, .. } => {
            junction
        }
        ReduceError::Overlap { second, .. } => second,
        _ => return None,
    };
    body.junctions.iter().position(|j| &j.name == name)
}

impl MachineModel {
    /// Reads, reduces (or loads from the cache) and prepares a model file.
    pub fn from_file(path: &Path, params: MachineParams) -> Result<Self, MachineError> {
        let model = Model::from_file(path)?;
        let mut params = params;
        if params.cache_dir.is_none() {
            let dir = path.parent().unwrap_or(Path::new("."));
            params.cache_dir = Some(dir.join(".elastodyn-cache"));
        }
        Self::load(model, params)
    }

    /// Prepares a loaded model (module docs).
    pub fn load(model: Model, params: MachineParams) -> Result<Self, MachineError> {
        let mut params = params;
        if let Some(tol) = params.tolerance.or(model.tol) {
            params.mode_params.tolerance = tol;
            params.full_mode_tolerance = tol;
        }
        let mechanism = Mechanism::new(&model.mechanism_spec())?;
        let closed_form = match &model.kinematics {
            KinematicsSolver::ClosedForm(name) => {
                let registration = closed_form::find(name).ok_or_else(|| {
                    MachineError::Unsupported(format!("no closed-form kinematics named `{name}`"))
                })?;
                let c = (registration.build)(&model.kinematics_params)?;
                let names: Vec<String> = model.bodies.iter().map(|b| b.name.clone()).collect();
                c.check_bodies(&names)?;
                Some(c)
            }
            KinematicsSolver::General => None,
        };
        let cache_dir =
            params.cache_dir.clone().unwrap_or_else(|| PathBuf::from(".elastodyn-cache"));
        let mut warnings = Warnings { list: Vec::new(), sink: params.on_warning.clone() };
        // Reductions by content (identical bodies share one), kept in memory if the
        // directory is unusable.
        let mut store = ReducedStore::new(&cache_dir);
        for w in std::mem::take(&mut store.warnings) {
            warnings.push(w);
        }
        // Meshes first (shared between bodies using the same file), so that the checks for
        // sense are reported before the reductions.
        let mut meshes: Vec<Arc<Mesh>> = Vec::with_capacity(model.bodies.len());
        let mut mesh_seconds = Vec::with_capacity(model.bodies.len());
        let mut seen: Vec<(PathBuf, f64, Arc<Mesh>)> = Vec::new();
        for (bi, body) in model.bodies.iter().enumerate() {
            let t0 = Instant::now();
            let mesh_err = |source| {
                MachineError::Mesh { body: body.name.clone(), source }.at_body(&model, bi, None)
            };
            let mesh = match &body.geometry {
                BodyGeometry::MeshFile { path, scale } => {
                    match seen.iter().find(|(p, s, _)| p == path && s == scale) {
                        Some((_, _, m)) => m.clone(),
                        None => {
                            let m = read_msh(path, *scale).map_err(|source| {
                                MachineError::MeshFile { body: body.name.clone(), source }
                                    .at_body(&model, bi, None)
                            })?;
                            let m = Arc::new(m);
                            seen.push((path.clone(), *scale, m.clone()));
                            m
                        }
                    }
                }
                BodyGeometry::Primitive(p) => Arc::new(p.mesh().map_err(mesh_err)?),
            };
            meshes.push(mesh);
            mesh_seconds.push(t0.elapsed().as_secs_f64());
        }
        for w in plausibility(&model, &meshes) {
            warnings.push(w);
        }
        // Junctions sharing nodes, before any reduction (which would find the first shared
        // node only after assembling the part).
        for (bi, (body, mesh)) in model.bodies.iter().zip(&meshes).enumerate() {
            if let Some(&(a, b, shared, node)) = shared_nodes(mesh, &body.junctions).first() {
                return Err(MachineError::JunctionOverlap(Box::new(JunctionOverlap {
                    body: body.name.clone(),
                    first: body.junctions[a].name.clone(),
                    first_at: model.body_location(bi, Some(a)),
                    second: body.junctions[b].name.clone(),
                    second_at: model.body_location(bi, Some(b)),
                    shared,
                    tag: mesh.node_tags.get(node).copied().unwrap_or(node as u64 + 1),
                })));
            }
        }
        let mut info = Vec::with_capacity(model.bodies.len());
        let mut reduced = Vec::with_capacity(model.bodies.len());
        let mut store_index = Vec::with_capacity(model.bodies.len());
        let rps: Vec<ReduceParams> = model
            .bodies
            .iter()
            .map(|body| ReduceParams {
                modes: body.reduction.modes,
                method: body.reduction.method,
                ..params.reduce.clone()
            })
            .collect();
        let requests: Vec<Request<'_>> = model
            .bodies
            .iter()
            .zip(&meshes)
            .zip(&rps)
            .map(|((body, mesh), rp)| Request {
                body: &body.name,
                mesh,
                material: &model.materials[body.material].material,
                junctions: &body.junctions,
                params: rp,
            })
            .collect();
        // The reductions to compute run concurrently (ReducedStore::get_all).
        let got = store.get_all(&requests);
        for w in std::mem::take(&mut store.warnings) {
            warnings.push(w);
        }
        let got = got.map_err(|(bi, source)| {
            let body = &model.bodies[bi];
            let junction = match &source {
                ReducedFileError::Reduce(e) => junction_of(e, body),
                _ => None,
            };
            MachineError::Reduce { body: body.name.clone(), source }.at_body(&model, bi, junction)
        })?;
        for (bi, ((body, mesh), (rc, index, prov, seconds))) in
            model.bodies.iter().zip(&meshes).zip(got).enumerate()
        {
            store_index.push((index, rps[bi].clone()));
            let cached = matches!(prov, Provenance::Cached);
            info.push(BodyInfo {
                name: body.name.clone(),
                full_dofs: 3 * mesh.n_nodes(),
                reduced_dofs: rc.n_reduced(),
                cached,
                seconds: mesh_seconds[bi] + seconds,
            });
            reduced.push(rc);
        }
        // Attachments: joint sides, the tool, mass junctions.
        let nb = model.bodies.len();
        let mut plans: Vec<Vec<Plan>> = vec![Vec::new(); nb];
        let mut sites = Vec::with_capacity(model.joints.len());
        for j in &model.joints {
            let mut side =
                |body: Option<usize>, junction: Option<usize>, s: Side| -> Option<Site> {
                    let b = body?;
                    let junction = junction?;
                    let place = if j.sliding == Some(s) {
                        let other = match s {
                            Side::A => j.b,
                            Side::B => j.a,
                        };
                        let point = match other {
                            Some(o) => model.bodies[o].home.inverse_point(j.point),
                            None => j.point,
                        };
                        Place::Under { other, point }
                    } else {
                        Place::Fixed(model.bodies[b].home.inverse_point(j.point))
                    };
                    plans[b].push(Plan { junction, place });
                    Some(Site { body: b, attachment: plans[b].len() - 1 })
                };
            let a = side(j.a, j.junction_a, Side::A);
            let b = side(j.b, j.junction_b, Side::B);
            sites.push((a, b));
        }
        let t = &model.tool;
        plans[t.body].push(Plan { junction: t.junction, place: Place::Fixed(t.point) });
        let tool = Site { body: t.body, attachment: plans[t.body].len() - 1 };
        let mut mass_plans = vec![Vec::new(); nb];
        for (b, body) in model.bodies.iter().enumerate() {
            for (mi, m) in body.masses.iter().enumerate() {
                let existing = plans[b]
                    .iter()
                    .position(|p| p.junction == m.junction && matches!(p.place, Place::Fixed(_)));
                let at = match existing {
                    Some(a) => a,
                    None => {
                        let g = &reduced[b].junctions[m.junction];
                        let point = g.reference.unwrap_or(g.centroid);
                        plans[b].push(Plan { junction: m.junction, place: Place::Fixed(point) });
                        plans[b].len() - 1
                    }
                };
                mass_plans[b].push((at, mi));
            }
        }
        // Blocks of the bodies that do not slide; condensations of those that do.
        let mut body_plans = Vec::with_capacity(nb);
        for (b, (attachments, masses)) in plans.into_iter().zip(mass_plans).enumerate() {
            let name = &model.bodies[b].name;
            let sliding: Vec<usize> = (0..attachments.len())
                .filter(|&i| matches!(attachments[i].place, Place::Under { .. }))
                .collect();
            let mut plan = BodyPlan { attachments, masses, fixed: None, sliding: None };
            match sliding.as_slice() {
                [] => {
                    let points: Vec<Attachment> = plan
                        .attachments
                        .iter()
                        .map(|p| match p.place {
                            Place::Fixed(x) => Attachment { junction: p.junction, point: x },
                            Place::Under { .. } => unreachable!("filtered above"),
                        })
                        .collect();
                    let at = |e: MachineError| e.at_body(&model, b, None);
                    // A component cached without its matrices (it has a sliding junction that
                    // no joint slides on here) is recomputed from its mesh.
                    let rc = if reduced[b].has_matrices() {
                        reduced[b].clone()
                    } else {
                        store.full(store_index[b].0, &requests[b]).map_err(|e| {
                            at(MachineError::Unsupported(format!("body `{name}`: {e}")))
                        })?
                    };
                    let mut block = reduced_block(&rc, name, &points).map_err(|e| at(e.into()))?;
                    add_masses(&mut block, &plan.masses, &model.bodies[b].masses).map_err(at)?;
                    plan.fixed = Some(Arc::new(block));
                }
                [s] => {
                    let junction = plan.attachments[*s].junction;
                    // Bodies sharing a reduction share its condensation too.
                    let c = store
                        .condensation(store_index[b].0, junction, params.strip_modes, &requests[b])
                        .map_err(|source| {
                            MachineError::Sliding { body: name.clone(), source }.at_body(
                                &model,
                                b,
                                Some(junction),
                            )
                        })?;
                    plan.sliding = Some((*s, c));
                }
                _ => {
                    return Err(MachineError::Unsupported(format!(
                        "body `{name}` has {} sliding attachments; one is supported",
                        sliding.len()
                    ))
                    .at_body(&model, b, None))
                }
            }
            body_plans.push(plan);
        }
        for w in std::mem::take(&mut store.warnings) {
            warnings.push(w);
        }
        Ok(MachineModel {
            warnings: warnings.list,
            store,
            store_index,
            model,
            mechanism,
            meshes,
            reduced,
            info,
            params,
            plans: body_plans,
            sites,
            tool,
            closed_form,
            full: OnceLock::new(),
            full_blocks: Default::default(),
            full_symbolic: Default::default(),
        })
    }

    /// The directory of the reduced-model cache.
    pub fn cache_dir(&self) -> PathBuf {
        self.params.cache_dir.clone().unwrap_or_else(|| PathBuf::from(".elastodyn-cache"))
    }

    /// Removes the files of the cache directory that this model does not use
    /// ([`crate::reduce::store::clean`]); returns each removed file with its size in bytes.
    pub fn clean_cache(&self) -> std::io::Result<Vec<(PathBuf, u64)>> {
        let dir = self.cache_dir();
        let sizes: Vec<(PathBuf, u64)> = std::fs::read_dir(&dir)
            .map(|rd| {
                rd.flatten().map(|e| (e.path(), e.metadata().map_or(0, |m| m.len()))).collect()
            })
            .unwrap_or_default();
        let removed = crate::reduce::store::clean(&dir, &self.store.files())?;
        Ok(removed
            .into_iter()
            .map(|p| {
                let n = sizes.iter().find(|(q, _)| *q == p).map_or(0, |(_, n)| *n);
                (p, n)
            })
            .collect())
    }

    /// Body `b`'s reduction inputs as given to the store at the load (its entry
    /// `store_index[b].0` was reduced from them).
    pub(super) fn request(&self, b: usize) -> Request<'_> {
        let body = &self.model.bodies[b];
        Request {
            body: &body.name,
            mesh: &self.meshes[b],
            material: &self.model.materials[body.material].material,
            junctions: &body.junctions,
            params: &self.store_index[b].1,
        }
    }

    /// Prepares, in parallel, the mode shapes of the bodies cached for their poses only (each
    /// reduction once): their fast path ([`ReducedStore::recover`]: the factors of `k_ii` and of
    /// the interior + strip block), or their reduction recomputed from the mesh where there is
    /// none. Failures are reported by the calls that need the result.
    pub(super) fn prefetch_shapes(&self) {
        use rayon::prelude::*;
        let mut todo: Vec<usize> = Vec::new();
        for b in 0..self.reduced.len() {
            let index = self.store_index[b].0;
            if !self.reduced[b].has_matrices()
                && !todo.iter().any(|&t| self.store_index[t].0 == index)
            {
                todo.push(b);
            }
        }
        if todo.len() > 1 {
            todo.par_iter().for_each(|&b| {
                let _ = self.store.prepare_shapes(self.store_index[b].0, &self.request(b));
            });
        }
    }

    /// Warnings that arose after the load (a damaged recovery file rebuilt when mode shapes
    /// were asked for), each returned once.
    pub fn take_late_warnings(&self) -> Vec<String> {
        self.store.take_late_warnings()
    }
}
