//! The glider link: the serial protocol between a host (the lab's CLI, the browser's Web Serial
//! panel) and the glider's firmware or its simulator, with both ends as state machines.
//!
//! Owns the wire format ([`encode_frame`], the streaming [`Decoder`]), the messages ([`Message`]),
//! the parameter table with units and safe ranges ([`PARAMS`], [`ParamSpec::check`]), the host
//! end ([`Host`]: parameter cache, acknowledged sets resent until answered, commands, telemetry)
//! and the device end ([`Device`]: parameter values, answers, commands through the
//! [`GliderHardware`] trait, telemetry from a [`TelemetrySource`]). `docs/protocol.md` describes
//! the same for firmware authors, byte by byte.
//!
//! **Frames:** a frame body is `[PROTOCOL_VERSION, message type, seq u16 LE, payload.., CRC-32
//! LE]`, COBS-encoded and ended by one 0x00 byte. COBS makes 0x00 a delimiter that never occurs
//! inside a frame, so a receiver resynchronises at the next 0x00 after garbage, a cut or a
//! disconnect; CRC-32 (rather than CRC-16) makes a corrupted parameter set that slips through
//! negligible (about 2^-32 per damaged frame) for two bytes more per frame.
//!
//! **Invariant:** no IO, no clocks, no threads, no `std`: `#![no_std]` with `alloc`, so the same
//! code runs in the firmware (thumbv7em), the browser (wasm32) and the lab. Time is passed in as
//! `now_ms`. Nothing received can make it panic: every decoding step checks lengths, and a bad
//! frame is an error value that the receiver counts and drops.
//!
//! **Invariant:** a value outside its [`ParamSpec`] range is refused on both ends: [`Host::set`]
//! never sends one, and [`Device`] answers one with [`ParamResult::OutOfRange`] without applying it.
//!
//! **Dependencies:** `cobs` (James Munns' COBS, as used by postcard) and `crc` (the crc-rs catalogue),
//! both no_std and well kept; `serde` behind the `serde` feature, for passing messages as JSON.
//!
//! ```
//! use glidewright_protocol::{decode_frame, encode_frame, CommandKind, Message};
//! let abort = Message::Command { request_id: 3, kind: CommandKind::Abort };
//! let wire = encode_frame(0, &abort)?;
//! // On the wire: COBS bytes, then the 0x00 delimiter.
//! let frame = decode_frame(&wire[..wire.len() - 1]).unwrap();
//! assert_eq!(frame.message, abort);
//! # Ok::<(), glidewright_protocol::EncodeError>(())
//! ```
#![no_std]
#![forbid(unsafe_code)]

extern crate alloc;

mod backup;
mod device;
mod frame;
mod host;
mod message;
mod names;
mod params;
mod saved;

pub use backup::{plan_restore, NotABackup, ParamBackup, RestoreLine, RestorePlan, RestoreStatus, BACKUP_FORMAT};
pub use device::{Device, DeviceStats, DivePlan, GliderHardware, TelemetrySource};
pub use frame::{
    decode_frame, encode_frame, Decoder, Frame, FrameError, CRC, CRC_LEN, HEADER_LEN, MAX_BODY_LEN, MAX_ENCODED_LEN,
    MAX_PAYLOAD_LEN,
};
pub use host::{DropReason, Host, HostConfig, HostError, HostEvent, HostRequest, HostStats};
pub use message::{
    message_type, Capabilities, CommandKind, CommandResult, EncodeError, GliderState, Hello, Message, ParamRef,
    ParamResult, ParamValue, PayloadError, Telemetry, FIRMWARE_VERSION_MAX,
};
pub use names::UnknownName;
pub use params::{
    index, param, param_index, ParamError, ParamSpec, PARAMS, PARAM_NAME_MAX, PUMP_REACH_ML, SHIFTER_TRAVEL_MM,
};
pub use saved::{SavedLoad, SavedParamsError, SAVED_MAGIC};

/// The protocol version this crate speaks, the first byte of every frame body. A change to any
/// message layout or meaning, or to the parameter table, bumps it; see `docs/protocol.md`.
pub const PROTOCOL_VERSION: u8 = 2;
