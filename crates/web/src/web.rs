//! The wasm32 binding: a [`Designer`] object for JavaScript that owns the WebGL2 scene.

use std::sync::Arc;

use three_d::*;
use wasm_bindgen::prelude::*;
use web_sys::{HtmlCanvasElement, WebGl2RenderingContext};

use crate::app::{App, Engine, TubeView};
use glidewright_design::{Objective, OptimizeOptions, Optimizer};

fn js_err(e: impl std::fmt::Display) -> JsValue {
    JsValue::from_str(&e.to_string())
}

/// [`crate::to_js`], its error as the page's other errors.
fn to_js(value: &impl serde::Serialize) -> Result<JsValue, JsValue> {
    crate::to_js(value).map_err(JsValue::from)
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
    /// The cage: edges as thin cylinders, handles as spheres (instanced: one draw call each).
    cage_edges: Gm<InstancedMesh, PhysicalMaterial>,
    cage_handles: Gm<InstancedMesh, PhysicalMaterial>,
    /// Arrows upstream of the hull along the flow at the current AoA.
    flow: Gm<InstancedMesh, PhysicalMaterial>,
    /// The hardware tube, seen through the hull (one instance of a unit cylinder).
    tube: Gm<InstancedMesh, PhysicalMaterial>,
    show_cage: bool,
    show_tube: bool,
    /// The print parts on show instead of the hull (the exploded view), each with where the
    /// explosion moves it (viewer frame, metres): empty when the hull is on show.
    parts: Vec<(Gm<Mesh, PhysicalMaterial>, Vec3)>,
    /// The tube where the parts were built around it (the fab crate slides it along its axis
    /// to fit), drawn among them.
    parts_tube: Option<Gm<InstancedMesh, PhysicalMaterial>>,
    /// The radius of a sphere around the exploded parts (for framing them).
    parts_radius: f32,
    /// How far apart the parts are drawn: 0 assembled, 1 the full explosion.
    explode: f32,
    drag: Option<Drag>,
    lights: (AmbientLight, DirectionalLight, DirectionalLight),
    width: u32,
    height: u32,
}

/// A handle being dragged: it moves in the plane through its start facing the camera.
struct Drag {
    handle: usize,
    plane_point: Vec3,
}

const HULL_COLOUR: Srgba = Srgba::new(240, 170, 40, 255);
/// An invalid hull (folded by a drag, or a broken STL) is drawn red, not hidden.
const INVALID_COLOUR: Srgba = Srgba::new(230, 60, 50, 255);
const HANDLE_COLOUR: Srgba = Srgba::new(150, 220, 255, 255);
const ACTIVE_COLOUR: Srgba = Srgba::new(255, 90, 200, 255);

fn material(context: &Context, albedo: Srgba) -> PhysicalMaterial {
    PhysicalMaterial::new_opaque(
        context,
        &CpuMaterial { albedo, roughness: 0.45, metallic: 0.05, ..Default::default() },
    )
}

fn hull_cpu_mesh(app: &App) -> CpuMesh {
    let d = app.draw_mesh();
    CpuMesh {
        positions: Positions::F32(d.positions.iter().map(|p| vec3(p[0], p[1], p[2])).collect()),
        normals: Some(d.normals.iter().map(|n| vec3(n[0], n[1], n[2])).collect()),
        indices: Indices::U32(d.indices),
        ..Default::default()
    }
}

fn build_model(context: &Context, app: &App) -> Gm<Mesh, PhysicalMaterial> {
    let colour = if app.invalid().is_some() { INVALID_COLOUR } else { HULL_COLOUR };
    Gm::new(Mesh::new(context, &hull_cpu_mesh(app)), material(context, colour))
}

fn v3(p: [f32; 3]) -> Vec3 {
    vec3(p[0], p[1], p[2])
}

/// A unit cylinder (along x, radius 1) stretched from `a` to `b` with radius `r`.
fn segment(a: Vec3, b: Vec3, r: f32) -> Mat4 {
    let d = b - a;
    let len = d.magnitude().max(1e-6);
    let turn: Quat = Quat::from_arc(vec3(1.0, 0.0, 0.0), d / len, Some(vec3(0.0, 0.0, 1.0)));
    Mat4::from_translation(a) * Mat4::from(turn) * Mat4::from_nonuniform_scale(len, r, r)
}

/// Instances of the cage (edges, handles) for the design on show; `active` handles (the
/// dragged one and its mirror) stand out.
fn cage_instances(app: &App, active: Option<usize>) -> (Instances, Instances) {
    let handles = app.cage_handles();
    let r = 0.012 * app.radius().max(0.1);
    let edges = Instances {
        transformations: app
            .cage_edges()
            .iter()
            .map(|e| segment(v3(handles[e[0] as usize]), v3(handles[e[1] as usize]), 0.25 * r))
            .collect(),
        ..Default::default()
    };
    let mirror = active.map(|h| app.cage_mirror(h));
    let handles = Instances {
        transformations: handles.iter().map(|&p| Mat4::from_translation(v3(p)) * Mat4::from_scale(r)).collect(),
        colors: Some(
            (0..handles.len())
                .map(|i| if Some(i) == active || Some(i) == mirror { ACTIVE_COLOUR } else { HANDLE_COLOUR })
                .collect(),
        ),
        ..Default::default()
    };
    (edges, handles)
}

/// Three arrows upstream of the nose along the water's flow relative to the hull at the AoA
/// (the CFD's freestream: (cos a, 0, sin a) in the hull frame, x aft, z up).
fn flow_instances(app: &App) -> Instances {
    let a = app.aoa().to_radians() as f32;
    let r = app.radius().max(0.1);
    let along = vec3(a.cos(), a.sin(), 0.0); // the viewer's frame: hull z is y
    let across = vec3(-a.sin(), a.cos(), 0.0);
    let length = 0.3 * r;
    Instances {
        transformations: (-1..=1)
            .map(|k| {
                let start = -along * (1.05 * r + length) + across * (0.22 * r * k as f32);
                segment(start, start + along * length, 0.035 * r)
            })
            .collect(),
        ..Default::default()
    }
}

const TUBE_COLOUR: Srgba = Srgba::new(170, 215, 255, 110);
const TUBE_CUT_COLOUR: Srgba = Srgba::new(255, 70, 60, 170);

/// The tube's instance (none for an empty mesh).
fn tube_instances(tube: Option<TubeView>) -> Instances {
    let transformations = tube.map(|t| segment(v3(t.from), v3(t.to), t.radius)).into_iter().collect();
    Instances { transformations, ..Default::default() }
}

/// The tube's colour: red where the hull cuts into it.
fn tube_colour(tube: Option<TubeView>) -> Srgba {
    if tube.is_some_and(|t| t.cut) {
        TUBE_CUT_COLOUR
    } else {
        TUBE_COLOUR
    }
}

/// The tube is drawn over the hull (no depth test), translucent: it sits inside it.
fn tube_material(context: &Context, tube: Option<TubeView>) -> PhysicalMaterial {
    let mut m = PhysicalMaterial::new_transparent(
        context,
        &CpuMaterial { albedo: tube_colour(tube), roughness: 0.6, metallic: 0.0, ..Default::default() },
    );
    m.render_states.depth_test = DepthTest::Always;
    m
}

/// Points the camera at the hull from the front-left, far enough to see all of it.
fn frame(camera: &mut Camera, app: &App) {
    frame_radius(camera, app.radius());
}

/// Points the camera at the origin from the front-left, a sphere of `radius` in view.
fn frame_radius(camera: &mut Camera, radius: f32) {
    let r = radius.max(0.1);
    let direction = vec3(-0.55, 0.45, 1.0).normalize();
    camera.set_view(direction * 3.4 * r, vec3(0.0, 0.0, 0.0), vec3(0.0, 1.0, 0.0));
}

#[wasm_bindgen]
impl Designer {
    /// A designer drawing into `canvas` (WebGL2).
    #[wasm_bindgen(constructor)]
    pub fn new(canvas: HtmlCanvasElement) -> Result<Designer, JsValue> {
        let gl: WebGl2RenderingContext =
            canvas.get_context("webgl2")?.ok_or_else(|| js_err("this browser has no WebGL2"))?.dyn_into()?;
        // three-d takes the GL context in an Arc, though WebGL's is neither Send nor Sync.
        #[allow(clippy::arc_with_non_send_sync)]
        let context = Context::from_gl_context(Arc::new(context::Context::from_webgl2_context(gl))).map_err(js_err)?;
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
        let (edges, handles) = cage_instances(&app, None);
        let cage_edges = Gm::new(
            InstancedMesh::new(&context, &edges, &CpuMesh::cylinder(6)),
            material(&context, Srgba::new(120, 190, 235, 255)),
        );
        let cage_handles =
            Gm::new(InstancedMesh::new(&context, &handles, &CpuMesh::sphere(8)), material(&context, Srgba::WHITE));
        let flow = Gm::new(
            InstancedMesh::new(&context, &flow_instances(&app), &CpuMesh::arrow(0.75, 0.45, 12)),
            material(&context, Srgba::new(90, 200, 255, 255)),
        );
        let tube_now = app.tube();
        let tube = Gm::new(
            InstancedMesh::new(&context, &tube_instances(tube_now), &CpuMesh::cylinder(24)),
            tube_material(&context, tube_now),
        );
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
            cage_edges,
            cage_handles,
            flow,
            tube,
            show_cage: true,
            show_tube: true,
            parts: Vec::new(),
            parts_tube: None,
            parts_radius: 0.0,
            explode: 1.0,
            drag: None,
            lights,
            width,
            height,
        })
    }

    /// Names of the base shapes.
    pub fn shape_names(&self) -> Vec<String> {
        self.app.shape_names()
    }

    /// What is on show (`app::OnShow`, as a plain object): where the design came from, the base
    /// shape the picker and the morph start from, the words for it, whether Undo can go back.
    pub fn on_show(&self) -> Result<JsValue, JsValue> {
        to_js(&self.app.on_show())
    }

    /// Shows a base shape.
    pub fn select_shape(&mut self, name: &str) -> Result<(), JsValue> {
        self.app.select(name).map_err(js_err)?;
        self.redraw_hull();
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
        self.app.set_aoa(aoa_deg).map_err(js_err)?;
        self.flow.geometry.set_instances(&flow_instances(&self.app));
        Ok(())
    }

    /// The prediction for the current design and AoA (`app::PredictionView` as a plain object;
    /// `undefined` without a model or with an STL on show).
    pub fn prediction(&self) -> Result<JsValue, JsValue> {
        match self.app.prediction() {
            None => Ok(JsValue::UNDEFINED),
            Some(p) => to_js(&p.map_err(js_err)?),
        }
    }

    /// A glide from rest at the current AoA (`app::GlideView`: the trim, its setpoints on the
    /// glider, the steady glide, the time series).
    pub fn glide(&self, net_weight: f64, duration: f64) -> Result<JsValue, JsValue> {
        to_js(&self.app.glide(net_weight, duration).map_err(js_err)?)
    }

    /// Brings the scene up to the design on show: vertex buffers rewritten in place when the
    /// vertex count is unchanged (every drag frame), the mesh rebuilt when it is not (an STL).
    fn redraw_hull(&mut self) {
        // Parts of another design would be stale.
        self.clear_parts();
        let cpu = hull_cpu_mesh(&self.app);
        let same = matches!(&cpu.positions, Positions::F32(p) if p.len() as u32 == self.model.geometry.vertex_count());
        if same {
            let Positions::F32(positions) = &cpu.positions else { unreachable!() };
            let normals = cpu.normals.as_deref().unwrap_or_default();
            let ok = self.model.geometry.set_positions(positions).is_ok()
                && self.model.geometry.set_normals(normals).is_ok();
            if !ok {
                self.model = build_model(&self.context, &self.app);
            }
        } else {
            self.model = build_model(&self.context, &self.app);
        }
        self.model.material.albedo = if self.app.invalid().is_some() { INVALID_COLOUR } else { HULL_COLOUR };
        let (edges, handles) = cage_instances(&self.app, self.drag.as_ref().map(|d| d.handle));
        self.cage_edges.geometry.set_instances(&edges);
        self.cage_handles.geometry.set_instances(&handles);
        self.flow.geometry.set_instances(&flow_instances(&self.app));
        // One look at the tube a redraw (every drag frame): its place and whether the hull cuts it.
        let tube = self.app.tube();
        self.tube.geometry.set_instances(&tube_instances(tube));
        self.tube.material.albedo = tube_colour(tube);
    }

    /// Adds one print part to the exploded view (from the Print parts module: its vertices in
    /// the glider, flat x, y, z in metres in the hull's frame, its triangles, and where the
    /// explosion moves it); while parts are on show they replace the hull, its cage and the
    /// flow, around the tube. A malformed part is an error and adds nothing.
    pub fn add_part(&mut self, positions: &[f32], triangles: &[u32], offset: &[f32], top: bool) -> Result<(), JsValue> {
        let vertices = positions.len() / 3;
        if positions.len() % 3 != 0 || triangles.len() % 3 != 0 || offset.len() != 3 {
            return Err(js_err("a part needs x, y, z per vertex, three vertices per triangle and an x, y, z offset"));
        }
        if triangles.iter().any(|&i| i as usize >= vertices) || positions.iter().chain(offset).any(|c| !c.is_finite()) {
            return Err(js_err("a part's triangle names a vertex it does not have, or a coordinate is not finite"));
        }
        let corner = |i: u32| {
            let i = i as usize * 3;
            v3(crate::app::to_view([positions[i], positions[i + 1], positions[i + 2]]))
        };
        // Flat shading: the parts' corners are sharp (cuts, bulkheads), so each triangle gets
        // its own three vertices and its face normal.
        let mut flat = Vec::with_capacity(triangles.len());
        let mut normals = Vec::with_capacity(triangles.len());
        for t in triangles.chunks_exact(3) {
            let [a, b, c] = [corner(t[0]), corner(t[1]), corner(t[2])];
            let n = (b - a).cross(c - a);
            let n = if n.magnitude() > 0.0 { n.normalize() } else { vec3(0.0, 1.0, 0.0) };
            flat.extend([a, b, c]);
            normals.extend([n, n, n]);
        }
        let cpu = CpuMesh { positions: Positions::F32(flat), normals: Some(normals), ..Default::default() };
        // Neighbours in alternating shades, so every cut shows.
        let shade = if self.parts.len() % 2 == 0 { 0 } else { 30 };
        let colour = if top {
            Srgba::new(250 - shade, 190 - shade, 70, 255)
        } else {
            Srgba::new(215 - shade, 120 - shade, 40, 255)
        };
        let mut part = Gm::new(Mesh::new(&self.context, &cpu), material(&self.context, colour));
        let offset = v3(crate::app::to_view([offset[0], offset[1], offset[2]]));
        part.set_transformation(Mat4::from_translation(offset * self.explode));
        // All the parts, fully exploded, in view.
        let reach =
            positions.chunks_exact(3).map(|p| (v3(crate::app::to_view([p[0], p[1], p[2]])) + offset).magnitude());
        self.parts_radius = reach.fold(self.parts_radius, f32::max);
        frame_radius(&mut self.camera, self.parts_radius);
        self.parts.push((part, offset));
        Ok(())
    }

    /// How many print parts are on show (0: the hull is).
    pub fn part_count(&self) -> usize {
        self.parts.len()
    }

    /// Back to the hull: the parts leave the view.
    pub fn clear_parts(&mut self) {
        self.parts.clear();
        self.parts_tube = None;
        self.parts_radius = 0.0;
    }

    /// The tube the parts were built around, from their report: its axis's ends and its
    /// diameter (mm, the hull's frame); drawn among the parts, never red (they hold it).
    pub fn set_parts_tube(&mut self, from_mm: &[f32], to_mm: &[f32], diameter_mm: f32) -> Result<(), JsValue> {
        if from_mm.len() != 3
            || to_mm.len() != 3
            || from_mm.iter().chain(to_mm).chain([&diameter_mm]).any(|c| !c.is_finite())
        {
            return Err(js_err("the tube needs two finite x, y, z ends and a diameter"));
        }
        let at = |p: &[f32]| crate::app::to_view([p[0] / 1000.0, p[1] / 1000.0, p[2] / 1000.0]);
        let view = TubeView { from: at(from_mm), to: at(to_mm), radius: diameter_mm / 2000.0, cut: false };
        self.parts_tube = Some(Gm::new(
            InstancedMesh::new(&self.context, &tube_instances(Some(view)), &CpuMesh::cylinder(24)),
            tube_material(&self.context, Some(view)),
        ));
        Ok(())
    }

    /// Draws the parts `fraction` of the way from assembled (0) to fully exploded (1).
    pub fn set_explode(&mut self, fraction: f32) {
        self.explode = if fraction.is_finite() { fraction.clamp(0.0, 1.0) } else { 1.0 };
        for (part, offset) in &mut self.parts {
            part.set_transformation(Mat4::from_translation(*offset * self.explode));
        }
    }

    /// Points the camera at the hull on show from the default direction, all of it in view.
    pub fn reframe(&mut self) {
        frame(&mut self.camera, &self.app);
    }

    /// Shows or hides the hardware tube inside the hull.
    pub fn set_show_tube(&mut self, show: bool) {
        self.show_tube = show;
    }

    /// Shows or hides the cage and its handles.
    pub fn set_show_cage(&mut self, show: bool) {
        self.show_cage = show;
    }

    /// The cage handle under the pointer at device pixel (`x`, `y` from the top left),
    /// within `radius` pixels (the nearest to the camera among close ones), or -1.
    pub fn pick_handle(&self, x: f32, y: f32, radius: f32) -> i32 {
        if !self.show_cage || self.app.stl_on_show().is_some() || !self.parts.is_empty() {
            return -1;
        }
        let pixel = (x, self.height as f32 - y);
        let eye = self.camera.position();
        let mut best: Option<(f32, f32, usize)> = None;
        for (i, p) in self.app.cage_handles().into_iter().enumerate() {
            let p = v3(p);
            let s = self.camera.pixel_at_position(p);
            let d = ((s.x - pixel.0).powi(2) + (s.y - pixel.1).powi(2)).sqrt();
            let depth = (p - eye).magnitude();
            if d > radius {
                continue;
            }
            // Handles within half the radius of each other on screen: the nearer one wins.
            let better = match best {
                None => true,
                Some((bd, bdepth, _)) => (d < 0.5 * radius && depth < bdepth) || d < bd - 0.5 * radius,
            };
            if better {
                best = Some((d, depth, i));
            }
        }
        best.map_or(-1, |(_, _, i)| i as i32)
    }

    /// Screen positions of the cage handles, device pixels from the top left, flat `[x0, y0, x1, ..]`.
    pub fn handle_pixels(&self) -> Vec<f32> {
        self.app
            .cage_handles()
            .into_iter()
            .flat_map(|p| {
                let s = self.camera.pixel_at_position(v3(p));
                [s.x, self.height as f32 - s.y]
            })
            .collect()
    }

    /// The gallery's outlines of the base shapes (`app::Silhouette`s, see the App).
    pub fn silhouettes(&self, stations: usize) -> Result<JsValue, JsValue> {
        to_js(&self.app.silhouettes(stations))
    }

    /// Starts dragging handle `handle` (from [`Designer::pick_handle`]).
    pub fn begin_drag(&mut self, handle: usize) -> Result<(), JsValue> {
        let p =
            *self.app.cage_handles().get(handle).ok_or_else(|| js_err(format!("the cage has no handle {handle}")))?;
        self.drag = Some(Drag { handle, plane_point: v3(p) });
        self.redraw_hull();
        Ok(())
    }

    /// Moves the dragged handle under the pointer at device pixel (`x`, `y` from the top
    /// left), in the plane facing the camera; its mirror follows and the hull is redeformed.
    pub fn drag_to(&mut self, x: f32, y: f32) -> Result<(), JsValue> {
        let Some(drag) = &self.drag else { return Err(js_err("no handle is being dragged")) };
        let pixel = (x, self.height as f32 - y);
        let eye = self.camera.position();
        let ray = self.camera.view_direction_at_pixel(pixel);
        let normal = self.camera.view_direction();
        let t = (drag.plane_point - eye).dot(normal) / ray.dot(normal);
        if !(t.is_finite() && t > 0.0) {
            return Ok(());
        }
        let to = eye + ray * t;
        self.app.drag_handle(drag.handle, [to.x, to.y, to.z]).map_err(js_err)?;
        self.redraw_hull();
        Ok(())
    }

    /// Ends the drag: the new design is kept, one undo step back.
    pub fn end_drag(&mut self) {
        if self.drag.take().is_some() {
            self.app.end_drag();
            self.redraw_hull();
        }
    }

    /// Why the hull on show is not valid (a fold, a broken STL), or `undefined`.
    pub fn invalid(&self) -> Option<String> {
        self.app.invalid().map(str::to_string)
    }

    /// Opens the text of the design file `name` (see the App); a bad file is an error and
    /// changes nothing.
    pub fn open_design_file(&mut self, name: &str, text: &str) -> Result<(), JsValue> {
        self.app.open_design_file(name, text).map_err(js_err)?;
        self.redraw_hull();
        frame(&mut self.camera, &self.app);
        Ok(())
    }

    /// Shows a dropped STL; unreadable bytes are an error and change nothing. Returns what was read.
    pub fn view_stl(&mut self, name: &str, bytes: &[u8]) -> Result<String, JsValue> {
        let line = self.app.view_stl(name, bytes).map_err(js_err)?;
        self.redraw_hull();
        frame(&mut self.camera, &self.app);
        Ok(line)
    }

    /// The name of the dropped STL on show, or `undefined` when a design is.
    pub fn stl_on_show(&self) -> Option<String> {
        self.app.stl_on_show().map(str::to_string)
    }

    /// The efficiency curve of the design on show from `min` to `max` deg every `step`
    /// (`app::PredictionView`s).
    pub fn curve(&self, min: f64, max: f64, step: f64) -> Result<JsValue, JsValue> {
        if !(step > 0.0 && min <= max && min.is_finite() && max.is_finite()) {
            return Err(js_err("the curve needs min <= max and a positive step"));
        }
        let n = ((max - min) / step + 1e-9).floor() as usize;
        let aoas: Vec<f64> = (0..=n).map(|k| min + k as f64 * step).collect();
        to_js(&self.app.curve(&aoas).map_err(js_err)?)
    }

    /// Predictions (`app::PredictionView`s) for `[{params: [...], aoa_deg: x}, ...]` (the
    /// efficiency curve's optima); a malformed list is an error saying where.
    pub fn predict_designs(&self, designs: JsValue) -> Result<JsValue, JsValue> {
        let inputs: Vec<DesignAtAngle> = serde_wasm_bindgen::from_value(designs).map_err(js_err)?;
        let designs: Vec<(Vec<f64>, f64)> = inputs.into_iter().map(|i| (i.params, i.aoa_deg)).collect();
        to_js(&self.app.predict_designs(&designs).map_err(js_err)?)
    }

    /// Shows a design vector called `label` (an optimum of the efficiency curve, say).
    pub fn set_params(&mut self, params: Vec<f64>, label: &str) -> Result<(), JsValue> {
        self.app.set_params(params, label).map_err(js_err)?;
        self.redraw_hull();
        Ok(())
    }

    /// Shows the optimiser's best so far; undo skips previews.
    pub fn preview_params(&mut self, params: Vec<f64>) -> Result<(), JsValue> {
        self.app.preview_params(params).map_err(js_err)?;
        self.redraw_hull();
        Ok(())
    }

    /// Keeps the previewed design: the optimisation run that previewed it ended, however it ended.
    pub fn end_preview(&mut self) {
        self.app.end_preview();
    }

    /// Shows the optimiser's result: the hull point with these weights over the base shapes.
    pub fn set_optimised(&mut self, weights: Vec<f64>) -> Result<(), JsValue> {
        self.app.set_optimised(weights).map_err(js_err)?;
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

    /// The design on show in one value (`app::DesignSnapshot`: what is on show, the prediction
    /// panel, the measures, the share fragment), read once per change.
    pub fn snapshot(&self) -> Result<JsValue, JsValue> {
        to_js(&self.app.snapshot())
    }

    /// The prediction panel alone (`app::PredictionSnapshot`), for each frame of a drag.
    pub fn prediction_snapshot(&self) -> Result<JsValue, JsValue> {
        to_js(&self.app.prediction_snapshot())
    }

    /// The coefficients' reference area (m^2: volume^(2/3)), as the CFD rows took it.
    pub fn reference_area(&self) -> f64 {
        self.app.references().area
    }

    /// How the loaded model's "ensemble disagrees" flag was calibrated (`app::FlagView`), or
    /// null for a model without a calibration.
    pub fn flag_calibration(&self) -> Result<JsValue, JsValue> {
        to_js(&self.app.flag())
    }

    /// Measures of the shown hull (`hull::Measures`).
    pub fn measures(&self) -> Result<JsValue, JsValue> {
        to_js(&self.app.measures())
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
        let lights = [a as &dyn Light, d1, d2];
        let target = RenderTarget::screen(&self.context, self.width, self.height);
        target.clear(ClearState::color_and_depth(0.06, 0.16, 0.26, 1.0, 1.0));
        if !self.parts.is_empty() {
            target.render(&self.camera, self.parts.iter().map(|(part, _)| part), &lights);
            if let Some(tube) = self.parts_tube.as_ref().filter(|_| self.show_tube) {
                target.render(&self.camera, tube, &lights);
            }
            return;
        }
        target.render(&self.camera, &self.model, &lights);
        if self.app.stl_on_show().is_none() {
            target.render(&self.camera, &self.flow, &lights);
            if self.show_cage {
                target.render(&self.camera, &self.cage_edges, &lights).render(
                    &self.camera,
                    &self.cage_handles,
                    &lights,
                );
            }
            if self.show_tube {
                target.render(&self.camera, &self.tube, &lights);
            }
        }
    }
}

thread_local! {
    /// The worker's engine, built by the first job and kept for the worker's life: jobs
    /// borrow it, so it is leaked once rather than rebuilt (20 base meshes) per job.
    static ENGINE: std::cell::OnceCell<&'static Engine> = const { std::cell::OnceCell::new() };
}

/// The lowest angle of attack the model covers (deg): the page's inputs and curve take their
/// range from here.
#[wasm_bindgen]
pub fn aoa_min() -> f64 {
    crate::app::AOA_RANGE.0
}

/// The highest angle of attack the model covers (deg).
#[wasm_bindgen]
pub fn aoa_max() -> f64 {
    crate::app::AOA_RANGE.1
}

/// One optimisation, run a generation at a time in a Web Worker.
#[wasm_bindgen]
pub struct OptimizeJob {
    optimizer: Optimizer<'static>,
}

#[wasm_bindgen]
impl OptimizeJob {
    /// Maximises L/D at `aoa_deg` from the mean shape with `seed`, on the model in
    /// (`json`, `weights`) (the first job of a worker loads it), keeping the hardware tube
    /// inside the hull when `with_tube` (as the paper's glider needs), else free of it.
    #[wasm_bindgen(constructor)]
    pub fn new(json: &str, weights: &[u8], aoa_deg: f64, seed: u64, with_tube: bool) -> Result<OptimizeJob, JsValue> {
        let engine = ENGINE.with(|cell| -> Result<&'static Engine, JsValue> {
            if let Some(e) = cell.get() {
                return Ok(*e);
            }
            let e: &'static Engine = Box::leak(Box::new(Engine::new(json, weights).map_err(js_err)?));
            let _ = cell.set(e);
            Ok(e)
        })?;
        let defaults = OptimizeOptions::default();
        let options = OptimizeOptions { seed, tube: defaults.tube.filter(|_| with_tube), ..defaults };
        let optimizer =
            Optimizer::new(&engine.design, &engine.surrogate, Objective::Aoa(aoa_deg), options).map_err(js_err)?;
        Ok(OptimizeJob { optimizer })
    }

    /// Runs one generation: its progress (`design::Generation`), or `undefined` when the run
    /// is over.
    pub fn step(&mut self) -> Result<JsValue, JsValue> {
        match self.optimizer.step().map_err(js_err)? {
            Some(g) => to_js(&g),
            None => Ok(JsValue::UNDEFINED),
        }
    }

    /// The optimum (`design::Optimum`: weights, params, prediction, evaluations).
    pub fn finish(self) -> Result<JsValue, JsValue> {
        to_js(&self.optimizer.finish().map_err(js_err)?)
    }
}

/// One entry of the JSON lists the prediction and feature calls take.
#[derive(serde::Deserialize)]
struct DesignAtAngle {
    params: Vec<f64>,
    aoa_deg: f64,
}

/// The hull features (`glidewright_hull::FeatureSpace`) of `[{params: [...], aoa_deg: x}, ...]`,
/// one array each: what a model with hull features computes in the page, for the native/wasm
/// agreement test (`glidewright eval --hull-features` is the native side).
#[wasm_bindgen]
pub fn hull_features(inputs: JsValue) -> Result<JsValue, JsValue> {
    let inputs: Vec<DesignAtAngle> = serde_wasm_bindgen::from_value(inputs).map_err(js_err)?;
    for i in &inputs {
        glidewright_hull::space::check_params(&i.params).map_err(js_err)?;
    }
    let rows: Vec<(&[f64], f64)> = inputs.iter().map(|i| (i.params.as_slice(), i.aoa_deg)).collect();
    let mut out = Vec::new();
    glidewright_hull::FeatureSpace::default().features_of(&rows, &mut Vec::new(), &mut out);
    // As f64, the numbers `glidewright eval --hull-features` prints.
    to_js(&out.iter().map(|f| f.map(|f| f.map(f64::from))).collect::<Vec<_>>())
}

/// The benchmarks' `batch` rows: the base shapes in turn, at angles stepping through -30..30.
fn bench_rows(library: &glidewright_hull::Library, batch: usize) -> Vec<(&[f64], f64)> {
    (0..batch).map(|i| (library.shapes[i % library.shapes.len()].params.as_slice(), -30.0 + (i % 61) as f64)).collect()
}

/// Runs the hull features of `repeats` batches of `batch` base-shape inputs, for the inference
/// benchmark's share of them (tests/browser/bench-surrogate.js); the caller times it.
#[wasm_bindgen]
pub fn bench_hull_features(batch: usize, repeats: usize) -> Result<f64, JsValue> {
    let library = glidewright_hull::Library::shipped().map_err(js_err)?;
    let rows = bench_rows(&library, batch);
    let space = glidewright_hull::FeatureSpace::default();
    let (mut scratch, mut out) = (Vec::new(), Vec::new());
    let mut checksum = 0.0;
    for _ in 0..repeats {
        out.clear();
        space.features_of(&rows, &mut scratch, &mut out);
        checksum += out[0].map_or(0.0, |f| f64::from(f[0]));
    }
    Ok(checksum)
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

    /// Predictions (`surrogate::Prediction`s) for `[{params: [...], aoa_deg: x}, ...]`.
    pub fn predict(&self, inputs: JsValue) -> Result<JsValue, JsValue> {
        let inputs: Vec<DesignAtAngle> = serde_wasm_bindgen::from_value(inputs).map_err(js_err)?;
        let batch: Vec<(&[f64], f64)> = inputs.iter().map(|i| (i.params.as_slice(), i.aoa_deg)).collect();
        to_js(&self.surrogate.predict(&batch).map_err(js_err)?)
    }

    /// Whether predictions fold the first layer onto the base shapes' span
    /// (`Surrogate::set_span_fold`), for the benchmark's A/B.
    pub fn set_span_fold(&mut self, on: bool) {
        self.surrogate.set_span_fold(on);
    }

    /// Runs `repeats` predictions of a batch of `batch` base-shape inputs; the caller times it.
    pub fn run_batches(&self, batch: usize, repeats: usize) -> Result<f64, JsValue> {
        let library = glidewright_hull::Library::shipped().map_err(js_err)?;
        let inputs = bench_rows(&library, batch);
        let mut checksum = 0.0;
        for _ in 0..repeats {
            checksum += self.surrogate.predict(&inputs).map_err(js_err)?[0].cd;
        }
        Ok(checksum)
    }
}
