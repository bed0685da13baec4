//! Dive cycles: descend, pump at depth, ascend, pump near the surface, repeat.

use serde::{Deserialize, Serialize};

use crate::model::{Glider, Hydrodynamics, G};
use crate::motion::{simulate, Controls, SimOptions, Simulation, State};
use crate::trim::{trim, Trim, TrimError};

/// A saw-tooth mission.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DivePlan {
    /// Depth where the glider turns up (m).
    pub depth: f64,
    /// Depth where it turns down again (m).
    pub surface: f64,
    /// Number of down-and-up cycles.
    pub cycles: usize,
    /// Angle of attack of the descent (deg); the ascent flies its mirror.
    pub aoa_deg: f64,
    /// Net weight of the descent (kg); the ascent pumps to its negative.
    pub net_weight: f64,
}

/// What a mission achieved.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DiveReport {
    /// Trim of the descent.
    pub descent: Trim,
    /// Trim of the ascent.
    pub ascent: Trim,
    /// Cycles completed.
    pub cycles_done: usize,
    /// Horizontal distance (m).
    pub distance_m: f64,
    /// Mission time (s).
    pub duration_s: f64,
    /// Energy the pump spent (J).
    pub pump_energy_j: f64,
    /// Simulated pump energy per km of horizontal travel (J).
    pub energy_per_km_j: f64,
    /// The appendix's steady-glide figure for the same glider,
    /// `1000 m0 g (D/L) / eta_g`: what the simulation approaches as transients shrink.
    pub appendix_energy_per_km_j: f64,
    /// The run itself.
    pub simulation: Simulation,
}

/// Flies `plan` from rest at the surface depth, trimmed for the descent.
pub fn dive(
    glider: &Glider,
    hydro: &dyn Hydrodynamics,
    plan: &DivePlan,
    options: &SimOptions,
) -> Result<DiveReport, TrimError> {
    let descent = trim(glider, hydro, plan.aoa_deg, plan.net_weight.abs())?;
    let ascent = trim(glider, hydro, -plan.aoa_deg, -plan.net_weight.abs())?;
    let down = Controls { shifter: descent.shifter, ballast: descent.ballast };
    let up = Controls { shifter: ascent.shifter, ballast: ascent.ballast };
    let start = State::at_rest(plan.surface, descent.pitch_deg.to_radians(), descent.shifter, descent.ballast);
    let (mut descending, mut cycles_done, mut end) = (true, 0, None);
    let simulation = simulate(glider, hydro, start, options, |s| {
        if descending && s.depth >= plan.depth {
            descending = false;
        } else if !descending && s.depth <= plan.surface {
            cycles_done += 1;
            descending = true;
            if cycles_done == plan.cycles {
                end = Some(*s);
                return None;
            }
        }
        Some(if descending { down } else { up })
    });
    let last = end.unwrap_or(*simulation.samples.last().expect("a run has samples"));
    let distance = last.x;
    let eta = options.pump_efficiency;
    Ok(DiveReport {
        descent,
        ascent,
        cycles_done,
        distance_m: distance,
        duration_s: last.t,
        pump_energy_j: last.pump_energy_j,
        energy_per_km_j: if distance > 0.0 { 1000.0 * last.pump_energy_j / distance } else { f64::INFINITY },
        appendix_energy_per_km_j: 1000.0 * plan.net_weight.abs() * G * (descent.vz / descent.vx).abs() / eta,
        simulation,
    })
}
