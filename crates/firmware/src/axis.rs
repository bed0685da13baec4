//! A lead-screw axis driven by a stepper: the mass shifter and the buoyancy engine's plungers.
//!
//! The axis counts its own steps from the home switch (open loop, as a step/dir driver has no
//! encoder), moves to a target with a trapezoidal speed profile (the acceleration limit keeps
//! the stepper from losing steps under the 0.8 kg battery), and finds home by creeping towards
//! the switch.

use embedded_hal::delay::DelayNs;
use embedded_hal::digital::{InputPin, OutputPin};

/// The geometry and speed limits of one axis, in its own unit (mm for the shifter, ml for the
/// engine).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisConfig {
    /// Motor steps (microsteps included) per unit of travel.
    pub steps_per_unit: f32,
    /// The travel from the home switch, in units: targets are clamped to `0..=travel`.
    pub travel: f32,
    /// Top speed, units per second.
    pub max_speed: f32,
    /// Acceleration and deceleration, units per second squared.
    pub accel: f32,
    /// Speed while looking for the home switch, units per second.
    pub homing_speed: f32,
}

impl AxisConfig {
    /// Steps per unit from the drive train: a motor of `steps_per_rev` full steps, driven at
    /// `microsteps`, on a lead screw that moves `lead_mm` a turn, with `units_per_mm` of the
    /// axis's unit per mm of nut travel (1 for the shifter; the plungers' ml per mm for the engine).
    pub const fn steps_per_unit(steps_per_rev: u32, microsteps: u32, lead_mm: f32, units_per_mm: f32) -> f32 {
        (steps_per_rev * microsteps) as f32 / lead_mm / units_per_mm
    }

    /// The position in steps of `units`, clamped to the travel (a NaN goes home).
    pub fn steps(&self, units: f32) -> i32 {
        let clamped = if units.is_nan() { 0.0 } else { units.clamp(0.0, self.travel) };
        round_to_i32(clamped * self.steps_per_unit)
    }
}

/// `x` to the nearest whole number (core has no `round` without std).
fn round_to_i32(x: f32) -> i32 {
    if x >= 0.0 {
        (x + 0.5) as i32
    } else {
        (x - 0.5) as i32
    }
}

/// One step pulse at a time, and the home switch: what an axis needs of its motor driver.
pub trait Motor {
    /// One step towards larger positions (`forward`) or towards home.
    fn step(&mut self, forward: bool);
    /// Whether the home switch is pressed.
    fn at_home(&mut self) -> bool;
}

/// A step/dir stepper driver (A4988, DRV8825, TMC2209 in step/dir mode) with a normally open
/// home switch pulled up, over embedded-hal pins, and a delay for the driver's timing.
pub struct StepDir<STEP, DIR, HOME, DELAY> {
    step: STEP,
    dir: DIR,
    home: HOME,
    delay: DELAY,
    forward: Option<bool>,
}

/// The slowest common driver's minimum (the DRV8825: 1.9 µs high, 1.9 µs low, 650 ns from DIR
/// to STEP), with a margin: 2 µs for each.
const PULSE_NS: u32 = 2_000;

impl<STEP: OutputPin, DIR: OutputPin, HOME: InputPin, DELAY: DelayNs> StepDir<STEP, DIR, HOME, DELAY> {
    /// The driver on these pins: `dir` high moves away from home, the switch reads low when
    /// pressed; `delay` times the pulses (a few µs each, busy-waited).
    pub fn new(step: STEP, dir: DIR, home: HOME, delay: DELAY) -> Self {
        StepDir { step, dir, home, delay, forward: None }
    }
}

impl<STEP: OutputPin, DIR: OutputPin, HOME: InputPin, DELAY: DelayNs> Motor for StepDir<STEP, DIR, HOME, DELAY> {
    fn step(&mut self, forward: bool) {
        // Pin errors are dropped: the GPIO of the boards here cannot fail, and there is nothing
        // better to do mid-move than to carry on counting.
        if self.forward != Some(forward) {
            let _ = if forward { self.dir.set_high() } else { self.dir.set_low() };
            self.forward = Some(forward);
            self.delay.delay_ns(PULSE_NS);
        }
        let _ = self.step.set_high();
        self.delay.delay_ns(PULSE_NS);
        let _ = self.step.set_low();
        self.delay.delay_ns(PULSE_NS);
    }

    fn at_home(&mut self) -> bool {
        self.home.is_low().unwrap_or(false)
    }
}

/// Where an axis is in its moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AxisStatus {
    /// Never homed since power-up: its position is unknown and it does not move to targets.
    Unhomed,
    /// Creeping towards the home switch.
    Homing,
    /// Homing gave up: the switch did not close within the travel and a fifth (a broken
    /// switch or a jammed axis). Nothing moves until the next homing.
    HomingFailed,
    /// Homed; moving to its target or holding it.
    Ready,
}

/// An axis on a [`Motor`], positioned in steps from its home switch.
pub struct Axis<M> {
    motor: M,
    config: AxisConfig,
    status: AxisStatus,
    position: i32,
    target: i32,
    /// Signed speed, steps per second (positive away from home).
    speed: f32,
    /// Fractions of a step carried to the next tick (at most one either way).
    carry: f32,
    /// Steps taken in the present homing.
    homing_steps: i32,
}

/// Steps one axis may emit in one tick at most, and the longest tick the profile integrates: a
/// stalled loop (a flash write) delays the move, it never turns into a burst of steps.
const MAX_STEPS_PER_TICK: i32 = 64;
const MAX_TICK_S: f32 = 0.005;

impl<M: Motor> Axis<M> {
    /// An axis that still has to find home.
    pub fn new(motor: M, config: AxisConfig) -> Self {
        Axis {
            motor,
            config,
            status: AxisStatus::Unhomed,
            position: 0,
            target: 0,
            speed: 0.0,
            carry: 0.0,
            homing_steps: 0,
        }
    }

    /// Starts looking for the home switch.
    pub fn home(&mut self) {
        self.status = AxisStatus::Homing;
        self.speed = 0.0;
        self.carry = 0.0;
        self.homing_steps = 0;
    }

    /// Where to go, in units (clamped to the travel).
    pub fn set_target(&mut self, units: f32) {
        self.target = self.config.steps(units);
    }

    /// The target, in units.
    pub fn target(&self) -> f32 {
        self.target as f32 / self.config.steps_per_unit
    }

    /// The position counted since home, in units.
    pub fn position(&self) -> f32 {
        self.position as f32 / self.config.steps_per_unit
    }

    /// The position in steps.
    pub fn position_steps(&self) -> i32 {
        self.position
    }

    /// Homed, unhomed or homing.
    pub fn status(&self) -> AxisStatus {
        self.status
    }

    /// Homed, at its target and stopped.
    pub fn arrived(&self) -> bool {
        self.status == AxisStatus::Ready && self.position == self.target && self.speed == 0.0
    }

    /// Lets `dt_s` pass (at most 5 ms of it: a stalled loop delays the move) and emits the steps
    /// the profile asks for, at most 64.
    pub fn tick(&mut self, dt_s: f32) {
        if dt_s.is_nan() || dt_s <= 0.0 {
            return;
        }
        let dt_s = dt_s.min(MAX_TICK_S);
        match self.status {
            AxisStatus::Unhomed | AxisStatus::HomingFailed => {}
            AxisStatus::Homing => self.tick_homing(dt_s),
            AxisStatus::Ready => self.tick_move(dt_s),
        }
    }

    fn tick_homing(&mut self, dt_s: f32) {
        if self.motor.at_home() {
            self.status = AxisStatus::Ready;
            self.position = 0;
            self.speed = 0.0;
            self.carry = 0.0;
            return;
        }
        if self.homing_steps as f32 > 1.2 * self.config.travel * self.config.steps_per_unit {
            self.status = AxisStatus::HomingFailed;
            return;
        }
        self.carry += self.config.homing_speed * self.config.steps_per_unit * dt_s;
        let steps = (self.carry as i32).min(MAX_STEPS_PER_TICK);
        self.carry = (self.carry - steps as f32).min(1.0);
        for _ in 0..steps {
            if self.motor.at_home() {
                break;
            }
            self.motor.step(false);
            self.position -= 1;
            self.homing_steps += 1;
        }
    }

    fn tick_move(&mut self, dt_s: f32) {
        let to_go = (self.target - self.position) as f32;
        let max_speed = self.config.max_speed * self.config.steps_per_unit;
        let accel = self.config.accel * self.config.steps_per_unit;
        if to_go == 0.0 && self.speed.abs() <= accel * dt_s {
            self.speed = 0.0;
            self.carry = 0.0;
            return;
        }
        // The speed at which braking at `accel` stops exactly at the target; moving away from
        // it (a new target behind), the axis brakes first, runs on while it does, and comes back.
        let braking = sqrt(2.0 * accel * to_go.abs());
        let wanted = if to_go == 0.0 { 0.0 } else { to_go.signum() * braking.min(max_speed) };
        self.speed += (wanted - self.speed).clamp(-accel * dt_s, accel * dt_s);
        self.carry += self.speed * dt_s;
        let mut steps = self.carry as i32;
        let heading_for_target = to_go != 0.0 && (steps > 0) == (to_go > 0.0);
        if heading_for_target && steps.unsigned_abs() as f32 >= to_go.abs() {
            // Landing on the target: it arrives at the speed of braking over its last step.
            steps = to_go as i32;
            self.speed = 0.0;
            self.carry = 0.0;
        }
        let travel = self.config.steps(self.config.travel);
        steps = steps.clamp(-self.position, travel - self.position).clamp(-MAX_STEPS_PER_TICK, MAX_STEPS_PER_TICK);
        self.carry = (self.carry - steps as f32).clamp(-1.0, 1.0);
        for _ in 0..steps.unsigned_abs() {
            self.motor.step(steps > 0);
        }
        self.position += steps;
    }

    /// The motor driver, for a board's own checks.
    pub fn motor(&self) -> &M {
        &self.motor
    }
}

/// Square root by Newton's method: core has no `sqrt` without std, and a few iterations from
/// a good start are exact enough for a speed profile.
fn sqrt(x: f32) -> f32 {
    if x <= 0.0 {
        return 0.0;
    }
    // The bit trick's start is within 4 %; three Newton steps bring it to float precision.
    let mut y = f32::from_bits((x.to_bits() >> 1) + 0x1FC0_0000);
    for _ in 0..3 {
        y = 0.5 * (y + x / y);
    }
    y
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A motor on a track whose home switch is at `home_at` steps.
    struct Track {
        at: i32,
        home_at: i32,
        steps: u32,
    }

    impl Motor for Track {
        fn step(&mut self, forward: bool) {
            self.at += if forward { 1 } else { -1 };
            self.steps += 1;
        }
        fn at_home(&mut self) -> bool {
            self.at <= self.home_at
        }
    }

    const SHIFTER: AxisConfig = AxisConfig {
        steps_per_unit: AxisConfig::steps_per_unit(200, 8, 8.0, 1.0),
        travel: 160.0,
        max_speed: 20.0,
        accel: 50.0,
        homing_speed: 10.0,
    };

    #[test]
    fn steps_come_from_the_drive_train() {
        assert_eq!(SHIFTER.steps_per_unit, 200.0, "1600 microsteps a turn on an 8 mm lead");
        // Three plungers of 7.5 ml per mm on a 2 mm lead: 800 steps a mm, 106.7 a ml.
        assert!((AxisConfig::steps_per_unit(200, 8, 2.0, 7.5) - 106.666_67).abs() < 1e-3);
        assert_eq!(SHIFTER.steps(80.0), 16_000);
        assert_eq!(SHIFTER.steps(-5.0), 0, "clamped to home");
        assert_eq!(SHIFTER.steps(400.0), 32_000, "clamped to the travel");
        assert_eq!(SHIFTER.steps(f32::NAN), 0);
    }

    #[test]
    fn homing_finds_the_switch_and_a_move_stops_on_its_target() {
        let mut axis = Axis::new(Track { at: 3_000, home_at: 0, steps: 0 }, SHIFTER);
        axis.set_target(100.0);
        for _ in 0..100 {
            axis.tick(0.001);
        }
        assert_eq!(axis.motor().steps, 0, "an unhomed axis does not move");
        axis.home();
        let mut ms = 0;
        while axis.status() != AxisStatus::Ready {
            axis.tick(0.001);
            ms += 1;
            assert!(ms < 10_000);
        }
        // 3000 steps = 15 mm at 10 mm/s: 1.5 s.
        assert!((1_490..=1_520).contains(&ms), "homed in {ms} ms");
        assert_eq!(axis.motor().at, 0);
        assert_eq!(axis.position(), 0.0);
        let mut ms = 0;
        let mut top_speed: f32 = 0.0;
        let mut last = 0;
        while !axis.arrived() {
            axis.tick(0.001);
            top_speed = top_speed.max((axis.position_steps() - last) as f32 * 1000.0 / SHIFTER.steps_per_unit);
            last = axis.position_steps();
            ms += 1;
            assert!(ms < 20_000);
        }
        assert_eq!(axis.motor().at, 20_000, "on target, no step lost or overshot");
        assert_eq!(axis.position(), 100.0);
        // 100 mm at 20 mm/s with 0.4 s ramps at each end: 5.4 s.
        assert!((5_350..=5_500).contains(&ms), "took {ms} ms");
        assert!(top_speed <= 20.0 + 0.2, "top speed {top_speed} mm/s");
    }

    /// A homed shifter two seconds into a move to the far end: at full speed.
    fn cruising() -> Axis<Track> {
        let mut axis = Axis::new(Track { at: 0, home_at: 0, steps: 0 }, SHIFTER);
        axis.home();
        axis.tick(0.001);
        axis.set_target(160.0);
        for _ in 0..2_000 {
            axis.tick(0.001);
        }
        axis
    }

    #[test]
    fn a_reversal_brakes_first_and_lands_exactly() {
        let mut axis = cruising();
        let before = axis.position();
        axis.set_target(10.0);
        let (mut furthest, mut last, mut last_step) = (before, axis.position_steps(), None::<i32>);
        let mut worst_jerk = 0;
        for _ in 0..20_000 {
            axis.tick(0.001);
            furthest = furthest.max(axis.position());
            let step = axis.position_steps() - last;
            if let Some(previous) = last_step {
                worst_jerk = worst_jerk.max((step - previous).abs());
            }
            (last, last_step) = (axis.position_steps(), Some(step));
        }
        // At 20 mm/s and 50 mm/s^2 braking takes 4 mm: it runs on that far, then comes back.
        let overrun = furthest - before;
        assert!((3.8..=4.1).contains(&overrun), "ran on {overrun} mm");
        // 50 mm/s^2 is 0.01 steps a millisecond more each millisecond: never a jump of two.
        assert!(worst_jerk <= 1, "the steps per tick jumped by {worst_jerk}");
        assert!(axis.arrived());
        assert_eq!(axis.motor().at, 2_000);
    }

    #[test]
    fn a_stalled_loop_delays_the_move_without_a_burst() {
        let mut axis = cruising();
        let before = axis.motor().steps;
        axis.tick(0.5); // a flash write stalled the loop for half a second
        let during = axis.motor().steps - before;
        assert!(during <= 21, "{during} steps for the stalled tick: at most 5 ms at 4000 steps/s");
        let after = axis.motor().steps;
        axis.tick(0.001);
        assert!(axis.motor().steps - after <= 5, "no burst after the stall");
    }

    #[test]
    fn homing_gives_up_when_the_switch_never_closes() {
        let mut axis = Axis::new(Track { at: 0, home_at: -1_000_000, steps: 0 }, SHIFTER);
        axis.home();
        for _ in 0..30_000 {
            axis.tick(0.001);
        }
        assert_eq!(axis.status(), AxisStatus::HomingFailed);
        // 1.2 travels: 192 mm of steps.
        assert!(axis.motor().steps <= 38_500, "{} steps", axis.motor().steps);
        axis.set_target(50.0);
        let steps = axis.motor().steps;
        axis.tick(0.001);
        assert_eq!(axis.motor().steps, steps, "a failed axis does not move");
    }

    #[test]
    fn square_roots_are_close() {
        for x in [1e-4_f32, 0.5, 2.0, 1e3, 6.4e7] {
            let s = sqrt(x);
            assert!((s * s - x).abs() <= 1e-4 * x, "{x}: {s}");
        }
        assert_eq!(sqrt(0.0), 0.0);
        assert_eq!(sqrt(-1.0), 0.0);
    }
}
