//! The Linear layer over rows: the autodiff node, whose backward runs on the host buffers of the inner backend.

// Burn 0.22 marks ndarray deprecated in favour of flex; the user asked for ndarray, so both get the op.
#![allow(deprecated)]

use super::forward::*;
use super::*;
use crate::ops::autodiff::{backpropagate, record};
use crate::ops::host::{HostBuffers, value_sums};
use crate::ops::product::{View, product};
use burn::backend::Autodiff;
use burn::backend::autodiff::checkpoint::{base::Checkpointer, strategy::CheckpointStrategy};
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops};
use burn::backend::tensor::FloatTensor;

/// The gradients of x, W and b from the output's, each computed only where `want` asks for it.
pub(super) fn backward_on<B: HostBuffers>(
    grad: &FloatTensor<B>,
    x: &FloatTensor<B>,
    weight: &FloatTensor<B>,
    want: [bool; 3],
) -> [Option<FloatTensor<B>>; 3] {
    B::with_values(grad, |_, g| {
        B::with_values(x, |x_shape, x| {
            B::with_values(weight, |w_shape, w| {
                let [m, k, n] = dims(x_shape, w_shape, &[w_shape[1]]);
                let d_x = want[0].then(|| {
                    let d_x = product([m, n, k], View::rows(g, n), View::transposed(w, n));
                    B::from_values(d_x, vec![m, k])
                });
                let d_w = want[1].then(|| {
                    let d_w = product([k, m, n], View::transposed(x, k), View::rows(g, n));
                    B::from_values(d_w, vec![k, n])
                });
                let d_b = want[2].then(|| {
                    let sums = value_sums(g, n).into_iter().map(|s| s as f32).collect();
                    B::from_values(sums, vec![n])
                });
                [d_x, d_w, d_b]
            })
        })
    })
}

/// The op's node in the autodiff graph: it keeps x and W, each product's other factor.
#[derive(Debug)]
pub(super) struct LinearBackward;

impl<B: HostBuffers> Backward<B, 3> for LinearBackward {
    type State = (FloatTensor<B>, FloatTensor<B>);

    fn backward(self, ops: Ops<Self::State, 3>, grads: &mut Gradients, _: &mut Checkpointer) {
        backpropagate::<B, _, 3>(ops, grads, |(x, weight), grad, want| {
            backward_on::<B>(&grad, x, weight, want)
        });
    }
}

impl<B: FusedLinearBackend + HostBuffers, C: CheckpointStrategy> FusedLinearBackend
    for Autodiff<B, C>
{
    fn linear_rows(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        bias: FloatTensor<Self>,
    ) -> FloatTensor<Self> {
        let output = forward_on::<B>(x.primitive(), weight.primitive(), bias.primitive());
        let parents = [x.node(), weight.node(), bias.node()];
        record::<B, C, _, 3>(LinearBackward, parents, output, |_| {
            (x.into_primitive(), weight.into_primitive())
        })
    }
}
