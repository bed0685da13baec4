//! A test bench for the firmware without a glider: a plant model of the hull, shifter and engine
//! behind embedded-hal pins, a serial pipe and a parameter store in RAM. The emulated board
//! (`boards/qemu`) runs the firmware on this plant, and so do the host tests.
//!
//! The plant is a **bench stand-in**, first order and vertical only, not the dynamics model of
//! `glidewright-dynamics` (which is `std`, f64, and would not fit the emulated board's loop):
//! the steps the firmware sends move the shifter and the plungers; the engine's volume sets a
//! sink or climb rate (0.005 m/s per ml from neutral, reached with a 2 s lag), the shifter a
//! pitch (0.4 deg per mm from the centre, nose down forward, 1 s lag); the surface holds it up.
//! Enough for the dive plan to run through every state in seconds at pool depths.

use alloc::collections::VecDeque;
use alloc::vec::Vec;
use core::cell::RefCell;
use core::convert::Infallible;

use embedded_hal::digital::{ErrorType as PinErrorType, InputPin, OutputPin};
use embedded_hal::pwm::{ErrorType as PwmErrorType, SetDutyCycle};
use glidewright_protocol::{PUMP_REACH_ML, SHIFTER_TRAVEL_MM};

use crate::glider::{Hardware, ParamStore, Readings, Sensors, PA_PER_M};

/// Air pressure at the surface (Pa).
pub const ATMOSPHERE_PA: f32 = 101_325.0;
const SINK_M_S_PER_ML: f32 = 0.005;
const SINK_LAG_S: f32 = 2.0;
const PITCH_DEG_PER_MM: f32 = 0.4;
const PITCH_LAG_S: f32 = 1.0;
/// A charged 2S LiPo, drained a little by every step.
const BATTERY_FULL_V: f32 = 8.2;
const DRAIN_V_PER_STEP: f32 = 2e-8;

/// The glider on the bench: where its actuators are (in motor steps from their end stops) and
/// how it moves.
#[derive(Clone, Debug, PartialEq)]
pub struct Plant {
    hardware: Hardware,
    /// Shifter steps from its aft end stop, where the home switch is.
    shifter_steps: i32,
    shifter_forward: bool,
    /// Engine steps from its full-buoyancy end stop, where its home switch is.
    pump_steps: i32,
    pump_forward: bool,
    /// The servo's pulse, µs.
    servo_us: f32,
    depth_m: f32,
    /// Sink rate, m/s (positive down).
    sink_m_s: f32,
    pitch_deg: f32,
    battery_v: f32,
    /// Steps received, both axes.
    steps: u64,
    /// The pressure sensor answers (a test makes it fail).
    pub pressure_ok: bool,
}

impl Plant {
    /// A glider afloat at rest with its actuators wherever power-off left them (`shifter_mm`,
    /// `pump_ml`): the firmware has to home them.
    pub fn new(hardware: Hardware, shifter_mm: f32, pump_ml: f32) -> Plant {
        Plant {
            hardware,
            shifter_steps: (shifter_mm * hardware.shifter.steps_per_unit) as i32,
            shifter_forward: true,
            pump_steps: ((PUMP_REACH_ML - pump_ml) * hardware.pump.steps_per_unit) as i32,
            pump_forward: true,
            servo_us: hardware.servo.centre_us,
            depth_m: 0.0,
            sink_m_s: 0.0,
            pitch_deg: 0.0,
            battery_v: BATTERY_FULL_V,
            steps: 0,
            pressure_ok: true,
        }
    }

    /// Lets `dt_s` pass.
    pub fn advance(&mut self, dt_s: f32) {
        if dt_s.is_nan() || dt_s <= 0.0 {
            return;
        }
        let sink_target = -self.pump_ml() * SINK_M_S_PER_ML;
        self.sink_m_s += (sink_target - self.sink_m_s) * (dt_s / SINK_LAG_S).min(1.0);
        self.depth_m += self.sink_m_s * dt_s;
        if self.depth_m <= 0.0 {
            // Afloat: the surface holds it.
            self.depth_m = 0.0;
            self.sink_m_s = self.sink_m_s.max(0.0);
        }
        let pitch_target = -(self.shifter_mm() - SHIFTER_TRAVEL_MM / 2.0) * PITCH_DEG_PER_MM;
        self.pitch_deg += (pitch_target - self.pitch_deg) * (dt_s / PITCH_LAG_S).min(1.0);
    }

    /// The shifter's true position, mm from the aft end stop.
    pub fn shifter_mm(&self) -> f32 {
        self.shifter_steps as f32 / self.hardware.shifter.steps_per_unit
    }

    /// The engine's true volume, ml from neutral (positive floats).
    pub fn pump_ml(&self) -> f32 {
        PUMP_REACH_ML - self.pump_steps as f32 / self.hardware.pump.steps_per_unit
    }

    /// The servo's roll, deg.
    pub fn roll_deg(&self) -> f32 {
        (self.servo_us - self.hardware.servo.centre_us) / self.hardware.servo.us_per_deg
    }

    /// Depth below the surface (m).
    pub fn depth_m(&self) -> f32 {
        self.depth_m
    }

    /// Steps received on both axes.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Puts the battery at `volts`.
    pub fn set_battery(&mut self, volts: f32) {
        self.battery_v = volts;
    }

    fn step(&mut self, axis: BenchAxis) {
        self.steps += 1;
        self.battery_v -= DRAIN_V_PER_STEP;
        let (steps, forward) = match axis {
            BenchAxis::Shifter => (&mut self.shifter_steps, self.shifter_forward),
            BenchAxis::Pump => (&mut self.pump_steps, self.pump_forward),
        };
        // The end stop at 0 is hard: a motor driven into it skips.
        *steps = (*steps + if forward { 1 } else { -1 }).max(0);
    }
}

/// A delay that returns at once: the plant counts rising edges and has no pulse timing to meet.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoDelay;

impl embedded_hal::delay::DelayNs for NoDelay {
    fn delay_ns(&mut self, _ns: u32) {}
}

/// Which axis a bench pin belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BenchAxis {
    /// The mass shifter.
    Shifter,
    /// The buoyancy engine.
    Pump,
}

/// A step, dir or home-switch pin of one axis, wired to the plant.
pub struct BenchPin<'a> {
    plant: &'a RefCell<Plant>,
    axis: BenchAxis,
    role: PinRole,
    high: bool,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum PinRole {
    Step,
    Dir,
    Home,
}

impl<'a> BenchPin<'a> {
    /// The step, dir and home pins of `axis`, in that order.
    pub fn axis(plant: &'a RefCell<Plant>, axis: BenchAxis) -> (BenchPin<'a>, BenchPin<'a>, BenchPin<'a>) {
        let pin = |role| BenchPin { plant, axis, role, high: false };
        (pin(PinRole::Step), pin(PinRole::Dir), pin(PinRole::Home))
    }
}

impl PinErrorType for BenchPin<'_> {
    type Error = Infallible;
}

impl OutputPin for BenchPin<'_> {
    fn set_low(&mut self) -> Result<(), Infallible> {
        if self.role == PinRole::Dir {
            self.set_dir(false);
        }
        self.high = false;
        Ok(())
    }

    fn set_high(&mut self) -> Result<(), Infallible> {
        match self.role {
            // A driver steps on the rising edge.
            PinRole::Step if !self.high => self.plant.borrow_mut().step(self.axis),
            PinRole::Dir => self.set_dir(true),
            _ => {}
        }
        self.high = true;
        Ok(())
    }
}

impl BenchPin<'_> {
    fn set_dir(&self, forward: bool) {
        let mut plant = self.plant.borrow_mut();
        match self.axis {
            BenchAxis::Shifter => plant.shifter_forward = forward,
            BenchAxis::Pump => plant.pump_forward = forward,
        }
    }
}

impl InputPin for BenchPin<'_> {
    fn is_high(&mut self) -> Result<bool, Infallible> {
        self.is_low().map(|low| !low)
    }

    /// The home switch closes (reads low) at the end stop.
    fn is_low(&mut self) -> Result<bool, Infallible> {
        let plant = self.plant.borrow();
        let steps = match self.axis {
            BenchAxis::Shifter => plant.shifter_steps,
            BenchAxis::Pump => plant.pump_steps,
        };
        Ok(self.role == PinRole::Home && steps <= 0)
    }
}

/// The roll servo's PWM channel, one count a microsecond.
pub struct BenchServo<'a> {
    plant: &'a RefCell<Plant>,
}

impl<'a> BenchServo<'a> {
    /// The servo wired to `plant`.
    pub fn new(plant: &'a RefCell<Plant>) -> Self {
        BenchServo { plant }
    }
}

impl PwmErrorType for BenchServo<'_> {
    type Error = Infallible;
}

impl SetDutyCycle for BenchServo<'_> {
    fn max_duty_cycle(&self) -> u16 {
        self.plant.borrow().hardware.servo.period_us as u16
    }

    fn set_duty_cycle(&mut self, duty: u16) -> Result<(), Infallible> {
        self.plant.borrow_mut().servo_us = f32::from(duty);
        Ok(())
    }
}

/// The pressure sensor, the IMU and the battery monitor, reading the plant.
pub struct BenchSensors<'a> {
    plant: &'a RefCell<Plant>,
}

impl<'a> BenchSensors<'a> {
    /// The sensors on `plant`.
    pub fn new(plant: &'a RefCell<Plant>) -> Self {
        BenchSensors { plant }
    }
}

impl Sensors for BenchSensors<'_> {
    fn read(&mut self, _now_ms: u32) -> Readings {
        let plant = self.plant.borrow();
        Readings {
            pressure_pa: plant.pressure_ok.then(|| ATMOSPHERE_PA + PA_PER_M * plant.depth_m),
            attitude: Some([plant.pitch_deg, plant.roll_deg(), 0.0]),
            battery_v: plant.battery_v,
        }
    }
}

/// A parameter store in RAM (what survives a reboot of the firmware, not of the bench).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct MemoryStore {
    /// The image saved last.
    pub image: Option<Vec<u8>>,
}

impl ParamStore for &RefCell<MemoryStore> {
    fn load(&mut self) -> Option<Vec<u8>> {
        self.borrow().image.clone()
    }

    fn save(&mut self, image: &[u8]) -> bool {
        self.borrow_mut().image = Some(image.to_vec());
        true
    }
}

/// A serial port as two byte queues: what the host wrote (`to_device`) and what the firmware
/// wrote (`to_host`).
#[derive(Clone, Debug, Default)]
pub struct Pipe {
    /// Bytes for the firmware to read.
    pub to_device: VecDeque<u8>,
    /// Bytes the firmware wrote.
    pub to_host: Vec<u8>,
}

impl embedded_io::ErrorType for Pipe {
    type Error = Infallible;
}

impl embedded_io::Read for Pipe {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, Infallible> {
        let n = buf.len().min(self.to_device.len());
        for (slot, byte) in buf.iter_mut().zip(self.to_device.drain(..n)) {
            *slot = byte;
        }
        Ok(n)
    }
}

impl embedded_io::ReadReady for Pipe {
    fn read_ready(&mut self) -> Result<bool, Infallible> {
        Ok(!self.to_device.is_empty())
    }
}

impl embedded_io::Write for Pipe {
    fn write(&mut self, buf: &[u8]) -> Result<usize, Infallible> {
        self.to_host.extend_from_slice(buf);
        Ok(buf.len())
    }

    fn flush(&mut self) -> Result<(), Infallible> {
        Ok(())
    }
}
