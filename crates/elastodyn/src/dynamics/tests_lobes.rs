//! Checks of the stability lobes: the one-DOF closed form, ZOA against SDM where the zero-order
//! solution is exact, the semi-discretization benchmark of Insperger & Stépán (2004) and the
//! time-domain integration of the delay equation on both sides of the predicted limit.

// Index loops over small matrices read as the formulas they implement.
#![allow(clippy::needless_range_loop)]

use super::lobes::*;

/// The one-DOF tool of the semi-discretization papers (Insperger & Stépán, IJNME 61, 2004,
/// §5): ω_n = 922 Hz, ζ = 0.011, m = 0.03993 kg, K_t = 6e8 N/m², K_n = 2e8 N/m², 2 teeth.
fn benchmark(immersion: f64) -> (PlanarModal, Cutting) {
    let modal = PlanarModal::one_dof(0.03993, 922.0, 0.011);
    let cutting = Cutting { teeth: 2, kt: 6e8, kr: 2e8 / 6e8, immersion, mode: MillingMode::Down };
    (modal, cutting)
}

/// A three-mode tool: the benchmark's mode and two stiffer ones, coupled in x and y (several
/// multipliers near the unit circle, lobes of three modes crossing each other).
fn three_mode_tool() -> PlanarModal {
    PlanarModal {
        omega: [922.0, 1450.0, 2300.0].map(|f| 2.0 * std::f64::consts::PI * f).to_vec(),
        zeta: vec![0.011, 0.02, 0.015],
        shapes: vec![[5.0, 0.5], [2.0, 3.5], [-1.0, 2.5]],
        residual: [[0.0; 2]; 2],
    }
}

fn lobes(
    modal: &PlanarModal,
    cutting: &Cutting,
    rpm: (f64, f64),
    n: usize,
    m: LobeMethod,
) -> Lobes {
    let p = LobeParams { rpm, points: n, method: m, ..Default::default() };
    Lobes::compute(modal, cutting, &p).unwrap()
}

/// ZOA's absolute limit of one mode equals the closed form `2π / (N K_t α_xx min Re G)`,
/// `min Re G = −1/(4kζ(1+ζ))` (Altintas, Manufacturing Automation, Eq. 4.93; Tlusty's
/// `−1/(2 K_s Re[G]_min)`). The minimum of `Re G` is found on the chatter-frequency grid,
/// where `Re G` is flat (quadratic): 1e-4.
#[test]
fn zoa_absolute_limit_matches_the_one_dof_closed_form() {
    for (immersion, mode) in
        [(1.0, MillingMode::Down), (0.5, MillingMode::Up), (0.3, MillingMode::Down)]
    {
        let (modal, mut cutting) = benchmark(immersion);
        cutting.mode = mode;
        cutting.teeth = 4;
        let k = 0.03993 * (2.0 * std::f64::consts::PI * 922.0f64).powi(2);
        let closed = absolute_limit_one_dof(&cutting, k, 0.011);
        let l = lobes(&modal, &cutting, (5000.0, 25000.0), 50, LobeMethod::Zoa);
        let rel = (l.absolute_limit_m - closed).abs() / closed;
        assert!(
            rel < 1e-4,
            "a/D {immersion}: ZOA {} vs closed form {closed} ({rel:e})",
            l.absolute_limit_m
        );
        // Every lobe lies above the absolute limit and touches it.
        let min = l.depth_m.iter().cloned().fold(f64::INFINITY, f64::min);
        assert!(
            min >= closed * (1.0 - 1e-6) && min < 1.05 * closed,
            "lobe minimum {min} vs {closed}"
        );
    }
}

/// Slotting with four teeth: the directional matrix is then constant in time (its 2Ω harmonic
/// cancels over the teeth), so the zero-order solution is exact and SDM, a different method,
/// must reproduce it to its discretisation error (issue bound 2 %; measured below).
#[test]
fn zoa_and_sdm_agree_at_full_immersion() {
    let (modal, mut cutting) = benchmark(1.0);
    cutting.teeth = 4;
    let rpm = (4000.0, 12000.0);
    let z = lobes(&modal, &cutting, rpm, 9, LobeMethod::Zoa);
    let s = lobes(&modal, &cutting, rpm, 9, LobeMethod::Sdm);
    let mut worst = 0.0f64;
    for i in 0..z.rpm.len() {
        let rel = (s.depth_m[i] - z.depth_m[i]).abs() / z.depth_m[i];
        worst = worst.max(rel);
    }
    println!("ZOA vs SDM, 4 teeth slotting: worst {:.3} %", 100.0 * worst);
    assert!(worst < 0.02, "worst relative difference {worst}");
    let rel = (s.absolute_limit_m - z.absolute_limit_m).abs() / z.absolute_limit_m;
    assert!(rel < 0.02, "absolute limits {} vs {}", s.absolute_limit_m, z.absolute_limit_m);
}

/// The semi-discretization's chart over the benchmark's range (5000–25000 rpm, depths up to
/// 10 mm: the chart of Insperger & Stépán 2004, whose axes and parameters the paper's appendix
/// code states) at a/D = 1 and 0.05. Their published charts' values could not be retrieved
/// here, so the numbers are checked against independent references:
/// - a/D = 1: the mean-coefficient (ZOA) minimum is `2kζ(1+ζ)/h̄`, `h̄ = N K_n/4`, = 0.298 mm;
///   the two-tooth slot's time-varying force raises SDM's minimum slightly above it (less than
///   10 %), and the time-domain test below brackets the SDM limit;
/// - a/D = 0.05: SDM finds flip (period-doubling) lobes, classified by a real critical
///   multiplier below −1, which the zero-order solution misses: there, ZOA's depth is more
///   than 1.5 times SDM's; and the lowest flip lobe lies below ZOA's absolute limit (the
///   impulsive limit below puts it at about half).
#[test]
fn sdm_benchmark_of_insperger_and_stepan() {
    let k = 0.03993 * (2.0 * std::f64::consts::PI * 922.0f64).powi(2);
    let (modal, cutting) = benchmark(1.0);
    let closed = 2.0 * k * 0.011 * 1.011 / (2.0 * 2e8 / 4.0);
    assert!((closed - 2.98e-4).abs() < 1e-6, "{closed}");
    let params = |points| LobeParams {
        rpm: (5000.0, 25000.0),
        points,
        method: LobeMethod::Sdm,
        sdm_depth_max: 10e-3,
        ..Default::default()
    };
    let s = Lobes::compute(&modal, &cutting, &params(41)).unwrap();
    let z = lobes(&modal, &cutting, (5000.0, 25000.0), 41, LobeMethod::Zoa);
    println!(
        "a/D = 1: SDM minimum {:.4} mm, ZOA {:.4} mm",
        1e3 * s.absolute_limit_m,
        1e3 * z.absolute_limit_m
    );
    let rel = (s.absolute_limit_m - closed) / closed;
    assert!((0.0..0.1).contains(&rel), "SDM minimum {} vs {closed}", s.absolute_limit_m);
    assert!((z.absolute_limit_m - closed).abs() < 1e-4 * closed, "ZOA {}", z.absolute_limit_m);

    let (modal, cutting) = benchmark(0.05);
    let s = Lobes::compute(&modal, &cutting, &params(201)).unwrap();
    let z = lobes(&modal, &cutting, (5000.0, 25000.0), 201, LobeMethod::Zoa);
    let mut flips = 0;
    let mut lowest_flip = f64::INFINITY;
    for i in 0..s.rpm.len() {
        let Some(first) = s.boundaries[i].first() else { continue };
        if first.kind == Bifurcation::Flip {
            flips += 1;
            lowest_flip = lowest_flip.min(first.depth_m);
            assert!(
                z.depth_m[i] > 1.5 * first.depth_m,
                "{} rpm: ZOA {} vs SDM flip {}",
                s.rpm[i],
                z.depth_m[i],
                first.depth_m
            );
        }
    }
    let islands = s.boundaries.iter().filter(|b| b.len() >= 3).count();
    println!(
        "a/D = 0.05: SDM minimum {:.4} mm, lowest flip lobe {:.4} mm at {flips} of {} speeds, \
         {islands} speeds with a stable island; ZOA absolute {:.4} mm",
        1e3 * s.absolute_limit_m,
        1e3 * lowest_flip,
        s.rpm.len(),
        1e3 * z.absolute_limit_m
    );
    for i in (0..s.rpm.len()).step_by(10) {
        let b: Vec<String> = s.boundaries[i]
            .iter()
            .map(|c| {
                format!(
                    "{:.3} {}{}",
                    1e3 * c.depth_m,
                    c.kind.name(),
                    if c.to_unstable { "↑" } else { "↓" }
                )
            })
            .collect();
        println!("  {:.0} rpm: ZOA {:.3} mm; SDM {b:?}", s.rpm[i], 1e3 * z.depth_m[i]);
    }
    assert!(flips >= 5, "no flip lobes found");
    assert!(lowest_flip < z.absolute_limit_m, "{lowest_flip} vs ZOA {}", z.absolute_limit_m);
}

/// The flip lobes' minima against the impulsive-cutting limit (a short cut as in Davies et al.,
/// JMSE 124, 2002): a cut much shorter than the tooth period `τ` gives the tool a velocity
/// jump `Δv = −(a H / m)(x_n − x_{n−1})`, `H = ∫ h dt = (1/Ω) ∫_{φ_st}^{φ_ex} (K_t cos φ +
/// K_n sin φ) sin φ dφ`, then free vibration over `τ` (transition `F`). The map on
/// `(x_n, v_n, x_{n−1})` has the multiplier −1 at `aH/m = (1 + tr F + det F)/(2 F₁₂)`;
/// with `e = exp(−ζω_nτ)`, `θ = ω_d τ`, this is smallest near `θ = (2j+1)π`:
/// `a_min = m ω_d (1 − e) / (√e |H|)`. The semi-discretization (a different method: the cut
/// resolved in time) must approach it as the immersion — the cut's share of the period —
/// goes to zero: measured below, its error shrinks with the immersion and is below 5 % at
/// a/D = 0.005.
#[test]
fn flip_lobes_approach_the_impulsive_limit() {
    let (wn, zeta, mass) = (2.0 * std::f64::consts::PI * 922.0, 0.011, 0.03993);
    let wd = wn * (1.0f64 - zeta * zeta).sqrt();
    let mut errors = Vec::new();
    for immersion in [0.05, 0.02, 0.005] {
        let (modal, cutting) = benchmark(immersion);
        let (st, ex) = cutting.angles();
        let kn = cutting.kr * cutting.kt;
        let prim =
            |p: f64| cutting.kt * 0.5 * p.sin().powi(2) + kn * (0.5 * p - 0.25 * (2.0 * p).sin());
        let integral = prim(ex) - prim(st);
        // The lobe j = 1: θ = 3π.
        let tau = 3.0 * std::f64::consts::PI / wd;
        let rpm = 60.0 / (cutting.teeth as f64 * tau);
        let omega_spindle = 2.0 * std::f64::consts::PI * rpm / 60.0;
        let e = (-zeta * wn * tau).exp();
        let closed = mass * wd * (1.0 - e) / (e.sqrt() * (integral / omega_spindle).abs());
        let share = (ex - st) / (2.0 * std::f64::consts::PI / cutting.teeth as f64);
        let steps = ((12.0 / share).ceil() as usize).max(40);
        let p = LobeParams {
            rpm: (0.95 * rpm, 1.05 * rpm),
            points: 61,
            method: LobeMethod::Sdm,
            sdm_steps: steps,
            sdm_depth_max: 20.0 * closed,
            sdm_tolerance: 1e-5,
            ..Default::default()
        };
        let l = Lobes::compute(&modal, &cutting, &p).unwrap();
        // The flip lobe's bottom: the smallest flip crossing, refined by a parabola through
        // its neighbours.
        let flip: Vec<f64> = l
            .boundaries
            .iter()
            .map(|b| match b.first() {
                Some(c) if c.kind == Bifurcation::Flip => c.depth_m,
                _ => f64::INFINITY,
            })
            .collect();
        let i = (1..flip.len() - 1).min_by(|&a, &b| flip[a].total_cmp(&flip[b])).unwrap();
        let (y0, y1, y2) = (flip[i - 1], flip[i], flip[i + 1]);
        let bottom = if (y0 + y2 - 2.0 * y1) > 0.0 && y0.is_finite() && y2.is_finite() {
            y1 - (y2 - y0).powi(2) / (8.0 * (y0 + y2 - 2.0 * y1))
        } else {
            y1
        };
        let err = (bottom - closed) / closed;
        println!(
            "a/D {immersion}: cut share {share:.3}, {steps} steps: SDM flip bottom {:.4} mm at \
             {:.0} rpm, impulsive limit {:.4} mm at {:.0} rpm ({:+.2} %)",
            1e3 * bottom,
            l.rpm[i],
            1e3 * closed,
            rpm,
            100.0 * err
        );
        errors.push(err.abs());
    }
    assert!(errors[1] < errors[0] && errors[2] < errors[1], "no convergence: {errors:?}");
    assert!(errors[2] < 0.05, "{errors:?}");
}

/// The Arnoldi spectral radius (the map applied to vectors, residual checked) equals the
/// largest modulus of all eigenvalues of the explicitly formed Floquet matrix (faer's dense
/// eigensolver, a different algorithm), at full and low immersion, on both sides of the
/// limit: 1e-8 relative (both are converged to round-off).
#[test]
fn arnoldi_radius_matches_the_full_eigenvalues() {
    for immersion in [1.0, 0.05] {
        let (modal, cutting) = benchmark(immersion);
        for rpm in [6000.0, 11000.0, 18500.0] {
            let speed = super::sdm::SpeedMap::new(&modal, &cutting, rpm, 40);
            for a in [0.2e-3, 1e-3, 3e-3] {
                let map = speed.at_depth(a);
                let full = full_radius(&map);
                let arnoldi = map.dominant_multiplier(rpm).unwrap().norm();
                assert!(
                    (arnoldi - full).abs() < 1e-8 * full,
                    "a/D {immersion}, {rpm} rpm, {a} m: Arnoldi {arnoldi} vs full {full}"
                );
            }
        }
    }
}

/// The spectral radius of the full, unreduced Floquet matrix of `map` by faer's dense
/// eigensolver: the reference of the Arnoldi radii.
fn full_radius(map: &super::sdm::DepthMap<'_>) -> f64 {
    map.full_matrix().eigenvalues().unwrap().iter().map(|v| v.norm()).fold(0.0, f64::max)
}

/// The evaluations of a depth scan start their Arnoldi process from the previous depth's
/// dominant vector, with fewer Krylov vectors, on the reduced map (the history samples the
/// cut never reads dropped): the radius still equals the largest modulus of all eigenvalues
/// of the full, unreduced Floquet matrix (faer's dense eigensolver), depth after depth across
/// the stability boundary on a three-mode tool (several multipliers near the unit circle), at
/// full and low immersion: 1e-8 relative (both converged to round-off).
#[test]
fn warm_started_radius_matches_the_full_eigenvalues() {
    let modal = three_mode_tool();
    for immersion in [1.0, 0.05] {
        let (_, cutting) = benchmark(immersion);
        for rpm in [7000.0, 16000.0] {
            let speed = super::sdm::SpeedMap::new(&modal, &cutting, rpm, 30);
            let mut below = 0;
            let mut above = 0;
            for j in 0..16 {
                let a = 0.05e-3 * 1.6f64.powi(j);
                let warm = super::sdm::multiplier(&speed, a, rpm).unwrap().norm();
                let full = full_radius(&speed.at_depth(a));
                assert!(
                    (warm - full).abs() < 1e-8 * full,
                    "a/D {immersion}, {rpm} rpm, {a} m: warm-started {warm} vs full {full}"
                );
                if full < 1.0 {
                    below += 1;
                } else {
                    above += 1;
                }
            }
            // The scan crosses a boundary (both sides are checked).
            assert!(below > 0 && above > 0, "{rpm} rpm: {below} stable, {above} unstable");
        }
    }
}

/// A full scan evaluates each step in the cut as a polynomial in the depth (the step
/// exponential's truncated Taylor series expanded in `a`, its coefficients once per speed).
/// Its period map (formed explicitly, unreduced) equals the one of the direct exponential
/// (the series at each depth, or scaling and squaring where the step's norm exceeds 1/2)
/// entry by entry to 1e-12 of the largest entry: the same series, so round-off apart, and
/// the polynomial's degree is chosen for its largest depth, never lower than the direct
/// one's. Checked from far below the limit to past the polynomial's range (there the direct
/// exponential serves), on the three-mode tool and the benchmark tool, at full and low
/// immersion.
#[test]
fn polynomial_steps_match_the_direct_exponential() {
    let three = three_mode_tool();
    let (one, _) = benchmark(1.0);
    for (name, modal) in [("three modes", &three), ("benchmark tool", &one)] {
        for immersion in [1.0, 0.05] {
            let (_, cutting) = benchmark(immersion);
            for rpm in [7000.0, 16000.0] {
                // The steps of `Lobes::compute`: 30 per period of the highest mode (≥ 30).
                let f_max =
                    modal.omega.iter().cloned().fold(0.0, f64::max) / (2.0 * std::f64::consts::PI);
                let steps = ((30.0 * 60.0 / (rpm * 2.0) * f_max).ceil() as usize).max(30);
                let direct = super::sdm::SpeedMap::new(modal, &cutting, rpm, steps);
                let poly = super::sdm::SpeedMap::new(modal, &cutting, rpm, steps);
                poly.prepare_scan(5e-3);
                assert!(poly.polynomial_steps() > 0, "{name}: no step made a polynomial");
                for a in [0.01e-3, 0.3e-3, 2e-3, 5e-3, 20e-3] {
                    let x = direct.at_depth(a).full_matrix();
                    let y = poly.at_depth(a).full_matrix();
                    let (mut scale, mut diff) = (0.0f64, 0.0f64);
                    for j in 0..x.ncols() {
                        for i in 0..x.nrows() {
                            scale = scale.max(x[(i, j)].abs());
                            diff = diff.max((x[(i, j)] - y[(i, j)]).abs());
                        }
                    }
                    assert!(
                        diff <= 1e-12 * scale,
                        "{name}, a/D {immersion}, {rpm} rpm, {a} m: {diff:e} of {scale:e}"
                    );
                }
            }
        }
    }
}

/// The small Hessenberg eigensolver of the Arnoldi check (Francis double-shift QR) gives the
/// eigenvalues of faer's general solver (an independent implementation: Hessenberg reduction
/// and multishift QR) on pseudo-random Hessenberg matrices of 1–40 rows, some with a
/// dominant complex pair or a dominant negative real eigenvalue (the flip and Hopf cases)
/// planted by a similarity with a triangular factor: every eigenvalue matched to 1e-9 of the
/// matrix's largest entry (random matrices are well conditioned at this size), the largest
/// modulus to 1e-12 relative.
#[test]
fn hessenberg_eigenvalues_match_a_general_solver() {
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let mut rnd = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    for k in 1..=40 {
        for case in 0..3 {
            let mut h = faer::Mat::<f64>::zeros(k, k);
            for i in 0..k {
                for j in i.saturating_sub(1)..k {
                    h[(i, j)] = rnd();
                }
            }
            if case > 0 && k >= 2 {
                // A dominant block on the diagonal: a complex pair 1.1 e^{±iθ} or −1.2.
                let (a, b, c, d) =
                    if case == 1 { (0.6, -1.3, 0.8, 0.6) } else { (-1.2, 0.3, 0.0, 0.1) };
                h[(0, 0)] = a;
                h[(0, 1)] = b;
                h[(1, 0)] = c;
                h[(1, 1)] = d;
            }
            let reference = h.eigenvalues().unwrap();
            let mut flat: Vec<f64> = (0..k * k).map(|i| h[(i / k, i % k)]).collect();
            let mine = super::sdm::hessenberg_eigenvalues(&mut flat, k).unwrap();
            assert_eq!(mine.len(), k);
            let scale = (0..k * k).map(|i| h[(i / k, i % k)].abs()).fold(0.0, f64::max);
            for r in &reference {
                let near = mine.iter().map(|m| (m - r).norm()).fold(f64::INFINITY, f64::min);
                assert!(near < 1e-9 * scale, "k {k}, case {case}: {r:?} off by {near}");
            }
            let top = |v: &[faer::c64]| v.iter().map(|x| x.norm()).fold(0.0, f64::max);
            assert!((top(&mine) - top(&reference)).abs() < 1e-12 * top(&reference));
        }
    }
}

/// The continuation in speed (full depth scans at every 8th speed, the boundaries followed in
/// between, a full scan halfway where two scans' sequences of crossings — up or down, flip or
/// Hopf — differ) finds the same boundaries as a full scan at every speed (`sdm_stride` 1, the
/// reference): the same sequence of crossings at every speed, and each depth within the
/// tolerance (both are within `sdm_tolerance` of the crossing: 2e-3 between them). Checked on
/// the benchmark tool at a/D = 0.05 (flip lobes, stable islands between a flip and a Hopf lobe,
/// the Hopf lobes' steep flanks) and on a three-mode tool at a/D = 0.3 (lobes of three modes
/// crossing each other).
#[test]
fn continuation_finds_the_boundaries_of_full_scans() {
    let three = three_mode_tool();
    let (one, low) = benchmark(0.05);
    let (_, mid) = benchmark(0.3);
    // A machine's structure: the three modes a tenth as high (92–230 Hz), two teeth at half
    // immersion over 2000–24000 rpm (lobe numbers τ f_max from 3.5 down to 0.29): the full
    // scans `sdm_stride` apart at the low end, up to 47 speeds apart at the high end
    // (`sdm_scan_lobes`), and a stable island four speeds wide near 8,200 rpm.
    let slow =
        PlanarModal { omega: three.omega.iter().map(|w| 0.1 * w).collect(), ..three.clone() };
    let half = Cutting { immersion: 0.5, ..mid.clone() };
    for (name, modal, cutting, depth_max, rpm, min_crossings) in [
        ("benchmark tool, a/D 0.05", &one, &low, 10e-3, (5000.0, 25000.0), 150),
        ("three modes, a/D 0.3", &three, &mid, 0.0, (5000.0, 25000.0), 150),
        ("three slow modes, a/D 0.5", &slow, &half, 0.0, (2000.0, 24000.0), 150),
    ] {
        let p = LobeParams {
            rpm,
            points: 200,
            method: LobeMethod::Sdm,
            sdm_depth_max: depth_max,
            ..Default::default()
        };
        let followed = Lobes::compute(modal, cutting, &p).unwrap();
        let full = Lobes::compute(modal, cutting, &LobeParams { sdm_stride: 1, ..p }).unwrap();
        let mut crossings = 0;
        let mut flips = 0;
        let mut islands = 0;
        for (i, (b, r)) in followed.boundaries.iter().zip(&full.boundaries).enumerate() {
            let seq =
                |b: &[Crossing]| -> Vec<_> { b.iter().map(|c| (c.to_unstable, c.kind)).collect() };
            assert_eq!(seq(b), seq(r), "{name}, {} rpm: {b:?} vs full scan {r:?}", full.rpm[i]);
            for (c, cr) in b.iter().zip(r) {
                assert!(
                    (c.depth_m / cr.depth_m).ln().abs() < 2e-3,
                    "{name}, {} rpm: {} vs full scan {} m",
                    full.rpm[i],
                    c.depth_m,
                    cr.depth_m
                );
            }
            crossings += b.len();
            flips += b.iter().filter(|c| c.kind == Bifurcation::Flip).count();
            islands += (b.len() >= 3) as usize;
        }
        println!("{name}: {crossings} crossings, {flips} flip, {islands} speeds with an island");
        assert!(crossings >= min_crossings, "{name}: boundaries at most speeds, got {crossings}");
        if depth_max > 0.0 {
            // The low-immersion chart has flip lobes and islands: the check covers them.
            assert!(flips > 20 && islands > 0, "{name}: {flips} flip crossings, {islands} islands");
        }
    }
}

/// Every boundary found is a real change of stability: between consecutive crossings the
/// spectral radius is on the stated side of 1 (a direct evaluation at the band's middle),
/// and where a stable island lies above a lobe, the time-domain integration in it decays.
#[test]
fn all_boundaries_are_changes_of_stability() {
    let (modal, cutting) = benchmark(0.05);
    let p = LobeParams {
        rpm: (5000.0, 25000.0),
        points: 101,
        method: LobeMethod::Sdm,
        sdm_depth_max: 10e-3,
        ..Default::default()
    };
    let l = Lobes::compute(&modal, &cutting, &p).unwrap();
    let mut island = None;
    for (i, b) in l.boundaries.iter().enumerate() {
        let mut lower = 0.0;
        for (j, c) in b.iter().enumerate() {
            assert_eq!(c.to_unstable, j % 2 == 0, "{} rpm: crossings alternate", l.rpm[i]);
            let mid = 0.5 * (lower + c.depth_m);
            if j > 0 {
                let r = sdm_radius(&modal, &cutting, l.rpm[i], mid, 40).unwrap();
                assert_eq!(r > 1.0, !c.to_unstable, "{} rpm, {mid} m: radius {r}", l.rpm[i]);
            }
            if j == 1 && b.len() >= 3 && island.is_none() {
                island = Some((l.rpm[i], c.depth_m, b[2].depth_m));
            }
            lower = c.depth_m;
        }
    }
    if let Some((rpm, lo, hi)) = island {
        let mid = (lo * hi).sqrt();
        let sim = simulate(&modal, &cutting, rpm, mid, 300, 200).unwrap();
        println!(
            "island at {rpm:.0} rpm from {:.4} to {:.4} mm: growth {:.5} at {:.4} mm",
            1e3 * lo,
            1e3 * hi,
            sim.growth_per_period,
            1e3 * mid
        );
        assert!(sim.growth_per_period < 1.0, "grows inside the island");
    } else {
        println!("no stable island above a lobe in this range");
    }
}

/// The first-order semi-discretization converges at second order in the steps per period:
/// the critical depth with 40, 80 and 160 steps against the Richardson extrapolation of 160
/// and 320 (`(4 d₃₂₀ − d₁₆₀)/3`), at full and low immersion on the lobes' flanks and bottoms;
/// each doubling divides the error by at least 2 (4 in theory; 2.4 measured where the cut is
/// short) while it is above 0.5 %, and
/// the automatic step count
/// (30 per period of the mode, at least 40) is within 2 % — where 40 steps alone can be 20 %
/// off (a/D = 1, 7000 rpm: four vibration periods per tooth period).
#[test]
fn sdm_converges_with_the_steps() {
    for immersion in [1.0, 0.05] {
        let (modal, cutting) = benchmark(immersion);
        for rpm in [7000.0, 11000.0, 16000.0] {
            let depth = |steps| {
                let p = LobeParams {
                    rpm: (rpm, rpm + 1.0),
                    points: 2,
                    method: LobeMethod::Sdm,
                    sdm_steps: steps,
                    sdm_depth_max: 10e-3,
                    sdm_tolerance: 1e-7,
                    ..Default::default()
                };
                Lobes::compute(&modal, &cutting, &p).unwrap().depth_m[0]
            };
            let d: Vec<f64> = [40, 80, 160, 320, 0].iter().map(|&m| depth(m)).collect();
            let reference = (4.0 * d[3] - d[2]) / 3.0;
            let e: Vec<f64> = d.iter().map(|x| (x - reference).abs() / reference).collect();
            println!(
                "a/D {immersion}, {rpm} rpm: reference {:.5} mm; errors 40/80/160/auto steps \
                 {:.3} / {:.3} / {:.4} / {:.3} %",
                1e3 * reference,
                100.0 * e[0],
                100.0 * e[1],
                100.0 * e[2],
                100.0 * e[4]
            );
            // Second order where the error is above the noise of the cut's entry and exit
            // falling inside steps (their mean W sampled): at a/D = 0.05 all the errors are
            // below 0.5 % already at 40 steps, and not monotone.
            for k in 0..2 {
                assert!(e[k + 1] < e[k] / 2.0 || e[k] < 5e-3, "{e:?}");
            }
            assert!(e[4] < 0.02, "automatic steps: {e:?}");
        }
    }
}

/// Time-domain integration (RK4, 200 steps per period, 300 periods) of the delay equation at
/// 0.9 and 1.1 times the predicted SDM limit: the vibration decays below and grows above,
/// at full and at low immersion (the flip lobes included).
#[test]
fn time_domain_confirms_the_limit() {
    for immersion in [1.0, 0.05] {
        let (modal, cutting) = benchmark(immersion);
        for rpm in [7000.0, 11000.0, 16000.0] {
            let l = lobes(&modal, &cutting, (rpm, rpm + 1.0), 2, LobeMethod::Sdm);
            let a = l.depth_m[0];
            let below = simulate(&modal, &cutting, rpm, 0.9 * a, 300, 200).unwrap();
            let above = simulate(&modal, &cutting, rpm, 1.1 * a, 300, 200).unwrap();
            println!(
                "a/D {immersion}, {rpm} rpm, limit {:.4} mm: growth {:.5} / {:.5}",
                1e3 * a,
                below.growth_per_period,
                above.growth_per_period
            );
            assert!(below.growth_per_period < 1.0, "{rpm} rpm: grows below the limit");
            assert!(above.growth_per_period > 1.0, "{rpm} rpm: decays above the limit");
            // A flip boundary: the growing vibration alternates its sign every tooth period.
            if l.boundaries[0][0].kind == Bifurcation::Flip {
                let x = &above.period_samples;
                let tail = &x[x.len() - 40..];
                let alternating = tail.windows(2).filter(|w| w[0][0] * w[1][0] < 0.0).count();
                println!("  flip: {alternating} of 39 sign changes per period");
                assert!(alternating >= 37, "{rpm} rpm: not period doubling");
            }
        }
    }
}

/// An independent reference for the benchmark: the Floquet multipliers of the milling delay
/// equation of the one-DOF tool, written here from the papers' model (Insperger & Stépán 2004,
/// Eq. 1 of the one-DOF example: `ẍ + 2ζω ẋ + ω² x = −(a h(t)/m) (x(t) − x(t − τ))`,
/// `h(t) = Σ_j g_j sin φ_j (K_t cos φ_j + K_n sin φ_j)`), not from [`Cutting`]: the monodromy
/// matrix of a classical fourth-order Runge–Kutta integration with the exact, time-varying
/// `h(t)` (no step averages), the grid aligned with the tooth's entry so that `h` is smooth on
/// every step, the delayed values at the half steps by cubic Hermite interpolation of the
/// previous period's `(x, ẋ)`; the free flight after the cut by 400 RK4 steps (no delay term
/// there). Its state is the present `(x, ẋ)` and the previous period's nodes in the cut, so
/// its dimension is `2 (n_cut + 2)`; the spectral radius by faer's dense eigenvalues.
fn reference_radius(immersion: f64, rpm: f64, depth: f64, n_cut: usize) -> f64 {
    use std::f64::consts::PI;
    let (m, wn, zeta, kt, kn, teeth) = (0.03993, 2.0 * PI * 922.0, 0.011, 6e8, 2e8, 2.0);
    let omega = rpm * 2.0 * PI / 60.0;
    let tau = 2.0 * PI / (teeth * omega);
    // Down milling: the tooth enters at φ_st = arccos(2 a_e/D − 1) and leaves at π.
    let phi_st = (2.0 * immersion - 1.0).acos();
    let t_cut = ((PI - phi_st) / omega).min(tau);
    let h = |t: f64| {
        let phi = phi_st + omega * t;
        phi.sin() * (kt * phi.cos() + kn * phi.sin())
    };
    // ẍ = f(t, x, ẋ, x_delayed).
    let acc = |t: f64, x: f64, v: f64, xd: f64| {
        -2.0 * zeta * wn * v - wn * wn * x - depth * h(t) / m * (x - xd)
    };
    let dt = t_cut / n_cut as f64;
    let nodes = n_cut + 1;
    let dim = 2 + 2 * nodes;
    // z = (x0, v0, X[0..nodes], V[0..nodes]): present state, previous cut's nodes.
    let apply = |z: &[f64]| -> Vec<f64> {
        let (hx, hv) = (&z[2..2 + nodes], &z[2 + nodes..]);
        let delayed = |k: usize, s: f64| {
            // Cubic Hermite on node interval k at s ∈ [0, 1].
            let (s2, s3) = (s * s, s * s * s);
            (2.0 * s3 - 3.0 * s2 + 1.0) * hx[k]
                + (s3 - 2.0 * s2 + s) * dt * hv[k]
                + (-2.0 * s3 + 3.0 * s2) * hx[k + 1]
                + (s3 - s2) * dt * hv[k + 1]
        };
        let mut out = vec![0.0; dim];
        let (mut x, mut v) = (z[0], z[1]);
        out[2] = x;
        out[2 + nodes] = v;
        for k in 0..n_cut {
            let t = k as f64 * dt;
            let (d0, dh, d1) = (hx[k], delayed(k, 0.5), hx[k + 1]);
            let (k1x, k1v) = (v, acc(t, x, v, d0));
            let (k2x, k2v) =
                (v + 0.5 * dt * k1v, acc(t + 0.5 * dt, x + 0.5 * dt * k1x, v + 0.5 * dt * k1v, dh));
            let (k3x, k3v) =
                (v + 0.5 * dt * k2v, acc(t + 0.5 * dt, x + 0.5 * dt * k2x, v + 0.5 * dt * k2v, dh));
            let (k4x, k4v) = (v + dt * k3v, acc(t + dt, x + dt * k3x, v + dt * k3v, d1));
            x += dt / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
            v += dt / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
            out[2 + k + 1] = x;
            out[2 + nodes + k + 1] = v;
        }
        let free = tau - t_cut;
        if free > 0.0 {
            let steps = 400;
            let df = free / steps as f64;
            let f = |x: f64, v: f64| (v, -2.0 * zeta * wn * v - wn * wn * x);
            for _ in 0..steps {
                let (k1x, k1v) = f(x, v);
                let (k2x, k2v) = f(x + 0.5 * df * k1x, v + 0.5 * df * k1v);
                let (k3x, k3v) = f(x + 0.5 * df * k2x, v + 0.5 * df * k2v);
                let (k4x, k4v) = f(x + df * k3x, v + df * k3v);
                x += df / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
                v += df / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
            }
        }
        out[0] = x;
        out[1] = v;
        out
    };
    let mut phi = faer::Mat::<f64>::zeros(dim, dim);
    let mut e = vec![0.0; dim];
    for j in 0..dim {
        e.iter_mut().for_each(|x| *x = 0.0);
        e[j] = 1.0;
        let col = apply(&e);
        for i in 0..dim {
            phi[(i, j)] = col[i];
        }
    }
    phi.eigenvalues().unwrap().iter().map(|z| z.norm()).fold(0.0, f64::max)
}

/// The reference converges: its radius with 150 and 300 steps in the cut agrees to 1e-4 at a
/// point of each immersion (measured 2.3e-5 at a/D = 1). The radius changes by O(1) over the
/// ±2.5 % depth bracket of the comparison below, so 1e-4 in the radius is ~1e-4 in depth.
#[test]
fn dde_reference_converges() {
    for (immersion, rpm, depth) in [(1.0, 9000.0, 0.5e-3), (0.05, 18000.0, 1.3e-3)] {
        let r1 = reference_radius(immersion, rpm, depth, 150);
        let r2 = reference_radius(immersion, rpm, depth, 300);
        assert!((r1 - r2).abs() < 1e-4, "a/D {immersion}: {r1} vs {r2}");
    }
}

/// The benchmark chart of the semi-discretization papers (one-DOF tool of [`benchmark`], down
/// milling, 5000–25000 rpm, 0–10 mm; a/D = 1 and 0.05) against the independent DDE reference
/// above: at 9 speeds across the chart, every boundary SDM finds below 10 mm is one of the
/// reference's — stable at 0.975 × its depth and unstable at 1.025 × (or the reverse for the
/// floor of a stable island). The published charts themselves are figures (their values could
/// not be retrieved as numbers); ±2.5 % is finer than reading them (a 10 mm axis read to
/// 0.1 mm is ±1 % at the top, ±30 % at the 0.3 mm minimum) and covers the automatic step
/// rule's 2 % (the convergence test).
#[test]
fn benchmark_chart_matches_an_independent_dde_reference() {
    for immersion in [1.0, 0.05] {
        let (modal, cutting) = benchmark(immersion);
        let p = LobeParams {
            rpm: (5000.0, 25000.0),
            points: 41,
            method: LobeMethod::Sdm,
            sdm_depth_max: 10e-3,
            ..Default::default()
        };
        let l = Lobes::compute(&modal, &cutting, &p).unwrap();
        let mut checked = 0;
        let mut flips = 0;
        for i in (0..41).step_by(5) {
            let rpm = l.rpm[i];
            for c in &l.boundaries[i] {
                let below = reference_radius(immersion, rpm, 0.975 * c.depth_m, 150);
                let above = reference_radius(immersion, rpm, 1.025 * c.depth_m, 150);
                let (s_below, s_above) = (below < 1.0, above < 1.0);
                assert!(
                    s_below == c.to_unstable && s_above != c.to_unstable,
                    "a/D {immersion}, {rpm} rpm: SDM boundary at {:.4} mm ({:?}), reference \
                     radius {below:.5} at −2.5 %, {above:.5} at +2.5 %",
                    c.depth_m * 1e3,
                    c.kind
                );
                checked += 1;
                flips += usize::from(c.kind == Bifurcation::Flip);
            }
        }
        assert!(checked >= 9, "a/D {immersion}: only {checked} boundaries checked");
        if immersion < 0.5 {
            assert!(flips >= 1, "a/D {immersion}: no flip boundary among the checked speeds");
        }
    }
}

/// The benchmark against an independent, public code: J. Li's (University of British Columbia,
/// 2019) Matlab implementation of the zeroth-order semi-discretization (Insperger & Stépán,
/// IJNME 55, 2002) for this one-DOF tool, `Cutting/Stability/TimeDomain/SemiDis/Milling/
/// OneDOFMilling.m` of the GitHub repository leekunhwee/Dynamics (commit e166f31), run
/// unchanged but for its immersion, speeds, steps per period, depth grid and the printout, with
/// GNU Octave 7.3; its critical depth is the linear interpolation of its spectral radius
/// through 1 between the two grid depths around the first crossing (mm, down milling).
///
/// **Slotting** (a/D = 1; 40 and 80 steps, a 0.02 mm grid over 0–10 mm): its values change by
/// 13 %, 2.9 %, 1.3 % and 0.5 % from 40 to 80 steps, so two checks: this code's critical depth
/// is within that change of the 80-step value (the bound of the 80-step error for a method
/// converging at first order or faster), and within 1.5 % of the extrapolation for
/// second-order convergence, `(4 a₈₀ − a₄₀)/3` (measured 1.0 %, 0.5 %, 0.4 %, 0.3 %; the
/// tolerance is this code's own step error, up to 2 % on the steep flanks,
/// `sdm_converges_with_the_steps`: 5000 rpm is on one).
///
/// **Low immersion** (a/D = 0.05, the flip lobes at 10000 and 15000 rpm and a Hopf lobe at
/// 20000; 40 and 80 steps on the 0.02 mm grid over 0–10 mm, 160 steps on a 0.002–0.008 mm grid
/// over ±3 % of the 80-step value, which is stable at its foot): the values converge at no
/// single order (the changes from 80 to 160 steps are 0.38, 0.50 and 0.28 of those from 40 to
/// 80; the cut, 14 % of the period, holds 6–23 steps and its entry and exit fall inside
/// steps), so no extrapolation; the 160-step value changes by at most 0.32 % from 80 steps
/// (0.32 %, 0.15 %, 0.13 %), by half or less of the 40-to-80 change, so its own error is
/// about that. This code's critical depth is within 1 % of the 160-step value: that
/// 0.32 %, this code's automatic-step error at low immersion (below 0.5 %,
/// `sdm_converges_with_the_steps`) and the boundary's 1e-3 tolerance (measured 0.3 %, 0.5 %,
/// 0.7 %).
#[test]
fn benchmark_matches_an_independent_public_code() {
    // (rpm, 40 steps, 80 steps) of the code above, mm.
    let reference = [
        (5000.0, 0.479871, 0.424620),
        (10000.0, 0.335032, 0.325496),
        (15000.0, 0.393165, 0.388244),
        (20000.0, 1.427870, 1.420055),
    ];
    let (modal, cutting) = benchmark(1.0);
    let p = LobeParams {
        rpm: (5000.0, 20000.0),
        points: 4,
        method: LobeMethod::Sdm,
        sdm_depth_max: 10e-3,
        ..Default::default()
    };
    let l = Lobes::compute(&modal, &cutting, &p).unwrap();
    for (i, &(rpm, a40, a80)) in reference.iter().enumerate() {
        assert!((l.rpm[i] - rpm).abs() < 1e-9);
        let a = l.depth_m[i] * 1e3;
        let richardson = (4.0 * a80 - a40) / 3.0;
        println!("{rpm} rpm: {a:.4} mm; public code {a40} (40 steps), {a80} (80), extrapolated {richardson:.4}");
        assert!((a - a80).abs() <= (a40 - a80).abs(), "{rpm} rpm: {a} mm vs {a80} (80 steps)");
        assert!(
            (a - richardson).abs() <= 0.015 * richardson,
            "{rpm} rpm: {a} mm vs the extrapolation {richardson}"
        );
    }
    // a/D = 0.05: (rpm, 40, 80, 160 steps) of the code above, mm.
    let reference = [
        (10000.0, 4.137870, 4.103482, 4.090511),
        (15000.0, 8.170591, 8.194978, 8.207164),
        (20000.0, 2.311873, 2.301334, 2.298414),
    ];
    let (modal, cutting) = benchmark(0.05);
    let p = LobeParams { rpm: (10000.0, 20000.0), points: 3, ..p };
    let l = Lobes::compute(&modal, &cutting, &p).unwrap();
    for (i, &(rpm, a40, a80, a160)) in reference.iter().enumerate() {
        assert!((l.rpm[i] - rpm).abs() < 1e-9);
        let a = l.depth_m[i] * 1e3;
        println!(
            "a/D 0.05, {rpm} rpm: {a:.4} mm ({:?}); public code {a40} / {a80} / {a160} (40 / 80 / \
             160 steps), {:+.2} % from 160",
            l.boundaries[i][0].kind,
            100.0 * (a / a160 - 1.0)
        );
        assert!((a - a160).abs() <= 0.01 * a160, "{rpm} rpm: {a} mm vs {a160} (160 steps)");
    }
}
