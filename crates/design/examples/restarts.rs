//! How to restart: IPOP (the population doubling every restart) against local restarts with
//! the first run's population, and the latter with and without the gradient polish, on the
//! shipped model at the Table I angles, three seeds each.
//! Prints each run's objective (cautious L/D) as a percentage of the best any run found.
//! Run: `cargo run --release -p glidewright-design --example restarts`.
use glidewright_design::{optimize, DesignSpace, Objective, OptimizeOptions};
use glidewright_hull::{Library, ShapeSpace};
use glidewright_surrogate::Surrogate;

fn main() {
    let models = concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/");
    let json = std::fs::read_to_string(format!("{models}surrogate.json")).expect("a shipped model");
    let weights = std::fs::read(format!("{models}surrogate.safetensors")).expect("a shipped model");
    let surrogate = Surrogate::from_bytes(&json, &weights).expect("the shipped model loads");
    let design = DesignSpace::new(ShapeSpace::default(), &Library::shipped().expect("the shipped library"));
    let local = OptimizeOptions::default();
    let variants = [
        ("IPOP, 4 restarts, sigma0 1, no polish", OptimizeOptions { ipop: true, restarts: 4, sigma0: 1.0, polish: false, ..local.clone() }),
        ("local, 9 restarts, sigma0 0.5, no polish", OptimizeOptions { polish: false, ..local.clone() }),
        ("local, 9 restarts, sigma0 0.5, polish (default)", local),
    ];
    for aoa in [0.0, 4.0, 6.0, 9.0] {
        let runs: Vec<Vec<f64>> = variants
            .iter()
            .map(|(_, o)| (1..=3).map(|seed| optimize(&design, &surrogate, Objective::Aoa(aoa), OptimizeOptions { seed, ..o.clone() }).unwrap().objective).collect())
            .collect();
        let best = runs.iter().flatten().copied().fold(f64::MIN, f64::max);
        println!("{aoa} deg (best objective {best:.4}):");
        for ((name, _), r) in variants.iter().zip(&runs) {
            let pct: Vec<String> = r.iter().map(|v| format!("{:.1} %", 100.0 * v / best)).collect();
            println!("  {name:48} {}", pct.join("  "));
        }
    }
}
