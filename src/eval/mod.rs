//! Evaluation: decoding predictions into kinematic trees.

pub mod arborescence;
pub mod metrics;
