pub mod characterize;
pub mod common;
pub mod dataset;
pub mod demo;
pub mod distort;
pub mod progress;
pub mod render;
pub mod score;
