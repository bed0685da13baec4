//! The glider's mass properties and its hydrodynamic loads.

use serde::{Deserialize, Serialize};

/// Gravity (m/s^2).
pub const G: f64 = 9.81;

/// Density of seawater (kg/m^3): the glider's fluid everywhere, the lab's CFD runs included
/// (`glidewright_cfd::Flow::default`, held equal by a test in the CLI).
pub const SEAWATER_DENSITY: f64 = 1025.0;

/// Mass properties of a glider in the vertical plane, in body axes (x forward, z up) with the
/// origin at the centre of buoyancy. The ballast sits at the origin, the hull's own mass at
/// `hull_cg_z` below or above it; the shifter is a point mass on a track parallel to the body
/// axis.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Glider {
    /// Hull with its fixed internals, shifter excluded (kg).
    pub hull_mass: f64,
    /// Height of the hull's centre of gravity above the centre of buoyancy (m; negative:
    /// bottom-heavy, how gliders are ballasted for pitch stability).
    pub hull_cg_z: f64,
    /// The moving mass (kg).
    pub shifter_mass: f64,
    /// Height of the shifter's track above the centre of buoyancy (m; negative below, which
    /// makes the glider bottom-heavy and its pitch stable).
    pub shifter_z: f64,
    /// Travel of the shifter along the body axis (m), `(aft limit, forward limit)`.
    pub shifter_range: (f64, f64),
    /// Shifter speed (m/s) of the lead screw.
    pub shifter_speed: f64,
    /// Mass of the water displaced by the hull (kg).
    pub displaced_mass: f64,
    /// Ballast the engine can hold, `(min, max)` (kg); neutral when the net weight is zero.
    pub ballast_range: (f64, f64),
    /// Pump rate of the buoyancy engine (kg/s).
    pub pump_rate: f64,
    /// Added mass along the body axis (kg).
    pub added_mass_axial: f64,
    /// Added mass normal to the body axis, in the vertical plane (kg).
    pub added_mass_normal: f64,
    /// Pitch inertia of hull and added fluid about the origin, shifter excluded (kg m^2).
    pub inertia: f64,
}

impl Glider {
    /// Graver and Leonard's Slocum model (Leonard & Graver 2001; Graver 2005): hull 40 kg,
    /// shifter 9 kg 5 cm below the centre of buoyancy, displacement 50 kg, added masses 5 /
    /// 70 kg (axial / normal in the vertical plane), J2 = 12 kg m^2.
    pub fn slocum() -> Glider {
        Glider {
            hull_mass: 40.0,
            hull_cg_z: 0.0,
            shifter_mass: 9.0,
            shifter_z: -0.05,
            shifter_range: (-0.1, 0.1),
            shifter_speed: 0.01,
            displaced_mass: 50.0,
            ballast_range: (0.5, 1.5),
            pump_rate: 0.01,
            added_mass_axial: 5.0,
            added_mass_normal: 70.0,
            inertia: 12.0,
        }
    }

    /// A Glidewright hull of `volume` (m^3) and `length` (m) in water of density `rho`, with
    /// the paper's hardware: a shifter of `shifter_mass` kg and `stroke` m centred on the
    /// centre of buoyancy, `shifter_z` m above it, and a buoyancy engine of +-`ballast` kg.
    /// The hull is built neutral with the engine at zero; added masses and inertia are those
    /// of the prolate spheroid of the same length and volume (Lamb's coefficients), an
    /// approximation that ignores wings (their normal added mass is larger).
    pub fn for_hull(volume: f64, length: f64, rho: f64, hardware: &Hardware) -> Glider {
        let displaced = rho * volume;
        let a = 0.5 * length;
        let b = (3.0 * volume / (4.0 * std::f64::consts::PI * a)).sqrt();
        let (k_axial, k_normal, k_rot) = lamb_coefficients(a, b);
        let spheroid_inertia = displaced * (a * a + b * b) / 5.0;
        let hull_mass = displaced - hardware.shifter_mass;
        Glider {
            hull_mass,
            hull_cg_z: hardware.hull_cg_z,
            shifter_mass: hardware.shifter_mass,
            shifter_z: hardware.shifter_z,
            shifter_range: (-0.5 * hardware.stroke, 0.5 * hardware.stroke),
            shifter_speed: hardware.shifter_speed,
            displaced_mass: displaced,
            ballast_range: (-hardware.ballast, hardware.ballast),
            pump_rate: hardware.pump_rate,
            added_mass_axial: k_axial * displaced,
            added_mass_normal: k_normal * displaced,
            inertia: hull_mass / displaced * spheroid_inertia + k_rot * spheroid_inertia,
        }
    }

    /// Net weight (kg; positive sinks) with `ballast` kg in the engine.
    pub fn net_weight(&self, ballast: f64) -> f64 {
        self.hull_mass + ballast + self.shifter_mass - self.displaced_mass
    }

    /// The ballast that gives net weight `net_weight`.
    pub fn ballast_for(&self, net_weight: f64) -> f64 {
        net_weight - self.hull_mass - self.shifter_mass + self.displaced_mass
    }

    /// The generalised mass matrix over body velocities (u, w, q) with the shifter at `x`
    /// along its track and `ballast` kg in the engine (`inertia` holds the hull's own).
    pub(crate) fn mass_matrix(&self, x: f64, ballast: f64) -> [[f64; 3]; 3] {
        let (m, zp) = (self.shifter_mass, self.shifter_z);
        let rigid = self.hull_mass + ballast + m;
        let first_moment_z = m * zp + self.hull_mass * self.hull_cg_z;
        [
            [rigid + self.added_mass_axial, 0.0, -first_moment_z],
            [0.0, rigid + self.added_mass_normal, m * x],
            [-first_moment_z, m * x, self.inertia + m * (x * x + zp * zp)],
        ]
    }

    /// Moment (N m, nose up) of the hull's and the shifter's weight about the centre of
    /// buoyancy at `pitch` (rad) with the shifter at `x` (buoyancy and ballast act at it).
    pub(crate) fn weight_moment(&self, x: f64, pitch: f64) -> f64 {
        let (s, c) = pitch.sin_cos();
        -self.shifter_mass * G * (x * c - self.shifter_z * s) + self.hull_mass * G * self.hull_cg_z * s
    }
}

/// The internal hardware a hull carries (the paper's defaults).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Hardware {
    /// Moving mass (kg): the paper's 0.8 kg battery pack.
    pub shifter_mass: f64,
    /// Stroke (m): the paper's 16 cm.
    pub stroke: f64,
    /// Track height above the centre of buoyancy (m).
    pub shifter_z: f64,
    /// Height of the hull's own centre of gravity above the centre of buoyancy (m).
    pub hull_cg_z: f64,
    /// Lead-screw speed (m/s).
    pub shifter_speed: f64,
    /// Buoyancy engine capacity either side of neutral (kg).
    pub ballast: f64,
    /// Pump rate (kg/s).
    pub pump_rate: f64,
}

impl Default for Hardware {
    fn default() -> Self {
        Hardware {
            shifter_mass: 0.8,
            stroke: 0.16,
            shifter_z: -0.01,
            // Fixed internals mounted low, 5 mm: the bottom-heaviness that keeps pitch stable.
            hull_cg_z: -0.005,
            shifter_speed: 0.01,
            ballast: 0.15,
            pump_rate: 0.005,
        }
    }
}

/// Lamb's added-mass coefficients (axial, normal, rotational) of a prolate spheroid with
/// semi-axes `a` >= `b`; a sphere's (0.5, 0.5, 0) when the body is not prolate.
fn lamb_coefficients(a: f64, b: f64) -> (f64, f64, f64) {
    if b >= a * 0.999 {
        return (0.5, 0.5, 0.0);
    }
    let e = (1.0 - (b / a).powi(2)).sqrt();
    let log = ((1.0 + e) / (1.0 - e)).ln();
    let e2 = e * e;
    let alpha0 = 2.0 * (1.0 - e2) / (e2 * e) * (0.5 * log - e);
    let beta0 = 1.0 / e2 - (1.0 - e2) / (2.0 * e2 * e) * log;
    let k_rot = e2 * e2 * (beta0 - alpha0) / ((2.0 - e2) * (2.0 * e2 - (2.0 - e2) * (beta0 - alpha0)));
    (alpha0 / (2.0 - alpha0), beta0 / (2.0 - beta0), k_rot)
}

/// Hydrodynamic loads on the glider: lift and drag (N, normal to and along the velocity) and
/// the pitching moment about the centre of buoyancy (N m, positive nose up).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HydroLoads {
    /// Lift (N), positive to the left of the velocity seen with the nose to the right.
    pub lift: f64,
    /// Drag (N), opposing the velocity.
    pub drag: f64,
    /// Pitching moment about the origin (N m).
    pub moment: f64,
}

/// Where the loads come from.
pub trait Hydrodynamics {
    /// Loads at angle of attack `aoa` (rad), `speed` (m/s) and pitch rate `pitch_rate` (rad/s).
    fn loads(&self, aoa: f64, speed: f64, pitch_rate: f64) -> HydroLoads;

    /// Lift, drag and moment coefficients at `aoa` (rad) with the reference area and length
    /// folded in (N per (m/s)^2): what the trim balances.
    fn per_speed_squared(&self, aoa: f64) -> HydroLoads {
        self.loads(aoa, 1.0, 0.0)
    }
}

/// Graver's analytic coefficients: lift `(K_L0 + K_L a) V^2`, drag `(K_D0 + K_D a^2) V^2`,
/// moment `(K_M0 + K_M a + K_q q) V^2` (a in rad).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct Graver {
    pub k_l0: f64,
    pub k_l: f64,
    pub k_d0: f64,
    pub k_d: f64,
    pub k_m0: f64,
    pub k_m: f64,
    pub k_q: f64,
}

impl Graver {
    /// The Slocum values: K_L = 132.5, K_D0 = 2.15, K_D = 25, K_M = -100, K_q = -50.
    pub fn slocum() -> Graver {
        Graver { k_l0: 0.0, k_l: 132.5, k_d0: 2.15, k_d: 25.0, k_m0: 0.0, k_m: -100.0, k_q: -50.0 }
    }
}

impl Hydrodynamics for Graver {
    fn loads(&self, aoa: f64, speed: f64, pitch_rate: f64) -> HydroLoads {
        let v2 = speed * speed;
        HydroLoads {
            lift: (self.k_l0 + self.k_l * aoa) * v2,
            drag: (self.k_d0 + self.k_d * aoa * aoa) * v2,
            moment: (self.k_m0 + self.k_m * aoa + self.k_q * pitch_rate) * v2,
        }
    }
}

/// Coefficients Cd, Cl, Cm sampled over AoA (from the surrogate or from CFD), interpolated
/// linearly and held at the end values outside the table (only transients go there: steady
/// glides are checked to lie inside). Pitch damping is not in the data; it is modelled as
/// `-pitch_damping * 1/2 rho V A L^2 q`, an assumption stated wherever it is used.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CoefficientTable {
    /// Angles (deg), strictly increasing.
    pub aoa_deg: Vec<f64>,
    /// Drag coefficient at each angle.
    pub cd: Vec<f64>,
    /// Lift coefficient at each angle.
    pub cl: Vec<f64>,
    /// Pitching-moment coefficient about `moment_centre`, positive nose up.
    pub cm: Vec<f64>,
    /// Water density (kg/m^3).
    pub rho: f64,
    /// Reference area (m^2).
    pub area: f64,
    /// Reference length (m).
    pub length: f64,
    /// Where the moment coefficient is taken, relative to the centre of buoyancy, in body
    /// axes (x forward, z up) (m).
    pub moment_centre: [f64; 2],
    /// Non-dimensional pitch damping (see the type's doc).
    pub pitch_damping: f64,
}

/// Why a coefficient table was refused.
#[derive(Debug, thiserror::Error)]
pub enum TableError {
    /// Fewer than two angles, or columns of different lengths.
    #[error("a coefficient table needs two or more angles and equal-length columns")]
    Shape,
    /// Angles not increasing, or a value not finite.
    #[error("coefficient table: angles must increase and every value be finite")]
    Values,
}

impl CoefficientTable {
    /// Checks the table.
    pub fn validate(&self) -> Result<(), TableError> {
        let n = self.aoa_deg.len();
        if n < 2 || self.cd.len() != n || self.cl.len() != n || self.cm.len() != n {
            return Err(TableError::Shape);
        }
        let finite = [&self.aoa_deg, &self.cd, &self.cl, &self.cm].iter().all(|c| c.iter().all(|v| v.is_finite()));
        let scalars =
            [self.rho, self.area, self.length, self.pitch_damping, self.moment_centre[0], self.moment_centre[1]];
        if !finite || !scalars.iter().all(|v| v.is_finite()) || self.aoa_deg.windows(2).any(|w| w[1] <= w[0]) {
            return Err(TableError::Values);
        }
        Ok(())
    }

    /// (Cd, Cl, Cm) at `aoa_deg`, linear between samples, held beyond the ends.
    pub fn coefficients(&self, aoa_deg: f64) -> (f64, f64, f64) {
        let a = &self.aoa_deg;
        let n = a.len();
        let x = aoa_deg.clamp(a[0], a[n - 1]);
        let i = a.partition_point(|&v| v <= x).clamp(1, n - 1);
        let t = (x - a[i - 1]) / (a[i] - a[i - 1]);
        let lerp = |c: &[f64]| c[i - 1] + t * (c[i] - c[i - 1]);
        (lerp(&self.cd), lerp(&self.cl), lerp(&self.cm))
    }

    /// Whether `aoa_deg` lies inside the sampled range.
    pub fn covers(&self, aoa_deg: f64) -> bool {
        aoa_deg >= self.aoa_deg[0] && aoa_deg <= self.aoa_deg[self.aoa_deg.len() - 1]
    }
}

impl Hydrodynamics for CoefficientTable {
    fn loads(&self, aoa: f64, speed: f64, pitch_rate: f64) -> HydroLoads {
        let (cd, cl, cm) = self.coefficients(aoa.to_degrees());
        let q_area = 0.5 * self.rho * speed * speed * self.area;
        let (lift, drag) = (q_area * cl, q_area * cd);
        // The moment about the centre of buoyancy: the coefficient's moment plus the arm of the
        // force at the moment centre. Body axes: velocity direction (cos a, -sin a), lift
        // direction (sin a, cos a).
        let (s, c) = aoa.sin_cos();
        let force = [-drag * c + lift * s, drag * s + lift * c];
        let [cx, cz] = self.moment_centre;
        let arm = cx * force[1] - cz * force[0];
        let damping = -self.pitch_damping * 0.5 * self.rho * speed * self.area * self.length * self.length * pitch_rate;
        HydroLoads { lift, drag, moment: q_area * self.length * cm + arm + damping }
    }
}
