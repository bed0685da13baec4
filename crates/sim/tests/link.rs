//! A protocol host talking to the simulated glider in-process: parameters, sets, refusals, a
//! dive flown by the physics, an abort, and a link that corrupts a tenth of its frames.

use glidewright_dynamics::SEAWATER_DENSITY;
use glidewright_protocol::{
    encode_frame, CommandKind, CommandResult, Decoder, GliderState, Host, HostConfig, HostError, HostEvent, Message,
    ParamError, ParamResult, Telemetry, PARAMS,
};
use glidewright_sim::{SimGlider, SimLink, ATMOSPHERE_PA};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// One direction of the wire: passes frames, corrupting `corrupt` of them (1 to 3 bytes each).
struct Wire {
    rng: ChaCha8Rng,
    corrupt: f64,
    frames: u32,
    corrupted: u32,
}

impl Wire {
    fn new(seed: u64, corrupt: f64) -> Wire {
        Wire { rng: ChaCha8Rng::seed_from_u64(seed), corrupt, frames: 0, corrupted: 0 }
    }

    fn carry(&mut self, frame: &[u8]) -> Vec<u8> {
        let mut frame = frame.to_vec();
        self.frames += 1;
        if self.rng.random_bool(self.corrupt) {
            self.corrupted += 1;
            for _ in 0..self.rng.random_range(1..=3) {
                let position = self.rng.random_range(0..frame.len());
                frame[position] ^= self.rng.random_range(1..=255u8);
            }
        }
        frame
    }
}

/// A host and the simulated glider on a wire each way, 10 ms a step.
struct Bench {
    host: Host,
    link: SimLink,
    to_glider: Wire,
    to_host: Wire,
    now_ms: u32,
    events: Vec<HostEvent>,
}

impl Bench {
    fn new() -> Bench {
        Bench::with_corruption(0.0, 0)
    }

    fn with_corruption(corrupt: f64, seed: u64) -> Bench {
        let mut bench = Bench {
            host: Host::new(HostConfig::default()),
            link: SimLink::new(SimGlider::paper_glider()),
            to_glider: Wire::new(seed, corrupt),
            to_host: Wire::new(seed + 1, corrupt),
            now_ms: 0,
            events: Vec::new(),
        };
        bench.host.connect();
        bench
    }

    fn step(&mut self) {
        for frame in self.host.poll(self.now_ms) {
            let frame = self.to_glider.carry(&frame);
            self.link.feed(&frame);
        }
        let bytes = self.link.poll(self.now_ms);
        for frame in bytes.split_inclusive(|&b| b == 0) {
            let frame = self.to_host.carry(frame);
            self.host.receive(&frame);
        }
        while let Some(event) = self.host.next_event() {
            self.events.push(event);
        }
        self.now_ms += 10;
    }

    fn run_for(&mut self, ms: u32) {
        for _ in 0..ms / 10 {
            self.step();
        }
    }

    /// Steps until nothing waits for an answer (at most `max_ms`).
    fn settle(&mut self, max_ms: u32) {
        let deadline = self.now_ms + max_ms;
        while self.host.pending() > 0 && self.now_ms < deadline {
            self.step();
        }
        assert_eq!(self.host.pending(), 0, "every request answered within {max_ms} ms");
    }

    /// Steps until `done` holds for an event (at most `max_ms`), returning that event.
    fn wait_for(&mut self, max_ms: u32, done: impl Fn(&HostEvent) -> bool) -> HostEvent {
        let deadline = self.now_ms + max_ms;
        let mut seen = self.events.len();
        while self.now_ms < deadline {
            self.step();
            if let Some(event) = self.events[seen..].iter().find(|e| done(e)) {
                return event.clone();
            }
            seen = self.events.len();
        }
        panic!("no such event within {max_ms} ms");
    }

    fn telemetry(&self) -> Vec<Telemetry> {
        self.events
            .iter()
            .filter_map(|e| match e {
                HostEvent::Telemetry(t) => Some(*t),
                _ => None,
            })
            .collect()
    }

    fn command(&mut self, kind: CommandKind) -> CommandResult {
        let id = self.host.command(kind).unwrap();
        match self
            .wait_for(5_000, |e| matches!(e, HostEvent::CommandAcknowledged { request_id, .. } if *request_id == id))
        {
            HostEvent::CommandAcknowledged { result, .. } => result,
            _ => unreachable!(),
        }
    }
}

#[test]
fn the_simulator_says_hello_as_a_simulated_glider() {
    let mut bench = Bench::new();
    let HostEvent::Connected(hello) = bench.wait_for(1_000, |e| matches!(e, HostEvent::Connected(_))) else {
        unreachable!()
    };
    assert!(hello.capabilities.contains(glidewright_protocol::Capabilities::SIMULATED));
    assert!(hello.capabilities.contains(glidewright_protocol::Capabilities::GLIDER));
    assert_eq!(hello.firmware_version, glidewright_sim::FIRMWARE_VERSION);
}

#[test]
fn get_all_returns_every_parameter() {
    let mut bench = Bench::new();
    bench.host.request_all().unwrap();
    bench.wait_for(3_000, |e| *e == HostEvent::ParamListComplete);
    for (spec, value) in bench.host.values() {
        let expected = if spec.name == "firmware_version" { 100.0 } else { spec.default };
        assert_eq!(value, Some(expected), "{}", spec.name);
    }
    // Every index arrived (link_timeout_s twice: the host also asks for it at the Hello).
    let listed: std::collections::BTreeSet<u16> = bench
        .events
        .iter()
        .filter_map(|e| match e {
            HostEvent::ParamValue { index, .. } => Some(*index),
            _ => None,
        })
        .collect();
    assert_eq!(listed.len(), PARAMS.len());
}

#[test]
fn a_set_is_acknowledged_and_held() {
    let mut bench = Bench::new();
    let id = bench.host.set("shifter_mm", 90.0).unwrap();
    let ack = bench.wait_for(2_000, |e| matches!(e, HostEvent::SetAcknowledged { .. }));
    assert_eq!(ack, HostEvent::SetAcknowledged { request_id: id, index: 1, value: 90.0 });
    // The shifter drives there at 10 mm/s and stays; the value is held on the device.
    bench.run_for(5_000);
    let last = *bench.telemetry().last().unwrap();
    assert!((last.shifter_mm - 90.0).abs() < 0.1, "{last:?}");
    assert_eq!(bench.link.device().value("shifter_mm"), Some(90.0));
    bench.host.request_all().unwrap();
    bench.wait_for(3_000, |e| *e == HostEvent::ParamListComplete);
    assert_eq!(bench.host.value("shifter_mm"), Some(90.0));
}

#[test]
fn out_of_range_values_are_refused_on_both_ends() {
    let mut bench = Bench::new();
    assert_eq!(
        bench.host.set("shifter_mm", 500.0),
        Err(HostError::Invalid(ParamError::OutOfRange { min: 0.0, max: 160.0 }))
    );
    assert_eq!(bench.host.set("no_such_param", 1.0), Err(HostError::UnknownParam));
    bench.run_for(500);
    // A faulty host that sends it anyway is refused by the simulated glider.
    let rogue = Message::ParamSet { request_id: 77, index: 1, value: 500.0 };
    bench.link.feed(&encode_frame(0, &rogue).unwrap());
    let answer = bench.link.poll(bench.now_ms);
    let acks: Vec<_> = Decoder::new()
        .push(&answer)
        .into_iter()
        .filter_map(|frame| match frame.unwrap().message {
            Message::ParamAck { request_id: 77, value, result, .. } => Some((value, result)),
            _ => None,
        })
        .collect();
    assert_eq!(acks, [(80.0, ParamResult::OutOfRange)]);
    assert_eq!(bench.link.device().value("shifter_mm"), Some(80.0));
    bench.run_for(3_000);
    let last = *bench.telemetry().last().unwrap();
    assert!((last.shifter_mm - 80.0).abs() < 1e-3, "the shifter never moved: {last:?}");
}

#[test]
fn a_dive_to_5_m_goes_down_and_comes_back() {
    let mut bench = Bench::new();
    bench.host.set("dive_depth_m", 5.0).unwrap();
    bench.host.set("surface_wait_s", 5.0).unwrap();
    bench.settle(2_000);
    assert_eq!(bench.command(CommandKind::StartDive), CommandResult::Accepted);
    assert_eq!(bench.command(CommandKind::StartDive), CommandResult::Rejected, "one dive at a time");
    bench.run_for(200_000);

    let telemetry = bench.telemetry();
    // 5 Hz of telemetry over the dive.
    assert!(telemetry.len() > 900, "{}", telemetry.len());
    let deepest = telemetry.iter().map(|t| t.depth_m).fold(0.0, f32::max);
    assert!((5.0..6.5).contains(&deepest), "turned at 5 m: {deepest}");
    let turn = telemetry.iter().position(|t| t.depth_m == deepest).unwrap();
    let before = &telemetry[..turn];
    let after = &telemetry[turn..];
    // Down, then up: depth grows to the turn and falls after it (each second, allowing for the
    // pitch-up at the turn).
    assert!(before.windows(5).filter(|w| w[4].depth_m < w[0].depth_m).count() < 5);
    assert!(after.windows(5).filter(|w| w[4].depth_m > w[0].depth_m).count() < 5);
    assert!(after.last().unwrap().depth_m.abs() < 0.01, "back at the surface");

    let mut states = vec![telemetry[0].state];
    for t in &telemetry {
        if states.last() != Some(&t.state) {
            states.push(t.state);
        }
    }
    use GliderState::*;
    assert_eq!(states[states.len() - 5..], [Descending, Pumping, Ascending, Surfaced, Idle]);
    // Nose down with the descent settings, nose up with the ascent's.
    let pitch_of = |state| {
        let of: Vec<f32> = telemetry.iter().filter(|t| t.state == state).map(|t| t.pitch_deg).collect();
        of[of.len() / 2]
    };
    assert!(pitch_of(Descending) < -5.0 && pitch_of(Ascending) > 5.0);
    let mid_descent = telemetry.iter().find(|t| t.state == Descending && t.depth_m > 3.0).unwrap();
    assert!((mid_descent.pump_ml + 60.0).abs() < 0.5 && (mid_descent.shifter_mm - 110.0).abs() < 0.5);
}

#[test]
fn depth_comes_from_the_pressure_sensor_and_pitch_from_the_imu() {
    let mut bench = Bench::new();
    bench.host.set("dive_depth_m", 3.0).unwrap();
    bench.settle(2_000);
    assert_eq!(bench.command(CommandKind::StartDive), CommandResult::Accepted);
    assert_eq!(bench.command(CommandKind::ZeroDepth), CommandResult::Rejected, "not during a dive");
    bench.run_for(30_000);
    let glider = bench.link.glider();
    let reading = (glider.pressure_pa() - ATMOSPHERE_PA) / (SEAWATER_DENSITY * 9.81);
    assert!((glider.depth_m() - reading).abs() < 1e-9 && glider.depth_m() > 0.5);
    assert!((glider.depth_m() - glider.true_depth_m()).abs() < 1e-9);
    let last = *bench.telemetry().last().unwrap();
    assert!((f64::from(last.pitch_deg) - glider.body().pitch.to_degrees()).abs() < 0.5, "pitch from the IMU");
}

#[test]
fn zero_depth_takes_the_present_pressure_as_the_surface() {
    let mut bench = Bench::new();
    // Idle with the engine taking water in: the glider sinks slowly.
    bench.host.set("pump_ml", -30.0).unwrap();
    while bench.link.glider().true_depth_m() < 1.0 {
        bench.run_for(100);
        assert!(bench.now_ms < 120_000, "the glider sinks");
    }
    assert_eq!(bench.command(CommandKind::ZeroDepth), CommandResult::Accepted);
    let offset = bench.link.glider().true_depth_m() - bench.link.glider().depth_m();
    assert!(offset > 0.9, "{offset}");
    bench.run_for(5_000);
    let glider = bench.link.glider();
    assert!((glider.depth_m() - (glider.true_depth_m() - offset)).abs() < 1e-9);
    let last = *bench.telemetry().last().unwrap();
    assert!((f64::from(last.depth_m) - glider.depth_m()).abs() < 0.01, "{last:?}");
}

#[test]
fn an_abort_floats_the_glider_up() {
    let mut bench = Bench::new();
    bench.host.set("dive_depth_m", 20.0).unwrap();
    bench.settle(2_000);
    assert_eq!(bench.command(CommandKind::StartDive), CommandResult::Accepted);
    while bench.link.glider().depth_m() < 2.0 {
        bench.run_for(100);
        assert!(bench.now_ms < 120_000, "the glider sinks");
    }
    assert_eq!(bench.command(CommandKind::Abort), CommandResult::Accepted);
    let aborted_at = bench.telemetry().len();
    bench.run_for(120_000);
    let after: Vec<Telemetry> = bench.telemetry()[aborted_at..].to_vec();
    assert!(after.iter().all(|t| t.state == GliderState::Aborted));
    let deepest = after.iter().map(|t| t.depth_m).fold(0.0, f32::max);
    assert!(deepest < 4.5, "turned back soon after the abort: {deepest}");
    let last = after.last().unwrap();
    assert!(last.depth_m.abs() < 0.01 && (last.pump_ml - 150.0).abs() < 0.5, "{last:?}");
    assert!((last.shifter_mm - 50.0).abs() < 0.5, "shifter at the ascent position");
    // Back at the surface a new dive may start.
    assert_eq!(bench.command(CommandKind::StartDive), CommandResult::Accepted);
}

#[test]
fn a_low_battery_or_an_overlong_cycle_aborts() {
    let mut bench = Bench::new();
    bench.host.set("dive_depth_m", 50.0).unwrap();
    bench.host.set("dive_timeout_s", 20.0).unwrap();
    bench.settle(2_000);
    bench.command(CommandKind::StartDive);
    bench.run_for(25_000);
    assert_eq!(bench.link.glider().state(), GliderState::Aborted, "timed out");

    let mut bench = Bench::new();
    bench.command(CommandKind::StartDive);
    bench.run_for(5_000);
    assert_eq!(bench.link.glider().state(), GliderState::Descending);
    bench.link.glider_mut().set_battery_v(6.5);
    bench.run_for(100);
    assert_eq!(bench.link.glider().state(), GliderState::Aborted, "battery under battery_min_v");
}

#[test]
fn homing_drives_the_shifter_to_its_end_stop() {
    let mut bench = Bench::new();
    assert_eq!(bench.command(CommandKind::HomeShifter), CommandResult::Accepted);
    bench.run_for(500);
    assert_eq!(bench.telemetry().last().unwrap().state, GliderState::Homing);
    bench.run_for(25_000);
    let last = *bench.telemetry().last().unwrap();
    assert_eq!(last.state, GliderState::Idle);
    assert!((last.shifter_mm - 80.0).abs() < 0.5, "back at the setpoint: {last:?}");
    assert!(bench.telemetry().iter().any(|t| t.shifter_mm < 1.0), "reached the end stop");
}

#[test]
fn every_write_is_acknowledged_with_a_tenth_of_frames_corrupted() {
    for seed in 0..4 {
        let mut bench = Bench::with_corruption(0.10, 10 * seed);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let writable: Vec<_> = PARAMS.iter().filter(|spec| !spec.read_only).collect();
        let mut sent = Vec::new();
        for _ in 0..40 {
            let spec = writable[rng.random_range(0..writable.len())];
            let value = rng.random_range(spec.min..=spec.max);
            let value = if spec.integer { value.round() } else { value };
            let id = bench.host.set(spec.name, value).unwrap();
            bench.settle(10_000);
            sent.push((id, spec.name, value));
        }
        for &(id, name, value) in &sent {
            let acked = bench.events.iter().any(|e| {
                matches!(e, HostEvent::SetAcknowledged { request_id, value: v, .. } if *request_id == id && *v == value)
            });
            assert!(acked, "seed {seed}: {name} = {value} acknowledged");
        }
        // Device and host cache hold the latest value of each parameter set.
        for &(_, name, _) in &sent {
            let latest = sent.iter().rev().find(|(_, n, _)| *n == name).unwrap().2;
            assert_eq!(bench.link.device().value(name), Some(latest), "{name}");
            assert_eq!(bench.host.value(name), Some(latest), "{name}");
        }
        // Commands too.
        assert_eq!(bench.command(CommandKind::Abort), CommandResult::Accepted);
        assert!(!bench
            .events
            .iter()
            .any(|e| matches!(e, HostEvent::SetTimedOut { .. } | HostEvent::SetRefused { .. })));
        let (down, up) = (&bench.to_glider, &bench.to_host);
        assert!(down.corrupted * 100 / down.frames >= 5 && up.corrupted * 100 / up.frames >= 5);
        assert!(bench.link.device().stats().frame_errors > 0 && bench.host.stats().frame_errors > 0);
        assert!(bench.host.stats().resends > 0, "seed {seed}: the corruption cost resends");
    }
}

#[test]
fn a_save_survives_a_power_cycle_and_a_set_after_it_does_not() {
    let mut bench = Bench::new();
    assert!(bench.link.power_cycle().is_none(), "nothing saved yet: the defaults");
    bench.host.connect();
    bench.host.set("dive_depth_m", 4.0).unwrap();
    bench.host.set("shifter_mm", 100.0).unwrap();
    bench.settle(2_000);
    assert_eq!(bench.command(CommandKind::SaveParams), CommandResult::Accepted);
    bench.host.set("surface_wait_s", 30.0).unwrap();
    bench.settle(2_000);
    assert_eq!(bench.host.unsaved().map(|p| p.name).collect::<Vec<_>>(), ["surface_wait_s"]);

    let load = bench.link.power_cycle().expect("a save was accepted").unwrap();
    assert!(load.refused.is_empty());
    assert_eq!(bench.link.device().value("dive_depth_m"), Some(4.0));
    assert_eq!(bench.link.device().value("surface_wait_s"), Some(10.0), "set after the save: lost");
    // The shifter drives to the stored setpoint after the boot.
    bench.host.connect();
    bench.run_for(5_000);
    let last = *bench.telemetry().last().unwrap();
    assert!((last.shifter_mm - 100.0).abs() < 0.1, "{last:?}");

    // The store is not written while a dive runs.
    assert_eq!(bench.command(CommandKind::StartDive), CommandResult::Accepted);
    assert_eq!(bench.command(CommandKind::SaveParams), CommandResult::Rejected);
}
