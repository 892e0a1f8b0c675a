//! A whole machine from its model file, evaluated at any pose (method.md §1 and §5):
//! kinematics → body poses → synthesis of the reduced parts (or of the full parts, the
//! reference) → the tool-point compliance and the lowest modes.
//!
//! [`MachineModel::load`] reads the meshes, reduces every body once (cached in `.npz` files by
//! content, identical bodies sharing one: [`crate::reduce::store`]) and prepares what does not
//! change with the pose:
//! each body's attachments (one per joint side, the tool, and the junctions carrying point
//! masses), the body blocks of bodies without sliding junctions, and the per-pose condensation
//! of sliding strips ([`crate::reduce::sliding`]). [`MachineModel::evaluate`] then does, per
//! pose: joint element frames moved with their bodies and the joint stiffnesses `k_J` (Eq.
//! 12–14, the serial chain), blocks of the sliding bodies at the current patch positions,
//! [`assemble`](crate::synthesis::machine::assemble) (Eq. 10–11, 15–20 by elimination), [`tool_compliance_with`](crate::synthesis::machine::tool_compliance_with) and
//! [`modes_with`](crate::synthesis::machine::modes_with). [`MachineModel::evaluate_full`] does the same with the unreduced parts
//! ([`crate::synthesis::full`]): the same joints, the same virtual-node relations.
//!
//! **Where each joint's spring sits.** At the joint's point: for R, U, S and rigid joints a point
//! fixed in both bodies (the condensed junctions' virtual nodes are there, the model loader puts
//! them there); for a P joint the point is fixed in the guide's body, and the sliding body's
//! contact patch is centred under it (`s = axis · x`, body frame of the sliding body).
//!
//! **Joint element frames** move with the body each element follows
//! ([`crate::model::ModelJoint::follows`]): `R_m = R_b R_b,homeᵀ R_m,home`.

use std::path::PathBuf;
use std::sync::{Arc, OnceLock};

use crate::joint::JointModel;
use crate::kinematics::closed_form::ClosedForm;
use crate::kinematics::mechanism::Mechanism;
use crate::kinematics::{Pose, Vec3};
use crate::mesh::Mesh;
use crate::model::Model;
use crate::reduce::sliding::SlidingCondensation;
use crate::reduce::store::ReducedStore;
use crate::reduce::{ReduceParams, ReducedComponent};
use crate::synthesis::full::FullBody;
use crate::synthesis::machine::{BodyBlock, Machine, ModeParams, Modes, Site, ToolCompliance};
use crate::synthesis::reduced::add_point_mass;

mod error;
mod evaluate;
mod full;
mod load;
mod plausibility;
mod pose;

pub use error::{JunctionOverlap, MachineError};
pub use plausibility::plausibility;

/// Settings of a machine evaluation.
#[derive(Clone, Debug)]
pub struct MachineParams {
    /// Lowest modes computed at each pose (default 10).
    pub modes: usize,
    /// Strip modes kept per sliding junction in its per-pose condensation (default 20;
    /// [`crate::reduce::sliding`]).
    pub strip_modes: usize,
    /// Joint stiffness model (default the serial chain).
    pub joint_model: JointModel,
    /// Directory of the reduced-model cache files (default: `.elastodyn-cache` beside the model
    /// file).
    pub cache_dir: Option<PathBuf>,
    /// Base reduction settings (the body's `modes` and `method` from the model override them).
    pub reduce: ReduceParams,
    /// Mode solver settings (`count` is overwritten by `modes`).
    pub mode_params: ModeParams,
    /// Residual tolerance of the full reference's modes (default 1e-5). The full model's
    /// soft machine modes have `λ_max / λ ≈ 1e9` (part modes near 100 kHz, machine modes near
    /// 5 Hz), so the true relative residual `‖Kφ − λMφ‖ / ‖Kφ‖` of a backward-stable solution
    /// is ~1e-7 at best, and shift-invert Lanczos, which converges in its own (M-norm) measure,
    /// stalls above that on the TriMule (measured 7.6e-6 for its first mode, with its own
    /// residual at 1e-8). A residual r perturbs the eigenvalue by O(r²) relative (the
    /// Rayleigh quotient of a symmetric pencil), far below the reported digits.
    pub full_mode_tolerance: f64,
    /// Relative residual tolerance of the machine's modes, reduced and full (e.g. from the
    /// command line); overrides the model file's `tol`; `None`: the model file's, else the
    /// defaults above.
    pub tolerance: Option<f64>,
    /// Receives each load warning as it arises (default none: they are only collected in
    /// [`MachineModel::warnings`]).
    pub on_warning: Option<WarningSink>,
    /// Memory budget of the eigensolver's basis in bytes (`None`: half the available memory,
    /// [`crate::solve::lanczos::default_basis_budget`]); larger mode requests are refused
    /// before the work.
    pub max_memory: Option<usize>,
}

impl Default for MachineParams {
    fn default() -> Self {
        MachineParams {
            modes: 10,
            strip_modes: 20,
            joint_model: JointModel::SerialChain,
            cache_dir: None,
            reduce: ReduceParams::default(),
            mode_params: ModeParams::default(),
            full_mode_tolerance: 1e-5,
            tolerance: None,
            on_warning: None,
            max_memory: None,
        }
    }
}

/// How one attachment of a body finds its point at a pose.
#[derive(Clone, Debug)]
enum Place {
    /// Fixed in the body (body frame, m).
    Fixed(Vec3),
    /// Under a point fixed in another body (`None` = the ground), given in that body's frame:
    /// the P joint's guide point.
    Under { other: Option<usize>, point: Vec3 },
}

#[derive(Clone, Debug)]
struct Plan {
    junction: usize,
    place: Place,
}

/// What one body needs at a pose.
struct BodyPlan {
    attachments: Vec<Plan>,
    /// `(attachment, mass index)` for each point mass.
    masses: Vec<(usize, usize)>,
    /// The block, when no attachment slides (shared with every pose's [`PoseResult::blocks`]).
    fixed: Option<Arc<BodyBlock>>,
    /// The sliding attachment and its condensation.
    sliding: Option<(usize, Arc<SlidingCondensation>)>,
}

/// Whether an evaluation builds what mode shapes need: the expansions of the sliding bodies'
/// blocks to their meshes ([`MachineModel::mode_shape`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Shapes {
    /// Frequencies, compliance and modal coordinates only (maps, sweeps).
    #[default]
    Skip,
    /// Also the expansions, for mode shapes on the meshes (VTU output).
    Expand,
}

/// A callback receiving each load warning as it arises (before the reductions for the checks
/// for sense), besides [`MachineModel::warnings`]; e.g. the command line prints them at once.
#[derive(Clone)]
pub struct WarningSink(pub Arc<dyn Fn(&str) + Send + Sync>);

impl std::fmt::Debug for WarningSink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("WarningSink")
    }
}

/// The load's warnings, passed on to the sink as they come.
struct Warnings {
    list: Vec<String>,
    sink: Option<WarningSink>,
}

impl Warnings {
    fn push(&mut self, w: String) {
        if let Some(s) = &self.sink {
            (s.0)(&w);
        }
        self.list.push(w);
    }
}

/// Load-time facts of one body (for reports).
#[derive(Clone, Debug)]
pub struct BodyInfo {
    /// Body name.
    pub name: String,
    /// Full-model DOFs.
    pub full_dofs: usize,
    /// Reduced coordinates of its reduced model (the strip of a sliding junction included).
    pub reduced_dofs: usize,
    /// Whether the reduced model came from the cache.
    pub cached: bool,
    /// Seconds spent reading the mesh and reducing (or loading) it.
    pub seconds: f64,
}

/// Results at one pose.
#[derive(Clone, Debug)]
pub struct PoseResult {
    /// Body poses (body → global), in model order.
    pub poses: Vec<Pose>,
    /// Joint coordinates of the R and P joints (rad, m), in model order (`None` for others).
    pub joint_values: Vec<Option<f64>>,
    /// Tool-point compliance and `k_x, k_y, k_z`.
    pub compliance: ToolCompliance,
    /// Lowest modes.
    pub modes: Modes,
    /// DOFs of the synthesized machine.
    pub n_dof: usize,
    /// Seconds: kinematics not included; blocks of sliding bodies and joint springs, assembly,
    /// factorization + statics, modes.
    pub seconds: [f64; 4],
    /// The assembled machine (for mode-shape output).
    pub machine: Machine,
    /// The body blocks used (for mode-shape output); shared, not copied: a body without a
    /// sliding attachment shares the machine's one block of it (reduced), or the full
    /// reference's cached pose-independent block.
    pub blocks: Vec<Arc<BodyBlock>>,
}

/// One body's part of a mode shape: posed node coordinates and nodal displacements (global
/// frame, m).
pub type BodyShape = (Vec<[f64; 3]>, Vec<[f64; 3]>);

/// A machine model ready to be evaluated at any pose (module docs).
pub struct MachineModel {
    /// The validated model.
    pub model: Model,
    /// The mechanism of the model (general pose solver).
    pub mechanism: Mechanism,
    /// Meshes, by body.
    pub meshes: Vec<Arc<Mesh>>,
    /// Reduced components, by body.
    pub reduced: Vec<Arc<ReducedComponent>>,
    /// Load-time facts, by body.
    pub info: Vec<BodyInfo>,
    /// Warnings of the load, one line each, with the numbers concerned (a damaged cache file
    /// rebuilt, an unusable cache directory, inputs that look wrong); for the user to read.
    pub warnings: Vec<String>,
    /// Settings.
    pub params: MachineParams,
    plans: Vec<BodyPlan>,
    /// Per joint: the sites of its two sides (`None` = ground).
    sites: Vec<(Option<Site>, Option<Site>)>,
    tool: Site,
    closed_form: Option<Box<dyn ClosedForm>>,
    full: OnceLock<Result<Vec<FullBody>, String>>,
    /// The full reference's blocks of the bodies without a sliding attachment, with the
    /// attachments they were built for: their body-frame block does not depend on the pose
    /// (only its rotation does, applied at assembly), so the next full pose reuses them.
    full_blocks: FullBlockCache,
    /// The symbolic analysis of the last sparse (full reference) factor: the next pose's `K`
    /// is factored on it where its pattern is the same (`Machine::factor_reusing`).
    full_symbolic: std::sync::Mutex<Option<crate::solve::sparse::CholeskySymbolic>>,
    /// The reductions (recovery matrices read on demand) and, per body, its entry there with
    /// the settings it was reduced with.
    store: ReducedStore,
    store_index: Vec<(usize, ReduceParams)>,
}

/// Per body: the attachments a full block was built for and the block (point masses added).
type FullBlockCache =
    std::sync::Mutex<Vec<Option<(Vec<crate::synthesis::full::FullAttachment>, Arc<BodyBlock>)>>>;

fn add_masses(
    block: &mut BodyBlock,
    masses: &[(usize, usize)],
    defs: &[crate::model::PointMass],
) -> Result<(), MachineError> {
    for &(at, mi) in masses {
        let m = &defs[mi];
        add_point_mass(block, at, m.mass, m.center, m.inertia)?;
    }
    Ok(())
}
