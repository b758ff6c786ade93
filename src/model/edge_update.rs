//! The edge update network: three Linear layers, each followed by BatchNorm and an activation, over
//! [x_i, x_j, e_ij] (and, when configured, the pair's geometry g_ij). Its output is the joint information vector
//! χ_ij ∈ R⁵.

use burn::nn::{BatchNorm, BatchNormConfig, Linear, LinearConfig};
use burn::prelude::*;
use burn::tensor::activation::{relu, sigmoid};

use super::gine::split_edge_index;

/// χ_ij's layout.
pub const CONF: usize = 0;
/// Type logits: prismatic, revolute.
pub const TYPE: std::ops::Range<usize> = 1..3;
/// States in [0, 1]: prismatic, revolute.
pub const STATE: std::ops::Range<usize> = 3..5;
pub const JOINT_VECTOR_DIM: usize = 5;

#[derive(Config, Debug)]
pub struct EdgeUpdateConfig {
    pub node_dim: usize,
    #[config(default = 128)]
    pub hidden: usize,
    /// g_ij's dimension; 0 is the paper's network, over [x_i, x_j, e_ij] alone.
    #[config(default = 0)]
    pub pair_dim: usize,
}

impl EdgeUpdateConfig {
    pub fn init(&self, device: &Device) -> EdgeUpdate {
        let input = 2 * self.node_dim + JOINT_VECTOR_DIM + self.pair_dim;
        EdgeUpdate {
            layers: vec![
                LinearConfig::new(input, self.hidden).init(device),
                LinearConfig::new(self.hidden, self.hidden).init(device),
                LinearConfig::new(self.hidden, JOINT_VECTOR_DIM).init(device),
            ],
            norms: vec![
                BatchNormConfig::new(self.hidden).init(device),
                BatchNormConfig::new(self.hidden).init(device),
                BatchNormConfig::new(JOINT_VECTOR_DIM).init(device),
            ],
        }
    }
}

#[derive(Module, Debug)]
pub struct EdgeUpdate {
    layers: Vec<Linear>,
    norms: Vec<BatchNorm>,
}

impl EdgeUpdate {
    /// The first two layers use ReLU; the last one's activation is the output's: identity on the confidence and
    /// type logits, a sigmoid on the two states.
    ///
    /// # Shapes
    /// `x`: [num_nodes, node_dim]; `edge_index`: [2, num_edges] of (i, j); `edge_attr`: [num_edges, 5];
    /// `pairs`: [num_edges, pair_dim] when `pair_dim` > 0; returns χ: [num_edges, 5].
    pub fn forward(
        &self,
        x: Tensor<2>,
        edge_index: Tensor<2, Int>,
        edge_attr: Tensor<2>,
        pairs: Option<Tensor<2>>,
    ) -> Tensor<2> {
        let (i, j) = split_edge_index(edge_index);
        let mut parts = vec![x.clone().select(0, i), x.select(0, j), edge_attr];
        parts.extend(pairs);
        let mut h = Tensor::cat(parts, 1);
        let last = self.layers.len() - 1;
        for (k, (layer, norm)) in self.layers.iter().zip(&self.norms).enumerate() {
            h = norm.forward(layer.forward(h));
            if k < last {
                h = relu(h);
            }
        }
        let logits = h.clone().narrow(1, 0, STATE.start); // [E, 3]
        let states = sigmoid(h.narrow(1, STATE.start, STATE.len())); // [E, 2]
        Tensor::cat(vec![logits, states], 1)
    }
}
