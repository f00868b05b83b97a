//! Renderer tests on procedural scenes whose images are known.

use glam::{Vec2, Vec3};
use tmqa_mesh::{procedural, Material, Mesh};
use tmqa_render::{Camera, Mode, Renderer, View, CONDITIONS};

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

/// A white sphere: every pixel's intensity must be ambient + diffuse x cos(n, l), with n the
/// analytic normal where the pixel's ray meets the sphere.
#[test]
fn sphere_intensity_matches_lambert() {
    let r = renderer();
    let albedo = 0.5f32;
    let sphere = procedural::sphere(2.0, 256, 128, Material::flat("grey", [albedo; 3]), |_| 1.0);
    let camera = Camera::from_reference(&sphere, View::MAIN);
    assert!((camera.normalization.radius - 2.0).abs() < 1e-4);
    let image = render(&r, &sphere, &camera, Mode::Full, W, H);

    let tan = (camera.fov_y_degrees.to_radians() * 0.5).tan();
    let aspect = W as f32 / H as f32;
    let light = Vec3::from(CONDITIONS.light_direction_view);
    let centre = Vec3::new(0.0, 0.0, -camera.distance);
    let mut checked = 0;
    let mut worst = 0.0f32;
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
            let t = b - disc.sqrt();
            let normal = (dir * t - centre).normalize();
            // Stay away from the silhouette, where MSAA mixes in the background.
            if normal.dot(-dir) < 0.2 {
                continue;
            }
            let expected =
                albedo * (CONDITIONS.ambient + CONDITIONS.diffuse * normal.dot(light).max(0.0));
            for (c, &channel) in pixel[..3].iter().enumerate() {
                let got = srgb_to_linear(channel);
                worst = worst.max((got - expected).abs());
                assert!(
                    (got - expected).abs() < 0.01,
                    "pixel ({px}, {py}) channel {c}: got {got}, expected {expected}"
                );
            }
            checked += 1;
        }
    }
    assert!(checked > 150, "only {checked} pixels on the sphere");
    println!("{checked} sphere pixels within {worst:.4} (linear) of ambient + diffuse x cos");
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
