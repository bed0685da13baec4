//! Where a run is, for a person watching: the stage, the angle, the iteration and the present
//! coefficients. The runs call a [`Progress`] as they go and never wait on it; the CLI draws it
//! as a progress line (indicatif), hidden when its stderr is not a terminal.

use std::path::PathBuf;
use std::sync::Arc;

/// What a run is doing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Stage {
    /// Meshing the hull (blockMesh, snappyHexMesh, checkMesh).
    Meshing,
    /// Solving one angle; `retry`: again, with stronger under-relaxation, after a divergence.
    Solving {
        /// The angle of attack, deg.
        aoa_deg: f64,
        /// Whether this is the retry.
        retry: bool,
    },
}

/// Receives a run's progress (from the solver's thread; implementations must be quick).
pub trait Progress: Send + Sync {
    /// A new stage began.
    fn stage(&self, stage: Stage);
    /// The solver wrote iteration `iteration` of the angle being solved, with these coefficients.
    fn iteration(&self, iteration: usize, cd: f64, cl: f64);
}

/// What a run of one hull leaves beside its results.
#[derive(Clone, Default)]
pub struct HullOptions {
    /// Keep each solved angle as a case of its own here ([`crate::keep`]).
    pub keep: Option<PathBuf>,
    /// Report the run's progress here.
    pub progress: Option<Arc<dyn Progress>>,
}

impl std::fmt::Debug for HullOptions {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("HullOptions").field("keep", &self.keep).field("progress", &self.progress.is_some()).finish()
    }
}

impl HullOptions {
    /// Keeps the solved angles in `keep`, if given; no progress.
    pub fn keeping(keep: Option<PathBuf>) -> HullOptions {
        HullOptions { keep, progress: None }
    }

    /// Reports `stage`, if anyone watches.
    pub(crate) fn stage(&self, stage: Stage) {
        if let Some(progress) = &self.progress {
            progress.stage(stage);
        }
    }
}
