//! Encoding then decoding with Draco keeps the mesh (up to quantization and point order).

use tmqa_conditions::distortions::DRACO_COMPRESSION_LEVEL;
use tmqa_draco::{decode, encode, AttributeIds, CornerMesh, EncodeOptions};

/// `draco_encoder`'s defaults (`-qp 11 -qt 10`) at the stimuli's compression level.
const DEFAULTS: EncodeOptions = EncodeOptions {
    position_bits: Some(11),
    uv_bits: Some(10),
    colour_bits: None,
    compression_level: DRACO_COMPRESSION_LEVEL,
};

/// An `n` x `n` grid of quads in the unit square, UVs equal to (x, y), with a seam: the
/// right half's UVs are shifted by 0.5 so that the middle column has two UVs per position.
/// Positions, UVs, and the position and UV index of each corner.
type CornerArrays = (Vec<[f32; 3]>, Vec<[f32; 2]>, Vec<u32>, Vec<u32>);

fn grid(n: u32) -> CornerArrays {
    let id = |i: u32, j: u32| j * (n + 1) + i;
    let positions: Vec<[f32; 3]> = (0..=n)
        .flat_map(|j| {
            (0..=n).map(move |i| {
                [
                    i as f32 / n as f32,
                    j as f32 / n as f32,
                    (i * j) as f32 * 0.01,
                ]
            })
        })
        .collect();
    let mut uvs: Vec<[f32; 2]> = positions.iter().map(|p| [p[0], p[1]]).collect();
    uvs.extend(positions.iter().map(|p| [p[0] * 0.5 + 0.5, p[1]]));
    let (mut pc, mut tc) = (Vec::new(), Vec::new());
    for j in 0..n {
        for i in 0..n {
            let shift = if i >= n / 2 { (n + 1) * (n + 1) } else { 0 };
            for tri in [
                [id(i, j), id(i + 1, j), id(i + 1, j + 1)],
                [id(i, j), id(i + 1, j + 1), id(i, j + 1)],
            ] {
                pc.extend(tri);
                tc.extend(tri.map(|k| k + shift));
            }
        }
    }
    (positions, uvs, pc, tc)
}

#[test]
fn lossless_roundtrip_keeps_every_corner() {
    let (positions, uvs, pc, tc) = grid(8);
    let mesh = CornerMesh {
        positions: &positions,
        uvs: &uvs,
        position_corners: &pc,
        uv_corners: &tc,
        colours: &[],
    };
    let bytes = encode(
        &mesh,
        EncodeOptions {
            position_bits: None,
            uv_bits: None,
            colour_bits: None,
            compression_level: DRACO_COMPRESSION_LEVEL,
        },
    )
    .unwrap();
    let decoded = decode(&bytes, AttributeIds::default()).unwrap();
    assert_eq!(decoded.faces.len(), pc.len() / 3);
    let decoded_uvs = decoded.uvs.as_ref().unwrap();
    let key = |p: [f32; 3], t: [f32; 2]| {
        [
            p[0].to_bits(),
            p[1].to_bits(),
            p[2].to_bits(),
            t[0].to_bits(),
            t[1].to_bits(),
        ]
    };
    let mut expected: Vec<_> = (0..pc.len())
        .map(|c| key(positions[pc[c] as usize], uvs[tc[c] as usize]))
        .collect();
    let mut got: Vec<_> = decoded
        .faces
        .iter()
        .flatten()
        .map(|&p| key(decoded.positions[p as usize], decoded_uvs[p as usize]))
        .collect();
    expected.sort();
    got.sort();
    assert_eq!(expected, got);
}

#[test]
fn quantization_shrinks_the_stream() {
    let (positions, uvs, pc, tc) = grid(16);
    let mesh = CornerMesh {
        positions: &positions,
        uvs: &uvs,
        position_corners: &pc,
        uv_corners: &tc,
        colours: &[],
    };
    let coarse = encode(
        &mesh,
        EncodeOptions {
            position_bits: Some(7),
            uv_bits: Some(6),
            colour_bits: None,
            compression_level: DRACO_COMPRESSION_LEVEL,
        },
    )
    .unwrap();
    let fine = encode(
        &mesh,
        EncodeOptions {
            position_bits: Some(14),
            uv_bits: Some(12),
            colour_bits: None,
            compression_level: DRACO_COMPRESSION_LEVEL,
        },
    )
    .unwrap();
    assert!(
        coarse.len() < fine.len(),
        "{} vs {}",
        coarse.len(),
        fine.len()
    );
}

#[test]
fn bad_input_is_an_error_not_a_crash() {
    let (positions, uvs, pc, tc) = grid(2);
    let mesh = CornerMesh {
        positions: &positions,
        uvs: &uvs,
        position_corners: &pc,
        uv_corners: &tc,
        colours: &[],
    };
    assert!(encode(
        &mesh,
        EncodeOptions {
            position_bits: Some(31),
            ..DEFAULTS
        }
    )
    .is_err());
    assert!(encode(
        &mesh,
        EncodeOptions {
            position_bits: Some(0),
            ..DEFAULTS
        }
    )
    .is_err());
    let broken = CornerMesh {
        position_corners: &[0, 1, 999],
        uv_corners: &[0, 1, 2],
        ..mesh
    };
    assert!(encode(&broken, DEFAULTS).is_err());
    assert!(decode(b"not a draco stream", AttributeIds::default()).is_err());
}

/// A colour for each position of the grid: smooth in x and y, so that every point differs.
fn grid_colours(positions: &[[f32; 3]]) -> Vec<[f32; 3]> {
    positions
        .iter()
        .map(|p| {
            [
                0.5 + 0.4 * p[0].sin(),
                0.25 + 0.2 * p[1],
                0.9 * p[0] * p[1] % 1.0,
            ]
        })
        .map(|c| c.map(|x: f32| x.clamp(0.0, 1.0)))
        .collect()
}

#[test]
fn colours_come_back_exactly_unquantized_and_within_half_a_step_quantized() {
    let (positions, uvs, pc, tc) = grid(8);
    let colours = grid_colours(&positions);
    let mesh = CornerMesh {
        positions: &positions,
        uvs: &uvs,
        position_corners: &pc,
        uv_corners: &tc,
        colours: &colours,
    };
    for bits in [None, Some(10), Some(6)] {
        let options = EncodeOptions {
            colour_bits: bits,
            position_bits: None,
            ..DEFAULTS
        };
        let decoded = decode(&encode(&mesh, options).unwrap(), AttributeIds::default()).unwrap();
        let decoded_colours = decoded.colours.as_ref().expect("the stream has colours");
        // The largest extent of the colours (Draco's quantization range) over 2^bits - 1, halved.
        let range = (0..3)
            .map(|c| {
                let values = colours.iter().map(|x| x[c]);
                values.clone().fold(f32::MIN, f32::max) - values.fold(f32::MAX, f32::min)
            })
            .fold(0.0f32, f32::max);
        let tolerance = bits.map_or(0.0, |b| 0.5 * range / ((1 << b) - 1) as f32 * 1.0001);
        let mut worst = 0.0f32;
        for (p, c) in decoded.positions.iter().zip(decoded_colours) {
            let source = positions
                .iter()
                .position(|q| q == p)
                .expect("a source position");
            for k in 0..3 {
                worst = worst.max((c[k] - colours[source][k]).abs());
            }
        }
        assert!(
            worst <= tolerance,
            "{bits:?} bits: error {worst} > {tolerance}"
        );
        if bits == Some(6) {
            assert!(worst > 0.0, "6-bit colours must change");
        }
    }
    let without = decode(
        &encode(
            &CornerMesh {
                colours: &[],
                ..mesh
            },
            DEFAULTS,
        )
        .unwrap(),
        AttributeIds::default(),
    )
    .unwrap();
    assert!(without.colours.is_none());
    let too_few = CornerMesh {
        colours: &colours[1..],
        ..mesh
    };
    assert!(encode(&too_few, DEFAULTS).is_err());
}
