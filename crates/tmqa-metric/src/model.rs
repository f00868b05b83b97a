//! Loading an exported model (the two graphs of the ONNX contract), reading its metadata and
//! checking its inputs and outputs against the contract before any backend sees it.

use std::path::{Path, PathBuf};

use tract_onnx::pb::{GraphProto, ModelProto};
use tract_onnx::prelude::Framework;

use crate::contract::{
    FEATURES_FILE, FEATURES_INPUT, FEATURE_OUTPUTS, HEAD_DIST_INPUTS, HEAD_FILE, HEAD_OUTPUT, HEAD_REF_INPUTS,
    META_CONTRACT, META_DESCRIPTION, META_GRAPH, META_NAME, META_VERSION,
};
use crate::error::{MetricError, Result};

/// What the model says about itself (its `tmqa.*` metadata) and where it came from.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ModelInfo {
    pub name: String,
    pub version: String,
    pub description: String,
    /// `embedded` or the model directory.
    pub source: String,
}

/// One graph of a model: its bytes (what ONNX Runtime loads), its parsed protobuf (what tract
/// loads) and a path naming it in errors.
pub struct Graph {
    pub path: PathBuf,
    pub bytes: Vec<u8>,
    pub proto: ModelProto,
}

/// A model that follows the contract: a feature extractor and a head.
pub struct OnnxModel {
    pub info: ModelInfo,
    pub features: Graph,
    pub head: Graph,
}

/// Name of the default model, shipped inside the executable.
pub const DEFAULT_MODEL: &str = "lpips-alex-v0.1";
const EMBEDDED_FEATURES: &[u8] = include_bytes!("../models/lpips-alex-v0.1/features.onnx");
const EMBEDDED_HEAD: &[u8] = include_bytes!("../models/lpips-alex-v0.1/head.onnx");

impl OnnxModel {
    /// The default model: LPIPS (AlexNet, v0.1 linear heads) as exported by `python/train`.
    pub fn embedded() -> Result<Self> {
        let dir = PathBuf::from(format!("embedded:{DEFAULT_MODEL}"));
        Self::from_bytes(dir.join(FEATURES_FILE), EMBEDDED_FEATURES.to_vec(), dir.join(HEAD_FILE), EMBEDDED_HEAD.to_vec(), "embedded")
    }

    /// A model directory holding `features.onnx` and `head.onnx`; a path to a file inside
    /// such a directory is accepted too (users tend to point at one of the files).
    pub fn from_path(path: &Path) -> Result<Self> {
        let dir = if path.is_file() { path.parent().unwrap_or(Path::new(".")) } else { path };
        let read = |file: &str| {
            let p = dir.join(file);
            std::fs::read(&p).map(|bytes| (p.clone(), bytes)).map_err(|source| MetricError::Model {
                path: p,
                message: format!("cannot read ({source}); a model directory holds {FEATURES_FILE} and {HEAD_FILE}"),
            })
        };
        let (features_path, features) = read(FEATURES_FILE)?;
        let (head_path, head) = read(HEAD_FILE)?;
        Self::from_bytes(features_path, features, head_path, head, &dir.display().to_string())
    }

    fn from_bytes(features_path: PathBuf, features: Vec<u8>, head_path: PathBuf, head: Vec<u8>, source: &str) -> Result<Self> {
        let features = Graph::parse(features_path, features)?;
        let head = Graph::parse(head_path, head)?;
        features.expect_io("features", &[FEATURES_INPUT], &FEATURE_OUTPUTS)?;
        let head_inputs: Vec<&str> = HEAD_REF_INPUTS.iter().chain(&HEAD_DIST_INPUTS).copied().collect();
        head.expect_io("head", &head_inputs, &[HEAD_OUTPUT])?;
        let info = ModelInfo {
            name: features.required_meta(META_NAME)?,
            version: features.required_meta(META_VERSION)?,
            description: features.required_meta(META_DESCRIPTION)?,
            source: source.to_owned(),
        };
        if head.required_meta(META_NAME)? != info.name || head.required_meta(META_VERSION)? != info.version {
            return Err(head.error(format!("belongs to another model than {} ({} {})", features.path.display(), info.name, info.version)));
        }
        Ok(Self { info, features, head })
    }
}

impl Graph {
    fn parse(path: PathBuf, bytes: Vec<u8>) -> Result<Self> {
        match tract_onnx::onnx().proto_model_for_read(&mut &bytes[..]) {
            Ok(proto) => Ok(Self { path, bytes, proto }),
            Err(err) => Err(MetricError::Model { path, message: format!("not a readable ONNX model: {err}") }),
        }
    }

    pub fn error(&self, message: String) -> MetricError {
        MetricError::Model { path: self.path.clone(), message }
    }

    fn graph(&self) -> Result<&GraphProto> {
        self.proto.graph.as_ref().ok_or_else(|| self.error("has no graph".into()))
    }

    pub fn meta(&self, key: &str) -> Option<&str> {
        self.proto.metadata_props.iter().find(|p| p.key == key).map(|p| p.value.as_str())
    }

    fn required_meta(&self, key: &str) -> Result<String> {
        self.meta(key).map(str::to_owned).ok_or_else(|| self.error(format!("metadata key {key} is missing (not exported by python/train?)")))
    }

    /// The graph's true inputs (initializers listed as inputs by old exporters excluded) and
    /// outputs must be exactly the contract's names; the graph kind and contract version in
    /// the metadata must match too, so swapped files are caught.
    fn expect_io(&self, kind: &str, inputs: &[&str], outputs: &[&str]) -> Result<()> {
        let graph = self.graph()?;
        let initializers: Vec<&str> = graph.initializer.iter().map(|t| t.name.as_str()).collect();
        let actual_inputs: Vec<&str> =
            graph.input.iter().map(|v| v.name.as_str()).filter(|name| !initializers.contains(name)).collect();
        let actual_outputs: Vec<&str> = graph.output.iter().map(|v| v.name.as_str()).collect();
        if actual_inputs != inputs || actual_outputs != outputs {
            return Err(self.error(format!(
                "is not a {kind} graph of the tmqa contract: inputs {actual_inputs:?}, outputs {actual_outputs:?}; expected inputs {inputs:?}, outputs {outputs:?}"
            )));
        }
        match self.meta(META_GRAPH) {
            Some(graph) if graph == kind => {}
            other => return Err(self.error(format!("metadata {META_GRAPH} is {other:?}, expected {kind:?}"))),
        }
        let contract = crate::contract::CONTRACT_VERSION.to_string();
        match self.meta(META_CONTRACT) {
            Some(version) if version == contract => Ok(()),
            other => Err(self.error(format!("metadata {META_CONTRACT} is {other:?}; this build follows contract {contract}"))),
        }
    }
}
