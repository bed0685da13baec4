//! The messages and their payloads: fixed little-endian layouts, documented byte by byte in
//! `docs/protocol.md`.
//!
//! Strings are a length byte followed by that many bytes of UTF-8. A receiver ignores payload bytes
//! past the fields it knows, so a later protocol may append fields without breaking older peers.

use alloc::string::String;
use alloc::vec::Vec;
use core::fmt;
use core::ops::BitOr;

use crate::params::PARAM_NAME_MAX;

/// The longest firmware version string in a [`Hello`], in bytes.
pub const FIRMWARE_VERSION_MAX: usize = 32;

/// One protocol message (the frame header's version and sequence number are not part of it).
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Message {
    /// Who is talking: sent by the host to open a session, answered by the device with its own.
    Hello(Hello),
    /// Host asks for every parameter; the device answers with one [`Message::ParamValue`] each.
    ParamListRequest,
    /// Device reports one parameter's value.
    ParamValue(ParamValue),
    /// Host asks for one parameter; the device answers with its [`Message::ParamValue`].
    ParamGet(ParamRef),
    /// Host asks the device to change a parameter; always answered by a [`Message::ParamAck`].
    ParamSet {
        /// Chosen by the host, echoed in the ack; a resent set keeps its id.
        request_id: u16,
        /// The parameter's index in [`crate::PARAMS`].
        index: u16,
        /// The new value.
        value: f32,
    },
    /// Device answers a set: accepted, or refused and why; `value` is what it holds now.
    ParamAck {
        /// The `request_id` of the set this answers.
        request_id: u16,
        /// The parameter's index.
        index: u16,
        /// The value the device holds after the set (NaN for an unknown parameter).
        value: f32,
        /// Whether the set was applied.
        result: ParamResult,
    },
    /// Host asks the device to do something; always answered by a [`Message::CommandAck`].
    Command {
        /// Chosen by the host, echoed in the ack; a resent command keeps its id.
        request_id: u16,
        /// What to do.
        kind: CommandKind,
    },
    /// Device answers a command.
    CommandAck {
        /// The `request_id` of the command this answers.
        request_id: u16,
        /// The command answered.
        kind: CommandKind,
        /// Whether it was started.
        result: CommandResult,
    },
    /// Device reports its state, [`crate::params::index::TELEMETRY_HZ`] times a second.
    Telemetry(Telemetry),
}

/// The message type byte of each message, as in the frame header.
pub mod message_type {
    /// [`super::Message::Hello`]
    pub const HELLO: u8 = 0x01;
    /// [`super::Message::ParamListRequest`]
    pub const PARAM_LIST_REQUEST: u8 = 0x10;
    /// [`super::Message::ParamValue`]
    pub const PARAM_VALUE: u8 = 0x11;
    /// [`super::Message::ParamGet`]
    pub const PARAM_GET: u8 = 0x12;
    /// [`super::Message::ParamSet`]
    pub const PARAM_SET: u8 = 0x13;
    /// [`super::Message::ParamAck`]
    pub const PARAM_ACK: u8 = 0x14;
    /// [`super::Message::Command`]
    pub const COMMAND: u8 = 0x20;
    /// [`super::Message::CommandAck`]
    pub const COMMAND_ACK: u8 = 0x21;
    /// [`super::Message::Telemetry`]
    pub const TELEMETRY: u8 = 0x30;
}

/// The opening message of each side. Its layout never changes, whatever the protocol version, so
/// that a peer of any version can read it and say what it speaks.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Hello {
    /// The protocol version the sender speaks ([`crate::PROTOCOL_VERSION`]).
    pub protocol_version: u8,
    /// The sender's software version, free text (at most [`FIRMWARE_VERSION_MAX`] bytes).
    pub firmware_version: String,
    /// What the sender has.
    pub capabilities: Capabilities,
}

/// What a glider has, as bit flags (a host sends none).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Capabilities(pub u32);

impl Capabilities {
    /// The stepper-driven buoyancy engine.
    pub const BUOYANCY_ENGINE: Capabilities = Capabilities(1 << 0);
    /// The stepper-driven mass shifter (with a home switch).
    pub const MASS_SHIFTER: Capabilities = Capabilities(1 << 1);
    /// The roll servo.
    pub const ROLL_SERVO: Capabilities = Capabilities(1 << 2);
    /// The IMU (pitch, roll, heading).
    pub const IMU: Capabilities = Capabilities(1 << 3);
    /// The pressure sensor (depth).
    pub const PRESSURE_SENSOR: Capabilities = Capabilities(1 << 4);
    /// microSD logging.
    pub const SD_LOGGING: Capabilities = Capabilities(1 << 5);
    /// The sender is a simulator, not a glider.
    pub const SIMULATED: Capabilities = Capabilities(1 << 6);
    /// Parameters kept across a power cycle: the save command is understood.
    pub const PARAM_STORAGE: Capabilities = Capabilities(1 << 7);
    /// The paper's glider: every piece of hardware above, and the parameter store.
    pub const GLIDER: Capabilities = Capabilities(0b1011_1111);

    /// No capability.
    pub const fn empty() -> Capabilities {
        Capabilities(0)
    }

    /// Whether every flag of `other` is set here.
    pub const fn contains(self, other: Capabilities) -> bool {
        self.0 & other.0 == other.0
    }
}

impl BitOr for Capabilities {
    type Output = Capabilities;

    fn bitor(self, other: Capabilities) -> Capabilities {
        Capabilities(self.0 | other.0)
    }
}

/// One parameter's value, as the device reports it.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ParamValue {
    /// The parameter's index.
    pub index: u16,
    /// How many parameters the device has (so a host knows when a list is complete).
    pub count: u16,
    /// Its value.
    pub value: f32,
    /// Its name, so a host can tell when its table differs from the device's.
    pub name: String,
}

/// A parameter named by index or by name, as in a [`Message::ParamGet`].
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum ParamRef {
    /// By its index in [`crate::PARAMS`].
    Index(u16),
    /// By its name.
    Name(String),
}

/// The outcome of a [`Message::ParamSet`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum ParamResult {
    /// Applied.
    Accepted = 0,
    /// Refused: NaN, outside the parameter's range, or not whole for an integer parameter.
    OutOfRange = 1,
    /// Refused: nobody writes this parameter.
    ReadOnly = 2,
    /// Refused: no parameter has this index.
    UnknownParam = 3,
}

/// What a [`Message::Command`] asks for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum CommandKind {
    /// Run the dive plan held in the parameters (depth, volumes, shifter positions, cycles).
    StartDive = 1,
    /// Stop whatever runs and float up (engine to full buoyancy, shifter to `ascent_shift_mm`).
    Abort = 2,
    /// Drive the mass shifter to its home switch to find position zero.
    HomeShifter = 3,
    /// Take the present pressure as zero depth (at the surface).
    ZeroDepth = 4,
    /// Write every parameter's present value to the glider's non-volatile memory, loaded at
    /// the next power-up (sets alone are lost at power-off). Only to a glider with
    /// [`Capabilities::PARAM_STORAGE`].
    SaveParams = 5,
}

/// The outcome of a [`Message::Command`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum CommandResult {
    /// Started (or done).
    Accepted = 0,
    /// Not now: the glider's state does not allow it (a dive while diving, say).
    Rejected = 1,
    /// This glider cannot do it (it lacks the hardware).
    Unsupported = 2,
}

/// What the glider is doing, as reported in [`Telemetry`]. Its serde form is its name
/// (`descending`), the one every person reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "lowercase"))]
pub enum GliderState {
    /// At rest, taking manual setpoints.
    Idle = 0,
    /// Sinking with the descent settings.
    Descending = 1,
    /// At the turn: the buoyancy engine moves from the descent to the ascent volume.
    Pumping = 2,
    /// Rising with the ascent settings.
    Ascending = 3,
    /// At the surface between cycles or after the last one.
    Surfaced = 4,
    /// A dive was aborted (by command, timeout or low battery); floating up.
    Aborted = 5,
    /// The mass shifter is looking for its home switch.
    Homing = 6,
}

/// One telemetry sample.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Telemetry {
    /// Milliseconds since the device started (wraps after 49 days).
    pub time_ms: u32,
    /// Depth below the zeroed surface, m (positive down).
    pub depth_m: f32,
    /// Pitch, degrees, positive nose up.
    pub pitch_deg: f32,
    /// Roll, degrees, positive starboard down.
    pub roll_deg: f32,
    /// Heading, degrees from magnetic north, 0..360.
    pub heading_deg: f32,
    /// Mass shifter position, mm from the home end stop.
    pub shifter_mm: f32,
    /// Buoyancy engine volume relative to neutral, ml (positive floats).
    pub pump_ml: f32,
    /// Battery voltage, V.
    pub battery_v: f32,
    /// What the glider is doing.
    pub state: GliderState,
}

/// Why a payload could not be read.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub enum PayloadError {
    /// The payload ends before its last field.
    Truncated,
    /// A field holds a code that means nothing (the field's name is given).
    InvalidCode(&'static str),
    /// A string is not UTF-8 or is longer than its field allows.
    InvalidString,
}

impl fmt::Display for PayloadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PayloadError::Truncated => write!(f, "the payload is truncated"),
            PayloadError::InvalidCode(field) => write!(f, "invalid code in field {field}"),
            PayloadError::InvalidString => write!(f, "invalid or over-long string"),
        }
    }
}

/// Why a message could not be encoded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub enum EncodeError {
    /// A string is longer than its field allows.
    StringTooLong {
        /// Its length in bytes.
        len: usize,
        /// The most the field takes.
        max: usize,
    },
}

impl fmt::Display for EncodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            EncodeError::StringTooLong { len, max } => {
                write!(f, "a string of {len} bytes is longer than its field's {max}")
            }
        }
    }
}

impl core::error::Error for EncodeError {}

impl Message {
    /// The message type byte of this message ([`message_type`]).
    pub fn message_type(&self) -> u8 {
        use message_type::*;
        match self {
            Message::Hello(_) => HELLO,
            Message::ParamListRequest => PARAM_LIST_REQUEST,
            Message::ParamValue(_) => PARAM_VALUE,
            Message::ParamGet(_) => PARAM_GET,
            Message::ParamSet { .. } => PARAM_SET,
            Message::ParamAck { .. } => PARAM_ACK,
            Message::Command { .. } => COMMAND,
            Message::CommandAck { .. } => COMMAND_ACK,
            Message::Telemetry(_) => TELEMETRY,
        }
    }

    /// Appends this message's payload to `out`.
    pub fn write_payload(&self, out: &mut Vec<u8>) -> Result<(), EncodeError> {
        match self {
            Message::Hello(hello) => {
                out.push(hello.protocol_version);
                out.extend_from_slice(&hello.capabilities.0.to_le_bytes());
                write_string(out, &hello.firmware_version, FIRMWARE_VERSION_MAX)?;
            }
            Message::ParamListRequest => {}
            Message::ParamValue(param) => {
                out.extend_from_slice(&param.index.to_le_bytes());
                out.extend_from_slice(&param.count.to_le_bytes());
                out.extend_from_slice(&param.value.to_le_bytes());
                write_string(out, &param.name, PARAM_NAME_MAX)?;
            }
            Message::ParamGet(ParamRef::Index(index)) => {
                out.push(0);
                out.extend_from_slice(&index.to_le_bytes());
            }
            Message::ParamGet(ParamRef::Name(name)) => {
                out.push(1);
                write_string(out, name, PARAM_NAME_MAX)?;
            }
            Message::ParamSet { request_id, index, value } => {
                out.extend_from_slice(&request_id.to_le_bytes());
                out.extend_from_slice(&index.to_le_bytes());
                out.extend_from_slice(&value.to_le_bytes());
            }
            Message::ParamAck { request_id, index, value, result } => {
                out.extend_from_slice(&request_id.to_le_bytes());
                out.extend_from_slice(&index.to_le_bytes());
                out.extend_from_slice(&value.to_le_bytes());
                out.push(*result as u8);
            }
            Message::Command { request_id, kind } => {
                out.extend_from_slice(&request_id.to_le_bytes());
                out.push(*kind as u8);
            }
            Message::CommandAck { request_id, kind, result } => {
                out.extend_from_slice(&request_id.to_le_bytes());
                out.push(*kind as u8);
                out.push(*result as u8);
            }
            Message::Telemetry(t) => {
                out.extend_from_slice(&t.time_ms.to_le_bytes());
                for value in [t.depth_m, t.pitch_deg, t.roll_deg, t.heading_deg, t.shifter_mm, t.pump_ml, t.battery_v] {
                    out.extend_from_slice(&value.to_le_bytes());
                }
                out.push(t.state as u8);
            }
        }
        Ok(())
    }

    /// Reads the payload of a message of type `message_type`; `None` for an unknown type.
    pub fn read_payload(message_type: u8, payload: &[u8]) -> Option<Result<Message, PayloadError>> {
        read(message_type, &mut Reader(payload)).transpose()
    }
}

fn read(message_type: u8, r: &mut Reader<'_>) -> Result<Option<Message>, PayloadError> {
    use message_type::*;
    let message = match message_type {
        HELLO => {
            let protocol_version = r.u8()?;
            let capabilities = Capabilities(r.u32()?);
            let firmware_version = r.string(FIRMWARE_VERSION_MAX)?;
            Message::Hello(Hello { protocol_version, firmware_version, capabilities })
        }
        PARAM_LIST_REQUEST => Message::ParamListRequest,
        PARAM_VALUE => {
            let (index, count, value) = (r.u16()?, r.u16()?, r.f32()?);
            let name = r.string(PARAM_NAME_MAX)?;
            Message::ParamValue(ParamValue { index, count, value, name })
        }
        PARAM_GET => match r.u8()? {
            0 => Message::ParamGet(ParamRef::Index(r.u16()?)),
            1 => Message::ParamGet(ParamRef::Name(r.string(PARAM_NAME_MAX)?)),
            _ => return Err(PayloadError::InvalidCode("param_ref")),
        },
        PARAM_SET => {
            let (request_id, index, value) = (r.u16()?, r.u16()?, r.f32()?);
            Message::ParamSet { request_id, index, value }
        }
        PARAM_ACK => {
            let (request_id, index, value) = (r.u16()?, r.u16()?, r.f32()?);
            let result = param_result(r.u8()?)?;
            Message::ParamAck { request_id, index, value, result }
        }
        COMMAND => {
            let request_id = r.u16()?;
            let kind = command_kind(r.u8()?)?;
            Message::Command { request_id, kind }
        }
        COMMAND_ACK => {
            let request_id = r.u16()?;
            let kind = command_kind(r.u8()?)?;
            let result = command_result(r.u8()?)?;
            Message::CommandAck { request_id, kind, result }
        }
        TELEMETRY => Message::Telemetry(Telemetry {
            time_ms: r.u32()?,
            depth_m: r.f32()?,
            pitch_deg: r.f32()?,
            roll_deg: r.f32()?,
            heading_deg: r.f32()?,
            shifter_mm: r.f32()?,
            pump_ml: r.f32()?,
            battery_v: r.f32()?,
            state: glider_state(r.u8()?)?,
        }),
        _ => return Ok(None),
    };
    Ok(Some(message))
}

fn write_string(out: &mut Vec<u8>, s: &str, max: usize) -> Result<(), EncodeError> {
    if s.len() > max {
        return Err(EncodeError::StringTooLong { len: s.len(), max });
    }
    out.push(s.len() as u8);
    out.extend_from_slice(s.as_bytes());
    Ok(())
}

/// Reads fields off the front of a payload; every read checks the length.
struct Reader<'a>(&'a [u8]);

impl Reader<'_> {
    fn take<const N: usize>(&mut self) -> Result<[u8; N], PayloadError> {
        let (head, rest) = self.0.split_first_chunk::<N>().ok_or(PayloadError::Truncated)?;
        self.0 = rest;
        Ok(*head)
    }

    fn u8(&mut self) -> Result<u8, PayloadError> {
        Ok(self.take::<1>()?[0])
    }

    fn u16(&mut self) -> Result<u16, PayloadError> {
        Ok(u16::from_le_bytes(self.take()?))
    }

    fn u32(&mut self) -> Result<u32, PayloadError> {
        Ok(u32::from_le_bytes(self.take()?))
    }

    fn f32(&mut self) -> Result<f32, PayloadError> {
        Ok(f32::from_le_bytes(self.take()?))
    }

    fn string(&mut self, max: usize) -> Result<String, PayloadError> {
        let len = self.u8()? as usize;
        if len > max {
            return Err(PayloadError::InvalidString);
        }
        let bytes = self.0.get(..len).ok_or(PayloadError::Truncated)?;
        self.0 = &self.0[len..];
        let s = core::str::from_utf8(bytes).map_err(|_| PayloadError::InvalidString)?;
        Ok(String::from(s))
    }
}

fn param_result(code: u8) -> Result<ParamResult, PayloadError> {
    ParamResult::from_code(code).ok_or(PayloadError::InvalidCode("result"))
}

fn command_kind(code: u8) -> Result<CommandKind, PayloadError> {
    CommandKind::from_code(code).ok_or(PayloadError::InvalidCode("kind"))
}

fn command_result(code: u8) -> Result<CommandResult, PayloadError> {
    CommandResult::from_code(code).ok_or(PayloadError::InvalidCode("result"))
}

fn glider_state(code: u8) -> Result<GliderState, PayloadError> {
    GliderState::from_code(code).ok_or(PayloadError::InvalidCode("state"))
}
