//! How to share the budget between runs: IPOP (one run after another, the population doubling),
//! the race (successive halving, the default) without the polish, and the race with it, on the
//! shipped model at the Table I angles over ten seeds each. Prints each variant's mean and
//! worst objective (cautious L/D) as a percentage of the best any run found.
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
    let race = OptimizeOptions::default();
    let variants = [
        (
            "IPOP, 4 restarts, sigma0 1, no polish",
            OptimizeOptions { ipop: true, restarts: 4, sigma0: 1.0, polish: false, ..race.clone() },
        ),
        ("race of 10 runs, no polish", OptimizeOptions { polish: false, ..race.clone() }),
        ("race of 10 runs, polish (default)", race),
    ];
    for aoa in [0.0, 4.0, 6.0, 9.0] {
        let runs: Vec<Vec<f64>> = variants
            .iter()
            .map(|(_, o)| {
                (1..=10)
                    .map(|seed| {
                        optimize(&design, &surrogate, Objective::Aoa(aoa), OptimizeOptions { seed, ..o.clone() })
                            .unwrap()
                            .objective
                    })
                    .collect()
            })
            .collect();
        let best = runs.iter().flatten().copied().fold(f64::MIN, f64::max);
        println!("{aoa} deg (best objective {best:.4}):");
        for ((name, _), r) in variants.iter().zip(&runs) {
            let mean = r.iter().sum::<f64>() / r.len() as f64;
            let worst = r.iter().copied().fold(f64::MAX, f64::min);
            println!("  {name:40} mean {:.1} %, worst {:.1} %", 100.0 * mean / best, 100.0 * worst / best);
        }
    }
}
