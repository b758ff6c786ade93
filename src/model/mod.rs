//! Burn modules: the Point-BERT tokenizer, chamfer part pooling, and the shared Chamfer distance.

pub mod asdf;
pub mod chamfer;
pub mod dvae;
pub mod edge_update;
pub mod gine;
pub mod loss;
pub mod mpnn;
pub mod norm;
pub mod pooling;
