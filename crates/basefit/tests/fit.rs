//! The base-shape fit: its targets, its distances, its start and its result.

use glidewright_basefit::fit::bounding_box_start;
use glidewright_basefit::{all_targets, fit, surface_distance, FitOptions};
use glidewright_hull::{validity, ShapeSpace};

#[test]
fn every_target_is_a_closed_valid_hull_of_the_library_length_with_a_source() {
    let targets = all_targets();
    assert_eq!(targets.len(), 20);
    for (i, t) in targets.iter().enumerate() {
        assert!(targets[..i].iter().all(|u| u.name != t.name), "duplicate {}", t.name);
        assert!(!t.source.is_empty() && (t.kind == "animal" || t.kind == "vehicle"), "{}", t.name);
        let mesh = t.mesh(40, 32);
        validity::check(&mesh).unwrap_or_else(|e| panic!("{}: {e}", t.name));
        let length = mesh.measures().length;
        assert!((length - glidewright_basefit::targets::LENGTH).abs() < 0.01, "{}: length {length}", t.name);
    }
}

#[test]
fn surface_distance_is_zero_to_itself_and_the_offset_of_a_shifted_copy() {
    let mesh = all_targets()[0].mesh(40, 32);
    let (mean, hausdorff) = surface_distance(&mesh, &mesh);
    assert!(mean < 1e-9 && hausdorff < 1e-9, "{mean} {hausdorff}");
    // Lifted by 1 mm: no point is further than that from the other surface.
    let lifted = mesh.map_positions(|p| [p[0], p[1], p[2] + 0.001]);
    let (mean, hausdorff) = surface_distance(&mesh, &lifted);
    assert!(mean > 1e-5 && mean <= 0.001 + 1e-6, "mean {mean}");
    assert!(hausdorff <= 0.001 + 1e-6, "hausdorff {hausdorff}");
}

#[test]
fn the_start_fills_the_target_box_and_the_fit_closes_in_on_the_target() {
    let space = ShapeSpace::default();
    let target = all_targets().into_iter().find(|t| t.name == "seaglider").expect("the seaglider target").mesh(80, 64);
    // Mean value coordinates reproduce affine maps: the start's hull has the target's box.
    let start = space.deform_unchecked(&bounding_box_start(&space, &target));
    let ((lo, hi), (tlo, thi)) = (start.bounds().unwrap(), target.bounds().unwrap());
    for k in 0..3 {
        assert!((lo[k] - tlo[k]).abs() < 1e-4 && (hi[k] - thi[k]).abs() < 1e-4, "axis {k}");
    }
    let (start_mean, _) = surface_distance(&start, &target);
    let short = fit(&space, &target, FitOptions { rounds: 4, ..FitOptions::default() });
    let opts = FitOptions { rounds: 12, ..FitOptions::default() };
    let f = fit(&space, &target, opts);
    assert!(!f.history.is_empty() && f.history.len() <= opts.rounds, "{:?}", f.history);
    assert!(f.mean < 0.5 * start_mean, "mean {} from the start's {start_mean}", f.mean);
    assert!(f.mean < short.mean, "12 rounds {} m, 4 rounds {} m", f.mean, short.mean);
    space.deform(&f.params).expect("the fit is a valid hull");
}
