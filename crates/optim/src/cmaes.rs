//! One CMA-ES run with an ask/tell interface (Hansen's tutorial, 2016; symbols as there).

use std::collections::VecDeque;
use std::fmt;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::bounds::BoxTransform;
use crate::eigen::symmetric_eigen;
use crate::Error;

/// Settings of a run. `Options::default()` gives the tutorial's strategy parameters and pycma's
/// default stopping tolerances, no bounds, no evaluation limit and seed 0.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Options {
    /// Seed of the run's random numbers (ChaCha8): equal seeds give equal runs, on every target.
    pub seed: u64,
    /// Population size lambda; `None` is the default `4 + floor(3 ln n)`.
    pub lambda: Option<usize>,
    /// Box bounds `(lower, upper)`, one entry per coordinate; an infinite entry leaves that side
    /// free. Every point `ask` returns lies in the box: see [`Cmaes::ask`].
    pub bounds: Option<(Vec<f64>, Vec<f64>)>,
    /// Stop once this many evaluations are done ([`Stop::MaxEvals`]); a run ends at the end of a
    /// generation, so it may exceed the limit by less than one population.
    pub max_evals: Option<usize>,
    /// Stop after this many generations; `None` is pycma's `100 + 150 (n + 3)^2 / sqrt(lambda)`.
    pub max_generations: Option<usize>,
    /// Stop once a fitness at or below this is found ([`Stop::FTarget`]).
    pub ftarget: Option<f64>,
    /// [`Stop::TolFun`] threshold (pycma: 1e-11).
    pub tol_fun: f64,
    /// [`Stop::TolFunHist`] threshold (pycma: 1e-12).
    pub tol_fun_hist: f64,
    /// [`Stop::TolX`] threshold, absolute (pycma: 1e-11).
    pub tol_x: f64,
    /// [`Stop::ConditionCov`] threshold on the condition number of C (1e14).
    pub tol_condition: f64,
    /// [`Stop::TolUpSigma`] threshold (pycma: 1e20).
    pub tol_up_sigma: f64,
    /// [`Stop::TolFacUpX`] threshold (pycma: 1e3).
    pub tol_fac_up_x: f64,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            seed: 0,
            lambda: None,
            bounds: None,
            max_evals: None,
            max_generations: None,
            ftarget: None,
            tol_fun: 1e-11,
            tol_fun_hist: 1e-12,
            tol_x: 1e-11,
            tol_condition: 1e14,
            tol_up_sigma: 1e20,
            tol_fac_up_x: 1e3,
        }
    }
}

/// Why a run stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Stop {
    /// A fitness at or below [`Options::ftarget`] was found.
    FTarget,
    /// [`Options::max_evals`] evaluations are done.
    MaxEvals,
    /// The generation limit ([`Options::max_generations`]) is reached.
    MaxGenerations,
    /// The range of this generation's fitness values and of the best values of the last
    /// `10 + ceil(30 n / lambda)` generations is below `tol_fun`.
    TolFun,
    /// The range of the best values of the last `10 + ceil(30 n / lambda)` generations is below
    /// `tol_fun_hist`.
    TolFunHist,
    /// All standard deviations `sigma sqrt(C_ii)` and all `sigma |p_c,i|` are below `tol_x`.
    TolX,
    /// Some standard deviation `sigma sqrt(C_ii)` grew beyond `tol_fac_up_x` times sigma0: the
    /// initial step size was far too small.
    TolFacUpX,
    /// `sigma / sigma0` exceeds `tol_up_sigma` times the largest `sqrt(eigenvalue of C)`.
    TolUpSigma,
    /// The condition number of C exceeds `tol_condition`.
    ConditionCov,
    /// Adding 0.1 standard deviations along a principal axis does not change the mean.
    NoEffectAxis,
    /// Adding 0.2 standard deviations to a coordinate does not change the mean.
    NoEffectCoord,
    /// Over the recent history, the median of the best and of the median fitness values of the
    /// latest 30% of generations is not better than that of the earliest 30%.
    Stagnation,
}

impl Stop {
    /// Whether a restart may help: every reason but the target and the evaluation budget.
    pub fn allows_restart(self) -> bool {
        !matches!(self, Stop::FTarget | Stop::MaxEvals)
    }
}

impl fmt::Display for Stop {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let name = match self {
            Stop::FTarget => "ftarget",
            Stop::MaxEvals => "maxfevals",
            Stop::MaxGenerations => "maxiter",
            Stop::TolFun => "tolfun",
            Stop::TolFunHist => "tolfunhist",
            Stop::TolX => "tolx",
            Stop::TolFacUpX => "tolfacupx",
            Stop::TolUpSigma => "tolupsigma",
            Stop::ConditionCov => "conditioncov",
            Stop::NoEffectAxis => "noeffectaxis",
            Stop::NoEffectCoord => "noeffectcoord",
            Stop::Stagnation => "tolstagnation",
        };
        f.write_str(name) // pycma's names, so reports read the same
    }
}

/// The strategy parameters of a run (tutorial, Table 1 and eqs. 49-58), fixed by the dimension
/// and the population size.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Parameters {
    /// Population size lambda.
    pub lambda: usize,
    /// Number of positively weighted (selected) points, `lambda / 2`.
    pub mu: usize,
    /// Recombination weights by rank: positive ones sum to 1, negative ones (active CMA) scaled
    /// as in the tutorial's eq. 53.
    pub weights: Vec<f64>,
    /// Variance-effective selection mass of the positive weights.
    pub mu_eff: f64,
    /// Learning rate of the step-size path.
    pub c_sigma: f64,
    /// Damping of the step-size update.
    pub d_sigma: f64,
    /// Learning rate of the covariance path.
    pub c_c: f64,
    /// Learning rate of the rank-one update.
    pub c_1: f64,
    /// Learning rate of the rank-mu update.
    pub c_mu: f64,
    /// `E||N(0, I)||`, approximated as `sqrt(n) (1 - 1/(4n) + 1/(21 n^2))`.
    pub chi_n: f64,
}

impl Parameters {
    /// The tutorial's defaults for dimension `n` and population size `lambda` (at least 2).
    pub fn new(n: usize, lambda: usize) -> Self {
        let nf = n as f64;
        let mu = lambda / 2;
        let raw: Vec<f64> = (1..=lambda).map(|i| ((lambda as f64 + 1.0) / 2.0).ln() - (i as f64).ln()).collect();
        let positive_sum: f64 = raw[..mu].iter().sum();
        let positive_squares: f64 = raw[..mu].iter().map(|w| w * w).sum();
        let mu_eff = positive_sum * positive_sum / positive_squares;
        let negative_sum: f64 = raw[mu..].iter().filter(|w| **w < 0.0).map(|w| -w).sum();
        let negative_squares: f64 = raw[mu..].iter().map(|w| w * w).sum();
        let mu_eff_minus = if negative_squares > 0.0 { negative_sum * negative_sum / negative_squares } else { 0.0 };

        let alpha_cov = 2.0;
        let c_sigma = (mu_eff + 2.0) / (nf + mu_eff + 5.0);
        let d_sigma = 1.0 + 2.0 * (((mu_eff - 1.0) / (nf + 1.0)).sqrt() - 1.0).max(0.0) + c_sigma;
        let c_c = (4.0 + mu_eff / nf) / (nf + 4.0 + 2.0 * mu_eff / nf);
        let c_1 = alpha_cov / ((nf + 1.3).powi(2) + mu_eff);
        let c_mu = (1.0 - c_1)
            .min(alpha_cov * (0.25 + mu_eff - 2.0 + 1.0 / mu_eff) / ((nf + 2.0).powi(2) + alpha_cov * mu_eff / 2.0));

        // Negative weights: as large as allowed by zero decay of C (alpha_mu), by their own
        // selection mass (alpha_mu_eff) and by positive definiteness (alpha_pos_def).
        let alpha_mu = 1.0 + c_1 / c_mu;
        let alpha_mu_eff = 1.0 + 2.0 * mu_eff_minus / (mu_eff + 2.0);
        let alpha_pos_def = (1.0 - c_1 - c_mu) / (nf * c_mu);
        let negative_scale = alpha_mu.min(alpha_mu_eff).min(alpha_pos_def);
        let weights =
            raw.iter().map(|&w| if w >= 0.0 { w / positive_sum } else { negative_scale * w / negative_sum }).collect();
        let chi_n = nf.sqrt() * (1.0 - 1.0 / (4.0 * nf) + 1.0 / (21.0 * nf * nf));
        Parameters { lambda, mu, weights, mu_eff, c_sigma, d_sigma, c_c, c_1, c_mu, chi_n }
    }

    /// The default population size, `4 + floor(3 ln n)`.
    pub fn default_lambda(n: usize) -> usize {
        4 + (3.0 * (n as f64).ln()).floor() as usize
    }
}

/// The points of the latest `ask`: genotypes (where the strategy sampled) and what the caller got.
#[derive(Clone, Debug)]
struct Asked {
    genotypes: Vec<Vec<f64>>,
    points: Vec<Vec<f64>>,
}

/// A CMA-ES run (minimisation). Drive it with [`ask`](Cmaes::ask) and [`tell`](Cmaes::tell) until
/// [`stop`](Cmaes::stop) says why it is done; see the crate docs for the loop.
#[derive(Clone, Debug)]
pub struct Cmaes {
    n: usize,
    params: Parameters,
    options: Options,
    max_generations: usize,
    rng: ChaCha8Rng,
    bounds: Option<BoxTransform>,
    /// Distribution mean, in genotype space (equal to the point space without bounds).
    mean: Vec<f64>,
    sigma: f64,
    sigma0: f64,
    /// Covariance matrix C, row-major.
    cov: Vec<f64>,
    /// Eigenvectors of C in the columns (`basis[i * n + k]`), from the latest decomposition.
    basis: Vec<f64>,
    /// Square roots of the eigenvalues of C, in the order of `basis`' columns.
    axis_lengths: Vec<f64>,
    path_sigma: Vec<f64>,
    path_c: Vec<f64>,
    generation: usize,
    evals: usize,
    evals_at_decomposition: usize,
    asked: Option<Asked>,
    best_x: Vec<f64>,
    best_f: f64,
    /// Best fitness of each of the last `10 + ceil(30 n / lambda)` generations (newest last).
    recent_best: VecDeque<f64>,
    /// Best and median fitness of each generation, at most 20000 (for stagnation).
    best_history: VecDeque<f64>,
    median_history: VecDeque<f64>,
    stop: Option<Stop>,
}

/// Length limit of the stagnation histories (tutorial).
const STAGNATION_HISTORY: usize = 20_000;

impl Cmaes {
    /// A run starting from the mean `x0` with step size `sigma0` (the initial standard deviation of
    /// every coordinate; about a fifth of the search range is a good choice). With bounds, `x0`
    /// is clamped into the box.
    pub fn new(x0: &[f64], sigma0: f64, options: Options) -> Result<Self, Error> {
        let n = x0.len();
        if n == 0 {
            return Err(Error::EmptyStart);
        }
        if let Some(index) = x0.iter().position(|v| !v.is_finite()) {
            return Err(Error::NonFiniteStart { index });
        }
        if !(sigma0.is_finite() && sigma0 > 0.0) {
            return Err(Error::InvalidSigma(sigma0));
        }
        let lambda = options.lambda.unwrap_or_else(|| Parameters::default_lambda(n));
        if lambda < 2 {
            return Err(Error::PopulationTooSmall(lambda));
        }
        let bounds = match &options.bounds {
            None => None,
            Some((lower, upper)) => {
                if lower.len() != n || upper.len() != n {
                    return Err(Error::BoundsLength { expected: n, lower: lower.len(), upper: upper.len() });
                }
                for (index, (&l, &u)) in lower.iter().zip(upper).enumerate() {
                    if l.is_nan() || u.is_nan() || l >= u {
                        return Err(Error::InvalidBounds { index, lower: l, upper: u });
                    }
                }
                Some(BoxTransform::new(lower, upper))
            }
        };
        let mean = match &bounds {
            Some(b) => b.genotype_of(x0),
            None => x0.to_vec(),
        };
        let best_x = match &bounds {
            Some(b) => b.to_box(&mean),
            None => x0.to_vec(),
        };
        let params = Parameters::new(n, lambda);
        let max_generations = options
            .max_generations
            .unwrap_or_else(|| 100 + (150.0 * ((n + 3) * (n + 3)) as f64 / (lambda as f64).sqrt()).floor() as usize);
        let mut identity = vec![0.0; n * n];
        for i in 0..n {
            identity[i * n + i] = 1.0;
        }
        Ok(Cmaes {
            n,
            params,
            max_generations,
            rng: ChaCha8Rng::seed_from_u64(options.seed),
            options,
            bounds,
            mean,
            sigma: sigma0,
            sigma0,
            cov: identity.clone(),
            basis: identity,
            axis_lengths: vec![1.0; n],
            path_sigma: vec![0.0; n],
            path_c: vec![0.0; n],
            generation: 0,
            evals: 0,
            evals_at_decomposition: 0,
            asked: None,
            best_x,
            best_f: f64::INFINITY,
            recent_best: VecDeque::new(),
            best_history: VecDeque::new(),
            median_history: VecDeque::new(),
            stop: None,
        })
    }

    /// Samples a new population of lambda points, `m + sigma B D z` with `z ~ N(0, I)`.
    ///
    /// With bounds, each sample is mapped into the box by a smooth transformation (pycma's
    /// default `BoundTransform`: identity inside, quadratic near the bounds, mirrored beyond), so
    /// every returned point lies in the box and the fitness the caller computes is that of the
    /// returned point; the strategy keeps adapting in the unbounded space behind it.
    ///
    /// Each call replaces the previous population; `tell` the latest one.
    pub fn ask(&mut self) -> Vec<Vec<f64>> {
        let n = self.n;
        let mut genotypes = Vec::with_capacity(self.params.lambda);
        for _ in 0..self.params.lambda {
            let scaled: Vec<f64> = (0..n)
                .map(|k| {
                    let z: f64 = StandardNormal.sample(&mut self.rng);
                    self.axis_lengths[k] * z
                })
                .collect();
            let x: Vec<f64> = (0..n)
                .map(|i| {
                    let step: f64 = (0..n).map(|k| self.basis[i * n + k] * scaled[k]).sum();
                    self.mean[i] + self.sigma * step
                })
                .collect();
            genotypes.push(x);
        }
        let points: Vec<Vec<f64>> = match &self.bounds {
            Some(b) => genotypes.iter().map(|g| b.to_box(g)).collect(),
            None => genotypes.clone(),
        };
        self.asked = Some(Asked { genotypes, points: points.clone() });
        points
    }

    /// Updates the distribution with the fitness values of a population: the latest `ask`'s in
    /// any order, or points of the caller's own (repaired or injected ones). A point that is not
    /// one of the latest `ask`'s is mapped back into the search space (clamped into the box first)
    /// and its step from the mean is shortened to a Mahalanobis length of at most
    /// `sqrt(n) + 2n/(n+2)` (pycma's rule for injected solutions), so it cannot derail C.
    ///
    /// Telling repaired points this way suits occasional injections (a known good design, say).
    /// For a constraint that is active at the optimum, tell the asked point with a penalised
    /// fitness instead: repaired points pile up on the constraint, C collapses across it and the
    /// length limit then throttles progress along it.
    ///
    /// NaN and infinite fitness values (either sign) rank as the worst of the generation, in
    /// order of index; they never become [`best`](Cmaes::best).
    ///
    /// Errors, with the run unchanged, if the number of points is not lambda, the number of
    /// values is not the number of points, or a point has another dimension or a non-finite
    /// coordinate.
    pub fn tell(&mut self, population: &[Vec<f64>], fitness: &[f64]) -> Result<(), Error> {
        let (n, lambda) = (self.n, self.params.lambda);
        if population.len() != lambda {
            return Err(Error::PopulationSize { expected: lambda, got: population.len() });
        }
        if fitness.len() != population.len() {
            return Err(Error::FitnessLength { expected: population.len(), got: fitness.len() });
        }
        for (index, x) in population.iter().enumerate() {
            if x.len() != n {
                return Err(Error::PointDimension { index, expected: n, got: x.len() });
            }
            if x.iter().any(|v| !v.is_finite()) {
                return Err(Error::NonFinitePoint { index });
            }
        }
        let asked = self.asked.take();
        let steps: Vec<Vec<f64>> =
            population.iter().enumerate().map(|(i, x)| self.step_of(i, x, asked.as_ref())).collect();

        let rank_value = |f: f64| if f.is_finite() { f } else { f64::INFINITY };
        let mut order: Vec<usize> = (0..lambda).collect();
        order.sort_by(|&a, &b| rank_value(fitness[a]).total_cmp(&rank_value(fitness[b])));
        let sorted: Vec<f64> = order.iter().map(|&i| rank_value(fitness[i])).collect();

        self.generation += 1;
        self.evals += lambda;
        if sorted[0] < self.best_f {
            self.best_f = sorted[0];
            self.best_x = population[order[0]].clone();
        }
        self.record_history(&sorted);
        self.update_distribution(&steps, &order);
        // Flat fitness: no selection pressure at this step size, so widen the search (tutorial).
        let flat_rank = ((0.7 * lambda as f64).ceil() as usize).clamp(1, lambda) - 1;
        if sorted[0].is_finite() && sorted[0] == sorted[flat_rank] {
            self.sigma *= (0.2 + self.params.c_sigma / self.params.d_sigma).exp();
        }
        if (self.evals - self.evals_at_decomposition) as f64
            > lambda as f64 / ((self.params.c_1 + self.params.c_mu) * n as f64 * 10.0)
        {
            self.decompose();
        }
        self.stop = self.check_stop(&sorted);
        Ok(())
    }

    /// `(x - m) / sigma` in genotype space for a told point: the sampled step for an asked point,
    /// a length-limited one for any other.
    fn step_of(&self, index: usize, x: &[f64], asked: Option<&Asked>) -> Vec<f64> {
        if let Some(asked) = asked {
            // Usually told in the asked order; otherwise look the point up.
            let same_place = asked.points.get(index).is_some_and(|p| p.as_slice() == x);
            let found = if same_place { Some(index) } else { asked.points.iter().position(|p| p.as_slice() == x) };
            if let Some(k) = found {
                return asked.genotypes[k].iter().zip(&self.mean).map(|(g, m)| (g - m) / self.sigma).collect();
            }
        }
        let genotype = match &self.bounds {
            Some(b) => b.genotype_of(x),
            None => x.to_vec(),
        };
        let mut step: Vec<f64> = genotype.iter().zip(&self.mean).map(|(g, m)| (g - m) / self.sigma).collect();
        let nf = self.n as f64;
        let max_length = nf.sqrt() + 2.0 * nf / (nf + 2.0);
        let length = norm(&self.inverse_sqrt_times(&step));
        if length > max_length {
            step.iter_mut().for_each(|s| *s *= max_length / length);
        }
        step
    }

    /// `C^{-1/2} y = B D^{-1} B^T y`, with the latest decomposition.
    fn inverse_sqrt_times(&self, y: &[f64]) -> Vec<f64> {
        let n = self.n;
        let projected: Vec<f64> =
            (0..n).map(|k| (0..n).map(|i| self.basis[i * n + k] * y[i]).sum::<f64>() / self.axis_lengths[k]).collect();
        (0..n).map(|i| (0..n).map(|k| self.basis[i * n + k] * projected[k]).sum()).collect()
    }

    /// Mean, evolution paths, covariance matrix and step size (tutorial, eqs. 39-47).
    fn update_distribution(&mut self, steps: &[Vec<f64>], order: &[usize]) {
        let n = self.n;
        let p = &self.params;
        let weights = &p.weights;

        let mut y_w = vec![0.0; n];
        for (rank, &i) in order.iter().take(p.mu).enumerate() {
            for (acc, s) in y_w.iter_mut().zip(&steps[i]) {
                *acc += weights[rank] * s;
            }
        }
        for (m, y) in self.mean.iter_mut().zip(&y_w) {
            *m += self.sigma * y; // c_m = 1
        }

        let z_w = self.inverse_sqrt_times(&y_w);
        let sigma_path_gain = (p.c_sigma * (2.0 - p.c_sigma) * p.mu_eff).sqrt();
        for (ps, z) in self.path_sigma.iter_mut().zip(&z_w) {
            *ps = (1.0 - p.c_sigma) * *ps + sigma_path_gain * z;
        }
        let path_sigma_norm = norm(&self.path_sigma);
        // h_sigma stalls the rank-one path while p_sigma is long (sigma about to grow), so that C
        // does not grow too fast along it after a too small initial sigma (eq. 45).
        let path_bias_correction = (1.0 - (1.0 - p.c_sigma).powi(2 * self.generation as i32)).sqrt();
        let h_sigma = path_sigma_norm / path_bias_correction < (1.4 + 2.0 / (n as f64 + 1.0)) * p.chi_n;
        let c_path_gain = if h_sigma { (p.c_c * (2.0 - p.c_c) * p.mu_eff).sqrt() } else { 0.0 };
        for (pc, y) in self.path_c.iter_mut().zip(&y_w) {
            *pc = (1.0 - p.c_c) * *pc + c_path_gain * y;
        }

        // Rank-mu weights; negative ones act on steps rescaled to Mahalanobis length sqrt(n)
        // (eq. 46), which keeps C positive definite.
        let rank_mu_weights: Vec<f64> = order
            .iter()
            .enumerate()
            .map(|(rank, &i)| {
                let w = weights[rank];
                if w >= 0.0 {
                    w
                } else {
                    let length2 = norm(&self.inverse_sqrt_times(&steps[i])).powi(2);
                    if length2 > 0.0 {
                        w * n as f64 / length2
                    } else {
                        0.0
                    }
                }
            })
            .collect();
        let weight_sum: f64 = weights.iter().sum();
        let stall = if h_sigma { 0.0 } else { p.c_c * (2.0 - p.c_c) };
        let decay = 1.0 + p.c_1 * stall - p.c_1 - p.c_mu * weight_sum;
        for i in 0..n {
            for j in 0..=i {
                let mut rank_mu = 0.0;
                for (w, &k) in rank_mu_weights.iter().zip(order) {
                    rank_mu += w * steps[k][i] * steps[k][j];
                }
                let c = decay * self.cov[i * n + j] + p.c_1 * self.path_c[i] * self.path_c[j] + p.c_mu * rank_mu;
                self.cov[i * n + j] = c;
                self.cov[j * n + i] = c;
            }
        }

        // Cumulative step-size adaptation; the change per generation is capped at e (pycma).
        let log_change = (p.c_sigma / p.d_sigma) * (path_sigma_norm / p.chi_n - 1.0);
        self.sigma *= log_change.min(1.0).exp();
    }

    /// Eigendecomposition of C for sampling and C^{-1/2}; called lazily (tutorial, B.2), every
    /// `lambda / ((c_1 + c_mu) n 10)` evaluations.
    fn decompose(&mut self) {
        self.evals_at_decomposition = self.evals;
        let (values, vectors) = symmetric_eigen(&self.cov, self.n);
        let largest = values.iter().cloned().fold(0.0, f64::max);
        if !(largest.is_finite() && largest > 0.0) {
            return; // keep the previous decomposition; ConditionCov or TolX will end the run
        }
        // Rounding can leave a tiny or negative eigenvalue: floor it far below any useful
        // condition number, so that the ConditionCov stop fires instead of a NaN.
        let floor = largest * 1e-20;
        self.axis_lengths = values.iter().map(|v| v.max(floor).sqrt()).collect();
        self.basis = vectors;
    }

    fn record_history(&mut self, sorted: &[f64]) {
        let history_length = 10 + (30.0 * self.n as f64 / self.params.lambda as f64).ceil() as usize;
        self.recent_best.push_back(sorted[0]);
        while self.recent_best.len() > history_length {
            self.recent_best.pop_front();
        }
        self.best_history.push_back(sorted[0]);
        self.median_history.push_back(median(sorted));
        if self.best_history.len() > STAGNATION_HISTORY {
            self.best_history.pop_front();
            self.median_history.pop_front();
        }
    }

    /// The first stopping rule that fires, in the order of [`Stop`]'s variants.
    fn check_stop(&self, sorted: &[f64]) -> Option<Stop> {
        let n = self.n;
        let o = &self.options;
        let lambda = self.params.lambda;
        let stds: Vec<f64> = (0..n).map(|i| self.sigma * self.cov[i * n + i].sqrt()).collect();
        let (d_min, d_max) =
            self.axis_lengths.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &d| (lo.min(d), hi.max(d)));

        if o.ftarget.is_some_and(|target| self.best_f <= target) {
            return Some(Stop::FTarget);
        }
        if o.max_evals.is_some_and(|max| self.evals >= max) {
            return Some(Stop::MaxEvals);
        }
        if self.generation >= self.max_generations {
            return Some(Stop::MaxGenerations);
        }
        let history_range = range(self.recent_best.iter().copied());
        let current_range = sorted[lambda - 1] - sorted[0];
        if current_range < o.tol_fun && history_range < o.tol_fun {
            return Some(Stop::TolFun);
        }
        let history_full = self.recent_best.len() >= 10 + (30.0 * n as f64 / lambda as f64).ceil() as usize;
        if history_full && history_range < o.tol_fun_hist {
            return Some(Stop::TolFunHist);
        }
        if stds.iter().all(|s| *s < o.tol_x) && self.path_c.iter().all(|pc| self.sigma * pc.abs() < o.tol_x) {
            return Some(Stop::TolX);
        }
        if stds.iter().any(|s| *s > o.tol_fac_up_x * self.sigma0) {
            return Some(Stop::TolFacUpX);
        }
        if self.sigma / self.sigma0 > o.tol_up_sigma * d_max {
            return Some(Stop::TolUpSigma);
        }
        if d_max > o.tol_condition.sqrt() * d_min {
            return Some(Stop::ConditionCov);
        }
        let axis = self.generation % n;
        let moves_mean = (0..n).any(|i| {
            let m = self.mean[i];
            m + 0.1 * self.sigma * self.axis_lengths[axis] * self.basis[i * n + axis] != m
        });
        if !moves_mean {
            return Some(Stop::NoEffectAxis);
        }
        if (0..n).any(|i| self.mean[i] + 0.2 * stds[i] == self.mean[i]) {
            return Some(Stop::NoEffectCoord);
        }
        if self.stagnates() {
            return Some(Stop::Stagnation);
        }
        None
    }

    /// The tutorial's stagnation rule: over the last 20% of generations (at least
    /// `120 + 30 n / lambda`, at most 20000), neither the best nor the median fitness improved from
    /// the first 30% to the last 30% of that window (compared by their medians).
    fn stagnates(&self) -> bool {
        let minimum = 120 + (30.0 * self.n as f64 / self.params.lambda as f64).ceil() as usize;
        if self.generation < minimum {
            return false;
        }
        let window = ((0.2 * self.generation as f64).ceil() as usize).clamp(minimum, STAGNATION_HISTORY);
        let window = window.min(self.best_history.len());
        let part = ((0.3 * window as f64).ceil() as usize).max(1);
        let stalled = |history: &VecDeque<f64>| {
            let start = history.len() - window;
            let early: Vec<f64> = history.range(start..start + part).copied().collect();
            let late: Vec<f64> = history.range(history.len() - part..).copied().collect();
            median(&late) >= median(&early)
        };
        stalled(&self.best_history) && stalled(&self.median_history)
    }

    /// Why the run is done, or `None` while it goes on. Set by `tell`.
    pub fn stop(&self) -> Option<Stop> {
        self.stop
    }

    /// The best point told so far and its fitness (a point the caller evaluated; with bounds it
    /// lies in the box). Before any finite fitness it is the start point with `f64::INFINITY`.
    pub fn best(&self) -> (&[f64], f64) {
        (&self.best_x, self.best_f)
    }

    /// The distribution mean as a point (in the box when bounded): often better than `best` on
    /// noisy problems.
    pub fn mean(&self) -> Vec<f64> {
        match &self.bounds {
            Some(b) => b.to_box(&self.mean),
            None => self.mean.clone(),
        }
    }

    /// The step size sigma.
    pub fn sigma(&self) -> f64 {
        self.sigma
    }

    /// The covariance matrix C (row-major, `n x n`, unbounded search space); the distribution is
    /// `N(m, sigma^2 C)`.
    pub fn covariance(&self) -> &[f64] {
        &self.cov
    }

    /// Standard deviation of each coordinate, `sigma sqrt(C_ii)` (unbounded search space).
    pub fn stds(&self) -> Vec<f64> {
        (0..self.n).map(|i| self.sigma * self.cov[i * self.n + i].sqrt()).collect()
    }

    /// Ratio of the longest to the shortest principal axis of C (latest decomposition).
    pub fn axis_ratio(&self) -> f64 {
        let max = self.axis_lengths.iter().cloned().fold(0.0, f64::max);
        let min = self.axis_lengths.iter().cloned().fold(f64::INFINITY, f64::min);
        max / min
    }

    /// Generations told so far.
    pub fn generation(&self) -> usize {
        self.generation
    }

    /// Evaluations told so far (lambda per generation).
    pub fn evals(&self) -> usize {
        self.evals
    }

    /// The problem dimension n.
    pub fn dim(&self) -> usize {
        self.n
    }

    /// The population size lambda.
    pub fn lambda(&self) -> usize {
        self.params.lambda
    }

    /// The strategy parameters of this run.
    pub fn parameters(&self) -> &Parameters {
        &self.params
    }

    /// The options this run was made with.
    pub fn options(&self) -> &Options {
        &self.options
    }
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// max - min; infinite or NaN when the values include infinities, so no `< tol` accepts it.
fn range(values: impl Iterator<Item = f64>) -> f64 {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
    hi - lo
}

fn median(values: &[f64]) -> f64 {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let k = sorted.len() / 2;
    if sorted.len() % 2 == 1 {
        sorted[k]
    } else {
        0.5 * (sorted[k - 1] + sorted[k])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parameters_match_the_tutorial() {
        let p = Parameters::new(10, Parameters::default_lambda(10));
        assert_eq!((p.lambda, p.mu), (10, 5));
        let positive: f64 = p.weights.iter().filter(|w| **w > 0.0).sum();
        assert!((positive - 1.0).abs() < 1e-14);
        assert!(p.weights.windows(2).all(|w| w[0] >= w[1]), "weights must decrease with rank");
        // mu_eff of the log weights for mu = 5 (computed by hand: 3.1672...)
        assert!((p.mu_eff - 3.167299).abs() < 1e-5, "{}", p.mu_eff);
        // Default population: the negative weights make the decay of C exactly zero.
        let sum: f64 = p.weights.iter().sum();
        assert!((p.c_1 + p.c_mu * sum).abs() < 1e-14, "{}", p.c_1 + p.c_mu * sum);
        assert!(p.c_1 + p.c_mu <= 1.0 && p.c_sigma < 1.0 && p.c_c < 1.0 && p.d_sigma > 1.0);
        let chi_10 = 10f64.sqrt() * (1.0 - 1.0 / 40.0 + 1.0 / 2100.0);
        assert!((p.chi_n - chi_10).abs() < 1e-15);
    }

    #[test]
    fn default_population_sizes() {
        let lambdas: Vec<usize> = [1, 2, 5, 10, 20, 95].iter().map(|&n| Parameters::default_lambda(n)).collect();
        assert_eq!(lambdas, vec![4, 6, 8, 10, 12, 17]);
    }

    #[test]
    fn median_and_range() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
        assert_eq!(range([1.0, 5.0, 2.0].into_iter()), 4.0);
        // infinite values make a range that no tolerance accepts
        assert_eq!(range([1.0, f64::INFINITY].into_iter()), f64::INFINITY);
        assert!(range([f64::INFINITY, f64::INFINITY].into_iter()).is_nan());
    }
}
