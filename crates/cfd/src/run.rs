//! Running a hull through OpenFOAM: mesh once, then simpleFoam per angle. A diverged angle is
//! retried once with stronger under-relaxation, then reported as failed with its reason.

use std::path::{Path, PathBuf};
use std::process::Command;

use glidewright_hull::TriMesh;
use serde::{Deserialize, Serialize};

use crate::case::{self, CaseSettings, Pipeline};
use crate::coeffs;
use crate::keep;
use crate::{AngleResult, Flow, References, YPlus};

/// The OpenFOAM release the case dictionaries are written for (OpenFOAM.com, ESI); later
/// ESI releases read them too, the OpenFOAM.org line does not.
pub const OPENFOAM_RELEASE: u32 = 1912;

/// The OpenFOAM a tool's log says ran it, from its header's `Build` line: Debian's
/// `Build  : OPENFOAM=1912 patch=200626` gives `v1912 (patch 200626)`; a build line of another
/// form is given as it stands.
pub fn version_from_log(log: &str) -> Option<String> {
    let build = log.lines().take(60).find_map(|l| l.strip_prefix("Build"))?.trim_start().strip_prefix(':')?.trim();
    let field = |key: &str| build.split_whitespace().find_map(|w| w.strip_prefix(key));
    Some(match (field("OPENFOAM="), field("patch=")) {
        (Some(v), Some(p)) => format!("v{v} (patch {p})"),
        (Some(v), None) => format!("v{v}"),
        _ => build.to_string(),
    })
}

/// The OpenFOAM that meshed the case in `dir`, from its `log.blockMesh` (the first tool a case
/// runs), if that log names one.
pub fn meshed_by(dir: &Path) -> Option<String> {
    version_from_log(&std::fs::read_to_string(dir.join("log.blockMesh")).ok()?)
}

/// Whether a [`version_from_log`] names an ESI release the cases are written for.
fn compatible(version: &str) -> bool {
    version.strip_prefix('v').and_then(|v| v.get(..4)?.parse::<u32>().ok()).is_some_and(|r| r >= OPENFOAM_RELEASE)
}

/// Why a case produced no coefficients.
#[derive(Debug, thiserror::Error)]
pub enum CfdError {
    /// A tool could not be started (OpenFOAM missing?).
    #[error("cannot run {tool}: {source} (is OpenFOAM installed? scripts/setup installs it)")]
    Spawn {
        /// The tool.
        tool: String,
        /// Why.
        source: std::io::Error,
    },
    /// A tool exited with an error; the tail of its log says why.
    #[error("{tool} failed (exit {code:?}, signal {signal:?}); see {log}: {tail}")]
    Tool {
        /// The tool.
        tool: String,
        /// Exit code.
        code: Option<i32>,
        /// The signal that ended it, if one did.
        signal: Option<i32>,
        /// Its log file.
        log: String,
        /// The log's last lines.
        tail: String,
    },
    /// The solution blew up or never settled, even on the robust retry.
    #[error("angle {aoa_deg} deg diverged: {reason}")]
    Diverged {
        /// The angle.
        aoa_deg: f64,
        /// What was seen.
        reason: String,
    },
    /// Writing or reading case files failed.
    #[error("case files: {0}")]
    Io(#[from] std::io::Error),
    /// The OpenFOAM on the PATH is not one the cases are written for.
    #[error(
        "OpenFOAM '{0}' cannot run these cases: they are written for OpenFOAM.com (ESI) v{OPENFOAM_RELEASE} or later \
         (scripts/setup installs Debian's v1912)"
    )]
    Incompatible(String),
    /// The folder asked to keep cases in holds something already.
    #[error("--keep {0}: the folder exists and is not empty (name a new or empty one)")]
    KeepNotEmpty(String),
}

impl CfdError {
    /// Whether the machine, not the case, failed: a tool missing, file I/O, or a tool killed
    /// from outside (the out-of-memory killer's SIGKILL, a SIGTERM, a hang-up). A runner stops
    /// on these and leaves the job pending rather than record the shape as failed.
    pub fn is_machine(&self) -> bool {
        const SIGHUP: i32 = 1;
        const SIGINT: i32 = 2;
        const SIGKILL: i32 = 9;
        const SIGTERM: i32 = 15;
        match self {
            CfdError::Spawn { .. } | CfdError::Io(_) | CfdError::Incompatible(_) => true,
            CfdError::Tool { signal: Some(s), .. } => [SIGHUP, SIGINT, SIGKILL, SIGTERM].contains(s),
            CfdError::Tool { .. } | CfdError::Diverged { .. } | CfdError::KeepNotEmpty(_) => false,
        }
    }
}

fn foam_command(dir: &Path, tool: &str) -> Command {
    let mut c = Command::new(tool);
    c.current_dir(dir).env("OMPI_ALLOW_RUN_AS_ROOT", "1").env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1");
    // Debian's OpenFOAM finds its etc/ by this; a loaded environment (a cluster's module,
    // OpenFOAM's own bashrc) has set it for its own build.
    if std::env::var_os("WM_PROJECT_DIR").is_none() {
        c.env("WM_PROJECT_DIR", "/usr/share/openfoam");
    }
    c
}

fn check_exit(tool: &str, status: std::process::ExitStatus, log_path: &Path) -> Result<(), CfdError> {
    if status.success() {
        return Ok(());
    }
    let text = std::fs::read_to_string(log_path).unwrap_or_default();
    let tail: Vec<&str> = text.lines().rev().filter(|l| !l.trim().is_empty()).take(6).collect();
    Err(CfdError::Tool {
        tool: tool.to_string(),
        code: status.code(),
        signal: std::os::unix::process::ExitStatusExt::signal(&status),
        log: log_path.display().to_string(),
        tail: tail.into_iter().rev().collect::<Vec<_>>().join(" | "),
    })
}

/// Runs an OpenFOAM tool in `dir`, its output into `log.<tool><suffix>`.
pub fn foam(dir: &Path, tool: &str, args: &[&str], suffix: &str) -> Result<(), CfdError> {
    let log_path = dir.join(format!("log.{tool}{suffix}"));
    let log = std::fs::File::create(&log_path)?;
    let status = foam_command(dir, tool)
        .args(args)
        .stdout(log.try_clone()?)
        .stderr(log)
        .status()
        .map_err(|source| CfdError::Spawn { tool: tool.to_string(), source })?;
    check_exit(tool, status, &log_path)
}

/// Cell count from checkMesh's log.
fn cell_count(dir: &Path) -> Option<usize> {
    let text = std::fs::read_to_string(dir.join("log.checkMesh")).ok()?;
    text.lines().find_map(|l| l.trim().strip_prefix("cells:").map(|v| v.trim().parse().ok()))?
}

/// The meshed case and what it cost.
pub struct Meshed {
    /// Case folder.
    pub dir: PathBuf,
    /// Cells in the final mesh.
    pub cells: usize,
    /// The prism layers grown on the hull (wall-resolved levels only).
    pub layers: Option<LayerCoverage>,
    /// Where each solved angle is kept as a case of its own ([`keep`]), and who watches the
    /// run's progress; neither by default.
    pub options: crate::HullOptions,
    /// The OpenFOAM that meshed it, from blockMesh's log ([`version_from_log`]).
    pub openfoam: String,
}

/// How much of the asked prism layer snappyHexMesh could grow on the hull.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LayerCoverage {
    /// Layers asked for.
    pub asked: u32,
    /// Mean layers grown over the hull's faces.
    pub mean_layers: f64,
    /// Overall thickness grown, per cent of the asked thickness.
    pub thickness_percent: f64,
}

/// The hull's row of snappyHexMesh's final layer table
/// (`patch faces layers overall-thickness[m] [%]`).
pub fn parse_layer_table(log: &str, asked: u32) -> Option<LayerCoverage> {
    let at = log.rfind("overall thickness")?;
    log[at..].lines().find_map(|line| {
        let v: Vec<&str> = line.split_whitespace().collect();
        if v.len() != 5 || v[0] != "hull" {
            return None;
        }
        Some(LayerCoverage { asked, mean_layers: v[2].parse().ok()?, thickness_percent: v[4].parse().ok()? })
    })
}

/// Writes the case and meshes it.
pub fn mesh_case(dir: &Path, hull: &TriMesh, s: &CaseSettings, first_aoa: f64) -> Result<Meshed, CfdError> {
    case::write_case(dir, hull, s, first_aoa)?;
    // The empty file ParaView's OpenFOAM reader opens a case by.
    std::fs::write(dir.join("case.foam"), "")?;
    foam(dir, "blockMesh", &[], "")?;
    // Checked on the first tool's log, before the meshing and solving that take the time.
    let openfoam = meshed_by(dir).unwrap_or_else(|| "unknown (no Build line in log.blockMesh)".into());
    if !compatible(&openfoam) {
        return Err(CfdError::Incompatible(openfoam));
    }
    foam(dir, "snappyHexMesh", &["-overwrite"], "")?;
    if s.pipeline.renumbers() {
        // snappyHexMesh leaves the cells in the order its refinement made them: a matrix
        // bandwidth of about the cell count, which the solver's sweeps pay for.
        foam(dir, "renumberMesh", &["-overwrite"], "")?;
    }
    // checkMesh fails on quality warnings it can live with; only the cell count matters here.
    let _ = foam(dir, "checkMesh", &["-constant"], "");
    let layers = match s.mesh.wall_layers {
        true => {
            let log = std::fs::read_to_string(dir.join("log.snappyHexMesh")).unwrap_or_default();
            parse_layer_table(&log, case::WallLayers::for_case(s).count)
        }
        false => None,
    };
    Ok(Meshed {
        dir: dir.to_path_buf(),
        cells: cell_count(dir).unwrap_or(0),
        layers,
        options: crate::HullOptions::default(),
        openfoam,
    })
}

fn clear_solution(dir: &Path) -> std::io::Result<()> {
    for entry in std::fs::read_dir(dir)? {
        let path = entry?.path();
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
        let is_time = name.parse::<f64>().map(|t| t > 0.0).unwrap_or(false);
        if is_time || name == "postProcessing" {
            std::fs::remove_dir_all(&path)?;
        }
    }
    Ok(())
}

/// Solves one angle on a meshed case: simpleFoam runs until the coefficients settle (see
/// [`coeffs::Settling`]) or the settings' iteration limit.
fn solve_once(m: &Meshed, s: &CaseSettings, aoa_deg: f64, suffix: &str) -> Result<AngleResult, CfdError> {
    let warm = m.dir.join("warm-start");
    if warm.exists() {
        std::fs::remove_dir_all(&warm)?;
    }
    let previous = if s.warm_start { latest_solution(&m.dir) } else { None };
    if let Some(time) = &previous {
        std::fs::rename(time, &warm)?;
    }
    clear_solution(&m.dir)?;
    case::write_fields(&m.dir, s, aoa_deg)?;
    std::fs::write(m.dir.join("system/controlDict"), case::control_dict(s, aoa_deg))?;
    // Rewritten per solve so a retry's relaxation takes effect.
    std::fs::write(m.dir.join("system/fvSolution"), case::fv_solution(s))?;
    if previous.is_some() {
        start_from(&m.dir, &warm, s, aoa_deg, suffix)?;
    }
    // The model's minimum keeps a uniform start from stopping before the freestream has
    // crossed the hull; a warm start begins from a developed field, so the window is enough.
    let settling = match previous {
        Some(_) => coeffs::Settling { min_iterations: s.turbulence.settling().window, ..s.turbulence.settling() },
        None => s.turbulence.settling(),
    };
    let coefficients = m.dir.join("postProcessing/forceCoeffs1/0/coefficient.dat");
    let read_rows = || {
        std::fs::read_to_string(&coefficients)
            .ok()
            .and_then(|t| coeffs::parse_coefficients(&t).ok())
            .unwrap_or_default()
    };
    let stop = (m.dir.join("system/controlDict"), case::stop_dict(s, aoa_deg));
    m.options.stage(crate::Stage::Solving { aoa_deg, retry: suffix.ends_with(RETRY_SUFFIX) });
    let settled = || {
        let rows = read_rows();
        if let (Some(progress), Some(last)) = (&m.options.progress, rows.last()) {
            progress.iteration(last.time as usize, last.cd, last.cl);
        }
        settling.settled_at(&rows).is_some()
    };
    let solved = foam_until(&m.dir, "simpleFoam", suffix, settled, stop);
    // The case's own controlDict again, not the stop's: the folder reruns as it ran (an error
    // here must not hide the solver's own).
    let restored = std::fs::write(m.dir.join("system/controlDict"), case::control_dict(s, aoa_deg));
    let log = std::fs::read_to_string(m.dir.join(format!("log.simpleFoam{suffix}"))).unwrap_or_default();
    if let Err(e) = solved {
        return Err(match crash_reason(&log) {
            Some(reason) => CfdError::Diverged { aoa_deg, reason },
            None if e.is_machine() => e,
            None => CfdError::Diverged { aoa_deg, reason: format!("simpleFoam stopped: {e}") },
        });
    }
    restored?;
    let text = std::fs::read_to_string(&coefficients)?;
    let rows = coeffs::parse_coefficients(&text).map_err(|reason| CfdError::Diverged { aoa_deg, reason })?;
    // The result is fixed by the first settled iteration, however many more ran before the
    // solver was stopped: a rerun gives the same numbers.
    let result = match settling.settled_at(&rows) {
        Some(n) => summarise(&rows[n - settling.window..n], n, true, coeffs::final_residuals(&log), aoa_deg),
        None => summarise(&rows[rows.len() / 2..], rows.len(), false, coeffs::final_residuals(&log), aoa_deg),
    }?;
    Ok(AngleResult {
        y_plus: read_y_plus(&m.dir),
        transition: read_transition(&m.dir),
        warm_start: previous.is_some(),
        ..result
    })
}

/// The latest time folder a solve left (its settled fields), if any.
fn latest_solution(dir: &Path) -> Option<PathBuf> {
    std::fs::read_dir(dir)
        .ok()?
        .flatten()
        .filter_map(|e| Some((e.file_name().to_str()?.parse::<f64>().ok().filter(|t| *t > 0.0)?, e.path())))
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, path)| path)
}

/// Makes `0/` the fields of the solution in `from` (each field the fresh `0/` has), with the
/// far field's freestream turned to `aoa_deg`; pressure and turbulence on the far field do not
/// depend on the angle. `from` is removed after.
fn start_from(dir: &Path, from: &Path, s: &CaseSettings, aoa_deg: f64, suffix: &str) -> Result<(), CfdError> {
    for entry in std::fs::read_dir(dir.join("0"))? {
        let name = entry?.file_name();
        let solved = from.join(&name);
        if solved.is_file() {
            std::fs::copy(&solved, dir.join("0").join(&name))?;
        }
    }
    std::fs::write(dir.join("system/changeDictionaryDict"), case::warm_start_dict(s, aoa_deg))?;
    foam(dir, "changeDictionary", &[], suffix)?;
    std::fs::remove_dir_all(from)?;
    Ok(())
}

/// The latest file `name` under a function object's `postProcessing/OBJECT/<time>/` folders.
fn latest_output(dir: &Path, object: &str, name: &str) -> Option<String> {
    let root = dir.join("postProcessing").join(object);
    let mut files: Vec<(f64, PathBuf)> = std::fs::read_dir(&root)
        .ok()?
        .flatten()
        .filter_map(|e| Some((e.file_name().to_str()?.parse::<f64>().ok()?, e.path().join(name))))
        .filter(|(_, p)| p.exists())
        .collect();
    files.sort_by(|a, b| a.0.total_cmp(&b.0));
    std::fs::read_to_string(&files.last()?.1).ok()
}

/// The transition line from the intermittency on the hull, where the solve wrote it.
fn read_transition(dir: &Path) -> Option<crate::TransitionLine> {
    coeffs::transition_line(&coeffs::parse_raw_scalars(&latest_output(dir, "surfaces1", "gammaInt_hull.raw")?))
}

/// The hull's y+ from the last write of the `yPlus` function object, if it wrote one.
fn read_y_plus(dir: &Path) -> Option<YPlus> {
    let y = coeffs::parse_y_plus(&latest_output(dir, "yPlus1", "yPlus.dat")?, "hull")?;
    let faces =
        latest_output(dir, "surfaces1", "yPlus_hull.raw").map(|t| coeffs::parse_raw_scalars(&t)).unwrap_or_default();
    let under_one =
        (!faces.is_empty()).then(|| faces.iter().filter(|(_, v)| *v <= 1.0).count() as f64 / faces.len() as f64);
    Some(YPlus { under_one, ..y })
}

/// Runs `tool` like [`foam`], polling `done` twice a second. Once it returns true the tool is
/// stopped the OpenFOAM way: `stop.1` is written to the file `stop.0` (a controlDict saying
/// `stopAt writeNow`), so it writes its fields and exits; one that has not exited a minute
/// later is killed.
fn foam_until(
    dir: &Path,
    tool: &str,
    suffix: &str,
    mut done: impl FnMut() -> bool,
    stop: (PathBuf, String),
) -> Result<(), CfdError> {
    let log_path = dir.join(format!("log.{tool}{suffix}"));
    let log = std::fs::File::create(&log_path)?;
    let mut child = foam_command(dir, tool)
        .stdout(log.try_clone()?)
        .stderr(log)
        .spawn()
        .map_err(|source| CfdError::Spawn { tool: tool.to_string(), source })?;
    loop {
        if let Some(status) = child.try_wait()? {
            return check_exit(tool, status, &log_path);
        }
        if done() {
            std::fs::write(&stop.0, &stop.1)?;
            let asked = std::time::Instant::now();
            while asked.elapsed() < std::time::Duration::from_secs(60) {
                if let Some(status) = child.try_wait()? {
                    return check_exit(tool, status, &log_path);
                }
                std::thread::sleep(std::time::Duration::from_millis(200));
            }
            child.kill()?;
            child.wait()?;
            return Ok(());
        }
        std::thread::sleep(std::time::Duration::from_millis(500));
    }
}

/// A readable reason for a solver crash: the iteration it reached and the signal.
fn crash_reason(log: &str) -> Option<String> {
    let at = match log.lines().filter_map(|l| l.strip_prefix("Time = ")).next_back() {
        Some(n) => format!("in iteration {}", n.trim()),
        None => "before the first iteration".to_string(),
    };
    // Every log's header announces the trap ("trapFpe: Floating point exception trapping
    // enabled"): only the lines after it can tell of one.
    let body = || log.lines().filter(|l| !l.starts_with("trapFpe") && !l.trim_start().starts_with("sigFpe :"));
    let what = if body().any(|l| l.contains("sigFpe") || l.contains("Floating point exception")) {
        "floating-point exception (the solution blew up)"
    } else if body().any(|l| l.contains("FOAM FATAL")) {
        "FOAM FATAL ERROR"
    } else {
        return None;
    };
    Some(format!("simpleFoam stopped {at}: {what}"))
}

/// Averages `window` (the settled window, or the second half of an unsettled run); flags
/// blow-ups. `iterations` is how many counted, `settled` whether the run settled.
pub fn summarise(
    window: &[coeffs::Row],
    iterations: usize,
    settled: bool,
    residuals: std::collections::BTreeMap<String, f64>,
    aoa_deg: f64,
) -> Result<AngleResult, CfdError> {
    let diverged = |reason: String| CfdError::Diverged { aoa_deg, reason };
    if window.len() < 5 {
        return Err(diverged(format!("only {iterations} iterations written")));
    }
    if let Some(r) = window.iter().find(|r| !(r.cd.is_finite() && r.cl.is_finite() && r.cm.is_finite())) {
        return Err(diverged(format!("non-finite coefficients at iteration {}", r.time)));
    }
    let (cd, cd_std) = coeffs::mean_std(window.iter().map(|r| r.cd));
    let (cl, cl_std) = coeffs::mean_std(window.iter().map(|r| r.cl));
    let (cm, cm_std) = coeffs::mean_std(window.iter().map(|r| r.cm));
    if !(cd > 0.0 && cd < 100.0 && cl.abs() < 100.0 && cm.abs() < 100.0) {
        return Err(diverged(format!("absurd coefficients cd {cd:.3e} cl {cl:.3e} cm {cm:.3e}")));
    }
    let converged = settled && residuals.values().all(|r| r.is_finite() && *r < 1.0);
    Ok(AngleResult {
        aoa_deg,
        cd,
        cl,
        cm,
        cd_std,
        cl_std,
        cm_std,
        iterations,
        converged,
        retried: false,
        warm_start: false,
        residuals,
        y_plus: None,
        transition: None,
    })
}

/// One hull meshed once and solved at every angle, with the settings that made it: what
/// `cfd run` prints, the mesh study keeps and `verify` holds against the surrogate.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HullRun {
    /// Fluid and speed.
    pub flow: Flow,
    /// Reynolds number on the reference length.
    pub re: f64,
    /// Reference area, length and moment centre of the coefficients.
    pub references: References,
    /// Mesh level's name.
    pub mesh_level: String,
    /// Cells in the mesh.
    pub cells: usize,
    /// The prism layers grown on the hull (wall-resolved levels only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub layers: Option<LayerCoverage>,
    /// simpleFoam iterations per angle at most.
    pub iterations: usize,
    /// Physics model's OpenFOAM name.
    pub turbulence: String,
    /// Freestream turbulence intensity (fraction; absent in records from before it was kept).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub inlet_tu: Option<f64>,
    /// The OpenFOAM that ran.
    pub openfoam_version: String,
    /// Half the domain with a symmetry plane (absent in records from before the option).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub half_domain: Option<bool>,
    /// The pipeline's version (1 in records from before the versions).
    #[serde(default = "Pipeline::first")]
    pub pipeline: Pipeline,
    /// Wall time of writing and meshing the case (s).
    pub mesh_seconds: f64,
    /// Wall time of the whole run (s).
    pub seconds: f64,
    /// Every angle, in the order asked.
    pub angles: Vec<AngleOutcome>,
}

/// One angle of a [`HullRun`]: its coefficients, or why the solver gave none.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum AngleOutcome {
    /// The solver's coefficients (settled or not: see [`AngleResult::converged`]).
    Solved(AngleResult),
    /// No coefficients: the case diverged twice or a tool failed.
    Failed {
        /// Angle of attack (deg).
        aoa_deg: f64,
        /// Why.
        failed: String,
    },
}

impl AngleOutcome {
    /// The coefficients, if the solver gave any.
    pub fn solved(&self) -> Option<&AngleResult> {
        match self {
            AngleOutcome::Solved(r) => Some(r),
            AngleOutcome::Failed { .. } => None,
        }
    }

    /// Angle of attack (deg).
    pub fn aoa_deg(&self) -> f64 {
        match self {
            AngleOutcome::Solved(r) => r.aoa_deg,
            AngleOutcome::Failed { aoa_deg, .. } => *aoa_deg,
        }
    }
}

/// Meshes `hull` once in `dir` and solves every angle. A failed mesh is an error; a failed angle
/// is an [`AngleOutcome::Failed`] and the others still run.
/// With `options.keep`, each solved angle is also kept there as a case of its own ([`keep`]);
/// `options.progress` hears of each stage and iteration.
pub fn run_hull(
    hull: &TriMesh,
    settings: &CaseSettings,
    angles: &[f64],
    dir: &Path,
    options: &crate::HullOptions,
) -> Result<HullRun, CfdError> {
    let start = std::time::Instant::now();
    let first = angles.first().copied().unwrap_or(0.0);
    options.stage(crate::Stage::Meshing);
    let meshed = Meshed { options: options.clone(), ..mesh_case(dir, hull, settings, first)? };
    let mesh_seconds = start.elapsed().as_secs_f64();
    let angles = angles
        .iter()
        .map(|&aoa_deg| match solve_angle(&meshed, settings, aoa_deg) {
            Ok(r) => AngleOutcome::Solved(r),
            Err(e) => AngleOutcome::Failed { aoa_deg, failed: e.to_string() },
        })
        .collect();
    Ok(HullRun {
        flow: settings.flow,
        re: settings.flow.reynolds(settings.refs.length),
        references: settings.refs,
        mesh_level: settings.mesh.name.to_string(),
        cells: meshed.cells,
        layers: meshed.layers,
        iterations: settings.iterations,
        turbulence: settings.turbulence.name().to_string(),
        inlet_tu: Some(settings.inlet_tu),
        openfoam_version: meshed.openfoam.clone(),
        half_domain: Some(settings.half_domain),
        pipeline: settings.pipeline,
        mesh_seconds,
        seconds: start.elapsed().as_secs_f64(),
        angles,
    })
}

/// Solves one angle; on divergence, once more with stronger under-relaxation. Where the case
/// is kept ([`Meshed::options`]), an angle that gave coefficients (settled or not) is copied
/// there before the next one changes the folder.
pub fn solve_angle(m: &Meshed, s: &CaseSettings, aoa_deg: f64) -> Result<AngleResult, CfdError> {
    let result = solve_or_retry(m, s, aoa_deg);
    if let (Some(hull), Ok(_)) = (&m.options.keep, &result) {
        keep::save_case(&m.dir, &keep::angle_folder(hull, aoa_deg))?;
    }
    if !matches!(&result, Ok(r) if r.converged) {
        // The next angle starts from the uniform field, not from this one's.
        clear_solution(&m.dir)?;
    }
    result
}

/// The log suffix of an angle's second try.
const RETRY_SUFFIX: &str = ".retry";

fn solve_or_retry(m: &Meshed, s: &CaseSettings, aoa_deg: f64) -> Result<AngleResult, CfdError> {
    let tag = format!(".{aoa_deg}");
    match solve_once(m, s, aoa_deg, &tag) {
        Ok(r) if r.converged => Ok(r),
        Err(e) if e.is_machine() => Err(e),
        first => {
            // The retry starts from the uniform field, not from the try that did not settle.
            clear_solution(&m.dir)?;
            let robust = CaseSettings { relax_u: 0.5, relax_turb: 0.4, iterations: s.iterations * 2, ..s.clone() };
            match solve_once(m, &robust, aoa_deg, &format!("{tag}{RETRY_SUFFIX}")) {
                Ok(r) => Ok(AngleResult { retried: true, ..r }),
                Err(e) if e.is_machine() => Err(e),
                Err(e) => match first {
                    Ok(unsettled) => Ok(unsettled),
                    Err(_) => Err(e),
                },
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{compatible, crash_reason, parse_layer_table, version_from_log};

    #[test]
    fn the_version_is_read_from_the_build_line() {
        // The header of a real log.blockMesh of Debian's OpenFOAM (this machine, 2026-12-18).
        let debian = "| =========                 |                                                 |
| \\\\      /  F ield         | OpenFOAM: The Open Source CFD Toolbox           |
|  \\\\    /   O peration     | Version:                                        |
\\*---------------------------------------------------------------------------*/
Build  : OPENFOAM=1912 patch=200626
Arch   : \"LSB;label=32;scalar=64\"
Exec   : blockMesh
";
        let v = version_from_log(debian).unwrap();
        assert_eq!(v, "v1912 (patch 200626)");
        assert!(compatible(&v));
        // A later ESI release reads the same dictionaries; the OpenFOAM.org line and an older
        // ESI one do not.
        let esi = version_from_log("Build  : _fbf00d6b-20230626 OPENFOAM=2306 patch=230110 version=2306\n").unwrap();
        assert_eq!(esi, "v2306 (patch 230110)");
        assert!(compatible(&esi));
        let org = version_from_log("Build  : 11-ad7ad0c4b3f2\nExec   : blockMesh\n").unwrap();
        assert_eq!(org, "11-ad7ad0c4b3f2");
        assert!(!compatible(&org));
        assert!(!compatible(&version_from_log("Build  : OPENFOAM=1812 patch=190531\n").unwrap()));
        assert_eq!(version_from_log("no header here"), None);
    }

    #[test]
    fn reads_the_final_layer_table() {
        let log = "patch faces    layers avg thickness[m]\n                     near-wall overall\n----- -----    ------ --------- -------\n\
                   hull 9325     12     6.3e-05   0.0047 \n...\npatch faces    layers   overall thickness\n                       [m]       [%]\n\
                   ----- -----    ------   ---       ---\nhull 9325     9.66     0.00583   94      \n\nLayer mesh : cells:148162\n";
        let c = parse_layer_table(log, 12).unwrap();
        assert_eq!((c.asked, c.mean_layers, c.thickness_percent), (12, 9.66, 94.0));
        assert_eq!(parse_layer_table("no layers here", 12), None);
    }

    #[test]
    fn only_a_trap_after_the_header_is_a_blow_up() {
        // The header of every v1912 log, then a few iterations.
        let header = "Build  : 1912\nsigFpe : Enabling floating point exception trapping (FOAM_SIGFPE).\n\
                      trapFpe: Floating point exception trapping enabled (FOAM_SIGFPE).\nTime = 1\nTime = 2\n";
        assert_eq!(crash_reason(header), None, "a killed solver's log is not a blow-up");
        let fpe = format!("{header}#0  Foam::error::printStack(Foam::Ostream&)\n#1  Foam::sigFpe::sigHandler(int)\n");
        assert!(crash_reason(&fpe).unwrap().contains("in iteration 2: floating-point exception"));
        let fatal = format!("{header}--> FOAM FATAL ERROR:\n");
        assert!(crash_reason(&fatal).unwrap().contains("FOAM FATAL"));
    }
}
