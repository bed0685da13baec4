//! `glidewright link` against `glidewright glider-sim` over a pseudo-terminal, as a person
//! would use them: read everything, set, refuse, read back, watch telemetry.

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Output, Stdio};

const BIN: &str = env!("CARGO_BIN_EXE_glidewright");

/// The simulator as a child process, killed when dropped (also when a test fails).
struct Simulator {
    child: Child,
    pty: String,
}

impl Simulator {
    fn start(speedup: f64) -> Simulator {
        Simulator::start_with(speedup, &[])
    }

    fn start_with(speedup: f64, extra: &[&str]) -> Simulator {
        let mut child = Command::new(BIN)
            .args(["glider-sim", "--speedup", &speedup.to_string()])
            .args(extra)
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("glider-sim starts");
        let mut first = String::new();
        BufReader::new(child.stdout.take().unwrap()).read_line(&mut first).unwrap();
        let pty = first.trim().strip_prefix("pty: ").unwrap_or_else(|| panic!("`pty: PATH` first, got {first:?}"));
        Simulator { pty: pty.to_string(), child }
    }

    fn link(&self, args: &[&str]) -> Output {
        Command::new(BIN).args(["link", "--port", &self.pty]).args(args).output().expect("link runs")
    }
}

impl Drop for Simulator {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn stdout(output: &Output) -> String {
    String::from_utf8_lossy(&output.stdout).into_owned()
}

fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

#[test]
fn a_backup_restores_only_after_yes_and_never_sends_what_the_table_refuses() {
    let sim = Simulator::start(1.0);
    let dir = std::env::temp_dir().join(format!("glidewright-backup-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("params.json");
    let all = sim.link(&["get-all", "--out", file.to_str().unwrap()]);
    assert!(all.status.success(), "{}", stderr(&all));
    let mut backup: serde_json::Value = serde_json::from_slice(&std::fs::read(&file).unwrap()).unwrap();
    assert_eq!(backup["format"], "glidewright-params/1");
    assert_eq!(backup["params"]["dive_depth_m"], 2.0);
    backup["params"]["dive_depth_m"] = 3.0.into();
    backup["params"]["shifter_mm"] = 500.0.into();
    std::fs::write(&file, backup.to_string()).unwrap();

    // Without --yes: the plan, and nothing sent.
    let plan = sim.link(&["set", "--from", file.to_str().unwrap()]);
    assert!(plan.status.success(), "{}", stderr(&plan));
    let out = stdout(&plan);
    assert!(out.contains("dive_depth_m") && out.contains("will be sent"), "{out}");
    assert!(out.contains("not sent: it must be from 0 to 160"), "{out}");
    assert!(out.contains("1 change to send; 1 line(s) the glider would refuse, not sent"), "{out}");
    assert!(out.contains("nothing sent: run again with --yes"), "{out}");
    assert!(stdout(&sim.link(&["get", "dive_depth_m"])).contains("dive_depth_m = 2 m"));

    // With --yes: the change, acknowledged; the refused value never reached the glider.
    let sent = sim.link(&["set", "--from", file.to_str().unwrap(), "--yes"]);
    assert!(sent.status.success(), "{}", stderr(&sent));
    assert!(stdout(&sent).contains("dive_depth_m = 3 m (acknowledged)"), "{}", stdout(&sent));
    assert!(stdout(&sim.link(&["get", "dive_depth_m"])).contains("dive_depth_m = 3 m"));
    assert!(stdout(&sim.link(&["get", "shifter_mm"])).contains("shifter_mm = 80 mm"));

    // A file that is not a backup: said, nothing read or sent.
    std::fs::write(&file, "{\"hello\": 1}").unwrap();
    let bad = sim.link(&["set", "--from", file.to_str().unwrap()]);
    assert!(!bad.status.success());
    assert!(stderr(&bad).contains("is not a parameter backup"), "{}", stderr(&bad));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn link_reads_sets_refuses_and_monitors_the_simulator() {
    let sim = Simulator::start(1.0);

    let all = sim.link(&["get-all", "--json"]);
    assert!(all.status.success(), "{}", stderr(&all));
    let params: serde_json::Value = serde_json::from_str(&stdout(&all)).unwrap();
    let params = params.as_array().unwrap();
    assert_eq!(params.len(), glidewright_protocol::PARAMS.len());
    for (spec, got) in glidewright_protocol::PARAMS.iter().zip(params) {
        assert_eq!(got["name"], spec.name);
        assert!(got["value"].is_number(), "{got}");
    }
    assert_eq!(params[1]["value"], 80.0);

    let set = sim.link(&["set", "shifter_mm", "90"]);
    assert!(set.status.success(), "{}", stderr(&set));
    assert!(stdout(&set).contains("shifter_mm = 90 mm (acknowledged)"), "{}", stdout(&set));

    let saved = sim.link(&["set", "dive_depth_m", "3", "--save"]);
    assert!(saved.status.success(), "{}", stderr(&saved));
    assert_eq!(stdout(&saved), "dive_depth_m = 3 m (acknowledged)\nsave: accepted\n");

    let refused = sim.link(&["set", "shifter_mm", "500"]);
    assert!(!refused.status.success());
    assert!(stderr(&refused).contains("shifter_mm = 500 refused, nothing sent"), "{}", stderr(&refused));

    let unknown = sim.link(&["get", "no_such_param"]);
    assert!(!unknown.status.success());
    assert!(stderr(&unknown).contains("no parameter is called `no_such_param`"), "{}", stderr(&unknown));

    let get = sim.link(&["get", "shifter_mm"]);
    assert!(get.status.success(), "{}", stderr(&get));
    assert_eq!(stdout(&get).trim(), "shifter_mm = 90 mm");
    let get = sim.link(&["get", "shifter_mm", "--json"]);
    let value: serde_json::Value = serde_json::from_str(&stdout(&get)).unwrap();
    assert_eq!(value["value"], 90.0);

    let watch = sim.link(&["monitor", "--seconds", "2", "--json"]);
    assert!(watch.status.success(), "{}", stderr(&watch));
    let samples: Vec<serde_json::Value> =
        stdout(&watch).lines().map(|line| serde_json::from_str(line).unwrap()).collect();
    // 5 Hz by default (a busy machine may lose a few).
    assert!((4..=12).contains(&samples.len()), "{} samples", samples.len());
    for sample in &samples {
        assert_eq!(sample["state"], "idle");
        assert!(sample["depth_m"].is_number() && sample["pitch_deg"].is_number());
    }
    // The shifter has reached its new setpoint.
    let last = samples.last().unwrap();
    assert!((last["shifter_mm"].as_f64().unwrap() - 90.0).abs() < 0.5, "{last}");
}

#[test]
fn a_dive_in_the_simulator_shows_in_the_telemetry() {
    // Twenty times real time: the descent to 10 m lasts about 5 s.
    let sim = Simulator::start(20.0);
    let set = sim.link(&["set", "dive_depth_m", "10"]);
    assert!(set.status.success(), "{}", stderr(&set));
    let dive = sim.link(&["command", "start-dive"]);
    assert!(dive.status.success(), "{}", stderr(&dive));
    assert_eq!(stdout(&dive).trim(), "start-dive: accepted");
    let again = sim.link(&["command", "start-dive"]);
    assert!(!again.status.success(), "one dive at a time");
    assert!(stderr(&again).contains("refused start-dive: a dive starts only from rest"), "{}", stderr(&again));

    let watch = sim.link(&["monitor", "--seconds", "3", "--json"]);
    assert!(watch.status.success(), "{}", stderr(&watch));
    let samples: Vec<serde_json::Value> =
        stdout(&watch).lines().map(|line| serde_json::from_str(line).unwrap()).collect();
    let depth = |s: &serde_json::Value| s["depth_m"].as_f64().unwrap();
    let deepest = samples.iter().map(depth).fold(0.0, f64::max);
    assert!(deepest > 0.5, "the glider went down: {deepest} m");
    assert!(samples.iter().any(|s| s["state"] == "descending"));
    assert!(samples.iter().any(|s| s["pitch_deg"].as_f64().unwrap() < -5.0), "nose down");

    let abort = sim.link(&["command", "abort"]);
    assert!(abort.status.success(), "{}", stderr(&abort));
    let unknown = sim.link(&["command", "explode"]);
    assert!(!unknown.status.success());
}

#[test]
fn the_simulator_flies_a_design_file() {
    const MODEL: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../models");
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("seaglider.json");
    let library = glidewright_hull::Library::shipped().unwrap();
    let shape = library.shapes.iter().find(|s| s.name == "seaglider").unwrap();
    std::fs::write(&file, glidewright_design::DesignRecord::new(shape.params.clone()).to_json()).unwrap();
    let sim = Simulator::start_with(20.0, &["--design", file.to_str().unwrap(), "--model", MODEL]);
    let set = sim.link(&["set", "dive_depth_m", "5"]);
    assert!(set.status.success(), "{}", stderr(&set));
    let dive = sim.link(&["command", "start-dive"]);
    assert_eq!(stdout(&dive).trim(), "start-dive: accepted", "{}", stderr(&dive));
    let watch = sim.link(&["monitor", "--seconds", "3", "--json"]);
    let samples: Vec<serde_json::Value> =
        stdout(&watch).lines().map(|line| serde_json::from_str(line).unwrap()).collect();
    let deepest = samples.iter().map(|s| s["depth_m"].as_f64().unwrap()).fold(0.0, f64::max);
    assert!(deepest > 0.5, "the design went down: {deepest} m");

    // A file that is no design is refused before anything is served.
    std::fs::write(&file, "{not json").unwrap();
    let bad =
        Command::new(BIN).args(["glider-sim", "--design", file.to_str().unwrap(), "--model", MODEL]).output().unwrap();
    assert!(!bad.status.success());
    assert!(
        String::from_utf8_lossy(&bad.stderr).contains("not a usable design"),
        "{}",
        String::from_utf8_lossy(&bad.stderr)
    );
}

#[test]
fn a_missing_port_is_a_clear_error() {
    let output = Command::new(BIN).args(["link", "--port", "/dev/no-such-glider", "get-all"]).output().unwrap();
    assert!(!output.status.success());
    assert!(stderr(&output).contains("opening /dev/no-such-glider"), "{}", stderr(&output));
}
