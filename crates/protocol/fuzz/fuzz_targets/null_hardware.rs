//! What both fuzz targets drive the device with: hardware that accepts every command (and
//! asserts that no shifter target leaves its range and every saved image loads back) and
//! reports a fixed state.

use glidewright_protocol::{CommandResult, DivePlan, GliderHardware, GliderState, Telemetry, TelemetrySource};

/// Hardware that accepts everything and reports a fixed state.
pub struct Null;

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
    fn save_params(&mut self, image: &[u8]) -> CommandResult {
        // Whatever was set before it, a saved image boots whole: every value within its range.
        let mut booted = glidewright_protocol::Device::new("0.0.0", glidewright_protocol::Capabilities::GLIDER);
        let load = booted.load_saved(image).expect("a device's own image loads");
        assert!(load.refused.is_empty(), "{load:?}");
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
