//! The edge update network: three Linear layers, each followed by BatchNorm and an activation, over
//! [x_i, x_j, e_ij] (and, when configured, the pair's geometry g_ij). Its output is the joint information vector
//! χ_ij ∈ R⁵.

use burn::nn::{BatchNorm, BatchNormConfig, Linear, LinearConfig};
use burn::prelude::*;
use burn::tensor::activation::sigmoid;

use super::gine::split_edge_index;
use super::norm::{batch_norm_relu_rows, batch_norm_rows};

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
        let mut h = self.first_layer(x, i, j, edge_attr, pairs);
        let last = self.layers.len() - 1;
        for (k, (layer, norm)) in self.layers.iter().zip(&self.norms).enumerate() {
            if k > 0 {
                h = layer.forward(h);
            }
            h = if k < last {
                batch_norm_relu_rows(norm, h)
            } else {
                batch_norm_rows(norm, h)
            };
        }
        let logits = h.clone().narrow(1, 0, STATE.start); // [E, 3]
        let states = sigmoid(h.narrow(1, STATE.start, STATE.len())); // [E, 2]
        Tensor::cat(vec![logits, states], 1)
    }
}

impl EdgeUpdate {
    /// The first Linear over [x_i, x_j, e_ij, g_ij], as W₁x_i + W₂x_j + W₃[e_ij, g_ij] + b: W₁x and W₂x are
    /// computed once per node and gathered per edge, the same math as the concatenation with about a third of its
    /// multiply-adds (a graph of n parts has n(n − 1) edges). The weights are the one Linear's, split by rows.
    fn first_layer(
        &self,
        x: Tensor<2>,
        i: Tensor<1, Int>,
        j: Tensor<1, Int>,
        edge_attr: Tensor<2>,
        pairs: Option<Tensor<2>>,
    ) -> Tensor<2> {
        let layer = &self.layers[0];
        let weight = layer.weight.val(); // [2·node_dim + 5 + pair_dim, hidden]
        let [rows, hidden] = weight.dims();
        let node_dim = x.dims()[1];
        let w_i = weight.clone().narrow(0, 0, node_dim);
        let w_j = weight.clone().narrow(0, node_dim, node_dim);
        let w_e = weight.narrow(0, 2 * node_dim, rows - 2 * node_dim);
        let mut edge = vec![edge_attr];
        edge.extend(pairs);
        let edge = Tensor::cat(edge, 1);
        let mut h =
            x.clone().matmul(w_i).select(0, i) + x.matmul(w_j).select(0, j) + edge.matmul(w_e);
        if let Some(bias) = &layer.bias {
            h = h + bias.val().reshape([1, hidden]);
        }
        h
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::Distribution;

    #[test]
    fn the_factored_first_layer_is_the_concatenated_linear() {
        let device = crate::device::DeviceChoice::Ndarray.device();
        let net = EdgeUpdateConfig::new(6)
            .with_hidden(8)
            .with_pair_dim(3)
            .init(&device);
        let x = Tensor::<2>::random([4, 6], Distribution::Normal(0.0, 1.0), &device);
        let e = Tensor::<2>::random([5, 5], Distribution::Normal(0.0, 1.0), &device);
        let g = Tensor::<2>::random([5, 3], Distribution::Normal(0.0, 1.0), &device);
        let i = Tensor::<1, Int>::from_ints([0, 1, 2, 3, 0], &device);
        let j = Tensor::<1, Int>::from_ints([1, 2, 3, 0, 2], &device);
        let factored = net.first_layer(x.clone(), i.clone(), j.clone(), e.clone(), Some(g.clone()));
        let concatenated = net.layers[0].forward(Tensor::cat(
            vec![x.clone().select(0, i), x.select(0, j), e, g],
            1,
        ));
        crate::model::assert_close(factored, concatenated, 1e-5);
    }
}
