//! The surrogate's machinery on a synthetic, known function (not CFD): training learns it, the
//! saved files round-trip, the gradient matches finite differences, bad files are refused.
#![cfg(feature = "train")]

use glidewright_hull::PARAMS;
use glidewright_surrogate::train::{self, Sample, Schedule, TrainOptions};
use glidewright_surrogate::{Surrogate, SurrogateError};
use rand::{Rng as _, SeedableRng as _};

/// 60 shapes x 5 angles of a smooth function of two design entries and the angle.
fn synthetic() -> Vec<Sample> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let mut out = Vec::new();
    for shape in 0..60 {
        let params: Vec<f64> = (0..PARAMS).map(|_| rng.random_range(-0.05..0.05)).collect();
        for aoa in [-10.0, -5.0, 0.0, 5.0, 10.0] {
            let a: f64 = aoa;
            let cd = 0.1 + 4.0 * params[0] * params[0] + 0.0004 * a * a;
            let cl = 0.06 * a + 2.0 * params[1];
            let cm = 0.01 * a - params[2];
            out.push(Sample {
                shape_id: format!("s{shape}"),
                params: params.clone(),
                aoa_deg: a,
                target: [cd, cl, cm],
                base: false,
            });
        }
    }
    out
}

fn options() -> TrainOptions {
    TrainOptions { members: 2, epochs: 200, lr: 0.01, batch: 32, schedule: Schedule::Cosine, ..TrainOptions::paper() }
}

#[test]
fn training_learns_a_smooth_function_and_the_files_round_trip() {
    let samples = synthetic();
    let t = train::train(&samples, &options(), &glidewright_surrogate::DataSource::default()).unwrap();
    let net = &t.scores[0].1;
    eprintln!("network {:?}\nknn {:?}\nridge {:?}", net, t.scores[1].1, t.scores[2].1);
    assert!(net.r2[1] > 0.9, "R^2 of Cl {:?}", net.r2);
    assert!(net.r2[0] > 0.7, "R^2 of Cd {:?}", net.r2);
    // The held-out shapes were not trained on, and the saved metadata says which they are.
    let model = Surrogate::from_bytes(&t.json(), &t.safetensors).unwrap();
    assert_eq!(model.meta.test_shapes.len(), t.test_shapes.len());
    assert!(t.rows.0 + t.rows.1 == samples.len());
    // Deterministic for a seed.
    let again = train::train(&samples, &options(), &glidewright_surrogate::DataSource::default()).unwrap();
    assert_eq!(again.safetensors, t.safetensors);
    // Batched and one-by-one inference agree.
    let batch: Vec<(&[f64], f64)> = samples[..8].iter().map(|s| (s.params.as_slice(), s.aoa_deg)).collect();
    let all = model.predict(&batch).unwrap();
    for (i, b) in batch.iter().enumerate() {
        let one = model.predict(&[*b]).unwrap()[0];
        assert!((one.ld - all[i].ld).abs() < 1e-5 * (1.0 + one.ld.abs()));
    }
}

#[test]
fn the_flag_is_calibrated_on_held_out_rows_and_travels_with_the_model() {
    let samples = synthetic();
    let o = TrainOptions { epochs: 40, ..options() };
    let cv = train::cross_validate(&samples, &o, 3).unwrap();
    // Every scale tried, each over the same held-out rows; a larger scale flags at least as much.
    assert_eq!(cv.flag.len(), train::FLAG_SCALES.len());
    assert!(cv.flag.iter().all(|(_, s)| s.rows == cv.rows));
    assert!(cv.flag.windows(2).all(|w| w[1].1.flagged >= w[0].1.flagged), "{:?}", cv.flag);
    let (scale, chosen) = cv.flag_choice().unwrap();
    assert!(cv.flag.iter().all(|(_, s)| s.f1() <= chosen.f1()), "not the best F1: {scale}");
    // The shipped model carries it, the lockbox scored at that scale, and predicts by it.
    let mut t = train::train(&samples, &o, &glidewright_surrogate::DataSource::default()).unwrap();
    assert!(t.meta.flag.is_none());
    t.calibrate_flag(scale, chosen);
    let model = Surrogate::from_bytes(&t.json(), &t.safetensors).unwrap();
    let flag = model.meta.flag.clone().unwrap();
    assert_eq!((flag.spread_scale, flag.cross_validation), (scale, chosen));
    assert_eq!(flag.lockbox.rows, t.rows.1);
    let batch: Vec<(&[f64], f64)> = samples.iter().map(|s| (s.params.as_slice(), s.aoa_deg)).collect();
    for p in model.predict(&batch).unwrap() {
        assert_eq!(p.ensemble_agrees(), p.agrees_at(scale));
    }
    // A model from before the calibration keeps the unscaled flag.
    t.meta.flag = None;
    let before = Surrogate::from_bytes(&t.json(), &t.safetensors).unwrap();
    assert!(!t.json().contains("\"flag\""), "a model without it writes no flag field");
    assert_eq!(before.flag_scale(), 1.0);
}

/// Asserts that `(value, grad, grad_aoa)` at `(params, aoa)` are `f` there and match its
/// central differences in the AoA and in a few design entries.
fn assert_gradient_of(
    f: impl Fn(&[f64], f64) -> f64,
    params: &[f64],
    aoa: f64,
    (value, grad, grad_aoa): (f64, Vec<f64>, f64),
) {
    assert!((value - f(params, aoa)).abs() < 1e-4 * value.abs().max(1.0), "{value} vs {}", f(params, aoa));
    let fd_aoa = (f(params, aoa + 0.05) - f(params, aoa - 0.05)) / 0.1;
    assert!((fd_aoa - grad_aoa).abs() < 2e-2 * fd_aoa.abs().max(0.1), "d/daoa {grad_aoa} vs {fd_aoa}");
    for i in [0, 1, 2, 50] {
        let h = 2e-3;
        let (mut up, mut down) = (params.to_vec(), params.to_vec());
        up[i] += h;
        down[i] -= h;
        let fd = (f(&up, aoa) - f(&down, aoa)) / (2.0 * h);
        assert!((fd - grad[i]).abs() < 3e-2 * fd.abs().max(1.0), "d/dp{i} {} vs {fd}", grad[i]);
    }
}

#[test]
fn the_gradient_of_ld_matches_finite_differences() {
    let samples = synthetic();
    // Through a network that learns Cd and through one that learns ln Cd.
    for log_cd in [false, true] {
        let t = train::train(
            &samples,
            &TrainOptions { epochs: 30, log_cd, ..options() },
            &glidewright_surrogate::DataSource::default(),
        )
        .unwrap();
        let model = Surrogate::from_bytes(&t.json(), &t.safetensors).unwrap();
        assert_eq!(model.meta.output_log, [log_cd, false, false]);
        let (params, aoa) = (&samples[0].params, 4.0);
        let ld_at = |p: &[f64], a: f64| model.predict(&[(p, a)]).unwrap()[0].ld;
        assert_gradient_of(ld_at, params, aoa, model.ld_gradient(params, aoa).unwrap());
    }
}

#[test]
fn a_network_of_ln_cd_predicts_positive_drag_and_its_candle_path_agrees() {
    let samples = synthetic();
    let t = train::train(
        &samples,
        &TrainOptions { log_cd: true, ..options() },
        &glidewright_surrogate::DataSource::default(),
    )
    .unwrap();
    assert!(t.scores[0].1.r2[0] > 0.7, "R^2 of Cd {:?}", t.scores[0].1.r2);
    let model = Surrogate::from_bytes(&t.json(), &t.safetensors).unwrap();
    // Far outside the data, where a linear output would happily go below zero.
    let far: Vec<Vec<f64>> = (0..20).map(|i| vec![(i as f64 - 10.0) * 0.05; glidewright_hull::PARAMS]).collect();
    let batch: Vec<(&[f64], f64)> = far.iter().map(|p| (p.as_slice(), 40.0)).collect();
    let (fused, candle) = (model.predict(&batch).unwrap(), model.predict_candle(&batch).unwrap());
    for (f, c) in fused.iter().zip(&candle) {
        assert!(f.cd > 0.0, "{f:?}");
        assert!(
            (f.cd - c.cd).abs() < 1e-5 * c.cd && (f.ld - c.ld).abs() < 1e-4 * c.ld.abs().max(1.0),
            "{f:?} vs {c:?}"
        );
    }
    // A metadata file with the wrong number of entries is refused.
    let bad = t.json().replace("\"output_log\": [\n    true,", "\"output_log\": [\n    true,\n    true,");
    assert_ne!(bad, t.json());
    assert!(matches!(Surrogate::from_bytes(&bad, &t.safetensors), Err(SurrogateError::Metadata(_))));
}

#[test]
fn the_gradient_of_the_cautious_ld_matches_finite_differences() {
    let samples = synthetic();
    let t = train::train(
        &samples,
        &TrainOptions { epochs: 30, members: 3, ..options() },
        &glidewright_surrogate::DataSource::default(),
    )
    .unwrap();
    let model = Surrogate::from_bytes(&t.json(), &t.safetensors).unwrap();
    let (params, aoa, caution) = (&samples[5].params, 6.0, 1.0);
    let cautious_at = |p: &[f64], a: f64| model.cautious_ld_toward(&model.predict(&[(p, a)]).unwrap()[0], caution, 1.0);
    let gradient = model.cautious_ld_gradient(params, aoa, caution, 1.0).unwrap();
    // The spread matters: the cautious gradient is not the mean's.
    let (_, mean_grad, _) = model.ld_gradient(params, aoa).unwrap();
    assert!(gradient.1.iter().zip(&mean_grad).any(|(a, b)| (a - b).abs() > 1e-3 * b.abs().max(1.0)));
    assert_gradient_of(cautious_at, params, aoa, gradient);
}

#[test]
fn bad_files_and_inputs_are_refused() {
    let t = train::train(
        &synthetic(),
        &TrainOptions { epochs: 2, ..options() },
        &glidewright_surrogate::DataSource::default(),
    )
    .unwrap();
    // A flipped byte in the weights.
    let mut corrupted = t.safetensors.clone();
    let n = corrupted.len();
    corrupted[n - 10] ^= 0x40;
    assert!(matches!(Surrogate::from_bytes(&t.json(), &corrupted), Err(SurrogateError::Weights(_))));
    // Another design-vector layout.
    let other = t.json().replace("\"layout_version\": 1", "\"layout_version\": 2");
    assert!(matches!(Surrogate::from_bytes(&other, &t.safetensors), Err(SurrogateError::Layout(2))));
    assert!(matches!(Surrogate::from_bytes("{", &t.safetensors), Err(SurrogateError::Metadata(_))));
    let model = Surrogate::from_bytes(&t.json(), &t.safetensors).unwrap();
    let short = vec![0.0; 10];
    assert!(model.predict(&[(&short, 0.0)]).is_err());
    let nan = vec![f64::NAN; PARAMS];
    assert!(model.predict(&[(&nan, 0.0)]).is_err());
}

#[test]
fn the_lockbox_keeps_each_shape_on_its_side_as_the_data_grows_and_never_holds_a_base_shape() {
    let sample =
        |id: String, base| Sample { shape_id: id, params: vec![0.0; PARAMS], aoa_deg: 0.0, target: [0.0; 3], base };
    let small: Vec<Sample> = (0..50)
        .map(|i| sample(format!("m{i}"), false))
        .chain((0..20).map(|i| sample(format!("base-{i}"), true)))
        .collect();
    let mut big = small.clone();
    big.extend((50..400).map(|i| sample(format!("m{i}"), false)));
    let (a, b) = (train::lockbox_shapes(&small), train::lockbox_shapes(&big));
    assert!(!a.is_empty());
    for i in 0..50 {
        let id = format!("m{i}");
        assert_eq!(a.contains(&id), b.contains(&id), "{id} changed sides");
    }
    assert!(b.iter().all(|id| id.starts_with('m')), "{b:?}");
    let share = b.len() as f64 / 400.0;
    assert!((train::LOCKBOX_FRACTION - 0.05..train::LOCKBOX_FRACTION + 0.05).contains(&share), "{share}");
    // The lockbox is no training seed's: the folds move with the seed, the lockbox does not.
    assert_ne!(train::fold_shapes(&big, 5, 1), train::fold_shapes(&big, 5, 2));
    assert!(train::outside_lockbox(&big).iter().all(|s| !b.contains(&s.shape_id)));
}

#[test]
fn the_lockbox_is_in_no_training_set_and_cross_validation_holds_out_every_other_shape_once() {
    let mut samples = synthetic();
    for s in samples.iter_mut().filter(|s| s.shape_id.len() == 2) {
        s.base = true; // s0..s9 stand in for base shapes
    }
    let lockbox = train::lockbox_shapes(&samples);
    assert!(!lockbox.is_empty() && lockbox.iter().all(|id| id.len() > 2), "{lockbox:?}");
    let pool = train::outside_lockbox(&samples);
    let folds = train::fold_shapes(&pool, 5, 1);
    assert_eq!(folds.len(), 5);
    let all: Vec<&String> = folds.iter().flatten().collect();
    assert_eq!(all.len(), 50 - lockbox.len(), "a shape in two folds, or one missing");
    assert!(all.iter().all(|id| id.len() > 2 && !lockbox.contains(*id)), "a base or lockbox shape was held out");
    // Ten shapes fewer train than before the lockbox, so more epochs reach the same bar.
    let o = TrainOptions { epochs: 150, ..options() };
    let cv = train::cross_validate(&samples, &o, 5).unwrap();
    assert_eq!((cv.shapes, cv.rows), (50 - lockbox.len(), 5 * (50 - lockbox.len())));
    assert!(cv.trained_on.is_disjoint(&lockbox), "a fold trained on the lockbox");
    assert_eq!(cv.trained_on.len(), 60 - lockbox.len(), "every other shape trains in some fold");
    let network = &cv.scores[0];
    assert_eq!(network.0, "network");
    assert!(network.1.r2[1] > 0.9, "the network did not learn lift: {:?}", network.1);
    // The shipped model trains on everything but the lockbox and is scored on the lockbox.
    let t = train::train(&samples, &o, &glidewright_surrogate::DataSource::default()).unwrap();
    assert_eq!(t.test_shapes, lockbox);
    assert_eq!(t.rows, (samples.len() - 5 * lockbox.len(), 5 * lockbox.len()));
    let model = Surrogate::from_bytes(&t.json(), &t.safetensors).unwrap();
    assert_eq!(model.meta.test_shapes, lockbox.iter().cloned().collect::<Vec<_>>());
}

#[test]
fn a_model_of_the_hull_features_loads_predicts_and_a_file_without_them_is_refused() {
    // Hull-shaped designs: the synthetic vectors' small offsets around the rest ellipsoid.
    let samples = synthetic();
    let t = train::train(
        &samples,
        &TrainOptions { epochs: 30, hull_features: true, ..options() },
        &glidewright_surrogate::DataSource::default(),
    )
    .unwrap();
    let model = Surrogate::from_bytes(&t.json(), &t.safetensors).unwrap();
    assert_eq!(model.meta.input_features, glidewright_hull::FEATURE_NAMES);
    assert_eq!(model.inputs(), glidewright_surrogate::INPUTS + glidewright_hull::FEATURES);
    // Rows of one design share a deformation; each row's own angle still reaches its features.
    let p = &samples[0].params;
    let shared = model.predict(&[(p, 0.0), (p, 10.0), (&samples[5].params, 10.0)]).unwrap();
    let alone = model.predict(&[(p, 10.0)]).unwrap();
    assert_eq!(shared[1], alone[0]);
    assert_ne!(shared[0], shared[1]);
    // The same weights with the features' names dropped: the inputs no longer add up.
    let mut meta: serde_json::Value = serde_json::from_str(&t.json()).unwrap();
    meta.as_object_mut().unwrap().remove("input_features");
    let Err(SurrogateError::Metadata(why)) = Surrogate::from_bytes(&meta.to_string(), &t.safetensors) else {
        panic!("loaded")
    };
    assert!(why.contains("no hull features listed"), "{why}");
    // Names this build does not compute are refused by name.
    meta["input_features"] = serde_json::json!(["volume"]);
    let Err(SurrogateError::Metadata(why)) = Surrogate::from_bytes(&meta.to_string(), &t.safetensors) else {
        panic!("loaded")
    };
    assert!(why.contains("volume"), "{why}");
}

#[test]
fn the_ld_term_of_the_loss_trains_says_so_and_is_refused_where_it_cannot_work() {
    let samples = synthetic();
    let source = glidewright_surrogate::DataSource::default();
    let with = TrainOptions { log_cd: true, ld_loss: 0.3, ..options() };
    let t = train::train(&samples, &with, &source).unwrap();
    assert!(t.scores[0].1.r2[1] > 0.9, "R^2 of Cl {:?}", t.scores[0].1.r2);
    assert!(t.meta.training.loss.contains("0.3 x MSE of Cl/Cd"), "{}", t.meta.training.loss);
    // It changes what is learnt: not the weights of the loss without it.
    let without = train::train(&samples, &TrainOptions { ld_loss: 0.0, ..with.clone() }, &source).unwrap();
    assert_ne!(t.safetensors, without.safetensors);
    // On Cd, which a network can drive through zero, and with a weight that is no weight: refused.
    for bad in [
        TrainOptions { log_cd: false, ..with.clone() },
        TrainOptions { ld_loss: f64::NAN, ..with.clone() },
        TrainOptions { ld_loss: -1.0, ..with.clone() },
    ] {
        let Err(e) = train::train(&samples, &bad, &source) else { panic!("trained with {bad:?}") };
        let e = e.to_string();
        assert!(e.contains("the L/D loss needs ln Cd and a finite positive weight"), "{e}");
    }
}
