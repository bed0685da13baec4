//! The recipe study (feature `train`): every training choice measured on the same folds by
//! shape over the shapes outside the lockbox, side by side in one table, with kNN, ridge and a
//! Gaussian process beside the network. What wins on L/D error and R^2, within the speed
//! limits (the multiply-adds per evaluation column), becomes `glidewright train`'s default.
//!
//! No IO here: the caller keeps each variant's [`Outcome`] (serde) so a killed study resumes,
//! and writes the table [`markdown`] renders.

use std::fmt::Write as _;

use serde::{Deserialize, Serialize};

use crate::train::{self, Sample, Schedule, Scores, TrainOptions};
use crate::{SurrogateError, INPUTS, OUTPUTS};

/// What a variant trains.
#[derive(Clone, Debug)]
pub enum Model {
    /// The ensemble, with these options.
    Network(TrainOptions),
    /// k nearest neighbours at the same angle.
    Knn,
    /// Ridge regression.
    Ridge,
    /// A Gaussian process ([`train::Gp`]).
    Gp,
}

/// One row of the study.
#[derive(Clone, Debug)]
pub struct Variant {
    /// Short name (the cache key with the data's hash).
    pub name: &'static str,
    /// What differs from the default recipe.
    pub change: String,
    /// What it trains.
    pub model: Model,
}

/// The study's rows: the default recipe, one change at a time from it, and the baselines.
pub fn variants(default: &TrainOptions) -> Vec<Variant> {
    let net = |name: &'static str, change: &str, o: TrainOptions| Variant {
        name,
        change: change.into(),
        model: Model::Network(o),
    };
    let d = || default.clone();
    vec![
        net("default", "the default recipe", d()),
        if default.hull_features {
            net("no-hull-features", "without the hull's shape features", TrainOptions { hull_features: false, ..d() })
        } else {
            net("hull-features", "+ the hull's shape features as inputs", TrainOptions { hull_features: true, ..d() })
        },
        net("wd-1e-3", "weight decay 1e-3", TrainOptions { weight_decay: 1e-3, ..d() }),
        net("epochs-400", "400 epochs", TrainOptions { epochs: 400, ..d() }),
        net("lr-0.03", "peak learning rate 0.03", TrainOptions { lr: 0.03, ..d() }),
        net("width-128", "hidden 128 x 3", TrainOptions { hidden: vec![128; 3], ..d() }),
        Variant {
            name: "knn",
            change: "baseline: mean of the 5 nearest shapes at the angle".into(),
            model: Model::Knn,
        },
        Variant {
            name: "ridge",
            change: "baseline: ridge regression (AoA^2, AoA^3 terms)".into(),
            model: Model::Ridge,
        },
        Variant { name: "gp", change: "baseline: Gaussian process (ln Cd, Cl, Cm)".into(), model: Model::Gp },
        net("members-3", "3 members", TrainOptions { members: 3, ..d() }),
        net("constant", "constant rate after the warm-up", TrainOptions { schedule: Schedule::Constant, ..d() }),
        net("linear-cd", "learns Cd, not ln Cd", TrainOptions { log_cd: !default.log_cd, ..d() }),
        net("wd-1e-2", "weight decay 1e-2", TrainOptions { weight_decay: 1e-2, ..d() }),
        net("batch-64", "batch 64 (twice the steps)", TrainOptions { batch: 64, ..d() }),
        net("depth-4", "hidden 64 x 4", TrainOptions { hidden: vec![64; 4], ..d() }),
        net("members-8", "8 members", TrainOptions { members: 8, ..d() }),
        net("epochs-800", "800 epochs", TrainOptions { epochs: 800, ..d() }),
        net("ld-loss-1", "+ 1 x the MSE of Cl/Cd in the loss", TrainOptions { ld_loss: 1.0, ..d() }),
        net("ld-loss-0.3", "+ 0.3 x the MSE of Cl/Cd in the loss", TrainOptions { ld_loss: 0.3, ..d() }),
        net("ld-loss-0.1", "+ 0.1 x the MSE of Cl/Cd in the loss", TrainOptions { ld_loss: 0.1, ..d() }),
        net("ld-loss-3", "+ 3 x the MSE of Cl/Cd in the loss", TrainOptions { ld_loss: 3.0, ..d() }),
        net(
            "ld-loss-0.3-epochs-400",
            "+ 0.3 x the MSE of Cl/Cd in the loss, 400 epochs",
            TrainOptions { ld_loss: 0.3, epochs: 400, ..d() },
        ),
        net(
            "ld-loss-0.3-epochs-800",
            "+ 0.3 x the MSE of Cl/Cd in the loss, 800 epochs",
            TrainOptions { ld_loss: 0.3, epochs: 800, ..d() },
        ),
        net(
            "ld-loss-1-epochs-400",
            "+ 1 x the MSE of Cl/Cd in the loss, 400 epochs",
            TrainOptions { ld_loss: 1.0, epochs: 400, ..d() },
        ),
        net(
            "ld-loss-0.3-epochs-400-features",
            "+ 0.3 x the MSE of Cl/Cd in the loss, 400 epochs, the hull's shape features",
            TrainOptions { ld_loss: 0.3, epochs: 400, hull_features: true, ..d() },
        ),
        net(
            "ld-loss-1-wd-1e-3",
            "+ 1 x the MSE of Cl/Cd in the loss, weight decay 1e-3",
            TrainOptions { ld_loss: 1.0, weight_decay: 1e-3, ..d() },
        ),
        net(
            "ld-loss-1-wd-1e-3-epochs-800",
            "+ 1 x the MSE of Cl/Cd in the loss, weight decay 1e-3, 800 epochs",
            TrainOptions { ld_loss: 1.0, weight_decay: 1e-3, epochs: 800, ..d() },
        ),
        net(
            "ld-loss-0.3-members-8",
            "+ 0.3 x the MSE of Cl/Cd in the loss, 8 members",
            TrainOptions { ld_loss: 0.3, members: 8, ..d() },
        ),
    ]
}

/// A variant's cross-validated result.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Outcome {
    /// [`Variant::name`].
    pub name: String,
    /// [`Variant::change`].
    pub change: String,
    /// Pooled over all folds.
    pub scores: Scores,
    /// Wall time of all folds (s).
    pub seconds: f64,
    /// Multiply-adds per evaluation of the shipped form (the ensemble's layers; for the hull
    /// features, their deformation as well); 0 where not a network.
    pub macs: usize,
}

/// Multiply-adds per evaluation of `model` ([`Outcome::macs`]): a count, not a measurement, so
/// a cached outcome takes it afresh.
pub fn multiply_adds(model: &Model) -> usize {
    match model {
        Model::Network(o) => network_macs(o),
        Model::Knn | Model::Ridge | Model::Gp => 0,
    }
}

/// Multiply-adds per evaluation of a network trained with `o`.
fn network_macs(o: &TrainOptions) -> usize {
    let inputs = INPUTS + if o.hull_features { glidewright_hull::FEATURES } else { 0 };
    let widths: Vec<usize> = std::iter::once(inputs).chain(o.hidden.iter().copied()).chain([OUTPUTS.len()]).collect();
    let layers: usize = widths.windows(2).map(|w| w[0] * w[1]).sum();
    // The features deform the half mesh (unfolded: the span's fold, which the shipped form
    // uses where the base shapes' span is known, costs less).
    let features = if o.hull_features { glidewright_hull::FeatureSpace::default().multiply_adds() } else { 0 };
    o.members * layers + features
}

/// Runs `v` over `folds` folds by shape (seed `seed`) of `samples` outside the lockbox.
pub fn run(samples: &[Sample], v: &Variant, folds: usize, seed: u64) -> Result<Outcome, SurrogateError> {
    let start = std::time::Instant::now();
    let scores = match &v.model {
        Model::Network(o) => {
            let cv = train::cross_validate(samples, &TrainOptions { seed, ..o.clone() }, folds)?;
            cv.scores.into_iter().next().map(|(_, s)| s).unwrap_or_default()
        }
        Model::Knn => train::cross_validate_with(samples, folds, seed, |tr, te| {
            te.iter().map(|s| train::knn_predict(tr, s, 5)).collect()
        }),
        Model::Ridge => train::cross_validate_with(samples, folds, seed, |tr, te| {
            let r = train::Ridge::fit(tr);
            te.iter().map(|s| r.predict(s)).collect()
        }),
        Model::Gp => train::cross_validate_with(samples, folds, seed, |tr, te| {
            let g = train::Gp::fit(tr);
            te.iter().map(|s| g.predict(s)).collect()
        }),
    };
    let seconds = start.elapsed().as_secs_f64();
    Ok(Outcome { name: v.name.into(), change: v.change.clone(), scores, seconds, macs: multiply_adds(&v.model) })
}

/// The study's table (`docs/data/recipe.md`).
pub fn markdown(outcomes: &[Outcome], command: &str, about: &str) -> String {
    let mut s = format!(
        "# The training recipe, measured\n\nGenerated by `{command}`. {about} Each row is one change from the default \
         recipe (or a baseline), cross-validated over the same folds by shape: every non-base shape outside the lockbox is \
         held out once and the figures pool all held-out rows. L/D error = mean |predicted - CFD L/D| / mean |CFD L/D|. \
         Multiply-adds: per evaluation, the speed cost (the default's is the budget the inference benchmarks meet).\n\n"
    );
    let angles: Vec<f64> =
        outcomes.first().map_or(Vec::new(), |o| o.scores.ld_error_by_angle.iter().map(|a| a.0).collect());
    let header: String = angles.iter().map(|a| format!(" {a} |")).collect();
    let _ = writeln!(
        s,
        "| variant | change | R^2 Cd | R^2 Cl | R^2 Cm | L/D error |{header} seconds | multiply-adds |\n|---|---|---|---|---|---|{}---|---|",
        "---|".repeat(angles.len())
    );
    for o in outcomes {
        let cells: String = angles
            .iter()
            .map(|a| {
                o.scores
                    .ld_error_by_angle
                    .iter()
                    .find(|e| e.0 == *a)
                    .map_or(" - |".into(), |e| format!(" {:.1} % |", 100.0 * e.1))
            })
            .collect();
        let sc = &o.scores;
        let macs = if o.macs > 0 { o.macs.to_string() } else { "-".into() };
        let _ = writeln!(
            s,
            "| {} | {} | {:.4} | {:.4} | {:.4} | {:.1} % |{cells} {:.0} | {macs} |",
            o.name,
            o.change,
            sc.r2[0],
            sc.r2[1],
            sc.r2[2],
            100.0 * sc.ld_error,
            o.seconds
        );
    }
    let rows: String = angles
        .iter()
        .zip(outcomes.first().map_or(&[][..], |o| &o.scores.ld_error_by_angle[..]))
        .map(|(a, e)| format!("{a} deg: {}", e.2))
        .collect::<Vec<_>>()
        .join(", ");
    let _ = writeln!(s, "\nHeld-out rows per angle: {rows}.");
    s
}
