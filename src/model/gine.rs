//! GINEConv (Hu et al., 2020), the message-passing layer the paper runs through PyG:
//!
//! x_i' = h((1 + ε) · x_i + Σ_{j → i} ReLU(x_j + W_e · e_ji)), with h = Linear-BN-ReLU-Linear.
//!
//! Message, aggregate and update are separate methods, as in PyG's `gine_conv.py`; `forward` runs the first two as
//! one op ([`relu_message_sum`]), and a test holds it to them.

use std::sync::Arc;

use super::norm::batch_norm_relu_rows;
use crate::ops::linear::linear_rows;
use crate::ops::message::{EdgeList, relu_message_sum};
use burn::nn::{BatchNorm, BatchNormConfig, Linear, LinearConfig};
use burn::prelude::*;
use burn::tensor::IndexingUpdateOp;
use burn::tensor::activation::relu;

/// How the messages arriving at a node combine.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Aggregation {
    /// GINE's (and PyG's default): Σ_j. On the complete candidate graph it grows with the part count, so an
    /// object with more parts than training showed feeds the update network values it never saw.
    Sum,
    /// The sum divided by the in-degree: the same for 3 parts as for 8.
    Mean,
}

#[derive(Config, Debug)]
pub struct GineConvConfig {
    pub input: usize,
    pub output: usize,
    /// Dimension of the edge features e.
    #[config(default = 5)]
    pub edge_dim: usize,
    /// ε's starting value; learned when `train_eps`.
    #[config(default = 0.0)]
    pub eps: f64,
    #[config(default = true)]
    pub train_eps: bool,
    #[config(default = "Aggregation::Sum")]
    pub aggregation: Aggregation,
}

impl GineConvConfig {
    pub fn init(&self, device: &Device) -> GineConv {
        let eps = Tensor::<1>::from_floats([self.eps as f32], device);
        GineConv {
            edge_lin: LinearConfig::new(self.edge_dim, self.input).init(device),
            nn_first: LinearConfig::new(self.input, self.output).init(device),
            nn_bn: BatchNormConfig::new(self.output).init(device),
            nn_second: LinearConfig::new(self.output, self.output).init(device),
            eps: burn::module::Param::from_tensor(eps).set_require_grad(self.train_eps),
            mean: self.aggregation == Aggregation::Mean,
        }
    }
}

#[derive(Module, Debug)]
pub struct GineConv {
    /// W_e: edge features to the node dimension.
    edge_lin: Linear,
    nn_first: Linear,
    nn_bn: BatchNorm,
    nn_second: Linear,
    eps: burn::module::Param<Tensor<1>>,
    /// [`Aggregation::Mean`] when set.
    mean: bool,
}

impl GineConv {
    /// ReLU(x_j + W_e · e_ji) for every edge (j, i).
    ///
    /// # Shapes
    /// `x_source`: [num_edges, input]; `edge_attr`: [num_edges, edge_dim]; returns [num_edges, input].
    pub fn message(&self, x_source: Tensor<2>, edge_attr: Tensor<2>) -> Tensor<2> {
        relu(x_source + linear_rows(&self.edge_lin, edge_attr))
    }

    /// Sum (or mean) of the messages arriving at each node, a scatter-add over targets.
    ///
    /// # Shapes
    /// `messages`: [num_edges, input]; `targets`: [num_edges]; returns [num_nodes, input].
    pub fn aggregate(
        &self,
        messages: Tensor<2>,
        targets: Tensor<1, Int>,
        num_nodes: usize,
    ) -> Tensor<2> {
        let [num_edges, d] = messages.dims();
        let device = messages.device();
        let sum = Tensor::zeros([num_nodes, d], &device).select_assign(
            0,
            targets.clone(),
            messages,
            IndexingUpdateOp::Add,
        );
        if !self.mean {
            return sum;
        }
        let degree = Tensor::<2>::zeros([num_nodes, 1], &device).select_assign(
            0,
            targets,
            Tensor::ones([num_edges, 1], &device),
            IndexingUpdateOp::Add,
        );
        sum / degree.clamp_min(1.0)
    }

    /// h((1 + ε) · x_i + aggregated_i).
    ///
    /// # Shapes
    /// `x`, `aggregated`: [num_nodes, input]; returns [num_nodes, output].
    pub fn update(&self, x: Tensor<2>, aggregated: Tensor<2>) -> Tensor<2> {
        let one_plus_eps = self.eps.val().add_scalar(1.0).unsqueeze_dim::<2>(0); // [1, 1]
        let h = x * one_plus_eps + aggregated;
        let hidden = batch_norm_relu_rows(&self.nn_bn, linear_rows(&self.nn_first, h));
        linear_rows(&self.nn_second, hidden)
    }

    /// [`forward_on_edges`](Self::forward_on_edges) with every edge feature zero, as in the first round: W_e · 0 + b
    /// is the bias, one row that every edge shares, so the [num_edges, input] product of zeros is never taken. The
    /// values are the same, and so are the gradients; W_e's, which is zero, is not computed.
    ///
    /// # Shapes
    /// `x`: [num_nodes, input]; `edges`: (source j, target i) pairs; returns [num_nodes, output].
    pub fn forward_from_zero_edges(&self, x: Tensor<2>, edges: &Arc<EdgeList>) -> Tensor<2> {
        let input = x.dims()[1];
        let w = match &self.edge_lin.bias {
            Some(bias) => bias.val().reshape([1, input]),
            None => Tensor::zeros([1, input], &x.device()),
        };
        let aggregated = relu_message_sum(x.clone(), w, edges, self.mean);
        self.update(x, aggregated)
    }

    /// # Shapes
    /// `x`: [num_nodes, input]; `edge_index`: [2, num_edges] of (source j, target i); `edge_attr`:
    /// [num_edges, edge_dim]; returns [num_nodes, output].
    pub fn forward(
        &self,
        x: Tensor<2>,
        edge_index: Tensor<2, Int>,
        edge_attr: Tensor<2>,
    ) -> Tensor<2> {
        let edges = Arc::new(EdgeList::new(&edge_index, x.dims()[0]));
        self.forward_on_edges(x, &edges, edge_attr)
    }

    /// [`forward`](Self::forward) on an edge list already read to the host, which the rounds of
    /// [`super::mpnn::Mpnn`] share.
    pub fn forward_on_edges(
        &self,
        x: Tensor<2>,
        edges: &Arc<EdgeList>,
        edge_attr: Tensor<2>,
    ) -> Tensor<2> {
        // `message` then `aggregate`, as one op.
        let w = linear_rows(&self.edge_lin, edge_attr);
        let aggregated = relu_message_sum(x.clone(), w, edges, self.mean);
        self.update(x, aggregated)
    }
}

/// The two rows of `edge_index` ([2, num_edges]): sources and targets, each [num_edges].
pub fn split_edge_index(edge_index: Tensor<2, Int>) -> (Tensor<1, Int>, Tensor<1, Int>) {
    let [_, num_edges] = edge_index.dims();
    let sources = edge_index.clone().narrow(0, 0, 1).reshape([num_edges]);
    let targets = edge_index.narrow(0, 1, 1).reshape([num_edges]);
    (sources, targets)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::device::DeviceChoice;
    use burn::tensor::Distribution;

    /// `forward`, with its fused message sum, is `message`, `aggregate` and `update` composed.
    #[test]
    fn forward_is_message_aggregate_update() {
        for aggregation in [Aggregation::Sum, Aggregation::Mean] {
            let device = DeviceChoice::Flex.device();
            let conv = GineConvConfig::new(6, 4)
                .with_aggregation(aggregation)
                .init(&device);
            let x = Tensor::<2>::random([4, 6], Distribution::Normal(0.0, 1.0), &device);
            let e = Tensor::<2>::random([5, 5], Distribution::Normal(0.0, 1.0), &device);
            let index = Tensor::<2, Int>::from_ints([[0, 1, 2, 3, 1], [1, 0, 3, 2, 2]], &device);
            let fused = conv.forward(x.clone(), index.clone(), e.clone());
            let (sources, targets) = split_edge_index(index);
            let messages = conv.message(x.clone().select(0, sources), e);
            let composed = conv.update(x, conv.aggregate(messages, targets, 4));
            crate::ops::assert_close(fused, composed, 1e-5);
        }
    }

    /// The first round's shortcut gives the values and gradients of the layer run on zero edge features.
    #[test]
    fn zero_edge_features_give_the_plain_forward() {
        for choice in [DeviceChoice::Ndarray, DeviceChoice::Flex] {
            for aggregation in [Aggregation::Sum, Aggregation::Mean] {
                let device = choice.device().autodiff();
                let conv = GineConvConfig::new(6, 4)
                    .with_aggregation(aggregation)
                    .init(&device);
                let x = Tensor::<2>::random([4, 6], Distribution::Normal(0.0, 1.0), &device)
                    .require_grad();
                let index =
                    Tensor::<2, Int>::from_ints([[0, 1, 2, 3, 1], [1, 0, 3, 2, 2]], &device);
                let zeros = Tensor::<2>::zeros([5, 5], &device);
                let edges = Arc::new(EdgeList::new(&index, 4));
                let shortcut = conv.forward_from_zero_edges(x.clone(), &edges);
                let plain = conv.forward(x.clone(), index, zeros);
                crate::ops::assert_close(shortcut.clone(), plain.clone(), 1e-5);
                let w = Tensor::<2>::random([4, 4], Distribution::Normal(0.0, 1.0), &device);
                let g_shortcut = (shortcut * w.clone()).sum().backward();
                let g_plain = (plain * w).sum().backward();
                let pairs = [
                    (x.grad(&g_shortcut), x.grad(&g_plain)),
                    (
                        conv.nn_first.weight.grad(&g_shortcut),
                        conv.nn_first.weight.grad(&g_plain),
                    ),
                ];
                for (a, b) in pairs {
                    crate::ops::assert_close(a.unwrap(), b.unwrap(), 1e-5);
                }
                let bias = conv.edge_lin.bias.as_ref().unwrap();
                crate::ops::assert_close(
                    bias.grad(&g_shortcut).unwrap(),
                    bias.grad(&g_plain).unwrap(),
                    1e-5,
                );
                crate::ops::assert_close(
                    conv.eps.grad(&g_shortcut).unwrap(),
                    conv.eps.grad(&g_plain).unwrap(),
                    1e-5,
                );
            }
        }
    }
}
