//! Draco quantization: the error bound, and bit-exactness with Google's decoder (committed
//! DracoPy vectors, and libdraco itself through tmqa-draco).

mod common;

use serde_json::Value;
use tmqa_distort::quantize::{position_grid, quantize_mesh, uv_grid, Grid};
use tmqa_distort::stimulus::compact;
use tmqa_distort::QuantizationBits;
use tmqa_mesh::procedural;

use common::{bits, libdraco_round_trip};

fn from_hex(v: &Value) -> f32 {
    f32::from_bits(u32::from_str_radix(v.as_str().unwrap(), 16).unwrap())
}

fn rows<const N: usize>(v: &Value) -> Vec<[f32; N]> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|r| std::array::from_fn(|c| from_hex(&r[c])))
        .collect()
}

#[test]
fn matches_dracopy_decoder_bit_for_bit() {
    let doc: Value = serde_json::from_str(include_str!("data/draco_vectors.json")).unwrap();
    let positions: Vec<[f32; 3]> = rows(&doc["positions"]);
    let uvs: Vec<[f32; 2]> = rows(&doc["uvs"]);
    let cases = doc["cases"].as_array().unwrap();
    assert!(cases.len() >= 5);
    for case in cases {
        let (qp, qt) = (
            case["qp"].as_u64().unwrap() as u32,
            case["qt"].as_u64().unwrap() as u32,
        );
        let position_grid = Grid::fit(positions.iter().copied(), bits(qp)).unwrap();
        let uv_grid = Grid::fit(uvs.iter().copied(), bits(qt)).unwrap();
        let expected_positions: Vec<[f32; 3]> = rows(&case["positions"]);
        let expected_uvs: Vec<[f32; 2]> = rows(&case["uvs"]);
        for (i, (p, e)) in positions.iter().zip(&expected_positions).enumerate() {
            assert_eq!(
                position_grid.snap(*p).map(f32::to_bits),
                e.map(f32::to_bits),
                "qp {qp}, position {i}: {:?} vs Draco {:?}",
                position_grid.snap(*p),
                e
            );
        }
        for (i, (t, e)) in uvs.iter().zip(&expected_uvs).enumerate() {
            assert_eq!(
                uv_grid.snap(*t).map(f32::to_bits),
                e.map(f32::to_bits),
                "qt {qt}, uv {i}"
            );
        }
    }
}

/// The largest per-component error of snapping `values` to `grid`, in exact arithmetic.
fn max_error<const N: usize>(grid: &Grid<N>, values: &[[f32; N]]) -> f64 {
    values
        .iter()
        .flat_map(|v| (0..N).map(move |c| (grid.snap(*v)[c] as f64 - v[c] as f64).abs()))
        .fold(0.0, f64::max)
}

#[test]
fn error_is_at_most_half_a_step_and_reaches_it() {
    // Dense values on a sphere of radius 2: the worst case lands close to half a step.
    let mesh = procedural::sphere(
        2.0,
        256,
        128,
        tmqa_mesh::Material::flat("m", [1.0; 3]),
        |_| 1.0,
    );
    let positions: Vec<[f32; 3]> = mesh.positions.iter().map(|p| p.to_array()).collect();
    for b in [1, 4, 7, 8, 9, 10, 11, 14] {
        let grid = Grid::fit(positions.iter().copied(), bits(b)).unwrap();
        assert_eq!(
            grid.range, 4.0,
            "one range for all axes: the largest extent"
        );
        assert_eq!(grid.max_error(), 0.5 * 4.0 / ((1u64 << b) - 1) as f64);
        let err = max_error(&grid, &positions);
        // f32 rounding of the dequantized value may add half an ulp of the coordinate.
        let slack = f32::EPSILON as f64 * 2.0;
        assert!(
            err <= grid.max_error() + slack,
            "{b} bits: error {err} above {}",
            grid.max_error()
        );
        if b <= 11 {
            assert!(
                err >= 0.9 * grid.max_error(),
                "{b} bits: error {err} far below the bound {}",
                grid.max_error()
            );
        }
    }
}

#[test]
fn grid_is_the_bounding_box_with_the_largest_extent() {
    let grid = Grid::fit(
        [[1.0, 5.0, -2.0], [3.0, 5.5, 4.0], [2.0, 5.0, 0.0]],
        bits(8),
    )
    .unwrap();
    assert_eq!(grid.min, [1.0, 5.0, -2.0]);
    assert_eq!(grid.range, 6.0);
    assert_eq!(grid.quantize([1.0, 5.0, -2.0]), [0, 0, 0]);
    assert_eq!(grid.quantize([3.0, 5.5, 4.0]), [85, 21, 255]);
    // Draco's rule for a constant attribute: range 1, everything on grid point 0.
    let flat = Grid::fit([[0.25, 0.25]; 3], bits(10)).unwrap();
    assert_eq!(flat.range, 1.0);
    assert_eq!(flat.snap([0.25, 0.25]), [0.25, 0.25]);
}

#[test]
fn bad_bit_counts_are_refused_with_a_clear_message() {
    for b in [0, 31, 64] {
        let err = QuantizationBits::new(b).unwrap_err().to_string();
        assert!(err.contains("1 to 30"), "{err}");
    }
    assert!("x".parse::<QuantizationBits>().is_err());
}

/// Sorted (position, uv) bit patterns of every corner.
fn corner_keys(
    positions: &[[f32; 3]],
    uvs: &[[f32; 2]],
    corners: impl Iterator<Item = (u32, u32)>,
) -> Vec<[u32; 5]> {
    let mut keys: Vec<[u32; 5]> = corners
        .map(|(p, t)| {
            let (p, t) = (positions[p as usize], uvs[t as usize]);
            [p[0], p[1], p[2], t[0], t[1]].map(f32::to_bits)
        })
        .collect();
    keys.sort();
    keys
}

#[test]
fn matches_libdraco_decoder_on_a_textured_mesh() {
    let mesh = compact(&procedural::textured_pebble(48, 24, 16));
    for (qp, qt) in [(7, 6), (9, 8), (11, 10)] {
        let quantized = quantize_mesh(&mesh, Some(bits(qp)), Some(bits(qt))).unwrap();
        let decoded = libdraco_round_trip(&mesh, Some(qp), Some(qt));
        let decoded_uvs = decoded.uvs.unwrap();
        let expected = corner_keys(
            &quantized
                .positions
                .iter()
                .map(|p| p.to_array())
                .collect::<Vec<_>>(),
            &quantized
                .uvs
                .iter()
                .map(|t| t.to_array())
                .collect::<Vec<_>>(),
            quantized
                .triangles
                .iter()
                .flat_map(|t| (0..3).map(move |c| (t.position[c], t.uv[c]))),
        );
        let got = corner_keys(
            &decoded.positions,
            &decoded_uvs,
            decoded.faces.iter().flatten().map(|&p| (p, p)),
        );
        assert_eq!(expected, got, "qp {qp} qt {qt}");
        // and the grids are the ones the stream carries implicitly
        assert_eq!(position_grid(&mesh, bits(qp)).unwrap().bits, bits(qp));
        assert_eq!(uv_grid(&mesh, bits(qt)).unwrap().bits, bits(qt));
    }
}

#[test]
fn leaving_quantization_out_keeps_the_values() {
    let mesh = procedural::textured_pebble(16, 8, 8);
    let same = quantize_mesh(&mesh, None, None).unwrap();
    assert_eq!(same.positions, mesh.positions);
    assert_eq!(same.uvs, mesh.uvs);
    let only_uvs = quantize_mesh(&mesh, None, Some(bits(6))).unwrap();
    assert_eq!(only_uvs.positions, mesh.positions);
    assert_ne!(only_uvs.uvs, mesh.uvs);
}

#[test]
fn colours_are_quantized_with_the_positions_as_libdraco_decodes_them() {
    use tmqa_distort::quantize::{colour_grid, COLOUR_QUANTIZATION_BITS};
    let mesh = compact(&procedural::coloured_pebble(48, 24));
    let quantized = quantize_mesh(&mesh, Some(bits(11)), None).unwrap();
    let grid = colour_grid(&mesh).unwrap();
    assert_eq!(grid.bits, bits(COLOUR_QUANTIZATION_BITS));
    let pc: Vec<u32> = mesh.triangles.iter().flat_map(|t| t.position).collect();
    // draco_encode quantizes the colours at COLOUR_QUANTIZATION_BITS with the positions.
    let decoded = libdraco_round_trip(&mesh, Some(11), None);
    let key = |p: [f32; 3], c: [f32; 3]| [p[0], p[1], p[2], c[0], c[1], c[2]].map(f32::to_bits);
    let mut expected: Vec<_> = pc
        .iter()
        .map(|&i| {
            key(
                quantized.positions[i as usize].to_array(),
                quantized.colors[i as usize].to_array(),
            )
        })
        .collect();
    let decoded_colours = decoded.colours.unwrap();
    let mut got: Vec<_> = decoded
        .faces
        .iter()
        .flatten()
        .map(|&p| key(decoded.positions[p as usize], decoded_colours[p as usize]))
        .collect();
    expected.sort();
    got.sort();
    assert_eq!(expected, got);
    // Half a step at most, and something moved.
    let worst = mesh
        .colors
        .iter()
        .zip(&quantized.colors)
        .map(|(a, b)| (*a - *b).abs().max_element())
        .fold(0.0f32, f32::max);
    assert!(
        worst > 0.0 && f64::from(worst) <= grid.max_error() * 1.0001,
        "{worst}"
    );
    // Without qp the colours are left as they are, like the positions.
    let only_uvs = quantize_mesh(&mesh, None, Some(bits(8))).unwrap();
    assert_eq!(only_uvs.colors, mesh.colors);
}
