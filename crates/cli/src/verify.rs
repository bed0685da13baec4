//! `glidewright verify`: optimal designs back through OpenFOAM, the paper's Table I done with
//! CFD instead of a wind tunnel.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use glidewright_cfd::campaign::DATASET_LEVEL;
use glidewright_cfd::table;
use glidewright_cfd::AngleOutcome;
use glidewright_hull::ShapeSpace;
use glidewright_lab::baselines::{tube_holders, Baselines};

use crate::cfd::{parse_level, KeepArgs, PhysicsArgs};

/// Options of `glidewright verify`.
#[derive(clap::Args)]
pub struct VerifyArgs {
    /// Design files from `optimize --out` or `sweep --out` (they carry the AoA and prediction).
    #[arg(required = true)]
    designs: Vec<PathBuf>,
    /// Mesh level (the data set's by default, so the comparison is like for like).
    #[arg(long, default_value = DATASET_LEVEL)]
    level: String,
    /// The data set whose base-shape rows give the baselines at the same angle.
    #[arg(long, default_value = "models/dataset")]
    data: PathBuf,
    /// Write the table (markdown) here too.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print JSON lines instead of the table.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    keep: KeepArgs,
    #[command(flatten)]
    physics: PhysicsArgs,
}

/// One verified design: a line of `verify --json`.
#[derive(serde::Serialize)]
struct VerifiedDesign {
    /// The design file.
    design: String,
    aoa_deg: f64,
    /// The surrogate's L/D, as the file records it.
    predicted_ld: f64,
    /// OpenFOAM's.
    cfd_ld: f64,
    /// (predicted - CFD) / |CFD|.
    error: f64,
    cd: f64,
    cl: f64,
    converged: bool,
    cells: usize,
    /// CFD L/D over the torpedo's, the best base shape's and the best tube-holding base shape's.
    vs_torpedo: Option<f64>,
    vs_best_base: Option<f64>,
    best_base: Option<String>,
    vs_best_tube_base: Option<f64>,
    best_tube_base: Option<String>,
    /// Wall time of the run (s).
    seconds: f64,
}

pub fn run(a: &VerifyArgs) -> Result<()> {
    let level = parse_level(&a.level)?;
    let rows = table::read_rows_if_present(&a.data.join("cfd.csv"))?;
    let space = ShapeSpace::default();
    let holders = tube_holders(&rows);
    let mut table = String::from(
        "| design | AoA (deg) | predicted L/D | CFD L/D | error | cells | CFD vs torpedo | CFD vs best base shape | vs best base shape holding the tube |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    // Every design is read and checked before the first case starts: a bad file found after
    // hours of CFD would throw them away.
    let jobs = a
        .designs
        .iter()
        .map(|path| -> Result<_> {
            let design = crate::shapes::read_design(path)?;
            let aoa = design
                .aoa_deg
                .with_context(|| format!("{} has no aoa_deg: use a file from optimize --out", path.display()))?;
            let predicted =
                design.predicted.map(|p| p.ld).with_context(|| format!("{} has no predicted L/D", path.display()))?;
            let hull = space
                .deform(&design.params)
                .with_context(|| format!("{} does not make a valid hull", path.display()))?;
            let settings = a.physics.settings(&hull, level)?;
            Ok((path, aoa, predicted, hull, settings))
        })
        .collect::<Result<Vec<_>>>()?;
    if let Some(out) = &a.out {
        crate::check_out_file(out)?;
    }
    let kept = a.keep.take()?;
    let write_table = |table: &str| -> Result<()> {
        if let Some(out) = &a.out {
            let text = format!("# Optimal designs verified with OpenFOAM\n\nWritten by `glidewright verify` ({} level; error = (predicted - CFD) / |CFD|; baselines from the data set's base-shape rows at the same angle).\n\n{table}", level.name);
            std::fs::write(out, text).with_context(|| format!("writing {}", out.display()))?;
        }
        Ok(())
    };
    let mut failed = Vec::new();
    for (path, aoa, predicted, hull, settings) in &jobs {
        let (aoa, predicted) = (*aoa, *predicted);
        let name = path.file_name().map_or(String::new(), |n| n.to_string_lossy().into_owned());
        let tmp = tempfile::tempdir()?;
        eprintln!("verifying {} at {aoa} deg ({} level) ...", path.display(), level.name);
        let keep = kept.as_ref().map(|k| k.hull(&name));
        let result = glidewright_cfd::run_hull(hull, settings, &[aoa], &tmp.path().join("case"), keep.as_deref())?;
        let r = match result.angles.first() {
            Some(AngleOutcome::Solved(r)) => r,
            other => {
                // The finished rows stay; the failure is a row of its own and the exit says so.
                let why = match other {
                    Some(AngleOutcome::Failed { failed, .. }) => failed.as_str(),
                    _ => "no angle ran",
                };
                eprintln!("CFD failed on {}: {why}", path.display());
                let _ =
                    writeln!(table, "| {name} | {aoa} | {predicted:.2} | failed | - | {} | - | - | - |", result.cells);
                failed.push(path.display().to_string());
                write_table(&table)?;
                continue;
            }
        };
        let (cd, cl) = (r.cd, r.cl);
        let cfd = cl / cd;
        let error = (predicted - cfd) / cfd.abs();
        let base = Baselines::at(&rows, &holders, aoa);
        let ratio = |b: &Option<(f64, String)>| b.as_ref().map(|(b, _)| cfd / b);
        let named = |b: &Option<(f64, String)>| b.as_ref().map(|(_, n)| n.clone());
        let line = VerifiedDesign {
            design: path.display().to_string(),
            aoa_deg: aoa,
            predicted_ld: predicted,
            cfd_ld: cfd,
            error,
            cd,
            cl,
            converged: r.converged,
            cells: result.cells,
            vs_torpedo: ratio(&base.torpedo),
            vs_best_base: ratio(&base.best),
            best_base: named(&base.best),
            vs_best_tube_base: ratio(&base.best_holding_tube),
            best_tube_base: named(&base.best_holding_tube),
            seconds: result.seconds,
        };
        if a.json {
            println!("{}", serde_json::to_string(&line)?);
        }
        let _ = writeln!(
            table,
            "| {name} | {aoa} | {predicted:.2} | {cfd:.2}{} | {:+.1} % | {} | {} |",
            if r.converged { "" } else { " (unsettled)" },
            100.0 * error,
            result.cells,
            base.cells(cfd),
        );
        // Written after every design, so a later failure or a kill loses none of them.
        write_table(&table)?;
    }
    if !a.json {
        print!("{table}");
    }
    if !failed.is_empty() {
        bail!("CFD failed on {}", failed.join(", "));
    }
    Ok(())
}
