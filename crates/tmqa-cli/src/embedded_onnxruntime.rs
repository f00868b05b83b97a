//! The ONNX Runtime library `build.rs` embedded (or `None`), handed to `tmqa-metric` before
//! anything is scored, so that `--backend auto` finds the fast backend on any machine.

include!(concat!(env!("OUT_DIR"), "/embedded_onnxruntime.rs"));

pub fn register() {
    if let Some(library) = EMBEDDED {
        tmqa_metric::backend::embed_library(library);
    }
}
