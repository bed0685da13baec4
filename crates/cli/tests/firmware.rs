//! The firmware in the emulator (`scripts/firmware qemu`: QEMU's mps2-an500 running the qemu
//! board), driven by `glidewright link` as a person drives the real glider: every parameter
//! from the firmware itself, a set kept across a save and a reset, a rogue set refused by the
//! firmware, a dive through every state, and a cut link making it surface by itself.
//!
//! Needs the board built (`scripts/firmware build`; `scripts/test` does it first) and
//! `qemu-system-arm` (`scripts/setup`).

use std::io::{BufRead, BufReader, Read, Write};
use std::os::unix::net::UnixStream;
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdout, Command, Output, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use glidewright_protocol::{encode_frame, param_index, Decoder, Message, ParamResult};

const BIN: &str = env!("CARGO_BIN_EXE_glidewright");

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The emulated glider, killed when dropped; its log lines arrive on `log`.
struct Emulator {
    child: Child,
    pty: String,
    state: PathBuf,
    log: mpsc::Receiver<String>,
}

impl Emulator {
    fn start(name: &str) -> Emulator {
        let elf = repo().join("target/firmware/thumbv7em-none-eabihf/release/glidewright-qemu");
        assert!(elf.exists(), "no qemu board at {}: run scripts/firmware build", elf.display());
        let state = std::env::temp_dir().join(format!("glidewright-qemu-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&state);
        let mut child = Command::new(repo().join("scripts/firmware"))
            .args(["qemu", "--state"])
            .arg(&state)
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("scripts/firmware qemu starts");
        let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
        let first = lines.next().expect("a first line").unwrap();
        let pty = first.strip_prefix("pty: ").unwrap_or_else(|| panic!("`pty: PATH` first, got {first:?}")).to_string();
        let log = forward(lines);
        let emulator = Emulator { child, pty, state, log };
        emulator.wait_for_log("booted", Duration::from_secs(20));
        emulator
    }

    fn link(&self, args: &[&str]) -> Output {
        let output = Command::new(BIN).args(["link", "--port", &self.pty]).args(args).output().expect("link runs");
        assert!(output.status.success(), "link {args:?}: {}", String::from_utf8_lossy(&output.stderr));
        output
    }

    /// The next log line containing `text`.
    fn wait_for_log(&self, text: &str, within: Duration) -> String {
        let deadline = Instant::now() + within;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.log.recv_timeout(left) {
                Ok(line) if line.contains(text) => return line,
                Ok(_) => {}
                Err(_) => panic!("no log line with {text:?} within {within:?}"),
            }
        }
    }

    /// Waits for homing at boot to finish (about 10 s of the plant's start).
    fn wait_idle(&self) {
        self.wait_for_log("state: Idle", Duration::from_secs(40));
    }

    /// Resets the emulated board (QEMU's monitor): RAM is lost, the parameter file is kept.
    fn reset(&self) {
        let mut monitor = UnixStream::connect(self.state.join("monitor.sock")).expect("the monitor's socket");
        monitor.write_all(b"system_reset\n").unwrap();
        // The monitor echoes the command and prompts again once it has run it: wait for that
        // second prompt before closing the socket, or the command may be dropped with it.
        monitor.set_read_timeout(Some(Duration::from_millis(200))).unwrap();
        let (mut seen, deadline) = (Vec::new(), Instant::now() + Duration::from_secs(10));
        while String::from_utf8_lossy(&seen).matches("(qemu)").count() < 2 {
            assert!(Instant::now() < deadline, "the monitor did not take system_reset");
            let mut buf = [0u8; 512];
            if let Ok(n) = monitor.read(&mut buf) {
                seen.extend_from_slice(&buf[..n]);
            }
        }
    }
}

fn forward(lines: std::io::Lines<BufReader<ChildStdout>>) -> mpsc::Receiver<String> {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        for line in lines.map_while(Result::ok) {
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    rx
}

impl Drop for Emulator {
    fn drop(&mut self) {
        // scripts/firmware kills QEMU on its way out.
        let _ = Command::new("kill").arg(self.child.id().to_string()).status();
        let _ = self.child.wait();
        let _ = std::fs::remove_dir_all(&self.state);
    }
}

fn stdout(output: &Output) -> String {
    String::from_utf8_lossy(&output.stdout).into_owned()
}

fn json(output: &Output) -> serde_json::Value {
    serde_json::from_slice(&output.stdout).unwrap_or_else(|e| panic!("{e}: {}", stdout(output)))
}

#[test]
fn the_firmware_lists_every_parameter_and_keeps_a_saved_set_across_a_reset() {
    let glider = Emulator::start("params");
    let all = json(&glider.link(&["get-all", "--json"]));
    let params = all.as_array().expect("a list of parameters");
    let names: Vec<&str> = params.iter().map(|p| p["name"].as_str().unwrap()).collect();
    let table: Vec<&str> = glidewright_protocol::PARAMS.iter().map(|spec| spec.name).collect();
    assert_eq!(names, table);
    // A value the firmware did not send would be null (the host's cache holds no default).
    let unsent: Vec<&str> =
        params.iter().filter(|p| !p["value"].is_f64()).map(|p| p["name"].as_str().unwrap()).collect();
    assert!(unsent.is_empty(), "the firmware sent no value for {unsent:?}");
    let version = params.iter().find(|p| p["name"] == "firmware_version").unwrap();
    assert_eq!(version["value"], 100.0, "the firmware's own 0.1.0");

    let set = glider.link(&["set", "dive_depth_m", "3.5", "--save"]);
    assert!(stdout(&set).contains("acknowledged"), "{}", stdout(&set));
    assert!(stdout(&set).contains("save: accepted"), "{}", stdout(&set));
    glider.link(&["set", "surface_wait_s", "42"]);
    assert!(glider.state.join("glider-params.bin").exists(), "the store's file");

    glider.reset();
    let booted = glider.wait_for_log("booted", Duration::from_secs(20));
    assert!(booted.contains("loaded: 15"), "the saved image loaded at boot: {booted}");
    assert!(stdout(&glider.link(&["get", "dive_depth_m"])).contains("3.5"), "saved: kept");
    assert!(stdout(&glider.link(&["get", "surface_wait_s"])).contains("10"), "not saved: the default again");
}

#[test]
fn the_firmware_itself_refuses_a_set_out_of_range() {
    let glider = Emulator::start("rogue");
    // The CLI refuses it before sending; a rogue host writes the frame itself.
    let mut port = serialport::new(&glider.pty, 115_200).timeout(Duration::from_millis(50)).open().unwrap();
    let index = param_index("shifter_mm").unwrap();
    let hello = Message::Hello(glidewright_protocol::Hello {
        protocol_version: glidewright_protocol::PROTOCOL_VERSION,
        firmware_version: String::new(),
        capabilities: glidewright_protocol::Capabilities::empty(),
    });
    port.write_all(&encode_frame(0, &hello).unwrap()).unwrap();
    port.write_all(&encode_frame(1, &Message::ParamSet { request_id: 9, index, value: 500.0 }).unwrap()).unwrap();
    let mut decoder = Decoder::new();
    let deadline = Instant::now() + Duration::from_secs(5);
    let ack = loop {
        assert!(Instant::now() < deadline, "no ack of the rogue set");
        let mut buf = [0u8; 256];
        let n = port.read(&mut buf).unwrap_or(0);
        let ack = decoder.push(&buf[..n]).into_iter().filter_map(Result::ok).find_map(|frame| match frame.message {
            Message::ParamAck { request_id: 9, value, result, .. } => Some((value, result)),
            _ => None,
        });
        if let Some(ack) = ack {
            break ack;
        }
    };
    assert_eq!(ack, (80.0, ParamResult::OutOfRange), "refused, the value unchanged");
    drop(port);
    assert!(stdout(&glider.link(&["get", "shifter_mm"])).contains("80"));
}

/// The states of `link monitor --json` lines, each once in order of first appearance.
fn states(output: &Output) -> Vec<String> {
    let mut states: Vec<String> = Vec::new();
    for line in stdout(output).lines() {
        let sample: serde_json::Value = serde_json::from_str(line).unwrap();
        let state = sample["state"].as_str().unwrap().to_string();
        if states.last() != Some(&state) {
            states.push(state);
        }
    }
    states
}

/// Settings for a short dive: turn at 1 m, a small engine stroke, a short wait.
fn shallow_dive(glider: &Emulator) {
    for (name, value) in
        [("dive_depth_m", "1"), ("descent_pump_ml", "-40"), ("ascent_pump_ml", "40"), ("surface_wait_s", "2")]
    {
        glider.link(&["set", name, value]);
    }
}

#[test]
fn a_commanded_dive_runs_through_every_state_with_telemetry() {
    let glider = Emulator::start("dive");
    glider.wait_idle();
    shallow_dive(&glider);
    glider.link(&["command", "start-dive"]);
    // The plant dives 1 m and back in about 40 s.
    let monitor = glider.link(&["monitor", "--seconds", "70", "--json"]);
    let seen = states(&monitor);
    let every = ["descending", "pumping", "ascending", "surfaced", "idle"];
    let first = seen.iter().position(|s| s == "descending").unwrap_or_else(|| panic!("no descent: {seen:?}"));
    assert_eq!(&seen[first..], every, "the dive's states in order");
    let deepest = stdout(&monitor)
        .lines()
        .map(|line| serde_json::from_str::<serde_json::Value>(line).unwrap()["depth_m"].as_f64().unwrap_or(0.0))
        .fold(0.0, f64::max);
    assert!(deepest >= 1.0, "reached {deepest} m");
}

#[test]
fn a_cut_link_makes_the_firmware_surface_within_link_timeout() {
    let glider = Emulator::start("cut");
    glider.wait_idle();
    shallow_dive(&glider);
    glider.link(&["set", "dive_depth_m", "5"]);
    glider.link(&["set", "link_timeout_s", "3"]);
    glider.link(&["command", "start-dive"]);
    // A host on the line for 5 s (its keep-alives hold the dive), then the cable is cut.
    let before = glider.link(&["monitor", "--seconds", "5", "--json"]);
    let last: serde_json::Value = serde_json::from_str(stdout(&before).lines().last().unwrap()).unwrap();
    assert_eq!(last["state"], "descending", "still diving while the host is there");
    let cut_ms = last["time_ms"].as_f64().unwrap();
    let aborted = glider.wait_for_log("state: Aborted", Duration::from_secs(10));
    assert!(aborted.contains("LinkLost"), "{aborted}");
    let at_ms: f64 = aborted.split(" at ").nth(1).unwrap().split(' ').next().unwrap().parse().unwrap();
    // The host's last frame came at most a keep-alive (1 s) before its last sample.
    let after_s = (at_ms - cut_ms) / 1000.0;
    assert!((2.0..=3.3).contains(&after_s), "aborted {after_s} s after the last sample, link_timeout_s 3");
    let surfaced = glider.link(&["monitor", "--seconds", "40", "--json"]);
    let depths: Vec<f64> = stdout(&surfaced)
        .lines()
        .map(|line| serde_json::from_str::<serde_json::Value>(line).unwrap()["depth_m"].as_f64().unwrap())
        .collect();
    assert!(depths.last().is_some_and(|&d| d < 0.05), "back at the surface: {:?}", depths.last());
}
