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

use crate::blend::BlendKernel;
use glidewright_optim::{ipop_population, Cmaes, Options, Parameters, Stop};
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
    /// The base shapes' vertices, packed for the tube check.
    kernel: BlendKernel,
}

impl DesignSpace {
    /// The hull of `library`'s shapes in `space`.
    pub fn new(space: ShapeSpace, library: &Library) -> DesignSpace {
        let hull = library.hull();
        let bases: Vec<_> = hull.vertices.iter().map(|p| space.deform_unchecked(p).positions).collect();
        DesignSpace { kernel: BlendKernel::new(&bases), space, hull }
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
            Objective::FreeAoa { min, max } | Objective::Band { min, max } => {
                min.is_finite() && max.is_finite() && min < max
            }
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
    /// Seed; run `k` uses `seed + k`.
    pub seed: u64,
    /// Runs besides the first (from the mean shape), each from a screened base shape.
    pub restarts: usize,
    /// Surrogate evaluations in all, the screen's, the runs' and the polish's (a candidate at
    /// five band angles counts five).
    pub max_evals: usize,
    /// Initial step size of the logits.
    pub sigma0: f64,
    /// Population of every run (`None`: CMA-ES's default, 12 for 19 logits); under IPOP,
    /// of the first, each run after it doubling it.
    pub population: Option<usize>,
    /// A run ends when its best L/D has moved less than this over CMA-ES's history window.
    pub tol_ld: f64,
    /// The tube to fit, or `None`.
    pub tube: Option<Tube>,
    /// Standard deviations of the ensemble by which the objective doubts the model
    /// ([`Surrogate::cautious_ld_toward`]); 0 trusts the mean.
    pub caution: f64,
    /// Whether the runs go one after another, each doubling the population (IPOP), instead
    /// of racing with one population. Options saved before it existed ran IPOP.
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
        OptimizeOptions {
            seed: 1,
            restarts: 9,
            max_evals: 10000,
            sigma0: 0.3,
            population: None,
            tol_ld: 1e-4,
            tube: Some(Tube::default()),
            caution: 1.0,
            ipop: false,
            polish: true,
        }
    }
}

impl OptimizeOptions {
    /// The largest population a run may have: more costs memory (the covariance and the
    /// population's meshes) for no gain on 19 logits.
    pub const MAX_POPULATION: usize = 4096;
    /// The most restarts: each one gets a base shape's screen and a share of the budget.
    pub const MAX_RESTARTS: usize = 1000;
    /// The largest evaluation budget (about an hour of surrogate calls on one core).
    pub const MAX_EVALS: usize = 10_000_000;

    /// Refuses settings no optimisation can run with, or that the machine cannot hold.
    pub fn check(&self) -> Result<(), OptimizeError> {
        let bad = |what: String| Err(OptimizeError::Options(what));
        match self.population {
            Some(p) if !(2..=Self::MAX_POPULATION).contains(&p) => {
                return bad(format!("population must be 2 to {}, not {p}", Self::MAX_POPULATION))
            }
            _ => {}
        }
        if self.restarts > Self::MAX_RESTARTS {
            return bad(format!("restarts must be at most {}, not {}", Self::MAX_RESTARTS, self.restarts));
        }
        if !(1..=Self::MAX_EVALS).contains(&self.max_evals) {
            return bad(format!("evals must be 1 to {}, not {}", Self::MAX_EVALS, self.max_evals));
        }
        if !(self.sigma0.is_finite() && self.sigma0 > 0.0) {
            return bad(format!("sigma0 must be a positive number, not {}", self.sigma0));
        }
        if !(self.tol_ld.is_finite() && self.tol_ld >= 0.0 && self.caution.is_finite() && self.caution >= 0.0) {
            return bad(format!("tol_ld and caution must be numbers >= 0, not {} and {}", self.tol_ld, self.caution));
        }
        Ok(())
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
    /// Settings out of range ([`OptimizeOptions::check`]).
    #[error("optimiser settings: {0}")]
    Options(String),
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
    /// Why it stopped (pycma's names), or `halved` where the race dropped it.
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
    /// Whether the ensemble agrees there ([`Prediction::ensemble_agrees`]).
    pub confident: bool,
    /// Surrogate evaluations.
    pub evals: usize,
    /// Generations over all runs.
    pub generations: usize,
    /// Every run.
    pub runs: Vec<RunSummary>,
}

/// A candidate as barycentric weights (and the logits it came from, if any).
struct Blend {
    weights: Vec<f64>,
    z: Option<Vec<f64>>,
    /// Its AoA (deg) for a free-AoA objective.
    free_aoa: Option<f64>,
}

/// A scored feasible design.
#[derive(Clone)]
struct Point {
    objective: f64,
    /// Barycentric weights.
    weights: Vec<f64>,
    /// Logits of CMA-ES's candidates; `None` once the simplex polish moved the weights.
    z: Option<Vec<f64>>,
    aoa: f64,
}

/// One CMA-ES run of an optimisation.
struct Slot {
    es: Cmaes,
    /// Its best feasible point.
    best: Option<Point>,
    /// Why it left the race, once it has.
    left: Option<String>,
}

/// CMA-ES over the design space as a state machine: [`Optimizer::step`] runs one generation,
/// so a page can draw each; [`optimize`] runs it to the end.
///
/// The first run starts from the mean shape (the paper's start). The objective has several
/// basins over the hull, and a run from the mean often settles in the nearest, so the other
/// runs start from the best of a screen of the base shapes (each favoured in a blend of all,
/// one batch of 20 evaluations).
///
/// By default the runs race (successive halving): all of them get an equal share of a round's
/// budget, a generation at a time in turn, and after each round the better half goes on
/// (ranked by their best feasible objective), until one is left with the last round. A fixed
/// split gave each of ten runs ~25 generations, too few for any to converge, and which basin
/// won was luck of the seed; racing gives the winner ~10x the generations. With `ipop` the
/// runs go one after another instead, each with twice the population of the one before and
/// an equal share of what is left.
pub struct Optimizer<'a> {
    design: &'a DesignSpace,
    surrogate: &'a Surrogate,
    objective: Objective,
    options: OptimizeOptions,
    /// Where the runs after the first start, best first.
    starts: Vec<Vec<f64>>,
    /// The runs started so far.
    slots: Vec<Slot>,
    /// The runs still racing, in turn order.
    active: Vec<usize>,
    /// Whose turn it is, in `active`.
    turn: usize,
    /// Generations each active run gets this round, and those the current one has had.
    quota: usize,
    used: usize,
    evals: usize,
    generations: usize,
    best: Option<Point>,
    /// The blend kernel's vertex buffer, reused.
    scratch: Vec<f32>,
}

/// Weight distance (L1, of 2 at most) under which two runs' bests count as one basin when the
/// race halves.
const DISTINCT_BASINS: f64 = 0.5;

/// The screen's logit for the favoured shape: weight 0.28 against 0.04 for each of the 19
/// others. A start that leans toward a shape, not one half made of it (logit 3): over ten
/// seeds at the Table I angles that reached 99.5 % of the best found on average, against 99.0.
const SCREEN_LOGIT: f64 = 2.0;

impl<'a> Optimizer<'a> {
    /// A fresh optimisation from the mean shape.
    pub fn new(
        design: &'a DesignSpace,
        surrogate: &'a Surrogate,
        objective: Objective,
        options: OptimizeOptions,
    ) -> Result<Self, OptimizeError> {
        objective.check()?;
        options.check()?;
        let mut o = Optimizer {
            design,
            surrogate,
            objective,
            options,
            starts: Vec::new(),
            slots: Vec::new(),
            active: Vec::new(),
            turn: 0,
            quota: 0,
            used: 0,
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
            let fitness = o.evaluate(&screen)?.0;
            let mut order: Vec<usize> = (0..screen.len()).collect();
            order.sort_by(|&a, &b| fitness[a].total_cmp(&fitness[b]));
            o.starts = order.into_iter().map(|i| screen[i].clone()).collect();
        }
        let runs = if o.options.ipop { 1 } else { o.options.restarts + 1 };
        for _ in 0..runs {
            o.start_run()?;
        }
        o.new_round();
        Ok(o)
    }

    /// Starts the next run: the first from the mean, the others from the screen's starts
    /// (from the mean again, with a new seed, past the screen's end).
    fn start_run(&mut self) -> Result<(), OptimizeError> {
        let run = self.slots.len();
        let mean = Self::start_point(self.design, &self.objective, vec![0.0; self.design.dim()]);
        let x0 = if run == 0 { mean } else { self.starts.get(run - 1).cloned().unwrap_or(mean) };
        // A racing run may in the end get the whole budget; an IPOP run its share of the rest.
        let budget = match self.options.ipop {
            true => (search_budget(&self.options) - self.evals) / (self.options.restarts + 1 - run),
            false => search_budget(&self.options),
        };
        let es = Self::run_start(&self.objective, &self.options, run, &x0, budget)?;
        self.slots.push(Slot { es, best: None, left: None });
        self.active.push(run);
        Ok(())
    }

    /// Shares the rest of the search budget out over the active runs for one round: the
    /// rounds left are those that halve the field down to one, plus that one's.
    fn new_round(&mut self) {
        self.turn = 0;
        self.used = 0;
        if self.options.ipop {
            self.quota = usize::MAX;
            return;
        }
        let racing = self.active.len().max(1);
        let rounds = 1 + (usize::BITS - (racing - 1).leading_zeros()) as usize;
        let lambda = self.active.first().map_or(1, |&r| self.slots[r].es.lambda());
        let left = search_budget(&self.options).saturating_sub(self.evals);
        self.quota = (left / rounds / racing / lambda).max(1);
    }

    /// Ends the round: runs that stopped leave, and of the others the better half goes on.
    fn end_round(&mut self) {
        let mut going: Vec<usize> = Vec::new();
        for &r in &self.active {
            match self.slots[r].es.stop() {
                Some(stop) => self.slots[r].left = Some(stop.to_string()),
                None => going.push(r),
            }
        }
        let objective = |slots: &[Slot], r: usize| slots[r].best.as_ref().map_or(f64::NEG_INFINITY, |p| p.objective);
        going.sort_by(|&a, &b| objective(&self.slots, b).total_cmp(&objective(&self.slots, a)));
        let keep = if self.options.ipop { going.len() } else { going.len().div_ceil(2) };
        // Best first, but one run per basin while there is room: runs whose bests lie close
        // together climb the same hill, and keeping two of them would drop a run on another
        // that is slower to start (at 6 deg on the shipped model, the best basin's run was
        // halved behind four runs on one lesser hill).
        let mut kept: Vec<usize> = Vec::with_capacity(keep);
        for &r in &going {
            let distinct = kept.iter().all(|&k| self.basin_distance(r, k) > DISTINCT_BASINS);
            if kept.len() < keep && distinct {
                kept.push(r);
            }
        }
        for &r in &going {
            if kept.len() < keep && !kept.contains(&r) {
                kept.push(r);
            }
        }
        for &r in &going {
            if !kept.contains(&r) {
                self.slots[r].left = Some("halved".into());
            }
        }
        kept.sort_by(|&a, &b| objective(&self.slots, b).total_cmp(&objective(&self.slots, a)));
        self.active = kept;
    }

    /// How far apart the bests of runs `a` and `b` lie: the L1 distance of their weights (0 to
    /// 2; infinite if either has none).
    fn basin_distance(&self, a: usize, b: usize) -> f64 {
        match (&self.slots[a].best, &self.slots[b].best) {
            (Some(p), Some(q)) => p.weights.iter().zip(&q.weights).map(|(x, y)| (x - y).abs()).sum(),
            _ => f64::INFINITY,
        }
    }

    /// Logits `z`, with the AoA variable appended for a free-AoA objective (mid-range).
    fn start_point(design: &DesignSpace, objective: &Objective, mut z: Vec<f64>) -> Vec<f64> {
        debug_assert_eq!(z.len(), design.dim());
        if let Objective::FreeAoa { min, max } = *objective {
            z.push(0.5 * (min + max) / AOA_SCALE);
        }
        z
    }

    fn run_start(
        objective: &Objective,
        options: &OptimizeOptions,
        run: usize,
        x0: &[f64],
        budget: usize,
    ) -> Result<Cmaes, OptimizeError> {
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
        let first = options.population.unwrap_or_else(|| Parameters::default_lambda(n));
        let lambda = if options.ipop { ipop_population(first, run) } else { first };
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

    /// Fitness (negated objective plus the tube penalty) of search points and each one as a
    /// point where it is feasible, counting the evaluations and keeping the best.
    fn evaluate(&mut self, population: &[Vec<f64>]) -> Result<(Vec<f64>, Vec<Option<Point>>), OptimizeError> {
        let n = self.design.dim();
        let blends: Vec<Blend> = population
            .iter()
            .map(|x| Blend {
                weights: self.design.weights(&x[..n]),
                z: Some(x[..n].to_vec()),
                free_aoa: x.get(n).map(|a| a * AOA_SCALE),
            })
            .collect();
        self.evaluate_blends(blends)
    }

    /// [`Optimizer::evaluate`] of blends given by their weights (feasible: inside the tube,
    /// with a finite objective).
    fn evaluate_blends(&mut self, blends: Vec<Blend>) -> Result<(Vec<f64>, Vec<Option<Point>>), OptimizeError> {
        let penalties: Vec<f64> = match &self.options.tube {
            Some(tube) => {
                let weights: Vec<&[f64]> = blends.iter().map(|b| b.weights.as_slice()).collect();
                self.design
                    .kernel
                    .tube_violations(&weights, tube, &mut self.scratch)
                    .into_iter()
                    .map(|d| TUBE_PENALTY * d)
                    .collect()
            }
            None => vec![0.0; blends.len()],
        };
        let params: Vec<Vec<f64>> = blends.iter().map(|b| self.design.params(&b.weights)).collect();
        let angles: Vec<Vec<f64>> = blends.iter().map(|b| self.objective.angles(b.free_aoa)).collect();
        let objectives = self.objectives(&params, &angles)?;
        let mut fitness = Vec::with_capacity(blends.len());
        let mut points = Vec::with_capacity(blends.len());
        for (i, (b, &ld)) in blends.into_iter().zip(&objectives).enumerate() {
            fitness.push(-ld + penalties[i]);
            if penalties[i] != 0.0 || !ld.is_finite() {
                points.push(None);
                continue;
            }
            let aoa = match self.objective {
                Objective::Aoa(a) => a,
                Objective::FreeAoa { .. } => b.free_aoa.expect("free-AoA candidates carry an angle"),
                Objective::Band { min, max } => 0.5 * (min + max),
            };
            let point = Point { objective: ld, weights: b.weights, z: b.z, aoa };
            if self.best.as_ref().is_none_or(|p| ld > p.objective) {
                self.best = Some(point.clone());
            }
            points.push(Some(point));
        }
        Ok((fitness, points))
    }

    /// The objective of each candidate, design vector `params[i]` at `angles[i]`, by the
    /// surrogate in one batch (the evaluations counted): the cautious L/D, mean over the
    /// angles, as [`Surrogate::cautious_ld_toward`] extends it below zero lift. Below zero AoA
    /// a glider flies with negative lift (rising): its efficiency is -L/D.
    fn objectives(&mut self, params: &[Vec<f64>], angles: &[Vec<f64>]) -> Result<Vec<f64>, OptimizeError> {
        let batch: Vec<(&[f64], f64)> =
            params.iter().zip(angles).flat_map(|(p, a)| a.iter().map(move |&aoa| (p.as_slice(), aoa))).collect();
        let predictions = self.surrogate.predict(&batch)?;
        self.evals += batch.len();
        let mut offset = 0;
        Ok(angles
            .iter()
            .map(|a| {
                let sum: f64 = predictions[offset..offset + a.len()]
                    .iter()
                    .zip(a)
                    .map(|(p, aoa)| {
                        self.surrogate.cautious_ld_toward(p, self.options.caution, if *aoa < 0.0 { -1.0 } else { 1.0 })
                    })
                    .sum();
                offset += a.len();
                sum / a.len() as f64
            })
            .collect())
    }

    /// Runs one generation; `None` when the optimisation is over.
    pub fn step(&mut self) -> Result<Option<Generation>, OptimizeError> {
        let run = loop {
            if self.evals >= search_budget(&self.options) {
                return Ok(None);
            }
            match self.active.get(self.turn) {
                Some(&r) if self.slots[r].es.stop().is_none() && self.used < self.quota => break r,
                Some(&r) if self.slots[r].es.stop() == Some(Stop::FTarget) => return Ok(None),
                Some(_) => {
                    self.turn += 1;
                    self.used = 0;
                }
                None => {
                    self.end_round();
                    // An IPOP run that stopped makes way for the next, with twice its population.
                    if self.options.ipop && self.active.is_empty() && self.slots.len() <= self.options.restarts {
                        self.start_run()?;
                    }
                    if self.active.is_empty() {
                        return Ok(None);
                    }
                    self.new_round();
                }
            }
        };
        let population = self.slots[run].es.ask();
        let (fitness, points) = self.evaluate(&population)?;
        self.slots[run].es.tell(&population, &fitness).map_err(|e| OptimizeError::Cmaes(e.to_string()))?;
        let best = &mut self.slots[run].best;
        for p in points.into_iter().flatten() {
            if best.as_ref().is_none_or(|b| p.objective > b.objective) {
                *best = Some(p);
            }
        }
        self.used += 1;
        self.generations += 1;
        Ok(Some(self.progress(run)))
    }

    fn progress(&self, run: usize) -> Generation {
        let (best_ld, best_params, best_aoa_deg) = match &self.best {
            Some(b) => (b.objective, self.design.params(&b.weights), b.aoa),
            None => (f64::NEG_INFINITY, Vec::new(), f64::NAN),
        };
        Generation {
            run,
            generation: self.slots[run].es.generation(),
            evals: self.evals,
            best_ld,
            best_params,
            best_aoa_deg,
        }
    }

    /// The best feasible design found, checked for a valid hull.
    pub fn finish(mut self) -> Result<Optimum, OptimizeError> {
        if self.options.polish {
            self.polish_runs()?;
        }
        let runs = self
            .slots
            .iter()
            .map(|s| RunSummary {
                lambda: s.es.lambda(),
                generations: s.es.generation(),
                best_ld: s.best.as_ref().map_or(f64::NEG_INFINITY, |p| p.objective),
                stop: s.left.clone().unwrap_or_else(|| s.es.stop().unwrap_or(Stop::MaxEvals).to_string()),
            })
            .collect();
        let best =
            self.best.ok_or_else(|| OptimizeError::Infeasible("every candidate reached into the tube".into()))?;
        let weights = best.weights;
        let params = self.design.params(&weights);
        self.design
            .space
            .deform(&params)
            .map_err(|e| OptimizeError::Infeasible(format!("the best design is not a valid hull: {e}")))?;
        let prediction = self.surrogate.predict(&[(&params, best.aoa)])?[0];
        Ok(Optimum {
            confident: prediction.ensemble_agrees(),
            params,
            weights,
            aoa_deg: best.aoa,
            objective: best.objective,
            prediction,
            evals: self.evals,
            generations: self.generations,
            runs,
        })
    }
}

/// Share of the budget CMA-ES gets when the best designs are polished; the rest is the
/// polish's.
const SEARCH_SHARE: f64 = 0.75;

/// Run bests polished, best first, the budget shared between them. Polishing the best three
/// (the best run's basin is not always the one whose polished optimum is best) did no better
/// on ten seeds at 0, 4, 6 and 9 degrees than giving the best one all of it.
const POLISHED_RUNS: usize = 1;

/// First step of the gradient polish, in logit units (a tenth of the restarts' sigma0).
const POLISH_FIRST_STEP: f64 = 0.05;

/// Gradient steps of the polish, at most.
const POLISH_STEPS: usize = 20;

/// Largest and smallest weight the simplex polish moves from one base shape to another.
const SIMPLEX_FIRST_MOVE: f64 = 0.1;
const SIMPLEX_LAST_MOVE: f64 = 0.005;

/// Evaluations CMA-ES's runs may use.
fn search_budget(options: &OptimizeOptions) -> usize {
    if options.polish {
        (options.max_evals as f64 * SEARCH_SHARE) as usize
    } else {
        options.max_evals
    }
}

impl Optimizer<'_> {
    /// Polishes the best points of the [`POLISHED_RUNS`] best runs, each with its share of
    /// what is left of the budget: first by the gradient, then by the simplex search. The
    /// best of all is [`Optimizer::finish`]'s result.
    fn polish_runs(&mut self) -> Result<(), OptimizeError> {
        let mut starts: Vec<Point> = self.slots.iter().filter_map(|s| s.best.clone()).collect();
        starts.sort_by(|a, b| b.objective.total_cmp(&a.objective));
        starts.truncate(POLISHED_RUNS);
        let count = starts.len();
        for (i, start) in starts.into_iter().enumerate() {
            let limit = self.evals + self.options.max_evals.saturating_sub(self.evals) / (count - i);
            let point = self.gradient_polish(start, limit)?;
            self.simplex_polish(point, limit)?;
        }
        Ok(())
    }

    /// Gradient ascent from `point` (which CMA-ES's logits must have reached): a step along
    /// the objective's gradient in the search variables is taken when it scores better and
    /// stays inside the tube; the step doubles after a success and halves after a failure.
    /// CMA-ES ends within its tolerance of a local optimum; this climbs the rest of the way
    /// at the cost of a few gradients. Stops at `limit` evaluations.
    fn gradient_polish(&mut self, mut point: Point, limit: usize) -> Result<Point, OptimizeError> {
        let n = self.design.dim();
        let mut step = POLISH_FIRST_STEP;
        for _ in 0..POLISH_STEPS {
            let Some(z) = &point.z else { break };
            let mut x = z.clone();
            if let Objective::FreeAoa { .. } = self.objective {
                x.push(point.aoa / AOA_SCALE);
            }
            if self.evals + 2 * x.len() + 1 > limit {
                break;
            }
            let g = self.gradient(&x)?;
            let norm = g.iter().map(|v| v * v).sum::<f64>().sqrt();
            // A flat or NaN gradient: nothing to climb.
            if norm.is_nan() || norm == 0.0 {
                break;
            }
            let mut trial: Vec<f64> = x.iter().zip(&g).map(|(xi, gi)| xi + step * gi / norm).collect();
            if let Objective::FreeAoa { min, max } = self.objective {
                trial[n] = trial[n].clamp(min / AOA_SCALE, max / AOA_SCALE);
            }
            match self.evaluate(&[trial])?.1.pop().flatten() {
                Some(better) if better.objective > point.objective => {
                    point = better;
                    step *= 2.0;
                }
                _ => step *= 0.5,
            }
        }
        Ok(point)
    }

    /// Pattern search on the simplex from `point`: every move of `delta` weight from a base
    /// shape in the blend to any other is scored in one batch and the best improvement
    /// taken; without one, `delta` halves. The logits cannot do this: a shape at weight
    /// 1e-3 has a logit gradient of ~1e-3, so CMA-ES and the gradient leave it out even
    /// where taking it in pays. Stops at `limit` evaluations.
    fn simplex_polish(&mut self, mut point: Point, limit: usize) -> Result<Point, OptimizeError> {
        let mut delta = SIMPLEX_FIRST_MOVE;
        while delta >= SIMPLEX_LAST_MOVE {
            let w = &point.weights;
            let free_aoa = matches!(self.objective, Objective::FreeAoa { .. }).then_some(point.aoa);
            let mut moves = Vec::new();
            for from in (0..w.len()).filter(|&i| w[i] > 1e-3) {
                for to in (0..w.len()).filter(|&j| j != from) {
                    let mut m = w.clone();
                    let t = delta.min(w[from]);
                    m[from] -= t;
                    m[to] += t;
                    moves.push(Blend { weights: m, z: None, free_aoa });
                }
            }
            if self.evals + moves.len() > limit {
                break;
            }
            let best =
                self.evaluate_blends(moves)?.1.into_iter().flatten().max_by(|a, b| a.objective.total_cmp(&b.objective));
            match best {
                Some(better) if better.objective > point.objective => point = better,
                _ => delta *= 0.5,
            }
        }
        Ok(point)
    }
    /// The gradient of the objective (as [`Optimizer::evaluate`] scores it, without the tube)
    /// with respect to the search variables `x` (the logits, and the AoA variable if free), by
    /// central differences of the surrogate in one batch. Not candle's autodiff
    /// ([`Surrogate::cautious_ld_gradient`] of the same objective): that
    /// would pull candle's tensor ops and backward pass into the wasm module, 2.7 MB of its
    /// 3.9, for a gradient the fused kernel gives in ~40 evaluations.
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
        let angles: Vec<Vec<f64>> =
            points.iter().map(|p| self.objective.angles(p.get(n).map(|a| a * AOA_SCALE))).collect();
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
pub fn optimize(
    design: &DesignSpace,
    surrogate: &Surrogate,
    objective: Objective,
    options: OptimizeOptions,
) -> Result<Optimum, OptimizeError> {
    let mut o = Optimizer::new(design, surrogate, objective, options)?;
    while o.step()?.is_some() {}
    o.finish()
}
