//! Evaluation: the paper's metrics, decoding predictions into kinematic trees, and the `eval` command's runs and
//! tables.

pub mod arborescence;
pub mod asdf;
pub mod batch_metrics;
pub mod evaluate;
pub mod metrics;
pub mod prepared;
pub mod report;
pub mod table3;
pub mod turns;
