//! Milling stability lobes from the tool-point dynamics.
//!
//! **Model** (Altintas & Budak, CIRP Annals 44/1, 1995): frame `x` = feed, `y = d × x` (`d` the
//! tool direction), the tool turning about `d`; tooth `j` at `φ_j(t) = Ω t + 2πj/N` measured
//! from `y`. The dynamic chip `h_j = (Δx sin φ_j + Δy cos φ_j) g(φ_j)` (`g` = 1 inside the cut
//! `φ_st ≤ φ ≤ φ_ex`; up milling `φ_st = 0, φ_ex = acos(1 − 2a_e/D)`, down milling
//! `φ_st = acos(2a_e/D − 1), φ_ex = π`), the tangential and radial forces `F_t = K_t a h`,
//! `F_r = K_r F_t` give `F(t) = ½ a K_t A(t) (x(t) − x(t − τ))`, `τ = 60 / (N n)`.
//!
//! **Zero-order solution** ([`LobeMethod::Zoa`]): `A(t)` replaced by its mean `(N/2π)[α]`;
//! with `λ` an eigenvalue of `[α] G(iω_c)` (`G` the 2×2 oriented receptance),
//! `Λ = −1/λ = Λ_R + iΛ_I`, `κ = Λ_I/Λ_R`, the limit `a = −2π Λ_R (1 + κ²) / (N K_t)` at the
//! spindle speeds `n_k = 60 ω_c / (N (ε + 2kπ))`, `ε = π − 2 atan κ`, lobes `k = 0, 1, 2, …`;
//! the absolute limit is the smallest `a` over `ω_c`. One mode along `x` gives
//! `a_abs = 2π / (N K_t α_xx min Re G)` with `min Re G = −1/(4kζ(1+ζ))`
//! ([`absolute_limit_one_dof`]; Altintas, *Manufacturing Automation*, 2nd ed., Eq. 4.93 and
//! Tlusty's `a_lim = −1/(2 K_s Re[G]_min)`).
//!
//! **Semi-discretization** ([`LobeMethod::Sdm`]; Insperger & Stépán, IJNME 61, 2004, the
//! "updated" first-order form; the map and its spectral radius in the private `sdm` module):
//! in modal coordinates `q` of the planar modal model ([`PlanarModal`]),
//! `q̈ + 2ζωq̇ + ω²q = a Φᵀ W(t) (x(t−τ) − x(t))`, `W = −½K_t A`, `x = Φ q`. The period is cut
//! into `m` steps, `W` is its mean on each and the delayed displacement is interpolated
//! linearly between its two neighbouring samples; each step is solved exactly, the product
//! over a period is the Floquet map, stable iff its spectral radius < 1. At each speed the
//! stability is scanned on a geometric grid of depths up to [`LobeParams::sdm_depth_max`] and
//! every change refined, so that all the boundaries are found
//! ([`Lobes::boundaries`]: stable islands above a lobe, and the flip (period-doubling) lobes
//! of low immersion, classified by their critical multiplier, [`Bifurcation`]); the critical
//! depth is the lowest. The steps per delay are 30 per period of the highest mode kept and at
//! least 6 inside the cut, between 20 and 200 (the first-order interpolation of the delayed
//! term then converges to 2 % on the steep flanks of the lobes, measured in the tests).
//!
//! **Time domain** ([`simulate`]): fourth-order Runge–Kutta on the same delay equation with a
//! step of `τ / steps` (the history interpolated linearly at half steps), the growth factor per
//! period measured over the last periods — independent of both stability methods.

// Index loops over small matrices read as the formulas they implement.
#![allow(clippy::needless_range_loop)]

use faer::c64;
use rayon::prelude::*;

use super::frf::{DynamicsError, ToolModal};
use super::sdm::{self, Found, SpeedMap};
pub use super::sdm::{Bifurcation, Crossing};

/// Up or down (climb) milling.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MillingMode {
    /// Up (conventional) milling: the tooth enters at zero chip thickness.
    Up,
    /// Down (climb) milling: the tooth exits at zero chip thickness.
    Down,
}

/// Cutting conditions.
#[derive(Clone, Debug, PartialEq)]
pub struct Cutting {
    /// Number of teeth `N`.
    pub teeth: usize,
    /// Tangential cutting force coefficient `K_t` (N/m²).
    pub kt: f64,
    /// Radial to tangential ratio `K_r = K_n / K_t`.
    pub kr: f64,
    /// Radial immersion `a_e / D` (1 = slotting).
    pub immersion: f64,
    /// Up or down milling.
    pub mode: MillingMode,
}

impl Cutting {
    /// Checks the values.
    pub fn validate(&self) -> Result<(), DynamicsError> {
        let bad = |name, reason: String| Err(DynamicsError::Params { name, reason });
        if self.teeth == 0 || self.teeth > 1000 {
            return bad("teeth", format!("must be 1 to 1000, got {}", self.teeth));
        }
        if !(self.kt > 0.0 && self.kt.is_finite()) {
            return bad("K_t", format!("must be positive (N/m²), got {}", self.kt));
        }
        if !(self.kr >= 0.0 && self.kr.is_finite()) {
            return bad("K_r", format!("must be ≥ 0, got {}", self.kr));
        }
        if !(self.immersion > 0.0 && self.immersion <= 1.0) {
            return bad("immersion", format!("a_e/D must lie in (0, 1], got {}", self.immersion));
        }
        Ok(())
    }

    /// Entry and exit angles `(φ_st, φ_ex)` (rad, from `y`).
    pub fn angles(&self) -> (f64, f64) {
        let r = self.immersion.clamp(0.0, 1.0);
        match self.mode {
            MillingMode::Up => (0.0, (1.0 - 2.0 * r).clamp(-1.0, 1.0).acos()),
            MillingMode::Down => ((2.0 * r - 1.0).clamp(-1.0, 1.0).acos(), std::f64::consts::PI),
        }
    }

    /// The mean directional coefficients `[α]` (Altintas & Budak 1995; `A_0 = N/(2π) [α]`).
    pub fn alpha(&self) -> [[f64; 2]; 2] {
        let (a, b) = self.angles();
        let kr = self.kr;
        let at = |f: &dyn Fn(f64) -> f64| 0.5 * (f(b) - f(a));
        [
            [
                at(&|p| (2.0 * p).cos() - 2.0 * kr * p + kr * (2.0 * p).sin()),
                at(&|p| -(2.0 * p).sin() - 2.0 * p + kr * (2.0 * p).cos()),
            ],
            [
                at(&|p| -(2.0 * p).sin() + 2.0 * p + kr * (2.0 * p).cos()),
                at(&|p| -(2.0 * p).cos() - 2.0 * kr * p - kr * (2.0 * p).sin()),
            ],
        ]
    }

    /// `W(t) = −½ K_t A(t)` at spindle angle `theta` (rad) of tooth 0: the sum over the teeth in
    /// the cut, so that `F = a W (x(t−τ) − x(t))`.
    pub fn w_matrix(&self, theta: f64) -> [[f64; 2]; 2] {
        self.w_matrix_between(theta, self.angles())
    }

    /// [`Cutting::w_matrix`] with the entry and exit angles [`Cutting::angles`] given.
    pub(crate) fn w_matrix_between(&self, theta: f64, (st, ex): (f64, f64)) -> [[f64; 2]; 2] {
        let two_pi = 2.0 * std::f64::consts::PI;
        let mut w = [[0.0; 2]; 2];
        for j in 0..self.teeth {
            let p = (theta + two_pi * j as f64 / self.teeth as f64).rem_euclid(two_pi);
            if p < st || p > ex {
                continue;
            }
            let (s, c) = p.sin_cos();
            // F_x = −K_t a h (cos φ + K_r sin φ), F_y = K_t a h (sin φ − K_r cos φ),
            // h = Δx sin φ + Δy cos φ with Δ = x(t) − x(t−τ).
            let fx = [-(c + self.kr * s), s - self.kr * c];
            let hv = [s, c];
            for a in 0..2 {
                for b in 0..2 {
                    w[a][b] -= self.kt * fx[a] * hv[b];
                }
            }
        }
        w
    }
}

/// The tool's dynamics in the cutting plane: modes with their shapes along `(x, y)` and the
/// static residual.
#[derive(Clone, Debug)]
pub struct PlanarModal {
    /// Natural frequencies (rad/s).
    pub omega: Vec<f64>,
    /// Viscous damping ratios.
    pub zeta: Vec<f64>,
    /// Mass-normalised shapes `(φ·x, φ·y)`.
    pub shapes: Vec<[f64; 2]>,
    /// Static residual in the plane (m/N).
    pub residual: [[f64; 2]; 2],
}

fn unit(v: [f64; 3]) -> Option<[f64; 3]> {
    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    (n.is_finite() && n > 0.0).then(|| v.map(|x| x / n))
}

impl PlanarModal {
    /// One mode along `x` (and a rigid `y`): mass `m` (kg), `f_n` (Hz), `ζ`.
    pub fn one_dof(mass: f64, f_n: f64, zeta: f64) -> Self {
        let w = 2.0 * std::f64::consts::PI * f_n;
        PlanarModal {
            omega: vec![w],
            zeta: vec![zeta],
            shapes: vec![[1.0 / mass.sqrt(), 0.0]],
            residual: [[0.0; 2]; 2],
        }
    }

    /// The plane of `modal` perpendicular to the tool direction `d` (global), `x` along the
    /// feed (global, its component along `d` removed), `y = d × x`. Damping: the equivalent
    /// viscous ratios ([`ToolModal::equivalent_zeta`]).
    pub fn from_tool(
        modal: &ToolModal,
        direction: [f64; 3],
        feed: [f64; 3],
    ) -> Result<Self, DynamicsError> {
        let d = unit(direction).ok_or_else(|| DynamicsError::Params {
            name: "tool direction",
            reason: "zero or non-finite".into(),
        })?;
        let fd = feed[0] * d[0] + feed[1] * d[1] + feed[2] * d[2];
        let x = unit([feed[0] - fd * d[0], feed[1] - fd * d[1], feed[2] - fd * d[2]])
            .filter(|x| {
                let n = (feed[0].powi(2) + feed[1].powi(2) + feed[2].powi(2)).sqrt();
                let p = x[0] * feed[0] + x[1] * feed[1] + x[2] * feed[2];
                p > 1e-6 * n
            })
            .ok_or_else(|| DynamicsError::Params {
                name: "feed direction",
                reason: format!("{feed:?} is zero or along the tool direction {d:?}"),
            })?;
        let y = [d[1] * x[2] - d[2] * x[1], d[2] * x[0] - d[0] * x[2], d[0] * x[1] - d[1] * x[0]];
        let dot = |a: &[f64], b: &[f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        let shapes = modal.shapes.iter().map(|p| [dot(&p[..3], &x), dot(&p[..3], &y)]).collect();
        let axes = [x, y];
        let residual = std::array::from_fn(|a| {
            std::array::from_fn(|b| {
                let mut s = 0.0;
                for i in 0..3 {
                    for j in 0..3 {
                        s += axes[a][i] * modal.residual[i][j] * axes[b][j];
                    }
                }
                s
            })
        });
        Ok(PlanarModal {
            omega: modal.omega.clone(),
            zeta: modal.equivalent_zeta(),
            shapes,
            residual,
        })
    }

    /// The modes whose static flexibility `|φ|² / ω²` in the plane is at least `fraction` of
    /// the largest one (the residual dropped): the modal model of the semi-discretization.
    pub fn significant(&self, fraction: f64) -> PlanarModal {
        let flex: Vec<f64> = (0..self.omega.len())
            .map(|r| {
                let s = &self.shapes[r];
                (s[0] * s[0] + s[1] * s[1]) / (self.omega[r] * self.omega[r])
            })
            .collect();
        let top = flex.iter().cloned().fold(0.0, f64::max);
        let keep: Vec<usize> = (0..flex.len()).filter(|&r| flex[r] >= fraction * top).collect();
        PlanarModal {
            omega: keep.iter().map(|&r| self.omega[r]).collect(),
            zeta: keep.iter().map(|&r| self.zeta[r]).collect(),
            shapes: keep.iter().map(|&r| self.shapes[r]).collect(),
            residual: [[0.0; 2]; 2],
        }
    }

    /// The 2×2 receptance `G(iω)` (m/N), `omega` in rad/s.
    pub fn receptance(&self, omega: f64) -> [[c64; 2]; 2] {
        let mut g: [[c64; 2]; 2] =
            std::array::from_fn(|a| std::array::from_fn(|b| c64::new(self.residual[a][b], 0.0)));
        for r in 0..self.omega.len() {
            let w = self.omega[r];
            let inv = c64::new(w * w - omega * omega, 2.0 * self.zeta[r] * w * omega).inv();
            let s = &self.shapes[r];
            for a in 0..2 {
                for b in 0..2 {
                    g[a][b] += inv * (s[a] * s[b]);
                }
            }
        }
        g
    }
}

/// Which stability method.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LobeMethod {
    /// Zero-order frequency-domain solution (Altintas & Budak 1995).
    Zoa,
    /// First-order semi-discretization (Insperger & Stépán 2004).
    Sdm,
}

impl LobeMethod {
    /// `"zoa"` or `"sdm"`.
    pub fn name(self) -> &'static str {
        match self {
            LobeMethod::Zoa => "zoa",
            LobeMethod::Sdm => "sdm",
        }
    }
}

/// Settings of [`Lobes::compute`].
#[derive(Clone, Debug)]
pub struct LobeParams {
    /// Spindle-speed range (rpm).
    pub rpm: (f64, f64),
    /// Number of speeds (default 400).
    pub points: usize,
    /// Method (default ZOA).
    pub method: LobeMethod,
    /// Steps per delay of the semi-discretization; 0 (default) = automatic: 30 per period of
    /// the highest mode kept and at least 6 inside the cut, between 20 and 200.
    pub sdm_steps: usize,
    /// Modes kept by the semi-discretization: planar flexibility at least this fraction of the
    /// largest (default 0.01).
    pub sdm_mode_fraction: f64,
    /// Highest depth (m) the semi-discretization scans; 0 (default) = 30 × the zero-order
    /// absolute limit of the modes kept.
    pub sdm_depth_max: f64,
    /// Depths of the semi-discretization's scan at each speed, geometric from a quarter of the
    /// zero-order absolute limit (flip lobes reach down to about half of it, the impulsive
    /// limit of docs in the tests) to `sdm_depth_max` (default 24: a ratio of 1.23 between
    /// neighbours with the default maximum; a stable or unstable band thinner than that can be
    /// missed, and one wholly below the foot is not looked for).
    pub sdm_depth_points: usize,
    /// Relative tolerance of each boundary's depth (default 1e-3).
    pub sdm_tolerance: f64,
    /// Speeds between the semi-discretization's full depth scans (default 8; 1 = a full scan
    /// at every speed), up to 8 times more where the lobes are wide: see
    /// [`LobeParams::sdm_scan_lobes`]. Between two full scans with the same sequence of
    /// crossings (up or down, flip or Hopf), each speed's boundaries are found by
    /// continuation: the depths predicted from the two previous speeds (at the first, between
    /// the two scans), each looked for within ±3 % by Newton and secant steps on `ln ρ`; a
    /// speed where that fails gets the full scan. Where the two scans' sequences differ, a
    /// full scan halfway, and so on until the ends of each piece agree (or are neighbours). A
    /// band that opens and closes again between two full scans that agree is not seen.
    pub sdm_stride: usize,
    /// Full scans farther apart than [`LobeParams::sdm_stride`] speeds (up to 8 times) where
    /// the lobe number `τ f_max` (tooth period times the highest natural frequency kept)
    /// changes by at most this over the block (default 1/16). The lobes of each mode repeat
    /// with its `τ f` (lobe `k` where the chatter period is about `k` tooth periods), and so
    /// do their intersections, the flip lobes (`τ f` near `k + ½`) and the islands where flip
    /// and Hopf lobes meet; the highest mode's are the narrowest in speed. The blocks of
    /// `sdm_stride` speeds span half a lobe or more at the low speeds of the diagrams where the
    /// continuation is checked against full scans at every speed (the tests), so a block of a
    /// sixteenth of a lobe is narrower than those: at high speeds, where a lobe spans
    /// thousands of rpm, the full scans are then up to `8 sdm_stride` speeds apart.
    pub sdm_scan_lobes: f64,
    /// Chatter-frequency samples of the zero-order solution (default 3000, half of them
    /// clustered around the resonances).
    pub zoa_frequencies: usize,
}

impl Default for LobeParams {
    fn default() -> Self {
        LobeParams {
            rpm: (2000.0, 24000.0),
            points: 400,
            method: LobeMethod::Zoa,
            sdm_steps: 0,
            sdm_mode_fraction: 0.01,
            sdm_depth_max: 0.0,
            sdm_depth_points: 24,
            sdm_tolerance: 1e-3,
            sdm_stride: 8,
            sdm_scan_lobes: 0.0625,
            zoa_frequencies: 3000,
        }
    }
}

/// A stability lobe diagram.
#[derive(Clone, Debug)]
pub struct Lobes {
    /// Spindle speeds (rpm).
    pub rpm: Vec<f64>,
    /// Critical axial depth at each speed (m); `INFINITY` where no limit was found.
    pub depth_m: Vec<f64>,
    /// Absolute (speed-independent) limit (m): ZOA its minimum over the chatter frequencies;
    /// SDM the minimum over the computed speeds.
    pub absolute_limit_m: f64,
    /// Chatter frequency at each speed (Hz; ZOA only, NaN otherwise).
    pub chatter_hz: Vec<f64>,
    /// Method used.
    pub method: LobeMethod,
    /// Every stability boundary at each speed, ascending in depth (SDM: all the crossings
    /// found up to `depth_max_m`, so that stable islands above a lobe and flip lobes show;
    /// ZOA: the one limit, a Hopf crossing).
    pub boundaries: Vec<Vec<Crossing>>,
    /// The highest depth scanned (m; SDM), `INFINITY` for ZOA.
    pub depth_max_m: f64,
}

/// The ZOA absolute limit of one mode along `x` (module docs): `2π / (N K_t α_xx min Re G)`,
/// `min Re G = −1/(4 k ζ (1 + ζ))` (or, when `α_xx > 0`, `max Re G = 1/(4kζ(1−ζ))`), `k` the
/// modal stiffness (N/m).
pub fn absolute_limit_one_dof(cutting: &Cutting, k: f64, zeta: f64) -> f64 {
    let alpha = cutting.alpha()[0][0];
    // The limit needs α_xx Re G > 0: the most negative Re G when α_xx < 0 (the usual case),
    // the most positive, 1/(4kζ(1−ζ)), otherwise.
    let re = if alpha < 0.0 {
        -1.0 / (4.0 * k * zeta * (1.0 + zeta))
    } else {
        1.0 / (4.0 * k * zeta * (1.0 - zeta))
    };
    2.0 * std::f64::consts::PI / (cutting.teeth as f64 * cutting.kt * alpha * re)
}

impl Lobes {
    /// The lobe diagram of `modal` under `cutting` (module docs).
    pub fn compute(
        modal: &PlanarModal,
        cutting: &Cutting,
        params: &LobeParams,
    ) -> Result<Lobes, DynamicsError> {
        cutting.validate()?;
        let (lo, hi) = params.rpm;
        if !(lo > 0.0 && hi > lo && hi.is_finite()) {
            return Err(DynamicsError::Params {
                name: "rpm",
                reason: format!("need 0 < min < max, got {lo}:{hi}"),
            });
        }
        if params.points < 2 {
            return Err(DynamicsError::Params {
                name: "points",
                reason: format!("need at least 2 speeds, got {}", params.points),
            });
        }
        if modal.omega.is_empty() {
            return Err(DynamicsError::Params { name: "modes", reason: "no modes".into() });
        }
        let rpm: Vec<f64> = (0..params.points)
            .map(|i| lo + (hi - lo) * i as f64 / (params.points - 1) as f64)
            .collect();
        match params.method {
            LobeMethod::Zoa => Ok(zoa(modal, cutting, rpm, params.zoa_frequencies)),
            LobeMethod::Sdm => {
                let sub = modal.significant(params.sdm_mode_fraction);
                let reference = zoa(&sub, cutting, vec![lo, hi], params.zoa_frequencies);
                let scale = if reference.absolute_limit_m.is_finite() {
                    reference.absolute_limit_m
                } else {
                    1e-3
                };
                let steps = params.sdm_steps;
                if steps != 0 && steps < 4 {
                    return Err(DynamicsError::Params {
                        name: "sdm steps",
                        reason: format!("need at least 4 steps per period, got {steps}"),
                    });
                }
                let depth_max =
                    if params.sdm_depth_max > 0.0 { params.sdm_depth_max } else { 30.0 * scale };
                if !depth_max.is_finite() || params.sdm_depth_points < 2 {
                    return Err(DynamicsError::Params {
                        name: "sdm depth scan",
                        reason: format!(
                            "need a finite positive maximum depth and at least 2 depths, got \
                             {depth_max} m and {}",
                            params.sdm_depth_points
                        ),
                    });
                }
                if !(params.sdm_scan_lobes > 0.0 && params.sdm_scan_lobes.is_finite()) {
                    return Err(DynamicsError::Params {
                        name: "sdm scan spacing",
                        reason: format!(
                            "the lobes between full scans must be positive, got {}",
                            params.sdm_scan_lobes
                        ),
                    });
                }
                if !(params.sdm_tolerance > 0.0 && params.sdm_tolerance < 0.5) {
                    return Err(DynamicsError::Params {
                        name: "sdm tolerance",
                        reason: format!("must lie in (0, 0.5), got {}", params.sdm_tolerance),
                    });
                }
                let f_max =
                    sub.omega.iter().cloned().fold(0.0, f64::max) / (2.0 * std::f64::consts::PI);
                // The cut's share of a tooth period (at least 6 steps inside it).
                let (st, ex) = cutting.angles();
                let share = ((ex - st) * cutting.teeth as f64 / (2.0 * std::f64::consts::PI))
                    .clamp(1e-3, 1.0);
                let steps_at = |n: f64| {
                    if steps != 0 {
                        return steps;
                    }
                    let tau = 60.0 / (n * cutting.teeth as f64);
                    let by_mode = (30.0 * tau * f_max).ceil() as usize;
                    let by_cut = (6.0 / share).ceil() as usize;
                    by_mode.max(by_cut).clamp(20, 200)
                };
                let k = params.sdm_depth_points;
                let a_min = (0.25 * scale).min(0.5 * depth_max);
                let grid: Vec<f64> = (0..k)
                    .map(|j| a_min * (depth_max / a_min).powf(j as f64 / (k - 1) as f64))
                    .collect();
                let tol = params.sdm_tolerance;
                let full = |n: f64| -> Result<Vec<Found>, DynamicsError> {
                    let speed = SpeedMap::new(&sub, cutting, n, steps_at(n));
                    sdm::boundaries(&speed, n, &grid, tol)
                };
                let found: Vec<Vec<Found>> = if params.sdm_stride <= 1 {
                    rpm.par_iter().map(|&n| full(n)).collect::<Result<Vec<_>, _>>()?
                } else {
                    // Full scans `stride` speeds apart, or up to 8 `stride` where the lobe
                    // number changes by at most `sdm_scan_lobes` (and at the ends), in
                    // parallel; then each block between two of them, in parallel (fixed
                    // blocks: the result does not depend on the threads).
                    let stride = params.sdm_stride;
                    let last = rpm.len() - 1;
                    let lobe = |n: f64| 60.0 / (n * cutting.teeth as f64) * f_max;
                    let mut anchors = vec![0];
                    let mut i = 0;
                    while i < last {
                        let mut j = i + 1;
                        while j < last
                            && (j - i < stride
                                || (j - i < 8 * stride
                                    && (lobe(rpm[i]) - lobe(rpm[j + 1])).abs()
                                        <= params.sdm_scan_lobes))
                        {
                            j += 1;
                        }
                        anchors.push(j);
                        i = j;
                    }
                    let at_anchor: Vec<Vec<Found>> =
                        anchors.par_iter().map(|&i| full(rpm[i])).collect::<Result<_, _>>()?;
                    // The sequence of crossings: up or down, and the kind of each.
                    let ups = |b: &[Found]| -> Vec<(bool, Bifurcation)> {
                        b.iter().map(|c| (c.crossing.to_unstable, c.crossing.kind)).collect()
                    };
                    // Continuation over i0 + 1 .. i1 from `b0` (the ends have the same sequence
                    // of crossings): up to the first speed whose boundaries, by a full scan
                    // where the continuation failed, have another sequence (then it ends there).
                    let run = |i0: usize, i1: usize, b0: &[Found], b1: &[Found]| {
                        let mut out: Vec<Vec<Found>> = Vec::new();
                        // The previous speed's dominant vector starts the next one's eigen
                        // iterations.
                        let mut carry: Vec<f64> = Vec::new();
                        for i in i0 + 1..i1 {
                            let n = rpm[i];
                            let prev = out.last().map_or(b0, |v| &v[..]);
                            // The prediction: linear from the last two speeds; at the first,
                            // linear between the two ends.
                            let (p2, to_step, steps) = match out.len() {
                                0 => (b0, b1, (i1 - i0) as f64),
                                1 => (b0, prev, -1.0),
                                k => (&out[k - 2][..], prev, -1.0),
                            };
                            let guess: Vec<Found> = prev
                                .iter()
                                .zip(p2)
                                .zip(to_step)
                                .map(|((c, c2), c3)| {
                                    let (d, d2, d3) = (
                                        c.crossing.depth_m,
                                        c2.crossing.depth_m,
                                        c3.crossing.depth_m,
                                    );
                                    let pred = if steps > 0.0 {
                                        d + (d3 - d) / steps
                                    } else {
                                        2.0 * d - d2
                                    };
                                    let mut g = *c;
                                    g.crossing.depth_m = pred.max(0.5 * d);
                                    g
                                })
                                .collect();
                            let speed = SpeedMap::new(&sub, cutting, n, steps_at(n));
                            speed.set_warm(std::mem::take(&mut carry));
                            let b = match sdm::follow(&speed, n, &guess, depth_max, 0.03, tol)? {
                                Some(b) if ups(&b) == ups(b0) => b,
                                _ => sdm::boundaries(&speed, n, &grid, tol)?,
                            };
                            carry = speed.take_warm();
                            let changed = ups(&b) != ups(b0);
                            out.push(b);
                            if changed {
                                break;
                            }
                        }
                        Ok::<_, DynamicsError>(out)
                    };
                    let inner: Vec<Vec<Option<Vec<Found>>>> = (0..anchors.len() - 1)
                        .into_par_iter()
                        .map(|k| {
                            // Where the two ends differ, a full scan halfway (bisection in
                            // speed), until the ends of each piece agree or are neighbours.
                            let (i0, i1) = (anchors[k], anchors[k + 1]);
                            let mut res: Vec<Option<Vec<Found>>> = vec![None; i1 - i0 + 1];
                            res[0] = Some(at_anchor[k].clone());
                            res[i1 - i0] = Some(at_anchor[k + 1].clone());
                            let mut pieces = vec![(i0, i1)];
                            while let Some((a, b)) = pieces.pop() {
                                if b - a <= 1 {
                                    continue;
                                }
                                let (ba, bb) = (
                                    res[a - i0].clone().expect("piece ends are computed"),
                                    res[b - i0].as_ref().expect("piece ends are computed"),
                                );
                                if ups(&ba) == ups(bb) {
                                    let got = run(a, b, &ba, bb)?;
                                    let end = a + got.len();
                                    for (j, v) in got.into_iter().enumerate() {
                                        res[a + 1 + j - i0] = Some(v);
                                    }
                                    if end < b - 1 {
                                        pieces.push((end, b));
                                    }
                                } else {
                                    let mid = (a + b) / 2;
                                    res[mid - i0] = Some(full(rpm[mid])?);
                                    pieces.push((mid, b));
                                    pieces.push((a, mid));
                                }
                            }
                            Ok(res)
                        })
                        .collect::<Result<_, DynamicsError>>()?;
                    let mut all = Vec::with_capacity(rpm.len());
                    for k in 0..anchors.len() {
                        all.push(at_anchor[k].clone());
                        if k + 1 < anchors.len() {
                            let r = &inner[k];
                            for v in &r[1..r.len() - 1] {
                                all.push(v.clone().expect("every speed is computed"));
                            }
                        }
                    }
                    all
                };
                let boundaries: Vec<Vec<Crossing>> =
                    found.iter().map(|b| b.iter().map(|f| f.crossing).collect()).collect();
                let depth: Vec<f64> = boundaries
                    .iter()
                    .map(|b| b.first().map_or(f64::INFINITY, |c| c.depth_m))
                    .collect();
                let absolute_limit_m = depth.iter().cloned().fold(f64::INFINITY, f64::min);
                let chatter_hz = vec![f64::NAN; rpm.len()];
                Ok(Lobes {
                    rpm,
                    depth_m: depth,
                    absolute_limit_m,
                    chatter_hz,
                    method: params.method,
                    boundaries,
                    depth_max_m: depth_max,
                })
            }
        }
    }
}

/// Chatter frequencies (rad/s): a log grid over `[0.5 ω_min, 5 ω_max]` and, for half the
/// samples, clusters over each resonance `[ω_r (1 − 3ζ_r), ω_r (1 + 30ζ_r)]`.
fn chatter_grid(modal: &PlanarModal, samples: usize) -> Vec<f64> {
    let w_min = modal.omega.iter().cloned().fold(f64::INFINITY, f64::min);
    let w_max = modal.omega.iter().cloned().fold(0.0, f64::max);
    let (a, b) = (0.5 * w_min, 5.0 * w_max);
    let half = (samples / 2).max(10);
    let mut grid: Vec<f64> =
        (0..half).map(|i| a * (b / a).powf(i as f64 / (half - 1) as f64)).collect();
    let per = (samples - half.min(samples)).max(10 * modal.omega.len()) / modal.omega.len();
    for (r, &w) in modal.omega.iter().enumerate() {
        let z = modal.zeta[r].max(1e-4);
        let (lo, hi) = (w * (1.0 - 3.0 * z).max(0.1), w * (1.0 + 30.0 * z));
        for i in 0..per {
            grid.push(lo + (hi - lo) * i as f64 / (per - 1).max(1) as f64);
        }
    }
    grid.sort_by(|x, y| x.total_cmp(y));
    grid.dedup();
    grid
}

fn zoa(modal: &PlanarModal, cutting: &Cutting, rpm: Vec<f64>, samples: usize) -> Lobes {
    let n_teeth = cutting.teeth as f64;
    let alpha = cutting.alpha();
    let two_pi = 2.0 * std::f64::consts::PI;
    // Per chatter frequency, the two eigenvalue branches: (a, ε), a ≤ 0 or NaN if none.
    let grid = chatter_grid(modal, samples);
    let mut branches: Vec<[(f64, f64); 2]> = Vec::with_capacity(grid.len());
    let mut previous: Option<[c64; 2]> = None;
    let mut absolute = f64::INFINITY;
    for &w in &grid {
        let g = modal.receptance(w);
        // Φ0 = [α] G.
        let p: [[c64; 2]; 2] = std::array::from_fn(|i| {
            std::array::from_fn(|j| g[0][j] * alpha[i][0] + g[1][j] * alpha[i][1])
        });
        let tr = p[0][0] + p[1][1];
        let det = p[0][0] * p[1][1] - p[0][1] * p[1][0];
        let disc = (tr * tr - det * 4.0).sqrt();
        let mut lam = [(tr + disc) * 0.5, (tr - disc) * 0.5];
        // Follow the branches by continuity.
        if let Some(prev) = previous {
            let keep = (lam[0] - prev[0]).norm() + (lam[1] - prev[1]).norm();
            let swap = (lam[1] - prev[0]).norm() + (lam[0] - prev[1]).norm();
            if swap < keep {
                lam.swap(0, 1);
            }
        }
        previous = Some(lam);
        branches.push(lam.map(|l| {
            if l.norm() == 0.0 {
                return (f64::NAN, 0.0);
            }
            let big = -l.inv();
            let (re, im) = (big.re, big.im);
            if re.is_nan() || re >= 0.0 {
                return (f64::NAN, 0.0);
            }
            let kappa = im / re;
            let a = -two_pi * re * (1.0 + kappa * kappa) / (n_teeth * cutting.kt);
            let eps = std::f64::consts::PI - 2.0 * kappa.atan();
            (a, eps)
        }));
        for &(a, _) in branches.last().unwrap() {
            if a > 0.0 {
                absolute = absolute.min(a);
            }
        }
    }
    let mut depth = vec![f64::INFINITY; rpm.len()];
    let mut chatter = vec![f64::NAN; rpm.len()];
    let (lo, hi) = (rpm[0], rpm[rpm.len() - 1]);
    let w_top = grid.last().copied().unwrap_or(0.0);
    // Lobes whose speeds can reach the range: n_k ≥ lo.
    let k_max = (60.0 * w_top / (n_teeth * two_pi * lo)).ceil() as usize + 1;
    let speed = |w: f64, eps: f64, k: usize| 60.0 * w / (n_teeth * (eps + two_pi * k as f64));
    let step = if rpm.len() > 1 { (hi - lo) / (rpm.len() - 1) as f64 } else { 1.0 };
    for k in 0..=k_max {
        for e in 0..2 {
            for i in 1..grid.len() {
                let (a0, e0) = branches[i - 1][e];
                let (a1, e1) = branches[i][e];
                if !(a0 > 0.0 && a1 > 0.0) {
                    continue;
                }
                let (n0, n1) = (speed(grid[i - 1], e0, k), speed(grid[i], e1, k));
                let (nl, nh) = (n0.min(n1), n0.max(n1));
                if nh < lo || nl > hi {
                    continue;
                }
                let first = (((nl - lo) / step).ceil().max(0.0)) as usize;
                let mut j = first;
                while j < rpm.len() && rpm[j] <= nh {
                    let t = if nh > nl { (rpm[j] - n0) / (n1 - n0) } else { 0.0 };
                    let a = a0 + t * (a1 - a0);
                    if a < depth[j] {
                        depth[j] = a;
                        chatter[j] = (grid[i - 1] + t * (grid[i] - grid[i - 1])) / two_pi;
                    }
                    j += 1;
                }
            }
        }
    }
    let boundaries = depth
        .iter()
        .map(|&d| {
            if d.is_finite() {
                vec![Crossing { depth_m: d, to_unstable: true, kind: Bifurcation::Hopf }]
            } else {
                Vec::new()
            }
        })
        .collect();
    Lobes {
        rpm,
        depth_m: depth,
        absolute_limit_m: absolute,
        chatter_hz: chatter,
        method: LobeMethod::Zoa,
        boundaries,
        depth_max_m: f64::INFINITY,
    }
}

/// Spectral radius of the semi-discretization's Floquet matrix at one speed and depth (for
/// checks and maps), `steps` per tooth period.
pub fn sdm_radius(
    modal: &PlanarModal,
    cutting: &Cutting,
    rpm: f64,
    depth: f64,
    steps: usize,
) -> Result<f64, DynamicsError> {
    cutting.validate()?;
    let speed = SpeedMap::new(modal, cutting, rpm, steps.max(4));
    Ok(sdm::multiplier(&speed, depth, rpm)?.norm())
}

/// Result of [`simulate`].
#[derive(Clone, Debug)]
pub struct SimulationResult {
    /// Growth factor of the vibration amplitude per tooth period, measured between the two
    /// halves of the last 40 % of the run (< 1 decays, > 1 grows).
    pub growth_per_period: f64,
    /// The displacement `(x, y)` (m) at the end of each tooth period: a flip (period-doubling)
    /// instability alternates its sign from one period to the next.
    pub period_samples: Vec<[f64; 2]>,
}

/// Integrates the linear milling delay equation of the module docs at `rpm`, depth `a` (m) for
/// `periods` tooth periods with `steps` RK4 steps per period, from a small initial velocity of
/// every mode (module docs).
pub fn simulate(
    modal: &PlanarModal,
    cutting: &Cutting,
    rpm: f64,
    a: f64,
    periods: usize,
    steps: usize,
) -> Result<SimulationResult, DynamicsError> {
    cutting.validate()?;
    if periods < 10 || steps < 20 {
        return Err(DynamicsError::Params {
            name: "simulation",
            reason: format!("need ≥ 10 periods and ≥ 20 steps, got {periods}, {steps}"),
        });
    }
    let nm = modal.omega.len();
    let tau = 60.0 / (rpm * cutting.teeth as f64);
    let h = tau / steps as f64;
    let omega_spindle = rpm * 2.0 * std::f64::consts::PI / 60.0;
    // History of x at the grid points (one period before t = 0 at rest).
    let total = periods * steps;
    let mut hist: Vec<[f64; 2]> = vec![[0.0; 2]; steps + total + 1];
    let x_of = |y: &[f64]| -> [f64; 2] {
        let mut x = [0.0; 2];
        for r in 0..nm {
            x[0] += modal.shapes[r][0] * y[r];
            x[1] += modal.shapes[r][1] * y[r];
        }
        x
    };
    let deriv = |t: f64, y: &[f64], xd: [f64; 2]| -> Vec<f64> {
        let w = cutting.w_matrix(omega_spindle * t);
        let x = x_of(y);
        let dx = [xd[0] - x[0], xd[1] - x[1]];
        let f = [a * (w[0][0] * dx[0] + w[0][1] * dx[1]), a * (w[1][0] * dx[0] + w[1][1] * dx[1])];
        let mut out = vec![0.0; 2 * nm];
        for r in 0..nm {
            let wr = modal.omega[r];
            out[r] = y[nm + r];
            out[nm + r] = -wr * wr * y[r] - 2.0 * modal.zeta[r] * wr * y[nm + r]
                + modal.shapes[r][0] * f[0]
                + modal.shapes[r][1] * f[1];
        }
        out
    };
    let mut y = vec![0.0; 2 * nm];
    for r in 0..nm {
        y[nm + r] = 1e-3 * modal.omega[r].max(1.0) * 1e-6;
    }
    let mut amp: Vec<f64> = Vec::with_capacity(periods);
    let mut samples: Vec<[f64; 2]> = Vec::with_capacity(periods);
    let mut peak = 0.0f64;
    for s in 0..total {
        let t = s as f64 * h;
        let d0 = hist[s];
        let d1 = hist[s + 1];
        let dm = [0.5 * (d0[0] + d1[0]), 0.5 * (d0[1] + d1[1])];
        let k1 = deriv(t, &y, d0);
        let y2: Vec<f64> = y.iter().zip(&k1).map(|(a, k)| a + 0.5 * h * k).collect();
        let k2 = deriv(t + 0.5 * h, &y2, dm);
        let y3: Vec<f64> = y.iter().zip(&k2).map(|(a, k)| a + 0.5 * h * k).collect();
        let k3 = deriv(t + 0.5 * h, &y3, dm);
        let y4: Vec<f64> = y.iter().zip(&k3).map(|(a, k)| a + h * k).collect();
        let k4 = deriv(t + h, &y4, d1);
        for i in 0..y.len() {
            y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        let x = x_of(&y);
        hist[steps + s + 1] = x;
        peak = peak.max((x[0] * x[0] + x[1] * x[1]).sqrt());
        if (s + 1) % steps == 0 {
            samples.push(x);
            amp.push(peak);
            peak = 0.0;
        }
    }
    // Growth between the two halves of the last 40 % of the periods.
    let start = periods - (2 * periods / 5).max(4);
    let mid = (start + periods) / 2;
    let first = amp[start..mid].iter().cloned().fold(0.0, f64::max);
    let second = amp[mid..].iter().cloned().fold(0.0, f64::max);
    let growth = (second / first).powf(1.0 / (periods - mid) as f64);
    Ok(SimulationResult { growth_per_period: growth, period_samples: samples })
}

/// What a workspace stability map shows at one pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChatterSummary {
    /// ZOA absolute (speed-independent) stability limit (m).
    pub absolute_limit_m: f64,
    /// Smallest dynamic stiffness `min_i 1 / max_ω |H_ii(ω)|` over the three translations (N/m).
    pub min_dynamic_stiffness: f64,
}

/// The map quantities at one pose: the ZOA absolute limit of `cutting` in the plane
/// perpendicular to `direction` with feed `feed`, and the smallest dynamic stiffness
/// ([`ToolModal::dynamic_stiffness`]).
pub fn chatter_summary(
    modal: &ToolModal,
    direction: [f64; 3],
    feed: [f64; 3],
    cutting: &Cutting,
) -> Result<ChatterSummary, DynamicsError> {
    cutting.validate()?;
    let planar = PlanarModal::from_tool(modal, direction, feed)?;
    let params = LobeParams { rpm: (1000.0, 2000.0), points: 2, ..Default::default() };
    let lobes = Lobes::compute(&planar, cutting, &params)?;
    let k = modal.dynamic_stiffness()?;
    Ok(ChatterSummary {
        absolute_limit_m: lobes.absolute_limit_m,
        min_dynamic_stiffness: k.iter().cloned().fold(f64::INFINITY, f64::min),
    })
}
