//! OpenFOAM ground truth: turns a closed hull mesh into drag, lift and pitching-moment
//! coefficients at a set of angles of attack, and the lab's studies built on it.
//!
//! Owns the case writer ([`case`]: blockMesh + snappyHexMesh + simpleFoam k-omega SST with
//! forceCoeffs, half domain with a symmetry plane), running the OpenFOAM tools ([`run`]: one
//! hull at several angles is a typed [`HullRun`]) and reading their output ([`coeffs`]:
//! averaged coefficients with their spread, residuals, divergence detection), solved cases kept
//! for ParaView with an `Allrun` ([`keep`]), the resumable
//! many-case runner ([`runner`]: manifest, workers, Slurm-task merge), the throughput benchmark
//! of pipeline versions side by side ([`mod@bench`]; [`case::Pipeline`] is the version a row records),
//! the data set's two files
//! and their one codec ([`table`]: `cfd.csv` rows, `failures.csv`), the data-set campaign's
//! shape order ([`campaign`]), the data set's coverage report and reruns of its rows
//! ([`dataset`]), and the validation studies: the sphere ([`sphere`], with the axisymmetric
//! wedge of [`wedge`]), the mesh study ([`mesh_study`]), the flat plate of the wall-resolved
//! models ([`plate`]) and the transition study's runs in three physics ([`transition`]). Each
//! study returns typed records and renders its own table; the binary only parses and prints.
//!
//! **Invariant:** native only; it shells out to the OpenFOAM on the PATH (Debian's v1912 from
//! `scripts/setup`, with `WM_PROJECT_DIR=/usr/share/openfoam` unless a loaded OpenFOAM
//! environment set its own; an older or OpenFOAM.org build is refused after blockMesh) and
//! never to anything else; each result records the version its logs name. It depends on the hull
//! crate for meshes and STL, serde for results. Every number it returns comes from an OpenFOAM
//! run whose settings travel with it.

pub mod bench;
pub mod campaign;
pub mod case;
pub mod coeffs;
pub mod compare;
pub mod dataset;
pub mod keep;
pub mod mesh_study;
pub mod plate;
pub mod progress;
pub mod run;
pub mod runner;
pub mod sphere;
pub mod table;
pub mod transition;
pub mod wedge;

pub use progress::{HullOptions, Progress, Stage};
pub use run::{run_hull, AngleOutcome, HullRun};

use serde::{Deserialize, Serialize};

/// Runs `job` on every item on `workers` threads (each runs one single-core OpenFOAM case at a
/// time), taking the last items first so a list sorted by cost starts its longest cases early.
/// The results come back in the items' order.
pub fn run_parallel<T: Send, R: Send>(items: Vec<T>, workers: usize, job: impl Fn(T) -> R + Sync) -> Vec<R> {
    let n = items.len();
    let queue = std::sync::Mutex::new(items.into_iter().enumerate().collect::<Vec<_>>());
    let results = std::sync::Mutex::new(Vec::with_capacity(n));
    std::thread::scope(|scope| {
        for _ in 0..workers.max(1) {
            scope.spawn(|| loop {
                let Some((i, item)) = queue.lock().unwrap().pop() else { break };
                let r = job(item);
                results.lock().unwrap().push((i, r));
            });
        }
    });
    let mut results = results.into_inner().unwrap();
    results.sort_by_key(|(i, _)| *i);
    results.into_iter().map(|(_, r)| r).collect()
}

/// The fluid and the speed. Defaults: seawater at 0.25 m/s.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Flow {
    /// Density (kg/m^3).
    pub rho: f64,
    /// Kinematic viscosity (m^2/s).
    pub nu: f64,
    /// Freestream speed (m/s).
    pub speed: f64,
}

impl Default for Flow {
    fn default() -> Self {
        Flow { rho: 1025.0, nu: 1.05e-6, speed: 0.25 }
    }
}

impl Flow {
    /// Reynolds number on `length`.
    pub fn reynolds(&self, length: f64) -> f64 {
        self.speed * length / self.nu
    }
}

/// Reference quantities of the coefficients (owned by the hull crate: the browser needs them too).
pub use glidewright_hull::References;

/// Mesh resolution: background cell size and refinement levels.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MeshLevel {
    /// Name in results (`coarse`, `medium`, ...).
    pub name: &'static str,
    /// Background cells per body length.
    pub cells_per_length: f64,
    /// snappyHexMesh surface refinement (min, max).
    pub surface_min: u32,
    /// See `surface_min`.
    pub surface_max: u32,
    /// Prism layers on the hull down to y+ ~ 1 (snappyHexMesh `addLayers`; see
    /// [`case::WallLayers`]): for the wall-resolved models, which need no wall functions.
    pub wall_layers: bool,
}

impl MeshLevel {
    /// A few thousand cells: for tests only.
    pub const COARSE: MeshLevel =
        MeshLevel { name: "coarse", cells_per_length: 2.5, surface_min: 3, surface_max: 4, wall_layers: false };
    /// The data-set candidate (near-wall cells about 7 mm on a 1.1 m hull).
    pub const MEDIUM: MeshLevel =
        MeshLevel { name: "medium", cells_per_length: 2.5, surface_min: 5, surface_max: 6, wall_layers: false };

    /// Near-wall cells about 3.4 mm on a 1.1 m hull.
    pub const FINE: MeshLevel =
        MeshLevel { name: "fine", cells_per_length: 2.5, surface_min: 6, surface_max: 7, wall_layers: false };
    /// `fine` with sharp features (wing edges and tips, where the surface turns by more than
    /// 30 degrees within a cell) at `xfine` resolution.
    pub const FINE_EDGE: MeshLevel =
        MeshLevel { name: "fine-edge", cells_per_length: 2.5, surface_min: 6, surface_max: 8, wall_layers: false };
    /// Near-wall cells about 1.7 mm on a 1.1 m hull: the mesh study's reference.
    pub const XFINE: MeshLevel =
        MeshLevel { name: "xfine", cells_per_length: 2.5, surface_min: 7, surface_max: 8, wall_layers: false };
    /// `fine` with prism layers on the hull, the first cell at y+ ~ 1: for kOmegaSSTLM and the
    /// laminar runs of the transition study.
    pub const WALL: MeshLevel = MeshLevel { name: "wall", wall_layers: true, ..MeshLevel::FINE };
    /// `xfine` with the wall level's layers: the wall level's mesh study
    /// (`cfd mesh-study --levels wall,wall-fine --turbulence kOmegaSSTLM`).
    pub const WALL_FINE: MeshLevel = MeshLevel { name: "wall-fine", wall_layers: true, ..MeshLevel::XFINE };
    /// `coarse` with the wall level's layers, its surface one level finer so the layer stack
    /// (about as thick as a surface cell) fits inside a slender body: for tests only.
    pub const COARSE_WALL: MeshLevel =
        MeshLevel { name: "coarse-wall", surface_min: 4, wall_layers: true, ..MeshLevel::COARSE };
    /// Every level, coarsest first.
    pub const ALL: [MeshLevel; 8] = [
        MeshLevel::COARSE,
        MeshLevel::COARSE_WALL,
        MeshLevel::MEDIUM,
        MeshLevel::FINE,
        MeshLevel::FINE_EDGE,
        MeshLevel::XFINE,
        MeshLevel::WALL,
        MeshLevel::WALL_FINE,
    ];

    /// The level called `name`.
    pub fn by_name(name: &str) -> Option<MeshLevel> {
        MeshLevel::ALL.into_iter().find(|l| l.name == name)
    }

    /// Background cell size (m) for a body of length `l`.
    pub fn background_cell(&self, l: f64) -> f64 {
        l / self.cells_per_length
    }

    /// Distance-based refinement bands around the hull: (distance m, level), finest first.
    /// Level `j` reaches `h / 2^(j-1)` from the surface (two cells of that level), so even a
    /// body much smaller than a background cell `h` gets refined (snappyHexMesh skips surface
    /// refinement silently when the body falls inside a few coarse cells).
    pub fn distance_levels(&self, l: f64) -> Vec<(f64, u32)> {
        let h = self.background_cell(l);
        (1..=self.surface_min).rev().map(|j| (h / 2f64.powi(j as i32 - 1), j)).collect()
    }
}

/// Coefficients of one (hull, angle) run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AngleResult {
    /// Angle of attack (deg).
    pub aoa_deg: f64,
    /// Drag coefficient (mean of the averaging window).
    pub cd: f64,
    /// Lift coefficient.
    pub cl: f64,
    /// Pitching-moment coefficient about the moment centre (positive nose-up).
    pub cm: f64,
    /// Spread (standard deviation) of cd over the window: the iteration uncertainty.
    pub cd_std: f64,
    /// Spread of cl.
    pub cl_std: f64,
    /// Spread of cm.
    pub cm_std: f64,
    /// Iterations run.
    pub iterations: usize,
    /// True when the coefficients settled (spread under 2% of |cd| and residuals finite).
    pub converged: bool,
    /// True when the first try diverged or did not settle and these numbers are the robust retry's.
    #[serde(default)]
    pub retried: bool,
    /// Started from the previous angle's settled fields on the same mesh, not the uniform
    /// freestream (false in records from before warm starts).
    #[serde(default)]
    pub warm_start: bool,
    /// Final initial residuals per field.
    pub residuals: std::collections::BTreeMap<String, f64>,
    /// y+ of the first cell on the hull, from the fields written when the solver stopped.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub y_plus: Option<YPlus>,
    /// Where the transition model's boundary layer turns turbulent (kOmegaSSTLM only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub transition: Option<TransitionLine>,
}

/// Where the boundary layer turns turbulent on the hull ([`coeffs::transition_line`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TransitionLine {
    /// Along the upper meridian, as a fraction of the length from the nose; `None`: laminar
    /// to the tail.
    pub upper: Option<f64>,
    /// Along the lower meridian.
    pub lower: Option<f64>,
    /// Fraction of the hull's faces under a turbulent layer (intermittency over 0.5).
    pub turbulent_faces: f64,
}

/// y+ of the wall-adjacent cells over the hull (OpenFOAM's `yPlus` function object).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct YPlus {
    /// Smallest over the hull's faces.
    pub min: f64,
    /// Largest.
    pub max: f64,
    /// Mean over the faces.
    pub mean: f64,
    /// Fraction of the hull's faces at y+ <= 1 (wall-resolved levels, which write y+ per face).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub under_one: Option<f64>,
}

#[cfg(test)]
mod tests {
    #[test]
    fn run_parallel_runs_every_item_once_and_keeps_their_order() {
        let calls = std::sync::atomic::AtomicUsize::new(0);
        for workers in [0, 1, 3, 20] {
            calls.store(0, std::sync::atomic::Ordering::SeqCst);
            let out = super::run_parallel((0..10).collect(), workers, |i: usize| {
                calls.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                i * i
            });
            assert_eq!(out, (0..10).map(|i| i * i).collect::<Vec<_>>(), "{workers} workers");
            assert_eq!(calls.load(std::sync::atomic::Ordering::SeqCst), 10);
        }
    }
}
