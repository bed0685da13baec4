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

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use glidewright_cfd::runner::{Front, Manifest, ShapeJob};
use glidewright_cfd::table::{read_failures, read_rows_if_present};
use glidewright_design::{optimize, DesignRecord, Objective};

use crate::optimize::{design_file, search, SearchArgs};
use crate::verify::{best_base_ld, tube_holders, Baselines};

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

/// A round's design files, in angle order.
fn round_designs(dir: &Path) -> Result<Vec<(PathBuf, DesignRecord)>> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    files.sort();
    let mut designs: Vec<(PathBuf, DesignRecord)> =
        files.into_iter().map(|p| Ok((p.clone(), crate::shapes::read_design(&p)?))).collect::<Result<_>>()?;
    designs.sort_by(|a, b| aoa_of(&a.1).total_cmp(&aoa_of(&b.1)));
    Ok(designs)
}

fn aoa_of(d: &DesignRecord) -> f64 {
    d.aoa_deg.unwrap_or(f64::NAN)
}

/// The manifest job id of round `round`'s design at `aoa`.
fn job_id(round: usize, aoa: f64) -> String {
    let sign = if aoa < 0.0 { 'm' } else { 'p' };
    format!("design-r{round}-aoa{sign}{:.1}", aoa.abs())
}

/// The existing rounds, numbered from 1.
fn rounds(designs: &Path) -> Result<Vec<usize>> {
    let mut n: Vec<usize> = match std::fs::read_dir(designs) {
        Ok(entries) => {
            entries.filter_map(|e| e.ok()?.file_name().to_str()?.strip_prefix("round-")?.parse().ok()).collect()
        }
        Err(_) => Vec::new(),
    };
    n.sort_unstable();
    Ok(n)
}

/// The report of all rounds, whether the latest is fully verified (or failed), and the best
/// verified optimum per angle.
fn report(a: &RefineArgs, rounds: &[usize]) -> Result<(String, bool, Vec<Verified>)> {
    let rows = read_rows_if_present(&a.data.join("cfd.csv"))?;
    let failures = read_failures(&a.data.join("failures.csv"))?;
    let holders = tube_holders(&rows);
    let mut text = String::from(
        "# Optimise, verify with OpenFOAM, retrain: the loop\n\nWritten by `glidewright refine` (each call reports, \
         and once a round is verified retrains and proposes the next). A round is the optimum at each angle \
         under the model of its day; the campaign verifies it at the data set's mesh level. Error = \
         (predicted - CFD) / |CFD|; bar: within 10 %. Spread: the ensemble's standard deviation of L/D there; the optimiser scores a design by its L/D with lift and drag each moved `caution` standard deviations of the ensemble against it. Baselines: the data set's base-shape rows at that angle; the fair rivals are the base shapes that hold the tube, as every optimum must (0.8 x 0.11 m).\n",
    );
    let mut latest_done = true;
    // Verified optima so far, for the best per angle.
    let mut verified: Vec<Verified> = Vec::new();
    for &round in rounds {
        let designs = round_designs(&a.designs.join(format!("round-{round}")))?;
        let first = designs.first().map(|(_, d)| d);
        let stamp = first.and_then(|d| d.model.as_ref());
        let model = stamp.map_or("?", |m| m.weights_fnv64.as_str());
        let caution = first.and_then(|d| d.optimizer.as_ref()).map(|o| o.options.caution);
        let mut caution = caution.map_or(String::new(), |c| format!(", caution {c}"));
        if stamp.is_some_and(|m| m.members_resample.is_some()) {
            caution += ", members on bootstrap draws of the shapes";
        }
        let _ = write!(
            text,
            "\n## Round {round} (model {model}{caution})\n\n| AoA (deg) | predicted L/D | spread | CFD L/D | error | CFD vs torpedo | CFD vs best base shape | vs best base shape holding the tube |\n|---|---|---|---|---|---|---|---|\n"
        );
        let mut done = true;
        let mut worse = Vec::new();
        for (_, d) in &designs {
            let aoa = aoa_of(d);
            let (predicted, spread) = d.predicted.map_or((f64::NAN, f64::NAN), |p| (p.ld, p.ld_std));
            let id = job_id(round, aoa);
            let row = rows.iter().find(|r| r.shape_id == id && (r.aoa_deg - aoa).abs() < 1e-6);
            let failed = failures.iter().find(|f| f.shape_id == id && (f.aoa_deg - aoa).abs() < 1e-6);
            let cells = match (row, failed) {
                (Some(r), _) => {
                    let cfd = r.cl / r.cd;
                    if let Some(best) = best_verified(&verified, aoa).filter(|b| r.converged && b.cfd_ld > cfd) {
                        worse.push(format!("{aoa} deg ({cfd:.2} against {:.2}, round {})", best.cfd_ld, best.round));
                    }
                    if r.converged {
                        verified.push(Verified {
                            aoa_deg: aoa,
                            params: d.params.clone(),
                            cfd_ld: cfd,
                            cfd: [r.cd, r.cl, r.cm],
                            cells: r.cells,
                            predicted_ld: predicted,
                            round,
                        });
                    }
                    format!(
                        "{cfd:.2}{} | {:+.1} % | {}",
                        if r.converged { "" } else { " (unsettled)" },
                        100.0 * (predicted - cfd) / cfd.abs(),
                        Baselines::at(&rows, &holders, aoa).cells(cfd),
                    )
                }
                (None, Some(f)) => format!("failed: {} | | | |", f.stage),
                (None, None) => {
                    done = false;
                    "pending (the campaign runs it first) | | | |".into()
                }
            };
            let _ = writeln!(text, "| {aoa} | {predicted:.2} | {spread:.2} | {cells} |");
        }
        if !worse.is_empty() {
            let _ = writeln!(text, "\nWorse than the best verified optimum before it at {}; they do not replace the best verified optima (the efficiency curve, `--optima`).", worse.join(", "));
        }
        latest_done = done;
    }
    let mut angles: Vec<f64> = verified.iter().map(|v| v.aoa_deg).collect();
    angles.sort_by(f64::total_cmp);
    angles.dedup();
    if !angles.is_empty() {
        let _ = write!(
            text,
            "\n## The best CFD-verified optimum per angle\n\nThe loop keeps these: a round that comes back lower at an \
             angle does not replace them.\n\n| AoA (deg) | CFD L/D | predicted L/D | round |\n|---|---|---|---|\n"
        );
        for &aoa in &angles {
            if let Some(v) = best_verified(&verified, aoa) {
                let _ = writeln!(text, "| {aoa} | {:.2} | {:.2} | {} |", v.cfd_ld, v.predicted_ld, v.round);
            }
        }
    }
    let best = angles.iter().filter_map(|&a| best_verified(&verified, a).cloned()).collect();
    Ok((text, latest_done, best))
}

/// A round's optimum that OpenFOAM verified (a converged row): what `models/optima.json` holds.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Verified {
    /// The angle it was optimised for and simulated at (deg).
    pub aoa_deg: f64,
    /// Its design vector.
    pub params: Vec<f64>,
    /// L/D in OpenFOAM.
    pub cfd_ld: f64,
    /// Cd, Cl, Cm in OpenFOAM.
    pub cfd: [f64; 3],
    /// Cells of its mesh.
    pub cells: usize,
    /// L/D its round's model predicted.
    pub predicted_ld: f64,
    /// The round.
    pub round: usize,
}

/// `models/optima.json`: the best verified optimum per angle; the page's efficiency curve.
#[derive(serde::Serialize)]
struct OptimaFile<'a> {
    command: &'a str,
    about: &'a str,
    optima: &'a [Verified],
}

/// The verified optima of a `models/optima.json`.
pub(crate) fn read_optima(path: &Path) -> Result<Vec<Verified>> {
    #[derive(serde::Deserialize)]
    struct File {
        optima: Vec<Verified>,
    }
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let file: File =
        serde_json::from_str(&text).with_context(|| format!("{} is not an optima file", path.display()))?;
    Ok(file.optima)
}

/// The verified optimum with the highest CFD L/D at `aoa`, if any.
fn best_verified(verified: &[Verified], aoa: f64) -> Option<&Verified> {
    verified.iter().filter(|v| (v.aoa_deg - aoa).abs() < 1e-9).max_by(|a, b| a.cfd_ld.total_cmp(&b.cfd_ld))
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
    let mut jobs = Vec::new();
    let mut files = Vec::new();
    for &aoa in &angles {
        let objective = Objective::Aoa(aoa);
        let o = optimize(&s.design, &s.surrogate, objective, s.options.clone())?;
        files.push((format!("aoa_{aoa:+06.2}.json"), design_file(&o, &objective, &s).to_json()));
        eprintln!("round {round}: optimum at {aoa} deg, predicted L/D {:.3}", o.prediction.ld);
        jobs.push(ShapeJob {
            id: job_id(round, aoa),
            source: "design".into(),
            params: Some(o.params.clone()),
            stl: None,
            angles: Some(vec![aoa]),
        });
    }
    let added = jobs.len();
    // The baselines at these angles: the torpedo, the base shape with the best CFD L/D at the
    // nearest angle the data set has, and every base shape that holds the tube (the optima's
    // fair rivals) get the round's angles and run right after it.
    let rows = read_rows_if_present(&a.data.join("cfd.csv"))?;
    let mut baselines = vec!["base-myring_torpedo".to_string()];
    for &aoa in &angles {
        if let Some(nearest) = rows
            .iter()
            .filter(|r| r.source == "base")
            .map(|r| r.aoa_deg)
            .min_by(|x, y| (x - aoa).abs().total_cmp(&(y - aoa).abs()))
        {
            if let Some((_, name)) = best_base_ld(&rows, nearest, |_| true) {
                baselines.push(format!("base-{name}"));
            }
        }
    }
    for id in tube_holders(&rows) {
        if !baselines.contains(&id) {
            baselines.push(id);
        }
    }
    for id in baselines {
        if let Some(queued) = manifest.shapes.iter().find(|j| j.id == id) {
            jobs.push(ShapeJob { angles: Some(angles.clone()), ..queued.clone() });
        }
    }
    manifest.queue_front(jobs, Front::First);
    manifest.check()?;

    write_whole(&manifest_path, serde_json::to_string_pretty(&manifest)?.as_bytes())?;
    let dir = a.designs.join(format!("round-{round}"));
    let partial = a.designs.join(format!("round-{round}.partial"));
    if partial.exists() {
        std::fs::remove_dir_all(&partial)?;
    }
    std::fs::create_dir_all(&partial).with_context(|| format!("creating {}", partial.display()))?;
    for (name, json) in files {
        std::fs::write(partial.join(name), json)?;
    }
    std::fs::rename(&partial, &dir).with_context(|| format!("moving {} to {}", partial.display(), dir.display()))?;
    Ok(added)
}

/// Writes `path` through a temporary file and a rename, so that a stop midway leaves the old
/// file whole.
pub(crate) fn write_whole(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, bytes).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

pub fn run(a: &RefineArgs) -> Result<()> {
    let mut have = rounds(&a.designs)?;
    let (mut text, latest_done, mut best) = report(a, &have)?;
    if !a.report_only && latest_done {
        if let Some(&last) = have.last() {
            eprintln!("round {last} is verified: retraining on the data set ...");
            let mut train = crate::surrogate::TrainArgs::defaults(&a.data, &a.search.model);
            train.recipe.resample = a.resample;
            train.folds = a.folds;
            let report = crate::surrogate::train(&train)?;
            let held_out = report.lines().find(|l| l.starts_with("| network")).unwrap_or_default();
            eprintln!(
                "retrained: {} R^2 Cd, Cl, Cm and L/D error {held_out}",
                if a.folds > 0 { "cross-validated" } else { "lockbox" }
            );
        }
        let round = have.last().map_or(1, |r| r + 1);
        let added = propose(a, round)?;
        println!(
            "round {round}: {added} designs added to the front of {}; restart the campaign (scripts/campaign --stop; \
             scripts/campaign) so it runs them first, then call refine again",
            a.data.join("manifest.json").display()
        );
        have.push(round);
        (text, _, best) = report(a, &have)?;
    } else if !latest_done {
        println!("the latest round is not verified yet: the campaign runs its designs first");
    }
    print!("{text}");
    if let Some(dir) = a.report.parent() {
        std::fs::create_dir_all(dir)?;
    }
    std::fs::write(&a.report, text).with_context(|| format!("writing {}", a.report.display()))?;
    if let Some(path) = &a.optima {
        let file = OptimaFile {
            command: "glidewright refine --optima models/optima.json",
            about:
                "the best CFD-verified optimum of the refine loop at each angle (docs/data/refine.md): its design, its \
                    OpenFOAM coefficients at the data set's mesh level, and the L/D its round's model predicted",
            optima: &best,
        };
        write_whole(path, serde_json::to_string_pretty(&file)?.as_bytes())?;
        eprintln!("{}: {} verified optima", path.display(), best.len());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn job_ids_are_manifest_safe_and_distinct() {
        let ids: Vec<String> = [-4.0, 0.0, 4.0, 9.5].iter().map(|&a| job_id(2, a)).collect();
        assert_eq!(ids, ["design-r2-aoam4.0", "design-r2-aoap0.0", "design-r2-aoap4.0", "design-r2-aoap9.5"]);
        assert!(ids.iter().all(|id| id.chars().all(|c| c.is_ascii_alphanumeric() || "_-.".contains(c))));
    }
}
