//! The wasm32 binding: a [`Designer`] object for JavaScript that owns the WebGL2 scene.

use std::sync::Arc;

use three_d::*;
use wasm_bindgen::prelude::*;
use web_sys::{HtmlCanvasElement, WebGl2RenderingContext};

use crate::app::{App, Engine};
use glidewright_design::{Objective, OptimizeOptions, Optimizer};

fn js_err(e: impl std::fmt::Display) -> JsValue {
    JsValue::from_str(&e.to_string())
}

/// Installs the panic hook so a Rust panic reaches the console with its message.
#[wasm_bindgen(start)]
pub fn start() {
    console_error_panic_hook::set_once();
}

/// The designer: scene, camera and the state it draws.
#[wasm_bindgen]
pub struct Designer {
    app: App,
    context: Context,
    camera: Camera,
    model: Gm<Mesh, PhysicalMaterial>,
    lights: (AmbientLight, DirectionalLight, DirectionalLight),
    width: u32,
    height: u32,
}

fn build_model(context: &Context, app: &App) -> Gm<Mesh, PhysicalMaterial> {
    let d = app.draw_mesh();
    let cpu = CpuMesh {
        positions: Positions::F32(d.positions.iter().map(|p| vec3(p[0], p[1], p[2])).collect()),
        normals: Some(d.normals.iter().map(|n| vec3(n[0], n[1], n[2])).collect()),
        indices: Indices::U32(d.indices),
        ..Default::default()
    };
    let material = PhysicalMaterial::new_opaque(
        context,
        &CpuMaterial {
            albedo: Srgba::new(240, 170, 40, 255),
            roughness: 0.45,
            metallic: 0.05,
            ..Default::default()
        },
    );
    Gm::new(Mesh::new(context, &cpu), material)
}

/// Points the camera at the hull from the front-left, far enough to see all of it.
fn frame(camera: &mut Camera, app: &App) {
    let r = app.radius().max(0.1);
    let direction = vec3(-0.55, 0.45, 1.0).normalize();
    camera.set_view(direction * 3.0 * r, vec3(0.0, 0.0, 0.0), vec3(0.0, 1.0, 0.0));
}

#[wasm_bindgen]
impl Designer {
    /// A designer drawing into `canvas` (WebGL2).
    #[wasm_bindgen(constructor)]
    pub fn new(canvas: HtmlCanvasElement) -> Result<Designer, JsValue> {
        let gl: WebGl2RenderingContext = canvas
            .get_context("webgl2")?
            .ok_or_else(|| js_err("this browser has no WebGL2"))?
            .dyn_into()?;
        let context = Context::from_gl_context(Arc::new(context::Context::from_webgl2_context(gl)))
            .map_err(js_err)?;
        let app = App::new().map_err(js_err)?;
        let (width, height) = (canvas.width().max(1), canvas.height().max(1));
        let mut camera = Camera::new_perspective(
            Viewport::new_at_origo(width, height),
            vec3(1.0, 1.0, 1.0),
            vec3(0.0, 0.0, 0.0),
            vec3(0.0, 1.0, 0.0),
            degrees(40.0),
            0.01,
            100.0,
        );
        frame(&mut camera, &app);
        let model = build_model(&context, &app);
        let lights = (
            AmbientLight::new(&context, 0.35, Srgba::WHITE),
            DirectionalLight::new(&context, 2.2, Srgba::WHITE, vec3(-0.5, -1.0, -0.6)),
            DirectionalLight::new(&context, 0.8, Srgba::new(190, 210, 255, 255), vec3(0.6, 0.3, 0.8)),
        );
        Ok(Designer {
            app,
            context,
            camera,
            model,
            lights,
            width,
            height,
        })
    }

    /// Names of the base shapes.
    pub fn shape_names(&self) -> Vec<String> {
        self.app.shape_names()
    }

    /// The shape on show.
    pub fn selected(&self) -> String {
        self.app.selected().to_string()
    }

    /// Shows a base shape.
    pub fn select_shape(&mut self, name: &str) -> Result<(), JsValue> {
        self.app.select(name).map_err(js_err)?;
        self.model = build_model(&self.context, &self.app);
        frame(&mut self.camera, &self.app);
        Ok(())
    }

    /// Loads the surrogate (the text of surrogate.json and the bytes of surrogate.safetensors).
    pub fn load_model(&mut self, json: &str, weights: &[u8]) -> Result<(), JsValue> {
        self.app.load_model(json, weights).map_err(js_err)
    }

    /// Whether a model is loaded.
    pub fn has_model(&self) -> bool {
        self.app.has_model()
    }

    /// The angle of attack (deg).
    pub fn aoa(&self) -> f64 {
        self.app.aoa()
    }

    /// Sets the angle of attack (deg); out-of-range or NaN is an error and changes nothing.
    pub fn set_aoa(&mut self, aoa_deg: f64) -> Result<(), JsValue> {
        self.app.set_aoa(aoa_deg).map_err(js_err)
    }

    /// The prediction for the current design and AoA as JSON (`null` without a model).
    pub fn prediction_json(&self) -> Result<String, JsValue> {
        match self.app.prediction() {
            None => Ok("null".into()),
            Some(p) => serde_json::to_string(&p.map_err(js_err)?).map_err(js_err),
        }
    }

    /// A glide from rest at the current AoA, as JSON (trim, steady glide, time series).
    pub fn glide_json(&self, net_weight: f64, duration: f64) -> Result<String, JsValue> {
        serde_json::to_string(&self.app.glide(net_weight, duration).map_err(js_err)?).map_err(js_err)
    }

    fn redraw_hull(&mut self) {
        self.model = build_model(&self.context, &self.app);
    }

    /// Shows a design vector (the optimiser's best so far, say).
    pub fn set_params(&mut self, params: Vec<f64>) -> Result<(), JsValue> {
        self.app.set_params(params).map_err(js_err)?;
        self.redraw_hull();
        Ok(())
    }

    /// Shows the optimiser's best so far; undo skips previews.
    pub fn preview_params(&mut self, params: Vec<f64>) -> Result<(), JsValue> {
        self.app.preview_params(params).map_err(js_err)?;
        self.redraw_hull();
        Ok(())
    }

    /// Keeps the previewed design (an optimisation was cancelled).
    pub fn end_preview(&mut self) {
        self.app.end_preview();
    }

    /// Shows the hull point with these weights over the base shapes.
    pub fn set_weights(&mut self, weights: Vec<f64>) -> Result<(), JsValue> {
        self.app.set_weights(weights).map_err(js_err)?;
        self.redraw_hull();
        Ok(())
    }

    /// Shows the morph `t` between base shapes `a` and `b`.
    pub fn morph(&mut self, a: &str, b: &str, t: f64) -> Result<(), JsValue> {
        self.app.morph(a, b, t).map_err(js_err)?;
        self.redraw_hull();
        Ok(())
    }

    /// Back to the previous design; false when there is none.
    pub fn undo(&mut self) -> bool {
        let done = self.app.undo();
        if done {
            self.redraw_hull();
        }
        done
    }

    /// The design vector on show.
    pub fn params(&self) -> Vec<f64> {
        self.app.params().to_vec()
    }

    /// The share-link fragment of the design and AoA on show.
    pub fn share_fragment(&self) -> String {
        self.app.share_fragment()
    }

    /// Opens a share link's fragment; a bad one is an error with the reason, and no change.
    pub fn open_link(&mut self, fragment: &str) -> Result<(), JsValue> {
        self.app.open_link(fragment).map_err(js_err)?;
        self.redraw_hull();
        Ok(())
    }

    /// The hull as a binary STL in millimetres.
    pub fn stl(&self) -> Vec<u8> {
        self.app.stl()
    }

    /// The design file (JSON) of the design on show.
    pub fn design_file(&self) -> String {
        self.app.design_file()
    }

    /// Measures of the shown hull as a JSON string.
    pub fn measures_json(&self) -> String {
        serde_json::to_string(&self.app.measures()).unwrap_or_default()
    }

    /// Orbits the camera by a pointer drag of (dx, dy) pixels.
    pub fn orbit(&mut self, dx: f32, dy: f32) {
        self.camera.rotate_around_with_fixed_up(vec3(0.0, 0.0, 0.0), 0.01 * dx, 0.01 * dy);
    }

    /// Zooms towards the centre (positive `delta` moves closer).
    pub fn zoom(&mut self, delta: f32) {
        self.camera.zoom_towards(vec3(0.0, 0.0, 0.0), 0.002 * delta, 0.3, 20.0);
    }

    /// Pans the camera by (dx, dy) pixels.
    pub fn pan(&mut self, dx: f32, dy: f32) {
        let scale = 0.002 * self.camera.position().magnitude();
        let right = self.camera.right_direction();
        let up = self.camera.up_orthogonal();
        self.camera.translate(-right * dx * scale + up * dy * scale);
    }

    /// The canvas changed size (device pixels).
    pub fn resize(&mut self, width: u32, height: u32) {
        self.width = width.max(1);
        self.height = height.max(1);
        self.camera.set_viewport(Viewport::new_at_origo(self.width, self.height));
    }

    /// Draws one frame.
    pub fn render(&mut self) {
        let (a, d1, d2) = &self.lights;
        RenderTarget::screen(&self.context, self.width, self.height)
            .clear(ClearState::color_and_depth(0.06, 0.16, 0.26, 1.0, 1.0))
            .render(&self.camera, &self.model, &[a as &dyn Light, d1, d2]);
    }
}

thread_local! {
    /// The worker's engine, built by the first job and kept for the worker's life: jobs
    /// borrow it, so it is leaked once rather than rebuilt (20 base meshes) per job.
    static ENGINE: std::cell::OnceCell<&'static Engine> = const { std::cell::OnceCell::new() };
}

/// One optimisation, run a generation at a time in a Web Worker.
#[wasm_bindgen]
pub struct OptimizeJob {
    optimizer: Optimizer<'static>,
}

#[wasm_bindgen]
impl OptimizeJob {
    /// Maximises L/D at `aoa_deg` from the mean shape with `seed`, on the model in
    /// (`json`, `weights`) (the first job of a worker loads it).
    #[wasm_bindgen(constructor)]
    pub fn new(json: &str, weights: &[u8], aoa_deg: f64, seed: u64) -> Result<OptimizeJob, JsValue> {
        let engine = ENGINE.with(|cell| -> Result<&'static Engine, JsValue> {
            if let Some(e) = cell.get() {
                return Ok(*e);
            }
            let e: &'static Engine = Box::leak(Box::new(Engine::new(json, weights).map_err(js_err)?));
            let _ = cell.set(e);
            Ok(e)
        })?;
        let options = OptimizeOptions { seed, ..OptimizeOptions::default() };
        let optimizer = Optimizer::new(&engine.design, &engine.surrogate, Objective::Aoa(aoa_deg), options).map_err(js_err)?;
        Ok(OptimizeJob { optimizer })
    }

    /// Runs one generation: its progress as JSON, or `undefined` when the run is over.
    pub fn step(&mut self) -> Result<Option<String>, JsValue> {
        let g = self.optimizer.step().map_err(js_err)?;
        g.map(|g| serde_json::to_string(&g).map_err(js_err)).transpose()
    }

    /// The optimum as JSON (weights, params, prediction, evaluations).
    pub fn finish(self) -> Result<String, JsValue> {
        serde_json::to_string(&self.optimizer.finish().map_err(js_err)?).map_err(js_err)
    }
}

/// The surrogate alone, for the inference benchmark and the native/wasm agreement test.
#[wasm_bindgen]
pub struct Model {
    surrogate: glidewright_surrogate::Surrogate,
}

#[wasm_bindgen]
impl Model {
    /// Loads the model files' contents.
    #[wasm_bindgen(constructor)]
    pub fn new(json: &str, weights: &[u8]) -> Result<Model, JsValue> {
        Ok(Model { surrogate: glidewright_surrogate::Surrogate::from_bytes(json, weights).map_err(js_err)? })
    }

    /// Predictions for JSON `[{"params": [...], "aoa_deg": x}, ...]`, as JSON.
    pub fn predict_json(&self, inputs: &str) -> Result<String, JsValue> {
        #[derive(serde::Deserialize)]
        struct Input {
            params: Vec<f64>,
            aoa_deg: f64,
        }
        let inputs: Vec<Input> = serde_json::from_str(inputs).map_err(js_err)?;
        let batch: Vec<(&[f64], f64)> = inputs.iter().map(|i| (i.params.as_slice(), i.aoa_deg)).collect();
        serde_json::to_string(&self.surrogate.predict(&batch).map_err(js_err)?).map_err(js_err)
    }

    /// Runs `repeats` predictions of a batch of `batch` base-shape inputs; the caller times it.
    pub fn run_batches(&self, batch: usize, repeats: usize) -> Result<f64, JsValue> {
        let library = glidewright_hull::Library::shipped().map_err(js_err)?;
        let inputs: Vec<(&[f64], f64)> = (0..batch).map(|i| (library.shapes[i % 20].params.as_slice(), -30.0 + (i % 61) as f64)).collect();
        let mut checksum = 0.0;
        for _ in 0..repeats {
            checksum += self.surrogate.predict(&inputs).map_err(js_err)?[0].cd;
        }
        Ok(checksum)
    }
}
