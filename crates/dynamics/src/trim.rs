//! Steady-glide trim: the shifter position and ballast that hold a target angle of attack.

use serde::{Deserialize, Serialize};

use crate::model::{Glider, Hydrodynamics, G};
use crate::motion::{simulate, Controls, SimOptions, Simulation, State};

/// A steady glide and the setpoints that hold it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Trim {
    /// Angle of attack (deg).
    pub aoa_deg: f64,
    /// Path angle from the horizontal (deg; negative descending). `tan` of it is `-D/L`
    /// for a descent: the appendix's `tan(theta) = Cd / Cl`.
    pub glide_angle_deg: f64,
    /// Pitch (deg).
    pub pitch_deg: f64,
    /// Speed (m/s): the appendix's `v^2 = m0 g / sqrt(D^2 + L^2)` per unit speed squared.
    pub speed: f64,
    /// Horizontal and vertical velocity (m/s, up positive).
    pub vx: f64,
    /// Vertical velocity (m/s, up positive).
    pub vz: f64,
    /// Shifter setpoint (m).
    pub shifter: f64,
    /// Ballast setpoint (kg).
    pub ballast: f64,
    /// Net weight (kg).
    pub net_weight: f64,
}

/// The steady glide's forces, as the classroom view draws and says them: the net weight (the
/// only thing that drives a glider with no propeller) against lift, normal to the path, and drag,
/// along it. In the steady glide they cancel, so lift = W cos(theta) and drag = W sin(theta)
/// with theta the glide angle: tan(theta) = D / L.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ForceBalance {
    /// |net weight| x g (N): down when heavier than the water, up when lighter.
    pub net_weight_n: f64,
    /// Lift (N).
    pub lift_n: f64,
    /// Drag (N).
    pub drag_n: f64,
    /// Glide angle from the horizontal, unsigned (deg).
    pub glide_angle_deg: f64,
    /// Heavier than the water: it sinks (else it rises).
    pub sinks: bool,
    /// The path points down.
    pub descends: bool,
    /// The balance has it flying tail first (the path more than 90 degrees from the nose's way):
    /// the forces allow it, no glider flies it. A sinking glide needs a positive angle of
    /// attack, a rising one a negative.
    pub tail_first: bool,
    /// Drag over lift: tan of the glide angle, how steep it glides.
    pub drag_over_lift: f64,
    /// Distance forward per metre of depth: lift over drag.
    pub lift_over_drag: f64,
}

impl Trim {
    /// The forces of this steady glide.
    pub fn forces(&self) -> ForceBalance {
        let weight = self.net_weight.abs() * G;
        let path = self.glide_angle_deg.to_radians();
        let (lift, drag) = (weight * path.cos().abs(), weight * path.sin().abs());
        ForceBalance {
            net_weight_n: weight,
            lift_n: lift,
            drag_n: drag,
            glide_angle_deg: self.glide_angle_deg.abs(),
            sinks: self.net_weight > 0.0,
            descends: self.glide_angle_deg < 0.0,
            tail_first: self.glide_angle_deg.abs() > 90.0,
            drag_over_lift: drag / lift,
            lift_over_drag: lift / drag,
        }
    }
}

/// Why no trim holds the target.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum TrimError {
    /// Zero net weight glides nowhere; NaN inputs are refused here too.
    #[error("net weight must be a non-zero finite number of kg (got {0})")]
    NetWeight(f64),
    /// A NaN or infinite angle.
    #[error("angle of attack must be finite (got {0})")]
    Aoa(f64),
    /// Lift and drag vanish at this angle.
    #[error("no hydrodynamic force at {0} deg: cannot glide")]
    NoForce(f64),
    /// The moment balance needs the shifter beyond its stroke.
    #[error("{aoa_deg} deg needs the shifter at {needed_mm:.1} mm, beyond its travel {min_mm:.0} to {max_mm:.0} mm")]
    ShifterTravel {
        /// The target.
        aoa_deg: f64,
        /// Where the balance puts the shifter.
        needed_mm: f64,
        /// Aft limit.
        min_mm: f64,
        /// Forward limit.
        max_mm: f64,
    },
    /// The ballast for the net weight is beyond the engine's capacity.
    #[error(
        "net weight {net_weight} kg needs {ballast:.3} kg of ballast, beyond the engine's {min:.3} to {max:.3} kg"
    )]
    Ballast {
        /// The requested net weight.
        net_weight: f64,
        /// The ballast it needs.
        ballast: f64,
        /// Engine minimum.
        min: f64,
        /// Engine maximum.
        max: f64,
    },
}

/// Solves the steady glide at `aoa_deg` with net weight `net_weight` kg (positive descends):
/// force balance for the path and speed, then the moment balance (hydrodynamic, Munk and the
/// shifter's weight), linear in the shifter position. The equations are the steady state of
/// [`crate::simulate`]'s, so a run started from these setpoints settles here.
pub fn trim(glider: &Glider, hydro: &dyn Hydrodynamics, aoa_deg: f64, net_weight: f64) -> Result<Trim, TrimError> {
    if !net_weight.is_finite() || net_weight == 0.0 {
        return Err(TrimError::NetWeight(net_weight));
    }
    if !aoa_deg.is_finite() {
        return Err(TrimError::Aoa(aoa_deg));
    }
    let ballast = glider.ballast_for(net_weight);
    let (lo, hi) = glider.ballast_range;
    if !(lo - 1e-12..=hi + 1e-12).contains(&ballast) {
        return Err(TrimError::Ballast { net_weight, ballast, min: lo, max: hi });
    }
    let aoa = aoa_deg.to_radians();
    let unit = hydro.per_speed_squared(aoa);
    let resultant = unit.lift.hypot(unit.drag);
    if resultant <= 0.0 || !resultant.is_finite() {
        return Err(TrimError::NoForce(aoa_deg));
    }
    // Hydrodynamic force V^2 (-D v + L n) (n: v turned 90 deg up) balances net weight m0 g:
    // the path points along atan2(-D, L), turned half a circle when the glider rises.
    let mut path = (-unit.drag).atan2(unit.lift);
    if net_weight < 0.0 {
        path += std::f64::consts::PI;
    }
    let path = (path + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI;
    let speed = (net_weight.abs() * G / resultant).sqrt();
    let pitch = path + aoa;
    let (u, w) = (speed * aoa.cos(), -speed * aoa.sin());
    // Moment balance at zero pitch rate: hydro + Munk (-(m_normal - m_axial) u w) + weights
    // = 0, where the weights' moment falls by m g cos(pitch) per metre of shifter travel.
    let munk = -(glider.added_mass_normal - glider.added_mass_axial) * u * w;
    let hydro_moment = unit.moment * speed * speed;
    let per_metre = glider.shifter_mass * G * pitch.cos();
    let shifter = (hydro_moment + munk + glider.weight_moment(0.0, pitch)) / per_metre;
    let (min, max) = glider.shifter_range;
    if !(min..=max).contains(&shifter) || !shifter.is_finite() {
        return Err(TrimError::ShifterTravel {
            aoa_deg,
            needed_mm: shifter * 1000.0,
            min_mm: min * 1000.0,
            max_mm: max * 1000.0,
        });
    }
    Ok(Trim {
        aoa_deg,
        glide_angle_deg: path.to_degrees(),
        pitch_deg: pitch.to_degrees(),
        speed,
        vx: speed * path.cos(),
        vz: speed * path.sin(),
        shifter,
        ballast,
        net_weight,
    })
}

/// Trims for `aoa_deg` and `net_weight`, then flies from rest, level, at `depth` with the trim's
/// setpoints held for `options.duration`: whether the glider finds the glide the trim predicts.
pub fn glide_from_rest(
    glider: &Glider,
    hydro: &dyn Hydrodynamics,
    aoa_deg: f64,
    net_weight: f64,
    depth: f64,
    options: &SimOptions,
) -> Result<(Trim, Simulation), TrimError> {
    let t = trim(glider, hydro, aoa_deg, net_weight)?;
    let hold = Controls { shifter: t.shifter, ballast: t.ballast };
    let run = simulate(glider, hydro, State::at_rest(depth, 0.0, t.shifter, t.ballast), options, |_| Some(hold));
    Ok((t, run))
}
