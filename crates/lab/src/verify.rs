//! Optimal designs back through OpenFOAM (`glidewright verify`): the paper's Table I, done with
//! CFD instead of a wind tunnel. Every design is checked before the first case starts (a bad
//! file found after hours of CFD would throw them away); each verified design is held against the
//! data set's base-shape rows at its angle ([`crate::baselines`]).

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use glidewright_cfd::case::{CaseRequest, CaseSettings};
use glidewright_cfd::table::DataRow;
use glidewright_cfd::{AngleOutcome, MeshLevel};
use glidewright_design::DesignRecord;
use glidewright_hull::{ShapeSpace, TriMesh};

use crate::baselines::Baselines;
use crate::LabError;

/// A design ready for its case: its hull, angle, prediction and settings.
pub struct DesignCase {
    /// The design file.
    pub path: PathBuf,
    /// The angle it was optimised for (deg).
    pub aoa_deg: f64,
    /// The surrogate's L/D, as the file records it.
    pub predicted_ld: f64,
    /// Its hull.
    pub hull: TriMesh,
    /// The case's settings (reference quantities from the hull).
    pub settings: CaseSettings,
}

impl DesignCase {
    /// The file's name, as the table shows it.
    pub fn name(&self) -> String {
        self.path.file_name().map_or(String::new(), |n| n.to_string_lossy().into_owned())
    }
}

/// Checks every design (it has its angle and prediction, and makes a valid hull) and sets its
/// case up at `level` with `request`'s physics; the first bad one is the error.
pub fn prepare(
    designs: Vec<(PathBuf, DesignRecord)>,
    request: &CaseRequest,
    level: MeshLevel,
) -> Result<Vec<DesignCase>, LabError> {
    let space = ShapeSpace::default();
    designs
        .into_iter()
        .map(|(path, design)| {
            let refuse = |why: &str| Err(LabError::Refused(format!("{} {why}", path.display())));
            let Some(aoa_deg) = design.aoa_deg else {
                return refuse("has no aoa_deg: use a file from optimize --out");
            };
            let Some(predicted) = design.predicted else { return refuse("has no predicted L/D") };
            let hull = match space.deform(&design.params) {
                Ok(hull) => hull,
                Err(e) => return refuse(&format!("does not make a valid hull: {e}")),
            };
            let settings = request.settings(&hull, level);
            Ok(DesignCase { path, aoa_deg, predicted_ld: predicted.ld, hull, settings })
        })
        .collect()
}

/// One verified design: a line of `verify --json`.
#[derive(Clone, Debug, serde::Serialize)]
pub struct VerifiedDesign {
    /// The design file.
    pub design: String,
    /// Its angle (deg).
    pub aoa_deg: f64,
    /// The surrogate's L/D, as the file records it.
    pub predicted_ld: f64,
    /// OpenFOAM's.
    pub cfd_ld: f64,
    /// (predicted - CFD) / |CFD|.
    pub error: f64,
    /// OpenFOAM's drag coefficient.
    pub cd: f64,
    /// OpenFOAM's lift coefficient.
    pub cl: f64,
    /// Whether the solve settled.
    pub converged: bool,
    /// Cells of the mesh.
    pub cells: usize,
    /// CFD L/D over the torpedo's.
    pub vs_torpedo: Option<f64>,
    /// CFD L/D over the best base shape's, and its name.
    pub vs_best_base: Option<f64>,
    /// See `vs_best_base`.
    pub best_base: Option<String>,
    /// CFD L/D over the best tube-holding base shape's, and its name.
    pub vs_best_tube_base: Option<f64>,
    /// See `vs_best_tube_base`.
    pub best_tube_base: Option<String>,
    /// Wall time of the run (s).
    pub seconds: f64,
}

/// What OpenFOAM said of a design.
pub enum Verdict {
    /// It ran: the design against CFD, and its table line.
    Verified(VerifiedDesign, String),
    /// It did not: why, and its table line.
    Failed(String, String),
}

/// The table's head (markdown); [`Verdict`]s carry its lines.
pub const TABLE_HEAD: &str = "| design | AoA (deg) | predicted L/D | CFD L/D | error | cells | CFD vs torpedo | CFD vs best base shape | vs best base shape holding the tube |\n|---|---|---|---|---|---|---|---|---|\n";

/// The table file's text for `lines` (after [`TABLE_HEAD`]) at `level`.
pub fn table_file(level: &str, lines: &str) -> String {
    format!(
        "# Optimal designs verified with OpenFOAM\n\nWritten by `glidewright verify` ({level} level; error = (predicted - CFD) / |CFD|; baselines from the data set's base-shape rows at the same angle).\n\n{TABLE_HEAD}{lines}"
    )
}

/// Runs `case` in a case folder under `work` (kept and watched as `options` say) and holds it
/// against the base shapes of `rows` (`holders`: those that hold the tube).
pub fn verify(
    case: &DesignCase,
    rows: &[DataRow],
    holders: &BTreeSet<String>,
    work: &Path,
    options: &glidewright_cfd::HullOptions,
) -> Result<Verdict, LabError> {
    let (name, aoa, predicted) = (case.name(), case.aoa_deg, case.predicted_ld);
    let result = glidewright_cfd::run_hull(&case.hull, &case.settings, &[aoa], &work.join("case"), options)?;
    let r = match result.angles.first() {
        Some(AngleOutcome::Solved(r)) => r,
        other => {
            let why = match other {
                Some(AngleOutcome::Failed { failed, .. }) => failed.clone(),
                _ => "no angle ran".into(),
            };
            let line = format!("| {name} | {aoa} | {predicted:.2} | failed | - | {} | - | - | - |\n", result.cells);
            return Ok(Verdict::Failed(why, line));
        }
    };
    let cfd = r.cl / r.cd;
    let error = (predicted - cfd) / cfd.abs();
    let base = Baselines::at(rows, holders, aoa);
    let ratio = |b: &Option<(f64, String)>| b.as_ref().map(|(b, _)| cfd / b);
    let named = |b: &Option<(f64, String)>| b.as_ref().map(|(_, n)| n.clone());
    let line = format!(
        "| {name} | {aoa} | {predicted:.2} | {cfd:.2}{} | {:+.1} % | {} | {} |\n",
        if r.converged { "" } else { " (unsettled)" },
        100.0 * error,
        result.cells,
        base.cells(cfd),
    );
    Ok(Verdict::Verified(
        VerifiedDesign {
            design: case.path.display().to_string(),
            aoa_deg: aoa,
            predicted_ld: predicted,
            cfd_ld: cfd,
            error,
            cd: r.cd,
            cl: r.cl,
            converged: r.converged,
            cells: result.cells,
            vs_torpedo: ratio(&base.torpedo),
            vs_best_base: ratio(&base.best),
            best_base: named(&base.best),
            vs_best_tube_base: ratio(&base.best_holding_tube),
            best_tube_base: named(&base.best_holding_tube),
            seconds: result.seconds,
        },
        line,
    ))
}
