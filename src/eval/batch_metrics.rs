//! The paper's per-part and per-pair figures of one batch as tensors, for the Learner to show while training:
//! the same definitions as [`super::metrics`], without the tree decoding (which needs the host).

use burn::prelude::*;

use crate::graph::GraphBatch;
use crate::model::edge_update::{CONF, STATE, TYPE};
use crate::model::loss::{equal_pairs, unit_rows};

/// Each figure of a batch ([1]) and how many items it averages over.
#[derive(Debug, Clone)]
pub struct BatchFigures {
    pub lang_acc: (Tensor<1>, usize),
    pub conf_acc: (Tensor<1>, usize),
    pub type_acc: (Tensor<1>, usize),
    pub rev_err_deg: (Tensor<1>, usize),
    pub pris_err_cm: (Tensor<1>, usize),
}

/// `lang`: [num_nodes, name_dim] predicted embeddings; `chi`: [num_edges, 5]. Figures with nothing to count are
/// 0 with a count of 0, so that they weigh nothing in an epoch's mean.
pub fn batch_figures(lang: Tensor<2>, chi: Tensor<2>, graph: &GraphBatch) -> BatchFigures {
    let lang = lang.detach();
    let chi = chi.detach();
    let c = graph.counts;
    let per = |sum: Tensor<1>, n: usize| (sum / n.max(1) as f64, n);

    // lang acc: the nearest (cosine) of the graph's own names.
    let n = c.nodes;
    let sim = unit_rows(lang).matmul(unit_rows(graph.lang_target.clone()).transpose()); // [n, n]
    let nearest = sim
        .mask_fill(equal_pairs(&graph.batch).bool_not(), -2.0)
        .argmax(1)
        .reshape([n]);
    let named = graph.name_index.clone().select(0, nearest);
    let lang_hits = named.equal(graph.name_index.clone()).float().sum();

    // conf acc over every pair, at 0.5.
    let e = c.edges;
    let predicted = chi
        .clone()
        .narrow(1, CONF, 1)
        .reshape([e])
        .greater_elem(0.0)
        .float();
    let conf_hits = (predicted - graph.conf_target.clone())
        .abs()
        .neg()
        .add_scalar(1.0)
        .sum();

    // type acc over typed pairs.
    let predicted_type = chi
        .clone()
        .narrow(1, TYPE.start, TYPE.len())
        .argmax(1)
        .reshape([e]);
    let type_hits =
        (predicted_type.equal(graph.type_target.clone()).float() * graph.type_mask.clone()).sum();

    // State errors × range, on the true type's component.
    let span = graph.range.clone().narrow(1, 1, 1) - graph.range.clone().narrow(1, 0, 1); // [e, 1]
    let span = span.reshape([e]);
    let revolute = graph.type_target.clone().equal_elem(1).float() * graph.state_mask.clone();
    let prismatic = graph.type_target.clone().equal_elem(0).float() * graph.state_mask.clone();
    let error = |column: usize| {
        (chi.clone().narrow(1, STATE.start + column, 1).reshape([e]) - graph.state_target.clone())
            .abs()
            * span.clone()
    };
    let rev = (error(1) * revolute).sum() * 180.0 / std::f64::consts::PI;
    let pris = (error(0) * prismatic).sum() * 100.0;

    BatchFigures {
        lang_acc: per(lang_hits, n),
        conf_acc: per(conf_hits, e),
        type_acc: per(type_hits, c.typed),
        rev_err_deg: per(rev, c.revolute),
        pris_err_cm: per(pris, c.prismatic),
    }
}
