//! The lab's workflow over the data set, as a library the binary calls: training a surrogate
//! on a data set ([`training`]: its settled rows as samples, the model and report written
//! together, retraining when the set has grown), the optimise-verify-retrain loop's
//! bookkeeping ([`refine`]: rounds of design files, their manifest jobs, the report against
//! their CFD rows, the verified optima the page shows), optimal designs back through OpenFOAM
//! ([`verify`]) and what an optimum is held against ([`baselines`]: the base shapes' CFD rows at
//! its angle, those that hold the tube apart).
//!
//! It joins `glidewright-cfd` (the data set's rows and manifest), `glidewright-design` (design
//! files, the tube) and `glidewright-surrogate` (training); nothing below depends on it.
//!
//! **Invariant:** native only (it reads and writes the data set's files), and no command line:
//! no clap, no printing. It returns typed results and takes a `progress` callback where a step
//! is long; the `glidewright` binary parses arguments, calls it and prints.

pub mod baselines;
pub mod refine;
pub mod training;
pub mod verify;

use std::path::{Path, PathBuf};

/// Why a step of the lab's workflow could not be done.
#[derive(Debug, thiserror::Error)]
pub enum LabError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The data set's files or manifest.
    #[error(transparent)]
    Data(#[from] glidewright_cfd::runner::RunnerError),
    /// OpenFOAM could not be run (the machine, not a case).
    #[error(transparent)]
    Cfd(#[from] glidewright_cfd::run::CfdError),
    /// A design file that is not one.
    #[error("{path} is not a usable design: {source}")]
    Design {
        /// The file.
        path: PathBuf,
        /// Why.
        source: glidewright_design::DesignFileError,
    },
    /// An optima file that is not one.
    #[error("{path} is not an optima file: {source}")]
    Optima {
        /// The file.
        path: PathBuf,
        /// Why.
        source: serde_json::Error,
    },
    /// No model where one was expected.
    #[error("reading {path} (train one with `glidewright train`): {source}")]
    NoModel {
        /// The model's `surrogate.json`.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A model that does not load.
    #[error("the surrogate model in {path} is unusable: {source}")]
    Model {
        /// Its folder.
        path: PathBuf,
        /// Why.
        source: glidewright_surrogate::SurrogateError,
    },
    /// Training failed.
    #[error(transparent)]
    Surrogate(#[from] glidewright_surrogate::SurrogateError),
    /// Writing JSON failed.
    #[error(transparent)]
    Json(#[from] serde_json::Error),
    /// A request the data does not allow (the reason says which).
    #[error("{0}")]
    Refused(String),
}

/// The error of an IO step on `path`, for `map_err`.
fn io(path: &Path) -> impl Fn(std::io::Error) -> LabError + '_ {
    move |source| LabError::Io { path: path.to_path_buf(), source }
}
