//! The joint axis head, beyond the paper: for every ordered pair, the joint's axis direction, a point on it and
//! the span of its range, so that a decomposition can be written out as an object a simulator loads.
//!
//! It reads the last round's node embeddings and χ_ij with the two parts' geometry, detached: no gradient flows
//! from it into the paper's network, so the four heads train exactly as they do without it.

use burn::nn::{Linear, LinearConfig};
use burn::prelude::*;
use burn::tensor::activation::relu;

use super::edge_update::JOINT_VECTOR_DIM;
use crate::ops::linear::linear_rows;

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
    /// `x`: [num_nodes, node_dim]; `edge_index`: [2, num_edges]; `chi`: [num_edges, 5]; `pairs`: [num_edges,
    /// pair_dim]; `geometry`: [num_nodes, geometry_dim]; returns [num_edges, 7] laid out as [`AXIS`], [`PIVOT`],
    /// [`SPAN`].
    pub fn forward(
        &self,
        x: Tensor<2>,
        edge_index: Tensor<2, Int>,
        chi: Tensor<2>,
        pairs: Option<Tensor<2>>,
        geometry: Option<Tensor<2>>,
    ) -> Tensor<2> {
        let [_, num_edges] = edge_index.dims();
        let source = edge_index.clone().narrow(0, 0, 1).reshape([num_edges]);
        let target = edge_index.narrow(0, 1, 1).reshape([num_edges]);
        let x = x.detach();
        let mut inputs = vec![
            x.clone().select(0, source.clone()),
            x.select(0, target.clone()),
            chi.detach(),
        ];
        inputs.extend(pairs);
        let mut centroid = None;
        if let Some(geometry) = geometry {
            let child = geometry.clone().select(0, target);
            centroid = Some(child.clone().narrow(1, 0, 3));
            inputs.push(geometry.select(0, source));
            inputs.push(child);
        }
        let mut h = Tensor::cat(inputs, 1);
        let last = self.layers.len() - 1;
        for (k, layer) in self.layers.iter().enumerate() {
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
}
