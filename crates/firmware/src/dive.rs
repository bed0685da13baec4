//! The dive plan as a state machine, without hardware: what the glider does next from the clock,
//! the depth, the battery and whether the actuators have arrived. `docs/protocol.md` ("Dive
//! plan") is its specification; the simulator (`glidewright-sim`) runs the same plan on a model.
//!
//! The paper's phases map onto the protocol's states: *descend* and *glide down* are
//! [`GliderState::Descending`] (the engine and shifter move to the descent setpoints, then the
//! glider glides), *inflect* is [`GliderState::Pumping`], *glide up* is
//! [`GliderState::Ascending`], *surface* is [`GliderState::Surfaced`].

use glidewright_protocol::{CommandResult, DivePlan, GliderState, PUMP_REACH_ML};

/// Shallower than this the glider counts as surfaced (m).
pub const SURFACE_DEPTH_M: f32 = 0.1;

/// Why a dive was aborted, for the log (telemetry says only *aborted*).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AbortReason {
    /// The host's abort command.
    Command,
    /// A cycle lasted longer than `dive_timeout_s`.
    CycleTimeout,
    /// The battery fell under `battery_min_v`.
    Battery,
    /// No frame from the host for `link_timeout_s`.
    LinkLost,
    /// Deeper than the hull's rated depth.
    MaxDepth,
    /// The pressure sensor stopped answering: the glider cannot know its depth.
    DepthSensor,
}

/// What the dive controller is doing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Mode {
    /// At rest, on the manual setpoints; `Idle` before the axes are homed too.
    Idle,
    /// Both axes looking for their home switches (at power-up and on the home command).
    Homing,
    /// Running a dive plan.
    Diving {
        /// The plan, as the parameters said when it started.
        plan: DivePlan,
        /// Where in a cycle.
        phase: Phase,
        /// Cycles begun, from 1.
        cycle: u32,
        /// When this cycle began (ms).
        cycle_started_ms: u32,
    },
    /// Floating up after an abort: engine full, shifter at the ascent position.
    Aborted {
        /// Why.
        reason: AbortReason,
        /// The shifter position it holds (mm).
        shift_mm: f32,
    },
}

/// A dive cycle's phases.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Phase {
    /// To `dive_depth_m` on the descent setpoints.
    Descending,
    /// At depth: the engine and shifter move to the ascent setpoints.
    Pumping,
    /// Up to the surface on the ascent setpoints.
    Ascending,
    /// At the surface since this time (ms), waiting `surface_wait_s`.
    Surfaced {
        /// When it surfaced (ms).
        since_ms: u32,
    },
}

/// What the controller sees each tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inputs {
    /// The clock (ms, wrapping).
    pub now_ms: u32,
    /// Depth below the zeroed surface (m), `None` when the pressure sensor did not answer.
    pub depth_m: Option<f32>,
    /// Battery voltage (V).
    pub battery_v: f32,
    /// Both actuators homed, on their targets and stopped.
    pub arrived: bool,
    /// Both axes homed.
    pub homed: bool,
    /// Either axis still looking for its home switch (false once both are homed or gave up).
    pub homing: bool,
    /// How long since the last good frame from the host (ms).
    pub host_silent_ms: u32,
}

/// The dive controller.
#[derive(Clone, Debug)]
pub struct DiveController {
    mode: Mode,
    /// The hull's rated depth: deeper than this any dive is aborted (m).
    max_depth_m: f32,
    /// The latest abort's reason, kept after the glider is back at rest.
    last_abort: Option<AbortReason>,
}

impl DiveController {
    /// A controller at rest; `max_depth_m` is the hull's rating, past which it surfaces.
    pub fn new(max_depth_m: f32) -> Self {
        DiveController { mode: Mode::Idle, max_depth_m, last_abort: None }
    }

    /// The mode now.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// The latest abort's reason.
    pub fn last_abort(&self) -> Option<AbortReason> {
        self.last_abort
    }

    /// What telemetry says.
    pub fn state(&self) -> GliderState {
        match self.mode {
            Mode::Idle => GliderState::Idle,
            Mode::Homing => GliderState::Homing,
            Mode::Aborted { .. } => GliderState::Aborted,
            Mode::Diving { phase, .. } => match phase {
                Phase::Descending => GliderState::Descending,
                Phase::Pumping => GliderState::Pumping,
                Phase::Ascending => GliderState::Ascending,
                Phase::Surfaced { .. } => GliderState::Surfaced,
            },
        }
    }

    /// Whether a dive or a homing may start: idle, or aborted and back at the surface.
    fn at_rest(&self, depth_m: Option<f32>) -> bool {
        match self.mode {
            Mode::Idle => true,
            Mode::Aborted { .. } => depth_m.is_some_and(|d| d <= SURFACE_DEPTH_M),
            Mode::Homing | Mode::Diving { .. } => false,
        }
    }

    /// Starts `plan` (a start-dive command), if at rest at the surface with the axes homed.
    pub fn start(&mut self, plan: &DivePlan, inputs: &Inputs) -> CommandResult {
        if !self.at_rest(inputs.depth_m) || !inputs.homed {
            return CommandResult::Rejected;
        }
        self.mode = Mode::Diving { plan: *plan, phase: Phase::Descending, cycle: 1, cycle_started_ms: inputs.now_ms };
        CommandResult::Accepted
    }

    /// Starts homing (power-up, or the home command from rest; taken again while homing).
    pub fn home(&mut self, depth_m: Option<f32>) -> CommandResult {
        if self.mode == Mode::Homing || self.at_rest(depth_m) {
            self.mode = Mode::Homing;
            CommandResult::Accepted
        } else {
            CommandResult::Rejected
        }
    }

    /// Aborts whatever runs: the engine to full buoyancy, the shifter to the latest plan's
    /// ascent position (or `manual_shift_mm` when no dive ran).
    pub fn abort(&mut self, reason: AbortReason, manual_shift_mm: f32) {
        let shift_mm = match self.mode {
            Mode::Diving { plan, .. } => plan.ascent_shift_mm,
            Mode::Aborted { shift_mm, .. } => shift_mm,
            Mode::Idle | Mode::Homing => manual_shift_mm,
        };
        self.mode = Mode::Aborted { reason, shift_mm };
        self.last_abort = Some(reason);
    }

    /// The setpoints the mode asks for: (shifter mm, engine ml), given the manual ones; `None`
    /// while homing (the axes find their switches).
    pub fn targets(&self, manual: (f32, f32)) -> Option<(f32, f32)> {
        match self.mode {
            Mode::Idle => Some(manual),
            Mode::Homing => None,
            Mode::Diving { plan, phase: Phase::Descending, .. } => Some((plan.descent_shift_mm, plan.descent_pump_ml)),
            Mode::Diving { plan, .. } => Some((plan.ascent_shift_mm, plan.ascent_pump_ml)),
            Mode::Aborted { shift_mm, .. } => Some((shift_mm, PUMP_REACH_ML)),
        }
    }

    /// Moves the plan on by what `inputs` say: the safety checks first (depth sensor, rated
    /// depth, link, cycle time, battery), then the turn at depth, the end of pumping, the
    /// surface, the wait, the next cycle or the end; a homing ends when both axes are homed.
    pub fn update(&mut self, inputs: &Inputs) {
        let Mode::Diving { plan, phase, cycle, cycle_started_ms } = self.mode else {
            // Homed, or given up (a switch that never closed): at rest again either way, and
            // a dive is refused until a homing succeeds.
            if self.mode == Mode::Homing && (inputs.homed || !inputs.homing) {
                self.mode = Mode::Idle;
            }
            return;
        };
        let Some(depth) = inputs.depth_m else {
            return self.abort(AbortReason::DepthSensor, 0.0);
        };
        let in_cycle = !matches!(phase, Phase::Surfaced { .. });
        let elapsed_ms = inputs.now_ms.wrapping_sub(cycle_started_ms);
        let reason = if depth > self.max_depth_m {
            Some(AbortReason::MaxDepth)
        } else if plan.link_timeout_s > 0.0 && inputs.host_silent_ms as f32 > plan.link_timeout_s * 1000.0 {
            Some(AbortReason::LinkLost)
        } else if in_cycle && elapsed_ms as f32 > plan.timeout_s * 1000.0 {
            Some(AbortReason::CycleTimeout)
        } else if inputs.battery_v < plan.battery_min_v {
            Some(AbortReason::Battery)
        } else {
            None
        };
        if let Some(reason) = reason {
            return self.abort(reason, 0.0);
        }
        let phase = match phase {
            Phase::Descending if depth >= plan.depth_m => Phase::Pumping,
            Phase::Pumping if inputs.arrived => Phase::Ascending,
            Phase::Ascending if depth <= SURFACE_DEPTH_M => Phase::Surfaced { since_ms: inputs.now_ms },
            Phase::Surfaced { since_ms }
                if inputs.now_ms.wrapping_sub(since_ms) as f32 >= plan.surface_wait_s * 1000.0 =>
            {
                if cycle >= plan.cycles {
                    self.mode = Mode::Idle;
                    return;
                }
                self.mode =
                    Mode::Diving { plan, phase: Phase::Descending, cycle: cycle + 1, cycle_started_ms: inputs.now_ms };
                return;
            }
            other => other,
        };
        self.mode = Mode::Diving { plan, phase, cycle, cycle_started_ms };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan() -> DivePlan {
        DivePlan {
            depth_m: 2.0,
            descent_pump_ml: -60.0,
            ascent_pump_ml: 60.0,
            descent_shift_mm: 110.0,
            ascent_shift_mm: 50.0,
            roll_deg: 0.0,
            cycles: 2,
            timeout_s: 100.0,
            surface_wait_s: 5.0,
            battery_min_v: 6.6,
            link_timeout_s: 0.0,
        }
    }

    fn at(now_ms: u32, depth_m: f32) -> Inputs {
        Inputs {
            now_ms,
            depth_m: Some(depth_m),
            battery_v: 7.8,
            arrived: false,
            homed: true,
            homing: false,
            host_silent_ms: 0,
        }
    }

    #[test]
    fn a_plan_runs_every_state_for_each_cycle_then_rests() {
        let mut dive = DiveController::new(60.0);
        assert_eq!(dive.start(&plan(), &Inputs { homed: false, ..at(0, 0.0) }), CommandResult::Rejected);
        assert_eq!(dive.start(&plan(), &at(0, 0.0)), CommandResult::Accepted);
        assert_eq!(dive.start(&plan(), &at(1, 0.0)), CommandResult::Rejected, "not twice");
        assert_eq!(dive.targets((80.0, 0.0)), Some((110.0, -60.0)));
        let mut seen = vec![dive.state()];
        let mut t = 0;
        for cycle in 0..2 {
            for (depth, arrived) in [(1.0, false), (2.1, false), (2.1, false), (2.1, true), (1.0, true), (0.05, true)] {
                t += 1_000;
                dive.update(&Inputs { arrived, ..at(t, depth) });
                if seen.last() != Some(&dive.state()) {
                    seen.push(dive.state());
                }
            }
            assert_eq!(dive.state(), GliderState::Surfaced, "cycle {cycle}");
            t += 5_000;
            dive.update(&at(t, 0.0));
            seen.push(dive.state());
        }
        use GliderState::*;
        assert_eq!(seen, [Descending, Pumping, Ascending, Surfaced, Descending, Pumping, Ascending, Surfaced, Idle]);
        assert_eq!(dive.targets((80.0, 0.0)), Some((80.0, 0.0)), "back on the manual setpoints");
    }

    #[test]
    fn every_safety_check_aborts_to_full_buoyancy_and_the_ascent_trim() {
        let cases: [(Inputs, AbortReason, f32); 5] = [
            (at(1_000, 61.0), AbortReason::MaxDepth, 0.0),
            (Inputs { depth_m: None, ..at(1_000, 1.0) }, AbortReason::DepthSensor, 0.0),
            (at(100_001, 1.0), AbortReason::CycleTimeout, 0.0),
            (Inputs { battery_v: 6.5, ..at(1_000, 1.0) }, AbortReason::Battery, 0.0),
            (Inputs { host_silent_ms: 3_001, ..at(1_000, 1.0) }, AbortReason::LinkLost, 3.0),
        ];
        for (inputs, reason, link_timeout_s) in cases {
            let mut dive = DiveController::new(60.0);
            dive.start(&DivePlan { link_timeout_s, ..plan() }, &at(0, 0.0));
            dive.update(&Inputs { host_silent_ms: 2_999, ..at(500, 0.5) });
            assert_eq!(dive.state(), GliderState::Descending, "{reason:?}: nothing wrong yet");
            dive.update(&inputs);
            assert_eq!(dive.mode(), Mode::Aborted { reason, shift_mm: 50.0 }, "{reason:?}");
            assert_eq!(dive.targets((80.0, 0.0)), Some((50.0, 150.0)));
        }
        // A silent host is no reason while the check is off.
        let mut dive = DiveController::new(60.0);
        dive.start(&plan(), &at(0, 0.0));
        dive.update(&Inputs { host_silent_ms: u32::MAX, ..at(1_000, 1.0) });
        assert_eq!(dive.state(), GliderState::Descending);
    }

    #[test]
    fn an_aborted_glider_starts_again_only_from_the_surface() {
        let mut dive = DiveController::new(60.0);
        dive.start(&plan(), &at(0, 0.0));
        dive.abort(AbortReason::Command, 80.0);
        assert_eq!(dive.start(&plan(), &at(1_000, 1.5)), CommandResult::Rejected);
        assert_eq!(dive.home(Some(1.5)), CommandResult::Rejected);
        assert_eq!(dive.start(&plan(), &at(2_000, 0.05)), CommandResult::Accepted);
        assert_eq!(dive.last_abort(), Some(AbortReason::Command));
    }

    #[test]
    fn homing_ends_when_the_axes_are_homed() {
        let mut dive = DiveController::new(60.0);
        assert_eq!(dive.home(Some(0.0)), CommandResult::Accepted);
        assert_eq!(dive.targets((80.0, 0.0)), None);
        assert_eq!(dive.start(&plan(), &at(0, 0.0)), CommandResult::Rejected, "not while homing");
        dive.update(&Inputs { homed: false, homing: true, ..at(10, 0.0) });
        assert_eq!(dive.state(), GliderState::Homing);
        dive.update(&at(20, 0.0));
        assert_eq!(dive.state(), GliderState::Idle);
        // A homing that gave up ends too, and leaves the glider unable to dive.
        dive.home(Some(0.0));
        dive.update(&Inputs { homed: false, homing: false, ..at(30, 0.0) });
        assert_eq!(dive.state(), GliderState::Idle);
        assert_eq!(dive.start(&plan(), &Inputs { homed: false, ..at(40, 0.0) }), CommandResult::Rejected);
    }
}
