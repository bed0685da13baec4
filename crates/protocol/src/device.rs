//! The device end (the glider's firmware, or the lab's simulator) as a state machine without IO
//! or clocks. It owns the parameter values; the actuators and sensors are the caller's, reached
//! through [`GliderHardware`] and [`TelemetrySource`].

use alloc::string::String;
use alloc::vec::Vec;

use crate::frame::{encode_frame, Decoder};
use crate::message::{
    Capabilities, CommandKind, CommandResult, Hello, Message, ParamRef, ParamResult, ParamValue, Telemetry,
    FIRMWARE_VERSION_MAX,
};
use crate::params::{index, param_index, PARAMS, SHIFTER_TRAVEL_MM};
use crate::saved::{SavedLoad, SavedParamsError};
use crate::PROTOCOL_VERSION;

/// What a start-dive command runs, read from the parameters when it arrives. Shifter positions
/// already include `shifter_trim_mm` and lie within the travel.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct DivePlan {
    /// Turn to ascend at this depth, m.
    pub depth_m: f32,
    /// Buoyancy engine volume while descending, ml from neutral.
    pub descent_pump_ml: f32,
    /// Buoyancy engine volume while ascending, ml from neutral.
    pub ascent_pump_ml: f32,
    /// Mass shifter position while descending, mm from home.
    pub descent_shift_mm: f32,
    /// Mass shifter position while ascending, mm from home.
    pub ascent_shift_mm: f32,
    /// Roll servo angle throughout, degrees.
    pub roll_deg: f32,
    /// Descent-ascent cycles to run.
    pub cycles: u32,
    /// Abort a cycle that lasts longer than this, s.
    pub timeout_s: f32,
    /// Wait at the surface between cycles, s.
    pub surface_wait_s: f32,
    /// Abort when the battery falls below this, V.
    pub battery_min_v: f32,
    /// Abort when the host has been silent this long, s (0: never; see `link_timeout_s`).
    pub link_timeout_s: f32,
}

/// The glider's actuators as the device drives them: implemented by the firmware over the
/// steppers and the servo, and by the lab's simulator over the dynamics model.
///
/// Setpoints arrive whenever their parameter is set. While a dive runs, the dive controller owns
/// the actuators: the implementation keeps the setpoint for when the dive ends (or drops it).
pub trait GliderHardware {
    /// Move the mass shifter to `mm` from the home end stop (trim included, within the travel).
    fn set_shifter_target(&mut self, mm: f32);
    /// Move the buoyancy engine to `ml` from neutral (positive floats).
    fn set_pump_target(&mut self, ml: f32);
    /// Turn the roll servo to `deg` (positive rolls to starboard).
    fn set_roll_target(&mut self, deg: f32);
    /// Start the dive plan; [`CommandResult::Rejected`] if the glider cannot now (diving already,
    /// shifter not homed).
    fn start_dive(&mut self, plan: &DivePlan) -> CommandResult;
    /// Stop whatever runs and float up. Always possible.
    fn abort(&mut self);
    /// Drive the shifter to its home switch and take that as 0 mm.
    fn home_shifter(&mut self) -> CommandResult;
    /// Take the present pressure as zero depth.
    fn zero_depth(&mut self) -> CommandResult;
    /// Write `image` ([`Device::saved_image`]) to non-volatile memory, for
    /// [`Device::load_saved`] at the next boot; [`CommandResult::Unsupported`] without a
    /// store, [`CommandResult::Rejected`] while a dive runs.
    fn save_params(&mut self, image: &[u8]) -> CommandResult;
}

/// The glider's sensors and state, sampled for each telemetry frame.
pub trait TelemetrySource {
    /// The present sample (its `time_ms` is the device's clock).
    fn telemetry(&self) -> Telemetry;
}

/// Device counters: what arrived and what was refused.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct DeviceStats {
    /// Frames decoded.
    pub frames_received: u32,
    /// Damaged or unreadable frames dropped.
    pub frame_errors: u32,
    /// Sets applied.
    pub sets_accepted: u32,
    /// Sets refused for any reason.
    pub sets_refused: u32,
    /// Sets refused because the value was not allowed (a well-behaved host never sends one).
    pub invalid_values_received: u32,
    /// Commands passed to the hardware (a resent command already done is not counted again).
    pub commands_executed: u32,
}

/// Commands remembered so that a resent one (its ack was lost) is answered, not run again.
const REMEMBERED_COMMANDS: usize = 8;

/// The device end of the link.
///
/// ```
/// use glidewright_protocol::{Capabilities, Device, Host, HostConfig, Telemetry, GliderState};
/// # use glidewright_protocol::{CommandResult, DivePlan, GliderHardware, TelemetrySource};
/// # struct Bench;
/// # impl GliderHardware for Bench {
/// #     fn set_shifter_target(&mut self, _: f32) {}
/// #     fn set_pump_target(&mut self, _: f32) {}
/// #     fn set_roll_target(&mut self, _: f32) {}
/// #     fn start_dive(&mut self, _: &DivePlan) -> CommandResult { CommandResult::Accepted }
/// #     fn abort(&mut self) {}
/// #     fn home_shifter(&mut self) -> CommandResult { CommandResult::Accepted }
/// #     fn zero_depth(&mut self) -> CommandResult { CommandResult::Accepted }
/// #     fn save_params(&mut self, _: &[u8]) -> CommandResult { CommandResult::Unsupported }
/// # }
/// # impl TelemetrySource for Bench {
/// #     fn telemetry(&self) -> Telemetry {
/// #         Telemetry { time_ms: 0, depth_m: 0.0, pitch_deg: 0.0, roll_deg: 0.0, heading_deg: 0.0,
/// #             shifter_mm: 80.0, pump_ml: 0.0, battery_v: 7.4, state: GliderState::Idle }
/// #     }
/// # }
/// let mut glider = Bench; // implements GliderHardware and TelemetrySource
/// let mut device = Device::new("1.0.0", Capabilities::GLIDER);
/// let mut host = Host::new(HostConfig::default());
/// host.set("dive_depth_m", 4.0)?;
/// for frame in host.poll(0) {
///     device.receive(&frame, &mut glider);
/// }
/// for frame in device.poll(0, &glider) {
///     host.receive(&frame);
/// }
/// assert_eq!(device.value("dive_depth_m"), Some(4.0));
/// assert_eq!(host.value("dive_depth_m"), Some(4.0));
/// # Ok::<(), glidewright_protocol::HostError>(())
/// ```
#[derive(Clone, Debug)]
pub struct Device {
    hello: Hello,
    values: Vec<f32>,
    decoder: Decoder,
    outbox: Vec<Vec<u8>>,
    /// The latest commands run, newest last: (request id, kind, result).
    done_commands: Vec<(u16, CommandKind, CommandResult)>,
    next_telemetry_ms: Option<u32>,
    /// The next parameter of a list being answered.
    list_next: Option<u16>,
    next_seq: u16,
    stats: DeviceStats,
}

/// Parameter values a poll sends at most while answering a list request: the 16 of the table in
/// four polls (a few milliseconds of a firmware's loop).
const LIST_VALUES_PER_POLL: u16 = 4;

impl Device {
    /// A device with every parameter at its default. `firmware_version` is free text, cut to
    /// [`FIRMWARE_VERSION_MAX`] bytes; a leading `major.minor.patch` also sets the read-only
    /// `firmware_version` parameter.
    pub fn new(firmware_version: &str, capabilities: Capabilities) -> Device {
        let mut values: Vec<f32> = PARAMS.iter().map(|spec| spec.default).collect();
        values[index::FIRMWARE_VERSION as usize] = version_number(firmware_version);
        Device {
            hello: Hello {
                protocol_version: PROTOCOL_VERSION,
                firmware_version: String::from(truncate(firmware_version, FIRMWARE_VERSION_MAX)),
                capabilities,
            },
            values,
            decoder: Decoder::new(),
            outbox: Vec::new(),
            done_commands: Vec::new(),
            next_telemetry_ms: None,
            list_next: None,
            next_seq: 0,
            stats: DeviceStats::default(),
        }
    }

    /// Feeds bytes read from the port; damaged frames are counted and dropped.
    pub fn receive(&mut self, bytes: &[u8], hardware: &mut impl GliderHardware) {
        for frame in self.decoder.push(bytes) {
            match frame {
                Ok(frame) => {
                    self.stats.frames_received += 1;
                    self.handle(frame.message, hardware);
                }
                Err(_) => self.stats.frame_errors += 1,
            }
        }
    }

    /// Forgets a partial frame (after the port closed).
    pub fn disconnected(&mut self) {
        self.decoder.reset();
    }

    /// Handles one message from the host; answers go to the outbox that [`Device::poll`] empties.
    /// Messages only a device sends are ignored.
    pub fn handle(&mut self, message: Message, hardware: &mut impl GliderHardware) {
        match message {
            Message::Hello(_) => {
                // A new session: request ids start afresh, so old ones must not match.
                self.done_commands.clear();
                self.send(&Message::Hello(self.hello.clone()));
            }
            // The values go out a few per poll (`poll`): answering all at once would make one
            // turn of a firmware's control loop encode the whole table.
            Message::ParamListRequest => self.list_next = Some(0),
            Message::ParamGet(param) => {
                let index = match param {
                    ParamRef::Index(index) => Some(index).filter(|&i| (i as usize) < PARAMS.len()),
                    ParamRef::Name(name) => param_index(&name),
                };
                // Unknown parameters get no answer, as in MAVLink; the host gives up after retries.
                if let Some(index) = index {
                    self.send_value(index);
                }
            }
            Message::ParamSet { request_id, index, value } => {
                let result = self.set(index, value, hardware);
                let value = self.values.get(index as usize).copied().unwrap_or(f32::NAN);
                self.send(&Message::ParamAck { request_id, index, value, result });
            }
            Message::Command { request_id, kind } => {
                let result = self.command(request_id, kind, hardware);
                self.send(&Message::CommandAck { request_id, kind, result });
            }
            Message::ParamValue(_) | Message::ParamAck { .. } | Message::CommandAck { .. } | Message::Telemetry(_) => {}
        }
    }

    fn set(&mut self, index: u16, value: f32, hardware: &mut impl GliderHardware) -> ParamResult {
        let Some(spec) = PARAMS.get(index as usize) else {
            self.stats.sets_refused += 1;
            return ParamResult::UnknownParam;
        };
        if spec.read_only {
            self.stats.sets_refused += 1;
            return ParamResult::ReadOnly;
        }
        if spec.check(value).is_err() {
            self.stats.sets_refused += 1;
            self.stats.invalid_values_received += 1;
            return ParamResult::OutOfRange;
        }
        self.values[index as usize] = value;
        self.stats.sets_accepted += 1;
        match index {
            index::SHIFTER_MM | index::SHIFTER_TRIM_MM => {
                hardware.set_shifter_target(self.trimmed_shifter(index::SHIFTER_MM))
            }
            index::PUMP_ML => hardware.set_pump_target(value),
            index::ROLL_DEG => hardware.set_roll_target(value),
            // Dive settings are read when a dive starts; telemetry_hz by poll.
            _ => {}
        }
        if index == index::TELEMETRY_HZ {
            self.next_telemetry_ms = None;
        }
        ParamResult::Accepted
    }

    fn command(&mut self, request_id: u16, kind: CommandKind, hardware: &mut impl GliderHardware) -> CommandResult {
        // Abort is always run: doing it twice is harmless, missing it is not.
        if kind != CommandKind::Abort {
            let done = self.done_commands.iter().find(|(id, k, _)| *id == request_id && *k == kind);
            if let Some(&(_, _, result)) = done {
                return result;
            }
        }
        let result = match kind {
            CommandKind::StartDive => hardware.start_dive(&self.dive_plan()),
            CommandKind::Abort => {
                hardware.abort();
                CommandResult::Accepted
            }
            CommandKind::HomeShifter => hardware.home_shifter(),
            CommandKind::ZeroDepth => hardware.zero_depth(),
            CommandKind::SaveParams => hardware.save_params(&self.saved_image()),
        };
        self.stats.commands_executed += 1;
        if self.done_commands.len() == REMEMBERED_COMMANDS {
            self.done_commands.remove(0);
        }
        self.done_commands.push((request_id, kind, result));
        result
    }

    /// The dive plan the parameters describe now.
    pub fn dive_plan(&self) -> DivePlan {
        let v = |i: u16| self.values[i as usize];
        DivePlan {
            depth_m: v(index::DIVE_DEPTH_M),
            descent_pump_ml: v(index::DESCENT_PUMP_ML),
            ascent_pump_ml: v(index::ASCENT_PUMP_ML),
            descent_shift_mm: self.trimmed_shifter(index::DESCENT_SHIFT_MM),
            ascent_shift_mm: self.trimmed_shifter(index::ASCENT_SHIFT_MM),
            roll_deg: v(index::ROLL_DEG),
            cycles: v(index::DIVE_CYCLES) as u32,
            timeout_s: v(index::DIVE_TIMEOUT_S),
            surface_wait_s: v(index::SURFACE_WAIT_S),
            battery_min_v: v(index::BATTERY_MIN_V),
            link_timeout_s: v(index::LINK_TIMEOUT_S),
        }
    }

    fn trimmed_shifter(&self, position: u16) -> f32 {
        let mm = self.values[position as usize] + self.values[index::SHIFTER_TRIM_MM as usize];
        mm.clamp(0.0, SHIFTER_TRAVEL_MM)
    }

    /// Returns the frames to write now: answers to what arrived (the values of a list request a
    /// four a poll), then a telemetry frame when one is due at
    /// `telemetry_hz`.
    pub fn poll(&mut self, now_ms: u32, source: &impl TelemetrySource) -> Vec<Vec<u8>> {
        if let Some(first) = self.list_next {
            let end = (first + LIST_VALUES_PER_POLL).min(PARAMS.len() as u16);
            for index in first..end {
                self.send_value(index);
            }
            self.list_next = (end < PARAMS.len() as u16).then_some(end);
        }
        let hz = self.values[index::TELEMETRY_HZ as usize];
        if hz > 0.0 {
            let due = self.next_telemetry_ms.is_none_or(|next| now_ms.wrapping_sub(next) as i32 >= 0);
            if due {
                self.send(&Message::Telemetry(source.telemetry()));
                let period_ms = (1000.0 / hz) as u32;
                self.next_telemetry_ms = Some(now_ms.wrapping_add(period_ms.max(1)));
            }
        }
        core::mem::take(&mut self.outbox)
    }

    /// The value of parameter `name`.
    pub fn value(&self, name: &str) -> Option<f32> {
        param_index(name).map(|i| self.values[i as usize])
    }

    /// The bytes that keep every parameter's present value across a power cycle (what a save
    /// command hands [`GliderHardware::save_params`]); docs/protocol.md, "What survives a power
    /// cycle", gives its layout.
    pub fn saved_image(&self) -> Vec<u8> {
        crate::saved::encode(&self.values)
    }

    /// Takes the values of a saved image (at boot, before the first frame). An image that is
    /// not whole, or of another table, changes nothing; a value outside today's range keeps its
    /// default and is reported. The read-only parameters keep what this firmware says.
    pub fn load_saved(&mut self, image: &[u8]) -> Result<SavedLoad, SavedParamsError> {
        let values = crate::saved::decode(image)?;
        let mut load = SavedLoad::default();
        for (i, (spec, value)) in PARAMS.iter().zip(values).enumerate() {
            if spec.read_only {
                continue;
            }
            if spec.check(value).is_ok() {
                self.values[i] = value;
                load.loaded += 1;
            } else {
                load.refused.push(i as u16);
            }
        }
        Ok(load)
    }

    /// Passes the manual setpoints (shifter with its trim, engine, roll servo) to the
    /// actuators, as a set of each does: at boot, after [`Device::load_saved`].
    pub fn drive_setpoints(&self, hardware: &mut impl GliderHardware) {
        hardware.set_shifter_target(self.trimmed_shifter(index::SHIFTER_MM));
        hardware.set_pump_target(self.values[index::PUMP_ML as usize]);
        hardware.set_roll_target(self.values[index::ROLL_DEG as usize]);
    }

    /// Every parameter's value, in [`PARAMS`] order.
    pub fn values(&self) -> &[f32] {
        &self.values
    }

    /// What this device says in its Hello.
    pub fn hello(&self) -> &Hello {
        &self.hello
    }

    /// Device counters.
    pub fn stats(&self) -> DeviceStats {
        self.stats
    }

    fn send_value(&mut self, index: u16) {
        let param = ParamValue {
            index,
            count: PARAMS.len() as u16,
            value: self.values[index as usize],
            name: String::from(PARAMS[index as usize].name),
        };
        self.send(&Message::ParamValue(param));
    }

    fn send(&mut self, message: &Message) {
        let seq = self.next_seq;
        self.next_seq = self.next_seq.wrapping_add(1);
        // The device's strings are bounded: names from the table, the version cut in `new`.
        let frame = encode_frame(seq, message).expect("device messages fit their fields");
        self.outbox.push(frame);
    }
}

/// `s` cut to at most `max` bytes, at a character boundary.
fn truncate(s: &str, max: usize) -> &str {
    let mut end = s.len().min(max);
    while !s.is_char_boundary(end) {
        end -= 1;
    }
    &s[..end]
}

/// `major.minor.patch` (a leading part of `version`) as major*10000 + minor*100 + patch; 0 when
/// `version` does not start with one (or a part is out of range).
fn version_number(version: &str) -> f32 {
    let numeric = version.split(|c: char| !(c.is_ascii_digit() || c == '.')).next().unwrap_or("");
    let mut parts = numeric.split('.').map(|part| part.parse::<u32>().ok());
    let (Some(Some(major)), Some(Some(minor)), Some(Some(patch))) = (parts.next(), parts.next(), parts.next()) else {
        return 0.0;
    };
    if major > 99 || minor > 99 || patch > 99 {
        return 0.0;
    }
    (major * 10_000 + minor * 100 + patch) as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn version_numbers() {
        assert_eq!(version_number("1.2.3"), 10203.0);
        assert_eq!(version_number("12.0.7-sim"), 120007.0);
        assert_eq!(version_number("v1.2.3"), 0.0);
        assert_eq!(version_number("1.2"), 0.0);
        assert_eq!(version_number("1.200.3"), 0.0);
        assert_eq!(version_number(""), 0.0);
    }

    #[test]
    fn truncation_keeps_characters_whole() {
        assert_eq!(truncate("abc", 2), "ab");
        assert_eq!(truncate("aé", 2), "a");
        assert_eq!(truncate("abc", 10), "abc");
    }
}
