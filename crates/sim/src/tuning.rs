//! Between the designer and the glider: a design's steady-glide trim as the glider's parameters
//! ([`trim_setpoints`]), and what a recorded dive says of the glide ([`DiveLog`],
//! [`DiveLog::measured_glide`]), as the paper's pool tests report it.
//!
//! The unit conventions are the simulator's, which are the protocol's (`docs/protocol.md`):
//! `shifter_mm` is mm from the aft end stop, the centre of the stroke at half the travel (80 mm),
//! forward (larger) pitching the nose down; `pump_ml` is ml of sea water relative to neutral,
//! positive floats, so a net weight of `w` kg is `-w / KG_PER_ML` ml.

use glidewright_dynamics::Trim;
use glidewright_protocol::{param, GliderState, Telemetry, SHIFTER_TRAVEL_MM};
use serde::Serialize;

use crate::glider::KG_PER_ML;

/// Which way a glide goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Leg {
    /// Heavy, sinking: the dive plan's descent.
    Descent,
    /// Light, rising: the dive plan's ascent.
    Ascent,
}

/// One parameter value to send to the glider.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Setpoint {
    /// The parameter's name in the protocol's table.
    pub name: &'static str,
    /// The value, rounded to 0.1 of the unit.
    pub value: f32,
    /// The parameter's unit.
    pub unit: &'static str,
    /// Why the glider would refuse it (the table's check), if it would; it is not to be sent then.
    pub refused: Option<String>,
}

/// A trim as the glider's parameters.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TrimSetpoints {
    /// Descent for a positive net weight, ascent for a negative one.
    pub leg: Leg,
    /// The trim's shifter setpoint in protocol units.
    pub shifter_mm: f32,
    /// The trim's ballast in protocol units.
    pub pump_ml: f32,
    /// What to send: the manual setpoints (`shifter_mm`, `pump_ml`) and the dive plan's
    /// setpoints for the leg (`descent_shift_mm`, `descent_pump_ml` or the ascent pair).
    pub setpoints: Vec<Setpoint>,
    /// Whether every setpoint is within its parameter's range.
    pub sendable: bool,
    /// The trim they come from.
    pub trim: Trim,
}

fn round_tenth(x: f64) -> f32 {
    ((x * 10.0).round() / 10.0) as f32
}

/// The glider parameters that hold `trim`: its shifter position (m from the centre of buoyancy,
/// forward positive) on a track whose ends are `shifter_range` (m), and its net weight as a
/// volume in the buoyancy engine.
///
/// ```
/// use glidewright_dynamics::{trim, Glider, Hardware};
/// use glidewright_sim::{paper_hydrodynamics, trim_setpoints, Leg};
/// let glider = Glider::for_hull(0.012, 1.1, 1025.0, &Hardware::default());
/// let t = trim(&glider, &paper_hydrodynamics(), 8.0, 0.05).unwrap();
/// let s = trim_setpoints(&t, glider.shifter_range);
/// assert_eq!(s.leg, Leg::Descent);
/// assert!((s.pump_ml + 48.8).abs() < 0.05, "50 g heavy is 48.8 ml in: {}", s.pump_ml);
/// assert!(s.sendable);
/// ```
pub fn trim_setpoints(trim: &Trim, shifter_range: (f64, f64)) -> TrimSetpoints {
    let centre = 0.5 * (shifter_range.0 + shifter_range.1);
    let shifter_mm = round_tenth((trim.shifter - centre) * 1000.0 + 0.5 * f64::from(SHIFTER_TRAVEL_MM));
    let pump_ml = round_tenth(-trim.net_weight / KG_PER_ML);
    let leg = if trim.net_weight > 0.0 { Leg::Descent } else { Leg::Ascent };
    let (shift_name, pump_name) = match leg {
        Leg::Descent => ("descent_shift_mm", "descent_pump_ml"),
        Leg::Ascent => ("ascent_shift_mm", "ascent_pump_ml"),
    };
    let setpoints: Vec<Setpoint> =
        [("shifter_mm", shifter_mm), ("pump_ml", pump_ml), (shift_name, shifter_mm), (pump_name, pump_ml)]
            .into_iter()
            .map(|(name, value)| {
                let spec = param(name).expect("the tuning names are in the table");
                Setpoint {
                    name,
                    value,
                    unit: spec.unit,
                    refused: spec.check(value).err().map(|e| format!("{name} = {value} {}: {e}", spec.unit)),
                }
            })
            .collect();
    let sendable = setpoints.iter().all(|s| s.refused.is_none());
    TrimSetpoints { leg, shifter_mm, pump_ml, setpoints, sendable, trim: *trim }
}

/// What the measured glide is to be computed with.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MeasureOptions {
    /// The model's angle of attack (deg, its size is used: positive on the descent, negative on
    /// the ascent). The glide path is then the measured pitch less it, and the horizontal speed
    /// the vertical speed over the tangent of the path angle.
    pub aoa_deg: Option<f64>,
    /// The horizontal speed (m/s), measured by hand (a tape along the pool and a stopwatch, say);
    /// it takes the place of the model's when given.
    pub horizontal_speed: Option<f64>,
    /// The predicted L/D, reported beside the measured one.
    pub predicted_ld: Option<f64>,
}

/// Where a leg's horizontal speed comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum SpeedSource {
    /// The measured pitch less the model's angle of attack.
    Model,
    /// Entered by hand.
    Hand,
}

/// The glide measured over one leg of one cycle.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LegGlide {
    /// Descent or ascent.
    pub leg: Leg,
    /// The dive cycle, from 1.
    pub cycle: usize,
    /// The window the figures come from: seconds from the log's first sample.
    pub from_s: f64,
    /// Its end.
    pub to_s: f64,
    /// The samples in it.
    pub samples: usize,
    /// Whether the shifter and the engine had stopped moving over the window (else the glide
    /// was not steady and the figures are rough).
    pub steady: bool,
    /// Vertical speed, m/s (positive), the slope of a least-squares line through depth.
    pub vertical_speed: f64,
    /// Mean pitch from the IMU, deg (positive nose up).
    pub pitch_deg: f64,
    /// Its standard deviation over the window, deg.
    pub pitch_std_deg: f64,
    /// Horizontal speed, m/s, when one could be had.
    pub horizontal_speed: Option<f64>,
    /// Where it came from.
    pub horizontal_from: Option<SpeedSource>,
    /// The glide path's angle below (descent) or above (ascent) the horizontal, deg.
    pub glide_angle_deg: Option<f64>,
    /// Horizontal over vertical speed: distance gained per depth, the pool tests' L/D.
    pub effective_ld: Option<f64>,
    /// What limits the figures, in words.
    pub note: Option<String>,
}

/// What a recorded dive says of the glide.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MeasuredGlide {
    /// Every descent and ascent of the log, in order.
    pub legs: Vec<LegGlide>,
    /// The predicted L/D, as given.
    pub predicted_ld: Option<f64>,
    /// The mean effective L/D over the legs that have one.
    pub mean_effective_ld: Option<f64>,
}

/// Telemetry recorded during a dive, for a CSV file and the measured glide.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DiveLog {
    samples: Vec<Telemetry>,
}

/// The CSV header of [`DiveLog::csv`].
pub const CSV_HEADER: &str = "time_s,time_ms,depth_m,pitch_deg,roll_deg,heading_deg,shifter_mm,pump_ml,battery_v,state";

/// How far an actuator may still move over a window that counts as steady.
const SHIFTER_STEADY_MM: f32 = 0.5;
const PUMP_STEADY_ML: f32 = 1.0;
/// The share of a steady window dropped at its start, while the speed settles.
const SETTLE_SHARE: f64 = 0.25;
/// A path within this of the horizontal gives no usable horizontal speed (deg).
const FLAT_PATH_DEG: f64 = 1.0;

impl DiveLog {
    /// An empty log.
    pub fn new() -> DiveLog {
        DiveLog::default()
    }

    /// Adds a sample (in the order they arrived).
    pub fn push(&mut self, sample: Telemetry) {
        self.samples.push(sample);
    }

    /// The samples.
    pub fn samples(&self) -> &[Telemetry] {
        &self.samples
    }

    /// How many samples.
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// Seconds of sample `i` from the first (the device's clock, wrapping).
    fn time_s(&self, i: usize) -> f64 {
        f64::from(self.samples[i].time_ms.wrapping_sub(self.samples[0].time_ms)) / 1000.0
    }

    /// The log as CSV: [`CSV_HEADER`], then one row a sample (`time_s` from the first sample).
    pub fn csv(&self) -> String {
        let mut out = String::with_capacity(80 * (self.samples.len() + 1));
        out.push_str(CSV_HEADER);
        out.push('\n');
        for (i, t) in self.samples.iter().enumerate() {
            out.push_str(&format!(
                "{:.3},{},{},{},{},{},{},{},{},{}\n",
                self.time_s(i),
                t.time_ms,
                t.depth_m,
                t.pitch_deg,
                t.roll_deg,
                t.heading_deg,
                t.shifter_mm,
                t.pump_ml,
                t.battery_v,
                t.state.name()
            ));
        }
        out
    }

    /// The glide of every descent and ascent in the log: vertical speed from depth (a
    /// least-squares line over the steady part of the leg: after the shifter and the engine
    /// stopped moving, less a quarter for the speed to settle), pitch from the IMU, the
    /// horizontal speed by hand or from the model's angle of attack, and their ratio.
    pub fn measured_glide(&self, options: &MeasureOptions) -> MeasuredGlide {
        let mut legs = Vec::new();
        let (mut descents, mut ascents) = (0, 0);
        let mut i = 0;
        while i < self.samples.len() {
            let state = self.samples[i].state;
            let mut end = i + 1;
            while end < self.samples.len() && self.samples[end].state == state {
                end += 1;
            }
            let leg = match state {
                GliderState::Descending => {
                    descents += 1;
                    Some((Leg::Descent, descents))
                }
                GliderState::Ascending => {
                    ascents += 1;
                    Some((Leg::Ascent, ascents))
                }
                _ => None,
            };
            if let Some((leg, cycle)) = leg {
                if let Some(glide) = self.leg_glide(leg, cycle, i..end, options) {
                    legs.push(glide);
                }
            }
            i = end;
        }
        let lds: Vec<f64> = legs.iter().filter_map(|l| l.effective_ld).collect();
        let mean_effective_ld = (!lds.is_empty()).then(|| lds.iter().sum::<f64>() / lds.len() as f64);
        MeasuredGlide { legs, predicted_ld: options.predicted_ld, mean_effective_ld }
    }

    fn leg_glide(
        &self,
        leg: Leg,
        cycle: usize,
        run: core::ops::Range<usize>,
        options: &MeasureOptions,
    ) -> Option<LegGlide> {
        if run.len() < 3 {
            return None;
        }
        let last = self.samples[run.end - 1];
        // The steady part: from the first sample after which neither actuator moves any more.
        let mut start = run.end - 1;
        while start > run.start {
            let s = self.samples[start - 1];
            if (s.shifter_mm - last.shifter_mm).abs() > SHIFTER_STEADY_MM
                || (s.pump_ml - last.pump_ml).abs() > PUMP_STEADY_ML
            {
                break;
            }
            start -= 1;
        }
        let mut steady = run.end - start >= 3;
        let mut notes = Vec::new();
        if !steady {
            // The actuators moved all leg long: take its second half, and say so.
            start = run.start + run.len() / 2;
            notes.push("the shifter or the engine was still moving: not a steady glide, the figures are rough");
        }
        let settle = self.time_s(start) + SETTLE_SHARE * (self.time_s(run.end - 1) - self.time_s(start));
        while start < run.end - 3 && self.time_s(start) < settle {
            start += 1;
        }
        let window = start..run.end;
        let n = window.len() as f64;
        let ts: Vec<f64> = window.clone().map(|i| self.time_s(i)).collect();
        let depths: Vec<f64> = window.clone().map(|i| f64::from(self.samples[i].depth_m)).collect();
        let pitches: Vec<f64> = window.clone().map(|i| f64::from(self.samples[i].pitch_deg)).collect();
        let t_mean = ts.iter().sum::<f64>() / n;
        let d_mean = depths.iter().sum::<f64>() / n;
        let var_t: f64 = ts.iter().map(|t| (t - t_mean).powi(2)).sum();
        if var_t <= 0.0 {
            return None; // Every sample at one instant: nothing to fit.
        }
        let slope = ts.iter().zip(&depths).map(|(t, d)| (t - t_mean) * (d - d_mean)).sum::<f64>() / var_t;
        let pitch_deg = pitches.iter().sum::<f64>() / n;
        let pitch_std_deg = (pitches.iter().map(|p| (p - pitch_deg).powi(2)).sum::<f64>() / n).sqrt();
        // Depth grows on a descent, falls on an ascent.
        let vertical = match leg {
            Leg::Descent => slope,
            Leg::Ascent => -slope,
        };
        if !(vertical.is_finite() && pitch_deg.is_finite()) {
            // A glider's telemetry can carry NaN (a sensor read failing): say so, not "steady".
            steady = false;
            notes.push("a depth or pitch reading in this leg is not a number: its figures are not usable");
        } else if vertical <= 0.0 {
            steady = false;
            notes.push("the depth went the wrong way for this leg");
        }
        let vertical_speed = vertical.abs();
        let (mut horizontal_speed, mut horizontal_from, mut glide_angle_deg) = (None, None, None);
        if let Some(speed) = options.horizontal_speed.filter(|s| s.is_finite() && *s > 0.0) {
            horizontal_speed = Some(speed);
            horizontal_from = Some(SpeedSource::Hand);
            glide_angle_deg = Some(vertical_speed.atan2(speed).to_degrees());
        } else if let Some(aoa) = options.aoa_deg.filter(|a| a.is_finite()) {
            // Pitch = path + AoA; the AoA is positive going down, negative coming up.
            let path_deg = match leg {
                Leg::Descent => -(pitch_deg - aoa.abs()),
                Leg::Ascent => pitch_deg + aoa.abs(),
            };
            if path_deg > FLAT_PATH_DEG && path_deg < 90.0 {
                horizontal_speed = Some(vertical_speed / path_deg.to_radians().tan());
                horizontal_from = Some(SpeedSource::Model);
                glide_angle_deg = Some(path_deg);
            } else {
                notes.push("the measured pitch is within the model's angle of attack of level: enter the horizontal speed by hand");
            }
        } else {
            notes.push("no angle of attack or horizontal speed given: no horizontal speed");
        }
        let effective_ld = horizontal_speed.filter(|_| vertical_speed > 1e-6).map(|h| h / vertical_speed);
        Some(LegGlide {
            leg,
            cycle,
            from_s: self.time_s(start),
            to_s: self.time_s(run.end - 1),
            samples: window.len(),
            steady,
            vertical_speed,
            pitch_deg,
            pitch_std_deg,
            horizontal_speed,
            horizontal_from,
            glide_angle_deg,
            effective_ld,
            note: (!notes.is_empty()).then(|| notes.join("; ")),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{paper_hydrodynamics, SimGlider};
    use glidewright_dynamics::{trim, Glider, Hardware};
    use glidewright_protocol::{DivePlan, GliderHardware, TelemetrySource};

    fn sample(time_ms: u32, depth_m: f32, pitch_deg: f32, state: GliderState) -> Telemetry {
        Telemetry {
            time_ms,
            depth_m,
            pitch_deg,
            roll_deg: 0.0,
            heading_deg: 0.0,
            shifter_mm: 110.0,
            pump_ml: -60.0,
            battery_v: 8.0,
            state,
        }
    }

    #[test]
    fn setpoints_follow_the_protocol_conventions() {
        let glider = Glider::for_hull(0.012, 1.1, 1025.0, &Hardware::default());
        let down = trim(&glider, &paper_hydrodynamics(), 8.0, 0.05).unwrap();
        let s = trim_setpoints(&down, glider.shifter_range);
        assert_eq!(s.leg, Leg::Descent);
        assert!(s.shifter_mm > 80.0, "nose down: shifter forward of centre, {}", s.shifter_mm);
        assert!((s.shifter_mm - (80.0 + 1000.0 * down.shifter) as f32).abs() <= 0.05);
        let names: Vec<&str> = s.setpoints.iter().map(|p| p.name).collect();
        assert_eq!(names, ["shifter_mm", "pump_ml", "descent_shift_mm", "descent_pump_ml"]);
        let up = trim(&glider, &paper_hydrodynamics(), -8.0, -0.05).unwrap();
        let s = trim_setpoints(&up, glider.shifter_range);
        assert_eq!(s.leg, Leg::Ascent);
        assert!(s.pump_ml > 48.0 && s.shifter_mm < 80.0, "{s:?}");
        assert_eq!(s.setpoints[3].name, "ascent_pump_ml");
        // Too light for a descent parameter, too heavy for the engine: refused, not sendable.
        let heavy = Trim { net_weight: 0.2, ..down };
        let s = trim_setpoints(&heavy, glider.shifter_range);
        assert!(!s.sendable);
        assert!(s.setpoints[1].refused.as_deref().unwrap().contains("it must be from -150 to 150"), "{s:?}");
    }

    #[test]
    fn the_csv_has_a_row_a_sample() {
        let mut log = DiveLog::new();
        log.push(sample(u32::MAX - 99, 0.0, 0.0, GliderState::Idle));
        log.push(sample(100, 0.25, -20.0, GliderState::Descending));
        let csv = log.csv();
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines[0], CSV_HEADER);
        assert_eq!(lines.len(), 3);
        assert!(lines[2].starts_with("0.200,100,0.25,-20,"), "wrapping clock: {}", lines[2]);
        assert!(lines[2].ends_with(",descending"));
    }

    #[test]
    fn a_synthetic_descent_gives_its_speeds() {
        // 0.1 m/s down at -20 deg pitch for 20 s, 5 Hz; AoA 5 deg (pitch = path + AoA): the
        // path is 25 deg down, L/D cot 25.
        let log_at = |pitch_deg: f32| {
            let mut log = DiveLog::new();
            for i in 0..100 {
                log.push(sample(i * 200, 0.02 * i as f32, pitch_deg, GliderState::Descending));
            }
            log
        };
        let log = log_at(-20.0);
        let m =
            log.measured_glide(&MeasureOptions { aoa_deg: Some(5.0), horizontal_speed: None, predicted_ld: Some(2.0) });
        assert_eq!(m.legs.len(), 1);
        let leg = &m.legs[0];
        assert!(leg.steady && leg.note.is_none(), "{leg:?}");
        assert!((leg.vertical_speed - 0.1).abs() < 1e-6, "{leg:?}");
        assert!((leg.glide_angle_deg.unwrap() - 25.0).abs() < 1e-9);
        let ld = 1.0 / 25f64.to_radians().tan();
        assert!((leg.effective_ld.unwrap() - ld).abs() < 1e-5, "{leg:?}");
        assert_eq!(m.predicted_ld, Some(2.0));
        // By hand: 0.3 m/s along the pool is L/D 3.
        let m = log.measured_glide(&MeasureOptions { horizontal_speed: Some(0.3), ..MeasureOptions::default() });
        assert_eq!(m.legs[0].horizontal_from, Some(SpeedSource::Hand));
        assert!((m.legs[0].effective_ld.unwrap() - 3.0).abs() < 1e-5);
        // A nose-up pitch as large as the AoA on the way down gives no model speed, and says why.
        let m = log_at(5.0).measured_glide(&MeasureOptions { aoa_deg: Some(5.0), ..MeasureOptions::default() });
        assert!(m.legs[0].effective_ld.is_none() && m.legs[0].note.as_deref().unwrap().contains("by hand"));
        // A NaN depth from a failing sensor is not a steady glide, and the note says why.
        let mut log = log_at(-20.0);
        log.push(sample(100 * 200, f32::NAN, -20.0, GliderState::Descending));
        let leg = &log.measured_glide(&MeasureOptions { aoa_deg: Some(5.0), ..MeasureOptions::default() }).legs[0];
        assert!(!leg.steady && leg.note.as_deref().unwrap().contains("not a number"), "{leg:?}");
    }

    /// The simulator knows the truth: its model's speeds. A deep dive measured from telemetry
    /// alone (depth, pitch) and the model's AoA gives the simulator's own L/D.
    #[test]
    fn the_measured_glide_of_a_simulated_dive_is_the_simulators() {
        let mut sim = SimGlider::paper_glider();
        let plan = DivePlan {
            depth_m: 40.0,
            descent_pump_ml: -60.0,
            ascent_pump_ml: 60.0,
            descent_shift_mm: 110.0,
            ascent_shift_mm: 50.0,
            roll_deg: 0.0,
            cycles: 1,
            timeout_s: 1800.0,
            surface_wait_s: 5.0,
            battery_min_v: 6.0,
            link_timeout_s: 0.0,
        };
        assert_eq!(sim.start_dive(&plan), glidewright_protocol::CommandResult::Accepted);
        let mut log = DiveLog::new();
        let mut truth = Vec::new();
        for _ in 0..20_000 {
            sim.advance(0.2);
            log.push(sim.telemetry());
            if sim.state() == GliderState::Descending {
                let s = sim.sample();
                truth.push((s.aoa_deg, s.vx / -s.vz));
            }
            if sim.state() == GliderState::Surfaced {
                break;
            }
        }
        let (aoa, true_ld) = *truth.last().unwrap();
        let m = log.measured_glide(&MeasureOptions { aoa_deg: Some(aoa), ..MeasureOptions::default() });
        let descent = m.legs.iter().find(|l| l.leg == Leg::Descent).unwrap();
        assert!(descent.steady, "{descent:?}");
        let ld = descent.effective_ld.unwrap();
        println!("descent at AoA {aoa:.2} deg: measured L/D {ld:.3}, the model's {true_ld:.3}; {descent:?}");
        assert!((ld - true_ld).abs() < 0.05 * true_ld, "measured L/D {ld:.3}, the model's {true_ld:.3}: {descent:?}");
        assert!(m.legs.iter().any(|l| l.leg == Leg::Ascent), "{m:?}");
    }
}
