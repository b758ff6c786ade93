//! The joint axis head, beyond the paper: for every ordered pair, the joint's axis direction, a point on it and
//! the span of its range, so that a decomposition can be written out as an object a simulator loads.
//!
//! It reads the last round's node embeddings and χ_ij with the two parts' geometry, detached: no gradient flows
//! from it into the paper's network, so the four heads train exactly as they do without it.

use burn::nn::{Linear, LinearConfig};
use burn::prelude::*;
use burn::tensor::activation::relu;

use std::sync::Arc;

use super::edge_update::{JOINT_VECTOR_DIM, pair_features};
use crate::ops::linear::{bias_or_zeros, linear_rows};
use crate::ops::message::EdgeList;
use crate::ops::pair_linear::pair_linear;

/// The head's output layout: the axis (3, not yet of unit length), the pivot in cloud units (3) and the span of
/// the range (radians or cloud units).
pub const AXIS: std::ops::Range<usize> = 0..3;
pub const PIVOT: std::ops::Range<usize> = 3..6;
pub const SPAN: usize = 6;
pub const JOINT_AXIS_DIM: usize = 7;

#[derive(Config, Debug)]
pub struct JointAxisConfig {
    pub node_dim: usize,
    /// g_ij's dimension, or 0.
    pub pair_dim: usize,
    /// The part geometry's dimension, or 0: its first three values are the part's centroid, which the pivot
    /// is predicted from.
    pub geometry_dim: usize,
    #[config(default = 128)]
    pub hidden: usize,
}

impl JointAxisConfig {
    pub fn init(&self, device: &Device) -> JointAxisHead {
        let input = 2 * self.node_dim + JOINT_VECTOR_DIM + self.pair_dim + 2 * self.geometry_dim;
        JointAxisHead {
            layers: vec![
                LinearConfig::new(input, self.hidden).init(device),
                LinearConfig::new(self.hidden, self.hidden).init(device),
                LinearConfig::new(self.hidden, JOINT_AXIS_DIM).init(device),
            ],
        }
    }
}

#[derive(Module, Debug)]
pub struct JointAxisHead {
    layers: Vec<Linear>,
}

impl JointAxisHead {
    /// The pivot is the child's centroid plus a predicted offset: a hinge lies on its part's edge, a short way
    /// from the part's centre, and an offset is easier to regress than a position.
    ///
    /// # Shapes
    /// `x`: [num_nodes, node_dim]; `edges`: num_edges pairs (i, j); `chi`: [num_edges, 5]; `pairs`:
    /// [num_edges, pair_dim]; `geometry`: [num_nodes, geometry_dim]; returns [num_edges, 7] laid out as
    /// [`AXIS`], [`PIVOT`], [`SPAN`].
    pub fn forward(
        &self,
        x: Tensor<2>,
        edges: &Arc<EdgeList>,
        chi: Tensor<2>,
        pairs: Option<Tensor<2>>,
        geometry: Option<Tensor<2>>,
    ) -> Tensor<2> {
        let centroid = geometry.as_ref().map(|g| {
            let targets: Vec<i64> = edges.targets.iter().map(|&t| t as i64).collect();
            let len = targets.len();
            let targets = Tensor::<1, Int>::from_data(TensorData::new(targets, [len]), &g.device());
            g.clone().narrow(1, 0, 3).select(0, targets)
        });
        let mut h = relu(self.first_layer(x, edges, chi, pairs, geometry));
        let last = self.layers.len() - 1;
        for (k, layer) in self.layers.iter().enumerate().skip(1) {
            h = linear_rows(layer, h);
            if k < last {
                h = relu(h);
            }
        }
        match centroid {
            Some(c) => Tensor::cat(
                vec![
                    h.clone().narrow(1, AXIS.start, AXIS.len()),
                    h.clone().narrow(1, PIVOT.start, PIVOT.len()) + c,
                    h.narrow(1, SPAN, 1),
                ],
                1,
            ),
            None => h,
        }
    }

    /// The first Linear over [x_i, x_j, χ_ij, g_ij, geometry_i, geometry_j], as the edge network's is
    /// ([`pair_linear`]): x and the part geometry are per node, so their products are taken once per node and
    /// gathered, and only [χ_ij, g_ij] is multiplied per pair. With 256-wide nodes that is about 1/40 of the
    /// concatenation's per-pair multiply-adds, on a graph of n(n − 1) pairs. The weight is the one Linear's,
    /// its rows regrouped, so checkpoints are unchanged.
    fn first_layer(
        &self,
        x: Tensor<2>,
        edges: &Arc<EdgeList>,
        chi: Tensor<2>,
        pairs: Option<Tensor<2>>,
        geometry: Option<Tensor<2>>,
    ) -> Tensor<2> {
        let layer = &self.layers[0];
        let w = layer.weight.val();
        let d = x.dims()[1];
        let f = pair_features(chi.detach(), pairs);
        let d_f = f.dims()[1];
        let x = x.detach();
        let (nodes, weight) = match geometry {
            Some(g) => {
                let d_g = g.dims()[1];
                let rows = |start: usize, len: usize| w.clone().narrow(0, start, len);
                let weight = Tensor::cat(
                    vec![
                        rows(0, d),
                        rows(2 * d + d_f, d_g),
                        rows(d, d),
                        rows(2 * d + d_f + d_g, d_g),
                        rows(2 * d, d_f),
                    ],
                    0,
                );
                (Tensor::cat(vec![x, g], 1), weight)
            }
            None => (x, w),
        };
        let bias = bias_or_zeros(layer);
        pair_linear(nodes, f, weight, bias, edges)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::Distribution;

    /// Values and the weights' gradients equal the Linear over the concatenation, on both backends.
    #[test]
    fn the_factored_first_layer_is_the_concatenated_linear() {
        for choice in [
            crate::device::DeviceChoice::Ndarray,
            crate::device::DeviceChoice::Flex,
        ] {
            let device = choice.device().autodiff();
            let head = JointAxisConfig::new(6, 3, 4).with_hidden(8).init(&device);
            let random = |shape: [usize; 2]| {
                Tensor::<2>::random(shape, Distribution::Normal(0.0, 1.0), &device)
            };
            let (x, chi, g, geometry) = (
                random([4, 6]),
                random([5, JOINT_VECTOR_DIM]),
                random([5, 3]),
                random([4, 4]),
            );
            let index = Tensor::<2, Int>::from_ints([[0, 1, 2, 3, 0], [1, 2, 3, 0, 2]], &device);
            let edges = Arc::new(EdgeList::new(&index, 4));
            let factored = head.first_layer(
                x.clone(),
                &edges,
                chi.clone(),
                Some(g.clone()),
                Some(geometry.clone()),
            );
            let (i, j) = crate::model::gine::split_edge_index(index);
            let concatenated = head.layers[0].forward(Tensor::cat(
                vec![
                    x.clone().select(0, i.clone()),
                    x.select(0, j.clone()),
                    chi,
                    g,
                    geometry.clone().select(0, i),
                    geometry.select(0, j),
                ],
                1,
            ));
            crate::ops::assert_close(factored.clone(), concatenated.clone(), 1e-5);
            let w = Tensor::<2>::random([5, 8], Distribution::Normal(0.0, 1.0), &device);
            let ours = (factored * w.clone()).sum().backward();
            let reference = (concatenated * w).sum().backward();
            let layer = &head.layers[0];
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
