//! The equations of motion and their integration.

use serde::{Deserialize, Serialize};

use crate::model::{Glider, Hydrodynamics, G};

/// The glider's state: position and pitch in the world (x horizontal, z up), generalised
/// momenta in body axes, and the two actuators.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct State {
    /// Horizontal position (m).
    pub x: f64,
    /// Height (m; depth is `-z`).
    pub z: f64,
    /// Pitch (rad, nose up positive).
    pub pitch: f64,
    /// Generalised momenta (P_x, P_z, Pi) in body axes.
    pub momentum: [f64; 3],
    /// Shifter position along its track (m, forward positive).
    pub shifter: f64,
    /// Water in the buoyancy engine (kg).
    pub ballast: f64,
}

impl State {
    /// At rest at depth `depth` with the given pitch and actuators.
    pub fn at_rest(depth: f64, pitch: f64, shifter: f64, ballast: f64) -> State {
        State { x: 0.0, z: -depth, pitch, momentum: [0.0; 3], shifter, ballast }
    }

    fn axpy(&self, k: f64, d: &State) -> State {
        State {
            x: self.x + k * d.x,
            z: self.z + k * d.z,
            pitch: self.pitch + k * d.pitch,
            momentum: [0, 1, 2].map(|i| self.momentum[i] + k * d.momentum[i]),
            shifter: self.shifter + k * d.shifter,
            ballast: self.ballast + k * d.ballast,
        }
    }
}

/// Actuator setpoints; the shifter and the pump move toward them at their rates.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Controls {
    /// Shifter setpoint (m).
    pub shifter: f64,
    /// Ballast setpoint (kg).
    pub ballast: f64,
}

/// Integration settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SimOptions {
    /// RK4 step (s). 0.02 s resolves the pitch and heave modes of gliders from 10 to 60 kg
    /// (periods of seconds) with a step-halving change under 1e-6 (tests).
    pub dt: f64,
    /// Time between recorded samples (s).
    pub sample_interval: f64,
    /// Length of the run (s).
    pub duration: f64,
    /// Efficiency of the buoyancy engine, the appendix's eta_g, for energy per distance.
    pub pump_efficiency: f64,
}

impl Default for SimOptions {
    fn default() -> Self {
        SimOptions { dt: 0.02, sample_interval: 0.5, duration: 300.0, pump_efficiency: 0.5 }
    }
}

/// One recorded instant.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// Time (s).
    pub t: f64,
    /// Horizontal position (m).
    pub x: f64,
    /// Depth (m).
    pub depth: f64,
    /// Pitch (deg).
    pub pitch_deg: f64,
    /// Angle of attack (deg).
    pub aoa_deg: f64,
    /// Speed through the water (m/s).
    pub speed: f64,
    /// Horizontal velocity (m/s).
    pub vx: f64,
    /// Vertical velocity (m/s, up positive: descending glides have vz < 0).
    pub vz: f64,
    /// Shifter position (mm).
    pub shifter_mm: f64,
    /// Water in the buoyancy engine (kg).
    pub ballast_kg: f64,
    /// Net weight (kg, positive sinks).
    pub net_weight_kg: f64,
    /// Energy the pump has spent so far (J).
    pub pump_energy_j: f64,
}

/// The steady glide at the end of a run: means over its last fifth.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Steady {
    /// Path angle from the horizontal (deg; negative descending).
    pub glide_angle_deg: f64,
    /// Speed (m/s).
    pub speed: f64,
    /// Horizontal velocity (m/s).
    pub vx: f64,
    /// Vertical velocity (m/s, up positive).
    pub vz: f64,
    /// Pitch (deg).
    pub pitch_deg: f64,
    /// Angle of attack (deg).
    pub aoa_deg: f64,
    /// Shifter position (mm).
    pub shifter_mm: f64,
    /// Water in the buoyancy engine (kg).
    pub ballast_kg: f64,
    /// Net weight (kg).
    pub net_weight_kg: f64,
    /// The appendix's pump energy per km of horizontal travel,
    /// `1000 |net weight| g |vz / vx| / eta_g` (J).
    pub energy_per_km_j: f64,
    /// Whether speed and path angle held still over the window (speed within 0.5 %, angle
    /// within 0.1 deg).
    pub settled: bool,
}

/// A run: the samples and the steady glide it ended in.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Simulation {
    /// Recorded samples, from t = 0.
    pub samples: Vec<Sample>,
    /// Means over the last fifth of the run.
    pub steady: Steady,
}

/// Body velocities (u, w, q) from the momenta, with the shifter moving at `shifter_rate`.
fn velocities(glider: &Glider, s: &State, shifter_rate: f64) -> [f64; 3] {
    let m = glider.mass_matrix(s.shifter, s.ballast);
    // The momentum of the shifter's own motion along its track.
    let drift = glider.shifter_mass * shifter_rate;
    let rhs = [s.momentum[0] - drift, s.momentum[1], s.momentum[2] + glider.shifter_z * drift];
    solve3(m, rhs)
}

/// Cramer's rule: the matrix is 3x3, symmetric positive definite.
fn solve3(m: [[f64; 3]; 3], b: [f64; 3]) -> [f64; 3] {
    let det = |a: [[f64; 3]; 3]| {
        a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
            + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0])
    };
    let d = det(m);
    [0, 1, 2].map(|col| {
        let mut a = m;
        for row in 0..3 {
            a[row][col] = b[row];
        }
        det(a) / d
    })
}

/// Rate toward a setpoint: proportional within `band`, `max` beyond (a servo that slows down
/// as it arrives, so the rates stay continuous for RK4).
fn servo_rate(position: f64, setpoint: f64, max: f64, band: f64) -> f64 {
    ((setpoint - position) / band).clamp(-1.0, 1.0) * max
}

/// What `derivative` computes besides the derivative itself, for recording.
struct Kinematics {
    body: [f64; 3],
    aoa: f64,
    speed: f64,
    pump_power: f64,
}

fn derivative(
    glider: &Glider,
    hydro: &dyn Hydrodynamics,
    s: &State,
    c: &Controls,
    pump_efficiency: f64,
) -> (State, Kinematics) {
    let shifter_rate = servo_rate(s.shifter, c.shifter, glider.shifter_speed, 0.002);
    let ballast_rate = servo_rate(s.ballast, c.ballast, glider.pump_rate, 0.002);
    let [u, w, q] = velocities(glider, s, shifter_rate);
    let speed = u.hypot(w);
    let aoa = if speed > 1e-12 { (-w).atan2(u) } else { 0.0 };
    let loads = hydro.loads(aoa, speed, q);
    let (sa, ca) = aoa.sin_cos();
    let (st, ct) = s.pitch.sin_cos();
    let net = glider.net_weight(s.ballast) * G;
    let force = [-loads.drag * ca + loads.lift * sa - net * st, loads.drag * sa + loads.lift * ca - net * ct];
    let torque = loads.moment + glider.weight_moment(s.shifter, s.pitch);
    let p = s.momentum;
    let d = State {
        x: ct * u - st * w,
        z: st * u + ct * w,
        pitch: q,
        momentum: [q * p[1] + force[0], -q * p[0] + force[1], -(u * p[1] - w * p[0]) + torque],
        shifter: shifter_rate,
        ballast: ballast_rate,
    };
    // Expelling water at depth costs rho g h dV / eta_g (the appendix); taking it in is free.
    let depth = (-s.z).max(0.0);
    let pump_power = if ballast_rate < 0.0 { G * depth * -ballast_rate / pump_efficiency } else { 0.0 };
    (d, Kinematics { body: [u, w, q], aoa, speed, pump_power })
}

fn sample(glider: &Glider, s: &State, k: &Kinematics, t: f64, energy: f64) -> Sample {
    let (st, ct) = s.pitch.sin_cos();
    let [u, w, _] = k.body;
    Sample {
        t,
        x: s.x,
        depth: -s.z,
        pitch_deg: s.pitch.to_degrees(),
        aoa_deg: k.aoa.to_degrees(),
        speed: k.speed,
        vx: ct * u - st * w,
        vz: st * u + ct * w,
        shifter_mm: s.shifter * 1000.0,
        ballast_kg: s.ballast,
        net_weight_kg: glider.net_weight(s.ballast),
        pump_energy_j: energy,
    }
}

impl Sample {
    /// The sample of `state` at t = 0 with no pump energy spent, the actuators holding still:
    /// where a run (or a real-time simulator's clock) starts.
    pub fn start(glider: &Glider, hydro: &dyn Hydrodynamics, state: &State) -> Sample {
        let hold = Controls { shifter: state.shifter, ballast: state.ballast };
        let (_, k) = derivative(glider, hydro, state, &hold, 1.0);
        sample(glider, state, &k, 0.0, 0.0)
    }
}

/// One RK4 step of `options.dt` toward `controls`: advances `state` and returns the sample at
/// the step's end, its time and pump energy carried on from `previous` (the sample of `state`
/// before the step). [`simulate`] is a loop of these; a real-time simulator calls it as its
/// clock runs.
pub fn step(
    glider: &Glider,
    hydro: &dyn Hydrodynamics,
    state: &mut State,
    controls: &Controls,
    options: &SimOptions,
    previous: &Sample,
) -> Sample {
    let (dt, eta, c, s) = (options.dt, options.pump_efficiency, controls, *state);
    let (k1, kin) = derivative(glider, hydro, &s, c, eta);
    let (k2, kin2) = derivative(glider, hydro, &s.axpy(0.5 * dt, &k1), c, eta);
    let (k3, kin3) = derivative(glider, hydro, &s.axpy(0.5 * dt, &k2), c, eta);
    let (k4, kin4) = derivative(glider, hydro, &s.axpy(dt, &k3), c, eta);
    let energy = previous.pump_energy_j
        + dt / 6.0 * (kin.pump_power + 2.0 * kin2.pump_power + 2.0 * kin3.pump_power + kin4.pump_power);
    *state = s.axpy(dt / 6.0, &k1).axpy(dt / 3.0, &k2).axpy(dt / 3.0, &k3).axpy(dt / 6.0, &k4);
    let (_, k) = derivative(glider, hydro, state, c, eta);
    sample(glider, state, &k, previous.t + dt, energy)
}

/// Integrates from `initial` for `options.duration` with RK4, asking `controller` for the
/// setpoints at every step (it sees the latest sample: a dive plan switches on depth); the
/// run ends early when the controller answers `None`.
pub fn simulate(
    glider: &Glider,
    hydro: &dyn Hydrodynamics,
    initial: State,
    options: &SimOptions,
    mut controller: impl FnMut(&Sample) -> Option<Controls>,
) -> Simulation {
    let dt = options.dt;
    let steps = (options.duration / dt).round().max(1.0) as usize;
    let every = ((options.sample_interval / dt).round() as usize).max(1);
    let mut s = initial;
    let mut now = Sample::start(glider, hydro, &s);
    let mut samples = vec![now];
    for n in 1..=steps {
        let Some(c) = controller(&now) else {
            if samples.last() != Some(&now) {
                samples.push(now);
            }
            break;
        };
        now = step(glider, hydro, &mut s, &c, options, &now);
        // The clock as n * dt, not a running sum, so long runs keep exact sample times.
        now.t = n as f64 * dt;
        if n % every == 0 || n == steps {
            samples.push(now);
        }
    }
    let steady = steady_of(&samples, options.pump_efficiency);
    Simulation { samples, steady }
}

/// Means over the last fifth of the samples.
fn steady_of(samples: &[Sample], pump_efficiency: f64) -> Steady {
    let tail = &samples[samples.len() - (samples.len() / 5).max(1)..];
    let mean = |f: &dyn Fn(&Sample) -> f64| tail.iter().map(f).sum::<f64>() / tail.len() as f64;
    let range = |f: &dyn Fn(&Sample) -> f64| {
        let (lo, hi) =
            tail.iter().map(f).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
        hi - lo
    };
    let path = |s: &Sample| s.vz.atan2(s.vx).to_degrees();
    let (vx, vz, speed) = (mean(&|s| s.vx), mean(&|s| s.vz), mean(&|s| s.speed));
    let net = mean(&|s| s.net_weight_kg);
    Steady {
        glide_angle_deg: vz.atan2(vx).to_degrees(),
        speed,
        vx,
        vz,
        pitch_deg: mean(&|s| s.pitch_deg),
        aoa_deg: mean(&|s| s.aoa_deg),
        shifter_mm: mean(&|s| s.shifter_mm),
        ballast_kg: mean(&|s| s.ballast_kg),
        net_weight_kg: net,
        energy_per_km_j: 1000.0 * net.abs() * G * (vz / vx).abs() / pump_efficiency,
        settled: speed > 0.0 && range(&|s| s.speed) <= 0.005 * speed && range(&path) <= 0.1,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solve3_inverts_the_mass_matrix() {
        let g = Glider::slocum();
        let m = g.mass_matrix(0.02, 1.0);
        let x = [0.3, -0.01, 0.02];
        let b = [0, 1, 2].map(|r| (0..3).map(|c| m[r][c] * x[c]).sum::<f64>());
        let y = solve3(m, b);
        for i in 0..3 {
            assert!((x[i] - y[i]).abs() < 1e-12);
        }
    }
}
