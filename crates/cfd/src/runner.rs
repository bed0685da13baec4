//! The resumable data runner: a manifest of (shape, angle) jobs, run by N workers, each case in
//! its own folder, every finished angle appended as one CSV row.
//!
//! Resuming is by construction: the output CSVs are the only state. A row is appended (one
//! `write_all` of a whole line, then flushed) only after its angle has finished, so a runner
//! killed at any moment leaves finished rows and at most one torn last line, which the next start
//! cuts off. The next start skips every (shape, angle) already in `cfd.csv` or `failures.csv`
//! and re-meshes any shape it was in the middle of. Nothing is lost and nothing is written twice.
//!
//! A worker takes one shape at a time and all its pending angles: the mesh is made once and
//! serves every angle (the freestream is rotated, not the hull).

use std::collections::{BTreeSet, HashSet, VecDeque};
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use glidewright_hull::formats;
use glidewright_hull::{ShapeSpace, TriMesh, LAYOUT_VERSION};
use serde::{Deserialize, Serialize};

use crate::case::{CaseSettings, Pipeline, Turbulence};
use crate::run;
use crate::table::{failure_header, row_header, DataRow, FailureRow, RESIDUAL_FIELDS};
use crate::{AngleResult, Flow, MeshLevel};

/// What to run: the settings every case shares, and the shapes with their angles.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Manifest {
    /// Design-vector layout of the shapes' `params` (the hull crate's `LAYOUT_VERSION`).
    pub layout_version: u32,
    /// Mesh level name (`coarse`, `medium`, `fine`, `xfine`).
    pub mesh_level: String,
    /// simpleFoam iterations per angle.
    pub iterations: usize,
    /// Physics model (`kOmegaSST` or `laminar`).
    #[serde(default = "default_turbulence")]
    pub turbulence: String,
    /// Fluid and speed.
    #[serde(default)]
    pub flow: Flow,
    /// The pipeline's version every job runs with (1 where a manifest from before the versions
    /// names none, so a data set goes on as it was made until its manifest says otherwise).
    #[serde(default = "Pipeline::first")]
    pub pipeline: Pipeline,
    /// Angles (deg) for every shape without its own list.
    pub angles: Vec<f64>,
    /// The shapes, in the order they are to run.
    pub shapes: Vec<ShapeJob>,
}

fn default_turbulence() -> String {
    Turbulence::KOmegaSst.name().to_string()
}

/// One shape of a manifest: a design vector or an STL file.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ShapeJob {
    /// Unique id: letters, digits, `_`, `-`, `.`; it names the case folder.
    pub id: String,
    /// Where it came from (`base`, `morph`, `sample`, `design`, `stl`).
    pub source: String,
    /// Design vector (layout `layout_version`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub params: Option<Vec<f64>>,
    /// Or a hull STL (its units by [`formats::detect_units`]: the header's, else mm, else m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stl: Option<PathBuf>,
    /// Angles for this shape, overriding the manifest's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub angles: Option<Vec<f64>>,
}

/// Where [`Manifest::queue_front`] puts jobs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Front {
    /// Before every other job.
    First,
    /// Behind the leading `design` jobs.
    AfterDesigns,
}

/// Why a manifest or an output folder cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum RunnerError {
    /// The manifest is malformed.
    #[error("manifest: {0}")]
    Manifest(String),
    /// Another runner holds the output folder.
    #[error("{0} is in use by runner process {1}")]
    Locked(PathBuf, String),
    /// An output CSV exists with other columns.
    #[error("{0} has other columns than this build writes; move it aside or merge it")]
    Columns(PathBuf),
    /// OpenFOAM could not be run or its files not written: a problem of the machine, not of a
    /// case, so the run stops and its jobs stay pending.
    #[error("stopped, jobs left pending: {0}")]
    Machine(String),
    /// Reading or writing files failed.
    #[error("{0}")]
    Io(#[from] std::io::Error),
    /// A CSV could not be read.
    #[error("{0}")]
    Csv(#[from] csv::Error),
    /// A data-set file (`cfd.csv`, `failures.csv`) is not what this build reads: the column or
    /// the field that differs.
    #[error("{0}")]
    Table(String),
    /// A folder to merge from holds no rows.
    #[error("{0} holds no cfd.csv or failures.csv to merge")]
    NothingToMerge(PathBuf),
    /// A data set holds rows of one physics (mesh level and model) and would get another's:
    /// each data set is one physics, so no reader can mix them by mistake.
    #[error("{path} holds {have} rows; this run is {want}: give it its own folder")]
    Physics {
        /// The CSV.
        path: PathBuf,
        /// The physics of rows already in it.
        have: Physics,
        /// The physics asked for.
        want: Physics,
    },
}

/// What a row's numbers are a solution of: its mesh level and flow model, as `cfd.csv` names them.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
pub struct Physics {
    /// The mesh level's name (`fine`, `wall`, ...).
    pub mesh_level: String,
    /// The model's name (`kOmegaSST`, `laminar`, ...).
    pub turbulence: String,
}

impl std::fmt::Display for Physics {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} at the {} level", self.turbulence, self.mesh_level)
    }
}

impl Manifest {
    /// Parses and checks a manifest.
    pub fn from_json(text: &str) -> Result<Manifest, RunnerError> {
        let m: Manifest = serde_json::from_str(text).map_err(|e| RunnerError::Manifest(e.to_string()))?;
        m.check()?;
        Ok(m)
    }

    /// Checks what can be checked before any run: settings, ids, angle ranges.
    pub fn check(&self) -> Result<(), RunnerError> {
        let bad = |s: String| Err(RunnerError::Manifest(s));
        if self.layout_version != LAYOUT_VERSION {
            return bad(format!("layout version {} (this build reads {LAYOUT_VERSION})", self.layout_version));
        }
        self.settings_for_mesh()?;
        let mut ids = HashSet::new();
        for s in &self.shapes {
            let ok_char = |c: char| c.is_ascii_alphanumeric() || "_-.".contains(c);
            if s.id.is_empty() || s.id.starts_with('.') || !s.id.chars().all(ok_char) {
                return bad(format!("shape id '{}' must be letters, digits, '_', '-', '.'", s.id));
            }
            if !ids.insert(s.id.as_str()) {
                return bad(format!("shape id '{}' appears twice", s.id));
            }
            if s.params.is_some() == s.stl.is_some() {
                return bad(format!("shape '{}' needs exactly one of params and stl", s.id));
            }
            let angles = s.angles.as_ref().unwrap_or(&self.angles);
            if angles.is_empty() || angles.iter().any(|a| !(a.is_finite() && a.abs() <= 90.0)) {
                return bad(format!("shape '{}': angles must be degrees in [-90, 90]", s.id));
            }
            // A repeated angle would be run twice and written twice.
            let mut seen = HashSet::new();
            if let Some(a) = angles.iter().find(|a| !seen.insert(job_key(&s.id, **a).1)) {
                return bad(format!("shape '{}': angle {a} appears twice", s.id));
            }
        }
        Ok(())
    }

    /// The physics every row of this manifest will carry.
    pub fn physics(&self) -> Result<Physics, RunnerError> {
        let (level, turbulence) = self.settings_for_mesh()?;
        Ok(Physics { mesh_level: level.name.to_string(), turbulence: turbulence.name().to_string() })
    }

    fn settings_for_mesh(&self) -> Result<(MeshLevel, Turbulence), RunnerError> {
        let level = MeshLevel::by_name(&self.mesh_level)
            .ok_or_else(|| RunnerError::Manifest(format!("unknown mesh level '{}'", self.mesh_level)))?;
        let turbulence = Turbulence::by_name(&self.turbulence)
            .ok_or_else(|| RunnerError::Manifest(format!("unknown turbulence model '{}'", self.turbulence)))?;
        let f = self.flow;
        let positive = |x: f64| x.is_finite() && x > 0.0;
        if !(positive(f.rho) && positive(f.nu) && positive(f.speed)) || self.iterations < 20 {
            return Err(RunnerError::Manifest("flow must be positive and iterations at least 20".into()));
        }
        Ok((level, turbulence))
    }

    /// Case settings for one hull.
    pub fn settings(&self, hull: &TriMesh) -> Result<CaseSettings, RunnerError> {
        let (mesh, turbulence) = self.settings_for_mesh()?;
        let settings = CaseSettings::standard(self.flow, mesh, hull, self.iterations, turbulence);
        Ok(CaseSettings { pipeline: self.pipeline, ..settings })
    }

    /// Puts `jobs` at the front of the queue, in their order: first of all with
    /// [`Front::First`], behind the leading `design` jobs (the loop's designs, whose
    /// verification comes first) with [`Front::AfterDesigns`]. A job whose id is already
    /// queued moves up instead of repeating: the new job's fields win, and its angles are the
    /// queued job's (the manifest's where it had none of its own) followed by the new job's it
    /// lacks, so rows already run stay part of it. The one way `refine`, `acquire` and
    /// `cfd manifest --optima` reorder a manifest.
    pub fn queue_front(&mut self, jobs: Vec<ShapeJob>, at: Front) {
        let defaults = self.angles.clone();
        // The queued job's angles, then the new job's it lacks.
        let merge = |queued: Option<Vec<f64>>, job: &mut ShapeJob| {
            let mut angles = queued.unwrap_or_else(|| defaults.clone());
            for a in job.angles.take().unwrap_or_else(|| defaults.clone()) {
                if !angles.iter().any(|b| job_key("", a) == job_key("", *b)) {
                    angles.push(a);
                }
            }
            job.angles = Some(angles);
        };
        let mut front: Vec<ShapeJob> = Vec::with_capacity(jobs.len());
        for mut job in jobs {
            if let Some(earlier) = front.iter_mut().find(|j| j.id == job.id) {
                // Named twice in `jobs`: one job, where it came first.
                merge(earlier.angles.take(), &mut job);
                *earlier = job;
                continue;
            }
            if let Some(k) = self.shapes.iter().position(|j| j.id == job.id) {
                merge(self.shapes.remove(k).angles, &mut job);
            }
            front.push(job);
        }
        let at = match at {
            Front::First => 0,
            Front::AfterDesigns => self.shapes.iter().take_while(|j| j.source == "design").count(),
        };
        self.shapes.splice(at..at, front);
    }

    /// Every (shape, angle) job, in order.
    pub fn jobs(&self) -> impl Iterator<Item = (&ShapeJob, f64)> {
        self.shapes.iter().flat_map(move |s| s.angles.as_ref().unwrap_or(&self.angles).iter().map(move |&a| (s, a)))
    }
}

/// The key that makes a row unique.
pub fn job_key(shape_id: &str, aoa_deg: f64) -> (String, String) {
    (shape_id.to_string(), format!("{aoa_deg:.6}"))
}

/// An append-only CSV whose rows are whole lines.
pub struct CsvLog {
    path: PathBuf,
    file: Mutex<std::fs::File>,
    physics: BTreeSet<Physics>,
}

impl CsvLog {
    /// Opens (or creates with `header`) a CSV; a torn last line is cut off. Returns the log and
    /// the keys of the rows already in it.
    pub fn open(path: &Path, header: &[String]) -> Result<(CsvLog, HashSet<(String, String)>), RunnerError> {
        let mut keys = HashSet::new();
        let mut physics = BTreeSet::new();
        if path.exists() {
            let mut bytes = std::fs::read(path)?;
            if !bytes.is_empty() && !bytes.ends_with(b"\n") {
                let keep = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
                bytes.truncate(keep);
                // In place: rewriting the whole file would leave it empty if killed midway.
                std::fs::OpenOptions::new().write(true).open(path)?.set_len(keep as u64)?;
            }
            if !bytes.is_empty() {
                let mut reader = csv::Reader::from_reader(bytes.as_slice());
                let have: Vec<String> = reader.headers()?.iter().map(String::from).collect();
                if have != header {
                    return Err(RunnerError::Columns(path.to_path_buf()));
                }
                let (id, aoa) = (column(header, "shape_id"), column(header, "aoa_deg"));
                let physics_columns =
                    header.iter().position(|h| h == "mesh_level").zip(header.iter().position(|h| h == "turbulence"));
                for record in reader.records() {
                    let r = record?;
                    let a: f64 = r[aoa].parse().unwrap_or(f64::NAN);
                    keys.insert(job_key(&r[id], a));
                    if let Some((level, model)) = physics_columns {
                        physics.insert(Physics { mesh_level: r[level].to_string(), turbulence: r[model].to_string() });
                    }
                }
            }
        }
        let fresh = !path.exists() || std::fs::metadata(path)?.len() == 0;
        let file = std::fs::OpenOptions::new().create(true).append(true).open(path)?;
        let log = CsvLog { path: path.to_path_buf(), file: Mutex::new(file), physics };
        if fresh {
            log.append(header)?;
        }
        Ok((log, keys))
    }

    /// Appends one row as a single write.
    pub fn append(&self, fields: &[String]) -> Result<(), RunnerError> {
        let mut w = csv::Writer::from_writer(Vec::new());
        w.write_record(fields)?;
        let line = w.into_inner().map_err(|e| RunnerError::Io(e.into_error()))?;
        let mut f = self.file.lock().unwrap_or_else(|p| p.into_inner());
        f.write_all(&line)?;
        f.flush()?;
        Ok(())
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Refuses rows of `want` in a file that holds rows of another physics (a file without
    /// physics columns, `failures.csv`, holds any).
    pub fn check_physics(&self, want: &Physics) -> Result<(), RunnerError> {
        match self.physics.iter().find(|p| *p != want) {
            Some(have) => Err(RunnerError::Physics { path: self.path.clone(), have: have.clone(), want: want.clone() }),
            None => Ok(()),
        }
    }
}

fn column(header: &[String], name: &str) -> usize {
    header.iter().position(|h| h == name).expect("known column")
}

/// How to run a manifest.
pub struct RunOptions {
    /// Folder of `cfd.csv` and `failures.csv`.
    pub out: PathBuf,
    /// Folder of the case folders (`cases/<shape_id>`).
    pub work: PathBuf,
    /// Parallel workers, each running one single-core OpenFOAM case.
    pub workers: usize,
    /// Run only shapes `i, i + n, i + 2n, ...` of the manifest: `(i, n)` (one Slurm array task).
    pub slice: Option<(usize, usize)>,
    /// Stop after this many jobs have finished (None: run them all).
    pub max_jobs: Option<usize>,
    /// Where each solved angle is kept as a case of its own (`--keep`), by shape id.
    pub keep: Option<crate::keep::KeptCases>,
}

/// What a run did.
#[derive(Clone, Debug, Default, Serialize)]
pub struct RunSummary {
    /// Jobs already done when it started.
    pub skipped: usize,
    /// Rows written to `cfd.csv`.
    pub rows: usize,
    /// Rows written to `failures.csv`.
    pub failures: usize,
    /// Jobs still pending when it stopped.
    pub pending: usize,
    /// Wall time (s).
    pub seconds: f64,
}

/// Holds `out/.runner.lock` while a run lasts.
struct Lock(PathBuf);

impl Lock {
    fn take(out: &Path) -> Result<Lock, RunnerError> {
        let path = out.join(".runner.lock");
        for _ in 0..2 {
            // create_new: of two runners started at once, only one gets the lock.
            match std::fs::OpenOptions::new().write(true).create_new(true).open(&path) {
                Ok(mut f) => {
                    std::io::Write::write_all(&mut f, std::process::id().to_string().as_bytes())?;
                    return Ok(Lock(path));
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    let pid = std::fs::read_to_string(&path).unwrap_or_default().trim().to_string();
                    if is_runner(&pid) {
                        return Err(RunnerError::Locked(out.to_path_buf(), pid));
                    }
                    // Left by a killed run (its pid gone or now another program's).
                    std::fs::remove_file(&path)?;
                }
                Err(e) => return Err(e.into()),
            }
        }
        Err(RunnerError::Locked(out.to_path_buf(), "unknown".into()))
    }
}

/// Whether `pid` is a live process running this same program (a pid left in a stale lock may
/// have been reused by anything after a reboot).
fn is_runner(pid: &str) -> bool {
    let comm = |p: &str| std::fs::read_to_string(Path::new("/proc").join(p).join("comm")).ok();
    !pid.is_empty() && pid.chars().all(|c| c.is_ascii_digit()) && comm(pid).is_some() && comm(pid) == comm("self")
}

impl Drop for Lock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

/// The hull of a shape job, or why it is refused (before any meshing).
pub fn shape_hull(space: &ShapeSpace, job: &ShapeJob) -> Result<TriMesh, String> {
    if let Some(p) = &job.params {
        return space.deform(p).map_err(|e| format!("design refused: {e}"));
    }
    let path = job.stl.as_ref().ok_or("no params and no stl")?;
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let units = formats::detect_units(&bytes).map_err(|e| format!("STL refused: {e}"))?;
    formats::read_hull_stl(&bytes, units).map_err(|e| format!("STL refused: {e}"))
}

/// The row of one solved angle: the result with the settings and provenance it came from.
fn data_row(
    job: &ShapeJob,
    s: &CaseSettings,
    meshed: &run::Meshed,
    r: &AngleResult,
    mesh_s: f64,
    solve_s: f64,
) -> DataRow {
    DataRow {
        shape_id: job.id.clone(),
        source: job.source.clone(),
        layout_version: LAYOUT_VERSION,
        aoa_deg: r.aoa_deg,
        cd: r.cd,
        cl: r.cl,
        cm: r.cm,
        cd_std: r.cd_std,
        cl_std: r.cl_std,
        cm_std: r.cm_std,
        converged: r.converged,
        retried: r.retried,
        iterations: r.iterations,
        iterations_per_try: s.iterations,
        cells: meshed.cells,
        mesh_level: s.mesh.name.to_string(),
        turbulence: s.turbulence.name().to_string(),
        re: s.flow.reynolds(s.refs.length),
        speed: s.flow.speed,
        rho: s.flow.rho,
        nu: s.flow.nu,
        ref_area: s.refs.area,
        ref_length: s.refs.length,
        moment_centre: s.refs.moment_centre,
        residuals: RESIDUAL_FIELDS.map(|f| r.residuals.get(f).copied()),
        mesh_seconds: mesh_s,
        solve_seconds: solve_s,
        openfoam_version: meshed.openfoam.clone(),
        pipeline: s.pipeline,
        params: job.params.clone().unwrap_or_default(),
    }
}

/// Removes a finished case folder's bulk (mesh, fields), keeping its logs and `summary.json`.
fn clean_case(dir: &Path) -> std::io::Result<()> {
    for entry in std::fs::read_dir(dir)? {
        let path = entry?.path();
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
        if name.starts_with("log.") || name == "summary.json" {
            continue;
        }
        if path.is_dir() {
            std::fs::remove_dir_all(&path)?;
        } else {
            std::fs::remove_file(&path)?;
        }
    }
    Ok(())
}

/// Runs the manifest's pending jobs. `progress` gets one line per finished job (with rate and
/// ETA). Returns when every pending job is done, or after `max_jobs`.
pub fn run_manifest(
    manifest: &Manifest,
    opts: &RunOptions,
    progress: &(dyn Fn(&str) + Sync),
) -> Result<RunSummary, RunnerError> {
    manifest.check()?;
    std::fs::create_dir_all(&opts.out)?;
    std::fs::create_dir_all(opts.work.join("cases"))?;
    let _lock = Lock::take(&opts.out)?;
    crate::table::upgrade_rows(&opts.out.join("cfd.csv"))?;
    let (rows, mut done) = CsvLog::open(&opts.out.join("cfd.csv"), &row_header())?;
    rows.check_physics(&manifest.physics()?)?;
    let (failures, failed) = CsvLog::open(&opts.out.join("failures.csv"), &failure_header())?;
    done.extend(failed);

    let mut queue = VecDeque::new();
    let mut skipped = 0;
    for (i, shape) in manifest.shapes.iter().enumerate() {
        if let Some((k, n)) = opts.slice {
            if i % n.max(1) != k {
                continue;
            }
        }
        let angles = shape.angles.as_ref().unwrap_or(&manifest.angles);
        let pending: Vec<f64> = angles.iter().copied().filter(|&a| !done.contains(&job_key(&shape.id, a))).collect();
        skipped += angles.len() - pending.len();
        if !pending.is_empty() {
            queue.push_back((shape, pending));
        }
    }
    let total: usize = queue.iter().map(|(_, a)| a.len()).sum();
    let budget = opts.max_jobs.unwrap_or(usize::MAX);
    progress(&format!("{total} jobs pending ({skipped} done before), {} workers", opts.workers.max(1)));
    let queue = Mutex::new(queue);
    let finished = AtomicUsize::new(0);
    let (n_rows, n_failures) = (AtomicUsize::new(0), AtomicUsize::new(0));
    let start = Instant::now();
    let space = ShapeSpace::default();
    let first_error: Mutex<Option<RunnerError>> = Mutex::new(None);

    let report = |job: &ShapeJob, aoa: f64, what: &str| {
        let n = finished.fetch_add(1, Ordering::SeqCst) + 1;
        let elapsed = start.elapsed().as_secs_f64();
        let per_hour = n as f64 / elapsed * 3600.0;
        let eta = (total.min(budget).saturating_sub(n)) as f64 / n as f64 * elapsed;
        progress(&format!("[{n}/{total}] {} {aoa} deg: {what} | {per_hour:.0}/h, ETA {:.0} min", job.id, eta / 60.0));
    };
    // `openfoam`: the version that ran (empty where none did: a refused shape).
    let fail = |job: &ShapeJob, aoa: f64, stage: &str, reason: &str, openfoam: &str| -> Result<(), RunnerError> {
        let failure = FailureRow {
            shape_id: job.id.clone(),
            source: job.source.clone(),
            aoa_deg: aoa,
            stage: stage.to_string(),
            reason: reason.to_string(),
            mesh_level: manifest.mesh_level.clone(),
            openfoam_version: openfoam.to_string(),
        };
        failures.append(&failure.to_fields())?;
        n_failures.fetch_add(1, Ordering::SeqCst);
        report(job, aoa, &format!("FAILED ({stage}): {reason}"));
        Ok(())
    };

    let work_shape = |job: &ShapeJob, angles: &[f64]| -> Result<(), RunnerError> {
        let hull = match shape_hull(&space, job) {
            Ok(h) => h,
            Err(reason) => {
                for &a in angles {
                    fail(job, a, "refused", &reason, "")?;
                }
                return Ok(());
            }
        };
        let settings = manifest.settings(&hull)?;
        let dir = opts.work.join("cases").join(&job.id);
        if dir.exists() {
            // Left by a killed run: start the shape over.
            std::fs::remove_dir_all(&dir)?;
        }
        let t0 = Instant::now();
        let meshed = match run::mesh_case(&dir, &hull, &settings, angles[0]) {
            Ok(m) => {
                run::Meshed { options: crate::HullOptions::keeping(opts.keep.as_ref().map(|k| k.hull(&job.id))), ..m }
            }
            // The machine, not the shape: stop, so the jobs stay pending.
            Err(e) if e.is_machine() => return Err(RunnerError::Machine(e.to_string())),
            Err(e) => {
                let openfoam = run::meshed_by(&dir).unwrap_or_default();
                for &a in angles {
                    fail(job, a, "mesh", &e.to_string(), &openfoam)?;
                }
                return Ok(());
            }
        };
        let mesh_s = t0.elapsed().as_secs_f64();
        let mut summary = Vec::new();
        for &a in angles {
            if finished.load(Ordering::SeqCst) >= budget {
                break;
            }
            let t1 = Instant::now();
            match run::solve_angle(&meshed, &settings, a) {
                Ok(r) => {
                    let solve_s = t1.elapsed().as_secs_f64();
                    rows.append(
                        &data_row(job, &settings, &meshed, &r, mesh_s / angles.len() as f64, solve_s).to_fields(),
                    )?;
                    n_rows.fetch_add(1, Ordering::SeqCst);
                    report(job, a, &format!("cd {:.4} cl {:.4} in {solve_s:.0} s", r.cd, r.cl));
                    summary.push(serde_json::to_value(&r).unwrap_or_default());
                }
                Err(e) if e.is_machine() => return Err(RunnerError::Machine(e.to_string())),
                Err(e) => fail(job, a, "solve", &e.to_string(), &meshed.openfoam)?,
            }
        }
        let summary =
            serde_json::json!({"shape_id": job.id, "cells": meshed.cells, "mesh_seconds": mesh_s, "angles": summary});
        std::fs::write(dir.join("summary.json"), serde_json::to_string_pretty(&summary).unwrap_or_default())?;
        clean_case(&dir)?;
        Ok(())
    };

    std::thread::scope(|scope| {
        for _ in 0..opts.workers.max(1) {
            scope.spawn(|| loop {
                if finished.load(Ordering::SeqCst) >= budget || first_error.lock().unwrap().is_some() {
                    break;
                }
                let Some((job, angles)) = queue.lock().unwrap().pop_front() else { break };
                if let Err(e) = work_shape(job, &angles) {
                    first_error.lock().unwrap().get_or_insert(e);
                }
            });
        }
    });
    if let Some(e) = first_error.into_inner().unwrap() {
        return Err(e);
    }
    let (r, f) = (n_rows.into_inner(), n_failures.into_inner());
    Ok(RunSummary { skipped, rows: r, failures: f, pending: total - r - f, seconds: start.elapsed().as_secs_f64() })
}

/// Merges the rows of other runs' output folders (Slurm array tasks) into `into`: every
/// (shape, angle) once, rows already in `into` kept. Returns (rows, failures) added.
pub fn merge(into: &Path, from: &[PathBuf]) -> Result<(usize, usize), RunnerError> {
    // A folder with nothing to merge is a mistyped path, not an empty task.
    if let Some(dir) = from.iter().find(|d| !d.join("cfd.csv").exists() && !d.join("failures.csv").exists()) {
        return Err(RunnerError::NothingToMerge(dir.clone()));
    }
    std::fs::create_dir_all(into)?;
    let mut added = [0usize; 2];
    crate::table::upgrade_rows(&into.join("cfd.csv"))?;
    for dir in from {
        crate::table::upgrade_rows(&dir.join("cfd.csv"))?;
    }
    for (k, (name, header)) in [("cfd.csv", row_header()), ("failures.csv", failure_header())].into_iter().enumerate() {
        let (log, mut have) = CsvLog::open(&into.join(name), &header)?;
        let mut physics = log.physics.first().cloned();
        for dir in from {
            let path = dir.join(name);
            if !path.exists() {
                continue;
            }
            // Opening cuts a torn last line and checks the columns; every folder must hold the
            // physics of the first rows met.
            let source = CsvLog::open(&path, &header)?.0;
            if physics.is_none() {
                physics = source.physics.first().cloned();
            }
            if let Some(want) = &physics {
                source.check_physics(want)?;
            }
            let mut reader = csv::Reader::from_path(&path)?;
            let (id, aoa) = (column(&header, "shape_id"), column(&header, "aoa_deg"));
            for record in reader.records() {
                let r = record?;
                let key = job_key(&r[id], r[aoa].parse().unwrap_or(f64::NAN));
                if have.insert(key) {
                    log.append(&r.iter().map(String::from).collect::<Vec<_>>())?;
                    added[k] += 1;
                }
            }
        }
    }
    Ok((added[0], added[1]))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(id: &str, aoa: f64) -> Vec<String> {
        let mut r = vec![String::new(); row_header().len()];
        r[0] = id.to_string();
        r[3] = aoa.to_string();
        r
    }

    #[test]
    fn a_torn_last_line_is_cut_and_finished_rows_are_kept() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("cfd.csv");
        {
            let (log, keys) = CsvLog::open(&path, &row_header()).unwrap();
            assert!(keys.is_empty());
            log.append(&row("a", 0.0)).unwrap();
            log.append(&row("a", 10.0)).unwrap();
        }
        // A kill in the middle of a write leaves part of a line.
        let mut f = std::fs::OpenOptions::new().append(true).open(&path).unwrap();
        f.write_all(b"b,sample,1,5,0.0").unwrap();
        drop(f);
        let (log, keys) = CsvLog::open(&path, &row_header()).unwrap();
        assert_eq!(keys.len(), 2);
        assert!(keys.contains(&job_key("a", 10.0)));
        log.append(&row("b", 5.0)).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(text.lines().count(), 4, "{text}");
        assert!(text.lines().all(|l| l.split(',').count() == row_header().len()));
    }

    #[test]
    fn queue_front_moves_queued_jobs_up_with_their_angles_and_keeps_designs_first() {
        let job = |id: &str, source: &str, angles: Option<Vec<f64>>| ShapeJob {
            id: id.into(),
            source: source.into(),
            params: Some(vec![0.0]),
            stl: None,
            angles,
        };
        let mut m = Manifest {
            layout_version: LAYOUT_VERSION,
            mesh_level: "fine".into(),
            iterations: 300,
            turbulence: default_turbulence(),
            flow: Flow::default(),
            pipeline: Pipeline::Two,
            angles: vec![0.0, 10.0],
            shapes: vec![
                job("round-1-9", "design", Some(vec![9.0])),
                job("base-a", "base", None),
                job("morph-b", "morph", Some(vec![5.0])),
            ],
        };
        // A pick already queued farther back, and a new one, behind the waiting design.
        m.queue_front(
            vec![job("morph-b", "morph", Some(vec![2.0, 5.0])), job("sample-c", "sample", Some(vec![7.0]))],
            Front::AfterDesigns,
        );
        let order: Vec<&str> = m.shapes.iter().map(|j| j.id.as_str()).collect();
        assert_eq!(order, ["round-1-9", "morph-b", "sample-c", "base-a"]);
        assert_eq!(m.shapes[1].angles, Some(vec![5.0, 2.0]), "the queued job's angles first, no repeat");
        // A design first of all; a queued job with the manifest's angles keeps them and gains
        // the new ones.
        let base = |a: f64| job("base-a", "base", Some(vec![a]));
        m.queue_front(vec![job("round-2-4", "design", Some(vec![4.0])), base(4.0), base(4.0)], Front::First);
        let order: Vec<&str> = m.shapes.iter().map(|j| j.id.as_str()).collect();
        assert_eq!(order, ["round-2-4", "base-a", "round-1-9", "morph-b", "sample-c"]);
        assert_eq!(m.shapes[1].angles, Some(vec![0.0, 10.0, 4.0]));
        m.check().unwrap();
    }

    #[test]
    fn a_live_runner_holds_the_lock_and_a_stale_one_does_not() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(".runner.lock");
        // A pid that is live but another program's (init), as after a reboot: stale.
        std::fs::write(&path, "1").unwrap();
        let lock = Lock::take(dir.path()).unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), std::process::id().to_string());
        assert!(matches!(Lock::take(dir.path()), Err(RunnerError::Locked(..))), "a second runner got the lock");
        drop(lock);
        assert!(!path.exists());
        std::fs::write(&path, "not a pid").unwrap();
        assert!(Lock::take(dir.path()).is_ok());
    }

    fn row_of(id: &str, aoa: f64, level: &str, model: &str) -> Vec<String> {
        let mut r = row(id, aoa);
        r[column(&row_header(), "mesh_level")] = level.to_string();
        r[column(&row_header(), "turbulence")] = model.to_string();
        r
    }

    #[test]
    fn a_data_set_of_one_physics_refuses_another_and_so_does_merge() {
        let dir = tempfile::tempdir().unwrap();
        let (sst, laminar) = (dir.path().join("sst"), dir.path().join("laminar"));
        for (d, level, model) in [(&sst, "fine", "kOmegaSST"), (&laminar, "wall", "laminar")] {
            std::fs::create_dir_all(d).unwrap();
            let (log, _) = CsvLog::open(&d.join("cfd.csv"), &row_header()).unwrap();
            log.append(&row_of("s1", 0.0, level, model)).unwrap();
        }
        let (log, _) = CsvLog::open(&sst.join("cfd.csv"), &row_header()).unwrap();
        let fine_sst = Physics { mesh_level: "fine".into(), turbulence: "kOmegaSST".into() };
        let wall_laminar = Physics { mesh_level: "wall".into(), turbulence: "laminar".into() };
        assert!(log.check_physics(&fine_sst).is_ok());
        let refused = log.check_physics(&wall_laminar).unwrap_err();
        assert!(refused.to_string().contains("kOmegaSST at the fine level"), "{refused}");
        assert!(matches!(merge(&sst, std::slice::from_ref(&laminar)), Err(RunnerError::Physics { .. })));
        let into = dir.path().join("into");
        assert!(matches!(merge(&into, &[sst.clone(), laminar]), Err(RunnerError::Physics { .. })));
        // A manifest names its rows' physics the way the rows do.
        let m = Manifest::from_json(
            r#"{"layout_version":1,"mesh_level":"wall","turbulence":"laminar","iterations":300,"angles":[0],
            "shapes":[{"id":"a","source":"base","stl":"a.stl"}]}"#,
        )
        .unwrap();
        assert_eq!(m.physics().unwrap(), wall_laminar);
    }

    #[test]
    fn a_csv_with_other_columns_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("cfd.csv");
        std::fs::write(&path, "shape_id,aoa_deg\na,0\n").unwrap();
        assert!(matches!(CsvLog::open(&path, &row_header()), Err(RunnerError::Columns(_))));
    }

    #[test]
    fn merge_takes_every_job_once() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b, into) = (dir.path().join("a"), dir.path().join("b"), dir.path().join("into"));
        for (d, rows) in [(&a, vec![("s1", 0.0), ("s1", 5.0)]), (&b, vec![("s1", 5.0), ("s2", 0.0)])] {
            std::fs::create_dir_all(d).unwrap();
            let (log, _) = CsvLog::open(&d.join("cfd.csv"), &row_header()).unwrap();
            for (id, aoa) in rows {
                log.append(&row(id, aoa)).unwrap();
            }
        }
        assert_eq!(merge(&into, &[a.clone(), b.clone()]).unwrap(), (3, 0));
        assert_eq!(merge(&into, &[a.clone(), b]).unwrap(), (0, 0), "a second merge adds nothing");
        let missing = dir.path().join("no-such-task");
        assert!(
            matches!(merge(&into, &[a, missing]), Err(RunnerError::NothingToMerge(_))),
            "a missing folder was skipped"
        );
        let (_, keys) = CsvLog::open(&into.join("cfd.csv"), &row_header()).unwrap();
        assert_eq!(keys.len(), 3);
    }

    #[test]
    fn manifests_with_bad_ids_settings_or_angles_are_refused() {
        let good = r#"{"layout_version":1,"mesh_level":"coarse","iterations":30,"angles":[0,5],
            "shapes":[{"id":"a","source":"base","stl":"a.stl"}]}"#;
        assert!(Manifest::from_json(good).is_ok());
        for (from, to) in [
            (r#""id":"a""#, r#""id":"../x""#),
            (r#""coarse""#, r#""huge""#),
            (r#"[0,5]"#, r#"[0,95]"#),
            (r#""layout_version":1"#, r#""layout_version":7"#),
            (r#","stl":"a.stl""#, ""),
            (r#"[0,5]"#, r#"[5,0,5]"#),
            (r#""stl":"a.stl""#, r#""stl":"a.stl","angles":[2,2.0]"#),
        ] {
            let bad = good.replace(from, to);
            assert!(Manifest::from_json(&bad).is_err(), "accepted {bad}");
        }
        let twice = good.replace(r#"}]}"#, r#"},{"id":"a","source":"base","stl":"b.stl"}]}"#);
        assert!(Manifest::from_json(&twice).is_err());
    }
}
