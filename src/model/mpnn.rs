//! The message-passing network over the part graph: T rounds, each with weights of its own, of GINEConv on the
//! nodes then the edge update network on every candidate pair; a language head on the final nodes.

use burn::nn::{Linear, LinearConfig};
use burn::prelude::*;
use burn::tensor::activation::relu;

use super::edge_update::{EdgeUpdate, EdgeUpdateConfig, JOINT_VECTOR_DIM};
use super::gine::{GineConv, GineConvConfig};

#[derive(Config, Debug)]
pub struct MpnnConfig {
    /// ψ's dimension (the tokenizer's `token_dim`; the paper: 768).
    #[config(default = 256)]
    pub input_dim: usize,
    #[config(default = 256)]
    pub hidden: usize,
    /// The name table's dimension (all-MiniLM-L6-v2: 384).
    #[config(default = 384)]
    pub lang_dim: usize,
    #[config(default = 128)]
    pub edge_hidden: usize,
    /// T, the number of rounds (the paper's Table 1: 1, 3 and 5).
    #[config(default = 3)]
    pub iterations: usize,
}

impl MpnnConfig {
    pub fn init(&self, device: &Device) -> Mpnn {
        let rounds = (0..self.iterations.max(1))
            .map(|t| {
                let input = if t == 0 { self.input_dim } else { self.hidden };
                MpnnRound {
                    conv: GineConvConfig::new(input, self.hidden).init(device),
                    edge: EdgeUpdateConfig::new(self.hidden)
                        .with_hidden(self.edge_hidden)
                        .init(device),
                }
            })
            .collect();
        Mpnn {
            rounds,
            lang_head: LinearConfig::new(self.hidden, self.lang_dim).init(device),
        }
    }
}

#[derive(Module, Debug)]
pub struct MpnnRound {
    conv: GineConv,
    edge: EdgeUpdate,
}

#[derive(Module, Debug)]
pub struct Mpnn {
    rounds: Vec<MpnnRound>,
    lang_head: Linear,
}

/// The network's answer for a batch of graphs.
#[derive(Debug, Clone)]
pub struct MpnnOutput {
    /// [num_nodes, lang_dim]: predicted name embeddings X.
    pub lang: Tensor<2>,
    /// [num_edges, 5]: χ, the last round's joint information vectors.
    pub chi: Tensor<2>,
}

impl Mpnn {
    pub fn iterations(&self) -> usize {
        self.rounds.len()
    }

    /// Edge features start as zeros: connectivity is unknown at inference.
    ///
    /// # Shapes
    /// `psi`: [num_nodes, input_dim]; `edge_index`: [2, num_edges] of (candidate parent, candidate child).
    pub fn forward(&self, psi: Tensor<2>, edge_index: Tensor<2, Int>) -> MpnnOutput {
        let [_, num_edges] = edge_index.dims();
        let mut x = psi;
        let mut e = Tensor::<2>::zeros([num_edges, JOINT_VECTOR_DIM], &x.device());
        for round in &self.rounds {
            x = relu(round.conv.forward(x, edge_index.clone(), e.clone())); // [num_nodes, hidden]
            e = round.edge.forward(x.clone(), edge_index.clone(), e); // [num_edges, 5]
        }
        MpnnOutput {
            lang: self.lang_head.forward(x),
            chi: e,
        }
    }
}
