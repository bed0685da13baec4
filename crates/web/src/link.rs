//! The host end of the glider link for the page's Web Serial panel (`www/serial.js`): a
//! [`Link`](crate::link::Link) wraps the protocol's [`Host`](glidewright_protocol::Host), so that
//! JavaScript only moves bytes between the port's streams and this object, and draws what it
//! reports. Framing, checksums, the parameter table's checks, acks and resends, the dive log and
//! its measured glide, and the trim-to-parameter mapping all run here (in `glidewright-protocol`
//! and `glidewright-sim`).
//!
//! Everything that crosses to JavaScript is JSON text (events, the parameter table, status),
//! and every refusal is an error string that says what was refused and why.
//!
//! Target-independent (the `wasm_bindgen` attributes apply on wasm32 only), so it is tested
//! natively against the simulated glider.

use std::collections::VecDeque;

use glidewright_dynamics::{Hardware, Trim};
use glidewright_protocol::{
    Capabilities, CommandKind, CommandResult, DropReason, Hello, Host, HostConfig, HostError, HostEvent, HostRequest,
    Telemetry, PARAMS,
};
use glidewright_sim::{trim_setpoints, DiveLog, MeasureOptions};
use serde_json::{json, Value};
#[cfg(target_arch = "wasm32")]
use wasm_bindgen::prelude::*;

fn param_name(index: u16) -> &'static str {
    PARAMS.get(index as usize).map_or("?", |spec| spec.name)
}

fn param_unit(index: u16) -> &'static str {
    PARAMS.get(index as usize).map_or("", |spec| spec.unit)
}

fn capability_names(c: Capabilities) -> Vec<&'static str> {
    [
        (Capabilities::BUOYANCY_ENGINE, "buoyancy engine"),
        (Capabilities::MASS_SHIFTER, "mass shifter"),
        (Capabilities::ROLL_SERVO, "roll servo"),
        (Capabilities::IMU, "IMU"),
        (Capabilities::PRESSURE_SENSOR, "pressure sensor"),
        (Capabilities::SD_LOGGING, "microSD logging"),
        (Capabilities::SIMULATED, "simulated"),
    ]
    .into_iter()
    .filter(|(flag, _)| c.contains(*flag))
    .map(|(_, name)| name)
    .collect()
}

fn hello_json(hello: &Hello) -> Value {
    json!({
        "firmware": hello.firmware_version,
        "protocol_version": hello.protocol_version,
        "capabilities": capability_names(hello.capabilities),
        "simulated": hello.capabilities.contains(Capabilities::SIMULATED),
    })
}

fn telemetry_json(t: &Telemetry) -> Value {
    let mut v = serde_json::to_value(t).unwrap_or(Value::Null);
    if let Some(map) = v.as_object_mut() {
        map.insert("state".into(), json!(t.state.name()));
    }
    v
}

/// An `f32` as the JSON number of its shortest decimal form (6.6, not 6.599999904632568, which
/// `json!` would give by widening it to `f64`); `null` when not finite.
fn num(v: f32) -> Value {
    if v.is_finite() {
        v.to_string().parse::<f64>().map_or(Value::Null, |x| json!(x))
    } else {
        Value::Null
    }
}

/// The millisecond clock JavaScript passes (`performance.now()`), as the protocol's wrapping u32.
fn ms(now_ms: f64) -> u32 {
    if now_ms.is_finite() && now_ms > 0.0 {
        now_ms as u64 as u32
    } else {
        0
    }
}

/// The host end of one session with a glider: bytes in, bytes out, events as JSON.
#[cfg_attr(target_arch = "wasm32", wasm_bindgen)]
pub struct Link {
    host: Host,
    outgoing: Vec<u8>,
    events: VecDeque<Value>,
    /// Damaged frames already reported.
    frame_errors_reported: u32,
    last_frame_ms: Option<u32>,
    now_ms: u32,
    recording: bool,
    log: DiveLog,
    /// The latest samples for the plots (at most [`PLOT_SAMPLES`]).
    recent: VecDeque<Telemetry>,
}

/// How many samples the live plots keep: two minutes at 5 Hz.
const PLOT_SAMPLES: usize = 600;
/// Events kept for a page that does not drain them.
const MAX_EVENTS: usize = 2048;

impl Default for Link {
    fn default() -> Link {
        Link::new()
    }
}

#[cfg_attr(target_arch = "wasm32", wasm_bindgen)]
impl Link {
    /// A session that has said nothing yet; [`Link::connect`] opens it.
    #[cfg_attr(target_arch = "wasm32", wasm_bindgen(constructor))]
    pub fn new() -> Link {
        Link {
            host: Host::new(HostConfig::default()),
            outgoing: Vec::new(),
            events: VecDeque::new(),
            frame_errors_reported: 0,
            last_frame_ms: None,
            now_ms: 0,
            recording: false,
            log: DiveLog::new(),
            recent: VecDeque::new(),
        }
    }

    /// Opens the session (after the port opened): the Hello goes out on the next poll, resent
    /// until the glider answers.
    pub fn connect(&mut self) {
        self.host.connect();
    }

    /// Bytes read from the port, in any cuts. Damaged frames are dropped and reported as one
    /// `garbled` event per batch.
    pub fn push_bytes(&mut self, bytes: &[u8], now_ms: f64) {
        self.now_ms = ms(now_ms);
        let before = self.host.stats().frames_received;
        self.host.receive(bytes);
        if self.host.stats().frames_received != before {
            self.last_frame_ms = Some(self.now_ms);
        }
        self.drain_host();
        let errors = self.host.stats().frame_errors;
        if errors != self.frame_errors_reported {
            let new = errors.wrapping_sub(self.frame_errors_reported);
            self.frame_errors_reported = errors;
            self.push(json!({
                "type": "garbled",
                "count": new,
                "total": errors,
                "message": format!("{new} damaged frame{} from the glider dropped ({errors} in all): a noisy line, the wrong baud rate, or not a glider", if new == 1 { "" } else { "s" }),
            }));
        }
    }

    /// Lets time pass: frames due (the Hello, sets, commands, their resends) join the outgoing
    /// bytes, and requests out of retries become failure events.
    pub fn poll(&mut self, now_ms: f64) {
        self.now_ms = ms(now_ms);
        for frame in self.host.poll(self.now_ms) {
            self.outgoing.extend_from_slice(&frame);
        }
        self.drain_host();
    }

    /// The bytes to write to the port now (and forgets them).
    pub fn take_outgoing(&mut self) -> Vec<u8> {
        std::mem::take(&mut self.outgoing)
    }

    /// Every event since the last call, oldest first, as a JSON array of objects with a `type`:
    /// `connected`, `incompatible`, `connect-timeout`, `param`, `params-complete`,
    /// `params-incomplete`, `table-mismatch`, `set-acked`, `set-failed`, `command-acked`,
    /// `command-failed`, `telemetry`, `garbled`, `disconnected`.
    pub fn events_json(&mut self) -> String {
        let events: Vec<Value> = self.events.drain(..).collect();
        Value::Array(events).to_string()
    }

    /// Asks for every parameter.
    pub fn request_all_params(&mut self) -> Result<(), String> {
        self.host.request_all().map_err(|e| format!("cannot read the parameters: {e}"))
    }

    /// Checks a value for a parameter against the protocol's table without sending anything:
    /// an error says why it would be refused.
    pub fn check_param(&self, name: &str, value: f64) -> Result<(), String> {
        let spec = glidewright_protocol::param(name).ok_or_else(|| format!("no parameter is called `{name}`"))?;
        if spec.read_only {
            return Err(format!("{name} is read-only"));
        }
        spec.check(value as f32).map_err(|e| refusal(name, value, spec.unit, &HostError::Invalid(e)))
    }

    /// Queues a set of `name` to `value` and returns its request id; refused, with nothing
    /// sent, when the table does not allow it. A set still waiting on the same parameter is
    /// replaced (reported as `set-failed`, superseded).
    pub fn set_param(&mut self, name: &str, value: f64) -> Result<u16, String> {
        let unit = glidewright_protocol::param(name).map_or("", |spec| spec.unit);
        let value32 = value as f32;
        let request_id = self.host.set(name, value32).map_err(|e| match e {
            HostError::UnknownParam => format!("no parameter is called `{name}`"),
            e => refusal(name, value, unit, &e),
        })?;
        // The set it replaced, if any, is reported now.
        self.drain_host();
        Ok(request_id)
    }

    /// Queues a command (`start-dive`, `abort`, `home-shifter`, `zero-depth`) and returns its
    /// request id. An abort drops every command still waiting (reported as `command-failed`).
    pub fn command(&mut self, kind: &str) -> Result<u16, String> {
        let kind: CommandKind = kind.parse().map_err(|e: glidewright_protocol::UnknownName| e.to_string())?;
        let request_id = self.host.command(kind).map_err(|e| format!("{kind} not sent: {e}"))?;
        // The commands an abort dropped, if any, are reported now.
        self.drain_host();
        Ok(request_id)
    }

    /// The port closed (unplugged, or closed by the page): every set and command still waiting
    /// is reported failed, and recording stops.
    pub fn disconnected(&mut self, reason: &str) {
        self.host.disconnect();
        self.drain_host();
        self.recording = false;
        self.outgoing.clear();
        self.push(json!({ "type": "disconnected", "message": format!("The glider is disconnected: {reason}") }));
    }

    /// The parameter table (name, unit, range, default, kind, description) with the glider's
    /// values where known (`null` before they are read), as a JSON array.
    pub fn params_json(&self) -> String {
        let rows: Vec<Value> = self
            .host
            .values()
            .enumerate()
            .map(|(index, (spec, value))| {
                json!({
                    "index": index, "name": spec.name, "unit": spec.unit, "min": num(spec.min), "max": num(spec.max),
                    "default": num(spec.default), "integer": spec.integer, "read_only": spec.read_only,
                    "description": spec.description, "value": value.map_or(Value::Null, num),
                })
            })
            .collect();
        Value::Array(rows).to_string()
    }

    /// The session: the glider's Hello (`null` until it answers), the latest telemetry, link
    /// counters, what waits for an answer, how long since the last frame, and the recording.
    pub fn status_json(&self) -> String {
        let stats = self.host.stats();
        json!({
            "device": self.host.device().map(hello_json),
            "telemetry": self.host.telemetry().map(telemetry_json),
            "frames_received": stats.frames_received,
            "frame_errors": stats.frame_errors,
            "resends": stats.resends,
            "pending": self.host.waiting().count(),
            "silent_ms": self.last_frame_ms.map(|t| self.now_ms.wrapping_sub(t)),
            "recording": self.recording,
            "log_samples": self.log.len(),
        })
        .to_string()
    }

    /// The latest telemetry for the live plots, as JSON columns: `t` (s, from the oldest kept
    /// sample), `depth_m`, `pitch_deg`, `shifter_mm`.
    pub fn plot_json(&self) -> String {
        let first = self.recent.front().map_or(0, |t| t.time_ms);
        let column = |f: fn(&Telemetry) -> f32| self.recent.iter().map(f).collect::<Vec<f32>>();
        json!({
            "t": self.recent.iter().map(|t| f64::from(t.time_ms.wrapping_sub(first)) / 1000.0).collect::<Vec<f64>>(),
            "depth_m": column(|t| t.depth_m),
            "pitch_deg": column(|t| t.pitch_deg),
            "shifter_mm": column(|t| t.shifter_mm),
        })
        .to_string()
    }

    /// Starts a new dive log (the previous one is forgotten).
    pub fn start_recording(&mut self) {
        self.log = DiveLog::new();
        self.recording = true;
    }

    /// Stops recording; the log is kept for the CSV and the measured glide.
    pub fn stop_recording(&mut self) {
        self.recording = false;
    }

    /// Whether telemetry is being recorded.
    pub fn recording(&self) -> bool {
        self.recording
    }

    /// How many samples the log holds.
    pub fn log_len(&self) -> usize {
        self.log.len()
    }

    /// The dive log as CSV (a header, then one row a sample).
    pub fn log_csv(&self) -> String {
        self.log.csv()
    }

    /// The measured glide of the recorded dive, as JSON: per descent and ascent, the vertical
    /// speed from depth, the mean pitch, the horizontal speed (`horizontal_speed` m/s entered by
    /// hand, else from the model's `aoa_deg`) and the effective L/D, beside `predicted_ld`.
    pub fn measured_glide_json(
        &self,
        aoa_deg: Option<f64>,
        horizontal_speed: Option<f64>,
        predicted_ld: Option<f64>,
    ) -> Result<String, String> {
        if self.log.is_empty() {
            return Err("no dive is recorded: start recording, then a dive".into());
        }
        let measured = self.log.measured_glide(&MeasureOptions { aoa_deg, horizontal_speed, predicted_ld });
        if measured.legs.is_empty() {
            return Err("the recording holds no descent or ascent: record while a dive runs".into());
        }
        serde_json::to_string(&measured).map_err(|e| e.to_string())
    }
}

/// The glider parameters that hold a design's trim, as JSON (`leg`, `shifter_mm`, `pump_ml`,
/// `setpoints` with any refusal, `sendable`, `trim`). Takes what `Designer.glide_json` returns
/// (or its `trim` alone); the designer trims with the paper's hardware, so the shifter maps
/// over that hardware's stroke.
#[cfg_attr(target_arch = "wasm32", wasm_bindgen)]
pub fn trim_setpoints_json(glide_json: &str) -> Result<String, String> {
    let value: Value = serde_json::from_str(glide_json).map_err(|e| format!("not a glide: {e}"))?;
    let trim = value.get("trim").cloned().unwrap_or(value);
    let trim: Trim = serde_json::from_value(trim).map_err(|e| format!("not a trim: {e}"))?;
    let stroke = Hardware::default().stroke;
    serde_json::to_string(&trim_setpoints(&trim, (-0.5 * stroke, 0.5 * stroke))).map_err(|e| e.to_string())
}

fn refusal(name: &str, value: f64, unit: &str, error: &HostError) -> String {
    format!("{name} = {value} {unit} refused, nothing sent: {error}").replace("  ", " ")
}

impl Link {
    fn push(&mut self, event: Value) {
        if self.events.len() == MAX_EVENTS {
            self.events.pop_front();
        }
        self.events.push_back(event);
    }

    /// Turns the host's events into the page's.
    fn drain_host(&mut self) {
        while let Some(event) = self.host.next_event() {
            let event = match event {
                HostEvent::Connected(hello) => {
                    let mut v = hello_json(&hello);
                    v["type"] = json!("connected");
                    v
                }
                HostEvent::IncompatibleDevice(hello) => {
                    let mut v = hello_json(&hello);
                    v["type"] = json!("incompatible");
                    v["message"] = json!(format!(
                        "The glider speaks protocol version {}, this page {}: update the firmware or the page",
                        hello.protocol_version,
                        glidewright_protocol::PROTOCOL_VERSION
                    ));
                    v
                }
                HostEvent::ConnectTimedOut => json!({
                    "type": "connect-timeout",
                    "message": "No glider answered: check the port, the baud rate and that the glider is on",
                }),
                HostEvent::ParamValue { index, value } => json!({
                    "type": "param", "index": index, "name": param_name(index), "value": num(value), "unit": param_unit(index),
                }),
                HostEvent::ParamListComplete => json!({ "type": "params-complete" }),
                HostEvent::ParamListIncomplete { missing } => json!({
                    "type": "params-incomplete",
                    "missing": missing.iter().map(|&i| param_name(i)).collect::<Vec<_>>(),
                    "message": format!("{} parameter{} never arrived", missing.len(), if missing.len() == 1 { "" } else { "s" }),
                }),
                HostEvent::TableMismatch { index, name, count } => json!({
                    "type": "table-mismatch", "index": index, "name": name, "count": count,
                    "message": format!("The glider's parameter {index} is `{name}` of {count}, this page's `{}` of {}: the two were built from different tables", param_name(index), PARAMS.len()),
                }),
                HostEvent::SetAcknowledged { request_id, index, value } => {
                    json!({
                        "type": "set-acked", "request_id": request_id, "name": param_name(index), "value": num(value), "unit": param_unit(index),
                    })
                }
                HostEvent::SetRefused { request_id, index, result } => {
                    let why = result.name();
                    json!({
                        "type": "set-failed", "request_id": request_id, "name": param_name(index), "unit": param_unit(index),
                        "message": format!("{}: the glider refused the set ({why})", param_name(index)),
                    })
                }
                HostEvent::SetTimedOut { request_id, index, value } => {
                    json!({
                        "type": "set-failed", "request_id": request_id, "name": param_name(index), "value": num(value), "unit": param_unit(index),
                        "message": format!("{} = {value} {}: no answer from the glider after every retry", param_name(index), param_unit(index)),
                    })
                }
                HostEvent::CommandAcknowledged { request_id, kind, result } => {
                    json!({
                        "type": "command-acked", "request_id": request_id, "command": kind.name(), "result": result.name(),
                        "message": match result {
                            CommandResult::Accepted => format!("{kind}: accepted"),
                            CommandResult::Rejected => format!("{kind}: refused by the glider: {}", kind.when_taken()),
                            CommandResult::Unsupported => format!("{kind}: this glider cannot do it"),
                        },
                    })
                }
                HostEvent::CommandTimedOut { request_id, kind } => {
                    json!({
                        "type": "command-failed", "request_id": request_id, "command": kind.name(),
                        "message": format!("{kind}: no answer from the glider after every retry"),
                    })
                }
                HostEvent::RequestDropped { request_id, request, reason } => {
                    let why = reason.describe();
                    match request {
                        HostRequest::Set { index, value } => json!({
                            "type": "set-failed", "request_id": request_id, "name": param_name(index), "value": num(value),
                            "unit": param_unit(index), "superseded": reason == DropReason::Superseded,
                            "message": format!("{} = {value} {} {why}", param_name(index), param_unit(index)).replace("  ", " "),
                        }),
                        HostRequest::Command(kind) => json!({
                            "type": "command-failed", "request_id": request_id, "command": kind.name(),
                            "message": format!("{kind} {why}"),
                        }),
                    }
                }
                HostEvent::Telemetry(t) => {
                    if self.recording {
                        self.log.push(t);
                    }
                    if self.recent.len() == PLOT_SAMPLES {
                        self.recent.pop_front();
                    }
                    self.recent.push_back(t);
                    let mut v = telemetry_json(&t);
                    v["type"] = json!("telemetry");
                    v
                }
            };
            self.push(event);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glidewright_sim::{SimGlider, SimLink};

    /// Runs `link` against a simulated glider for `ms` of simulated time in 10 ms turns,
    /// returning every event.
    fn run(link: &mut Link, sim: &mut SimLink, clock: &mut u32, ms: u32) -> Vec<Value> {
        let mut events = Vec::new();
        for _ in 0..ms / 10 {
            *clock += 10;
            link.poll(f64::from(*clock));
            sim.feed(&link.take_outgoing());
            link.push_bytes(&sim.poll(*clock), f64::from(*clock));
            let batch: Vec<Value> = serde_json::from_str(&link.events_json()).unwrap();
            events.extend(batch);
        }
        events
    }

    fn of_type<'a>(events: &'a [Value], kind: &str) -> Vec<&'a Value> {
        events.iter().filter(|e| e["type"] == kind).collect()
    }

    #[test]
    fn the_panel_session_against_the_simulator() {
        let (mut link, mut sim, mut clock) = (Link::new(), SimLink::new(SimGlider::paper_glider()), 0);
        link.connect();
        link.request_all_params().unwrap();
        let events = run(&mut link, &mut sim, &mut clock, 1000);
        let connected = of_type(&events, "connected");
        assert_eq!(connected.len(), 1);
        assert!(connected[0]["firmware"].as_str().unwrap().ends_with("-sim"));
        assert_eq!(connected[0]["simulated"], true);
        assert_eq!(of_type(&events, "params-complete").len(), 1);
        let params: Vec<Value> = serde_json::from_str(&link.params_json()).unwrap();
        assert_eq!(params.len(), PARAMS.len());
        assert!(params.iter().all(|p| p["value"].is_number()), "every value read");
        assert_eq!(params[1]["name"], "shifter_mm");
        assert_eq!(params[1]["unit"], "mm");
        assert_eq!(params[1]["max"], 160.0);
        assert_eq!(params[14]["value"], 6.6, "f32 values as their shortest decimals");

        // Out of range: refused here, nothing written.
        let error = link.set_param("shifter_mm", 500.0).unwrap_err();
        assert_eq!(error, "shifter_mm = 500 mm refused, nothing sent: it must be from 0 to 160");
        link.poll(f64::from(clock));
        assert!(link.take_outgoing().is_empty());
        assert!(link.check_param("dive_cycles", 2.5).unwrap_err().contains("whole numbers"));
        assert!(link.check_param("firmware_version", 1.0).unwrap_err().contains("read-only"));
        assert!(link.check_param("nope", 1.0).unwrap_err().contains("no parameter"));
        assert!(link.check_param("dive_depth_m", 3.0).is_ok());

        // A set, acknowledged; a command, answered.
        let id = link.set_param("dive_depth_m", 3.0).unwrap();
        let events = run(&mut link, &mut sim, &mut clock, 500);
        let acked = of_type(&events, "set-acked");
        assert_eq!(acked.len(), 1);
        assert_eq!(acked[0]["request_id"], id);
        assert_eq!(acked[0]["value"], 3.0);
        assert!(of_type(&events, "telemetry").len() >= 2, "telemetry at 5 Hz");

        link.start_recording();
        link.command("start-dive").unwrap();
        let events = run(&mut link, &mut sim, &mut clock, 20_000);
        assert_eq!(of_type(&events, "command-acked")[0]["result"], "accepted");
        assert!(of_type(&events, "telemetry").iter().any(|t| t["state"] == "descending"));
        assert!(link.log_len() >= 90, "{} samples in 20 s", link.log_len());
        let csv = link.log_csv();
        assert_eq!(csv.lines().count(), link.log_len() + 1);
        let plot: Value = serde_json::from_str(&link.plot_json()).unwrap();
        assert_eq!(plot["t"].as_array().unwrap().len(), plot["depth_m"].as_array().unwrap().len());
        let glide: Value =
            serde_json::from_str(&link.measured_glide_json(Some(6.0), None, Some(2.5)).unwrap()).unwrap();
        let descent = &glide["legs"][0];
        assert_eq!(descent["leg"], "descent");
        assert!(descent["vertical_speed"].as_f64().unwrap() > 0.01, "{descent}");
        assert_eq!(glide["predicted_ld"], 2.5);

        // The port goes away with a set in flight: it is reported, not lost.
        link.set_param("roll_deg", 5.0).unwrap();
        link.disconnected("the device was lost");
        let events: Vec<Value> = serde_json::from_str(&link.events_json()).unwrap();
        let failed = of_type(&events, "set-failed");
        assert_eq!(failed.len(), 1, "{events:?}");
        assert!(failed[0]["message"].as_str().unwrap().contains("port closed"));
        assert_eq!(of_type(&events, "disconnected").len(), 1);
        assert!(!link.recording());
    }

    #[test]
    fn garbage_and_silence_are_reported() {
        let mut link = Link::new();
        link.connect();
        link.push_bytes(b"\x07garbage that is not a frame\x00", 5.0);
        let events: Vec<Value> = serde_json::from_str(&link.events_json()).unwrap();
        assert_eq!(events.len(), 1);
        assert_eq!(events[0]["type"], "garbled");
        assert!(events[0]["message"].as_str().unwrap().contains("damaged frame"));
        // Nobody answers the Hello: after its retries, a timeout says so.
        for t in (0..5000).step_by(50) {
            link.poll(f64::from(t));
        }
        let events: Vec<Value> = serde_json::from_str(&link.events_json()).unwrap();
        assert_eq!(of_type(&events, "connect-timeout").len(), 1, "{events:?}");
        assert!(link.command("explode").unwrap_err().contains("no command"));
        assert!(link.measured_glide_json(None, None, None).is_err());
    }

    #[test]
    fn a_design_trim_becomes_setpoints() {
        let glide = r#"{"trim": {"aoa_deg": 9.0, "glide_angle_deg": -20.0, "pitch_deg": -11.0, "speed": 0.3,
            "vx": 0.28, "vz": -0.1, "shifter": 0.012, "ballast": 0.05, "net_weight": 0.05}, "steady": {}}"#;
        let s: Value = serde_json::from_str(&trim_setpoints_json(glide).unwrap()).unwrap();
        assert_eq!(s["leg"], "descent");
        assert!((s["shifter_mm"].as_f64().unwrap() - 92.0).abs() < 1e-4, "{s}");
        assert!((s["pump_ml"].as_f64().unwrap() + 48.8).abs() < 1e-4, "{s}");
        assert_eq!(s["sendable"], true);
        assert_eq!(s["setpoints"].as_array().unwrap().len(), 4);
        assert!(trim_setpoints_json("{}").unwrap_err().contains("not a trim"));
    }
}
