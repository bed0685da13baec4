//! The designer's state, independent of the browser.

use glidewright_design::glider_for_design;
use glidewright_dynamics::{simulate, trim, Controls, Hardware, SimOptions, State, Steady, Trim};
use glidewright_hull::{Library, LibraryError, Measures, ShapeSpace, TriMesh};
use glidewright_surrogate::Surrogate;
use serde::Serialize;

/// Sea water, as in the CFD data set.
const RHO: f64 = 1025.0;

/// The AoA range the model was trained on (deg): the data set's.
pub const AOA_RANGE: (f64, f64) = (-30.0, 30.0);

/// What the page shows: a library of base shapes, the current design and AoA, and the model.
pub struct App {
    space: ShapeSpace,
    library: Library,
    selected: usize,
    params: Vec<f64>,
    mesh: TriMesh,
    aoa_deg: f64,
    surrogate: Option<Surrogate>,
}

/// A mesh ready for the GPU: flat arrays.
pub struct DrawMesh {
    /// xyz per vertex.
    pub positions: Vec<[f32; 3]>,
    /// Unit normal per vertex.
    pub normals: Vec<[f32; 3]>,
    /// Three per triangle.
    pub indices: Vec<u32>,
}

/// The surrogate's view of the current design at the current AoA.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct PredictionView {
    /// AoA (deg).
    pub aoa_deg: f64,
    /// Ensemble means.
    pub cd: f64,
    /// See `cd`.
    pub cl: f64,
    /// See `cd`.
    pub cm: f64,
    /// Mean over members of Cl/Cd.
    pub ld: f64,
    /// Spread of L/D over the members.
    pub ld_std: f64,
    /// Whether the members agree (spread under 10 % of |L/D|, or under 0.1 near zero lift):
    /// where they do not, the model extrapolates and the viewer says so.
    pub confident: bool,
}

/// A glide from rest for the page's plots.
#[derive(Clone, Debug, Serialize)]
pub struct GlideView {
    /// The trim for the current AoA.
    pub trim: Trim,
    /// The steady glide the run ended in.
    pub steady: Steady,
    /// Time (s), horizontal position (m), depth (m), pitch (deg), speed (m/s) per sample.
    pub t: Vec<f64>,
    /// See `t`.
    pub x: Vec<f64>,
    /// See `t`.
    pub depth: Vec<f64>,
    /// See `t`.
    pub pitch_deg: Vec<f64>,
    /// See `t`.
    pub speed: Vec<f64>,
}

impl App {
    /// The designer on the shipped library, showing its first shape at 9 degrees (the paper's
    /// two-wing optimum), with no model until [`App::load_model`].
    pub fn new() -> Result<App, LibraryError> {
        let library = Library::shipped()?;
        let space = ShapeSpace::default();
        let params = library.shapes[0].params.clone();
        let mesh = space.deform_unchecked(&params);
        Ok(App {
            space,
            library,
            selected: 0,
            params,
            mesh,
            aoa_deg: 9.0,
            surrogate: None,
        })
    }

    /// Loads the surrogate from `surrogate.json` and `surrogate.safetensors` as fetched.
    pub fn load_model(&mut self, json: &str, weights: &[u8]) -> Result<(), String> {
        self.surrogate = Some(Surrogate::from_bytes(json, weights).map_err(|e| format!("the model is unusable: {e}"))?);
        Ok(())
    }

    /// Whether a model is loaded.
    pub fn has_model(&self) -> bool {
        self.surrogate.is_some()
    }

    /// Names of the base shapes, in library order.
    pub fn shape_names(&self) -> Vec<String> {
        self.library.shapes.iter().map(|s| s.name.clone()).collect()
    }

    /// Name of the shape on show.
    pub fn selected(&self) -> &str {
        &self.library.shapes[self.selected].name
    }

    /// Shows the base shape called `name`.
    pub fn select(&mut self, name: &str) -> Result<(), String> {
        let i = self
            .library
            .shapes
            .iter()
            .position(|s| s.name == name)
            .ok_or_else(|| format!("no base shape '{name}'"))?;
        self.mesh = self.space.deform(&self.library.shapes[i].params).map_err(|e| e.to_string())?;
        self.selected = i;
        self.params = self.library.shapes[i].params.clone();
        Ok(())
    }

    /// The AoA (deg).
    pub fn aoa(&self) -> f64 {
        self.aoa_deg
    }

    /// Sets the AoA (deg): finite and inside the trained range, else an error and no change.
    pub fn set_aoa(&mut self, aoa_deg: f64) -> Result<(), String> {
        let (lo, hi) = AOA_RANGE;
        if !aoa_deg.is_finite() || !(lo..=hi).contains(&aoa_deg) {
            return Err(format!("the angle of attack must be a number from {lo} to {hi} degrees"));
        }
        self.aoa_deg = aoa_deg;
        Ok(())
    }

    /// The current prediction, or `None` without a model.
    pub fn prediction(&self) -> Option<Result<PredictionView, String>> {
        let s = self.surrogate.as_ref()?;
        Some(
            s.predict(&[(&self.params, self.aoa_deg)])
                .map(|p| {
                    let p = p[0];
                    PredictionView {
                        aoa_deg: self.aoa_deg,
                        cd: p.cd,
                        cl: p.cl,
                        cm: p.cm,
                        ld: p.ld,
                        ld_std: p.ld_std,
                        confident: p.ld_std <= 0.1 * p.ld.abs().max(1.0),
                    }
                })
                .map_err(|e| e.to_string()),
        )
    }

    /// Flies the current design from rest at the current AoA for `duration` s with net
    /// weight `net_weight` kg, trimmed by the dynamics, sampled every second.
    pub fn glide(&self, net_weight: f64, duration: f64) -> Result<GlideView, String> {
        let surrogate = self.surrogate.as_ref().ok_or("no model is loaded")?;
        let fly = glider_for_design(&self.space, surrogate, &self.params, RHO, &Hardware::default()).map_err(|e| e.to_string())?;
        let t = trim(&fly.glider, &fly.table, self.aoa_deg, net_weight).map_err(|e| e.to_string())?;
        let options = SimOptions { duration, sample_interval: 1.0, ..SimOptions::default() };
        let hold = Controls { shifter: t.shifter, ballast: t.ballast };
        let run = simulate(&fly.glider, &fly.table, State::at_rest(0.0, 0.0, t.shifter, t.ballast), &options, |_| Some(hold));
        let column = |f: fn(&glidewright_dynamics::Sample) -> f64| run.samples.iter().map(f).collect();
        Ok(GlideView {
            trim: t,
            steady: run.steady,
            t: column(|s| s.t),
            x: column(|s| s.x),
            depth: column(|s| s.depth),
            pitch_deg: column(|s| s.pitch_deg),
            speed: column(|s| s.speed),
        })
    }

    /// The hull on show.
    pub fn mesh(&self) -> &TriMesh {
        &self.mesh
    }

    /// Its measures.
    pub fn measures(&self) -> Measures {
        self.mesh.measures()
    }

    /// The hull as GPU arrays, in the viewer's frame (y up: hull z becomes view y).
    pub fn draw_mesh(&self) -> DrawMesh {
        let to_view = |p: [f32; 3]| [p[0], p[2], -p[1]];
        DrawMesh {
            positions: self.mesh.positions.iter().map(|&p| to_view(p)).collect(),
            normals: self.mesh.vertex_normals().into_iter().map(to_view).collect(),
            indices: self.mesh.triangles.iter().flatten().copied().collect(),
        }
    }

    /// Radius of a sphere around the hull (for camera framing).
    pub fn radius(&self) -> f32 {
        self.mesh
            .positions
            .iter()
            .map(|p| (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt())
            .fold(0.0, f32::max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn selecting_shapes_changes_the_mesh_and_unknown_names_are_errors() {
        let mut app = App::new().unwrap();
        assert_eq!(app.shape_names().len(), 20);
        let before = app.measures();
        app.select("manta_ray").unwrap();
        assert_eq!(app.selected(), "manta_ray");
        assert!(app.measures().span > before.span);
        assert!(app.select("unicorn").unwrap_err().contains("unicorn"));
        let d = app.draw_mesh();
        assert_eq!(d.indices.len(), 3 * app.mesh().triangles.len());
        // View frame: the hull's up (z) is the viewer's y.
        let (lo, hi) = app.mesh().bounds().unwrap();
        let ymax = d.positions.iter().map(|p| p[1]).fold(f32::MIN, f32::max);
        assert_eq!(ymax, hi[2]);
        assert!(lo[2] < hi[2]);
    }

    #[test]
    fn aoa_outside_the_trained_range_or_nan_is_refused_and_changes_nothing() {
        let mut app = App::new().unwrap();
        app.set_aoa(4.0).unwrap();
        for bad in [f64::NAN, 31.0, -45.0, f64::INFINITY] {
            assert!(app.set_aoa(bad).is_err());
            assert_eq!(app.aoa(), 4.0);
        }
        // No model: no prediction, and a glide says why.
        assert!(app.prediction().is_none());
        assert!(app.glide(0.05, 10.0).unwrap_err().contains("no model"));
        assert!(app.load_model("{}", b"").unwrap_err().contains("unusable"));
    }

    #[test]
    fn the_shipped_model_predicts_and_flies_the_design() {
        let models = concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/");
        let json = std::fs::read_to_string(format!("{models}surrogate.json")).unwrap();
        let weights = std::fs::read(format!("{models}surrogate.safetensors")).unwrap();
        let mut app = App::new().unwrap();
        app.select("seaglider").unwrap();
        app.load_model(&json, &weights).unwrap();
        let at9 = app.prediction().unwrap().unwrap();
        app.set_aoa(0.0).unwrap();
        let at0 = app.prediction().unwrap().unwrap();
        assert!(at9.cd.is_finite() && at9.cl.is_finite() && at9.ld_std >= 0.0);
        assert_ne!(at0.cl, at9.cl);
        app.set_aoa(10.0).unwrap();
        let g = app.glide(0.05, 60.0).unwrap();
        assert_eq!(g.t.len(), 61);
        assert!(g.depth.last().unwrap() > &0.5, "{:?}", g.steady);
    }
}
