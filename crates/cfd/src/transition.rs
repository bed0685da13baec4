//! The transition study (docs/cfd.md, "Transition study"): the same hulls and angles in three
//! physics, to measure how far the data set's fully turbulent k-omega SST (wall functions, the
//! data-set level) lies from a flow with a laminar boundary layer and transition: Langtry-Menter
//! kOmegaSSTLM and steady laminar, both on the wall-resolved level.
//!
//! A job is one (hull, physics): meshed once, then every angle in order. Each finished angle is
//! one JSON line appended to the study's file, so a killed study resumes where it stopped.

use std::io::Write as _;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use glidewright_hull::TriMesh;
use serde::{Deserialize, Serialize};

use crate::case::{CaseRequest, Turbulence};
use crate::run::{self, CfdError, LayerCoverage};
use crate::{AngleResult, Flow, MeshLevel};

/// One physics of the study.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Physics {
    /// Its name in records and tables.
    pub name: &'static str,
    /// The model.
    pub turbulence: Turbulence,
    /// The mesh level.
    pub level: MeshLevel,
    /// The freestream turbulence intensity (fraction).
    pub inlet_tu: f64,
}

/// The physics: the data set's first, then the transition model at the sea's quiet 0.1 % and
/// at 1 % (the upper end of the estimate in docs/cfd.md), then laminar.
pub const PHYSICS: [Physics; 4] = [
    Physics { name: "sst", turbulence: Turbulence::KOmegaSst, level: MeshLevel::FINE, inlet_tu: 0.005 },
    Physics { name: "sstlm", turbulence: Turbulence::KOmegaSstLm, level: MeshLevel::WALL, inlet_tu: 0.001 },
    Physics { name: "sstlm-tu1", turbulence: Turbulence::KOmegaSstLm, level: MeshLevel::WALL, inlet_tu: 0.01 },
    Physics { name: "laminar", turbulence: Turbulence::Laminar, level: MeshLevel::WALL, inlet_tu: 0.005 },
];

/// One (hull, physics, angle) of the study: what its file holds, one per line.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Record {
    /// The hull's name.
    pub hull: String,
    /// The physics' name ([`PHYSICS`]).
    pub physics: String,
    /// OpenFOAM's model name.
    pub turbulence: String,
    /// Mesh level.
    pub mesh_level: String,
    /// Freestream turbulence intensity.
    pub inlet_tu: f64,
    /// Reynolds number on the reference length.
    pub re: f64,
    /// Cells of the mesh.
    pub cells: usize,
    /// The prism layers snappyHexMesh grew, on a wall-resolved level.
    pub layers: Option<LayerCoverage>,
    /// Angle of attack (deg).
    pub aoa_deg: f64,
    /// The coefficients, unless the angle failed.
    pub result: Option<AngleResult>,
    /// Why it failed.
    pub failed: Option<String>,
    /// Meshing time of the job (s), counted on its first angle only.
    pub mesh_seconds: f64,
    /// Solving time of this angle (s).
    pub solve_seconds: f64,
    /// For a hull that is one of `models/optima.json`'s verified optima: the refine round that
    /// made it, so the record is matched to that design and no later one of the same angle.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub design_round: Option<usize>,
}

/// A study: hulls, angles, where it writes.
pub struct Study<'a> {
    /// Named hulls.
    pub hulls: &'a [(String, TriMesh)],
    /// Angles of attack (deg).
    pub angles: &'a [f64],
    /// The physics to run (a subset of [`PHYSICS`]).
    pub physics: &'a [Physics],
    /// The fluid.
    pub flow: Flow,
    /// The JSON-lines record file (appended to; its records are not rerun).
    pub out: &'a Path,
    /// Case folders (one per job, removed when done unless `keep` names the hull).
    pub work: &'a Path,
    /// Hulls whose cases are kept, with their written fields, for ParaView.
    pub keep: &'a [String],
    /// Parallel jobs (one core each).
    pub workers: usize,
    /// Hulls that are verified optima, with the refine round of each ([`Record::design_round`]).
    pub design_rounds: &'a [(String, usize)],
}

/// Reads a study file's records. A torn last line (a killed run) is skipped.
pub fn read_records(path: &Path) -> std::io::Result<Vec<Record>> {
    Ok(records_of(&read_text(path)?))
}

/// The study file's text; an absent file is an empty one.
fn read_text(path: &Path) -> std::io::Result<String> {
    match std::fs::read_to_string(path) {
        Ok(t) => Ok(t),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(String::new()),
        Err(e) => Err(e),
    }
}

fn records_of(text: &str) -> Vec<Record> {
    text.lines().filter_map(|l| serde_json::from_str(l).ok()).collect()
}

impl Study<'_> {
    /// Runs every job that has records missing; `progress` gets a line per finished angle.
    /// Stops at the first machine error (OpenFOAM missing, disk), leaving the job to rerun.
    pub fn run(&self, progress: &(dyn Fn(&str) + Sync)) -> Result<(), CfdError> {
        let text = read_text(self.out)?;
        let done = records_of(&text);
        let has = |hull: &str, physics: &str, aoa: f64| {
            done.iter().any(|r| r.hull == hull && r.physics == physics && (r.aoa_deg - aoa).abs() < 1e-9)
        };
        let jobs: Vec<(&(String, TriMesh), Physics, Vec<f64>)> = self
            .hulls
            .iter()
            .flat_map(|h| self.physics.iter().map(move |p| (h, *p)))
            .map(|(h, p)| (h, p, self.angles.iter().copied().filter(|&a| !has(&h.0, p.name, a)).collect::<Vec<_>>()))
            .filter(|(_, _, angles)| !angles.is_empty())
            .collect();
        let mut f = std::fs::OpenOptions::new().create(true).append(true).open(self.out)?;
        // A run killed mid-line left a torn record: end it, so the next one starts a line of its own.
        if !text.is_empty() && !text.ends_with('\n') {
            f.write_all(b"\n")?;
        }
        let file = Mutex::new(f);
        let next = AtomicUsize::new(0);
        let failure: Mutex<Option<CfdError>> = Mutex::new(None);
        std::thread::scope(|scope| {
            for _ in 0..self.workers.max(1) {
                scope.spawn(|| loop {
                    let i = next.fetch_add(1, Ordering::SeqCst);
                    if i >= jobs.len() || failure.lock().unwrap().is_some() {
                        return;
                    }
                    let ((name, hull), physics, angles) = &jobs[i];
                    let write = |r: &Record| -> std::io::Result<()> {
                        let line = serde_json::to_string(r).expect("records serialise") + "\n";
                        let mut f = file.lock().unwrap();
                        f.write_all(line.as_bytes())?;
                        f.flush()
                    };
                    if let Err(e) = self.job(name, hull, *physics, angles, &write, progress) {
                        *failure.lock().unwrap() = Some(e);
                    }
                });
            }
        });
        match failure.into_inner().unwrap() {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    fn job(
        &self,
        name: &str,
        hull: &TriMesh,
        physics: Physics,
        angles: &[f64],
        write: &dyn Fn(&Record) -> std::io::Result<()>,
        progress: &(dyn Fn(&str) + Sync),
    ) -> Result<(), CfdError> {
        let request = CaseRequest {
            flow: self.flow,
            turbulence: physics.turbulence,
            iterations: physics.turbulence.default_iterations(),
            inlet_tu: Some(physics.inlet_tu),
            // The study's records (docs/data/transition.jsonl) were all made so; a resumed study
            // stays comparable with them.
            pipeline: crate::case::Pipeline::One,
        };
        let s = request.settings(hull, physics.level);
        let dir = self.work.join(format!("{name}-{}", physics.name));
        if dir.exists() {
            std::fs::remove_dir_all(&dir)?;
        }
        let start = std::time::Instant::now();
        let meshed = match run::mesh_case(&dir, hull, &s, angles[0]) {
            Ok(m) => Some(m),
            Err(e) if e.is_machine() => return Err(e),
            // A hull this physics cannot mesh is a result too: every angle records why.
            Err(e) => {
                progress(&format!("{name} {}: meshing failed: {e}", physics.name));
                None
            }
        };
        let mut mesh_seconds = start.elapsed().as_secs_f64();
        for &aoa in angles {
            let start = std::time::Instant::now();
            let solved = match &meshed {
                Some(m) => run::solve_angle(m, &s, aoa),
                None => Err(CfdError::Diverged { aoa_deg: aoa, reason: "the mesh failed".into() }),
            };
            let (result, failed) = match solved {
                Ok(r) => (Some(r), None),
                Err(e) if e.is_machine() => return Err(e),
                Err(e) => (None, Some(e.to_string())),
            };
            let record = Record {
                hull: name.to_string(),
                physics: physics.name.to_string(),
                turbulence: s.turbulence.name().to_string(),
                mesh_level: s.mesh.name.to_string(),
                inlet_tu: s.inlet_tu,
                re: s.flow.reynolds(s.refs.length),
                cells: meshed.as_ref().map_or(0, |m| m.cells),
                layers: meshed.as_ref().and_then(|m| m.layers),
                aoa_deg: aoa,
                result,
                failed,
                mesh_seconds,
                solve_seconds: start.elapsed().as_secs_f64(),
                design_round: self.design_rounds.iter().find(|(n, _)| n == name).map(|(_, r)| *r),
            };
            write(&record)?;
            progress(&progress_line(&record));
            mesh_seconds = 0.0;
            if self.keep.iter().any(|k| k == name) {
                // The kept case holds the last angle's fields; each angle's own copy is saved.
                let saved = self.work.join(format!("{name}-{}-{aoa}", physics.name));
                crate::keep::save_case(&dir, &saved)?;
            }
        }
        std::fs::remove_dir_all(&dir)?;
        Ok(())
    }
}

fn progress_line(r: &Record) -> String {
    match &r.result {
        Some(a) => format!(
            "{} {} {} deg: cd {:.4} cl {:.4} L/D {:.2}{}, {} cells, {:.0} s",
            r.hull,
            r.physics,
            r.aoa_deg,
            a.cd,
            a.cl,
            a.cl / a.cd,
            if a.converged { "" } else { " (not settled)" },
            r.cells,
            r.mesh_seconds + r.solve_seconds
        ),
        None => format!("{} {} {} deg: failed: {}", r.hull, r.physics, r.aoa_deg, r.failed.as_deref().unwrap_or("")),
    }
}

/// Spearman's rank correlation of two equally long series (average ranks for ties); `None`
/// under three values.
pub fn rank_correlation(a: &[f64], b: &[f64]) -> Option<f64> {
    if a.len() != b.len() || a.len() < 3 {
        return None;
    }
    fn ranks(v: &[f64]) -> Vec<f64> {
        let mut idx: Vec<usize> = (0..v.len()).collect();
        idx.sort_by(|&i, &j| v[i].total_cmp(&v[j]));
        let mut r = vec![0.0; v.len()];
        let mut i = 0;
        while i < idx.len() {
            let mut j = i;
            while j + 1 < idx.len() && v[idx[j + 1]] == v[idx[i]] {
                j += 1;
            }
            for k in i..=j {
                r[idx[k]] = (i + j) as f64 / 2.0;
            }
            i = j + 1;
        }
        r
    }
    let (ra, rb) = (ranks(a), ranks(b));
    let n = ra.len() as f64;
    let mean = (n - 1.0) / 2.0;
    let cov: f64 = ra.iter().zip(&rb).map(|(x, y)| (x - mean) * (y - mean)).sum();
    let var = |r: &[f64]| r.iter().map(|x| (x - mean).powi(2)).sum::<f64>();
    let d = (var(&ra) * var(&rb)).sqrt();
    (d > 0.0).then(|| cov / d)
}

/// The study's markdown: one row per (hull, angle) with each physics' Cd, Cl, Cm, L/D and cost,
/// the transitional physics' L/D against SST's, and the rank correlation of L/D across hulls.
pub fn table(records: &[Record]) -> String {
    use std::fmt::Write as _;
    let find = |hull: &str, physics: &str, aoa: f64| {
        records.iter().rev().find(|r| r.hull == hull && r.physics == physics && (r.aoa_deg - aoa).abs() < 1e-9)
    };
    let mut hulls: Vec<&str> = Vec::new();
    let mut angles: Vec<f64> = Vec::new();
    for r in records {
        if !hulls.contains(&r.hull.as_str()) {
            hulls.push(&r.hull);
        }
        if !angles.contains(&r.aoa_deg) {
            angles.push(r.aoa_deg);
        }
    }
    angles.sort_by(f64::total_cmp);
    let ld = |r: Option<&Record>| r.and_then(|r| r.result.as_ref()).filter(|a| a.converged).map(|a| a.cl / a.cd);
    let cell = |r: Option<&Record>| match r {
        None => "-".to_string(),
        Some(r) => match &r.result {
            None => "failed".to_string(),
            Some(a) => format!(
                "{:.4} / {:.4} / {:.4} / {:.2}{}",
                a.cd,
                a.cl,
                a.cm,
                a.cl / a.cd,
                if a.converged { "" } else { " (not settled)" }
            ),
        },
    };
    let mut t = String::from(
        "| hull | AoA | SST fine: Cd / Cl / Cm / L/D | SSTLM wall | laminar wall | L/D SSTLM vs SST | L/D SSTLM at Tu 1 % vs SST | L/D laminar vs SST | SSTLM transition x/L upper / lower (turbulent faces) | SSTLM y+ max / mean (faces at y+ <= 1) | SSTLM layers (of asked) | s per angle SST / SSTLM / laminar |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    let vs = |x: Option<f64>, base: Option<f64>| match (x, base) {
        (Some(x), Some(b)) => format!("{:+.1} %", 100.0 * (x - b) / b.abs()),
        _ => "-".to_string(),
    };
    for hull in &hulls {
        for &aoa in &angles {
            let [sst, lm, lm1, lam] = ["sst", "sstlm", "sstlm-tu1", "laminar"].map(|p| find(hull, p, aoa));
            // Hulls run at angles of their own (an optimum at its design angle) leave gaps.
            if [sst, lm, lm1, lam].iter().all(Option::is_none) {
                continue;
            }
            let y = lm.and_then(|r| r.result.as_ref()).and_then(|a| a.y_plus).map_or("-".into(), |y| {
                let under = y.under_one.map_or(String::new(), |f| format!(" ({:.0} %)", 100.0 * f));
                format!("{:.1} / {:.2}{under}", y.max, y.mean)
            });
            let at = |x: Option<f64>| x.map_or("laminar".to_string(), |x| format!("{x:.2}"));
            let line = lm.and_then(|r| r.result.as_ref()).and_then(|a| a.transition).map_or("-".into(), |t| {
                format!("{} / {} ({:.0} %)", at(t.upper), at(t.lower), 100.0 * t.turbulent_faces)
            });
            let layers = lm.and_then(|r| r.layers).map_or("-".into(), |l| {
                format!("{:.1} of {} ({:.0} % thickness)", l.mean_layers, l.asked, l.thickness_percent)
            });
            let cost = [sst, lm, lam]
                .map(|r| r.map_or("-".into(), |r| format!("{:.0}", r.mesh_seconds + r.solve_seconds)))
                .join(" / ");
            let _ = writeln!(
                t,
                "| {hull} | {aoa} | {} | {} | {} | {} | {} | {} | {line} | {y} | {layers} | {cost} |",
                cell(sst),
                cell(lm),
                cell(lam),
                vs(ld(lm), ld(sst)),
                vs(ld(lm1), ld(sst)),
                vs(ld(lam), ld(sst))
            );
        }
    }
    // SSTLM is the reference: does each cheaper physics order the hulls as it does?
    for (other, name) in [("sst", "SST"), ("laminar", "laminar")] {
        let _ = writeln!(t, "\nRank correlation (Spearman) of L/D across the hulls, SSTLM against {name}:");
        for &aoa in &angles {
            let pairs: Vec<(f64, f64)> =
                hulls.iter().filter_map(|h| Some((ld(find(h, other, aoa))?, ld(find(h, "sstlm", aoa))?))).collect();
            let (a, b): (Vec<f64>, Vec<f64>) = pairs.iter().copied().unzip();
            let rho = rank_correlation(&a, &b).map_or("- (under 3 hulls in both)".into(), |r| format!("{r:.2}"));
            let _ = writeln!(t, "- {aoa} deg: {rho} over {} hulls", pairs.len());
        }
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rank_correlation_is_one_for_the_same_order_and_minus_one_reversed() {
        let a = [1.0, 2.0, 3.0, 4.0];
        assert!((rank_correlation(&a, &[10.0, 20.0, 30.0, 40.0]).unwrap() - 1.0).abs() < 1e-12);
        assert!((rank_correlation(&a, &[4.0, 3.0, 2.0, 1.0]).unwrap() + 1.0).abs() < 1e-12);
        let r = rank_correlation(&a, &[1.0, 3.0, 2.0, 4.0]).unwrap();
        assert!((r - 0.8).abs() < 1e-12, "{r}");
        assert_eq!(rank_correlation(&a[..2], &a[..2]), None);
    }

    #[test]
    fn a_torn_last_line_is_skipped() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("study.jsonl");
        let r = Record {
            hull: "seaglider".into(),
            physics: "sst".into(),
            turbulence: "kOmegaSST".into(),
            mesh_level: "fine".into(),
            inlet_tu: 0.005,
            re: 2.5e5,
            cells: 58000,
            layers: None,
            aoa_deg: 5.0,
            result: None,
            failed: Some("x".into()),
            mesh_seconds: 1.0,
            solve_seconds: 2.0,
            design_round: None,
        };
        let line = serde_json::to_string(&r).unwrap();
        std::fs::write(&path, format!("{line}\n{}", &line[..line.len() / 2])).unwrap();
        let back = read_records(&path).unwrap();
        assert_eq!(back.len(), 1);
        // A study run on this file ends the torn line before its first record (no hull, so
        // nothing to run: only the repair).
        let study = Study {
            hulls: &[],
            angles: &[5.0],
            physics: &PHYSICS,
            flow: Flow::default(),
            out: &path,
            work: dir.path(),
            keep: &[],
            workers: 1,
            design_rounds: &[],
        };
        study.run(&|_| {}).unwrap();
        std::fs::OpenOptions::new()
            .append(true)
            .open(&path)
            .unwrap()
            .write_all(format!("{line}\n").as_bytes())
            .unwrap();
        assert_eq!(read_records(&path).unwrap().len(), 2, "a record after a torn line was lost");
        assert_eq!(back[0].hull, "seaglider");
        assert!(table(&back).contains("| seaglider | 5 | failed |"));
    }
}
