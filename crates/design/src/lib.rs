//! The design layer of Glidewright: what a design vector means as a glider.
//!
//! Owns the joins between the lower crates that the lab (`glidewright` CLI) and the browser
//! both need, so that neither writes them twice: a design's hull mesh and reference
//! quantities (from `glidewright-hull`), its coefficients over AoA (from
//! `glidewright-surrogate`) and its mass properties with the paper's hardware, ready for the
//! dynamics (`glidewright-dynamics`); and the optimisation of a design over the convex hull
//! of the base shapes with the internal tube as a constraint (CMA-ES from
//! `glidewright-optim`, the surrogate as the objective); the design file ([`DesignRecord`]);
//! share links; the answer to one question to the model (`glidewright eval`'s line); and where the next CFD rows teach the surrogate the most (`acquire`).
//!
//! **Invariant:** compiles to wasm32; no IO, no threads, no native-only dependencies. Files,
//! command lines and the DOM stay in the CLI and web crates.

pub mod acquire;
mod blend;
mod eval;
mod glider;
mod optimize;
pub mod record;
mod share;

pub use eval::{covers, EvalAnswer, EvalError, EvalQuery, Evaluator};
pub use glider::{glider_for_design, DesignGlider, GliderError, TABLE_AOA_DEG};
pub use optimize::{
    optimize, tube_violation, DesignSpace, Generation, Objective, OptimizeError, OptimizeOptions, Optimizer, Optimum,
    RunSummary, Tube,
};
pub use record::{DesignFileError, DesignRecord, ModelStamp, OptimizerStamp, Predicted};
pub use share::{decode_link, encode_link, DesignLink, LinkError, LinkedDesign};
