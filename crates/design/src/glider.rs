//! A design as a flying glider: mass properties and a coefficient table over AoA.

use glidewright_dynamics::{CoefficientTable, Glider, Hardware};
use glidewright_hull::{DesignError, References, ShapeSpace, TriMesh};
use glidewright_surrogate::{Surrogate, SurrogateError};

/// The angles (deg) at which the surrogate is sampled for the dynamics: the data set's range
/// (-30 to 30) in 1-degree steps.
pub const TABLE_AOA_DEG: std::ops::RangeInclusive<i32> = -30..=30;

/// Non-dimensional pitch damping assumed for every hull: the CFD data holds no rotating-flow
/// cases, so this is a modelling assumption (about a slender body's), stated with every run.
const PITCH_DAMPING: f64 = 0.5;

/// What the dynamics need to fly a design.
#[derive(Clone, Debug)]
pub struct DesignGlider {
    /// The hull mesh.
    pub mesh: TriMesh,
    /// Mass properties with the hardware.
    pub glider: Glider,
    /// The surrogate's coefficients over [`TABLE_AOA_DEG`].
    pub table: CoefficientTable,
}

/// Why a design cannot fly.
#[derive(Debug, thiserror::Error)]
pub enum GliderError {
    /// The design vector makes no valid hull.
    #[error(transparent)]
    Design(#[from] DesignError),
    /// The surrogate refused the design.
    #[error(transparent)]
    Surrogate(#[from] SurrogateError),
    /// The hull encloses no volume.
    #[error("the hull encloses no volume")]
    NoVolume,
}

/// The design `params` as a glider in water of density `rho` carrying `hardware`: its hull
/// from `space`, its coefficients from `surrogate` (ensemble means; moments about the
/// reference centre the CFD used, the bounding-box centre, moved by the dynamics to the
/// centre of buoyancy).
pub fn glider_for_design(
    space: &ShapeSpace,
    surrogate: &Surrogate,
    params: &[f64],
    rho: f64,
    hardware: &Hardware,
) -> Result<DesignGlider, GliderError> {
    let mesh = space.deform(params)?;
    let centre_of_buoyancy = mesh.volume_centroid().ok_or(GliderError::NoVolume)?;
    let measures = mesh.measures();
    let refs = References::for_hull(&mesh);
    let aoa_deg: Vec<f64> = TABLE_AOA_DEG.map(f64::from).collect();
    let batch: Vec<(&[f64], f64)> = aoa_deg.iter().map(|&a| (params, a)).collect();
    let predictions = surrogate.predict(&batch)?;
    // Hull axes have the nose at -x and z up; the dynamics' body axes have x forward.
    let moment_centre =
        [-(refs.moment_centre[0] - centre_of_buoyancy[0]), refs.moment_centre[2] - centre_of_buoyancy[2]];
    let table = CoefficientTable {
        cd: predictions.iter().map(|p| p.cd).collect(),
        cl: predictions.iter().map(|p| p.cl).collect(),
        cm: predictions.iter().map(|p| p.cm).collect(),
        aoa_deg,
        rho,
        area: refs.area,
        length: refs.length,
        moment_centre,
        pitch_damping: PITCH_DAMPING,
    };
    let glider = Glider::for_hull(measures.volume, measures.length, rho, hardware);
    Ok(DesignGlider { mesh, glider, table })
}
