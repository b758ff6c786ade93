//! The edge update network: three Linear layers, each followed by BatchNorm and an activation, over
//! [x_i, x_j, e_ij] (and, when configured, the pair's geometry g_ij). Its output is the joint information vector
//! χ_ij ∈ R⁵.

use burn::nn::{BatchNorm, BatchNormConfig, Linear, LinearConfig};
use burn::prelude::*;
use burn::tensor::activation::{relu, sigmoid};

use std::sync::Arc;

use super::norm::{
    batch_norm_relu_rows, batch_norm_rows, fold_batch_norm, uses_running_statistics,
};
use crate::ops::linear::{affine_rows, bias_or_zeros, linear_rows};
use crate::ops::message::EdgeList;
use crate::ops::pair_linear::pair_linear;

/// χ_ij's layout.
pub const CONF: usize = 0;
/// Type logits: prismatic, revolute.
pub const TYPE: std::ops::Range<usize> = 1..3;
/// States in [0, 1]: prismatic, revolute.
pub const STATE: std::ops::Range<usize> = 3..5;
pub const JOINT_VECTOR_DIM: usize = 5;

/// [χ_ij, g_ij] (or [e_ij, g_ij]): the per-pair columns a factored first layer multiplies, beside the node
/// products it gathers.
pub(super) fn pair_features(joint: Tensor<2>, pairs: Option<Tensor<2>>) -> Tensor<2> {
    let mut f = vec![joint];
    f.extend(pairs);
    Tensor::cat(f, 1)
}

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
        let edges = Arc::new(EdgeList::new(&edge_index, x.dims()[0]));
        self.forward_on_edges(x, &edges, edge_attr, pairs)
    }

    /// [`forward`](Self::forward) on an edge list already read to the host, which the rounds of
    /// [`super::mpnn::Mpnn`] share.
    pub fn forward_on_edges(
        &self,
        x: Tensor<2>,
        edges: &Arc<EdgeList>,
        edge_attr: Tensor<2>,
        pairs: Option<Tensor<2>>,
    ) -> Tensor<2> {
        // Folding makes one pass over each weight where BatchNorm makes four over the rows: it pays from a few
        // hundred pairs on, and a small object keeps the plain layers.
        let folding_pays = 4 * edges.sources.len() >= self.layers[0].weight.dims()[0];
        if folding_pays && uses_running_statistics(&self.norms[0], &x.device()) {
            return self.forward_folded(x, edges, edge_attr, pairs);
        }
        let mut h = self.first_layer(x, edges, edge_attr, pairs);
        let last = self.layers.len() - 1;
        for (k, (layer, norm)) in self.layers.iter().zip(&self.norms).enumerate() {
            if k > 0 {
                h = linear_rows(layer, h);
            }
            h = if k < last {
                batch_norm_relu_rows(norm, h)
            } else {
                batch_norm_rows(norm, h)
            };
        }
        Self::activate_output(h)
    }

    /// [`forward_on_edges`](Self::forward_on_edges) at inference: each BatchNorm folded into the Linear before it
    /// ([`fold_batch_norm`]), the same maths up to float rounding.
    fn forward_folded(
        &self,
        x: Tensor<2>,
        edges: &Arc<EdgeList>,
        edge_attr: Tensor<2>,
        pairs: Option<Tensor<2>>,
    ) -> Tensor<2> {
        let fold = |k: usize| {
            let layer = &self.layers[k];
            fold_batch_norm(
                layer.weight.val(),
                layer.bias.as_ref().map(|b| b.val()),
                &self.norms[k],
            )
        };
        let (weight, bias) = fold(0);
        let f = pair_features(edge_attr, pairs);
        let mut h = pair_linear(x, f, weight, bias, edges);
        // ReLU follows every layer but the last.
        for k in 1..self.layers.len() {
            let (weight, bias) = fold(k);
            h = affine_rows(relu(h), weight, Some(bias));
        }
        Self::activate_output(h)
    }

    /// Identity on the confidence and type logits, a sigmoid on the two states.
    fn activate_output(h: Tensor<2>) -> Tensor<2> {
        let logits = h.clone().narrow(1, 0, STATE.start); // [E, 3]
        let states = sigmoid(h.narrow(1, STATE.start, STATE.len())); // [E, 2]
        Tensor::cat(vec![logits, states], 1)
    }
}

impl EdgeUpdate {
    /// The first Linear over [x_i, x_j, e_ij, g_ij], as W₁x_i + W₂x_j + W₃[e_ij, g_ij] + b: W₁x and W₂x are
    /// computed once per node and gathered per edge, the same math as the concatenation with about a third of its
    /// multiply-adds (a graph of n parts has n(n − 1) edges). The weights are the one Linear's, split by rows;
    /// [`pair_linear`] is the op.
    fn first_layer(
        &self,
        x: Tensor<2>,
        edges: &Arc<EdgeList>,
        edge_attr: Tensor<2>,
        pairs: Option<Tensor<2>>,
    ) -> Tensor<2> {
        let layer = &self.layers[0];
        let f = pair_features(edge_attr, pairs);
        let bias = bias_or_zeros(layer);
        pair_linear(x, f, layer.weight.val(), bias, edges)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::Distribution;

    /// At inference the folded network gives what Linear, BatchNorm on its running statistics and the activation
    /// give layer by layer, on both backends.
    #[test]
    fn the_folded_inference_is_linear_then_batch_norm() {
        for choice in [
            crate::device::DeviceChoice::Ndarray,
            crate::device::DeviceChoice::Flex,
        ] {
            let device = choice.device();
            let mut net = EdgeUpdateConfig::new(6)
                .with_hidden(8)
                .with_pair_dim(3)
                .init(&device);
            let random = |shape: [usize; 2]| {
                Tensor::<2>::random(shape, Distribution::Normal(0.0, 1.0), &device)
            };
            let vector = |n: usize, low: f64| {
                Tensor::<1>::random([n], Distribution::Uniform(low, low + 2.0), &device)
            };
            for norm in &mut net.norms {
                let n = norm.gamma.dims()[0];
                norm.gamma = burn::module::Param::from_tensor(vector(n, -1.0));
                norm.beta = burn::module::Param::from_tensor(vector(n, -1.0));
                norm.running_mean = burn::module::RunningState::new(vector(n, -1.0));
                norm.running_var = burn::module::RunningState::new(vector(n, 0.1));
            }
            let (x, e, g) = (random([4, 6]), random([5, 5]), random([5, 3]));
            let index = Tensor::<2, Int>::from_ints([[0, 1, 2, 3, 0], [1, 2, 3, 0, 2]], &device);
            let edges = Arc::new(EdgeList::new(&index, 4));
            let folded = net.forward_folded(x.clone(), &edges, e.clone(), Some(g.clone()));
            let mut h = net.first_layer(x, &edges, e, Some(g));
            for k in 0..3 {
                if k > 0 {
                    h = net.layers[k].forward(h);
                }
                h = net.norms[k].forward(h);
                if k < 2 {
                    h = relu(h);
                }
            }
            crate::ops::assert_close(folded, EdgeUpdate::activate_output(h), 1e-5);
        }
    }

    /// Values and every gradient equal the one Linear over the concatenation, on both backends.
    #[test]
    fn the_factored_first_layer_is_the_concatenated_linear() {
        for choice in [
            crate::device::DeviceChoice::Ndarray,
            crate::device::DeviceChoice::Flex,
        ] {
            let device = choice.device().autodiff();
            let net = EdgeUpdateConfig::new(6)
                .with_hidden(8)
                .with_pair_dim(3)
                .init(&device);
            let random = |shape: [usize; 2]| {
                Tensor::<2>::random(shape, Distribution::Normal(0.0, 1.0), &device).require_grad()
            };
            let (x, e, g) = (random([4, 6]), random([5, 5]), random([5, 3]));
            let index = Tensor::<2, Int>::from_ints([[0, 1, 2, 3, 0], [1, 2, 3, 0, 2]], &device);
            let edges = Arc::new(EdgeList::new(&index, 4));
            let factored = net.first_layer(x.clone(), &edges, e.clone(), Some(g.clone()));
            let (i, j) = crate::model::gine::split_edge_index(index);
            let concatenated = net.layers[0].forward(Tensor::cat(
                vec![
                    x.clone().select(0, i),
                    x.clone().select(0, j),
                    e.clone(),
                    g.clone(),
                ],
                1,
            ));
            crate::ops::assert_close(factored.clone(), concatenated.clone(), 1e-5);
            let w = Tensor::<2>::random([5, 8], Distribution::Normal(0.0, 1.0), &device);
            let ours = (factored * w.clone()).sum().backward();
            let reference = (concatenated * w).sum().backward();
            for t in [&x, &e, &g] {
                crate::ops::assert_close(t.grad(&ours).unwrap(), t.grad(&reference).unwrap(), 1e-5);
            }
            let layer = &net.layers[0];
            crate::ops::assert_close(
                layer.weight.grad(&ours).unwrap(),
                layer.weight.grad(&reference).unwrap(),
                1e-5,
            );
            let bias = layer.bias.as_ref().unwrap();
            crate::ops::assert_close(
                bias.grad(&ours).unwrap(),
                bias.grad(&reference).unwrap(),
                1e-5,
            );
        }
    }
}
