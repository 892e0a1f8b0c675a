//! Synthesis of the machine at a pose (method.md §4, Eq. 10–11 and 15–21, by the elimination
//! route): the shared description that body models (reduced or full) and joints are assembled
//! from.
//!
//! # Body blocks
//! Every body enters synthesis as a [`BodyBlock`]: its stiffness and mass in **body-frame
//! coordinates in which each attachment has six explicit DOFs** — the virtual node of the
//! junction the attachment uses, at the attachment's point, `(ε_x, ε_y, ε_z, ξ_x, ξ_y, ξ_z)` in
//! the body frame (m, rad). The other coordinates (modal coordinates of a reduced part, the
//! remaining nodal DOFs of a full part) are frame-free or body-frame and are never rotated.
//! - reduced part, condensed junction: the six boundary DOFs of the junction are already the
//!   virtual node (reference point = attachment point);
//! - reduced part, surface or sliding junction: the virtual node `U_V = C_V u_j` (Eq. 18) is made
//!   explicit by eliminating six of the junction's nodal DOFs (exact change of coordinates);
//! - full part: the same for every attachment, on the unreduced sparse `k`, `m`.
//!
//! Point masses (motors, spindle) are added to a body block in its body frame, pose-independent
//! (a 6×6 rigid-body mass matrix on an attachment's DOFs).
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
use faer::Mat;

use crate::joint::Mat6;
use crate::kinematics::Vec3;
use crate::SparseMat;

/// A body matrix: dense (reduced parts) or sparse (full parts; both triangles stored).
#[derive(Clone, Debug)]
pub enum BlockMatrix {
    /// Dense `n × n`, symmetric.
    Dense(Mat<f64>),
    /// Sparse `n × n`, symmetric, both triangles stored.
    Sparse(SparseMat),
}

impl BlockMatrix {
    /// Dimension `n`.
    pub fn dim(&self) -> usize {
        match self {
            BlockMatrix::Dense(m) => m.nrows(),
            BlockMatrix::Sparse(m) => m.nrows(),
        }
    }
}

/// One body's model in attachment coordinates (see the module docs).
#[derive(Clone, Debug)]
pub struct BodyBlock {
    /// Body name.
    pub name: String,
    /// Stiffness `n × n` (N/m, N, N·m/rad as the coordinates require).
    pub k: BlockMatrix,
    /// Mass `n × n` (kg, kg·m, kg·m²), including point masses.
    pub m: BlockMatrix,
    /// For each attachment, in the order requested, the indices of its six DOFs
    /// `(ε_x, ε_y, ε_z, ξ_x, ξ_y, ξ_z)` in body-frame directions.
    pub attachments: Vec<[usize; 6]>,
    /// Attachment points in the body frame (m), parallel to `attachments`.
    pub points: Vec<Vec3>,
    /// The six rigid-body motions of the body, `n × 6` (translations x, y, z, then small
    /// rotations about x, y, z through the body-frame origin, body-frame directions).
    pub rigid: Mat<f64>,
    /// The body's model coordinates from block coordinates, `x_model = E x_block`: for a
    /// reduced part the reduced coordinates `q` of its [`crate::reduce::ReducedComponent`]
    /// (so mode shapes expand through its recovery matrix), for a full part the nodal
    /// displacements `3 n_nodes` (node `a`, direction `c` at row `3a + c`, body frame).
    pub expand: Expansion,
}

/// A linear map from block coordinates to model coordinates (see [`BodyBlock::expand`]).
#[derive(Clone, Debug)]
pub enum Expansion {
    /// The block coordinates are the model coordinates.
    Identity,
    /// Dense `n_model × n_block`.
    Dense(Mat<f64>),
    /// Sparse `n_model × n_block`.
    Sparse(SparseMat),
}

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
// One per joint and pose, built by value: boxing the 6×6 would only add an allocation.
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
}
