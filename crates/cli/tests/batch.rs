//! The resumable CFD runner end to end with real OpenFOAM on a coarse mesh: killed in the middle,
//! restarted, it loses and duplicates nothing; bad shapes are refused rows, not crashes.

use std::collections::HashMap;
use std::os::unix::process::CommandExt as _;
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

fn write_manifest(dir: &Path) -> std::path::PathBuf {
    let rest = vec![0.0; glidewright_hull::PARAMS];
    // Every 13th entry moved: a slightly different hull, still valid.
    let bumped: Vec<f64> = (0..glidewright_hull::PARAMS).map(|i| if i % 13 == 0 { 0.01 } else { 0.0 }).collect();
    std::fs::write(
        dir.join("broken.stl"),
        "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nendloop\nendfacet\nendsolid\n",
    )
    .unwrap();
    let manifest = serde_json::json!({
        "layout_version": glidewright_hull::LAYOUT_VERSION,
        "mesh_level": "coarse",
        "iterations": 30,
        "angles": [0.0, 6.0],
        "shapes": [
            {"id": "rest", "source": "sample", "params": rest},
            {"id": "broken", "source": "stl", "stl": dir.join("broken.stl")},
            {"id": "bumped", "source": "sample", "params": bumped},
            {"id": "rest-again", "source": "sample", "params": rest, "angles": [3.0]},
        ]
    });
    let path = dir.join("manifest.json");
    std::fs::write(&path, manifest.to_string()).unwrap();
    path
}

fn batch(manifest: &Path, out: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_glidewright"));
    c.args(["cfd", "batch", "--workers", "2", "--manifest"]).arg(manifest).arg("--out").arg(out);
    c
}

/// (shape_id, aoa) -> how many rows of that job.
fn jobs_in(path: &Path) -> HashMap<(String, String), usize> {
    let mut seen = HashMap::new();
    let Ok(mut reader) = csv::Reader::from_path(path) else { return seen };
    for r in reader.records() {
        let r = r.unwrap();
        *seen.entry((r[0].to_string(), r[if path.ends_with("cfd.csv") { 3 } else { 2 }].to_string())).or_insert(0) += 1;
    }
    seen
}

#[test]
fn a_killed_batch_resumes_with_nothing_lost_or_duplicated() {
    let dir = tempfile::tempdir().unwrap();
    let manifest = write_manifest(dir.path());
    let out = dir.path().join("out");
    let rows = out.join("cfd.csv");

    // Start, wait for the first finished row, then kill the whole process group (runner and
    // OpenFOAM) with SIGKILL: the harshest stop there is.
    let mut child = batch(&manifest, &out).process_group(0).stderr(std::process::Stdio::null()).spawn().unwrap();
    let start = Instant::now();
    while jobs_in(&rows).is_empty() {
        assert!(start.elapsed() < Duration::from_secs(120), "no row after two minutes");
        assert!(child.try_wait().unwrap().is_none(), "the batch finished before it could be killed");
        std::thread::sleep(Duration::from_millis(50));
    }
    let status = Command::new("kill").args(["-s", "KILL", "--", &format!("-{}", child.id())]).status().unwrap();
    assert!(status.success());
    child.wait().unwrap();
    let before = jobs_in(&rows).len();
    assert!(before < 5, "killed too late to test anything ({before} rows)");

    let resumed = batch(&manifest, &out).output().unwrap();
    assert!(resumed.status.success(), "{}", String::from_utf8_lossy(&resumed.stderr));
    let summary: serde_json::Value = serde_json::from_slice(&resumed.stdout).unwrap();
    assert!(summary["skipped"].as_u64().unwrap() >= before as u64, "{summary}");

    let (done, failed) = (jobs_in(&rows), jobs_in(&out.join("failures.csv")));
    assert!(done.values().chain(failed.values()).all(|&n| n == 1), "duplicates: {done:?} {failed:?}");
    let mut all: Vec<_> = done.keys().chain(failed.keys()).cloned().collect();
    all.sort();
    let expect = [
        ("broken", "0"),
        ("broken", "6"),
        ("bumped", "0"),
        ("bumped", "6"),
        ("rest", "0"),
        ("rest", "6"),
        ("rest-again", "3"),
    ];
    assert_eq!(all, expect.map(|(a, b)| (a.to_string(), b.to_string())).to_vec());
    assert_eq!(failed.len(), 2, "only the broken STL fails: {failed:?}");
    let reasons = std::fs::read_to_string(out.join("failures.csv")).unwrap();
    assert!(reasons.contains("refused") && reasons.contains("STL"), "{reasons}");

    // Case folders keep only logs and the summary.
    let case = out.join("work/cases/rest");
    let kept: Vec<String> =
        std::fs::read_dir(&case).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
    assert!(kept.iter().all(|n| n.starts_with("log.") || n == "summary.json"), "{kept:?}");
    assert!(kept.iter().any(|n| n == "summary.json"));

    // A manifest that names no pipeline version is one from before the versions: its rows
    // go on being made by pipeline 1, and say so.
    let table = glidewright_cfd::table::read_rows(&rows).unwrap();
    assert!(table.iter().all(|r| r.pipeline == glidewright_cfd::case::Pipeline::One), "{table:?}");

    // `cfd reproduce` reruns a stored row from its design vector (and its pipeline) and gets its
    // numbers back.
    let rerun = Command::new(env!("CARGO_BIN_EXE_glidewright"))
        .args(["cfd", "reproduce", "bumped", "--aoa", "6", "--json", "--data"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(rerun.status.success(), "{}", String::from_utf8_lossy(&rerun.stderr));
    let r: glidewright_cfd::dataset::Reproduction = serde_json::from_slice(&rerun.stdout).unwrap();
    for (key, new, stored, spread) in
        [("cd", r.new.cd, r.stored.cd, r.stored.cd_std), ("cl", r.new.cl, r.stored.cl, r.stored.cl_std)]
    {
        assert!((new - stored).abs() <= 3.0 * spread + 1e-9, "{key}: {new} vs stored {stored} +- {spread}");
    }

    // A third run has nothing left to do.
    let again = batch(&manifest, &out).output().unwrap();
    let summary: serde_json::Value = serde_json::from_slice(&again.stdout).unwrap();
    assert_eq!(summary["rows"], 0, "{summary}");
    assert_eq!(summary["skipped"], 7);
}

#[test]
fn a_machine_without_openfoam_stops_the_batch_and_leaves_its_jobs_pending() {
    let dir = tempfile::tempdir().unwrap();
    let manifest = write_manifest(dir.path());
    let out = dir.path().join("out");
    let run = batch(&manifest, &out).env("PATH", "/nonexistent").output().unwrap();
    assert!(!run.status.success());
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(stderr.contains("jobs left pending") && stderr.contains("OpenFOAM"), "{stderr}");
    // Nothing was recorded against the shapes but the STL refused before any meshing.
    let failed = jobs_in(&out.join("failures.csv"));
    assert!(failed.keys().all(|(id, _)| id == "broken"), "{failed:?}");
    assert!(jobs_in(&out.join("cfd.csv")).is_empty());
}
