//! The optimiser on the shipped model: results stay in the hull and around the tube, runs are
//! reproducible, and bad objectives are refused.

use glidewright_design::*;
use glidewright_hull::{Library, ShapeSpace};
use glidewright_surrogate::Surrogate;

fn shipped() -> (DesignSpace, Surrogate) {
    let models = concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/");
    let json = std::fs::read_to_string(format!("{models}surrogate.json")).unwrap();
    let weights = std::fs::read(format!("{models}surrogate.safetensors")).unwrap();
    (
        DesignSpace::new(ShapeSpace::default(), &Library::shipped().unwrap()),
        Surrogate::from_bytes(&json, &weights).unwrap(),
    )
}

fn quick() -> OptimizeOptions {
    OptimizeOptions { max_evals: 600, restarts: 1, ..OptimizeOptions::default() }
}

#[test]
fn the_tube_check_sees_a_tube_that_does_not_fit() {
    let space = ShapeSpace::default();
    let rest = space.deform_unchecked(&vec![0.0; glidewright_hull::PARAMS]);
    let m = rest.measures();
    let xyz = rest.positions.as_flattened();
    let thin = Tube { length: 0.5 * m.length, diameter: 0.3 * m.height, clearance: 0.0 };
    assert_eq!(tube_violation(xyz, &thin), 0.0);
    let fat = Tube { diameter: 1.2 * m.height, ..thin };
    assert!(tube_violation(xyz, &fat) > 0.0);
    let long = Tube { length: 1.1 * m.length, ..thin };
    assert!(tube_violation(xyz, &long) > 0.0);
}

#[test]
fn optima_lie_in_the_hull_around_the_tube_and_repeat_with_the_seed() {
    let (design, surrogate) = shipped();
    let a = optimize(&design, &surrogate, Objective::Aoa(9.0), quick()).unwrap();
    let sum: f64 = a.weights.iter().sum();
    assert!((sum - 1.0).abs() < 1e-9 && a.weights.iter().all(|&w| w >= 0.0));
    let mesh = design.shape_space().deform(&a.params).expect("a valid hull");
    assert_eq!(tube_violation(mesh.positions.as_flattened(), &Tube::default()), 0.0);
    // The polish stays inside what the search left of the budget.
    assert!(a.objective.is_finite() && a.evals <= 600, "{} evaluations", a.evals);
    let b = optimize(&design, &surrogate, Objective::Aoa(9.0), quick()).unwrap();
    assert_eq!(a.params, b.params);
    let c = optimize(&design, &surrogate, Objective::Aoa(9.0), OptimizeOptions { seed: 2, ..quick() }).unwrap();
    assert_ne!(a.params, c.params);
}

#[test]
fn the_free_angle_stays_in_its_range_and_generations_only_improve() {
    let (design, surrogate) = shipped();
    let objective = Objective::FreeAoa { min: 2.0, max: 12.0 };
    let mut o = Optimizer::new(&design, &surrogate, objective, quick()).unwrap();
    let mut last = f64::NEG_INFINITY;
    while let Some(g) = o.step().unwrap() {
        assert!(g.best_ld >= last);
        last = g.best_ld;
        assert!((2.0..=12.0).contains(&g.best_aoa_deg), "{}", g.best_aoa_deg);
    }
    // The polish at the end only climbs, and keeps the angle in range.
    let r = o.finish().unwrap();
    assert!(r.objective >= last);
    assert!((2.0..=12.0).contains(&r.aoa_deg), "{}", r.aoa_deg);
}

#[test]
fn the_polish_climbs_from_where_the_search_ended_and_keeps_the_tube() {
    let (design, surrogate) = shipped();
    // A search can end where no step the polish may take (inside the tube) goes up: on round
    // 27's model, 9 deg with seed 1 stops at 6.0680 and the polish keeps it, while the other
    // 17 of 18 angle / budget / seed cases tried climbed. So: never down, and up in most.
    let mut climbed = 0;
    for aoa in [4.0, 9.0] {
        for seed in [1, 2] {
            let options = OptimizeOptions { max_evals: 2000, seed, ..quick() };
            let mut o = Optimizer::new(&design, &surrogate, Objective::Aoa(aoa), options).unwrap();
            let mut searched = None;
            while let Some(g) = o.step().unwrap() {
                searched = Some(g);
            }
            let searched = searched.unwrap();
            let polished = o.finish().unwrap();
            assert!(
                polished.objective >= searched.best_ld,
                "{aoa} deg: {} after the polish, {} before",
                polished.objective,
                searched.best_ld
            );
            climbed += usize::from(polished.objective > searched.best_ld);
            assert!(polished.evals > searched.evals, "no polish ran");
            let mesh = design.shape_space().deform(&polished.params).unwrap();
            assert_eq!(tube_violation(mesh.positions.as_flattened(), &Tube::default()), 0.0);
        }
    }
    assert!(climbed >= 3, "the polish climbed in {climbed} of 4 runs");
}

#[test]
fn the_runs_race_and_the_winner_gets_the_most_generations() {
    let (design, surrogate) = shipped();
    let o = optimize(
        &design,
        &surrogate,
        Objective::Aoa(6.0),
        OptimizeOptions { max_evals: 3000, ..OptimizeOptions::default() },
    )
    .unwrap();
    assert_eq!(o.runs.len(), 10);
    let halved = o.runs.iter().filter(|r| r.stop == "halved").count();
    assert!(halved >= 8, "{:?}", o.runs);
    let most = o.runs.iter().max_by_key(|r| r.generations).unwrap();
    assert_ne!(most.stop, "halved", "{:?}", o.runs);
    // The winner had at least three times the generations of an even split.
    assert!(most.generations * most.lambda >= 3 * 3000 * 3 / 4 / 10, "{:?}", o.runs);
}

#[test]
fn objectives_without_a_range_are_refused() {
    let (design, surrogate) = shipped();
    for bad in [
        Objective::Aoa(f64::NAN),
        Objective::Band { min: 10.0, max: 5.0 },
        Objective::FreeAoa { min: 0.0, max: f64::INFINITY },
    ] {
        assert!(matches!(Optimizer::new(&design, &surrogate, bad, quick()), Err(OptimizeError::Objective(_))));
    }
}

#[test]
fn settings_no_run_can_use_or_the_machine_cannot_hold_are_refused() {
    let (design, surrogate) = shipped();
    // Each once made the optimiser divide by zero or allocate until the machine ran out.
    let bad = [
        OptimizeOptions { population: Some(0), ..quick() },
        OptimizeOptions { population: Some(100_000_000), ..quick() },
        OptimizeOptions { restarts: 1_000_000, ..quick() },
        OptimizeOptions { max_evals: 0, ..quick() },
        OptimizeOptions { sigma0: f64::NAN, ..quick() },
        OptimizeOptions { caution: -1.0, ..quick() },
    ];
    for options in bad {
        let err = Optimizer::new(&design, &surrogate, Objective::Aoa(6.0), options.clone()).err();
        assert!(matches!(err, Some(OptimizeError::Options(_))), "{options:?}: {err:?}");
    }
    assert!(Optimizer::new(
        &design,
        &surrogate,
        Objective::Aoa(6.0),
        OptimizeOptions { population: Some(2), ..quick() }
    )
    .is_ok());
}

#[test]
fn options_saved_before_ipop_and_polish_existed_read_as_they_ran() {
    let old = r#"{"seed":1,"restarts":4,"max_evals":3000,"sigma0":1.0,"population":null,"tol_ld":0.0001,"tube":null,"caution":1.0}"#;
    let o: OptimizeOptions = serde_json::from_str(old).unwrap();
    assert!(o.ipop && !o.polish);
}
