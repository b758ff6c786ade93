//! Evaluation: decoding predictions into kinematic trees.

pub mod arborescence;
