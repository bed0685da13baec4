//! `glidewright verify`: optimal designs back through OpenFOAM, the paper's Table I done with
//! CFD instead of a wind tunnel.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use glidewright_cfd::{campaign::DATASET_LEVEL, dataset};
use glidewright_hull::ShapeSpace;
use serde_json::{json, Value};

use crate::cfd::{parse_level, run_hull, PhysicsArgs};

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
    physics: PhysicsArgs,
}

/// L/D by CFD of the base shapes at `aoa` in the data set: (torpedo, best base shape and its
/// name), where the data set has that angle.
fn baselines(rows: &[dataset::DataRow], aoa: f64) -> (Option<f64>, Option<(f64, String)>) {
    let at: Vec<&dataset::DataRow> = rows.iter().filter(|r| r.source == "base" && (r.aoa_deg - aoa).abs() < 1e-6 && r.converged).collect();
    let torpedo = at.iter().find(|r| r.shape_id == "base-myring_torpedo").map(|r| r.cl / r.cd);
    let sign = if aoa < 0.0 { -1.0 } else { 1.0 };
    let best = at
        .iter()
        .max_by(|a, b| (sign * a.cl / a.cd).total_cmp(&(sign * b.cl / b.cd)))
        .map(|r| (r.cl / r.cd, r.shape_id.trim_start_matches("base-").to_string()));
    (torpedo, best)
}

pub fn run(a: &VerifyArgs) -> Result<()> {
    let level = parse_level(&a.level)?;
    let rows = dataset::read_rows(&a.data.join("cfd.csv")).unwrap_or_default();
    let space = ShapeSpace::default();
    let mut table = String::from(
        "| design | AoA (deg) | predicted L/D | CFD L/D | error | cells | CFD vs torpedo | CFD vs best base shape |\n|---|---|---|---|---|---|---|---|\n",
    );
    for path in &a.designs {
        let design = crate::shapes::read_design(path)?;
        let aoa = design.extra.get("aoa_deg").and_then(Value::as_f64).with_context(|| format!("{} has no aoa_deg: use a file from optimize --out", path.display()))?;
        let predicted = design.extra.get("predicted").and_then(|p| p["ld"].as_f64()).with_context(|| format!("{} has no predicted L/D", path.display()))?;
        let hull = space.deform(&design.params).with_context(|| format!("{} does not make a valid hull", path.display()))?;
        let settings = a.physics.settings(&hull, level)?;
        let tmp = tempfile::tempdir()?;
        eprintln!("verifying {} at {aoa} deg ({} level) ...", path.display(), level.name);
        let result = run_hull(&hull, &settings, &[aoa], &tmp.path().join("case"))?;
        let r = &result["angles"][0];
        let (Some(cd), Some(cl)) = (r["cd"].as_f64(), r["cl"].as_f64()) else {
            bail!("CFD failed on {}: {}", path.display(), r["failed"]);
        };
        let cfd = cl / cd;
        let error = (predicted - cfd) / cfd.abs();
        let (torpedo, best) = baselines(&rows, aoa);
        let line = json!({
            "design": path.display().to_string(), "aoa_deg": aoa, "predicted_ld": predicted, "cfd_ld": cfd,
            "error": error, "cd": cd, "cl": cl, "converged": r["converged"], "cells": result["cells"],
            "vs_torpedo": torpedo.map(|t| cfd / t), "vs_best_base": best.as_ref().map(|(b, _)| cfd / b),
            "best_base": best.as_ref().map(|(_, n)| n.clone()), "seconds": result["seconds"],
        });
        if a.json {
            println!("{line}");
        }
        let ratio = |v: Option<f64>| v.map_or("no CFD row at this angle".to_string(), |v| format!("{v:.2}x"));
        let _ = writeln!(
            table,
            "| {} | {aoa} | {predicted:.2} | {cfd:.2}{} | {:+.1} % | {} | {} | {} |",
            path.file_name().map_or(String::new(), |n| n.to_string_lossy().into_owned()),
            if r["converged"] == true { "" } else { " (unsettled)" },
            100.0 * error,
            result["cells"],
            ratio(torpedo.map(|t| cfd / t)),
            best.as_ref().map_or("no CFD row at this angle".to_string(), |(b, n)| format!("{:.2}x ({n})", cfd / b)),
        );
    }
    if !a.json {
        print!("{table}");
    }
    if let Some(out) = &a.out {
        let text = format!("# Optimal designs verified with OpenFOAM\n\nWritten by `glidewright verify` ({} level; error = (predicted - CFD) / |CFD|; baselines from the data set's base-shape rows at the same angle).\n\n{table}", level.name);
        std::fs::write(out, text).with_context(|| format!("writing {}", out.display()))?;
    }
    Ok(())
}
