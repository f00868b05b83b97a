//! From meshes to scores: the chain mesh -> render -> score of Nehmé et al. (ACM TOG 2023).
//!
//! `tmqa-render` makes the images and `tmqa-metric` scores them; this crate runs the chain.
//! [`stimulus`] renders a reference once (main view, `auto` view or several) and scores its
//! stimuli against it, [`manifest`] does so for a whole `tmqa dataset` manifest (or a
//! cost-balanced shard of it, and merges the shards' results), and [`content`] characterises
//! meshes (paper section 3.2). [`panel`] computes the metrics the paper compares with (HDR-VDP-2,
//! iCID, CMDM and the image baselines) on the same renders and meshes.

pub mod content;
mod error;
pub mod manifest;
pub mod panel;
pub mod stimulus;

pub use error::{PipelineError, Result};
