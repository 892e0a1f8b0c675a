//! The iteration of [`dense_lowest`]: block Krylov steps on the inverted pencil, Rayleigh–Ritz
//! every second block, the Ritz and then the true residual test.

use faer::linalg::triangular_solve::{
    solve_lower_triangular_in_place, solve_upper_triangular_in_place,
};
use faer::reborrow::{Reborrow, ReborrowMut};
use faer::{Accum, Mat, MatMut, MatRef, Par};

use super::orthonormalise::{gemm, orthonormalise};
use super::{BlockKrylovError, CholeskyPencil};
use crate::small::SplitMix64;
use crate::solve::dense::symmetric_eigen;

/// Result of [`dense_lowest`]: ascending `λ`, `M`-normalised shapes `n × count`, true
/// relative residuals.
pub type DenseModes = (Vec<f64>, Mat<f64>, Vec<f64>);

/// The `count` lowest eigenpairs of the dense pencil `(K, M)`, `K` SPD with Cholesky
/// `K = L Lᵀ` (`llt`, shared with statics), `M` SPD.
///
/// Method: the inverted pencil in symmetric form, `A = L⁻¹ M L⁻ᵀ`, `A z = μ z`, `μ = 1/λ`,
/// `φ = L⁻ᵀ z` (Ericsson & Ruhe, *Math. Comp.* 35 (1980) 1251–1268, with zero shift): the
/// wanted modes are the largest, best separated `μ`, and no product with `K` enters the
/// iteration (so stiff parts on soft joints, `λ_max / λ_min ~ 1e10`, cost no accuracy).
/// Block Krylov space of `A` (block size `⌈count/2⌉ + 3`, random start) with full
/// reorthogonalisation (`orthonormalise`), Rayleigh–Ritz on the whole basis
/// (`T = Vᵀ A V` grown by its new columns, [`symmetric_eigen`]) at `max(count, 2 block)` columns,
/// then two blocks later, then where the last two passes' worst Ritz residual, extrapolated
/// in its logarithm, would pass the test (two to eight blocks on: a pass's `j × j`
/// eigensolve costs several blocks once `j` nears `n / 4`). Stopping: every wanted Ritz
/// pair has `‖A y − θ y‖ ≤ τ θ` (τ = `tol` at first), then the **true** residuals
/// `‖Kφ − λMφ‖ / ‖Kφ‖` are computed with `K`, `M` on the final vectors; if one exceeds `tol`,
/// τ is tightened by the excess and the space extended. At `max_basis` columns without
/// convergence: [`BlockKrylovError::NotConverged`]. Buffers (`n × (basis + block)` for the basis
/// and for `A V`) start at 8 blocks and double as needed; each step costs two triangular solves with `L`
/// and one product with `M` on a block, plus `O(n · dim · block)` of orthogonalisation.
pub fn dense_lowest(
    k: &Mat<f64>,
    m: &Mat<f64>,
    llt: &faer::linalg::solvers::Llt<f64>,
    count: usize,
    tol: f64,
    max_basis: usize,
) -> Result<DenseModes, BlockKrylovError> {
    lowest(&DensePencil { k, m, llt }, count, tol, max_basis)
}

/// The dense pencil of [`dense_lowest`]: `K`, `M` dense, `L` their Cholesky factor.
struct DensePencil<'a> {
    k: &'a Mat<f64>,
    m: &'a Mat<f64>,
    llt: &'a faer::linalg::solvers::Llt<f64>,
}

impl CholeskyPencil for DensePencil<'_> {
    fn dim(&self) -> usize {
        self.k.nrows()
    }
    fn solve_lt(&self, x: MatMut<'_, f64>) {
        solve_upper_triangular_in_place(self.llt.L().transpose(), x, Par::Seq);
    }
    fn solve_l(&self, x: MatMut<'_, f64>) {
        solve_lower_triangular_in_place(self.llt.L(), x, Par::Seq);
    }
    fn mul_m(&self, w: MatMut<'_, f64>, x: MatRef<'_, f64>) {
        gemm(w, Accum::Replace, self.m.as_ref(), x, 1.0);
    }
    fn mul_k(&self, w: MatMut<'_, f64>, x: MatRef<'_, f64>) {
        gemm(w, Accum::Replace, self.k.as_ref(), x, 1.0);
    }
}

/// [`dense_lowest`] on any [`CholeskyPencil`] (the same iteration and stopping tests; vectors
/// and residuals in the pencil's ordering).
pub fn lowest(
    pencil: &impl CholeskyPencil,
    count: usize,
    tol: f64,
    max_basis: usize,
) -> Result<DenseModes, BlockKrylovError> {
    lowest_from(pencil, count, tol, max_basis, None)
}

/// Random columns added to a warm start block ([`lowest_from`]): they give the Krylov space
/// components along every eigenvector, as a cold start's random block does, so that a mode
/// absent from the start vectors (a crossing between poses) still enters the space. One:
/// on the TriMule's maps (10.6 mm between poses) the mean basis for 4 modes is 23 columns
/// with none, 32 with one, 40 with two (53 cold); Ritz vectors beyond the wanted ones in the
/// start block made it larger, not smaller.
pub const WARM_RANDOM_COLUMNS: usize = 1;

/// Start vectors taken from a warm start ([`lowest_from`]): the lowest `min(count, 4)` of
/// the previous pose's modes. The block's width, not its closeness to the wanted space, sets
/// how fast the basis grows: on the TriMule's neighbouring poses (10.6 mm apart) the basis
/// at convergence was, with 2 / 3 / 4 / all start vectors, 30 / 32 / 25 / 25 columns for 4
/// modes, 45 / 48–52 / 55 / 70 for 6 and 51 / 56 / 65–70 / 99–121 for 10 (a cold start: 50
/// for 4, 88 for 10): all ten start vectors made the 10-mode warm start slower than a cold
/// one. Four keeps a block of five, wide enough for the near-double modes of a symmetric
/// machine.
pub const WARM_START_VECTORS: usize = 4;

/// [`lowest`] started from approximate eigenvectors `start` (`n × s`, the pencil's ordering,
/// any scaling: typically the previous pose's modes in a map) instead of a random
/// block: the start block is `L⁻¹ M start` on the first [`WARM_START_VECTORS`] columns of
/// `start` (for an eigenvector `φ` of the pencil, `L⁻¹ M φ = μ Lᵀ φ`, the eigenvector of
/// `A`) with [`WARM_RANDOM_COLUMNS`] random columns,
/// and Rayleigh–Ritz runs after every block from the second on (the basis is expected to stay
/// a few blocks).
/// The stopping tests are those of [`lowest`] (Ritz, then the true residual of every pair),
/// so the pairs returned agree with a cold start's to the tolerance. `start: None` is
/// [`lowest`]; the modes returned are the next pose's start.
pub fn lowest_from(
    pencil: &impl CholeskyPencil,
    count: usize,
    tol: f64,
    max_basis: usize,
    start: Option<MatRef<'_, f64>>,
) -> Result<DenseModes, BlockKrylovError> {
    lowest_in(pencil, count, tol, max_basis, start, &mut Workspace::default())
}

/// The buffers of [`lowest_from`] (the basis `V`, `A V`, `T = Vᵀ A V`, the Gram–Schmidt
/// coefficients, a block, the Ritz vectors `A Y` and the residual products), kept between
/// calls by [`lowest_in`] so that a map's poses on one thread do not allocate and zero them
/// again for every pose. Every entry the iteration reads it has written in the same call, so
/// the results do not depend on what a workspace held before (the test
/// `workspace_reuse_gives_the_same_bits` checks it over a sequence of pencils).
#[derive(Clone, Debug)]
pub struct Workspace {
    v: Mat<f64>,
    av: Mat<f64>,
    t: Mat<f64>,
    c: Mat<f64>,
    x: Mat<f64>,
    ay: Mat<f64>,
    kphi: Mat<f64>,
    mphi: Mat<f64>,
}

impl Default for Workspace {
    fn default() -> Self {
        let e = || Mat::zeros(0, 0);
        Self { v: e(), av: e(), t: e(), c: e(), x: e(), ay: e(), kphi: e(), mphi: e() }
    }
}

/// `m` as an `rows × cols` buffer at least (kept when it is large enough and has `rows`
/// rows, else a new zero one): its entries are scratch.
fn ensure(m: &mut Mat<f64>, rows: usize, cols: usize) {
    if m.nrows() != rows || m.ncols() < cols {
        *m = Mat::zeros(rows, cols);
    }
}

/// [`lowest_from`] with its buffers in `ws` (kept for the next call; the same arithmetic on
/// the same entries, so the same bits as a fresh workspace).
pub fn lowest_in(
    pencil: &impl CholeskyPencil,
    count: usize,
    tol: f64,
    max_basis: usize,
    start: Option<MatRef<'_, f64>>,
    ws: &mut Workspace,
) -> Result<DenseModes, BlockKrylovError> {
    let n = pencil.dim();
    let dmax = max_basis.clamp(count, n);
    let init = start.filter(|s| s.nrows() == n && s.ncols() > 0);
    let warm = init.map_or(0, |s| s.ncols().min(dmax));
    // block size: 8 for 10 modes (basis 64 at convergence on the 357-DOF timing machine,
    // against 84 with 14 and 120 with 20); warm: the lowest start vectors and a few random
    // columns
    let warm = warm.min(WARM_START_VECTORS);
    let b = if warm > 0 {
        (warm + WARM_RANDOM_COLUMNS).min(dmax)
    } else {
        (count.div_ceil(2) + 3).min(dmax)
    };
    let warm = warm.min(b);
    let mut rng = SplitMix64::new(0x5eed_1234_abcd_ef01);
    // basis, A V and T start at 8 blocks (the usual size at convergence) and grow by doubling
    // up to `dmax`: zeroing n × n buffers up front cost more than the iteration on small runs
    let start = (8 * b).min(dmax);
    let Workspace { v, av, t, c, x, ay, kphi, mphi } = ws;
    ensure(v, n, start + b);
    ensure(av, n, start);
    if t.nrows() < start || t.ncols() < start {
        *t = Mat::zeros(start, start);
    }
    ensure(c, dmax + b, b);
    ensure(x, n, b);
    for m in [&mut *ay, &mut *kphi, &mut *mphi] {
        if m.nrows() != n || m.ncols() != count {
            *m = Mat::zeros(n, count);
        }
    }
    let mut y = Mat::<f64>::zeros(n, count);
    for j in warm..b {
        for i in 0..n {
            v[(i, j)] = rng.next_centered();
        }
    }
    if let Some(s) = init {
        let mut w = v.as_mut().subcols_mut(0, warm);
        pencil.mul_m(w.rb_mut(), s.subcols(0, warm));
        pencil.solve_l(w.rb_mut());
    }
    if !orthonormalise(v.as_mut(), 0, b, c.as_mut(), &mut rng) {
        return Err(BlockKrylovError::EmptyStart);
    }
    let mut j = 0; // columns of v with A applied
    let mut have = b; // orthonormal columns in v
    let mut ztol = tol;
    // Rayleigh–Ritz once the basis has `next_rr` columns; after a pass that did not converge,
    // two blocks later (a pass costs about as much as two blocks: its j × j eigensolve and
    // the n × j × count products)
    // (warm: at two blocks too, so that the space holds `A` applied to the random column and
    // to the start vectors; a start of exact eigenvectors of other modes would pass the Ritz
    // test on its own block)
    let mut next_rr = count.max(2 * b).min(dmax);
    // columns between passes at least (warm: every block)
    let step = if warm > 0 { b } else { 2 * b };
    // (basis size, worst Ritz residual) of the last pass that failed the Ritz test
    let mut last_pass: Option<(usize, f64)> = None;
    loop {
        // A on the block v[:, j..have]: X = L⁻ᵀ V, Y = M X, W = L⁻¹ Y
        let bj = have - j;
        if av.ncols() < have {
            let cols = have.max(2 * av.ncols()).min(dmax);
            av.resize_with(n, cols, |_, _| 0.0);
        }
        if t.ncols() < have {
            let cols = have.max(2 * t.ncols()).min(dmax);
            t.resize_with(cols, cols, |_, _| 0.0);
        }
        {
            let mut xb = x.as_mut().subcols_mut(0, bj);
            xb.copy_from(v.as_ref().subcols(j, bj));
            pencil.solve_lt(xb.rb_mut());
            let mut w = av.as_mut().subcols_mut(j, bj);
            pencil.mul_m(w.rb_mut(), xb.rb());
            pencil.solve_l(w.rb_mut());
        }
        // T's new columns: V[:, 0..j+bj]ᵀ W (the rows of the new block included)
        let jn = j + bj;
        {
            let mut tc = t.as_mut().submatrix_mut(0, j, jn, bj);
            gemm(
                tc.rb_mut(),
                Accum::Replace,
                v.as_ref().subcols(0, jn).transpose(),
                av.as_ref().subcols(j, bj),
                1.0,
            );
            for cc in j..jn {
                for r in 0..j {
                    t[(cc, r)] = t[(r, cc)];
                }
                for r in j..cc {
                    let s = 0.5 * (t[(r, cc)] + t[(cc, r)]);
                    t[(r, cc)] = s;
                    t[(cc, r)] = s;
                }
            }
        }
        j = jn;
        // next block: W orthonormalised against the basis
        let next = (dmax - j).min(b);
        if next > 0 {
            if v.ncols() < j + next {
                let cols = (j + next).max(2 * v.ncols()).min(dmax + b);
                v.resize_with(n, cols, |_, _| 0.0);
            }
            let (src, dst) = (av.as_ref().subcols(j - bj, next.min(bj)), j);
            let mut target = v.as_mut().subcols_mut(dst, next);
            target.rb_mut().subcols_mut(0, next.min(bj)).copy_from(src);
            for cc in next.min(bj)..next {
                for i in 0..n {
                    target[(i, cc)] = rng.next_centered();
                }
            }
            if orthonormalise(v.as_mut(), j, j + next, c.as_mut(), &mut rng) {
                have = j + next;
            }
        }
        if j >= next_rr || have == j {
            // Rayleigh–Ritz: the `count` largest θ of T (j × j)
            let (theta, s) = symmetric_eigen(t.as_ref().submatrix(0, 0, j, j))
                .map_err(BlockKrylovError::RayleighRitz)?;
            let sw = Mat::<f64>::from_fn(j, count, |r, q| s[(r, j - 1 - q)]);
            let th: Vec<f64> = (0..count).map(|q| theta[j - 1 - q]).collect();
            gemm(y.as_mut(), Accum::Replace, v.as_ref().subcols(0, j), sw.as_ref(), 1.0);
            gemm(ay.as_mut(), Accum::Replace, av.as_ref().subcols(0, j), sw.as_ref(), 1.0);
            let zres: Vec<f64> = (0..count)
                .map(|q| {
                    let r =
                        ay.col_as_slice(q).iter().zip(y.col_as_slice(q)).fold(0.0, |a, (p, z)| {
                            let d = p - th[q] * z;
                            a + d * d
                        });
                    r.sqrt() / th[q].abs().max(f64::MIN_POSITIVE)
                })
                .collect();
            let mut converged = zres.iter().take_while(|&&r| r <= ztol).count();
            let worst;
            // the Ritz test's worst residual, for the next pass's column count (below)
            let mut ritz_worst = None;
            if converged == count && th.iter().all(|&x| x > 0.0) {
                // φ = L⁻ᵀ y / √θ: φᵀKφ = yᵀy / θ = 1/θ = λ, φᵀMφ = yᵀAy / θ = 1 (M-normalised)
                pencil.solve_lt(y.as_mut());
                for (q, &t) in th.iter().enumerate() {
                    let sc = 1.0 / t.sqrt();
                    y.col_as_slice_mut(q).iter_mut().for_each(|x| *x *= sc);
                }
                pencil.mul_k(kphi.as_mut(), y.as_ref());
                pencil.mul_m(mphi.as_mut(), y.as_ref());
                let lambda: Vec<f64> = th.iter().map(|&x| 1.0 / x).collect();
                let res: Vec<f64> = (0..count)
                    .map(|q| {
                        let (mut r, mut d) = (0.0, 0.0);
                        for (&kp, &mp) in kphi.col_as_slice(q).iter().zip(mphi.col_as_slice(q)) {
                            let e = kp - lambda[q] * mp;
                            r += e * e;
                            d += kp * kp;
                        }
                        (r / d.max(f64::MIN_POSITIVE)).sqrt()
                    })
                    .collect();
                let w = res.iter().fold(0.0f64, |a, &r| a.max(r));
                if w <= tol {
                    return Ok((lambda, y, res));
                }
                // tighten the Ritz test by the observed excess and go on
                let zworst = zres.iter().fold(0.0f64, |a, &r| a.max(r));
                ztol = (zworst * tol / w).min(0.5 * ztol);
                worst = w;
                converged = res.iter().take_while(|&&r| r <= tol).count();
            } else {
                worst = zres.iter().fold(0.0f64, |a, &r| a.max(r));
                ritz_worst = Some(worst);
            }
            if have == j {
                return Err(BlockKrylovError::NotConverged {
                    converged,
                    wanted: count,
                    basis: j,
                    worst,
                    tolerance: tol,
                });
            }
            next_rr = j + step;
            // The Ritz residuals of a Krylov space fall about geometrically with its size
            // (faster as the wanted values separate), and a pass costs `O(j³)` for the
            // eigensolve against `O(n j b)` per block: the next pass comes where the last two
            // passes' worst residual, extrapolated in its logarithm, would reach the test
            // (80 % of that way, at least two and at most eight blocks on). The acceptance
            // tests are unchanged; only the number of passes is.
            if let Some(w) = ritz_worst {
                if let Some((j0, w0)) = last_pass {
                    if w > 0.0 && w < w0 && j > j0 {
                        let slope = (w.ln() - w0.ln()) / (j - j0) as f64;
                        let more = 0.8 * (ztol.ln() - w.ln()) / slope;
                        if more.is_finite() && more > 0.0 {
                            next_rr = j + (more as usize).clamp(step, 8 * b);
                        }
                    }
                }
                last_pass = Some((j, w));
            } else {
                last_pass = None;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `K = Q diag(d) Qᵀ`, `M = I`: the pencil's eigenvalues are `d` by construction (the
    /// reference, independent of the solver), its eigenvectors the columns of `Q`.
    fn pencil(n: usize, seed: u64) -> (Mat<f64>, Mat<f64>, Vec<f64>) {
        let mut rng = SplitMix64::new(seed);
        let g = Mat::<f64>::from_fn(n, n, |_, _| rng.next_centered());
        let q = g.qr().compute_Q();
        // spread as a structure's: 1 … 1e4, the lowest ones 10 % apart
        let d: Vec<f64> = (0..n).map(|i| 1.1f64.powi(i as i32) * (1.0 + i as f64)).collect();
        let k =
            Mat::<f64>::from_fn(n, n, |r, c| (0..n).map(|i| q[(r, i)] * d[i] * q[(c, i)]).sum());
        (k, q, d)
    }

    fn solve(k: &Mat<f64>, count: usize, start: Option<MatRef<'_, f64>>) -> (Vec<f64>, Vec<f64>) {
        let n = k.nrows();
        let m = Mat::<f64>::identity(n, n);
        let llt = k.llt(faer::Side::Lower).expect("SPD");
        let p = DensePencil { k, m: &m, llt: &llt };
        let (l, _, res) = lowest_from(&p, count, 1e-8, n, start).expect("converges");
        (l, res)
    }

    /// One workspace reused over a sequence of pencils (other sizes, mode counts and starts
    /// between them, as a map's poses and the bench's alternating counts) gives the same bits
    /// as a fresh workspace for each: the reference is the same solver with nothing reused, and
    /// the tolerance is zero because reuse must not change a single operation.
    #[test]
    fn workspace_reuse_gives_the_same_bits() {
        let mut ws = Workspace::default();
        let mut prev: Option<Mat<f64>> = None;
        for (step, &(n, count, seed)) in
            [(60, 4, 11), (60, 4, 12), (60, 10, 13), (40, 4, 14), (60, 4, 15), (60, 6, 16)]
                .iter()
                .enumerate()
        {
            let (k, _, _) = pencil(n, seed);
            let m = Mat::<f64>::identity(n, n);
            let llt = k.llt(faer::Side::Lower).expect("SPD");
            let p = DensePencil { k: &k, m: &m, llt: &llt };
            let start = prev.as_ref().filter(|s| s.nrows() == n);
            let fresh = lowest_from(&p, count, 1e-8, n, start.map(|s| s.as_ref())).unwrap();
            let reused = lowest_in(&p, count, 1e-8, n, start.map(|s| s.as_ref()), &mut ws).unwrap();
            assert_eq!(fresh.0, reused.0, "step {step}: eigenvalues");
            assert_eq!(fresh.2, reused.2, "step {step}: residuals");
            assert!(fresh.1 == reused.1, "step {step}: vectors");
            prev = Some(reused.1);
        }
    }

    /// Warm starts give the pencil's lowest eigenvalues as the cold start does, to the
    /// residual bound (`M = I`, `‖Kφ‖ ≥ λ`: `|λ̂ − λ| ≤ ‖Kφ − λ̂φ‖ ≤ res · ‖Kφ‖`, the
    /// symmetric residual bound, so `|λ̂ − λ| / λ ≤ res · ‖Kφ‖/λ`, about `res` for these
    /// modes; 1e-8 asked, 1e-7 allowed): from the eigenvectors of a nearby pencil (a
    /// neighbouring pose), and from the wrong ones (the 5th–8th, a crossing of modes between
    /// poses), where only the random column brings the wanted modes into the space.
    #[test]
    fn warm_start_finds_the_lowest_pairs() {
        let n = 80;
        let count = 4;
        let (k, q, d) = pencil(n, 3);
        // the nearby pencil: Q rotated by 1e-2 in random planes
        let mut rng = SplitMix64::new(5);
        let e = Mat::<f64>::from_fn(n, n, |_, _| 1e-2 * rng.next_centered());
        let near = (&q + &q * &e).qr().compute_Q();
        let cold = solve(&k, count, None);
        for (what, start) in [
            ("nearby pencil's modes", near.as_ref().subcols(0, count).to_owned()),
            ("the 5th to 8th modes", q.as_ref().subcols(count, count).to_owned()),
        ] {
            let (l, res) = solve(&k, count, Some(start.as_ref()));
            for i in 0..count {
                let err = (l[i] - d[i]).abs() / d[i];
                let err_cold = (cold.0[i] - d[i]).abs() / d[i];
                assert!(err <= 1e-7 && err_cold <= 1e-7, "{what}: λ{i} {} vs {}", l[i], d[i]);
                assert!(res[i] <= 1e-8, "{what}: residual {}", res[i]);
            }
        }
    }
}
