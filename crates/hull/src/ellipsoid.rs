//! The rest shape: a closed triangulated ellipsoid, body along x (nose at -x), up along z.

use crate::mesh::TriMesh;

/// An ellipsoid and how finely to triangulate it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ellipsoid {
    /// Extent along x (m).
    pub length: f64,
    /// Extent along y (m).
    pub width: f64,
    /// Extent along z (m).
    pub height: f64,
    /// Resolution: `10 * r` stations along the body and `8 * r` points around each.
    pub resolution: usize,
}

impl Default for Ellipsoid {
    /// 1.1 m long, 0.2 m across (the paper's shell length), 5122 vertices.
    fn default() -> Self {
        Ellipsoid { length: 1.1, width: 0.2, height: 0.2, resolution: 8 }
    }
}

impl Ellipsoid {
    /// Number of stations along x (excluding the two poles).
    pub fn stations(&self) -> usize {
        10 * self.resolution.max(1)
    }

    /// Number of points around each station; even, so the mesh is mirror-symmetric in y.
    pub fn segments(&self) -> usize {
        8 * self.resolution.max(1)
    }

    /// The triangulated surface. Stations sit at equal steps of the parametric angle (denser at
    /// nose and tail, where curvature is high); ring points are mirror images in y, so a
    /// symmetric deformation gives an exactly symmetric mesh. Vertex 0 is the nose pole, the
    /// last vertex the tail pole.
    ///
    /// ```
    /// let mesh = glidewright_hull::Ellipsoid::default().mesh();
    /// assert_eq!(mesh.positions.len(), 80 * 64 + 2);
    /// ```
    pub fn mesh(&self) -> TriMesh {
        let (n, m) = (self.stations(), self.segments());
        let (a, b, c) = (self.length / 2.0, self.width / 2.0, self.height / 2.0);
        let mut rings = Vec::with_capacity(n * m);
        for k in 1..=n {
            let theta = std::f64::consts::PI * k as f64 / (n + 1) as f64;
            for j in 0..m {
                let phi = 2.0 * std::f64::consts::PI * j as f64 / m as f64;
                // Exact mirror pairs: point m - j is point j with y negated.
                let (sp, cp) = if j > m / 2 {
                    let (s, c) = (2.0 * std::f64::consts::PI * (m - j) as f64 / m as f64).sin_cos();
                    (-s, c)
                } else {
                    phi.sin_cos()
                };
                rings.push([(-a * theta.cos()) as f32, (b * theta.sin() * sp) as f32, (c * theta.sin() * cp) as f32]);
            }
        }
        TriMesh::from_rings([-a as f32, 0.0, 0.0], rings, m, [a as f32, 0.0, 0.0])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ellipsoid_is_a_valid_closed_hull_with_the_right_volume() {
        let e = Ellipsoid::default();
        let mesh = e.mesh();
        crate::validity::check(&mesh).unwrap();
        let exact = std::f64::consts::PI / 6.0 * e.length * e.width * e.height;
        let m = mesh.measures();
        assert!((m.volume / exact - 1.0).abs() < 0.01, "{} vs {exact}", m.volume);
        assert!((m.length - 1.1).abs() < 1e-6);
    }
}
