//! The shipped library: every base shape fits within the bar and is a valid hull, and so are
//! 200 random convex-hull samples and a spread of morphs.

use glidewright_hull::{validity, Library, ShapeSpace};

#[test]
fn all_base_shapes_fit_under_two_percent_and_are_valid() {
    let lib = Library::shipped().unwrap();
    assert_eq!(lib.shapes.len(), 20);
    let space = ShapeSpace::default();
    for s in &lib.shapes {
        assert!(s.fit_mean < 0.02, "{} fit mean {}", s.name, s.fit_mean);
        space.deform(&s.params).unwrap_or_else(|e| panic!("{}: {e}", s.name));
    }
}

#[test]
fn two_hundred_hull_samples_are_valid_hulls() {
    let lib = Library::shipped().unwrap();
    let space = ShapeSpace::default();
    let hull = lib.hull();
    for (i, (x, _)) in hull.sample(200, 1.0, 2026).iter().enumerate() {
        let mesh = space.deform_unchecked(x);
        validity::check(&mesh).unwrap_or_else(|e| panic!("sample {i}: {e}"));
        assert!(mesh.measures().volume > 0.0);
    }
}

#[test]
fn morphs_are_valid_and_projection_holds_designs_to_the_hull() {
    let lib = Library::shipped().unwrap();
    let space = ShapeSpace::default();
    let hull = lib.hull();
    let ids = hull.morph_ids();
    assert_eq!(ids.len(), 190 * 10);
    for &(a, b, k) in ids.iter().step_by(37) {
        space.deform(&hull.morph(a, b, k)).unwrap_or_else(|e| panic!("morph {a}-{b}-{k}: {e}"));
    }
    // A point pushed out of the hull projects back onto it, closer than where it started.
    let mut x = hull.mean();
    x[10] += 0.5;
    let p = hull.project(&x);
    assert!(p.distance > 0.1 && p.distance <= 0.5 + 1e-9, "{}", p.distance);
    assert!(hull.contains(&p.point, 1e-6));
    assert!((p.weights.iter().sum::<f64>() - 1.0).abs() < 1e-9);
}
