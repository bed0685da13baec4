//! The fused kernel behind `Surrogate::predict` agrees with the candle forward pass
//! (`Surrogate::predict_candle`) to 1e-6 of the output scale (2e-6 on designs in the span for
//! a model with the hull features, `in_span_bound`), on the shipped model and on freshly
//! trained ones with odd widths and with the features, at batch sizes around the kernel's
//! tiles and blocks (see `worst` for the scales).

use glidewright_surrogate::{Prediction, Surrogate};
use rand::{Rng as _, SeedableRng as _};

const BATCHES: [usize; 7] = [1, 3, 4, 5, 64, 65, 257];

/// Largest difference over the batch, each field over its scale: max(1, |v|) for Cd, Cl, Cm
/// and their member spreads (as the browser test holds wasm to native); for L/D = Cl / Cd, the
/// change that moving Cl and Cd by that much makes, (max(1, |Cl|) + |L/D| max(1, |Cd|)) / |Cd|:
/// a ratio amplifies the rounding of its inputs by 1 / Cd (candle's own f32 L/D is up to 1e-5
/// from the f64 value on the shipped model). The spread of L/D over the members, a spread of
/// such ratios, is checked in the crate's unit test against each member's conditioning.
fn worst(a: &[Prediction], b: &[Prediction]) -> (f64, String) {
    let mut w = (0.0, String::new());
    for (i, (p, q)) in a.iter().zip(b).enumerate() {
        let ld_scale = (q.cl.abs().max(1.0) + q.ld.abs() * q.cd.abs().max(1.0)) / q.cd.abs();
        for (name, x, y, scale) in [
            ("cd", p.cd, q.cd, q.cd.abs().max(1.0)),
            ("cl", p.cl, q.cl, q.cl.abs().max(1.0)),
            ("cm", p.cm, q.cm, q.cm.abs().max(1.0)),
            ("cd_std", p.cd_std, q.cd_std, q.cd_std.max(1.0)),
            ("cl_std", p.cl_std, q.cl_std, q.cl_std.max(1.0)),
            ("ld", p.ld, q.ld, ld_scale),
        ] {
            let d = (x - y).abs() / scale;
            if d > w.0 || d.is_nan() {
                w = (d, format!("{name} of row {i}: fused {x}, candle {y}"));
            }
        }
    }
    w
}

/// Designs around the given ones (perturbed), AoA over the whole range.
fn inputs(base: &[Vec<f64>], n: usize, seed: u64) -> Vec<(Vec<f64>, f64)> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|i| {
            let p = base[i % base.len()].iter().map(|v| v + rng.random_range(-0.02..0.02)).collect();
            (p, rng.random_range(-30.0..30.0))
        })
        .collect()
}

fn check(s: &Surrogate, base: &[Vec<f64>]) -> f64 {
    let mut overall: f64 = 0.0;
    for (seed, &n) in BATCHES.iter().enumerate() {
        let data = inputs(base, n, seed as u64);
        let batch: Vec<(&[f64], f64)> = data.iter().map(|(p, a)| (p.as_slice(), *a)).collect();
        let fused = s.predict(&batch).unwrap();
        let candle = s.predict_candle(&batch).unwrap();
        assert_eq!(fused.len(), n);
        let (d, at) = worst(&fused, &candle);
        eprintln!("hidden {:?}, batch {n}: worst difference {d:.2e} ({at})", s.meta.hidden);
        assert!(d <= 1e-6, "batch {n}: {d:e} at {at}");
        overall = overall.max(d);
        // Row i of a batch is row i alone (the tiles and blocks do not mix rows).
        let last = s.predict(&batch[n - 1..]).unwrap()[0];
        assert!(worst(&[last], &fused[n - 1..]).0 <= 1e-6);
    }
    overall
}

/// The agreement on designs in the span: 1e-6, as everywhere, but 2e-6 for a model with the
/// hull features, which the kernel measures there by the span's coordinates: those differ
/// from the features of the design vector (candle's inputs) by up to 1.8e-6 relative (the
/// hull crate's test), moving the outputs by up to 1.1e-6 on the 48-wide features model at
/// 2208 rows and 1.2e-6 on the synthetic one here.
fn in_span_bound(s: &Surrogate) -> f64 {
    if s.meta.input_features.is_empty() {
        1e-6
    } else {
        2e-6
    }
}

/// Designs inside the base shapes' convex hull (Dirichlet samples leaning towards the shapes,
/// the optimiser's and the morphs' kind): the rows the kernel's folded first layer takes.
fn in_span(library: &glidewright_hull::Library, n: usize, seed: u64) -> Vec<(Vec<f64>, f64)> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    library.hull().sample(n, 0.3, seed).into_iter().map(|(p, _)| (p, rng.random_range(-30.0..30.0))).collect()
}

#[test]
fn fused_matches_candle_on_the_shipped_model() {
    // `GLIDEWRIGHT_MODELS=DIR/` checks another model (one to ship), as the benchmark times it.
    let models = std::env::var("GLIDEWRIGHT_MODELS")
        .unwrap_or_else(|_| concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/").to_string());
    let json = std::fs::read_to_string(format!("{models}surrogate.json")).unwrap();
    let weights = std::fs::read(format!("{models}surrogate.safetensors")).unwrap();
    let s = Surrogate::from_bytes(&json, &weights).unwrap();
    let library = glidewright_hull::Library::shipped().unwrap();
    let base: Vec<Vec<f64>> = library.shapes.iter().map(|b| b.params.clone()).collect();
    let d = check(&s, &base);
    eprintln!("shipped model: worst difference {d:.2e}");
    // Designs in the span take the folded first layer: the same function.
    for (seed, &n) in BATCHES.iter().enumerate() {
        let data = in_span(&library, n, seed as u64);
        let batch: Vec<(&[f64], f64)> = data.iter().map(|(p, a)| (p.as_slice(), *a)).collect();
        let (d, at) = worst(&s.predict(&batch).unwrap(), &s.predict_candle(&batch).unwrap());
        eprintln!("in the span, batch {n}: worst difference {d:.2e} ({at})");
        let bound = in_span_bound(&s);
        assert!(d <= bound, "in the span, batch {n}: {d:e} at {at} (bound {bound:e})");
    }
    let all: Vec<(&[f64], f64)> = base.iter().map(|p| (p.as_slice(), 9.0)).collect();
    let (d, at) = worst(&s.predict(&all).unwrap(), &s.predict_candle(&all).unwrap());
    assert!(d <= 1e-6, "the base shapes: {d:e} at {at}");
    assert!(s.predict(&[]).unwrap().is_empty());
}

/// 30 random designs near the rest ellipsoid x 3 angles of a smooth function, and the designs.
#[cfg(feature = "train")]
fn synthetic() -> (Vec<glidewright_surrogate::train::Sample>, Vec<Vec<f64>>) {
    use glidewright_hull::PARAMS;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let mut samples = Vec::new();
    let mut base = Vec::new();
    for shape in 0..30 {
        let params: Vec<f64> = (0..PARAMS).map(|_| rng.random_range(-0.05..0.05)).collect();
        for a in [-10.0f64, 0.0, 10.0] {
            let target =
                [0.1 + 4.0 * params[0] * params[0] + 0.0004 * a * a, 0.06 * a + 2.0 * params[1], 0.01 * a - params[2]];
            samples.push(glidewright_surrogate::train::Sample {
                shape_id: format!("s{shape}"),
                params: params.clone(),
                aoa_deg: a,
                target,
                base: false,
            });
        }
        base.push(params);
    }
    (samples, base)
}

/// A model with the hull features: the kernel measures them by the span's coordinates for a
/// block in the span and by the design vector otherwise; both agree with candle's pass on
/// features measured from the design vector.
#[cfg(feature = "train")]
#[test]
fn fused_matches_candle_with_hull_features() {
    use glidewright_surrogate::train::{self, Schedule, TrainOptions};
    let (samples, base) = synthetic();
    let o = TrainOptions {
        hidden: vec![20, 33, 9],
        members: 2,
        epochs: 20,
        lr: 0.01,
        batch: 16,
        schedule: Schedule::Cosine,
        hull_features: true,
        ..TrainOptions::paper()
    };
    let t = train::train(&samples, &o, &glidewright_surrogate::DataSource::default()).unwrap();
    let s = Surrogate::from_bytes(&t.json(), &t.safetensors).unwrap();
    assert!(!s.meta.input_features.is_empty());
    check(&s, &base);
    let library = glidewright_hull::Library::shipped().unwrap();
    for (seed, &n) in BATCHES.iter().enumerate() {
        let data = in_span(&library, n, seed as u64);
        let batch: Vec<(&[f64], f64)> = data.iter().map(|(p, a)| (p.as_slice(), *a)).collect();
        let (d, at) = worst(&s.predict(&batch).unwrap(), &s.predict_candle(&batch).unwrap());
        eprintln!("hull features, in the span, batch {n}: worst difference {d:.2e} ({at})");
        assert!(d <= in_span_bound(&s), "hull features, in the span, batch {n}: {d:e} at {at}");
    }
}

#[cfg(feature = "train")]
#[test]
fn fused_matches_candle_on_a_small_odd_model() {
    use glidewright_surrogate::train::{self, Schedule, TrainOptions};
    let (samples, base) = synthetic();
    // Widths off the tile sizes, and another depth.
    for hidden in [vec![8, 5, 7], vec![20, 33]] {
        let o = TrainOptions {
            hidden: hidden.clone(),
            members: 3,
            epochs: 20,
            lr: 0.01,
            batch: 16,
            schedule: Schedule::Cosine,
            ..TrainOptions::paper()
        };
        let t = train::train(&samples, &o, &glidewright_surrogate::DataSource::default()).unwrap();
        let s = Surrogate::from_bytes(&t.json(), &t.safetensors).unwrap();
        assert_eq!(s.meta.hidden, hidden);
        let d = check(&s, &base);
        eprintln!("hidden {hidden:?}: worst difference {d:.2e}");
    }
}
