//! `glidewright refine` on a copy of the data set: a round is proposed at the front of the
//! manifest, reported pending, and once its rows are in the data set it is reported against
//! them, the model is retrained and the next round proposed.
use std::path::Path;
use std::process::Command;

fn refine(dir: &Path) -> String {
    let out = refine_at(dir, "0,9");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8(out.stdout).unwrap()
}

fn refine_at(dir: &Path, aoa: &str) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_glidewright"))
        // No cross-validation of the retrained model: five more trainings that test nothing here.
        .args(["refine", "--aoa", aoa, "--evals", "300", "--restarts", "0", "--folds", "0"])
        .arg("--data")
        .arg(dir)
        .arg("--designs")
        .arg(dir.join("designs"))
        .arg("--report")
        .arg(dir.join("refine.md"))
        .arg("--model")
        .arg(dir.join("models"))
        .output()
        .unwrap()
}

fn front_ids(dir: &Path) -> Vec<String> {
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json")).unwrap()).unwrap();
    m["shapes"].as_array().unwrap().iter().take(3).map(|s| s["id"].as_str().unwrap().to_string()).collect()
}

/// A copy of the shipped model and data set in `dir`, without the real loop's rounds, so that
/// a loop there starts from round 1.
fn copy_data_set(dir: &Path) {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/");
    std::fs::create_dir(dir.join("models")).unwrap();
    for f in ["surrogate.json", "surrogate.safetensors"] {
        std::fs::copy(format!("{root}{f}"), dir.join("models").join(f)).unwrap();
    }
    // The data set without the real loop's rounds, so this one starts from round 1.
    let mut manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(format!("{root}dataset/manifest.json")).unwrap()).unwrap();
    manifest["shapes"].as_array_mut().unwrap().retain(|j| j["source"] != "design");
    std::fs::write(dir.join("manifest.json"), manifest.to_string()).unwrap();
    let csv = std::fs::read_to_string(format!("{root}dataset/cfd.csv")).unwrap();
    let kept: Vec<&str> = csv.lines().filter(|l| l.split(',').nth(1) != Some("design")).collect();
    std::fs::write(dir.join("cfd.csv"), kept.join("\n") + "\n").unwrap();
}

#[test]
fn a_round_that_cannot_be_finished_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    copy_data_set(dir);
    let manifest = std::fs::read(dir.join("manifest.json")).unwrap();
    // The second angle is out of the manifest's range: refused after the first one's optimum.
    let out = refine_at(dir, "0,95");
    assert!(!out.status.success());
    assert_eq!(std::fs::read(dir.join("manifest.json")).unwrap(), manifest, "the manifest changed");
    let left: Vec<_> = std::fs::read_dir(dir.join("designs"))
        .map(|d| d.flatten().map(|e| e.file_name()).collect())
        .unwrap_or_default();
    assert!(left.is_empty(), "a half round was left: {left:?}");
    // The loop goes on as if the call had not been made.
    assert!(refine(dir).contains("round 1: 2 designs added"));
}

#[test]
fn a_round_is_proposed_verified_reported_and_followed_by_the_next() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    copy_data_set(dir);
    let first = refine(dir);
    assert!(first.contains("round 1: 2 designs added"), "{first}");
    assert_eq!(&front_ids(dir)[..2], ["design-r1-aoap0.0", "design-r1-aoap9.0"]);
    assert!(first.contains("| 9 |") && first.contains("pending"), "{first}");
    // The base shapes that hold the tube (the fair rivals) follow at the round's angles, ahead
    // of the rest of the campaign.
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json")).unwrap()).unwrap();
    let jobs = m["shapes"].as_array().unwrap();
    let at = |id: &str| jobs.iter().position(|j| j["id"] == id).unwrap();
    let first_other = jobs.iter().position(|j| j["source"] != "design" && j["source"] != "base").unwrap();
    for holder in ["base-sea_turtle", "base-ocean_sunfish", "base-boxfish", "base-cuttlefish"] {
        assert!(at(holder) < first_other, "{holder} is not queued ahead");
        assert!(jobs[at(holder)]["angles"].as_array().unwrap().iter().any(|a| a == 9.0), "{holder} lacks 9 deg");
    }
    // Again before the campaign ran them: nothing new is proposed.
    let again = refine(dir);
    assert!(again.contains("not verified yet") && !again.contains("Round 2"), "{again}");

    // Stand in for the campaign: rows for the two designs, copied from converged rows of the
    // data set with the designs' ids and angles (the loop's bookkeeping is what is tested).
    let csv = std::fs::read_to_string(dir.join("cfd.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let template: Vec<&str> = csv.lines().nth(1).unwrap().split(',').collect();
    let mut text = csv.clone();
    for (id, aoa) in [("design-r1-aoap0.0", "0"), ("design-r1-aoap9.0", "9")] {
        let mut row: Vec<String> = template.iter().map(|s| s.to_string()).collect();
        row[col("shape_id")] = id.into();
        row[col("source")] = "design".into();
        row[col("aoa_deg")] = aoa.into();
        text.push_str(&row.join(","));
        text.push('\n');
    }
    std::fs::write(dir.join("cfd.csv"), text).unwrap();

    let weights_before = std::fs::read(dir.join("models/surrogate.safetensors")).unwrap();
    let next = refine(dir);
    assert!(next.contains("round 2: 2 designs added"), "{next}");
    assert!(next.contains("## Round 1") && next.contains("## Round 2"), "{next}");
    assert!(next.contains(" %"), "round 1 is reported against its CFD rows: {next}");
    assert_ne!(std::fs::read(dir.join("models/surrogate.safetensors")).unwrap(), weights_before, "no retraining");
    assert_eq!(&front_ids(dir)[..2], ["design-r2-aoap0.0", "design-r2-aoap9.0"]);
    assert!(std::fs::read_to_string(dir.join("refine.md")).unwrap().contains("## Round 2"));
}
