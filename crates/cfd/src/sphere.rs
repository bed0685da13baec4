//! The sphere validation: the drag of a smooth sphere (D = 0.1 m, seawater) at several Reynolds
//! numbers against the standard drag curve, through the hull pipeline (snappyHexMesh, wall
//! functions) or on the axisymmetric wall-resolved wedge ([`crate::wedge`]).

use std::fmt::Write as _;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::case::{CaseSettings, Turbulence};
use crate::run::{run_hull, AngleOutcome, CfdError};
use crate::wedge::{SphereWedge, WedgeModel};
use crate::{AngleResult, Flow, MeshLevel};

/// The sphere's diameter (m).
pub const DIAMETER: f64 = 0.1;

/// The standard drag curve of a smooth sphere at the points the validation uses (Re on the
/// diameter, Cd; Re 100 from the standard curve).
pub const EXPERIMENT: [(f64, f64); 5] = [(100.0, 1.09), (8.4e3, 0.40), (1.56e4, 0.44), (1e5, 0.46), (2.3e5, 0.41)];

/// The measured drag at `re`, if [`EXPERIMENT`] has that point (within 1 %).
pub fn experiment_at(re: f64) -> Option<f64> {
    EXPERIMENT.iter().find(|(x, _)| (x / re - 1.0).abs() < 0.01).map(|e| e.1)
}

/// How a case is meshed and modelled.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Setup {
    /// The hull pipeline: snappyHexMesh at this level, the model with wall functions.
    Pipeline(Turbulence, MeshLevel),
    /// The axisymmetric wedge, first cell at y+ < 1, with the freestream turbulence intensity.
    Wedge(WedgeModel, f64),
}

impl Setup {
    /// The model's name.
    pub fn model_name(&self) -> &'static str {
        match self {
            Setup::Pipeline(t, _) => t.name(),
            Setup::Wedge(m, _) => m.name(),
        }
    }

    /// The mesh, as the table names it.
    pub fn mesh_name(&self) -> String {
        match self {
            Setup::Pipeline(_, level) => level.name.to_string(),
            Setup::Wedge(_, tu) => format!("wedge, Tu {} %", tu * 100.0),
        }
    }
}

/// One case of the validation and what it gave.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SphereResult {
    /// Reynolds number on the diameter.
    pub re: f64,
    /// The model's name.
    pub model: String,
    /// The mesh's name.
    pub mesh: String,
    /// Cells.
    pub cells: usize,
    /// Wall time (s).
    pub seconds: f64,
    /// The coefficients, or why there are none.
    pub outcome: Result<AngleResult, String>,
}

/// Runs one case in `dir` (its progress to `options.progress`); a case that fails is a result
/// too, with its reason.
pub fn run_case(setup: Setup, re: f64, iterations: usize, dir: &Path, options: &crate::HullOptions) -> SphereResult {
    let start = std::time::Instant::now();
    let (outcome, cells) = match solve(setup, re, iterations, dir, options) {
        Ok((r, cells)) => (r, cells),
        Err(e) => (Err(e.to_string()), 0),
    };
    SphereResult {
        re,
        model: setup.model_name().to_string(),
        mesh: setup.mesh_name(),
        cells,
        seconds: start.elapsed().as_secs_f64(),
        outcome,
    }
}

/// The coefficients (or why an angle failed) and the cells.
fn solve(
    setup: Setup,
    re: f64,
    iterations: usize,
    dir: &Path,
    options: &crate::HullOptions,
) -> Result<(Result<AngleResult, String>, usize), CfdError> {
    match setup {
        Setup::Wedge(model, tu) => {
            // The wedge's own solver loop reports no iterations: its stage only.
            options.stage(crate::Stage::Solving { aoa_deg: 0.0, retry: false });
            let case = SphereWedge { diameter: DIAMETER, re, model, tu, iterations, flow: Flow::default() };
            let (r, cells) = case.run(dir)?;
            Ok((Ok(r), cells))
        }
        Setup::Pipeline(turbulence, level) => {
            let hull =
                glidewright_hull::Ellipsoid { length: DIAMETER, width: DIAMETER, height: DIAMETER, resolution: 8 }
                    .mesh();
            let flow = Flow { speed: re * Flow::default().nu / DIAMETER, ..Flow::default() };
            let mut s = CaseSettings::standard(flow, level, &hull, iterations, turbulence);
            s.refs.area = std::f64::consts::PI * DIAMETER * DIAMETER / 4.0;
            s.refs.length = DIAMETER;
            let run = run_hull(&hull, &s, &[0.0], dir, options)?;
            let outcome = match run.angles.into_iter().next() {
                Some(AngleOutcome::Solved(r)) => Ok(r),
                Some(AngleOutcome::Failed { failed, .. }) => Err(failed),
                None => Err("no angle ran".to_string()),
            };
            Ok((outcome, run.cells))
        }
    }
}

/// The validation's table, one row per case.
pub fn table(results: &[SphereResult]) -> String {
    let mut t = String::from(
        "| Re | physics | mesh | cells | iterations | Cd | experiment | error | converged | wall time |\n\
         |---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in results {
        let (re, model, mesh) = (r.re, &r.model, &r.mesh);
        let a = match &r.outcome {
            Ok(a) => a,
            Err(why) => {
                let _ = writeln!(t, "| {re} | {model} | {mesh} | failed: {why} | | | | | | |");
                continue;
            }
        };
        let (e, err) = match experiment_at(re) {
            Some(e) => (format!("{e}"), format!("{:+.0} %", 100.0 * (a.cd - e) / e)),
            None => ("-".into(), "-".into()),
        };
        let _ = writeln!(
            t,
            "| {re} | {model} | {mesh} | {} | {}{} | {:.3} | {e} | {err} | {} | {:.0} s |",
            r.cells,
            a.iterations,
            if a.retried { " (retried)" } else { "" },
            a.cd,
            a.converged,
            r.seconds,
        );
    }
    t
}
