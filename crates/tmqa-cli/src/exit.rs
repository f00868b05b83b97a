//! Exit codes that mean something to a pipeline, and the one place errors are printed.
//!
//! 0 success; 1 a failure while working (rendering, inference, writing); 2 bad usage (clap's
//! own code); 3 bad input data (a missing, corrupt or inconsistent mesh, texture, image or
//! model); 4 no usable graphics device.

use std::process::ExitCode;

/// Marks an error as bad usage: an option value out of range, an output that would
/// overwrite an input (exit code 2, as clap's own usage errors).
#[derive(Debug)]
pub struct Usage;

impl std::fmt::Display for Usage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("bad usage")
    }
}

impl std::error::Error for Usage {}

/// Marks an error as caused by the user's input data (exit code 3).
#[derive(Debug)]
pub struct BadInput;

impl std::fmt::Display for BadInput {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("bad input")
    }
}

impl std::error::Error for BadInput {}

pub fn report(result: anyhow::Result<()>) -> ExitCode {
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err:#}");
            ExitCode::from(code_for(&err))
        }
    }
}

fn code_for(err: &anyhow::Error) -> u8 {
    // `.context(BadInput)` is found by downcasting the error itself, not its chain.
    if err.downcast_ref::<Usage>().is_some() {
        return 2;
    }
    if err.downcast_ref::<BadInput>().is_some() {
        return 3;
    }
    for cause in err.chain() {
        if cause.is::<Usage>() {
            return 2;
        }
        if cause
            .downcast_ref::<tmqa_mesh::MeshError>()
            .is_some_and(tmqa_mesh::MeshError::is_bad_input)
            || cause.is::<BadInput>()
        {
            return 3;
        }
        if cause
            .downcast_ref::<tmqa_metric::MetricError>()
            .is_some_and(tmqa_metric::MetricError::is_bad_input)
        {
            return 3;
        }
        if cause
            .downcast_ref::<tmqa_pipeline::PipelineError>()
            .is_some_and(tmqa_pipeline::PipelineError::is_bad_input)
        {
            return 3;
        }
        if cause
            .downcast_ref::<tmqa_study::FormatError>()
            .is_some_and(tmqa_study::FormatError::is_bad_input)
        {
            return 3;
        }
        if let Some(render) = cause.downcast_ref::<tmqa_render::RenderError>() {
            return if render.is_no_device() { 4 } else { 1 };
        }
    }
    1
}
