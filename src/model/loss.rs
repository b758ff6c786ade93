//! The paper's loss, L = L_lang + L_conf + L_type + L_state, each term with a weight (default 1).
//!
//! A masked-out pair contributes exactly nothing, and a batch with no pair under a mask gives that term zero,
//! not NaN: masked sums are divided by max(count, 1).

use burn::prelude::*;
use burn::tensor::activation::{log_sigmoid, log_softmax};

use super::edge_update::{CONF, STATE, TYPE};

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
}

/// Every term, each [1], and their weighted sum.
#[derive(Debug, Clone)]
pub struct DecompositionLoss {
    pub total: Tensor<1>,
    pub lang: Tensor<1>,
    pub conf: Tensor<1>,
    pub joint_type: Tensor<1>,
    pub state: Tensor<1>,
}

/// Σ mask · values / max(Σ mask, 1).
fn masked_mean(values: Tensor<1>, mask: Tensor<1>) -> Tensor<1> {
    let count = mask.clone().sum().clamp_min(1.0);
    (values * mask).sum() / count
}

/// # Shapes
/// `lang`: [num_nodes, name_dim]; `chi`: [num_edges, 5] laid out as [`CONF`], [`TYPE`], [`STATE`].
pub fn decomposition_loss(
    lang: Tensor<2>,
    chi: Tensor<2>,
    targets: &LossTargets,
    weights: &LossWeights,
) -> DecompositionLoss {
    let [num_edges, _] = chi.dims();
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
    DecompositionLoss {
        total: l_lang.clone() * weights.lang
            + l_conf.clone() * weights.conf
            + l_type.clone() * weights.joint_type
            + l_state.clone() * weights.state,
        lang: l_lang,
        conf: l_conf,
        joint_type: l_type,
        state: l_state,
    }
}
