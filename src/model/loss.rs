//! The paper's loss, L = L_lang + L_conf + L_type + L_state, each term with a weight (default 1).
//!
//! A masked-out pair contributes exactly nothing, and a batch with no pair under a mask gives that term zero,
//! not NaN: masked sums are divided by max(count, 1).

use burn::prelude::*;
use burn::tensor::activation::{log_sigmoid, log_softmax};

use super::edge_update::{CONF, STATE, TYPE};
use super::joint_axis::{AXIS, PIVOT, SPAN};

#[derive(Config, Debug)]
pub struct LossWeights {
    #[config(default = 1.0)]
    pub lang: f64,
    #[config(default = 1.0)]
    pub conf: f64,
    #[config(default = 1.0)]
    pub joint_type: f64,
    #[config(default = 1.0)]
    pub state: f64,
    /// The joint axis head's terms, beyond the paper: 1 − |cos| of the axis, the pivot's distance to the true
    /// axis line, and the squared error of the range's span. `null` or 0 leaves a term out; all three out is the
    /// paper's loss. Configs written before the head read as `null`.
    #[config(default = "Some(1.0)")]
    pub axis: Option<f64>,
    #[config(default = "Some(1.0)")]
    pub pivot: Option<f64>,
    #[config(default = "Some(1.0)")]
    pub span: Option<f64>,
    /// Beyond the paper: the cross-entropy of each part's own name among its object's names, over cosines
    /// divided by `name_temperature`. L_lang pulls the embedding towards its name; this term pushes it away from
    /// the object's other names, which is what lang acc asks. `null` or 0 leaves it out (the paper's loss).
    #[config(default = "None")]
    pub names: Option<f64>,
    /// `null` reads as [`NAME_TEMPERATURE`].
    #[config(default = "None")]
    pub name_temperature: Option<f64>,
}

/// The name term's temperature when a config gives none: cosines of ±1 become logits of ±10.
pub const NAME_TEMPERATURE: f64 = 0.1;

impl LossWeights {
    /// The axis, pivot and span weights, 0 where left out.
    pub fn axis_terms(&self) -> [f64; 3] {
        [self.axis, self.pivot, self.span].map(|w| w.unwrap_or(0.0))
    }
}

/// The targets the loss reads, as a [`crate::graph::GraphBatch`] holds them.
#[derive(Debug, Clone)]
pub struct LossTargets {
    /// [num_nodes, name_dim].
    pub lang: Tensor<2>,
    /// [num_edges]: c' in {0, 1}.
    pub conf: Tensor<1>,
    /// [num_edges]: 0 prismatic, 1 revolute.
    pub joint_type: Tensor<1, Int>,
    /// [num_edges]: 1 where the pair has a type.
    pub type_mask: Tensor<1>,
    /// [num_edges]: θ' of the true type.
    pub state: Tensor<1>,
    /// [num_edges]: 1 where the pair has a type and a finite range.
    pub state_mask: Tensor<1>,
    /// The joint axis head's targets, when the model has the head.
    pub joint_axis: Option<AxisTargets>,
    /// Each node's graph and name row, which the name term reads; `None` leaves that term out.
    pub names: Option<NameTargets>,
}

/// What the name term reads: which nodes share an object, and which share a name.
#[derive(Debug, Clone)]
pub struct NameTargets {
    /// [num_nodes]: the graph of each node.
    pub graph: Tensor<1, Int>,
    /// [num_nodes]: each node's row in the name table.
    pub name: Tensor<1, Int>,
}

/// What the joint axis head is trained on; the axis is masked by `type_mask` and the span by `state_mask`.
#[derive(Debug, Clone)]
pub struct AxisTargets {
    /// [num_edges, 3]: unit axes.
    pub axis: Tensor<2>,
    /// [num_edges, 3]: a point on each revolute joint's axis.
    pub pivot: Tensor<2>,
    /// [num_edges]: 1 on revolute joints.
    pub pivot_mask: Tensor<1>,
    /// [num_edges]: the range's span.
    pub span: Tensor<1>,
}

/// Every term, each [1], and their weighted sum.
#[derive(Debug, Clone)]
pub struct DecompositionLoss {
    pub total: Tensor<1>,
    pub lang: Tensor<1>,
    pub conf: Tensor<1>,
    pub joint_type: Tensor<1>,
    pub state: Tensor<1>,
    /// The joint axis head's terms; zeros when it is left out.
    pub axis: Tensor<1>,
    pub pivot: Tensor<1>,
    pub span: Tensor<1>,
    /// The name term; zero when it is left out.
    pub names: Tensor<1>,
}

impl DecompositionLoss {
    /// Each term's mean over the members of an ensemble ([`crate::model::mpnn::MpnnConfig::members`]), each
    /// trained on its own answer.
    ///
    /// # Panics
    /// When `losses` is empty.
    pub fn mean(mut losses: Vec<DecompositionLoss>) -> DecompositionLoss {
        if losses.len() == 1 {
            return losses.remove(0);
        }
        let n = losses.len() as f64;
        let term = |get: fn(&DecompositionLoss) -> &Tensor<1>| {
            let first = get(&losses[0]).clone();
            losses[1..]
                .iter()
                .fold(first, |sum, l| sum + get(l).clone())
                / n
        };
        DecompositionLoss {
            total: term(|l| &l.total),
            lang: term(|l| &l.lang),
            conf: term(|l| &l.conf),
            joint_type: term(|l| &l.joint_type),
            state: term(|l| &l.state),
            axis: term(|l| &l.axis),
            pivot: term(|l| &l.pivot),
            span: term(|l| &l.span),
            names: term(|l| &l.names),
        }
    }
}

/// Σ mask · values / max(Σ mask, 1).
fn masked_mean(values: Tensor<1>, mask: Tensor<1>) -> Tensor<1> {
    let count = mask.clone().sum().clamp_min(1.0);
    (values * mask).sum() / count
}

/// # Shapes
/// `lang`: [num_nodes, name_dim]; `chi`: [num_edges, 5] laid out as [`CONF`], [`TYPE`], [`STATE`];
/// `joint_axis`: [num_edges, 7], the axis head's output when the model has one.
pub fn decomposition_loss(
    lang: Tensor<2>,
    chi: Tensor<2>,
    joint_axis: Option<Tensor<2>>,
    targets: &LossTargets,
    weights: &LossWeights,
) -> DecompositionLoss {
    let [num_edges, _] = chi.dims();
    let name_weight = weights.names.unwrap_or(0.0);
    let l_names = match &targets.names {
        Some(names) if name_weight != 0.0 => Some(name_term(
            lang.clone(),
            targets.lang.clone(),
            names,
            weights.name_temperature.unwrap_or(NAME_TEMPERATURE),
        )),
        _ => None,
    };
    // L_lang: the mean over parts of the Euclidean distance to the name embedding.
    let l_lang = (lang - targets.lang.clone())
        .powi_scalar(2)
        .sum_dim(1)
        .add_scalar(1e-12)
        .sqrt()
        .mean();
    // L_conf: binary cross-entropy on the confidence logit, over every candidate pair.
    let z = chi.clone().narrow(1, CONF, 1).reshape([num_edges]);
    let y = targets.conf.clone();
    let bce =
        (y.clone() * log_sigmoid(z.clone()) + (y.ones_like() - y) * log_sigmoid(z.neg())).neg();
    let l_conf = bce.mean();
    // L_type: cross-entropy over pairs with a type.
    let type_target = targets.joint_type.clone().reshape([num_edges, 1]);
    let log_p = log_softmax(chi.clone().narrow(1, TYPE.start, TYPE.len()), 1);
    let ce = log_p
        .gather(1, type_target.clone())
        .reshape([num_edges])
        .neg();
    let l_type = masked_mean(ce, targets.type_mask.clone());
    // L_state: squared error of the true type's state, over pairs with a type and a finite range.
    let predicted = chi
        .narrow(1, STATE.start, STATE.len())
        .gather(1, type_target)
        .reshape([num_edges]);
    let se = (predicted - targets.state.clone()).powi_scalar(2);
    let l_state = masked_mean(se, targets.state_mask.clone());
    let mut total = l_lang.clone() * weights.lang
        + l_conf.clone() * weights.conf
        + l_type.clone() * weights.joint_type
        + l_state.clone() * weights.state;
    let zero = l_state.zeros_like();
    let mut terms = [zero.clone(), zero.clone(), zero];
    if let (Some(output), Some(truth)) = (joint_axis, &targets.joint_axis) {
        let computed = axis_terms(output, truth, targets);
        // A term weighted 0 is left out of the graph, so the paper's loss is computed exactly.
        for ((slot, term), weight) in terms.iter_mut().zip(computed).zip(weights.axis_terms()) {
            if weight != 0.0 {
                total = total + term.clone() * weight;
            }
            *slot = term;
        }
    }
    let [axis, pivot, span] = terms;
    let names = match l_names {
        Some(term) => {
            total = total + term.clone() * name_weight;
            term
        }
        None => l_state.zeros_like(),
    };
    DecompositionLoss {
        total,
        lang: l_lang,
        conf: l_conf,
        joint_type: l_type,
        state: l_state,
        axis,
        pivot,
        span,
        names,
    }
}

/// Each row scaled to unit length (a zero row stays zero).
pub fn unit_rows(x: Tensor<2>) -> Tensor<2> {
    let norm = x.clone().powi_scalar(2).sum_dim(1).sqrt().clamp_min(1e-12);
    x / norm
}

/// [n, n]: whether entries i and j of `v` ([n]) are equal; with the batch's node-to-graph map, which nodes share
/// an object.
pub fn equal_pairs(v: &Tensor<1, Int>) -> Tensor<2, Bool> {
    let [n] = v.dims();
    let rows = v.clone().unsqueeze_dim::<2>(1).expand([n, n]);
    let cols = v.clone().unsqueeze_dim::<2>(0).expand([n, n]);
    rows.equal(cols)
}

/// −log p(own name) with p a softmax over the cosines of a part's embedding to its object's distinct names,
/// each divided by `temperature`. A name that `k` parts share is one candidate: its column carries −log k, so
/// that the k copies sum to one.
///
/// # Shapes
/// `lang`, `target`: [num_nodes, name_dim].
fn name_term(
    lang: Tensor<2>,
    target: Tensor<2>,
    names: &NameTargets,
    temperature: f64,
) -> Tensor<1> {
    let [n, _] = lang.dims();
    let cosine = unit_rows(lang).matmul(unit_rows(target).transpose()); // [n, n]
    let same_graph = equal_pairs(&names.graph);
    let same_name = same_graph.clone().bool_and(equal_pairs(&names.name));
    // Copies of each column's name in its object: at least 1 (the node itself).
    let copies = same_name.float().sum_dim(0); // [1, n]
    let log_copies = copies.log();
    let logits = (cosine / temperature - log_copies.clone()).mask_fill(same_graph.bool_not(), -1e9);
    // A node's own column is one copy of its name; the k copies together weigh k times that column.
    let diagonal = Tensor::<1, Int>::arange(0..n as i64, &logits.device()).reshape([n, 1]);
    let own = log_softmax(logits, 1).gather(1, diagonal) + log_copies.reshape([n, 1]);
    own.neg().mean()
}

/// The axis head's three terms: 1 − |cos| over typed joints, the pivot's distance to the true axis line over
/// revolute joints, and the span's squared error over joints with a range.
///
/// # Shapes
/// `output`: [num_edges, 7] laid out as [`AXIS`], [`PIVOT`], [`SPAN`].
fn axis_terms(output: Tensor<2>, truth: &AxisTargets, targets: &LossTargets) -> [Tensor<1>; 3] {
    let [num_edges, _] = output.dims();
    let axis = output.clone().narrow(1, AXIS.start, AXIS.len());
    let norm = axis
        .clone()
        .powi_scalar(2)
        .sum_dim(1)
        .add_scalar(1e-12)
        .sqrt();
    let cos = (axis * truth.axis.clone()).sum_dim(1) / norm;
    let l_axis = masked_mean(
        cos.abs().neg().add_scalar(1.0).reshape([num_edges]),
        targets.type_mask.clone(),
    );
    let offset = output.clone().narrow(1, PIVOT.start, PIVOT.len()) - truth.pivot.clone();
    let along = (offset.clone() * truth.axis.clone()).sum_dim(1);
    let across = offset - truth.axis.clone() * along;
    let distance = across.powi_scalar(2).sum_dim(1).add_scalar(1e-12).sqrt();
    let l_pivot = masked_mean(distance.reshape([num_edges]), truth.pivot_mask.clone());
    let span = output.narrow(1, SPAN, 1).reshape([num_edges]);
    let l_span = masked_mean(
        (span - truth.span.clone()).powi_scalar(2),
        targets.state_mask.clone(),
    );
    [l_axis, l_pivot, l_span]
}
