//! The edge update network's first layer, W·[x_i, x_j, f_ij] + b over every candidate pair (i, j), as one backend
//! op with its own backward.
//!
//! It is computed as W₁x_i + W₂x_j + W₃f_ij + b: the node products W₁x and W₂x once per node, then gathered per
//! edge. Composed from tensor ops that is three slices of W, three products, two gathers and three adds, each a
//! graph node with an [edges, hidden] output; backward slices W's gradient back together from zeros. Here the two
//! node products and the gathers write one output, and backward writes W's gradient in place, block by block.

// Burn 0.22 marks ndarray deprecated in favour of flex; the user asked for ndarray, so both get the op.
#![allow(deprecated)]

use std::sync::Arc;

use burn::backend::autodiff::checkpoint::{base::Checkpointer, strategy::CheckpointStrategy};
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::tensor::FloatTensor;
use burn::backend::{Autodiff, Backend, Dispatch, Flex, NdArray, backend_extension};
use burn::prelude::*;

use super::fused_linear::{View, add_product, product, set_product};
use super::fused_message::EdgeList;
use super::host::{HostBuffers, value_sums};
use crate::parallel::wide;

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

/// The widths [d, d_f, h] of x, f and the weight.
///
/// # Panics
/// When the shapes do not fit together or the edge list: the model's widths and edges, not user data.
fn dims(x: &[usize], f: &[usize], weight: &[usize], edges: &EdgeList) -> [usize; 3] {
    let fits = x.len() == 2
        && f.len() == 2
        && weight.len() == 2
        && x[0] == edges.num_nodes()
        && f[0] == edges.sources.len()
        && weight[0] == 2 * x[1] + f[1];
    assert!(
        fits,
        "pair linear: x {x:?}, f {f:?} and weight {weight:?} do not fit together or {} edges",
        edges.sources.len()
    );
    [x[1], f[1], weight[1]]
}

/// The three row blocks of a [2d + d_f, h] weight (or its gradient): W₁, W₂, W₃.
fn blocks(w: &[f32], d: usize, h: usize) -> (&[f32], &[f32], &[f32]) {
    let (w1, rest) = w.split_at(d * h);
    let (w2, w3) = rest.split_at(d * h);
    (w1, w2, w3)
}

fn forward_host(
    x: &[f32],
    f: &[f32],
    w: &[f32],
    b: &[f32],
    [d, d_f, h]: [usize; 3],
    edges: &EdgeList,
) -> Vec<f32> {
    let n = edges.num_nodes();
    let (w1, w2, w3) = blocks(w, d, h);
    let p = product([n, d, h], View::rows(x, d), View::rows(w1, h));
    let q = product([n, d, h], View::rows(x, d), View::rows(w2, h));
    let num_edges = edges.sources.len();
    // Written row by row as it is gathered, not zeroed first.
    let mut out = Vec::with_capacity(num_edges * h);
    let b = &b[..h];
    wide(
        #[inline(always)]
        || {
            for (&i, &j) in edges.sources.iter().zip(&edges.targets) {
                let (p, q) = (&p[i * h..(i + 1) * h], &q[j * h..(j + 1) * h]);
                out.extend(p.iter().zip(q).zip(b).map(|((&p, &q), &b)| p + q + b));
            }
        },
    );
    add_product(
        &mut out,
        [num_edges, d_f, h],
        View::rows(f, d_f),
        View::rows(w3, h),
    );
    out
}

/// The gradients of x, f, W and b from the output's `g` ([num_edges, h]), where `want` asks for them.
fn backward_host(
    g: &[f32],
    (x, f, w): (&[f32], &[f32], &[f32]),
    [d, d_f, h]: [usize; 3],
    edges: &EdgeList,
    want: [bool; 4],
) -> [Option<Vec<f32>>; 4] {
    let n = edges.num_nodes();
    let num_edges = edges.sources.len();
    // The node products' gradients: each edge's row added into its i's and its j's.
    let mut d_p = vec![0.0f32; n * h];
    let mut d_q = vec![0.0f32; n * h];
    wide(
        #[inline(always)]
        || {
            for ((g, &i), &j) in g.chunks_exact(h).zip(&edges.sources).zip(&edges.targets) {
                d_p[i * h..(i + 1) * h]
                    .iter_mut()
                    .zip(g)
                    .for_each(|(o, &g)| *o += g);
                d_q[j * h..(j + 1) * h]
                    .iter_mut()
                    .zip(g)
                    .for_each(|(o, &g)| *o += g);
            }
        },
    );
    let (w1, w2, w3) = blocks(w, d, h);
    let d_x = want[0].then(|| {
        let mut d_x = product([n, h, d], View::rows(&d_p, h), View::transposed(w1, h));
        add_product(
            &mut d_x,
            [n, h, d],
            View::rows(&d_q, h),
            View::transposed(w2, h),
        );
        d_x
    });
    let grad_f = want[1].then(|| {
        product(
            [num_edges, h, d_f],
            View::rows(g, h),
            View::transposed(w3, h),
        )
    });
    let d_w = want[2].then(|| {
        let mut d_w = Vec::with_capacity(w.len());
        let (d_w1, rest) = d_w.spare_capacity_mut()[..w.len()].split_at_mut(d * h);
        let (d_w2, d_w3) = rest.split_at_mut(d * h);
        set_product(d_w1, [d, n, h], View::transposed(x, d), View::rows(&d_p, h));
        set_product(d_w2, [d, n, h], View::transposed(x, d), View::rows(&d_q, h));
        set_product(
            d_w3,
            [d_f, num_edges, h],
            View::transposed(f, d_f),
            View::rows(g, h),
        );
        // SAFETY: the three blocks, d · h + d · h + d_f · h values, are all of W's and were all written.
        unsafe { d_w.set_len(w.len()) };
        d_w
    });
    let d_b = want[3].then(|| value_sums(g, h).into_iter().map(|s| s as f32).collect());
    [d_x, grad_f, d_w, d_b]
}

fn forward_on<B: HostBuffers>(
    x: &FloatTensor<B>,
    f: &FloatTensor<B>,
    weight: &FloatTensor<B>,
    bias: &FloatTensor<B>,
    edges: &EdgeList,
) -> FloatTensor<B> {
    let (h, out) = B::with_values(x, |x_shape, x| {
        B::with_values(f, |f_shape, f| {
            B::with_values(weight, |w_shape, w| {
                B::with_values(bias, |_, b| {
                    let dims = dims(x_shape, f_shape, w_shape, edges);
                    (dims[2], forward_host(x, f, w, b, dims, edges))
                })
            })
        })
    });
    B::from_values(out, vec![edges.sources.len(), h])
}

macro_rules! host_impl {
    ($backend:ty) => {
        impl FusedPairLinearBackend for $backend {
            fn pair_linear(
                x: FloatTensor<Self>,
                f: FloatTensor<Self>,
                weight: FloatTensor<Self>,
                bias: FloatTensor<Self>,
                edges: Arc<EdgeList>,
            ) -> FloatTensor<Self> {
                forward_on::<Self>(&x, &f, &weight, &bias, &edges)
            }
        }
    };
}

host_impl!(Flex);
host_impl!(NdArray);

/// The op's node: it keeps x, f, W and the edge list.
#[derive(Debug)]
struct PairLinearBackward;

impl<B: HostBuffers> Backward<B, 4> for PairLinearBackward {
    type State = (
        FloatTensor<B>,
        FloatTensor<B>,
        FloatTensor<B>,
        Arc<EdgeList>,
    );

    fn backward(self, ops: Ops<Self::State, 4>, grads: &mut Gradients, _: &mut Checkpointer) {
        let grad = grads.consume::<B>(&ops.node);
        let (x, f, weight, edges) = &ops.state;
        let want = ops.parents.each_ref().map(Option::is_some);
        let (shapes, computed) = B::with_values(&grad, |_, g| {
            B::with_values(x, |x_shape, x| {
                B::with_values(f, |f_shape, f| {
                    B::with_values(weight, |w_shape, w| {
                        let dims = dims(x_shape, f_shape, w_shape, edges);
                        let shapes = [
                            x_shape.to_vec(),
                            f_shape.to_vec(),
                            w_shape.to_vec(),
                            vec![dims[2]],
                        ];
                        (shapes, backward_host(g, (x, f, w), dims, edges, want))
                    })
                })
            })
        });
        for ((node, g), shape) in ops.parents.into_iter().zip(computed).zip(shapes) {
            if let (Some(node), Some(g)) = (node, g) {
                grads.register::<B>(node.id, B::from_values(g, shape));
            }
        }
    }
}

impl<B: FusedPairLinearBackend + HostBuffers, C: CheckpointStrategy> FusedPairLinearBackend
    for Autodiff<B, C>
{
    fn pair_linear(
        x: FloatTensor<Self>,
        f: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        bias: FloatTensor<Self>,
        edges: Arc<EdgeList>,
    ) -> FloatTensor<Self> {
        let output = forward_on::<B>(
            x.primitive(),
            f.primitive(),
            weight.primitive(),
            bias.primitive(),
            &edges,
        );
        match PairLinearBackward
            .prepare::<C>([x.node(), f.node(), weight.node(), bias.node()])
            .compute_bound()
            .stateful()
        {
            OpsKind::Tracked(prep) => {
                let saved = (
                    x.into_primitive(),
                    f.into_primitive(),
                    weight.into_primitive(),
                    edges,
                );
                prep.finish(saved, output)
            }
            OpsKind::UnTracked(prep) => prep.finish(output),
        }
    }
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
    Tensor::from_dispatch(<Dispatch as FusedPairLinearBackend>::pair_linear(
        x.into_dispatch(),
        f.into_dispatch(),
        weight.into_dispatch(),
        bias.into_dispatch(),
        edges.clone(),
    ))
}
