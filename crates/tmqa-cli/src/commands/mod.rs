pub mod common;
pub mod progress;
pub mod render;
