//! The shape space: rest ellipsoid + cage + weights, mapping design vectors to hull meshes.

use crate::cage::{Cage, LAYOUT_VERSION, PARAMS};
use crate::ellipsoid::Ellipsoid;
use crate::mesh::{TriMesh, Vec3};
use crate::mvc::Weights;
use crate::validity::{self, Invalid};

/// Why a design vector cannot be turned into a hull.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DesignError {
    /// The vector has the wrong number of entries.
    #[error("design vector has {got} entries; layout version {LAYOUT_VERSION} has {want}")]
    Length {
        /// Entries given.
        got: usize,
        /// Entries the layout has.
        want: usize,
    },
    /// An entry is NaN or infinite.
    #[error("design parameter {index} ({name}) is not a finite number")]
    NonFinite {
        /// Position in the vector.
        index: usize,
        /// Its name in the layout.
        name: String,
    },
    /// An offset is beyond any plausible hull (more than [`MAX_OFFSET`] metres).
    #[error("design parameter {index} ({name}) = {value} m is beyond the +-{MAX_OFFSET} m any hull needs")]
    OutOfRange {
        /// Position in the vector.
        index: usize,
        /// Its name in the layout.
        name: String,
        /// The value.
        value: f64,
    },
    /// The vector's layout version is not the one this build understands.
    #[error("design is layout version {0}; this build reads version {LAYOUT_VERSION}")]
    Version(u32),
    /// The deformed mesh is not a valid hull.
    #[error("the design's hull is invalid: {0}")]
    Invalid(#[from] Invalid),
}

/// Largest handle offset accepted, in metres.
pub const MAX_OFFSET: f64 = 5.0;

/// Checks a design vector's length and entries (not its mesh).
pub fn check_params(params: &[f64]) -> Result<(), DesignError> {
    if params.len() != PARAMS {
        return Err(DesignError::Length { got: params.len(), want: PARAMS });
    }
    for (index, &value) in params.iter().enumerate() {
        let name = || crate::cage::param_names()[index].clone();
        if !value.is_finite() {
            return Err(DesignError::NonFinite { index, name: name() });
        }
        if value.abs() > MAX_OFFSET {
            return Err(DesignError::OutOfRange { index, name: name(), value });
        }
    }
    Ok(())
}

/// Rest mesh, cage and precomputed weights. Build once, deform many times.
#[derive(Clone, Debug)]
pub struct ShapeSpace {
    /// The undeformed hull.
    pub rest: TriMesh,
    /// The cage around it.
    pub cage: Cage,
    /// Mean value coordinates of every rest vertex.
    pub weights: Weights,
}

impl ShapeSpace {
    /// The shape space over a given ellipsoid.
    pub fn new(ellipsoid: Ellipsoid) -> ShapeSpace {
        let rest = ellipsoid.mesh();
        let cage = Cage::around(ellipsoid.length, ellipsoid.width, ellipsoid.height);
        let weights = Weights::compute(&rest.positions, &cage.rest, &cage.triangles);
        ShapeSpace { rest, cage, weights }
    }

    /// Deformed vertex positions for a design vector, without checks (hot path for drags).
    /// `scratch` is reused between calls.
    pub fn deform_into(&self, params: &[f64], scratch: &mut Vec<f32>, out: &mut Vec<Vec3>) {
        let offsets = self.cage.offsets(params);
        self.weights.deform_offsets(&self.rest.positions, &offsets, scratch, out);
    }

    /// The deformed mesh, unchecked.
    pub fn deform_unchecked(&self, params: &[f64]) -> TriMesh {
        let mut positions = Vec::new();
        self.deform_into(params, &mut Vec::new(), &mut positions);
        TriMesh { positions, triangles: self.rest.triangles.clone() }
    }

    /// The deformed mesh; an invalid design vector or an invalid hull is an error.
    pub fn deform(&self, params: &[f64]) -> Result<TriMesh, DesignError> {
        check_params(params)?;
        let mesh = self.deform_unchecked(params);
        // The rest mesh's topology is the ellipsoid's, closed and manifold (a test holds it to
        // that), and deforming moves vertices only: the geometry is all there is to check.
        validity::check_moved(&mesh)?;
        Ok(mesh)
    }
}

impl Default for ShapeSpace {
    fn default() -> Self {
        ShapeSpace::new(Ellipsoid::default())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn space() -> ShapeSpace {
        ShapeSpace::new(Ellipsoid { resolution: 4, ..Ellipsoid::default() })
    }

    #[test]
    fn the_rest_mesh_is_a_valid_hull_at_every_resolution() {
        // What lets `deform` check the geometry only.
        for resolution in [1, 2, 4, 8, 11] {
            let s = ShapeSpace::new(Ellipsoid { resolution, ..Ellipsoid::default() });
            assert_eq!(validity::check(&s.rest), Ok(()), "resolution {resolution}");
        }
    }

    #[test]
    fn affine_map_of_the_cage_moves_the_mesh_by_the_same_map() {
        let s = space();
        // A symmetric affine map: shear x by z, scale y and z, translate x and z.
        let f = |p: Vec3| -> Vec3 {
            let [x, y, z] = p.map(|c| c as f64);
            [(1.1 * x + 0.3 * z + 0.05) as f32, (1.7 * y) as f32, (0.6 * z - 0.2 * x - 0.01) as f32]
        };
        let targets: Vec<Vec3> = s.cage.rest.iter().map(|&p| f(p)).collect();
        let params = s.cage.params_for_handles(&targets);
        let mesh = s.deform(&params).unwrap();
        let worst = mesh
            .positions
            .iter()
            .zip(&s.rest.positions)
            .map(|(got, &rest)| {
                let want = f(rest);
                (0..3).map(|k| (got[k] - want[k]).abs()).fold(0.0f32, f32::max)
            })
            .fold(0.0f32, f32::max);
        assert!(worst < 2e-6, "worst deviation {worst} m");
    }

    #[test]
    fn symmetric_design_gives_a_mirror_symmetric_mesh() {
        let s = space();
        let params: Vec<f64> = (0..PARAMS).map(|i| 0.02 * ((i * 7919 % 13) as f64 / 13.0 - 0.5)).collect();
        let mesh = s.deform(&params).unwrap();
        let (n, m) = (40usize, 32usize);
        for k in 0..n {
            for j in 1..m / 2 {
                let a = mesh.positions[1 + k * m + j];
                let b = mesh.positions[1 + k * m + (m - j)];
                assert!((a[0] - b[0]).abs() < 1e-6 && (a[1] + b[1]).abs() < 1e-6 && (a[2] - b[2]).abs() < 1e-6);
            }
        }
    }

    #[test]
    fn bad_vectors_are_clear_errors() {
        let s = space();
        assert!(matches!(s.deform(&[0.0; 3]), Err(DesignError::Length { got: 3, want: 95 })));
        let mut p = vec![0.0; PARAMS];
        p[6] = f64::NAN;
        let e = s.deform(&p).unwrap_err();
        assert_eq!(e.to_string(), "design parameter 6 (s0.r2.dy) is not a finite number");
        p[6] = 40.0;
        assert!(matches!(s.deform(&p), Err(DesignError::OutOfRange { index: 6, .. })));
        // Pull the top of the middle ring through the bottom: the hull folds over itself.
        let mut p = vec![0.0; PARAMS];
        p[3 * 13 + 1] = -0.6;
        assert!(matches!(s.deform(&p), Err(DesignError::Invalid(_))), "{:?}", s.deform(&p).err());
    }
}
