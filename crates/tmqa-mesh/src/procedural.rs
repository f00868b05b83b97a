//! Procedural textured meshes and textures, made in code: test fixtures that need no files,
//! and the built-in model of `tmqa demo`.

use std::f32::consts::{PI, TAU};
use std::path::PathBuf;
use std::sync::Arc;

use glam::{Vec2, Vec3};
use image::{Rgba, RgbaImage};

use crate::{Material, Mesh, Texture, Triangle};

/// Wraps an image as a material's texture; `name` stands in for the file path.
pub fn texture(name: &str, image: RgbaImage) -> Texture {
    Texture {
        path: PathBuf::from(format!("<procedural:{name}>")),
        image: Arc::new(image),
    }
}

/// A UV sphere of `radius` about the origin with `segments` columns and `rings` rows.
///
/// The UV chart is the usual equirectangular one: u runs with longitude, v from the south
/// pole (0) to the north pole (1), and the meridian at u = 0/1 is a real seam (one
/// position, two UVs). `displace(direction) -> radius factor` bends it into other shapes.
pub fn sphere(
    radius: f32,
    segments: u32,
    rings: u32,
    material: Material,
    displace: impl Fn(Vec3) -> f32,
) -> Mesh {
    let mut mesh = Mesh {
        materials: vec![material],
        ..Default::default()
    };
    // Positions: the two poles, then (rings - 1) rows of `segments` vertices.
    let south = 0u32;
    mesh.positions
        .push(Vec3::new(0.0, -radius * displace(-Vec3::Y), 0.0));
    for r in 1..rings {
        let theta = PI * r as f32 / rings as f32; // from the south pole
        for s in 0..segments {
            let phi = TAU * s as f32 / segments as f32;
            let dir = Vec3::new(
                theta.sin() * phi.sin(),
                -theta.cos(),
                theta.sin() * phi.cos(),
            );
            mesh.positions.push(dir * radius * displace(dir));
        }
    }
    let north = mesh.positions.len() as u32;
    mesh.positions
        .push(Vec3::new(0.0, radius * displace(Vec3::Y), 0.0));
    // UVs: a full (segments + 1) x (rings + 1) grid, so the seam column has its own UVs.
    for r in 0..=rings {
        for s in 0..=segments {
            mesh.uvs.push(Vec2::new(
                s as f32 / segments as f32,
                r as f32 / rings as f32,
            ));
        }
    }
    let ring_vertex = |r: u32, s: u32| 1 + (r - 1) * segments + s % segments;
    let uv = |r: u32, s: u32| r * (segments + 1) + s;
    let mut push = |p: [u32; 3], t: [u32; 3]| {
        mesh.triangles.push(Triangle {
            position: p,
            uv: t,
            normal: p,
            material: 0,
        })
    };
    for s in 0..segments {
        push(
            [south, ring_vertex(1, s + 1), ring_vertex(1, s)],
            [uv(0, s), uv(1, s + 1), uv(1, s)],
        );
        for r in 1..rings - 1 {
            let (a, b, c, d) = (
                ring_vertex(r, s),
                ring_vertex(r, s + 1),
                ring_vertex(r + 1, s + 1),
                ring_vertex(r + 1, s),
            );
            let (ta, tb, tc, td) = (uv(r, s), uv(r, s + 1), uv(r + 1, s + 1), uv(r + 1, s));
            push([a, b, c], [ta, tb, tc]);
            push([a, c, d], [ta, tc, td]);
        }
        push(
            [
                ring_vertex(rings - 1, s),
                ring_vertex(rings - 1, s + 1),
                north,
            ],
            [uv(rings - 1, s), uv(rings - 1, s + 1), uv(rings, s)],
        );
    }
    mesh.compute_smooth_normals();
    mesh
}

/// A square in the z = 0 plane, facing +z, from (-half, -half) to (half, half), split into
/// `n` x `n` quads; UV (0, 0) at the bottom-left corner and (1, 1) at the top-right, as in
/// OBJ (v up).
pub fn quad(half: f32, n: u32, material: Material) -> Mesh {
    let mut mesh = Mesh {
        materials: vec![material],
        ..Default::default()
    };
    for j in 0..=n {
        for i in 0..=n {
            let t = Vec2::new(i as f32 / n as f32, j as f32 / n as f32);
            mesh.positions.push(((t * 2.0 - 1.0) * half).extend(0.0));
            mesh.uvs.push(t);
        }
    }
    let id = |i: u32, j: u32| j * (n + 1) + i;
    for j in 0..n {
        for i in 0..n {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            for p in [[a, b, c], [a, c, d]] {
                mesh.triangles.push(Triangle {
                    position: p,
                    uv: p,
                    normal: p,
                    material: 0,
                });
            }
        }
    }
    mesh.compute_smooth_normals();
    mesh
}

/// A black-and-white checkerboard of `cells` x `cells` squares on a `size` x `size` image.
pub fn checker(size: u32, cells: u32) -> RgbaImage {
    RgbaImage::from_fn(size, size, |x, y| {
        let on = (x * cells / size + y * cells / size).is_multiple_of(2);
        let v = if on { 255 } else { 0 };
        Rgba([v, v, v, 255])
    })
}

/// A mid-grey image with one red square in its top-left corner (image row 0, which is
/// v = 1 in OBJ's convention) and one green square in its bottom-right corner.
pub fn marked_corners(size: u32) -> RgbaImage {
    let mark = size / 4;
    RgbaImage::from_fn(size, size, |x, y| {
        if x < mark && y < mark {
            Rgba([255, 0, 0, 255])
        } else if x >= size - mark && y >= size - mark {
            Rgba([0, 255, 0, 255])
        } else {
            Rgba([128, 128, 128, 255])
        }
    })
}

/// The name that stands for [`builtin_pebble`] where a mesh file is expected (the CLI's
/// arguments, the Python package's paths).
pub const BUILTIN_PEBBLE: &str = "builtin:pebble";

/// The built-in model (`builtin:pebble` for `tmqa render` and `tmqa score`, and `tmqa demo`'s
/// source): the pebble with 256 segments, 128 rings (65 024 triangles) and a 1024 x 1024
/// texture.
pub fn builtin_pebble() -> Mesh {
    textured_pebble(256, 128, 1024)
}

/// A lumpy sphere ("pebble") with a colourful texture that has
/// both smooth gradients and sharp detail, so that geometry and texture distortions both
/// show. About 2 x segments x (rings - 1) triangles.
pub fn textured_pebble(segments: u32, rings: u32, texture_size: u32) -> Mesh {
    let image = RgbaImage::from_fn(texture_size, texture_size, |x, y| {
        let (u, v) = (
            x as f32 / texture_size as f32,
            y as f32 / texture_size as f32,
        );
        let stripes = ((u * 24.0 * PI).sin() * (v * 12.0 * PI).sin() > 0.0) as u8;
        let r = (255.0 * (0.5 + 0.5 * (u * TAU).cos())) as u8;
        let g = (255.0 * v) as u8;
        let b = if stripes == 1 { 220 } else { 40 };
        let fine = if (x / 4 + y / 4) % 2 == 0 { 0 } else { 30 };
        Rgba([r.saturating_sub(fine), g.saturating_sub(fine), b, 255])
    });
    let material = Material {
        name: "pebble".into(),
        diffuse: [1.0; 3],
        texture: Some(texture("pebble", image)),
    };
    sphere(1.0, segments, rings, material, pebble_radius)
}

/// The pebble's radius in direction `d`: a sphere with two gentle lumps.
fn pebble_radius(d: Vec3) -> f32 {
    1.0 + 0.12 * (3.0 * d.x).sin() * (2.0 * d.y).cos() + 0.05 * (7.0 * d.z + 2.0 * d.x).sin()
}

/// The pebble's shape with vertex colours instead of a texture (paper section 5.3 validates
/// the metric on vertex-coloured meshes too): an untextured white material, and per vertex a
/// linear colour with smooth hue changes across the surface and sharp bands around it, so
/// that simplification that loses the colours shows. About 2 x segments x (rings - 1)
/// triangles.
pub fn coloured_pebble(segments: u32, rings: u32) -> Mesh {
    let mut mesh = sphere(
        1.0,
        segments,
        rings,
        Material::flat("pebble", [1.0; 3]),
        pebble_radius,
    );
    mesh.colors = mesh
        .positions
        .iter()
        .map(|p| {
            let d = p.normalize_or_zero();
            let band = if (6.0 * d.y + 2.0 * d.x).sin() > 0.0 {
                1.0
            } else {
                0.35
            };
            let hue = Vec3::new(
                0.5 + 0.5 * (3.0 * d.x).cos(),
                0.5 + 0.5 * (2.0 * d.z + 1.0).sin(),
                0.5 + 0.5 * d.y,
            );
            (hue * band).clamp(Vec3::ZERO, Vec3::ONE)
        })
        .collect();
    mesh
}

/// `mesh` with its texture baked into vertex colours: each position takes the colour of
/// the texel (nearest, repeat wrapping, sRGB decoded to linear) at the UV of the first corner
/// that uses it, times its material's diffuse factor, and every material loses its texture.
/// Turns a textured scan into a vertex-coloured one for the tests.
pub fn bake_texture_to_colours(mesh: &Mesh) -> Mesh {
    let mut baked = mesh.clone();
    let mut colours = vec![None; mesh.positions.len()];
    for t in &mesh.triangles {
        let material = &mesh.materials[t.material as usize];
        for c in 0..3 {
            let slot = &mut colours[t.position[c] as usize];
            if slot.is_some() {
                continue;
            }
            let texel = material.texture.as_ref().map_or(Vec3::ONE, |texture| {
                let image = &texture.image;
                let uv = mesh.uvs[t.uv[c] as usize];
                // OBJ's v runs up, image rows down.
                let x = (uv.x.rem_euclid(1.0) * image.width() as f32) as u32;
                let y = ((1.0 - uv.y).rem_euclid(1.0) * image.height() as f32) as u32;
                let p = image.get_pixel(x.min(image.width() - 1), y.min(image.height() - 1));
                Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32)
                    .map(|v| crate::srgb_to_linear(v / 255.0))
            });
            *slot = Some(texel * Vec3::from_array(material.diffuse));
        }
    }
    baked.colors = colours
        .into_iter()
        .map(|c| c.unwrap_or(Vec3::ONE).clamp(Vec3::ZERO, Vec3::ONE))
        .collect();
    for m in &mut baked.materials {
        m.texture = None;
        m.diffuse = [1.0; 3];
    }
    baked
}

/// A textured quad as a glTF file: its JSON (buffer `buffer_uri`, base colour texture
/// `image_uri`) and its 92-byte binary buffer (float positions and UVs, 16-bit indices). The
/// seed of the glTF tests, which edit the JSON to make every kind of broken file.
pub fn quad_gltf(buffer_uri: &str, image_uri: &str) -> (String, Vec<u8>) {
    let mut bin = Vec::with_capacity(92);
    for c in [
        -1.0f32, -1.0, 0.0, 1.0, -1.0, 0.1, 1.0, 1.0, 0.0, -1.0, 1.0, 0.1,
    ] {
        bin.extend(c.to_le_bytes());
    }
    for c in [0.0f32, 1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0] {
        bin.extend(c.to_le_bytes());
    }
    for i in [0u16, 1, 2, 0, 2, 3] {
        bin.extend(i.to_le_bytes());
    }
    let json = format!(
        r#"{{
  "asset": {{"version": "2.0"}},
  "scene": 0,
  "scenes": [{{"nodes": [0]}}],
  "nodes": [{{"mesh": 0}}],
  "meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0, "TEXCOORD_0": 1}}, "indices": 2, "material": 0}}]}}],
  "materials": [{{"pbrMetallicRoughness": {{"baseColorTexture": {{"index": 0}}}}}}],
  "textures": [{{"source": 0}}],
  "images": [{{"uri": "{image_uri}"}}],
  "accessors": [
    {{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [-1.0, -1.0, 0.0], "max": [1.0, 1.0, 0.1]}},
    {{"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC2"}},
    {{"bufferView": 2, "componentType": 5123, "count": 6, "type": "SCALAR"}}
  ],
  "bufferViews": [
    {{"buffer": 0, "byteOffset": 0, "byteLength": 48}},
    {{"buffer": 0, "byteOffset": 48, "byteLength": 32}},
    {{"buffer": 0, "byteOffset": 80, "byteLength": 12}}
  ],
  "buffers": [{{"uri": "{buffer_uri}", "byteLength": 92}}]
}}
"#
    );
    (json, bin)
}

/// A binary glTF (GLB) of a glTF JSON and its binary buffer: the 12-byte header, the JSON
/// chunk padded with spaces and the BIN chunk padded with zeros to 4 bytes (glTF 2.0,
/// chapter 4 "GLB File Format Specification").
pub fn glb(json: &[u8], bin: &[u8]) -> Vec<u8> {
    let (json_padded, bin_padded) = (
        json.len().next_multiple_of(4),
        bin.len().next_multiple_of(4),
    );
    let mut out = Vec::with_capacity(28 + json_padded + bin_padded);
    out.extend(b"glTF");
    out.extend(2u32.to_le_bytes());
    out.extend(((12 + 8 + json_padded + 8 + bin_padded) as u32).to_le_bytes());
    out.extend((json_padded as u32).to_le_bytes());
    out.extend(b"JSON");
    out.extend(json);
    out.resize(out.len() + json_padded - json.len(), b' ');
    out.extend((bin_padded as u32).to_le_bytes());
    out.extend(b"BIN\0");
    out.extend(bin);
    out.resize(out.len() + bin_padded - bin.len(), 0);
    out
}
