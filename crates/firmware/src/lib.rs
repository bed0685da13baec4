//! The glider's own side of the link: firmware for the paper's hardware, as a library every board
//! runs (`crates/firmware/boards`: the Teensy 4.1, and QEMU's Cortex-M7 for the tests).
//!
//! Owns the glider's behaviour: the protocol's device end on a serial port ([`Firmware`], over
//! `glidewright-protocol`'s [`Device`](glidewright_protocol::Device)), the dive plan as a state
//! machine ([`dive`]), the two lead-screw axes with step counting, homing and acceleration
//! limits ([`axis`]), the roll servo's pulse, depth from the pressure sensor, and the safety
//! rules: every setpoint clamped to the protocol's ranges at the actuator too, an abort (and a
//! dive's timeout, a low battery, a silent host past `link_timeout_s`, the hull's rated depth, a
//! pressure sensor that stops answering) drives to full buoyancy with the shifter at the ascent
//! position; parameters are written to the board's [`ParamStore`] only on the save command and
//! loaded at boot. [`mod@bench`] is a plant model behind the same pins, for tests and the emulator.
//!
//! **Boundaries:** `#![no_std]` with `alloc` (the protocol crate's frames and parameter strings
//! are `Vec`s and `String`s; one code base for host, browser and glider is worth a small heap,
//! and the boards give it a fixed one). No clock, no interrupts, no registers: a board passes
//! the time into [`Firmware::tick`] and owns the watchdog, which it feeds after every tick so
//! that a loop that hangs resets the glider. The hardware is reached only through embedded-hal
//! 1.0 traits (`OutputPin`/`InputPin` for the step/dir drivers and home switches,
//! `SetDutyCycle` for the servo), `embedded-io` for the serial port (embedded-hal 1.0 moved serial
//! there), and this crate's [`Sensors`] and [`ParamStore`], which a board implements over its own
//! drivers. It may not depend on a board crate, on `std`, or on the lab's crates.
//!
//! Written here rather than taken: the step generation (a trapezoidal profile counted in the
//! control loop). The crates that do it (`stepper`, `accelstepper`) are on embedded-hal 0.2 or
//! drive one motor through a timer of their own; this loop drives two axes from one tick.
#![cfg_attr(not(test), no_std)]
#![forbid(unsafe_code)]

extern crate alloc;

pub mod axis;
pub mod bench;
pub mod dive;
mod glider;
pub mod sensors;

pub use axis::{Axis, AxisConfig, AxisStatus, Motor, StepDir};
pub use dive::{AbortReason, DiveController, Inputs, Mode, Phase};
pub use glider::{
    servo_duty, BootLoad, Firmware, FirmwareStats, Hardware, ParamStore, Readings, Sensors, ServoConfig, CAPABILITIES,
    FIRMWARE_VERSION, MAX_BYTES_PER_TICK, PAPER_GLIDER, PA_PER_M,
};
pub use glidewright_protocol::{Capabilities, SAVED_MAGIC};
