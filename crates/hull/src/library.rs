//! The 20 fitted base shapes and the convex hull they span: morphs, random samples, projection.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Gamma};
use serde::{Deserialize, Serialize};

use crate::cage::LAYOUT_VERSION;

/// The fitted library as shipped in `models/base-shapes.json` (written by `glidewright shapes fit`).
pub const SHIPPED_JSON: &str = include_str!("../../../models/base-shapes.json");

/// Morphs per pair of base shapes, as in the paper.
pub const MORPHS_PER_PAIR: usize = 10;

/// One fitted base shape.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BaseShape {
    /// Short identifier, e.g. `manta_ray`.
    pub name: String,
    /// `animal` or `vehicle`.
    pub kind: String,
    /// Where the target's proportions come from.
    pub source: String,
    /// Fitted design vector.
    pub params: Vec<f64>,
    /// Symmetric mean surface distance of the fit to its target, as a fraction of length.
    pub fit_mean: f64,
    /// Symmetric Hausdorff distance, as a fraction of length.
    pub fit_hausdorff: f64,
}

/// The base-shape library file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Library {
    /// Design-vector layout version the parameters follow.
    pub layout_version: u32,
    /// The shapes, in a fixed order (their index is their id in morphs and samples).
    pub shapes: Vec<BaseShape>,
}

/// Why a library file cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum LibraryError {
    /// Not parseable.
    #[error("base-shape library is not valid JSON: {0}")]
    Json(#[from] serde_json::Error),
    /// Written for another layout.
    #[error("base-shape library is layout version {0}; this build reads version {LAYOUT_VERSION}")]
    Version(u32),
    /// A vector of the wrong length or with NaN.
    #[error("base shape {0}: {1}")]
    Shape(String, crate::space::DesignError),
    /// Fewer than two shapes.
    #[error("base-shape library holds {0} shapes; run `glidewright shapes fit`")]
    TooFew(usize),
}

impl Library {
    /// Parses and checks a library file.
    pub fn from_json(text: &str) -> Result<Library, LibraryError> {
        let lib: Library = serde_json::from_str(text)?;
        if lib.layout_version != LAYOUT_VERSION {
            return Err(LibraryError::Version(lib.layout_version));
        }
        if lib.shapes.len() < 2 {
            return Err(LibraryError::TooFew(lib.shapes.len()));
        }
        for s in &lib.shapes {
            crate::space::check_params(&s.params).map_err(|e| LibraryError::Shape(s.name.clone(), e))?;
        }
        Ok(lib)
    }

    /// The library compiled into this build.
    pub fn shipped() -> Result<Library, LibraryError> {
        Library::from_json(SHIPPED_JSON)
    }

    /// The shape called `name`.
    pub fn get(&self, name: &str) -> Option<&BaseShape> {
        self.shapes.iter().find(|s| s.name == name)
    }

    /// The convex hull of the shapes' design vectors.
    pub fn hull(&self) -> ConvexHull {
        ConvexHull { vertices: self.shapes.iter().map(|s| s.params.clone()).collect() }
    }
}

/// The convex hull of a set of design vectors; every point is `sum_k w_k v_k` with `w` on the
/// simplex.
#[derive(Clone, Debug, PartialEq)]
pub struct ConvexHull {
    /// The spanning design vectors (the base shapes).
    pub vertices: Vec<Vec<f64>>,
}

/// The nearest hull point to a design vector.
#[derive(Clone, Debug, PartialEq)]
pub struct Projection {
    /// Barycentric weights over the hull's vertices (non-negative, sum to one).
    pub weights: Vec<f64>,
    /// The projected design vector.
    pub point: Vec<f64>,
    /// Euclidean distance from the input to the hull (0 if it was inside).
    pub distance: f64,
}

impl ConvexHull {
    /// Whether `w` can weight a hull of `vertices` points: one finite, non-negative weight per
    /// vertex, summing to a positive finite number. Finite weights can still sum to infinity
    /// (20 of 1e308), which [`ConvexHull::point`] would normalise to zeros.
    pub fn are_weights(w: &[f64], vertices: usize) -> bool {
        let total: f64 = w.iter().sum();
        w.len() == vertices && w.iter().all(|x| x.is_finite() && *x >= 0.0) && total > 0.0 && total.is_finite()
    }

    /// The design vector with barycentric weights `w` (need not be normalised).
    pub fn point(&self, w: &[f64]) -> Vec<f64> {
        let total: f64 = w.iter().sum();
        let mut p = vec![0.0; self.vertices[0].len()];
        for (wk, v) in w.iter().zip(&self.vertices) {
            for (pi, vi) in p.iter_mut().zip(v) {
                *pi += wk / total * vi;
            }
        }
        p
    }

    /// The mean of the vertices (the optimiser's start, as in the paper).
    pub fn mean(&self) -> Vec<f64> {
        self.point(&vec![1.0; self.vertices.len()])
    }

    /// The hull's affine span: [`ConvexHull::mean`] and an orthonormal basis of the directions
    /// between the vertices (modified Gram-Schmidt, twice, over the differences from the first;
    /// directions under 1e-9 of the largest entry dropped). Every point of the hull, morphs and
    /// optimiser designs alike, lies in it: 19 dimensions of the 95 for the shipped shapes.
    pub fn span(&self) -> (Vec<f64>, Vec<Vec<f64>>) {
        let largest = self.vertices.iter().flatten().map(|p| p.abs()).fold(0.0, f64::max);
        let mut basis: Vec<Vec<f64>> = Vec::new();
        for vertex in self.vertices.iter().skip(1) {
            let mut v: Vec<f64> = vertex.iter().zip(&self.vertices[0]).map(|(a, b)| a - b).collect();
            for _ in 0..2 {
                for q in &basis {
                    let dot: f64 = v.iter().zip(q).map(|(a, b)| a * b).sum();
                    v.iter_mut().zip(q).for_each(|(a, b)| *a -= dot * b);
                }
            }
            let norm = v.iter().map(|a| a * a).sum::<f64>().sqrt();
            if norm > 1e-9 * largest.max(1e-12) {
                basis.push(v.iter().map(|a| a / norm).collect());
            }
        }
        (self.mean(), basis)
    }

    /// Morph `k` of `MORPHS_PER_PAIR` between vertices `a` and `b`: `t = (k + 1) / 11`.
    pub fn morph(&self, a: usize, b: usize, k: usize) -> Vec<f64> {
        let t = (k + 1) as f64 / (MORPHS_PER_PAIR + 1) as f64;
        self.vertices[a].iter().zip(&self.vertices[b]).map(|(x, y)| (1.0 - t) * x + t * y).collect()
    }

    /// All morphs: `(a, b, k)` for every pair `a < b` and `k < MORPHS_PER_PAIR`.
    pub fn morph_ids(&self) -> Vec<(usize, usize, usize)> {
        let n = self.vertices.len();
        (0..n).flat_map(|a| (a + 1..n).flat_map(move |b| (0..MORPHS_PER_PAIR).map(move |k| (a, b, k)))).collect()
    }

    /// The concentrations [`ConvexHull::sample`] takes: below, every gamma draw can underflow
    /// to zero (weights 0/0); above, every sample is the centroid to many digits.
    pub const ALPHA_RANGE: std::ops::RangeInclusive<f64> = 0.01..=1000.0;

    /// `n` random hull points with Dirichlet(`alpha`) weights; `alpha = 1` is uniform on the
    /// simplex, smaller values lean towards the vertices. Deterministic in `seed`. Panics if
    /// `alpha` is outside [`ConvexHull::ALPHA_RANGE`].
    pub fn sample(&self, n: usize, alpha: f64, seed: u64) -> Vec<(Vec<f64>, Vec<f64>)> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        assert!(Self::ALPHA_RANGE.contains(&alpha), "Dirichlet alpha {alpha} out of range");
        let gamma = Gamma::new(alpha, 1.0).expect("alpha > 0");
        (0..n)
            .map(|_| {
                let w: Vec<f64> = self.vertices.iter().map(|_| gamma.sample(&mut rng)).collect();
                let total: f64 = w.iter().sum();
                let w: Vec<f64> = w.iter().map(|x| x / total).collect();
                (self.point(&w), w)
            })
            .collect()
    }

    /// The nearest point of the hull to `x` (Euclidean in design space), by accelerated
    /// projected gradient on the simplex (FISTA with the sort-based simplex projection);
    /// converged to 1e-12 in the weights or 20000 iterations.
    pub fn project(&self, x: &[f64]) -> Projection {
        let k = self.vertices.len();
        // Gram matrix G = V V^T and b = V x: the objective is w^T G w / 2 - b^T w + const.
        let g: Vec<Vec<f64>> =
            (0..k).map(|i| (0..k).map(|j| dotv(&self.vertices[i], &self.vertices[j])).collect()).collect();
        let b: Vec<f64> = (0..k).map(|i| dotv(&self.vertices[i], x)).collect();
        let lipschitz = power_iteration(&g).max(1e-30);
        let grad = |w: &[f64]| -> Vec<f64> { (0..k).map(|i| dotv(&g[i], w) - b[i]).collect() };
        let mut w = vec![1.0 / k as f64; k];
        let mut y = w.clone();
        let mut t = 1.0f64;
        for _ in 0..20000 {
            let gy = grad(&y);
            let step: Vec<f64> = y.iter().zip(&gy).map(|(yi, gi)| yi - gi / lipschitz).collect();
            let next = project_simplex(&step);
            let t_next = (1.0 + (1.0 + 4.0 * t * t).sqrt()) / 2.0;
            let change: f64 = next.iter().zip(&w).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            y = next.iter().zip(&w).map(|(n, o)| n + (t - 1.0) / t_next * (n - o)).collect();
            w = next;
            t = t_next;
            if change < 1e-12 {
                break;
            }
        }
        let point = self.point(&w);
        let distance = point.iter().zip(x).map(|(a, b)| (a - b).powi(2)).sum::<f64>().sqrt();
        Projection { weights: w, point, distance }
    }

    /// True if `x` is within `tol` (design-space metres) of the hull.
    pub fn contains(&self, x: &[f64], tol: f64) -> bool {
        self.project(x).distance <= tol
    }
}

fn dotv(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn power_iteration(g: &[Vec<f64>]) -> f64 {
    let k = g.len();
    let mut v = vec![1.0; k];
    let mut lambda = 0.0;
    for _ in 0..200 {
        let gv: Vec<f64> = (0..k).map(|i| dotv(&g[i], &v)).collect();
        let n = dotv(&gv, &gv).sqrt();
        if n == 0.0 {
            return 0.0;
        }
        lambda = n / dotv(&v, &v).sqrt();
        v = gv.iter().map(|x| x / n).collect();
    }
    lambda
}

/// Euclidean projection onto the probability simplex (Held, Wolfe and Crowder; the sort-based
/// form of Duchi et al. 2008).
fn project_simplex(v: &[f64]) -> Vec<f64> {
    let mut u = v.to_vec();
    u.sort_by(|a, b| b.partial_cmp(a).unwrap_or(std::cmp::Ordering::Equal));
    let mut cumsum = 0.0;
    let mut theta = 0.0;
    for (i, ui) in u.iter().enumerate() {
        cumsum += ui;
        let t = (cumsum - 1.0) / (i + 1) as f64;
        if ui - t > 0.0 {
            theta = t;
        }
    }
    v.iter().map(|x| (x - theta).max(0.0)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn toy() -> ConvexHull {
        // A triangle in 3D.
        ConvexHull { vertices: vec![vec![0.0, 0.0, 0.0], vec![1.0, 0.0, 0.0], vec![0.0, 1.0, 0.0]] }
    }

    #[test]
    fn weights_are_one_per_vertex_non_negative_with_a_finite_positive_sum() {
        assert!(ConvexHull::are_weights(&[0.0, 2.0, 1.0], 3));
        assert!(!ConvexHull::are_weights(&[1.0, 1.0], 3));
        assert!(!ConvexHull::are_weights(&[1.0, -0.5, 1.0], 3));
        assert!(!ConvexHull::are_weights(&[0.0, 0.0, 0.0], 3));
        assert!(!ConvexHull::are_weights(&[1.0, f64::NAN, 1.0], 3));
        assert!(!ConvexHull::are_weights(&[1e308, 1e308, 1e308], 3));
    }

    #[test]
    fn projection_of_inside_point_is_itself() {
        let h = toy();
        let p = h.project(&[0.2, 0.3, 0.0]);
        assert!(p.distance < 1e-9);
        assert!((p.weights[1] - 0.2).abs() < 1e-8 && (p.weights[2] - 0.3).abs() < 1e-8);
    }

    #[test]
    fn projection_of_outside_points() {
        let h = toy();
        // Above the plane: drops straight down.
        let p = h.project(&[0.2, 0.3, 0.5]);
        assert!((p.distance - 0.5).abs() < 1e-9);
        // Beyond the hypotenuse: lands on it.
        let p = h.project(&[1.0, 1.0, 0.0]);
        assert!((p.point[0] - 0.5).abs() < 1e-8 && (p.point[1] - 0.5).abs() < 1e-8);
        assert!((p.distance - 0.5f64.sqrt()).abs() < 1e-8);
        // Beyond a vertex.
        let p = h.project(&[-1.0, -2.0, 0.0]);
        assert!(p.point.iter().all(|c| c.abs() < 1e-9));
    }

    #[test]
    fn samples_and_morphs_lie_in_the_hull() {
        let h = toy();
        assert_eq!(h.morph_ids().len(), 3 * MORPHS_PER_PAIR);
        for (x, w) in h.sample(50, 1.0, 7) {
            assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
            assert!(h.contains(&x, 1e-9));
        }
        assert!(h.contains(&h.morph(1, 2, 4), 1e-9));
        assert_eq!(h.sample(3, 1.0, 7), h.sample(3, 1.0, 7));
    }
}
