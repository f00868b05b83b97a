//! The optional fusion graph of a model (contract 2): whole-render measures of a view, the
//! patch distance among them, to the view's distance. It is a handful of weights, so it runs
//! on tract whatever backend runs the patch graphs.

use tract_onnx::prelude::*;

use crate::error::{MetricError, Result};
use crate::measures::Measures;
use crate::model::Graph;

pub struct Fusion {
    /// Measure names of the input's columns, in order.
    pub inputs: Vec<String>,
    plan: Arc<TypedRunnableModel>,
    path: std::path::PathBuf,
}

impl Fusion {
    pub fn new(graph: &Graph, inputs: Vec<String>) -> Result<Self> {
        let columns = inputs.len();
        let build = || -> TractResult<Arc<TypedRunnableModel>> {
            let mut model = tract_onnx::onnx().model_for_proto_model(&graph.proto)?;
            let batch = model.sym("N");
            model.set_input_fact(
                0,
                InferenceFact::dt_shape(f32::datum_type(), [batch.to_dim(), columns.to_dim()]),
            )?;
            model.into_optimized()?.into_runnable()
        };
        let plan =
            build().map_err(|err| graph.error(format!("tract cannot prepare it: {err:#}")))?;
        Ok(Self {
            inputs,
            plan,
            path: graph.path.clone(),
        })
    }

    /// One distance per view's measures.
    pub fn distances(&self, views: &[Measures]) -> Result<Vec<f64>> {
        let rows: Vec<f32> = views.iter().flat_map(|m| m.select(&self.inputs)).collect();
        let fail = |err: TractError| MetricError::Model {
            path: self.path.clone(),
            message: format!("fusion graph failed: {err:#}"),
        };
        let input = tract_ndarray::Array2::from_shape_vec((views.len(), self.inputs.len()), rows)
            .expect("rows x columns values");
        let outputs = self
            .plan
            .run(tvec!(input.into_tensor().into()))
            .map_err(fail)?;
        let distances = outputs[0].to_plain_array_view::<f32>().map_err(fail)?;
        if distances.len() != views.len() {
            return Err(MetricError::Model {
                path: self.path.clone(),
                message: format!(
                    "fusion graph gave {} values for {} views",
                    distances.len(),
                    views.len()
                ),
            });
        }
        Ok(distances.iter().map(|&d| d as f64).collect())
    }
}
