//! The energy budget of a machine model at a pose, and the scale factors of a design study
//! (docs/method.md §5): which part, which joint, which element and which direction of it holds
//! the strain energy of a unit tool-point load and of each mode, and which part or point mass
//! holds each mode's kinetic energy. The computation and its derivation (the shares are the
//! exact log-sensitivities `d ln c_ii / d ln k_e = −s_e`, `d ln λ / d ln k_e = s_e`,
//! `d ln λ / d ln m_e = −t_e`) are in [`crate::synthesis::budget`]; this module drives it from
//! a [`MachineModel`] (reduced, or the full FE reference) and names the items.
//!
//! [`Scales`] multiply, without a new reduction, each part's stiffness and mass, each point
//! mass and each joint element's compliance (per direction of its frame); see
//! [`MachineModel::evaluate_scaled`] and [`MachineModel::budget`].

use std::time::Instant;

use serde_json::json;

use crate::analysis::machine::{MachineError, MachineModel, PoseResult};
use crate::joint::DIRECTIONS;
use crate::kinematics::Pose;
use crate::synthesis::budget::{
    energy_budget, Budget, BudgetInput, KineticShares, Loads, StrainShares,
};
use crate::synthesis::machine::BodyBlock;

/// Scale factors of a model (all 1: the model as written). Indices follow the model file:
/// bodies, their point masses, joints, their elements.
#[derive(Clone, Debug, PartialEq)]
pub struct Scales {
    /// Per body: its stiffness (as a factor on Young's modulus; the reduced `K` scales exactly).
    pub part_stiffness: Vec<f64>,
    /// Per body: its own mass (density), point masses excluded.
    pub part_mass: Vec<f64>,
    /// Per body, per point mass of it: its mass and inertia.
    pub point_mass: Vec<Vec<f64>>,
    /// Per joint, per element, per element-frame direction ([`DIRECTIONS`]): its compliance
    /// ([`crate::joint::JointElement::with_compliance_scales`]; `1/s` is a stiffness factor).
    pub joint_compliance: Vec<Vec<[f64; 6]>>,
}

impl Scales {
    /// All factors 1 for `model`.
    pub fn identity(model: &MachineModel) -> Self {
        let m = &model.model;
        Scales {
            part_stiffness: vec![1.0; m.bodies.len()],
            part_mass: vec![1.0; m.bodies.len()],
            point_mass: m.bodies.iter().map(|b| vec![1.0; b.masses.len()]).collect(),
            joint_compliance: m
                .joints
                .iter()
                .map(|j| vec![[1.0; 6]; j.joint.elements().len()])
                .collect(),
        }
    }

    /// Whether body `b`'s block is unchanged (its stiffness, mass and point masses at 1).
    pub fn is_identity_for(&self, b: usize) -> bool {
        self.part_stiffness[b] == 1.0
            && self.part_mass[b] == 1.0
            && self.point_mass[b].iter().all(|&x| x == 1.0)
    }

    /// Sets the compliance factor of every direction of element `element` of joint `joint`
    /// (names as in the model file).
    pub fn set_element_compliance(
        &mut self,
        model: &MachineModel,
        joint: &str,
        element: &str,
        factor: f64,
    ) -> Result<(), MachineError> {
        let (j, e) = model.element_index(joint, element)?;
        self.joint_compliance[j][e] = [factor; 6];
        Ok(())
    }

    /// Sets the stiffness factor of body `body` (name as in the model file).
    pub fn set_part_stiffness(
        &mut self,
        model: &MachineModel,
        body: &str,
        factor: f64,
    ) -> Result<(), MachineError> {
        let b = model.body_index(body)?;
        self.part_stiffness[b] = factor;
        Ok(())
    }

    /// Checks sizes against the model and that every factor is positive and finite.
    pub fn check(&self, model: &MachineModel) -> Result<(), MachineError> {
        let m = &model.model;
        let bad = |item: String, reason: String| MachineError::Scale { item, reason };
        let nb = m.bodies.len();
        for (what, v) in [("part_stiffness", &self.part_stiffness), ("part_mass", &self.part_mass)]
        {
            if v.len() != nb {
                return Err(bad(what.into(), format!("{} factors for {nb} bodies", v.len())));
            }
        }
        if self.point_mass.len() != nb {
            return Err(bad(
                "point_mass".into(),
                format!("{} lists for {nb} bodies", self.point_mass.len()),
            ));
        }
        let positive = |x: f64| x.is_finite() && x > 0.0;
        for (b, body) in m.bodies.iter().enumerate() {
            for (what, x) in [("stiffness", self.part_stiffness[b]), ("mass", self.part_mass[b])] {
                if !positive(x) {
                    return Err(bad(
                        format!("body `{}`", body.name),
                        format!("{what} factor {x} must be positive and finite"),
                    ));
                }
            }
            if self.point_mass[b].len() != body.masses.len() {
                return Err(bad(
                    format!("body `{}`", body.name),
                    format!(
                        "{} point-mass factors for {} point masses",
                        self.point_mass[b].len(),
                        body.masses.len()
                    ),
                ));
            }
            for (x, pm) in self.point_mass[b].iter().zip(&body.masses) {
                if !positive(*x) {
                    return Err(bad(
                        format!("point mass `{}` of body `{}`", pm.name, body.name),
                        format!("factor {x} must be positive and finite"),
                    ));
                }
            }
        }
        if self.joint_compliance.len() != m.joints.len() {
            return Err(bad(
                "joint_compliance".into(),
                format!("{} lists for {} joints", self.joint_compliance.len(), m.joints.len()),
            ));
        }
        for (j, s) in m.joints.iter().zip(&self.joint_compliance) {
            let elements = j.joint.elements();
            if s.len() != elements.len() {
                return Err(bad(
                    format!("joint `{}`", j.name),
                    format!("{} element factors for {} elements", s.len(), elements.len()),
                ));
            }
            for (e, f) in elements.iter().zip(s) {
                if let Some(d) = e.directions().iter().find(|&&d| !positive(f[d])) {
                    return Err(bad(
                        format!("joint `{}`, element `{}`", j.name, e.name()),
                        format!(
                            "compliance factor {} along {} must be positive and finite",
                            f[*d], DIRECTIONS[*d]
                        ),
                    ));
                }
            }
        }
        Ok(())
    }
}

/// What kind of item a share belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ContributorKind {
    /// A body (part).
    Part,
    /// A joint (the sum over its elements).
    Joint,
    /// A point mass.
    Mass,
}

impl ContributorKind {
    /// `"part"`, `"joint"` or `"mass"`.
    pub fn as_str(self) -> &'static str {
        match self {
            ContributorKind::Part => "part",
            ContributorKind::Joint => "joint",
            ContributorKind::Mass => "mass",
        }
    }
}

/// One direction of one element of a joint.
#[derive(Clone, Debug, PartialEq)]
pub struct ElementShare {
    /// Element name (model file).
    pub name: String,
    /// Direction of the element frame: `tx`, `ty`, `tz`, `rx`, `ry`, `rz` (x = joint axis).
    pub direction: &'static str,
    /// Share.
    pub share: f64,
}

/// A named share, with a joint's breakdown by element and direction.
#[derive(Clone, Debug, PartialEq)]
pub struct Contributor {
    /// Part, joint or point mass.
    pub kind: ContributorKind,
    /// Name (a point mass: `MASS on BODY`).
    pub name: String,
    /// Share (fraction of the total, sums to 1 over all contributors).
    pub share: f64,
    /// For a joint: every constrained direction of every element, largest first.
    pub elements: Vec<ElementShare>,
}

/// A budget at one pose with the evaluation it came from.
pub struct PoseBudget {
    /// The pose's results (compliance, modes, the machine).
    pub result: PoseResult,
    /// The shares.
    pub budget: Budget,
    /// Seconds of the budget itself (after the pose's solution).
    pub seconds: f64,
}

/// A share list as JSON objects `{kind, name, share[, elements]}`.
fn contributors_json(c: &[Contributor]) -> Vec<serde_json::Value> {
    c.iter()
        .map(|c| {
            let mut v = json!({"kind": c.kind.as_str(), "name": c.name, "share": c.share});
            if c.kind == ContributorKind::Joint {
                v["elements"] = c
                    .elements
                    .iter()
                    .map(|e| json!({"name": e.name, "direction": e.direction, "share": e.share}))
                    .collect();
            }
            v
        })
        .collect()
}

fn sorted(mut v: Vec<Contributor>) -> Vec<Contributor> {
    v.sort_by(|a, b| b.share.total_cmp(&a.share));
    v
}

impl MachineModel {
    /// Index of the body named `name`.
    pub fn body_index(&self, name: &str) -> Result<usize, MachineError> {
        let bodies = &self.model.bodies;
        bodies.iter().position(|b| b.name == name).ok_or_else(|| MachineError::Scale {
            item: format!("body `{name}`"),
            reason: format!(
                "no such body; the model has {}",
                bodies.iter().map(|b| format!("`{}`", b.name)).collect::<Vec<_>>().join(", ")
            ),
        })
    }

    /// Indices (joint, element) of element `element` of joint `joint`.
    pub fn element_index(
        &self,
        joint: &str,
        element: &str,
    ) -> Result<(usize, usize), MachineError> {
        let joints = &self.model.joints;
        let j = joints.iter().position(|j| j.name == joint).ok_or_else(|| MachineError::Scale {
            item: format!("joint `{joint}`"),
            reason: format!(
                "no such joint; the model has {}",
                joints.iter().map(|j| format!("`{}`", j.name)).collect::<Vec<_>>().join(", ")
            ),
        })?;
        let elements = joints[j].joint.elements();
        let e = elements.iter().position(|e| e.name() == element).ok_or_else(|| {
            MachineError::Scale {
                item: format!("joint `{joint}`, element `{element}`"),
                reason: format!(
                    "no such element; the joint has {}",
                    elements
                        .iter()
                        .map(|e| format!("`{}`", e.name()))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            }
        })?;
        Ok((j, e))
    }

    /// The energy budget of the reduced model at `poses` (with `scales`, of the scaled model):
    /// the pose's evaluation ([`MachineModel::evaluate_scaled`]) and, on its factor of `K`
    /// and its modes, the shares of [`crate::synthesis::budget::energy_budget`].
    pub fn budget(
        &self,
        poses: &[Pose],
        scales: Option<&Scales>,
        loads: Loads,
    ) -> Result<PoseBudget, MachineError> {
        self.budget_modes(poses, scales, loads, self.params.modes)
    }

    /// [`Self::budget`] of the `modes` lowest modes instead of `params.modes`.
    pub fn budget_modes(
        &self,
        poses: &[Pose],
        scales: Option<&Scales>,
        loads: Loads,
        modes: usize,
    ) -> Result<PoseBudget, MachineError> {
        let (result, factor, joints) =
            self.evaluate_with(poses, scales, crate::analysis::machine::Shapes::Skip, modes, None)?;
        self.budget_of(result, &factor, &joints, loads)
    }

    /// The energy budget of the full FE reference at `poses` (the bodies' shares are the sums
    /// of their elements' strain and kinetic energies).
    pub fn budget_full(&self, poses: &[Pose], loads: Loads) -> Result<PoseBudget, MachineError> {
        self.budget_full_modes(poses, loads, self.params.modes)
    }

    /// [`Self::budget_full`] of the `modes` lowest modes instead of `params.modes`.
    pub fn budget_full_modes(
        &self,
        poses: &[Pose],
        loads: Loads,
        modes: usize,
    ) -> Result<PoseBudget, MachineError> {
        let (result, factor, joints) = self.evaluate_full_with(poses, modes)?;
        self.budget_of(result, &factor, &joints, loads)
    }

    /// The JSON form of a budget (the CLI's `budget --json`, the Python `Machine.budget`):
    /// `{"loads": {"x": {"compliance_m_per_n", "shares", "balance"}, ..., "mx":
    /// {"compliance_rad_per_nm", ...}}, "modes": [{"frequency_hz", "strain", "kinetic"}]}`,
    /// each share list as [`Self::strain_contributors`] / [`Self::kinetic_contributors`] with
    /// `kind`, `name`, `share` and, for a joint, its `elements` (`name`, `direction`, `share`).
    pub fn budget_json(&self, b: &Budget) -> serde_json::Value {
        const LOAD_KEYS: [&str; 6] = ["x", "y", "z", "mx", "my", "mz"];
        let mut loads = serde_json::Map::new();
        for l in &b.loads {
            let unit = if l.load < 3 { "compliance_m_per_n" } else { "compliance_rad_per_nm" };
            let shares = contributors_json(&self.strain_contributors(&l.strain));
            loads.insert(
                LOAD_KEYS[l.load].into(),
                json!({unit: l.compliance, "shares": shares, "balance": l.strain.balance}),
            );
        }
        let modes: Vec<serde_json::Value> = b
            .modes
            .iter()
            .map(|m| {
                json!({
                    "frequency_hz": m.frequency_hz,
                    "strain": contributors_json(&self.strain_contributors(&m.strain)),
                    "kinetic": contributors_json(&self.kinetic_contributors(&m.kinetic)),
                })
            })
            .collect();
        json!({"loads": loads, "modes": modes})
    }

    fn budget_of(
        &self,
        result: PoseResult,
        factor: &crate::synthesis::machine::MachineFactor,
        joints: &[crate::joint::Joint],
        loads: Loads,
    ) -> Result<PoseBudget, MachineError> {
        let t0 = Instant::now();
        let connections = self.connections_of(joints)?;
        let elements: Vec<Vec<_>> = joints
            .iter()
            .zip(&connections)
            .map(|(j, c)| match c {
                crate::synthesis::machine::Connection::Spring { .. }
                | crate::synthesis::machine::Connection::Constrained { .. } => {
                    j.elements().to_vec()
                }
                crate::synthesis::machine::Connection::Rigid { .. } => Vec::new(),
            })
            .collect();
        let masses = self.point_mass_terms();
        let blocks: Vec<&BodyBlock> = result.blocks.iter().map(|b| &**b).collect();
        let input = BudgetInput {
            machine: &result.machine,
            blocks: &blocks,
            connections: &connections,
            elements: &elements,
            masses: &masses,
            tool: self.tool_site(),
        };
        let budget = energy_budget(&input, factor, &result.modes, loads)?;
        let seconds = t0.elapsed().as_secs_f64();
        Ok(PoseBudget { result, budget, seconds })
    }

    /// Named strain shares, largest first: one entry per body and per joint (rigid joints,
    /// holding no energy, included with share 0), each joint with its elements' directions.
    pub fn strain_contributors(&self, s: &StrainShares) -> Vec<Contributor> {
        let mut out = Vec::with_capacity(s.parts.len() + s.joints.len());
        for (b, &share) in self.model.bodies.iter().zip(&s.parts) {
            out.push(Contributor {
                kind: ContributorKind::Part,
                name: b.name.clone(),
                share,
                elements: Vec::new(),
            });
        }
        for (ji, j) in self.model.joints.iter().enumerate() {
            let mut elements = Vec::new();
            for (e, dirs) in j.joint.elements().iter().zip(&s.joints[ji]) {
                for &d in e.directions() {
                    elements.push(ElementShare {
                        name: e.name().to_string(),
                        direction: DIRECTIONS[d],
                        share: dirs[d],
                    });
                }
            }
            elements.sort_by(|a, b| b.share.total_cmp(&a.share));
            out.push(Contributor {
                kind: ContributorKind::Joint,
                name: j.name.clone(),
                share: s.joint(ji),
                elements,
            });
        }
        sorted(out)
    }

    /// Named kinetic shares, largest first: one entry per body and per point mass.
    pub fn kinetic_contributors(&self, k: &KineticShares) -> Vec<Contributor> {
        let mut out = Vec::with_capacity(k.parts.len() + k.masses.len());
        for (b, &share) in self.model.bodies.iter().zip(&k.parts) {
            out.push(Contributor {
                kind: ContributorKind::Part,
                name: b.name.clone(),
                share,
                elements: Vec::new(),
            });
        }
        for ((b, mi), &share) in self.mass_index().into_iter().zip(&k.masses) {
            let body = &self.model.bodies[b];
            out.push(Contributor {
                kind: ContributorKind::Mass,
                name: format!("{} on {}", body.masses[mi].name, body.name),
                share,
                elements: Vec::new(),
            });
        }
        sorted(out)
    }
}
