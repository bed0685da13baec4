//! Indexed triangle meshes and their measures.

use serde::{Deserialize, Serialize};

/// A point or vector in metres. `f32` is what STL, WebGL and the deformation use; integrals
/// accumulate in `f64`.
pub type Vec3 = [f32; 3];

/// An indexed triangle mesh. Triangles are counter-clockwise seen from outside.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TriMesh {
    /// Vertex positions in metres.
    pub positions: Vec<Vec3>,
    /// Vertex indices, three per triangle.
    pub triangles: Vec<[u32; 3]>,
}

/// Size and shape measures of a closed mesh, in metres, square metres and cubic metres.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Measures {
    /// Enclosed volume.
    pub volume: f64,
    /// Surface (wetted) area.
    pub wetted_area: f64,
    /// Area of the silhouette seen along the body axis x, rasterised on a 512 x 512 grid.
    pub frontal_area: f64,
    /// Extent along x.
    pub length: f64,
    /// Extent along y (wing span).
    pub span: f64,
    /// Extent along z.
    pub height: f64,
}

pub(crate) fn sub(a: Vec3, b: Vec3) -> [f64; 3] {
    [a[0] as f64 - b[0] as f64, a[1] as f64 - b[1] as f64, a[2] as f64 - b[2] as f64]
}

pub(crate) fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

pub(crate) fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

pub(crate) fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

impl TriMesh {
    /// A closed mesh from rings of `segments` points each (flattened in `ring_points`) between a
    /// nose pole and a tail pole. Outward-oriented when rings advance along +x and the points of
    /// a ring run from +z towards +y.
    pub fn from_rings(nose: Vec3, ring_points: Vec<Vec3>, segments: usize, tail: Vec3) -> TriMesh {
        let m = segments;
        let n = ring_points.len() / m;
        let mut positions = Vec::with_capacity(n * m + 2);
        positions.push(nose);
        positions.extend(ring_points);
        positions.push(tail);
        let tail_id = (n * m + 1) as u32;
        let at = |k: usize, j: usize| (1 + (k - 1) * m + j % m) as u32;
        let mut triangles = Vec::with_capacity(2 * n * m);
        for j in 0..m {
            triangles.push([at(1, j), at(1, j + 1), 0]);
            triangles.push([at(n, j), tail_id, at(n, j + 1)]);
        }
        for k in 1..n {
            for j in 0..m {
                triangles.push([at(k, j), at(k + 1, j), at(k, j + 1)]);
                triangles.push([at(k + 1, j), at(k + 1, j + 1), at(k, j + 1)]);
            }
        }
        TriMesh { positions, triangles }
    }

    /// The three corner positions of triangle `t`.
    pub fn corners(&self, t: usize) -> [Vec3; 3] {
        let [a, b, c] = self.triangles[t];
        [self.positions[a as usize], self.positions[b as usize], self.positions[c as usize]]
    }

    /// Axis-aligned bounds `(min, max)`; `None` for a mesh without vertices.
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        let first = *self.positions.first()?;
        Some(self.positions.iter().fold((first, first), |(lo, hi), p| {
            ([lo[0].min(p[0]), lo[1].min(p[1]), lo[2].min(p[2])], [hi[0].max(p[0]), hi[1].max(p[1]), hi[2].max(p[2])])
        }))
    }

    /// Signed enclosed volume (positive for an outward-oriented closed mesh).
    pub fn signed_volume(&self) -> f64 {
        (0..self.triangles.len())
            .map(|t| {
                let [a, b, c] = self.corners(t);
                let a = [a[0] as f64, a[1] as f64, a[2] as f64];
                dot(a, cross(sub(b, [0.0; 3]), sub(c, [0.0; 3]))) / 6.0
            })
            .sum()
    }

    /// Centroid of the enclosed volume (the centre of buoyancy), from the signed tetrahedra
    /// each triangle makes with the origin; `None` for a mesh without volume.
    pub fn volume_centroid(&self) -> Option<[f64; 3]> {
        let mut moment = [0.0; 3];
        let mut volume = 0.0;
        for t in 0..self.triangles.len() {
            let [a, b, c] = self.corners(t);
            let v = dot(sub(a, [0.0; 3]), cross(sub(b, [0.0; 3]), sub(c, [0.0; 3]))) / 6.0;
            volume += v;
            for k in 0..3 {
                moment[k] += v * (a[k] as f64 + b[k] as f64 + c[k] as f64) / 4.0;
            }
        }
        (volume.abs() > 1e-12).then(|| moment.map(|m| m / volume))
    }

    /// Area of triangle `t`.
    pub fn triangle_area(&self, t: usize) -> f64 {
        let [a, b, c] = self.corners(t);
        0.5 * norm(cross(sub(b, a), sub(c, a)))
    }

    /// Total surface area.
    pub fn area(&self) -> f64 {
        (0..self.triangles.len()).map(|t| self.triangle_area(t)).sum()
    }

    /// Area of the silhouette projected on the y-z plane (the frontal area for flow along x).
    pub fn frontal_area(&self) -> f64 {
        const N: usize = 512;
        let Some((lo, hi)) = self.bounds() else {
            return 0.0;
        };
        let (y0, z0) = (lo[1] as f64, lo[2] as f64);
        let (dy, dz) = (((hi[1] - lo[1]) as f64 / N as f64).max(1e-12), ((hi[2] - lo[2]) as f64 / N as f64).max(1e-12));
        let mut covered = vec![false; N * N];
        for t in 0..self.triangles.len() {
            let c = self.corners(t);
            let p: Vec<(f64, f64)> = c.iter().map(|v| ((v[1] as f64 - y0) / dy, (v[2] as f64 - z0) / dz)).collect();
            let area2 = (p[1].0 - p[0].0) * (p[2].1 - p[0].1) - (p[2].0 - p[0].0) * (p[1].1 - p[0].1);
            if area2.abs() < 1e-12 {
                continue;
            }
            let iy0 = p.iter().map(|q| q.0).fold(f64::MAX, f64::min).floor().max(0.0) as usize;
            let iy1 = (p.iter().map(|q| q.0).fold(f64::MIN, f64::max).ceil() as usize).min(N);
            let iz0 = p.iter().map(|q| q.1).fold(f64::MAX, f64::min).floor().max(0.0) as usize;
            let iz1 = (p.iter().map(|q| q.1).fold(f64::MIN, f64::max).ceil() as usize).min(N);
            for iz in iz0..iz1 {
                for iy in iy0..iy1 {
                    let (y, z) = (iy as f64 + 0.5, iz as f64 + 0.5);
                    let e = |a: (f64, f64), b: (f64, f64)| (b.0 - a.0) * (z - a.1) - (b.1 - a.1) * (y - a.0);
                    let (e0, e1, e2) = (e(p[0], p[1]), e(p[1], p[2]), e(p[2], p[0]));
                    let inside = if area2 > 0.0 {
                        e0 >= 0.0 && e1 >= 0.0 && e2 >= 0.0
                    } else {
                        e0 <= 0.0 && e1 <= 0.0 && e2 <= 0.0
                    };
                    if inside {
                        covered[iz * N + iy] = true;
                    }
                }
            }
        }
        covered.iter().filter(|&&c| c).count() as f64 * dy * dz
    }

    /// All measures of the mesh.
    pub fn measures(&self) -> Measures {
        let (lo, hi) = self.bounds().unwrap_or(([0.0; 3], [0.0; 3]));
        Measures {
            volume: self.signed_volume(),
            wetted_area: self.area(),
            frontal_area: self.frontal_area(),
            length: (hi[0] - lo[0]) as f64,
            span: (hi[1] - lo[1]) as f64,
            height: (hi[2] - lo[2]) as f64,
        }
    }

    /// Per-vertex area weights (a third of each adjacent triangle's area), for surface averages.
    pub fn vertex_areas(&self) -> Vec<f64> {
        let mut w = vec![0.0; self.positions.len()];
        for t in 0..self.triangles.len() {
            let a = self.triangle_area(t) / 3.0;
            for &v in &self.triangles[t] {
                w[v as usize] += a;
            }
        }
        w
    }

    /// Area-weighted unit vertex normals.
    pub fn vertex_normals(&self) -> Vec<Vec3> {
        let mut n = vec![[0.0f64; 3]; self.positions.len()];
        for t in 0..self.triangles.len() {
            let [a, b, c] = self.corners(t);
            let f = cross(sub(b, a), sub(c, a));
            for &v in &self.triangles[t] {
                for k in 0..3 {
                    n[v as usize][k] += f[k];
                }
            }
        }
        n.iter()
            .map(|v| {
                let l = norm(*v).max(1e-30);
                [(v[0] / l) as f32, (v[1] / l) as f32, (v[2] / l) as f32]
            })
            .collect()
    }

    /// The mesh with every position mapped by `f`.
    pub fn map_positions(&self, f: impl Fn(Vec3) -> Vec3) -> TriMesh {
        TriMesh { positions: self.positions.iter().map(|&p| f(p)).collect(), triangles: self.triangles.clone() }
    }
}

/// Reference quantities of the coefficients. L/D does not depend on them.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct References {
    /// Reference area (m^2); default volume^(2/3).
    pub area: f64,
    /// Reference length (m); default the hull length.
    pub length: f64,
    /// Moment centre (m); default the centre of the hull's bounding box.
    pub moment_centre: [f64; 3],
}

impl References {
    /// The defaults for a hull: volume^(2/3), its length, its bounding-box centre.
    pub fn for_hull(hull: &TriMesh) -> References {
        let m = hull.measures();
        let (lo, hi) = hull.bounds().unwrap_or(([0.0; 3], [0.0; 3]));
        References {
            area: m.volume.max(0.0).powf(2.0 / 3.0),
            length: m.length,
            moment_centre: [0, 1, 2].map(|k| 0.5 * (lo[k] + hi[k]) as f64),
        }
    }
}

/// A unit cube, outward-oriented (for tests).
#[cfg(test)]
pub(crate) fn unit_cube() -> TriMesh {
    let positions = (0..8).map(|i| [(i & 1) as f32, ((i >> 1) & 1) as f32, ((i >> 2) & 1) as f32]).collect();
    let quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
    let triangles = quads.iter().flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]]).collect();
    TriMesh { positions, triangles }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cube_measures() {
        let m = unit_cube().measures();
        assert!((m.volume - 1.0).abs() < 1e-12, "{m:?}");
        assert!((m.wetted_area - 6.0).abs() < 1e-12);
        assert!((m.frontal_area - 1.0).abs() < 1e-9);
        assert_eq!((m.length, m.span, m.height), (1.0, 1.0, 1.0));
    }

    #[test]
    fn centroid_of_a_shifted_cube() {
        let cube = unit_cube().map_positions(|p| [p[0] + 2.0, p[1] - 1.0, p[2]]);
        let c = cube.volume_centroid().unwrap();
        for (got, want) in c.iter().zip([2.5, -0.5, 0.5]) {
            assert!((got - want).abs() < 1e-9, "{c:?}");
        }
    }
}
