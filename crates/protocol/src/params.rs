//! The parameter table: every setting a glider holds, with its unit, safe range and default.
//!
//! The table is part of the protocol: a parameter's index is its position in [`PARAMS`], and
//! changing the order, a name, a unit or a range bumps [`crate::PROTOCOL_VERSION`]. Both ends check
//! values against it ([`ParamSpec::check`]): the host before it sends a set, the device before it
//! applies one.
//!
//! Ranges marked "assumption" below are guesses from the paper's hardware (a Teensy, a stepper-driven
//! buoyancy engine of three plastic plungers, a stepper-driven mass shifter, a roll servo), not
//! measured values; revise them with the real glider, and bump the protocol version when you do.

use core::fmt;

/// One parameter: what it is, in which unit, and which values a glider accepts.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct ParamSpec {
    /// The parameter's name on the wire (at most [`PARAM_NAME_MAX`] bytes of ASCII).
    pub name: &'static str,
    /// Its unit, for display.
    pub unit: &'static str,
    /// The smallest accepted value.
    pub min: f32,
    /// The largest accepted value.
    pub max: f32,
    /// The value a freshly started glider holds.
    pub default: f32,
    /// Whether only whole numbers are accepted.
    pub integer: bool,
    /// Whether a set is refused whatever the value (the device reports it, nobody writes it).
    pub read_only: bool,
    /// One sentence for people: what the parameter does.
    pub description: &'static str,
}

/// The longest parameter name, in bytes (as MAVLink's 16-character `param_id`).
pub const PARAM_NAME_MAX: usize = 16;

/// Why a value is refused for a parameter.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub enum ParamError {
    /// The value is NaN.
    NotANumber,
    /// The value lies outside `min..=max` (an infinite value lands here too).
    OutOfRange {
        /// The smallest accepted value.
        min: f32,
        /// The largest accepted value.
        max: f32,
    },
    /// The parameter takes whole numbers only.
    NotInteger,
}

impl fmt::Display for ParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ParamError::NotANumber => write!(f, "it is not a number"),
            ParamError::OutOfRange { min, max } => write!(f, "it must be from {min} to {max}"),
            ParamError::NotInteger => write!(f, "it takes whole numbers only"),
        }
    }
}

impl core::error::Error for ParamError {}

impl ParamSpec {
    /// Accepts `value` if it is a number within `min..=max` (and whole, for integer parameters).
    /// Read-only is not checked here: that is a property of the set, not of the value.
    ///
    /// ```
    /// use glidewright_protocol::{param, ParamError};
    /// let shifter = param("shifter_mm").unwrap();
    /// assert_eq!(shifter.check(80.0), Ok(()));
    /// assert_eq!(shifter.check(161.0), Err(ParamError::OutOfRange { min: 0.0, max: 160.0 }));
    /// assert_eq!(shifter.check(f32::NAN), Err(ParamError::NotANumber));
    /// ```
    pub fn check(&self, value: f32) -> Result<(), ParamError> {
        if value.is_nan() {
            return Err(ParamError::NotANumber);
        }
        if !(self.min..=self.max).contains(&value) {
            return Err(ParamError::OutOfRange { min: self.min, max: self.max });
        }
        // The ranges are far below 2^31, so the cast cannot saturate here (core has no `fract`).
        if self.integer && value as i32 as f32 != value {
            return Err(ParamError::NotInteger);
        }
        Ok(())
    }
}

/// Indices of the parameters in [`PARAMS`], for code that names one (firmware, the device).
pub mod index {
    /// `firmware_version`
    pub const FIRMWARE_VERSION: u16 = 0;
    /// `shifter_mm`
    pub const SHIFTER_MM: u16 = 1;
    /// `shifter_trim_mm`
    pub const SHIFTER_TRIM_MM: u16 = 2;
    /// `pump_ml`
    pub const PUMP_ML: u16 = 3;
    /// `roll_deg`
    pub const ROLL_DEG: u16 = 4;
    /// `dive_depth_m`
    pub const DIVE_DEPTH_M: u16 = 5;
    /// `descent_pump_ml`
    pub const DESCENT_PUMP_ML: u16 = 6;
    /// `ascent_pump_ml`
    pub const ASCENT_PUMP_ML: u16 = 7;
    /// `descent_shift_mm`
    pub const DESCENT_SHIFT_MM: u16 = 8;
    /// `ascent_shift_mm`
    pub const ASCENT_SHIFT_MM: u16 = 9;
    /// `dive_cycles`
    pub const DIVE_CYCLES: u16 = 10;
    /// `dive_timeout_s`
    pub const DIVE_TIMEOUT_S: u16 = 11;
    /// `surface_wait_s`
    pub const SURFACE_WAIT_S: u16 = 12;
    /// `telemetry_hz`
    pub const TELEMETRY_HZ: u16 = 13;
    /// `battery_min_v`
    pub const BATTERY_MIN_V: u16 = 14;
    /// `link_timeout_s`
    pub const LINK_TIMEOUT_S: u16 = 15;
}

/// The travel of the mass shifter, in mm from the home end stop (given by the issue).
pub const SHIFTER_TRAVEL_MM: f32 = 160.0;

/// The buoyancy engine's reach either side of neutral, in ml. Assumption: three plastic plungers of
/// about 100 ml each, driven together and neutral at mid-stroke, give ±150 ml; that is about 0.65 %
/// of the displacement of the 1.1 m x 0.2 m ellipsoid (about 23 l), within the 0.5-1 % that small
/// gliders use.
pub const PUMP_REACH_ML: f32 = 150.0;

const fn spec(
    name: &'static str,
    unit: &'static str,
    (min, max, default): (f32, f32, f32),
    description: &'static str,
) -> ParamSpec {
    ParamSpec { name, unit, min, max, default, integer: false, read_only: false, description }
}

const fn integer(spec: ParamSpec) -> ParamSpec {
    ParamSpec { integer: true, ..spec }
}

const fn read_only(spec: ParamSpec) -> ParamSpec {
    ParamSpec { read_only: true, ..spec }
}

/// Every parameter, in index order (the index is the position here; see [`index`]).
pub const PARAMS: &[ParamSpec] = &[
    read_only(integer(spec(
        "firmware_version",
        "version",
        (0.0, 999_999.0, 0.0),
        "Firmware version as 10000 major + 100 minor + patch; the Hello carries the full string.",
    ))),
    spec(
        "shifter_mm",
        "mm",
        (0.0, SHIFTER_TRAVEL_MM, 80.0),
        "Mass shifter position while no dive runs, from the home end stop towards the nose.",
    ),
    spec(
        "shifter_trim_mm",
        "mm",
        (-20.0, 20.0, 0.0),
        "Offset added to every shifter position (manual and dive plan), clamped to the travel.",
    ),
    spec(
        "pump_ml",
        "ml",
        (-PUMP_REACH_ML, PUMP_REACH_ML, 0.0),
        "Buoyancy engine volume while no dive runs, relative to neutral; positive floats.",
    ),
    spec(
        "roll_deg",
        "deg",
        (-30.0, 30.0, 0.0),
        "Roll servo angle, positive rolls to starboard; also held during dives.",
    ),
    spec("dive_depth_m", "m", (1.0, 50.0, 2.0), "Depth at which a dive turns to ascend (pool tests: at most 50 m)."),
    spec(
        "descent_pump_ml",
        "ml",
        (-PUMP_REACH_ML, 0.0, -60.0),
        "Buoyancy engine volume during descent, relative to neutral.",
    ),
    spec(
        "ascent_pump_ml",
        "ml",
        (0.0, PUMP_REACH_ML, 60.0),
        "Buoyancy engine volume during ascent, relative to neutral.",
    ),
    spec(
        "descent_shift_mm",
        "mm",
        (0.0, SHIFTER_TRAVEL_MM, 110.0),
        "Mass shifter position during descent (forward of centre pitches the nose down).",
    ),
    spec(
        "ascent_shift_mm",
        "mm",
        (0.0, SHIFTER_TRAVEL_MM, 50.0),
        "Mass shifter position during ascent (aft of centre pitches the nose up).",
    ),
    integer(spec(
        "dive_cycles",
        "cycles",
        (1.0, 20.0, 1.0),
        "Number of descent-ascent cycles one start-dive command runs.",
    )),
    spec(
        "dive_timeout_s",
        "s",
        (10.0, 1800.0, 180.0),
        "Longest time for one cycle; past it the glider aborts and floats up.",
    ),
    spec("surface_wait_s", "s", (0.0, 600.0, 10.0), "Time spent at the surface between two cycles."),
    spec("telemetry_hz", "Hz", (0.0, 50.0, 5.0), "Telemetry frames per second; 0 stops the stream."),
    spec(
        "battery_min_v",
        "V",
        (0.0, 20.0, 6.6),
        "Battery voltage below which a running dive aborts (assumption: a 2S LiPo, 3.3 V a cell).",
    ),
    spec(
        "link_timeout_s",
        "s",
        (0.0, 600.0, 0.0),
        "Longest silence from the host during a dive before the glider aborts; 0: no check (untethered dives).",
    ),
];

/// The parameter called `name`, if there is one.
pub fn param(name: &str) -> Option<&'static ParamSpec> {
    PARAMS.iter().find(|spec| spec.name == name)
}

/// The index of the parameter called `name`, if there is one.
pub fn param_index(name: &str) -> Option<u16> {
    PARAMS.iter().position(|spec| spec.name == name).map(|i| i as u16)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn index_constants_match_the_table() {
        let named = [
            (index::FIRMWARE_VERSION, "firmware_version"),
            (index::SHIFTER_MM, "shifter_mm"),
            (index::SHIFTER_TRIM_MM, "shifter_trim_mm"),
            (index::PUMP_ML, "pump_ml"),
            (index::ROLL_DEG, "roll_deg"),
            (index::DIVE_DEPTH_M, "dive_depth_m"),
            (index::DESCENT_PUMP_ML, "descent_pump_ml"),
            (index::ASCENT_PUMP_ML, "ascent_pump_ml"),
            (index::DESCENT_SHIFT_MM, "descent_shift_mm"),
            (index::ASCENT_SHIFT_MM, "ascent_shift_mm"),
            (index::DIVE_CYCLES, "dive_cycles"),
            (index::DIVE_TIMEOUT_S, "dive_timeout_s"),
            (index::SURFACE_WAIT_S, "surface_wait_s"),
            (index::TELEMETRY_HZ, "telemetry_hz"),
            (index::BATTERY_MIN_V, "battery_min_v"),
            (index::LINK_TIMEOUT_S, "link_timeout_s"),
        ];
        assert_eq!(named.len(), PARAMS.len());
        for (i, name) in named {
            assert_eq!(PARAMS[i as usize].name, name);
        }
    }

    #[test]
    fn every_spec_is_sane() {
        for (i, spec) in PARAMS.iter().enumerate() {
            assert!(spec.name.len() <= PARAM_NAME_MAX && spec.name.is_ascii(), "{}", spec.name);
            assert!(PARAMS[..i].iter().all(|other| other.name != spec.name), "duplicate {}", spec.name);
            assert!(spec.min < spec.max, "{}", spec.name);
            assert_eq!(spec.check(spec.default), Ok(()), "default of {}", spec.name);
            assert!(!spec.unit.is_empty() && !spec.description.is_empty(), "{}", spec.name);
        }
    }

    #[test]
    fn check_refuses_what_it_should() {
        let cycles = PARAMS[index::DIVE_CYCLES as usize];
        assert_eq!(cycles.check(2.5), Err(ParamError::NotInteger));
        assert_eq!(cycles.check(3.0), Ok(()));
        let pump = PARAMS[index::PUMP_ML as usize];
        assert_eq!(pump.check(-150.0), Ok(()));
        assert_eq!(pump.check(150.0), Ok(()));
        assert!(pump.check(150.01).is_err());
        assert!(pump.check(f32::INFINITY).is_err());
        assert!(pump.check(f32::NEG_INFINITY).is_err());
        assert_eq!(pump.check(-f32::NAN), Err(ParamError::NotANumber));
        assert_eq!(param_index("roll_deg"), Some(index::ROLL_DEG));
        assert_eq!(param("no_such_thing"), None);
    }
}
