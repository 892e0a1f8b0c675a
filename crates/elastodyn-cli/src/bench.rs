//! `elastodyn bench …`: benchmarks whose figures go to BENCHMARKS.md. Speed is measured here,
//! never in timed tests.
//!
//! - `bench assembly`: element computation + sparse assembly of `k` and `m` on TET10 boxes of
//!   10k–300k DOFs; elements per second (best of `--repeat` runs), the process's peak
//!   resident memory, the mesh's share of it, the assembly's peak bytes per stored entry of
//!   `k` (24 B/entry is the floor: row index + two values), and the available cores. Each
//!   size runs in a child process so that its peak memory is its own.

use elastodyn::analysis::machine::Shapes;
use std::process::{Command, ExitCode};
use std::time::Instant;

use anyhow::{bail, Context, Result};
use clap::{Args, Subcommand};

use crate::args::ModeStart;
use serde_json::json;

use elastodyn::fe::assembly::assemble;
use elastodyn::fe::Material;
use elastodyn::mesh::primitive::{box_mesh, BoxParams};
use elastodyn::mesh::TetKind;
use elastodyn::reduce::{reduce, JunctionSpec, ReduceParams};

#[derive(Subcommand, Debug)]
pub enum Bench {
    /// Assembly throughput and peak memory over problem size.
    Assembly(AssemblyArgs),
    /// Reduction time over problem size, for condensed and surface junctions.
    Reduce(ReduceBenchArgs),
    /// One pose of a machine: the steps of a reduced evaluation, repeated, on one thread, and
    /// the full reference once.
    Pose(PoseBenchArgs),
    /// The energy budget at one pose against the pose alone (one thread, medians).
    Budget(BudgetBenchArgs),
    /// FRF, lobe diagrams and a stability map of a machine (crate::bench_dynamics).
    Chatter(crate::bench_dynamics::ChatterBenchArgs),
    /// Clamped modes against CalculiX and the Craig–Bampton reduction against Exudyn's HCB on
    /// the same part in the same run, where they are installed (crate::bench_peers).
    Peers(crate::bench_peers::PeersArgs),
    /// The whole `pose` command with a warm cache, run as a user runs it (a new process each
    /// time): wall times, the cache's size on disk, the machine's load.
    PoseCommand(PoseCommandArgs),
}

#[derive(Args, Debug)]
pub struct PoseCommandArgs {
    /// Model file (default: models/trimule/trimule.toml under the current directory, else beside
    /// the executable or one of its parent directories).
    #[arg(long, value_name = "FILE")]
    model: Option<std::path::PathBuf>,
    /// Tool tip X,Y,Z (model units), direction +z.
    #[arg(long, default_value = "0,-200,1125", value_name = "X,Y,Z", allow_hyphen_values = true)]
    tool: String,
    /// Timed runs (after one untimed run that warms the cache).
    #[arg(long, default_value_t = 5)]
    repeat: usize,
}

/// The machine and pose of `bench pose` and `bench budget`.
#[derive(Args, Debug)]
pub struct PoseTarget {
    /// Model file (default: models/trimule/trimule.toml under the current directory, else beside
    /// the executable or one of its parent directories).
    #[arg(long, value_name = "FILE")]
    model: Option<std::path::PathBuf>,
    /// Tool tip X,Y,Z (model units), direction +z.
    #[arg(long, default_value = "0,-200,1125", value_name = "X,Y,Z", allow_hyphen_values = true)]
    tool: String,
    /// Repetitions of the reduced evaluation.
    #[arg(long, default_value_t = 50)]
    repeat: usize,
}

#[derive(Args, Debug)]
pub struct BudgetBenchArgs {
    #[command(flatten)]
    target: PoseTarget,
    /// Lowest modes per pose.
    #[arg(long, default_value_t = 10)]
    modes: usize,
    /// Unit moments too (six load cases).
    #[arg(long)]
    moments: bool,
    /// Directory for the reduced-model cache (default: .elastodyn-cache beside the model).
    #[arg(long, value_name = "DIR")]
    cache: Option<std::path::PathBuf>,
}

#[derive(Args, Debug)]
pub struct PoseBenchArgs {
    #[command(flatten)]
    target: PoseTarget,
    /// Lowest modes per pose: one single-thread timing per count, alternated in one run
    /// (comma-separated).
    #[arg(long, default_value = "4,10", value_name = "N,N", allow_hyphen_values = true)]
    modes: String,
    /// Poses of the map throughput run (0: none): the tool on a disc of `--radius` about the
    /// tool point, in its plane, `--threads` threads, the first mode count of `--modes`.
    #[arg(long, default_value_t = 10_000)]
    map: usize,
    /// Radius of the map's disc (model units; the TriMule's workspace: 600 mm).
    #[arg(long, default_value_t = 600.0)]
    radius: f64,
    /// Threads of the map run.
    #[arg(long, default_value_t = 2)]
    threads: usize,
    /// Also time the full FE reference once.
    #[arg(long)]
    full: bool,
    /// The mode solver's start at each pose: `cold` (a random block; every repetition the
    /// same pose), or `warm` (each repetition evaluates a neighbour `--step` away in x, then
    /// the pose, each started from the other's modes as in a map: the figures are the
    /// pose's); the map run starts runs of 64 consecutive poses warm, or every pose cold.
    #[arg(long, value_enum, default_value_t = ModeStart::Cold)]
    mode_start: ModeStart,
    /// Distance of the warm start's neighbour (model units; default: the spacing of a
    /// 10⁴-pose map on the `--radius` disc, 10.6 mm for 600 mm).
    #[arg(long)]
    step: Option<f64>,
}

#[derive(Args, Debug)]
pub struct ReduceBenchArgs {
    /// Target DOF counts (comma-separated).
    #[arg(long, default_value = "5000,15000,50000,110000")]
    dofs: String,
    /// Fixed-interface modes kept.
    #[arg(long, default_value_t = 15)]
    modes: usize,
    /// Also time surface junctions (every node kept) — slow for large parts.
    #[arg(long)]
    surface: bool,
}

#[derive(Args, Debug)]
pub struct AssemblyArgs {
    /// Target DOF counts (comma-separated).
    #[arg(long, default_value = "10000,30000,100000,300000")]
    dofs: String,
    /// Repetitions per size (the best time is reported).
    #[arg(long, default_value_t = 3)]
    repeat: usize,
    /// Internal: run one size in this process and print JSON.
    #[arg(long, hide = true)]
    child: bool,
}

pub fn run(bench: Bench) -> Result<ExitCode> {
    match bench {
        Bench::Assembly(args) => assembly(args),
        Bench::Reduce(args) => reduce_bench(args),
        Bench::Pose(args) => pose_bench(args),
        Bench::Budget(args) => budget_bench(args),
        Bench::Chatter(args) => crate::bench_dynamics::run(args),
        Bench::Peers(args) => crate::bench_peers::run(args),
        Bench::PoseCommand(args) => pose_command_bench(args),
    }
}

/// `elastodyn pose MODEL --tool=...` in child processes: one warm-up run (builds the cache if
/// needed), then `repeat` timed runs; wall times, user + system CPU of the children, the size
/// of the model's cache directory and the load average.
fn pose_command_bench(args: PoseCommandArgs) -> Result<ExitCode> {
    let model = match args.model {
        Some(m) => m,
        None => crate::trimule_defaults::find_default_model()?,
    };
    let exe = std::env::current_exe()?;
    let tool = format!("--tool={}", args.tool);
    let run = || -> Result<f64> {
        let t0 = Instant::now();
        let out = std::process::Command::new(&exe).arg("pose").arg(&model).arg(&tool).output()?;
        let dt = t0.elapsed().as_secs_f64();
        if !out.status.success() {
            anyhow::bail!(
                "`elastodyn pose` failed: {}",
                String::from_utf8_lossy(&out.stderr).trim()
            );
        }
        Ok(dt)
    };
    let warm = run()?;
    let mut walls = Vec::new();
    for _ in 0..args.repeat.max(1) {
        walls.push(run()?);
    }
    walls.sort_by(f64::total_cmp);
    let dir = model.parent().unwrap_or(std::path::Path::new(".")).join(".elastodyn-cache");
    let mut bytes = 0u64;
    let mut files = 0usize;
    if let Ok(rd) = std::fs::read_dir(&dir) {
        for e in rd.flatten() {
            if let Ok(m) = e.metadata() {
                if m.is_file() {
                    bytes += m.len();
                    files += 1;
                }
            }
        }
    }
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!("pose command, warm cache: {} {tool}", model.display());
    println!("  first run (warm-up) {warm:.3} s");
    println!(
        "  {} runs: min {:.3} s, median {:.3} s, max {:.3} s (wall, new process each)",
        walls.len(),
        walls[0],
        walls[walls.len() / 2],
        walls[walls.len() - 1]
    );
    println!("  cache {}: {files} files, {:.1} MB", dir.display(), bytes as f64 / 1e6);
    println!(
        "  load average (1, 5, 15 min): {}",
        load.split_whitespace().take(3).collect::<Vec<_>>().join(" ")
    );
    Ok(ExitCode::SUCCESS)
}

/// The pose (`evaluate`) and the pose with its budget (`budget`), alternated, on one thread.
fn budget_bench(args: BudgetBenchArgs) -> Result<ExitCode> {
    let BudgetBenchArgs { target: t, modes, moments, cache } = args;
    use elastodyn::analysis::machine::{MachineModel, MachineParams};
    use elastodyn::synthesis::budget::Loads;
    let model = t.model.unwrap_or_else(|| {
        std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../../models/trimule/trimule.toml")
    });
    let params = MachineParams { modes, cache_dir: cache, ..Default::default() };
    let machine = MachineModel::from_file(&model, params)?;
    let (p, d) = crate::args::parse_tool(&t.tool, machine.model.units.scale())?;
    let loads = if moments { Loads::ForcesAndMoments } else { Loads::Forces };
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    let (mut pose, mut with_budget, mut shares, n_dof) = pool.install(|| -> Result<_> {
        let poses = machine.solve_pose(p, d, None)?;
        let (mut a, mut b, mut c) = (Vec::new(), Vec::new(), Vec::new());
        let mut n_dof = 0;
        for _ in 0..t.repeat.max(1) {
            let t0 = Instant::now();
            let r = machine.evaluate(&poses, Shapes::Skip)?;
            a.push(t0.elapsed().as_secs_f64());
            n_dof = r.n_dof;
            let t0 = Instant::now();
            let x = machine.budget(&poses, None, loads)?;
            b.push(t0.elapsed().as_secs_f64());
            c.push(x.seconds);
        }
        Ok((a, b, c, n_dof))
    })?;
    let (tp, tb, ts) = (median(&mut pose), median(&mut with_budget), median(&mut shares));
    println!(
        "{}: {n_dof} DOFs, {} modes, {} load cases, median of {} on one thread:",
        model.display(),
        modes,
        loads.count(),
        t.repeat
    );
    println!("  {:<28} {:>9.3} ms", "pose (evaluate)", 1e3 * tp);
    println!("  {:<28} {:>9.3} ms", "pose + budget (budget)", 1e3 * tb);
    println!("  {:<28} {:>9.3} ms", "  of which the shares", 1e3 * ts);
    println!("  {:<28} {:>9.2}", "budget / pose", tb / tp);
    Ok(ExitCode::SUCCESS)
}

/// Median of a sample.
fn median(v: &mut [f64]) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn pose_bench(args: PoseBenchArgs) -> Result<ExitCode> {
    let PoseBenchArgs { target: t, modes, map, radius, threads, full, mode_start: start, step } =
        args;
    use elastodyn::analysis::machine::{MachineModel, MachineParams};
    use elastodyn::synthesis::machine::WarmStart;
    let counts: Vec<usize> = modes
        .split(',')
        .map(|s| s.trim().parse::<usize>().with_context(|| format!("--modes: `{s}`")))
        .collect::<Result<_>>()?;
    if counts.is_empty() || counts.contains(&0) {
        bail!("--modes: give one or more mode counts ≥ 1");
    }
    let model = match t.model {
        Some(m) => m,
        None => crate::trimule_defaults::find_default_model()?,
    };
    let max_modes = counts.iter().copied().max().unwrap_or(1);
    let machine =
        MachineModel::from_file(&model, MachineParams { modes: max_modes, ..Default::default() })?;
    crate::report::print_warnings(&machine);
    let scale = machine.model.units.scale();
    let (p, d) = crate::args::parse_tool(&t.tool, scale)?;
    // One thread: the per-pose figures are for one core; the counts alternate in each repeat
    // so that their ratios come from one run under one load.
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    type Steps = [Vec<f64>; 4];
    let step = step.unwrap_or(radius * (std::f64::consts::PI / 1e4).sqrt());
    if !(step.is_finite() && step > 0.0) {
        bail!("--step: {step} must be finite and > 0");
    }
    let neighbour = match start {
        ModeStart::Cold => None,
        ModeStart::Warm => Some(machine.solve_pose([p[0] + step * scale, p[1], p[2]], d, None)?),
    };
    let (mut kin, mut steps, n_dof, cpu) = pool.install(|| -> Result<_> {
        let mut kin = Vec::new();
        let mut steps: Vec<Steps> = vec![Default::default(); counts.len()];
        // on-CPU seconds of this thread per evaluation (kinematics included), by count
        let mut cpu: Vec<Vec<f64>> = vec![Vec::new(); counts.len()];
        let mut warm: Vec<WarmStart> = vec![WarmStart::new(); counts.len()];
        let mut n_dof = 0;
        for _ in 0..t.repeat.max(1) {
            let t0 = Instant::now();
            let poses = machine.solve_pose(p, d, None)?;
            kin.push(t0.elapsed().as_secs_f64());
            for (c, &count) in counts.iter().enumerate() {
                let c0 = thread_cpu_seconds();
                let r = match &neighbour {
                    None => machine.evaluate_modes(&poses, Shapes::Skip, count)?,
                    Some(q) => {
                        machine.evaluate_warm(q, Shapes::Skip, count, &mut warm[c])?;
                        machine.evaluate_warm(&poses, Shapes::Skip, count, &mut warm[c])?
                    }
                };
                if let (Some(a), Some(b)) = (c0, thread_cpu_seconds()) {
                    let evaluations = if neighbour.is_some() { 2.0 } else { 1.0 };
                    cpu[c].push((b - a) / evaluations + kin[kin.len() - 1]);
                }
                n_dof = r.n_dof;
                for (step, &t) in steps[c].iter_mut().zip(&r.seconds) {
                    step.push(t);
                }
            }
        }
        Ok((kin, steps, n_dof, cpu))
    })?;
    let names = ["sliding blocks + joints", "assemble", "factor + 6 load cases", "modes"];
    println!(
        "{}: reduced machine, {n_dof} DOFs, median of {} on one thread, {} (load {}):",
        model.display(),
        t.repeat,
        match start {
            ModeStart::Cold => "modes started cold".to_string(),
            ModeStart::Warm => format!("modes warm-started from a pose {step} units away"),
        },
        load_average()
    );
    let k = median(&mut kin);
    print!("  {:<26} {:>9}", "step (ms)", "");
    for &c in &counts {
        print!(" {:>9}", format!("{c} modes"));
    }
    println!();
    println!("  {:<26} {:>9} {:>9.3}", "kinematics", "", 1e3 * k);
    let mut totals = vec![k; counts.len()];
    for (s, name) in names.iter().enumerate() {
        print!("  {:<26} {:>9}", name, "");
        for (c, st) in steps.iter_mut().enumerate() {
            let m = median(&mut st[s]);
            totals[c] += m;
            print!(" {:>9.3}", 1e3 * m);
        }
        println!();
    }
    print!("  {:<26} {:>9}", "total", "");
    for t in &totals {
        print!(" {:>9.3}", 1e3 * t);
    }
    println!();
    // Wall medians count the time a loaded machine gives to other processes; the thread's
    // own on-CPU time does not (it still pays for caches shared with them). The kernel's
    // counter moves at scheduler ticks and switches (a few ms), so the mean over the
    // repetitions is the figure, not a median.
    if cpu.iter().all(|c| !c.is_empty()) {
        print!("  {:<26} {:>9}", "on-CPU time, mean", "");
        for c in &cpu {
            print!(" {:>9.3}", 1e3 * c.iter().sum::<f64>() / c.len() as f64);
        }
        println!();
    }
    if map > 0 {
        let c = p.map(|x| x / scale);
        let (_, points) = crate::maps::Grid::in_disc(c[0], c[1], radius, map)?;
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads.max(1)).build()?;
        let count = counts[0];
        let t0 = Instant::now();
        let bar = indicatif::ProgressBar::hidden();
        let failed = pool.install(|| {
            let eval = |q: &[f64; 2], warm: &mut WarmStart| {
                let target = [q[0] * scale, q[1] * scale, p[2]];
                let poses = machine.solve_pose(target, d, None).map_err(|e| e.to_string())?;
                match start {
                    ModeStart::Cold => machine.evaluate_modes(&poses, Shapes::Skip, count),
                    ModeStart::Warm => machine.evaluate_warm(&poses, Shapes::Skip, count, warm),
                }
                .map(|_| ())
                .map_err(|e| e.to_string())
            };
            let rows = match start {
                ModeStart::Cold => crate::report::map_with_progress(&points, &bar, |q| {
                    eval(q, &mut WarmStart::new())
                }),
                ModeStart::Warm => crate::report::map_in_runs(&points, &bar, eval),
            };
            rows.iter().filter(|r| r.is_err()).count()
        });
        let wall = t0.elapsed().as_secs_f64();
        println!(
            "map: {} poses ({failed} outside the workspace or failed), {count} modes, {} threads: \
             {wall:.2} s wall, {:.3} ms per pose (load {})",
            points.len(),
            threads.max(1),
            1e3 * wall / points.len() as f64,
            load_average()
        );
    }
    if full {
        let poses = machine.solve_pose(p, d, None)?;
        let r = machine.evaluate_full_modes(&poses, max_modes)?;
        let t: f64 = r.seconds.iter().sum();
        let total = totals[counts.len() - 1];
        println!(
            "full FE reference, {} DOFs: blocks {:.2} s, assemble {:.2} s, factor + statics {:.2} s, modes {:.2} s, total {:.2} s; full / reduced = {:.0}",
            r.n_dof, r.seconds[0], r.seconds[1], r.seconds[2], r.seconds[3], t, t / total
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// This thread's time on a CPU so far (s), from `/proc/thread-self/schedstat` (nanoseconds,
/// Linux); `None` elsewhere.
fn thread_cpu_seconds() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = s.split_whitespace().next()?.parse().ok()?;
    Some(1e-9 * ns)
}

/// The 1-minute load average (`/proc/loadavg`), or "?".
fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .ok()
        .and_then(|s| s.split_whitespace().next().map(str::to_string))
        .unwrap_or_else(|| "?".into())
}

/// Peak resident set size of this process in bytes (Linux `VmHWM`), if available.
fn peak_rss() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Divisions of a 4:2:1 TET10 box with about `dofs` DOFs (3 (2nx+1)(2ny+1)(2nz+1)).
fn box_for(dofs: usize) -> BoxParams {
    let cells = dofs as f64 / 24.0; // ≈ 3 · 8 nodes per cell
    let n = (cells / 8.0).cbrt().max(1.0); // nx = 4n, ny = 2n, nz = n
    let nz = n.round().max(1.0) as usize;
    BoxParams {
        size: [0.4, 0.2, 0.1],
        origin: [0.0; 3],
        divisions: [4 * nz, 2 * nz, nz],
        kind: TetKind::Tet10,
    }
}

fn parse_sizes(list: &str) -> Result<Vec<usize>> {
    list.split(',')
        .map(|s| s.trim().parse::<usize>().with_context(|| format!("--dofs: `{s}`")))
        .collect()
}

/// A 4:2:1 TET10 box reduced with its two end faces (x = min, x = max) as junctions:
/// condensed (6 + 6 boundary DOFs) and, with `--surface`, surface (every face node kept).
fn reduce_bench(args: ReduceBenchArgs) -> Result<ExitCode> {
    let sizes = parse_sizes(&args.dofs)?;
    let params = ReduceParams { modes: args.modes, ..ReduceParams::default() };
    println!(
        "{:>9} {:>9} {:>8} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9}",
        "DOFs", "kind", "n_b", "total s", "junct. s", "factor s", "static s", "modes s", "proj. s"
    );
    for dofs in sizes {
        let mesh = box_mesh(&box_for(dofs))?;
        let kinds: &[bool] = if args.surface { &[true, false] } else { &[false] };
        for &surface in kinds {
            let junctions: Vec<JunctionSpec> =
                ["xmin", "xmax"]
                    .iter()
                    .map(|g| {
                        if surface {
                            JunctionSpec::surface(*g)
                        } else {
                            JunctionSpec::condensed(*g)
                        }
                    })
                    .collect();
            let t = Instant::now();
            let rc = reduce(&mesh, &Material::default(), &junctions, &params)?;
            let total = t.elapsed().as_secs_f64();
            let i = &rc.info;
            println!(
                "{:>9} {:>9} {:>8} {:>9.3} {:>9.3} {:>9.3} {:>9.3} {:>9.3} {:>9.3}",
                3 * mesh.n_nodes(),
                if surface { "surface" } else { "condensed" },
                rc.n_boundary(),
                total,
                i.seconds_transform,
                i.seconds_factor,
                i.seconds_static,
                i.seconds_modes,
                i.seconds_project
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn assembly(args: AssemblyArgs) -> Result<ExitCode> {
    let sizes = parse_sizes(&args.dofs)?;
    if args.child {
        let [dofs] = sizes[..] else { bail!("--child takes one size") };
        let mesh = box_mesh(&box_for(dofs))?;
        // Peak memory before assembly (the mesh alone), to report assembly's own share.
        let rss_mesh = peak_rss();
        let mut best = f64::INFINITY;
        let mut nnz = 0;
        for _ in 0..args.repeat.max(1) {
            let t = Instant::now();
            let asm = assemble(&mesh, &Material::default(), &Default::default())?;
            best = best.min(t.elapsed().as_secs_f64());
            nnz = asm.k.compute_nnz();
        }
        let out = json!({
            "dofs": 3 * mesh.n_nodes(),
            "elements": mesh.n_elements(),
            "nnz": nnz,
            "seconds": best,
            "elements_per_second": mesh.n_elements() as f64 / best,
            "peak_rss_bytes": peak_rss(),
            "mesh_rss_bytes": rss_mesh,
            "threads": std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1),
        });
        println!("{out}");
        return Ok(ExitCode::SUCCESS);
    }
    let exe = std::env::current_exe()?;
    println!(
        "{:>9} {:>9} {:>11} {:>10} {:>14} {:>10} {:>10} {:>9} {:>8}",
        "DOFs",
        "elements",
        "nnz(k)",
        "seconds",
        "elements/s",
        "peak MiB",
        "mesh MiB",
        "B/nnz",
        "threads"
    );
    for dofs in sizes {
        let out = Command::new(&exe)
            .args(["bench", "assembly", "--child", "--dofs", &dofs.to_string()])
            .args(["--repeat", &args.repeat.to_string()])
            .output()?;
        if !out.status.success() {
            bail!("child for {dofs} DOFs failed: {}", String::from_utf8_lossy(&out.stderr));
        }
        let v: serde_json::Value = serde_json::from_slice(&out.stdout)?;
        let mib = |key: &str| v[key].as_f64().unwrap_or(f64::NAN) / (1024.0 * 1024.0);
        // Bytes of peak memory above the mesh per stored entry of k (k and m share the
        // pattern: 8 B row index + 2 × 8 B values = 24 B/entry is the floor of the output).
        let per_nnz = (v["peak_rss_bytes"].as_f64().unwrap_or(f64::NAN)
            - v["mesh_rss_bytes"].as_f64().unwrap_or(f64::NAN))
            / v["nnz"].as_f64().unwrap_or(f64::NAN);
        println!(
            "{:>9} {:>9} {:>11} {:>10.3} {:>14.0} {:>10.1} {:>10.1} {:>9.1} {:>8}",
            v["dofs"].as_u64().unwrap_or(0),
            v["elements"].as_u64().unwrap_or(0),
            v["nnz"].as_u64().unwrap_or(0),
            v["seconds"].as_f64().unwrap_or(f64::NAN),
            v["elements_per_second"].as_f64().unwrap_or(f64::NAN),
            mib("peak_rss_bytes"),
            mib("mesh_rss_bytes"),
            per_nnz,
            v["threads"].as_u64().unwrap_or(0)
        );
    }
    Ok(ExitCode::SUCCESS)
}
