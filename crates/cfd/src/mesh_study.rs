//! The mesh study: hulls at several mesh levels and angles, each level's coefficients against
//! the finest's (docs/cfd.md, "Mesh study").

use std::fmt::Write as _;
use std::path::Path;

use glidewright_hull::TriMesh;
use serde::{Deserialize, Serialize};

use crate::case::CaseRequest;
use crate::run::{run_hull, CfdError, HullRun};
use crate::MeshLevel;

/// One (hull, level) of the study: what its JSON file holds, one per entry.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Record {
    /// The hull's name.
    pub shape: String,
    /// Its run at one level, every angle.
    pub result: HullRun,
}

/// Runs every hull at every level on `workers` threads, cases in `work`; `progress` hears of each
/// (hull, level) as it ends. The finest cases start first, so the longest run early. A level that
/// failed to mesh has no record (the table says so).
pub fn run(
    hulls: &[(String, TriMesh)],
    levels: &[MeshLevel],
    angles: &[f64],
    request: &CaseRequest,
    workers: usize,
    work: &Path,
    progress: &(dyn Fn(&str) + Sync),
) -> Vec<Record> {
    let mut jobs: Vec<(&str, &TriMesh, MeshLevel)> =
        hulls.iter().flat_map(|(name, hull)| levels.iter().map(move |&l| (name.as_str(), hull, l))).collect();
    // The pool takes from the back: finest last in the list.
    jobs.sort_by_key(|(_, _, l)| (l.surface_max, l.wall_layers));
    let jobs: Vec<_> = jobs.into_iter().enumerate().collect();
    let results = crate::run_parallel(jobs, workers, |(i, (name, hull, level))| {
        let r: Result<HullRun, CfdError> =
            run_hull(hull, &request.settings(hull, level), angles, &work.join(format!("case{i}")), &Default::default());
        match &r {
            Ok(v) => progress(&format!("{name} {}: {} cells, {:.0} s", level.name, v.cells, v.seconds)),
            Err(e) => progress(&format!("{name} {}: failed: {e}", level.name)),
        }
        r.ok().map(|result| Record { shape: name.to_string(), result })
    });
    results.into_iter().flatten().collect()
}

/// The study's table. Deviations are from the last of `levels` (the finest) of each shape; a
/// lift deviation is relative to |Cl| + |Cd| (the scale that matters for L/D), so a lift near
/// zero is not divided by zero.
pub fn table(records: &[Record], levels: &[MeshLevel]) -> String {
    let mut shapes: Vec<&str> = Vec::new();
    for r in records {
        if !shapes.contains(&r.shape.as_str()) {
            shapes.push(&r.shape);
        }
    }
    let mut table = String::from(
        "| shape | level | cells | AoA | Cd | Cl | Cm | L/D | Cd vs finest | Cl vs finest | L/D vs finest | s per angle |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for name in shapes {
        let of = |level: &MeshLevel| {
            records.iter().find(|r| r.shape == name && r.result.mesh_level == level.name).map(|r| &r.result)
        };
        let finest = levels.last().and_then(of);
        for level in levels {
            let Some(v) = of(level) else {
                let _ = writeln!(table, "| {name} | {} | failed | | | | | | | | | |", level.name);
                continue;
            };
            let n_angles = v.angles.len().max(1);
            let is_finest = finest.is_some_and(|f| std::ptr::eq(f, v));
            for (k, a) in v.angles.iter().enumerate() {
                let nan = (f64::NAN, f64::NAN, f64::NAN);
                let (cd, cl, cm) = a.solved().map_or(nan, |r| (r.cd, r.cl, r.cm));
                let reference = finest.and_then(|f| f.angles.get(k)).and_then(|a| a.solved());
                let (cd_ref, cl_ref) = reference.map_or((f64::NAN, f64::NAN), |r| (r.cd, r.cl));
                let dev = |x: f64, x_ref: f64, scale: f64| {
                    if is_finest {
                        "-".to_string()
                    } else {
                        format!("{:+.1} %", 100.0 * (x - x_ref) / scale)
                    }
                };
                let _ = writeln!(
                    table,
                    "| {name} | {} | {} | {} | {cd:.4} | {cl:.4} | {cm:.4} | {:.2} | {} | {} | {} | {:.0} |",
                    level.name,
                    v.cells,
                    a.aoa_deg(),
                    cl / cd,
                    dev(cd, cd_ref, cd_ref.abs()),
                    dev(cl, cl_ref, cl_ref.abs() + cd_ref.abs()),
                    dev(cl / cd, cl_ref / cd_ref, (cl_ref / cd_ref).abs().max(1.0)),
                    v.seconds / n_angles as f64,
                );
            }
        }
    }
    table
}
