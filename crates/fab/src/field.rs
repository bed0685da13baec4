//! The hull's signed distance in millimetres, positive inside: exact from parry's point
//! projection (a BVH over the triangles, the sign from its pseudo-normals), and a coarse grid of
//! the same values that answers, without a query, wherever a point is too far from the level
//! asked to matter (the distance is 1-Lipschitz, so the grid's value there has the right side).

use parry3d_f64::math::Vector;
use parry3d_f64::query::PointQuery;
use parry3d_f64::shape::{TriMesh, TriMeshFlags};

/// The signed distance to a closed hull.
pub(crate) struct HullField {
    mesh: TriMesh,
    grid: Grid,
}

/// Exact distances at the nodes of a regular grid over the hull's box.
struct Grid {
    origin: [f64; 3],
    step: f64,
    n: [usize; 3],
    values: Vec<f64>,
}

impl HullField {
    /// The field of the hull with these vertices (mm) and counter-clockwise triangles, with a
    /// coarse grid of `step` mm.
    pub(crate) fn new(points: &[[f64; 3]], triangles: &[[u32; 3]], step: f64) -> Option<HullField> {
        let vertices = points.iter().map(|p| Vector::new(p[0], p[1], p[2])).collect();
        let mesh = TriMesh::with_flags(vertices, triangles.to_vec(), TriMeshFlags::ORIENTED).ok()?;
        let (lo, hi) = bounds(points);
        let origin = lo.map(|c| c - step);
        let n = [0, 1, 2].map(|k| ((hi[k] - lo[k]) / step).ceil() as usize + 3);
        let mut field = HullField { mesh, grid: Grid { origin, step, n, values: Vec::new() } };
        let mut values = Vec::with_capacity(n[0] * n[1] * n[2]);
        for i in 0..n[0] {
            for j in 0..n[1] {
                for k in 0..n[2] {
                    values.push(field.exact(field.grid.node(i, j, k)));
                }
            }
        }
        field.grid.values = values;
        Some(field)
    }

    /// The signed distance at `p` (mm): positive inside the hull.
    pub(crate) fn exact(&self, p: [f64; 3]) -> f64 {
        let q = Vector::new(p[0], p[1], p[2]);
        let projection = self.mesh.project_local_point(q, true);
        let d = (projection.point - q).length();
        if projection.is_inside {
            d
        } else {
            -d
        }
    }

    /// The distance where the grid's bounds cannot tell which side of `level` `p` is on, else
    /// the grid's estimate kept within them, so on the same side of `level` as the exact value.
    /// The bounds leave about 2.5 M exact queries of the 15.8 M the 9-degree optimum's level set
    /// asks for (with the interpolation's own 1.7-cell margin it took 11.7 s, now 6.6-7.5 s).
    pub(crate) fn near(&self, p: [f64; 3], level: f64) -> f64 {
        match self.grid.bracket(p) {
            // (At a node the bounds meet, and round-off may cross them: then ask.)
            Some((lower, estimate, upper)) if lower <= upper && (level < lower || level > upper) => {
                estimate.max(lower).min(upper)
            }
            _ => self.exact(p),
        }
    }

    /// The deepest grid node's distance: about the radius of the largest ball inside the hull.
    pub(crate) fn deepest(&self) -> f64 {
        self.grid.values.iter().copied().fold(f64::MIN, f64::max)
    }
}

impl Grid {
    fn node(&self, i: usize, j: usize, k: usize) -> [f64; 3] {
        [
            self.origin[0] + i as f64 * self.step,
            self.origin[1] + j as f64 * self.step,
            self.origin[2] + k as f64 * self.step,
        ]
    }

    fn value(&self, i: usize, j: usize, k: usize) -> f64 {
        self.values[(i * self.n[1] + j) * self.n[2] + k]
    }

    /// What the nodes around `p` say of the distance there: bounds from each of the eight
    /// (the distance is 1-Lipschitz, so it is within |p - node| of every node's value), the
    /// tightest pair kept, and the trilinear estimate between them, in one pass over the
    /// corners; `None` outside the grid. On a flat stretch of surface the bounds are within a
    /// few millimetres of each other even mid-cell, where the interpolation alone is only good
    /// to 1.7 cells.
    fn bracket(&self, p: [f64; 3]) -> Option<(f64, f64, f64)> {
        let mut cell = [0usize; 3];
        let mut t = [0.0; 3];
        for k in 0..3 {
            let u = (p[k] - self.origin[k]) / self.step;
            if !(0.0..(self.n[k] - 1) as f64).contains(&u) {
                return None;
            }
            cell[k] = u as usize;
            t[k] = u - cell[k] as f64;
        }
        let [i, j, k] = cell;
        let (mut sum, mut lower, mut upper) = (0.0, f64::MIN, f64::MAX);
        for (di, wi) in [(0, 1.0 - t[0]), (1, t[0])] {
            for (dj, wj) in [(0, 1.0 - t[1]), (1, t[1])] {
                for (dk, wk) in [(0, 1.0 - t[2]), (1, t[2])] {
                    let v = self.value(i + di, j + dj, k + dk);
                    sum += wi * wj * wk * v;
                    let c = self.node(i + di, j + dj, k + dk);
                    let r = ((p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2) + (p[2] - c[2]).powi(2)).sqrt();
                    lower = lower.max(v - r);
                    upper = upper.min(v + r);
                }
            }
        }
        Some((lower, sum, upper))
    }
}

/// The axis-aligned box of `points`.
pub(crate) fn bounds(points: &[[f64; 3]]) -> ([f64; 3], [f64; 3]) {
    let mut lo = [f64::MAX; 3];
    let mut hi = [f64::MIN; 3];
    for p in points {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    (lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A cube of side 2 centred on the origin.
    fn cube() -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
        let m = crate::PartMesh::cuboid([-1.0; 3], [1.0; 3]);
        (m.positions, m.triangles)
    }

    #[test]
    fn distances_are_positive_inside_and_the_grid_keeps_their_side() {
        let (p, t) = cube();
        let f = HullField::new(&p, &t, 0.25).unwrap();
        assert!((f.exact([0.0, 0.0, 0.0]) - 1.0).abs() < 1e-9);
        assert!((f.exact([0.5, 0.0, 0.0]) - 0.5).abs() < 1e-9);
        assert!((f.exact([3.0, 0.0, 0.0]) + 2.0).abs() < 1e-9);
        assert!((f.deepest() - 1.0).abs() < 1e-9);
        for x in [-2.5, -1.3, -0.9, -0.2, 0.0, 0.4, 0.95, 1.6] {
            for level in [0.0, 0.3] {
                let (near, exact) = (f.near([x, 0.1, -0.2], level), f.exact([x, 0.1, -0.2]));
                assert_eq!(near > level, exact > level, "x {x} level {level}: {near} against {exact}");
            }
        }
    }
}
