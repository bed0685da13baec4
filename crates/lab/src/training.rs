//! Training a surrogate on a data set: its settled rows as samples, the model and its report
//! written beside each other, and whether the data set has grown enough to call for it.

use std::path::{Path, PathBuf};

use glidewright_cfd::table;
use glidewright_surrogate::train::{self, CrossValidation, Sample, Scores, TrainOptions};
use glidewright_surrogate::{fnv64, DataPhysics, DataSource, Surrogate};

use crate::{io, LabError};

/// A data set's settled rows as training samples, with where they came from.
pub struct TrainingSet {
    /// The settled rows with a design vector.
    pub samples: Vec<Sample>,
    /// Rows read (settled or not).
    pub rows: usize,
    /// The FNV-64 hash of the bytes the rows came from, and the physics they share.
    pub source: DataSource,
}

/// The converged rows of `data`'s cfd.csv (its first `rows` only, if given) as training
/// samples, with the row count, and the FNV-64 hash of the bytes they came from with the
/// physics the rows share (one data set is one physics; the runner refuses others).
pub fn training_set(data: &Path, rows: Option<usize>) -> Result<TrainingSet, LabError> {
    let csv = data.join("cfd.csv");
    let mut bytes = std::fs::read(&csv).map_err(io(&csv))?;
    let mut all = table::read_rows(&csv)?;
    if let Some(n) = rows {
        if n > all.len() {
            return Err(LabError::Refused(format!("--rows {n}: {} has only {} rows", csv.display(), all.len())));
        }
        // cfd.csv only grows at its end, so its first n rows are the data set as it was then,
        // and the hash of those bytes is the one a model trained on it then recorded.
        all.truncate(n);
        let end = bytes.iter().enumerate().filter(|(_, b)| **b == b'\n').nth(n).map_or(bytes.len(), |(i, _)| i + 1);
        bytes.truncate(end);
    }
    // Unsettled rows carry their spread as uncertainty; the surrogate learns from settled ones.
    let samples = all
        .iter()
        .filter(|r| r.converged && r.params.len() == glidewright_hull::PARAMS)
        .map(|r| Sample {
            shape_id: r.shape_id.clone(),
            params: r.params.clone(),
            aoa_deg: r.aoa_deg,
            target: [r.cd, r.cl, r.cm],
            base: r.source == "base",
        })
        .collect();
    let mut physics =
        all.iter().map(|r| DataPhysics { mesh_level: r.mesh_level.clone(), turbulence: r.turbulence.clone() });
    let first = physics.next();
    if let Some(other) = physics.find(|p| Some(p) != first.as_ref()) {
        return Err(LabError::Refused(format!(
            "{} mixes physics ({} at {} and {} at {}): train on one data set of one physics",
            csv.display(),
            first.as_ref().map_or("", |p| p.turbulence.as_str()),
            first.as_ref().map_or("", |p| p.mesh_level.as_str()),
            other.turbulence,
            other.mesh_level
        )));
    }
    Ok(TrainingSet { samples, rows: all.len(), source: DataSource { fnv64: fnv64(&bytes), physics: first } })
}

/// Loads `surrogate.json` and `surrogate.safetensors` from the folder `model`.
pub fn load_model(model: &Path) -> Result<Surrogate, LabError> {
    let json_path = model.join("surrogate.json");
    let json = std::fs::read_to_string(&json_path).map_err(|source| LabError::NoModel { path: json_path, source })?;
    let weights_path = model.join("surrogate.safetensors");
    let weights = std::fs::read(&weights_path).map_err(io(&weights_path))?;
    Surrogate::from_bytes(&json, &weights).map_err(|source| LabError::Model { path: model.to_path_buf(), source })
}

/// Whether a model that saw `had` converged rows is due for retraining on `now` rows.
pub fn grown_enough(had: usize, now: usize, fraction: f64) -> bool {
    had == 0 || now as f64 >= had as f64 * (1.0 + fraction)
}

/// What to train, and where the model goes.
pub struct TrainJob<'a> {
    /// Data-set folder (its cfd.csv).
    pub data: &'a Path,
    /// Its first rows only.
    pub rows: Option<usize>,
    /// The recipe.
    pub options: &'a TrainOptions,
    /// Cross-validation folds by shape for the report (0: none).
    pub folds: usize,
    /// Folder of `surrogate.json`, `surrogate.safetensors`, `surrogate-report.md` and
    /// `cross-validation.json`.
    pub out: &'a Path,
    /// The command line the report names.
    pub command: &'a str,
    /// Retrain only if the settled rows have grown by this fraction since the model in `out`.
    pub if_grown: Option<f64>,
}

/// What a [`train()`] did.
pub enum Training {
    /// The model in `out` was kept: the data set has not grown enough.
    Kept {
        /// Where.
        out: PathBuf,
        /// Settled rows the kept model saw, and the data set's now.
        had: usize,
        /// See `had`.
        now: usize,
        /// The growth asked for.
        fraction: f64,
    },
    /// A model was trained and written.
    Trained {
        /// The report (markdown), as written to `surrogate-report.md`.
        report: String,
        /// The lockbox's scores of the network.
        lockbox: Scores,
        /// The cross-validation, if folds were asked for.
        cross_validation: Option<CrossValidation>,
    },
}

impl std::fmt::Display for Training {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Training::Kept { out, had, now, fraction } => writeln!(
                f,
                "the model in {} saw {had} converged rows; the data set has {now} (+{:.1} %), under the +{:.0} % that \
                 calls for retraining: kept",
                out.display(),
                100.0 * (*now as f64 / *had as f64 - 1.0),
                100.0 * fraction
            ),
            Training::Trained { report, .. } => f.write_str(report),
        }
    }
}

/// Trains a model on `job.data` and writes it with its report into `job.out` (or keeps the
/// one there, see [`TrainJob::if_grown`]).
pub fn train(job: &TrainJob, progress: &dyn Fn(&str)) -> Result<Training, LabError> {
    let set = training_set(job.data, job.rows)?;
    if let Some(fraction) = job.if_grown {
        if !(fraction.is_finite() && fraction >= 0.0) {
            return Err(LabError::Refused(format!("--if-grown must be a fraction >= 0, not {fraction}")));
        }
        let had = load_model(job.out).map(|m| m.meta.dataset_rows).unwrap_or(0);
        if !grown_enough(had, set.samples.len(), fraction) {
            return Ok(Training::Kept { out: job.out.to_path_buf(), had, now: set.samples.len(), fraction });
        }
    }
    progress(&format!(
        "training on the {} settled rows outside the lockbox, of {} ...",
        train::outside_lockbox(&set.samples).len(),
        set.rows
    ));
    let mut t = train::train(&set.samples, job.options, &set.source)?;
    let cross_validation = match job.folds {
        0 => None,
        folds => {
            progress(&format!("cross-validating over {folds} folds ..."));
            Some(train::cross_validate(&set.samples, job.options, folds)?)
        }
    };
    // The flag is calibrated on the folds' held-out rows; without folds it keeps scale 1.
    if let Some((scale, score)) = cross_validation.as_ref().and_then(|cv| cv.flag_choice()) {
        t.calibrate_flag(scale, score);
    }
    let out = job.out;
    std::fs::create_dir_all(out).map_err(io(out))?;
    let write = |name: &str, bytes: &[u8]| std::fs::write(out.join(name), bytes).map_err(io(&out.join(name)));
    write("surrogate.safetensors", &t.safetensors)?;
    write("surrogate.json", t.json().as_bytes())?;
    let report = train::report(&t, job.options, set.rows, job.command, cross_validation.as_ref());
    write("surrogate-report.md", report.as_bytes())?;
    let figures = out.join("cross-validation.json");
    match &cross_validation {
        Some(cv) => write("cross-validation.json", serde_json::to_string_pretty(cv)?.as_bytes())?,
        // Figures of an earlier training would pass for this one's.
        None if figures.exists() => std::fs::remove_file(&figures).map_err(io(&figures))?,
        None => {}
    }
    let lockbox = network_scores(&t.scores).cloned().ok_or(LabError::Refused("no network scores".into()))?;
    Ok(Training::Trained { report, lockbox, cross_validation })
}

/// The network's among a report's scores (beside the baselines').
pub fn network_scores(scores: &[(String, Scores)]) -> Option<&Scores> {
    scores.iter().find(|(name, _)| name == "network").map(|(_, s)| s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_model_is_due_once_the_data_grew_by_the_fraction() {
        assert!(grown_enough(0, 10, 0.1), "a model from before the count is always due");
        assert!(!grown_enough(1000, 1099, 0.1));
        assert!(grown_enough(1000, 1100, 0.1));
    }

    #[test]
    fn the_first_rows_of_a_data_set_are_the_set_as_it_was_with_their_own_hash() {
        let data = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/dataset"));
        let all = training_set(data, None).unwrap();
        let first = training_set(data, Some(100)).unwrap();
        assert_eq!(first.rows, 100);
        assert!(first.samples.len() <= 100 && all.samples.len() > first.samples.len());
        assert_ne!(first.source.fnv64, all.source.fnv64);
        assert_eq!(first.source.physics, all.source.physics);
        let err = training_set(data, Some(all.rows + 1)).err().unwrap().to_string();
        assert!(err.contains("has only"), "{err}");
    }
}
