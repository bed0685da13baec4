//! Arbitrary bytes as an STL file (`cfd run --stl`, the page's "Open STL"): parsed, then checked
//! as a hull. Nothing may panic or hang, and a mesh that parses indexes only its own vertices,
//! all of them finite.

#![no_main]

use glidewright_hull::formats::{parse_stl, Units};
use glidewright_hull::validity;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(mesh) = parse_stl(data, Units::Millimetres) else { return };
    let n = mesh.positions.len() as u32;
    assert!(mesh.triangles.iter().flatten().all(|&v| v < n));
    assert!(mesh.positions.iter().flatten().all(|c| c.is_finite()));
    // The size check of `read_hull_stl` aside, so that small fuzzed meshes reach the validity check.
    let _ = validity::check(&mesh);
});
