//! Part graphs for message passing: the name table, samples with targets, splits, datasets and batches.

mod batch;
mod dataset;
mod names;
mod sample;

pub use batch::{BatchCounts, GraphBatch, GraphBatcher};
pub use dataset::{
    DataSource, DatasetConfig, GraphDataset, LoadedModels, SampledObject, SkippedObject, Split,
    SplitDatasets, category_key, category_selected, distinct_objects, item_at, pose_rng,
    split_instances, stable_hash,
};
pub use names::{DEFAULT_NAME_TABLE, NameTable, cosine, dot};
pub use sample::{EdgeTarget, GraphSample, JointType, candidate_pairs, pair_index};
