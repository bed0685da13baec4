//! Fits one target and prints the per-round history (a development aid, native only).
use glidewright_basefit::{all_targets, fit, FitOptions, TARGET_SEGMENTS, TARGET_STATIONS};
use glidewright_hull::ShapeSpace;

fn main() {
    let name = std::env::args().nth(1).unwrap_or("manta_ray".into());
    let rounds: usize = std::env::args().nth(2).map(|s| s.parse().unwrap()).unwrap_or(40);
    let space = ShapeSpace::default();
    let t = all_targets().into_iter().find(|t| t.name == name).expect("target");
    let mesh = t.mesh(TARGET_STATIONS, TARGET_SEGMENTS);
    glidewright_hull::validity::check(&mesh).expect("target valid");
    let start = std::time::Instant::now();
    let smooth_end: f64 = std::env::args().nth(3).map(|s| s.parse().unwrap()).unwrap_or(1e-5);
    let f = fit(&space, &mesh, FitOptions { rounds, smooth_end, ..Default::default() });
    println!("{name}: {:.2?}", start.elapsed());
    for (i, h) in f.history.iter().enumerate() {
        println!("round {i}: mean {:.3}%", 100.0 * h / 1.1);
    }
    println!("mean {:.3}% hausdorff {:.3}%", 100.0 * f.mean / 1.1, 100.0 * f.hausdorff / 1.1);
    println!("valid: {:?}", glidewright_hull::validity::check(&space.deform_unchecked(&f.params)));
}
