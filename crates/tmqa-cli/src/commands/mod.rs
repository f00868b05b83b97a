pub mod common;
pub mod dataset;
pub mod distort;
pub mod progress;
pub mod render;
