//! Mean value coordinates for closed triangle cages (Ju, Schaefer and Warren, "Mean value
//! coordinates for closed triangular meshes", SIGGRAPH 2005), and the linear deformation they
//! define.
//!
//! Written here rather than taken from a crate: no maintained Rust crate computes 3D mean value
//! coordinates, and the algorithm is forty lines. The weights are smooth inside the cage and
//! reproduce affine maps exactly (sum to one, reproduce linear functions), which the tests check.

use crate::mesh::Vec3;

/// The weight matrix: deformed vertex `v` = sum over handles `h` of `w[h][v] * handle[h]`.
/// Stored handle-major so deformation is a sequence of contiguous axpy loops.
#[derive(Clone, Debug)]
pub struct Weights {
    vertices: usize,
    handles: usize,
    w: Vec<f32>,
}

/// Mean value coordinates of `x` with respect to the cage `(verts, tris)`; sums to 1.
pub fn mean_value_coordinates(x: [f64; 3], verts: &[Vec3], tris: &[[u32; 3]]) -> Vec<f64> {
    let n = verts.len();
    let mut w = vec![0.0f64; n];
    let mut d = vec![0.0f64; n];
    let mut u = vec![[0.0f64; 3]; n];
    for (j, p) in verts.iter().enumerate() {
        let v = [p[0] as f64 - x[0], p[1] as f64 - x[1], p[2] as f64 - x[2]];
        let len = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        if len < 1e-10 {
            w[j] = 1.0;
            return w;
        }
        d[j] = len;
        u[j] = [v[0] / len, v[1] / len, v[2] / len];
    }
    let eps = 1e-9;
    for t in tris {
        let idx = [t[0] as usize, t[1] as usize, t[2] as usize];
        let mut theta = [0.0f64; 3];
        for i in 0..3 {
            let a = u[idx[(i + 1) % 3]];
            let b = u[idx[(i + 2) % 3]];
            let l = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
            theta[i] = 2.0 * (l / 2.0).min(1.0).asin();
        }
        let h = (theta[0] + theta[1] + theta[2]) / 2.0;
        if std::f64::consts::PI - h < eps {
            // x lies on this triangle: 2D barycentric coordinates.
            let mut bw = [0.0; 3];
            for i in 0..3 {
                bw[i] = theta[i].sin() * d[idx[(i + 2) % 3]] * d[idx[(i + 1) % 3]];
            }
            let s: f64 = bw.iter().sum();
            let mut out = vec![0.0; n];
            for i in 0..3 {
                out[idx[i]] = bw[i] / s;
            }
            return out;
        }
        let (u0, u1, u2) = (u[idx[0]], u[idx[1]], u[idx[2]]);
        let det = u0[0] * (u1[1] * u2[2] - u1[2] * u2[1]) - u0[1] * (u1[0] * u2[2] - u1[2] * u2[0])
            + u0[2] * (u1[0] * u2[1] - u1[1] * u2[0]);
        let sign = if det < 0.0 { -1.0 } else { 1.0 };
        let mut c = [0.0; 3];
        let mut s = [0.0; 3];
        let mut skip = false;
        for i in 0..3 {
            let (tp, tm) = (theta[(i + 1) % 3], theta[(i + 2) % 3]);
            c[i] = 2.0 * h.sin() * (h - theta[i]).sin() / (tp.sin() * tm.sin()) - 1.0;
            s[i] = sign * (1.0 - c[i] * c[i]).max(0.0).sqrt();
            if s[i].abs() <= eps {
                skip = true; // x is on the triangle's plane but outside it: no contribution
            }
        }
        if skip {
            continue;
        }
        for i in 0..3 {
            let (ip, im) = ((i + 1) % 3, (i + 2) % 3);
            w[idx[i]] += (theta[i] - c[ip] * theta[im] - c[im] * theta[ip]) / (d[idx[i]] * theta[ip].sin() * s[im]);
        }
    }
    let total: f64 = w.iter().sum();
    for v in &mut w {
        *v /= total;
    }
    w
}

impl Weights {
    /// Weights of every point in `points` with respect to the cage.
    pub fn compute(points: &[Vec3], cage: &[Vec3], tris: &[[u32; 3]]) -> Weights {
        let (nv, nh) = (points.len(), cage.len());
        let mut w = vec![0.0f32; nv * nh];
        for (v, p) in points.iter().enumerate() {
            let c = mean_value_coordinates([p[0] as f64, p[1] as f64, p[2] as f64], cage, tris);
            for (h, cw) in c.iter().enumerate() {
                w[h * nv + v] = *cw as f32;
            }
        }
        Weights { vertices: nv, handles: nh, w }
    }

    /// Number of deformed points.
    pub fn vertices(&self) -> usize {
        self.vertices
    }

    /// Number of handles.
    pub fn handles(&self) -> usize {
        self.handles
    }

    /// Weight of handle `h` on vertex `v`.
    pub fn get(&self, v: usize, h: usize) -> f32 {
        self.w[h * self.vertices + v]
    }

    /// The weights of all vertices on handle `h`.
    pub fn column(&self, h: usize) -> &[f32] {
        &self.w[h * self.vertices..(h + 1) * self.vertices]
    }

    /// `out[v] = rest[v] + sum_h w[h][v] * offsets[h]`: exact for any cage because the weights
    /// sum to one, and handles that did not move cost nothing (a single dragged handle is one
    /// axpy). `scratch` holds three planes of `vertices` floats between calls.
    pub fn deform_offsets(&self, rest: &[Vec3], offsets: &[Vec3], scratch: &mut Vec<f32>, out: &mut Vec<Vec3>) {
        let nv = self.vertices;
        scratch.clear();
        scratch.resize(3 * nv, 0.0);
        let (xs, rest_planes) = scratch.split_at_mut(nv);
        let (ys, zs) = rest_planes.split_at_mut(nv);
        for (h, o) in offsets.iter().enumerate() {
            if o[0] == 0.0 && o[1] == 0.0 && o[2] == 0.0 {
                continue;
            }
            let col = self.column(h);
            for (((x, y), z), &w) in xs.iter_mut().zip(ys.iter_mut()).zip(zs.iter_mut()).zip(col) {
                *x += w * o[0];
                *y += w * o[1];
                *z += w * o[2];
            }
        }
        out.clear();
        out.extend(rest.iter().enumerate().map(|(v, r)| [r[0] + xs[v], r[1] + ys[v], r[2] + zs[v]]));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cage::Cage;

    #[test]
    fn coordinates_sum_to_one_and_reproduce_position() {
        let cage = Cage::around(1.1, 0.2, 0.2);
        for x in [[0.0, 0.0, 0.0], [0.3, 0.05, -0.07], [-0.5, 0.0, 0.01], [0.54, -0.01, 0.0]] {
            let w = mean_value_coordinates(x, &cage.rest, &cage.triangles);
            let sum: f64 = w.iter().sum();
            assert!((sum - 1.0).abs() < 1e-12);
            assert!(w.iter().all(|&v| v > -1e-12), "MVC are positive inside this cage");
            for k in 0..3 {
                let r: f64 = w.iter().zip(&cage.rest).map(|(a, p)| a * p[k] as f64).sum();
                assert!((r - x[k]).abs() < 1e-9, "axis {k}: {r} vs {}", x[k]);
            }
        }
    }
}
