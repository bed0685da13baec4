//! The host end (the lab's CLI, the browser's Web Serial panel) as a state machine without IO or
//! clocks: the caller writes what [`Host::poll`] returns to the port, feeds what the port reads to
//! [`Host::receive`], and passes the time in.

use alloc::collections::VecDeque;
use alloc::string::String;
use alloc::vec;
use alloc::vec::Vec;
use core::fmt;

use crate::frame::{encode_frame, Decoder};
use crate::message::{
    Capabilities, CommandKind, CommandResult, GliderState, Hello, Message, ParamRef, ParamResult, ParamValue, Telemetry,
};
use crate::params::{index, param_index, ParamError, ParamSpec, PARAMS};
use crate::PROTOCOL_VERSION;

/// How patient the host is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct HostConfig {
    /// How long a set or command waits for its ack before it is sent again, ms.
    pub ack_timeout_ms: u32,
    /// How often a set or command is sent again before the host gives up on it.
    pub max_retries: u32,
    /// How long a parameter list may go without a new value before the host asks for what is
    /// missing, ms.
    pub list_timeout_ms: u32,
    /// After this long without sending anything to a connected glider that may watch the link
    /// (`link_timeout_s` above 0, or not known yet, or a dive running), the host asks for the
    /// firmware version, so that the glider knows it is still there, ms; a third of
    /// `link_timeout_s` if that is shorter (0: never; nor is `link_timeout_s` asked for at the
    /// Hello then).
    pub keepalive_ms: u32,
}

impl Default for HostConfig {
    /// 300 ms is several round trips of a 115200-baud link with telemetry running; six tries in
    /// all is about two seconds before a set is reported lost. A keep-alive a second is far
    /// inside the shortest `link_timeout_s` a person would set, and 14 bytes.
    fn default() -> HostConfig {
        HostConfig { ack_timeout_ms: 300, max_retries: 5, list_timeout_ms: 1000, keepalive_ms: 1000 }
    }
}

/// What the host refuses to send.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub enum HostError {
    /// No parameter has this name.
    UnknownParam,
    /// The parameter is read-only.
    ReadOnly,
    /// The value is not allowed for the parameter.
    Invalid(ParamError),
    /// The device speaks another protocol version; nothing but a Hello is sent to it.
    IncompatibleDevice {
        /// The device's protocol version.
        protocol_version: u8,
    },
    /// A save to a device whose Hello has no [`Capabilities::PARAM_STORAGE`] (or before it said
    /// hello): it would not understand it.
    NoParamStorage,
}

impl fmt::Display for HostError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            HostError::UnknownParam => write!(f, "no parameter has this name"),
            HostError::ReadOnly => write!(f, "the parameter is read-only"),
            HostError::Invalid(error) => write!(f, "{error}"),
            HostError::IncompatibleDevice { protocol_version } => {
                write!(f, "the device speaks protocol version {protocol_version}, this host {PROTOCOL_VERSION}")
            }
            HostError::NoParamStorage => {
                write!(f, "the glider does not say it keeps parameters across a power cycle (no parameter store)")
            }
        }
    }
}

impl core::error::Error for HostError {}

/// Something the host learnt, in the order it happened ([`Host::next_event`]).
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum HostEvent {
    /// The device said hello in our protocol version.
    Connected(Hello),
    /// The device said hello in another protocol version: the sets, commands and list request
    /// waiting are dropped, and new ones are refused, until a [`Host::connect`] finds another device.
    IncompatibleDevice(Hello),
    /// The device did not answer the Hello of [`Host::connect`] after every retry.
    ConnectTimedOut,
    /// A parameter's value arrived (from a list or a get; an accepted set is [`HostEvent::SetAcknowledged`]).
    ParamValue {
        /// The parameter's index.
        index: u16,
        /// Its value on the device.
        value: f32,
    },
    /// Every parameter of the list asked for by [`Host::request_all`] has arrived.
    ParamListComplete,
    /// The list is still incomplete after every retry.
    ParamListIncomplete {
        /// The indices that never arrived.
        missing: Vec<u16>,
    },
    /// The device reports a parameter that is not in this host's table at that index: the two ends
    /// were built from different tables (the protocol version should have told). The value is ignored.
    TableMismatch {
        /// The index the device reported.
        index: u16,
        /// The name the device gave it.
        name: String,
        /// How many parameters the device says it has.
        count: u16,
    },
    /// The device applied a set.
    SetAcknowledged {
        /// The id [`Host::set`] returned.
        request_id: u16,
        /// The parameter's index.
        index: u16,
        /// The value it holds now.
        value: f32,
    },
    /// The device refused a set (its table differs from the host's, or someone else changed it).
    SetRefused {
        /// The id [`Host::set`] returned.
        request_id: u16,
        /// The parameter's index.
        index: u16,
        /// Why.
        result: ParamResult,
    },
    /// A set got no ack after every retry.
    SetTimedOut {
        /// The id [`Host::set`] returned.
        request_id: u16,
        /// The parameter's index.
        index: u16,
        /// The value that was to be set.
        value: f32,
    },
    /// The device answered a command.
    CommandAcknowledged {
        /// The id [`Host::command`] returned.
        request_id: u16,
        /// The command.
        kind: CommandKind,
        /// Whether the device started it.
        result: CommandResult,
    },
    /// A command got no ack after every retry.
    CommandTimedOut {
        /// The id [`Host::command`] returned.
        request_id: u16,
        /// The command.
        kind: CommandKind,
    },
    /// The host gave up on a set or command before its ack: every request ends in exactly
    /// one of an ack, a refusal, a time-out or this.
    RequestDropped {
        /// The id [`Host::set`] or [`Host::command`] returned.
        request_id: u16,
        /// What it asked for.
        request: HostRequest,
        /// Why it was dropped.
        reason: DropReason,
    },
    /// A telemetry sample arrived ([`Host::telemetry`] keeps the latest).
    Telemetry(Telemetry),
}

/// Link counters, for a link-quality display.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct HostStats {
    /// Frames decoded.
    pub frames_received: u32,
    /// Damaged or unreadable frames dropped.
    pub frame_errors: u32,
    /// Sets and commands sent again for want of an ack.
    pub resends: u32,
}

/// A frame that is resent until it is answered.
#[derive(Clone, Debug)]
struct Resent {
    /// The frame as first encoded: a resend is the same bytes.
    frame: Vec<u8>,
    /// When it was last written (`None`: not yet).
    sent_at_ms: Option<u32>,
    attempts: u32,
}

enum Due {
    NotYet,
    Send,
    GiveUp,
}

impl Resent {
    fn new(frame: Vec<u8>) -> Resent {
        Resent { frame, sent_at_ms: None, attempts: 0 }
    }

    fn due(&self, now_ms: u32, config: &HostConfig) -> Due {
        let overdue = match self.sent_at_ms {
            None => true,
            // Wrapping: the millisecond clock rolls over after 49 days.
            Some(sent) => now_ms.wrapping_sub(sent) >= config.ack_timeout_ms,
        };
        match (overdue, self.attempts > config.max_retries) {
            (false, _) => Due::NotYet,
            (true, false) => Due::Send,
            (true, true) => Due::GiveUp,
        }
    }

    /// Writes the frame to `out`; true if it was a resend.
    fn send(&mut self, now_ms: u32, out: &mut Vec<Vec<u8>>) -> bool {
        self.attempts += 1;
        self.sent_at_ms = Some(now_ms);
        out.push(self.frame.clone());
        self.attempts > 1
    }
}

/// A set or command waiting for its ack.
#[derive(Clone, Debug)]
struct Request {
    request_id: u16,
    what: HostRequest,
    outgoing: Resent,
}

/// What a request waiting for its ack asked for.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum HostRequest {
    /// A set of the parameter at `index` to `value`.
    Set {
        /// The parameter's index.
        index: u16,
        /// The value asked for.
        value: f32,
    },
    /// A command.
    Command(CommandKind),
}

/// Why the host gave up on a request before its ack or its retries ran out.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum DropReason {
    /// A newer set of the same parameter replaced it (only the latest is sent).
    Superseded,
    /// An abort was sent: a resent command must not follow it.
    Aborted,
    /// The device speaks another protocol version.
    IncompatibleDevice,
    /// The port closed ([`Host::disconnect`]).
    Disconnected,
}

impl DropReason {
    /// What it means, in a sentence's words.
    pub fn describe(self) -> &'static str {
        match self {
            DropReason::Superseded => "replaced by a newer set before the glider answered",
            DropReason::Aborted => "dropped: an abort was sent",
            DropReason::IncompatibleDevice => "dropped: the glider speaks another protocol version",
            DropReason::Disconnected => "the port closed before the glider answered",
        }
    }
}

/// A parameter list in progress.
#[derive(Clone, Debug)]
struct ListRequest {
    received: Vec<bool>,
    /// When the request went out or the last value came in (`None`: not yet sent).
    last_activity_ms: Option<u32>,
    retries: u32,
}

/// Events kept for a caller that does not drain them; older ones are dropped first.
const MAX_EVENTS: usize = 1024;

/// The host end of the link.
///
/// Sets are checked against [`PARAMS`] before anything is sent, so a glider never receives an
/// out-of-range value from a host. Every set and command is sent again after
/// [`HostConfig::ack_timeout_ms`] without its ack, at most [`HostConfig::max_retries`] times, then
/// reported as timed out. Only `poll` sends, so nothing leaves before the caller's next `poll`.
///
/// ```
/// use glidewright_protocol::{Host, HostConfig, HostError};
/// let mut host = Host::new(HostConfig::default());
/// host.connect();
/// host.request_all()?;
/// let id = host.set("shifter_mm", 95.0)?;
/// assert!(matches!(host.set("shifter_mm", 200.0), Err(HostError::Invalid(_))));
/// let frames = host.poll(0); // Hello and list request: write each to the port
/// assert_eq!(frames.len(), 2);
/// assert_eq!(host.pending(), 2); // the Hello, and the set that waits for its answer
/// # let _ = id;
/// # Ok::<(), HostError>(())
/// ```
#[derive(Clone, Debug)]
pub struct Host {
    config: HostConfig,
    decoder: Decoder,
    /// Frames that need no ack (list requests), written by the next poll.
    queued: Vec<Vec<u8>>,
    /// The Hello of [`Host::connect`] until the device answers it; sets and commands wait for that.
    hello: Option<Resent>,
    requests: Vec<Request>,
    list: Option<ListRequest>,
    values: Vec<Option<f32>>,
    /// Per parameter: set (and acknowledged) in this session since the last accepted save.
    unsaved: Vec<bool>,
    device: Option<Hello>,
    telemetry: Option<Telemetry>,
    events: VecDeque<HostEvent>,
    stats: HostStats,
    next_seq: u16,
    next_request_id: u16,
    /// The time of the latest poll: handling a message needs "now" but is not given it.
    now_ms: u32,
    /// When a poll last returned a frame: the keep-alive counts from it.
    last_sent_ms: Option<u32>,
}

impl Host {
    /// A host that knows no device yet.
    pub fn new(config: HostConfig) -> Host {
        Host {
            config,
            decoder: Decoder::new(),
            queued: Vec::new(),
            hello: None,
            requests: Vec::new(),
            list: None,
            values: vec![None; PARAMS.len()],
            unsaved: vec![false; PARAMS.len()],
            device: None,
            telemetry: None,
            events: VecDeque::new(),
            stats: HostStats::default(),
            next_seq: 0,
            next_request_id: 1,
            now_ms: 0,
            last_sent_ms: None,
        }
    }

    /// Opens a session (after opening the port): forgets a partial frame and sends a Hello, resent
    /// until the device answers with its own. Sets and commands are held back until then (or until
    /// the Hello times out): the device forgets the last session's request ids on each Hello, so
    /// no Hello may reach it after this session's first request. Un-acked sets and commands stay
    /// queued.
    pub fn connect(&mut self) {
        self.decoder.reset();
        self.device = None;
        // Perhaps another glider: what this host changed was changed on the last one.
        self.unsaved.fill(false);
        let hello = Message::Hello(Hello {
            protocol_version: PROTOCOL_VERSION,
            firmware_version: String::from(concat!("glidewright-host ", env!("CARGO_PKG_VERSION"))),
            capabilities: Capabilities::empty(),
        });
        // A leading 0x00 ends whatever the device's decoder held before the port opened.
        let mut frame = vec![0x00];
        frame.extend(self.encode(&hello));
        self.hello = Some(Resent::new(frame));
    }

    /// Asks for every parameter; [`HostEvent::ParamListComplete`] tells when all have arrived.
    /// Values that do not arrive are asked for one by one, up to `max_retries` times.
    pub fn request_all(&mut self) -> Result<(), HostError> {
        self.check_compatible()?;
        let frame = self.encode(&Message::ParamListRequest);
        self.queued.push(frame);
        self.list = Some(ListRequest { received: vec![false; PARAMS.len()], last_activity_ms: None, retries: 0 });
        Ok(())
    }

    /// Queues a set of parameter `name` to `value` and returns its request id. Refuses, without
    /// sending anything, an unknown name, a read-only parameter and a value outside the range. A
    /// set still waiting for its ack on the same parameter is dropped: only the latest is sent.
    pub fn set(&mut self, name: &str, value: f32) -> Result<u16, HostError> {
        self.check_compatible()?;
        let index = param_index(name).ok_or(HostError::UnknownParam)?;
        let spec = &PARAMS[index as usize];
        if spec.read_only {
            return Err(HostError::ReadOnly);
        }
        spec.check(value).map_err(HostError::Invalid)?;
        self.drop_requests(|r| matches!(r, HostRequest::Set { index: i, .. } if i == index), DropReason::Superseded);
        let request_id = self.request_id();
        let frame = self.encode(&Message::ParamSet { request_id, index, value });
        self.requests.push(Request {
            request_id,
            what: HostRequest::Set { index, value },
            outgoing: Resent::new(frame),
        });
        Ok(request_id)
    }

    /// Queues a command and returns its request id. An abort drops every command still waiting for
    /// its ack, so that a resent start-dive cannot follow it.
    pub fn command(&mut self, kind: CommandKind) -> Result<u16, HostError> {
        self.check_compatible()?;
        let stores = self.device.as_ref().is_some_and(|d| d.capabilities.contains(Capabilities::PARAM_STORAGE));
        if kind == CommandKind::SaveParams && !stores {
            return Err(HostError::NoParamStorage);
        }
        if kind == CommandKind::Abort {
            self.drop_requests(|r| matches!(r, HostRequest::Command(_)), DropReason::Aborted);
        }
        let request_id = self.request_id();
        let frame = self.encode(&Message::Command { request_id, kind });
        self.requests.push(Request { request_id, what: HostRequest::Command(kind), outgoing: Resent::new(frame) });
        Ok(request_id)
    }

    /// Returns the frames to write now, in order: the Hello, queued frames, new sets and commands,
    /// and those whose ack is overdue. Requests out of retries become timed-out events.
    pub fn poll(&mut self, now_ms: u32) -> Vec<Vec<u8>> {
        self.now_ms = now_ms;
        let mut out = Vec::new();
        if let Some(hello) = &mut self.hello {
            match hello.due(now_ms, &self.config) {
                Due::NotYet => {}
                Due::Send => {
                    if hello.send(now_ms, &mut out) {
                        self.stats.resends += 1;
                    }
                }
                Due::GiveUp => {
                    self.hello = None;
                    self.push_event(HostEvent::ConnectTimedOut);
                }
            }
        }
        out.append(&mut self.queued);
        let mut i = 0;
        while self.hello.is_none() && i < self.requests.len() {
            let request = &mut self.requests[i];
            match request.outgoing.due(now_ms, &self.config) {
                Due::NotYet => {}
                Due::Send => {
                    if request.outgoing.send(now_ms, &mut out) {
                        self.stats.resends += 1;
                    }
                }
                Due::GiveUp => {
                    let request = self.requests.remove(i);
                    let request_id = request.request_id;
                    self.push_event(match request.what {
                        HostRequest::Set { index, value } => HostEvent::SetTimedOut { request_id, index, value },
                        HostRequest::Command(kind) => HostEvent::CommandTimedOut { request_id, kind },
                    });
                    continue;
                }
            }
            i += 1;
        }
        self.poll_list(now_ms, &mut out);
        self.poll_keepalive(now_ms, &mut out);
        if !out.is_empty() {
            self.last_sent_ms = Some(now_ms);
        }
        out
    }

    /// Asks a connected device of our version for its firmware version when nothing else went
    /// to it for [`HostConfig::keepalive_ms`] (or a third of its `link_timeout_s`, if shorter):
    /// the cheapest frame it answers, so the link never looks silent to a glider that aborts on
    /// silence. Quiet only to a glider known not to watch (its `link_timeout_s`, asked for at its
    /// Hello, is 0) and not diving: a dive checks the timeout it started with.
    fn poll_keepalive(&mut self, now_ms: u32, out: &mut Vec<Vec<u8>>) {
        let connected = self.hello.is_none() && self.device.is_some() && self.check_compatible().is_ok();
        if self.config.keepalive_ms == 0 || !connected || !out.is_empty() {
            return;
        }
        let timeout_s = self.values[index::LINK_TIMEOUT_S as usize];
        let diving = self
            .telemetry
            .is_some_and(|t| !matches!(t.state, GliderState::Idle | GliderState::Aborted | GliderState::Homing));
        if timeout_s == Some(0.0) && !diving {
            return;
        }
        let third_ms = timeout_s.filter(|&s| s > 0.0).map_or(u32::MAX, |s| (s * 1000.0 / 3.0) as u32);
        let interval = self.config.keepalive_ms.min(third_ms.max(1));
        if self.last_sent_ms.is_none_or(|last| now_ms.wrapping_sub(last) >= interval) {
            let frame = self.encode(&Message::ParamGet(ParamRef::Index(index::FIRMWARE_VERSION)));
            out.push(frame);
        }
    }

    /// Asks again for what an overdue list lacks: the whole list if nothing came, else the
    /// missing values one by one (as MAVLink ground stations do).
    fn poll_list(&mut self, now_ms: u32, out: &mut Vec<Vec<u8>>) {
        let Some(list) = &mut self.list else { return };
        let Some(last) = list.last_activity_ms else {
            list.last_activity_ms = Some(now_ms);
            return;
        };
        if now_ms.wrapping_sub(last) < self.config.list_timeout_ms {
            return;
        }
        let missing: Vec<u16> = (0..list.received.len() as u16).filter(|&i| !list.received[i as usize]).collect();
        if list.retries >= self.config.max_retries {
            self.list = None;
            self.push_event(HostEvent::ParamListIncomplete { missing });
            return;
        }
        list.retries += 1;
        list.last_activity_ms = Some(now_ms);
        if missing.len() == list.received.len() {
            let frame = self.encode(&Message::ParamListRequest);
            out.push(frame);
        } else {
            for index in missing {
                let frame = self.encode(&Message::ParamGet(ParamRef::Index(index)));
                out.push(frame);
            }
        }
    }

    /// Feeds bytes read from the port; damaged frames are counted in [`Host::stats`] and dropped.
    pub fn receive(&mut self, bytes: &[u8]) {
        for frame in self.decoder.push(bytes) {
            match frame {
                Ok(frame) => {
                    self.stats.frames_received += 1;
                    self.handle(frame.message);
                }
                Err(_) => self.stats.frame_errors += 1,
            }
        }
    }

    /// Handles one message from the device. Messages only a host sends are ignored.
    pub fn handle(&mut self, message: Message) {
        match message {
            Message::Hello(hello) => {
                let compatible = hello.protocol_version == PROTOCOL_VERSION;
                self.hello = None;
                if !compatible {
                    // They would be dropped by the device as frames of another version.
                    self.drop_requests(|_| true, DropReason::IncompatibleDevice);
                    self.queued.clear();
                    self.list = None;
                }
                self.device = Some(hello.clone());
                if compatible && self.config.keepalive_ms > 0 {
                    // Whether the glider watches the link decides whether to keep it alive.
                    let get = self.encode(&Message::ParamGet(ParamRef::Index(index::LINK_TIMEOUT_S)));
                    self.queued.push(get);
                }
                self.push_event(if compatible {
                    HostEvent::Connected(hello)
                } else {
                    HostEvent::IncompatibleDevice(hello)
                });
            }
            Message::ParamValue(param) => self.handle_param_value(param),
            Message::ParamAck { request_id, index, value, result } => {
                let Some(position) = self.requests.iter().position(|r| {
                    r.request_id == request_id && matches!(r.what, HostRequest::Set { index: i, .. } if i == index)
                }) else {
                    return; // A duplicate (its set was resent) or a superseded set's ack.
                };
                self.requests.remove(position);
                if let Some(slot) = self.values.get_mut(index as usize) {
                    if !value.is_nan() {
                        *slot = Some(value);
                    }
                }
                if result == ParamResult::Accepted {
                    if let Some(unsaved) = self.unsaved.get_mut(index as usize) {
                        *unsaved = true;
                    }
                }
                self.push_event(if result == ParamResult::Accepted {
                    HostEvent::SetAcknowledged { request_id, index, value }
                } else {
                    HostEvent::SetRefused { request_id, index, result }
                });
            }
            Message::CommandAck { request_id, kind, result } => {
                let Some(position) = self
                    .requests
                    .iter()
                    .position(|r| r.request_id == request_id && matches!(r.what, HostRequest::Command(k) if k == kind))
                else {
                    return;
                };
                self.requests.remove(position);
                // The device answers in order: every set acknowledged before this ack was saved.
                if kind == CommandKind::SaveParams && result == CommandResult::Accepted {
                    self.unsaved.fill(false);
                }
                self.push_event(HostEvent::CommandAcknowledged { request_id, kind, result });
            }
            Message::Telemetry(telemetry) => {
                self.telemetry = Some(telemetry);
                self.push_event(HostEvent::Telemetry(telemetry));
            }
            Message::ParamListRequest | Message::ParamGet(_) | Message::ParamSet { .. } | Message::Command { .. } => {}
        }
    }

    fn handle_param_value(&mut self, param: ParamValue) {
        let index = param.index as usize;
        let known = PARAMS.get(index).is_some_and(|spec| spec.name == param.name);
        if !known || param.count as usize != PARAMS.len() {
            let ParamValue { index, name, count, .. } = param;
            self.push_event(HostEvent::TableMismatch { index, name, count });
            return;
        }
        self.values[index] = Some(param.value);
        self.push_event(HostEvent::ParamValue { index: param.index, value: param.value });
        if let Some(list) = &mut self.list {
            // Only a value the list lacked is progress: a keep-alive's answer must not hold
            // back the list's retries.
            if !list.received[index] {
                list.last_activity_ms = Some(self.now_ms);
            }
            list.received[index] = true;
            if list.received.iter().all(|&r| r) {
                self.list = None;
                self.push_event(HostEvent::ParamListComplete);
            }
        }
    }

    /// The next event, oldest first.
    pub fn next_event(&mut self) -> Option<HostEvent> {
        self.events.pop_front()
    }

    /// The device's value of parameter `name`, once it has been reported.
    pub fn value(&self, name: &str) -> Option<f32> {
        param_index(name).and_then(|i| self.values[i as usize])
    }

    /// Every parameter with the device's value, where known.
    pub fn values(&self) -> impl Iterator<Item = (&'static ParamSpec, Option<f32>)> + '_ {
        PARAMS.iter().zip(self.values.iter().copied())
    }

    /// The parameters set in this session since the last accepted save (or since
    /// [`Host::connect`]): what a power cycle would lose.
    pub fn unsaved(&self) -> impl Iterator<Item = &'static ParamSpec> + '_ {
        PARAMS.iter().zip(&self.unsaved).filter(|(_, &u)| u).map(|(spec, _)| spec)
    }

    /// The latest telemetry sample.
    pub fn telemetry(&self) -> Option<&Telemetry> {
        self.telemetry.as_ref()
    }

    /// The device's Hello, once it has answered [`Host::connect`].
    pub fn device(&self) -> Option<&Hello> {
        self.device.as_ref()
    }

    /// The sets and commands waiting for their ack, oldest first, with their request ids.
    pub fn waiting(&self) -> impl Iterator<Item = (u16, HostRequest)> + '_ {
        self.requests.iter().map(|r| (r.request_id, r.what))
    }

    /// The port closed: every set and command still waiting is dropped
    /// ([`DropReason::Disconnected`]), with the frames not yet written and the list in progress.
    /// What the device told (its Hello, the values) stays until a [`Host::connect`].
    pub fn disconnect(&mut self) {
        self.drop_requests(|_| true, DropReason::Disconnected);
        self.queued.clear();
        self.list = None;
        self.hello = None;
    }

    /// How many sets, commands and Hellos wait for their answer.
    pub fn pending(&self) -> usize {
        self.requests.len() + usize::from(self.hello.is_some())
    }

    /// Link counters.
    pub fn stats(&self) -> HostStats {
        self.stats
    }

    fn check_compatible(&self) -> Result<(), HostError> {
        match &self.device {
            Some(hello) if hello.protocol_version != PROTOCOL_VERSION => {
                Err(HostError::IncompatibleDevice { protocol_version: hello.protocol_version })
            }
            _ => Ok(()),
        }
    }

    fn request_id(&mut self) -> u16 {
        let id = self.next_request_id;
        self.next_request_id = self.next_request_id.wrapping_add(1);
        id
    }

    fn encode(&mut self, message: &Message) -> Vec<u8> {
        let seq = self.next_seq;
        self.next_seq = self.next_seq.wrapping_add(1);
        // The host's own strings (parameter names from the table, its version) fit their fields.
        encode_frame(seq, message).expect("host messages fit their fields")
    }

    /// Drops the waiting requests `which` picks, each reported as [`HostEvent::RequestDropped`].
    fn drop_requests(&mut self, which: impl Fn(HostRequest) -> bool, reason: DropReason) {
        let mut kept = Vec::with_capacity(self.requests.len());
        for r in core::mem::take(&mut self.requests) {
            if which(r.what) {
                self.push_event(HostEvent::RequestDropped { request_id: r.request_id, request: r.what, reason });
            } else {
                kept.push(r);
            }
        }
        self.requests = kept;
    }

    fn push_event(&mut self, event: HostEvent) {
        if self.events.len() == MAX_EVENTS {
            self.events.pop_front();
        }
        self.events.push_back(event);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::index;

    fn drops(host: &mut Host) -> Vec<(u16, DropReason)> {
        let mut out = Vec::new();
        while let Some(event) = host.next_event() {
            if let HostEvent::RequestDropped { request_id, reason, .. } = event {
                out.push((request_id, reason));
            }
        }
        out
    }

    #[test]
    fn every_request_the_host_gives_up_on_is_reported_once() {
        let mut host = Host::new(HostConfig::default());
        let name = PARAMS[index::DIVE_CYCLES as usize].name;
        let first = host.set(name, 2.0).unwrap();
        let second = host.set(name, 3.0).unwrap();
        assert_eq!(drops(&mut host), [(first, DropReason::Superseded)]);
        let dive = host.command(CommandKind::StartDive).unwrap();
        let abort = host.command(CommandKind::Abort).unwrap();
        assert_eq!(drops(&mut host), [(dive, DropReason::Aborted)]);
        let waiting: Vec<u16> = host.waiting().map(|(id, _)| id).collect();
        assert_eq!(waiting, [second, abort]);
        host.disconnect();
        assert_eq!(drops(&mut host), [(second, DropReason::Disconnected), (abort, DropReason::Disconnected)]);
        assert_eq!(host.waiting().count(), 0);
        assert!(drops(&mut host).is_empty(), "reported twice");
    }
}
