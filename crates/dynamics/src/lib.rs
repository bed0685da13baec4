//! Glide dynamics of Glidewright: the glider as an articulated body in the vertical plane.
//!
//! Owns the rigid-body model of a hull with a moving internal mass (the mass shifter, a
//! prismatic joint along the body axis) and a variable ballast (the buoyancy engine), after
//! Graver and Leonard's underwater-glider model ([`Glider`]); the hydrodynamic loads behind
//! the [`Hydrodynamics`] trait (Graver's analytic Slocum coefficients, or a table of Cd, Cl,
//! Cm sampled from the surrogate or CFD); a fixed-step RK4 integrator ([`simulate`], or one
//! [`step`] at a time for a real-time simulator); the steady-glide trim that turns a target
//! AoA into shifter and ballast setpoints ([`trim`]); dive cycles with the pump's energy per
//! distance ([`dive`]).
//!
//! **Invariant:** pure computation, no IO, no threads, no native-only dependencies (serde and
//! thiserror only): it compiles to wasm32 and animates the glide in the browser. It does not
//! know the hull or the surrogate: callers hand it mass properties and a coefficient table.
//!
//! Written here rather than taken from a crate: no crate models a buoyancy-driven glider, and
//! the planar equations are short. The formulation, in body axes (x forward, z up):
//! the generalised momenta `P = dT/dv` and `Pi = dT/dw` of hull, ballast, shifter and added
//! fluid mass obey Kirchhoff's equations `dP/dt = -w x P + F`, `dPi/dt = -(v x P) + tau`,
//! with the shifter's position and speed prescribed (it is driven by a stepper). Integrating
//! momenta rather than velocities needs no shifter acceleration and handles pumped ballast
//! (taken in at rest) physically. The Munk moment of unequal added masses falls out of
//! `v x P`. Steady glides of this model reproduce Graver's published Slocum trim (tests).
//!
//! ```
//! use glidewright_dynamics::{trim, Glider, Graver};
//! let (glider, hydro) = (Glider::slocum(), Graver::slocum());
//! let t = trim(&glider, &hydro, 2.03, 0.0474).unwrap();
//! assert!((t.glide_angle_deg + 25.0).abs() < 0.2);
//! assert!((t.speed - 0.30).abs() < 0.01);
//! ```

mod dive;
mod model;
mod motion;
mod trim;

pub use dive::{dive, DivePlan, DiveReport};
pub use model::{
    CoefficientTable, Glider, Graver, Hardware, HydroLoads, Hydrodynamics, TableError, G, SEAWATER_DENSITY,
};
pub use motion::{simulate, step, Controls, Sample, SimOptions, Simulation, State, Steady};
pub use trim::{glide_from_rest, trim, ForceBalance, Trim, TrimError};
