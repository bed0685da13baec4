//! The bindings: one [`Print`] object a Web Worker makes and reads, typed arrays and plain
//! objects out (`www/fab-worker.js` posts them to the page).

use glidewright_fab::Options;
use wasm_bindgen::prelude::*;

use crate::PrintedParts;

/// Installs the panic hook so a Rust panic reaches the console with its message.
#[wasm_bindgen(start)]
pub fn start() {
    console_error_panic_hook::set_once();
}

fn to_js(value: &impl serde::Serialize) -> Result<JsValue, JsError> {
    value.serialize(&serde_wasm_bindgen::Serializer::json_compatible()).map_err(|e| JsError::new(&e.to_string()))
}

/// The default options (`glidewright_fab::Options`, as a plain object): the page changes what
/// its form sets and passes the object back to [`Print::new`].
#[wasm_bindgen]
pub fn default_options() -> Result<JsValue, JsError> {
    to_js(&Options::default())
}

/// A design's parts, made once; the getters read them.
#[wasm_bindgen]
pub struct Print {
    parts: PrintedParts,
}

#[wasm_bindgen]
impl Print {
    /// Makes the parts of the design `params` for `options` (an `Options` object as
    /// [`default_options`] gives); an unusable design or option, or a hull that cannot hold the
    /// tube, is an error that says which and by how much.
    #[wasm_bindgen(constructor)]
    pub fn new(params: Vec<f64>, options: JsValue) -> Result<Print, JsError> {
        let options: Options =
            serde_wasm_bindgen::from_value(options).map_err(|e| JsError::new(&format!("the options: {e}")))?;
        Ok(Print { parts: PrintedParts::new(&params, &options).map_err(|e| JsError::new(&e.to_string()))? })
    }

    /// The zip of every file (each part's STL, `parts.json`, `README.txt`).
    pub fn zip(&self) -> Vec<u8> {
        self.parts.zip.clone()
    }

    /// `parts.json` as a plain object (`glidewright_fab::KitReport`).
    pub fn report(&self) -> Result<JsValue, JsError> {
        to_js(&self.parts.kit.report())
    }

    /// How many parts.
    pub fn part_count(&self) -> usize {
        self.parts.kit.parts.len()
    }

    /// Part `i`'s vertices in the glider (metres, the hull's frame), flat.
    pub fn positions(&self, i: usize) -> Vec<f32> {
        self.parts.positions(i)
    }

    /// Part `i`'s triangles, flat.
    pub fn triangles(&self, i: usize) -> Vec<u32> {
        self.parts.triangles(i)
    }

    /// Where the exploded view moves part `i` (metres, the hull's frame).
    pub fn explode_offset(&self, i: usize) -> Vec<f32> {
        self.parts.explode_offset(i).to_vec()
    }

    /// Whether part `i` is in the top half.
    pub fn is_top(&self, i: usize) -> bool {
        self.parts.kit.parts[i].half == glidewright_fab::Half::Top
    }
}
