//! The first-order ("updated") semi-discretization of the milling delay equation (Insperger &
//! Stépán, IJNME 61, 2004, §§2–3; the model and its notation in [`super::lobes`]).
//!
//! In modal coordinates `q` (`x = Φ q`), `q̈ + 2ζωq̇ + ω²q = a Φᵀ W(t) (x(t − τ) − x(t))`. The
//! tooth period `τ` is cut into `m` steps `Δt`; on step `i` the coefficient `W` is its mean
//! `W_i` and the delayed displacement is the linear interpolation of its two neighbouring
//! samples `x_{i−m}`, `x_{i−m+1}`. Each step is then a linear ODE with constant coefficients,
//! solved exactly (the exponential of Van Loan's augmented matrix), which gives
//! `y_{i+1} = E_i y_i + (F1_i − F2_i) x_{i−m} + F2_i x_{i−m+1}`, `y = (q, q̇)`. The period map
//! `z ↦ Φ(a) z` acts on `z = (y_0, x_{−1}, …, x_{−m})`; the cut is stable iff its spectral
//! radius is below one.
//!
//! What is computed once per speed and reused for every depth ([`SpeedMap`]): the step
//! means `W_i` and, for the steps with no tooth in the cut (most of them at low immersion),
//! the exact free-vibration step (2×2 per mode, closed form). Per depth only the steps in the
//! cut need the exponential: in the balanced state `(q_r, q̇_r/ω_r)` the step matrix's norm is
//! about `ω Δt` (≤ 1/2 with the default steps), so `exp(P)` and the two integrals of the delayed
//! term, `φ₁(P)Q` and `φ₂(P)Q`, come from their Taylor series without squaring (`2n`-square, `n`
//! modes, instead of the `(2n + 4)`-square augmented matrix).
//!
//! `Φ(a)` is never formed. Its columns for the history samples that no step in the cut reads
//! are zero, so its nonzero eigenvalues are those of its restriction to `y_0` and the samples
//! read (`2n + 2(c + 1)` per stretch of `c` steps in the cut instead of `2n + 2m`; for the
//! one-mode benchmark tool at `a_e/D = 0.05`, 16–30 instead of 86–334); on that reduced map the free stretches are one exact step
//! each ([`SpeedMap::new`]). Its spectral radius comes from an Arnoldi process on the map
//! applied to vectors (`O(c n²)` per application; the small Hessenberg matrix's eigenvalues by
//! the double-shift QR iteration, [`hessenberg_eigenvalues`]), the dominant Ritz pair's residual
//! `‖Φu − μu‖/‖u‖` checked and the Krylov space grown by 4 vectors until it is below
//! `1e-9 (1 + |μ|)`, up to the full dimension (where the Ritz values are the eigenvalues); each
//! check takes the residual from the Arnoldi relation first (no application of the map) and
//! only when that passes, the true residual of the pair returned. The evaluations at one
//! speed (and along a continuation in speed) start from the previous evaluation's dominant
//! Ritz vector mixed with a fixed pseudo-random vector at a tenth (so that a multiplier
//! overtaking the previous dominant one is in the Krylov space), accepted at `1e-11 (1 + |μ|)`:
//! 12–18 Krylov vectors where a random start needs 18–28; its first check four vectors before
//! the count the previous warm start at the speed converged with. The Gram–Schmidt step takes
//! a second pass only where the first removed more than `1 − 1/√2` of the vector's norm; the
//! step matrices and the Krylov basis are buffers of the speed, allocated at its first
//! evaluation.
//!
//! In a full scan of the depths at one speed (many depths, one [`SpeedMap`]) each step in the
//! cut is a polynomial in the depth ([`SpeedMap::prepare_scan`]): the step exponential's
//! truncated Taylor series expanded in `a` once per speed, so that a depth costs sums of
//! matrices (`O(d n²)`) instead of their products (`O(n³)` each); at the low depths of the scan
//! the highest terms, below 1e-17 of the largest, are not summed.
//!
//! The boundary at a speed ([`boundaries`]): the stability is evaluated on a geometric grid of
//! depths, each change between neighbours refined by secant steps on `ln ρ` over `ln a`, each
//! evaluated just beyond the secant root so that the bracket closes ([`solve`]; about three
//! evaluations to 1e-3 against ten for bisection); every crossing is kept (the
//! upper boundary of a stable island above a lobe as well), and classified by the critical
//! multiplier on its unstable side: a real multiplier below −1 is a flip (period-doubling)
//! bifurcation, a complex pair a secondary Hopf bifurcation. Between full scans the caller
//! follows the neighbouring speeds' boundaries instead ([`follow`]: the predicted depth the
//! first point, a Newton step with the slope of `ln ρ` carried from the previous speed, then
//! the same secant steps, within ±3 % of the prediction; a full scan where no change is found
//! there).

// Index loops over small matrices read as the formulas they implement.
#![allow(clippy::needless_range_loop)]

use faer::c64;
#[cfg(test)]
use faer::Mat;

use super::frf::DynamicsError;
use super::lobes::{Cutting, PlanarModal};

/// The kind of loss of stability at a boundary crossing (the critical Floquet multiplier).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Bifurcation {
    /// Secondary Hopf (Neimark–Sacker): a complex pair of multipliers leaves the unit circle;
    /// chatter at a frequency unrelated to the tooth passing.
    Hopf,
    /// Flip (period doubling): a real multiplier passes −1; chatter at half the tooth-passing
    /// frequency (and its odd multiples). Typical of low radial immersion; the zero-order
    /// solution does not see it.
    Flip,
    /// A real multiplier passes +1 (not found in milling; reported if it happens).
    Fold,
}

impl Bifurcation {
    /// `"hopf"`, `"flip"` or `"fold"`.
    pub fn name(self) -> &'static str {
        match self {
            Bifurcation::Hopf => "hopf",
            Bifurcation::Flip => "flip",
            Bifurcation::Fold => "fold",
        }
    }
}

/// A change of stability along the depth at one speed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Crossing {
    /// Axial depth (m) of the boundary.
    pub depth_m: f64,
    /// Going up in depth: `true` if the cut becomes unstable here, `false` if it becomes
    /// stable again (the floor of a stable island above a lobe).
    pub to_unstable: bool,
    /// The critical multiplier's kind (on the unstable side).
    pub kind: Bifurcation,
}

/// Depth-independent part of the period map at one speed.
pub(crate) struct SpeedMap<'a> {
    modal: &'a PlanarModal,
    /// Steps per delay (and the single steps `free`: both read by the unreduced map of the
    /// checks).
    #[cfg_attr(not(test), allow(dead_code))]
    m: usize,
    dt: f64,
    /// Mean `W` on each step; `None` when no tooth is in the cut during the step.
    w: Vec<Option<[[f64; 2]; 2]>>,
    /// Free-vibration step per mode: `[[e11, e12], [e21, e22]]` on `(q_r, q̇_r / s_r)`.
    #[cfg_attr(not(test), allow(dead_code))]
    free: Vec<[[f64; 2]; 2]>,
    /// Balancing scale of each mode's velocity, `s_r = max(ω_r, 1)`.
    scale: Vec<f64>,
    /// The history samples the cut reads, `k` of `x_{−k}` ascending (`1 ≤ k ≤ m`): the other
    /// history coordinates of `z` have zero columns in `Φ`, so that `Φ`'s nonzero eigenvalues
    /// are those of its restriction to `y_0` and these samples (the reduced state).
    used: Vec<usize>,
    /// One period of the reduced map, in order.
    ops: Vec<Op>,
    /// For each step, its index among the steps in the cut (`usize::MAX` if free).
    cut_slot: Vec<usize>,
    /// The number of steps in the cut.
    n_cut: usize,
    /// The last evaluated depth's dominant Ritz vector (empty before the first).
    warm: std::cell::RefCell<Vec<f64>>,
    /// Buffers of the evaluations at this speed (step matrices, Krylov basis), allocated at
    /// the first and reused.
    scratch: std::cell::RefCell<Scratch>,
    /// The steps in the cut as polynomials in the depth ([`SpeedMap::prepare_scan`]; empty
    /// until then).
    poly: std::cell::OnceCell<Vec<Option<PolyStep>>>,
}

/// A piece of the reduced period map (see [`SpeedMap::used`]).
enum Op {
    /// Store `x = Φ y` (the present state) as the new history sample in reduced slot `slot`.
    Record(usize),
    /// The `c`-th step in the cut, the delayed samples `x_{i−m}` in slot `d0` and `x_{i−m+1}`
    /// in slot `d1` (`None`: it is `x_0 = Φ y_0`).
    Cut { c: usize, d0: usize, d1: Option<usize> },
    /// Free vibration over consecutive steps with no tooth in the cut and no sample recorded:
    /// the exact step per mode.
    Free(Vec<[[f64; 2]; 2]>),
}

/// Exact step of `q̈ + 2ζω q̇ + ω² q = 0` over `h`.
fn free_step(omega: f64, zeta: f64, h: f64) -> [[f64; 2]; 2] {
    // exp([[0, 1], [−ω², −2ζω]] h) = e^{−σh} (I cs + (A + σ I) sn), σ = ζω, with
    // cs, sn the cosine and sine (or their hyperbolic / limit forms) of ω_d h over ω_d.
    let sigma = zeta * omega;
    let disc = omega * omega * (1.0 - zeta * zeta);
    let (cs, sn) = if disc > 1e-12 * omega * omega {
        let wd = disc.sqrt();
        ((wd * h).cos(), (wd * h).sin() / wd)
    } else if disc < -1e-12 * omega * omega {
        let wd = (-disc).sqrt();
        ((wd * h).cosh(), (wd * h).sinh() / wd)
    } else {
        (1.0, h)
    };
    let e = (-sigma * h).exp();
    [[e * (cs + sigma * sn), e * sn], [-e * omega * omega * sn, e * (cs - sigma * sn)]]
}

/// The mean of `W` over `[t0, t0 + dt]` (20 samples: the cut's entry and exit fall inside
/// steps); `None` if no sample is in the cut.
fn mean_w(cutting: &Cutting, t0: f64, dt: f64, omega_spindle: f64) -> Option<[[f64; 2]; 2]> {
    let samples = 20;
    let angles = cutting.angles();
    let mut w = [[0.0; 2]; 2];
    let mut any = false;
    for s in 0..samples {
        let t = t0 + dt * (s as f64 + 0.5) / samples as f64;
        let ws = cutting.w_matrix_between(omega_spindle * t, angles);
        for a in 0..2 {
            for b in 0..2 {
                any |= ws[a][b] != 0.0;
                w[a][b] += ws[a][b] / samples as f64;
            }
        }
    }
    any.then_some(w)
}

impl<'a> SpeedMap<'a> {
    /// The map's depth-independent part at `rpm` with `m` steps per tooth period.
    pub(crate) fn new(modal: &'a PlanarModal, cutting: &Cutting, rpm: f64, m: usize) -> Self {
        let omega_spindle = rpm * 2.0 * std::f64::consts::PI / 60.0;
        // The delay is the tooth period; the coefficients repeat with it.
        let tau = 60.0 / (rpm * cutting.teeth as f64);
        let dt = tau / m as f64;
        let w = (0..m).map(|i| mean_w(cutting, i as f64 * dt, dt, omega_spindle)).collect();
        let scale: Vec<f64> = modal.omega.iter().map(|w| w.max(1.0)).collect();
        let free_over = |h: f64| -> Vec<[[f64; 2]; 2]> {
            (0..modal.omega.len())
                .map(|r| {
                    let f = free_step(modal.omega[r], modal.zeta[r], h);
                    let s = scale[r];
                    [[f[0][0], f[0][1] * s], [f[1][0] / s, f[1][1]]]
                })
                .collect()
        };
        let free = free_over(dt);
        let w: Vec<Option<[[f64; 2]; 2]>> = w;
        // Step i reads x_{i−m} (k = m − i) and x_{i−m+1} (k = m − i − 1; 0 is x_0 = Φ y_0).
        let mut read = vec![false; m + 1];
        for i in (0..m).filter(|&i| w[i].is_some()) {
            read[m - i] = true;
            read[m - i - 1] = true;
        }
        let used: Vec<usize> = (1..=m).filter(|&k| read[k]).collect();
        let mut slot = vec![usize::MAX; m + 1];
        for (j, &k) in used.iter().enumerate() {
            slot[k] = j;
        }
        let mut cut_slot = vec![usize::MAX; m];
        let mut n_cut = 0;
        for i in (0..m).filter(|&i| w[i].is_some()) {
            cut_slot[i] = n_cut;
            n_cut += 1;
        }
        let mut ops = Vec::new();
        let mut pending = 0usize;
        let flush = |ops: &mut Vec<Op>, pending: &mut usize| {
            if *pending > 0 {
                ops.push(Op::Free(if *pending == 1 {
                    free.clone()
                } else {
                    free_over(*pending as f64 * dt)
                }));
                *pending = 0;
            }
        };
        for i in 0..m {
            // The new sample x_i is next period's x_{i−m}: k = m − i.
            if read[m - i] {
                flush(&mut ops, &mut pending);
                ops.push(Op::Record(slot[m - i]));
            }
            if w[i].is_some() {
                flush(&mut ops, &mut pending);
                let k1 = m - i - 1;
                let c = cut_slot[i];
                ops.push(Op::Cut { c, d0: slot[m - i], d1: (k1 > 0).then(|| slot[k1]) });
            } else {
                pending += 1;
            }
        }
        flush(&mut ops, &mut pending);
        SpeedMap {
            modal,
            m,
            dt,
            w,
            free,
            scale,
            used,
            ops,
            cut_slot,
            n_cut,
            warm: Default::default(),
            scratch: Default::default(),
            poly: Default::default(),
        }
    }

    /// Starts the next evaluation's eigen iteration from `v` (a neighbouring speed's
    /// dominant vector; ignored if its dimension differs).
    pub(crate) fn set_warm(&self, v: Vec<f64>) {
        *self.warm.borrow_mut() = v;
    }

    /// The last evaluation's dominant vector (empty if none).
    pub(crate) fn take_warm(&self) -> Vec<f64> {
        std::mem::take(&mut *self.warm.borrow_mut())
    }

    /// The map at depth `a` (m) with its own buffers (for checks; [`SpeedMap::fill`]).
    #[cfg(test)]
    pub(crate) fn at_depth(&self, a: f64) -> DepthMap<'_> {
        let mut mats = StepMats::default();
        self.fill(a, &mut mats, &mut None);
        DepthMap { speed: self, mats }
    }

    /// The step matrices at depth `a` (m) into `mats` (resized), in the balanced state
    /// `y = (q_r, q̇_r / ω_r)` (the same multipliers; the step matrices' entries then scale
    /// with `ω Δt`, not `ω² Δt`, so that their exponential needs no squaring); `exp` the direct
    /// exponential's buffers, made at the first use.
    fn fill(&self, a: f64, mats: &mut StepMats, exp: &mut Option<StepExp>) {
        let nm = self.modal.omega.len();
        let n2 = 2 * nm;
        let nn = n2 * n2;
        let phi = &self.modal.shapes;
        let h = self.dt;
        mats.e.resize(self.n_cut * nn, 0.0);
        mats.g1.resize(self.n_cut * n2, [0.0; 2]);
        mats.g2.resize(self.n_cut * n2, [0.0; 2]);
        let poly = self.poly.get();
        for (i, w) in self.w.iter().enumerate() {
            let Some(w) = w else { continue };
            let c = self.cut_slot[i];
            let e = &mut mats.e[c * nn..(c + 1) * nn];
            let g1 = &mut mats.g1[c * n2..(c + 1) * n2];
            let g2 = &mut mats.g2[c * n2..(c + 1) * n2];
            if let Some(ps) = poly.and_then(|v| v[i].as_ref()) {
                if a <= ps.a_cap {
                    ps.at(a, e, g1, g2);
                    continue;
                }
            }
            let work = exp.get_or_insert_with(|| StepExp::new(n2));
            // P = Ã Δt, Q = B̃ Δt in the balanced state; B = a Φᵀ W (nm × 2), the
            // present-state coupling −B Φ.
            let (p, q) = (&mut work.p, &mut work.q);
            p.iter_mut().for_each(|v| *v = 0.0);
            for r in 0..nm {
                let b_q: [f64; 2] =
                    std::array::from_fn(|c| a * (phi[r][0] * w[0][c] + phi[r][1] * w[1][c]));
                let wr = self.modal.omega[r];
                let sr = self.scale[r];
                p[r * n2 + nm + r] = sr * h;
                p[(nm + r) * n2 + r] = -wr * wr / sr * h;
                p[(nm + r) * n2 + nm + r] = -2.0 * self.modal.zeta[r] * wr * h;
                for s in 0..nm {
                    let k = b_q[0] * phi[s][0] + b_q[1] * phi[s][1];
                    p[(nm + r) * n2 + s] -= k / sr * h;
                }
                for c in 0..2 {
                    q[r][c] = 0.0;
                    q[nm + r][c] = b_q[c] / sr * h;
                }
            }
            work.run(e, g1, g2);
        }
    }

    /// The steps in the cut that [`SpeedMap::prepare_scan`] made polynomials (for checks).
    #[cfg(test)]
    pub(crate) fn polynomial_steps(&self) -> usize {
        self.poly.get().map_or(0, |v| v.iter().filter(|p| p.is_some()).count())
    }

    /// Before many depths up to `a_max` (a full scan): each step in the cut as a polynomial
    /// in the depth ([`PolyStep`]), so that a depth costs sums of matrices instead of
    /// products.
    pub(crate) fn prepare_scan(&self, a_max: f64) {
        self.poly.get_or_init(|| {
            self.w.iter().map(|w| w.and_then(|w| PolyStep::new(self, &w, a_max))).collect()
        });
    }
}

/// One step in the cut with the depth `a` as the variable: the exponent `P(a) = P₀ + a P₁`
/// (`P₀` the free modes, block-diagonal; `P₁ = −U Φ̃ᵀ` of rank 2, `U` the step's `Φᵀ W Δt` in
/// the balanced velocities, `Φ̃` the shapes on the displacements) and `Q(a) = a U`. The
/// Taylor series of [`StepExp`] truncated at degree `d` is a polynomial of degree `d` in `a`:
/// `E(a) = Σ_j a^j E_j`, and `F1`, `F2` of degree `d + 1` (`a^0` absent). Its coefficients come
/// from `T_k = P(a)^k / k! = Σ_j a^j T_{k,j}`, `T_{k,j} = (P₀ T_{k−1,j} + P₁ T_{k−1,j−1}) / k`
/// (each product `O(n²)`: `P₀` has three entries per mode, `P₁` rank 2), and
/// `P(a)^k U = Σ_j a^j R_{k,j}` likewise. `d` is chosen as in [`StepExp`] for the bound
/// `ν₀ + a ν₁ ≥ ‖P(a)‖₁` at the highest depth `a_cap` it serves (the scan's top, or where the
/// bound reaches 1/2: deeper, the direct exponential); every term of the sum is bounded by the
/// same series, so no cancellation between them: the same accuracy as the direct series.
struct PolyStep {
    n: usize,
    /// The highest depth served.
    a_cap: f64,
    /// `E_j`, `j = 0 … d`, each `n × n` row-major.
    e: Vec<Vec<f64>>,
    /// Coefficients of `a^{j+1}` of `F1` and `F2`, `j = 0 … d`.
    f1: Vec<Vec<[f64; 2]>>,
    f2: Vec<Vec<[f64; 2]>>,
    /// The largest entry of each `E_j`, and of each pair `F1`, `F2` coefficients: at a depth
    /// where the last terms `a^j E_j` are below 1e-17 of the largest, they are not summed.
    e_max: Vec<f64>,
    f_max: Vec<f64>,
}

impl PolyStep {
    fn new(speed: &SpeedMap, w: &[[f64; 2]; 2], a_max: f64) -> Option<Self> {
        let modal = speed.modal;
        let nm = modal.omega.len();
        let n = 2 * nm;
        let h = speed.dt;
        let phi = &modal.shapes;
        // U on the velocity rows (per unit depth): (Φᵀ W)_r / s_r Δt.
        let u: Vec<[f64; 2]> = (0..nm)
            .map(|r| {
                let sr = speed.scale[r];
                std::array::from_fn(|c| (phi[r][0] * w[0][c] + phi[r][1] * w[1][c]) / sr * h)
            })
            .collect();
        // P₀'s entries per mode: (r, nm + r) = s h, (nm + r, r) = −ω²/s h,
        // (nm + r, nm + r) = −2ζω h.
        let p0: Vec<[f64; 3]> = (0..nm)
            .map(|r| {
                let (wr, sr) = (modal.omega[r], speed.scale[r]);
                [sr * h, -wr * wr / sr * h, -2.0 * modal.zeta[r] * wr * h]
            })
            .collect();
        let nu0 = (0..nm)
            .map(|r| p0[r][1].abs().max(p0[r][0].abs() + p0[r][2].abs()))
            .fold(0.0, f64::max);
        let nu1 = (0..nm)
            .map(|s| (0..nm).map(|r| (u[r][0] * phi[s][0] + u[r][1] * phi[s][1]).abs()).sum())
            .fold(0.0, f64::max);
        if nu0 >= 0.5 {
            return None;
        }
        let a_cap = if nu1 > 0.0 { a_max.min((0.5 - nu0) / nu1) } else { a_max };
        if a_cap.is_nan() || a_cap <= 0.0 {
            return None;
        }
        let nu = nu0 + a_cap * nu1;
        let mut d = 1usize;
        let mut bound = nu * nu / 2.0;
        while bound > 1e-16 && d < 20 {
            d += 1;
            bound *= nu / (d + 1) as f64;
        }
        // out = P₀ x (cols columns, row-major n × cols).
        let p0_mul = |x: &[f64], cols: usize, out: &mut [f64]| {
            for r in 0..nm {
                let [a, b, c] = p0[r];
                for k in 0..cols {
                    out[r * cols + k] = a * x[(nm + r) * cols + k];
                    out[(nm + r) * cols + k] = b * x[r * cols + k] + c * x[(nm + r) * cols + k];
                }
            }
        };
        // out += P₁ x = −U (Φ̃ᵀ x).
        let p1_add = |x: &[f64], cols: usize, out: &mut [f64]| {
            let mut t = vec![[0.0; 2]; cols];
            for s in 0..nm {
                for k in 0..cols {
                    let v = x[s * cols + k];
                    t[k][0] += phi[s][0] * v;
                    t[k][1] += phi[s][1] * v;
                }
            }
            for r in 0..nm {
                for k in 0..cols {
                    out[(nm + r) * cols + k] -= u[r][0] * t[k][0] + u[r][1] * t[k][1];
                }
            }
        };
        let nn = n * n;
        let mut e = vec![vec![0.0; nn]; d + 1];
        let mut t_prev: Vec<Vec<f64>> = vec![vec![0.0; nn]];
        for i in 0..n {
            t_prev[0][i * n + i] = 1.0;
            e[0][i * n + i] = 1.0;
        }
        // R_{0,0} = U (n × 2 row-major).
        let mut r_prev: Vec<Vec<f64>> = vec![vec![0.0; 2 * n]];
        for r in 0..nm {
            r_prev[0][2 * (nm + r)] = u[r][0];
            r_prev[0][2 * (nm + r) + 1] = u[r][1];
        }
        let mut f1 = vec![vec![[0.0; 2]; n]; d + 1];
        let mut f2 = vec![vec![[0.0; 2]; n]; d + 1];
        let mut fact = 1.0f64; // k!
        let add_r = |r_k: &[Vec<f64>],
                     k: usize,
                     fact: f64,
                     f1: &mut [Vec<[f64; 2]>],
                     f2: &mut [Vec<[f64; 2]>]| {
            let (c1, c2) =
                (1.0 / (fact * (k + 1) as f64), 1.0 / (fact * ((k + 1) * (k + 2)) as f64));
            for (j, rj) in r_k.iter().enumerate() {
                for i in 0..n {
                    for c in 0..2 {
                        f1[j][i][c] += c1 * rj[2 * i + c];
                        f2[j][i][c] += c2 * rj[2 * i + c];
                    }
                }
            }
        };
        add_r(&r_prev, 0, fact, &mut f1, &mut f2);
        let (mut t_next, mut r_next): (Vec<Vec<f64>>, Vec<Vec<f64>>) = (Vec::new(), Vec::new());
        for k in 1..=d {
            fact *= k as f64;
            t_next.resize_with(k + 1, || vec![0.0; nn]);
            r_next.resize_with(k + 1, || vec![0.0; 2 * n]);
            for j in 0..=k {
                let (tj, rj) = (&mut t_next[j], &mut r_next[j]);
                if j < k {
                    p0_mul(&t_prev[j], n, tj);
                    p0_mul(&r_prev[j], 2, rj);
                } else {
                    tj.iter_mut().for_each(|x| *x = 0.0);
                    rj.iter_mut().for_each(|x| *x = 0.0);
                }
                if j > 0 {
                    p1_add(&t_prev[j - 1], n, tj);
                    p1_add(&r_prev[j - 1], 2, rj);
                }
                let inv = 1.0 / k as f64;
                tj.iter_mut().for_each(|x| *x *= inv);
                for (o, x) in e[j].iter_mut().zip(tj.iter()) {
                    *o += x;
                }
            }
            // F terms of degree k in P reach a^{j+1} for j ≤ k ≤ d.
            add_r(&r_next, k, fact, &mut f1, &mut f2);
            std::mem::swap(&mut t_prev, &mut t_next);
            std::mem::swap(&mut r_prev, &mut r_next);
        }
        let largest = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let e_max = e.iter().map(|ej| largest(ej)).collect();
        let f_max = f1
            .iter()
            .zip(&f2)
            .map(|(a, b)| largest(a.as_flattened()).max(largest(b.as_flattened())))
            .collect();
        Some(PolyStep { n, a_cap, e, f1, f2, e_max, f_max })
    }

    /// The step at depth `a` (`≤ a_cap`), by Horner's rule in `a`, into `e`, `g1`, `g2`.
    fn at(&self, a: f64, e: &mut [f64], g1: &mut [[f64; 2]], g2: &mut [[f64; 2]]) {
        let n = self.n;
        // The highest degree whose term is not below 1e-17 of the largest (the coefficients
        // are those of the same series, each bounded by its terms).
        let top = |max: &[f64], a0: f64| {
            let (mut pw, mut terms) = (a0, [0.0f64; 24]);
            for (t, m) in terms.iter_mut().zip(max) {
                *t = pw * m;
                pw *= a;
            }
            let big = terms.iter().fold(0.0f64, |x, &y| x.max(y));
            (0..max.len()).rev().find(|&j| terms[j] > 1e-17 * big).unwrap_or(0)
        };
        let d = top(&self.e_max, 1.0);
        e.copy_from_slice(&self.e[d]);
        for j in (0..d).rev() {
            for (o, x) in e.iter_mut().zip(&self.e[j]) {
                *o = *o * a + x;
            }
        }
        let d = top(&self.f_max, a);
        for i in 0..n {
            for c in 0..2 {
                let (mut v1, mut v2) = (0.0, 0.0);
                for j in (0..=d).rev() {
                    v1 = v1 * a + self.f1[j][i][c];
                    v2 = v2 * a + self.f2[j][i][c];
                }
                // The coefficients are of a^{j+1}.
                let (f1, f2) = (v1 * a, v2 * a);
                g1[i][c] = f1 - f2;
                g2[i][c] = f2;
            }
        }
    }
}

/// `E = exp(P)`, `F1 = φ₁(P) Q`, `F2 = φ₂(P) Q` (the top row of the exponential of Van Loan's
/// augmented matrix `[[P, Q, 0], [0, 0, I], [0, 0, 0]]`): by their Taylor series when
/// `‖P‖₁ ≤ 1/2` (truncated where the first neglected term's bound `‖P‖₁^{d+1}/(d+1)!` is below
/// 1e-16; `exp` by Paterson–Stockmeyer, about `2√d` products), otherwise by scaling and squaring of the augmented
/// matrix.
struct StepExp {
    n: usize,
    p: Vec<f64>,
    q: Vec<[f64; 2]>,
    tmp: Vec<f64>,
    aug: Expm,
    /// `1/k!`, `k ≤ 20`.
    coef: Vec<f64>,
    /// `I, P, P², …` of Paterson–Stockmeyer.
    powers: Vec<Vec<f64>>,
    tq: Vec<[f64; 2]>,
    next: Vec<[f64; 2]>,
    f1: Vec<[f64; 2]>,
    f2: Vec<[f64; 2]>,
}

impl StepExp {
    fn new(n: usize) -> Self {
        StepExp {
            n,
            p: vec![0.0; n * n],
            q: vec![[0.0; 2]; n],
            tmp: vec![0.0; n * n],
            aug: Expm::new(n + 4),
            coef: std::iter::successors(Some((0usize, 1.0f64)), |&(k, c)| {
                Some((k + 1, c / (k + 1) as f64))
            })
            .take(21)
            .map(|(_, c)| c)
            .collect(),
            powers: Vec::new(),
            tq: vec![[0.0; 2]; n],
            next: vec![[0.0; 2]; n],
            f1: vec![[0.0; 2]; n],
            f2: vec![[0.0; 2]; n],
        }
    }

    /// The step into `e` (`n × n`), `g1 = F1 − F2`, `g2 = F2`.
    fn run(&mut self, e: &mut [f64], g1: &mut [[f64; 2]], g2: &mut [[f64; 2]]) {
        let n = self.n;
        let nu = Expm::norm1(n, &self.p);
        let (f1, f2) = (&mut self.f1, &mut self.f2);
        if nu <= 0.5 {
            // Degree d of the truncated series: the first neglected term's bound
            // ν^{d+1}/(d+1)! below 1e-16 (d ≤ 13 at ν = 1/2; 7 at ν = 0.1).
            let mut d = 1usize;
            let mut bound = nu * nu / 2.0;
            while bound > 1e-16 && d < 20 {
                d += 1;
                bound *= nu / (d + 1) as f64;
            }
            // E = Σ_{k≤d} P^k / k! by Paterson–Stockmeyer: the powers P..P^s, then Horner in
            // P^s over blocks of s terms (s − 1 + ⌊d/s⌋ products instead of d − 1).
            let s = ((d + 1) as f64).sqrt().ceil() as usize;
            let coef = &self.coef;
            // P^k = P · P^{k−1}: P on the left, whose zeros (most of its top half) the
            // product skips.
            let powers = &mut self.powers;
            while powers.len() < s + 1 {
                powers.push(vec![0.0; n * n]);
            }
            powers[0].iter_mut().for_each(|v| *v = 0.0);
            for i in 0..n {
                powers[0][i * n + i] = 1.0;
            }
            powers[1].copy_from_slice(&self.p);
            for k in 2..=s {
                let (done, rest) = powers.split_at_mut(k);
                Expm::mul(n, &self.p, &done[k - 1], &mut rest[0]);
            }
            let powers = &self.powers;
            let blocks = d / s;
            // acc = B_blocks, then acc ← acc P^s + B_j for j = blocks − 1 … 0, where
            // B_j = Σ_{i<s} c_{sj+i} P^i (the last block's terms up to d only).
            let block = |j: usize, out: &mut [f64]| {
                for i in 0..s {
                    let k = s * j + i;
                    if k > d {
                        break;
                    }
                    for (o, p) in out.iter_mut().zip(&powers[i]) {
                        *o += coef[k] * p;
                    }
                }
            };
            e.iter_mut().for_each(|v| *v = 0.0);
            block(blocks, e);
            for j in (0..blocks).rev() {
                Expm::mul(n, e, &powers[s], &mut self.tmp);
                e.copy_from_slice(&self.tmp);
                block(j, e);
            }
            // F1 = Σ P^j Q / (j+1)!, F2 = Σ P^j Q / (j+2)! (two columns: matrix–vector
            // products), to the same degree.
            let (tq, next) = (&mut self.tq, &mut self.next);
            tq.copy_from_slice(&self.q); // P^j Q
            f1.iter_mut().chain(f2.iter_mut()).for_each(|v| *v = [0.0; 2]);
            for j in 0..=d {
                let (c1, c2) = (coef[j] / (j + 1) as f64, coef[j] / ((j + 1) * (j + 2)) as f64);
                for r in 0..n {
                    for c in 0..2 {
                        f1[r][c] += c1 * tq[r][c];
                        f2[r][c] += c2 * tq[r][c];
                    }
                }
                for r in 0..n {
                    let row = &self.p[r * n..(r + 1) * n];
                    let mut v = [0.0; 2];
                    for (k, &prk) in row.iter().enumerate() {
                        if prk != 0.0 {
                            v[0] += prk * tq[k][0];
                            v[1] += prk * tq[k][1];
                        }
                    }
                    next[r] = v;
                }
                std::mem::swap(tq, next);
            }
        } else {
            let big = n + 4;
            let x = &mut self.aug.x;
            x.iter_mut().for_each(|v| *v = 0.0);
            for r in 0..n {
                for c in 0..n {
                    x[r * big + c] = self.p[r * n + c];
                }
                for c in 0..2 {
                    x[r * big + n + c] = self.q[r][c];
                }
            }
            for c in 0..2 {
                x[(n + c) * big + n + 2 + c] = 1.0;
            }
            let x = self.aug.run();
            for r in 0..n {
                for c in 0..n {
                    e[r * n + c] = x[r * big + c];
                }
                for c in 0..2 {
                    f1[r][c] = x[r * big + n + c];
                    f2[r][c] = x[r * big + n + 2 + c];
                }
            }
        }
        for r in 0..n {
            for c in 0..2 {
                g1[r][c] = f1[r][c] - f2[r][c];
                g2[r][c] = f2[r][c];
            }
        }
    }
}

/// The steps in the cut at one depth, the `c`-th `y ← E y + G1 x_{i−m} + G2 x_{i−m+1}`:
/// `E` at `e[c n² ..]` (row-major), `G1`, `G2` at `g1[c n ..]`, `g2[c n ..]` (`n` = 2 × modes).
#[derive(Default)]
struct StepMats {
    e: Vec<f64>,
    g1: Vec<[f64; 2]>,
    g2: Vec<[f64; 2]>,
}

/// The period map at one speed and depth, applied to vectors.
pub(crate) struct DepthMap<'a> {
    speed: &'a SpeedMap<'a>,
    mats: StepMats,
}

impl DepthMap<'_> {
    /// Dimension of the reduced state `(y_0, x_{−k} for k in` [`SpeedMap::used`]`)`.
    pub(crate) fn dim(&self) -> usize {
        2 * self.speed.modal.omega.len() + 2 * self.speed.used.len()
    }

    /// `out = Φ_r z` (the reduced map); `y`, `t` scratch of `2n`.
    fn apply(&self, z: &[f64], out: &mut [f64], y: &mut [f64], t: &mut [f64]) {
        let nm = self.speed.modal.omega.len();
        let n2 = 2 * nm;
        let phi = &self.speed.modal.shapes;
        let x_of = |y: &[f64]| {
            let mut xi = [0.0; 2];
            for r in 0..nm {
                xi[0] += phi[r][0] * y[r];
                xi[1] += phi[r][1] * y[r];
            }
            xi
        };
        let hist = |j: usize| [z[n2 + 2 * j], z[n2 + 2 * j + 1]];
        y.copy_from_slice(&z[..n2]);
        let x0 = x_of(y);
        for op in &self.speed.ops {
            match op {
                Op::Record(j) => {
                    let xi = x_of(y);
                    out[n2 + 2 * j] = xi[0];
                    out[n2 + 2 * j + 1] = xi[1];
                }
                Op::Free(f) => {
                    for r in 0..nm {
                        let f = &f[r];
                        let (q, v) = (y[r], y[nm + r]);
                        y[r] = f[0][0] * q + f[0][1] * v;
                        y[nm + r] = f[1][0] * q + f[1][1] * v;
                    }
                }
                Op::Cut { c, d0, d1 } => {
                    let e = &self.mats.e[c * n2 * n2..(c + 1) * n2 * n2];
                    let g1 = &self.mats.g1[c * n2..(c + 1) * n2];
                    let g2 = &self.mats.g2[c * n2..(c + 1) * n2];
                    let d0 = hist(*d0);
                    let d1 = d1.map_or(x0, hist);
                    for r in 0..n2 {
                        let row = &e[r * n2..(r + 1) * n2];
                        let mut v = 0.0;
                        for c in 0..n2 {
                            v += row[c] * y[c];
                        }
                        v += g1[r][0] * d0[0] + g1[r][1] * d0[1];
                        v += g2[r][0] * d1[0] + g2[r][1] * d1[1];
                        t[r] = v;
                    }
                    y.copy_from_slice(&t[..n2]);
                }
            }
        }
        out[..n2].copy_from_slice(y);
    }

    /// The full period map `Φ` on `z = (y_0, x_{−1}, …, x_{−m})` (dimension `2n + 2m`),
    /// step by step with no reduction, formed explicitly (columns `Φ e_j`), for checks.
    #[cfg(test)]
    pub(crate) fn full_matrix(&self) -> Mat<f64> {
        let nm = self.speed.modal.omega.len();
        let n2 = 2 * nm;
        let m = self.speed.m;
        let phi = &self.speed.modal.shapes;
        let n = n2 + 2 * m;
        let mut out = Mat::<f64>::zeros(n, n);
        for j in 0..n {
            let mut z = vec![0.0; n];
            z[j] = 1.0;
            // x[k + m] = x_k, k = −m..m; history slot h holds x_{−1−h}.
            let mut x = vec![[0.0; 2]; 2 * m + 1];
            for h in 0..m {
                x[m - 1 - h] = [z[n2 + 2 * h], z[n2 + 2 * h + 1]];
            }
            let mut y = z[..n2].to_vec();
            for i in 0..m {
                let mut xi = [0.0; 2];
                for r in 0..nm {
                    xi[0] += phi[r][0] * y[r];
                    xi[1] += phi[r][1] * y[r];
                }
                x[m + i] = xi;
                let mut t = vec![0.0; n2];
                match self.speed.cut_slot[i] {
                    usize::MAX => {
                        for r in 0..nm {
                            let f = &self.speed.free[r];
                            t[r] = f[0][0] * y[r] + f[0][1] * y[nm + r];
                            t[nm + r] = f[1][0] * y[r] + f[1][1] * y[nm + r];
                        }
                    }
                    cs => {
                        let (d0, d1) = (x[i], x[i + 1]);
                        let e = &self.mats.e[cs * n2 * n2..(cs + 1) * n2 * n2];
                        let (g1, g2) = (&self.mats.g1[cs * n2..], &self.mats.g2[cs * n2..]);
                        for r in 0..n2 {
                            let mut v = 0.0;
                            for c in 0..n2 {
                                v += e[r * n2 + c] * y[c];
                            }
                            v += g1[r][0] * d0[0] + g1[r][1] * d0[1];
                            v += g2[r][0] * d1[0] + g2[r][1] * d1[1];
                            t[r] = v;
                        }
                    }
                }
                y = t;
            }
            for i in 0..n2 {
                out[(i, j)] = y[i];
            }
            for h in 0..m {
                let v = x[2 * m - 1 - h];
                out[(n2 + 2 * h, j)] = v[0];
                out[(n2 + 2 * h + 1, j)] = v[1];
            }
        }
        out
    }

    /// The dominant Floquet multiplier (largest modulus), from an Arnoldi process with its
    /// residual checked (module docs).
    #[cfg(test)]
    pub(crate) fn dominant_multiplier(&self, rpm: f64) -> Result<c64, DynamicsError> {
        self.dominant(rpm, None, &mut Krylov::default())
    }

    /// [`DepthMap::dominant_multiplier`]; its Ritz vector (real and imaginary parts added,
    /// unit norm) left in `kr.u`; the Arnoldi process started from `warm` (a neighbouring
    /// depth's vector) mixed with the fixed pseudo-random vector if given.
    fn dominant(
        &self,
        rpm: f64,
        warm: Option<&[f64]>,
        kr: &mut Krylov,
    ) -> Result<c64, DynamicsError> {
        let n = self.dim();
        // A warm start stops at its first passing check with fewer Krylov vectors: its
        // residual must be below 1e-11 (1 + |μ|) so that its value is as converged as a
        // random start's at 1e-9 (the boundaries then agree to 3e-10, measured); if it does
        // not get there, the random start.
        if let Some(w) = warm.filter(|w| w.len() == n) {
            if let Some(found) = self.arnoldi(rpm, Some(w), 1e-11, kr)? {
                return Ok(found);
            }
        }
        self.arnoldi(rpm, None, 1e-9, kr)?.ok_or_else(|| DynamicsError::Params {
            name: "semi-discretization",
            reason: format!(
                "the Floquet multipliers at {rpm} rpm did not converge (Arnoldi residual above \
                 tolerance at the full dimension {n})"
            ),
        })
    }

    /// The Arnoldi process of [`DepthMap::dominant`] from `warm` (or the random vector) with
    /// residual tolerance `tol` relative to `1 + |μ|`; `None` if it is not reached at the full
    /// dimension.
    fn arnoldi(
        &self,
        rpm: f64,
        warm: Option<&[f64]>,
        tol: f64,
        kr: &mut Krylov,
    ) -> Result<Option<c64>, DynamicsError> {
        let n = self.dim();
        let n2 = 2 * self.speed.modal.omega.len();
        // Krylov vectors before the first check: from a random start enough for the dominant
        // Ritz pair of the maps measured to converge (18–20 with 5 modes); from a warm start
        // four fewer than the previous warm start at this speed converged with (at least 8;
        // 12–18 are needed on the TriMule and the benchmark tool): a failed check costs the
        // small eigenproblem, as much as about ten more Krylov vectors at these sizes. Then a
        // check every 4 more (its residual from the Arnoldi relation first, no application of
        // the map). The checks stay at 8, 12, 16, …: a pair accepted at another dimension
        // differs in its last digits (about 1e-11 in the boundaries, measured).
        let k0 = n.min(if warm.is_some() {
            kr.last_k.saturating_sub(4).max(8)
        } else {
            16.max(4 * self.speed.modal.omega.len() + 8)
        });
        // A fixed pseudo-random start (reproducible runs).
        kr.v.clear();
        kr.h.clear();
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        kr.v.extend((0..n).map(|_| {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        }));
        let norm = dot(&kr.v, &kr.v).sqrt();
        kr.v.iter_mut().for_each(|x| *x /= norm);
        if let Some(wv) = warm {
            // The random vector mixed in at a tenth keeps every eigen-direction in the
            // Krylov space (a multiplier that overtakes the previous dominant one is found).
            let eta = 0.1;
            kr.v.iter_mut().zip(wv).for_each(|(s, w)| *s = w + eta * *s);
            let norm = dot(&kr.v, &kr.v).sqrt();
            kr.v.iter_mut().for_each(|x| *x /= norm);
        }
        kr.w.resize(n, 0.0);
        kr.y.resize(n2, 0.0);
        kr.t.resize(n2, 0.0);
        let mut check_at = k0;
        let mut j = 0;
        let mut h_max = 0.0f64;
        loop {
            self.apply(&kr.v[j * n..(j + 1) * n], &mut kr.w, &mut kr.y, &mut kr.t);
            // Column j of H (length j + 2) at j (j + 3) / 2.
            let off = kr.h.len();
            kr.h.resize(off + j + 2, 0.0);
            // Modified Gram–Schmidt, and a second pass (re-orthogonalisation) where the
            // first removed more than 1 − 1/√2 of the norm (Daniel, Gragg, Kaufman & Stewart,
            // Math. Comp. 30, 1976; as in ARPACK): below that the first pass is orthogonal to
            // round-off.
            let norm0 = dot(&kr.w, &kr.w).sqrt();
            let mut beta = norm0;
            for pass in 0..2 {
                for i in 0..=j {
                    let vi = &kr.v[i * n..(i + 1) * n];
                    let d = dot(vi, &kr.w);
                    kr.h[off + i] += d;
                    kr.w.iter_mut().zip(vi).for_each(|(x, y)| *x -= d * y);
                }
                beta = dot(&kr.w, &kr.w).sqrt();
                if pass == 0 && beta > std::f64::consts::FRAC_1_SQRT_2 * norm0 {
                    break;
                }
            }
            kr.h[off + j + 1] = beta;
            h_max = kr.h[off..].iter().fold(h_max, |a, b| a.max(b.abs()));
            j += 1;
            let breakdown = beta <= 1e-13 * h_max;
            if j == check_at || j == n || breakdown {
                if let Some(found) = self.ritz_check(j, beta, kr, rpm, tol)? {
                    if warm.is_some() {
                        kr.last_k = j;
                    }
                    return Ok(Some(found));
                }
                if j == n || breakdown {
                    return Ok(None);
                }
                check_at = (check_at + 4).min(n);
            }
            let inv = 1.0 / beta;
            let Krylov { v, w, .. } = kr;
            v.extend(w.iter().map(|x| x * inv));
        }
    }

    /// The largest-modulus Ritz value of the `k`-step Arnoldi factorisation `A V = V H +
    /// β v_{k+1} e_kᵀ` (in `kr`), if its Ritz vector's residual is below tolerance: first
    /// from the relation, `‖(A − μ) V s‖² = ‖(H − μ) s‖² + β² |s_k|²` (`V` orthonormal,
    /// `v_{k+1} ⟂ V`; no application of the map), and only if that passes, the true residual
    /// `‖A u − μ u‖` of the pair returned (two applications); the Ritz vector then in `kr.u`.
    fn ritz_check(
        &self,
        k: usize,
        beta: f64,
        kr: &mut Krylov,
        rpm: f64,
        tol: f64,
    ) -> Result<Option<c64>, DynamicsError> {
        let n = self.dim();
        // H_k row-major (column j packed at j (j + 3) / 2).
        let hk = &mut kr.hk;
        hk.clear();
        hk.resize(k * k, 0.0);
        for j in 0..k {
            let off = j * (j + 3) / 2;
            for i in 0..(j + 2).min(k) {
                hk[i * k + j] = kr.h[off + i];
            }
        }
        kr.qr.clear();
        kr.qr.extend_from_slice(hk);
        let values =
            hessenberg_eigenvalues(&mut kr.qr, k).ok_or_else(|| DynamicsError::Params {
                name: "semi-discretization",
                reason: format!("eigenvalues of the Arnoldi matrix did not converge at {rpm} rpm"),
            })?;
        let mu =
            values
                .iter()
                .fold(c64::new(0.0, 0.0), |a, &x| if x.norm_sqr() > a.norm_sqr() { x } else { a });
        // Its eigenvector s of H by inverse iteration (two solves of (H − μ') s = s_prev,
        // μ' = μ shifted by 1e-10 relative so that the system is regular).
        let shift = mu + c64::new(1e-10 * (1.0 + mu.norm()), 1e-10 * (1.0 + mu.norm()));
        let sv = &mut kr.sv;
        sv.clear();
        sv.extend((0..k).map(|i| c64::new(1.0 + 0.1 * i as f64, 0.0)));
        for _ in 0..2 {
            solve_shifted(hk, shift, sv, &mut kr.lu);
            let norm = sv.iter().map(|x| x.norm_sqr()).sum::<f64>().sqrt();
            if !(norm.is_finite() && norm > 0.0) {
                return Ok(None);
            }
            sv.iter_mut().for_each(|x| *x /= norm);
        }
        // The residual from the Arnoldi relation (s has unit norm).
        let mut r2 = (beta * sv[k - 1].norm()).powi(2);
        for i in 0..k {
            let mut t = -mu * sv[i];
            for j in i.saturating_sub(1)..k {
                t += sv[j] * hk[i * k + j];
            }
            r2 += t.norm_sqr();
        }
        if r2.sqrt() > tol * (1.0 + mu.norm()) {
            return Ok(None);
        }
        // Ritz vector V s (real and imaginary parts) and its residual.
        let (re, im) = (&mut kr.re, &mut kr.im);
        re.clear();
        re.resize(n, 0.0);
        im.clear();
        im.resize(n, 0.0);
        for jj in 0..k {
            let c = sv[jj];
            let vj = &kr.v[jj * n..(jj + 1) * n];
            for i in 0..n {
                re[i] += vj[i] * c.re;
                im[i] += vj[i] * c.im;
            }
        }
        kr.are.resize(n, 0.0);
        kr.aim.resize(n, 0.0);
        self.apply(re, &mut kr.are, &mut kr.y, &mut kr.t);
        self.apply(im, &mut kr.aim, &mut kr.y, &mut kr.t);
        let (are, aim) = (&kr.are, &kr.aim);
        let mut r2 = 0.0;
        let mut u2 = 0.0;
        for i in 0..n {
            // (A − μ)(re + i im) = (A re − μr re + μi im) + i (A im − μr im − μi re).
            let a = are[i] - mu.re * re[i] + mu.im * im[i];
            let b = aim[i] - mu.re * im[i] - mu.im * re[i];
            r2 += a * a + b * b;
            u2 += re[i] * re[i] + im[i] * im[i];
        }
        let residual = (r2 / u2).sqrt();
        if residual > tol * (1.0 + mu.norm()) {
            return Ok(None);
        }
        let u = &mut kr.u;
        u.clear();
        u.extend(re.iter().zip(im.iter()).map(|(r, i)| r + i));
        let norm = dot(u, u).sqrt();
        u.iter_mut().for_each(|x| *x /= norm);
        Ok(Some(mu))
    }
}

/// `aᵀ b` with four partial sums (so that the loop vectorises).
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let tail: f64 = ca.remainder().iter().zip(cb.remainder()).map(|(x, y)| x * y).sum();
    for (x, y) in ca.zip(cb) {
        for t in 0..4 {
            acc[t] += x[t] * y[t];
        }
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// A Householder reflection `I − β v vᵀ` taking `u` to a multiple of `e₁` (`None` if `u = 0`).
fn householder<const N: usize>(u: [f64; N]) -> Option<([f64; N], f64)> {
    let nrm = u.iter().map(|x| x * x).sum::<f64>().sqrt();
    if nrm == 0.0 {
        return None;
    }
    let mut v = u;
    v[0] += if u[0] > 0.0 { nrm } else { -nrm };
    let vv: f64 = v.iter().map(|x| x * x).sum();
    (vv > 0.0).then(|| (v, 2.0 / vv))
}

/// Applies the reflection `(v, β)` at rows and columns `r..r + N` of `h` (`k`-square,
/// row-major): from the left on columns `c0..=c1`, from the right on rows `r0..=r1`.
#[allow(clippy::too_many_arguments)]
fn reflect<const N: usize>(
    h: &mut [f64],
    k: usize,
    (v, beta): ([f64; N], f64),
    r: usize,
    (c0, c1): (usize, usize),
    (r0, r1): (usize, usize),
) {
    for j in c0..=c1 {
        let d = beta * (0..N).map(|t| v[t] * h[(r + t) * k + j]).sum::<f64>();
        for t in 0..N {
            h[(r + t) * k + j] -= d * v[t];
        }
    }
    for i in r0..=r1 {
        let row = &mut h[i * k + r..i * k + r + N];
        let d = beta * (0..N).map(|t| v[t] * row[t]).sum::<f64>();
        for t in 0..N {
            row[t] -= d * v[t];
        }
    }
}

/// The eigenvalues of the upper Hessenberg matrix `h` (`k`-square, row-major; overwritten) by
/// the implicit double-shift QR iteration (Francis; Golub & Van Loan, *Matrix Computations*,
/// 4th ed., §7.5): each step chases a bulge of 3-vector Householder reflections down the
/// active block; a subdiagonal entry below `ε (|h_{i−1,i−1}| + |h_ii|)` deflates; exceptional
/// shifts after every 10 steps without a deflation. Only the active block is transformed
/// (eigenvalues need no Schur vectors). `None` if `30 k` steps do not deflate everything.
///
/// Written here rather than taken from faer because faer's general eigensolver starts by
/// reducing to Hessenberg form and allocates its workspaces at every call: on the 8–40-row
/// matrices of the Arnoldi process that was 22–40 % of a diagram (BENCHMARKS.md, chatter).
pub(crate) fn hessenberg_eigenvalues(h: &mut [f64], k: usize) -> Option<Vec<c64>> {
    let at = |i: usize, j: usize| i * k + j;
    let norm = h.iter().fold(0.0f64, |a, b| a.max(b.abs()));
    let mut out = Vec::with_capacity(k);
    let mut end = k; // the active block is l..end
    let (mut stalled, mut total) = (0usize, 0usize);
    while end > 0 {
        let q = end - 1;
        // The start l of the active block: the lowest row with no negligible subdiagonal
        // entry above it up to q.
        let mut l = q;
        while l > 0 {
            let s = h[at(l - 1, l - 1)].abs() + h[at(l, l)].abs();
            let s = if s == 0.0 { norm } else { s };
            if h[at(l, l - 1)].abs() <= f64::EPSILON * s {
                h[at(l, l - 1)] = 0.0;
                break;
            }
            l -= 1;
        }
        if l == q {
            out.push(c64::new(h[at(q, q)], 0.0));
            end -= 1;
            stalled = 0;
            continue;
        }
        if l + 1 == q {
            let (a, b, c, d) = (h[at(l, l)], h[at(l, q)], h[at(q, l)], h[at(q, q)]);
            let m = 0.5 * (a + d);
            let disc = 0.25 * (a - d) * (a - d) + b * c;
            if disc >= 0.0 {
                // The larger root directly, the other from the determinant.
                let big = m + disc.sqrt().copysign(m);
                let small = if big != 0.0 { (a * d - b * c) / big } else { 0.0 };
                out.push(c64::new(big, 0.0));
                out.push(c64::new(small, 0.0));
            } else {
                let r = (-disc).sqrt();
                out.push(c64::new(m, r));
                out.push(c64::new(m, -r));
            }
            end -= 2;
            stalled = 0;
            continue;
        }
        stalled += 1;
        total += 1;
        if total > 30 * k {
            return None;
        }
        // The shifts' sum s and product t: the trailing 2×2's eigenvalues, or exceptional.
        let p = q - 1;
        let (s, t) = if stalled % 10 == 0 {
            let w = h[at(q, p)].abs() + h[at(p, p - 1)].abs();
            (1.5 * w, w * w)
        } else {
            (h[at(p, p)] + h[at(q, q)], h[at(p, p)] * h[at(q, q)] - h[at(p, q)] * h[at(q, p)])
        };
        // The first column of (H − σ₁)(H − σ₂) on the block, then the bulge chased down.
        let (h00, h10) = (h[at(l, l)], h[at(l + 1, l)]);
        let mut x = h00 * h00 + h[at(l, l + 1)] * h10 - s * h00 + t;
        let mut y = h10 * (h00 + h[at(l + 1, l + 1)] - s);
        let mut z = h10 * h[at(l + 2, l + 1)];
        for r in l..q - 1 {
            if let Some(refl) = householder([x, y, z]) {
                let c0 = if r > l { r - 1 } else { l };
                reflect(h, k, refl, r, (c0, q), (l, (r + 3).min(q)));
            }
            x = h[at(r + 1, r)];
            y = h[at(r + 2, r)];
            if r + 3 <= q {
                z = h[at(r + 3, r)];
            }
        }
        if let Some(refl) = householder([x, y]) {
            reflect(h, k, refl, p, (p - 1, q), (l, q));
        }
    }
    Some(out)
}

/// `x ← (H − μ I)⁻¹ x` by Gaussian elimination with partial pivoting (a small dense `H`;
/// `a` its buffer).
fn solve_shifted(h: &[f64], mu: c64, x: &mut [c64], a: &mut Vec<c64>) {
    let k = x.len();
    let zero = c64::new(0.0, 0.0);
    a.clear();
    a.extend((0..k * k).map(|i| c64::new(h[i], 0.0) - if i / k == i % k { mu } else { zero }));
    for col in 0..k {
        let piv = (col..k)
            .max_by(|&i, &j| a[i * k + col].norm_sqr().total_cmp(&a[j * k + col].norm_sqr()))
            .unwrap_or(col);
        if piv != col {
            for c in 0..k {
                a.swap(col * k + c, piv * k + c);
            }
            x.swap(col, piv);
        }
        let d = a[col * k + col];
        if d == zero {
            continue;
        }
        for r in col + 1..k {
            let f = a[r * k + col] / d;
            if f == zero {
                continue;
            }
            for c in col..k {
                let v = a[col * k + c];
                a[r * k + c] -= f * v;
            }
            let v = x[col];
            x[r] -= f * v;
        }
    }
    for r in (0..k).rev() {
        let mut v = x[r];
        for c in r + 1..k {
            v -= a[r * k + c] * x[c];
        }
        let d = a[r * k + r];
        x[r] = if d == zero { zero } else { v / d };
    }
}

/// The buffers of one speed's evaluations ([`multiplier`]).
#[derive(Default)]
struct Scratch {
    mats: StepMats,
    exp: Option<StepExp>,
    krylov: Krylov,
}

/// The Arnoldi process' buffers ([`DepthMap::arnoldi`]).
#[derive(Default)]
struct Krylov {
    /// The basis, `v_j` at `v[j n ..]`.
    v: Vec<f64>,
    /// The Hessenberg matrix by columns, column `j` (length `j + 2`) at `j (j + 3) / 2`.
    h: Vec<f64>,
    w: Vec<f64>,
    /// Scratch of [`DepthMap::apply`].
    y: Vec<f64>,
    t: Vec<f64>,
    hk: Vec<f64>,
    qr: Vec<f64>,
    lu: Vec<c64>,
    sv: Vec<c64>,
    re: Vec<f64>,
    im: Vec<f64>,
    are: Vec<f64>,
    aim: Vec<f64>,
    /// The last converged Ritz vector.
    u: Vec<f64>,
    /// The Krylov vectors the last warm start converged with (0: none yet).
    last_k: usize,
}

/// `exp(X)` of a small dense matrix (row-major) by scaling and squaring with a Taylor series
/// (terms until below 1e-17 relative), buffers reused between calls.
struct Expm {
    n: usize,
    /// The argument; overwritten by [`Expm::run`].
    x: Vec<f64>,
    term: Vec<f64>,
    tmp: Vec<f64>,
    result: Vec<f64>,
}

impl Expm {
    fn new(n: usize) -> Self {
        Expm {
            n,
            x: vec![0.0; n * n],
            term: vec![0.0; n * n],
            tmp: vec![0.0; n * n],
            result: vec![0.0; n * n],
        }
    }

    fn mul(n: usize, a: &[f64], b: &[f64], out: &mut [f64]) {
        out.iter_mut().for_each(|v| *v = 0.0);
        for i in 0..n {
            for k in 0..n {
                let aik = a[i * n + k];
                if aik == 0.0 {
                    continue;
                }
                let brow = &b[k * n..(k + 1) * n];
                let orow = &mut out[i * n..(i + 1) * n];
                for j in 0..n {
                    orow[j] += aik * brow[j];
                }
            }
        }
    }

    fn norm1(n: usize, a: &[f64]) -> f64 {
        (0..n).map(|j| (0..n).map(|i| a[i * n + j].abs()).sum::<f64>()).fold(0.0, f64::max)
    }

    fn run(&mut self) -> &[f64] {
        let n = self.n;
        let norm = Self::norm1(n, &self.x);
        let s = if norm > 0.5 { (norm / 0.5).log2().ceil() as i32 } else { 0 };
        let scale = 0.5f64.powi(s);
        self.x.iter_mut().for_each(|v| *v *= scale);
        self.result.iter_mut().for_each(|v| *v = 0.0);
        self.term.iter_mut().for_each(|v| *v = 0.0);
        for i in 0..n {
            self.result[i * n + i] = 1.0;
            self.term[i * n + i] = 1.0;
        }
        for k in 1..30 {
            Self::mul(n, &self.term, &self.x, &mut self.tmp);
            let f = 1.0 / k as f64;
            for (t, v) in self.term.iter_mut().zip(&self.tmp) {
                *t = v * f;
            }
            for (r, t) in self.result.iter_mut().zip(&self.term) {
                *r += t;
            }
            if Self::norm1(n, &self.term) < 1e-17 {
                break;
            }
        }
        for _ in 0..s {
            Self::mul(n, &self.result, &self.result, &mut self.tmp);
            std::mem::swap(&mut self.result, &mut self.tmp);
        }
        &self.result
    }
}

/// Spectral radius and dominant multiplier at depth `a`.
pub(crate) fn multiplier(speed: &SpeedMap, a: f64, rpm: f64) -> Result<c64, DynamicsError> {
    let mut scratch = speed.scratch.borrow_mut();
    let Scratch { mats, exp, krylov } = &mut *scratch;
    let mut map = DepthMap { speed, mats: std::mem::take(mats) };
    speed.fill(a, &mut map.mats, exp);
    let mut warm = speed.warm.borrow_mut();
    let start = (!warm.is_empty()).then_some(&warm[..]);
    let found = map.dominant(rpm, start, krylov);
    *mats = map.mats;
    let mu = found?;
    warm.clear();
    warm.extend_from_slice(&krylov.u);
    Ok(mu)
}

/// The kind of a critical multiplier `mu` (module docs).
fn kind(mu: c64) -> Bifurcation {
    if mu.im.abs() <= 1e-7 * mu.norm() {
        if mu.re < 0.0 {
            Bifurcation::Flip
        } else {
            Bifurcation::Fold
        }
    } else {
        Bifurcation::Hopf
    }
}

/// A crossing found by [`boundaries`] or [`follow`], with the slope of `ln ρ` over `ln a`
/// across its final bracket (the next speed's first Newton step uses it).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Found {
    pub(crate) crossing: Crossing,
    pub(crate) slope: f64,
}

/// All stability boundaries at `rpm` on `grid` (ascending depths, m), each refined to
/// `rel_tol` relative ([`solve`]: secant on `ln ρ` over `ln a` inside the bracket of the two
/// grid depths); below `grid[0]` a change is looked for between 0 (the damped free tool,
/// stable) and `grid[0]` by bisection.
pub(crate) fn boundaries(
    speed: &SpeedMap,
    rpm: f64,
    grid: &[f64],
    rel_tol: f64,
) -> Result<Vec<Found>, DynamicsError> {
    if let Some(&top) = grid.last() {
        speed.prepare_scan(top);
    }
    let mut out = Vec::new();
    let eval = |a: f64| -> Result<c64, DynamicsError> { multiplier(speed, a, rpm) };
    let mut prev: Option<(f64, c64)> = None;
    for &a in grid {
        let mu = eval(a)?;
        let unstable = mu.norm() > 1.0;
        let (a0, mu0) = match prev {
            Some(p) => p,
            None if unstable => {
                // Unstable at the grid's foot: bisect down from it (stable at 0).
                let (mut lo, mut hi) = (0.0, a);
                let mut mu_u = mu;
                while hi - lo > rel_tol * hi {
                    let mid = 0.5 * (lo + hi);
                    let mm = eval(mid)?;
                    if mm.norm() > 1.0 {
                        hi = mid;
                        mu_u = mm;
                    } else {
                        lo = mid;
                    }
                }
                let crossing =
                    Crossing { depth_m: 0.5 * (lo + hi), to_unstable: true, kind: kind(mu_u) };
                out.push(Found { crossing, slope: f64::NAN });
                prev = Some((a, mu));
                continue;
            }
            None => {
                prev = Some((a, mu));
                continue;
            }
        };
        if unstable != (mu0.norm() > 1.0) {
            let window = (a0.ln(), a.ln());
            let found =
                solve(&eval, unstable, &[(window.0, mu0), (window.1, mu)], None, window, rel_tol)?
                    .ok_or_else(|| DynamicsError::Params {
                        name: "semi-discretization",
                        reason: format!(
                            "the boundary between {a0} and {a} m at {rpm} rpm was lost"
                        ),
                    })?;
            out.push(found);
        }
        prev = Some((a, mu));
    }
    Ok(out)
}

/// The crossing of `g(x) = ln ρ(e^x)` through 0 inside `window` (in `x = ln a`), going
/// unstable with increasing `x` if `up`: from the evaluated points `init` (`(x, μ)`) and, when
/// they are all on one side, the slope hint `slope` (`dg/dx` at a neighbouring speed's
/// crossing). Each step takes the secant (or Newton) root `e` of the two latest points and
/// evaluates `0.3 tol` beyond it, toward the side whose nearest known point is farther from
/// `e` — so that, once `e` is accurate, one or two evaluations close the bracket to `tol`.
/// A secant root outside the bracket is replaced by regula falsi on the bracket, and after
/// four steps with a bracket by bisection (the safeguard). The result: the root of the linear
/// interpolation in the final bracket of width `≤ tol` (so within `tol` of the root), the
/// critical multiplier at its unstable end. `None` if no change of sign is found in the window.
fn solve(
    eval: &impl Fn(f64) -> Result<c64, DynamicsError>,
    up: bool,
    init: &[(f64, c64)],
    slope: Option<f64>,
    window: (f64, f64),
    tol: f64,
) -> Result<Option<Found>, DynamicsError> {
    // f = σ g increases through the root (σ = ±1): f < 0 on the left, f > 0 on the right.
    let sigma = if up { 1.0 } else { -1.0 };
    let mut left = None;
    let mut right = None;
    let mut latest: Vec<(f64, f64)> = Vec::new();
    type Side = Option<(f64, f64, c64)>;
    let add = |x: f64, mu: c64, left: &mut Side, right: &mut Side, latest: &mut Vec<(f64, f64)>| {
        let f = sigma * mu.norm().ln();
        // ρ > 1 is unstable: on the right iff up.
        if (mu.norm() > 1.0) == up {
            if right.is_none_or(|r| x < r.0) {
                *right = Some((x, f, mu));
            }
        } else if left.is_none_or(|l| x > l.0) {
            *left = Some((x, f, mu));
        }
        latest.push((x, f));
    };
    for &(x, mu) in init {
        add(x, mu, &mut left, &mut right, &mut latest);
    }
    let offset = 0.3 * tol;
    let mut bracketed_steps = 0;
    for _ in 0..200 {
        if let (Some(l), Some(r)) = (left, right) {
            if r.0 - l.0 <= tol {
                let x = if r.1 > l.1 {
                    l.0 - l.1 * (r.0 - l.0) / (r.1 - l.1)
                } else {
                    0.5 * (l.0 + r.0)
                };
                let x = x.clamp(l.0, r.0);
                let crossing = Crossing {
                    depth_m: x.exp(),
                    to_unstable: up,
                    kind: kind(if up { r.2 } else { l.2 }),
                };
                return Ok(Some(Found { crossing, slope: sigma * (r.1 - l.1) / (r.0 - l.0) }));
            }
        }
        // The root estimate.
        let n = latest.len();
        let secant = if n >= 2 {
            let ((x0, f0), (x1, f1)) = (latest[n - 2], latest[n - 1]);
            let s = (f1 - f0) / (x1 - x0);
            (s > 0.0 && s.is_finite()).then(|| x1 - f1 / s)
        } else {
            None
        };
        let x = match (left, right) {
            (Some(l), Some(r)) => {
                bracketed_steps += 1;
                let inside = |e: f64| e > l.0 && e < r.0;
                let e = secant
                    .filter(|&e| inside(e))
                    .unwrap_or_else(|| l.0 - l.1 * (r.0 - l.0) / (r.1 - l.1));
                let e = if bracketed_steps > 4 || !inside(e) { 0.5 * (l.0 + r.0) } else { e };
                let (dl, dr) = (e - l.0, r.0 - e);
                let x = if dl > dr { e - offset } else { e + offset };
                // Strictly inside, at least a tenth of tol from either end.
                x.clamp(l.0 + 0.1 * tol, r.0 - 0.1 * tol)
            }
            (one_l, _) => {
                // One side only: Newton from the latest point with the secant slope of the two
                // latest points or the hint; the window's far edge without a slope.
                let (x1, f1) = latest[n - 1];
                let s = secant
                    .map(|e| f1 / (x1 - e))
                    .or_else(|| slope.map(|s| sigma * s))
                    .filter(|s| *s > 0.0 && s.is_finite());
                let toward_right = one_l.is_some();
                let e = match s {
                    Some(s) => x1 - f1 / s,
                    None if toward_right => window.1,
                    None => window.0,
                };
                let x = if toward_right { e + offset } else { e - offset };
                let x = x.clamp(window.0, window.1);
                // Clamped onto a point already evaluated (the window's edge, on the same
                // side): no change of stability in the window.
                if latest.iter().any(|p| p.0 == x) {
                    return Ok(None);
                }
                x
            }
        };
        let mu = eval(x.exp())?;
        add(x, mu, &mut left, &mut right, &mut latest);
    }
    Ok(None)
}

/// Continuation from a neighbouring speed: each crossing of `guess` (the depths predicted
/// from the neighbours' boundaries, ascending, with their slopes) is looked for within
/// `[d (1 − δ), d (1 + δ)]` by [`solve`], the prediction its first point. `None` (the caller
/// then scans the full grid) when no change of stability is found in a window, when two
/// windows overlap, or when `guess` is empty and the cut is unstable at `a_top`. Between the
/// windows the stability is not re-evaluated: the caller uses this only between two full
/// scans with the same sequence of crossings.
pub(crate) fn follow(
    speed: &SpeedMap,
    rpm: f64,
    guess: &[Found],
    a_top: f64,
    delta: f64,
    rel_tol: f64,
) -> Result<Option<Vec<Found>>, DynamicsError> {
    let eval = |a: f64| -> Result<c64, DynamicsError> { multiplier(speed, a, rpm) };
    if guess.is_empty() {
        return Ok((eval(a_top)?.norm() <= 1.0).then(Vec::new));
    }
    for w in guess.windows(2) {
        let (a, b) = (w[0].crossing.depth_m, w[1].crossing.depth_m);
        if a * (1.0 + delta) >= b * (1.0 - delta) {
            return Ok(None);
        }
    }
    let mut out = Vec::with_capacity(guess.len());
    for g in guess {
        let d = g.crossing.depth_m;
        let window = ((d * (1.0 - delta)).ln(), (d * (1.0 + delta)).ln());
        let x = d.ln();
        let mu = eval(d)?;
        let slope = g.slope.is_finite().then_some(g.slope);
        match solve(&eval, g.crossing.to_unstable, &[(x, mu)], slope, window, rel_tol)? {
            Some(f) => out.push(f),
            None => return Ok(None),
        }
    }
    Ok(Some(out))
}
