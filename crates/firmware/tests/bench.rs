//! The whole firmware on the bench plant, driven by the protocol's host as the CLI and the panel
//! drive a glider: every parameter read, a set kept across a save and a reboot, a rogue set
//! refused, a dive through every state, and a silent host making the glider surface.

use std::cell::RefCell;

use glidewright_firmware::bench::{BenchAxis, BenchPin, BenchSensors, BenchServo, MemoryStore, NoDelay, Pipe, Plant};
use glidewright_firmware::{AbortReason, Firmware, Mode, StepDir, PAPER_GLIDER};
use glidewright_protocol::{
    encode_frame, param_index, CommandKind, GliderState, Host, HostConfig, HostEvent, Message, ParamResult, PARAMS,
};

type BenchMotor<'a> = StepDir<BenchPin<'a>, BenchPin<'a>, BenchPin<'a>, NoDelay>;
type BenchFirmware<'a> =
    Firmware<Pipe, BenchMotor<'a>, BenchMotor<'a>, BenchServo<'a>, BenchSensors<'a>, &'a RefCell<MemoryStore>>;

fn motor(plant: &RefCell<Plant>, axis: BenchAxis) -> BenchMotor<'_> {
    let (step, dir, home) = BenchPin::axis(plant, axis);
    StepDir::new(step, dir, home, NoDelay)
}

fn boot<'a>(plant: &'a RefCell<Plant>, store: &'a RefCell<MemoryStore>) -> BenchFirmware<'a> {
    Firmware::boot(
        "0.1.0-bench",
        PAPER_GLIDER,
        Pipe::default(),
        motor(plant, BenchAxis::Shifter),
        motor(plant, BenchAxis::Pump),
        BenchServo::new(plant),
        BenchSensors::new(plant),
        store,
    )
}

/// The firmware, its plant and a host, on one millisecond clock.
struct Bench<'a> {
    firmware: BenchFirmware<'a>,
    plant: &'a RefCell<Plant>,
    host: Host,
    now_ms: u32,
    /// Whether the host's frames reach the glider (a cut cable: false).
    linked: bool,
    states: Vec<GliderState>,
}

impl<'a> Bench<'a> {
    fn new(plant: &'a RefCell<Plant>, store: &'a RefCell<MemoryStore>) -> Bench<'a> {
        let mut host = Host::new(HostConfig::default());
        host.connect();
        Bench { firmware: boot(plant, store), plant, host, now_ms: 0, linked: true, states: Vec::new() }
    }

    fn run_ms(&mut self, ms: u32) {
        for _ in 0..ms {
            self.now_ms += 1;
            let frames = self.host.poll(self.now_ms);
            if self.linked {
                self.firmware.serial_mut().to_device.extend(frames.concat());
            }
            self.firmware.tick(self.now_ms);
            self.plant.borrow_mut().advance(0.001);
            let out = std::mem::take(&mut self.firmware.serial_mut().to_host);
            if self.linked {
                self.host.receive(&out);
            }
            if let Some(telemetry) = self.host.telemetry() {
                if self.states.last() != Some(&telemetry.state) {
                    self.states.push(telemetry.state);
                }
            }
        }
    }

    /// Runs until `done` or `limit_ms` pass; the time it took.
    fn run_until(&mut self, limit_ms: u32, mut done: impl FnMut(&mut Self) -> bool) -> u32 {
        let start = self.now_ms;
        while !done(self) {
            assert!(self.now_ms - start < limit_ms, "not done in {limit_ms} ms; states {:?}", self.states);
            self.run_ms(10);
        }
        self.now_ms - start
    }

    fn events(&mut self) -> Vec<HostEvent> {
        std::iter::from_fn(|| self.host.next_event()).collect()
    }

    /// Sends `kind` and runs 100 ms: the glider's answer to it, if one came.
    fn command_answer(&mut self, kind: CommandKind) -> Option<glidewright_protocol::CommandResult> {
        let _ = self.events();
        self.host.command(kind).unwrap();
        self.run_ms(100);
        self.events().into_iter().find_map(|e| match e {
            HostEvent::CommandAcknowledged { kind: k, result, .. } if k == kind => Some(result),
            _ => None,
        })
    }
}

#[test]
fn the_firmware_boots_homed_and_lists_every_parameter() {
    // Power-off left the shifter near the nose and the engine half empty.
    let plant = RefCell::new(Plant::new(PAPER_GLIDER, 130.0, -40.0));
    let store = RefCell::new(MemoryStore::default());
    let mut bench = Bench::new(&plant, &store);
    assert_eq!(bench.firmware.dive().mode(), Mode::Homing);
    let took = bench.run_until(60_000, |b| b.firmware.dive().mode() == Mode::Idle);
    // 130 mm at 10 mm/s, and 190 ml at 10 ml/s: the engine's 19 s decides.
    assert!((18_500..=20_500).contains(&took), "homed in {took} ms");
    bench.run_until(30_000, |b| b.firmware.telemetry().pump_ml.abs() < 0.01);
    let plant_now = plant.borrow().clone();
    assert!((plant_now.shifter_mm() - 80.0).abs() < 0.01 && plant_now.pump_ml().abs() < 0.01, "on the defaults");
    assert!(bench.states.starts_with(&[GliderState::Homing, GliderState::Idle]), "{:?}", bench.states);

    bench.host.request_all().unwrap();
    bench.run_ms(500);
    assert!(bench.events().contains(&HostEvent::ParamListComplete));
    for (i, spec) in PARAMS.iter().enumerate() {
        let expected = if spec.name == "firmware_version" { 100.0 } else { spec.default };
        assert_eq!(bench.host.value(spec.name), Some(expected), "parameter {i}");
    }
}

#[test]
fn a_saved_set_survives_a_reboot_and_an_unsaved_one_does_not() {
    let plant = RefCell::new(Plant::new(PAPER_GLIDER, 80.0, 0.0));
    let store = RefCell::new(MemoryStore::default());
    let mut bench = Bench::new(&plant, &store);
    bench.run_ms(100);
    bench.host.set("dive_depth_m", 1.5).unwrap();
    bench.host.command(CommandKind::SaveParams).unwrap();
    bench.run_ms(100);
    bench.host.set("surface_wait_s", 42.0).unwrap();
    bench.run_ms(100);
    assert_eq!(bench.firmware.stats().saves, 1);
    assert_eq!(bench.firmware.device().value("surface_wait_s"), Some(42.0));
    drop(bench);

    let rebooted = boot(&plant, &store);
    assert!(matches!(rebooted.boot_load(), Some(Ok(load)) if load.refused.is_empty()));
    assert_eq!(rebooted.device().value("dive_depth_m"), Some(1.5), "saved");
    assert_eq!(rebooted.device().value("surface_wait_s"), Some(10.0), "not saved: the default");

    // A damaged image boots on the defaults.
    store.borrow_mut().image.as_mut().unwrap()[9] ^= 0xFF;
    let damaged = boot(&plant, &store);
    assert!(matches!(damaged.boot_load(), Some(Err(_))));
    assert_eq!(damaged.device().value("dive_depth_m"), Some(2.0));
}

#[test]
fn the_firmware_itself_refuses_a_value_out_of_range() {
    let plant = RefCell::new(Plant::new(PAPER_GLIDER, 80.0, 0.0));
    let store = RefCell::new(MemoryStore::default());
    let mut firmware = boot(&plant, &store);
    // A rogue host: a set the protocol's host would never send.
    let index = param_index("shifter_mm").unwrap();
    let rogue = Message::ParamSet { request_id: 7, index, value: 500.0 };
    firmware.serial_mut().to_device.extend(encode_frame(0, &rogue).unwrap());
    firmware.tick(1);
    let out = std::mem::take(&mut firmware.serial_mut().to_host);
    let mut decoder = glidewright_protocol::Decoder::new();
    let answers: Vec<Message> = decoder.push(&out).into_iter().filter_map(Result::ok).map(|f| f.message).collect();
    assert!(
        answers.contains(&Message::ParamAck { request_id: 7, index, value: 80.0, result: ParamResult::OutOfRange }),
        "{answers:?}"
    );
    assert_eq!(firmware.device().value("shifter_mm"), Some(80.0));
    assert_eq!(firmware.device().stats().invalid_values_received, 1);
}

/// A bench homed and idle, with a shallow quick dive set.
fn ready_to_dive<'a>(plant: &'a RefCell<Plant>, store: &'a RefCell<MemoryStore>) -> Bench<'a> {
    let mut bench = Bench::new(plant, store);
    bench.run_until(60_000, |b| b.firmware.dive().mode() == Mode::Idle);
    for (name, value) in
        [("dive_depth_m", 1.0), ("descent_pump_ml", -40.0), ("ascent_pump_ml", 40.0), ("surface_wait_s", 2.0)]
    {
        bench.host.set(name, value).unwrap();
    }
    bench.run_ms(200);
    bench
}

#[test]
fn a_dive_runs_through_every_state_with_telemetry() {
    let plant = RefCell::new(Plant::new(PAPER_GLIDER, 80.0, 0.0));
    let store = RefCell::new(MemoryStore::default());
    let mut bench = ready_to_dive(&plant, &store);
    bench.states.clear();
    bench.host.command(CommandKind::StartDive).unwrap();
    let mut deepest: f32 = 0.0;
    let took = bench.run_until(120_000, |b| {
        deepest = deepest.max(b.plant.borrow().depth_m());
        b.states.len() > 1 && b.firmware.dive().mode() == Mode::Idle
    });
    bench.run_ms(500); // the telemetry of idle
    use GliderState::*;
    assert_eq!(bench.states, [Idle, Descending, Pumping, Ascending, Surfaced, Idle], "took {took} ms");
    // It turns at 1 m and sinks on while the engine pumps 80 ml (8 s).
    assert!((1.0..2.5).contains(&deepest), "deepest {deepest} m");
    assert_eq!(bench.firmware.dive().last_abort(), None);
}

#[test]
fn a_silent_host_makes_the_glider_surface_within_link_timeout() {
    let plant = RefCell::new(Plant::new(PAPER_GLIDER, 80.0, 0.0));
    let store = RefCell::new(MemoryStore::default());
    let mut bench = ready_to_dive(&plant, &store);
    bench.host.set("dive_depth_m", 5.0).unwrap();
    bench.host.set("link_timeout_s", 2.0).unwrap();
    bench.host.command(CommandKind::StartDive).unwrap();
    bench.run_until(30_000, |b| b.plant.borrow().depth_m() > 0.5);
    // The host stays on the line for 5 s, quiet but for its keep-alives: no abort.
    bench.run_ms(5_000);
    assert!(matches!(bench.firmware.dive().mode(), Mode::Diving { .. }), "kept alive");
    bench.linked = false;
    let cut_at = bench.now_ms;
    bench.run_until(5_000, |b| matches!(b.firmware.dive().mode(), Mode::Aborted { .. }));
    let after = bench.now_ms - cut_at;
    // The last frame came up to a second before the cut (a keep-alive), so 1-2 s after it.
    assert!((1_000..=2_100).contains(&after), "aborted {after} ms after the cut");
    assert_eq!(bench.firmware.dive().last_abort(), Some(AbortReason::LinkLost));
    bench.run_until(60_000, |b| b.plant.borrow().depth_m() == 0.0);
    let telemetry = bench.firmware.telemetry();
    assert!(telemetry.pump_ml > 100.0, "engine to full buoyancy: {}", telemetry.pump_ml);
    assert_eq!(telemetry.state, GliderState::Aborted);
}

#[test]
fn a_pressure_sensor_that_stops_answering_aborts_the_dive() {
    let plant = RefCell::new(Plant::new(PAPER_GLIDER, 80.0, 0.0));
    let store = RefCell::new(MemoryStore::default());
    let mut bench = ready_to_dive(&plant, &store);
    bench.host.command(CommandKind::StartDive).unwrap();
    bench.run_until(30_000, |b| b.plant.borrow().depth_m() > 0.3);
    plant.borrow_mut().pressure_ok = false;
    bench.run_ms(10);
    assert_eq!(bench.firmware.dive().last_abort(), Some(AbortReason::DepthSensor));
}

#[test]
fn depth_is_zeroed_only_at_rest_at_the_surface() {
    let plant = RefCell::new(Plant::new(PAPER_GLIDER, 80.0, 0.0));
    let store = RefCell::new(MemoryStore::default());
    let mut bench = ready_to_dive(&plant, &store);
    bench.host.set("dive_depth_m", 5.0).unwrap();
    bench.host.command(CommandKind::StartDive).unwrap();
    bench.run_until(60_000, |b| b.plant.borrow().depth_m() > 2.0);
    bench.host.command(CommandKind::Abort).unwrap();
    bench.run_ms(100);
    assert!(matches!(bench.firmware.dive().mode(), Mode::Aborted { .. }));
    assert_eq!(
        bench.command_answer(CommandKind::ZeroDepth),
        Some(glidewright_protocol::CommandResult::Rejected),
        "zeroing an aborted glider still 2 m down is refused"
    );
    assert!(bench.firmware.telemetry().depth_m > 1.5, "its depth still reads true");
    bench.run_until(60_000, |b| b.plant.borrow().depth_m() == 0.0);
    bench.run_ms(1_000);
    assert_eq!(
        bench.command_answer(CommandKind::ZeroDepth),
        Some(glidewright_protocol::CommandResult::Accepted),
        "back at the surface, zeroing is taken"
    );
}

#[test]
fn no_dive_starts_before_the_pressure_sensor_has_answered() {
    let plant = RefCell::new(Plant::new(PAPER_GLIDER, 80.0, 0.0));
    plant.borrow_mut().pressure_ok = false;
    let store = RefCell::new(MemoryStore::default());
    let mut bench = Bench::new(&plant, &store);
    bench.run_until(60_000, |b| b.firmware.dive().mode() == Mode::Idle);
    bench.host.command(CommandKind::StartDive).unwrap();
    bench.run_ms(200);
    assert_eq!(bench.firmware.dive().mode(), Mode::Idle, "no depth, no dive");
    assert!(bench.firmware.telemetry().depth_m.is_nan(), "and the depth says it is unknown");
    // The first reading is the surface's zero.
    plant.borrow_mut().pressure_ok = true;
    bench.run_ms(10);
    assert_eq!(bench.firmware.telemetry().depth_m, 0.0);
}
