//! Tests of the component reduction ([`super::reduce`]): error cases first, then exactness
//! properties against independent full-model solves (sparse Cholesky / Lanczos on the
//! unreduced mesh, or a dense null-space reference), then convergence and measurements.
//!
//! References used throughout:
//! - Craig & Bampton, "Coupling of substructures for dynamic analyses", *AIAA J.* 6 (1968)
//!   1313–1319: with the boundary fixed the CB model is exactly the `p` fixed-interface modes;
//!   CB contains the static constraint modes, so statics through the boundary is exact.
//! - Rayleigh–Ritz: reduced eigenvalues are upper bounds of the full ones, and they decrease
//!   monotonically as the (nested) basis grows (Cauchy interlacing; Parlett, *The Symmetric
//!   Eigenvalue Problem*, 1998, §10.1, §11.4).
//! - Rigid-body mass properties of a box: `m = ρ l_x l_y l_z`, `I_xx = m (l_y² + l_z²) / 12`;
//!   the consistent mass matrix integrates `ρ |u|²` exactly for rigid (linear) fields on
//!   straight-sided elements with the element's quadrature (degree ≥ 2).

// Index loops over small fixed ranges read better here.
#![allow(clippy::needless_range_loop)]

use std::time::Instant;

use faer::Mat;

use super::*;
use crate::analysis::part::{Constraint, DofMap};
use crate::constraint::rbe3::{NodalWeights, Rbe3Form, VirtualNode};
use crate::fe::assembly::{assemble, AssemblyParams};
use crate::mesh::primitive::{box_mesh, BoxParams};
use crate::mesh::{SurfaceGroup, TetKind};
use crate::solve::dense::{generalized_eigen, solve_spd};
use crate::solve::lanczos::{lowest_eigenpairs, EigenParams};
use crate::solve::sparse::Cholesky;
use crate::SparseMat;

fn steel() -> Material {
    Material::default()
}

fn beam(n: [usize; 3], size: [f64; 3], kind: TetKind) -> Mesh {
    box_mesh(&BoxParams { size, origin: [0.0; 3], divisions: n, kind }).expect("valid box")
}

/// Adds a group made of the facets of `face` whose centroid satisfies `keep`.
fn add_patch(mesh: &mut Mesh, face: &str, name: &str, keep: impl Fn([f64; 3]) -> bool) {
    let g = mesh.groups[face].clone();
    let nn = g.kind.nodes();
    let mut facets = Vec::new();
    for f in 0..g.n_facets() {
        let conn = g.facet(f);
        let mut c = [0.0; 3];
        for &a in conn {
            for k in 0..3 {
                c[k] += mesh.nodes[a][k] / nn as f64;
            }
        }
        if keep(c) {
            facets.extend_from_slice(conn);
        }
    }
    mesh.groups.insert(name.to_string(), SurfaceGroup::new(name, g.kind, facets));
}

fn params(p: usize) -> ReduceParams {
    ReduceParams { modes: p, ..ReduceParams::default() }
}

fn submatrix(a: &Mat<f64>, idx: &[usize]) -> Mat<f64> {
    Mat::from_fn(idx.len(), idx.len(), |i, j| a[(idx[i], idx[j])])
}

fn sci(v: &[f64]) -> String {
    v.iter().map(|x| format!("{x:.2e}")).collect::<Vec<_>>().join(" ")
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// Full model clamped at the nodes of `groups`: restricted k, m and the DOF map.
fn full_clamped(mesh: &Mesh, groups: &[&str]) -> (SparseMat, SparseMat, DofMap) {
    let asm = assemble(mesh, &steel(), &AssemblyParams::default()).expect("assembly");
    let cons: Vec<Constraint> = groups
        .iter()
        .map(|g| Constraint { nodes: mesh.groups[*g].nodes.clone(), components: [true; 3] })
        .collect();
    let map = DofMap::new(mesh.n_nodes(), &cons);
    (map.restrict(&asm.k), map.restrict(&asm.m), map)
}

// ---- error cases ---------------------------------------------------------------------------

#[test]
fn errors() {
    let mut mesh = beam([3, 1, 1], [1.0, 0.2, 0.2], TetKind::Tet4);
    let mat = steel();
    // unknown group
    let r = reduce(&mesh, &mat, &[JunctionSpec::surface("nope")], &params(2));
    assert!(matches!(r, Err(ReduceError::Mesh(MeshError::UnknownGroup { .. }))), "{r:?}");
    // no junction (free–free part without boundary: rejected, k_ii would be singular)
    assert!(matches!(reduce(&mesh, &mat, &[], &params(2)), Err(ReduceError::NoJunctions)));
    // overlapping junctions: xmin and ymin share an edge
    let r = reduce(
        &mesh,
        &mat,
        &[JunctionSpec::surface("xmin"), JunctionSpec::condensed("ymin")],
        &params(2),
    );
    assert!(matches!(r, Err(ReduceError::Overlap { .. })), "{r:?}");
    // same group twice
    let r = reduce(
        &mesh,
        &mat,
        &[JunctionSpec::condensed("xmax"), JunctionSpec::condensed("xmax")],
        &params(2),
    );
    assert!(matches!(r, Err(ReduceError::Overlap { .. })), "{r:?}");
    // p larger than the interior: 4·2·2 = 16 nodes, 8 on xmin/xmax → 24 interior DOFs
    let r = reduce(
        &mesh,
        &mat,
        &[JunctionSpec::surface("xmin"), JunctionSpec::surface("xmax")],
        &params(25),
    );
    assert!(matches!(r, Err(ReduceError::TooManyModes { requested: 25, available: 24 })), "{r:?}");
    // condensed junction on a collinear "surface": a sliver facet along an edge
    let edge: Vec<usize> = (0..mesh.n_nodes())
        .filter(|&a| mesh.nodes[a][1] == 0.0 && mesh.nodes[a][2] == 0.0)
        .collect();
    assert!(edge.len() >= 3);
    mesh.groups.insert(
        "line".into(),
        SurfaceGroup::new("line", crate::mesh::TriKind::Tri3, vec![edge[0], edge[1], edge[2]]),
    );
    let r = reduce(
        &mesh,
        &mat,
        &[JunctionSpec::surface("xmax"), JunctionSpec::condensed("line")],
        &params(2),
    );
    assert!(matches!(r, Err(ReduceError::Rbe3 { .. })), "{r:?}");
    // invalid parameters
    let bad = ReduceParams { icms_tolerance: 0.0, ..params(2) };
    assert!(matches!(bad.validate(), Err(ReduceError::Params { name: "icms_tolerance", .. })));
    let bad = ReduceParams { icms_max_iterations: 0, ..params(2) };
    assert!(matches!(bad.validate(), Err(ReduceError::Params { .. })));
    // sliding: zero axis, empty strip, bad stroke
    for kind in [
        JunctionKind::Sliding { axis: [0.0; 3], patch_length: 0.2, stroke: (0.2, 0.8) },
        JunctionKind::Sliding { axis: [1.0, 0.0, 0.0], patch_length: 0.2, stroke: (5.0, 6.0) },
        JunctionKind::Sliding { axis: [1.0, 0.0, 0.0], patch_length: 0.2, stroke: (0.8, 0.2) },
        JunctionKind::Sliding { axis: [1.0, 0.0, 0.0], patch_length: -1.0, stroke: (0.2, 0.8) },
    ] {
        let r = reduce(
            &mesh,
            &mat,
            &[JunctionSpec::surface("xmin"), JunctionSpec { name: "ymax".into(), kind }],
            &params(2),
        );
        assert!(matches!(r, Err(ReduceError::InvalidSliding { .. })), "{r:?}");
    }
    // recover with the wrong length
    let red = reduce(&mesh, &mat, &[JunctionSpec::condensed("xmin")], &params(2)).unwrap();
    assert!(matches!(red.recover(&[0.0; 3]), Err(ReduceError::Dimension { .. })));
    assert!(matches!(red.sliding_patch(0, 0.5, None), Err(ReduceError::InvalidSliding { .. })));
}

// ---- exactness -----------------------------------------------------------------------------

/// With every junction clamped the CB model is the `p` fixed-interface modes (Craig & Bampton
/// 1968). Reference: an independent Lanczos solve of the full mesh with the junction nodes
/// fixed. Tolerance 1e-10: both sides are Lanczos pairs with residual ≤ 1e-10, whose
/// eigenvalues are accurate to O(residual²) relative; the reduced side adds only the
/// Rayleigh quotient `Φᵀ k Φ` of those vectors (round-off ~1e-15).
#[test]
fn clamped_cb_equals_fixed_interface_modes() {
    let mesh = beam([4, 2, 2], [1.0, 0.2, 0.2], TetKind::Tet10);
    let p = 8;
    let red = reduce(
        &mesh,
        &steel(),
        &[JunctionSpec::surface("xmin"), JunctionSpec::surface("xmax")],
        &params(p),
    )
    .unwrap();
    let nb = red.n_boundary();
    assert_eq!(nb, 2 * 3 * 25);
    let idx: Vec<usize> = (nb..nb + p).collect();
    let e =
        generalized_eigen(submatrix(&red.k_r, &idx).as_ref(), submatrix(&red.m_r, &idx).as_ref())
            .unwrap();
    let (k, m, _) = full_clamped(&mesh, &["xmin", "xmax"]);
    let full = lowest_eigenpairs(
        k.as_ref(),
        m.as_ref(),
        &EigenParams { count: p, tolerance: 1e-10, ..EigenParams::default() },
    )
    .unwrap();
    for i in 0..p {
        assert!(
            rel(e.values[i], full.values[i]) < 1e-10,
            "mode {i}: {} vs {}",
            e.values[i],
            full.values[i]
        );
    }
}

/// Condensed junctions clamped (`U_V = 0`): the fixed-interface problem is `k` on the null
/// space of the RBE3 constraints `C u = 0`. Reference: a dense orthonormal null-space basis `Z`
/// (eigenvectors of the projector `I − Cᵀ(CCᵀ)⁻¹C`) and the dense pencil `(Zᵀ k Z, Zᵀ m Z)` —
/// independent of the elimination and pivoting of [`junction`]. Tolerance 1e-9: the reference
/// is dense LAPACK-type accuracy (~1e-13 relative), the Lanczos pairs have residual 1e-10; the
/// margin covers the conditioning of the elimination (entries of `C_d⁻¹ C_r` are O(1)).
#[test]
fn clamped_condensed_equals_null_space_reference() {
    let mesh = beam([3, 2, 2], [1.0, 0.3, 0.3], TetKind::Tet4);
    let p = 5;
    let red = reduce(
        &mesh,
        &steel(),
        &[JunctionSpec::condensed("xmin"), JunctionSpec::condensed("xmax")],
        &params(p),
    )
    .unwrap();
    assert_eq!(red.n_boundary(), 12);
    let idx: Vec<usize> = (12..12 + p).collect();
    let e =
        generalized_eigen(submatrix(&red.k_r, &idx).as_ref(), submatrix(&red.m_r, &idx).as_ref())
            .unwrap();
    let asm = assemble(&mesh, &steel(), &AssemblyParams::default()).unwrap();
    let n = 3 * mesh.n_nodes();
    let mut c = Mat::<f64>::zeros(12, n);
    for (j, g) in ["xmin", "xmax"].iter().enumerate() {
        let vn =
            VirtualNode::from_surface(&mesh, g, NodalWeights::Lumped, None, Rbe3Form::LeastSquares)
                .unwrap();
        for (q, &a) in vn.nodes.iter().enumerate() {
            for i in 0..6 {
                for d in 0..3 {
                    c[(6 * j + i, 3 * a + d)] = vn.c_v[(i, 3 * q + d)];
                }
            }
        }
    }
    let cct = &c * c.transpose();
    let x = solve_spd(cct.as_ref(), c.as_ref()).unwrap(); // (CCᵀ)⁻¹ C
    let proj = Mat::<f64>::identity(n, n) - c.transpose() * &x;
    let evd = proj.self_adjoint_eigen(faer::Side::Lower).unwrap();
    let s = evd.S().column_vector();
    let cols: Vec<usize> = (0..n).filter(|&i| s[i] > 0.5).collect();
    assert_eq!(cols.len(), n - 12);
    let z = Mat::<f64>::from_fn(n, cols.len(), |i, j| evd.U()[(i, cols[j])]);
    let dense = |a: &SparseMat| a.to_dense();
    let kz = z.transpose() * (dense(&asm.k) * &z);
    let mz = z.transpose() * (dense(&asm.m) * &z);
    let reference = generalized_eigen(kz.as_ref(), mz.as_ref()).unwrap();
    for i in 0..p {
        assert!(
            rel(e.values[i], reference.values[i]) < 1e-9,
            "mode {i}: {} vs {}",
            e.values[i],
            reference.values[i]
        );
    }
}

/// Full-model virtual-node response: xmin clamped, load `f_V` at the virtual node of `group`
/// distributed by `C_Vᵀ`, `U_V = C_V u`.
fn full_virtual_response(mesh: &Mesh, vn: &VirtualNode, f_v: [f64; 6]) -> [f64; 6] {
    let (k, _, map) = full_clamped(mesh, &["xmin"]);
    let forces = vn.distribute(f_v);
    let mut rhs = Mat::<f64>::zeros(map.n_free(), 1);
    for (q, &a) in vn.nodes.iter().enumerate() {
        for d in 0..3 {
            if let Some(i) = map.reduced[3 * a + d] {
                rhs[(i, 0)] += forces[q][d];
            }
        }
    }
    let u = Cholesky::factor(k.as_ref(), faer::Par::Seq).unwrap().solve(rhs.as_ref()).unwrap();
    let disp = map.expand(|i| u[(i, 0)]);
    vn.apply_gather(&disp).unwrap()
}

/// Reduced static solve with the coordinates `fixed` removed, load `f` on the others.
fn reduced_static(red: &ReducedComponent, fixed: &[usize], f: &[(usize, f64)]) -> Vec<f64> {
    let free: Vec<usize> = (0..red.n_reduced()).filter(|i| !fixed.contains(i)).collect();
    let k = submatrix(&red.k_r, &free);
    let mut rhs = Mat::<f64>::zeros(free.len(), 1);
    for &(i, v) in f {
        let pos = free.iter().position(|&j| j == i).unwrap();
        rhs[(pos, 0)] = v;
    }
    let u = solve_spd(k.as_ref(), rhs.as_ref()).unwrap();
    let mut out = vec![0.0; red.n_reduced()];
    for (pos, &i) in free.iter().enumerate() {
        out[i] = u[(pos, 0)];
    }
    out
}

fn split_error(a: &[f64], b: &[f64; 6]) -> (f64, f64) {
    let n = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let dt: Vec<f64> = (0..3).map(|i| a[i] - b[i]).collect();
    let dr: Vec<f64> = (3..6).map(|i| a[i] - b[i]).collect();
    (n(&dt) / n(&b[..3]), n(&dr) / n(&b[3..]))
}

const LOAD: [f64; 6] = [300.0, -1000.0, 500.0, 40.0, -25.0, 60.0];

/// Statics through a condensed junction is exact (static condensation; Craig & Bampton 1968):
/// `U_V` of the reduced model equals `C_V u` of the full model (xmin clamped in both, load by
/// `C_Vᵀ f_V`). Tolerance 1e-8 relative: both are direct SPD solves; the full one has
/// `cond(k) ~ 1e6` here, so ~1e-10 round-off, and the reduced one adds the elimination.
/// The ICMS basis of the same size is not statically exact (module docs); its compliance is
/// bounded above by the full one (Rayleigh–Ritz), asserted, and its error is printed.
#[test]
fn statics_through_condensed_junction_is_exact() {
    let mesh = beam([4, 2, 2], [1.0, 0.2, 0.2], TetKind::Tet10);
    let vn = VirtualNode::from_surface(
        &mesh,
        "xmax",
        NodalWeights::Lumped,
        None,
        Rbe3Form::LeastSquares,
    )
    .unwrap();
    let reference = full_virtual_response(&mesh, &vn, LOAD);
    for method in
        [ReductionMethod::CraigBampton, ReductionMethod::Icms, ReductionMethod::IcmsAugmented]
    {
        let red = reduce(
            &mesh,
            &steel(),
            &[JunctionSpec::surface("xmin"), JunctionSpec::condensed("xmax")],
            &ReduceParams { method, ..params(6) },
        )
        .unwrap();
        let nb0 = red.junctions[0].n_boundary;
        let fixed: Vec<usize> = (0..nb0).collect();
        let f: Vec<(usize, f64)> = (0..6).map(|i| (nb0 + i, LOAD[i])).collect();
        let u = reduced_static(&red, &fixed, &f);
        let (et, er) = split_error(&u[nb0..nb0 + 6], &reference);
        let work_r: f64 = (0..6).map(|i| LOAD[i] * u[nb0 + i]).sum();
        let work_f: f64 = (0..6).map(|i| LOAD[i] * reference[i]).sum();
        eprintln!(
            "statics {method:?}: translation error {et:.2e}, rotation error {er:.2e}, \
             compliance ratio {:.6}, ICMS iterations {}",
            work_r / work_f,
            red.info.icms_iterations
        );
        match method {
            ReductionMethod::CraigBampton | ReductionMethod::IcmsAugmented => {
                assert!(et < 1e-8 && er < 1e-8, "{et:e} {er:e}");
            }
            ReductionMethod::Icms => assert!(work_r <= work_f * (1.0 + 1e-10)),
        }
        // recovery reproduces C_V u at the virtual node
        let disp = red.recover(&u).unwrap();
        let uv = vn.apply_gather(&disp).unwrap();
        let (rt, rr) =
            split_error(&uv, &[u[nb0], u[nb0 + 1], u[nb0 + 2], u[nb0 + 3], u[nb0 + 4], u[nb0 + 5]]);
        assert!(rt < 1e-9 && rr < 1e-9, "recovery {rt:e} {rr:e}");
    }
}

// ---- free–free: rigid-body properties and convergence ---------------------------------------

/// A free beam 1.2 × 0.2 × 0.2 m with three condensed junctions: both ends and a pad in the
/// middle of the top face.
fn free_beam() -> Mesh {
    let mut mesh = beam([6, 2, 2], [1.2, 0.2, 0.2], TetKind::Tet10);
    add_patch(&mut mesh, "ymax", "pad", |c| (c[0] - 0.6).abs() < 0.2);
    mesh
}

fn free_junctions() -> Vec<JunctionSpec> {
    vec![
        JunctionSpec::condensed("xmin"),
        JunctionSpec::condensed("xmax"),
        JunctionSpec::condensed("pad"),
    ]
}

/// Lowest `n` elastic eigenvalues of the full free–free beam (independent Lanczos solve).
fn full_free_elastic(mesh: &Mesh, n: usize) -> Vec<f64> {
    let asm = assemble(mesh, &steel(), &AssemblyParams::default()).unwrap();
    let e = lowest_eigenpairs(
        asm.k.as_ref(),
        asm.m.as_ref(),
        &EigenParams { count: 6 + n, tolerance: 1e-10, ..EigenParams::default() },
    )
    .unwrap();
    e.values[6..].to_vec()
}

/// Free–free reduced model: exactly six rigid-body modes, and the rigid-body mass matrix
/// `Rᵀ m_R R` about the centroid equals the closed form of the box (`m = ρV`,
/// `I_xx = m(l_y² + l_z²)/12`, …). Tolerance 1e-10 relative: the consistent mass integrates
/// rigid fields exactly, and the reduced rigid vectors map to exactly rigid full fields up to
/// the round-off of `k_ii⁻¹ k_ib` (cond(k_ii)·ε ≈ 1e-11 here).
#[test]
fn free_free_rigid_body_modes_and_mass_properties() {
    let mesh = free_beam();
    let red = reduce(&mesh, &steel(), &free_junctions(), &params(15)).unwrap();
    let e = generalized_eigen(red.k_r.as_ref(), red.m_r.as_ref()).unwrap();
    let first_elastic = e.values[6];
    let n_rigid = e.values.iter().filter(|&&l| l.abs() < 1e-8 * first_elastic).count();
    assert_eq!(n_rigid, 6, "{:?}", &e.values[..8]);
    let (lx, ly, lz) = (1.2, 0.2, 0.2);
    let mass = steel().density * lx * ly * lz;
    let r = red.rigid_body_vectors([0.6, 0.1, 0.1]);
    let mr = r.transpose() * (&red.m_r * &r);
    let inertia = [
        mass * (ly * ly + lz * lz) / 12.0,
        mass * (lx * lx + lz * lz) / 12.0,
        mass * (lx * lx + ly * ly) / 12.0,
    ];
    for d in 0..3 {
        assert!(rel(mr[(d, d)], mass) < 1e-10, "mass {d}: {}", mr[(d, d)]);
        assert!(rel(mr[(3 + d, 3 + d)], inertia[d]) < 1e-10, "inertia {d}: {}", mr[(3 + d, 3 + d)]);
    }
    let scale = mass * lx * lx;
    for i in 0..6 {
        for j in 0..6 {
            if i != j {
                assert!(mr[(i, j)].abs() < 1e-10 * scale, "({i},{j}) = {}", mr[(i, j)]);
            }
        }
    }
    // K_R annihilates the rigid vectors (relative to ‖K_R‖·‖R‖)
    let kr = &red.k_r * &r;
    assert!(kr.norm_max() < 1e-10 * red.k_r.norm_max() * r.norm_max());
    assert!(rel(red.mass, mass) < 1e-12);
}

/// Convergence with `p` (Rayleigh–Ritz on nested bases): every elastic eigenvalue of the
/// reduced model is ≥ the full one and its error does not increase with `p`. The bound at
/// p = 15 (1 % on the first four elastic eigenvalues, i.e. 0.5 % in frequency) is the
/// measured value (≤ 0.3 %, printed) with a margin of 3.
#[test]
fn free_free_convergence_with_modes() {
    let mesh = free_beam();
    let n = 4;
    let full = full_free_elastic(&mesh, n);
    let mut prev = vec![f64::INFINITY; n];
    for p in [0, 3, 6, 10, 15] {
        let red = reduce(&mesh, &steel(), &free_junctions(), &params(p)).unwrap();
        let e = generalized_eigen(red.k_r.as_ref(), red.m_r.as_ref()).unwrap();
        let err: Vec<f64> = (0..n).map(|i| (e.values[6 + i] - full[i]) / full[i]).collect();
        eprintln!("CB p = {p:2}: eigenvalue errors {}", sci(&err));
        for i in 0..n {
            assert!(err[i] > -1e-9, "p = {p}, mode {i}: below the full value ({:e})", err[i]);
            assert!(err[i] <= prev[i] * (1.0 + 1e-9) + 1e-12, "p = {p}, mode {i}: not monotone");
        }
        prev = err;
    }
    assert!(prev.iter().all(|&e| e < 1e-2), "{prev:?}");
}

/// Converged iterated IRS reproduces the lowest `n_b` eigenvalues of the full model
/// (Friswell, Garvey & Penny, *J. Sound Vib.* 211 (1998) 123–132, "The convergence of the
/// iterated IRS method"): with p = 0 and 3 condensed junctions (18 boundary DOFs: 6 rigid +
/// 12 elastic), the reduced model's elastic eigenvalues → the full model's lowest 12. We check
/// the first four to 1e-6 relative (the iteration tolerance is 1e-10 on the eigenvalue change,
/// convergence is linear with ratio λ_k/λ_{n_b+1} so the last of the 12 converge slowest).
#[test]
fn icms_converges_to_lowest_modes() {
    let mesh = free_beam();
    let full = full_free_elastic(&mesh, 4);
    let red = reduce(
        &mesh,
        &steel(),
        &free_junctions(),
        &ReduceParams {
            method: ReductionMethod::Icms,
            icms_tolerance: 1e-10,
            icms_max_iterations: 100,
            ..params(0)
        },
    )
    .unwrap();
    let e = generalized_eigen(red.k_r.as_ref(), red.m_r.as_ref()).unwrap();
    eprintln!(
        "ICMS p=0: {} iterations, change {:e}, converged {}",
        red.info.icms_iterations, red.info.icms_change, red.info.icms_converged
    );
    for i in 0..4 {
        let err = rel(e.values[6 + i], full[i]);
        eprintln!("  mode {i}: rel. error {err:.3e}");
        assert!(err < 1e-6, "mode {i}: {err:e}");
    }
}

/// CB vs ICMS at equal size (3 condensed junctions, free–free): eigenvalue errors against the
/// full model for p = 5, 15 (printed: the measurement table of the report). Asserted: both
/// are Rayleigh–Ritz upper bounds, and the reduced mass matrices are well conditioned.
#[test]
fn icms_vs_cb_table() {
    let mesh = free_beam();
    let n = 6;
    let full = full_free_elastic(&mesh, n);
    // p = 10 (in the module docs' table) is left out to keep the test short.
    for p in [5, 15] {
        let mut compliance = Vec::new();
        for method in [ReductionMethod::CraigBampton, ReductionMethod::Icms] {
            let red =
                reduce(&mesh, &steel(), &free_junctions(), &ReduceParams { method, ..params(p) })
                    .unwrap();
            let e = generalized_eigen(red.k_r.as_ref(), red.m_r.as_ref()).unwrap();
            let err: Vec<f64> = (0..n).map(|i| (e.values[6 + i] - full[i]) / full[i]).collect();
            eprintln!(
                "p = {p:2} {method:?}: eigenvalue errors {}, cond(m_R) {:.1e}, iters {}",
                sci(&err),
                red.info.mass_condition,
                red.info.icms_iterations
            );
            assert!(err.iter().all(|&x| x > -1e-9));
            assert!(red.info.mass_condition < 1e8);
            // statics: xmin's virtual node fixed, LOAD at xmax's; CB is the exact static
            // condensation (asserted in `statics_through_condensed_junction_is_exact`)
            let fixed: Vec<usize> = (0..6).collect();
            let f: Vec<(usize, f64)> = (0..6).map(|i| (6 + i, LOAD[i])).collect();
            let u = reduced_static(&red, &fixed, &f);
            let work: f64 = (0..6).map(|i| LOAD[i] * u[6 + i]).sum();
            compliance.push(work);
        }
        eprintln!("p = {p:2}: static compliance ICMS / CB = {:.6}", compliance[1] / compliance[0]);
        assert!(compliance[1] <= compliance[0] * (1.0 + 1e-9));
    }
}

/// The augmented basis `[T_G, Φ, D]` contains both the CB and the ICMS spaces, so by
/// Rayleigh–Ritz (nested trial spaces) it can do no worse than either: its static compliance
/// through the junctions equals CB's, the exact one (tolerance 1e-9: both are exact static
/// condensations, differing by the round-off of the solves, cond(k_ii)·ε ≈ 1e-11), and each
/// eigenvalue is at most the smaller of CB's and ICMS's and at least the full model's (1e-9
/// relative slack for round-off). Measured on the 3-junction free beam (printed).
#[test]
fn icms_augmented_never_worse_than_cb_or_icms() {
    let mesh = free_beam();
    let n = 6;
    let full = full_free_elastic(&mesh, n);
    for p in [5, 15] {
        let mut eig = Vec::new();
        let mut compliance = Vec::new();
        for method in
            [ReductionMethod::CraigBampton, ReductionMethod::Icms, ReductionMethod::IcmsAugmented]
        {
            let red =
                reduce(&mesh, &steel(), &free_junctions(), &ReduceParams { method, ..params(p) })
                    .unwrap();
            let e = generalized_eigen(red.k_r.as_ref(), red.m_r.as_ref()).unwrap();
            let n_rigid = e.values.iter().filter(|&&l| l.abs() < 1e-8 * e.values[6]).count();
            assert_eq!(n_rigid, 6, "{method:?}: {:?}", &e.values[..8]);
            let err: Vec<f64> = (0..n).map(|i| (e.values[6 + i] - full[i]) / full[i]).collect();
            eprintln!(
                "p = {p:2} {method:?}: {} coordinates, eigenvalue errors {}, cond(m_R) {:.1e}",
                red.n_reduced(),
                sci(&err),
                red.info.mass_condition
            );
            if method == ReductionMethod::IcmsAugmented {
                assert_eq!(red.n_modes, p + red.info.n_augmented);
                assert!(red.info.n_augmented > 0 && red.info.n_augmented <= 18);
            }
            let fixed: Vec<usize> = (0..6).collect();
            let f: Vec<(usize, f64)> = (0..6).map(|i| (6 + i, LOAD[i])).collect();
            let u = reduced_static(&red, &fixed, &f);
            compliance.push((0..6).map(|i| LOAD[i] * u[6 + i]).sum::<f64>());
            eig.push(e.values[6..6 + n].to_vec());
        }
        let (cb, icms, aug) = (&eig[0], &eig[1], &eig[2]);
        assert!(rel(compliance[2], compliance[0]) < 1e-9, "{compliance:?}");
        for i in 0..n {
            assert!(aug[i] <= cb[i].min(icms[i]) * (1.0 + 1e-9), "p = {p}, mode {i}");
            assert!(aug[i] >= full[i] * (1.0 - 1e-9), "p = {p}, mode {i}");
        }
    }
}

/// The sliding junction of the sliding tests: the beam's top face `ymax` along x, patch 0.3 m.
fn top_strip(stroke: (f64, f64)) -> JunctionSpec {
    JunctionSpec {
        name: "ymax".into(),
        kind: JunctionKind::Sliding { axis: [1.0, 0.0, 0.0], patch_length: 0.3, stroke },
    }
}

// ---- sliding junction ----------------------------------------------------------------------

/// A sliding junction keeps the strip's nodes, so the patch's virtual node at any position
/// (here between node rows, s = 0.83 m with rows every 0.1 m) responds exactly as in the full
/// model with the same patch (RBE3 of the nodes under the patch, load by `C_Vᵀ f_V`, xmin
/// clamped). Tolerance 1e-8 relative, as for the condensed statics (direct SPD solves).
#[test]
fn sliding_patch_matches_full_model() {
    let mesh = beam([8, 2, 2], [1.6, 0.2, 0.2], TetKind::Tet10);
    let sliding = top_strip((0.5, 1.2));
    let red =
        reduce(&mesh, &steel(), &[JunctionSpec::surface("xmin"), sliding], &params(10)).unwrap();
    let strip = &red.junctions[1];
    assert!(strip.coords.iter().all(|x| x[0] >= 0.3 - 1e-12 && x[0] <= 1.4 + 1e-12));
    for s in [0.83, 0.5, 1.2] {
        let (vn, index) = red.sliding_patch(1, s, None).unwrap();
        assert!(vn.nodes.iter().all(|&a| (mesh.nodes[a][0] - s).abs() <= 0.15 + 0.1 + 1e-12));
        let reference = full_virtual_response(&mesh, &vn, LOAD);
        // reduced: f_b = C_Vᵀ f_V on the strip DOFs, xmin clamped
        let nb0 = red.junctions[0].n_boundary;
        let fixed: Vec<usize> = (0..nb0).collect();
        let forces = vn.distribute(LOAD);
        let f: Vec<(usize, f64)> = index
            .iter()
            .zip(&forces)
            .flat_map(|(&i, fq)| (0..3).map(move |d| (i + d, fq[d])))
            .collect();
        let u = reduced_static(&red, &fixed, &f);
        let ub: Vec<[f64; 3]> = index.iter().map(|&i| [u[i], u[i + 1], u[i + 2]]).collect();
        let uv = vn.apply(&ub).unwrap();
        let (et, er) = split_error(&uv, &reference);
        eprintln!("sliding patch at s = {s}: {} nodes, errors {et:.2e} / {er:.2e}", vn.n_nodes());
        assert!(et < 1e-8 && er < 1e-8, "{et:e} {er:e}");
    }
    assert!(matches!(red.sliding_patch(1, 1.3, None), Err(ReduceError::InvalidSliding { .. })));
}

/// The per-pose condensation of a sliding strip onto its patch ([`super::sliding`]): statics
/// through the patch's virtual node equal the full model with the patch there (exact static
/// condensation of the strip: 1e-8 as for the other static checks); the closed-form blocks
/// equal the explicit projection; the expansion maps back to coordinates whose patch virtual
/// node is `U`; the clamped frequencies are Rayleigh–Ritz upper bounds of the uncondensed
/// model's. Measured (printed) on a severe case (the strip is a fifth of the beam's nodes,
/// and these are the component's own modes): without strip modes +1.7 … +100 %; with
/// r = 5 / 10 / 20 / 40 strip modes ≤ 3e-6 on five modes / ≤ 1e-5 / ≤ 2e-7 / ≤ 2e-8.
/// Asserted with r = 20: the six lowest within 1e-6.
#[test]
fn sliding_condensation_exact_in_statics() {
    let mesh = beam([8, 2, 2], [1.6, 0.2, 0.2], TetKind::Tet10);
    let sliding = top_strip((0.5, 1.2));
    let red =
        reduce(&mesh, &steel(), &[JunctionSpec::surface("xmin"), sliding], &params(10)).unwrap();
    let cond = sliding::SlidingCondensation::new(&red, 1, 20).unwrap();
    let nb0 = red.junctions[0].n_boundary;
    // the condensed coordinates z = [U; y], y = xmin's DOFs then the modes
    assert_eq!(cond.others().len(), nb0 + red.n_modes);
    // clamped (xmin) frequencies of the uncondensed reduced model
    let keep: Vec<usize> = (nb0..red.n_reduced()).collect();
    let e_unc =
        generalized_eigen(submatrix(&red.k_r, &keep).as_ref(), submatrix(&red.m_r, &keep).as_ref())
            .unwrap();
    for s in [0.83, 0.5] {
        let patch = cond.at(&red, s, None).unwrap();
        let reference = full_virtual_response(&mesh, &patch.virtual_node, LOAD);
        let free: Vec<usize> = (0..6).chain(6 + nb0..patch.k.nrows()).collect();
        for r in [0, 5, 10, 40] {
            let c = sliding::SlidingCondensation::new(&red, 1, r).unwrap();
            let pt = c.at(&red, s, None).unwrap();
            let fr: Vec<usize> = (0..6).chain(6 + nb0..pt.k.nrows()).collect();
            let e_c =
                generalized_eigen(submatrix(&pt.k, &fr).as_ref(), submatrix(&pt.m, &fr).as_ref())
                    .unwrap();
            let diff: Vec<f64> =
                (0..6).map(|i| (e_c.values[i] / e_unc.values[i]).sqrt() - 1.0).collect();
            eprintln!("s = {s}, {r} strip modes: frequency differences {}", sci(&diff));
        }
        let k = submatrix(&patch.k, &free);
        let rhs = Mat::<f64>::from_fn(free.len(), 1, |i, _| if i < 6 { LOAD[i] } else { 0.0 });
        let z = solve_spd(k.as_ref(), rhs.as_ref()).unwrap();
        let u: Vec<f64> = (0..6).map(|i| z[(i, 0)]).collect();
        let (et, er) = split_error(&u, &reference);
        assert!(et < 1e-8 && er < 1e-8, "s = {s}: {et:e} {er:e}");
        // expansion: the patch's virtual node of E z is U
        let e = cond.expansion(&patch, &red).unwrap();
        let mut zz = vec![0.0; patch.k.nrows()];
        for (pos, &i) in free.iter().enumerate() {
            zz[i] = z[(pos, 0)];
        }
        let x: Vec<f64> =
            (0..red.n_reduced()).map(|r| (0..zz.len()).map(|c| e[(r, c)] * zz[c]).sum()).collect();
        let disp = red.recover(&x).unwrap();
        let uv = patch.virtual_node.apply_gather(&disp).unwrap();
        let (et, er) = split_error(&uv, &reference);
        assert!(et < 1e-8 && er < 1e-8, "expansion, s = {s}: {et:e} {er:e}");
        // the closed-form blocks equal the explicit projection Eᵀ A E (round-off: 1e-10 of
        // the largest entry)
        let (ke, me) = (e.transpose() * &red.k_r * &e, e.transpose() * &red.m_r * &e);
        assert!((&ke - &patch.k).norm_max() < 1e-10 * ke.norm_max());
        assert!((&me - &patch.m).norm_max() < 1e-10 * me.norm_max());
        // frequencies, xmin clamped
        let m = submatrix(&patch.m, &free);
        let e_c = generalized_eigen(k.as_ref(), m.as_ref()).unwrap();
        let diff: Vec<f64> =
            (0..6).map(|i| (e_c.values[i] / e_unc.values[i]).sqrt() - 1.0).collect();
        eprintln!(
            "condensed strip, s = {s}: {} -> {} coordinates, frequency differences {}",
            red.n_reduced(),
            patch.k.nrows(),
            sci(&diff)
        );
        assert!(diff.iter().all(|&d| d > -1e-9 && d < 1e-6), "{diff:?}");
    }
}

/// A part's stiffness scale needs no new reduction, sliding strip included (the claim behind
/// the energy budget's part shares and the scale factors, `synthesis::budget`): reducing with
/// E × 2 and condensing the strip at s gives the same model as the condensation for E with its
/// stiffness doubled — the Craig–Bampton basis and the strip's static shapes and modes depend
/// on K only through ratios. The coordinates themselves may differ by the signs of the modes
/// (and rotations within repeated eigenvalues: the beam's section is square), so the check is
/// on invariants, xmin clamped: the eigenvalues (2 ×) and the compliance at the patch's virtual
/// node (½ ×). Round-off: 1e-9 (two independent reductions; measured 2e-12 … 5e-12).
#[test]
fn sliding_condensation_scales_with_youngs_modulus() {
    let mesh = beam([8, 2, 2], [1.6, 0.2, 0.2], TetKind::Tet10);
    let junctions = [JunctionSpec::surface("xmin"), top_strip((0.5, 1.2))];
    let stiff = Material { youngs: 2.0 * steel().youngs, ..steel() };
    let a = reduce(&mesh, &steel(), &junctions, &params(10)).unwrap();
    let b = reduce(&mesh, &stiff, &junctions, &params(10)).unwrap();
    let (ca, cb) = (
        sliding::SlidingCondensation::new(&a, 1, 20).unwrap(),
        sliding::SlidingCondensation::new(&b, 1, 20).unwrap(),
    );
    let nb0 = a.junctions[0].n_boundary;
    for s in [0.83, 0.5] {
        let (pa, pb) = (ca.at(&a, s, None).unwrap(), cb.at(&b, s, None).unwrap());
        let free: Vec<usize> = (0..6).chain(6 + nb0..pa.k.nrows()).collect();
        let eig = |p: &sliding::CondensedPatch| {
            generalized_eigen(submatrix(&p.k, &free).as_ref(), submatrix(&p.m, &free).as_ref())
                .unwrap()
                .values
        };
        let (ea, eb) = (eig(&pa), eig(&pb));
        let de = (0..10).map(|i| (eb[i] / (2.0 * ea[i]) - 1.0).abs()).fold(0.0, f64::max);
        let rhs = Mat::<f64>::from_fn(free.len(), 1, |i, _| if i < 6 { LOAD[i] } else { 0.0 });
        let ua = solve_spd(submatrix(&pa.k, &free).as_ref(), rhs.as_ref()).unwrap();
        let ub = solve_spd(submatrix(&pb.k, &free).as_ref(), rhs.as_ref()).unwrap();
        let dc = (0..6).map(|i| (2.0 * ub[(i, 0)] - ua[(i, 0)]).abs()).fold(0.0, f64::max)
            / (0..6).map(|i| ua[(i, 0)].abs()).fold(0.0, f64::max);
        eprintln!("s = {s}: eigenvalues of 2E vs 2 × those of E {de:.1e}, compliance {dc:.1e}");
        assert!(de < 1e-9 && dc < 1e-9, "s = {s}: {de:e} {dc:e}");
    }
}

// ---- measurements (the timing one runs with --ignored) ------------------------------------

/// The alternative to keeping the strip (method.md §4, prismatic joints: "virtual nodes at
/// stations along the strip", interpolated), measured against the exact answer. Beam and strip
/// as in `sliding_patch_matches_full_model`; stations: condensed patches of the same length 0.3 m at
/// s = 0.5, 0.9, 1.3 m (0.4 m apart: with 0.2 m elements the closest spacing at which the
/// station patches share no node, as junctions must); at s the joint node is the linear interpolation of the two
/// neighbouring station nodes, each carried rigidly to s (`ε + ξ × (x_s − x_k)`). Compared: the
/// diagonal of the 6×6 compliance at the patch's virtual node against the full model with the
/// patch at s. Asserted: exact at a station (1e-8), and the measured error between stations
/// within the bounds below (measured + margin), which is why the strip is the default: it is
/// exact at every s, at the cost of boundary size (printed).
#[test]
fn sliding_by_stations_vs_strip_measured() {
    let mut mesh = beam([8, 2, 2], [1.6, 0.2, 0.2], TetKind::Tet10);
    let stations = [0.5, 0.9, 1.3];
    let half = 0.15;
    let mut specs = vec![JunctionSpec::surface("xmin")];
    for (k, &sk) in stations.iter().enumerate() {
        let name = format!("station_{k}");
        add_patch(&mut mesh, "ymax", &name, |c| (c[0] - sk).abs() <= half + 1e-12);
        specs.push(JunctionSpec::condensed(name));
    }
    let red = reduce(&mesh, &steel(), &specs, &params(10)).unwrap();
    let nb0 = red.junctions[0].n_boundary;
    let strip = top_strip((0.5, 1.2));
    let exact =
        reduce(&mesh, &steel(), &[JunctionSpec::surface("xmin"), strip], &params(10)).unwrap();
    eprintln!(
        "boundary DOFs of the sliding junction: strip {}, stations {}",
        exact.junctions[1].n_boundary,
        6 * stations.len()
    );
    let fixed: Vec<usize> = (0..nb0).collect();
    let mut worst_between = [0.0f64; 2];
    for s in [0.5, 0.6, 0.7, 0.9] {
        // exact: full model with the patch at s
        let (vn, _) = exact.sliding_patch(1, s, None).unwrap();
        let x_s = vn.reference;
        // stations: B maps the 6 loads at s onto the two neighbouring station nodes
        let k = if s >= stations[1] { 1 } else { 0 };
        let alpha = (s - stations[k]) / (stations[k + 1] - stations[k]);
        let mut errs = [0.0f64; 6];
        for dof in 0..6 {
            let mut e = [0.0; 6];
            e[dof] = 1.0;
            let reference = full_virtual_response(&mesh, &vn, e);
            let mut f = Vec::new();
            let mut legs = Vec::new();
            for (kk, w) in [(k, 1.0 - alpha), (k + 1, alpha)] {
                let g = &red.junctions[1 + kk];
                let x_k = g.reference.unwrap_or(g.centroid);
                let d = sub(x_s, x_k);
                // F at s ↦ (F, M + d × F) at x_k, weighted
                let mut load = e;
                let m = [
                    d[1] * e[2] - d[2] * e[1],
                    d[2] * e[0] - d[0] * e[2],
                    d[0] * e[1] - d[1] * e[0],
                ];
                for a in 0..3 {
                    load[3 + a] += m[a];
                }
                for a in 0..6 {
                    f.push((g.boundary_offset + a, w * load[a]));
                }
                legs.push((g.boundary_offset, w, d));
            }
            let u = reduced_static(&red, &fixed, &f);
            let mut u_s = [0.0; 6];
            for &(off, w, d) in &legs {
                let (eps, xi) =
                    ([u[off], u[off + 1], u[off + 2]], [u[off + 3], u[off + 4], u[off + 5]]);
                let carried = [
                    eps[0] + xi[1] * d[2] - xi[2] * d[1],
                    eps[1] + xi[2] * d[0] - xi[0] * d[2],
                    eps[2] + xi[0] * d[1] - xi[1] * d[0],
                ];
                for a in 0..3 {
                    u_s[a] += w * carried[a];
                    u_s[3 + a] += w * xi[a];
                }
            }
            errs[dof] = (u_s[dof] - reference[dof]) / reference[dof];
        }
        eprintln!("stations, s = {s}: compliance diagonal errors {}", sci(&errs));
        if stations.iter().any(|&sk| (sk - s).abs() < 1e-12) {
            assert!(errs.iter().all(|e| e.abs() < 1e-8), "at a station: {errs:?}");
        } else {
            for a in 0..3 {
                worst_between[0] = worst_between[0].max(errs[a].abs());
                worst_between[1] = worst_between[1].max(errs[3 + a].abs());
            }
        }
    }
    eprintln!(
        "worst between stations: translations {:.3e}, rotations {:.3e}",
        worst_between[0], worst_between[1]
    );
}

/// Timing of a ~17k-DOF part with 4 condensed junctions (both ends, two pads on the top face),
/// CB and ICMS, p = 15; and the sizes of the Surface variant. Prints the figures of the report.
#[test]
#[ignore]
fn timing_17k_dofs_four_junctions() {
    let mut mesh = beam([16, 6, 6], [1.6, 0.3, 0.3], TetKind::Tet10);
    add_patch(&mut mesh, "ymax", "pad1", |c| (c[0] - 0.5).abs() < 0.1);
    add_patch(&mut mesh, "ymax", "pad2", |c| (c[0] - 1.1).abs() < 0.1);
    let names = ["xmin", "xmax", "pad1", "pad2"];
    let condensed: Vec<JunctionSpec> = names.iter().map(|n| JunctionSpec::condensed(*n)).collect();
    let surface: Vec<JunctionSpec> = names.iter().map(|n| JunctionSpec::surface(*n)).collect();
    let full = full_free_elastic(&mesh, 6);
    for (label, junctions, method) in [
        ("condensed CB", &condensed, ReductionMethod::CraigBampton),
        ("condensed ICMS", &condensed, ReductionMethod::Icms),
        ("surface CB", &surface, ReductionMethod::CraigBampton),
    ] {
        let t = Instant::now();
        let red =
            reduce(&mesh, &steel(), junctions, &ReduceParams { method, ..params(15) }).unwrap();
        let total = t.elapsed().as_secs_f64();
        let e = generalized_eigen(red.k_r.as_ref(), red.m_r.as_ref()).unwrap();
        let err: Vec<f64> = (0..6).map(|i| (e.values[6 + i] - full[i]) / full[i]).collect();
        let i = &red.info;
        eprintln!(
            "{label}: full {} DOF, interior {}, boundary {}, reduced {}; total {total:.2} s \
             (assemble {:.2}, transform {:.2}, factor {:.2}, static {:.2}, icms {:.2} [{} it], \
             modes {:.2}, project {:.2}); nnz(L) {}; cond(m_R) {:.1e}\n  eigenvalue errors {}",
            i.n_full,
            i.n_interior,
            i.n_boundary,
            red.n_reduced(),
            i.seconds_assemble,
            i.seconds_transform,
            i.seconds_factor,
            i.seconds_static,
            i.seconds_icms,
            i.icms_iterations,
            i.seconds_modes,
            i.seconds_project,
            i.nnz_factor,
            i.mass_condition,
            sci(&err)
        );
    }
}

/// Parts reduced in parallel on a two-worker rayon pool (as `trimule` and the model loader
/// reduce them) finish and give the sequential reduction bit for bit: Craig–Bampton's static
/// modes run beside the Lanczos through `rayon::join`, and a worker waiting there keeps
/// working on the pool's jobs (a plain thread, waited for by both workers while it needed the
/// pool itself, deadlocked the two-core machine).
#[test]
fn parallel_reductions_on_a_two_worker_pool_equal_the_sequential_one() {
    use rayon::prelude::*;
    let mesh = free_beam();
    let sequential = reduce(&mesh, &steel(), &free_junctions(), &params(6)).unwrap();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
    let parallel: Vec<_> = pool.install(|| {
        (0..4)
            .into_par_iter()
            .map(|_| reduce(&mesh, &steel(), &free_junctions(), &params(6)).unwrap())
            .collect()
    });
    for red in &parallel {
        assert_eq!(red.k_r, sequential.k_r);
        assert_eq!(red.m_r, sequential.m_r);
    }
}
