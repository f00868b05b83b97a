//! Renderer tests on procedural scenes whose images are known.

use glam::{Vec2, Vec3};
use tmqa_mesh::{procedural, Material, Mesh};
use tmqa_render::{
    Camera, Light, Lighting, Mode, Renderer, Spot, Surface, View, CONDITIONS, SPOT_FALLOFF,
};

const W: u32 = tmqa_conditions::contract::RENDER_WIDTH;
const H: u32 = tmqa_conditions::contract::RENDER_HEIGHT;

fn srgb_to_linear(v: u8) -> f32 {
    let c = v as f32 / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

fn renderer() -> Renderer {
    Renderer::new()
        .expect("a Vulkan (Lavapipe) or GL adapter; apt-get install libvulkan1 mesa-vulkan-drivers")
}

fn render(
    r: &Renderer,
    mesh: &Mesh,
    camera: &Camera,
    mode: Mode,
    w: u32,
    h: u32,
) -> image::RgbImage {
    r.render(&r.upload(mesh).unwrap(), camera, mode, w, h)
        .unwrap()
}

fn textured_quad(image: image::RgbaImage) -> Mesh {
    let material = Material {
        name: "tex".into(),
        diffuse: [1.0; 3],
        texture: Some(procedural::texture("tex", image)),
    };
    procedural::quad(1.0, 4, material)
}

/// A pixel of a sphere render whose ray meets the sphere away from its silhouette.
struct SpherePixel {
    at: (u32, u32),
    /// The pixel, linear RGB.
    linear: [f32; 3],
    /// Where the pixel's ray meets the sphere, camera space (the eye at the origin).
    point: Vec3,
    /// The sphere's analytic normal there.
    normal: Vec3,
}

/// A sphere of radius 2 (the reference, normalised to radius 1) in the main view.
fn test_sphere(albedo: [f32; 3]) -> (Mesh, Camera) {
    let sphere = procedural::sphere(2.0, 256, 128, Material::flat("s", albedo), |_| 1.0);
    let camera = Camera::from_reference(&sphere, View::MAIN);
    assert!((camera.normalization.radius - 2.0).abs() < 1e-4);
    (sphere, camera)
}

/// Every 25th pixel of `image`, a render of [`test_sphere`] seen by `camera`, whose ray meets
/// the sphere; pixels well outside the sphere must be the background.
fn sphere_pixels(image: &image::RgbImage, camera: &Camera) -> Vec<SpherePixel> {
    let tan = (camera.fov_y_degrees.to_radians() * 0.5).tan();
    let aspect = W as f32 / H as f32;
    let centre = Vec3::new(0.0, 0.0, -camera.distance);
    let mut out = Vec::new();
    for py in (5..H).step_by(25) {
        for px in (5..W).step_by(25) {
            let x = (2.0 * (px as f32 + 0.5) / W as f32 - 1.0) * tan * aspect;
            let y = (1.0 - 2.0 * (py as f32 + 0.5) / H as f32) * tan;
            let dir = Vec3::new(x, y, -1.0).normalize();
            // Ray from the eye (origin of camera space) against the unit sphere.
            let b = dir.dot(centre);
            let disc = b * b - (centre.length_squared() - 1.0);
            let pixel = image.get_pixel(px, py).0;
            if disc < 0.0 {
                if disc < -0.05 {
                    assert_eq!(
                        pixel, CONDITIONS.background_srgb,
                        "background at ({px}, {py})"
                    );
                }
                continue;
            }
            let point = dir * (b - disc.sqrt());
            let normal = (point - centre).normalize();
            // Stay away from the silhouette, where MSAA mixes in the background.
            if normal.dot(-dir) < 0.2 {
                continue;
            }
            out.push(SpherePixel {
                at: (px, py),
                linear: pixel.map(srgb_to_linear),
                point,
                normal,
            });
        }
    }
    assert!(out.len() > 150, "only {} pixels on the sphere", out.len());
    out
}

/// Renders [`test_sphere`] of `albedo` under `lighting` and checks every sampled pixel
/// against `expected` (linear RGB of a pixel, before the 8-bit target clips it at 1) within
/// `tolerance`; returns the pixels.
fn check_sphere(
    albedo: [f32; 3],
    lighting: Lighting,
    tolerance: f32,
    expected: impl Fn(&SpherePixel) -> Vec3,
) -> Vec<SpherePixel> {
    let r = renderer().with_lighting(lighting).unwrap();
    let (sphere, camera) = test_sphere(albedo);
    let image = render(&r, &sphere, &camera, Mode::Full, W, H);
    let pixels = sphere_pixels(&image, &camera);
    let mut worst = 0.0f32;
    for p in &pixels {
        let want = expected(p).min(Vec3::ONE);
        for c in 0..3 {
            let error = (p.linear[c] - want[c]).abs();
            worst = worst.max(error);
            assert!(
                error < tolerance,
                "{lighting:?}: pixel {:?} channel {c}: got {}, expected {}",
                p.at,
                p.linear[c],
                want[c]
            );
        }
    }
    println!(
        "{} sphere pixels within {worst:.4} (linear) of the formula",
        pixels.len()
    );
    pixels
}

/// albedo x (ambient + e x max(0, n.l)): the Lambertian shading with the light's diffuse
/// factor `e`.
fn lambert(albedo: Vec3, e: f32, n: Vec3, l: Vec3) -> Vec3 {
    albedo * (CONDITIONS.ambient + e * n.dot(l).max(0.0))
}

/// A white sphere: every pixel's intensity must be ambient + diffuse x cos(n, l), with n the
/// analytic normal where the pixel's ray meets the sphere.
#[test]
fn sphere_intensity_matches_lambert() {
    let light = Vec3::from(CONDITIONS.light_direction_view);
    check_sphere([0.5; 3], Lighting::CANONICAL, 0.01, |p| {
        lambert(Vec3::splat(0.5), CONDITIONS.diffuse, p.normal, light)
    });
}

/// A directional light at yaw -90, pitch 0 lights the sphere from the left, l = (-1, 0, 0):
/// the formula holds and the right half gets the ambient term only.
#[test]
fn light_from_the_left_darkens_the_right_side() {
    let left = Lighting {
        light: Light::Directional {
            yaw_degrees: -90.0,
            pitch_degrees: 0.0,
        },
        ..Lighting::CANONICAL
    };
    let pixels = check_sphere([0.5; 3], left, 0.01, |p| {
        lambert(Vec3::splat(0.5), CONDITIONS.diffuse, p.normal, -Vec3::X)
    });
    let right: Vec<f32> = pixels
        .iter()
        .filter(|p| p.normal.x > 0.05)
        .map(|p| p.linear[0])
        .collect();
    assert!(right.len() > 50);
    for value in right {
        assert!((value - 0.5 * CONDITIONS.ambient).abs() < 0.01, "{value}");
    }
}

/// Intensity 0.5 halves the diffuse term and keeps the ambient one.
#[test]
fn dimmed_light_halves_the_diffuse_term() {
    let dimmed = Lighting {
        intensity: 0.5,
        ..Lighting::CANONICAL
    };
    let light = Vec3::from(CONDITIONS.light_direction_view);
    check_sphere([0.8; 3], dimmed, 0.01, |p| {
        lambert(Vec3::splat(0.8), 0.5 * CONDITIONS.diffuse, p.normal, light)
    });
}

/// glTF 2.0's metallic-roughness BRDF (specification, Appendix B) under a light of diffuse
/// factor `e` from `l`, written here independently of the shader, with the ambient term of
/// docs/lighting.md.
fn metallic_roughness(albedo: Vec3, surface: Surface, e: f32, n: Vec3, l: Vec3, v: Vec3) -> Vec3 {
    let Surface::MetallicRoughness {
        roughness,
        metallic,
    } = surface
    else {
        panic!("not a metallic-roughness surface")
    };
    let c_diff = albedo * (1.0 - metallic);
    let f0 = Vec3::splat(0.04) * (1.0 - metallic) + albedo * metallic;
    let a2 = roughness.powi(4);
    let h = (l + v).normalize();
    let (nl, nv, nh, vh) = (
        n.dot(l).max(0.0),
        n.dot(v),
        n.dot(h).max(0.0),
        v.dot(h).max(0.0),
    );
    let f = f0 + (Vec3::ONE - f0) * (1.0 - vh).powi(5);
    let d = a2 / (std::f32::consts::PI * (nh * nh * (a2 - 1.0) + 1.0).powi(2));
    let vis = 1.0
        / ((nl + (a2 + (1.0 - a2) * nl * nl).sqrt()) * (nv + (a2 + (1.0 - a2) * nv * nv).sqrt()));
    let brdf_pi = (Vec3::ONE - f) * c_diff + std::f32::consts::PI * f * d * vis;
    CONDITIONS.ambient * (c_diff + f0) + e * nl * brdf_pi
}

/// Where the highlight of a directional light `l` sits on the unit sphere centred at
/// (0, 0, -distance): the point whose normal is the half-vector of `l` and the direction to
/// the eye (a fixed point, found by iterating from the sphere's front).
fn highlight_point(l: Vec3, distance: f32) -> Vec3 {
    let centre = Vec3::new(0.0, 0.0, -distance);
    let mut point = centre + Vec3::Z;
    for _ in 0..50 {
        point = centre + (l + (-point).normalize()).normalize();
    }
    point
}

/// The pixel of a camera-space point.
fn pixel_of_view_point(camera: &Camera, p: Vec3) -> (f32, f32) {
    let tan = (camera.fov_y_degrees.to_radians() * 0.5).tan();
    let aspect = W as f32 / H as f32;
    let (x, y) = (p.x / -p.z / (tan * aspect), p.y / -p.z / tan);
    ((x + 1.0) * 0.5 * W as f32, (1.0 - y) * 0.5 * H as f32)
}

/// The paper's glossy material (roughness 0.2, metallic 0): every pixel follows the BRDF, and
/// the highlight (the pixels the 8-bit target saturates) is centred where the half-vector
/// formula puts it.
#[test]
fn glossy_sphere_follows_the_brdf_with_the_highlight_at_the_half_vector() {
    let glossy = Lighting {
        surface: Surface::GLOSSY,
        ..Lighting::CANONICAL
    };
    let light = Vec3::from(CONDITIONS.light_direction_view);
    let albedo = Vec3::splat(0.3);
    // The interpolated normals of the 256 x 128 sphere move a sharp highlight by a little.
    check_sphere(albedo.into(), glossy, 0.03, |p| {
        metallic_roughness(
            albedo,
            Surface::GLOSSY,
            CONDITIONS.diffuse,
            p.normal,
            light,
            (-p.point).normalize(),
        )
    });
    let r = renderer().with_lighting(glossy).unwrap();
    let (sphere, camera) = test_sphere(albedo.into());
    let image = render(&r, &sphere, &camera, Mode::Full, W, H);
    let saturated: Vec<(f32, f32)> = image
        .enumerate_pixels()
        .filter(|(_, _, p)| p.0 == [255; 3])
        .map(|(x, y, _)| (x as f32 + 0.5, y as f32 + 0.5))
        .collect();
    assert!(saturated.len() > 20, "{} saturated pixels", saturated.len());
    let n = saturated.len() as f32;
    let centroid = (
        saturated.iter().map(|p| p.0).sum::<f32>() / n,
        saturated.iter().map(|p| p.1).sum::<f32>() / n,
    );
    let want = pixel_of_view_point(&camera, highlight_point(light, camera.distance));
    let off = ((centroid.0 - want.0).powi(2) + (centroid.1 - want.1).powi(2)).sqrt();
    assert!(
        off < 6.0,
        "highlight centred at {centroid:?}, the half-vector puts it at {want:?}"
    );
    // It is on the upper right, towards the light.
    assert!(want.0 > W as f32 / 2.0 + 50.0 && want.1 < H as f32 / 2.0 - 50.0);
}

/// The specular reflection of a metal takes the albedo's colour (F0 = albedo), a dielectric's
/// stays white (F0 = 0.04): on a red sphere under a dim light (so that nothing clips), the
/// highlight's excess over the ambient and diffuse terms is red for the paper's metallic
/// material and grey for a dielectric of the same roughness; both follow the BRDF.
#[test]
fn metallic_tints_the_specular_by_the_albedo() {
    let albedo = Vec3::new(0.8, 0.1, 0.1);
    let light = Vec3::from(CONDITIONS.light_direction_view);
    let dielectric = Surface::MetallicRoughness {
        roughness: 0.4,
        metallic: 0.0,
    };
    let mut excess_ratio = Vec::new();
    for surface in [Surface::METALLIC, dielectric] {
        let lighting = Lighting {
            intensity: 0.1,
            surface,
            ..Lighting::CANONICAL
        };
        let e = 0.1 * CONDITIONS.diffuse;
        let pixels = check_sphere(albedo.into(), lighting, 0.02, |p| {
            metallic_roughness(albedo, surface, e, p.normal, light, (-p.point).normalize())
        });
        // The sampled pixel nearest the highlight, and its specular excess.
        let (_, camera) = test_sphere(albedo.into());
        let h = highlight_point(light, camera.distance);
        let p = pixels
            .iter()
            .min_by(|a, b| a.point.distance(h).total_cmp(&b.point.distance(h)))
            .unwrap();
        let Surface::MetallicRoughness { metallic, .. } = surface else {
            unreachable!()
        };
        let c_diff = albedo * (1.0 - metallic);
        let f0 = Vec3::splat(0.04) * (1.0 - metallic) + albedo * metallic;
        let without_specular = CONDITIONS.ambient * (c_diff + f0)
            + e * p.normal.dot(light) * (Vec3::ONE - f0) * c_diff;
        let excess = Vec3::from(p.linear) - without_specular;
        assert!(excess.x > 0.02, "{surface:?}: no highlight ({excess})");
        excess_ratio.push(excess.x / excess.y);
    }
    assert!(
        excess_ratio[0] > 4.0,
        "metallic highlight red/green {}",
        excess_ratio[0]
    );
    assert!(
        (0.7..1.4).contains(&excess_ratio[1]),
        "dielectric highlight red/green {}",
        excess_ratio[1]
    );
}

/// A spot light at the eye (the default place), aimed at the centre with an 8 degree cone
/// fading over its outer half (the default 15 degrees reaches the outline of the sphere,
/// which subtends 15 degrees from the eye): the formula of docs/lighting.md holds; the
/// sphere's front point (at the nearest distance, n.l = 1) gets the canonical light's full
/// irradiance and pixels more than 8 degrees off the axis only the ambient term.
#[test]
fn spot_light_lights_the_middle_and_fades_at_the_cone() {
    let angle = 8.0f32;
    let spot = Spot {
        position: None,
        angle_degrees: angle,
        falloff: SPOT_FALLOFF,
    };
    let lighting = Lighting {
        light: Light::Spot(spot),
        ..Lighting::CANONICAL
    };
    let (_, camera) = test_sphere([0.5; 3]);
    let near = camera.distance - 1.0;
    let (cos_outer, cos_inner) = (
        angle.to_radians().cos(),
        (angle * (1.0 - SPOT_FALLOFF)).to_radians().cos(),
    );
    let pixels = check_sphere([0.5; 3], lighting, 0.01, |p| {
        let d = p.point.length();
        let l = -p.point / d;
        let cone = ((l.dot(Vec3::Z) - cos_outer) / (cos_inner - cos_outer)).clamp(0.0, 1.0);
        let e = CONDITIONS.diffuse * cone * cone * near * near / (d * d);
        lambert(Vec3::splat(0.5), e, p.normal, l)
    });
    let front = pixels
        .iter()
        .min_by(|a, b| a.point.length().total_cmp(&b.point.length()))
        .unwrap();
    assert!(
        (front.linear[0] - 0.5).abs() < 0.01,
        "front {:?}",
        front.linear
    );
    let outside: Vec<_> = pixels
        .iter()
        .filter(|p| (-p.point.normalize()).dot(Vec3::Z) < cos_outer - 0.001)
        .collect();
    assert!(outside.len() > 20);
    for p in outside {
        assert!((p.linear[0] - 0.5 * CONDITIONS.ambient).abs() < 0.01);
    }
}

/// The texel at image row 0, column 0 (v = 1, u = 0 in OBJ terms) must land on the quad's
/// top-left corner: no V flip, no mirror.
#[test]
fn texture_lands_unflipped() {
    let r = renderer();
    let quad = textured_quad(procedural::marked_corners(256));
    let camera = Camera::from_reference(&quad, View::MAIN);
    let image = render(&r, &quad, &camera, Mode::Albedo, W, H);
    let at = |x: f32, y: f32| {
        let p = camera.pixel_of(Vec3::new(x, y, 0.0), W, H);
        image.get_pixel(p.x as u32, p.y as u32).0
    };
    assert_eq!(at(-0.85, 0.85), [255, 0, 0], "top-left corner is red");
    assert_eq!(at(0.85, -0.85), [0, 255, 0], "bottom-right corner is green");
    assert_eq!(at(0.85, 0.85), [128, 128, 128], "top-right corner is grey");
    assert_eq!(
        at(-0.85, -0.85),
        [128, 128, 128],
        "bottom-left corner is grey"
    );
}

/// Vertex colours multiply the texture in linear light (glTF's base colour times COLOR_0) and
/// interpolate across faces: on a quad whose colours run from black (x = -1) to
/// (1, 0.5, 0.25) (x = 1), over a grey texture of sRGB 128, the albedo at x is the texel times
/// the colour at (x + 1) / 2; the full render is that albedo shaded; a mesh without colours
/// shows the texture alone.
#[test]
fn vertex_colours_multiply_the_texture_and_interpolate() {
    let r = renderer();
    let grey = image::RgbaImage::from_pixel(8, 8, image::Rgba([128, 128, 128, 255]));
    let mut quad = textured_quad(grey);
    let end = Vec3::new(1.0, 0.5, 0.25);
    quad.colors = quad
        .positions
        .iter()
        .map(|p| end * (p.x + 1.0) / 2.0)
        .collect();
    let camera = Camera::from_reference(&quad, View::MAIN);
    let albedo = render(&r, &quad, &camera, Mode::Albedo, W, H);
    let texel = srgb_to_linear(128);
    for x in [-0.8f32, -0.3, 0.0, 0.4, 0.8] {
        let p = camera.pixel_of(Vec3::new(x, 0.1, 0.0), W, H);
        let got = albedo.get_pixel(p.x as u32, p.y as u32).0;
        for c in 0..3 {
            let expected = texel * end[c] * (x + 1.0) / 2.0;
            assert!(
                (srgb_to_linear(got[c]) - expected).abs() < 0.004 + 0.02 * expected,
                "x {x} channel {c}: {} vs {expected}",
                srgb_to_linear(got[c])
            );
        }
    }
    let mut plain = quad.clone();
    plain.colors.clear();
    let plain_albedo = render(&r, &plain, &camera, Mode::Albedo, W, H);
    let centre = camera.pixel_of(Vec3::new(0.0, 0.1, 0.0), W, H);
    assert_eq!(
        plain_albedo.get_pixel(centre.x as u32, centre.y as u32).0,
        [128; 3]
    );
    // Shading mode ignores the colours, like the texture.
    let shading = render(&r, &quad, &camera, Mode::Shading, W, H);
    let plain_shading = render(&r, &plain, &camera, Mode::Shading, W, H);
    assert_eq!(shading, plain_shading);
}

/// A fine checker seen minified must be filtered through the mip chain to the grey of its
/// average (50% linear, sRGB 188), not alias into black and white.
#[test]
fn minified_checker_averages_to_grey() {
    let r = renderer();
    let quad = textured_quad(procedural::checker(1024, 512));
    let camera = Camera::from_reference(&quad, View::MAIN);
    let (w, h) = (80, 80);
    let image = render(&r, &quad, &camera, Mode::Albedo, w, h);
    let lo = camera.pixel_of(Vec3::new(-0.6, 0.6, 0.0), w, h);
    let hi = camera.pixel_of(Vec3::new(0.6, -0.6, 0.0), w, h);
    let mut values = Vec::new();
    for y in lo.y as u32..hi.y as u32 {
        for x in lo.x as u32..hi.x as u32 {
            values.push(image.get_pixel(x, y).0[0] as f32);
        }
    }
    let mean = values.iter().sum::<f32>() / values.len() as f32;
    let sd = (values.iter().map(|v| (v - mean).powi(2)).sum::<f32>() / values.len() as f32).sqrt();
    println!(
        "minified checker over {} px: mean {mean:.1}, sd {sd:.2}",
        values.len()
    );
    assert!(values.len() > 500);
    assert!(
        (mean - 188.0).abs() < 4.0,
        "mean {mean} is not the linear-light grey 188"
    );
    assert!(sd < 3.0, "sd {sd}: aliasing");
}

#[test]
fn rendering_is_deterministic() {
    let pebble = procedural::textured_pebble(96, 48, 256);
    let camera = Camera::from_reference(
        &pebble,
        View {
            yaw_degrees: 30.0,
            pitch_degrees: 20.0,
        },
    );
    let first = render(&renderer(), &pebble, &camera, Mode::Full, W, H);
    let r = renderer();
    let gpu = r.upload(&pebble).unwrap();
    for _ in 0..3 {
        assert!(
            first == r.render(&gpu, &camera, Mode::Full, W, H).unwrap(),
            "renders differ"
        );
    }
}

/// A stimulus with the reference's geometry renders identically with the reference camera; a
/// scaled copy keeps the reference's normalisation and so appears bigger.
#[test]
fn reference_camera_aligns_stimuli() {
    let r = renderer();
    let reference = procedural::textured_pebble(96, 48, 256);
    let camera = Camera::from_reference(&reference, View::MAIN);
    let ref_image = render(&r, &reference, &camera, Mode::Full, W, H);

    let mut same = reference.clone();
    same.materials[0].texture = Some(procedural::texture(
        "copy",
        (*reference.materials[0].texture.as_ref().unwrap().image).clone(),
    ));
    assert!(
        ref_image
            == render(
                &r,
                &same,
                &Camera::from_reference(&reference, View::MAIN),
                Mode::Full,
                W,
                H
            )
    );

    let mut scaled = reference.clone();
    for p in &mut scaled.positions {
        *p *= 1.2;
    }
    let coverage =
        |image: &image::RgbImage| image.pixels().filter(|p| p.0[0] == 255).count() as f32;
    let ref_mask = render(&r, &reference, &camera, Mode::Mask, W, H);
    let scaled_mask = render(&r, &scaled, &camera, Mode::Mask, W, H);
    let ratio = coverage(&scaled_mask) / coverage(&ref_mask);
    // Under perspective a sphere of radius s at distance d spans tan(asin(s / d)): 1.2x the
    // size covers about 1.49x the pixels at the framing distance.
    let d = camera.distance;
    let expected = ((1.2f32 / d).asin().tan() / (1.0 / d).asin().tan()).powi(2);
    assert!(
        (ratio - expected).abs() < 0.12,
        "a 1.2x copy covers {ratio}x the pixels, expected about {expected}x"
    );
    // With its own normalisation the scaled copy would look exactly like the reference.
    let own = render(
        &r,
        &scaled,
        &Camera::from_reference(&scaled, View::MAIN),
        Mode::Mask,
        W,
        H,
    );
    let differing = own
        .pixels()
        .zip(ref_mask.pixels())
        .filter(|(a, b)| a != b)
        .count();
    assert!(
        differing < 50,
        "{differing} mask pixels differ under self-normalisation"
    );
}

#[test]
fn modes_do_what_they_say() {
    let r = renderer();
    let pebble = procedural::textured_pebble(96, 48, 256);
    let camera = Camera::from_reference(&pebble, View::MAIN);
    let mask = render(&r, &pebble, &camera, Mode::Mask, W, H);
    assert!(
        mask.pixels()
            .all(|p| p.0 == [0, 0, 0] || p.0 == [255, 255, 255]),
        "mask is binary"
    );
    assert_eq!(mask.get_pixel(0, 0).0, [0, 0, 0]);
    assert_eq!(mask.get_pixel(W / 2, H / 2).0, [255, 255, 255]);
    let shading = render(&r, &pebble, &camera, Mode::Shading, W, H);
    let albedo = render(&r, &pebble, &camera, Mode::Albedo, W, H);
    let full = render(&r, &pebble, &camera, Mode::Full, W, H);
    assert_eq!(full.get_pixel(0, 0).0, CONDITIONS.background_srgb);
    // Interior pixels only: on the silhouette MSAA mixes each mode with its background.
    let inside = |x: u32, y: u32| {
        (x.saturating_sub(2)..=(x + 2).min(W - 1)).all(|xx| {
            (y.saturating_sub(2)..=(y + 2).min(H - 1)).all(|yy| mask.get_pixel(xx, yy).0[0] == 255)
        })
    };
    let object: Vec<(u32, u32)> = mask
        .enumerate_pixels()
        .filter(|&(x, y, _)| inside(x, y))
        .map(|(x, y, _)| (x, y))
        .step_by(97)
        .collect();
    assert!(object.len() > 500);
    for &(x, y) in &object {
        let s = shading.get_pixel(x, y).0;
        assert!(s[0] == s[1] && s[1] == s[2], "shading is grey");
        // full = albedo x shading, in linear light.
        for (c, &shade) in s[..3].iter().enumerate() {
            let expected = srgb_to_linear(albedo.get_pixel(x, y).0[c]) * srgb_to_linear(shade);
            let got = srgb_to_linear(full.get_pixel(x, y).0[c]);
            assert!(
                (got - expected).abs() < 0.02 + 0.05 * expected,
                "({x}, {y}) c{c}: full {got} vs albedo x shading {expected}"
            );
        }
    }
}

#[test]
fn views_circle_the_object() {
    let views = View::MAIN.around(4);
    let yaws: Vec<f32> = views.iter().map(|v| v.yaw_degrees).collect();
    assert_eq!(yaws, vec![0.0, 90.0, 180.0, 270.0]);
    let pebble = procedural::textured_pebble(32, 16, 16);
    let camera = Camera::from_reference(&pebble, views[1]);
    let eye = camera.eye();
    assert!(
        (eye.x - camera.distance).abs() < 1e-4 && eye.z.abs() < 1e-4,
        "yaw 90 puts the camera on +x: {eye}"
    );
    // The object centre always projects to the image centre.
    let c = camera.pixel_of(Vec3::from(camera.normalization.center), W, H);
    assert!((c - Vec2::new(W as f32 / 2.0, H as f32 / 2.0)).length() < 1e-3);
}

#[test]
fn render_with_mask_is_the_full_and_mask_renders_in_one_pass() {
    let r = renderer();
    let pebble = procedural::textured_pebble(96, 48, 256);
    let camera = Camera::from_reference(&pebble, View::MAIN);
    let gpu = r.upload(&pebble).unwrap();
    let (full, mask) = r.render_with_mask(&gpu, &camera, W, H).unwrap();
    assert_eq!(full, r.render(&gpu, &camera, Mode::Full, W, H).unwrap());
    let mask_mode = r.render(&gpu, &camera, Mode::Mask, W, H).unwrap();
    assert!(mask
        .enumerate_pixels()
        .all(|(x, y, p)| mask_mode.get_pixel(x, y).0 == [p.0[0]; 3]));
}

/// The warm-up draw (what `tmqa score` makes while its meshes load) changes no byte of the
/// frames after it: a textured pebble rendered by a fresh renderer and by one warmed up, at
/// the warm-up's size and at another.
#[test]
fn a_warmed_up_renderer_renders_the_same_bytes() {
    let mesh = procedural::textured_pebble(48, 24, 256);
    let camera = Camera::from_reference(&mesh, View::MAIN);
    let fresh = renderer();
    let warmed = renderer();
    warmed.warm_up(W, H).unwrap();
    for (width, height) in [(W, H), (320, 240)] {
        let gpu = [&fresh, &warmed].map(|r| r.upload(&mesh).unwrap());
        let [a, b] = [0, 1].map(|i| {
            [&fresh, &warmed][i]
                .render_with_mask(&gpu[i], &camera, width, height)
                .unwrap()
        });
        assert!(a.1.pixels().any(|p| p.0[0] == 255), "the pebble is in view");
        assert_eq!(a.0.as_raw(), b.0.as_raw(), "render at {width} x {height}");
        assert_eq!(a.1.as_raw(), b.1.as_raw(), "mask at {width} x {height}");
    }
}
