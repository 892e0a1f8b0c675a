//! Tool-point receptance `H(ω)` of the machine at a pose (the 6×6 of the tool's virtual node,
//! global frame: translations then rotations; `H(0)` is the static compliance of
//! docs/method.md §5).
//!
//! **Damping** (docs/model-file.md, `[damping]`): mode r has the viscous ratio
//! `ζ_r = ζ_modal,r + α/(2ω_r) + βω_r/2`; the joints' loss factors give the hysteretic matrix
//! `D` ([`hysteretic_matrix`]): per joint `D_J = K_J (Σ_m η_m C_m) K_J` (the serial chain of
//! complex elements `k_m(1 + iη_m)` to first order in η, exact `η K_J` for one η per joint),
//! assembled as the joints' stiffnesses are (Eq. 14 and the elimination of synthesis).
//!
//! **Modal superposition with the static residual** over the `N` computed mass-normalised modes
//! `φ_r` (`φ_t,r` their six tool DOFs):
//!
//! `H(ω) = Φ_t Z(ω)⁻¹ Φ_tᵀ + R`, `Z = diag(ω_r² − ω² + 2iζ_r ω_r ω) + i Φᵀ D Φ`,
//! `R = C_static − Σ_r φ_t,r φ_t,rᵀ / ω_r²`,
//!
//! so that `H(0) = C_static` exactly without joint loss (the higher modes' quasi-static
//! contribution is kept; their damping is neglected). Without `D`, `Z` is diagonal and this is
//! the classical sum `Σ φφᵀ / (ω_r² − ω² + 2iζ_rω_rω) + R`.
//!
//! **Direct reference** ([`direct_receptance`]): `(K + iD − ω²M + iωC) U = F` on the whole
//! machine (dense), `C = αM + βK + M Φ diag(2ζ_modal,r ω_r) Φᵀ M` ([`viscous_matrix`]); with all
//! modes this is the same model as the superposition.

// Index loops over small matrices read as the formulas they implement.
#![allow(clippy::needless_range_loop)]

use faer::{c64, Mat};

use crate::analysis::machine::{MachineError, MachineModel, PoseResult};
use crate::model::Damping;
use crate::synthesis::machine::{
    assemble, BodyBlock, Connection, Machine, MachineMatrix, Modes, Site, SynthesisError,
};

/// A 6×6 complex matrix (tool DOFs).
pub type Complex6 = [[c64; 6]; 6];

/// Errors of the dynamic analyses.
#[derive(Debug, thiserror::Error)]
pub enum DynamicsError {
    /// The machine model (boxed: the error is large).
    #[error(transparent)]
    Machine(Box<MachineError>),
    /// Synthesis (assembly, solves).
    #[error(transparent)]
    Synthesis(Box<SynthesisError>),
    /// A parameter outside its range.
    #[error("{name}: {reason}")]
    Params {
        /// The parameter.
        name: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// A singular dynamic-stiffness system (undamped resonance hit exactly, or a zero mode).
    #[error("{what}: singular system at {hz} Hz (pivot {pivot})")]
    Singular {
        /// Which solve.
        what: &'static str,
        /// Frequency (Hz).
        hz: f64,
        /// The zero pivot.
        pivot: usize,
    },
}

impl From<MachineError> for DynamicsError {
    fn from(e: MachineError) -> Self {
        DynamicsError::Machine(Box::new(e))
    }
}

impl From<SynthesisError> for DynamicsError {
    fn from(e: SynthesisError) -> Self {
        DynamicsError::Synthesis(Box::new(e))
    }
}

/// The machine's dynamics at the tool point (module docs): modes, damping and residual.
#[derive(Clone, Debug)]
pub struct ToolModal {
    /// Natural frequencies (rad/s), ascending.
    pub omega: Vec<f64>,
    /// Viscous modal damping ratios (modal + Rayleigh).
    pub zeta: Vec<f64>,
    /// Mass-normalised mode shapes at the six tool DOFs (global frame), one per mode.
    pub shapes: Vec<[f64; 6]>,
    /// Static residual `R = C_static − Σ φφᵀ / ω²`.
    pub residual: [[f64; 6]; 6],
    /// The static compliance at the tool.
    pub static_compliance: [[f64; 6]; 6],
    /// `Φᵀ D Φ` (N×N) of the joints' hysteretic damping, when any loss factor is given.
    pub hysteretic: Option<Mat<f64>>,
}

/// The hysteretic joint matrix `D` of the machine at `result`'s pose (module docs) as a
/// machine matrix of the same layout as `K`, or `None` when every loss factor is zero.
/// Assembled by the same elimination as `K`: `D = K(k_J + D_J) − K(k_J)`.
pub fn hysteretic_matrix(
    machine: &MachineModel,
    result: &PoseResult,
) -> Result<Option<MachineMatrix>, DynamicsError> {
    let joints = &machine.model.joints;
    if joints.iter().all(|j| j.loss_factors.iter().all(|&e| e == 0.0)) {
        return Ok(None);
    }
    let posed = machine.posed_joints(&result.poses, None)?;
    let mut connections = machine.connections(&result.poses)?;
    for ((c, j), pj) in connections.iter_mut().zip(joints).zip(&posed) {
        let (Connection::Spring { k, .. } | Connection::Constrained { k, .. }) = c else {
            continue;
        };
        if j.loss_factors.iter().all(|&e| e == 0.0) {
            continue;
        }
        let mut c_eta = [[0.0; 6]; 6];
        for (e, &eta) in pj.elements().iter().zip(&j.loss_factors) {
            let ce = e.global_compliance();
            for a in 0..6 {
                for b in 0..6 {
                    c_eta[a][b] += eta * ce[a][b];
                }
            }
        }
        let kc = mul6(k, &c_eta);
        let d = mul6(&kc, k);
        for a in 0..6 {
            for b in 0..6 {
                k[a][b] += 0.5 * (d[a][b] + d[b][a]);
            }
        }
    }
    let blocks: Vec<&BodyBlock> = result.blocks.iter().map(|b| &**b).collect();
    let shifted = assemble(&blocks, &result.poses, &connections)?;
    Ok(Some(match (&*shifted.k, &*result.machine.k) {
        (MachineMatrix::Dense(a), MachineMatrix::Dense(b)) => MachineMatrix::Dense(a - b),
        (MachineMatrix::Sparse(a), MachineMatrix::Sparse(b)) => {
            // Same connections, same pattern: subtract value by value.
            let mut d = a.clone();
            let same = a.symbolic().col_ptr() == b.symbolic().col_ptr()
                && a.symbolic().row_idx() == b.symbolic().row_idx();
            if !same {
                return Err(DynamicsError::Params {
                    name: "hysteretic matrix",
                    reason: "the damped assembly changed the sparsity pattern".into(),
                });
            }
            for (x, y) in d.val_mut().iter_mut().zip(b.val()) {
                *x -= y;
            }
            MachineMatrix::Sparse(d)
        }
        _ => {
            return Err(DynamicsError::Params {
                name: "hysteretic matrix",
                reason: "dense and sparse assemblies differ".into(),
            })
        }
    }))
}

fn mul6(a: &[[f64; 6]; 6], b: &[[f64; 6]; 6]) -> [[f64; 6]; 6] {
    std::array::from_fn(|i| std::array::from_fn(|j| (0..6).map(|k| a[i][k] * b[k][j]).sum()))
}

impl ToolModal {
    /// The tool-point modal model of `result` (its modes, static compliance) with the model's
    /// damping (module docs). Errors if a mode has a non-positive eigenvalue.
    pub fn new(machine: &MachineModel, result: &PoseResult) -> Result<Self, DynamicsError> {
        let d = hysteretic_matrix(machine, result)?;
        Self::from_parts(
            &result.machine,
            &result.modes,
            &result.compliance.c,
            machine.tool_site(),
            &machine.model.damping,
            d.as_ref(),
        )
    }

    /// [`ToolModal::new`] from its parts: the machine, its modes, the static tool compliance,
    /// the tool site, the damping data and the hysteretic matrix (if any).
    pub fn from_parts(
        machine: &Machine,
        modes: &Modes,
        compliance: &[[f64; 6]; 6],
        tool: Site,
        damping: &Damping,
        hysteretic: Option<&MachineMatrix>,
    ) -> Result<Self, DynamicsError> {
        let dofs = machine.site_dofs(tool)?;
        let n_modes = modes.eigenvalues.len();
        let mut omega = Vec::with_capacity(n_modes);
        let mut zeta = Vec::with_capacity(n_modes);
        let mut shapes = Vec::with_capacity(n_modes);
        let mut residual = *compliance;
        for (r, &lambda) in modes.eigenvalues.iter().enumerate() {
            if !(lambda > 0.0 && lambda.is_finite()) {
                return Err(DynamicsError::Params {
                    name: "modes",
                    reason: format!("mode {} has eigenvalue {lambda}: not a vibration mode", r + 1),
                });
            }
            let w = lambda.sqrt();
            let phi: [f64; 6] =
                std::array::from_fn(|i| dofs[i].map_or(0.0, |g| modes.vectors[(g, r)]));
            for a in 0..6 {
                for b in 0..6 {
                    residual[a][b] -= phi[a] * phi[b] / lambda;
                }
            }
            omega.push(w);
            zeta.push(damping.modal_ratio(r, w));
            shapes.push(phi);
        }
        let hysteretic = match hysteretic {
            None => None,
            Some(d) => {
                let n = machine.n_dof;
                let mut dphi = Mat::<f64>::zeros(n, n_modes);
                for r in 0..n_modes {
                    let x: Vec<f64> = modes.vectors.col(r).iter().copied().collect();
                    for (i, v) in d.mul_vec(&x).into_iter().enumerate() {
                        dphi[(i, r)] = v;
                    }
                }
                let b = modes.vectors.transpose() * &dphi;
                Some(Mat::from_fn(n_modes, n_modes, |i, j| 0.5 * (b[(i, j)] + b[(j, i)])))
            }
        };
        Ok(ToolModal { omega, zeta, shapes, residual, static_compliance: *compliance, hysteretic })
    }

    /// Natural frequencies (Hz).
    pub fn frequencies_hz(&self) -> Vec<f64> {
        self.omega.iter().map(|w| w / (2.0 * std::f64::consts::PI)).collect()
    }

    /// Equivalent viscous ratios: `ζ_r + (Φᵀ D Φ)_rr / (2 ω_r²)` (the hysteretic loss of mode
    /// r at its resonance, `η_r / 2`).
    pub fn equivalent_zeta(&self) -> Vec<f64> {
        (0..self.omega.len())
            .map(|r| {
                let h = self.hysteretic.as_ref().map_or(0.0, |b| b[(r, r)]);
                self.zeta[r] + h / (2.0 * self.omega[r] * self.omega[r])
            })
            .collect()
    }

    /// Dynamic stiffness `1 / max_ω |H_ii(ω)|` (N/m) of the three translations. The maximum
    /// lies at `ω = 0` or near a resonance: for every mode, 25 samples over
    /// `ω_r (1 ± 4ζ_r)`, then a golden-section search of each direction's largest sample's
    /// neighbourhood (relative 1e-6 in ω).
    pub fn dynamic_stiffness(&self) -> Result<[f64; 3], DynamicsError> {
        let zeta = self.equivalent_zeta();
        let mut max_h = [0.0f64; 3];
        let h0 = self.receptance(0.0)?;
        for i in 0..3 {
            max_h[i] = h0[i][i].norm();
        }
        let samples = 25;
        for (r, &w) in self.omega.iter().enumerate() {
            let z = zeta[r].max(1e-4);
            let (lo, hi) = (w * (1.0 - 4.0 * z).max(0.0), w * (1.0 + 4.0 * z));
            let step = (hi - lo) / (samples - 1) as f64;
            let mut best = [(0.0f64, lo); 3];
            for k in 0..samples {
                let x = lo + step * k as f64;
                let h = self.receptance(x)?;
                for i in 0..3 {
                    if h[i][i].norm() > best[i].0 {
                        best[i] = (h[i][i].norm(), x);
                    }
                }
            }
            for i in 0..3 {
                let f =
                    |x: f64| -> Result<f64, DynamicsError> { Ok(self.receptance(x)?[i][i].norm()) };
                let (mut a, mut b) = ((best[i].1 - step).max(0.0), best[i].1 + step);
                let g = 0.5 * (5f64.sqrt() - 1.0);
                let (mut c, mut d) = (b - g * (b - a), a + g * (b - a));
                let (mut fc, mut fd) = (f(c)?, f(d)?);
                while b - a > 1e-6 * b {
                    if fc > fd {
                        b = d;
                        d = c;
                        fd = fc;
                        c = b - g * (b - a);
                        fc = f(c)?;
                    } else {
                        a = c;
                        c = d;
                        fc = fd;
                        d = a + g * (b - a);
                        fd = f(d)?;
                    }
                }
                max_h[i] = max_h[i].max(best[i].0).max(fc).max(fd);
            }
        }
        Ok(max_h.map(|m| if m > 0.0 { 1.0 / m } else { f64::INFINITY }))
    }

    /// `H(ω)` (module docs), `omega` in rad/s.
    pub fn receptance(&self, omega: f64) -> Result<Complex6, DynamicsError> {
        let n = self.omega.len();
        let mut h: Complex6 =
            std::array::from_fn(|a| std::array::from_fn(|b| c64::new(self.residual[a][b], 0.0)));
        let z_r = |r: usize| {
            let w = self.omega[r];
            c64::new(w * w - omega * omega, 2.0 * self.zeta[r] * w * omega)
        };
        match &self.hysteretic {
            None => {
                for r in 0..n {
                    let inv = z_r(r).inv();
                    let phi = &self.shapes[r];
                    for a in 0..6 {
                        for b in 0..6 {
                            h[a][b] += inv * (phi[a] * phi[b]);
                        }
                    }
                }
            }
            Some(bm) => {
                let mut z = vec![c64::new(0.0, 0.0); n * n];
                for i in 0..n {
                    for j in 0..n {
                        z[i * n + j] = c64::new(0.0, bm[(i, j)]);
                    }
                    z[i * n + i] += z_r(i);
                }
                let mut y = vec![c64::new(0.0, 0.0); n * 6];
                for r in 0..n {
                    for b in 0..6 {
                        y[r * 6 + b] = c64::new(self.shapes[r][b], 0.0);
                    }
                }
                complex_solve(&mut z, n, &mut y, 6).map_err(|pivot| DynamicsError::Singular {
                    what: "modal dynamic stiffness",
                    hz: omega / (2.0 * std::f64::consts::PI),
                    pivot,
                })?;
                for r in 0..n {
                    let phi = &self.shapes[r];
                    for a in 0..6 {
                        for b in 0..6 {
                            h[a][b] += y[r * 6 + b] * phi[a];
                        }
                    }
                }
            }
        }
        Ok(h)
    }
}

/// Solves `A X = B` in place (row-major `A` `n×n`, `B` `n×k`) by Gaussian elimination with
/// partial pivoting; `Err(pivot)` on a zero pivot.
pub(crate) fn complex_solve(a: &mut [c64], n: usize, b: &mut [c64], k: usize) -> Result<(), usize> {
    for col in 0..n {
        let (p, pmax) = (col..n).map(|i| (i, a[i * n + col].norm())).fold((col, -1.0), |acc, x| {
            if x.1 > acc.1 {
                x
            } else {
                acc
            }
        });
        if pmax.is_nan() || pmax <= 0.0 {
            return Err(col);
        }
        if p != col {
            for j in 0..n {
                a.swap(p * n + j, col * n + j);
            }
            for j in 0..k {
                b.swap(p * k + j, col * k + j);
            }
        }
        let inv = a[col * n + col].inv();
        for i in col + 1..n {
            let f = a[i * n + col] * inv;
            if f == c64::new(0.0, 0.0) {
                continue;
            }
            for j in col..n {
                let v = a[col * n + j];
                a[i * n + j] -= f * v;
            }
            for j in 0..k {
                let v = b[col * k + j];
                b[i * k + j] -= f * v;
            }
        }
    }
    for col in (0..n).rev() {
        let inv = a[col * n + col].inv();
        for j in 0..k {
            let mut s = b[col * k + j];
            for c in col + 1..n {
                s -= a[col * n + c] * b[c * k + j];
            }
            b[col * k + j] = s * inv;
        }
    }
    Ok(())
}

/// The viscous damping matrix `C = αM + βK + M Φ diag(2 ζ_modal,r ω_r) Φᵀ M` of a dense
/// machine (module docs), `ζ_modal,r` the model's modal ratio of mode r without Rayleigh's part.
pub fn viscous_matrix(
    machine: &Machine,
    modes: &Modes,
    damping: &Damping,
) -> Result<Mat<f64>, DynamicsError> {
    let (MachineMatrix::Dense(k), MachineMatrix::Dense(m)) = (&*machine.k, &*machine.m) else {
        return Err(DynamicsError::Params {
            name: "direct solve",
            reason: "needs a dense machine (the reduced one)".into(),
        });
    };
    let (alpha, beta) = damping.rayleigh;
    let modal_only = Damping { rayleigh: (0.0, 0.0), ..damping.clone() };
    let n = machine.n_dof;
    let mphi = m * &modes.vectors;
    let mut scaled = mphi.clone();
    for (r, &lambda) in modes.eigenvalues.iter().enumerate() {
        let w = lambda.max(0.0).sqrt();
        let s = 2.0 * modal_only.modal_ratio(r, w) * w;
        for i in 0..n {
            scaled[(i, r)] *= s;
        }
    }
    let modal = &scaled * mphi.transpose();
    Ok(Mat::from_fn(n, n, |i, j| alpha * m[(i, j)] + beta * k[(i, j)] + modal[(i, j)]))
}

/// The tool receptance by a direct solve of `(K + iD − ω²M + iωC) U = F` on a dense machine
/// (module docs), `omega` in rad/s.
pub fn direct_receptance(
    machine: &Machine,
    tool: Site,
    c: &Mat<f64>,
    d: Option<&MachineMatrix>,
    omega: f64,
) -> Result<Complex6, DynamicsError> {
    let (MachineMatrix::Dense(k), MachineMatrix::Dense(m)) = (&*machine.k, &*machine.m) else {
        return Err(DynamicsError::Params {
            name: "direct solve",
            reason: "needs a dense machine (the reduced one)".into(),
        });
    };
    let d = match d {
        None => None,
        Some(MachineMatrix::Dense(d)) => Some(d),
        Some(MachineMatrix::Sparse(_)) => {
            return Err(DynamicsError::Params {
                name: "direct solve",
                reason: "dense machine with a sparse hysteretic matrix".into(),
            })
        }
    };
    let n = machine.n_dof;
    let dofs = machine.site_dofs(tool)?;
    let mut a = vec![c64::new(0.0, 0.0); n * n];
    for i in 0..n {
        for j in 0..n {
            let im = omega * c[(i, j)] + d.map_or(0.0, |d| d[(i, j)]);
            a[i * n + j] = c64::new(k[(i, j)] - omega * omega * m[(i, j)], im);
        }
    }
    let mut b = vec![c64::new(0.0, 0.0); n * 6];
    for (j, g) in dofs.iter().enumerate() {
        if let Some(g) = g {
            b[g * 6 + j] = c64::new(1.0, 0.0);
        }
    }
    // Exact constraints (synthesis::constraints): solve Tᵀ A T y = Tᵀ F, U = T y.
    let (mut a, mut b, n_solve) = match &machine.constraints {
        None => (a, b, n),
        Some(t) => {
            let nf = t.n_free();
            let mut at = vec![c64::new(0.0, 0.0); n * nf];
            for c in 0..nf {
                for &(j, tj) in t.column(c) {
                    for i in 0..n {
                        at[i * nf + c] += a[i * n + j] * tj;
                    }
                }
            }
            let mut ap = vec![c64::new(0.0, 0.0); nf * nf];
            let mut bp = vec![c64::new(0.0, 0.0); nf * 6];
            for r in 0..nf {
                for &(i, ti) in t.column(r) {
                    for c in 0..nf {
                        ap[r * nf + c] += at[i * nf + c] * ti;
                    }
                    for c in 0..6 {
                        bp[r * 6 + c] += b[i * 6 + c] * ti;
                    }
                }
            }
            (ap, bp, nf)
        }
    };
    complex_solve(&mut a, n_solve, &mut b, 6).map_err(|pivot| DynamicsError::Singular {
        what: "direct dynamic stiffness",
        hz: omega / (2.0 * std::f64::consts::PI),
        pivot,
    })?;
    let at_dof = |g: usize, j: usize| match &machine.constraints {
        None => b[g * 6 + j],
        Some(t) => t.row(g).iter().map(|&(r, c)| b[r * 6 + j] * c).sum(),
    };
    Ok(std::array::from_fn(|i| {
        std::array::from_fn(|j| match dofs[i] {
            Some(g) => at_dof(g, j),
            None => c64::new(0.0, 0.0),
        })
    }))
}

/// A resonance peak of the FRF.
#[derive(Clone, Debug, PartialEq)]
pub struct Peak {
    /// Mode number (from 1).
    pub mode: usize,
    /// Natural frequency (Hz).
    pub hz: f64,
    /// The translation (0 = x, 1 = y, 2 = z) where the mode's `|H_ii|` is largest.
    pub direction: usize,
    /// That `|H_ii|` at the natural frequency (m/N).
    pub magnitude: f64,
}

/// The receptance over a frequency list.
#[derive(Clone, Debug)]
pub struct FrfResult {
    /// Frequencies (Hz).
    pub hz: Vec<f64>,
    /// `H` at each frequency (6×6, m/N, rad/N, m/(N·m), rad/(N·m)).
    pub h: Vec<Complex6>,
    /// Natural frequencies of the modes used (Hz).
    pub modes_hz: Vec<f64>,
    /// Their damping ratios (equivalent viscous with joint loss, [`ToolModal::equivalent_zeta`]).
    pub damping_ratios: Vec<f64>,
    /// Peaks of the modes inside the range.
    pub peaks: Vec<Peak>,
    /// Dynamic stiffness `1 / max_ω |H_ii(ω)|` (N/m) of the three translations, over the list
    /// and each in-range mode's frequency of largest response.
    pub dynamic_stiffness: [f64; 3],
}

/// The FRF of `modal` at the frequencies `hz` (module docs), with its peaks and dynamic
/// stiffness. Errors for an empty list, negative or non-finite frequencies.
pub fn frf_sweep(modal: &ToolModal, hz: &[f64]) -> Result<FrfResult, DynamicsError> {
    if hz.is_empty() || hz.iter().any(|f| !(f.is_finite() && *f >= 0.0)) {
        return Err(DynamicsError::Params {
            name: "frequencies",
            reason: "need at least one finite frequency ≥ 0 Hz".into(),
        });
    }
    let two_pi = 2.0 * std::f64::consts::PI;
    let h = hz.iter().map(|f| modal.receptance(two_pi * f)).collect::<Result<Vec<_>, _>>()?;
    let (lo, hi) = hz.iter().fold((f64::INFINITY, 0.0f64), |(a, b), &f| (a.min(f), b.max(f)));
    let zeta = modal.equivalent_zeta();
    let mut max_h = [0.0f64; 3];
    for m in &h {
        for i in 0..3 {
            max_h[i] = max_h[i].max(m[i][i].norm());
        }
    }
    let mut peaks = Vec::new();
    for (r, &w) in modal.omega.iter().enumerate() {
        let f = w / two_pi;
        if f < lo || f > hi {
            continue;
        }
        // Largest response of a lightly damped mode: ω_r √(1 − 2ζ²).
        let wp = w * (1.0 - 2.0 * zeta[r] * zeta[r]).max(0.0).sqrt();
        let at_peak = modal.receptance(wp)?;
        for i in 0..3 {
            max_h[i] = max_h[i].max(at_peak[i][i].norm());
        }
        let at = modal.receptance(w)?;
        let (direction, magnitude) = (0..3)
            .map(|i| (i, at[i][i].norm()))
            .fold((0, -1.0), |acc, x| if x.1 > acc.1 { x } else { acc });
        peaks.push(Peak { mode: r + 1, hz: f, direction, magnitude });
    }
    let dynamic_stiffness = max_h.map(|m| if m > 0.0 { 1.0 / m } else { f64::INFINITY });
    Ok(FrfResult {
        hz: hz.to_vec(),
        h,
        modes_hz: modal.frequencies_hz(),
        damping_ratios: zeta,
        peaks,
        dynamic_stiffness,
    })
}
