//! `glidewright verify`: optimal designs back through OpenFOAM, the paper's Table I done with
//! CFD instead of a wind tunnel.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use glidewright_cfd::campaign::DATASET_LEVEL;
use glidewright_cfd::table;
use glidewright_lab::baselines::tube_holders;
use glidewright_lab::verify::{self, Verdict};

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

pub fn run(a: &VerifyArgs) -> Result<()> {
    let level = parse_level(&a.level)?;
    let rows = table::read_rows_if_present(&a.data.join("cfd.csv"))?;
    let holders = tube_holders(&rows);
    let designs =
        a.designs.iter().map(|p| Ok((p.clone(), crate::shapes::read_design(p)?))).collect::<Result<Vec<_>>>()?;
    let cases = verify::prepare(designs, &a.physics.request()?, level)?;
    if let Some(out) = &a.out {
        crate::check_out_file(out)?;
    }
    let kept = a.keep.take()?;
    let mut lines = String::new();
    let mut failed = Vec::new();
    for case in &cases {
        eprintln!("verifying {} at {} deg ({} level) ...", case.path.display(), case.aoa_deg, level.name);
        let tmp = tempfile::tempdir()?;
        let (options, bar) = crate::progress::hull_options(&case.name(), kept.as_ref().map(|k| k.hull(&case.name())));
        let verdict = verify::verify(case, &rows, &holders, tmp.path(), &options);
        bar.finish_and_clear();
        match verdict? {
            Verdict::Verified(record, row) => {
                if a.json {
                    println!("{}", serde_json::to_string(&record)?);
                }
                lines += &row;
            }
            Verdict::Failed(why, row) => {
                // The finished rows stay; the failure is a row of its own and the exit says so.
                eprintln!("CFD failed on {}: {why}", case.path.display());
                failed.push(case.path.display().to_string());
                lines += &row;
            }
        }
        // Written after every design, so a later failure or a kill loses none of them.
        if let Some(out) = &a.out {
            std::fs::write(out, verify::table_file(level.name, &lines))
                .with_context(|| format!("writing {}", out.display()))?;
        }
    }
    if !a.json {
        print!("{}{lines}", verify::TABLE_HEAD);
    }
    if !failed.is_empty() {
        bail!("CFD failed on {}", failed.join(", "));
    }
    Ok(())
}
