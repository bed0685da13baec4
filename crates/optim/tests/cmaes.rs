//! The optimiser on the standard test functions, and its contract: seeds, bounds, invalid fitness,
//! malformed tells, restarts.

use glidewright_optim::functions::{ellipsoid, rastrigin, rosenbrock, sphere};
use glidewright_optim::{minimize_bipop, minimize_ipop, Cmaes, Error, Options, Stop};

/// Runs ask/tell to the end; returns the run.
fn run(f: impl Fn(&[f64]) -> f64, x0: &[f64], sigma0: f64, options: Options) -> Cmaes {
    let mut es = Cmaes::new(x0, sigma0, options).unwrap();
    while es.stop().is_none() {
        let population = es.ask();
        let fitness: Vec<f64> = population.iter().map(|x| f(x)).collect();
        es.tell(&population, &fitness).unwrap();
    }
    es
}

fn target(seed: u64) -> Options {
    Options { seed, ftarget: Some(1e-8), ..Options::default() }
}

#[test]
fn sphere_and_ellipsoid_reach_1e_8() {
    for n in [10, 20] {
        for (name, f) in [("sphere", sphere as fn(&[f64]) -> f64), ("ellipsoid", ellipsoid)] {
            let es = run(f, &vec![1.0; n], 0.5, target(1));
            let (_, best) = es.best();
            assert_eq!(es.stop(), Some(Stop::FTarget), "{name} {n}-D: {best} after {} evals", es.evals());
            assert!(best <= 1e-8);
        }
    }
}

#[test]
fn rosenbrock_reaches_1e_8() {
    // A single run may end in the local minimum near x_0 = -1; IPOP restarts from x0.
    for n in [10, 20] {
        let report = minimize_ipop(rosenbrock, &vec![0.0; n], 0.5, &target(2), 9).unwrap();
        assert!(report.f <= 1e-8, "{n}-D: {report:?}");
        assert_eq!(report.stop(), Stop::FTarget);
        assert!(report.x.iter().all(|v| (v - 1.0).abs() < 1e-3), "{:?}", report.x);
    }
}

#[test]
fn rastrigin_ipop_finds_the_global_minimum() {
    for (n, budget) in [(10, 200_000), (20, 1_000_000)] {
        let options = Options { max_evals: Some(budget), ..target(3) };
        let report = minimize_ipop(rastrigin, &vec![3.0; n], 2.0, &options, 9).unwrap();
        assert!(report.f <= 1e-8, "{n}-D: f = {} after {} evals, runs {:?}", report.f, report.evals, report.runs);
        assert!(report.evals <= budget);
        assert!(report.restarts >= 1, "Rastrigin from x0 = 3 should need a larger population");
        // the population doubles each restart
        for pair in report.runs.windows(2) {
            assert_eq!(pair[1].lambda, 2 * pair[0].lambda);
            assert!(pair[0].stop.allows_restart());
        }
        assert_eq!(report.evals, report.runs.iter().map(|r| r.evals).sum::<usize>());
        assert_eq!(report.restarts + 1, report.runs.len());
    }
}

#[test]
fn rastrigin_bipop_finds_the_global_minimum() {
    let options = Options { max_evals: Some(300_000), ..target(4) };
    let report = minimize_bipop(rastrigin, &[3.0; 10], 2.0, &options, 9).unwrap();
    assert!(report.f <= 1e-8, "f = {} after {} evals, runs {:?}", report.f, report.evals, report.runs);
}

#[test]
fn equal_seeds_give_equal_runs() {
    let a = minimize_ipop(rastrigin, &[3.0; 5], 2.0, &target(11), 3).unwrap();
    let b = minimize_ipop(rastrigin, &[3.0; 5], 2.0, &target(11), 3).unwrap();
    assert_eq!(a, b);
    let c = minimize_ipop(rastrigin, &[3.0; 5], 2.0, &target(12), 3).unwrap();
    assert_ne!(a.x, c.x);

    let mut es1 = Cmaes::new(&[1.0; 4], 0.3, target(5)).unwrap();
    let mut es2 = Cmaes::new(&[1.0; 4], 0.3, target(5)).unwrap();
    assert_eq!(es1.ask(), es2.ask());
}

#[test]
fn every_asked_point_is_in_the_box_and_a_bound_optimum_is_found() {
    // Optimum of sum (x_i - c_i)^2 over [0, 1]^n is clamp(c): on a bound in most coordinates.
    let centre = [-1.0, 0.5, 2.0, -0.3, 0.0, 1.0, 0.25, 3.0];
    let n = centre.len();
    let f = |x: &[f64]| x.iter().zip(&centre).map(|(a, c)| (a - c) * (a - c)).sum::<f64>();
    let optimum: Vec<f64> = centre.iter().map(|c| c.clamp(0.0, 1.0)).collect();
    let f_min = f(&optimum);
    let options = Options {
        seed: 6,
        bounds: Some((vec![0.0; n], vec![1.0; n])),
        ftarget: Some(f_min + 1e-10),
        ..Options::default()
    };
    let mut es = Cmaes::new(&[0.5; 8], 0.3, options).unwrap();
    let mut asked = 0;
    while es.stop().is_none() {
        let population = es.ask();
        for x in &population {
            assert!(x.iter().all(|v| (0.0..=1.0).contains(v)), "{x:?}");
        }
        asked += population.len();
        let fitness: Vec<f64> = population.iter().map(|x| f(x)).collect();
        es.tell(&population, &fitness).unwrap();
    }
    assert_eq!(es.stop(), Some(Stop::FTarget));
    assert_eq!(asked, es.evals());
    let (x, _) = es.best();
    for (got, want) in x.iter().zip(&optimum) {
        assert!((got - want).abs() < 1e-4, "{x:?} vs {optimum:?}");
    }
    assert!(es.mean().iter().all(|v| (0.0..=1.0).contains(v)));
}

#[test]
fn one_sided_bounds() {
    // x_i >= 1 (upper side free) on the sphere: optimum at (1, ..., 1), f = n.
    let n = 6;
    let options = Options {
        seed: 7,
        bounds: Some((vec![1.0; n], vec![f64::INFINITY; n])),
        ftarget: Some(n as f64 + 1e-9),
        ..Options::default()
    };
    let es = run(sphere, &vec![4.0; n], 1.0, options);
    assert_eq!(es.stop(), Some(Stop::FTarget), "{:?}", es.best());
}

#[test]
fn nan_fitness_ranks_worst() {
    // Undefined (NaN) left of x_0 = 0.5; the optimum of the sphere around 1 is to the right.
    let f = |x: &[f64]| if x[0] < 0.5 { f64::NAN } else { x.iter().map(|v| (v - 1.0) * (v - 1.0)).sum() };
    let es = run(f, &[2.0; 8], 1.0, target(8));
    assert_eq!(es.stop(), Some(Stop::FTarget));
    assert!(es.best().1.is_finite());

    // A fifth of the evaluations fail at random (+inf, -inf and NaN alike): still converges.
    let mut calls = 0u64;
    let mut es = Cmaes::new(&[1.0; 10], 0.5, target(9)).unwrap();
    while es.stop().is_none() {
        let population = es.ask();
        let fitness: Vec<f64> = population
            .iter()
            .map(|x| {
                calls += 1;
                match calls % 15 {
                    0 => f64::NAN,
                    5 => f64::INFINITY,
                    10 => f64::NEG_INFINITY,
                    _ => sphere(x),
                }
            })
            .collect();
        es.tell(&population, &fitness).unwrap();
    }
    assert_eq!(es.stop(), Some(Stop::FTarget));
    assert!(es.best().1 >= 0.0, "-inf must not become the best");

    // Nothing but NaN: the run ends by a stopping rule, without panicking, with no best.
    let es = run(|_| f64::NAN, &[0.0; 3], 1.0, Options::default());
    assert!(es.stop().is_some());
    assert_eq!(es.best().1, f64::INFINITY);
}

#[test]
fn malformed_tells_are_errors_and_change_nothing() {
    let mut es = Cmaes::new(&[1.0; 4], 0.5, Options::default()).unwrap();
    let lambda = es.lambda();
    let population = es.ask();
    let fitness: Vec<f64> = population.iter().map(|x| sphere(x)).collect();
    assert_eq!(
        es.tell(&population[1..], &fitness[1..]),
        Err(Error::PopulationSize { expected: lambda, got: lambda - 1 })
    );
    assert_eq!(es.tell(&population, &fitness[1..]), Err(Error::FitnessLength { expected: lambda, got: lambda - 1 }));
    let mut short = population.clone();
    short[2].pop();
    assert_eq!(es.tell(&short, &fitness), Err(Error::PointDimension { index: 2, expected: 4, got: 3 }));
    let mut broken = population.clone();
    broken[1][0] = f64::NAN;
    assert_eq!(es.tell(&broken, &fitness), Err(Error::NonFinitePoint { index: 1 }));
    assert_eq!(es.generation(), 0);
    assert!(es.tell(&population, &fitness).is_ok());
    assert_eq!(es.generation(), 1);
    assert!(es.tell(&population, &[0.0]).is_err());
    assert!(es.tell(&population, &fitness).is_ok(), "an old population counts as injected points");
}

#[test]
fn invalid_settings_are_errors() {
    assert_eq!(Cmaes::new(&[], 1.0, Options::default()).err(), Some(Error::EmptyStart));
    assert_eq!(Cmaes::new(&[0.0, f64::NAN], 1.0, Options::default()).err(), Some(Error::NonFiniteStart { index: 1 }));
    assert_eq!(Cmaes::new(&[0.0], 0.0, Options::default()).err(), Some(Error::InvalidSigma(0.0)));
    let lambda1 = Options { lambda: Some(1), ..Options::default() };
    assert_eq!(Cmaes::new(&[0.0], 1.0, lambda1).err(), Some(Error::PopulationTooSmall(1)));
    let short = Options { bounds: Some((vec![0.0], vec![1.0, 1.0])), ..Options::default() };
    let expected = Error::BoundsLength { expected: 2, lower: 1, upper: 2 };
    assert_eq!(Cmaes::new(&[0.0, 0.0], 1.0, short).err(), Some(expected));
    let crossed = Options { bounds: Some((vec![0.0, 1.0], vec![1.0, 1.0])), ..Options::default() };
    assert_eq!(
        Cmaes::new(&[0.0, 0.0], 1.0, crossed).err(),
        Some(Error::InvalidBounds { index: 1, lower: 1.0, upper: 1.0 })
    );
    assert!(Error::PopulationSize { expected: 10, got: 9 }.to_string().contains("10"));
}

#[test]
fn injected_points_are_accepted() {
    // The caller replaces one point per generation with its own (here a good guess that shrinks
    // towards the optimum): the run takes it, finds the guess, and still converges.
    let mut es = Cmaes::new(&[2.0; 6], 0.5, target(10)).unwrap();
    let mut guess = 0.5;
    while es.stop().is_none() {
        let mut population = es.ask();
        population[0] = vec![guess; 6];
        guess *= 0.5;
        let fitness: Vec<f64> = population.iter().map(|x| sphere(x)).collect();
        es.tell(&population, &fitness).unwrap();
        if es.generation() == 1 {
            assert_eq!(es.best(), (&[0.5; 6][..], 1.5));
        }
    }
    assert_eq!(es.stop(), Some(Stop::FTarget));
    assert!(es.generation() < 100, "{} generations", es.generation());
}

#[test]
fn stopping_rules() {
    // No target: the sphere converges until a tolerance fires.
    let es = run(sphere, &[1.0; 5], 0.5, Options { seed: 13, ..Options::default() });
    let stop = es.stop().unwrap();
    assert!(matches!(stop, Stop::TolFun | Stop::TolFunHist | Stop::TolX), "{stop}");
    assert!(es.best().1 < 1e-12);

    // The evaluation budget ends within one generation.
    let es = run(rosenbrock, &[0.0; 10], 0.5, Options { seed: 14, max_evals: Some(1005), ..Options::default() });
    assert_eq!(es.stop(), Some(Stop::MaxEvals));
    assert!(es.evals() >= 1005 && es.evals() < 1005 + es.lambda());

    let es = run(sphere, &[1.0; 3], 0.5, Options { max_generations: Some(7), ..Options::default() });
    assert_eq!((es.stop(), es.generation()), (Some(Stop::MaxGenerations), 7));

    // A budget stops a restart sequence too.
    let options = Options { seed: 15, max_evals: Some(3000), ..Options::default() };
    let report = minimize_ipop(rastrigin, &[3.0; 10], 2.0, &options, 9).unwrap();
    assert_eq!(report.stop(), Stop::MaxEvals);
    assert!(report.evals >= 3000 && report.evals < 3000 + report.runs.last().unwrap().lambda);
}

#[test]
fn large_population_and_diagonal_covariance_learnt() {
    // On the ellipsoid, C must learn the axis scales: axis ratio about sqrt(1e6) = 1e3.
    let es = run(ellipsoid, &[1.0; 10], 0.5, Options { lambda: Some(40), ..target(16) });
    assert_eq!(es.stop(), Some(Stop::FTarget));
    let ratio = es.axis_ratio();
    assert!(ratio > 300.0 && ratio < 3000.0, "axis ratio {ratio}");
}
