//! Shape features of a hull that the flow cares about, as dimensionless numbers: what the
//! surrogate may take beside the design vector (issue "predictions a designer can trust").
//!
//! The force coefficients are made dimensionless with volume^(2/3) and the length
//! ([`crate::References::for_hull`]), so the features are too: areas over volume^(2/3),
//! extents over the length. Projected areas are `1/2 sum |n . d| A` over the triangles, the
//! silhouette's area for a convex body and a smooth stand-in for a concave one (the rasterised
//! silhouette of [`crate::TriMesh::frontal_area`] is 100x slower and steps as vertices cross
//! its pixels, which a network's input must not).

use crate::mesh::{cross, sub, TriMesh, Vec3};
use crate::{Ellipsoid, ShapeSpace};

/// Names of the features, in the order of [`features`].
pub const FEATURE_NAMES: [&str; 10] = [
    "wetted_area/V^(2/3)",
    "frontal_area/V^(2/3)",
    "planform_area/V^(2/3)",
    "side_area/V^(2/3)",
    "projected_area_at_aoa/V^(2/3)",
    "length/V^(1/3)",
    "span/length",
    "height/length",
    "centroid_x/length",
    "centroid_z/height",
];

/// Number of features.
pub const FEATURES: usize = FEATURE_NAMES.len();

/// Resolution of the rest ellipsoid the features are measured on (322 vertices): the features
/// are integrals over the whole hull, which a coarse mesh already gives to a few per mille,
/// and a model computes them for every prediction, where the 5122-vertex mesh would cost 16x
/// the network's own multiply-adds.
pub const FEATURE_RESOLUTION: usize = 2;

/// The shape space the features are measured in, shared by training and inference (native and
/// wasm), so a model sees the same numbers in both.
#[derive(Clone, Debug)]
pub struct FeatureSpace {
    space: ShapeSpace,
}

impl Default for FeatureSpace {
    fn default() -> Self {
        FeatureSpace { space: ShapeSpace::new(Ellipsoid { resolution: FEATURE_RESOLUTION, ..Ellipsoid::default() }) }
    }
}

impl FeatureSpace {
    /// The features of the hull of `params` at each of `aoa_deg`, appended to `out` (one
    /// deformation for all angles): `None` where the hull has no positive volume. `params` must
    /// be a checked design vector; `scratch` and `positions` are reused between calls.
    pub fn features_into(
        &self,
        params: &[f64],
        aoa_deg: &[f64],
        scratch: &mut Vec<f32>,
        positions: &mut Vec<Vec3>,
        out: &mut Vec<Option<[f64; FEATURES]>>,
    ) {
        self.space.deform_into(params, scratch, positions);
        features_at(positions, &self.space.rest.triangles, aoa_deg, out);
    }
}

/// The features of a closed, outward-oriented `mesh` seen by a freestream at `aoa_deg` (nose
/// at -x, the flow along +x tilted up by the angle, as the CFD case turns it). The centroid
/// entries are the centre of buoyancy's place within the bounding box (0 at its centre): how
/// far the volume sits forward and how far it sits up, which sets the moment and the lift at
/// zero angle. `None` for a mesh without positive volume.
pub fn features(mesh: &TriMesh, aoa_deg: f64) -> Option<[f64; FEATURES]> {
    let mut out = Vec::new();
    features_at(&mesh.positions, &mesh.triangles, &[aoa_deg], &mut out);
    out[0]
}

/// [`features`] at each of `aoa_deg`, appended to `out`, in one pass over the triangles.
fn features_at(positions: &[Vec3], triangles: &[[u32; 3]], aoa_deg: &[f64], out: &mut Vec<Option<[f64; FEATURES]>>) {
    let Some(first) = positions.first() else {
        out.extend(aoa_deg.iter().map(|_| None));
        return;
    };
    let (lo, hi) = positions.iter().fold((*first, *first), |(lo, hi), p| {
        ([lo[0].min(p[0]), lo[1].min(p[1]), lo[2].min(p[2])], [hi[0].max(p[0]), hi[1].max(p[1]), hi[2].max(p[2])])
    });
    let flow: Vec<(f64, f64)> = aoa_deg.iter().map(|a| (a.to_radians().cos(), a.to_radians().sin())).collect();
    let (mut volume, mut area, mut moment) = (0.0, 0.0, [0.0; 3]);
    let mut projected = [0.0; 3]; // along x, z and y
    let mut along_flow = vec![0.0; flow.len()];
    for t in triangles {
        let [p, q, r] = t.map(|i| positions[i as usize]);
        let n = cross(sub(q, p), sub(r, p)); // twice the area, outward
        let v = (p[0] as f64 * n[0] + p[1] as f64 * n[1] + p[2] as f64 * n[2]) / 6.0;
        volume += v;
        for k in 0..3 {
            moment[k] += v * (p[k] as f64 + q[k] as f64 + r[k] as f64) / 4.0;
        }
        area += 0.5 * (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        projected[0] += 0.25 * n[0].abs();
        projected[1] += 0.25 * n[2].abs();
        projected[2] += 0.25 * n[1].abs();
        for (sum, (c, s)) in along_flow.iter_mut().zip(&flow) {
            *sum += 0.25 * (c * n[0] + s * n[2]).abs();
        }
    }
    if volume.is_nan() || volume <= 1e-12 {
        out.extend(aoa_deg.iter().map(|_| None));
        return;
    }
    let extent = |k: usize| (hi[k] - lo[k]) as f64;
    let centre = |k: usize| 0.5 * (hi[k] + lo[k]) as f64;
    let (length, span, height) = (extent(0), extent(1), extent(2));
    let scale = volume.powf(2.0 / 3.0);
    out.extend(along_flow.iter().map(|a| {
        Some([
            area / scale,
            projected[0] / scale,
            projected[1] / scale,
            projected[2] / scale,
            a / scale,
            length / volume.cbrt(),
            span / length,
            height / length,
            (moment[0] / volume - centre(0)) / length,
            (moment[2] / volume - centre(2)) / height,
        ])
    }));
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::unit_cube;

    #[test]
    fn a_unit_cube_has_the_areas_and_extents_of_a_cube() {
        let f = features(&unit_cube(), 0.0).unwrap();
        let expect = [6.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.0, 0.0];
        for (i, (got, want)) in f.iter().zip(expect).enumerate() {
            assert!((got - want).abs() < 1e-9, "{}: {got} vs {want}", FEATURE_NAMES[i]);
        }
        // Seen from 45 degrees a cube shows two faces at cos 45 each.
        let tilted = features(&unit_cube(), 45.0).unwrap();
        assert!((tilted[4] - 2f64.sqrt()).abs() < 1e-9, "{}", tilted[4]);
    }

    #[test]
    fn the_features_are_dimensionless() {
        let cube = unit_cube();
        let big = cube.map_positions(|p| [3.0 * p[0] + 1.0, 3.0 * p[1], 3.0 * p[2] - 2.0]);
        let (a, b) = (features(&cube, 10.0).unwrap(), features(&big, 10.0).unwrap());
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).abs() < 1e-6, "{a:?} vs {b:?}");
        }
        assert!(features(&TriMesh::default(), 0.0).is_none());
    }

    #[test]
    fn a_long_ellipsoid_is_slender_and_centred() {
        let hull = crate::Ellipsoid::default().mesh();
        let f = features(&hull, 0.0).unwrap();
        assert!(f[1] < f[2] && f[1] < f[3], "frontal {} is the smallest projection", f[1]);
        assert!(f[6] < 0.3 && f[7] < 0.3, "span and height ratios {f:?}");
        assert!(f[8].abs() < 1e-3 && f[9].abs() < 1e-3, "centroid {f:?}");
        let side_on = features(&hull, 90.0).unwrap();
        assert!((side_on[4] - f[2]).abs() < 1e-9, "at 90 degrees the flow sees the planform");
    }
}
