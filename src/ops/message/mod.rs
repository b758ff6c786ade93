//! GINE's message and aggregation, Σ_{j → i} ReLU(x_j + w_ji) per target i, as one backend op with its own
//! backward.
//!
//! Composed from tensor ops it is a gather of x over the edges, an add, a ReLU and a scatter-add, each an
//! [edges, d] tensor written and read again, and backward is as many more. Here forward reads each edge's two
//! rows once and adds into its target's; backward writes each edge's gradient once and adds it into its
//! source's.

// Burn 0.22 marks ndarray deprecated in favour of flex; the user asked for ndarray, so both get the op.
#![allow(deprecated)]

use burn::backend::tensor::FloatTensor;
use burn::backend::{Backend, Dispatch, backend_extension};
use burn::prelude::*;
use std::sync::Arc;

mod backward;
mod forward;

/// The graph's edges on the host: each edge's source and target node, and one over each node's in-degree (for
/// a mean). Read once per forward pass and shared by its layers.
#[derive(Debug, Clone)]
pub struct EdgeList {
    pub(crate) sources: Vec<usize>,
    pub(crate) targets: Vec<usize>,
    inverse_degree: Vec<f32>,
}

impl EdgeList {
    /// From a [2, num_edges] edge index of (source, target) over `num_nodes` nodes.
    ///
    /// # Panics
    /// When an edge names a node outside `0..num_nodes`, as Burn's `select` does: the graph batcher builds edge
    /// indices from part counts, so this is a bug, not bad input.
    pub fn new(edge_index: &Tensor<2, Int>, num_nodes: usize) -> Self {
        let [_, num_edges] = edge_index.dims();
        let flat: Vec<usize> = edge_index
            .to_data()
            .iter::<i64>()
            .map(|v| usize::try_from(v).unwrap_or(usize::MAX))
            .collect();
        let (sources, targets) = flat.split_at(num_edges);
        assert!(
            flat.iter().all(|&v| v < num_nodes),
            "edge index names a node outside 0..{num_nodes}"
        );
        let mut degree = vec![0usize; num_nodes];
        targets.iter().for_each(|&t| degree[t] += 1);
        Self {
            sources: sources.to_vec(),
            targets: targets.to_vec(),
            inverse_degree: degree.into_iter().map(|d| 1.0 / d.max(1) as f32).collect(),
        }
    }

    pub(crate) fn num_nodes(&self) -> usize {
        self.inverse_degree.len()
    }

    /// Target `t`'s weight in the aggregation: 1 for a sum, one over its in-degree for a mean.
    pub(crate) fn weight(&self, t: usize, mean: bool) -> f32 {
        if mean { self.inverse_degree[t] } else { 1.0 }
    }
}

#[backend_extension(NdArray, Flex, Autodiff)]
pub trait FusedMessageBackend: Backend {
    /// Per node i, the sum (or, with `mean`, the mean) over its edges (j → i) of ReLU(`x`_j + `w`_ji): `x`
    /// [num_nodes, d], `w` [num_edges, d], or [1, d] for one row that every edge shares; returns [num_nodes, d].
    fn relu_message_sum(
        x: FloatTensor<Self>,
        w: FloatTensor<Self>,
        edges: Arc<EdgeList>,
        mean: bool,
    ) -> FloatTensor<Self>;
}

/// [`FusedMessageBackend::relu_message_sum`] on tensors: `x` [num_nodes, d] and `w` [num_edges, d] (or [1, d],
/// shared by every edge) to [num_nodes, d], the sum over each node's edges or, with `mean`, their mean.
pub fn relu_message_sum(
    x: Tensor<2>,
    w: Tensor<2>,
    edges: &Arc<EdgeList>,
    mean: bool,
) -> Tensor<2> {
    if !super::host_ops(&x.device()) {
        return super::composed::relu_message_sum(x, w, edges, mean);
    }
    Tensor::from_dispatch(<Dispatch as FusedMessageBackend>::relu_message_sum(
        x.into_dispatch(),
        w.into_dispatch(),
        edges.clone(),
        mean,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::device::DeviceChoice;
    use burn::tensor::activation::relu;
    use burn::tensor::{Distribution, IndexingUpdateOp};

    /// Values and the gradients of x and w equal the gather, add, ReLU and scatter-add they replace, for the sum
    /// and the mean, on both backends; node 3 receives no edge.
    #[test]
    fn values_and_gradients_are_the_composed_ops() {
        for choice in [DeviceChoice::Ndarray, DeviceChoice::Flex] {
            for mean in [false, true] {
                let device = choice.device().autodiff();
                let index = Tensor::<2, Int>::from_ints(
                    [[0, 1, 2, 0, 4, 4, 2], [1, 0, 0, 2, 1, 0, 4]],
                    &device,
                );
                let edges = Arc::new(EdgeList::new(&index, 5));
                let random = |shape: [usize; 2]| {
                    Tensor::<2>::random(shape, Distribution::Normal(0.0, 1.0), &device)
                        .require_grad()
                };
                let (x, w) = (random([5, 6]), random([7, 6]));
                let ours = relu_message_sum(x.clone(), w.clone(), &edges, mean);
                let (sources, targets) = crate::model::gine::split_edge_index(index.clone());
                let messages = relu(x.clone().select(0, sources.clone()) + w.clone());
                let zeros = Tensor::<2>::zeros([5, 6], &device);
                let mut composed =
                    zeros.select_assign(0, targets.clone(), messages, IndexingUpdateOp::Add);
                if mean {
                    let degree = Tensor::<2>::zeros([5, 1], &device).select_assign(
                        0,
                        targets,
                        Tensor::ones([7, 1], &device),
                        IndexingUpdateOp::Add,
                    );
                    composed = composed / degree.clamp_min(1.0);
                }
                crate::ops::assert_close(ours.clone(), composed.clone(), 1e-5);
                let weights = Tensor::<2>::random([5, 6], Distribution::Normal(0.0, 1.0), &device);
                let g_ours = (ours * weights.clone()).sum().backward();
                let g_composed = (composed * weights).sum().backward();
                for t in [&x, &w] {
                    crate::ops::assert_close(
                        t.grad(&g_ours).unwrap(),
                        t.grad(&g_composed).unwrap(),
                        1e-5,
                    );
                }
            }
        }
    }

    /// One row of w shared by every edge is the same as that row repeated, and its gradient the repeated rows'
    /// sum: the first round's messages, whose edge features are all zero.
    #[test]
    fn a_shared_row_is_the_row_repeated_for_every_edge() {
        let device = DeviceChoice::Flex.device().autodiff();
        let index = Tensor::<2, Int>::from_ints([[0, 1, 2, 0], [1, 0, 0, 2]], &device);
        let edges = Arc::new(EdgeList::new(&index, 3));
        let x = Tensor::<2>::random([3, 4], Distribution::Normal(0.0, 1.0), &device).require_grad();
        let w = Tensor::<2>::random([1, 4], Distribution::Normal(0.0, 1.0), &device).require_grad();
        let shared = relu_message_sum(x.clone(), w.clone(), &edges, true);
        let repeated = relu_message_sum(x.clone(), w.clone().expand([4, 4]), &edges, true);
        crate::ops::assert_close(shared.clone(), repeated.clone(), 1e-6);
        let weights = Tensor::<2>::random([3, 4], Distribution::Normal(0.0, 1.0), &device);
        let g_shared = (shared * weights.clone()).sum().backward();
        let g_repeated = (repeated * weights).sum().backward();
        for t in [&x, &w] {
            crate::ops::assert_close(
                t.grad(&g_shared).unwrap(),
                t.grad(&g_repeated).unwrap(),
                1e-5,
            );
        }
    }

    #[test]
    #[should_panic(expected = "outside 0..3")]
    fn an_edge_to_a_missing_node_is_refused() {
        let device = DeviceChoice::Flex.device();
        let index = Tensor::<2, Int>::from_ints([[0, 1], [1, 3]], &device);
        EdgeList::new(&index, 3);
    }
}
