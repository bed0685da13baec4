//! Shape features of a hull that the flow cares about, as dimensionless numbers: what the
//! surrogate may take beside the design vector (issue "predictions a designer can trust").
//!
//! The force coefficients are made dimensionless with volume^(2/3) and the length
//! ([`crate::References::for_hull`]), so the features are too: areas over volume^(2/3),
//! extents over the length. Projected areas are `1/2 sum |n . d| A` over the triangles, the
//! silhouette's area for a convex body and a smooth stand-in for a concave one (the rasterised
//! silhouette of [`crate::TriMesh::frontal_area`] is 100x slower and steps as vertices cross
//! its pixels, which a network's input must not).

use crate::cage::Cage;
use crate::mesh::{cross, sub, TriMesh, Vec3};
use crate::mvc::mean_value_coordinates;
use crate::Ellipsoid;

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

/// The feature mesh: an ellipsoid of [`FEATURE_STATIONS`] stations of [`FEATURE_SEGMENTS`]
/// points, about the cage's own resolution (7 stations of 8 handles), so every handle moves
/// some of its vertices. The features are integrals over the whole hull, which such a mesh
/// gives to a few per cent of the designer's 5122-vertex one and smoothly in the design
/// vector; a model computes them for every prediction, where even a 322-vertex mesh cost 5-8x
/// the network (docs/data/features-at-2059).
pub const FEATURE_STATIONS: usize = 10;
/// Points around each station of the feature mesh (even: the mesh is mirror-symmetric in y).
pub const FEATURE_SEGMENTS: usize = 8;

/// Rows the feature kernel works on at once: its arrays of this many f32 are what LLVM
/// vectorises, one register each (AVX natively; simd128's v128 in wasm, whose engines have
/// only 16 of them on x86-64, which eight named sums of two each would fill: four lanes ran
/// the features model 3 % faster there). Each lane is its own row, so the width changes no
/// result.
#[cfg(not(target_arch = "wasm32"))]
const LANES: usize = 8;
#[cfg(target_arch = "wasm32")]
const LANES: usize = 4;
type Lanes = [f32; LANES];

// Lane helpers as plain loops: closures (`from_fn`, `map`) are functions of their own, which
// LLVM did not inline into the AVX2 build (a call and a `vzeroupper` per use).
#[inline(always)]
fn lanewise(a: &Lanes, b: &Lanes, op: impl Fn(f32, f32) -> f32) -> Lanes {
    let mut out = [0f32; LANES];
    for l in 0..LANES {
        out[l] = op(a[l], b[l]);
    }
    out
}
#[inline(always)]
fn plus(a: &Lanes, b: &Lanes) -> Lanes {
    lanewise(a, b, |x, y| x + y)
}
#[inline(always)]
fn minus(a: &Lanes, b: &Lanes) -> Lanes {
    lanewise(a, b, |x, y| x - y)
}
#[inline(always)]
fn times(a: &Lanes, b: &Lanes) -> Lanes {
    lanewise(a, b, |x, y| x * y)
}
#[inline(always)]
fn abs(a: &Lanes) -> Lanes {
    lanewise(a, a, |x, _| x.abs())
}
#[inline(always)]
fn sqrt(a: &Lanes) -> Lanes {
    lanewise(a, a, |x, _| x.sqrt())
}

/// The features of hulls by design vector, for training and inference alike (native and
/// wasm run this same f32 code, so a model sees the same numbers in both).
///
/// **Why it is fast.** Every hull is mirror-symmetric in y, so only the feature mesh's y >= 0
/// half is deformed and integrated (the closed hull's integrals are twice the half's: the
/// mirror plane adds no volume). The deformation is linear, so each axis of each vertex is its
/// rest coordinate plus the design-vector entries that move that axis, each times a combined
/// weight (the handle's mean value coordinate plus its mirror's): 95 multiply-adds a vertex
/// instead of 58 handles x 3 axes. And eight rows (four in wasm) run side by side through one
/// loop, whose arrays LLVM turns into SIMD (no `unsafe`, the same code in wasm), four vertices
/// at a time so the additions' chains overlap. `cargo bench -p glidewright-hull` (features)
/// and `tests/browser/bench-surrogate.js` time it: 0.34 us a row natively, 1.6-1.8 us in wasm.
#[derive(Clone, Debug)]
pub struct FeatureSpace {
    /// Vertices of the half mesh.
    vertices: usize,
    /// Rest coordinate of each half-mesh vertex, by axis (zero-padded to whole blocks of
    /// [`VERTEX_BLOCK`]).
    rest: [Vec<f32>; 3],
    /// The design-vector entries that move each axis.
    movers: [Vec<usize>; 3],
    /// `[axis][vertex block][mover][vertex in the block]`: how far the vertex moves along the
    /// axis per unit of the entry (zero for the padding), in the order the kernel reads them.
    weights: [Vec<f32>; 3],
    /// The half mesh's triangles, outward as in the closed hull.
    triangles: Vec<[u32; 3]>,
}

impl Default for FeatureSpace {
    fn default() -> Self {
        FeatureSpace::new(FEATURE_STATIONS, FEATURE_SEGMENTS)
    }
}

impl FeatureSpace {
    /// The feature space over an ellipsoid of `stations` x `segments` (even) points, the
    /// default's size and cage.
    pub fn new(stations: usize, segments: usize) -> FeatureSpace {
        let e = Ellipsoid::default();
        let (n, m) = (stations.max(1), 2 * (segments / 2).max(1));
        let half = m / 2 + 1; // points j = 0 (top) ..= m / 2 (bottom), both on the plane y = 0
        let (a, b, c) = (e.length / 2.0, e.width / 2.0, e.height / 2.0);
        let mut points = vec![[-a, 0.0, 0.0]];
        for k in 1..=n {
            let theta = std::f64::consts::PI * k as f64 / (n + 1) as f64;
            for j in 0..half {
                let (sp, cp) = (std::f64::consts::PI * j as f64 / (m / 2) as f64).sin_cos();
                let y = if j == 0 || j == m / 2 { 0.0 } else { b * theta.sin() * sp };
                points.push([-a * theta.cos(), y, c * theta.sin() * cp]);
            }
        }
        points.push([a, 0.0, 0.0]);
        let tail = (points.len() - 1) as u32;
        let at = |k: usize, j: usize| (1 + (k - 1) * half + j) as u32;
        let mut triangles = Vec::with_capacity(n * m);
        for j in 0..m / 2 {
            triangles.push([at(1, j), at(1, j + 1), 0]);
            triangles.push([at(n, j), tail, at(n, j + 1)]);
            for k in 1..n {
                triangles.push([at(k, j), at(k + 1, j), at(k, j + 1)]);
                triangles.push([at(k + 1, j), at(k + 1, j + 1), at(k, j + 1)]);
            }
        }

        let cage = Cage::around(e.length, e.width, e.height);
        let on_plane = |p: &[f64; 3]| p[1] == 0.0;
        let mut movers: [Vec<usize>; 3] = Default::default();
        for (i, slot) in cage.slots.iter().enumerate() {
            movers[slot.axis].push(i);
        }
        let mut weights: [Vec<f32>; 3] = Default::default();
        for p in &points {
            let w = mean_value_coordinates(*p, &cage.rest, &cage.triangles);
            for (axis, movers) in movers.iter().enumerate() {
                weights[axis].extend(movers.iter().map(|&i| {
                    let slot = cage.slots[i];
                    let mirror = cage.mirror[slot.handle];
                    // A vertex on the plane stays there: its handle and the mirror's pull equally
                    // and oppositely in y.
                    if axis == 1 && on_plane(p) {
                        0.0
                    } else if mirror == slot.handle {
                        w[slot.handle] as f32
                    } else {
                        let sign = if axis == 1 { -1.0 } else { 1.0 };
                        (w[slot.handle] + sign * w[mirror]) as f32
                    }
                }));
            }
        }
        let vertices = points.len();
        let padded = vertices.div_ceil(VERTEX_BLOCK) * VERTEX_BLOCK;
        let rest = [0, 1, 2].map(|k| {
            let mut rest: Vec<f32> = points.iter().map(|p| p[k] as f32).collect();
            rest.resize(padded, 0.0);
            rest
        });
        let weights = [0, 1, 2].map(|axis| {
            let k = movers[axis].len();
            let mut blocked = vec![0f32; padded * k];
            for v in 0..vertices {
                for m in 0..k {
                    blocked[(v / VERTEX_BLOCK) * k * VERTEX_BLOCK + m * VERTEX_BLOCK + v % VERTEX_BLOCK] =
                        weights[axis][v * k + m];
                }
            }
            blocked
        });
        FeatureSpace { vertices, rest, movers, weights, triangles }
    }

    /// Vertices of the half mesh the features are measured on.
    pub fn vertices(&self) -> usize {
        self.vertices
    }

    /// Multiply-adds of one row's deformation (every axis's weights, the padding of the last
    /// vertex block included, as the kernel runs them): the features' share of a prediction's
    /// cost.
    pub fn multiply_adds(&self) -> usize {
        self.weights.iter().map(Vec::len).sum()
    }

    /// The closed feature mesh of `params` (the half and its mirror image), for checks and
    /// pictures: [`features`] of it at an angle is what [`FeatureSpace::features_of`] gives.
    pub fn mesh(&self, params: &[f64]) -> TriMesh {
        let mut scratch = Vec::new();
        self.deform_lanes(&[(params, 0.0)], &mut scratch);
        let nv = self.vertices();
        let half: Vec<Vec3> = (0..nv).map(|v| [0, 1, 2].map(|k| scratch[(k * nv + v) * LANES])).collect();
        // Mirror images of the vertices off the plane; the plane's are shared.
        let mut positions = half.clone();
        let mut image = Vec::with_capacity(nv);
        for (v, p) in half.iter().enumerate() {
            if p[1] == 0.0 {
                image.push(v as u32);
            } else {
                image.push(positions.len() as u32);
                positions.push([p[0], -p[1], p[2]]);
            }
        }
        let mut triangles = self.triangles.clone();
        triangles
            .extend(self.triangles.iter().map(|t| [image[t[0] as usize], image[t[2] as usize], image[t[1] as usize]]));
        TriMesh { positions, triangles }
    }

    /// The same features for designs given by their coordinates `y` in an affine span of the
    /// design space, `p = centre + sum_d y_d basis[d]` (the base shapes' span, where every
    /// design the morphs, the optimiser and the data set make lies): each vertex moves by
    /// the `basis.len()` coordinates instead of the ~32 entries that move its axis, the
    /// weights folded in f64 and rounded once. [`FeatureSpace::features_of`] of this space
    /// takes rows of coordinates (extra entries after `basis.len()` are not read).
    pub fn on_span(&self, centre: &[f64], basis: &[Vec<f64>]) -> FeatureSpace {
        let (nv, dims) = (self.vertices, basis.len());
        let padded = self.rest[0].len();
        let rest = [0, 1, 2].map(|axis| {
            (0..padded)
                .map(|v| {
                    let moved: f64 = (0..self.movers[axis].len())
                        .map(|m| self.weight(axis, v, m) as f64 * centre[self.movers[axis][m]])
                        .sum();
                    if v < nv {
                        (self.rest[axis][v] as f64 + moved) as f32
                    } else {
                        0.0
                    }
                })
                .collect()
        });
        let weights = [0, 1, 2].map(|axis| {
            let mut blocked = vec![0f32; padded * dims];
            for v in 0..nv {
                for (d, q) in basis.iter().enumerate() {
                    let w: f64 = (0..self.movers[axis].len())
                        .map(|m| self.weight(axis, v, m) as f64 * q[self.movers[axis][m]])
                        .sum();
                    blocked[(v / VERTEX_BLOCK) * dims * VERTEX_BLOCK + d * VERTEX_BLOCK + v % VERTEX_BLOCK] = w as f32;
                }
            }
            blocked
        });
        let movers = [(); 3].map(|_| (0..dims).collect());
        FeatureSpace { vertices: nv, rest, movers, weights, triangles: self.triangles.clone() }
    }

    /// The weight of mover `m` of `axis` at vertex `v`.
    fn weight(&self, axis: usize, v: usize, m: usize) -> f32 {
        let k = self.movers[axis].len();
        self.weights[axis][(v / VERTEX_BLOCK) * k * VERTEX_BLOCK + m * VERTEX_BLOCK + v % VERTEX_BLOCK]
    }

    /// The features of each row (a checked design vector, or a span's coordinates for
    /// [`FeatureSpace::on_span`], and an angle in degrees), appended to `out`: `None` where
    /// the hull has no positive volume. `scratch` is reused between calls.
    pub fn features_of<E: Entry>(
        &self,
        rows: &[(&[E], f64)],
        scratch: &mut Vec<f32>,
        out: &mut Vec<Option<[f32; FEATURES]>>,
    ) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: this CPU has AVX2, the one target feature `features_avx2` is built with.
            return unsafe { self.features_avx2(rows, scratch, out) };
        }
        self.features_lanes(rows, scratch, out)
    }

    /// [`FeatureSpace::features_of`] with AVX2's 8-wide registers (one per array of lanes,
    /// against two SSE2 ones): the same IEEE operations (no FMA), so the same bits.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn features_avx2<E: Entry>(
        &self,
        rows: &[(&[E], f64)],
        scratch: &mut Vec<f32>,
        out: &mut Vec<Option<[f32; FEATURES]>>,
    ) {
        self.features_lanes(rows, scratch, out)
    }

    #[inline(always)]
    fn features_lanes<E: Entry>(
        &self,
        rows: &[(&[E], f64)],
        scratch: &mut Vec<f32>,
        out: &mut Vec<Option<[f32; FEATURES]>>,
    ) {
        for chunk in rows.chunks(LANES) {
            self.deform_lanes(chunk, scratch);
            self.integrate_lanes(chunk, scratch, out);
        }
    }

    /// `scratch[(axis * vertices + v) * LANES + lane]`: the half mesh of each row of `chunk`
    /// (at most [`LANES`]; missing lanes repeat the last row), then the movers' entries
    /// `[axis][mover][lane]` after them.
    #[inline(always)]
    fn deform_lanes<E: Entry>(&self, chunk: &[(&[E], f64)], scratch: &mut Vec<f32>) {
        let nv = self.vertices();
        let movers: usize = self.movers.iter().map(Vec::len).sum();
        scratch.clear();
        scratch.resize((3 * nv + movers) * LANES, 0.0);
        let (positions, entries) = scratch.split_at_mut(3 * nv * LANES);
        let mut at = 0;
        for movers in &self.movers {
            for &i in movers {
                for lane in 0..LANES {
                    entries[at * LANES + lane] = chunk[lane.min(chunk.len() - 1)].0[i].to_f32();
                }
                at += 1;
            }
        }
        let mut first = 0;
        for axis in 0..3 {
            let k = self.movers[axis].len();
            let entries = &entries[first * LANES..(first + k) * LANES];
            first += k;
            let out = &mut positions[axis * nv * LANES..(axis + 1) * nv * LANES];
            let blocks =
                self.weights[axis].chunks_exact(k * VERTEX_BLOCK).zip(self.rest[axis].chunks_exact(VERTEX_BLOCK));
            for (block, (weights, rest)) in blocks.enumerate() {
                let rest: &[f32; VERTEX_BLOCK] = rest.try_into().expect("a block of rest coordinates");
                let mut acc = [[0f32; LANES]; VERTEX_BLOCK];
                for (acc, &r) in acc.iter_mut().zip(rest) {
                    *acc = [r; LANES];
                }
                for (w, e) in weights.chunks_exact(VERTEX_BLOCK).zip(entries.chunks_exact(LANES)) {
                    let (w, e): (&[f32; VERTEX_BLOCK], &Lanes) =
                        (w.try_into().expect("a block of weights"), e.try_into().expect("LANES entries"));
                    for b in 0..VERTEX_BLOCK {
                        for lane in 0..LANES {
                            acc[b][lane] += w[b] * e[lane];
                        }
                    }
                }
                for (b, acc) in acc.iter().enumerate() {
                    let v = block * VERTEX_BLOCK + b;
                    if v < nv {
                        out[v * LANES..(v + 1) * LANES].copy_from_slice(acc);
                    }
                }
            }
        }
    }

    /// The features of the half meshes [`FeatureSpace::deform_lanes`] left in `scratch`.
    #[inline(always)]
    fn integrate_lanes<E>(&self, chunk: &[(&[E], f64)], scratch: &[f32], out: &mut Vec<Option<[f32; FEATURES]>>) {
        let nv = self.vertices();
        let lanes = |axis: usize, v: u32| -> &Lanes {
            let at = (axis * nv + v as usize) * LANES;
            scratch[at..at + LANES].try_into().expect("LANES floats")
        };
        let (mut cos, mut sin): (Lanes, Lanes) = ([0.0; LANES], [0.0; LANES]);
        for lane in 0..LANES {
            let a = chunk[lane.min(chunk.len() - 1)].1.to_radians();
            (cos[lane], sin[lane]) = (a.cos() as f32, a.sin() as f32);
        }
        // Sums over the half: 6 x volume (p . n), its first moments in x and z (times 4),
        // |n|, |n_x|, |n_y|, |n_z| and |n . flow| (each twice the area). Whole-lane operations,
        // which LLVM keeps in vector registers (a loop over lanes around scalar code it did not).
        // Eight named sums, not an array of them: LLVM kept an array's rows on the stack,
        // loading and storing each on every triangle.
        let zero = [0f32; LANES];
        let (mut six_v, mut x_moment, mut z_moment, mut area) = (zero, zero, zero, zero);
        let (mut ax, mut ay, mut az, mut a_flow) = (zero, zero, zero, zero);
        for t in &self.triangles {
            let [p, q, r] = [t[0], t[1], t[2]];
            let (px, py, pz) = (lanes(0, p), lanes(1, p), lanes(2, p));
            let (qx, qz) = (lanes(0, q), lanes(2, q));
            let (rx, rz) = (lanes(0, r), lanes(2, r));
            let e = [minus(qx, px), minus(lanes(1, q), py), minus(qz, pz)];
            let f = [minus(rx, px), minus(lanes(1, r), py), minus(rz, pz)];
            let n = [
                minus(&times(&e[1], &f[2]), &times(&e[2], &f[1])),
                minus(&times(&e[2], &f[0]), &times(&e[0], &f[2])),
                minus(&times(&e[0], &f[1]), &times(&e[1], &f[0])),
            ];
            let six = plus(&plus(&times(px, &n[0]), &times(py, &n[1])), &times(pz, &n[2]));
            six_v = plus(&six_v, &six);
            x_moment = plus(&x_moment, &times(&six, &plus(&plus(px, qx), rx)));
            z_moment = plus(&z_moment, &times(&six, &plus(&plus(pz, qz), rz)));
            area = plus(&area, &sqrt(&plus(&plus(&times(&n[0], &n[0]), &times(&n[1], &n[1])), &times(&n[2], &n[2]))));
            ax = plus(&ax, &abs(&n[0]));
            ay = plus(&ay, &abs(&n[1]));
            az = plus(&az, &abs(&n[2]));
            a_flow = plus(&a_flow, &abs(&plus(&times(&cos, &n[0]), &times(&sin, &n[2]))));
        }
        let sums = [six_v, x_moment, z_moment, area, ax, ay, az, a_flow];
        let (mut lo, mut hi) = ([[f32::INFINITY; LANES]; 3], [[f32::NEG_INFINITY; LANES]; 3]);
        for axis in 0..3 {
            for v in 0..nv as u32 {
                let x = lanes(axis, v);
                lo[axis] = lanewise(&lo[axis], x, f32::min);
                hi[axis] = lanewise(&hi[axis], x, f32::max);
            }
        }
        out.extend((0..chunk.len()).map(|lane| {
            // The closed hull: twice the half (the mirror plane adds no volume, no moment). The
            // last steps in f64, whose roots native and wasm round alike once back in f32.
            let s = |k: usize| 2.0 * sums[k][lane] as f64;
            let volume = s(0) / 6.0;
            if volume.is_nan() || volume <= 1e-12 {
                return None;
            }
            let centroid = |k: usize| s(k) / (4.0 * s(0));
            let extent = |k: usize| (hi[k][lane] - lo[k][lane]) as f64;
            let centre = |k: usize| 0.5 * (hi[k][lane] + lo[k][lane]) as f64;
            let (length, span, height) = (extent(0), 2.0 * hi[1][lane] as f64, extent(2));
            let scale = volume.powf(2.0 / 3.0);
            Some(
                [
                    0.5 * s(3) / scale,
                    0.25 * s(4) / scale,
                    0.25 * s(6) / scale,
                    0.25 * s(5) / scale,
                    0.25 * s(7) / scale,
                    length / volume.cbrt(),
                    span / length,
                    height / length,
                    (centroid(1) - centre(0)) / length,
                    (centroid(2) - centre(2)) / height,
                ]
                .map(|f| f as f32),
            )
        }));
    }
}

/// An entry of a design vector or of a span's coordinates, as the kernel reads it.
pub trait Entry: Copy {
    /// The entry in f32, the kernel's precision.
    fn to_f32(self) -> f32;
}
impl Entry for f64 {
    fn to_f32(self) -> f32 {
        self as f32
    }
}
impl Entry for f32 {
    fn to_f32(self) -> f32 {
        self
    }
}

/// Vertices deformed side by side: each has its own chain of additions, so the adds' latency
/// overlaps (one vertex at a time waited on every add of its ~32 movers, 2.6x slower).
const VERTEX_BLOCK: usize = 4;

/// The features of a closed, outward-oriented `mesh` seen by a freestream at `aoa_deg` (nose
/// at -x, the flow along +x tilted up by the angle, as the CFD case turns it). The centroid
/// entries are the centre of buoyancy's place within the bounding box (0 at its centre): how
/// far the volume sits forward and how far it sits up, which sets the moment and the lift at
/// zero angle. `None` for a mesh without positive volume. The definition, in f64 on any mesh:
/// [`FeatureSpace`] computes it fast on the feature mesh (a test holds the two together).
pub fn features(mesh: &TriMesh, aoa_deg: f64) -> Option<[f64; FEATURES]> {
    let (lo, hi) = mesh.bounds()?;
    let (cos, sin) = (aoa_deg.to_radians().cos(), aoa_deg.to_radians().sin());
    let (mut volume, mut area, mut moment) = (0.0, 0.0, [0.0; 3]);
    let mut projected = [0.0; 3]; // along x, z and y
    let mut along_flow = 0.0;
    for t in &mesh.triangles {
        let [p, q, r] = t.map(|i| mesh.positions[i as usize]);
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
        along_flow += 0.25 * (cos * n[0] + sin * n[2]).abs();
    }
    if volume.is_nan() || volume <= 1e-12 {
        return None;
    }
    let extent = |k: usize| (hi[k] - lo[k]) as f64;
    let centre = |k: usize| 0.5 * (hi[k] + lo[k]) as f64;
    let (length, span, height) = (extent(0), extent(1), extent(2));
    let scale = volume.powf(2.0 / 3.0);
    Some([
        area / scale,
        projected[0] / scale,
        projected[1] / scale,
        projected[2] / scale,
        along_flow / scale,
        length / volume.cbrt(),
        span / length,
        height / length,
        (moment[0] / volume - centre(0)) / length,
        (moment[2] / volume - centre(2)) / height,
    ])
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

    #[test]
    fn the_fast_kernel_measures_the_closed_feature_mesh() {
        let space = FeatureSpace::default();
        let library = crate::Library::shipped().unwrap();
        // 11 rows: a full chunk of lanes and a part of one.
        let rows: Vec<(&[f64], f64)> = library
            .shapes
            .iter()
            .take(11)
            .enumerate()
            .map(|(i, s)| (s.params.as_slice(), -30.0 + 6.0 * i as f64))
            .collect();
        let mut fast = Vec::new();
        space.features_of(&rows, &mut Vec::new(), &mut fast);
        assert_eq!(fast.len(), rows.len());
        for ((params, aoa), got) in rows.iter().zip(&fast) {
            let mesh = space.mesh(params);
            crate::validity::check(&mesh).unwrap();
            assert_eq!(mesh.triangles.len(), 2 * space.triangles.len());
            let want = features(&mesh, *aoa).unwrap();
            for (k, (g, w)) in got.unwrap().iter().zip(want).enumerate() {
                assert!((*g as f64 - w).abs() < 1e-5 * w.abs().max(1.0), "{}: {g} vs {w}", FEATURE_NAMES[k]);
            }
        }
    }

    #[test]
    fn features_by_the_span_coordinates_are_those_of_the_design() {
        let space = FeatureSpace::default();
        let hull = crate::Library::shipped().unwrap().hull();
        let (centre, basis) = hull.span();
        let on_span = space.on_span(&centre, &basis);
        let designs: Vec<Vec<f64>> =
            hull.vertices.iter().cloned().chain(hull.sample(13, 0.5, 3).into_iter().map(|(p, _)| p)).collect();
        // The coordinates in f32, as the surrogate's fold computes them.
        let coords: Vec<Vec<f32>> = designs
            .iter()
            .map(|p| {
                basis
                    .iter()
                    .map(|q| q.iter().zip(p).zip(&centre).map(|((q, p), c)| q * (p - c)).sum::<f64>() as f32)
                    .collect()
            })
            .collect();
        let angles = |i: usize| -30.0 + 1.7 * i as f64;
        let direct_rows: Vec<(&[f64], f64)> =
            designs.iter().enumerate().map(|(i, p)| (p.as_slice(), angles(i))).collect();
        let span_rows: Vec<(&[f32], f64)> = coords.iter().enumerate().map(|(i, y)| (y.as_slice(), angles(i))).collect();
        let (mut direct, mut by_span) = (Vec::new(), Vec::new());
        space.features_of(&direct_rows, &mut Vec::new(), &mut direct);
        on_span.features_of(&span_rows, &mut Vec::new(), &mut by_span);
        let mut worst = 0f64;
        for (d, s) in direct.iter().zip(&by_span) {
            for (a, b) in d.unwrap().iter().zip(s.unwrap()) {
                worst = worst.max((*a as f64 - b as f64).abs() / (a.abs() as f64).max(0.1));
            }
        }
        // Two roundings of f32 positions (~3e-8 m on 0.5 m) apart, and one design 1 mm off the
        // span would move them by ~1e-3.
        assert!(worst < 2e-5, "features by the span's coordinates differ by {worst:e}");
    }

    #[test]
    fn the_feature_mesh_ranks_the_base_shapes_as_the_designer_mesh_does() {
        // The coarse mesh is a few per cent off the 5122-vertex one (up to a quarter in span,
        // where wing tips fall between its stations), but what the network needs is the same
        // order among hulls: the correlation over the 20 base shapes at 10 degrees.
        let space = FeatureSpace::default();
        let designer = crate::ShapeSpace::default();
        let library = crate::Library::shipped().unwrap();
        let rows: Vec<(&[f64], f64)> = library.shapes.iter().map(|s| (s.params.as_slice(), 10.0)).collect();
        let mut coarse = Vec::new();
        space.features_of(&rows, &mut Vec::new(), &mut coarse);
        let fine: Vec<[f64; FEATURES]> =
            library.shapes.iter().map(|s| features(&designer.deform_unchecked(&s.params), 10.0).unwrap()).collect();
        for k in 0..FEATURES {
            let a: Vec<f64> = coarse.iter().map(|f| f.unwrap()[k] as f64).collect();
            let b: Vec<f64> = fine.iter().map(|f| f[k]).collect();
            let mean = |x: &[f64]| x.iter().sum::<f64>() / x.len() as f64;
            let (ma, mb) = (mean(&a), mean(&b));
            let cov: f64 = a.iter().zip(&b).map(|(x, y)| (x - ma) * (y - mb)).sum();
            let var = |x: &[f64], m: f64| x.iter().map(|v| (v - m).powi(2)).sum::<f64>();
            let r = cov / (var(&a, ma) * var(&b, mb)).sqrt();
            assert!(r > 0.95, "{}: correlation {r:.3}", FEATURE_NAMES[k]);
        }
    }
}
