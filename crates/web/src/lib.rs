//! The browser designer (wasm32): a three-d viewer over the hull shape space.
//!
//! Owns the page's state machine ([`app::App`]: the library, the current design, the mesh to
//! draw) and, on wasm32 only, its binding to WebGL2 and JavaScript ([`web`]). The state machine
//! is target-independent so it is tested natively; the binding is thin: JavaScript forwards
//! pointer and keyboard events, Rust keeps the scene and draws it.
//!
//! The page's features, each a method of [`app::App`] first: base shapes and morphs, cage-handle
//! drags (mirrored; a fold is marked, not refused), the surrogate's prediction and efficiency
//! curve, share links, design files and STLs in and out, and the glide from rest. The glider
//! link's host end ([`link`]) serves the Web Serial panel.
//!
//! What crosses to the page is typed: serde-wasm-bindgen turns every structured value into a
//! plain object (`crate::to_js`), errors are `JsError`s, and a change is read as one snapshot
//! ([`app::DesignSnapshot`]). **Why no gloo:** gloo wraps browser APIs for Rust code that owns
//! them (timers, event listeners, file reading, workers). Here the page's JavaScript owns those
//! by design: it forwards events, files and bytes to typed Rust objects (the designer, the
//! link, the simulated glider, the optimiser), which hold no callbacks, timers or DOM handles. So
//! the module has none of the glue gloo replaces; moving it into Rust to use gloo would add
//! closures and web-sys features for no change in behaviour.
//!
//! **Invariant:** no logic lives in JavaScript that a Rust crate already has; this crate never
//! pulls a native-only dependency (it depends on the hull, design, surrogate, dynamics,
//! protocol and sim crates, serde, and on wasm32 on wasm-bindgen, web-sys and three-d with its
//! default window feature off: the page owns the canvas and the render loop, so no winit).

pub mod app;
/// The glider link's host end for the Web Serial panel (`www/serial.js`); its `wasm_bindgen`
/// attributes apply on wasm32 only, so it is tested natively too.
pub mod link;
/// The simulated glider the panel can connect to instead of a port.
pub mod simulated;
#[cfg(target_arch = "wasm32")]
pub mod web;

/// A typed value as the plain JS object (or array) its serde form describes: what crosses to the
/// page instead of JSON text it would read back by key.
#[cfg(target_arch = "wasm32")]
fn to_js(value: &impl serde::Serialize) -> Result<wasm_bindgen::JsValue, wasm_bindgen::JsError> {
    value
        .serialize(&serde_wasm_bindgen::Serializer::json_compatible())
        .map_err(|e| wasm_bindgen::JsError::new(&e.to_string()))
}
