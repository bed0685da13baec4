//! The optimise-verify-retrain loop's bookkeeping (`glidewright refine`): its rounds of design
//! files, their manifest jobs, the report of every round against its CFD rows, and the best
//! CFD-verified optimum per angle (`models/optima.json`, the page's efficiency curve).
//!
//! A round is the optimum at each angle under the model of its day, as design files in
//! `DESIGNS/round-N/` and as `design` jobs at the front of the data set's manifest, so the
//! background campaign verifies them in OpenFOAM before anything else. Optimising a round is the
//! binary's (it holds the search options); everything the loop reads back is here.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use glidewright_cfd::runner::{Front, Manifest, ShapeJob};
use glidewright_cfd::table::{read_failures, read_rows_if_present, DataRow};
use glidewright_design::DesignRecord;

use crate::baselines::{best_base_ld, tube_holders, Baselines};
use crate::{io, LabError};

/// A round's design files, in angle order.
pub fn round_designs(dir: &Path) -> Result<Vec<(PathBuf, DesignRecord)>, LabError> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(io(dir))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    files.sort();
    let mut designs: Vec<(PathBuf, DesignRecord)> =
        files.into_iter().map(|p| Ok((p.clone(), read_design(&p)?))).collect::<Result<_, LabError>>()?;
    designs.sort_by(|a, b| aoa_of(&a.1).total_cmp(&aoa_of(&b.1)));
    Ok(designs)
}

/// A design file.
pub fn read_design(path: &Path) -> Result<DesignRecord, LabError> {
    use std::io::Read as _;
    let file = std::fs::File::open(path).map_err(io(path))?;
    let mut text = String::new();
    file.take(MAX_DESIGN_BYTES + 1).read_to_string(&mut text).map_err(io(path))?;
    if text.len() as u64 > MAX_DESIGN_BYTES {
        return Err(LabError::Refused(format!(
            "{} holds more than {} kB: not a design file (a few kB)",
            path.display(),
            MAX_DESIGN_BYTES >> 10
        )));
    }
    DesignRecord::from_json(&text).map_err(|source| LabError::Design { path: path.to_path_buf(), source })
}

/// A design file is a few kilobytes (95 parameters, 20 weights, a prediction): a larger one is
/// refused before it is read whole, as the CLI refuses oversized inputs.
const MAX_DESIGN_BYTES: u64 = 1 << 20;

fn aoa_of(d: &DesignRecord) -> f64 {
    d.aoa_deg.unwrap_or(f64::NAN)
}

/// The manifest job id of round `round`'s design at `aoa`.
pub fn job_id(round: usize, aoa: f64) -> String {
    let sign = if aoa < 0.0 { 'm' } else { 'p' };
    format!("design-r{round}-aoa{sign}{:.1}", aoa.abs())
}

/// The existing rounds in `designs`, numbered from 1.
pub fn rounds(designs: &Path) -> Vec<usize> {
    let mut n: Vec<usize> = match std::fs::read_dir(designs) {
        Ok(entries) => {
            entries.filter_map(|e| e.ok()?.file_name().to_str()?.strip_prefix("round-")?.parse().ok()).collect()
        }
        Err(_) => Vec::new(),
    };
    n.sort_unstable();
    n
}

/// The loop's state as its files say: the report of every round, whether the latest is fully
/// verified (or failed), and the best verified optimum per angle.
pub struct LoopReport {
    /// The report (markdown, `docs/data/refine.md`).
    pub text: String,
    /// Every design of the latest round has a row or a failure.
    pub latest_done: bool,
    /// The best CFD-verified optimum at each angle, in angle order.
    pub best: Vec<Verified>,
}

/// The report of `rounds` of the design files in `designs_dir` against `data`'s rows.
pub fn report(data: &Path, designs_dir: &Path, rounds: &[usize]) -> Result<LoopReport, LabError> {
    let rows = read_rows_if_present(&data.join("cfd.csv"))?;
    let failures = read_failures(&data.join("failures.csv"))?;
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
        let designs = round_designs(&designs_dir.join(format!("round-{round}")))?;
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
                            transitional: None,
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
    Ok(LoopReport { text, latest_done, best })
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
    /// The same design in the transition model (k-omega SST-LM on the wall-resolved mesh), where
    /// the transition study has run it at this angle ([`adopt_transitional`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub transitional: Option<TransitionalCheck>,
}

/// A verified optimum's transition-model run: what a transitional boundary layer makes of the
/// design the page shows with its fully turbulent SST figures (docs/cfd.md, "Transition study").
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TransitionalCheck {
    /// L/D.
    pub ld: f64,
    /// Cd, Cl, Cm.
    pub cfd: [f64; 3],
    /// OpenFOAM's model.
    pub turbulence: String,
    /// The mesh level.
    pub mesh_level: String,
    /// Its cells.
    pub cells: usize,
    /// Freestream turbulence intensity.
    pub inlet_tu: f64,
    /// Whether the settling rule stopped it (else it ran out of iterations).
    pub converged: bool,
}

/// Puts on each verified optimum the transition-model record of the study at its own angle, of
/// its own design (the record's hull named `optimum-DEG` and made from the optimum of the same
/// refine round). Returns how many optima changed.
pub fn adopt_transitional(optima: &mut [Verified], records: &[glidewright_cfd::transition::Record]) -> usize {
    let mut changed = 0;
    for o in optima.iter_mut() {
        let id = optimum_id(o.aoa_deg);
        let check = records
            .iter()
            .filter(|r| r.hull == id && r.physics == "sstlm" && r.design_round == Some(o.round))
            .filter(|r| (r.aoa_deg - o.aoa_deg).abs() < 1e-9)
            .find_map(|r| {
                r.result.as_ref().map(|a| TransitionalCheck {
                    ld: a.cl / a.cd,
                    cfd: [a.cd, a.cl, a.cm],
                    turbulence: r.turbulence.clone(),
                    mesh_level: r.mesh_level.clone(),
                    cells: r.cells,
                    inlet_tu: r.inlet_tu,
                    converged: a.converged,
                })
            });
        if check.is_some() && o.transitional != check {
            o.transitional = check;
            changed += 1;
        }
    }
    changed
}

/// The study's and the manifest's name for the verified optimum at `aoa` (deg): `optimum-9`,
/// `optimum-m4.5`.
pub fn optimum_id(aoa: f64) -> String {
    let sign = if aoa < 0.0 { "m" } else { "" };
    format!("optimum-{sign}{}", aoa.abs())
}

/// `models/optima.json`: the best verified optimum per angle; the page's efficiency curve.
#[derive(serde::Serialize)]
struct OptimaFile<'a> {
    command: &'a str,
    about: &'a str,
    optima: &'a [Verified],
}

/// The verified optima of a `models/optima.json`.
pub fn read_optima(path: &Path) -> Result<Vec<Verified>, LabError> {
    #[derive(serde::Deserialize)]
    struct File {
        optima: Vec<Verified>,
    }
    let text = std::fs::read_to_string(path).map_err(io(path))?;
    let file: File =
        serde_json::from_str(&text).map_err(|source| LabError::Optima { path: path.to_path_buf(), source })?;
    Ok(file.optima)
}

/// The verified optimum with the highest CFD L/D at `aoa`, if any.
pub fn best_verified(verified: &[Verified], aoa: f64) -> Option<&Verified> {
    verified.iter().filter(|v| (v.aoa_deg - aoa).abs() < 1e-9).max_by(|a, b| a.cfd_ld.total_cmp(&b.cfd_ld))
}

/// Writes the best verified optima as `models/optima.json`, whole (through a rename). An
/// optimum the file holds already (same angle and round: the same design) keeps its
/// transition-model check.
pub fn write_optima(path: &Path, best: &[Verified]) -> Result<(), LabError> {
    let before = read_optima(path).unwrap_or_default();
    let best: Vec<Verified> = best
        .iter()
        .map(|v| {
            let mut v = v.clone();
            if v.transitional.is_none() {
                let same = before.iter().find(|b| b.round == v.round && (b.aoa_deg - v.aoa_deg).abs() < 1e-9);
                v.transitional = same.and_then(|b| b.transitional.clone());
            }
            v
        })
        .collect();
    let file = OptimaFile {
        command: "glidewright refine --optima models/optima.json",
        about: "the best CFD-verified optimum of the refine loop at each angle (docs/data/refine.md): its design, its \
                    OpenFOAM coefficients at the data set's mesh level (fully turbulent k-omega SST), the L/D its \
                    round's model predicted, and, where the transition study ran the design at its angle \
                    (docs/data/transition.md), the same in the transition model (k-omega SST-LM, wall-resolved)",
        optima: &best,
    };
    write_whole(path, serde_json::to_string_pretty(&file)?.as_bytes())
}

/// Round `round`'s jobs for the manifest: a `design` job per optimum (angle, design vector),
/// then its baselines at the round's angles: the torpedo, the base shape with the best CFD L/D
/// at the nearest angle the data set has, and every base shape that holds the tube (the
/// optima's fair rivals), queued at the front of `manifest`, which is checked.
pub fn queue_round(
    manifest: &mut Manifest,
    round: usize,
    optima: &[(f64, Vec<f64>)],
    rows: &[DataRow],
) -> Result<usize, LabError> {
    let angles: Vec<f64> = optima.iter().map(|(aoa, _)| *aoa).collect();
    let mut jobs: Vec<ShapeJob> = optima
        .iter()
        .map(|(aoa, params)| ShapeJob {
            id: job_id(round, *aoa),
            source: "design".into(),
            params: Some(params.clone()),
            stl: None,
            angles: Some(vec![*aoa]),
        })
        .collect();
    let added = jobs.len();
    let mut baselines = vec!["base-myring_torpedo".to_string()];
    for &aoa in &angles {
        if let Some(nearest) = rows
            .iter()
            .filter(|r| r.source == "base")
            .map(|r| r.aoa_deg)
            .min_by(|x, y| (x - aoa).abs().total_cmp(&(y - aoa).abs()))
        {
            if let Some((_, name)) = best_base_ld(rows, nearest, |_| true) {
                baselines.push(format!("base-{name}"));
            }
        }
    }
    for id in tube_holders(rows) {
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
    Ok(added)
}

/// Writes `path` through a temporary file and a rename, so that a stop midway leaves the old
/// file whole.
pub fn write_whole(path: &Path, bytes: &[u8]) -> Result<(), LabError> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, bytes).map_err(io(&tmp))?;
    std::fs::rename(&tmp, path).map_err(io(path))
}

/// Writes the folder `dir` holding `files` (name, bytes) through a `<dir>.partial` folder and a
/// rename, so that a stop midway leaves no half-written `dir`; an empty `dir` already there is
/// replaced, and a failed write leaves nothing behind.
pub fn write_folder_whole(dir: &Path, files: &[(String, Vec<u8>)]) -> Result<(), LabError> {
    let name = dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let partial = dir.with_file_name(format!("{name}.partial"));
    if partial.exists() {
        std::fs::remove_dir_all(&partial).map_err(io(&partial))?;
    }
    std::fs::create_dir_all(&partial).map_err(io(&partial))?;
    let written = files
        .iter()
        .try_for_each(|(file, bytes)| std::fs::write(partial.join(file), bytes).map_err(io(&partial.join(file))))
        .and_then(|()| match dir.exists() {
            true => std::fs::remove_dir(dir).map_err(io(dir)),
            false => Ok(()),
        })
        .and_then(|()| std::fs::rename(&partial, dir).map_err(io(dir)));
    if written.is_err() {
        let _ = std::fs::remove_dir_all(&partial);
    }
    written
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_oversized_design_file_is_refused_before_it_is_read() {
        let path = std::env::temp_dir().join(format!("glidewright-big-design-{}.json", std::process::id()));
        std::fs::write(&path, vec![b' '; (MAX_DESIGN_BYTES + 10) as usize]).unwrap();
        let error = read_design(&path).unwrap_err().to_string();
        std::fs::remove_file(&path).unwrap();
        assert!(error.contains("not a design file"), "{error}");
    }

    #[test]
    fn job_ids_are_manifest_safe_and_distinct() {
        let ids: Vec<String> = [-4.0, 0.0, 4.0, 9.5].iter().map(|&a| job_id(2, a)).collect();
        assert_eq!(ids, ["design-r2-aoam4.0", "design-r2-aoap0.0", "design-r2-aoap4.0", "design-r2-aoap9.5"]);
        assert!(ids.iter().all(|id| id.chars().all(|c| c.is_ascii_alphanumeric() || "_-.".contains(c))));
    }

    #[test]
    fn an_optimum_takes_the_transition_record_of_its_own_design_and_keeps_it() {
        let record = |round: Option<usize>, cl: f64| -> glidewright_cfd::transition::Record {
            let mut line: serde_json::Value = serde_json::from_str(
                r#"{"hull":"optimum-9","physics":"sstlm","turbulence":"kOmegaSSTLM","mesh_level":"wall","inlet_tu":0.001,
                "re":2.6e5,"cells":489788,"layers":null,"aoa_deg":9.0,"result":{"aoa_deg":9.0,"cd":0.2,"cl":0.8,"cm":0.1,
                "cd_std":0.0,"cl_std":0.0,"cm_std":0.0,"iterations":726,"converged":true,"retried":false,"warm_start":false,
                "residuals":{}},"failed":null,
                "mesh_seconds":1.0,"solve_seconds":2.0}"#,
            )
            .unwrap();
            line["result"]["cl"] = cl.into();
            if let Some(r) = round {
                line["design_round"] = r.into();
            }
            serde_json::from_value(line).unwrap()
        };
        let optimum = Verified {
            aoa_deg: 9.0,
            params: vec![0.0; 3],
            cfd_ld: 6.6,
            cfd: [0.18, 1.2, 0.1],
            cells: 58000,
            predicted_ld: 6.4,
            round: 25,
            transitional: None,
        };
        // A record of another round's optimum, or of unknown round, is another design.
        let mut optima = vec![optimum.clone()];
        let others = [record(Some(24), 0.5), record(None, 0.6)];
        assert_eq!(adopt_transitional(&mut optima, &others), 0);
        assert!(optima[0].transitional.is_none());
        assert_eq!(adopt_transitional(&mut optima, &[others[0].clone(), record(Some(25), 0.8)]), 1);
        let check = optima[0].transitional.clone().unwrap();
        assert!((check.ld - 4.0).abs() < 1e-12 && check.converged && check.cells == 489788, "{check:?}");
        // Rewritten by the loop (which knows nothing of the study), the same design keeps it.
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("optima.json");
        write_optima(&path, &optima).unwrap();
        write_optima(&path, std::slice::from_ref(&optimum)).unwrap();
        assert_eq!(read_optima(&path).unwrap()[0].transitional, Some(check));
        // A new round's optimum at the angle is a new design: it has no check.
        write_optima(&path, &[Verified { round: 26, ..optimum }]).unwrap();
        assert_eq!(read_optima(&path).unwrap()[0].transitional, None);
    }

    #[test]
    fn the_shipped_optima_read_back_as_written() {
        let path = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/optima.json"));
        let optima = read_optima(path).unwrap();
        assert!(!optima.is_empty());
        let dir = tempfile::tempdir().unwrap();
        let copy = dir.path().join("optima.json");
        write_optima(&copy, &optima).unwrap();
        assert_eq!(std::fs::read_to_string(&copy).unwrap(), std::fs::read_to_string(path).unwrap());
        let broken = dir.path().join("broken.json");
        std::fs::write(&broken, "{\"optima\": 3}").unwrap();
        assert!(read_optima(&broken).unwrap_err().to_string().contains("is not an optima file"));
    }
}
