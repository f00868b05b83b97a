//! Headless rendering of textured meshes under the paper's viewing conditions.
//!
//! wgpu on Vulkan (Mesa's Lavapipe on a CPU-only machine), falling back to the GL backend.
//! Every image is rendered with a [`Camera`] taken from a *reference* mesh: the reference is
//! centred and scaled to its bounding sphere, and a stimulus rendered with the same camera
//! lines up with it pixel for pixel. The shading is Lambertian with one directional light
//! from the top right, a light-grey background and no shadows ([`Conditions`] documents the
//! exact values); textures are sampled trilinearly through a full mip chain. [`Lighting`]
//! moves, dims or replaces the light and sets a glossy or metallic material instead (the
//! paper's section 5.5; `docs/lighting.md`).

mod camera;
mod conditions;
mod error;
mod gpu_mesh;
mod lighting;
mod mipmap;
mod renderer;
pub mod video;

pub use camera::{Camera, Normalization, View};
pub use conditions::{Conditions, Mode, CONDITIONS};
pub use error::RenderError;
pub use gpu_mesh::GpuMesh;
pub use lighting::{
    Light, Lighting, Spot, Surface, CANONICAL_LIGHT_PITCH_DEGREES, CANONICAL_LIGHT_YAW_DEGREES,
    MIN_ROUGHNESS, SPOT_ANGLE_DEGREES, SPOT_FALLOFF,
};
pub use renderer::{AdapterInfo, Renderer};
pub use video::{render_turntable, VideoEncoder};
