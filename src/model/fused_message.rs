//! GINE's message and aggregation, Σ_{j → i} ReLU(x_j + w_ji) per target i, as one backend op with its own
//! backward.
//!
//! Composed from tensor ops it is a gather of x over the edges, an add, a ReLU and a scatter-add, each an
//! [edges, d] tensor written and read again, and backward is as many more. Here forward reads each edge's two
//! rows once and adds into its target's; backward writes each edge's gradient once and adds it into its
//! source's.

// Burn 0.22 marks ndarray deprecated in favour of flex; the user asked for ndarray, so both get the op.
#![allow(deprecated)]

use std::sync::Arc;

use burn::backend::autodiff::checkpoint::{base::Checkpointer, strategy::CheckpointStrategy};
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::tensor::FloatTensor;
use burn::backend::{Autodiff, Backend, Dispatch, Flex, NdArray, backend_extension};
use burn::prelude::*;

use super::host::HostBuffers;
use crate::parallel::wide;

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
    fn weight(&self, t: usize, mean: bool) -> f32 {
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

/// Row `r` of a row-major buffer of width `d`.
fn row(values: &[f32], d: usize, r: usize) -> &[f32] {
    &values[r * d..(r + 1) * d]
}

fn row_mut(values: &mut [f32], d: usize, r: usize) -> &mut [f32] {
    &mut values[r * d..(r + 1) * d]
}

/// The width of x [num_nodes, d] and w [num_edges or 1, d], and whether w is one shared row.
///
/// # Panics
/// When they do not match the edge list: layer widths and edge lists are the model's, not user data.
fn width(x: &[usize], w: &[usize], edges: &EdgeList) -> (usize, bool) {
    assert!(
        x.len() == 2
            && w.len() == 2
            && x[0] == edges.num_nodes()
            && (w[0] == edges.sources.len() || w[0] == 1)
            && x[1] == w[1],
        "message sum: x {x:?} and w {w:?} do not fit {} nodes and {} edges",
        edges.num_nodes(),
        edges.sources.len()
    );
    (x[1], w[0] == 1 && edges.sources.len() != 1)
}

fn forward_host(
    x: &[f32],
    w: &[f32],
    (d, shared): (usize, bool),
    edges: &EdgeList,
    mean: bool,
) -> Vec<f32> {
    let mut out = vec![0.0f32; edges.num_nodes() * d];
    wide(
        #[inline(always)]
        || {
            for (e, (&s, &t)) in edges.sources.iter().zip(&edges.targets).enumerate() {
                let (x, w) = (row(x, d, s), row(w, d, if shared { 0 } else { e }));
                let scale = edges.weight(t, mean);
                for (o, (&x, &w)) in row_mut(&mut out, d, t).iter_mut().zip(x.iter().zip(w)) {
                    *o += (x + w).max(0.0) * scale;
                }
            }
        },
    );
    out
}

/// The gradients of x and w from the output's: each edge's is its target's, masked where the ReLU was off.
fn backward_host(
    grad: &[f32],
    x: &[f32],
    w: &[f32],
    (d, shared): (usize, bool),
    edges: &EdgeList,
    mean: bool,
) -> (Vec<f32>, Vec<f32>) {
    let mut d_x = vec![0.0f32; x.len()];
    let mut d_w = vec![0.0f32; w.len()];
    let mut d_message = vec![0.0f32; d];
    wide(
        #[inline(always)]
        || {
            for (e, (&s, &t)) in edges.sources.iter().zip(&edges.targets).enumerate() {
                let we = if shared { 0 } else { e };
                let (x, w, g) = (row(x, d, s), row(w, d, we), row(grad, d, t));
                let scale = edges.weight(t, mean);
                for ((o, &g), (&x, &w)) in d_message.iter_mut().zip(g).zip(x.iter().zip(w)) {
                    *o = if x + w > 0.0 { g * scale } else { 0.0 };
                }
                for (o, &g) in row_mut(&mut d_x, d, s).iter_mut().zip(&d_message) {
                    *o += g;
                }
                for (o, &g) in row_mut(&mut d_w, d, we).iter_mut().zip(&d_message) {
                    *o += g;
                }
            }
        },
    );
    (d_x, d_w)
}

fn forward_on<B: HostBuffers>(
    x: &FloatTensor<B>,
    w: &FloatTensor<B>,
    edges: &EdgeList,
    mean: bool,
) -> FloatTensor<B> {
    let (d, out) = B::with_values(x, |x_shape, x| {
        B::with_values(w, |w_shape, w| {
            let width = width(x_shape, w_shape, edges);
            (width.0, forward_host(x, w, width, edges, mean))
        })
    });
    B::from_values(out, vec![edges.num_nodes(), d])
}

macro_rules! host_impl {
    ($backend:ty) => {
        impl FusedMessageBackend for $backend {
            fn relu_message_sum(
                x: FloatTensor<Self>,
                w: FloatTensor<Self>,
                edges: Arc<EdgeList>,
                mean: bool,
            ) -> FloatTensor<Self> {
                forward_on::<Self>(&x, &w, &edges, mean)
            }
        }
    };
}

host_impl!(Flex);
host_impl!(NdArray);

/// The op's node: it keeps x, w, the edge list and whether the aggregation is the mean.
#[derive(Debug)]
struct MessageBackward;

impl<B: HostBuffers> Backward<B, 2> for MessageBackward {
    type State = (FloatTensor<B>, FloatTensor<B>, Arc<EdgeList>, bool);

    fn backward(self, ops: Ops<Self::State, 2>, grads: &mut Gradients, _: &mut Checkpointer) {
        let grad = grads.consume::<B>(&ops.node);
        let (x, w, edges, mean) = &ops.state;
        let (shapes, d_x, d_w) = B::with_values(&grad, |_, g| {
            B::with_values(x, |x_shape, x| {
                B::with_values(w, |w_shape, w| {
                    let width = width(x_shape, w_shape, edges);
                    let (d_x, d_w) = backward_host(g, x, w, width, edges, *mean);
                    ((x_shape.to_vec(), w_shape.to_vec()), d_x, d_w)
                })
            })
        });
        let [node_x, node_w] = ops.parents;
        if let Some(node) = node_x {
            grads.register::<B>(node.id, B::from_values(d_x, shapes.0));
        }
        if let Some(node) = node_w {
            grads.register::<B>(node.id, B::from_values(d_w, shapes.1));
        }
    }
}

impl<B: FusedMessageBackend + HostBuffers, C: CheckpointStrategy> FusedMessageBackend
    for Autodiff<B, C>
{
    fn relu_message_sum(
        x: FloatTensor<Self>,
        w: FloatTensor<Self>,
        edges: Arc<EdgeList>,
        mean: bool,
    ) -> FloatTensor<Self> {
        let output = forward_on::<B>(x.primitive(), w.primitive(), &edges, mean);
        match MessageBackward
            .prepare::<C>([x.node(), w.node()])
            .compute_bound()
            .stateful()
        {
            OpsKind::Tracked(prep) => prep.finish(
                (x.into_primitive(), w.into_primitive(), edges, mean),
                output,
            ),
            OpsKind::UnTracked(prep) => prep.finish(output),
        }
    }
}

/// [`FusedMessageBackend::relu_message_sum`] on tensors: `x` [num_nodes, d] and `w` [num_edges, d] (or [1, d],
/// shared by every edge) to [num_nodes, d], the sum over each node's edges or, with `mean`, their mean.
pub fn relu_message_sum(
    x: Tensor<2>,
    w: Tensor<2>,
    edges: &Arc<EdgeList>,
    mean: bool,
) -> Tensor<2> {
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
                crate::model::assert_close(ours.clone(), composed.clone(), 1e-5);
                let weights = Tensor::<2>::random([5, 6], Distribution::Normal(0.0, 1.0), &device);
                let g_ours = (ours * weights.clone()).sum().backward();
                let g_composed = (composed * weights).sum().backward();
                for t in [&x, &w] {
                    crate::model::assert_close(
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
        crate::model::assert_close(shared.clone(), repeated.clone(), 1e-6);
        let weights = Tensor::<2>::random([3, 4], Distribution::Normal(0.0, 1.0), &device);
        let g_shared = (shared * weights.clone()).sum().backward();
        let g_repeated = (repeated * weights).sum().backward();
        for t in [&x, &w] {
            crate::model::assert_close(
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
