//! Headless rendering of textured meshes under the paper's viewing conditions.
//!
//! wgpu on Vulkan (Mesa's Lavapipe on a CPU-only machine), falling back to the GL backend.
//! Every image is rendered with a [`Camera`] taken from a *reference* mesh: the reference is
//! centred and scaled to its bounding sphere, and a stimulus rendered with the same camera
//! lines up with it pixel for pixel. The shading is Lambertian with one directional light
//! from the top right, a light-grey background and no shadows ([`Conditions`] documents the
//! exact values); textures are sampled trilinearly through a full mip chain.

mod camera;
mod conditions;
mod error;
mod gpu_mesh;
mod mipmap;
mod renderer;
pub mod video;

pub use camera::{Camera, Normalization, View};
pub use conditions::{Conditions, Mode, CONDITIONS};
pub use error::RenderError;
pub use gpu_mesh::GpuMesh;
pub use renderer::{AdapterInfo, Renderer};
pub use video::{render_turntable, VideoEncoder};
