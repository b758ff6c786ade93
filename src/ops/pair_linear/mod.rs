//! The edge update network's first layer, W·[x_i, x_j, f_ij] + b over every candidate pair (i, j), as one backend
//! op with its own backward.
//!
//! It is computed as W₁x_i + W₂x_j + W₃f_ij + b: the node products W₁x and W₂x once per node, then gathered per
//! edge. Composed from tensor ops that is three slices of W, three products, two gathers and three adds, each a
//! graph node with an [edges, hidden] output; backward slices W's gradient back together from zeros. Here the two
//! node products and the gathers write one output, and backward writes W's gradient in place, block by block.

// Burn 0.22 marks ndarray deprecated in favour of flex; the user asked for ndarray, so both get the op.
#![allow(deprecated)]

use crate::ops::message::EdgeList;
use burn::backend::tensor::FloatTensor;
use burn::backend::{Backend, Dispatch, backend_extension};
use burn::prelude::*;
use std::sync::Arc;

mod backward;
mod forward;

#[backend_extension(NdArray, Flex, Autodiff)]
pub trait FusedPairLinearBackend: Backend {
    /// W·[x_i, x_j, f_e] + b for every edge e = (i, j) of `edges`: `x` [num_nodes, d], `f` [num_edges, d_f],
    /// `weight` [2d + d_f, h], `bias` [h]; returns [num_edges, h].
    fn pair_linear(
        x: FloatTensor<Self>,
        f: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        bias: FloatTensor<Self>,
        edges: Arc<EdgeList>,
    ) -> FloatTensor<Self>;
}

/// [`FusedPairLinearBackend::pair_linear`] on tensors: `weight` [2d + d_f, h] and `bias` [h] over
/// [x_i, x_j, f_e] for every edge e = (i, j), `x` [num_nodes, d] and `f` [num_edges, d_f]; returns
/// [num_edges, h].
pub fn pair_linear(
    x: Tensor<2>,
    f: Tensor<2>,
    weight: Tensor<2>,
    bias: Tensor<1>,
    edges: &Arc<EdgeList>,
) -> Tensor<2> {
    if !super::host_ops(&x.device()) {
        return super::composed::pair_linear(x, f, weight, bias, edges);
    }
    Tensor::from_dispatch(<Dispatch as FusedPairLinearBackend>::pair_linear(
        x.into_dispatch(),
        f.into_dispatch(),
        weight.into_dispatch(),
        bias.into_dispatch(),
        edges.clone(),
    ))
}
