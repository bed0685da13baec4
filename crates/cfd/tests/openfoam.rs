//! A real OpenFOAM run end to end on a coarse mesh: the rest ellipsoid at 0 and 10 degrees.

use glidewright_cfd::case::{CaseSettings, Turbulence};
use glidewright_cfd::{run, Flow, MeshLevel, References};
use glidewright_hull::Ellipsoid;

#[test]
fn coarse_ellipsoid_gives_physical_coefficients() {
    if std::process::Command::new("simpleFoam").arg("-help").output().is_err() {
        panic!("OpenFOAM is not installed: run scripts/setup");
    }
    let hull = Ellipsoid { resolution: 4, ..Ellipsoid::default() }.mesh();
    let settings = CaseSettings {
        flow: Flow::default(),
        mesh: MeshLevel::COARSE,
        refs: References::for_hull(&hull),
        iterations: 80,
        relax_u: 0.9,
        relax_turb: 0.7,
        turbulence: Turbulence::KOmegaSst,
    };
    let dir = tempfile::tempdir().unwrap();
    let meshed = run::mesh_case(&dir.path().join("case"), &hull, &settings, 0.0).unwrap();
    assert!(meshed.cells > 1000, "{} cells", meshed.cells);
    let zero = run::solve_angle(&meshed, &settings, 0.0).unwrap();
    let ten = run::solve_angle(&meshed, &settings, 10.0).unwrap();
    eprintln!("{} cells; 0 deg: {zero:?}\n10 deg: {ten:?}", meshed.cells);
    // A streamlined body: small drag on volume^(2/3), no lift at zero angle, positive lift and
    // more drag at a positive angle.
    assert!(zero.cd > 0.005 && zero.cd < 0.5, "cd {}", zero.cd);
    assert!(zero.cl.abs() < 0.2 * ten.cl.abs().max(0.01), "cl at 0 deg {}", zero.cl);
    assert!(ten.cl > 0.0, "cl at 10 deg {}", ten.cl);
    assert!(ten.cd > zero.cd);
}
