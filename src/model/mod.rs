//! The paper's modules, as plain Burn modules named with its terms: the Point-BERT dVAE tokenizer
//! ([`dvae`]), chamfer-softmax part pooling ([`pooling`]), GINEConv ([`gine`]), the edge update network
//! ([`edge_update`]), the message-passing network that runs them ([`mpnn`]), the loss ([`loss`]), the Chamfer
//! distance both share ([`chamfer`]) and the A-SDF auto-decoder baseline ([`asdf`]).
//!
//! Each calls its CPU fast path through one function of [`crate::ops`], so a file reads as its formula.

pub mod asdf;
pub mod chamfer;
pub mod dvae;
pub mod edge_update;
pub mod gine;
pub mod joint_axis;
pub mod loss;
pub mod mpnn;
pub mod norm;
pub mod pooling;
