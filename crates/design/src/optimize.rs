//! Co-optimising shape and AoA: CMA-ES over the convex hull of the base shapes, with the
//! internal tube as a constraint.
//!
//! The search variables are 19 logits `z` (the 20th fixed at 0): the barycentric weights are
//! `softmax(z, 0)`, so every candidate lies inside the hull, as the paper constrains it, and
//! `z = 0` is the mean shape the paper starts from. The hull is linear in the weights, so a
//! candidate's vertices are the weighted sum of the base shapes' meshes (precomputed), which
//! makes the tube check cheap. The tube is an L1 penalty on how far hull vertices reach into
//! the cylinder (exact: a large enough weight makes the optimum feasible, not nearly so).

use glidewright_hull::{ConvexHull, Library, ShapeSpace};
use glidewright_optim::{Cmaes, Options, Parameters, Stop};
use glidewright_surrogate::{Prediction, Surrogate, SurrogateError};
use serde::{Deserialize, Serialize};

/// The internal hardware tube every hull must contain, centred on the hull's bounding box
/// and along its axis.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Tube {
    /// Length (m).
    pub length: f64,
    /// Outer diameter (m).
    pub diameter: f64,
    /// Room left between tube and hull surface for the printed shell (m).
    pub clearance: f64,
}

impl Default for Tube {
    /// The paper's hardware: 0.8 m long, 0.11 m across, 3 mm of shell around it.
    fn default() -> Self {
        Tube { length: 0.8, diameter: 0.11, clearance: 0.003 }
    }
}

/// Penalty per metre of summed vertex penetration into the tube, in units of L/D.
const TUBE_PENALTY: f64 = 100.0;

/// The convex hull of the base shapes as a search space.
pub struct DesignSpace {
    space: ShapeSpace,
    hull: ConvexHull,
    /// Each base shape's vertices, flat xyz (so the blend vectorises).
    base_positions: Vec<Vec<f32>>,
}

impl DesignSpace {
    /// The hull of `library`'s shapes in `space`.
    pub fn new(space: ShapeSpace, library: &Library) -> DesignSpace {
        let hull = library.hull();
        let base_positions = hull.vertices.iter().map(|p| space.deform_unchecked(p).positions.as_flattened().to_vec()).collect();
        DesignSpace { space, hull, base_positions }
    }

    /// The shape space behind it.
    pub fn shape_space(&self) -> &ShapeSpace {
        &self.space
    }

    /// Number of search variables: one logit per base shape but the last.
    pub fn dim(&self) -> usize {
        self.hull.vertices.len() - 1
    }

    /// Barycentric weights of logits `z` (softmax with the last logit 0).
    pub fn weights(&self, z: &[f64]) -> Vec<f64> {
        let logits: Vec<f64> = z.iter().copied().chain([0.0]).collect();
        let top = logits.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let e: Vec<f64> = logits.iter().map(|l| (l - top).exp()).collect();
        let total: f64 = e.iter().sum();
        e.iter().map(|v| v / total).collect()
    }

    /// The design vector with weights `w`.
    pub fn params(&self, w: &[f64]) -> Vec<f64> {
        self.hull.point(w)
    }

    /// The hull vertices with weights `w`, flat xyz, into `out`. Weights under 1e-6 are
    /// skipped: they move no vertex by more than a micrometre.
    pub fn positions(&self, w: &[f64], out: &mut Vec<f32>) {
        out.clear();
        out.resize(self.base_positions[0].len(), 0.0);
        for (wk, base) in w.iter().zip(&self.base_positions) {
            let wk = *wk as f32;
            if wk < 1e-6 {
                continue;
            }
            for (o, p) in out.iter_mut().zip(base) {
                *o += wk * p;
            }
        }
    }
}

/// Summed depth (m) to which the vertices `xyz` (flat) reach into `tube` (with its clearance),
/// the tube centred on their bounding box: zero when the tube fits. Vertices stand in for the
/// surface: the hull's triangles are a few centimetres across, smaller than the tube, so a
/// surface that cuts into the tube has vertices inside it.
pub fn tube_violation(xyz: &[f32], tube: &Tube) -> f64 {
    let (mut lo, mut hi) = ([f32::MAX; 3], [f32::MIN; 3]);
    for p in xyz.chunks_exact(3) {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let centre = [0, 1, 2].map(|k| 0.5 * (lo[k] + hi[k]));
    let half = (0.5 * tube.length + tube.clearance) as f32;
    let radius = (0.5 * tube.diameter + tube.clearance) as f32;
    let mut depth = 0.0f64;
    for p in xyz.chunks_exact(3) {
        let axial = half - (p[0] - centre[0]).abs();
        let (dy, dz) = (p[1] - centre[1], p[2] - centre[2]);
        let r2 = dy * dy + dz * dz;
        if axial > 0.0 && r2 < radius * radius {
            depth += axial.min(radius - r2.sqrt()) as f64;
        }
    }
    depth
}

/// What to maximise.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Objective {
    /// L/D at this AoA (deg): the paper's. Below zero, -L/D (a rising glide's efficiency),
    /// here and in the other objectives.
    Aoa(f64),
    /// The best (shape, AoA) pair, the AoA free in `[min, max]` (deg).
    FreeAoa {
        /// Lowest AoA.
        min: f64,
        /// Highest AoA.
        max: f64,
    },
    /// L/D averaged over five angles spanning `[min, max]` (deg): a robust design.
    Band {
        /// Lowest AoA.
        min: f64,
        /// Highest AoA.
        max: f64,
    },
}

impl Objective {
    fn check(&self) -> Result<(), OptimizeError> {
        let ok = match *self {
            Objective::Aoa(a) => a.is_finite(),
            Objective::FreeAoa { min, max } | Objective::Band { min, max } => min.is_finite() && max.is_finite() && min < max,
        };
        if ok {
            Ok(())
        } else {
            Err(OptimizeError::Objective(format!("{self:?}")))
        }
    }

    /// The angles a candidate is evaluated at; `free` is its own AoA variable.
    fn angles(&self, free: Option<f64>) -> Vec<f64> {
        match *self {
            Objective::Aoa(a) => vec![a],
            Objective::FreeAoa { .. } => vec![free.expect("free-AoA candidates carry an angle")],
            Objective::Band { min, max } => (0..5).map(|k| min + (max - min) * k as f64 / 4.0).collect(),
        }
    }
}

/// Settings of an optimisation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OptimizeOptions {
    /// Seed; run `k` of the restarts uses `seed + k`.
    pub seed: u64,
    /// Runs after the first, each with twice the population (IPOP); all from the mean shape.
    pub restarts: usize,
    /// Surrogate evaluations over all runs (a candidate at five band angles counts five).
    pub max_evals: usize,
    /// Initial step size of the logits.
    pub sigma0: f64,
    /// Population of the first run (`None`: CMA-ES's default, 12 for 19 logits); restarts
    /// double it.
    pub population: Option<usize>,
    /// A run ends when its best L/D has moved less than this over CMA-ES's history window.
    pub tol_ld: f64,
    /// The tube to fit, or `None`.
    pub tube: Option<Tube>,
    /// Standard deviations of the ensemble by which the objective doubts the model
    /// ([`Surrogate::cautious_ld`]); 0 trusts the mean.
    pub caution: f64,
    /// Whether each restart doubles the population (IPOP); without, every run keeps the
    /// first run's population and restarts are local searches from their screened starts.
    /// Options saved before it existed ran IPOP.
    #[serde(default = "saved_before_the_field")]
    pub ipop: bool,
    /// Whether the best design is polished at the end by gradient ascent on the objective
    /// (the surrogate's gradient, through the ensemble's spread), staying inside the tube.
    /// Options saved before it existed ran none.
    #[serde(default)]
    pub polish: bool,
}

fn saved_before_the_field() -> bool {
    true
}

impl Default for OptimizeOptions {
    fn default() -> Self {
        OptimizeOptions { seed: 1, restarts: 9, max_evals: 3000, sigma0: 0.5, population: None, tol_ld: 1e-4, tube: Some(Tube::default()), caution: 1.0, ipop: false, polish: true }
    }
}

/// Why an optimisation could not run or found nothing.
#[derive(Debug, thiserror::Error)]
pub enum OptimizeError {
    /// An objective with NaN or an empty range.
    #[error("objective {0} needs finite angles and min < max")]
    Objective(String),
    /// The optimiser refused its settings.
    #[error("CMA-ES: {0}")]
    Cmaes(String),
    /// The surrogate failed.
    #[error(transparent)]
    Surrogate(#[from] SurrogateError),
    /// No run ended on a valid hull that holds the tube.
    #[error("no valid design fits the tube ({0}); try --tube none or a smaller tube")]
    Infeasible(String),
}

/// Progress after one generation (what the browser draws).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Generation {
    /// Which run (0 is the first).
    pub run: usize,
    /// Generation within the run.
    pub generation: usize,
    /// Surrogate evaluations so far, all runs.
    pub evals: usize,
    /// Best objective (cautious L/D) so far among feasible candidates, all runs.
    pub best_ld: f64,
    /// Its design vector.
    pub best_params: Vec<f64>,
    /// Its AoA (deg; the band's middle for a band objective).
    pub best_aoa_deg: f64,
}

/// One run's outcome.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    /// Population size.
    pub lambda: usize,
    /// Generations.
    pub generations: usize,
    /// Its best objective among feasible candidates.
    pub best_ld: f64,
    /// Why it stopped (pycma's names).
    pub stop: String,
}

/// The result.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Optimum {
    /// The design vector.
    pub params: Vec<f64>,
    /// Its barycentric weights over the base shapes (library order).
    pub weights: Vec<f64>,
    /// AoA (deg): the objective's, the free optimum's, or the band's middle.
    pub aoa_deg: f64,
    /// The objective: cautious L/D, or its band mean.
    pub objective: f64,
    /// The prediction at `aoa_deg`.
    pub prediction: Prediction,
    /// Whether the ensemble agrees there (L/D spread under 10 % of |L/D|).
    pub confident: bool,
    /// Surrogate evaluations.
    pub evals: usize,
    /// Generations over all runs.
    pub generations: usize,
    /// Every run.
    pub runs: Vec<RunSummary>,
}

struct Best {
    objective: f64,
    z: Vec<f64>,
    aoa: f64,
}

/// CMA-ES over the design space as a state machine: [`Optimizer::step`] runs one generation,
/// so a page can draw each; [`optimize`] runs it to the end.
///
/// The first run starts from the mean shape (the paper's start). The objective has several
/// basins over the hull, and a run from the mean often settles in the nearest, so the
/// restarts start from the best of a screen of the base shapes instead (each at half weight
/// with the others sharing the rest, one batch of 20 evaluations), and the budget is shared
/// out so that every run gets its turn. By default the restarts keep the first run's
/// population and a smaller step: on the shipped model, nine such local runs from distinct
/// basins came within a few % of four IPOP runs at 0, 4 and 6 degrees and beat them by 25-40 %
/// at 9 (and at 6 on the model before), where the doubled populations got too few generations
/// to leave their basins (`examples/restarts.rs`, on the models of rounds 8 and 9 of the loop).
pub struct Optimizer<'a> {
    design: &'a DesignSpace,
    surrogate: &'a Surrogate,
    objective: Objective,
    options: OptimizeOptions,
    es: Cmaes,
    /// Where the restarts start, best first.
    starts: Vec<Vec<f64>>,
    run: usize,
    run_best: f64,
    runs: Vec<RunSummary>,
    evals: usize,
    generations: usize,
    best: Option<Best>,
    scratch: Vec<f32>,
}

/// The screen's logit for the favoured shape: weight about a half against 19 others.
const SCREEN_LOGIT: f64 = 3.0;

impl<'a> Optimizer<'a> {
    /// A fresh optimisation from the mean shape.
    pub fn new(design: &'a DesignSpace, surrogate: &'a Surrogate, objective: Objective, options: OptimizeOptions) -> Result<Self, OptimizeError> {
        objective.check()?;
        let mean = Self::start_point(design, &objective, vec![0.0; design.dim()]);
        let es = Self::run_start(&objective, &options, 0, &mean, options.max_evals / (options.restarts + 1))?;
        let mut o = Optimizer {
            design,
            surrogate,
            objective,
            options,
            es,
            starts: Vec::new(),
            run: 0,
            run_best: f64::NEG_INFINITY,
            runs: Vec::new(),
            evals: 0,
            generations: 0,
            best: None,
            scratch: Vec::new(),
        };
        if o.options.restarts > 0 {
            let screen: Vec<Vec<f64>> = (0..=design.dim())
                .map(|k| {
                    let z = (0..design.dim()).map(|i| if i == k { SCREEN_LOGIT } else { 0.0 }).collect::<Vec<_>>();
                    // The last shape's logit is fixed at 0: favour it by lowering all others.
                    let z = if k == design.dim() { vec![-SCREEN_LOGIT; design.dim()] } else { z };
                    Self::start_point(design, &o.objective, z)
                })
                .collect();
            let fitness = o.evaluate(&screen)?;
            let mut order: Vec<usize> = (0..screen.len()).collect();
            order.sort_by(|&a, &b| fitness[a].total_cmp(&fitness[b]));
            o.starts = order.into_iter().map(|i| screen[i].clone()).collect();
        }
        Ok(o)
    }

    /// Logits `z`, with the AoA variable appended for a free-AoA objective (mid-range).
    fn start_point(design: &DesignSpace, objective: &Objective, mut z: Vec<f64>) -> Vec<f64> {
        debug_assert_eq!(z.len(), design.dim());
        if let Objective::FreeAoa { min, max } = *objective {
            z.push(0.5 * (min + max) / AOA_SCALE);
        }
        z
    }

    fn run_start(objective: &Objective, options: &OptimizeOptions, run: usize, x0: &[f64], budget: usize) -> Result<Cmaes, OptimizeError> {
        let n = x0.len();
        let mut bounds = None;
        if let Objective::FreeAoa { min, max } = *objective {
            // The AoA rides along as the last variable, scaled so its step matches the logits'.
            let mut lower = vec![f64::NEG_INFINITY; n];
            let mut upper = vec![f64::INFINITY; n];
            lower[n - 1] = min / AOA_SCALE;
            upper[n - 1] = max / AOA_SCALE;
            bounds = Some((lower, upper));
        }
        let growth = if options.ipop { run.min(20) } else { 0 };
        let lambda = options.population.unwrap_or_else(|| Parameters::default_lambda(n)) << growth;
        let cma = Options {
            seed: options.seed + run as u64,
            lambda: Some(lambda),
            bounds,
            max_generations: Some((budget / lambda).max(1)),
            tol_fun: options.tol_ld,
            tol_fun_hist: options.tol_ld * 0.1,
            tol_x: 1e-6,
            ..Options::default()
        };
        Cmaes::new(x0, options.sigma0, cma).map_err(|e| OptimizeError::Cmaes(e.to_string()))
    }

    /// Fitness (negated objective plus the tube penalty) of search points, counting the
    /// evaluations and keeping the best feasible one.
    fn evaluate(&mut self, population: &[Vec<f64>]) -> Result<Vec<f64>, OptimizeError> {
        let n = self.design.dim();
        let mut penalties = Vec::with_capacity(population.len());
        let mut params = Vec::with_capacity(population.len());
        let mut angles = Vec::with_capacity(population.len());
        for x in population {
            let w = self.design.weights(&x[..n]);
            penalties.push(match &self.options.tube {
                Some(tube) => {
                    self.design.positions(&w, &mut self.scratch);
                    TUBE_PENALTY * tube_violation(&self.scratch, tube)
                }
                None => 0.0,
            });
            params.push(self.design.params(&w));
            angles.push(self.objective.angles(x.get(n).map(|a| a * AOA_SCALE)));
        }
        let objectives = self.objectives(&params, &angles)?;
        let mut fitness = Vec::with_capacity(population.len());
        for (i, (x, &ld)) in population.iter().zip(&objectives).enumerate() {
            fitness.push(-ld + penalties[i]);
            if penalties[i] == 0.0 && ld.is_finite() {
                self.run_best = self.run_best.max(ld);
                if self.best.as_ref().is_none_or(|b| ld > b.objective) {
                    let aoa = match self.objective {
                        Objective::Aoa(a) => a,
                        Objective::FreeAoa { .. } => x[n] * AOA_SCALE,
                        Objective::Band { min, max } => 0.5 * (min + max),
                    };
                    self.best = Some(Best { objective: ld, z: x[..n].to_vec(), aoa });
                }
            }
        }
        Ok(fitness)
    }

    /// The objective of each candidate, design vector `params[i]` at `angles[i]`, by the
    /// surrogate in one batch (the evaluations counted): the cautious L/D, mean over the
    /// angles. Below zero AoA a glider flies with negative lift (rising): its efficiency is
    /// -L/D.
    fn objectives(&mut self, params: &[Vec<f64>], angles: &[Vec<f64>]) -> Result<Vec<f64>, OptimizeError> {
        let batch: Vec<(&[f64], f64)> = params.iter().zip(angles).flat_map(|(p, a)| a.iter().map(move |&aoa| (p.as_slice(), aoa))).collect();
        let predictions = self.surrogate.predict(&batch)?;
        self.evals += batch.len();
        let mut offset = 0;
        Ok(angles
            .iter()
            .map(|a| {
                let sum: f64 = predictions[offset..offset + a.len()]
                    .iter()
                    .zip(a)
                    .map(|(p, aoa)| if *aoa < 0.0 { -1.0 } else { 1.0 } * self.surrogate.cautious_ld(p, self.options.caution))
                    .sum();
                offset += a.len();
                sum / a.len() as f64
            })
            .collect())
    }

    /// Runs one generation; `None` when the optimisation is over.
    pub fn step(&mut self) -> Result<Option<Generation>, OptimizeError> {
        if self.evals >= self.options.max_evals {
            return Ok(None);
        }
        if let Some(stop) = self.es.stop() {
            self.end_run(stop);
            if self.run >= self.options.restarts || stop == Stop::FTarget {
                return Ok(None);
            }
            self.run += 1;
            self.run_best = f64::NEG_INFINITY;
            // More restarts than screened shapes start again from the mean (with a new seed).
            let start = self.starts.get(self.run - 1).cloned().unwrap_or_else(|| Self::start_point(self.design, &self.objective, vec![0.0; self.design.dim()]));
            let budget = (self.options.max_evals - self.evals) / (self.options.restarts + 1 - self.run);
            self.es = Self::run_start(&self.objective, &self.options, self.run, &start, budget)?;
        }
        let population = self.es.ask();
        let fitness = self.evaluate(&population)?;
        self.es.tell(&population, &fitness).map_err(|e| OptimizeError::Cmaes(e.to_string()))?;
        self.generations += 1;
        Ok(Some(self.progress()))
    }

    fn end_run(&mut self, stop: Stop) {
        self.runs.push(RunSummary {
            lambda: self.es.lambda(),
            generations: self.es.generation(),
            best_ld: self.run_best,
            stop: stop.to_string(),
        });
    }

    fn progress(&self) -> Generation {
        let (best_ld, best_params, best_aoa_deg) = match &self.best {
            Some(b) => (b.objective, self.design.params(&self.design.weights(&b.z)), b.aoa),
            None => (f64::NEG_INFINITY, Vec::new(), f64::NAN),
        };
        Generation {
            run: self.run,
            generation: self.es.generation(),
            evals: self.evals,
            best_ld,
            best_params,
            best_aoa_deg,
        }
    }

    /// The best feasible design found, checked for a valid hull.
    pub fn finish(mut self) -> Result<Optimum, OptimizeError> {
        if self.runs.len() <= self.run {
            let stop = self.es.stop().unwrap_or(Stop::MaxEvals);
            self.end_run(stop);
        }
        if self.options.polish {
            self.polish()?;
        }
        let best = self
            .best
            .ok_or_else(|| OptimizeError::Infeasible("every candidate reached into the tube".into()))?;
        let weights = self.design.weights(&best.z);
        let params = self.design.params(&weights);
        self.design
            .space
            .deform(&params)
            .map_err(|e| OptimizeError::Infeasible(format!("the best design is not a valid hull: {e}")))?;
        let prediction = self.surrogate.predict(&[(&params, best.aoa)])?[0];
        Ok(Optimum {
            confident: prediction.ld_std <= 0.1 * prediction.ld.abs().max(1.0),
            params,
            weights,
            aoa_deg: best.aoa,
            objective: best.objective,
            prediction,
            evals: self.evals,
            generations: self.generations,
            runs: self.runs,
        })
    }
}

/// Gradient steps of the polish, at most.
const POLISH_STEPS: usize = 20;

/// First step of the polish, in logit units (a tenth of the restarts' sigma0 of 0.5).
const POLISH_FIRST_STEP: f64 = 0.05;

impl Optimizer<'_> {
    /// Gradient ascent from the best design: a step along the objective's gradient (in the
    /// search variables) is kept when [`Optimizer::evaluate`] finds it better and inside the
    /// tube, which then makes it the best; the step doubles after a success and halves after
    /// a failure. CMA-ES ends within its tolerance of a local optimum; this climbs the rest
    /// of the way at the cost of a few gradients.
    fn polish(&mut self) -> Result<(), OptimizeError> {
        let n = self.design.dim();
        let mut step = POLISH_FIRST_STEP;
        for _ in 0..POLISH_STEPS {
            let Some(best) = &self.best else { return Ok(()) };
            let mut x = best.z.clone();
            if let Objective::FreeAoa { .. } = self.objective {
                x.push(best.aoa / AOA_SCALE);
            }
            let before = best.objective;
            let g = self.gradient(&x)?;
            let norm = g.iter().map(|v| v * v).sum::<f64>().sqrt();
            // A flat or NaN gradient: nothing to climb.
            if norm.is_nan() || norm == 0.0 {
                return Ok(());
            }
            let mut trial: Vec<f64> = x.iter().zip(&g).map(|(xi, gi)| xi + step * gi / norm).collect();
            if let Objective::FreeAoa { min, max } = self.objective {
                trial[n] = trial[n].clamp(min / AOA_SCALE, max / AOA_SCALE);
            }
            self.evaluate(&[trial])?;
            if self.best.as_ref().is_some_and(|b| b.objective > before) {
                step *= 2.0;
            } else {
                step *= 0.5;
            }
        }
        Ok(())
    }

    /// The gradient of the objective (as [`Optimizer::evaluate`] scores it, without the tube)
    /// with respect to the search variables `x` (the logits, and the AoA variable if free), by
    /// central differences of the surrogate in one batch. Not candle's autodiff
    /// ([`Surrogate::cautious_ld_gradient`], which agrees): that would pull candle's tensor
    /// ops and backward pass into the wasm module, 2.7 MB of its 3.9, for a gradient the
    /// fused kernel gives in ~40 evaluations.
    fn gradient(&mut self, x: &[f64]) -> Result<Vec<f64>, OptimizeError> {
        let n = self.design.dim();
        let mut points = Vec::with_capacity(2 * x.len());
        for i in 0..x.len() {
            for h in [GRADIENT_STEP, -GRADIENT_STEP] {
                let mut p = x.to_vec();
                p[i] += h;
                points.push(p);
            }
        }
        let params: Vec<Vec<f64>> = points.iter().map(|p| self.design.params(&self.design.weights(&p[..n]))).collect();
        let angles: Vec<Vec<f64>> = points.iter().map(|p| self.objective.angles(p.get(n).map(|a| a * AOA_SCALE))).collect();
        let values = self.objectives(&params, &angles)?;
        Ok((0..x.len()).map(|i| (values[2 * i] - values[2 * i + 1]) / (2.0 * GRADIENT_STEP)).collect())
    }
}

/// Step of the polish's central differences, in search-variable units (logits): small
/// against the basins (~1), large against the f32 surrogate's rounding (~1e-7 relative).
const GRADIENT_STEP: f64 = 1e-3;

/// Degrees per unit of the AoA search variable: a unit logit step and 10 degrees are similar
/// moves.
const AOA_SCALE: f64 = 10.0;

/// Runs an optimisation to the end.
pub fn optimize(design: &DesignSpace, surrogate: &Surrogate, objective: Objective, options: OptimizeOptions) -> Result<Optimum, OptimizeError> {
    let mut o = Optimizer::new(design, surrogate, objective, options)?;
    while o.step()?.is_some() {}
    o.finish()
}
