//! The firmware's main loop: the protocol's [`Device`] on a serial port, the dive controller,
//! the two axes, the roll servo, the sensors and the parameter store, one [`Firmware::tick`] a
//! millisecond.

use alloc::collections::VecDeque;
use alloc::vec::Vec;

use embedded_hal::pwm::SetDutyCycle;
use embedded_io::{Read, ReadReady, Write};
use glidewright_protocol::{
    Capabilities, CommandResult, Device, DivePlan, GliderHardware, SavedLoad, SavedParamsError, Telemetry,
    TelemetrySource, PUMP_REACH_ML, SHIFTER_TRAVEL_MM,
};

use crate::axis::{Axis, AxisConfig, AxisStatus, Motor};
use crate::dive::{AbortReason, DiveController, Inputs, Mode};

/// What the firmware says it runs, in its Hello (and in the `firmware_version` parameter).
pub const FIRMWARE_VERSION: &str = env!("CARGO_PKG_VERSION");

/// What the paper's glider has, to this firmware: every piece of its hardware but the SD card.
pub const CAPABILITIES: Capabilities = Capabilities(
    Capabilities::BUOYANCY_ENGINE.0
        | Capabilities::MASS_SHIFTER.0
        | Capabilities::ROLL_SERVO.0
        | Capabilities::IMU.0
        | Capabilities::PRESSURE_SENSOR.0
        | Capabilities::PARAM_STORAGE.0,
);

/// Sea water's weight per metre of depth (Pa/m): 1025 kg/m^3 at 9.81 m/s^2.
pub const PA_PER_M: f32 = 1025.0 * 9.81;

/// The roll servo's pulse: centre and slope (hobby servos take 1-2 ms pulses every 20 ms).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ServoConfig {
    /// The pulse at 0 deg, µs.
    pub centre_us: f32,
    /// µs of pulse per degree of roll.
    pub us_per_deg: f32,
    /// The PWM period, µs.
    pub period_us: f32,
}

/// The glider's drive trains and limits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hardware {
    /// The mass shifter, in mm from its home switch at the aft end.
    pub shifter: AxisConfig,
    /// The buoyancy engine, in ml from its home switch at full buoyancy (+150 ml): a homing
    /// engine floats the glider.
    pub pump: AxisConfig,
    /// The roll servo.
    pub servo: ServoConfig,
    /// The hull's rated depth; deeper, any dive is aborted (m).
    pub max_depth_m: f32,
    /// What the board has of the glider's hardware, said in the Hello (a board without a
    /// parameter store leaves out [`Capabilities::PARAM_STORAGE`], and the host sends it no save).
    pub capabilities: Capabilities,
}

/// The paper's glider as the issue describes it. **Assumptions** where the paper gives no
/// figure: NEMA 17 steppers (200 steps a turn) at 8 microsteps; the shifter's 0.8 kg on an 8 mm
/// lead screw (200 steps/mm), 20 mm/s, 50 mm/s^2; the engine's three plungers 7.5 ml per mm of
/// their 2 mm lead screw (106.7 steps/ml), 10 ml/s (30 s end to end); a servo of 10 µs/deg;
/// a hull rated to 60 m, 10 m past the deepest `dive_depth_m`.
pub const PAPER_GLIDER: Hardware = Hardware {
    shifter: AxisConfig {
        steps_per_unit: AxisConfig::steps_per_unit(200, 8, 8.0, 1.0),
        travel: SHIFTER_TRAVEL_MM,
        max_speed: 20.0,
        accel: 50.0,
        homing_speed: 10.0,
    },
    pump: AxisConfig {
        steps_per_unit: AxisConfig::steps_per_unit(200, 8, 2.0, 7.5),
        travel: 2.0 * PUMP_REACH_ML,
        max_speed: 10.0,
        accel: 20.0,
        homing_speed: 10.0,
    },
    servo: ServoConfig { centre_us: 1500.0, us_per_deg: 10.0, period_us: 20_000.0 },
    max_depth_m: 60.0,
    capabilities: CAPABILITIES,
};

/// One set of sensor readings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Readings {
    /// Absolute pressure (Pa), `None` when the sensor did not answer.
    pub pressure_pa: Option<f32>,
    /// Pitch, roll and heading (deg), `None` when the IMU did not answer.
    pub attitude: Option<[f32; 3]>,
    /// Battery voltage (V).
    pub battery_v: f32,
}

/// The board's sensors: the pressure sensor, the IMU and the battery monitor.
pub trait Sensors {
    /// The readings at `now_ms`: called every tick, so drivers poll their conversions here
    /// ([`crate::sensors`]) and must not wait.
    fn read(&mut self, now_ms: u32) -> Readings;
}

/// The board's non-volatile memory for the parameters (EEPROM, flash, or the emulator's file).
pub trait ParamStore {
    /// The image saved last, if any.
    fn load(&mut self) -> Option<Vec<u8>>;
    /// Writes `image`; `false` when the memory refused it.
    fn save(&mut self, image: &[u8]) -> bool;
}

/// The pulse width for `deg` of roll, as a duty cycle of `max_duty`.
pub fn servo_duty(config: &ServoConfig, deg: f32, max_duty: u16) -> u16 {
    let deg = if deg.is_nan() { 0.0 } else { deg.clamp(-30.0, 30.0) };
    let pulse_us = config.centre_us + deg * config.us_per_deg;
    (pulse_us / config.period_us * f32::from(max_duty)) as u16
}

/// Everything the device end drives: the protocol's [`GliderHardware`] and [`TelemetrySource`].
struct Rig<SH, PU, SV, SEN, ST> {
    hardware: Hardware,
    shifter: Axis<SH>,
    pump: Axis<PU>,
    servo: SV,
    sensors: SEN,
    store: ST,
    dive: DiveController,
    /// The manual setpoints (shifter mm with trim, engine ml) for when no dive runs.
    manual: (f32, f32),
    readings: Readings,
    /// The pressure taken as depth 0: the first reading after boot (the glider boots at the
    /// surface), or the zero-depth command's; none until the sensor has answered.
    zero_pa: Option<f32>,
    now_ms: u32,
    host_silent_ms: u32,
    saves: u32,
}

impl<SH: Motor, PU: Motor, SV: SetDutyCycle, SEN: Sensors, ST: ParamStore> Rig<SH, PU, SV, SEN, ST> {
    fn depth_m(&self) -> Option<f32> {
        Some((self.readings.pressure_pa? - self.zero_pa?) / PA_PER_M)
    }

    fn inputs(&self) -> Inputs {
        Inputs {
            now_ms: self.now_ms,
            depth_m: self.depth_m(),
            battery_v: self.readings.battery_v,
            arrived: self.shifter.arrived() && self.pump.arrived(),
            homed: self.shifter.status() == AxisStatus::Ready && self.pump.status() == AxisStatus::Ready,
            homing: self.shifter.status() == AxisStatus::Homing || self.pump.status() == AxisStatus::Homing,
            host_silent_ms: self.host_silent_ms,
        }
    }

    fn home(&mut self) -> CommandResult {
        let result = self.dive.home(self.depth_m());
        if result == CommandResult::Accepted {
            self.shifter.home();
            self.pump.home();
        }
        result
    }

    /// Moves the axes to what the dive controller asks for now, and lets `dt_s` pass on them.
    fn drive(&mut self, dt_s: f32) {
        if let Some((shift_mm, pump_ml)) = self.dive.targets(self.manual) {
            self.shifter.set_target(shift_mm);
            self.pump.set_target(PUMP_REACH_ML - pump_ml);
        }
        self.shifter.tick(dt_s);
        self.pump.tick(dt_s);
    }
}

impl<SH: Motor, PU: Motor, SV: SetDutyCycle, SEN: Sensors, ST: ParamStore> GliderHardware for Rig<SH, PU, SV, SEN, ST> {
    // The device refuses values outside the table's ranges; the clamps here are the second
    // line, at the actuator, so no path (a future command, a loaded image) can drive past an
    // end stop.
    fn set_shifter_target(&mut self, mm: f32) {
        if !mm.is_nan() {
            self.manual.0 = mm.clamp(0.0, SHIFTER_TRAVEL_MM);
        }
    }

    fn set_pump_target(&mut self, ml: f32) {
        if !ml.is_nan() {
            self.manual.1 = ml.clamp(-PUMP_REACH_ML, PUMP_REACH_ML);
        }
    }

    fn set_roll_target(&mut self, deg: f32) {
        let duty = servo_duty(&self.hardware.servo, deg, self.servo.max_duty_cycle());
        let _ = self.servo.set_duty_cycle(duty);
    }

    fn start_dive(&mut self, plan: &DivePlan) -> CommandResult {
        // Never blind: no depth (no reading yet, or no zero), no dive.
        if self.depth_m().is_none() {
            return CommandResult::Rejected;
        }
        let result = self.dive.start(plan, &self.inputs());
        if result == CommandResult::Accepted {
            self.set_roll_target(plan.roll_deg);
        }
        result
    }

    fn abort(&mut self) {
        self.dive.abort(AbortReason::Command, self.manual.0);
    }

    fn home_shifter(&mut self) -> CommandResult {
        self.home()
    }

    /// Only at rest at the surface: zeroing an aborted glider still at depth would make it
    /// read 0 m there, let a dive start from depth and shift the rated-depth check.
    fn zero_depth(&mut self) -> CommandResult {
        let at_surface = self.depth_m().is_none_or(|d| d <= crate::dive::SURFACE_DEPTH_M);
        let at_rest = match self.dive.mode() {
            Mode::Idle | Mode::Homing => true,
            Mode::Aborted { .. } => at_surface,
            Mode::Diving { .. } => false,
        };
        match (at_rest, self.readings.pressure_pa) {
            (true, Some(pa)) => {
                self.zero_pa = Some(pa);
                CommandResult::Accepted
            }
            _ => CommandResult::Rejected,
        }
    }

    fn save_params(&mut self, image: &[u8]) -> CommandResult {
        // A flash write stalls the loop for milliseconds: never while a dive runs.
        if matches!(self.dive.mode(), Mode::Diving { .. }) {
            return CommandResult::Rejected;
        }
        if self.store.save(image) {
            self.saves += 1;
            CommandResult::Accepted
        } else {
            CommandResult::Rejected
        }
    }
}

impl<SH: Motor, PU: Motor, SV: SetDutyCycle, SEN: Sensors, ST: ParamStore> TelemetrySource
    for Rig<SH, PU, SV, SEN, ST>
{
    fn telemetry(&self) -> Telemetry {
        let [pitch_deg, roll_deg, heading_deg] = self.readings.attitude.unwrap_or([f32::NAN; 3]);
        Telemetry {
            time_ms: self.now_ms,
            depth_m: self.depth_m().unwrap_or(f32::NAN),
            pitch_deg,
            roll_deg,
            heading_deg,
            // Unknown (NaN) until homed: the steps counted while homing say nothing of where it is.
            shifter_mm: homed_position(&self.shifter),
            pump_ml: PUMP_REACH_ML - homed_position(&self.pump),
            battery_v: self.readings.battery_v,
            state: self.dive.state(),
        }
    }
}

fn homed_position<M: Motor>(axis: &Axis<M>) -> f32 {
    if axis.status() == AxisStatus::Ready {
        axis.position()
    } else {
        f32::NAN
    }
}

/// Counters for the log.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FirmwareStats {
    /// Ticks run.
    pub ticks: u32,
    /// Bytes read from the serial port.
    pub bytes_in: u32,
    /// Bytes written to it.
    pub bytes_out: u32,
    /// Saves written to the parameter store.
    pub saves: u32,
    /// Frames dropped because the outbox was full.
    pub frames_dropped: u32,
}

/// Bytes written to the port per tick at most: a USB full-speed packet a millisecond (64 kB/s,
/// five times a 115200-baud UART), so the whole parameter list (about 500 bytes) leaves over a
/// few ticks instead of stalling one.
pub const MAX_BYTES_PER_TICK: usize = 64;
/// Bytes waiting to be written at most (a second of the fastest telemetry and a parameter list).
const MAX_OUTBOX_BYTES: usize = 4096;

/// What booting took from the parameter store.
pub type BootLoad = Option<Result<SavedLoad, SavedParamsError>>;

/// The whole firmware over a board's parts: call [`Firmware::tick`] about once a millisecond.
pub struct Firmware<SER, SH, PU, SV, SEN, ST> {
    serial: SER,
    device: Device,
    rig: Rig<SH, PU, SV, SEN, ST>,
    last_tick_ms: Option<u32>,
    last_heard_ms: u32,
    frames_seen: u32,
    /// Frames encoded and not yet written.
    outbox: VecDeque<u8>,
    stats: FirmwareStats,
    boot_load: BootLoad,
}

impl<SER, SH, PU, SV, SEN, ST> Firmware<SER, SH, PU, SV, SEN, ST>
where
    SER: Read + ReadReady + Write,
    SH: Motor,
    PU: Motor,
    SV: SetDutyCycle,
    SEN: Sensors,
    ST: ParamStore,
{
    /// Boots: loads the saved parameters (the defaults if none, or if the image is damaged or of
    /// another table), drives the setpoints, and homes both axes. `version` goes in the Hello
    /// (a board adds its name: `0.1.0-qemu`).
    #[allow(clippy::too_many_arguments)] // One argument per part of the board, each named.
    pub fn boot(
        version: &str,
        hardware: Hardware,
        serial: SER,
        shifter: SH,
        pump: PU,
        servo: SV,
        mut sensors: SEN,
        mut store: ST,
    ) -> Self {
        let mut device = Device::new(version, hardware.capabilities);
        let boot_load = store.load().map(|image| device.load_saved(&image));
        let readings = sensors.read(0);
        let mut rig = Rig {
            hardware,
            shifter: Axis::new(shifter, hardware.shifter),
            pump: Axis::new(pump, hardware.pump),
            servo,
            sensors,
            store,
            dive: DiveController::new(hardware.max_depth_m),
            manual: (SHIFTER_TRAVEL_MM / 2.0, 0.0),
            // Boots at the surface: the first reading is depth zero until a zero-depth command.
            zero_pa: readings.pressure_pa,
            readings,
            now_ms: 0,
            host_silent_ms: 0,
            saves: 0,
        };
        device.drive_setpoints(&mut rig);
        rig.home();
        Firmware {
            serial,
            device,
            rig,
            last_tick_ms: None,
            last_heard_ms: 0,
            frames_seen: 0,
            outbox: VecDeque::new(),
            stats: FirmwareStats::default(),
            boot_load,
        }
    }

    /// One turn of the control loop at `now_ms` (the board's millisecond clock, wrapping): read
    /// what the host sent, sense, run the dive controller and its safety checks, step the axes,
    /// and write the answers and telemetry.
    pub fn tick(&mut self, now_ms: u32) {
        let dt_s = self.last_tick_ms.map_or(0.0, |last| now_ms.wrapping_sub(last) as f32 / 1000.0);
        self.last_tick_ms = Some(now_ms);
        self.rig.now_ms = now_ms;
        self.rig.readings = self.rig.sensors.read(now_ms);
        if self.rig.zero_pa.is_none() {
            self.rig.zero_pa = self.rig.readings.pressure_pa;
        }
        let mut buf = [0u8; 64];
        while self.serial.read_ready().unwrap_or(false) {
            match self.serial.read(&mut buf) {
                Ok(0) | Err(_) => break,
                Ok(n) => {
                    self.stats.bytes_in += n as u32;
                    self.device.receive(&buf[..n], &mut self.rig);
                }
            }
        }
        let frames = self.device.stats().frames_received;
        if frames != self.frames_seen {
            self.frames_seen = frames;
            self.last_heard_ms = now_ms;
        }
        self.rig.host_silent_ms = now_ms.wrapping_sub(self.last_heard_ms);
        let inputs = self.rig.inputs();
        self.rig.dive.update(&inputs);
        self.rig.drive(dt_s);
        for frame in self.device.poll(now_ms, &self.rig) {
            if self.outbox.len() + frame.len() <= MAX_OUTBOX_BYTES {
                self.outbox.extend(frame);
            } else {
                // Nobody reads the port (or far too slowly): a whole frame is dropped, never a
                // part of one, and the host's retries cover what mattered.
                self.stats.frames_dropped += 1;
            }
        }
        self.write_some();
        self.stats.ticks += 1;
        self.stats.saves = self.rig.saves;
    }

    /// Writes at most [`MAX_BYTES_PER_TICK`] of the outbox, as far as the port takes them.
    fn write_some(&mut self) {
        let (front, back) = self.outbox.as_slices();
        let chunk = if front.is_empty() { back } else { front };
        let chunk = &chunk[..chunk.len().min(MAX_BYTES_PER_TICK)];
        if chunk.is_empty() {
            return;
        }
        if let Ok(n) = self.serial.write(chunk) {
            self.outbox.drain(..n);
            self.stats.bytes_out += n as u32;
        }
        let _ = self.serial.flush();
    }

    /// The protocol's device end (parameters, counters).
    pub fn device(&self) -> &Device {
        &self.device
    }

    /// The dive controller (its mode, the latest abort's reason).
    pub fn dive(&self) -> &DiveController {
        &self.rig.dive
    }

    /// The telemetry sample of now.
    pub fn telemetry(&self) -> Telemetry {
        self.rig.telemetry()
    }

    /// Loop counters.
    pub fn stats(&self) -> FirmwareStats {
        self.stats
    }

    /// What the boot took from the parameter store (`None`: it held nothing).
    pub fn boot_load(&self) -> &BootLoad {
        &self.boot_load
    }

    /// The serial port, for a board's own use (a host test reads what the firmware wrote).
    pub fn serial_mut(&mut self) -> &mut SER {
        &mut self.serial
    }
}
