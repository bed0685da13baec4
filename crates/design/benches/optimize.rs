//! One optimisation per Table I angle on the shipped model, against the best of ten runs with
//! ten times the budget (and ten times the restarts): the figures the optimiser issue asks for.
//! Prints, asserts nothing.
//! Run: `cargo bench -p glidewright-design --bench optimize [-- AOA...]` (default 0 4 6 9).
use std::time::Instant;

use glidewright_design::{optimize, DesignSpace, Objective, OptimizeOptions};
use glidewright_hull::{Library, ShapeSpace};
use glidewright_surrogate::Surrogate;

fn main() {
    std::env::set_var("RAYON_NUM_THREADS", "1");
    let mut angles: Vec<f64> = std::env::args().skip(1).filter_map(|a| a.parse().ok()).collect();
    if angles.is_empty() {
        angles = vec![0.0, 4.0, 6.0, 9.0];
    }
    // GLIDEWRIGHT_MODELS=DIR/ measures another model (a candidate before it ships).
    let models = std::env::var("GLIDEWRIGHT_MODELS")
        .unwrap_or_else(|_| concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/").to_string());
    let json = std::fs::read_to_string(format!("{models}surrogate.json")).expect("a shipped model");
    let weights = std::fs::read(format!("{models}surrogate.safetensors")).expect("a shipped model");
    let surrogate = Surrogate::from_bytes(&json, &weights).expect("the shipped model loads");
    let design = DesignSpace::new(ShapeSpace::default(), &Library::shipped().unwrap());
    let default = OptimizeOptions::default();
    let long = OptimizeOptions {
        max_evals: 10 * default.max_evals,
        restarts: 10 * default.restarts.max(1),
        ..default.clone()
    };

    for aoa in angles {
        let objective = Objective::Aoa(aoa);
        let mut times = Vec::new();
        let mut result = None;
        for _ in 0..5 {
            let t0 = Instant::now();
            let o = optimize(&design, &surrogate, objective, default.clone()).unwrap();
            times.push(t0.elapsed().as_secs_f64());
            result = Some(o);
        }
        times.sort_by(f64::total_cmp);
        let o = result.unwrap();
        let mut best = f64::NEG_INFINITY;
        let t0 = Instant::now();
        for seed in 1..=10 {
            let r =
                optimize(&design, &surrogate, objective, OptimizeOptions { seed: 100 + seed, ..long.clone() }).unwrap();
            best = best.max(r.objective);
        }
        let long_seconds = t0.elapsed().as_secs_f64();
        println!(
            "{aoa} deg: default run objective {:.4} (L/D {:.4}) in {} evaluations, median {:.3} s (min {:.3}, max {:.3}) over 5 runs; \
             best of 10 runs with 10x the budget ({} evaluations each, {long_seconds:.1} s): {best:.4}; the default run reaches {:.2} % of it",
            o.objective,
            o.prediction.ld,
            o.evals,
            times[2],
            times[0],
            times[4],
            long.max_evals,
            100.0 * o.objective / best
        );
    }
}
