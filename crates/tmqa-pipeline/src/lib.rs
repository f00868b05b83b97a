//! From meshes to scores: the chain mesh -> render -> score of Nehmé et al. (ACM TOG 2023).
//!
//! `tmqa-render` makes the images and `tmqa-metric` scores them; this crate runs the chain.
//! [`stimulus`] renders a reference once (main view, `auto` view or several) and scores its
//! stimuli against it, [`manifest`] does so for a whole `tmqa dataset` manifest (or a
//! cost-balanced shard of it, and merges the shards' results), and [`content`] characterises
//! meshes (paper section 3.2).

pub mod content;
mod error;
pub mod manifest;
pub mod stimulus;

pub use error::{PipelineError, Result};
