//! CMA-ES for Glidewright: the optimiser that searches the convex hull of the base shapes, in the
//! lab and in the browser alike.
//!
//! Owns the covariance matrix adaptation evolution strategy ([`Cmaes`], with an ask/tell interface
//! so that a page can draw every generation), its stopping rules ([`Stop`]), box bounds (a smooth
//! transformation into the box, [`Options::bounds`]) and restarts with growing populations
//! ([`minimize_ipop`], [`minimize_bipop`]) that return a [`Report`]. The algorithm and every default
//! parameter follow Hansen, "The CMA Evolution Strategy: A Tutorial" (2016, arXiv:1604.00772),
//! including the negative ("active") recombination weights; the stopping rules and the bound
//! handling follow pycma. Minimisation throughout.
//!
//! **Invariant:** no IO, no threads, no clocks, no operating-system randomness: every run is seeded
//! explicitly ([`Options::seed`], `ChaCha8Rng::seed_from_u64`), so equal seeds give equal runs on
//! every target, and the crate compiles for wasm32. It may depend on rand, rand_chacha and
//! rand_distr (and serde behind the `serde` feature) only: no hull, no surrogate, no native-only
//! crate. What is optimised is the caller's business; the objective is a plain `FnMut(&[f64]) -> f64`
//! or, with ask/tell, whatever the caller computes.
//!
//! Why by hand: the crates.io `cmaes` crate calls `std::time::Instant::now()`, which panics on
//! wasm32, and it has no bound handling; nalgebra would be a heavy dependency for one small
//! symmetric eigenproblem, so the eigendecomposition of the covariance matrix is a small cyclic
//! Jacobi solver here.
//!
//! Invalid fitness values (NaN, ±infinity) rank as the worst of their generation, so an objective
//! may answer NaN for a design it cannot evaluate (an invalid hull, say) without breaking the run.
//!
//! ```
//! use glidewright_optim::{Cmaes, Options};
//! let sphere = |x: &[f64]| x.iter().map(|v| v * v).sum::<f64>();
//! let mut es = Cmaes::new(&[1.0; 5], 0.5, Options { seed: 7, ftarget: Some(1e-10), ..Options::default() })?;
//! while es.stop().is_none() {
//!     let population = es.ask();
//!     let fitness: Vec<f64> = population.iter().map(|x| sphere(x)).collect();
//!     es.tell(&population, &fitness)?;
//! }
//! let (x, f) = es.best();
//! assert!(f <= 1e-10 && x.len() == 5);
//! # Ok::<(), glidewright_optim::Error>(())
//! ```

mod bounds;
mod cmaes;
mod eigen;
pub mod functions;
mod restart;

pub use cmaes::{Cmaes, Options, Parameters, Stop};
pub use restart::{ipop_population, minimize_bipop, minimize_ipop, Report, Run};

use std::fmt;

/// What the optimiser refuses: invalid settings for a new run, or a `tell` that does not fit the run.
#[derive(Clone, Debug, PartialEq)]
pub enum Error {
    /// The start point has no coordinates.
    EmptyStart,
    /// A coordinate of the start point is NaN or infinite.
    NonFiniteStart {
        /// Index of the coordinate.
        index: usize,
    },
    /// The initial step size must be finite and positive.
    InvalidSigma(f64),
    /// The population size must be at least 2.
    PopulationTooSmall(usize),
    /// A bound vector does not have one entry per coordinate.
    BoundsLength {
        /// The dimension of the problem.
        expected: usize,
        /// The length of the lower bound vector.
        lower: usize,
        /// The length of the upper bound vector.
        upper: usize,
    },
    /// A lower bound is not below its upper bound (or one of them is NaN).
    InvalidBounds {
        /// Index of the coordinate.
        index: usize,
        /// Its lower bound.
        lower: f64,
        /// Its upper bound.
        upper: f64,
    },
    /// `tell` got a population of another size than the run's.
    PopulationSize {
        /// The run's population size (lambda).
        expected: usize,
        /// The number of points told.
        got: usize,
    },
    /// `tell` got a different number of fitness values than points.
    FitnessLength {
        /// The number of points told.
        expected: usize,
        /// The number of fitness values told.
        got: usize,
    },
    /// A told point has another dimension than the problem.
    PointDimension {
        /// Index of the point in the population.
        index: usize,
        /// The dimension of the problem.
        expected: usize,
        /// The dimension of the point.
        got: usize,
    },
    /// A told point has a NaN or infinite coordinate.
    NonFinitePoint {
        /// Index of the point in the population.
        index: usize,
    },
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::EmptyStart => write!(f, "the start point has no coordinates"),
            Error::NonFiniteStart { index } => write!(f, "coordinate {index} of the start point is not finite"),
            Error::InvalidSigma(sigma) => write!(f, "the initial step size must be finite and positive, was {sigma}"),
            Error::PopulationTooSmall(lambda) => write!(f, "the population size must be at least 2, was {lambda}"),
            Error::BoundsLength { expected, lower, upper } => write!(
                f,
                "bounds must have one entry per coordinate ({expected}); lower has {lower}, upper has {upper}"
            ),
            Error::InvalidBounds { index, lower, upper } => {
                write!(f, "coordinate {index}: lower bound {lower} is not below upper bound {upper}")
            }
            Error::PopulationSize { expected, got } => {
                write!(f, "tell expects the whole population of {expected} points, got {got}")
            }
            Error::FitnessLength { expected, got } => {
                write!(f, "tell expects one fitness value per point ({expected}), got {got}")
            }
            Error::PointDimension { index, expected, got } => {
                write!(f, "point {index} has {got} coordinates, the problem has {expected}")
            }
            Error::NonFinitePoint { index } => write!(f, "point {index} has a coordinate that is not finite"),
        }
    }
}

impl std::error::Error for Error {}
