//! Fitting cage parameters to a target surface, and measuring how well a mesh matches another.
//!
//! Alternating correspondences and least squares (ICP in the cage's linear space): each round
//! finds, for every hull vertex, its closest point on the target, and for every target vertex
//! its closest point on the hull (a barycentric combination of three hull vertices, so still
//! linear in the design vector); then solves the regularised linear least-squares problem for
//! the design vector. Because each design entry moves one axis of one handle (and its mirror),
//! the problem splits into three independent ones, for x, y and z. The regulariser is a
//! Laplacian of the handle offsets over the cage (keeps the cage from tangling), annealed from
//! strong to weak, plus a damping term towards the previous round.

use glidewright_hull::{cage::PARAMS, validity, ShapeSpace, TriMesh};
use nalgebra::{DMatrix, DVector};
use parry3d::math::Point;
use parry3d::query::{PointQuery, PointQueryWithLocation};
use parry3d::shape::TriMesh as ParryMesh;

/// Fitting schedule.
#[derive(Clone, Copy, Debug)]
pub struct FitOptions {
    /// Rounds of correspondence + solve.
    pub rounds: usize,
    /// Laplacian weight at the first round.
    pub smooth_start: f64,
    /// Laplacian weight at the last round.
    pub smooth_end: f64,
    /// Damping towards the previous round's solution.
    pub damping: f64,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions { rounds: 40, smooth_start: 1e-2, smooth_end: 1e-5, damping: 1e-4 }
    }
}

/// A fit and its quality.
#[derive(Clone, Debug)]
pub struct Fit {
    /// The fitted design vector.
    pub params: Vec<f64>,
    /// Symmetric mean surface distance (m).
    pub mean: f64,
    /// Symmetric Hausdorff distance (m), over vertices of both meshes.
    pub hausdorff: f64,
    /// Mean distance after each round (m).
    pub history: Vec<f64>,
}

fn parry(mesh: &TriMesh) -> ParryMesh {
    ParryMesh::new(mesh.positions.iter().map(|p| Point::new(p[0], p[1], p[2])).collect(), mesh.triangles.clone())
}

/// A mesh prepared for distance queries: its BVH and per-vertex area weights.
struct Surface {
    mesh: TriMesh,
    bvh: ParryMesh,
    weights: Vec<f64>,
    total: f64,
}

impl Surface {
    fn new(mesh: TriMesh) -> Surface {
        let weights = mesh.vertex_areas();
        let total = weights.iter().sum();
        Surface { bvh: parry(&mesh), mesh, weights, total }
    }

    /// Area-weighted mean and largest distance from this surface's vertices to `to`.
    fn one_way(&self, to: &Surface) -> (f64, f64) {
        let mut mean = 0.0;
        let mut max = 0.0f64;
        for (p, wi) in self.mesh.positions.iter().zip(&self.weights) {
            let d = to.bvh.distance_to_local_point(&Point::new(p[0], p[1], p[2]), false) as f64;
            mean += wi * d;
            max = max.max(d);
        }
        (mean / self.total, max)
    }

    /// Symmetric mean (averaged over both directions) and Hausdorff distance.
    fn distance(&self, other: &Surface) -> (f64, f64) {
        let (ab, ab_max) = self.one_way(other);
        let (ba, ba_max) = other.one_way(self);
        (0.5 * (ab + ba), ab_max.max(ba_max))
    }
}

/// Symmetric mean (area-weighted, averaged over both directions) and Hausdorff distance
/// between two meshes, in metres.
pub fn surface_distance(a: &TriMesh, b: &TriMesh) -> (f64, f64) {
    Surface::new(a.clone()).distance(&Surface::new(b.clone()))
}

/// Per-axis linear model of the hull: `vertex[v][k] = rest[v][k] + sum_p basis[k][v, p] d[ids[k][p]]`.
struct AxisModel {
    ids: Vec<usize>,
    basis: DMatrix<f64>,
    /// Handle offsets along this axis per design entry (for the Laplacian).
    handle_map: DMatrix<f64>,
}

fn axis_models(space: &ShapeSpace) -> Vec<AxisModel> {
    let cage = &space.cage;
    let nv = space.rest.positions.len();
    let nh = cage.rest.len();
    (0..3)
        .map(|k| {
            let ids: Vec<usize> = (0..PARAMS).filter(|&p| cage.slots[p].axis == k).collect();
            let mut basis = DMatrix::zeros(nv, ids.len());
            let mut handle_map = DMatrix::zeros(nh, ids.len());
            for (c, &p) in ids.iter().enumerate() {
                let h = cage.slots[p].handle;
                let m = cage.mirror[h];
                let sign = if k == 1 { -1.0 } else { 1.0 };
                handle_map[(h, c)] = 1.0;
                let wh = space.weights.column(h);
                for v in 0..nv {
                    basis[(v, c)] = wh[v] as f64;
                }
                if m != h {
                    handle_map[(m, c)] = sign;
                    let wm = space.weights.column(m);
                    for v in 0..nv {
                        basis[(v, c)] += sign * wm[v] as f64;
                    }
                }
            }
            AxisModel { ids, basis, handle_map }
        })
        .collect()
}

/// Graph Laplacian of the cage (handle minus the mean of its neighbours).
fn cage_laplacian(space: &ShapeSpace) -> DMatrix<f64> {
    let nh = space.cage.rest.len();
    let mut nbrs = vec![std::collections::BTreeSet::new(); nh];
    for t in &space.cage.triangles {
        for i in 0..3 {
            let (a, b) = (t[i] as usize, t[(i + 1) % 3] as usize);
            nbrs[a].insert(b);
            nbrs[b].insert(a);
        }
    }
    let mut lap = DMatrix::zeros(nh, nh);
    for (h, n) in nbrs.iter().enumerate() {
        lap[(h, h)] = 1.0;
        for &o in n {
            lap[(h, o)] = -1.0 / n.len() as f64;
        }
    }
    lap
}

/// The design vector whose cage is the rest cage scaled and shifted to `target`'s bounds
/// (exact, since mean value coordinates reproduce affine maps).
pub fn bounding_box_start(space: &ShapeSpace, target: &TriMesh) -> Vec<f64> {
    let (lo, hi) = target.bounds().expect("target has vertices");
    let (rlo, rhi) = space.rest.bounds().expect("rest has vertices");
    let map: Vec<(f64, f64)> = (0..3)
        .map(|k| {
            let s = (hi[k] - lo[k]) as f64 / (rhi[k] - rlo[k]) as f64;
            let c = 0.5 * (hi[k] + lo[k]) as f64 - s * 0.5 * (rhi[k] + rlo[k]) as f64;
            (s, c)
        })
        .collect();
    let targets: Vec<_> =
        space.cage.rest.iter().map(|p| [0, 1, 2].map(|k| (map[k].0 * p[k] as f64 + map[k].1) as f32)).collect();
    space.cage.params_for_handles(&targets)
}

/// Fits the shape space to `target`.
pub fn fit(space: &ShapeSpace, target: &TriMesh, opts: FitOptions) -> Fit {
    let models = axis_models(space);
    let lap = cage_laplacian(space);
    let target_surface = Surface::new(target.clone());
    let target_bvh = &target_surface.bvh;
    let (target_w, target_total) = (&target_surface.weights, target_surface.total);
    let mut params = bounding_box_start(space, target);
    let mut history = Vec::with_capacity(opts.rounds);
    let rest = &space.rest;
    let nv = rest.positions.len();

    // (mean, hausdorff, params) of the best valid round.
    let mut best: Option<(f64, f64, Vec<f64>)> = None;
    // Each round's result is the next round's starting hull: deform once per round.
    let mut hull_surface = Surface::new(space.deform_unchecked(&params));
    for round in 0..opts.rounds {
        let hull = &hull_surface.mesh;
        let hull_bvh = &hull_surface.bvh;
        let (hull_w, hull_total) = (&hull_surface.weights, hull_surface.total);
        // Forward: hull vertex -> closest target point.
        let forward: Vec<[f64; 3]> = hull
            .positions
            .iter()
            .map(|p| {
                let q = target_bvh.project_local_point(&Point::new(p[0], p[1], p[2]), false).point;
                [q.x as f64, q.y as f64, q.z as f64]
            })
            .collect();
        // Backward: target vertex -> closest hull point, as (triangle, barycentric).
        let backward: Vec<(usize, [f64; 3])> = target
            .positions
            .iter()
            .map(|p| {
                let (_, (tri, loc)) =
                    hull_bvh.project_local_point_and_get_location(&Point::new(p[0], p[1], p[2]), false);
                let b = loc.barycentric_coordinates().unwrap_or([1.0 / 3.0; 3]);
                (tri as usize, [b[0] as f64, b[1] as f64, b[2] as f64])
            })
            .collect();
        let progress = round as f64 / (opts.rounds.max(2) - 1) as f64;
        let smooth = opts.smooth_start * (opts.smooth_end / opts.smooth_start).powf(progress);

        for (k, model) in models.iter().enumerate() {
            let n = model.ids.len();
            let mut ata = DMatrix::<f64>::zeros(n, n);
            let mut atb = DVector::<f64>::zeros(n);
            // Forward rows.
            for v in 0..nv {
                let w = hull_w[v] / hull_total;
                let row = model.basis.row(v);
                let rhs = forward[v][k] - rest.positions[v][k] as f64;
                ata.ger(w, &row.transpose(), &row.transpose(), 1.0);
                atb.axpy(w * rhs, &row.transpose(), 1.0);
            }
            // Backward rows.
            for (j, (tri, bary)) in backward.iter().enumerate() {
                let w = target_w[j] / target_total;
                let corners = rest.triangles[*tri];
                let mut row = DVector::<f64>::zeros(n);
                let mut rest_k = 0.0;
                for c in 0..3 {
                    let v = corners[c] as usize;
                    row.axpy(bary[c], &model.basis.row(v).transpose(), 1.0);
                    rest_k += bary[c] * rest.positions[v][k] as f64;
                }
                let rhs = target.positions[j][k] as f64 - rest_k;
                ata.ger(w, &row, &row, 1.0);
                atb.axpy(w * rhs, &row, 1.0);
            }
            // Laplacian of handle offsets, and damping.
            let lm = &lap * &model.handle_map;
            ata += smooth * lm.transpose() * &lm;
            let prev = DVector::from_iterator(n, model.ids.iter().map(|&p| params[p]));
            for i in 0..n {
                ata[(i, i)] += opts.damping;
            }
            atb += opts.damping * &prev;
            let sol = ata.cholesky().map(|c| c.solve(&atb)).unwrap_or(prev);
            for (i, &p) in model.ids.iter().enumerate() {
                params[p] = sol[i];
            }
        }
        hull_surface = Surface::new(space.deform_unchecked(&params));
        let (mean, hausdorff) = hull_surface.distance(&target_surface);
        history.push(mean);
        if validity::check(&hull_surface.mesh).is_ok() && best.as_ref().is_none_or(|(m, _, _)| mean < *m) {
            best = Some((mean, hausdorff, params.clone()));
        }
    }
    // The sharpest fit that is still a valid hull: annealing starts smooth, so early rounds are
    // valid; thin fins can make later rounds fold.
    let (mean, hausdorff, params) = best.unwrap_or_else(|| {
        let (mean, hausdorff) = hull_surface.distance(&target_surface);
        (mean, hausdorff, params)
    });
    Fit { params, mean, hausdorff, history }
}
