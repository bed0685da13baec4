//! Evaluations that IPOP-CMA-ES needs to reach f <= 1e-8 on the standard test functions, per seed.
//!
//! ```text
//! cargo run -p glidewright-optim --release --example benchmark -- [--json] [--seeds N]
//! ```
//!
//! With `--json` it prints one JSON object per line (`function, dim, seed, x0, sigma0, restarts,
//! ftarget, evals, f, runs`); `scripts/cmaes-vs-pycma` reads the setups from these lines and runs
//! pycma on exactly the same ones. Native and wasm32 alike: no IO but stdout.

use glidewright_optim::{functions, minimize_ipop, Options};

/// The benchmark set: function, start value of every coordinate, initial step size.
const SETUPS: [(&str, f64, f64); 4] =
    [("sphere", 1.0, 0.5), ("ellipsoid", 1.0, 0.5), ("rosenbrock", 0.0, 0.5), ("rastrigin", 3.0, 2.0)];
const DIMS: [usize; 2] = [10, 20];
const FTARGET: f64 = 1e-8;
const RESTARTS: usize = 9;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let json = args.iter().any(|a| a == "--json");
    let seeds: u64 = match args.iter().position(|a| a == "--seeds") {
        Some(i) => args.get(i + 1).and_then(|s| s.parse().ok()).unwrap_or_else(|| usage()),
        None => 5,
    };
    if args.iter().any(|a| a != "--json" && a != "--seeds" && a.parse::<u64>().is_err()) {
        usage();
    }
    if !json {
        println!("{:<11} {:>4} {:>5} {:>9} {:>10} {:>5}", "function", "dim", "seed", "evals", "f", "runs");
    }
    for (name, x0_value, sigma0) in SETUPS {
        let f = functions::by_name(name).expect("a known function");
        for dim in DIMS {
            for seed in 0..seeds {
                let options = Options { seed, ftarget: Some(FTARGET), ..Options::default() };
                let report =
                    minimize_ipop(f, &vec![x0_value; dim], sigma0, &options, RESTARTS).expect("valid settings");
                if json {
                    println!(
                        "{{\"function\":\"{name}\",\"dim\":{dim},\"seed\":{seed},\"x0\":{x0_value:?},\
                         \"sigma0\":{sigma0:?},\"restarts\":{RESTARTS},\"ftarget\":{FTARGET:e},\
                         \"evals\":{},\"f\":{:e},\"runs\":{}}}",
                        report.evals,
                        report.f,
                        report.runs.len()
                    );
                } else {
                    println!(
                        "{name:<11} {dim:>4} {seed:>5} {:>9} {:>10.2e} {:>5}",
                        report.evals,
                        report.f,
                        report.runs.len()
                    );
                }
            }
        }
    }
}

fn usage() -> ! {
    eprintln!("usage: benchmark [--json] [--seeds N]");
    std::process::exit(2)
}
