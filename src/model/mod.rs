//! Burn modules: the Point-BERT tokenizer, chamfer part pooling, and the shared Chamfer distance.

pub mod chamfer;
pub mod dvae;
pub mod pooling;
