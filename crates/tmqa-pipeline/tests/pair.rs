//! `stimulus::score_pair`, the overlapped path of `tmqa score REF DIST`, against the reference
//! prepared and the stimulus scored one after the other: the same renders, features and score.

use tmqa_mesh::procedural::textured_pebble;
use tmqa_metric::model::ModelSpec;
use tmqa_metric::{BackendChoice, Metric, Timings};
use tmqa_pipeline::stimulus::{cameras, score_pair, PreparedReference, ViewSet};
use tmqa_render::Renderer;

#[test]
fn the_overlapped_pair_scores_as_the_reference_then_the_stimulus() {
    // The default model fuses the whole-render measures, so the baselines are compared too.
    let metric = Metric::load(&ModelSpec::DEFAULT, BackendChoice::Auto).unwrap();
    let renderer = Renderer::new().unwrap();
    let reference = textured_pebble(64, 32, 256);
    let distorted = textured_pebble(20, 10, 128);
    let mut timings = Timings::default();
    let views = cameras(&renderer, &reference, ViewSet::Around(2), &mut timings).unwrap();
    let rule = metric.patch_rule(None, false);

    let prepared = PreparedReference::new(
        &metric,
        &renderer,
        &reference,
        views.clone(),
        rule,
        &mut timings,
    )
    .unwrap();
    let expected = prepared
        .score(&metric, &renderer, &distorted, true, &mut timings)
        .unwrap();
    let (overlapped_reference, got) = score_pair(
        &metric,
        &renderer,
        &reference,
        &distorted,
        views,
        rule,
        true,
        // Overlapped, as `tmqa score` scores large meshes (this pebble is far below
        // OVERLAP_FROM_TRIANGLES, which only decides whether it pays).
        true,
        &mut timings,
    )
    .unwrap();

    assert!(expected.score > 0.0, "a coarser pebble differs");
    assert_eq!(got.score, expected.score);
    assert_eq!(got.distances, expected.distances);
    assert_eq!(got.renders, expected.renders);
    assert_eq!(got.masks, expected.masks);
    assert_eq!(overlapped_reference.renders, prepared.renders);
    let baselines = |s: &tmqa_pipeline::stimulus::StimulusScore| format!("{:?}", s.baselines);
    assert_eq!(baselines(&got), baselines(&expected));
}
