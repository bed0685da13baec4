//! `glidewright refine`: the optimise-verify-retrain loop of issue 6, one step per call.
//!
//! A round is the optimum at each angle under the model of its day, as design files in
//! `DESIGNS/round-N/` and as `design` jobs at the front of the data set's manifest, so the
//! background campaign verifies them in OpenFOAM before anything else (and, like every row,
//! resumably). Each call reports every round (predicted against CFD, the paper's Table I) and,
//! once the latest round is all verified, retrains the surrogate on the data set (which now
//! holds those designs) and proposes the next round. The report's first round is the table
//! before, each later one a table after a retraining.
//!
//! Verification rides on the campaign rather than running OpenFOAM here: the campaign owns the
//! data set (one writer, the runner's lock), survives a killed session, and spends the cores.

use std::path::PathBuf;

use anyhow::{Context, Result};
use glidewright_cfd::runner::Manifest;
use glidewright_cfd::table::read_rows_if_present;
use glidewright_design::{optimize, Objective};
use glidewright_lab::refine::{queue_round, report, rounds, write_optima, write_whole, LoopReport};
use glidewright_lab::training::{network_scores, Training};

use crate::optimize::{design_file, search, SearchArgs};

/// Options of `glidewright refine`.
#[derive(clap::Args)]
pub struct RefineArgs {
    /// Angles of the rounds' optima (deg), comma-separated: the paper's Table I angles.
    #[arg(long, allow_hyphen_values = true, default_value = "0,4,6,9")]
    aoa: String,
    /// The data set (its manifest.json, cfd.csv, failures.csv).
    #[arg(long, default_value = "models/dataset")]
    data: PathBuf,
    /// Where the rounds' design files go (round-1/, round-2/, ...).
    #[arg(long, default_value = "models/dataset/designs")]
    designs: PathBuf,
    /// The report (markdown), rewritten on every call.
    #[arg(long, default_value = "docs/data/refine.md")]
    report: PathBuf,
    /// Report only: neither retrain nor propose a round.
    #[arg(long)]
    report_only: bool,
    /// What each member of the retrained ensemble trains on (`glidewright train --resample`):
    /// none or shapes.
    #[arg(long, value_enum, default_value_t = crate::surrogate::Resample::None)]
    resample: crate::surrogate::Resample,
    /// Write the best CFD-verified optimum per angle here (`models/optima.json`, the page's
    /// efficiency curve): only optima OpenFOAM confirmed, each with its CFD and predicted L/D.
    #[arg(long)]
    optima: Option<PathBuf>,
    /// Cross-validation folds of the retrained model's report (`glidewright train --folds`;
    /// 0 skips them).
    #[arg(long, default_value_t = 5)]
    folds: usize,
    #[command(flatten)]
    search: SearchArgs,
}

/// Proposes round `round`: an optimum per angle under the current model, as design files and
/// as jobs at the front of the manifest. Nothing is written until every optimisation is done
/// and the new manifest checks out; then the manifest, then the round's folder, each whole (a
/// stop between the two leaves no round folder, so the next call proposes the round again).
fn propose(a: &RefineArgs, round: usize) -> Result<usize> {
    let angles: Vec<f64> = a
        .aoa
        .split(',')
        .map(|s| s.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .with_context(|| format!("--aoa must be comma-separated degrees, not '{}'", a.aoa))?;
    let s = search(&a.search)?;
    let manifest_path = a.data.join("manifest.json");
    let mut manifest = Manifest::from_json(
        &std::fs::read_to_string(&manifest_path).with_context(|| format!("reading {}", manifest_path.display()))?,
    )?;
    let mut optima = Vec::new();
    let mut files = Vec::new();
    for &aoa in &angles {
        let objective = Objective::Aoa(aoa);
        let o = optimize(&s.design, &s.surrogate, objective, s.options.clone())?;
        files.push((format!("aoa_{aoa:+06.2}.json"), design_file(&o, &objective, &s).to_json()));
        eprintln!("round {round}: optimum at {aoa} deg, predicted L/D {:.3}", o.prediction.ld);
        optima.push((aoa, o.params.clone()));
    }
    let rows = read_rows_if_present(&a.data.join("cfd.csv"))?;
    let added = queue_round(&mut manifest, round, &optima, &rows)?;

    write_whole(&manifest_path, serde_json::to_string_pretty(&manifest)?.as_bytes())?;
    let files: Vec<(String, Vec<u8>)> = files.into_iter().map(|(name, json)| (name, json.into_bytes())).collect();
    glidewright_lab::refine::write_folder_whole(&a.designs.join(format!("round-{round}")), &files)?;
    Ok(added)
}

pub fn run(a: &RefineArgs) -> Result<()> {
    let mut have = rounds(&a.designs);
    let LoopReport { mut text, latest_done, mut best } = report(&a.data, &a.designs, &have)?;
    if !a.report_only && latest_done {
        if let Some(&last) = have.last() {
            eprintln!("round {last} is verified: retraining on the data set ...");
            let mut train = crate::surrogate::TrainArgs::defaults(&a.data, &a.search.model);
            train.recipe.resample = a.resample;
            train.folds = a.folds;
            if let Training::Trained { lockbox, cross_validation, .. } = crate::surrogate::train(&train)? {
                let (what, s) = match cross_validation.as_ref().and_then(|cv| network_scores(&cv.scores)) {
                    Some(s) => ("cross-validated", s),
                    None => ("lockbox", &lockbox),
                };
                eprintln!(
                    "retrained: {what} R^2 Cd {:.4}, Cl {:.4}, Cm {:.4}, L/D error {:.1} %",
                    s.r2[0],
                    s.r2[1],
                    s.r2[2],
                    100.0 * s.ld_error
                );
            }
        }
        let round = have.last().map_or(1, |r| r + 1);
        let added = propose(a, round)?;
        println!(
            "round {round}: {added} designs added to the front of {}; restart the campaign (scripts/campaign --stop; \
             scripts/campaign) so it runs them first, then call refine again",
            a.data.join("manifest.json").display()
        );
        have.push(round);
        LoopReport { text, best, .. } = report(&a.data, &a.designs, &have)?;
    } else if !latest_done {
        println!("the latest round is not verified yet: the campaign runs its designs first");
    }
    print!("{text}");
    if let Some(dir) = a.report.parent() {
        std::fs::create_dir_all(dir)?;
    }
    std::fs::write(&a.report, text).with_context(|| format!("writing {}", a.report.display()))?;
    if let Some(path) = &a.optima {
        write_optima(path, &best)?;
        eprintln!("{}: {} verified optima", path.display(), best.len());
    }
    Ok(())
}
