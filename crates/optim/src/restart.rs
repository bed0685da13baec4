//! Restarts with growing populations: IPOP (Auger & Hansen 2005) and BIPOP (Hansen 2009), as in
//! pycma's `cma.fmin(..., restarts, incpopsize=2, bipop)`.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::cmaes::{Cmaes, Options, Parameters, Stop};
use crate::Error;

/// One CMA-ES run of a restart sequence.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Run {
    /// Its population size.
    pub lambda: usize,
    /// Its initial step size.
    pub sigma0: f64,
    /// Its seed.
    pub seed: u64,
    /// Evaluations it used.
    pub evals: usize,
    /// Generations it ran.
    pub generations: usize,
    /// The best fitness it found.
    pub best_f: f64,
    /// Why it stopped.
    pub stop: Stop,
}

/// The outcome of a restart sequence.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Report {
    /// The best point found (in the box when bounded).
    pub x: Vec<f64>,
    /// Its fitness (`f64::INFINITY` if no evaluation was finite).
    pub f: f64,
    /// Evaluations over all runs.
    pub evals: usize,
    /// Generations over all runs.
    pub generations: usize,
    /// Restarts done: the number of runs minus one.
    pub restarts: usize,
    /// Every run, in order; the last one's `stop` says why the sequence ended.
    pub runs: Vec<Run>,
}

impl Report {
    /// Why the last run stopped.
    pub fn stop(&self) -> Stop {
        self.runs.last().map(|run| run.stop).unwrap_or(Stop::MaxEvals)
    }
}

/// IPOP's population for run `run` (0 the first): the first run's doubled once per restart,
/// at most 2^20 times (a million times the first population is past any budget this crate
/// runs, and a larger shift overflows `usize` on wasm32). The one schedule of both IPOPs here:
/// [`minimize_ipop`] and the design crate's stepwise optimiser.
pub fn ipop_population(first: usize, run: usize) -> usize {
    first.saturating_mul(1 << run.min(20))
}

/// Minimises `f` with IPOP-CMA-ES: a first run with `options` (population `options.lambda` or
/// the default), then up to `restarts` more, each from `x0` with `sigma0` and twice the previous
/// population, as long as the previous run stopped for a reason other than [`Stop::FTarget`] or
/// [`Stop::MaxEvals`]. `options.max_evals` bounds the whole sequence; run `k` is seeded with
/// `options.seed + k`.
pub fn minimize_ipop(
    mut f: impl FnMut(&[f64]) -> f64,
    x0: &[f64],
    sigma0: f64,
    options: &Options,
    restarts: usize,
) -> Result<Report, Error> {
    let base_lambda = options.lambda.unwrap_or_else(|| Parameters::default_lambda(x0.len()));
    let mut sequence = Sequence::new(x0);
    for k in 0..=restarts {
        let lambda = ipop_population(base_lambda, k);
        if !sequence.run(&mut f, x0, sigma0, options, lambda, None)? {
            break;
        }
    }
    Ok(sequence.report)
}

/// Minimises `f` with BIPOP-CMA-ES: like [`minimize_ipop`] (the `restarts` count the runs with a
/// doubled population), but between those it interleaves runs with a small population
/// `floor(lambda_0 * (2^k)^(u^2))` and a small step size `sigma0 * 0.01^u` (`u` uniform in
/// [0, 1], `k` the number of doublings so far) while their evaluations total less than those of
/// the large runs, each limited to half that total. Follows pycma's `fmin(..., bipop=True)`.
pub fn minimize_bipop(
    mut f: impl FnMut(&[f64]) -> f64,
    x0: &[f64],
    sigma0: f64,
    options: &Options,
    restarts: usize,
) -> Result<Report, Error> {
    let base_lambda = options.lambda.unwrap_or_else(|| Parameters::default_lambda(x0.len()));
    let mut regime_rng = ChaCha8Rng::seed_from_u64(options.seed ^ 0xB1B0_B1B0);
    let mut sequence = Sequence::new(x0);
    // The first run's budget counts as "small" (pycma), so the first restart is a large one.
    let mut small_evals = 0;
    let mut large_evals = 0;
    let mut doublings = 0;
    let mut first = true;
    loop {
        let evals_before = sequence.report.evals;
        let is_large = !first && small_evals >= large_evals.max(1);
        let go_on = if first {
            sequence.run(&mut f, x0, sigma0, options, base_lambda, None)?
        } else if is_large {
            if doublings == restarts {
                break;
            }
            doublings += 1;
            sequence.run(&mut f, x0, sigma0, options, ipop_population(base_lambda, doublings), None)?
        } else {
            let u: f64 = regime_rng.random();
            let multiplier = 2f64.powi(doublings as i32).powf(u * u);
            let lambda = ((base_lambda as f64 * multiplier).floor() as usize).max(2);
            let max_generations = (0.5 * large_evals as f64 / lambda as f64).floor() as usize;
            let sigma = sigma0 * 0.01f64.powf(u);
            sequence.run(&mut f, x0, sigma, options, lambda, Some(max_generations.max(1)))?
        };
        let used = sequence.report.evals - evals_before;
        if is_large {
            large_evals += used;
        } else {
            small_evals += used;
        }
        first = false;
        if !go_on {
            break;
        }
    }
    Ok(sequence.report)
}

/// The state of a restart sequence: the report so far.
struct Sequence {
    report: Report,
}

impl Sequence {
    fn new(x0: &[f64]) -> Self {
        let report =
            Report { x: x0.to_vec(), f: f64::INFINITY, evals: 0, generations: 0, restarts: 0, runs: Vec::new() };
        Sequence { report }
    }

    /// Runs one CMA-ES to its stop and records it; whether a restart may follow.
    fn run(
        &mut self,
        f: &mut impl FnMut(&[f64]) -> f64,
        x0: &[f64],
        sigma0: f64,
        options: &Options,
        lambda: usize,
        max_generations: Option<usize>,
    ) -> Result<bool, Error> {
        let seed = options.seed.wrapping_add(self.report.runs.len() as u64);
        let default_generations = options.max_generations;
        let run_options = Options {
            seed,
            lambda: Some(lambda),
            max_evals: options.max_evals.map(|max| max.saturating_sub(self.report.evals).max(1)),
            max_generations: match (max_generations, default_generations) {
                (Some(a), Some(b)) => Some(a.min(b)),
                (a, b) => a.or(b),
            },
            ..options.clone()
        };
        let mut es = Cmaes::new(x0, sigma0, run_options)?;
        while es.stop().is_none() {
            let population = es.ask();
            let fitness: Vec<f64> = population.iter().map(|x| f(x)).collect();
            es.tell(&population, &fitness)?;
        }
        let stop = es.stop().expect("the loop ends on a stop");
        let (x, best_f) = es.best();
        if best_f < self.report.f {
            self.report.f = best_f;
            self.report.x = x.to_vec();
        }
        self.report.evals += es.evals();
        self.report.generations += es.generation();
        self.report.restarts = self.report.runs.len();
        self.report.runs.push(Run {
            lambda,
            sigma0,
            seed,
            evals: es.evals(),
            generations: es.generation(),
            best_f,
            stop,
        });
        let budget_left = options.max_evals.is_none_or(|max| self.report.evals < max);
        Ok(stop.allows_restart() && budget_left)
    }
}
