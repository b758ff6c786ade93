//! The edge network's factored first layer: the autodiff node, whose backward runs on the host buffers of the inner backend.

// Burn 0.22 marks ndarray deprecated in favour of flex; the user asked for ndarray, so both get the op.
#![allow(deprecated)]

use super::forward::*;
use super::*;
use crate::ops::autodiff::{backpropagate, record};
use crate::ops::host::{HostBuffers, value_sums};
use crate::ops::message::EdgeList;
use crate::ops::product::{View, add_product, product, set_product};
use crate::parallel::wide;
use burn::backend::Autodiff;
use burn::backend::autodiff::checkpoint::{base::Checkpointer, strategy::CheckpointStrategy};
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops};
use burn::backend::tensor::FloatTensor;
use std::sync::Arc;

/// The gradients of x, f, W and b from the output's `g` ([num_edges, h]), where `want` asks for them.
pub(super) fn backward_host(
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

/// The op's node: it keeps x, f, W and the edge list.
#[derive(Debug)]
pub(super) struct PairLinearBackward;

impl<B: HostBuffers> Backward<B, 4> for PairLinearBackward {
    type State = (
        FloatTensor<B>,
        FloatTensor<B>,
        FloatTensor<B>,
        Arc<EdgeList>,
    );

    fn backward(self, ops: Ops<Self::State, 4>, grads: &mut Gradients, _: &mut Checkpointer) {
        backpropagate::<B, _, 4>(ops, grads, |(x, f, weight, edges), grad, want| {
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
            let mut shapes = shapes.into_iter();
            computed.map(|g| {
                let shape = shapes.next().unwrap_or_default();
                g.map(|g| B::from_values(g, shape))
            })
        });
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
        let parents = [x.node(), f.node(), weight.node(), bias.node()];
        record::<B, C, _, 4>(PairLinearBackward, parents, output, |_| {
            (
                x.into_primitive(),
                f.into_primitive(),
                weight.into_primitive(),
                edges,
            )
        })
    }
}
