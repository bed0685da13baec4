//! The designer's state, independent of the browser.

use glidewright_hull::{Library, LibraryError, Measures, ShapeSpace, TriMesh};

/// What the page shows: a library of base shapes and the selected design.
pub struct App {
    space: ShapeSpace,
    library: Library,
    selected: usize,
    mesh: TriMesh,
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

impl App {
    /// The designer on the shipped library, showing its first shape.
    pub fn new() -> Result<App, LibraryError> {
        let library = Library::shipped()?;
        let space = ShapeSpace::default();
        let mesh = space.deform_unchecked(&library.shapes[0].params);
        Ok(App {
            space,
            library,
            selected: 0,
            mesh,
        })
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
        self.selected = i;
        self.mesh = self
            .space
            .deform(&self.library.shapes[i].params)
            .map_err(|e| e.to_string())?;
        Ok(())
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
}
