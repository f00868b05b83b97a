//! The textured triangle mesh shared by every tmqa crate, and its file I/O.
//!
//! A [`Mesh`] keeps separate index streams for positions, texture coordinates and normals,
//! exactly like OBJ's `v/vt/vn`, so that UV seams (one position, several UVs) survive
//! loading, simplification and writing. Materials carry a diffuse texture (`map_Kd`) or a
//! flat `Kd` colour. Everything that reads or writes files reports errors that name the file.

mod atomic;
mod error;
mod model;
mod obj;
pub mod procedural;

pub use atomic::{atomic_write, atomic_write_bytes};
pub use error::MeshError;
pub use model::{Bounds, Material, Mesh, Texture, Triangle};
pub use obj::{load_obj, write_obj, LoadOptions, MissingTexture};
