//! The message-passing network over the part graph: T rounds, each with weights of its own, of GINEConv on the
//! nodes then the edge update network on every candidate pair; a language head on the final nodes.

use std::sync::Arc;

use burn::nn::{Linear, LinearConfig};
use burn::prelude::*;
use burn::tensor::activation::relu;

use super::edge_update::{EdgeUpdate, EdgeUpdateConfig, JOINT_VECTOR_DIM};
use super::gine::{Aggregation, GineConv, GineConvConfig};
use super::joint_axis::{JointAxisConfig, JointAxisHead};
use crate::ops::linear::linear_rows;
use crate::ops::message::EdgeList;

#[derive(Config, Debug)]
pub struct MpnnConfig {
    /// ψ's dimension (the tokenizer's `token_dim`; the paper: 768).
    #[config(default = 256)]
    pub input_dim: usize,
    /// Part geometry beside ψ ([`crate::cloud::PART_GEOMETRY_DIM`] values: centroid, box, spread, size), or 0
    /// for the paper's node features, ψ alone.
    #[config(default = 16)]
    pub geometry_dim: usize,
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
    /// g_ij beside [x_i, x_j, e_ij] in every edge update ([`crate::cloud::PAIR_GEOMETRY_DIM`] values: centroid
    /// offset, distances between the two parts and how they compare with j's other candidates), or 0 for the paper's edge network.
    #[config(default = 7)]
    pub pair_geometry_dim: usize,
    /// GINE's sum, or the mean, which carries to objects with more parts than training showed.
    #[config(default = "Aggregation::Mean")]
    pub aggregation: Aggregation,
    /// The hidden width of the joint axis head ([`super::joint_axis`]), or `null` for the paper's four heads
    /// alone (configs written before the head read so).
    #[config(default = "Some(128)")]
    pub axis_hidden: Option<usize>,
    /// Read each pair's predicted axis as the nearest principal direction of its two parts' points, or the
    /// vertical ([`crate::cloud::part_directions`]): on real objects the regressed axis lands near the right
    /// one more often than on it. Changes no weight; `null` (configs written before it) is the head's own
    /// answer.
    #[config(default = "Some(true)")]
    pub axis_snap: Option<bool>,
    /// Read each revolute pair's predicted pivot as the corner or edge midpoint of the child's cross-section
    /// beside the parent ([`crate::cloud::hinge_pivot`]), after any axis snap. Changes no weight; `null`
    /// (configs written before it) is the head's own answer.
    #[config(default = "Some(true)")]
    pub pivot_snap: Option<bool>,
    /// Read every cloud at this many headings about z, a whole turn divided evenly, and average the answers in
    /// the cloud's own frame ([`crate::eval::turns`]): its test split, `eval` and `decompose`. Each turn costs
    /// one more tokenizer and network pass. Changes no weight; `null` is one reading.
    pub turns: Option<usize>,
}

impl MpnnConfig {
    pub fn init(&self, device: &Device) -> Mpnn {
        let rounds = (0..self.iterations.max(1))
            .map(|t| {
                let input = if t == 0 {
                    self.input_dim + self.geometry_dim
                } else {
                    self.hidden
                };
                MpnnRound {
                    conv: GineConvConfig::new(input, self.hidden)
                        .with_aggregation(self.aggregation)
                        .init(device),
                    edge: EdgeUpdateConfig::new(self.hidden)
                        .with_hidden(self.edge_hidden)
                        .with_pair_dim(self.pair_geometry_dim)
                        .init(device),
                }
            })
            .collect();
        let lang_head = LinearConfig::new(self.hidden, self.lang_dim).init(device);
        // Initialised last, so that the paper's weights draw the same numbers with or without it.
        let axis_head = self.axis_hidden.map(|hidden| {
            JointAxisConfig::new(self.hidden, self.pair_geometry_dim, self.geometry_dim)
                .with_hidden(hidden)
                .init(device)
        });
        Mpnn {
            rounds,
            lang_head,
            axis_head,
            input_dim: self.input_dim,
            snap_axes: self.axis_snap == Some(true),
            snap_pivots: self.pivot_snap == Some(true),
            turns: self.turns.unwrap_or(1).max(1),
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
    axis_head: Option<JointAxisHead>,
    /// Where the part geometry starts in a node's features.
    #[module(skip)]
    input_dim: usize,
    #[module(skip)]
    snap_axes: bool,
    #[module(skip)]
    snap_pivots: bool,
    #[module(skip)]
    turns: usize,
}

/// The network's answer for a batch of graphs.
#[derive(Debug, Clone)]
pub struct MpnnOutput {
    /// [num_nodes, lang_dim]: predicted name embeddings X.
    pub lang: Tensor<2>,
    /// [num_edges, 5]: χ, the last round's joint information vectors.
    pub chi: Tensor<2>,
    /// [num_edges, 7]: the joint axis head's answer ([`super::joint_axis::AXIS`], `PIVOT`, `SPAN`), when the
    /// model has the head.
    pub joint_axis: Option<Tensor<2>>,
}

impl Mpnn {
    pub fn iterations(&self) -> usize {
        self.rounds.len()
    }

    /// Whether the axis head's answers are read snapped to the parts' directions ([`MpnnConfig::axis_snap`]);
    /// never without the head, so that callers skip the parts' directions there is nothing to snap to.
    pub fn snaps_axes(&self) -> bool {
        self.snap_axes && self.axis_head.is_some()
    }

    /// Readings per cloud ([`MpnnConfig::turns`]), at least one.
    pub fn turns(&self) -> usize {
        self.turns
    }

    /// Whether the pivots are read off the child's cross-section ([`MpnnConfig::pivot_snap`]); never without
    /// the head.
    pub fn snaps_pivots(&self) -> bool {
        self.snap_pivots && self.axis_head.is_some()
    }

    /// Edge features start as zeros: connectivity is unknown at inference.
    ///
    /// # Shapes
    /// `psi`: [num_nodes, input_dim + geometry_dim], ψ then the part geometry; `edge_index`: [2, num_edges] of (candidate parent, candidate child).
    pub fn forward(&self, psi: Tensor<2>, edge_index: Tensor<2, Int>) -> MpnnOutput {
        self.forward_with_pairs(psi, edge_index, None)
    }

    /// [`forward`](Self::forward) with the pair geometry g_ij ([num_edges, pair_geometry_dim]) that a model
    /// configured with `pair_geometry_dim` > 0 takes.
    pub fn forward_with_pairs(
        &self,
        psi: Tensor<2>,
        edge_index: Tensor<2, Int>,
        pairs: Option<Tensor<2>>,
    ) -> MpnnOutput {
        let [_, num_edges] = edge_index.dims();
        // Read to the host once; every round's layers gather and scatter over it.
        let edges = Arc::new(EdgeList::new(&edge_index, psi.dims()[0]));
        let geometry = self.axis_head.as_ref().and_then(|_| {
            let width = psi.dims()[1];
            (width > self.input_dim).then(|| {
                psi.clone()
                    .narrow(1, self.input_dim, width - self.input_dim)
            })
        });
        let mut x = psi;
        let mut e = Tensor::<2>::zeros([num_edges, JOINT_VECTOR_DIM], &x.device());
        for (t, round) in self.rounds.iter().enumerate() {
            let x_next = if t == 0 {
                round.conv.forward_from_zero_edges(x, &edges)
            } else {
                round.conv.forward_on_edges(x, &edges, e.clone())
            };
            x = relu(x_next); // [num_nodes, hidden]
            e = round
                .edge
                .forward_on_edges(x.clone(), &edges, e, pairs.clone()); // [num_edges, 5]
        }
        let joint_axis = self
            .axis_head
            .as_ref()
            .map(|head| head.forward(x.clone(), &edges, e.clone(), pairs, geometry));
        MpnnOutput {
            lang: linear_rows(&self.lang_head, x),
            chi: e,
            joint_axis,
        }
    }
}
