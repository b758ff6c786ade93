//! GINE's message sum: the autodiff node, whose backward runs on the host buffers of the inner backend.

// Burn 0.22 marks ndarray deprecated in favour of flex; the user asked for ndarray, so both get the op.
#![allow(deprecated)]

use super::forward::*;
use super::*;
use crate::ops::autodiff::{backpropagate, record};
use crate::ops::host::HostBuffers;
use crate::parallel::wide;
use burn::backend::Autodiff;
use burn::backend::autodiff::checkpoint::{base::Checkpointer, strategy::CheckpointStrategy};
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops};
use burn::backend::tensor::FloatTensor;
use std::sync::Arc;

/// The gradients of x and w from the output's: each edge's is its target's, masked where the ReLU was off.
pub(super) fn backward_host(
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

/// The op's node: it keeps x, w, the edge list and whether the aggregation is the mean.
#[derive(Debug)]
pub(super) struct MessageBackward;

impl<B: HostBuffers> Backward<B, 2> for MessageBackward {
    type State = (FloatTensor<B>, FloatTensor<B>, Arc<EdgeList>, bool);

    fn backward(self, ops: Ops<Self::State, 2>, grads: &mut Gradients, _: &mut Checkpointer) {
        backpropagate::<B, _, 2>(ops, grads, |(x, w, edges, mean), grad, _| {
            let (shapes, d_x, d_w) = B::with_values(&grad, |_, g| {
                B::with_values(x, |x_shape, x| {
                    B::with_values(w, |w_shape, w| {
                        let width = width(x_shape, w_shape, edges);
                        let (d_x, d_w) = backward_host(g, x, w, width, edges, *mean);
                        ((x_shape.to_vec(), w_shape.to_vec()), d_x, d_w)
                    })
                })
            });
            [
                Some(B::from_values(d_x, shapes.0)),
                Some(B::from_values(d_w, shapes.1)),
            ]
        });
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
        let parents = [x.node(), w.node()];
        record::<B, C, _, 2>(MessageBackward, parents, output, |_| {
            (x.into_primitive(), w.into_primitive(), edges, mean)
        })
    }
}
