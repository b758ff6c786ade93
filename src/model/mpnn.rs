//! The message-passing network over the part graph: T rounds, each with weights of its own, of GINEConv on the
//! nodes then the edge update network on every candidate pair; a language head on the final nodes.

use std::sync::Arc;

use burn::nn::{Linear, LinearConfig};
use burn::prelude::*;
use burn::tensor::activation::relu;

use super::edge_update::{EdgeUpdate, EdgeUpdateConfig, JOINT_VECTOR_DIM};
use super::gine::{Aggregation, GineConv, GineConvConfig};
use super::joint_axis::{AXIS, JOINT_AXIS_DIM, JointAxisConfig, JointAxisHead, PIVOT};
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
    /// Networks trained side by side, each from its own initial weights on the same batches and on its own
    /// loss, their answers averaged (a deep ensemble, [`Mpnn::forward_members`]): with some 120 real training
    /// objects, much of one network's error on an unseen object is its own draw. Each costs one more network
    /// pass in training and reading; `null` is one.
    pub members: Option<usize>,
}

impl MpnnConfig {
    pub fn init(&self, device: &Device) -> Mpnn {
        let (rounds, lang_head, axis_head) = self.init_network(device);
        // The further members after the first, so that its weights are the single network's of the same seed.
        let members = (1..self.members())
            .map(|_| {
                let (rounds, lang_head, axis_head) = self.init_network(device);
                MpnnMember {
                    rounds,
                    lang_head,
                    axis_head,
                }
            })
            .collect();
        Mpnn {
            rounds,
            lang_head,
            axis_head,
            members,
            input_dim: self.input_dim,
            snap_axes: self.axis_snap == Some(true),
            snap_pivots: self.pivot_snap == Some(true),
            turns: self.turns.unwrap_or(1).max(1),
        }
    }

    /// Networks in the ensemble ([`MpnnConfig::members`]), at least one.
    pub fn members(&self) -> usize {
        self.members.unwrap_or(1).max(1)
    }

    fn init_network(&self, device: &Device) -> (Vec<MpnnRound>, Linear, Option<JointAxisHead>) {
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
        (rounds, lang_head, axis_head)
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
    /// The ensemble's networks after the first, which is the fields above ([`MpnnConfig::members`]): empty for
    /// one network, so that its checkpoints are those written before ensembles.
    members: Vec<MpnnMember>,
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

/// One more network of an ensemble: the first's layers, with weights of its own.
#[derive(Module, Debug)]
pub struct MpnnMember {
    rounds: Vec<MpnnRound>,
    lang_head: Linear,
    axis_head: Option<JointAxisHead>,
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
    /// configured with `pair_geometry_dim` > 0 takes: the ensemble's answers averaged ([`mean_output`]).
    pub fn forward_with_pairs(
        &self,
        psi: Tensor<2>,
        edge_index: Tensor<2, Int>,
        pairs: Option<Tensor<2>>,
    ) -> MpnnOutput {
        mean_output(self.forward_members(psi, edge_index, pairs))
    }

    /// Each network's own answer, the first first: what each is trained on.
    pub fn forward_members(
        &self,
        psi: Tensor<2>,
        edge_index: Tensor<2, Int>,
        pairs: Option<Tensor<2>>,
    ) -> Vec<MpnnOutput> {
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
        let first = (&self.rounds[..], &self.lang_head, self.axis_head.as_ref());
        let others = self
            .members
            .iter()
            .map(|m| (&m.rounds[..], &m.lang_head, m.axis_head.as_ref()));
        std::iter::once(first)
            .chain(others)
            .map(|(rounds, lang_head, axis_head)| {
                let mut x = psi.clone();
                let mut e = Tensor::<2>::zeros([num_edges, JOINT_VECTOR_DIM], &x.device());
                for (t, round) in rounds.iter().enumerate() {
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
                let joint_axis = axis_head.map(|head| {
                    head.forward(
                        x.clone(),
                        &edges,
                        e.clone(),
                        pairs.clone(),
                        geometry.clone(),
                    )
                });
                MpnnOutput {
                    lang: linear_rows(lang_head, x),
                    chi: e,
                    joint_axis,
                }
            })
            .collect()
    }
}

/// The ensemble's answer: names, logits, states, pivots and spans averaged as they stand. An axis and its
/// negative are the same joint, so each member's axis is made unit and turned to the first member's side
/// before the mean.
///
/// # Panics
/// When `outputs` is empty; [`Mpnn::forward_members`] gives at least one.
pub fn mean_output(mut outputs: Vec<MpnnOutput>) -> MpnnOutput {
    if outputs.len() == 1 {
        return outputs.remove(0);
    }
    let n = outputs.len() as f32;
    let mean = |mut ts: Vec<Tensor<2>>| {
        let first = ts.remove(0);
        ts.into_iter().fold(first, |sum, t| sum + t) / n
    };
    let lang = mean(outputs.iter().map(|o| o.lang.clone()).collect());
    let chi = mean(outputs.iter().map(|o| o.chi.clone()).collect());
    let heads: Option<Vec<Tensor<2>>> = outputs.iter().map(|o| o.joint_axis.clone()).collect();
    let joint_axis = heads.map(|heads| {
        let unit = |h: &Tensor<2>| {
            let axis = h.clone().narrow(1, AXIS.start, AXIS.len());
            let norm = axis
                .clone()
                .powi_scalar(2)
                .sum_dim(1)
                .sqrt()
                .clamp_min(1e-12);
            axis / norm
        };
        // The first member is on its own side.
        let reference = unit(&heads[0]);
        let mut axis = reference.clone();
        for h in &heads[1..] {
            let a = unit(h);
            let side = (a.clone() * reference.clone())
                .sum_dim(1)
                .greater_equal_elem(0.0)
                .float()
                .mul_scalar(2.0)
                .sub_scalar(1.0); // [num_edges, 1]: ±1
            axis = axis + a * side;
        }
        let rest = mean(
            heads
                .iter()
                .map(|h| {
                    h.clone()
                        .narrow(1, PIVOT.start, JOINT_AXIS_DIM - PIVOT.start)
                })
                .collect(),
        );
        Tensor::cat(vec![axis / n, rest], 1)
    });
    MpnnOutput {
        lang,
        chi,
        joint_axis,
    }
}
