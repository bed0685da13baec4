//! A real OpenFOAM run end to end on a coarse mesh: the rest ellipsoid at 0 and 10 degrees.

use glidewright_cfd::case::{CaseSettings, Pipeline, Turbulence};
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
        inlet_tu: Turbulence::KOmegaSst.default_inlet_tu(),
        half_domain: true,
        warm_start: false,
        pipeline: Pipeline::Two,
    };
    let dir = tempfile::tempdir().unwrap();
    let meshed = run::mesh_case(&dir.path().join("case"), &hull, &settings, 0.0).unwrap();
    assert!(meshed.cells > 1000, "{} cells", meshed.cells);
    // The version is the one the real log.blockMesh names (a v-release of OpenFOAM.com).
    assert!(meshed.openfoam.starts_with('v') && meshed.openfoam.len() >= 5, "version {}", meshed.openfoam);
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

fn coarse_settings(hull: &glidewright_hull::TriMesh) -> CaseSettings {
    CaseSettings {
        flow: Flow::default(),
        mesh: MeshLevel::COARSE,
        refs: References::for_hull(hull),
        iterations: 60,
        relax_u: 0.9,
        relax_turb: 0.7,
        turbulence: Turbulence::KOmegaSst,
        inlet_tu: Turbulence::KOmegaSst.default_inlet_tu(),
        half_domain: true,
        warm_start: false,
        pipeline: Pipeline::Two,
    }
}

#[test]
fn a_blow_up_is_retried_with_robust_settings() {
    let hull = Ellipsoid { resolution: 4, ..Ellipsoid::default() }.mesh();
    // Over-relaxed momentum (1.6) blows SIMPLE up; the retry's 0.5 / 0.4 must recover it.
    let settings = CaseSettings { relax_u: 1.6, relax_turb: 1.6, ..coarse_settings(&hull) };
    let dir = tempfile::tempdir().unwrap();
    let meshed = run::mesh_case(&dir.path().join("case"), &hull, &settings, 0.0).unwrap();
    let r = run::solve_angle(&meshed, &settings, 0.0).unwrap();
    eprintln!("{r:?}");
    assert!(r.retried, "the over-relaxed first try should not have been accepted");
    assert!(r.cd > 0.005 && r.cd < 0.5, "cd {}", r.cd);
}

#[test]
fn a_case_that_diverges_on_the_retry_too_is_an_error_with_its_reason() {
    let hull = Ellipsoid { resolution: 4, ..Ellipsoid::default() }.mesh();
    // Negative viscosity: anti-diffusion no relaxation can tame.
    let mut settings = coarse_settings(&hull);
    settings.flow.nu = -1e-3;
    let dir = tempfile::tempdir().unwrap();
    let meshed = run::mesh_case(&dir.path().join("case"), &hull, &settings, 0.0).unwrap();
    let err = run::solve_angle(&meshed, &settings, 0.0).unwrap_err();
    eprintln!("{err}");
    assert!(matches!(err, run::CfdError::Diverged { .. }), "{err}");
    assert!(err.to_string().contains("blew up"), "{err}");
    assert!(dir.path().join("case/log.simpleFoam.0.retry").exists(), "no retry was made");
}

#[test]
fn a_solver_killed_from_outside_is_a_machine_error_not_a_divergence() {
    let hull = Ellipsoid { resolution: 4, ..Ellipsoid::default() }.mesh();
    let settings = CaseSettings { iterations: 2000, ..coarse_settings(&hull) };
    let dir = tempfile::tempdir().unwrap();
    let case = dir.path().join("case");
    let meshed = run::mesh_case(&case, &hull, &settings, 0.0).unwrap();
    // The out-of-memory killer's way: SIGKILL to this case's simpleFoam (found by its working
    // directory, so that other tests' solvers are left alone).
    let killer = std::thread::spawn({
        let case = case.canonicalize().unwrap();
        move || {
            for _ in 0..600 {
                for entry in std::fs::read_dir("/proc").unwrap().flatten() {
                    let p = entry.path();
                    let comm = std::fs::read_to_string(p.join("comm")).unwrap_or_default();
                    // At once: a coarse case could settle (and exit cleanly) within a second.
                    if comm.trim() == "simpleFoam"
                        && std::fs::read_link(p.join("cwd")).ok().as_deref() == Some(case.as_path())
                    {
                        let pid = entry.file_name().to_string_lossy().to_string();
                        assert!(std::process::Command::new("kill")
                            .args(["-s", "KILL", &pid])
                            .status()
                            .unwrap()
                            .success());
                        return;
                    }
                }
                std::thread::sleep(std::time::Duration::from_millis(50));
            }
            panic!("simpleFoam never started");
        }
    });
    let err = run::solve_angle(&meshed, &settings, 0.0).unwrap_err();
    killer.join().unwrap();
    eprintln!("{err}");
    assert!(err.is_machine(), "{err}");
    assert!(!case.join("log.simpleFoam.0.retry").exists(), "a killed solver was retried as if it had diverged");
}

#[test]
fn a_coarse_transition_case_converges_and_its_layers_lower_the_first_cells_y_plus() {
    let hull = Ellipsoid { resolution: 4, ..Ellipsoid::default() }.mesh();
    let dir = tempfile::tempdir().unwrap();
    // Wall functions on the plain coarse mesh: the reference y+.
    let plain = coarse_settings(&hull);
    let meshed = run::mesh_case(&dir.path().join("plain"), &hull, &plain, 5.0).unwrap();
    assert!(meshed.layers.is_none());
    let sst = run::solve_angle(&meshed, &plain, 5.0).unwrap();
    let sst_y = sst.y_plus.expect("the yPlus function object wrote y+ when the solver stopped");
    // The transition model on the same mesh level with prism layers.
    let lm = CaseSettings::standard(Flow::default(), MeshLevel::COARSE_WALL, &hull, 1200, Turbulence::KOmegaSstLm);
    let layered = run::mesh_case(&dir.path().join("layered"), &hull, &lm, 5.0).unwrap();
    let layers = layered.layers.expect("the layer table was read");
    let r = run::solve_angle(&layered, &lm, 5.0).unwrap();
    let y = r.y_plus.expect("y+ on the layered case");
    eprintln!("{} -> {} cells; layers {layers:?}; SST {sst:?}\nSSTLM {r:?}", meshed.cells, layered.cells);
    assert!(layered.cells > meshed.cells, "no layer cells were added");
    assert!(layers.mean_layers > 0.0 && layers.asked > 1, "{layers:?}");
    assert!(r.converged, "the transition model did not settle: {r:?}");
    assert!(r.residuals.contains_key("gammaInt") && r.residuals.contains_key("ReThetat"), "{:?}", r.residuals);
    assert!(r.cd > 0.005 && r.cd < 0.5 && r.cl > 0.0, "{r:?}");
    assert!(y.min > 0.0 && y.min <= y.mean && y.mean <= y.max && y.max.is_finite(), "{y:?}");
    assert!(y.under_one.is_some_and(|f| (0.0..=1.0).contains(&f)), "no y+ per face on the wall level: {y:?}");
    assert!(sst_y.under_one.is_none(), "the data set's levels write no per-face y+");
    assert!(
        y.mean < 0.5 * sst_y.mean,
        "layers should bring the first cell closer to the wall: y+ {y:?} against {sst_y:?}"
    );
    assert!(layered.dir.join("case.foam").exists(), "no case.foam for ParaView");
    // The solver was stopped the OpenFOAM way: its settled fields are on disk.
    let written = std::fs::read_dir(&layered.dir).unwrap().flatten().any(|e| {
        e.file_name().to_str().and_then(|n| n.parse::<f64>().ok()).is_some_and(|t| t > 0.0)
            && e.path().join("gammaInt").exists()
    });
    assert!(written, "no time folder with the settled fields");
}

#[test]
fn a_kept_case_reruns_with_its_allrun() {
    let hull = Ellipsoid { resolution: 4, ..Ellipsoid::default() }.mesh();
    let settings = coarse_settings(&hull);
    let dir = tempfile::tempdir().unwrap();
    let kept = glidewright_cfd::keep::KeptCases::new(&dir.path().join("kept")).unwrap();
    let meshed = run::Meshed {
        options: glidewright_cfd::HullOptions::keeping(Some(kept.hull("ellipsoid"))),
        ..run::mesh_case(&dir.path().join("case"), &hull, &settings, 0.0).unwrap()
    };
    let r = run::solve_angle(&meshed, &settings, 5.0).unwrap();
    let case = dir.path().join("kept/ellipsoid/5deg");
    for part in ["case.foam", "Allrun", "constant/polyMesh/faces", "0/U", "system/controlDict"] {
        assert!(case.join(part).exists(), "the kept case has no {part}");
    }
    let written = |case: &std::path::Path| {
        std::fs::read_dir(case)
            .unwrap()
            .flatten()
            .filter_map(|e| e.file_name().to_str()?.parse::<u32>().ok().filter(|&t| t > 0))
            .max()
    };
    assert!(written(&case).is_some(), "no settled fields were kept");
    let history = |case: &std::path::Path| {
        let text = std::fs::read_to_string(case.join("postProcessing/forceCoeffs1/0/coefficient.dat")).unwrap();
        text.lines().filter(|l| !l.starts_with('#')).map(String::from).collect::<Vec<_>>()
    };
    let before = history(&case);
    let status = std::process::Command::new("sh").arg(case.join("Allrun")).status().unwrap();
    assert!(status.success(), "Allrun failed; see {}", case.join("log.simpleFoam.Allrun").display());
    let after = history(&case);
    eprintln!("settled at {} iterations (converged {}); rerun: {} iterations", r.iterations, r.converged, after.len());
    // The rerun goes on to endTime; up to where the kept run stopped it repeats it line for line.
    assert!(after.len() >= before.len() && !before.is_empty(), "{} rows then, {} now", before.len(), after.len());
    assert_eq!(&after[..before.len()], &before[..], "the rerun's coefficient history differs");
    // endTime: the iteration limit of the try kept (a retry has twice the first's).
    let limit = settings.iterations * if r.retried { 2 } else { 1 };
    assert_eq!(after.len(), limit, "the rerun did not run to endTime");
    assert_eq!(written(&case), Some(limit as u32), "the rerun wrote no fields at endTime");
}

/// Records what a run reports.
#[derive(Default)]
struct Recorder {
    stages: std::sync::Mutex<Vec<glidewright_cfd::Stage>>,
    iterations: std::sync::Mutex<Vec<(usize, f64, f64)>>,
}

impl glidewright_cfd::Progress for Recorder {
    fn stage(&self, stage: glidewright_cfd::Stage) {
        self.stages.lock().unwrap().push(stage);
    }
    fn iteration(&self, iteration: usize, cd: f64, cl: f64) {
        self.iterations.lock().unwrap().push((iteration, cd, cl));
    }
}

#[test]
fn a_run_reports_its_stages_and_iterations_as_it_goes() {
    let hull = Ellipsoid { resolution: 4, ..Ellipsoid::default() }.mesh();
    let settings = coarse_settings(&hull);
    let dir = tempfile::tempdir().unwrap();
    let recorder = std::sync::Arc::new(Recorder::default());
    let options = glidewright_cfd::HullOptions { keep: None, progress: Some(recorder.clone()) };
    let run = glidewright_cfd::run_hull(&hull, &settings, &[0.0, 5.0], &dir.path().join("case"), &options).unwrap();
    use glidewright_cfd::Stage::*;
    let stages = recorder.stages.lock().unwrap().clone();
    // A coarse angle that does not settle in 60 iterations is retried: said as its own stage.
    assert_eq!(stages[..2], [Meshing, Solving { aoa_deg: 0.0, retry: false }]);
    assert!(stages.contains(&Solving { aoa_deg: 5.0, retry: false }), "{stages:?}");
    let retried = run.angles.iter().filter_map(|a| a.solved()).filter(|a| a.retried).count();
    assert_eq!(stages.iter().filter(|s| matches!(s, Solving { retry: true, .. })).count(), retried);
    let iterations = recorder.iterations.lock().unwrap().clone();
    assert!(iterations.len() >= 2, "the solver's iterations as they came: {iterations:?}");
    assert!(iterations.windows(2).any(|w| w[1].0 > w[0].0), "iterations move on: {iterations:?}");
    // The last report of the last angle is one of its iterations: near what it settled to.
    let solved = run.angles.last().and_then(|a| a.solved()).expect("5 deg solved");
    let &(_, cd, _) = iterations.last().unwrap();
    assert!((cd - solved.cd).abs() < 0.05 * solved.cd.abs(), "last reported Cd {cd} against {}", solved.cd);
}

#[test]
fn renumbering_the_cells_leaves_the_coefficients_and_the_cell_count() {
    let hull = Ellipsoid { resolution: 4, ..Ellipsoid::default() }.mesh();
    let dir = tempfile::tempdir().unwrap();
    let [one, two] = [Pipeline::One, Pipeline::Two].map(|pipeline| {
        let settings = CaseSettings { pipeline, iterations: 150, ..coarse_settings(&hull) };
        let case = dir.path().join(format!("pipeline-{pipeline}"));
        let meshed = run::mesh_case(&case, &hull, &settings, 10.0).unwrap();
        assert_eq!(case.join("log.renumberMesh").exists(), pipeline.renumbers(), "pipeline {pipeline}");
        (meshed.cells, run::solve_angle(&meshed, &settings, 10.0).unwrap())
    });
    eprintln!("pipeline 1: {one:?}\npipeline 2: {two:?}");
    assert_eq!(one.0, two.0, "the same cells, in another order");
    let (a, b) = (one.1, two.1);
    assert!((a.cd - b.cd).abs() <= 0.005 * a.cd.abs(), "Cd {} against {}", b.cd, a.cd);
    assert!((a.cl - b.cl).abs() <= 0.005 * (a.cl.abs() + a.cd.abs()), "Cl {} against {}", b.cl, a.cl);
}

#[test]
fn warm_started_angles_give_the_cold_coefficients_within_half_a_percent() {
    let hull = Ellipsoid { resolution: 4, ..Ellipsoid::default() }.mesh();
    let dir = tempfile::tempdir().unwrap();
    let angles = [5.0, 10.0, 15.0];
    let [cold, warm] = [false, true].map(|warm_start| {
        let settings = CaseSettings { warm_start, iterations: 200, ..coarse_settings(&hull) };
        let case = dir.path().join(if warm_start { "warm" } else { "cold" });
        let run = run::run_hull(&hull, &settings, &angles, &case, &Default::default()).unwrap();
        run.angles.iter().map(|a| a.solved().unwrap().clone()).collect::<Vec<_>>()
    });
    for (c, w) in cold.iter().zip(&warm) {
        eprintln!(
            "{} deg: cold {} its Cd {:.5} Cl {:.5}; warm {} its Cd {:.5} Cl {:.5}",
            c.aoa_deg, c.iterations, c.cd, c.cl, w.iterations, w.cd, w.cl
        );
        assert!(c.converged && w.converged, "{c:?}\n{w:?}");
        assert_eq!(w.warm_start, w.aoa_deg != angles[0], "only the first angle starts from rest");
        assert!(!c.warm_start);
        assert!((w.cd - c.cd).abs() <= 0.005 * c.cd.abs(), "Cd {} warm against {} cold", w.cd, c.cd);
        assert!((w.cl - c.cl).abs() <= 0.005 * (c.cl.abs() + c.cd.abs()), "Cl {} warm against {} cold", w.cl, c.cl);
    }
}
