//! The data-set campaign: which shapes to simulate, in which order.
//!
//! The base shapes come first, then paper-style morphs (10 per pair) and convex-hull samples,
//! alternately, each picked greedily farthest-point in design space: the candidate of its kind
//! farthest from every shape already chosen. The runner goes through the manifest in order, so the data
//! set at any moment of the campaign is as evenly spread over the hull as that many shapes
//! allow. Deterministic: the same options give the same manifest, and a longer one starts with
//! the shorter one.

use glidewright_hull::{Library, ShapeSpace, LAYOUT_VERSION};

use crate::runner::{Manifest, ShapeJob};
use crate::Flow;

/// The data set's mesh level: the mesh study's choice (docs/cfd.md, "Validation 2").
pub const DATASET_LEVEL: &str = "fine";

/// What the campaign covers.
#[derive(Clone, Debug)]
pub struct CampaignOptions {
    /// Shapes beyond the base shapes.
    pub extra_shapes: usize,
    /// Random hull samples in the candidate pool (beside all the morphs).
    pub sample_pool: usize,
    /// Dirichlet concentration of the samples.
    pub alpha: f64,
    /// Seed of the samples.
    pub seed: u64,
    /// Angles of attack (deg) for every shape.
    pub angles: Vec<f64>,
    /// Mesh level name.
    pub mesh_level: String,
    /// simpleFoam iterations per angle.
    pub iterations: usize,
    /// Physics model name.
    pub turbulence: String,
    /// Fluid and speed.
    pub flow: Flow,
    /// The pipeline's version.
    pub pipeline: crate::case::Pipeline,
}

/// Design vectors in the manifest are stored to 0.1 micrometre: far below any mesh's
/// resolution, and the runner simulates exactly the stored values.
pub fn stored(p: Vec<f64>) -> Vec<f64> {
    p.into_iter().map(|x| (x * 1e7).round() / 1e7).collect()
}

fn distance2(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

/// The campaign's manifest. Candidates whose hull is invalid (a morph can fold a fin) are
/// skipped, so every listed shape meshes.
pub fn dataset_manifest(lib: &Library, space: &ShapeSpace, o: &CampaignOptions) -> Manifest {
    let hull = lib.hull();
    let mut shapes: Vec<ShapeJob> = Vec::new();
    let mut chosen: Vec<Vec<f64>> = Vec::new();
    for s in &lib.shapes {
        let p = stored(s.params.clone());
        chosen.push(p.clone());
        shapes.push(job(format!("base-{}", s.name), "base", p));
    }
    let morphs: Vec<Candidate> = hull
        .morph_ids()
        .into_iter()
        .map(|(a, b, k)| {
            let id = format!("morph-{}-{}-{k}", lib.shapes[a].name, lib.shapes[b].name);
            (id, "morph", stored(hull.morph(a, b, k)))
        })
        .collect();
    let samples: Vec<Candidate> = hull
        .sample(o.sample_pool, o.alpha, o.seed)
        .into_iter()
        .enumerate()
        .map(|(i, (p, _))| (format!("sample-{}-{i}", o.seed), "sample", stored(p)))
        .collect();
    // Morphs alone would crowd the hull's boundary (mid-points of far-apart pairs are the
    // farthest points), samples alone its interior: picks alternate between the two pools,
    // each the farthest of its pool from everything chosen so far.
    let mut pools = [Pool::new(morphs, &chosen), Pool::new(samples, &chosen)];
    let mut turn = 0;
    while shapes.len() < lib.shapes.len() + o.extra_shapes {
        let picked = pools[turn % 2].pick(space).or_else(|| pools[(turn + 1) % 2].pick(space));
        let Some((id, source, p)) = picked else { break };
        for pool in &mut pools {
            pool.chose(&p);
        }
        shapes.push(job(id, source, p));
        turn += 1;
    }
    Manifest {
        layout_version: LAYOUT_VERSION,
        mesh_level: o.mesh_level.clone(),
        iterations: o.iterations,
        turbulence: o.turbulence.clone(),
        flow: o.flow,
        pipeline: o.pipeline,
        angles: o.angles.clone(),
        shapes,
    }
}

/// (id, source, design vector).
type Candidate = (String, &'static str, Vec<f64>);

/// Candidates with the squared distance of each to its nearest chosen shape (NaN once taken).
struct Pool {
    candidates: Vec<Candidate>,
    nearest: Vec<f64>,
}

impl Pool {
    fn new(candidates: Vec<Candidate>, chosen: &[Vec<f64>]) -> Pool {
        let nearest = candidates
            .iter()
            .map(|(_, _, p)| chosen.iter().map(|c| distance2(p, c)).fold(f64::INFINITY, f64::min))
            .collect();
        Pool { candidates, nearest }
    }

    /// Takes the farthest candidate whose hull is valid.
    fn pick(&mut self, space: &ShapeSpace) -> Option<Candidate> {
        loop {
            let (best, _) = self
                .nearest
                .iter()
                .enumerate()
                .filter(|(_, d)| d.is_finite() && **d > 0.0)
                .max_by(|a, b| a.1.total_cmp(b.1))?;
            self.nearest[best] = f64::NAN;
            if space.deform(&self.candidates[best].2).is_ok() {
                return Some(self.candidates[best].clone());
            }
        }
    }

    fn chose(&mut self, p: &[f64]) {
        for (d, (_, _, q)) in self.nearest.iter_mut().zip(&self.candidates) {
            if d.is_finite() {
                *d = d.min(distance2(q, p));
            }
        }
    }
}

fn job(id: String, source: &str, params: Vec<f64>) -> ShapeJob {
    ShapeJob { id, source: source.to_string(), params: Some(params), stl: None, angles: None }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn options(extra: usize) -> CampaignOptions {
        CampaignOptions {
            extra_shapes: extra,
            sample_pool: 200,
            alpha: 1.0,
            seed: 3,
            angles: vec![0.0, 10.0],
            mesh_level: "medium".into(),
            iterations: 100,
            turbulence: "kOmegaSST".into(),
            flow: Flow::default(),
            pipeline: crate::case::Pipeline::Two,
        }
    }

    #[test]
    fn base_shapes_first_then_spread_and_a_longer_campaign_extends_a_shorter() {
        let lib = Library::shipped().unwrap();
        let space = ShapeSpace::default();
        let short = dataset_manifest(&lib, &space, &options(6));
        let long = dataset_manifest(&lib, &space, &options(12));
        assert_eq!(short.shapes.len(), 26);
        assert!(short.shapes[..20].iter().all(|s| s.source == "base"));
        let ids = |m: &Manifest| m.shapes.iter().map(|s| s.id.clone()).collect::<Vec<_>>();
        assert_eq!(ids(&short)[..], ids(&long)[..26]);
        short.check().unwrap();
        // Picks alternate between morphs and samples; within each pool, farthest-point order:
        // each pick is at least as far from the shapes before it as the pool's next pick.
        let p = |i: usize| long.shapes[i].params.clone().unwrap();
        let gap = |i: usize| (0..i).map(|j| distance2(&p(i), &p(j))).fold(f64::INFINITY, f64::min);
        for i in 20..30 {
            assert_eq!(long.shapes[i].source, if i % 2 == 0 { "morph" } else { "sample" });
            assert!(gap(i) >= gap(i + 2) - 1e-12, "shape {i} is nearer than {}", i + 2);
        }
    }
}
