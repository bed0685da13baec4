//! Host and device through a channel that damages and loses frames, with time going by.

mod common;

use common::BenchGlider;
use glidewright_protocol::{
    encode_frame, param, param_index, Capabilities, CommandKind, CommandResult, Device, Host, HostConfig, HostError,
    HostEvent, Message, ParamError, ParamRef, ParamResult, SavedParamsError, CRC, PARAMS,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeSet;

/// Corrupts 10 % of frames (one to three random bytes changed) and drops 5 %.
struct LossyChannel {
    rng: ChaCha8Rng,
    frames: u32,
    corrupted: u32,
    dropped: u32,
}

impl LossyChannel {
    fn new(seed: u64) -> LossyChannel {
        LossyChannel { rng: ChaCha8Rng::seed_from_u64(seed), frames: 0, corrupted: 0, dropped: 0 }
    }

    fn carry(&mut self, mut frame: Vec<u8>) -> Option<Vec<u8>> {
        self.frames += 1;
        if self.rng.random_bool(0.05) {
            self.dropped += 1;
            return None;
        }
        if self.rng.random_bool(0.10) {
            self.corrupted += 1;
            for _ in 0..self.rng.random_range(1..=3) {
                let position = self.rng.random_range(0..frame.len());
                frame[position] ^= self.rng.random_range(1..=255u8);
            }
        }
        Some(frame)
    }
}

/// Host, device and bench glider joined by a lossy channel each way; 10 ms a step.
struct Link {
    host: Host,
    device: Device,
    glider: BenchGlider,
    to_device: LossyChannel,
    to_host: LossyChannel,
    now_ms: u32,
    events: Vec<HostEvent>,
}

impl Link {
    fn new(seed: u64) -> Link {
        // Ten retries: at 15 % loss each way a round trip fails 28 % of the time, and 0.28^11 is
        // below one in a million, so no set of the test may run out of tries by bad luck.
        let config = HostConfig { max_retries: 10, ..HostConfig::default() };
        Link {
            host: Host::new(config),
            device: Device::new("1.0.0-sim", Capabilities::GLIDER | Capabilities::SIMULATED),
            glider: BenchGlider::default(),
            to_device: LossyChannel::new(seed),
            to_host: LossyChannel::new(seed + 1),
            now_ms: 0,
            events: Vec::new(),
        }
    }

    fn step(&mut self) {
        self.now_ms += 10;
        self.glider.time_ms = self.now_ms;
        for frame in self.host.poll(self.now_ms) {
            if let Some(frame) = self.to_device.carry(frame) {
                self.device.receive(&frame, &mut self.glider);
            }
        }
        for frame in self.device.poll(self.now_ms, &self.glider) {
            if let Some(frame) = self.to_host.carry(frame) {
                self.host.receive(&frame);
            }
        }
        while let Some(event) = self.host.next_event() {
            self.events.push(event);
        }
    }

    fn run_until_settled(&mut self, max_ms: u32) {
        let deadline = self.now_ms + max_ms;
        while self.host.pending() > 0 && self.now_ms < deadline {
            self.step();
        }
        assert_eq!(self.host.pending(), 0, "every request answered within {max_ms} ms");
    }
}

#[test]
fn every_set_is_acknowledged_through_a_lossy_channel() {
    for seed in 0..10 {
        sets_through_a_lossy_channel(seed);
    }
}

fn sets_through_a_lossy_channel(seed: u64) {
    let mut link = Link::new(2 * seed);
    let mut rng = ChaCha8Rng::seed_from_u64(1000 + seed);
    link.host.connect();
    link.host.request_all().unwrap();

    let writable: Vec<_> = PARAMS.iter().filter(|spec| !spec.read_only).collect();
    let mut acknowledged = 0;
    let mut refused_locally = 0;
    for batch in 0..60 {
        // Five sets on different parameters in flight at once; a third of the attempts are out of
        // range and a few are NaN, which the host must refuse without sending anything.
        let mut sent: Vec<(u16, &str, f32)> = Vec::new();
        let start = rng.random_range(0..writable.len());
        for k in 0..5 {
            let spec = writable[(start + k) % writable.len()];
            let value = match rng.random_range(0..12) {
                0..=1 => spec.max + rng.random_range(0.01..100.0),
                2..=3 => spec.min - rng.random_range(0.01..100.0),
                4 => f32::NAN,
                _ => {
                    let v = rng.random_range(spec.min..=spec.max);
                    if spec.integer {
                        v.round()
                    } else {
                        v
                    }
                }
            };
            match link.host.set(spec.name, value) {
                Ok(request_id) => {
                    assert!(spec.check(value).is_ok());
                    sent.push((request_id, spec.name, value));
                }
                Err(HostError::Invalid(error)) => {
                    assert!(spec.check(value).is_err());
                    assert!(matches!(error, ParamError::OutOfRange { .. } | ParamError::NotANumber));
                    refused_locally += 1;
                }
                Err(other) => panic!("unexpected refusal {other:?}"),
            }
        }
        assert_eq!(link.host.set("no_such_param", 1.0), Err(HostError::UnknownParam));
        assert_eq!(link.host.set("firmware_version", 2.0), Err(HostError::ReadOnly));
        link.run_until_settled(60_000);

        for (request_id, name, value) in sent {
            let acked = link.events.iter().any(|event| {
                matches!(event, HostEvent::SetAcknowledged { request_id: id, value: v, .. }
                    if *id == request_id && *v == value)
            });
            assert!(acked, "batch {batch}: set {request_id} of {name} = {value} acknowledged");
            assert_eq!(link.device.value(name), Some(value), "{name} on the device");
            assert_eq!(link.host.value(name), Some(value), "{name} in the host's cache");
            acknowledged += 1;
        }
    }
    // Let the list finish (its missing values are asked for one by one).
    for _ in 0..500 {
        link.step();
    }

    assert!(!link.events.iter().any(|event| matches!(
        event,
        HostEvent::SetTimedOut { .. } | HostEvent::SetRefused { .. } | HostEvent::ParamListIncomplete { .. }
    )));
    assert!(link.events.contains(&HostEvent::ParamListComplete));
    assert!(link.events.iter().any(|event| matches!(event, HostEvent::Connected(_))));
    assert!(link.events.iter().any(|event| matches!(event, HostEvent::Telemetry(_))));
    // The host's cache agrees with the device on every parameter.
    for (spec, value) in link.host.values() {
        assert_eq!(value, link.device.value(spec.name), "{}", spec.name);
    }

    // Out-of-range values never reached the device, and the channel really was bad.
    let device = link.device.stats();
    assert!(refused_locally >= 60, "{refused_locally}");
    assert_eq!(device.invalid_values_received, 0);
    assert_eq!(device.sets_refused, 0);
    assert!(device.frame_errors > 0 && link.host.stats().frame_errors > 0);
    assert!(link.host.stats().resends > 0);
    let (down, up) = (&link.to_device, &link.to_host);
    // About 10 % corrupted each way (a binomial draw over a few hundred frames), some dropped.
    assert!(down.corrupted * 100 / down.frames >= 5 && up.corrupted * 100 / up.frames >= 5);
    assert!(down.dropped + up.dropped > 0);
    assert!(acknowledged >= 150, "{acknowledged}");
    eprintln!(
        "seed {seed}: {acknowledged} sets acked, {refused_locally} refused by the host; host->device {} frames ({} corrupted, {} dropped), device->host {} ({} corrupted, {} dropped), {} resends",
        down.frames, down.corrupted, down.dropped, up.frames, up.corrupted, up.dropped,
        link.host.stats().resends
    );
}

#[test]
fn commands_are_acknowledged_and_run_once_through_a_lossy_channel() {
    for seed in 0..20 {
        let mut link = Link::new(100 + seed);
        link.host.connect();
        link.host.command(CommandKind::HomeShifter).unwrap();
        link.host.command(CommandKind::ZeroDepth).unwrap();
        link.host.command(CommandKind::StartDive).unwrap();
        link.run_until_settled(30_000);
        let acks: BTreeSet<_> = link
            .events
            .iter()
            .filter_map(|event| match event {
                HostEvent::CommandAcknowledged { kind, result, .. } => Some((*kind as u8, *result as u8)),
                _ => None,
            })
            .collect();
        let accepted = CommandResult::Accepted as u8;
        assert_eq!(
            acks,
            BTreeSet::from([
                (CommandKind::StartDive as u8, accepted),
                (CommandKind::HomeShifter as u8, accepted),
                (CommandKind::ZeroDepth as u8, accepted),
            ])
        );
        // Resent commands whose first copy arrived were answered, not run again.
        assert_eq!((link.glider.homings, link.glider.zeroings, link.glider.dives_started), (1, 1, 1), "seed {seed}");
        let plan = link.glider.plan.unwrap();
        assert_eq!(plan.depth_m, param("dive_depth_m").unwrap().default);

        link.host.command(CommandKind::Abort).unwrap();
        link.run_until_settled(30_000);
        assert!(link.glider.aborts >= 1 && !link.glider.diving);
    }
}

#[test]
fn an_abort_cancels_commands_still_waiting() {
    let mut host = Host::new(HostConfig::default());
    host.command(CommandKind::StartDive).unwrap();
    assert_eq!(host.pending(), 1);
    host.command(CommandKind::Abort).unwrap();
    assert_eq!(host.pending(), 1, "the start-dive will not be resent after the abort");
}

#[test]
fn a_device_refuses_what_a_rogue_host_sends() {
    let mut device = Device::new("1.0.0", Capabilities::GLIDER);
    let mut glider = BenchGlider::default();
    let mut acks = Vec::new();
    let mut send = |device: &mut Device, glider: &mut BenchGlider, message: Message| {
        device.receive(&encode_frame(0, &message).unwrap(), glider);
        for frame in device.poll(0, &*glider) {
            for frame in glidewright_protocol::Decoder::new().push(&frame) {
                if let Message::ParamAck { result, value, .. } = frame.unwrap().message {
                    acks.push((result, value));
                }
            }
        }
    };
    let shifter = glidewright_protocol::index::SHIFTER_MM;
    for value in [161.0, -0.5, f32::NAN, f32::INFINITY] {
        send(&mut device, &mut glider, Message::ParamSet { request_id: 1, index: shifter, value });
    }
    let cycles = glidewright_protocol::index::DIVE_CYCLES;
    send(&mut device, &mut glider, Message::ParamSet { request_id: 2, index: cycles, value: 2.5 });
    let version = glidewright_protocol::index::FIRMWARE_VERSION;
    send(&mut device, &mut glider, Message::ParamSet { request_id: 3, index: version, value: 1.0 });
    send(&mut device, &mut glider, Message::ParamSet { request_id: 4, index: 999, value: 1.0 });

    let results: Vec<ParamResult> = acks.iter().map(|(result, _)| *result).collect();
    use ParamResult::*;
    assert_eq!(results, [OutOfRange, OutOfRange, OutOfRange, OutOfRange, OutOfRange, ReadOnly, UnknownParam]);
    // Refusals report the value the device kept.
    assert_eq!(acks[0].1, 80.0);
    assert_eq!(acks[5].1, 10000.0);
    assert!(acks[6].1.is_nan());
    assert_eq!(device.value("shifter_mm"), Some(80.0));
    assert_eq!(device.value("dive_cycles"), Some(1.0));
    assert_eq!(glider.shifter_mm, None, "nothing reached the hardware");
    let stats = device.stats();
    assert_eq!((stats.invalid_values_received, stats.sets_refused, stats.sets_accepted), (5, 7, 0));
}

#[test]
fn setpoints_reach_the_hardware_with_the_trim() {
    let mut device = Device::new("1.0.0", Capabilities::GLIDER);
    let mut glider = BenchGlider::default();
    let set = |device: &mut Device, glider: &mut BenchGlider, name: &str, value: f32| {
        let index = glidewright_protocol::param_index(name).unwrap();
        device.handle(Message::ParamSet { request_id: 0, index, value }, glider);
    };
    set(&mut device, &mut glider, "shifter_mm", 150.0);
    assert_eq!(glider.shifter_mm, Some(150.0));
    set(&mut device, &mut glider, "shifter_trim_mm", 15.0);
    assert_eq!(glider.shifter_mm, Some(160.0), "trimmed position stays within the travel");
    set(&mut device, &mut glider, "pump_ml", -40.0);
    set(&mut device, &mut glider, "roll_deg", 12.0);
    assert_eq!((glider.pump_ml, glider.roll_deg), (Some(-40.0), Some(12.0)));
    let plan = device.dive_plan();
    assert_eq!(plan.descent_shift_mm, 125.0);
    assert_eq!(plan.ascent_shift_mm, 65.0);
    assert_eq!(plan.roll_deg, 12.0);
    assert_eq!(plan.cycles, 1);
}

#[test]
fn telemetry_follows_telemetry_hz() {
    let mut device = Device::new("1.0.0", Capabilities::GLIDER);
    let mut glider = BenchGlider::default();
    let count = |device: &mut Device, glider: &BenchGlider, from: u32, to: u32| {
        (from..to).step_by(10).map(|t| device.poll(t, glider).len()).sum::<usize>()
    };
    assert_eq!(count(&mut device, &glider, 0, 10_000), 50, "5 Hz by default");
    let index = glidewright_protocol::index::TELEMETRY_HZ;
    device.handle(Message::ParamSet { request_id: 0, index, value: 0.0 }, &mut glider);
    device.poll(10_000, &glider); // the ack
    assert_eq!(count(&mut device, &glider, 10_000, 20_000), 0, "0 stops the stream");
    device.handle(Message::ParamSet { request_id: 1, index, value: 20.0 }, &mut glider);
    device.poll(20_000, &glider);
    assert_eq!(count(&mut device, &glider, 20_010, 30_010), 200);
}

#[test]
fn a_host_refuses_to_drive_a_device_of_another_version() {
    let other = glidewright_protocol::PROTOCOL_VERSION + 1;
    let mut host = Host::new(HostConfig::default());
    host.handle(Message::Hello(glidewright_protocol::Hello {
        protocol_version: other,
        firmware_version: "9.0.0".into(),
        capabilities: Capabilities::GLIDER,
    }));
    assert!(matches!(host.next_event(), Some(HostEvent::IncompatibleDevice(_))));
    assert!(host.request_all().is_err());
    assert_eq!(host.set("shifter_mm", 10.0), Err(HostError::IncompatibleDevice { protocol_version: other }));
    assert!(host.command(CommandKind::Abort).is_err());
}

#[test]
fn a_lost_set_times_out_after_its_retries() {
    let config = HostConfig { ack_timeout_ms: 100, max_retries: 2, list_timeout_ms: 1000, keepalive_ms: 0 };
    let mut host = Host::new(config);
    let id = host.set("dive_depth_m", 3.0).unwrap();
    let mut writes = 0;
    for t in (0..1000).step_by(10) {
        writes += host.poll(t).len();
    }
    assert_eq!(writes, 3, "sent once and resent twice");
    assert_eq!(host.next_event(), Some(HostEvent::SetTimedOut { request_id: id, index: 5, value: 3.0 }));
    assert_eq!(host.pending(), 0);
}

#[test]
fn sets_wait_for_the_hello_and_are_dropped_for_an_incompatible_device() {
    let mut host = Host::new(HostConfig::default());
    host.connect();
    host.set("roll_deg", 5.0).unwrap();
    let frames = host.poll(0);
    assert_eq!(frames.len(), 1, "only the Hello goes out before the device answers");
    assert_eq!(frames[0][0], 0x00, "after a 0x00 that flushes the device's decoder");
    assert!(host.poll(100).is_empty());
    assert_eq!(host.poll(300).len(), 1, "the Hello is resent");
    host.handle(Message::Hello(glidewright_protocol::Hello {
        protocol_version: 9,
        firmware_version: "9.0.0".into(),
        capabilities: Capabilities::GLIDER,
    }));
    assert!(host.poll(400).is_empty());
    assert_eq!(host.pending(), 0);
}

#[test]
fn a_silent_device_makes_connect_time_out() {
    let mut host =
        Host::new(HostConfig { ack_timeout_ms: 100, max_retries: 3, list_timeout_ms: 1000, keepalive_ms: 0 });
    host.connect();
    let sent: usize = (0..100).map(|t| host.poll(t * 10).len()).sum();
    assert_eq!(sent, 4);
    assert_eq!(host.next_event(), Some(HostEvent::ConnectTimedOut));
}

#[test]
fn a_save_keeps_what_was_set_before_it_and_the_host_says_what_is_unsaved() {
    let mut link = Link::new(7);
    link.host.connect();
    link.host.set("dive_depth_m", 4.0).unwrap();
    link.run_until_settled(10_000);
    let unsaved: Vec<&str> = link.host.unsaved().map(|p| p.name).collect();
    assert_eq!(unsaved, ["dive_depth_m"]);
    link.host.command(CommandKind::SaveParams).unwrap();
    link.run_until_settled(10_000);
    assert_eq!(link.host.unsaved().count(), 0, "saved");
    link.host.set("surface_wait_s", 30.0).unwrap();
    link.run_until_settled(10_000);
    assert_eq!(link.host.unsaved().map(|p| p.name).collect::<Vec<_>>(), ["surface_wait_s"]);

    // The boot after a power cycle: defaults, then the store.
    let image = link.glider.saved.clone().expect("the glider stored an image");
    let mut booted = Device::new("1.0.0-sim", Capabilities::GLIDER);
    let load = booted.load_saved(&image).unwrap();
    assert_eq!(load.loaded, PARAMS.iter().filter(|p| !p.read_only).count());
    assert!(load.refused.is_empty());
    assert_eq!(booted.value("dive_depth_m"), Some(4.0));
    assert_eq!(booted.value("surface_wait_s"), Some(param("surface_wait_s").unwrap().default), "set after the save");
    let mut glider = BenchGlider::default();
    booted.drive_setpoints(&mut glider);
    assert_eq!(
        glider.shifter_mm,
        Some(param("shifter_mm").unwrap().default + param("shifter_trim_mm").unwrap().default)
    );

    // No save during a dive.
    link.glider.diving = true;
    let id = link.host.command(CommandKind::SaveParams).unwrap();
    link.run_until_settled(10_000);
    assert!(link.events.iter().any(|e| matches!(e,
        HostEvent::CommandAcknowledged { request_id, result: CommandResult::Rejected, .. } if *request_id == id)));
    assert_eq!(link.host.unsaved().count(), 1, "a refused save saved nothing");
}

#[test]
fn a_host_saves_only_to_a_glider_with_a_parameter_store() {
    let mut host = Host::new(HostConfig::default());
    assert_eq!(host.command(CommandKind::SaveParams), Err(HostError::NoParamStorage), "before its hello");
    host.handle(Message::Hello(glidewright_protocol::Hello {
        protocol_version: glidewright_protocol::PROTOCOL_VERSION,
        firmware_version: "0.9.0".into(),
        capabilities: Capabilities::MASS_SHIFTER | Capabilities::IMU,
    }));
    assert_eq!(host.command(CommandKind::SaveParams), Err(HostError::NoParamStorage));
    assert!(host.command(CommandKind::HomeShifter).is_ok());
}

#[test]
fn a_saved_image_that_cannot_be_trusted_loads_nothing() {
    let mut device = Device::new("1.0.0", Capabilities::GLIDER);
    let mut glider = BenchGlider::default();
    let index = param_index("dive_depth_m").unwrap();
    device.handle(Message::ParamSet { request_id: 1, index, value: 7.5 }, &mut glider);
    let image = device.saved_image();
    let default = param("dive_depth_m").unwrap().default;
    let resealed = |mut body: Vec<u8>| {
        body.truncate(body.len() - 4);
        let crc = CRC.checksum(&body);
        body.extend_from_slice(&crc.to_le_bytes());
        body
    };
    let mut flipped = image.clone();
    flipped[20] ^= 0x10;
    let mut other_version = image.clone();
    other_version[4] += 1;
    let cases = [
        (Vec::new(), SavedParamsError::NotAnImage),
        (vec![0xff; 64], SavedParamsError::NotAnImage),
        (image[..image.len() - 1].to_vec(), SavedParamsError::Damaged),
        (flipped, SavedParamsError::Damaged),
        (
            resealed(other_version),
            SavedParamsError::OtherTable {
                protocol_version: glidewright_protocol::PROTOCOL_VERSION + 1,
                count: PARAMS.len(),
            },
        ),
    ];
    for (bytes, error) in cases {
        let mut fresh = Device::new("1.0.0", Capabilities::GLIDER);
        assert_eq!(fresh.load_saved(&bytes), Err(error));
        assert_eq!(fresh.value("dive_depth_m"), Some(default), "nothing loaded from {error}");
    }
    // A value today's range refuses keeps its default; the rest load.
    let mut out_of_range = image.clone();
    let at = 7 + 4 * index as usize;
    out_of_range[at..at + 4].copy_from_slice(&1.0e6f32.to_le_bytes());
    let mut fresh = Device::new("1.0.0", Capabilities::GLIDER);
    let load = fresh.load_saved(&resealed(out_of_range)).unwrap();
    assert_eq!(load.refused, [index]);
    assert_eq!(fresh.value("dive_depth_m"), Some(default));
    // The firmware's own version is never taken from the store.
    let mut newer = Device::new("2.3.4", Capabilities::GLIDER);
    newer.load_saved(&image).unwrap();
    assert_eq!(newer.value("firmware_version"), Some(20304.0));
}

#[test]
fn a_quiet_host_keeps_alive_a_link_the_glider_watches_once_a_second() {
    let connected = |config: HostConfig, link_timeout_s: f32| {
        let mut host = Host::new(config);
        host.handle(Message::Hello(glidewright_protocol::Hello {
            protocol_version: glidewright_protocol::PROTOCOL_VERSION,
            firmware_version: "1.0.0".into(),
            capabilities: Capabilities::GLIDER,
        }));
        let index = glidewright_protocol::index::LINK_TIMEOUT_S;
        let asked = host.poll(0);
        let asked: Vec<Message> =
            asked.iter().map(|f| glidewright_protocol::decode_frame(&f[..f.len() - 1]).unwrap().message).collect();
        assert_eq!(asked, [Message::ParamGet(ParamRef::Index(index))], "the Hello's answer asks whether it watches");
        let count = PARAMS.len() as u16;
        host.handle(Message::ParamValue(glidewright_protocol::ParamValue {
            index,
            count,
            value: link_timeout_s,
            name: "link_timeout_s".into(),
        }));
        host
    };
    let mut host = connected(HostConfig::default(), 3.0);
    let mut sent = Vec::new();
    for t in (10..7_000).step_by(10) {
        if t == 2_500 {
            host.set("shifter_mm", 90.0).unwrap();
        }
        for frame in host.poll(t) {
            let message = glidewright_protocol::decode_frame(&frame[..frame.len() - 1]).unwrap().message;
            sent.push((t, message));
        }
    }
    let keepalive = Message::ParamGet(ParamRef::Index(0));
    let times: Vec<u32> = sent.iter().filter(|(_, m)| *m == keepalive).map(|&(t, _)| t).collect();
    // A set resends every 300 ms until acked (never, here); each frame sent restarts the second.
    assert_eq!(&times[..2], [1000, 2000], "one a second while nothing else goes out");
    assert!(times[2] >= 2_500 + 6 * 300, "none while the set is being resent: {times:?}");

    let mut unwatched = connected(HostConfig::default(), 0.0);
    assert!((10..5_000).step_by(10).all(|t| unwatched.poll(t).is_empty()), "a glider that does not watch: quiet");
    // A short timeout: a keep-alive every third of it.
    let mut short = connected(HostConfig::default(), 0.6);
    let times: Vec<u32> = (10..1_000).step_by(10).filter(|&t| !short.poll(t).is_empty()).collect();
    assert_eq!(times, [200, 400, 600, 800], "every 200 ms for a 0.6 s timeout");
    // A dive running: kept alive whatever the timeout now says (the dive checks its own).
    let mut diving = connected(HostConfig::default(), 0.0);
    diving.handle(Message::Telemetry(glidewright_protocol::Telemetry {
        time_ms: 0,
        depth_m: 1.0,
        pitch_deg: -20.0,
        roll_deg: 0.0,
        heading_deg: 0.0,
        shifter_mm: 110.0,
        pump_ml: -60.0,
        battery_v: 7.8,
        state: glidewright_protocol::GliderState::Descending,
    }));
    assert!(!diving.poll(1_000).is_empty(), "kept alive during a dive");
    let mut off = Host::new(HostConfig { keepalive_ms: 0, ..HostConfig::default() });
    off.handle(Message::Hello(glidewright_protocol::Hello {
        protocol_version: glidewright_protocol::PROTOCOL_VERSION,
        firmware_version: "1.0.0".into(),
        capabilities: Capabilities::GLIDER,
    }));
    assert!((0..5_000).step_by(10).all(|t| off.poll(t).is_empty()), "0 turns it off");
    let mut unconnected = Host::new(HostConfig::default());
    assert!((0..5_000).step_by(10).all(|t| unconnected.poll(t).is_empty()), "nothing before a device said hello");
}
