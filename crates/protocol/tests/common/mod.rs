//! A bench glider for the tests: records what the device asks of it and reports a fixed state.

#![allow(dead_code)]

use glidewright_protocol::{CommandResult, DivePlan, GliderHardware, GliderState, Telemetry, TelemetrySource};

/// Records every call; refuses a second dive while one runs, as firmware would.
#[derive(Debug, Default)]
pub struct BenchGlider {
    pub shifter_mm: Option<f32>,
    pub pump_ml: Option<f32>,
    pub roll_deg: Option<f32>,
    pub dives_started: u32,
    pub aborts: u32,
    pub homings: u32,
    pub zeroings: u32,
    pub plan: Option<DivePlan>,
    pub diving: bool,
    pub time_ms: u32,
    /// The parameter store: the latest saved image.
    pub saved: Option<Vec<u8>>,
}

impl GliderHardware for BenchGlider {
    fn set_shifter_target(&mut self, mm: f32) {
        self.shifter_mm = Some(mm);
    }

    fn set_pump_target(&mut self, ml: f32) {
        self.pump_ml = Some(ml);
    }

    fn set_roll_target(&mut self, deg: f32) {
        self.roll_deg = Some(deg);
    }

    fn start_dive(&mut self, plan: &DivePlan) -> CommandResult {
        if self.diving {
            return CommandResult::Rejected;
        }
        self.dives_started += 1;
        self.plan = Some(*plan);
        self.diving = true;
        CommandResult::Accepted
    }

    fn abort(&mut self) {
        self.aborts += 1;
        self.diving = false;
    }

    fn home_shifter(&mut self) -> CommandResult {
        self.homings += 1;
        CommandResult::Accepted
    }

    fn zero_depth(&mut self) -> CommandResult {
        self.zeroings += 1;
        CommandResult::Accepted
    }

    fn save_params(&mut self, image: &[u8]) -> CommandResult {
        if self.diving {
            return CommandResult::Rejected;
        }
        self.saved = Some(image.to_vec());
        CommandResult::Accepted
    }
}

impl TelemetrySource for BenchGlider {
    fn telemetry(&self) -> Telemetry {
        Telemetry {
            time_ms: self.time_ms,
            depth_m: if self.diving { 1.5 } else { 0.0 },
            pitch_deg: -20.0,
            roll_deg: self.roll_deg.unwrap_or(0.0),
            heading_deg: 270.0,
            shifter_mm: self.shifter_mm.unwrap_or(80.0),
            pump_ml: self.pump_ml.unwrap_or(0.0),
            battery_v: 7.6,
            state: if self.diving { GliderState::Descending } else { GliderState::Idle },
        }
    }
}

use glidewright_protocol::{Capabilities, CommandKind, Hello, Message, ParamRef, ParamResult, ParamValue};

/// At least one of every message, with every enum value and strings at their longest.
pub fn sample_messages() -> Vec<Message> {
    let mut messages = vec![
        Message::Hello(Hello {
            protocol_version: 1,
            firmware_version: "glider-1.4.2".into(),
            capabilities: Capabilities::GLIDER,
        }),
        Message::Hello(Hello {
            protocol_version: 1,
            firmware_version: "x".repeat(glidewright_protocol::FIRMWARE_VERSION_MAX),
            capabilities: Capabilities::GLIDER | Capabilities::SIMULATED,
        }),
        Message::Hello(Hello {
            protocol_version: 1,
            firmware_version: String::new(),
            capabilities: Capabilities::empty(),
        }),
        Message::ParamListRequest,
        Message::ParamValue(ParamValue { index: 1, count: 15, value: 80.0, name: "shifter_mm".into() }),
        Message::ParamValue(ParamValue { index: 0, count: 15, value: 10203.0, name: "firmware_version".into() }),
        Message::ParamGet(ParamRef::Index(4)),
        Message::ParamGet(ParamRef::Name("dive_depth_m".into())),
        Message::ParamSet { request_id: 0xBEEF, index: 3, value: -150.0 },
        Message::Command { request_id: 0, kind: CommandKind::Abort },
    ];
    for result in [ParamResult::Accepted, ParamResult::OutOfRange, ParamResult::ReadOnly, ParamResult::UnknownParam] {
        messages.push(Message::ParamAck { request_id: 7, index: 9, value: 50.0, result });
    }
    for kind in [CommandKind::StartDive, CommandKind::Abort, CommandKind::HomeShifter, CommandKind::ZeroDepth] {
        messages.push(Message::Command { request_id: 0xFFFF, kind });
        for result in [CommandResult::Accepted, CommandResult::Rejected, CommandResult::Unsupported] {
            messages.push(Message::CommandAck { request_id: 12, kind, result });
        }
    }
    for (i, state) in [
        GliderState::Idle,
        GliderState::Descending,
        GliderState::Pumping,
        GliderState::Ascending,
        GliderState::Surfaced,
        GliderState::Aborted,
        GliderState::Homing,
    ]
    .into_iter()
    .enumerate()
    {
        messages.push(Message::Telemetry(Telemetry {
            time_ms: u32::MAX - i as u32,
            depth_m: 12.25,
            pitch_deg: -25.5,
            roll_deg: 3.0,
            heading_deg: 359.9,
            shifter_mm: 160.0,
            pump_ml: -149.5,
            battery_v: 7.42,
            state,
        }));
    }
    messages
}
