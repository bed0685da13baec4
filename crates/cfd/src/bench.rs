//! The throughput benchmark behind `glidewright cfd bench`: the same shapes through one or more
//! versions of the pipeline ([`Pipeline`]), each version with its own workers, all at once, so
//! an A/B sees the same machine at the same time (this one's speed drifts by a third within
//! minutes, docs/cfd.md). Each version runs the data-set runner on its own copy of the manifest
//! into its own folder; the report compares their rows angle by angle and their rates.

use std::fmt::Write as _;
use std::path::Path;

use crate::case::Pipeline;
use crate::runner::{self, Manifest, RunOptions, RunnerError, ShapeJob};
use crate::table::{self, DataRow};

/// One version's run.
#[derive(Clone, Debug)]
pub struct VersionRun {
    /// The version.
    pub pipeline: Pipeline,
    /// Its workers (one core each).
    pub workers: usize,
    /// The rows it wrote, in the runner's order.
    pub rows: Vec<DataRow>,
    /// Jobs that gave no row.
    pub failures: usize,
    /// Wall time (s).
    pub seconds: f64,
}

impl VersionRun {
    /// (shape, angle) samples an hour with its workers.
    pub fn samples_per_hour(&self) -> f64 {
        self.rows.len() as f64 / self.seconds.max(1e-9) * 3600.0
    }

    /// Samples an hour per worker (a core).
    pub fn samples_per_core_hour(&self) -> f64 {
        self.samples_per_hour() / self.workers.max(1) as f64
    }

    fn row(&self, shape_id: &str, aoa_deg: f64) -> Option<&DataRow> {
        self.rows.iter().find(|r| r.shape_id == shape_id && (r.aoa_deg - aoa_deg).abs() < 1e-6)
    }
}

/// A benchmark's result: every version's run of the same shapes.
#[derive(Clone, Debug)]
pub struct Bench {
    /// The manifest's mesh level.
    pub mesh_level: String,
    /// Its iterations per try.
    pub iterations: usize,
    /// The shapes run, in order.
    pub shapes: Vec<String>,
    /// One run per version, in the order asked (the first is the baseline of the comparison).
    pub runs: Vec<VersionRun>,
}

/// The shapes a bench runs: those of `manifest` named by `ids` (any source), or, with none
/// named, `count` of its morphs and hull samples (what most of the data set is) after the first
/// `skip`, passing over the base shapes and the loop's designs.
pub fn pick_shapes(
    manifest: &Manifest,
    ids: &[String],
    skip: usize,
    count: usize,
) -> Result<Vec<ShapeJob>, RunnerError> {
    if ids.is_empty() {
        let picked: Vec<ShapeJob> = manifest
            .shapes
            .iter()
            .filter(|s| s.source == "morph" || s.source == "sample")
            .skip(skip)
            .take(count)
            .cloned()
            .collect();
        return match picked.is_empty() {
            true => Err(RunnerError::Manifest(format!("no morphs or samples past the first {skip}"))),
            false => Ok(picked),
        };
    }
    ids.iter()
        .map(|id| {
            manifest
                .shapes
                .iter()
                .find(|s| &s.id == id)
                .cloned()
                .ok_or_else(|| RunnerError::Manifest(format!("no shape '{id}'")))
        })
        .collect()
}

/// Runs `manifest`'s shapes through each of `pipelines` at once, `workers` workers each, in
/// folders under `dir` (which must not hold an earlier run's rows: the runner would resume
/// them). `progress` hears the runners' lines, each prefixed with its version.
pub fn run(
    manifest: &Manifest,
    pipelines: &[Pipeline],
    workers: usize,
    dir: &Path,
    progress: &(dyn Fn(&str) + Sync),
) -> Result<Bench, RunnerError> {
    manifest.check()?;
    if let Some(p) = pipelines.iter().enumerate().find_map(|(i, p)| pipelines[..i].contains(p).then_some(p)) {
        return Err(RunnerError::Manifest(format!("pipeline {p} is named twice: each version runs once")));
    }
    let runs = std::thread::scope(|scope| {
        let handles: Vec<_> = pipelines
            .iter()
            .map(|&pipeline| {
                scope.spawn(move || {
                    let m = Manifest { pipeline, ..manifest.clone() };
                    let folder = dir.join(format!("pipeline-{pipeline}"));
                    let opts = RunOptions {
                        out: folder.join("out"),
                        work: folder.join("work"),
                        workers,
                        slice: None,
                        max_jobs: None,
                        keep: None,
                    };
                    let summary =
                        runner::run_manifest(&m, &opts, &|line| progress(&format!("pipeline {pipeline}: {line}")))?;
                    Ok::<_, RunnerError>(VersionRun {
                        pipeline,
                        workers,
                        rows: table::read_rows_if_present(&opts.out.join("cfd.csv"))?,
                        failures: summary.failures,
                        seconds: summary.seconds,
                    })
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().expect("a bench runner panicked")).collect::<Result<Vec<_>, _>>()
    })?;
    Ok(Bench {
        mesh_level: manifest.mesh_level.clone(),
        iterations: manifest.iterations,
        shapes: manifest.shapes.iter().map(|s| s.id.clone()).collect(),
        runs,
    })
}

impl Bench {
    /// Markdown: each version's rate, then every angle of every shape, the versions after the
    /// first against it (a lift difference on the scale |Cl| + |Cd| of the baseline, so a lift
    /// near zero is not divided by zero).
    pub fn table(&self) -> String {
        let mut t = format!(
            "Mesh level {}, {} iterations per try; shapes: {}.\n\n",
            self.mesh_level,
            self.iterations,
            self.shapes.join(", ")
        );
        let _ = writeln!(t, "| pipeline | workers | samples | failures | seconds | samples per hour | per core-hour |");
        let _ = writeln!(t, "|---|---|---|---|---|---|---|");
        for r in &self.runs {
            let _ = writeln!(
                t,
                "| {} | {} | {} | {} | {:.0} | {:.1} | {:.1} |",
                r.pipeline,
                r.workers,
                r.rows.len(),
                r.failures,
                r.seconds,
                r.samples_per_hour(),
                r.samples_per_core_hour()
            );
        }
        let Some((base, others)) = self.runs.split_first() else { return t };
        let _ = writeln!(t);
        let mut head = String::from("| shape | AoA | cells | Cd | Cl | iterations | solve s |");
        let mut rule = String::from("|---|---|---|---|---|---|---|");
        for o in others {
            let _ = write!(head, " {p}: Cd | {p}: Cl | {p}: iterations | {p}: solve s |", p = o.pipeline);
            rule.push_str("---|---|---|---|");
        }
        let _ = writeln!(t, "{head}\n{rule}");
        let settled = |r: &DataRow| if r.converged { "" } else { " (unsettled)" };
        for b in &base.rows {
            let _ = write!(
                t,
                "| {} | {} | {} | {:.5} | {:.5} | {}{} | {:.1} |",
                b.shape_id,
                b.aoa_deg,
                b.cells,
                b.cd,
                b.cl,
                b.iterations,
                settled(b),
                b.solve_seconds
            );
            for o in others {
                match o.row(&b.shape_id, b.aoa_deg) {
                    Some(r) => {
                        let _ = write!(
                            t,
                            " {:+.2} % | {:+.2} % | {}{} | {:.1} |",
                            100.0 * (r.cd - b.cd) / b.cd.abs().max(1e-12),
                            100.0 * (r.cl - b.cl) / (b.cl.abs() + b.cd.abs()).max(1e-12),
                            r.iterations,
                            settled(r),
                            r.solve_seconds
                        );
                    }
                    None => t.push_str(" - | - | - | - |"),
                }
            }
            t.push('\n');
        }
        t
    }
}
