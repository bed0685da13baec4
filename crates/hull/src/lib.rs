//! The hull shape space of Glidewright: everything that turns a design vector into a hull mesh.
//!
//! Owns the rest ellipsoid ([`Ellipsoid`]), the deformation cage and the versioned layout of
//! the design vector ([`cage`]), mean value coordinates ([`mvc`]), the [`ShapeSpace`] that
//! combines them, the fitted base shapes and their convex hull ([`library`]), hull validity
//! ([`validity`]), measures ([`Measures`]) and the STL/OBJ formats ([`formats`]) as bytes.
//!
//! **Invariant:** no IO, no threads, no native-only dependencies: this crate compiles to
//! wasm32 and runs in the browser exactly as in the lab. It may depend on serde / serde_json,
//! rand (with rand_chacha and rand_distr, seeded: samples are reproducible) and thiserror only.
//!
//! The key design choice: the hull is *linear* in the design vector. Deformed vertices are a
//! fixed matrix (mean value coordinates of the rest vertices in the cage, computed once) times
//! the handle positions, so convex combinations of designs are convex combinations of meshes,
//! morphs are exact, and a drag of one handle costs one vector update.
//!
//! ```
//! use glidewright_hull::{ShapeSpace, PARAMS};
//! let space = ShapeSpace::default();
//! let mesh = space.deform(&vec![0.0; PARAMS]).unwrap();
//! assert!((mesh.measures().length - 1.1).abs() < 1e-6);
//! ```

pub mod cage;
pub mod ellipsoid;
pub mod features;
pub mod formats;
pub mod library;
pub mod mesh;
pub mod mvc;
pub mod space;
pub mod validity;

pub use cage::{Cage, LAYOUT_VERSION, PARAMS};
pub use ellipsoid::Ellipsoid;
pub use features::{features, FeatureSpace, FEATURES, FEATURE_NAMES};
pub use library::{BaseShape, ConvexHull, Library, LibraryError};
pub use mesh::{Measures, References, TriMesh, Vec3};
pub use space::{check_params, DesignError, ShapeSpace};
