//! The CLI interface later issues rely on: shapes list/export/sample, design, and clear errors.

use std::process::Command;

fn glidewright(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_glidewright")).args(args).output().expect("runs")
}

fn stdout(o: &std::process::Output) -> String {
    assert!(o.status.success(), "failed: {}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8(o.stdout.clone()).unwrap()
}

#[test]
fn shapes_list_json_has_every_shape_with_its_fit_and_vector() {
    let rows: serde_json::Value = serde_json::from_str(&stdout(&glidewright(&["shapes", "list", "--json"]))).unwrap();
    let rows = rows.as_array().unwrap();
    assert_eq!(rows.len(), 20);
    for r in rows {
        assert!(r["name"].is_string());
        assert!(r["fit_mean"].as_f64().unwrap() < 0.02);
        assert!(r["fit_hausdorff"].as_f64().unwrap() >= r["fit_mean"].as_f64().unwrap());
        assert_eq!(r["params"].as_array().unwrap().len(), glidewright_hull::PARAMS);
    }
}

#[test]
fn export_sample_and_design_write_valid_meshes() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let stl = d.join("dolphin.stl");
    stdout(&glidewright(&["shapes", "export", "dolphin", "--out", stl.to_str().unwrap(), "--units", "mm"]));
    let bytes = std::fs::read(&stl).unwrap();
    let mesh = glidewright_hull::formats::read_hull_stl(&bytes, glidewright_hull::formats::Units::Millimetres).unwrap();
    assert!((mesh.measures().length - 1.1).abs() < 0.05);

    stdout(&glidewright(&["shapes", "sample", "--n", "3", "--seed", "5", "--out", d.join("s").to_str().unwrap()]));
    let design = d.join("s/sample-5-0002.json");
    assert!(d.join("s/sample-5-0002.stl").is_file());
    let out = d.join("out.stl");
    let json = stdout(&glidewright(&["design", design.to_str().unwrap(), "--stl", out.to_str().unwrap(), "--json"]));
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert!(v["measures"]["volume"].as_f64().unwrap() > 0.0);
    assert!(v["hull_distance"].as_f64().unwrap() < 1e-6, "a hull sample lies in the hull");
    // Files for people are millimetres, and say so in their header.
    let bytes = std::fs::read(out).unwrap();
    assert_eq!(glidewright_hull::formats::stated_units(&bytes), Some(glidewright_hull::formats::Units::Millimetres));
    glidewright_hull::formats::read_hull_stl(&bytes, glidewright_hull::formats::Units::Millimetres).unwrap();

    stdout(&glidewright(&["shapes", "export", "--all", "--out", d.join("all").to_str().unwrap()]));
    assert_eq!(std::fs::read_dir(d.join("all")).unwrap().count(), 20);
}

#[test]
fn bad_design_files_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        ("{not json", "not a design file"),
        (r#"{"version": 7, "params": []}"#, "layout version 7"),
        (r#"{"version": 1, "params": [0.1]}"#, "has 1 entries"),
    ];
    for (i, (text, message)) in cases.iter().enumerate() {
        let f = dir.path().join(format!("bad{i}.json"));
        std::fs::write(&f, text).unwrap();
        let o = glidewright(&["design", f.to_str().unwrap(), "--stl", dir.path().join("x.stl").to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(1));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(message), "{err}");
        assert!(!dir.path().join("x.stl").exists(), "nothing written for a bad design");
    }
    let o = glidewright(&["shapes", "export", "unicorn", "--out", "x.stl"]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("no base shape 'unicorn'"));
}

#[test]
fn cfd_run_refuses_a_bad_stl_before_meshing() {
    let dir = tempfile::tempdir().unwrap();
    let stl = dir.path().join("bad.stl");
    std::fs::write(&stl, b"solid x\n  facet normal 0 0 1\n    outer loop\n      vertex 0 0 0\n").unwrap();
    let case = dir.path().join("case");
    let o = glidewright(&["cfd", "run", "--stl", stl.to_str().unwrap(), "--case-dir", case.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("refused") && err.contains("truncated"), "{err}");
    assert!(!case.exists(), "no case is written for a refused STL");
    let o = glidewright(&["cfd", "run", "--stl", stl.to_str().unwrap(), "--aoa", "0,abc"]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("--aoa"));
}

#[test]
fn a_pipeline_version_or_bench_shape_that_does_not_exist_is_refused_before_any_cfd() {
    let refused = |args: &[&str], why: &str| {
        let o = glidewright(args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && err.contains(why), "{args:?}: {err}");
    };
    refused(&["cfd", "run", "--stl", "hull.stl", "--pipeline", "3"], "unknown pipeline 3 (this build runs 1 and 2)");
    refused(&["cfd", "bench", "--pipelines", "1,two"], "a pipeline is a number, not 'two'");
    let manifest = concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/dataset/manifest.json");
    let bench = |more: &[&str], why: &str| {
        refused(&[&["cfd", "bench", "--manifest", manifest, "--ids"][..], more].concat(), why)
    };
    bench(&["base-seaglider,unicorn"], "no shape 'unicorn'");
    bench(&["base-seaglider", "--pipelines", "2,1,2"], "pipeline 2 is named twice");
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("cfd.csv"), "earlier rows").unwrap();
    bench(&["base-seaglider", "--out", dir.path().to_str().unwrap()], "is not empty");
}

const MODEL: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../models");

#[test]
fn optimize_writes_a_design_file_that_simulate_flies() {
    let dir = tempfile::tempdir().unwrap();
    let (design, stl) = (dir.path().join("best.json"), dir.path().join("best.stl"));
    let out = stdout(&glidewright(&[
        "optimize",
        "--aoa",
        "9",
        "--seed",
        "1",
        "--evals",
        "600",
        "--json",
        "--model",
        MODEL,
        "--out",
        design.to_str().unwrap(),
        "--stl",
        stl.to_str().unwrap(),
    ]));
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    for key in ["aoa_deg", "ld", "cd", "cl", "evals", "seconds", "params"] {
        assert!(!v[key].is_null(), "{key} missing in {out}");
    }
    assert_eq!(v["params"].as_array().unwrap().len(), glidewright_hull::PARAMS);
    let file: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&design).unwrap()).unwrap();
    assert_eq!(file["aoa_deg"], 9.0);
    assert!(file["predicted"]["ld"].is_number() && file["model"]["weights_fnv64"].is_string());
    assert!(std::fs::metadata(&stl).unwrap().len() > 84);

    let sim = stdout(&glidewright(&[
        "simulate",
        "--design",
        design.to_str().unwrap(),
        "--aoa",
        "9",
        "--duration",
        "60",
        "--json",
        "--model",
        MODEL,
    ]));
    let s: serde_json::Value = serde_json::from_str(&sim).unwrap();
    for key in
        ["glide_angle_deg", "speed", "vx", "vz", "shifter_mm", "ballast_kg", "energy_per_km_j", "aoa_deg", "cd", "cl"]
    {
        assert!(s["steady"][key].is_number() || s["steady"][key].is_boolean(), "steady.{key} missing");
    }
    assert_eq!(s["samples"].as_array().unwrap().len(), 61);
}

/// One unit rule: `optimize --stl` writes millimetres (what a slicer wants) and `cfd run`, reading
/// the unit from the file, meshes and solves the same hull at its real size.
#[test]
fn an_optimized_stl_runs_through_cfd_as_it_is() {
    let dir = tempfile::tempdir().unwrap();
    let (design, stl) = (dir.path().join("best.json"), dir.path().join("best.stl"));
    let (d, s) = (design.to_str().unwrap(), stl.to_str().unwrap());
    stdout(&glidewright(&["optimize", "--aoa", "4", "--evals", "200", "--model", MODEL, "--out", d, "--stl", s]));
    let out = stdout(&glidewright(&[
        "cfd",
        "run",
        "--stl",
        s,
        "--level",
        "coarse",
        "--iterations",
        "30",
        "--aoa",
        "4",
        "--json",
    ]));
    let run: serde_json::Value = serde_json::from_str(&out).unwrap();
    // The reference length is the hull's: about a metre, not a thousand.
    let length = run["references"]["length"].as_f64().unwrap();
    assert!((0.5..3.0).contains(&length), "reference length {length} m");
    assert!(run["angles"][0]["cd"].as_f64().unwrap() > 0.0, "{out}");
}

#[test]
fn simulate_with_gravers_slocum_settles_into_the_published_glide() {
    let out = stdout(&glidewright(&["simulate", "--hydro", "graver", "--aoa", "2.0", "--duration", "600", "--json"]));
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let s = &v["steady"];
    assert!((s["glide_angle_deg"].as_f64().unwrap() + 25.0).abs() < 0.5, "{s}");
    assert!((s["speed"].as_f64().unwrap() - 0.30).abs() < 0.01, "{s}");
    assert_eq!(s["settled"], true);
}

#[test]
fn bad_optimizer_and_simulator_arguments_are_clear_errors() {
    let o = glidewright(&["optimize", "--aoa", "9", "--tube", "fat", "--model", MODEL]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--tube must be"));
    let o = glidewright(&["sweep", "--aoa", "10:0:2", "--model", MODEL]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("MIN:MAX:STEP"));
    let o = glidewright(&["simulate", "--hydro", "graver", "--aoa", "2", "--net-weight", "5"]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("beyond the engine"), "{}", String::from_utf8_lossy(&o.stderr));
    let o = glidewright(&["optimize", "--aoa", "9", "--model", "/nonexistent"]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("glidewright train"));
}

#[test]
fn negative_angles_are_values_not_flags() {
    // A row at -15 deg: the angle parses, and the error is about the row, not the argument.
    let o = glidewright(&["cfd", "reproduce", "no-such-shape", "--aoa", "-15", "--data", "/nonexistent"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(!err.contains("unexpected argument"), "{err}");
}

#[test]
fn design_reports_whether_the_tube_fits() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("turtle.json");
    stdout(&glidewright(&["shapes", "morph", "--t", "0", "--out", path.to_str().unwrap(), "sea_turtle", "sea_turtle"]));
    let v: serde_json::Value =
        serde_json::from_str(&stdout(&glidewright(&["design", path.to_str().unwrap(), "--json"]))).unwrap();
    assert_eq!(v["tube_depth_m"], 0.0, "the sea turtle holds the tube");
    stdout(&glidewright(&["shapes", "morph", "--t", "0", "--out", path.to_str().unwrap(), "shark", "shark"]));
    let v: serde_json::Value =
        serde_json::from_str(&stdout(&glidewright(&["design", path.to_str().unwrap(), "--json"]))).unwrap();
    assert!(v["tube_depth_m"].as_f64().unwrap() > 0.0, "the shark is too slender for it");
}

#[test]
fn infinite_or_out_of_range_numbers_are_refused_before_anything_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let out = |name: &str| dir.path().join(name).to_str().unwrap().to_string();
    let stl = out("e.stl");
    let e = glidewright(&["shapes", "ellipsoid", "--length", "inf", "--out", &stl]);
    assert!(!e.status.success() && String::from_utf8_lossy(&e.stderr).contains("extents must be positive"));
    let samples = out("samples");
    // Below the range every gamma draw can underflow to zero; inf is no concentration at all.
    for alpha in ["1e-9", "inf"] {
        let e = glidewright(&["shapes", "sample", "--n", "2", "--alpha", alpha, "--out", &samples]);
        assert!(!e.status.success() && String::from_utf8_lossy(&e.stderr).contains("--alpha must be in"), "{alpha}");
    }
    let manifest = out("manifest.json");
    let e = glidewright(&["cfd", "manifest", "--speed", "inf", "--out", &manifest]);
    assert!(!e.status.success(), "{}", String::from_utf8_lossy(&e.stdout));
    assert!(std::fs::read_dir(dir.path()).unwrap().next().is_none(), "something was written");
}

#[test]
fn numbers_that_once_panicked_hung_or_ran_the_machine_out_of_memory_are_usage_errors() {
    // Each of these panicked (population 0), hung or grew without bound before it was refused.
    let cases: [&[&str]; 8] = [
        &["optimize", "--aoa", "9", "--population", "0", "--model", MODEL],
        &["optimize", "--aoa", "9", "--population", "100000000", "--model", MODEL],
        &["optimize", "--aoa", "9", "--restarts", "1000000", "--model", MODEL],
        &["sweep", "--aoa", "0:10:1e-12", "--model", MODEL],
        &["simulate", "--hydro", "graver", "--aoa", "3", "--duration", "1e12"],
        &["simulate", "--hydro", "graver", "--aoa", "3", "--dt", "1e-300"],
        &["simulate", "--hydro", "graver", "--aoa", "3", "--dt", "100"],
        &["link", "--port", "/nonexistent", "monitor", "--seconds", "1e300"],
    ];
    for args in cases {
        let start = std::time::Instant::now();
        let o = glidewright(args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains("must be") || err.contains("at most"), "{args:?}: {err}");
        assert!(start.elapsed() < std::time::Duration::from_secs(30), "{args:?} took {:?}", start.elapsed());
    }
}

#[test]
fn an_input_that_never_ends_is_refused_not_buffered() {
    let o = glidewright(&["cfd", "run", "--stl", "/dev/zero"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("more than 200 MB"), "{err}");
    let o = glidewright(&["design", "/dev/zero"]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("more than 200 MB"));
}

#[test]
fn work_is_not_done_for_an_output_that_cannot_be_written_and_a_design_is_never_ignored() {
    let dir = tempfile::tempdir().unwrap();
    // A folder as the design file: refused before the optimisation, not after it.
    let o = glidewright(&["optimize", "--aoa", "9", "--out", dir.path().to_str().unwrap(), "--model", MODEL]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("is a folder"), "{err}");
    let o = glidewright(&["sweep", "--aoa", "0:4:2", "--optima", "/no/such/folder/optima.json", "--model", MODEL]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("does not exist"));
    // --hydro graver flies Graver's Slocum: a design beside it would be silently ignored.
    let design = dir.path().join("d.json");
    stdout(&glidewright(&["shapes", "morph", "--t", "0", "--out", design.to_str().unwrap(), "seaglider", "seaglider"]));
    let o = glidewright(&["simulate", "--hydro", "graver", "--design", design.to_str().unwrap(), "--aoa", "3"]);
    assert!(
        !o.status.success() && String::from_utf8_lossy(&o.stderr).contains("cannot be used with"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn eval_answers_every_line_a_bad_one_with_an_error_line() {
    use std::io::Write as _;
    let params = serde_json::to_string(&vec![0.0; glidewright_hull::PARAMS]).unwrap();
    let good = format!("{{\"params\":{params},\"aoa_deg\":5}}\n");
    let mut input = good.clone().into_bytes();
    input.extend_from_slice(b"\xff\xfe not text\n");
    input.extend_from_slice(b"{\"params\": 3}\n");
    input.extend_from_slice(good.as_bytes());
    input.extend_from_slice(format!("{{\"params\":{params},\"aoa_deg\":1e308}}\n").as_bytes());
    let mut child = Command::new(env!("CARGO_BIN_EXE_glidewright"))
        .args(["eval", "--model", MODEL])
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    child.stdin.take().unwrap().write_all(&input).unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success());
    let lines: Vec<serde_json::Value> =
        String::from_utf8(out.stdout).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(lines.len(), 5, "{lines:?}");
    assert!(lines[0]["ld"].is_number() && lines[3]["ld"].is_number(), "{lines:?}");
    assert_eq!(lines[0]["in_range"], true, "{lines:?}");
    // A valid hull at an angle no data covers: answered, but not in the model's range.
    assert_eq!(
        (lines[4]["valid"].clone(), lines[4]["in_range"].clone()),
        (serde_json::json!(true), serde_json::json!(false)),
        "{lines:?}"
    );
    assert!(lines[1]["error"].as_str().unwrap().contains("UTF-8"), "{lines:?}");
    assert!(lines[2]["error"].is_string(), "{lines:?}");
}

#[test]
fn verify_checks_every_design_before_the_first_cfd_case() {
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("good.json");
    let o = glidewright(&[
        "optimize",
        "--aoa",
        "9",
        "--evals",
        "300",
        "--restarts",
        "1",
        "--out",
        good.to_str().unwrap(),
        "--model",
        MODEL,
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let bad = dir.path().join("bad.json");
    std::fs::write(&bad, "{\"layout_version\": 1}").unwrap();
    let o = glidewright(&["verify", good.to_str().unwrap(), bad.to_str().unwrap(), "--level", "coarse"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(err.contains("bad.json"), "{err}");
    assert!(!err.contains("verifying"), "a CFD case started before the bad file was found: {err}");
}

#[test]
fn the_cfd_runs_and_the_dynamics_fly_in_the_same_water() {
    // Coefficients from the CFD's fluid are made forces with the dynamics' density.
    assert_eq!(glidewright_cfd::Flow::default().rho, glidewright_dynamics::SEAWATER_DENSITY);
}

#[test]
fn output_into_a_closed_pipe_ends_quietly() {
    // `glidewright simulate --json | head -c 100`: the reader goes away after a few bytes.
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_glidewright"))
        .args(["simulate", "--hydro", "graver", "--aoa", "3", "--json"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = [0u8; 100];
    std::io::Read::read_exact(child.stdout.as_mut().unwrap(), &mut first).unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn train_refuses_a_data_set_that_mixes_physics() {
    let dir = tempfile::tempdir().unwrap();
    let shipped =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/dataset/cfd.csv")).unwrap();
    let mut lines: Vec<String> = shipped.lines().take(60).map(String::from).collect();
    // One row of another physics among k-omega SST rows at fine.
    lines[40] = lines[40].replacen(",fine,kOmegaSST,", ",wall,laminar,", 1);
    std::fs::write(dir.path().join("cfd.csv"), lines.join("\n") + "\n").unwrap();
    let out = dir.path().join("model");
    let o =
        glidewright(&["train", "--data", dir.path().to_str().unwrap(), "--out", out.to_str().unwrap(), "--folds", "0"]);
    assert!(!o.status.success(), "trained on mixed physics");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("mixes physics") && err.contains("laminar at wall"), "{err}");
    assert!(!out.exists(), "wrote a model");
}
