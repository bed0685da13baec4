//! The page's "Print parts": a design's print-ready parts ([`glidewright_fab`]) made in the
//! browser, the same files `glidewright fabricate` writes ([`glidewright_fab::Kit::files`])
//! packed into one zip, and each part's mesh for the viewer's exploded view.
//!
//! A wasm module of its own (`www/pkg/glidewright_fab_web_bg.wasm`), which `www/fab-worker.js`
//! loads in a Web Worker only when someone asks for parts: Manifold and parry are most of its
//! size, and the designer's own module, loaded by everyone, stays without them.
//!
//! **Invariant:** depends on the fab and hull crates, `zip` (pure Rust deflate) and serde only;
//! never on the web crate (the page joins the two in JavaScript, typed arrays across) nor on
//! anything native-only. Everything but the bindings (`wasm.rs`, wasm32 only) builds and is
//! tested natively.

use std::io::Write;

use glidewright_fab::{fabricate, FabError, Half, Kit, Options};
use glidewright_hull::{check_params, ShapeSpace};

#[cfg(target_arch = "wasm32")]
mod wasm;

/// How far the exploded view pulls the parts apart (metres, the hull's frame): the top half
/// up from the bottom one, and every cut of the bed grid opened by this much.
pub const EXPLODE_GAP: f32 = 0.06;

/// Why no parts were made.
#[derive(Debug, thiserror::Error)]
pub enum PrintError {
    /// The design vector is not one (wrong length, not finite).
    #[error("the design: {0}")]
    Design(String),
    /// The fab crate refused the hull or the options (it says which and by how much).
    #[error(transparent)]
    Fab(#[from] FabError),
    /// Packing the zip failed.
    #[error("packing the zip: {0}")]
    Zip(String),
}

/// A design's parts and their download.
pub struct PrintedParts {
    /// The parts as the fab crate made them.
    pub kit: Kit,
    /// Every file of [`Kit::files`] in one zip.
    pub zip: Vec<u8>,
}

impl PrintedParts {
    /// The parts of the design `params` for `options`.
    pub fn new(params: &[f64], options: &Options) -> Result<PrintedParts, PrintError> {
        check_params(params).map_err(|e| PrintError::Design(e.to_string()))?;
        let hull = ShapeSpace::default().deform(params).map_err(|e| PrintError::Design(e.to_string()))?;
        let kit = fabricate(&hull, options)?;
        let zip = zip_files(&kit.files()).map_err(|e| PrintError::Zip(e.to_string()))?;
        Ok(PrintedParts { kit, zip })
    }

    /// Part `i`'s vertices where it sits in the glider, flat x, y, z (metres, the hull's frame,
    /// as the viewer's hull).
    pub fn positions(&self, i: usize) -> Vec<f32> {
        self.kit.parts[i].assembled.positions.iter().flatten().map(|&c| (c / 1000.0) as f32).collect()
    }

    /// Part `i`'s triangles, flat.
    pub fn triangles(&self, i: usize) -> Vec<u32> {
        self.kit.parts[i].assembled.triangles.iter().flatten().copied().collect()
    }

    /// Where the exploded view moves part `i` (metres, the hull's frame): the top half up,
    /// the bottom down, each cell away from the middle of the grid along x and y, and each
    /// layer of a half away from the seam.
    pub fn explode_offset(&self, i: usize) -> [f32; 3] {
        let part = &self.kit.parts[i];
        let cuts = &self.kit.cells.cuts;
        let from_middle = |axis: usize| part.cell[axis] as f32 - cuts[axis].len() as f32 / 2.0;
        let up = match part.half {
            Half::Top => 1.0,
            Half::Bottom => -1.0,
        };
        [EXPLODE_GAP * from_middle(0), EXPLODE_GAP * from_middle(1), up * EXPLODE_GAP * (1.0 + part.cell[2] as f32)]
    }
}

/// `files` as one deflated zip, in their order.
pub fn zip_files(files: &[(String, Vec<u8>)]) -> zip::result::ZipResult<Vec<u8>> {
    let mut zip = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let options = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
    for (name, bytes) in files {
        zip.start_file(name.as_str(), options)?;
        zip.write_all(bytes)?;
    }
    Ok(zip.finish()?.into_inner())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Read;

    #[test]
    fn the_zip_holds_every_file_byte_for_byte() {
        let files = vec![("a.stl".to_string(), vec![7u8; 5000]), ("parts.json".to_string(), b"{}\n".to_vec())];
        let bytes = zip_files(&files).unwrap();
        let mut archive = zip::ZipArchive::new(std::io::Cursor::new(bytes)).unwrap();
        assert_eq!(archive.len(), 2);
        for (name, want) in &files {
            let mut got = Vec::new();
            archive.by_name(name).unwrap().read_to_end(&mut got).unwrap();
            assert_eq!(&got, want, "{name}");
        }
    }

    #[test]
    fn a_design_that_is_not_one_is_refused_before_any_work() {
        let e = PrintedParts::new(&[0.0; 3], &Options::default()).err().unwrap();
        assert!(matches!(e, PrintError::Design(_)), "{e}");
        let mut nan = vec![0.0; glidewright_hull::PARAMS];
        nan[4] = f64::NAN;
        assert!(matches!(PrintedParts::new(&nan, &Options::default()), Err(PrintError::Design(_))));
    }
}
