//! Which vertices a render shows (paper section 5.4 pools CMDM over the visible vertices of
//! each view): a vertex is visible when it projects inside the image and the segment from it
//! to the eye crosses no triangle of the mesh except those it belongs to.

use glam::{DVec3, Vec3};
use rayon::prelude::*;
use tmqa_mesh::Mesh;
use tmqa_render::Camera;

use crate::bvh::Bvh;

/// One flag per position of `mesh`: whether the render of `mesh` through `camera` at
/// `width` x `height` pixels shows it (positions no triangle uses are not visible). Give the
/// camera the render used (for a stimulus, its reference's: [`Camera::from_reference`]).
/// Back-facing vertices on a closed surface are hidden by the front; on an open surface a
/// vertex seen from behind counts as visible, since the renderer draws both sides.
pub fn visible_vertices(mesh: &Mesh, camera: &Camera, width: u32, height: u32) -> Vec<bool> {
    let world = camera.view_from_object().inverse();
    let eye = world.transform_point3(Vec3::ZERO).as_dvec3();
    let positions: Vec<DVec3> = mesh.positions.iter().map(|p| p.as_dvec3()).collect();
    let tris: Vec<[DVec3; 3]> = mesh
        .triangles
        .iter()
        .map(|t| t.position.map(|i| positions[i as usize]))
        .collect();
    let bvh = Bvh::new(tris);
    let mut used = vec![false; positions.len()];
    for t in &mesh.triangles {
        for &i in &t.position {
            used[i as usize] = true;
        }
    }
    (0..positions.len())
        .into_par_iter()
        .map(|v| {
            if !used[v] {
                return false;
            }
            let px = camera.pixel_of(mesh.positions[v], width, height);
            let inside = px.is_finite()
                && (0.0..=width as f32).contains(&px.x)
                && (0.0..=height as f32).contains(&px.y);
            if !inside {
                return false;
            }
            let from = positions[v];
            let dir = eye - from;
            let touches = |t: u32| mesh.triangles[t as usize].position.contains(&(v as u32));
            // A triangle through another vertex at the same place (a colour or UV seam kept as
            // separate positions) meets the segment at its start: skip the first 1e-7 of it.
            !bvh.segment_hits(from, dir, (1e-7, 1.0), touches)
        })
        .collect()
}
