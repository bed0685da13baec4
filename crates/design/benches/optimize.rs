//! One optimisation at one angle on the shipped model, against the best of ten runs with ten
//! times the budget: the figures the optimiser issue asks for. Prints, asserts nothing.
//! Run: `cargo bench -p glidewright-design --bench optimize [-- AOA]`.
use std::time::Instant;

use glidewright_design::{optimize, DesignSpace, Objective, OptimizeOptions};
use glidewright_hull::{Library, ShapeSpace};
use glidewright_surrogate::Surrogate;

fn main() {
    std::env::set_var("RAYON_NUM_THREADS", "1");
    let aoa: f64 = std::env::args().skip(1).find_map(|a| a.parse().ok()).unwrap_or(9.0);
    let models = concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/");
    let json = std::fs::read_to_string(format!("{models}surrogate.json")).expect("a shipped model");
    let weights = std::fs::read(format!("{models}surrogate.safetensors")).expect("a shipped model");
    let surrogate = Surrogate::from_bytes(&json, &weights).expect("the shipped model loads");
    let design = DesignSpace::new(ShapeSpace::default(), &Library::shipped().unwrap());
    let objective = Objective::Aoa(aoa);
    let default = OptimizeOptions::default();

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
    println!(
        "default optimisation at {aoa} deg: objective {:.4} (L/D {:.4}) in {} evaluations, median {:.3} s (min {:.3}, max {:.3}) over 5 runs",
        o.objective, o.prediction.ld, o.evals, times[2], times[0], times[4]
    );

    let long = OptimizeOptions { max_evals: 10 * default.max_evals, restarts: 10 * default.restarts.max(1), ..default.clone() };
    let mut best = f64::NEG_INFINITY;
    let t0 = Instant::now();
    for seed in 1..=10 {
        let r = optimize(&design, &surrogate, objective, OptimizeOptions { seed: 100 + seed, ..long.clone() }).unwrap();
        best = best.max(r.objective);
    }
    println!(
        "best of 10 runs with 10x the budget ({} evaluations each): objective {best:.4} ({:.1} s); default run reaches {:.2} % of it",
        long.max_evals,
        t0.elapsed().as_secs_f64(),
        100.0 * o.objective / best
    );
}
