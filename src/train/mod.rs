//! Training with Burn's Learner: the tokenizer's pretraining and its metrics.

pub mod asdf;
pub mod checkpoint;
pub mod dvae;
pub mod embeddings;
pub mod gnn;
pub mod learner;
pub mod loader;
pub mod metrics;
pub mod renderer;
pub mod run;
pub mod timings;
pub mod tokens;
