//! `glidewright fabricate` as a builder runs it: a folder of STLs, parts.json and README.txt, or
//! a clear error and no folder at all.

use std::path::Path;
use std::process::Command;

fn design_file(dir: &Path, shape: &str) -> std::path::PathBuf {
    let lib = glidewright_hull::Library::shipped().unwrap();
    let params = &lib.get(shape).unwrap().params;
    let path = dir.join(format!("{shape}.json"));
    std::fs::write(&path, serde_json::json!({"version": 1, "params": params}).to_string()).unwrap();
    path
}

fn fabricate(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_glidewright")).arg("fabricate").args(args).output().unwrap()
}

#[test]
fn a_hull_that_holds_the_tube_is_written_as_parts_with_their_report() {
    let dir = tempfile::tempdir().unwrap();
    // As a builder gets it: a share link to the base shape, the page's whole address.
    let lib = glidewright_hull::Library::shipped().unwrap();
    let weights: Vec<f64> = lib.shapes.iter().map(|s| if s.name == "myring_torpedo" { 1.0 } else { 0.0 }).collect();
    let link = glidewright_design::encode_link(&glidewright_design::DesignLink {
        design: glidewright_design::LinkedDesign::Weights(weights),
        aoa_deg: 4.0,
    });
    let address = format!("https://example.org/glidewright/#{link}");
    let out = dir.path().join("parts");
    let run = fabricate(&["--link", &address, "--out", out.to_str().unwrap()]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("parts.json")).unwrap()).unwrap();
    let parts = report["parts"].as_array().unwrap();
    assert!(parts.len() >= 4, "{report}");
    for part in parts {
        let bytes = std::fs::read(out.join(part["file"].as_str().unwrap())).unwrap();
        let units = glidewright_hull::formats::stated_units(&bytes);
        assert_eq!(units, Some(glidewright_hull::formats::Units::Millimetres));
        let mesh = glidewright_hull::formats::parse_stl(&bytes, glidewright_hull::formats::Units::Millimetres).unwrap();
        assert!(!mesh.triangles.is_empty());
        // Millimetres on the bed: from the origin up to the part's size there.
        let size = part["size_on_bed_mm"].as_array().unwrap();
        let hi = (0..3).map(|k| mesh.positions.iter().map(|p| p[k]).fold(f32::MIN, f32::max)).collect::<Vec<_>>();
        for k in 0..3 {
            assert!((hi[k] as f64 * 1000.0 - size[k].as_f64().unwrap()).abs() < 0.01, "{part}: {hi:?}");
        }
        assert_eq!(part["checks"]["closed_manifold"], true);
        assert_eq!(part["checks"]["fits_bed"], true);
    }
    let readme = std::fs::read_to_string(out.join("README.txt")).unwrap();
    assert!(readme.contains("screws M3 x 16 mm"), "{readme}");
    // Nothing but the parts: no staging folder left beside it.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
}

#[test]
fn a_tube_the_hull_cannot_hold_a_bad_bed_and_a_used_folder_are_refused_with_no_output() {
    let dir = tempfile::tempdir().unwrap();
    let design = design_file(dir.path(), "seaglider");
    let out = dir.path().join("parts");
    let run = fabricate(&[design.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("cannot hold the 110 x 800 mm tube") && stderr.contains("mm into the tube's room"),
        "{stderr}"
    );
    assert!(!out.exists(), "no folder for a refused design");

    let damaged = fabricate(&["--link", "https://example.org/#g1AAAA-not-a-design", "--out", out.to_str().unwrap()]);
    assert_eq!(damaged.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&damaged.stderr).contains("--link: this design link is damaged"),
        "{}",
        String::from_utf8_lossy(&damaged.stderr)
    );
    assert!(!out.exists());

    let bed = fabricate(&[design.to_str().unwrap(), "--out", out.to_str().unwrap(), "--bed", "256x256"]);
    assert_eq!(bed.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bed.stderr).contains("--bed must be three lengths"));

    // The fab crate's range, named by the flag here (the page names its field).
    let wall = fabricate(&[design.to_str().unwrap(), "--out", out.to_str().unwrap(), "--wall", "50"]);
    assert_eq!(wall.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&wall.stderr);
    assert!(stderr.contains("--wall: the wall must be a number in 0.8..=20 mm, not 50"), "{stderr}");
    assert!(!out.exists());

    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("keep.txt"), "mine").unwrap();
    let used = fabricate(&[design.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(used.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&used.stderr).contains("exists and is not empty"));
    assert_eq!(std::fs::read_to_string(out.join("keep.txt")).unwrap(), "mine");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2, "no staging folder left");
}
