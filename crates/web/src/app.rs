//! The designer's state, independent of the browser.

use glidewright_design::{
    decode_link, encode_link, glider_for_design, tube_violation, DesignLink, DesignRecord, DesignSpace, LinkedDesign,
    Predicted, Tube,
};
use glidewright_dynamics::{glide_from_rest, Hardware, SimOptions, Steady, Trim, SEAWATER_DENSITY};
use glidewright_hull::space::MAX_OFFSET;
use glidewright_hull::{
    formats, validity, ConvexHull, Library, LibraryError, Measures, References, ShapeSpace, TriMesh,
};
use glidewright_surrogate::Surrogate;
use serde::Serialize;

/// The AoA range the model was trained on (deg): the data set's.
pub const AOA_RANGE: (f64, f64) = glidewright_surrogate::AOA_RANGE_DEG;

/// What the page shows: a library of base shapes, the current design and AoA, and the model.
pub struct App {
    design_space: DesignSpace,
    library: Library,
    design: Design,
    mesh: TriMesh,
    aoa_deg: f64,
    surrogate: Option<Surrogate>,
    /// Earlier designs, newest last, for undo.
    history: Vec<(Design, f64)>,
    /// A preview (the optimiser's progress, or a handle drag) is on show: the design before
    /// it is already in the history, and the previews themselves are not.
    previewing: bool,
    /// Why the design on show is not a valid hull (a drag can fold it): shown, not hidden.
    invalid: Option<String>,
    /// The cage's edges (handle index pairs), for drawing.
    cage_edges: Vec<[u32; 2]>,
    /// A dropped STL is on show instead of the design (its name, and the line that said what
    /// was read): it has no design vector, so there is no prediction until a design is picked
    /// again.
    stl_on_show: Option<(String, String)>,
}

/// The current design: its vector, its weights over the base shapes when it is a hull point
/// (then share links carry the 20 weights instead of the 95 parameters), and where it came
/// from (undo brings that back with it).
#[derive(Clone, Debug, PartialEq)]
struct Design {
    params: Vec<f64>,
    weights: Option<Vec<f64>>,
    origin: Origin,
}

/// Where the design on show came from: what the page labels it with, and whether the morph
/// slider applies to it (a morph starts from a base shape).
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Origin {
    /// A base shape of the library.
    Base {
        /// Its name.
        name: String,
    },
    /// A morph between two base shapes.
    Morph {
        /// The base shape it starts from.
        from: String,
        /// The one it blends toward.
        to: String,
        /// How far (0..1).
        t: f64,
    },
    /// Cage handles dragged from what was on show.
    Dragged,
    /// The optimiser's design (its result, or its best so far while it runs).
    Optimised {
        /// The angle it was optimised for (deg).
        aoa_deg: f64,
    },
    /// A share link.
    Link,
    /// A design vector from elsewhere, with the page's words for it (a design file, an
    /// optimum of the efficiency curve).
    Given {
        /// What to call it.
        label: String,
    },
}

/// What is on show, as the page labels it: one answer every control reads after every action.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct OnShow {
    /// Where the design came from.
    pub origin: Origin,
    /// The base shape the picker shows and the morph slider starts from, when the design is a
    /// base shape or a morph from one (else none: the picker shows no shape).
    pub base: Option<String>,
    /// Plain words for the status line.
    pub label: String,
    /// The STL on show instead of the design, if one is.
    pub stl: Option<String>,
    /// Whether Undo has a design to go back to.
    pub can_undo: bool,
    /// Whether the paper's hardware tube (0.8 m x 0.11 m, [`Tube::default`]) fits inside the
    /// hull on show, as the optimiser requires of its designs.
    pub holds_tube: bool,
}

/// What the prediction panel shows, computed once: the page reads it on every drag frame.
#[derive(Clone, Debug, Serialize)]
pub struct PredictionSnapshot {
    /// The surrogate's prediction; none without a model or with an STL on show.
    pub prediction: Option<PredictionView>,
    /// Why the model could not predict (a design it refuses), when it could not.
    pub prediction_error: Option<String>,
    /// Why the hull is not a valid one, if it is not.
    pub invalid: Option<String>,
    /// The coefficients' reference area (m^2: volume^(2/3)), as the CFD rows took it.
    pub reference_area: f64,
    /// The STL on show instead of a design, if one is.
    pub stl: Option<String>,
}

/// Everything the page shows of the design on show, computed once per change: what the page's
/// `designChanged` reads instead of a call per field (several of which ran the ensemble again).
#[derive(Clone, Debug, Serialize)]
pub struct DesignSnapshot {
    /// What is on show.
    pub show: OnShow,
    /// The angle of attack (deg).
    pub aoa_deg: f64,
    /// The prediction panel.
    pub predicted: PredictionSnapshot,
    /// The hull's measures.
    pub measures: Measures,
    /// The share link's fragment for this design and angle.
    pub share_fragment: String,
}

/// The hardware tube where it sits in the hull on show (centred on its bounding box, along its
/// length), in the viewer's frame, for drawing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TubeView {
    /// The ends of its axis.
    pub from: [f32; 3],
    /// See `from`.
    pub to: [f32; 3],
    /// Its radius (m).
    pub radius: f32,
    /// Whether the hull cuts into it (with the shell's clearance).
    pub cut: bool,
}

/// The base shape the designer opens on: a glider that glides at the default angle (the
/// torpedo the library starts with has almost no lift).
pub const FIRST_SHAPE: &str = "seaglider";

/// How many designs undo remembers.
const HISTORY: usize = 50;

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
    /// Whether the model covers the question (a valid hull at a trained angle,
    /// `glidewright_design::covers`, the rule `glidewright eval` answers by): where not, the
    /// numbers are an extrapolation and the page says so.
    pub in_range: bool,
    /// The coefficients there, and whether the members agree (where they do not, the model
    /// extrapolates and the viewer says so).
    #[serde(flatten)]
    pub predicted: Predicted,
}

/// How the loaded model's "the ensemble disagrees" flag was calibrated, in the figures the
/// page states (see `glidewright_surrogate::FlagCalibration`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct FlagView {
    /// The spread's scale: flagged where scale x L/D spread > a tenth of |L/D| (of 1 near zero).
    pub spread_scale: f64,
    /// Cross-validation rows it was chosen on (shapes each fold's model never saw).
    pub chosen_on_rows: usize,
    /// Lockbox rows (shapes the shipped model never saw) it was scored on.
    pub lockbox_rows: usize,
    /// Of the lockbox rows flagged, the share whose L/D is off by more than a tenth.
    pub lockbox_precision: f64,
    /// Of the lockbox rows that far off, the share flagged.
    pub lockbox_recall: f64,
    /// The share of the lockbox rows flagged.
    pub lockbox_flagged: f64,
    /// Base-shape rows (trained on).
    pub base_rows: usize,
    /// The share of them flagged.
    pub base_flagged: f64,
    /// The share of them off by more than a tenth all the same.
    pub base_far_off: f64,
}

/// A base shape's outline for the gallery (see [`App::silhouettes`]).
#[derive(Clone, Debug, Serialize)]
pub struct Silhouette {
    /// The shape's name.
    pub name: String,
    /// Half the span at each station, over the length.
    pub half_span: Vec<f32>,
    /// Highest point at each station, over the length.
    pub top: Vec<f32>,
    /// Lowest point at each station, over the length.
    pub bottom: Vec<f32>,
}

/// A glide from rest for the page's plots.
#[derive(Clone, Debug, Serialize)]
pub struct GlideView {
    /// The trim for the current AoA.
    pub trim: Trim,
    /// The trim as the glider's parameters (the paper's hardware's stroke mapped onto the
    /// glider's 0-160 mm scale), what the serial panel sends.
    pub glider: glidewright_sim::TrimSetpoints,
    /// The trim's force balance, as the classroom view draws it.
    pub forces: glidewright_dynamics::ForceBalance,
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
    /// The designer on the shipped library, showing [`FIRST_SHAPE`] at 9 degrees (the angle
    /// of the paper's two-wing optimum), with no model until [`App::load_model`].
    pub fn new() -> Result<App, LibraryError> {
        let library = Library::shipped()?;
        let design_space = DesignSpace::new(ShapeSpace::default(), &library);
        let first = library.shapes.iter().position(|s| s.name == FIRST_SHAPE).unwrap_or(0);
        let design = Design {
            params: library.shapes[first].params.clone(),
            weights: Some(one_hot(first, library.shapes.len())),
            origin: Origin::Base { name: library.shapes[first].name.clone() },
        };
        let mesh = design_space.shape_space().deform_unchecked(&design.params);
        let cage_edges = edges(&design_space.shape_space().cage.triangles);
        Ok(App {
            design_space,
            library,
            design,
            mesh,
            aoa_deg: 9.0,
            surrogate: None,
            history: Vec::new(),
            previewing: false,
            invalid: None,
            cage_edges,
            stl_on_show: None,
        })
    }

    fn space(&self) -> &ShapeSpace {
        self.design_space.shape_space()
    }

    /// Shows `design` if it makes a valid hull (else an error and no change), remembering the
    /// one before for undo.
    fn show(&mut self, design: Design) -> Result<(), String> {
        let mesh = self.space().deform(&design.params).map_err(|e| e.to_string())?;
        let before = std::mem::replace(&mut self.design, design);
        // The same hull under another name (a morph at 0 of the shape on show) is no step back.
        let moved = (&before.params, &before.weights) != (&self.design.params, &self.design.weights);
        if moved && !std::mem::take(&mut self.previewing) {
            self.remember(before);
        }
        self.mesh = mesh;
        self.invalid = None;
        self.stl_on_show = None;
        Ok(())
    }

    fn remember(&mut self, design: Design) {
        self.history.push((design, self.aoa_deg));
        if self.history.len() > HISTORY {
            self.history.remove(0);
        }
    }

    /// Starts a preview: the design on show goes into the history once.
    fn begin_preview(&mut self) {
        if !self.previewing {
            self.remember(self.design.clone());
            self.previewing = true;
        }
    }

    /// Shows `params` as a preview (the optimiser's best so far): undo skips previews and
    /// returns to the design before the first of them.
    pub fn preview_params(&mut self, params: Vec<f64>) -> Result<(), String> {
        let mesh = self.space().deform(&params).map_err(|e| e.to_string())?;
        self.begin_preview();
        self.design = Design { params, weights: None, origin: Origin::Optimised { aoa_deg: self.aoa_deg } };
        self.mesh = mesh;
        self.invalid = None;
        Ok(())
    }

    /// Cage handle positions for the design on show, in the viewer's frame.
    pub fn cage_handles(&self) -> Vec<[f32; 3]> {
        self.space().cage.handles(&self.design.params).into_iter().map(to_view).collect()
    }

    /// Outlines of the base shapes for the gallery, in library order: per shape, `stations`
    /// points along the length (0..1) with the half-span and the top and bottom of the hull
    /// there, all divided by the shape's length.
    pub fn silhouettes(&self, stations: usize) -> Vec<Silhouette> {
        self.library
            .shapes
            .iter()
            .map(|shape| {
                let mesh = self.space().deform_unchecked(&shape.params);
                let (lo, hi) = mesh.bounds().unwrap_or(([0.0; 3], [1.0; 3]));
                let length = (hi[0] - lo[0]).max(1e-6);
                let n = stations.max(2);
                let mut half_span = vec![0.0f32; n];
                let mut top = vec![f32::MIN; n];
                let mut bottom = vec![f32::MAX; n];
                for p in &mesh.positions {
                    let k = (((p[0] - lo[0]) / length) * (n - 1) as f32).round() as usize;
                    let k = k.min(n - 1);
                    half_span[k] = half_span[k].max(p[1].abs() / length);
                    top[k] = top[k].max(p[2] / length);
                    bottom[k] = bottom[k].min(p[2] / length);
                }
                // Stations no vertex fell into take their neighbours' values.
                for k in 0..n {
                    if top[k] == f32::MIN {
                        let j = if k > 0 { k - 1 } else { k + 1 };
                        (top[k], bottom[k], half_span[k]) = (top[j].max(0.0), bottom[j].min(0.0), half_span[j]);
                    }
                }
                Silhouette { name: shape.name.clone(), half_span, top, bottom }
            })
            .collect()
    }

    /// The handle mirroring `handle` across the symmetry plane (itself on the plane).
    pub fn cage_mirror(&self, handle: usize) -> usize {
        self.space().cage.mirror.get(handle).copied().unwrap_or(handle)
    }

    /// The cage's edges as pairs of handle indices.
    pub fn cage_edges(&self) -> &[[u32; 2]] {
        &self.cage_edges
    }

    /// Moves cage handle `handle` to `to` (viewer frame) and its mirror image with it: the
    /// design vector holds one half of the cage, so the handle's own entries (or its mirror's,
    /// y negated) take the new offsets; a handle on the symmetry plane keeps y = 0. The hull
    /// follows even where it folds: then [`App::invalid`] says why, and the page marks it.
    /// A drag (any number of moves until [`App::end_drag`]) is one step of undo.
    pub fn drag_handle(&mut self, handle: usize, to: [f32; 3]) -> Result<(), String> {
        let cage = &self.space().cage;
        if handle >= cage.rest.len() {
            return Err(format!("the cage has no handle {handle}"));
        }
        if to.iter().any(|c| !c.is_finite()) {
            return Err("a handle cannot move to a non-finite position".into());
        }
        let target = from_view(to);
        let now = cage.handles(&self.design.params)[handle];
        let mirror = cage.mirror[handle];
        let mut params = self.design.params.clone();
        for (i, slot) in cage.slots.iter().enumerate() {
            let owner = slot.handle;
            let delta = target[slot.axis] - now[slot.axis];
            // Axes the pointer did not move keep their entries bit for bit.
            if (owner != handle && owner != mirror) || delta == 0.0 {
                continue;
            }
            // The mirror's offset is the handle's with y negated.
            let sign = if owner != handle && slot.axis == 1 { -1.0 } else { 1.0 };
            params[i] = (params[i] + sign * delta as f64).clamp(-MAX_OFFSET, MAX_OFFSET);
        }
        self.begin_preview();
        let space = self.design_space.shape_space();
        let mesh = space.deform_unchecked(&params);
        self.invalid = fold_reason(&mesh);
        self.design = Design { params, weights: None, origin: Origin::Dragged };
        self.mesh = mesh;
        Ok(())
    }

    /// Ends a handle drag (the dragged design stays, one undo step back to before it).
    pub fn end_drag(&mut self) {
        self.previewing = false;
    }

    /// Why the design on show is not a valid hull, if it is not.
    pub fn invalid(&self) -> Option<&str> {
        self.invalid.as_deref()
    }

    /// Keeps the previewed design as the current one: an optimisation run ended (done, failed,
    /// crashed or cancelled), and the designs it previewed are one undo step.
    pub fn end_preview(&mut self) {
        self.previewing = false;
    }

    /// Shows the design vector `params`, called `label` (a design file's name, an optimum).
    pub fn set_params(&mut self, params: Vec<f64>, label: &str) -> Result<(), String> {
        self.show(Design { params, weights: None, origin: Origin::Given { label: label.to_string() } })
    }

    /// Shows the optimiser's result: the hull point with barycentric `weights` over the base
    /// shapes, optimised at the AoA on show.
    pub fn set_optimised(&mut self, weights: Vec<f64>) -> Result<(), String> {
        self.set_weights(weights, Origin::Optimised { aoa_deg: self.aoa_deg })
    }

    /// Shows the hull point with barycentric `weights` over the base shapes, from `origin`.
    fn set_weights(&mut self, weights: Vec<f64>, origin: Origin) -> Result<(), String> {
        if !ConvexHull::are_weights(&weights, self.library.shapes.len()) {
            return Err(format!("a design needs {} non-negative weights", self.library.shapes.len()));
        }
        let params = self.design_space.params(&weights);
        self.show(Design { params, weights: Some(weights), origin })
    }

    /// The morph `t` (0..1) between base shapes `a` and `b`.
    pub fn morph(&mut self, a: &str, b: &str, t: f64) -> Result<(), String> {
        let index = |name: &str| {
            self.library.shapes.iter().position(|s| s.name == name).ok_or_else(|| format!("no base shape '{name}'"))
        };
        let (ia, ib) = (index(a)?, index(b)?);
        if !(0.0..=1.0).contains(&t) {
            return Err("the morph runs from 0 to 1".into());
        }
        let mut w = vec![0.0; self.library.shapes.len()];
        w[ia] += 1.0 - t;
        w[ib] += t;
        self.set_weights(w, Origin::Morph { from: a.to_string(), to: b.to_string(), t })
    }

    /// Back to the design (and AoA) before the last change; false when there is none.
    pub fn undo(&mut self) -> bool {
        self.previewing = false;
        let Some((design, aoa)) = self.history.pop() else { return false };
        self.stl_on_show = None;
        self.mesh = self.space().deform_unchecked(&design.params);
        self.invalid = fold_reason(&self.mesh);
        self.design = design;
        self.aoa_deg = aoa;
        true
    }

    /// The design vector on show.
    pub fn params(&self) -> &[f64] {
        &self.design.params
    }

    /// The share-link fragment (without `#`) of the design and AoA on show.
    pub fn share_fragment(&self) -> String {
        let design = match &self.design.weights {
            Some(w) => LinkedDesign::Weights(w.clone()),
            None => LinkedDesign::Params(self.design.params.clone()),
        };
        encode_link(&DesignLink { design, aoa_deg: self.aoa_deg })
    }

    /// Opens a share link's fragment; a bad one is an error (with the reason for the user)
    /// and changes nothing.
    pub fn open_link(&mut self, fragment: &str) -> Result<(), String> {
        let link = decode_link(fragment, self.library.shapes.len()).map_err(|e| e.to_string())?;
        let (lo, hi) = AOA_RANGE;
        if !(lo..=hi).contains(&link.aoa_deg) {
            return Err(format!("this design link's angle of attack {} is outside {lo} to {hi} degrees", link.aoa_deg));
        }
        match link.design {
            // A link to a base shape opens as that shape (the picker shows it, morphs start there).
            LinkedDesign::Weights(w) => {
                let origin =
                    match w.iter().position(|&x| x == 1.0).filter(|_| w.iter().filter(|&&x| x != 0.0).count() == 1) {
                        Some(i) => Origin::Base { name: self.library.shapes[i].name.clone() },
                        None => Origin::Link,
                    };
                self.set_weights(w, origin)?
            }
            LinkedDesign::Params(params) => self.show(Design { params, weights: None, origin: Origin::Link })?,
        }
        self.aoa_deg = link.aoa_deg;
        Ok(())
    }

    /// The hull as a binary STL in millimetres (what slicers expect).
    pub fn stl(&self) -> Vec<u8> {
        formats::write_stl_binary(&self.mesh, formats::Units::Millimetres)
    }

    /// The design file of the design on show, with its AoA and prediction.
    pub fn design_file(&self) -> String {
        let mut d = DesignRecord::new(self.design.params.clone());
        d.aoa_deg = Some(self.aoa_deg);
        if let Some(Ok(p)) = self.prediction() {
            d.predicted = Some(p.predicted);
        }
        d.to_json()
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

    /// How the loaded model's flag was calibrated (`None` without a model, or for a model
    /// trained before the calibration, whose flag is the unscaled spread).
    pub fn flag(&self) -> Option<FlagView> {
        let f = self.surrogate.as_ref()?.meta.flag.as_ref()?;
        let (l, b) = (&f.lockbox, &f.base_shapes);
        Some(FlagView {
            spread_scale: f.spread_scale,
            chosen_on_rows: f.cross_validation.rows,
            lockbox_rows: l.rows,
            lockbox_precision: l.precision(),
            lockbox_recall: l.recall(),
            lockbox_flagged: l.flagged_share(),
            base_rows: b.rows,
            base_flagged: b.flagged_share(),
            base_far_off: b.far_off as f64 / b.rows.max(1) as f64,
        })
    }

    /// Names of the base shapes, in library order.
    pub fn shape_names(&self) -> Vec<String> {
        self.library.shapes.iter().map(|s| s.name.clone()).collect()
    }

    /// What is on show: where the design came from, the base shape it starts from, the words
    /// for it, the STL instead of it, and whether Undo can go back.
    pub fn on_show(&self) -> OnShow {
        let spaced = |name: &str| name.replace('_', " ");
        let origin = self.design.origin.clone();
        let base = match &origin {
            Origin::Base { name } | Origin::Morph { from: name, .. } => Some(name.clone()),
            _ => None,
        };
        let label = match (&self.stl_on_show, &origin) {
            (Some((_, line)), _) => line.clone(),
            (None, Origin::Base { name }) => spaced(name),
            (None, Origin::Morph { from, t, .. }) if *t == 0.0 => spaced(from),
            (None, Origin::Morph { to, t, .. }) if *t == 1.0 => spaced(to),
            (None, Origin::Morph { from, to, t }) => {
                format!("{} {:.0} % of the way to {}", spaced(from), 100.0 * t, spaced(to))
            }
            (None, Origin::Dragged) => "your design (handles dragged)".into(),
            (None, Origin::Optimised { aoa_deg }) => format!("optimised at {aoa_deg}°"),
            (None, Origin::Link) => "a shared design".into(),
            (None, Origin::Given { label }) => label.clone(),
        };
        OnShow {
            origin,
            base,
            label,
            stl: self.stl_on_show.as_ref().map(|(name, _)| name.clone()),
            can_undo: !self.history.is_empty(),
            holds_tube: self.tube().is_some_and(|t| !t.cut),
        }
    }

    /// The hardware tube in the hull on show, or `None` for an empty mesh.
    pub fn tube(&self) -> Option<TubeView> {
        let tube = Tube::default();
        let (lo, hi) = self.mesh.bounds()?;
        let c: [f32; 3] = std::array::from_fn(|k| 0.5 * (lo[k] + hi[k]));
        let half = 0.5 * tube.length as f32;
        Some(TubeView {
            from: to_view([c[0] - half, c[1], c[2]]),
            to: to_view([c[0] + half, c[1], c[2]]),
            radius: 0.5 * tube.diameter as f32,
            cut: tube_violation(self.mesh.positions.as_flattened(), &tube) > 0.0,
        })
    }

    /// Shows the base shape called `name`.
    pub fn select(&mut self, name: &str) -> Result<(), String> {
        let i =
            self.library.shapes.iter().position(|s| s.name == name).ok_or_else(|| format!("no base shape '{name}'"))?;
        self.show(Design {
            params: self.library.shapes[i].params.clone(),
            weights: Some(one_hot(i, self.library.shapes.len())),
            origin: Origin::Base { name: name.to_string() },
        })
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
        if self.stl_on_show.is_some() {
            return None;
        }
        let s = self.surrogate.as_ref()?;
        Some(
            s.predict(&[(&self.design.params, self.aoa_deg)])
                .map(|p| view(self.aoa_deg, self.invalid.is_none(), &p[0]))
                .map_err(|e| e.to_string()),
        )
    }

    /// The prediction panel in one value ([`PredictionSnapshot`]): the ensemble runs once.
    pub fn prediction_snapshot(&self) -> PredictionSnapshot {
        let (prediction, prediction_error) = match self.prediction() {
            None => (None, None),
            Some(Ok(p)) => (Some(p), None),
            Some(Err(e)) => (None, Some(e)),
        };
        PredictionSnapshot {
            prediction,
            prediction_error,
            invalid: self.invalid().map(str::to_string),
            reference_area: self.references().area,
            stl: self.stl_on_show().map(str::to_string),
        }
    }

    /// The design on show in one value ([`DesignSnapshot`]).
    pub fn snapshot(&self) -> DesignSnapshot {
        DesignSnapshot {
            show: self.on_show(),
            aoa_deg: self.aoa_deg,
            predicted: self.prediction_snapshot(),
            measures: self.measures(),
            share_fragment: self.share_fragment(),
        }
    }

    /// The efficiency curve of the design on show: its prediction at each of `aoas` (deg).
    pub fn curve(&self, aoas: &[f64]) -> Result<Vec<PredictionView>, String> {
        self.predict_designs(&aoas.iter().map(|&a| (self.design.params.clone(), a)).collect::<Vec<_>>())
    }

    /// Predictions for other designs (the optima of a sweep, say) as (design vector, AoA).
    pub fn predict_designs(&self, designs: &[(Vec<f64>, f64)]) -> Result<Vec<PredictionView>, String> {
        let s = self.surrogate.as_ref().ok_or("no model is loaded")?;
        let batch: Vec<(&[f64], f64)> = designs.iter().map(|(p, a)| (p.as_slice(), *a)).collect();
        let predictions = s.predict(&batch).map_err(|e| e.to_string())?;
        // A curve asks about one design at many angles: check each run of one hull once.
        let mut valid = Vec::with_capacity(designs.len());
        for (i, (params, _)) in designs.iter().enumerate() {
            let same = i > 0 && designs[i - 1].0 == *params;
            valid.push(if same { valid[i - 1] } else { self.space().deform(params).is_ok() });
        }
        Ok(predictions.iter().zip(designs).zip(valid).map(|((p, (_, a)), valid)| view(*a, valid, p)).collect())
    }

    /// Opens a design file called `name` (as written by the CLI or [`App::design_file`]): its
    /// vector, and its AoA when it has one in range. A bad file is an error with the reason,
    /// and no change.
    pub fn open_design_file(&mut self, name: &str, text: &str) -> Result<(), String> {
        let file = DesignRecord::from_json(text).map_err(|e| format!("this design file cannot be opened: {e}"))?;
        let aoa = file.aoa_deg;
        let (lo, hi) = AOA_RANGE;
        if let Some(a) = aoa {
            if !(lo..=hi).contains(&a) {
                return Err(format!("this design file's angle of attack {a} is outside {lo} to {hi} degrees"));
            }
        }
        self.set_params(file.params, &format!("{name}: design opened"))
            .map_err(|e| format!("this design file's hull cannot be shown: {e}"))?;
        if let Some(a) = aoa {
            self.aoa_deg = a;
        }
        Ok(())
    }

    /// Shows a dropped STL, in the unit [`formats::detect_units`] finds (the header's; else
    /// millimetres, as this page exports; else metres where millimetres make it smaller than
    /// any hull). Bytes that are not an STL are an error and change nothing; an
    /// STL that is not a valid hull is shown with the reason in [`App::invalid`]. Returns a
    /// line for the user saying what was read.
    pub fn view_stl(&mut self, name: &str, bytes: &[u8]) -> Result<String, String> {
        let bad = |e: formats::StlError| format!("{name} is not a readable STL: {e}");
        let units = formats::detect_units(bytes).map_err(bad)?;
        let mesh = formats::parse_stl(bytes, units).map_err(bad)?;
        let size =
            mesh.bounds().map(|(lo, hi)| (0..3).map(|k| hi[k] - lo[k]).fold(0.0f32, f32::max) as f64).unwrap_or(0.0);
        if !(formats::MIN_EXTENT..=formats::MAX_EXTENT).contains(&size) {
            return Err(format!(
                "{name} is {size:.3} m across; a hull is between {} and {} m",
                formats::MIN_EXTENT,
                formats::MAX_EXTENT
            ));
        }
        // Centre it as the designer's hulls are, so the camera frames it.
        let (lo, hi) = mesh.bounds().expect("non-empty");
        let c: [f32; 3] = std::array::from_fn(|k| 0.5 * (lo[k] + hi[k]));
        let mesh = mesh.map_positions(|p| [p[0] - c[0], p[1] - c[1], p[2] - c[2]]);
        self.invalid = validity::check(&mesh).err().map(|e| format!("{name} is not a valid hull: {e}"));
        let line = format!(
            "{name}: {} triangles, {size:.3} m long (read as {}){}",
            mesh.triangles.len(),
            if units == formats::Units::Millimetres { "millimetres" } else { "metres" },
            if self.invalid.is_some() { "" } else { ", a closed valid hull" }
        );
        self.mesh = mesh;
        self.stl_on_show = Some((name.to_string(), line.clone()));
        Ok(line)
    }

    /// The name of the dropped STL on show, if one is.
    pub fn stl_on_show(&self) -> Option<&str> {
        self.stl_on_show.as_ref().map(|(name, _)| name.as_str())
    }

    /// Flies the current design from rest at the current AoA for `duration` s with net
    /// weight `net_weight` kg, trimmed by the dynamics, sampled every second.
    pub fn glide(&self, net_weight: f64, duration: f64) -> Result<GlideView, String> {
        let surrogate = self.surrogate.as_ref().ok_or("no model is loaded")?;
        if let Some((name, _)) = &self.stl_on_show {
            return Err(format!("{name} is an STL, not a design: it has no design vector to predict from"));
        }
        let fly =
            glider_for_design(self.space(), surrogate, &self.design.params, SEAWATER_DENSITY, &Hardware::default())
                .map_err(|e| e.to_string())?;
        let options = SimOptions { duration, sample_interval: 1.0, ..SimOptions::default() };
        let (t, run) = glide_from_rest(&fly.glider, &fly.table, self.aoa_deg, net_weight, 0.0, &options)
            .map_err(|e| e.to_string())?;
        let column = |f: fn(&glidewright_dynamics::Sample) -> f64| run.samples.iter().map(f).collect();
        let stroke = Hardware::default().stroke;
        Ok(GlideView {
            glider: glidewright_sim::trim_setpoints(&t, (-0.5 * stroke, 0.5 * stroke)),
            forces: t.forces(),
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

    /// What the coefficients on show are relative to: the references every CFD row of the
    /// data set used (`References::for_hull`: volume^(2/3), the length, the bounding-box centre).
    pub fn references(&self) -> References {
        References::for_hull(&self.mesh)
    }

    /// The hull as GPU arrays, in the viewer's frame (y up: hull z becomes view y).
    pub fn draw_mesh(&self) -> DrawMesh {
        DrawMesh {
            positions: self.mesh.positions.iter().map(|&p| to_view(p)).collect(),
            normals: self.mesh.vertex_normals().into_iter().map(to_view).collect(),
            indices: self.mesh.triangles.iter().flatten().copied().collect(),
        }
    }

    /// Radius of a sphere around the hull (for camera framing).
    pub fn radius(&self) -> f32 {
        self.mesh.positions.iter().map(|p| (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt()).fold(0.0, f32::max)
    }
}

/// What an optimisation in a Web Worker needs, built once per worker: the design space (the
/// base meshes precomputed) and the model.
pub struct Engine {
    /// The convex hull of the shipped base shapes.
    pub design: DesignSpace,
    /// The surrogate.
    pub surrogate: Surrogate,
}

impl Engine {
    /// From the shipped library and the model files' contents.
    pub fn new(json: &str, weights: &[u8]) -> Result<Engine, String> {
        let library = Library::shipped().map_err(|e| e.to_string())?;
        Ok(Engine {
            design: DesignSpace::new(ShapeSpace::default(), &library),
            surrogate: Surrogate::from_bytes(json, weights).map_err(|e| format!("the model is unusable: {e}"))?,
        })
    }
}

fn view(aoa_deg: f64, valid: bool, p: &glidewright_surrogate::Prediction) -> PredictionView {
    PredictionView { aoa_deg, in_range: glidewright_design::covers(valid, aoa_deg), predicted: Predicted::from(p) }
}

/// Why a moved rest mesh (a drag, an undo) is not a valid hull, for the page; the topology
/// cannot have changed, so only its geometry is checked.
fn fold_reason(mesh: &TriMesh) -> Option<String> {
    validity::check_moved(mesh).err().map(|e| format!("this hull is not valid: {e}"))
}

/// Hull frame (x aft, y starboard, z up) to the viewer's (y up).
pub(crate) fn to_view(p: [f32; 3]) -> [f32; 3] {
    [p[0], p[2], -p[1]]
}

/// The inverse of [`to_view`].
fn from_view(v: [f32; 3]) -> [f32; 3] {
    [v[0], -v[2], v[1]]
}

/// The unique edges of a triangulation.
fn edges(triangles: &[[u32; 3]]) -> Vec<[u32; 2]> {
    let mut e: Vec<[u32; 2]> = triangles
        .iter()
        .flat_map(|t| [[t[0], t[1]], [t[1], t[2]], [t[2], t[0]]])
        .map(|[a, b]| [a.min(b), a.max(b)])
        .collect();
    e.sort_unstable();
    e.dedup();
    e
}

fn one_hot(i: usize, n: usize) -> Vec<f64> {
    (0..n).map(|k| if k == i { 1.0 } else { 0.0 }).collect()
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
        assert_eq!(app.on_show().base.as_deref(), Some("manta_ray"));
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
        let (at9, at0) = (at9.predicted, at0.predicted);
        assert!(at9.cd.is_finite() && at9.cl.is_finite() && at9.ld_std >= 0.0);
        assert_ne!(at0.cl, at9.cl);
        app.set_aoa(10.0).unwrap();
        let g = app.glide(0.05, 60.0).unwrap();
        assert_eq!(g.t.len(), 61);
        assert!(g.depth.last().unwrap() > &0.5, "{:?}", g.steady);
        // The trim as the glider's parameters: a sinking trim is the descent leg's setpoints,
        // the shifter on the glider's 0-160 mm scale (the model's centre at 80 mm).
        assert_eq!(g.glider.leg, glidewright_sim::Leg::Descent);
        assert!((g.glider.shifter_mm as f64 - (80.0 + 1000.0 * g.trim.shifter)).abs() < 0.06, "{:?}", g.glider);
        assert_eq!(g.glider.setpoints.len(), 4);
        assert!(g.glider.sendable, "{:?}", g.glider.setpoints);
        assert!(app.prediction().unwrap().unwrap().in_range);
        // The classroom's forces are the trim's, in the ratio of the prediction at its angle.
        let p = app.prediction().unwrap().unwrap();
        assert!(g.forces.sinks && g.forces.descends && !g.forces.tail_first, "{:?}", g.forces);
        let ld = p.predicted.ld;
        assert!((g.forces.lift_over_drag - ld.abs()).abs() < 1e-6 * ld.abs(), "{:?} vs {ld}", g.forces);
        // One snapshot says what the single calls say.
        let snap = app.snapshot();
        assert_eq!(snap.predicted.prediction.as_ref().map(|p| p.predicted.ld), Some(ld));
        assert_eq!(snap.share_fragment, app.share_fragment());
        assert_eq!(snap.show, app.on_show());
        assert_eq!(snap.measures, app.measures());
        assert_eq!((snap.aoa_deg, snap.predicted.invalid.is_none(), snap.predicted.stl.is_none()), (10.0, true, true));
        // A folded hull (the drag that folds the first design, as in the drag test): the
        // numbers still show, marked as outside what the model covers.
        let mut folded = App::new().unwrap();
        folded.select("myring_torpedo").unwrap();
        folded.load_model(&json, &weights).unwrap();
        let top = glidewright_hull::cage::ring_handle(3, 0);
        let mut to = folded.cage_handles()[top];
        to[1] -= 0.6;
        folded.drag_handle(top, to).unwrap();
        folded.end_drag();
        assert!(folded.invalid().is_some());
        assert!(!folded.prediction().unwrap().unwrap().in_range);
        assert!(folded.curve(&[0.0, 5.0]).unwrap().iter().all(|p| !p.in_range));
    }

    #[test]
    fn share_links_reproduce_the_design_and_bad_ones_change_nothing() {
        let mut a = App::new().unwrap();
        a.morph("manta_ray", "seaglider", 0.3).unwrap();
        a.set_aoa(4.5).unwrap();
        let link = a.share_fragment();
        let mut b = App::new().unwrap();
        b.open_link(&format!("#{link}")).unwrap();
        assert_eq!(b.params(), a.params());
        assert_eq!(b.aoa(), 4.5);
        // A raw design vector (not a hull point) travels too.
        let mut p = a.params().to_vec();
        p[3] += 0.001;
        a.set_params(p.clone(), "a nudged design").unwrap();
        b.open_link(&a.share_fragment()).unwrap();
        assert_eq!(b.params(), &p[..]);
        let before = b.params().to_vec();
        for bad in ["#g1AAAA", "#hello", &link[..link.len() - 3]] {
            assert!(b.open_link(bad).is_err(), "{bad}");
            assert_eq!(b.params(), &before[..]);
        }
    }

    #[test]
    fn what_is_on_show_follows_every_action_and_undo_brings_it_back() {
        let mut app = App::new().unwrap();
        let first = app.on_show();
        assert_eq!(
            (first.base.as_deref(), first.label.as_str(), first.can_undo),
            (Some(FIRST_SHAPE), "seaglider", false)
        );
        app.select("manta_ray").unwrap();
        app.select("myring_torpedo").unwrap();
        assert!(app.undo());
        let back = app.on_show();
        assert_eq!((back.base.as_deref(), back.label.as_str()), (Some("manta_ray"), "manta ray"));
        app.morph("manta_ray", "seaglider", 0.25).unwrap();
        let morph = app.on_show();
        assert_eq!(morph.label, "manta ray 25 % of the way to seaglider");
        assert_eq!(morph.origin, Origin::Morph { from: "manta_ray".into(), to: "seaglider".into(), t: 0.25 });
        app.set_aoa(6.0).unwrap();
        app.set_optimised(one_hot(3, 20)).unwrap();
        let optimised = app.on_show();
        assert_eq!((optimised.base, optimised.label.as_str()), (None, "optimised at 6°"));
        let link = app.share_fragment();
        // A link to a hull point opens as a shared design; to a base shape, as that shape.
        let mut other = App::new().unwrap();
        app.morph("manta_ray", "seaglider", 0.5).unwrap();
        other.open_link(&app.share_fragment()).unwrap();
        assert_eq!((other.on_show().base, other.on_show().label.as_str()), (None, "a shared design"));
        other.open_link(&link).unwrap();
        assert_eq!(other.on_show().base.as_deref(), Some(app.shape_names()[3].as_str()));
        let top = glidewright_hull::cage::ring_handle(3, 0);
        let mut to = app.cage_handles()[top];
        to[2] += 0.01;
        app.drag_handle(top, to).unwrap();
        app.end_drag();
        assert_eq!(app.on_show().label, "your design (handles dragged)");
        let stl = app.stl();
        app.view_stl("hull.stl", &stl).unwrap();
        assert!(app.on_show().label.starts_with("hull.stl: ") && app.on_show().stl.as_deref() == Some("hull.stl"));
        assert!(app.undo());
        let morph_again = app.on_show();
        assert_eq!((morph_again.stl, morph_again.base.as_deref()), (None, Some("manta_ray")), "undo leaves the STL");
    }

    #[test]
    fn the_tube_sits_along_the_hull_and_thin_hulls_cut_it() {
        let mut app = App::new().unwrap();
        app.select("sea_turtle").unwrap();
        let t = app.tube().unwrap();
        assert!((t.to[0] - t.from[0] - 0.8).abs() < 1e-6 && t.from[1] == t.to[1] && (t.radius - 0.055).abs() < 1e-6);
        assert!(!t.cut && app.on_show().holds_tube, "the sea turtle holds the tube (verify's baselines)");
        app.select("flying_wing").unwrap();
        assert!(app.tube().unwrap().cut && !app.on_show().holds_tube, "a thin wing cannot hold a 0.11 m tube");
    }

    #[test]
    fn undo_walks_back_through_designs_and_angles() {
        let mut app = App::new().unwrap();
        let first = app.params().to_vec();
        app.select("dolphin").unwrap();
        app.set_aoa(3.0).unwrap();
        app.morph("dolphin", "shark", 0.5).unwrap();
        assert!(app.undo());
        assert_eq!(app.aoa(), 3.0);
        assert!(app.undo());
        assert_eq!(app.params(), &first[..]);
        assert!(!app.undo());
        // An optimisation's previews are one step of undo, however many there were.
        let before = app.params().to_vec();
        for k in 1..5 {
            let mut p = before.clone();
            p[0] += 0.001 * k as f64;
            app.preview_params(p).unwrap();
        }
        app.set_optimised(vec![1.0; 20]).unwrap();
        assert!(app.undo());
        assert_eq!(app.params(), &before[..]);
        assert!(app.set_optimised(vec![1.0; 3]).is_err());
        assert!(app.stl().len() == 84 + 50 * app.mesh().triangles.len());
        assert!(app.design_file().contains("\"aoa_deg\""));
    }

    #[test]
    fn dragging_a_handle_moves_it_and_its_mirror_and_is_one_undo_step() {
        use glidewright_hull::cage::ring_handle;
        let mut app = App::new().unwrap();
        app.select("seaglider").unwrap();
        let before = app.params().to_vec();
        let span = app.measures().span;
        let h = ring_handle(3, 2); // middle ring, 90 degrees from the top: starboard
        let m = app.space().cage.mirror[h];
        assert_ne!(h, m);
        let start = app.cage_handles();
        // Pull it 5 cm outward (hull +y is view -z) in two moves of one drag.
        for d in [0.02, 0.05] {
            let mut to = start[h];
            to[2] -= d;
            app.drag_handle(h, to).unwrap();
        }
        app.end_drag();
        let now = app.cage_handles();
        assert!((now[h][2] - (start[h][2] - 0.05)).abs() < 1e-6);
        assert!((now[m][2] - (start[m][2] + 0.05)).abs() < 1e-6, "the mirror moves the other way in y");
        let changed: Vec<usize> = (0..before.len()).filter(|&i| app.params()[i] != before[i]).collect();
        assert_eq!(changed.len(), 1, "only the handle's y entry: {changed:?}");
        assert!(app.measures().span > span + 0.01);
        assert!(app.invalid().is_none());
        assert_eq!(app.cage_edges().len(), 3 * app.space().cage.triangles.len() / 2);
        // Dragging the mirror instead moves the same entry.
        let mut to = now[m];
        to[2] += 0.01;
        app.drag_handle(m, to).unwrap();
        app.end_drag();
        assert!((app.cage_handles()[h][2] - (now[h][2] - 0.01)).abs() < 1e-6);
        assert!(app.undo());
        assert!(app.undo());
        assert_eq!(app.params(), &before[..]);
        // A fold is shown and said, not refused; bad input is refused.
        let top = ring_handle(3, 0);
        let mut to = app.cage_handles()[top];
        to[1] -= 0.6;
        app.drag_handle(top, to).unwrap();
        assert!(app.invalid().unwrap().contains("intersects itself"), "{:?}", app.invalid());
        assert!(app.drag_handle(999, to).is_err());
        assert!(app.drag_handle(top, [f32::NAN, 0.0, 0.0]).is_err());
        app.end_drag();
        assert!(app.undo());
        assert!(app.invalid().is_none());
    }

    #[test]
    fn design_files_and_stls_open_or_say_why_not() {
        let mut a = App::new().unwrap();
        a.morph("manta_ray", "dolphin", 0.4).unwrap();
        a.set_aoa(6.5).unwrap();
        let file = a.design_file();
        let stl = a.stl();
        let mut b = App::new().unwrap();
        b.open_design_file("a.json", &file).unwrap();
        assert_eq!(b.params(), a.params());
        assert_eq!(b.aoa(), 6.5);
        for bad in ["", "{\"version\": 1}", &file.replace("\"version\": 1", "\"version\": 7")] {
            let e = b.open_design_file("bad.json", bad).unwrap_err();
            assert!(e.contains("cannot be opened"), "{e}");
            assert_eq!(b.params(), a.params());
        }
        // The page's own STL (mm) comes back as a valid hull of the same size.
        let line = b.view_stl("hull.stl", &stl).unwrap();
        assert!(line.contains("millimetres") && line.contains("valid hull"), "{line}");
        assert!((b.measures().length - a.measures().length).abs() < 1e-4);
        assert!(b.invalid().is_none() && b.prediction().is_none() && b.stl_on_show() == Some("hull.stl"));
        // Garbage is refused and changes nothing; a torn-open hull is shown with the reason.
        let e = b.view_stl("junk.stl", b"solid x\nfacet normal 0 0\n").unwrap_err();
        assert!(e.contains("junk.stl is not a readable STL"), "{e}");
        assert_eq!(b.stl_on_show(), Some("hull.stl"));
        let mut open = stl.clone();
        let n = u32::from_le_bytes(open[80..84].try_into().unwrap()) - 1;
        open[80..84].copy_from_slice(&n.to_le_bytes());
        open.truncate(84 + 50 * n as usize);
        b.view_stl("open.stl", &open).unwrap();
        assert!(b.invalid().unwrap().contains("not closed"), "{:?}", b.invalid());
        // The gallery's outlines: the manta is wider than the torpedo.
        let outlines = b.silhouettes(24);
        let widest = |name: &str| {
            outlines.iter().find(|o| o.name == name).unwrap().half_span.iter().copied().fold(0.0, f32::max)
        };
        assert_eq!(outlines.len(), 20);
        assert!(
            widest("manta_ray") > 3.0 * widest("myring_torpedo"),
            "{} {}",
            widest("manta_ray"),
            widest("myring_torpedo")
        );
        // Picking a design leaves the STL.
        b.select("dolphin").unwrap();
        assert!(b.stl_on_show().is_none() && b.invalid().is_none());
    }
}
