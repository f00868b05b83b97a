//! tmqa-cmdm against MEPP2's CMDM on the small pairs of tests/golden (inputs made by
//! make_inputs.py, MEPP2's outputs by the command in tests/golden/README.md).

mod common;

use common::{golden, mesh_from_off, tables};
use tmqa_cmdm::{cmdm, cmdm_visible, Options, Visible};

#[derive(serde::Deserialize)]
struct Reference {
    cmdm: f64,
    d2r: f64,
    r2d: f64,
    distorted_map: Vec<f64>,
    reference_map: Vec<f64>,
}

/// Relative difference, against the reference's scale for values near 0.
fn rel(ours: f64, theirs: f64, scale: f64) -> f64 {
    (ours - theirs).abs() / theirs.abs().max(1e-3 * scale)
}

fn check(pair: &str, copies: (usize, usize)) {
    let dir = tables();
    let reference = mesh_from_off(&golden(&format!("{pair}_reference.off")));
    let distorted = mesh_from_off(&golden(&format!("{pair}_distorted.off")));
    let want: Reference = serde_json::from_str(
        &std::fs::read_to_string(golden(&format!("{pair}_mepp2.json"))).unwrap(),
    )
    .unwrap();
    let options = Options {
        lab2000hl_dir: dir.clone(),
        ..Options::default()
    };
    let got = cmdm(&reference, &distorted, &options).unwrap();
    // 1e-3 is the panel's agreement target; these pairs agree to about 1e-6 (the colours
    // pass through f32 linear light and back, MEPP2's do not).
    for (what, ours, theirs) in [
        ("cmdm", got.score, want.cmdm),
        (
            "distorted -> reference",
            got.distorted_to_reference,
            want.d2r,
        ),
        (
            "reference -> distorted",
            got.reference_to_distorted,
            want.r2d,
        ),
    ] {
        assert!(
            rel(ours, theirs, theirs) < 1e-5,
            "{pair} {what}: ours {ours}, MEPP2 {theirs}"
        );
    }
    assert_eq!(got.copied_vertices, copies, "{pair}: vertices MEPP2 copies");
    for (side, ours, theirs) in [
        ("distorted", &got.distorted_map, &want.distorted_map),
        ("reference", &got.reference_map, &want.reference_map),
    ] {
        // MEPP2's map lists its copies after the file's vertices; ours is per position.
        assert_eq!(
            theirs.len(),
            ours.len()
                + if side == "distorted" {
                    copies.0
                } else {
                    copies.1
                }
        );
        let scale = theirs.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        // The embedded LAB2000HL tables differ from MEPP2's 4-decimal ones by up to 5.2e-5,
        // which moves single vertices' local values by up to about 1e-4 relative.
        let tolerance = if dir.is_some() { 1e-4 } else { 1e-3 };
        for (v, (a, b)) in ours.iter().zip(theirs).enumerate() {
            assert!(
                rel(*a, *b, scale) < tolerance,
                "{pair} {side} map, vertex {v}: ours {a}, MEPP2 {b}"
            );
        }
    }
    // Every vertex visible: CMDM_vis is CMDM.
    let all = |m: &tmqa_mesh::Mesh| vec![true; m.positions.len()];
    let (vr, vd) = (all(&reference), all(&distorted));
    let vis = cmdm_visible(
        &reference,
        &distorted,
        &options,
        Visible {
            reference: &vr,
            distorted: &vd,
        },
    )
    .unwrap();
    assert!((vis.score - got.score).abs() < 1e-15);
}

#[test]
fn noisy_sphere_agrees_with_mepp2() {
    check("noise", (0, 0));
}

#[test]
fn retessellated_sphere_agrees_with_mepp2() {
    check("retess", (0, 0));
}

#[test]
fn open_surface_with_a_fin_and_a_collapsed_edge_agrees_with_mepp2() {
    check("open", (2, 0));
}

#[test]
fn identical_meshes_score_zero_and_half_visible_pools_half() {
    let dir = tables();
    let m = mesh_from_off(&golden("noise_reference.off"));
    let options = Options {
        lab2000hl_dir: dir,
        ..Options::default()
    };
    let same = cmdm(&m, &m, &options).unwrap();
    // Zero up to rounding (the lightness-structure ratio of two equal spreads).
    assert!(same.score.abs() < 1e-15, "{}", same.score);
    assert!(same.distorted_map.iter().all(|&x| x.abs() < 1e-15));
    // Pooling over a subset is the subset's mean of the full map.
    let d = mesh_from_off(&golden("noise_distorted.off"));
    let full = cmdm(&m, &d, &options).unwrap();
    let half: Vec<bool> = (0..m.positions.len()).map(|v| v % 2 == 0).collect();
    let vis = cmdm_visible(
        &m,
        &d,
        &options,
        Visible {
            reference: &half,
            distorted: &half,
        },
    )
    .unwrap();
    let mean = |map: &[f64]| {
        let kept: Vec<f64> = map.iter().step_by(2).copied().collect();
        kept.iter().sum::<f64>() / kept.len() as f64
    };
    let want = (mean(&full.distorted_map) + mean(&full.reference_map)) / 2.0;
    assert!((vis.score - want).abs() < 1e-12, "{} vs {want}", vis.score);
    assert_eq!(vis.distorted_map, full.distorted_map);
}
