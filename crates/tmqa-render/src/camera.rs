use glam::{Mat4, Vec3};
use serde::Serialize;
use tmqa_conditions::viewing::{MAIN_VIEW_PITCH_DEGREES, MAIN_VIEW_YAW_DEGREES};
use tmqa_mesh::Mesh;

use crate::CONDITIONS;

/// The similarity transform that centres a reference on its bounding-box centre and scales
/// its bounding sphere to radius 1. Stimuli are rendered with their reference's
/// normalisation, never their own, so that a distortion that changes the bounds (a scaled
/// copy, a simplification that trims a tip) shows as the change it is.
///
/// `center` and `radius` are in units of 2^`exponent` ([`Mesh::position_exponent`]: 0 for
/// every real model; a model at 3e38 or 1e-44 is measured after an exact power-of-two
/// rescale, since its own bounds overflow or underflow f32).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Normalization {
    pub center: [f32; 3],
    pub radius: f32,
    pub exponent: i32,
}

impl Normalization {
    pub fn of(mesh: &Mesh) -> Self {
        let exponent = mesh.position_exponent();
        let b = if exponent == 0 {
            mesh.bounds()
        } else {
            mesh.with_positions_scaled(-exponent).bounds()
        };
        let radius = if b.radius > 0.0 && b.radius.is_finite() {
            b.radius
        } else {
            1.0
        };
        Normalization {
            center: b.center.to_array(),
            radius,
            exponent,
        }
    }

    /// Object space to the normalised space, for positions given in units of
    /// 2^`positions_exponent` (the rescale the renderer applied to the mesh it draws).
    pub fn matrix_for(&self, positions_exponent: i32) -> Mat4 {
        let normalize = Mat4::from_scale(Vec3::splat(1.0 / self.radius))
            * Mat4::from_translation(-Vec3::from(self.center));
        match positions_exponent - self.exponent {
            0 => normalize,
            shift => normalize * Mat4::from_scale(Vec3::splat(2f32.powi(shift))),
        }
    }

    pub fn matrix(&self) -> Mat4 {
        self.matrix_for(0)
    }
}

/// A viewpoint on an orbit around the normalised object, y up. Yaw 0, pitch 0 looks along
/// -z (the camera on +z): the OBJ front view, which is the main view by default.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct View {
    pub yaw_degrees: f32,
    pub pitch_degrees: f32,
}

impl View {
    pub const MAIN: View = View {
        yaw_degrees: MAIN_VIEW_YAW_DEGREES,
        pitch_degrees: MAIN_VIEW_PITCH_DEGREES,
    };

    /// `n` views regularly placed around the vertical axis, starting at `self` (n = 4 gives
    /// the paper's view-independent set of cameras).
    pub fn around(self, n: u32) -> Vec<View> {
        (0..n)
            .map(|k| View {
                yaw_degrees: self.yaw_degrees + 360.0 * k as f32 / n as f32,
                ..self
            })
            .collect()
    }
}

/// Everything needed to place a mesh on screen: the reference's normalisation and a view.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Camera {
    pub normalization: Normalization,
    pub view: View,
    pub fov_y_degrees: f32,
    /// Distance from the eye to the centre of the normalised object.
    pub distance: f32,
}

impl Camera {
    /// The camera for `reference` seen from `view`; use it for the reference and for every
    /// stimulus made from it.
    pub fn from_reference(reference: &Mesh, view: View) -> Self {
        Self::new(Normalization::of(reference), view)
    }

    pub fn new(normalization: Normalization, view: View) -> Self {
        Camera {
            normalization,
            view,
            fov_y_degrees: CONDITIONS.fov_y_degrees,
            distance: Self::orbit_distance(),
        }
    }

    /// The eye's distance from the normalised object's centre, the same for every camera.
    pub fn orbit_distance() -> f32 {
        let half_fov = (CONDITIONS.fov_y_degrees.to_radians()) * 0.5;
        // A unit sphere at distance d subtends asin(1/d); make it fill `sphere_fill` of the
        // vertical field of view.
        1.0 / (half_fov * CONDITIONS.sphere_fill).sin()
    }

    pub fn with_view(self, view: View) -> Self {
        Camera { view, ..self }
    }

    pub fn eye(&self) -> Vec3 {
        let yaw = self.view.yaw_degrees.to_radians();
        let pitch = self.view.pitch_degrees.clamp(-89.0, 89.0).to_radians();
        self.distance
            * Vec3::new(
                pitch.cos() * yaw.sin(),
                pitch.sin(),
                pitch.cos() * yaw.cos(),
            )
    }

    /// Object space to camera space (the normalisation, then the look-at).
    pub fn view_from_object(&self) -> Mat4 {
        self.view_from_scaled_object(0)
    }

    /// [`Camera::view_from_object`] for positions in units of 2^`positions_exponent`.
    pub(crate) fn view_from_scaled_object(&self, positions_exponent: i32) -> Mat4 {
        glam::camera::rh::view::look_at_mat4(self.eye(), Vec3::ZERO, Vec3::Y)
            * self.normalization.matrix_for(positions_exponent)
    }

    /// Where the object-space point `p` lands in a `width` x `height` image, in pixels from
    /// the top-left corner (pixel centres at half-integers).
    pub fn pixel_of(&self, p: Vec3, width: u32, height: u32) -> glam::Vec2 {
        let clip = self.clip_from_view(width as f32 / height as f32)
            * self.view_from_object()
            * p.extend(1.0);
        let ndc = clip.truncate() / clip.w;
        glam::Vec2::new(
            (ndc.x + 1.0) * 0.5 * width as f32,
            (1.0 - ndc.y) * 0.5 * height as f32,
        )
    }

    /// Camera space to clip space (wgpu's 0..1 depth). The clip planes leave room for a
    /// stimulus up to twice the reference's size.
    pub fn clip_from_view(&self, aspect: f32) -> Mat4 {
        let near = (self.distance - 2.5).max(0.05);
        // wgpu's NDC is DirectX's: y up, depth in [0, 1].
        glam::camera::rh::proj::directx::perspective(
            self.fov_y_degrees.to_radians(),
            aspect,
            near,
            self.distance + 2.5,
        )
    }
}
