//! Arbitrary bytes into the decoder, then into a device and a host, cut into chunks whose sizes
//! the input's first byte picks. Nothing may panic, and no parameter may leave its range.

#![no_main]

use glidewright_protocol::{
    Capabilities, CommandResult, Decoder, Device, DivePlan, GliderHardware, GliderState, Host,
    HostConfig, Telemetry, TelemetrySource, PARAMS,
};
use libfuzzer_sys::fuzz_target;

/// Hardware that accepts everything and reports a fixed state.
struct Null;

impl GliderHardware for Null {
    fn set_shifter_target(&mut self, mm: f32) {
        assert!((0.0..=160.0).contains(&mm));
    }
    fn set_pump_target(&mut self, _: f32) {}
    fn set_roll_target(&mut self, _: f32) {}
    fn start_dive(&mut self, _: &DivePlan) -> CommandResult {
        CommandResult::Accepted
    }
    fn abort(&mut self) {}
    fn home_shifter(&mut self) -> CommandResult {
        CommandResult::Accepted
    }
    fn zero_depth(&mut self) -> CommandResult {
        CommandResult::Accepted
    }
}

impl TelemetrySource for Null {
    fn telemetry(&self) -> Telemetry {
        Telemetry {
            time_ms: 0,
            depth_m: 0.0,
            pitch_deg: 0.0,
            roll_deg: 0.0,
            heading_deg: 0.0,
            shifter_mm: 0.0,
            pump_ml: 0.0,
            battery_v: 0.0,
            state: GliderState::Idle,
        }
    }
}

fuzz_target!(|data: &[u8]| {
    let Some((&chunk, bytes)) = data.split_first() else { return };
    let chunk = usize::from(chunk).max(1);
    let mut decoder = Decoder::new();
    let mut device = Device::new("fuzz", Capabilities::GLIDER);
    let mut host = Host::new(HostConfig::default());
    let mut hardware = Null;
    for (t, piece) in bytes.chunks(chunk).enumerate() {
        let _ = decoder.push(piece);
        device.receive(piece, &mut hardware);
        host.receive(piece);
        let _ = device.poll(t as u32, &hardware);
        let _ = host.poll(t as u32 * 100);
        while host.next_event().is_some() {}
    }
    for (spec, &value) in PARAMS.iter().zip(device.values()) {
        assert!(spec.check(value).is_ok());
    }
});
