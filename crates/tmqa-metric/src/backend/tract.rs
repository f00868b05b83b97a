//! The built-in backend: tract, pure Rust, no external library.
//!
//! tract's own multithreading does not speed these convolutions up on a small CPU, so the
//! batch is split into one chunk per rayon thread and the chunks run side by side on the same
//! optimised plan (with a symbolic batch size, so any chunk length works).

use std::sync::Arc;

use rayon::prelude::*;
use tract_onnx::prelude::*;

use super::Backend;
use crate::contract::{FEATURE_CHANNELS, FEATURE_SPATIAL, PATCH_SIZE};
use crate::error::{MetricError, Result};
use crate::features::{Features, Layer};
use crate::model::{Graph, OnnxModel};

pub struct TractBackend {
    features: Arc<TypedRunnableModel>,
    head: Arc<TypedRunnableModel>,
}

fn backend_error(err: impl std::fmt::Display) -> MetricError {
    MetricError::Backend {
        backend: "tract",
        message: format!("{err:#}"),
    }
}

/// Parses `graph` with every input's batch axis set to the symbol N and the other axes from
/// `shapes`, then optimises it for running.
fn plan(graph: &Graph, shapes: &[[usize; 3]]) -> Result<Arc<TypedRunnableModel>> {
    let build = || -> TractResult<Arc<TypedRunnableModel>> {
        let mut model = tract_onnx::onnx().model_for_proto_model(&graph.proto)?;
        let batch = model.sym("N");
        for (input, shape) in shapes.iter().enumerate() {
            let dims = [
                batch.to_dim(),
                shape[0].to_dim(),
                shape[1].to_dim(),
                shape[2].to_dim(),
            ];
            model.set_input_fact(input, InferenceFact::dt_shape(f32::datum_type(), dims))?;
        }
        model.into_optimized()?.into_runnable()
    };
    build().map_err(|err| graph.error(format!("tract cannot prepare it: {err:#}")))
}

impl TractBackend {
    pub fn new(model: &OnnxModel) -> Result<Self> {
        let side = PATCH_SIZE as usize;
        let feature_shapes: Vec<[usize; 3]> = FEATURE_CHANNELS
            .iter()
            .zip(FEATURE_SPATIAL)
            .map(|(&c, s)| [c, s, s])
            .collect();
        let head_shapes: Vec<[usize; 3]> = feature_shapes
            .iter()
            .chain(&feature_shapes)
            .copied()
            .collect();
        Ok(Self {
            features: plan(&model.features, &[[3, side, side]])?,
            head: plan(&model.head, &head_shapes)?,
        })
    }
}

/// Chunk length giving every rayon thread one chunk.
fn chunk_len(count: usize) -> usize {
    count.div_ceil(rayon::current_num_threads()).max(1)
}

impl Backend for TractBackend {
    fn name(&self) -> String {
        "tract".to_owned()
    }

    fn features(&self, patches: &[f32], count: usize) -> Result<Features> {
        let per_patch = patches.len() / count.max(1);
        let side = PATCH_SIZE as usize;
        let chunks: Vec<Features> = patches
            .par_chunks(chunk_len(count) * per_patch)
            .map(|chunk| {
                let n = chunk.len() / per_patch;
                let input =
                    Tensor::from_shape(&[n, 3, side, side], chunk).map_err(backend_error)?;
                let outputs = self
                    .features
                    .run(tvec!(input.into()))
                    .map_err(backend_error)?;
                let layers = outputs.iter().map(to_layer).collect::<Result<Vec<_>>>()?;
                Ok(Features { count: n, layers })
            })
            .collect::<Result<_>>()?;
        Ok(Features::concat(chunks))
    }

    fn distances(&self, reference: &Features, distorted: &Features) -> Result<Vec<f32>> {
        let count = reference.count;
        let step = chunk_len(count);
        let starts: Vec<usize> = (0..count).step_by(step).collect();
        let chunks: Vec<Vec<f32>> = starts
            .par_iter()
            .map(|&start| {
                let len = step.min(count - start);
                let (r, d) = (reference.slice(start, len), distorted.slice(start, len));
                let inputs = r
                    .layers
                    .iter()
                    .chain(&d.layers)
                    .map(|layer| Tensor::from_shape(&layer.shape, &layer.data).map(TValue::from))
                    .collect::<TractResult<TVec<_>>>()
                    .map_err(backend_error)?;
                let outputs = self.head.run(inputs).map_err(backend_error)?;
                let view = outputs[0]
                    .to_plain_array_view::<f32>()
                    .map_err(backend_error)?;
                Ok(view.iter().copied().collect())
            })
            .collect::<Result<_>>()?;
        Ok(chunks.concat())
    }
}

fn to_layer(value: &TValue) -> Result<Layer> {
    let view = value.to_plain_array_view::<f32>().map_err(backend_error)?;
    let shape: [usize; 4] = view.shape().try_into().map_err(|_| {
        backend_error(format!(
            "feature map of shape {:?} is not NCHW",
            view.shape()
        ))
    })?;
    Ok(Layer {
        shape,
        data: view.iter().copied().collect(),
    })
}
