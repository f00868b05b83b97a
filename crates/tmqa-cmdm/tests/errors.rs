//! Bad input gives an error saying what is wrong, never a panic; these run without MEPP2's
//! tables (the checks come before the tables are read).

mod common;

use std::path::PathBuf;

use common::{golden, mesh_from_off};
use glam::{Vec2, Vec3};
use tmqa_cmdm::{cmdm, cmdm_visible, vertex_colours, visible_vertices, Error, Options, Visible};
use tmqa_mesh::{Material, Mesh, Texture, Triangle};

fn pair() -> (Mesh, Mesh) {
    (
        mesh_from_off(&golden("noise_reference.off")),
        mesh_from_off(&golden("noise_distorted.off")),
    )
}

fn no_tables() -> Options {
    Options {
        lab2000hl_dir: Some(PathBuf::from("/nonexistent/lab2000hl")),
        ..Options::default()
    }
}

#[test]
fn meshes_without_colour_are_refused() {
    let (r, mut d) = pair();
    d.colors.clear();
    let e = cmdm(&r, &d, &no_tables()).unwrap_err();
    assert!(
        matches!(
            e,
            Error::NoColour {
                mesh: "distorted",
                ..
            }
        ),
        "{e}"
    );
    assert!(
        e.to_string()
            .contains("neither vertex colours nor a textured material"),
        "{e}"
    );
}

#[test]
fn empty_meshes_and_nan_positions_are_refused() {
    let (r, mut d) = pair();
    let empty = Mesh::default();
    assert!(matches!(
        cmdm(&empty, &d, &no_tables()),
        Err(Error::Empty("reference"))
    ));
    d.positions[7].y = f32::NAN;
    let e = cmdm(&r, &d, &no_tables()).unwrap_err();
    assert!(
        matches!(
            e,
            Error::NonFinite {
                mesh: "distorted",
                vertex: 7
            }
        ),
        "{e}"
    );
}

#[test]
fn disjoint_meshes_cannot_be_matched() {
    let (r, mut d) = pair();
    for p in &mut d.positions {
        p.x += 5.0;
    }
    let e = cmdm(&r, &d, &no_tables()).unwrap_err();
    assert!(matches!(e, Error::Unmatched { .. }), "{e}");
    assert!(e.to_string().contains("bounding boxes are disjoint"), "{e}");
}

#[test]
fn a_mesh_on_one_point_has_no_extent() {
    let (r, mut d) = pair();
    for p in &mut d.positions {
        *p = Vec3::ZERO;
    }
    assert!(matches!(
        cmdm(&r, &d, &no_tables()),
        Err(Error::NoExtent { mesh: "distorted" })
    ));
}

#[test]
fn missing_tables_are_named() {
    let (r, d) = pair();
    let e = cmdm(&r, &d, &no_tables()).unwrap_err();
    assert!(matches!(e, Error::Lab2000hl(_)), "{e}");
    assert!(
        e.to_string().contains("/nonexistent/lab2000hl/L_data.h"),
        "{e}"
    );
}

#[test]
fn visibility_flags_must_cover_every_vertex() {
    let (r, d) = pair();
    let short = vec![true; 3];
    let all = vec![true; r.positions.len()];
    let e = cmdm_visible(
        &r,
        &d,
        &no_tables(),
        Visible {
            reference: &all,
            distorted: &short,
        },
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            Error::VisibilityLength {
                mesh: "distorted",
                got: 3,
                ..
            }
        ),
        "{e}"
    );
}

/// A 2 x 2 texture: red, green / blue, white (top row first).
fn textured_quad() -> Mesh {
    let mut image = image::RgbaImage::new(2, 2);
    image.put_pixel(0, 0, image::Rgba([255, 0, 0, 255]));
    image.put_pixel(1, 0, image::Rgba([0, 255, 0, 255]));
    image.put_pixel(0, 1, image::Rgba([0, 0, 255, 255]));
    image.put_pixel(1, 1, image::Rgba([255, 255, 255, 255]));
    let material = Material {
        name: "t".into(),
        diffuse: [1.0; 3],
        texture: Some(Texture {
            path: "t.png".into(),
            image: std::sync::Arc::new(image),
        }),
    };
    Mesh {
        positions: vec![Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y],
        // Texel centres: (0.25, 0.75) is the top-left texel (red), (0.75, 0.25) the
        // bottom-right (white), (0.5, 0.5) the mean of all four.
        uvs: vec![
            Vec2::new(0.25, 0.75),
            Vec2::new(0.75, 0.25),
            Vec2::new(0.5, 0.5),
            Vec2::new(0.25, 0.25),
        ],
        normals: vec![Vec3::Z],
        triangles: vec![
            Triangle {
                position: [0, 1, 2],
                uv: [0, 1, 2],
                normal: [0; 3],
                material: 0,
            },
            // Vertex 0 again with another UV (a seam): its colour is the mean of both wedges.
            Triangle {
                position: [0, 2, 3],
                uv: [3, 2, 3],
                normal: [0; 3],
                material: 0,
            },
        ],
        materials: vec![material],
        ..Default::default()
    }
}

#[test]
fn texture_colours_are_sampled_bilinearly_per_wedge() {
    let c = vertex_colours(&textured_quad()).unwrap();
    let close = |a: [f32; 3], b: [f32; 3]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-3);
    assert!(close(c[1], [1.0, 1.0, 1.0]), "{:?}", c[1]);
    // Vertex 3 at the bottom-left texel: blue.
    assert!(close(c[3], [0.0, 0.0, 1.0]), "{:?}", c[3]);
    // The centre: mean in linear light of red, green, blue, white = (0.5, 0.5, 0.5) linear,
    // 0.7354 in sRGB.
    assert!(close(c[2], [0.7354; 3]), "{:?}", c[2]);
    // Vertex 0: red and blue wedges, (0.5, 0, 0.5) linear.
    assert!(close(c[0], [0.7354, 0.0, 0.7354]), "{:?}", c[0]);
}

#[test]
fn a_front_square_hides_the_one_behind_it() {
    // Two unit squares facing +z (the main view's camera is on +z), one at z = 0.5 in front
    // of one at z = -0.5; the back one is larger, so its corners show around the front one.
    let square = |z: f32, s: f32, base: u32| {
        (
            [
                Vec3::new(-s, -s, z),
                Vec3::new(s, -s, z),
                Vec3::new(s, s, z),
                Vec3::new(-s, s, z),
            ],
            [[base, base + 1, base + 2], [base, base + 2, base + 3]],
        )
    };
    let (front, ft) = square(0.5, 0.5, 0);
    let (back, bt) = square(-0.5, 1.0, 4);
    let mut mesh = Mesh {
        positions: front
            .into_iter()
            .chain(back)
            .chain([Vec3::new(0.0, 0.0, -0.5)])
            .collect(),
        uvs: vec![Vec2::ZERO],
        normals: vec![Vec3::Z],
        materials: vec![Material::flat("m", [1.0; 3])],
        ..Default::default()
    };
    for position in ft.into_iter().chain(bt).chain([[8, 5, 6]]) {
        mesh.triangles.push(Triangle {
            position,
            uv: [0; 3],
            normal: [0; 3],
            material: 0,
        });
    }
    let camera = tmqa_render::Camera::from_reference(&mesh, tmqa_render::View::MAIN);
    let visible = visible_vertices(&mesh, &camera, 650, 550);
    // Front corners and the back square's corners show; the back centre (8) is behind the
    // front square.
    assert_eq!(
        visible,
        vec![true, true, true, true, true, true, true, true, false]
    );
}
