//! The glider's hardware as a simulation: actuators, sensors and the dive plan over the
//! dynamics model.

use glidewright_dynamics::{
    step, CoefficientTable, Controls, Glider, Hardware, Hydrodynamics, Sample, SimOptions, State, G, SEAWATER_DENSITY,
};
use glidewright_protocol::{
    index, CommandResult, DivePlan, GliderHardware, GliderState, Telemetry, TelemetrySource, PARAMS, PUMP_REACH_ML,
    SHIFTER_TRAVEL_MM,
};

/// The mass of one ml of sea water in the buoyancy engine (kg): 1.025 g.
pub const KG_PER_ML: f64 = SEAWATER_DENSITY * 1e-6;
/// The pressure at the surface (Pa): what the simulated sensor reads there before any zeroing.
pub const ATMOSPHERE_PA: f64 = 101_325.0;

/// The stand-in hull of [`SimGlider::paper_glider`]: the paper's 1.1 m length, 12 l.
const HULL_LENGTH_M: f64 = 1.1;
const HULL_VOLUME_M3: f64 = 0.012;

/// Shallower than this (by the pressure sensor) the glider counts as surfaced (m).
const SURFACE_DEPTH_M: f64 = 0.1;
/// How near its target an actuator counts as arrived.
const PUMP_TOLERANCE_ML: f64 = 1.0;
const SHIFTER_TOLERANCE_MM: f64 = 0.5;
/// A glider this close under the surface that does not sink is afloat (m).
const AFLOAT_DEPTH_M: f64 = 0.01;
/// Afloat, the hull settles toward the pitch where its weights balance with this time
/// constant (s): the dynamics model has no free surface, so the sim holds the glider there.
const SURFACE_PITCH_TAU_S: f64 = 2.0;
/// The planar model flies due north.
const HEADING_DEG: f32 = 0.0;

/// Battery stand-in: a charged 2S LiPo, drained by the electronics and by each ml pumped and mm
/// shifted. Rough figures, enough for telemetry to move and for `battery_min_v` to be testable.
const BATTERY_FULL_V: f64 = 8.2;
const DRAIN_V_PER_S: f64 = 1e-5;
const DRAIN_V_PER_ML: f64 = 1e-4;
const DRAIN_V_PER_MM: f64 = 2e-5;

/// The coefficients of [`SimGlider::paper_glider`]. **A stand-in**, not a measured or
/// surrogate table: Cd = 0.06 + 0.0004 a^2, Cl = 0.03 a, Cm = -0.002 a (a in degrees) over
/// -30..30 deg, on the reference area volume^(2/3) and the length 1.1 m, moments about the
/// centre of buoyancy, and the pitch damping the design crate assumes (0.5). Plausible for a
/// small winged hull (best L/D about 3 near 12 deg); pass a design's own table to
/// [`SimGlider::new`] instead where one exists.
pub fn paper_hydrodynamics() -> CoefficientTable {
    let aoa_deg: Vec<f64> = (-15..=15).map(|i| f64::from(2 * i)).collect();
    CoefficientTable {
        cd: aoa_deg.iter().map(|a| 0.06 + 0.0004 * a * a).collect(),
        cl: aoa_deg.iter().map(|a| 0.03 * a).collect(),
        cm: aoa_deg.iter().map(|a| -0.002 * a).collect(),
        aoa_deg,
        rho: SEAWATER_DENSITY,
        area: HULL_VOLUME_M3.powf(2.0 / 3.0),
        length: HULL_LENGTH_M,
        moment_centre: [0.0, 0.0],
        pitch_damping: 0.5,
    }
}

/// A dive plan in progress.
#[derive(Clone, Copy, Debug)]
struct Dive {
    plan: DivePlan,
    phase: Phase,
    /// Cycles begun, from 1.
    cycle: u32,
    cycle_started_s: f64,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Phase {
    Descending,
    Pumping,
    Ascending,
    Surfaced { since_s: f64 },
}

/// What the glider is doing; [`GliderState`] is what telemetry says of it.
#[derive(Clone, Copy, Debug)]
enum Mode {
    Idle,
    Homing,
    Diving(Dive),
    Aborted,
}

/// A simulated glider: the protocol's [`GliderHardware`] and [`TelemetrySource`] over the
/// dynamics model, stepped by [`SimGlider::advance`].
///
/// Protocol units map onto the model as the hardware does: `shifter_mm` 0..160 from the aft
/// end stop is the shifter's position on its track, 80 mm at the centre of the stroke
/// (forward, larger values, pitches the nose down); `pump_ml` relative to neutral is ballast,
/// 1 ml of sea water weighing [`KG_PER_ML`], positive floats. Depth comes from a simulated
/// pressure sensor (zeroed by the zero-depth command), pitch from the model's attitude as an
/// IMU would read it. The model is planar: roll is the servo's angle and the heading is fixed.
///
/// The dive plan runs as `docs/protocol.md` says: *descending* with the descent settings to
/// `dive_depth_m`, *pumping* to the ascent settings, *ascending* to the surface, *surfaced* for
/// `surface_wait_s`, then the next cycle, or *idle* with the manual setpoints after the last.
/// A cycle over `dive_timeout_s`, a battery under `battery_min_v` or the abort command make it
/// *aborted*: engine full up, shifter at the plan's ascent position, held so until a new dive or
/// a homing from the surface. Manual setpoints set during a dive wait for idle.
pub struct SimGlider {
    glider: Glider,
    hydro: Box<dyn Hydrodynamics + Send>,
    options: SimOptions,
    body: State,
    /// The model's latest sample: its clock (`t`) is the glider's.
    sample: Sample,
    /// Time passed that is less than one step, integrated with the next.
    unstepped_s: f64,
    mode: Mode,
    manual_shifter_mm: f32,
    manual_pump_ml: f32,
    roll_deg: f32,
    /// Where an abort puts the shifter: the ascent position of the latest dive plan.
    abort_shift_mm: f32,
    zero_pressure_pa: f64,
    battery_v: f64,
    /// The glider's parameter store (its EEPROM): the image of the latest accepted save.
    saved_params: Option<Vec<u8>>,
}

impl SimGlider {
    /// The paper's small glider: [`Glider::for_hull`] of a 1.1 m, 12 l hull with the paper's
    /// 0.8 kg battery on a 16 cm shifter, an engine of the protocol's ±150 ml, and the stand-in
    /// coefficients of [`paper_hydrodynamics`].
    pub fn paper_glider() -> SimGlider {
        let hardware = Hardware { ballast: f64::from(PUMP_REACH_ML) * KG_PER_ML, ..Hardware::default() };
        let glider = Glider::for_hull(HULL_VOLUME_M3, HULL_LENGTH_M, SEAWATER_DENSITY, &hardware);
        SimGlider::new(glider, Box::new(paper_hydrodynamics()))
    }

    /// Any glider with any loads (a design's [`Glider`] and coefficient table, say), at rest at
    /// the surface, idle, with the parameter table's default setpoints.
    pub fn new(glider: Glider, hydro: Box<dyn Hydrodynamics + Send>) -> SimGlider {
        let default = |i: u16| PARAMS[i as usize].default;
        let (shifter_mm, pump_ml) = (default(index::SHIFTER_MM), default(index::PUMP_ML));
        let shifter = shifter_m(&glider, shifter_mm);
        let body = State::at_rest(0.0, balanced_pitch(&glider, shifter), shifter, ballast_kg(&glider, pump_ml));
        let sample = Sample::start(&glider, &*hydro, &body);
        SimGlider {
            glider,
            hydro,
            options: SimOptions::default(),
            body,
            sample,
            unstepped_s: 0.0,
            mode: Mode::Idle,
            manual_shifter_mm: shifter_mm,
            manual_pump_ml: pump_ml,
            roll_deg: default(index::ROLL_DEG),
            abort_shift_mm: default(index::ASCENT_SHIFT_MM),
            zero_pressure_pa: ATMOSPHERE_PA,
            battery_v: BATTERY_FULL_V,
            saved_params: None,
        }
    }

    /// Lets `dt_s` seconds pass: the model steps in fixed RK4 steps (20 ms), carrying what is
    /// left of `dt_s` to the next call, and the dive plan moves on as depth and time say.
    pub fn advance(&mut self, dt_s: f64) {
        if dt_s.is_nan() || dt_s <= 0.0 {
            return; // A clock going backwards (or NaN): nothing passes.
        }
        self.unstepped_s += dt_s;
        while self.unstepped_s >= self.options.dt {
            self.unstepped_s -= self.options.dt;
            self.step_once();
        }
    }

    fn step_once(&mut self) {
        let (shifter_before, pump_before) = (self.shifter_mm(), self.pump_ml());
        let controls = self.controls();
        self.sample = step(&self.glider, &*self.hydro, &mut self.body, &controls, &self.options, &self.sample);
        let sinks = self.glider.net_weight(self.body.ballast) > 0.0;
        if self.body.z > 0.0 || (self.body.z > -AFLOAT_DEPTH_M && !sinks) {
            self.float();
        }
        let moved = DRAIN_V_PER_MM * (self.shifter_mm() - shifter_before).abs()
            + DRAIN_V_PER_ML * (self.pump_ml() - pump_before).abs();
        self.battery_v -= DRAIN_V_PER_S * self.options.dt + moved;
        self.fly_plan();
    }

    /// At the surface and not sinking: held afloat at rest there, pitch settling where the
    /// weights balance (no waves, no free-surface loads). Without this a neutral glider would
    /// swing for ever: the model's damping grows with speed, and afloat it has none.
    fn float(&mut self) {
        self.body.z = 0.0;
        self.body.momentum = [0.0; 3];
        let settle = (self.options.dt / SURFACE_PITCH_TAU_S).min(1.0);
        self.body.pitch += (balanced_pitch(&self.glider, self.body.shifter) - self.body.pitch) * settle;
    }

    /// The setpoints the present mode asks for, in protocol units.
    fn targets(&self) -> (f32, f32) {
        match self.mode {
            Mode::Idle => (self.manual_shifter_mm, self.manual_pump_ml),
            Mode::Homing => (0.0, self.manual_pump_ml),
            Mode::Diving(Dive { plan, phase: Phase::Descending, .. }) => (plan.descent_shift_mm, plan.descent_pump_ml),
            Mode::Diving(Dive { plan, .. }) => (plan.ascent_shift_mm, plan.ascent_pump_ml),
            Mode::Aborted => (self.abort_shift_mm, PUMP_REACH_ML),
        }
    }

    fn controls(&self) -> Controls {
        let (shifter_mm, pump_ml) = self.targets();
        Controls { shifter: shifter_m(&self.glider, shifter_mm), ballast: ballast_kg(&self.glider, pump_ml) }
    }

    /// Moves the dive plan on: the turn at depth, the end of pumping, the surface, the wait,
    /// and the aborts for time and battery; ends a homing at the end stop.
    fn fly_plan(&mut self) {
        let Mode::Diving(mut dive) = self.mode else {
            if matches!(self.mode, Mode::Homing) && self.shifter_mm() <= SHIFTER_TOLERANCE_MM {
                self.mode = Mode::Idle;
            }
            return;
        };
        let (plan, now, depth) = (dive.plan, self.sample.t, self.depth_m());
        let in_cycle = !matches!(dive.phase, Phase::Surfaced { .. });
        let overdue = in_cycle && now - dive.cycle_started_s > f64::from(plan.timeout_s);
        if overdue || self.battery_v < f64::from(plan.battery_min_v) {
            self.mode = Mode::Aborted;
            return;
        }
        match dive.phase {
            Phase::Descending if depth >= f64::from(plan.depth_m) => dive.phase = Phase::Pumping,
            Phase::Pumping if self.arrived(plan.ascent_shift_mm, plan.ascent_pump_ml) => dive.phase = Phase::Ascending,
            Phase::Ascending if depth <= SURFACE_DEPTH_M => dive.phase = Phase::Surfaced { since_s: now },
            Phase::Surfaced { since_s } if now - since_s >= f64::from(plan.surface_wait_s) => {
                if dive.cycle >= plan.cycles {
                    self.mode = Mode::Idle;
                    return;
                }
                dive.cycle += 1;
                dive.cycle_started_s = now;
                dive.phase = Phase::Descending;
            }
            _ => {}
        }
        self.mode = Mode::Diving(dive);
    }

    /// Whether the shifter and the engine have reached these setpoints.
    fn arrived(&self, shifter_mm: f32, pump_ml: f32) -> bool {
        (self.shifter_mm() - f64::from(shifter_mm)).abs() <= SHIFTER_TOLERANCE_MM
            && (self.pump_ml() - f64::from(pump_ml)).abs() <= PUMP_TOLERANCE_ML
    }

    /// Whether a new dive or a homing may start: idle, or aborted and back at the surface.
    fn ready(&self) -> bool {
        match self.mode {
            Mode::Idle => true,
            Mode::Aborted => self.depth_m() <= SURFACE_DEPTH_M,
            Mode::Homing | Mode::Diving(_) => false,
        }
    }

    /// The shifter's position in protocol units (mm from the aft end stop).
    fn shifter_mm(&self) -> f64 {
        let (aft, forward) = self.glider.shifter_range;
        (self.body.shifter - 0.5 * (aft + forward)) * 1000.0 + 0.5 * f64::from(SHIFTER_TRAVEL_MM)
    }

    /// The engine's volume in protocol units (ml from neutral, positive floats).
    fn pump_ml(&self) -> f64 {
        (self.glider.ballast_for(0.0) - self.body.ballast) / KG_PER_ML
    }

    /// What the pressure sensor reads (Pa).
    pub fn pressure_pa(&self) -> f64 {
        ATMOSPHERE_PA + SEAWATER_DENSITY * G * self.true_depth_m()
    }

    /// Depth as the glider knows it: the pressure sensor's reading below the zeroed surface (m).
    pub fn depth_m(&self) -> f64 {
        (self.pressure_pa() - self.zero_pressure_pa) / (SEAWATER_DENSITY * G)
    }

    /// Depth in the model, below the real surface (m).
    pub fn true_depth_m(&self) -> f64 {
        (-self.body.z).max(0.0)
    }

    /// What telemetry reports the glider doing.
    pub fn state(&self) -> GliderState {
        match self.mode {
            Mode::Idle => GliderState::Idle,
            Mode::Homing => GliderState::Homing,
            Mode::Aborted => GliderState::Aborted,
            Mode::Diving(dive) => match dive.phase {
                Phase::Descending => GliderState::Descending,
                Phase::Pumping => GliderState::Pumping,
                Phase::Ascending => GliderState::Ascending,
                Phase::Surfaced { .. } => GliderState::Surfaced,
            },
        }
    }

    /// The model's state (position, pitch, momenta, actuators).
    pub fn body(&self) -> &State {
        &self.body
    }

    /// The model's latest sample: speed, angle of attack, the clock (`t`, s).
    pub fn sample(&self) -> &Sample {
        &self.sample
    }

    /// The battery voltage (V).
    pub fn battery_v(&self) -> f64 {
        self.battery_v
    }

    /// The image of the latest accepted save command, as the parameter store holds it.
    pub fn saved_params(&self) -> Option<&[u8]> {
        self.saved_params.as_deref()
    }

    /// Power off and on where it floats: whatever ran stops (idle), and what lived in RAM is
    /// gone, the zero of the depth sensor with it. The store keeps its image; the caller's
    /// [`Device`](glidewright_protocol::Device) loads it and drives the setpoints.
    pub fn power_cycle(&mut self) {
        self.mode = Mode::Idle;
        self.zero_pressure_pa = ATMOSPHERE_PA;
    }

    /// Puts the battery at `volts` (to try `battery_min_v` without waiting for a drain).
    pub fn set_battery_v(&mut self, volts: f64) {
        self.battery_v = volts;
    }
}

/// The shifter's place on its track (m from the centre of buoyancy, forward positive) for a
/// protocol position `mm` from the aft end stop, within the travel.
fn shifter_m(glider: &Glider, mm: f32) -> f64 {
    let (aft, forward) = glider.shifter_range;
    let centre = 0.5 * (aft + forward);
    (centre + (f64::from(mm) - 0.5 * f64::from(SHIFTER_TRAVEL_MM)) / 1000.0).clamp(aft, forward)
}

/// The water aboard (kg) for a protocol volume `ml` from neutral, within the engine's reach.
fn ballast_kg(glider: &Glider, ml: f32) -> f64 {
    let (low, high) = glider.ballast_range;
    // Positive ml floats: less water aboard than at neutral.
    (glider.ballast_for(0.0) - f64::from(ml) * KG_PER_ML).clamp(low, high)
}

/// The pitch at which gravity's moment vanishes with the shifter at `shifter` m (the hull's
/// centre of gravity and the shifter's track lie below the centre of buoyancy).
fn balanced_pitch(glider: &Glider, shifter: f64) -> f64 {
    let low = glider.shifter_mass * glider.shifter_z + glider.hull_mass * glider.hull_cg_z;
    -(glider.shifter_mass * shifter).atan2(-low)
}

impl GliderHardware for SimGlider {
    fn set_shifter_target(&mut self, mm: f32) {
        self.manual_shifter_mm = mm;
    }

    fn set_pump_target(&mut self, ml: f32) {
        self.manual_pump_ml = ml;
    }

    fn set_roll_target(&mut self, deg: f32) {
        self.roll_deg = deg;
    }

    fn start_dive(&mut self, plan: &DivePlan) -> CommandResult {
        if !self.ready() {
            return CommandResult::Rejected;
        }
        self.abort_shift_mm = plan.ascent_shift_mm;
        self.roll_deg = plan.roll_deg;
        self.mode =
            Mode::Diving(Dive { plan: *plan, phase: Phase::Descending, cycle: 1, cycle_started_s: self.sample.t });
        CommandResult::Accepted
    }

    fn abort(&mut self) {
        self.mode = Mode::Aborted;
    }

    fn home_shifter(&mut self) -> CommandResult {
        if !(self.ready() || matches!(self.mode, Mode::Homing)) {
            return CommandResult::Rejected;
        }
        self.mode = Mode::Homing;
        CommandResult::Accepted
    }

    fn zero_depth(&mut self) -> CommandResult {
        // The plan turns on depth: re-zeroing in the middle of one would move the turn.
        if matches!(self.mode, Mode::Diving(_)) {
            return CommandResult::Rejected;
        }
        self.zero_pressure_pa = self.pressure_pa();
        CommandResult::Accepted
    }

    fn save_params(&mut self, image: &[u8]) -> CommandResult {
        // As the firmware: no write to the store while the dive controller runs.
        if matches!(self.mode, Mode::Diving(_) | Mode::Homing) {
            return CommandResult::Rejected;
        }
        self.saved_params = Some(image.to_vec());
        CommandResult::Accepted
    }
}

impl TelemetrySource for SimGlider {
    fn telemetry(&self) -> Telemetry {
        Telemetry {
            // The device's millisecond clock wraps after 49 days, as the protocol says.
            time_ms: (self.sample.t * 1000.0).round() as u64 as u32,
            depth_m: self.depth_m() as f32,
            pitch_deg: self.body.pitch.to_degrees() as f32,
            roll_deg: self.roll_deg,
            heading_deg: HEADING_DEG,
            shifter_mm: self.shifter_mm() as f32,
            pump_ml: self.pump_ml() as f32,
            battery_v: self.battery_v as f32,
            state: self.state(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan(depth_m: f32) -> DivePlan {
        DivePlan {
            depth_m,
            descent_pump_ml: -60.0,
            ascent_pump_ml: 60.0,
            descent_shift_mm: 110.0,
            ascent_shift_mm: 50.0,
            roll_deg: 0.0,
            cycles: 1,
            timeout_s: 180.0,
            surface_wait_s: 10.0,
            battery_min_v: 6.6,
            link_timeout_s: 0.0,
        }
    }

    #[test]
    fn idle_at_the_surface_stays_put() {
        let mut sim = SimGlider::paper_glider();
        sim.advance(30.0);
        let t = sim.telemetry();
        assert_eq!(t.state, GliderState::Idle);
        assert!(t.depth_m.abs() < 1e-6 && t.pitch_deg.abs() < 1e-6, "{t:?}");
        assert!((t.shifter_mm - 80.0).abs() < 1e-4 && t.pump_ml.abs() < 1e-4, "{t:?}");
        assert_eq!(t.time_ms, 30_000);
    }

    #[test]
    fn units_map_onto_the_model() {
        let glider = &SimGlider::paper_glider().glider;
        assert_eq!(shifter_m(glider, 80.0), 0.0);
        assert!((shifter_m(glider, 160.0) - 0.08).abs() < 1e-12);
        assert!((shifter_m(glider, 0.0) + 0.08).abs() < 1e-12);
        assert!((ballast_kg(glider, -100.0) - 0.1025).abs() < 1e-12, "100 ml in weighs 102.5 g");
        assert!((ballast_kg(glider, 150.0) + 0.15375).abs() < 1e-12, "the full reach fits the engine");
        assert!(balanced_pitch(glider, 0.01) < 0.0, "forward of centre: nose down");
    }

    #[test]
    fn a_dive_goes_down_and_comes_back() {
        let mut sim = SimGlider::paper_glider();
        assert_eq!(sim.start_dive(&plan(5.0)), CommandResult::Accepted);
        assert_eq!(sim.start_dive(&plan(5.0)), CommandResult::Rejected, "one dive at a time");
        let mut states = vec![sim.state()];
        let mut deepest: f64 = 0.0;
        let mut pitch_down: f64 = 0.0;
        for _ in 0..3000 {
            sim.advance(0.1);
            deepest = deepest.max(sim.depth_m());
            if sim.state() == GliderState::Descending {
                pitch_down = pitch_down.min(sim.body().pitch.to_degrees());
            }
            if states.last() != Some(&sim.state()) {
                states.push(sim.state());
            }
        }
        use GliderState::*;
        assert_eq!(states, [Descending, Pumping, Ascending, Surfaced, Idle]);
        assert!((5.0..6.5).contains(&deepest), "turned at 5 m: {deepest}");
        assert!(pitch_down < -10.0, "nose down on the way down: {pitch_down}");
        assert!(sim.depth_m() < 0.01);
    }
}
