//! The base shapes of the library: their target surfaces, generated in code, and their fits
//! in the cage's shape space.
//!
//! Owns [`targets`] (20 marine animals and vehicles as lofted cross-sections, each with the
//! source of its proportions) and [`mod@fit`] (alternating closest-point correspondences and
//! regularised least squares, plus the symmetric mean / Hausdorff surface distances). The lab
//! binary runs it (`glidewright shapes fit`) and ships the result in `models/`.
//!
//! **Invariant:** native only, no IO: it returns values; the binary writes files. It depends on
//! the hull crate, parry3d (closest-point queries on triangle meshes, with a BVH) and nalgebra
//! (the small dense solves). Nothing in the browser depends on it: the browser reads the
//! fitted parameters from the library file.

pub mod fit;
pub mod targets;

use glidewright_hull::{library::BaseShape, Library, ShapeSpace, LAYOUT_VERSION};

pub use fit::{fit, surface_distance, Fit, FitOptions};
pub use targets::{all as all_targets, Target};

/// Target meshes are generated at this many stations and points around.
pub const TARGET_STATIONS: usize = 160;
/// See [`TARGET_STATIONS`].
pub const TARGET_SEGMENTS: usize = 128;

/// Fits every target (on `threads` threads) and returns the library in target order.
pub fn fit_library(space: &ShapeSpace, opts: FitOptions, threads: usize, log: impl Fn(&str) + Sync) -> Library {
    let targets = all_targets();
    let mut results: Vec<Option<BaseShape>> = (0..targets.len()).map(|_| None).collect();
    let next = std::sync::atomic::AtomicUsize::new(0);
    let slots = std::sync::Mutex::new(&mut results);
    std::thread::scope(|scope| {
        for _ in 0..threads.max(1) {
            scope.spawn(|| loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                let Some(t) = targets.get(i) else { break };
                let mesh = t.mesh(TARGET_STATIONS, TARGET_SEGMENTS);
                let f = fit(space, &mesh, opts);
                let length = targets::LENGTH;
                log(&format!(
                    "{:<20} mean {:.2}% hausdorff {:.2}% of length",
                    t.name,
                    100.0 * f.mean / length,
                    100.0 * f.hausdorff / length
                ));
                let shape = BaseShape {
                    name: t.name.to_string(),
                    kind: t.kind.to_string(),
                    source: t.source.to_string(),
                    params: f.params,
                    fit_mean: f.mean / length,
                    fit_hausdorff: f.hausdorff / length,
                };
                slots.lock().unwrap()[i] = Some(shape);
            });
        }
    });
    Library {
        layout_version: LAYOUT_VERSION,
        shapes: results.into_iter().map(|s| s.expect("every target fitted")).collect(),
    }
}
