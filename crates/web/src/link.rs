//! The host end of the glider link for the page's Web Serial panel (`www/serial.js`): a
//! [`Link`](crate::link::Link) wraps the protocol's [`Host`](glidewright_protocol::Host), so that
//! JavaScript only moves bytes between the port's streams and this object, and draws what it
//! reports. Framing, checksums, the parameter table's checks, acks and resends, the dive log and
//! its measured glide, and the trim-to-parameter mapping all run here (in `glidewright-protocol`
//! and `glidewright-sim`).
//!
//! What crosses to JavaScript is typed: [`LinkEvent`](crate::link::LinkEvent)s,
//! [`ParamRow`](crate::link::ParamRow)s, the [`LinkStatus`](crate::link::LinkStatus), the
//! [`PlotColumns`](crate::link::PlotColumns) and the measured glide, as plain objects (serde-wasm-bindgen), and every
//! refusal is an error that says what was refused and why. The typed methods are native too,
//! so the whole session is tested natively against the simulated glider; the wasm32-only
//! wrappers only convert.

use std::collections::VecDeque;

use glidewright_protocol::{
    plan_restore, Capabilities, CommandKind, CommandResult, DropReason, Hello, Host, HostConfig, HostError, HostEvent,
    HostRequest, ParamBackup, RestorePlan, Telemetry, PARAMS,
};
use glidewright_sim::{DiveLog, MeasureOptions, MeasuredGlide};
use serde::Serialize;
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
        (Capabilities::PARAM_STORAGE, "parameter store"),
    ]
    .into_iter()
    .filter(|(flag, _)| c.contains(*flag))
    .map(|(_, name)| name)
    .collect()
}

/// An `f32` as the `f64` of its shortest decimal form (6.6, not 6.599999904632568, which
/// widening it would give); `None` when not finite.
fn num(v: f32) -> Option<f64> {
    if v.is_finite() {
        v.to_string().parse::<f64>().ok()
    } else {
        None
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

/// The glider that answered: its Hello, in words.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DeviceView {
    /// Firmware version string.
    pub firmware: String,
    /// Protocol version it speaks.
    pub protocol_version: u16,
    /// What it has ("mass shifter", "IMU", ...).
    pub capabilities: Vec<&'static str>,
    /// Whether it is a simulated glider.
    pub simulated: bool,
}

impl From<&Hello> for DeviceView {
    fn from(hello: &Hello) -> DeviceView {
        DeviceView {
            firmware: hello.firmware_version.to_string(),
            protocol_version: hello.protocol_version.into(),
            capabilities: capability_names(hello.capabilities),
            simulated: hello.capabilities.contains(Capabilities::SIMULATED),
        }
    }
}

/// What happened on the link, oldest first from [`Link::take_events`]; in JavaScript an object
/// whose `type` is the variant's name in kebab case (`set-acked`).
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "type", rename_all = "kebab-case")]
pub enum LinkEvent {
    /// The glider answered the Hello.
    Connected {
        /// Who answered.
        #[serde(flatten)]
        device: DeviceView,
    },
    /// The glider speaks another protocol version.
    Incompatible {
        /// Who answered.
        #[serde(flatten)]
        device: DeviceView,
        /// What to do.
        message: String,
    },
    /// Nobody answered the Hello.
    ConnectTimeout {
        /// What to check.
        message: &'static str,
    },
    /// A parameter's value, read.
    Param {
        /// Its index in the table.
        index: u16,
        /// Its name.
        name: &'static str,
        /// Its value (`null` if not finite).
        value: Option<f64>,
        /// Its unit.
        unit: &'static str,
    },
    /// Every parameter has been read.
    ParamsComplete,
    /// Some parameters never arrived.
    ParamsIncomplete {
        /// Their names.
        missing: Vec<&'static str>,
        /// In words.
        message: String,
    },
    /// The glider's table differs from the page's.
    TableMismatch {
        /// Where.
        index: u16,
        /// The glider's name there.
        name: String,
        /// The glider's table size.
        count: u16,
        /// In words.
        message: String,
    },
    /// A set was acknowledged.
    SetAcked {
        /// The set's request id.
        request_id: u16,
        /// The parameter.
        name: &'static str,
        /// The value the glider holds now.
        value: Option<f64>,
        /// Its unit.
        unit: &'static str,
    },
    /// A set was refused, timed out, dropped or replaced.
    SetFailed {
        /// The set's request id.
        request_id: u16,
        /// The parameter.
        name: &'static str,
        /// The value that was asked for, where known.
        #[serde(skip_serializing_if = "Option::is_none")]
        value: Option<f64>,
        /// Its unit.
        unit: &'static str,
        /// Whether a newer set of the same parameter replaced it.
        superseded: bool,
        /// Why, in words.
        message: String,
    },
    /// A command was answered.
    CommandAcked {
        /// The command's request id.
        request_id: u16,
        /// The command (`start-dive`, ...).
        command: &'static str,
        /// `accepted`, `rejected` or `unsupported`.
        result: &'static str,
        /// In words.
        message: String,
    },
    /// A command timed out or was dropped.
    CommandFailed {
        /// The command's request id.
        request_id: u16,
        /// The command.
        command: &'static str,
        /// Why, in words.
        message: String,
    },
    /// A telemetry sample.
    Telemetry {
        /// The sample (its state by name).
        #[serde(flatten)]
        telemetry: Telemetry,
    },
    /// Damaged frames were dropped.
    Garbled {
        /// Since the last report.
        count: u32,
        /// In all.
        total: u32,
        /// In words.
        message: String,
    },
    /// The port closed.
    Disconnected {
        /// Why, in words.
        message: String,
    },
}

/// One row of the parameter table, with the glider's value where known.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ParamRow {
    /// Index in the table.
    pub index: usize,
    /// Name.
    pub name: &'static str,
    /// Unit.
    pub unit: &'static str,
    /// Smallest value allowed.
    pub min: Option<f64>,
    /// Largest value allowed.
    pub max: Option<f64>,
    /// Default.
    pub default: Option<f64>,
    /// Whole numbers only.
    pub integer: bool,
    /// The glider's own, never set.
    pub read_only: bool,
    /// What it does.
    pub description: &'static str,
    /// The glider's value (`null` until read).
    pub value: Option<f64>,
}

/// The session: who answered, the latest telemetry, the link's counters and the recording.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LinkStatus {
    /// The glider's Hello (`null` until it answers).
    pub device: Option<DeviceView>,
    /// The latest telemetry.
    pub telemetry: Option<Telemetry>,
    /// Frames received.
    pub frames_received: u32,
    /// Damaged frames dropped.
    pub frame_errors: u32,
    /// Requests sent again.
    pub resends: u32,
    /// Requests waiting for an answer.
    pub pending: usize,
    /// Milliseconds since the last frame (`null` before the first).
    pub silent_ms: Option<u32>,
    /// Whether telemetry is being recorded.
    pub recording: bool,
    /// Samples in the dive log.
    pub log_samples: usize,
    /// Whether the glider keeps saved parameters across a power cycle (the save command).
    pub can_save: bool,
    /// Parameters set in this session since the last save: what a power cycle would lose.
    pub unsaved: Vec<&'static str>,
}

/// A restore's plan for the page: its lines, and what the plan itself says it sends and refuses
/// (`RestorePlan::sends`, `RestorePlan::problems`), so the page counts nothing itself.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RestoreView {
    /// The plan, every line.
    #[serde(flatten)]
    pub plan: RestorePlan,
    /// The sets a restore makes: (name, value).
    pub sends: Vec<(String, f32)>,
    /// Lines that cannot be restored as the file says.
    pub problems: usize,
}

impl From<RestorePlan> for RestoreView {
    fn from(plan: RestorePlan) -> RestoreView {
        let sends = plan.sends().map(|(n, v)| (n.to_string(), v)).collect();
        RestoreView { problems: plan.problems(), sends, plan }
    }
}

/// The latest telemetry for the live plots, as columns.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct PlotColumns {
    /// Seconds from the oldest kept sample.
    pub t: Vec<f64>,
    /// Depth, m.
    pub depth_m: Vec<f32>,
    /// Pitch, degrees.
    pub pitch_deg: Vec<f32>,
    /// Mass shifter, mm.
    pub shifter_mm: Vec<f32>,
}

/// The host end of one session with a glider: bytes in, bytes out, typed events.
#[cfg_attr(target_arch = "wasm32", wasm_bindgen)]
pub struct Link {
    host: Host,
    outgoing: Vec<u8>,
    events: VecDeque<LinkEvent>,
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
            self.push(LinkEvent::Garbled {
                count: new,
                total: errors,
                message: format!(
                    "{new} damaged frame{} from the glider dropped ({errors} in all): a noisy line, the wrong baud rate, or not a glider",
                    if new == 1 { "" } else { "s" }
                ),
            });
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
}

/// The typed session, natively and for the wasm wrappers below.
impl Link {
    /// Every event since the last call, oldest first.
    pub fn take_events(&mut self) -> Vec<LinkEvent> {
        self.events.drain(..).collect()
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
        let request_id = self.host.set(name, value as f32).map_err(|e| match e {
            HostError::UnknownParam => format!("no parameter is called `{name}`"),
            e => refusal(name, value, unit, &e),
        })?;
        // The set it replaced, if any, is reported now.
        self.drain_host();
        Ok(request_id)
    }

    /// Queues a command (`start-dive`, `abort`, `home-shifter`, `zero-depth`, `save`) and returns its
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
        self.push(LinkEvent::Disconnected { message: format!("The glider is disconnected: {reason}") });
    }

    /// The parameter table (name, unit, range, default, kind, description) with the glider's
    /// values where known.
    pub fn param_rows(&self) -> Vec<ParamRow> {
        self.host
            .values()
            .enumerate()
            .map(|(index, (spec, value))| ParamRow {
                index,
                name: spec.name,
                unit: spec.unit,
                min: num(spec.min),
                max: num(spec.max),
                default: num(spec.default),
                integer: spec.integer,
                read_only: spec.read_only,
                description: spec.description,
                value: value.and_then(num),
            })
            .collect()
    }

    /// The session: the glider's Hello, the latest telemetry, link counters, what waits for an
    /// answer, how long since the last frame, and the recording.
    pub fn status(&self) -> LinkStatus {
        let stats = self.host.stats();
        LinkStatus {
            device: self.host.device().map(DeviceView::from),
            telemetry: self.host.telemetry().copied(),
            frames_received: stats.frames_received,
            frame_errors: stats.frame_errors,
            resends: stats.resends,
            pending: self.host.waiting().count(),
            silent_ms: self.last_frame_ms.map(|t| self.now_ms.wrapping_sub(t)),
            recording: self.recording,
            log_samples: self.log.len(),
            can_save: self.host.device().is_some_and(|d| d.capabilities.contains(Capabilities::PARAM_STORAGE)),
            unsaved: self.host.unsaved().map(|spec| spec.name).collect(),
        }
    }

    /// The glider's writable parameters as a backup file's text (`glidewright-params/1`, JSON):
    /// refused until the glider has answered and every parameter has been read.
    pub fn backup_file(&self) -> Result<String, String> {
        let device = self.host.device().ok_or("connect to a glider first")?;
        if self.host.values().any(|(spec, v)| !spec.read_only && v.is_none()) {
            return Err("read every parameter first (Read all)".into());
        }
        let backup = ParamBackup::of(&device.firmware_version, self.host.values());
        serde_json::to_string_pretty(&backup).map_err(|e| e.to_string())
    }

    /// What restoring the backup file `text` onto the glider would do, line by line; nothing is
    /// sent ([`Link::set_param`] each of [`RestorePlan::sends`] once the user agrees).
    pub fn restore_plan(&self, text: &str) -> Result<RestorePlan, String> {
        // A backup of 15 parameters is well under 1 kB: a large file is not one.
        if text.len() > 64 * 1024 {
            return Err(format!("a {} kB file is not a parameter backup", text.len() / 1024));
        }
        let backup: ParamBackup =
            serde_json::from_str(text).map_err(|e| format!("this file is not a parameter backup: {e}"))?;
        plan_restore(&backup, self.host.values()).map_err(|e| e.to_string())
    }

    /// The latest telemetry for the live plots.
    pub fn plot(&self) -> PlotColumns {
        let first = self.recent.front().map_or(0, |t| t.time_ms);
        let column = |f: fn(&Telemetry) -> f32| self.recent.iter().map(f).collect::<Vec<f32>>();
        PlotColumns {
            t: self.recent.iter().map(|t| f64::from(t.time_ms.wrapping_sub(first)) / 1000.0).collect(),
            depth_m: column(|t| t.depth_m),
            pitch_deg: column(|t| t.pitch_deg),
            shifter_mm: column(|t| t.shifter_mm),
        }
    }

    /// The measured glide of the recorded dive: per descent and ascent, the vertical speed from
    /// depth, the mean pitch, the horizontal speed (`horizontal_speed` m/s entered by hand,
    /// else from the model's `aoa_deg`) and the effective L/D, beside `predicted_ld`.
    pub fn measured_glide(
        &self,
        aoa_deg: Option<f64>,
        horizontal_speed: Option<f64>,
        predicted_ld: Option<f64>,
    ) -> Result<MeasuredGlide, String> {
        if self.log.is_empty() {
            return Err("no dive is recorded: start recording, then a dive".into());
        }
        let measured = self.log.measured_glide(&MeasureOptions { aoa_deg, horizontal_speed, predicted_ld });
        if measured.legs.is_empty() {
            return Err("the recording holds no descent or ascent: record while a dive runs".into());
        }
        Ok(measured)
    }
}

/// The page's names for the typed session: plain objects in, errors as `Error`s.
#[cfg(target_arch = "wasm32")]
#[wasm_bindgen]
impl Link {
    /// Every event since the last call, oldest first ([`LinkEvent`]s: objects with a `type`).
    pub fn events(&mut self) -> Result<JsValue, JsError> {
        crate::to_js(&self.take_events())
    }

    /// Asks for every parameter.
    #[wasm_bindgen(js_name = request_all_params)]
    pub fn request_all_params_js(&mut self) -> Result<(), JsError> {
        self.request_all_params().map_err(|e| JsError::new(&e))
    }

    /// Checks a value against the table, sending nothing: an error says why it would be refused.
    #[wasm_bindgen(js_name = check_param)]
    pub fn check_param_js(&self, name: &str, value: f64) -> Result<(), JsError> {
        self.check_param(name, value).map_err(|e| JsError::new(&e))
    }

    /// Queues a set; its request id, or an error saying why nothing was sent.
    #[wasm_bindgen(js_name = set_param)]
    pub fn set_param_js(&mut self, name: &str, value: f64) -> Result<u16, JsError> {
        self.set_param(name, value).map_err(|e| JsError::new(&e))
    }

    /// Queues a command; its request id, or an error saying why nothing was sent.
    #[wasm_bindgen(js_name = command)]
    pub fn command_js(&mut self, kind: &str) -> Result<u16, JsError> {
        self.command(kind).map_err(|e| JsError::new(&e))
    }

    /// The port closed.
    #[wasm_bindgen(js_name = disconnected)]
    pub fn disconnected_js(&mut self, reason: &str) {
        self.disconnected(reason)
    }

    /// The parameter table ([`ParamRow`]s).
    pub fn params(&self) -> Result<JsValue, JsError> {
        crate::to_js(&self.param_rows())
    }

    /// The session ([`LinkStatus`]).
    #[wasm_bindgen(js_name = status)]
    pub fn status_js(&self) -> Result<JsValue, JsError> {
        crate::to_js(&self.status())
    }

    /// The parameters as a backup file's text.
    #[wasm_bindgen(js_name = backup_file)]
    pub fn backup_file_js(&self) -> Result<String, JsError> {
        self.backup_file().map_err(|e| JsError::new(&e))
    }

    /// What restoring a backup file's text would do ([`RestoreView`]); nothing is sent.
    #[wasm_bindgen(js_name = restore_plan)]
    pub fn restore_plan_js(&self, text: &str) -> Result<JsValue, JsError> {
        crate::to_js(&RestoreView::from(self.restore_plan(text).map_err(|e| JsError::new(&e))?))
    }

    /// The live plots' columns ([`PlotColumns`]).
    #[wasm_bindgen(js_name = plot)]
    pub fn plot_js(&self) -> Result<JsValue, JsError> {
        crate::to_js(&self.plot())
    }

    /// The measured glide of the recorded dive (`glidewright_sim::MeasuredGlide`).
    #[wasm_bindgen(js_name = measured_glide)]
    pub fn measured_glide_js(
        &self,
        aoa_deg: Option<f64>,
        horizontal_speed: Option<f64>,
        predicted_ld: Option<f64>,
    ) -> Result<JsValue, JsError> {
        crate::to_js(&self.measured_glide(aoa_deg, horizontal_speed, predicted_ld).map_err(|e| JsError::new(&e))?)
    }
}

fn refusal(name: &str, value: f64, unit: &str, error: &HostError) -> String {
    format!("{name} = {value} {unit} refused, nothing sent: {error}").replace("  ", " ")
}

impl Link {
    fn push(&mut self, event: LinkEvent) {
        if self.events.len() == MAX_EVENTS {
            self.events.pop_front();
        }
        self.events.push_back(event);
    }

    /// Turns the host's events into the page's.
    fn drain_host(&mut self) {
        while let Some(event) = self.host.next_event() {
            let event = match event {
                HostEvent::Connected(hello) => LinkEvent::Connected { device: DeviceView::from(&hello) },
                HostEvent::IncompatibleDevice(hello) => LinkEvent::Incompatible {
                    device: DeviceView::from(&hello),
                    message: format!(
                        "The glider speaks protocol version {}, this page {}: update the firmware or the page",
                        hello.protocol_version,
                        glidewright_protocol::PROTOCOL_VERSION
                    ),
                },
                HostEvent::ConnectTimedOut => LinkEvent::ConnectTimeout {
                    message: "No glider answered: check the port, the baud rate and that the glider is on",
                },
                HostEvent::ParamValue { index, value } => {
                    LinkEvent::Param { index, name: param_name(index), value: num(value), unit: param_unit(index) }
                }
                HostEvent::ParamListComplete => LinkEvent::ParamsComplete,
                HostEvent::ParamListIncomplete { missing } => LinkEvent::ParamsIncomplete {
                    message: format!("{} parameter{} never arrived", missing.len(), if missing.len() == 1 { "" } else { "s" }),
                    missing: missing.iter().map(|&i| param_name(i)).collect(),
                },
                HostEvent::TableMismatch { index, name, count } => LinkEvent::TableMismatch {
                    message: format!(
                        "The glider's parameter {index} is `{name}` of {count}, this page's `{}` of {}: the two were built from different tables",
                        param_name(index),
                        PARAMS.len()
                    ),
                    index,
                    name: name.to_string(),
                    count,
                },
                HostEvent::SetAcknowledged { request_id, index, value } => {
                    LinkEvent::SetAcked { request_id, name: param_name(index), value: num(value), unit: param_unit(index) }
                }
                HostEvent::SetRefused { request_id, index, result } => LinkEvent::SetFailed {
                    request_id,
                    name: param_name(index),
                    value: None,
                    unit: param_unit(index),
                    superseded: false,
                    message: format!("{}: the glider refused the set ({})", param_name(index), result.name()),
                },
                HostEvent::SetTimedOut { request_id, index, value } => LinkEvent::SetFailed {
                    request_id,
                    name: param_name(index),
                    value: num(value),
                    unit: param_unit(index),
                    superseded: false,
                    message: format!(
                        "{} = {value} {}: no answer from the glider after every retry",
                        param_name(index),
                        param_unit(index)
                    ),
                },
                HostEvent::CommandAcknowledged { request_id, kind, result } => LinkEvent::CommandAcked {
                    request_id,
                    command: kind.name(),
                    result: result.name(),
                    message: match result {
                        CommandResult::Accepted if kind == CommandKind::SaveParams => {
                            "save: accepted; the glider loads its present values when it powers up".into()
                        }
                        CommandResult::Accepted => format!("{kind}: accepted"),
                        CommandResult::Rejected => format!("{kind}: refused by the glider: {}", kind.when_taken()),
                        CommandResult::Unsupported => format!("{kind}: this glider cannot do it"),
                    },
                },
                HostEvent::CommandTimedOut { request_id, kind } => LinkEvent::CommandFailed {
                    request_id,
                    command: kind.name(),
                    message: format!("{kind}: no answer from the glider after every retry"),
                },
                HostEvent::RequestDropped { request_id, request, reason } => {
                    let why = reason.describe();
                    match request {
                        HostRequest::Set { index, value } => LinkEvent::SetFailed {
                            request_id,
                            name: param_name(index),
                            value: num(value),
                            unit: param_unit(index),
                            superseded: reason == DropReason::Superseded,
                            message: format!("{} = {value} {} {why}", param_name(index), param_unit(index))
                                .replace("  ", " "),
                        },
                        HostRequest::Command(kind) => LinkEvent::CommandFailed {
                            request_id,
                            command: kind.name(),
                            message: format!("{kind} {why}"),
                        },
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
                    LinkEvent::Telemetry { telemetry: t }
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
    use serde_json::Value;

    /// What JavaScript reads, as JSON values (serde-wasm-bindgen's json_compatible form is the
    /// same serde shape).
    fn json(v: &impl Serialize) -> Value {
        serde_json::to_value(v).unwrap()
    }

    /// Runs `link` against a simulated glider for `ms` of simulated time in 10 ms turns,
    /// returning every event.
    fn run(link: &mut Link, sim: &mut SimLink, clock: &mut u32, ms: u32) -> Vec<Value> {
        let mut events = Vec::new();
        for _ in 0..ms / 10 {
            *clock += 10;
            link.poll(f64::from(*clock));
            sim.feed(&link.take_outgoing());
            link.push_bytes(&sim.poll(*clock), f64::from(*clock));
            events.extend(json(&link.take_events()).as_array().unwrap().clone());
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
        let params = json(&link.param_rows()).as_array().unwrap().clone();
        assert_eq!(params.len(), PARAMS.len());
        assert!(params.iter().all(|p| p["value"].is_number()), "every value read");
        assert_eq!(params[1]["name"], "shifter_mm");
        assert_eq!(params[1]["unit"], "mm");
        assert_eq!(params[1]["max"], 160.0);
        assert_eq!(params[14]["value"], 6.6, "f32 values as their shortest decimals");

        // A backup of this glider restores onto it as no change; an edited one plans the edit.
        let file = link.backup_file().unwrap();
        assert!(link.restore_plan(&file).unwrap().sends().next().is_none());
        let edited = file.replace("\"dive_depth_m\": 2.0", "\"dive_depth_m\": 4.0");
        assert_ne!(edited, file, "{file}");
        assert_eq!(link.restore_plan(&edited).unwrap().sends().collect::<Vec<_>>(), [("dive_depth_m", 4.0)]);
        assert!(link.restore_plan("{\"params\": 3}").unwrap_err().contains("not a parameter backup"));
        assert!(Link::new().backup_file().unwrap_err().contains("connect"));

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
        let plot = json(&link.plot());
        assert_eq!(plot["t"].as_array().unwrap().len(), plot["depth_m"].as_array().unwrap().len());
        let glide = json(&link.measured_glide(Some(6.0), None, Some(2.5)).unwrap());
        let descent = &glide["legs"][0];
        assert_eq!(descent["leg"], "descent");
        assert!(descent["vertical_speed"].as_f64().unwrap() > 0.01, "{descent}");
        assert_eq!(glide["predicted_ld"], 2.5);

        // The port goes away with a set in flight: it is reported, not lost.
        link.set_param("roll_deg", 5.0).unwrap();
        link.disconnected("the device was lost");
        let events = json(&link.take_events()).as_array().unwrap().clone();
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
        let events = json(&link.take_events()).as_array().unwrap().clone();
        assert_eq!(events.len(), 1);
        assert_eq!(events[0]["type"], "garbled");
        assert!(events[0]["message"].as_str().unwrap().contains("damaged frame"));
        // Nobody answers the Hello: after its retries, a timeout says so.
        for t in (0..5000).step_by(50) {
            link.poll(f64::from(t));
        }
        let events = json(&link.take_events()).as_array().unwrap().clone();
        assert_eq!(of_type(&events, "connect-timeout").len(), 1, "{events:?}");
        assert!(link.command("explode").unwrap_err().contains("no command"));
        assert!(link.measured_glide(None, None, None).is_err());
    }
}
