//! The reduced-component file: a [`ReducedComponent`] saved as NumPy `.npz` archives
//! ([`crate::io::npz`]) with a JSON metadata entry, a format version and a content hash of
//! everything the reduction depends on (mesh, material, junctions, settings), so that a cached
//! reduction is reused only when it is valid for the inputs ([`load_or_reduce`]).
//!
//! Two files per reduction: `PATH` holds what a machine needs at every pose (the reduced
//! matrices and the meaning of their coordinates), `PATH` with the extension `recovery.npz`
//! ([`recovery_path`]) the recovery matrix, which only mode-shape output needs and which is by
//! far the larger (a column per reduced coordinate over the whole mesh): [`load_core`] reads the
//! first alone, [`load_recovery`] the second when it is wanted.
//!
//! Entries (NumPy: `z = np.load("part.npz")`, `r = np.load("part.recovery.npz")`):
//!
//! | file | entry | dtype, shape | meaning |
//! |---|---|---|---|
//! | main | `m_r`, `k_r` | `<f8`, (n_R, n_R) | reduced mass (kg, kg·m, kg·m²) and stiffness (N/m, …) |
//! | main | `boundary_junction` | `<u8`, (n_b,) | junction index of each boundary DOF |
//! | main | `boundary_node` | `<i8`, (n_b,) | mesh node index, −1 for a virtual node |
//! | main | `boundary_direction` | `<u8`, (n_b,) | 0–2 translation x, y, z; 3–5 rotation |
//! | recovery | `recovery` | `<f8`, (3 n_nodes, n_R) | full-mesh displacements (m) from `q` |
//! | both | `metadata` | `|u1` JSON bytes | format, version, hash, checksum of the arrays; main: junction geometry, reduction info |
//!
//! `q = [u_b; q_p]`: boundary DOFs first (junction by junction), then the `p` modal
//! coordinates. JSON: `json.loads(z["metadata"].tobytes())`. Both files carry the same content
//! hash, and each the SHA-256 of its own arrays ([`KEY_ARRAYS_HASH`]). A main file written
//! [`Stored::PoseOnly`] has no `m_r`, `k_r` (metadata `dense_matrices: false`) and no recovery
//! file beside it, but a **modal recovery file** `NAME.modes.npz` ([`modal_path`]): the
//! recovery's columns of the modal coordinates only, entry `modal_recovery` (`<f8`,
//! (3 n_nodes, n_R − n_b)), the fixed-interface modes (and ICMS corrections) on the mesh; the
//! boundary columns follow from one sparse solve per shape ([`super::recovery`]).

use std::path::Path;

use faer::Mat;
use serde_json::{Map, Value};

use super::{reduce, BoundaryDof, JunctionSpec, ReduceError, ReduceParams, ReducedComponent};
use crate::fe::Material;
use crate::io::cache::{
    load_validated, write_cache, CacheError, CacheLookup, CacheMiss, ContentHash, ContentHasher,
    METADATA_ENTRY,
};
use crate::io::npz::{NpzArchive, NpzError, NpzWriter};
use crate::mesh::Mesh;

/// Format name written into the metadata.
pub const FORMAT: &str = "elastodyn.reduced_component";
/// Version of the layout above; bump it whenever entries or their meaning change (3: the
/// recovery matrix in its own file; 4: a file may keep what a pose reads only,
/// [`Stored::PoseOnly`]).
pub const FORMAT_VERSION: u32 = 4;

/// What a reduction file keeps.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stored {
    /// The reduced matrices in the main file, the recovery matrix in the recovery file.
    Everything,
    /// The main file without `m_r`, `k_r` (metadata `dense_matrices: false`) and no recovery
    /// file, but the modal recovery file ([`modal_path`]): for a component whose poses read
    /// its sliding condensation only (the strip's Schur complement and the recovery over the
    /// whole mesh are dense, tens of MB; mode shapes use [`super::recovery`]).
    PoseOnly,
}

/// Metadata key: whether the main file holds `m_r` and `k_r` (absent: it does).
pub const KEY_DENSE_MATRICES: &str = "dense_matrices";
/// Format name of the recovery file.
pub const RECOVERY_FORMAT: &str = "elastodyn.reduced_component.recovery";
/// Format name of the modal recovery file ([`modal_path`]).
pub const MODAL_FORMAT: &str = "elastodyn.reduced_component.modal_recovery";

/// Metadata key of the checksum of a file's stored arrays (SHA-256 over `m_r`, `k_r` and the
/// boundary arrays in the main file, over `recovery` in the recovery file; 64 hex digits): a
/// file whose matrices were altered after writing (e.g. re-saved from NumPy) no longer matches
/// it and is rebuilt.
pub const KEY_ARRAYS_HASH: &str = "arrays_sha256";

/// Errors of reading or writing a reduced-component file.
#[derive(Debug, thiserror::Error)]
pub enum ReducedFileError {
    /// The archive layer failed (I/O, a malformed archive, a missing entry).
    #[error(transparent)]
    Npz(#[from] NpzError),
    /// The cache file exists but cannot be read.
    #[error(transparent)]
    Cache(#[from] CacheError),
    /// The archive is valid but its content is inconsistent.
    #[error("{path}: {problem}")]
    Content {
        /// The file.
        path: String,
        /// What is inconsistent.
        problem: String,
    },
    /// The reduction itself failed.
    #[error(transparent)]
    Reduce(#[from] ReduceError),
}

/// Content hash of the inputs of [`reduce`]: mesh geometry and connectivity, the junctions'
/// surface groups, the material, the junction specifications and the settings.
pub fn content_hash(
    mesh: &Mesh,
    material: &Material,
    junctions: &[JunctionSpec],
    params: &ReduceParams,
) -> ContentHash {
    let mut h = ContentHasher::new(FORMAT);
    h.section("mesh").str(&format!("{:?}", mesh.kind));
    h.usize(mesh.nodes.len());
    for x in &mesh.nodes {
        h.f64s(x);
    }
    h.usizes(&mesh.elements);
    h.section("groups");
    for j in junctions {
        match mesh.groups.get(&j.name) {
            Some(g) => {
                h.str(&g.name).str(&format!("{:?}", g.kind)).usizes(&g.facets);
            }
            None => {
                h.str(&j.name).str("missing");
            }
        }
    }
    h.section("material").f64(material.youngs).f64(material.poisson).f64(material.density);
    // Reference points on a grid (the placement's round-off removed: copies share).
    let junctions = super::junction::canonical_junctions(mesh, junctions);
    h.section("junctions").json(&serde_json::to_value(&junctions).unwrap_or(Value::Null));
    h.section("settings")
        .usize(params.modes)
        .str(&format!("{:?}", params.method))
        .f64(params.icms_tolerance)
        .usize(params.icms_max_iterations)
        .f64(params.eigen.tolerance)
        .f64(params.max_mass_condition);
    h.finish()
}

/// The recovery file of the reduction file `path`: `NAME.npz` → `NAME.recovery.npz`.
pub fn recovery_path(path: &Path) -> std::path::PathBuf {
    let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_file_name(format!("{stem}.recovery.npz"))
}

/// The modal recovery file of the reduction file `path` (module docs): `NAME.npz` →
/// `NAME.modes.npz`.
pub fn modal_path(path: &Path) -> std::path::PathBuf {
    let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_file_name(format!("{stem}.modes.npz"))
}

/// Writes the modal recovery file of `path` ([`modal_path`]): `modal` is the recovery's
/// columns `n_b ..` (`3 n_nodes × (n_R − n_b)`).
pub fn save_modal(
    modal: faer::MatRef<'_, f64>,
    path: &Path,
    hash: &ContentHash,
) -> Result<(), ReducedFileError> {
    let mut w = NpzWriter::new();
    w.add_mat("modal_recovery", modal)?;
    let mut meta = Map::new();
    meta.insert("units".into(), Value::from("SI (m per kg^0.5 m)"));
    meta.insert(KEY_ARRAYS_HASH.into(), Value::from(array_hash("modal_recovery", modal).to_hex()));
    write_cache(&modal_path(path), &mut w, meta, MODAL_FORMAT, FORMAT_VERSION, hash)?;
    Ok(())
}

/// The modal recovery (`3 n_nodes × n_modal`) of the reduction file `path`, from its modal
/// recovery file ([`modal_path`]), if that file is valid for `hash` (stamp, CRCs, checksum,
/// shape, finite entries); else the reason it cannot be used.
pub fn load_modal(
    path: &Path,
    hash: &ContentHash,
    n_nodes: usize,
    n_modal: usize,
) -> Result<Result<Mat<f64>, CacheMiss>, ReducedFileError> {
    let shape = (3 * n_nodes, n_modal);
    load_matrix(&modal_path(path), MODAL_FORMAT, "modal_recovery", "modal recovery", shape, hash)
}

/// Saves a reduced component atomically (temporary file + rename): the recovery file
/// ([`recovery_path`]) first, then the main file, so that a main file never stands without
/// its recovery.
pub fn save(
    rc: &ReducedComponent,
    path: &Path,
    hash: &ContentHash,
) -> Result<(), ReducedFileError> {
    save_as(rc, path, hash, Stored::Everything)
}

/// Saves a reduced component keeping `what` ([`Stored`]); [`Stored::PoseOnly`] writes the main
/// file alone and removes a recovery file left beside it.
pub fn save_as(
    rc: &ReducedComponent,
    path: &Path,
    hash: &ContentHash,
    what: Stored,
) -> Result<(), ReducedFileError> {
    if what == Stored::PoseOnly {
        let r = recovery_path(path);
        if r.is_file() {
            std::fs::remove_file(&r).map_err(|source| {
                ReducedFileError::Npz(NpzError::Io { path: r.clone(), source })
            })?;
        }
        // The modal columns of the recovery, when the component has its recovery (a
        // component read back has none: its modal file is already there or made later).
        if rc.info.n_full > 0 && rc.recovery.nrows() == rc.info.n_full {
            let nb = rc.n_boundary();
            save_modal(rc.recovery.as_ref().subcols(nb, rc.n_modes), path, hash)?;
        }
        return save_core(rc, path, hash, what);
    }
    let mut w = NpzWriter::new();
    w.add_mat("recovery", rc.recovery.as_ref())?;
    let mut meta = Map::new();
    meta.insert("units".into(), Value::from("SI (m)"));
    let sum = array_hash("recovery", rc.recovery.as_ref());
    meta.insert(KEY_ARRAYS_HASH.into(), Value::from(sum.to_hex()));
    write_cache(&recovery_path(path), &mut w, meta, RECOVERY_FORMAT, FORMAT_VERSION, hash)?;
    save_core(rc, path, hash, what)
}

/// Saves the main file alone (everything but the recovery matrix; without `m_r`, `k_r` for
/// [`Stored::PoseOnly`]).
fn save_core(
    rc: &ReducedComponent,
    path: &Path,
    hash: &ContentHash,
    what: Stored,
) -> Result<(), ReducedFileError> {
    let junction: Vec<u64> = rc.boundary.iter().map(|b| b.junction as u64).collect();
    let node: Vec<i64> = rc.boundary.iter().map(|b| b.node.map_or(-1, |n| n as i64)).collect();
    let direction: Vec<u64> = rc.boundary.iter().map(|b| u64::from(b.direction)).collect();
    let dense = what == Stored::Everything;
    let none = Mat::<f64>::zeros(0, 0);
    let (m_r, k_r) = if dense { (&rc.m_r, &rc.k_r) } else { (&none, &none) };
    let mut w = NpzWriter::new();
    if dense {
        w.add_mat("m_r", m_r.as_ref())?;
        w.add_mat("k_r", k_r.as_ref())?;
    }
    w.add_u64_vec("boundary_junction", &junction)?;
    w.add_i64_vec("boundary_node", &node)?;
    w.add_u64_vec("boundary_direction", &direction)?;
    let mut meta = Map::new();
    meta.insert("units".into(), Value::from("SI (m, kg, s, N, rad)"));
    meta.insert("n_modes".into(), Value::from(rc.n_modes));
    meta.insert("n_nodes".into(), Value::from(rc.info.n_full / 3));
    meta.insert(KEY_DENSE_MATRICES.into(), Value::from(dense));
    meta.insert("mass_kg".into(), Value::from(rc.mass));
    meta.insert("junctions".into(), to_json(&rc.junctions));
    meta.insert("info".into(), to_json(&rc.info));
    let sum = arrays_hash(m_r.as_ref(), k_r.as_ref(), &junction, &node, &direction);
    meta.insert(KEY_ARRAYS_HASH.into(), Value::from(sum.to_hex()));
    write_cache(path, &mut w, meta, FORMAT, FORMAT_VERSION, hash)?;
    Ok(())
}

fn hash_mat(h: &mut ContentHasher, name: &str, a: faer::MatRef<'_, f64>) {
    h.section(name).usize(a.nrows()).usize(a.ncols());
    let mut col = Vec::with_capacity(a.nrows());
    for j in 0..a.ncols() {
        col.clear();
        col.extend(a.col(j).iter().copied());
        h.f64s(&col);
    }
}

/// Checksum of the main file's arrays ([`KEY_ARRAYS_HASH`]).
fn arrays_hash(
    m_r: faer::MatRef<'_, f64>,
    k_r: faer::MatRef<'_, f64>,
    junction: &[u64],
    node: &[i64],
    direction: &[u64],
) -> ContentHash {
    let mut h = ContentHasher::new("elastodyn.reduced_component.arrays");
    hash_mat(&mut h, "m_r", m_r);
    hash_mat(&mut h, "k_r", k_r);
    h.section("boundary").u64s(junction).i64s(node).u64s(direction);
    h.finish()
}

/// Checksum of a side file's one array `entry` ([`KEY_ARRAYS_HASH`]): the recovery file's
/// `recovery`, the modal recovery file's `modal_recovery`.
fn array_hash(entry: &str, a: faer::MatRef<'_, f64>) -> ContentHash {
    let mut h = ContentHasher::new(&format!("elastodyn.reduced_component.{entry}"));
    hash_mat(&mut h, entry, a);
    h.finish()
}

/// Cheap checks of a reduced model's matrices for sense (what a valid reduction always
/// satisfies): finite entries, `M_r` and `K_r` symmetric to round-off, positive diagonal of
/// `M_r` and positive mass. `None` if they hold, else what is wrong.
pub fn matrices_problem(rc: &ReducedComponent) -> Option<String> {
    let n = rc.m_r.nrows();
    for (name, a) in [("m_r", &rc.m_r), ("k_r", &rc.k_r)] {
        let mut max = 0.0f64;
        for j in 0..n {
            for i in 0..n {
                let x = a[(i, j)];
                if !x.is_finite() {
                    return Some(format!("`{name}` has a non-finite entry at ({i}, {j})"));
                }
                max = max.max(x.abs());
            }
        }
        for j in 0..n {
            for i in 0..j {
                if (a[(i, j)] - a[(j, i)]).abs() > 1e-9 * max {
                    return Some(format!("`{name}` is not symmetric at ({i}, {j})"));
                }
            }
        }
    }
    if let Some(i) =
        (0..n).find(|&i| rc.m_r[(i, i)].partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater))
    {
        return Some(format!("`m_r` has a non-positive diagonal entry at {i}"));
    }
    if let Some(i) = (0..rc.k_r.nrows()).find(|&i| rc.k_r[(i, i)] < 0.0) {
        return Some(format!("`k_r` has a negative diagonal entry at {i}"));
    }
    if !(rc.mass > 0.0 && rc.mass.is_finite()) {
        return Some(format!("mass {} kg is not positive", rc.mass));
    }
    if rc.recovery.col_iter().any(|c| c.iter().any(|x| !x.is_finite())) {
        return Some("`recovery` has a non-finite entry".into());
    }
    None
}

fn to_json<T: serde::Serialize>(v: &T) -> Value {
    // The types saved here are plain data (numbers, strings, vectors): serialization cannot
    // fail, but a failure would show as a null, which `load` rejects.
    serde_json::to_value(v).unwrap_or(Value::Null)
}

/// What [`load`] found.
#[derive(Debug)]
pub enum Loaded {
    /// A valid file for the inputs.
    Hit(Box<ReducedComponent>),
    /// The file must be rebuilt, for this reason.
    Miss(CacheMiss),
}

/// Loads a reduced component if its two files are valid for `hash` (format, version, hash,
/// every entry's CRC and the arrays' checksums checked); any reason to rebuild is a
/// [`Loaded::Miss`].
pub fn load(path: &Path, hash: &ContentHash) -> Result<Loaded, ReducedFileError> {
    let mut rc = match load_core(path, hash)? {
        Loaded::Hit(rc) => rc,
        miss => return Ok(miss),
    };
    let n_nodes = rc.info.n_full / 3;
    match load_recovery(path, hash, n_nodes, rc.n_reduced())? {
        Ok(r) => rc.recovery = r,
        Err(m) => return Ok(Loaded::Miss(m)),
    }
    Ok(Loaded::Hit(rc))
}

/// Loads the main file alone (see the module docs): a [`ReducedComponent`] whose `recovery`
/// is empty (`0 × n_R`); [`load_recovery`] reads it when mode shapes are wanted. Checked like
/// [`load`].
pub fn load_core(path: &Path, hash: &ContentHash) -> Result<Loaded, ReducedFileError> {
    let archive = match load_validated(path, FORMAT, FORMAT_VERSION, hash)? {
        CacheLookup::Hit(a) => a,
        CacheLookup::Miss(m) => return Ok(Loaded::Miss(m)),
    };
    match decode(&archive, path) {
        Ok(rc) => match matrices_problem(&rc) {
            None => Ok(Loaded::Hit(Box::new(rc))),
            Some(p) => Ok(Loaded::Miss(CacheMiss::Corrupt(p))),
        },
        // A file with the right stamp but inconsistent content is not used either.
        Err(e) => Ok(Loaded::Miss(CacheMiss::Corrupt(e.to_string()))),
    }
}

/// The recovery matrix (`3 n_nodes × n_reduced`) of the reduction file `path`, from its
/// recovery file ([`recovery_path`]), if that file is valid for `hash` (stamp, CRCs, checksum,
/// shape, finite entries); else the reason to rebuild.
pub fn load_recovery(
    path: &Path,
    hash: &ContentHash,
    n_nodes: usize,
    n_reduced: usize,
) -> Result<Result<Mat<f64>, CacheMiss>, ReducedFileError> {
    let shape = (3 * n_nodes, n_reduced);
    load_matrix(&recovery_path(path), RECOVERY_FORMAT, "recovery", "recovery", shape, hash)
}

/// The matrix `entry` (`shape`) of the side file `path` (a recovery or modal recovery file of
/// format `format`), if the file is valid for `hash` (stamp, CRCs, its checksum
/// [`KEY_ARRAYS_HASH`] over the entry, shape, finite entries); else the reason it cannot be
/// used. `what` names the matrix in the messages.
fn load_matrix(
    path: &Path,
    format: &str,
    entry: &str,
    what: &str,
    shape: (usize, usize),
    hash: &ContentHash,
) -> Result<Result<Mat<f64>, CacheMiss>, ReducedFileError> {
    let archive = match load_validated(path, format, FORMAT_VERSION, hash)? {
        CacheLookup::Hit(a) => a,
        CacheLookup::Miss(m) => return Ok(Err(m)),
    };
    let corrupt = |r: String| Ok(Err(CacheMiss::Corrupt(format!("{}: {r}", path.display()))));
    let a = match archive.f64_mat(entry) {
        Ok(a) => a,
        Err(e) => return corrupt(e.to_string()),
    };
    if (a.nrows(), a.ncols()) != shape {
        return corrupt(format!(
            "{entry} is {}x{}, expected {}x{}",
            a.nrows(),
            a.ncols(),
            shape.0,
            shape.1
        ));
    }
    let meta = match archive.json(METADATA_ENTRY) {
        Ok(m) => m,
        Err(e) => return corrupt(e.to_string()),
    };
    if meta[KEY_ARRAYS_HASH].as_str() != Some(array_hash(entry, a.as_ref()).to_hex().as_str()) {
        return corrupt(format!(
            "the stored {what} does not match its checksum (changed after it was written)"
        ));
    }
    if a.col_iter().any(|c| c.iter().any(|x| !x.is_finite())) {
        return corrupt(format!("`{entry}` has a non-finite entry"));
    }
    Ok(Ok(a))
}

fn decode(a: &NpzArchive, path: &Path) -> Result<ReducedComponent, ReducedFileError> {
    let bad =
        |problem: String| ReducedFileError::Content { path: path.display().to_string(), problem };
    let meta = a.json(METADATA_ENTRY)?;
    let dense = match &meta[KEY_DENSE_MATRICES] {
        Value::Bool(b) => *b,
        _ => return Err(bad(format!("metadata lacks a boolean `{KEY_DENSE_MATRICES}`"))),
    };
    let (m_r, k_r) = if dense {
        (a.f64_mat("m_r")?, a.f64_mat("k_r")?)
    } else {
        (Mat::<f64>::zeros(0, 0), Mat::<f64>::zeros(0, 0))
    };
    let junction = a.u64_vec("boundary_junction")?;
    let node = a.i64_vec("boundary_node")?;
    let direction = a.u64_vec("boundary_direction")?;
    let n_modes =
        meta["n_modes"].as_u64().ok_or_else(|| bad("metadata lacks n_modes".into()))? as usize;
    let n = if dense { m_r.nrows() } else { junction.len() + n_modes };
    if dense && (m_r.ncols() != n || k_r.nrows() != n || k_r.ncols() != n) {
        return Err(bad(format!(
            "inconsistent shapes: m_r {}x{}, k_r {}x{}",
            m_r.nrows(),
            m_r.ncols(),
            k_r.nrows(),
            k_r.ncols(),
        )));
    }
    if node.len() != junction.len() || direction.len() != junction.len() {
        return Err(bad("boundary arrays of different lengths".into()));
    }
    let boundary: Vec<BoundaryDof> = junction
        .iter()
        .zip(&node)
        .zip(&direction)
        .map(|((&j, &nd), &d)| BoundaryDof {
            junction: j as usize,
            node: usize::try_from(nd).ok(),
            direction: d.min(255) as u8,
        })
        .collect();
    if boundary.len() + n_modes != n {
        return Err(bad(format!(
            "{} boundary DOFs + {n_modes} modes != {n} reduced DOFs",
            boundary.len()
        )));
    }
    let mass = meta["mass_kg"].as_f64().ok_or_else(|| bad("metadata lacks mass_kg".into()))?;
    let junctions = serde_json::from_value(meta["junctions"].clone())
        .map_err(|e| bad(format!("metadata `junctions`: {e}")))?;
    let info: super::ReductionInfo = serde_json::from_value(meta["info"].clone())
        .map_err(|e| bad(format!("metadata `info`: {e}")))?;
    let n_nodes = meta["n_nodes"].as_u64().ok_or_else(|| bad("metadata lacks n_nodes".into()))?;
    if info.n_full as u64 != 3 * n_nodes {
        return Err(bad(format!("info.n_full {} != 3 x {n_nodes} nodes", info.n_full)));
    }
    let sum = arrays_hash(m_r.as_ref(), k_r.as_ref(), &junction, &node, &direction);
    if meta[KEY_ARRAYS_HASH].as_str() != Some(sum.to_hex().as_str()) {
        return Err(bad(
            "the stored matrices do not match their checksum (changed after they were written)"
                .into(),
        ));
    }
    let recovery = Mat::<f64>::zeros(0, n);
    Ok(ReducedComponent { m_r, k_r, boundary, junctions, n_modes, recovery, mass, info })
}

/// Where a reduced component came from.
#[derive(Debug, Clone, PartialEq)]
pub enum Provenance {
    /// Read from a valid cache file.
    Cached,
    /// Reduced now (and saved), because of this.
    Built(CacheMiss),
}

/// The reduced component for these inputs: read from `path` when that file is valid for them,
/// otherwise reduced and written to `path` (atomically).
pub fn load_or_reduce(
    path: &Path,
    mesh: &Mesh,
    material: &Material,
    junctions: &[JunctionSpec],
    params: &ReduceParams,
) -> Result<(ReducedComponent, Provenance), ReducedFileError> {
    let hash = content_hash(mesh, material, junctions, params);
    match load(path, &hash)? {
        Loaded::Hit(rc) => Ok((*rc, Provenance::Cached)),
        Loaded::Miss(why) => {
            let rc = reduce(mesh, material, junctions, params)?;
            save(&rc, path, &hash)?;
            Ok((rc, Provenance::Built(why)))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::TmpDir;

    fn part() -> (Mesh, Vec<JunctionSpec>, ReduceParams) {
        let mesh = crate::testing::bar_tet10();
        let junctions = vec![JunctionSpec::condensed("xmin"), JunctionSpec::surface("xmax")];
        let params = ReduceParams { modes: 4, ..ReduceParams::default() };
        (mesh, junctions, params)
    }

    #[test]
    fn round_trip_cache_hit_and_invalidation() {
        let d = TmpDir::new("rt");
        let path = d.0.join("part.npz");
        let (mut mesh, junctions, params) = part();
        let material = Material::default();
        let (built, how) = load_or_reduce(&path, &mesh, &material, &junctions, &params).unwrap();
        assert_eq!(how, Provenance::Built(CacheMiss::Missing));
        let (cached, how) = load_or_reduce(&path, &mesh, &material, &junctions, &params).unwrap();
        assert_eq!(how, Provenance::Cached);
        // Bit-exact round trip of every array and of the metadata.
        assert_eq!(cached.m_r, built.m_r);
        assert_eq!(cached.k_r, built.k_r);
        assert_eq!(cached.recovery, built.recovery);
        assert_eq!(cached.boundary, built.boundary);
        assert_eq!(cached.junctions, built.junctions);
        assert_eq!(cached.n_modes, built.n_modes);
        assert_eq!(cached.mass, built.mass);
        // Any change of the inputs invalidates the file: settings, material, junctions, mesh.
        let stale = |mesh: &Mesh, m: &Material, j: &[JunctionSpec], p: &ReduceParams| {
            matches!(
                load(&path, &content_hash(mesh, m, j, p)).unwrap(),
                Loaded::Miss(CacheMiss::StaleHash { .. })
            )
        };
        assert!(stale(&mesh, &material, &junctions, &ReduceParams { modes: 5, ..params.clone() }));
        let softer = Material { youngs: 200e9, ..material };
        assert!(stale(&mesh, &softer, &junctions, &params));
        let other = vec![JunctionSpec::surface("xmin"), JunctionSpec::surface("xmax")];
        assert!(stale(&mesh, &material, &other, &params));
        mesh.nodes[3][1] = f64::from_bits(mesh.nodes[3][1].to_bits() + 1);
        assert!(stale(&mesh, &material, &junctions, &params));
        // ... and load_or_reduce rebuilds it.
        let (_, how) = load_or_reduce(&path, &mesh, &material, &junctions, &params).unwrap();
        assert!(matches!(how, Provenance::Built(CacheMiss::StaleHash { .. })));
    }

    /// A file re-saved with valid CRCs and stamps but altered matrices (as NumPy would write
    /// it: `k_r × 10`, `m_r` negated, a NaN) is rebuilt, never used: the arrays' checksum and
    /// the sanity checks (symmetry, finiteness, positive mass) reject it.
    #[test]
    fn altered_matrices_are_rebuilt_never_used() {
        let d = TmpDir::new("tamper");
        let path = d.0.join("part.npz");
        let (mesh, junctions, params) = part();
        let material = Material::default();
        let (built, _) = load_or_reduce(&path, &mesh, &material, &junctions, &params).unwrap();
        let hash = content_hash(&mesh, &material, &junctions, &params);
        let original = NpzArchive::read(&path).unwrap();
        let meta = original.json(METADATA_ENTRY).unwrap();
        let resave = |m_r: &faer::Mat<f64>, k_r: &faer::Mat<f64>, meta: &Value| {
            let mut w = NpzWriter::new();
            w.add_mat("m_r", m_r.as_ref()).unwrap();
            w.add_mat("k_r", k_r.as_ref()).unwrap();
            for name in ["boundary_junction", "boundary_direction"] {
                w.add_usize_vec(name, &original.usize_vec(name).unwrap()).unwrap();
            }
            let node = original.i64_vec("boundary_node").unwrap();
            w.add_i64_vec("boundary_node", &node).unwrap();
            w.add_json(METADATA_ENTRY, meta).unwrap();
            w.write_atomic(&path).unwrap();
        };
        let corrupt = || matches!(load(&path, &hash).unwrap(), Loaded::Miss(CacheMiss::Corrupt(_)));
        // Unaltered re-save: still a hit.
        resave(&built.m_r, &built.k_r, &meta);
        assert!(matches!(load(&path, &hash).unwrap(), Loaded::Hit(_)));
        let stiffer = faer::Mat::from_fn(built.k_r.nrows(), built.k_r.ncols(), |i, j| {
            10.0 * built.k_r[(i, j)]
        });
        resave(&built.m_r, &stiffer, &meta);
        assert!(corrupt(), "k_r x 10");
        let negated =
            faer::Mat::from_fn(built.m_r.nrows(), built.m_r.ncols(), |i, j| -built.m_r[(i, j)]);
        resave(&negated, &built.k_r, &meta);
        assert!(corrupt(), "m_r negated");
        // Altered and the checksum recomputed by hand: the sanity checks still catch it.
        let mut nan = built.k_r.clone();
        nan[(0, 1)] = f64::NAN;
        let mut rc = built.clone();
        rc.k_r = nan.clone();
        save(&rc, &path, &hash).unwrap();
        assert!(corrupt(), "NaN in k_r");
        rc.k_r = built.k_r.clone();
        rc.m_r = negated;
        save(&rc, &path, &hash).unwrap();
        assert!(corrupt(), "negative mass");
        // ... and load_or_reduce rebuilds a good file.
        let (_, how) = load_or_reduce(&path, &mesh, &material, &junctions, &params).unwrap();
        assert!(matches!(how, Provenance::Built(CacheMiss::Corrupt(_))));
        assert!(matches!(load(&path, &hash).unwrap(), Loaded::Hit(_)));
    }

    /// The recovery file is checked like the main file: missing, altered (re-saved with valid
    /// CRCs) or of another shape, it is a miss, never used; the main file alone still loads.
    #[test]
    fn recovery_file_is_checked_and_optional_for_the_core() {
        let d = TmpDir::new("recovery");
        let path = d.0.join("part.npz");
        let (mesh, junctions, params) = part();
        let material = Material::default();
        let (built, _) = load_or_reduce(&path, &mesh, &material, &junctions, &params).unwrap();
        let hash = content_hash(&mesh, &material, &junctions, &params);
        let (n_nodes, n) = (mesh.n_nodes(), built.n_reduced());
        let rpath = recovery_path(&path);
        assert_eq!(rpath, d.0.join("part.recovery.npz"));
        let r = load_recovery(&path, &hash, n_nodes, n).unwrap().unwrap();
        assert_eq!(r, built.recovery);
        let Loaded::Hit(core) = load_core(&path, &hash).unwrap() else { panic!("core miss") };
        assert_eq!((core.recovery.nrows(), core.recovery.ncols()), (0, n));
        assert_eq!(core.k_r, built.k_r);
        assert!(core.recover(&vec![0.0; n]).is_err(), "no recovery loaded");
        // Altered and re-saved with the old stamp and checksum.
        let meta = NpzArchive::read(&rpath).unwrap().json(METADATA_ENTRY).unwrap();
        let doubled = faer::Mat::from_fn(3 * n_nodes, n, |i, j| 2.0 * built.recovery[(i, j)]);
        let mut w = NpzWriter::new();
        w.add_mat("recovery", doubled.as_ref()).unwrap();
        w.add_json(METADATA_ENTRY, &meta).unwrap();
        w.write_atomic(&rpath).unwrap();
        assert!(matches!(
            load_recovery(&path, &hash, n_nodes, n).unwrap(),
            Err(CacheMiss::Corrupt(_))
        ));
        assert!(matches!(load(&path, &hash).unwrap(), Loaded::Miss(CacheMiss::Corrupt(_))));
        assert!(matches!(load_core(&path, &hash).unwrap(), Loaded::Hit(_)));
        // Wrong expected shape, then a missing file.
        save(&built, &path, &hash).unwrap();
        assert!(matches!(
            load_recovery(&path, &hash, n_nodes + 1, n).unwrap(),
            Err(CacheMiss::Corrupt(_))
        ));
        std::fs::remove_file(&rpath).unwrap();
        assert_eq!(load_recovery(&path, &hash, n_nodes, n).unwrap(), Err(CacheMiss::Missing));
    }

    #[test]
    fn truncated_or_foreign_files_are_rebuilt_never_used() {
        let d = TmpDir::new("bad");
        let path = d.0.join("part.npz");
        let (mesh, junctions, params) = part();
        let material = Material::default();
        let hash = content_hash(&mesh, &material, &junctions, &params);
        load_or_reduce(&path, &mesh, &material, &junctions, &params).unwrap();
        let good = std::fs::read(&path).unwrap();
        for len in [0, 10, good.len() / 3, good.len() / 2, good.len() - 1] {
            std::fs::write(&path, &good[..len]).unwrap();
            assert!(
                matches!(load(&path, &hash).unwrap(), Loaded::Miss(CacheMiss::Corrupt(_))),
                "len {len}"
            );
        }
        // A file of another format version.
        let rc = reduce(&mesh, &material, &junctions, &params).unwrap();
        let mut w = NpzWriter::new();
        w.add_mat("m_r", rc.m_r.as_ref()).unwrap();
        write_cache(&path, &mut w, Map::new(), FORMAT, FORMAT_VERSION + 1, &hash).unwrap();
        assert!(matches!(
            load(&path, &hash).unwrap(),
            Loaded::Miss(CacheMiss::OtherVersion { found, expected })
                if found == u64::from(FORMAT_VERSION + 1) && expected == FORMAT_VERSION
        ));
        // Right stamp, missing entries: not used either.
        write_cache(&path, &mut NpzWriter::new(), Map::new(), FORMAT, FORMAT_VERSION, &hash)
            .unwrap();
        assert!(matches!(load(&path, &hash).unwrap(), Loaded::Miss(CacheMiss::Corrupt(_))));
        let (_, how) = load_or_reduce(&path, &mesh, &material, &junctions, &params).unwrap();
        assert!(matches!(how, Provenance::Built(CacheMiss::Corrupt(_))));
    }
}
