//! Reading the data set the runner writes (`cfd.csv`, `failures.csv`) and reporting on it.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::path::Path;

use glidewright_hull::PARAMS;

use crate::runner::{job_key, Manifest, RunnerError};

/// One row of `cfd.csv`, as the surrogate and `cfd reproduce` read it.
#[derive(Clone, Debug, PartialEq)]
pub struct DataRow {
    /// Shape id.
    pub shape_id: String,
    /// base / morph / sample / design / stl.
    pub source: String,
    /// Angle of attack (deg).
    pub aoa_deg: f64,
    /// Coefficients and their iteration spreads.
    pub cd: f64,
    /// See `cd`.
    pub cl: f64,
    /// See `cd`.
    pub cm: f64,
    /// See `cd`.
    pub cd_std: f64,
    /// See `cd`.
    pub cl_std: f64,
    /// See `cd`.
    pub cm_std: f64,
    /// Settled (see `AngleResult::converged`).
    pub converged: bool,
    /// Settled only on the robust retry.
    pub retried: bool,
    /// Iterations of the try that counted.
    pub iterations: usize,
    /// Cells of the mesh.
    pub cells: usize,
    /// Mesh level name.
    pub mesh_level: String,
    /// Physics model name.
    pub turbulence: String,
    /// simpleFoam iterations per try (the setting).
    pub iterations_per_try: usize,
    /// Freestream speed, density, viscosity.
    pub speed: f64,
    /// See `speed`.
    pub rho: f64,
    /// See `speed`.
    pub nu: f64,
    /// Seconds of meshing (this row's share) and solving.
    pub seconds: f64,
    /// The design vector (empty for an STL shape).
    pub params: Vec<f64>,
}

/// Reads `cfd.csv`. A last line without its newline (a row being appended, or torn by a kill
/// that the next runner start cuts off) is left out.
pub fn read_rows(path: &Path) -> Result<Vec<DataRow>, RunnerError> {
    let mut bytes = std::fs::read(path)?;
    bytes.truncate(bytes.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1));
    let mut reader = csv::Reader::from_reader(bytes.as_slice());
    let header: Vec<String> = reader.headers()?.iter().map(String::from).collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| RunnerError::Manifest(format!("{} has no column {name}", path.display())))
    };
    let [id, source, aoa, cd, cl, cm, cd_std, cl_std, cm_std, converged, retried, counted, cells, level, turb, iters, speed, rho, nu, mesh_s, solve_s] =
        [
            "shape_id",
            "source",
            "aoa_deg",
            "cd",
            "cl",
            "cm",
            "cd_std",
            "cl_std",
            "cm_std",
            "converged",
            "retried",
            "iterations",
            "cells",
            "mesh_level",
            "turbulence",
            "iterations_per_try",
            "speed",
            "rho",
            "nu",
            "mesh_seconds",
            "solve_seconds",
        ]
        .map(col);
    let p0 = col("p0")?;
    let mut rows = Vec::new();
    for (line, record) in reader.records().enumerate() {
        let r = record?;
        let bad = |what: &str| RunnerError::Manifest(format!("{} row {}: bad {what}", path.display(), line + 2));
        let f = |k: &Result<usize, RunnerError>, what: &str| -> Result<f64, RunnerError> {
            let k = *k.as_ref().map_err(|_| bad(what))?;
            r[k].parse::<f64>().map_err(|_| bad(what))
        };
        let s = |k: &Result<usize, RunnerError>| k.as_ref().map(|&k| r[k].to_string()).unwrap_or_default();
        let params = (p0..p0 + PARAMS)
            .filter_map(|k| r.get(k))
            .filter(|v| !v.is_empty())
            .map(|v| v.parse::<f64>().ok().filter(|x| x.is_finite()).ok_or_else(|| bad("design parameter")))
            .collect::<Result<Vec<f64>, _>>()?;
        rows.push(DataRow {
            shape_id: s(&id),
            source: s(&source),
            aoa_deg: f(&aoa, "aoa_deg")?,
            cd: f(&cd, "cd")?,
            cl: f(&cl, "cl")?,
            cm: f(&cm, "cm")?,
            cd_std: f(&cd_std, "cd_std")?,
            cl_std: f(&cl_std, "cl_std")?,
            cm_std: f(&cm_std, "cm_std")?,
            converged: s(&converged) == "true",
            retried: s(&retried) == "true",
            iterations: f(&counted, "iterations")? as usize,
            cells: f(&cells, "cells")? as usize,
            mesh_level: s(&level),
            turbulence: s(&turb),
            iterations_per_try: f(&iters, "iterations_per_try")? as usize,
            speed: f(&speed, "speed")?,
            rho: f(&rho, "rho")?,
            nu: f(&nu, "nu")?,
            seconds: f(&mesh_s, "mesh_seconds")? + f(&solve_s, "solve_seconds")?,
            params,
        });
    }
    Ok(rows)
}

/// [`read_rows`], or no rows if the file does not exist yet (a data set not started).
pub fn read_rows_if_present(path: &Path) -> Result<Vec<DataRow>, RunnerError> {
    if path.exists() {
        read_rows(path)
    } else {
        Ok(Vec::new())
    }
}

/// (shape_id, aoa_deg, stage, reason) of `failures.csv`.
pub fn read_failures(path: &Path) -> Result<Vec<(String, f64, String, String)>, RunnerError> {
    if !path.exists() {
        return Ok(Vec::new());
    }
    let mut reader = csv::Reader::from_path(path)?;
    let mut out = Vec::new();
    for r in reader.records() {
        let r = r?;
        out.push((r[0].to_string(), r[2].parse().unwrap_or(f64::NAN), r[3].to_string(), r[4].to_string()));
    }
    Ok(out)
}

/// The shapes with a row at each of `angles` (a failed job leaves a gap).
pub fn shapes_at_angles<'a>(rows: &'a [DataRow], angles: &[f64]) -> BTreeSet<&'a str> {
    let done: BTreeSet<_> = rows.iter().map(|r| job_key(&r.shape_id, r.aoa_deg)).collect();
    rows.iter()
        .map(|r| r.shape_id.as_str())
        .filter(|id| angles.iter().all(|&a| done.contains(&job_key(id, a))))
        .collect()
}

/// The coverage report (`models/dataset/README.md`): rows, shapes, angles, failures, CFD hours,
/// and how the shapes spread over the hull.
pub fn coverage_report(
    rows: &[DataRow],
    failures: &[(String, f64, String, String)],
    manifest: Option<&Manifest>,
) -> String {
    let mut s = String::from(
        "# The CFD data set\n\nGenerated by `glidewright cfd report` from `cfd.csv`, `failures.csv` and `manifest.json` in this\n\
         folder. Every row is one real OpenFOAM run (provenance columns: mesh level, cells, iterations, residuals,\n\
         solver, OpenFOAM version); the settings are described in `docs/cfd.md`.\n\n",
    );
    let shapes: BTreeSet<&str> = rows.iter().map(|r| r.shape_id.as_str()).collect();
    // The campaign's target counts shapes with a row at every one of the manifest's default angles;
    // the loop's designs run at their own angles and only count where they happen to cover them.
    let complete = manifest.map(|m| (shapes_at_angles(rows, &m.angles), &m.angles));
    let hours: f64 = rows.iter().map(|r| r.seconds).sum::<f64>() / 3600.0;
    let converged = rows.iter().filter(|r| r.converged).count();
    let _ = writeln!(s, "## Totals\n\n| | |\n|---|---|");
    let _ = writeln!(s, "| rows | {} ({} converged) |", rows.len(), converged);
    let _ = writeln!(s, "| shapes | {} |", shapes.len());
    let _ = writeln!(s, "| failed jobs | {} |", failures.len());
    let _ = writeln!(s, "| CFD time (sum over workers) | {hours:.2} h |");
    if let Some(m) = manifest {
        let jobs = m.jobs().count();
        let _ = writeln!(
            s,
            "| campaign progress | {} of {} jobs in the manifest ({:.1} %) |",
            rows.len() + failures.len(),
            jobs,
            100.0 * (rows.len() + failures.len()) as f64 / jobs.max(1) as f64
        );
        let _ = writeln!(
            s,
            "| shapes with a row at every campaign angle | {} |",
            complete.as_ref().map_or(0, |(done, _)| done.len())
        );
        let _ = writeln!(
            s,
            "| settings | mesh level {}, {} iterations per try, {}, U = {} m/s, nu = {:e} m^2/s |",
            m.mesh_level, m.iterations, m.turbulence, m.flow.speed, m.flow.nu
        );
    }
    let mut by_source: BTreeMap<&str, BTreeSet<&str>> = BTreeMap::new();
    for r in rows {
        by_source.entry(r.source.as_str()).or_default().insert(r.shape_id.as_str());
    }
    match &complete {
        Some((_, angles)) => {
            let angles: Vec<String> = angles.iter().map(|a| a.to_string()).collect();
            let _ = writeln!(
                s,
                "\n## Shapes by source\n\n| source | shapes | with a row at every campaign angle ({} deg) |\n|---|---|---|",
                angles.join(", ")
            );
        }
        None => {
            let _ = writeln!(s, "\n## Shapes by source\n\n| source | shapes |\n|---|---|");
        }
    }
    for (src, ids) in &by_source {
        match &complete {
            Some((done, _)) => {
                let n = ids.iter().filter(|id| done.contains(**id)).count();
                let _ = writeln!(s, "| {src} | {} | {n} |", ids.len());
            }
            None => {
                let _ = writeln!(s, "| {src} | {} |", ids.len());
            }
        }
    }
    let mut by_angle: BTreeMap<String, (usize, f64, f64)> = BTreeMap::new();
    for r in rows {
        let e = by_angle.entry(format!("{:>6.1}", r.aoa_deg)).or_insert((0, 0.0, f64::NEG_INFINITY));
        e.0 += 1;
        e.1 += r.cl / r.cd;
        e.2 = e.2.max(r.cl / r.cd);
    }
    let _ =
        writeln!(s, "\n## Rows by angle of attack\n\n| AoA (deg) | rows | mean L/D | best L/D |\n|---|---|---|---|");
    let mut angles: Vec<_> = by_angle.into_iter().collect();
    angles
        .sort_by(|a, b| a.0.trim().parse::<f64>().unwrap_or(0.0).total_cmp(&b.0.trim().parse::<f64>().unwrap_or(0.0)));
    for (a, (n, sum, best)) in angles {
        let _ = writeln!(s, "| {} | {n} | {:.2} | {best:.2} |", a.trim(), sum / n as f64);
    }
    // Spread: each shape's distance (design space, m) to its nearest other shape in the set.
    let mut vectors: BTreeMap<&str, &[f64]> = BTreeMap::new();
    for r in rows.iter().filter(|r| r.params.len() == PARAMS) {
        vectors.insert(&r.shape_id, &r.params);
    }
    let v: Vec<&[f64]> = vectors.values().copied().collect();
    if v.len() >= 2 {
        let mut nn: Vec<f64> = v
            .iter()
            .enumerate()
            .map(|(i, a)| {
                v.iter()
                    .enumerate()
                    .filter(|(j, _)| *j != i)
                    .map(|(_, b)| a.iter().zip(*b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>().sqrt())
                    .fold(f64::INFINITY, f64::min)
            })
            .collect();
        nn.sort_by(f64::total_cmp);
        let q = |f: f64| nn[((nn.len() - 1) as f64 * f).round() as usize];
        let _ = writeln!(
            s,
            "\n## Spread over the hull\n\nNearest-neighbour distance between the shapes' design vectors (Euclidean, metres of handle\n\
             offset): min {:.4}, median {:.4}, max {:.4}. Shapes are run in farthest-point order, so the\n\
             median falls as the set fills the hull.",
            q(0.0),
            q(0.5),
            q(1.0)
        );
    }
    if !failures.is_empty() {
        let mut reasons: BTreeMap<String, usize> = BTreeMap::new();
        for (_, _, stage, reason) in failures {
            // Group by what went wrong, not by the case-specific paths in the message.
            let short: String = reason.split(';').next().unwrap_or("").chars().take(90).collect();
            *reasons.entry(format!("{stage}: {short}")).or_default() += 1;
        }
        let _ = writeln!(s, "\n## Failures\n\n| count | stage: reason |\n|---|---|");
        for (r, n) in reasons {
            let _ = writeln!(s, "| {n} | {} |", r.replace('|', "/"));
        }
    }
    s
}

/// Why a stored row could not be run again.
#[derive(Debug, thiserror::Error)]
pub enum ReproduceError {
    /// An STL shape's row has no design vector to rebuild the hull from.
    #[error("row {0} has no design vector (an STL shape): reproduce it with cfd run")]
    NoDesignVector(String),
    /// The row names settings this pipeline does not have, or a hull it cannot build.
    #[error("row {shape_id}: {what}")]
    Row {
        /// The row's shape.
        shape_id: String,
        /// What is wrong.
        what: String,
    },
    /// The run itself failed.
    #[error(transparent)]
    Cfd(#[from] crate::run::CfdError),
}

/// The coefficients of one run of a row, and how the solver got there.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RowCoefficients {
    /// Drag coefficient.
    pub cd: f64,
    /// Lift coefficient.
    pub cl: f64,
    /// Pitching-moment coefficient.
    pub cm: f64,
    /// Spread of cd over the averaging window.
    pub cd_std: f64,
    /// Spread of cl.
    pub cl_std: f64,
    /// Settled.
    pub converged: bool,
    /// Settled only on the robust retry.
    pub retried: bool,
    /// Iterations of the try that counted.
    pub iterations: usize,
}

/// Relative differences of the rerun from the stored row, (new - stored) / |stored|.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CoefficientDifference {
    /// Of cd.
    pub cd: f64,
    /// Of cl.
    pub cl: f64,
    /// Of cm.
    pub cm: f64,
}

/// A stored row run again through the same pipeline with the same design vector and settings.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Reproduction {
    /// The row's shape.
    pub shape_id: String,
    /// Its angle of attack (deg).
    pub aoa_deg: f64,
    /// Cells of the new mesh.
    pub cells: usize,
    /// Cells the row records.
    pub stored_cells: usize,
    /// The rerun.
    pub new: RowCoefficients,
    /// The row.
    pub stored: RowCoefficients,
    /// The rerun against the row.
    pub relative_difference: CoefficientDifference,
    /// Wall time of the rerun (s).
    pub seconds: f64,
}

/// Runs `row` again in `dir`: its hull rebuilt from its design vector, its mesh level, physics,
/// fluid and iteration setting.
pub fn reproduce(row: &DataRow, dir: &Path, keep: Option<&Path>) -> Result<Reproduction, ReproduceError> {
    let bad = |what: String| ReproduceError::Row { shape_id: row.shape_id.clone(), what };
    if row.params.len() != PARAMS {
        return Err(ReproduceError::NoDesignVector(row.shape_id.clone()));
    }
    let hull = glidewright_hull::ShapeSpace::default()
        .deform(&row.params)
        .map_err(|e| bad(format!("the stored design vector: {e}")))?;
    let level =
        crate::MeshLevel::by_name(&row.mesh_level).ok_or_else(|| bad(format!("mesh level {}", row.mesh_level)))?;
    let turbulence = crate::case::Turbulence::by_name(&row.turbulence)
        .ok_or_else(|| bad(format!("physics model {}", row.turbulence)))?;
    let request = crate::case::CaseRequest {
        flow: crate::Flow { speed: row.speed, rho: row.rho, nu: row.nu },
        turbulence,
        iterations: row.iterations_per_try,
        inlet_tu: None,
    };
    let run = crate::run::run_hull(&hull, &request.settings(&hull, level), &[row.aoa_deg], dir, keep)?;
    let new = match run.angles.first() {
        Some(crate::AngleOutcome::Solved(a)) => RowCoefficients {
            cd: a.cd,
            cl: a.cl,
            cm: a.cm,
            cd_std: a.cd_std,
            cl_std: a.cl_std,
            converged: a.converged,
            retried: a.retried,
            iterations: a.iterations,
        },
        Some(crate::AngleOutcome::Failed { failed, .. }) => return Err(bad(format!("the rerun failed: {failed}"))),
        None => return Err(bad("the rerun ran no angle".into())),
    };
    let rel = |new: f64, stored: f64| (new - stored) / stored.abs().max(1e-12);
    Ok(Reproduction {
        shape_id: row.shape_id.clone(),
        aoa_deg: row.aoa_deg,
        cells: run.cells,
        stored_cells: row.cells,
        relative_difference: CoefficientDifference {
            cd: rel(new.cd, row.cd),
            cl: rel(new.cl, row.cl),
            cm: rel(new.cm, row.cm),
        },
        new,
        stored: RowCoefficients {
            cd: row.cd,
            cl: row.cl,
            cm: row.cm,
            cd_std: row.cd_std,
            cl_std: row.cl_std,
            converged: row.converged,
            retried: row.retried,
            iterations: row.iterations,
        },
        seconds: run.seconds,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(shape_id: &str, source: &str, aoa_deg: f64) -> DataRow {
        DataRow {
            shape_id: shape_id.into(),
            source: source.into(),
            aoa_deg,
            cd: 0.1,
            cl: 0.2,
            cm: 0.0,
            cd_std: 0.0,
            cl_std: 0.0,
            cm_std: 0.0,
            converged: true,
            retried: false,
            iterations: 100,
            cells: 1000,
            mesh_level: "fine".into(),
            turbulence: "kOmegaSST".into(),
            iterations_per_try: 300,
            speed: 0.25,
            rho: 1025.0,
            nu: 1.05e-6,
            seconds: 60.0,
            params: Vec::new(),
        }
    }

    #[test]
    fn a_shape_counts_only_with_every_campaign_angle() {
        let angles = [-30.0, 0.0, 5.0];
        let mut rows: Vec<DataRow> = angles.iter().map(|&a| row("full", "morph", a)).collect();
        rows.extend([row("gap", "sample", -30.0), row("gap", "sample", 5.0)]);
        // A design at its own angles, one of which is shared, with 5.0 written as 5.000000001.
        rows.extend([row("design", "design", 0.0), row("design", "design", 4.0)]);
        rows.extend([row("close", "morph", -30.0), row("close", "morph", 0.0), row("close", "morph", 5.000000001)]);
        let done = shapes_at_angles(&rows, &angles);
        assert_eq!(done, BTreeSet::from(["full", "close"]));
    }

    #[test]
    fn a_torn_last_row_is_left_out_and_a_garbled_parameter_refused() {
        let header = crate::runner::row_header();
        let line = |id: &str, p0: &str| {
            let cells: Vec<String> = header
                .iter()
                .map(|h| match h.as_str() {
                    "shape_id" => id.to_string(),
                    "p0" => p0.to_string(),
                    "source" | "mesh_level" | "turbulence" | "openfoam_version" => "x".into(),
                    "converged" | "retried" => "true".into(),
                    _ => "1".into(),
                })
                .collect();
            cells.join(",")
        };
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("cfd.csv");
        let whole = format!("{}\n{}\n{}\n", header.join(","), line("a", "0.5"), line("b", "0.25"));
        let torn = &line("c", "0.1")[..40];
        std::fs::write(&path, format!("{whole}{torn}")).unwrap();
        let rows = read_rows(&path).unwrap();
        assert_eq!(rows.iter().map(|r| r.shape_id.as_str()).collect::<Vec<_>>(), ["a", "b"]);
        assert_eq!(rows[1].params[0], 0.25);

        std::fs::write(&path, format!("{whole}{}\n", line("c", "0.1x"))).unwrap();
        let err = read_rows(&path).unwrap_err().to_string();
        assert!(err.contains("row 4") && err.contains("design parameter"), "{err}");
    }
}
