//! The CFD runs' progress as lines on stderr (indicatif): the stage, the angle, the iteration
//! and the present coefficients, redrawn in place; hidden when stderr is not a terminal, so logs
//! and pipes get the runs' own lines only.

use std::sync::{Arc, Mutex};
use std::time::Duration;

use glidewright_cfd::{HullOptions, Progress, Stage};
use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};

/// One run's line.
struct Line {
    bar: ProgressBar,
    /// What the line is about (the hull, the sphere case).
    name: String,
    /// The stage now: the iterations are of its angle.
    stage: Mutex<Stage>,
}

impl Line {
    fn new(bar: ProgressBar, name: &str) -> Line {
        Line { bar, name: name.to_string(), stage: Mutex::new(Stage::Meshing) }
    }

    /// `NAME: ANGLE deg` (with the retry said), or `NAME: meshing ...`.
    fn head(&self, stage: Stage) -> String {
        match stage {
            Stage::Meshing => format!("{}: meshing (blockMesh, snappyHexMesh, checkMesh)", self.name),
            Stage::Solving { aoa_deg, retry: false } => format!("{}: {aoa_deg} deg", self.name),
            Stage::Solving { aoa_deg, retry: true } => {
                format!("{}: {aoa_deg} deg, again with stronger under-relaxation", self.name)
            }
        }
    }
}

impl Progress for Line {
    fn stage(&self, stage: Stage) {
        *self.stage.lock().unwrap_or_else(|e| e.into_inner()) = stage;
        self.bar.set_message(self.head(stage));
    }

    fn iteration(&self, iteration: usize, cd: f64, cl: f64) {
        let stage = *self.stage.lock().unwrap_or_else(|e| e.into_inner());
        self.bar.set_message(format!("{}: iteration {iteration}, Cd {cd:.4}, Cl {cl:.4}", self.head(stage)));
    }
}

fn spinner(bar: ProgressBar) -> ProgressBar {
    bar.set_style(ProgressStyle::with_template("{spinner} {elapsed:>4} {msg}").expect("a valid template"));
    bar.enable_steady_tick(Duration::from_millis(200));
    bar
}

/// Options that keep the solved angles in `keep` and draw the run of `name` on stderr.
pub fn hull_options(name: &str, keep: Option<std::path::PathBuf>) -> (HullOptions, ProgressBar) {
    let bar = spinner(ProgressBar::with_draw_target(None, ProgressDrawTarget::stderr()));
    (HullOptions { keep, progress: Some(Arc::new(Line::new(bar.clone(), name))) }, bar)
}

/// Lines for runs side by side (the sphere's parallel cases): one per run, under one another.
pub struct Lines(MultiProgress);

impl Lines {
    /// Lines on stderr (none drawn when it is not a terminal).
    pub fn new() -> Lines {
        Lines(MultiProgress::with_draw_target(ProgressDrawTarget::stderr()))
    }

    /// The options of one more run, `name`, drawn on a line of its own.
    pub fn hull_options(&self, name: &str) -> (HullOptions, ProgressBar) {
        let bar = spinner(self.0.add(ProgressBar::new_spinner()));
        (HullOptions { keep: None, progress: Some(Arc::new(Line::new(bar.clone(), name))) }, bar)
    }
}
