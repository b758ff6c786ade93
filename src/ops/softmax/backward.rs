//! The tokenizer's softmax and Gumbel-softmax: the autodiff node, whose backward runs on the host buffers of the inner backend.

// Burn 0.22 marks ndarray deprecated in favour of flex; the user asked for ndarray, so both get the op.
#![allow(deprecated)]

use super::forward::*;
use super::*;
use crate::ops::autodiff::{backpropagate, record};
use crate::ops::host::{HostBuffers, fill_rows, rows};
use burn::backend::Autodiff;
use burn::backend::autodiff::checkpoint::{base::Checkpointer, strategy::CheckpointStrategy};
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops};
use burn::backend::tensor::FloatTensor;

/// d x = y ⊙ (d y − ⟨y, d y⟩) / τ per row: softmax's backward, through the division by τ.
pub(super) fn backward_host(y: &[f32], grad: &[f32], n: usize, temperature: f64) -> Vec<f32> {
    let inv_t = (1.0 / temperature) as f32;
    let total = y.len() / n.max(1);
    fill_rows(
        total,
        n,
        #[inline(always)]
        |first, out| {
            let len = out.len() / n.max(1);
            let y = rows(y, n, first, len);
            let grad = rows(grad, n, first, len);
            for ((out, y), g) in out
                .chunks_exact_mut(n)
                .zip(y.chunks_exact(n))
                .zip(grad.chunks_exact(n))
            {
                let dot: f32 = y.iter().zip(g).map(|(&y, &g)| y * g).sum();
                for ((o, &y), &g) in out.iter_mut().zip(y).zip(g) {
                    *o = y * (g - dot) * inv_t;
                }
            }
        },
    )
}

/// The op's node: it keeps the output, from which the backward is computed, and τ.
#[derive(Debug)]
pub(super) struct SoftmaxBackward;

impl<B: HostBuffers> Backward<B, 1> for SoftmaxBackward {
    type State = (FloatTensor<B>, f64);

    fn backward(self, ops: Ops<Self::State, 1>, grads: &mut Gradients, _: &mut Checkpointer) {
        backpropagate::<B, _, 1>(ops, grads, |(y, temperature), grad, _| {
            let (shape, d_x) = B::with_values(y, |shape, y| {
                let d_x = B::with_values(&grad, |_, g| {
                    backward_host(y, g, width(shape), *temperature)
                });
                (shape.to_vec(), d_x)
            });
            [Some(B::from_values(d_x, shape))]
        });
    }
}

fn autodiff_on<B: FusedSoftmaxBackend + HostBuffers, C: CheckpointStrategy>(
    x: FloatTensor<Autodiff<B, C>>,
    uniform: Option<FloatTensor<B>>,
    temperature: f64,
) -> FloatTensor<Autodiff<B, C>> {
    let output = forward_on::<B>(x.primitive(), uniform.as_ref(), temperature);
    record::<B, C, _, 1>(SoftmaxBackward, [x.node()], output, |y| {
        (y.clone(), temperature)
    })
}

impl<B: FusedSoftmaxBackend + HostBuffers, C: CheckpointStrategy> FusedSoftmaxBackend
    for Autodiff<B, C>
{
    fn softmax_rows(x: FloatTensor<Self>, temperature: f64) -> FloatTensor<Self> {
        autodiff_on::<B, C>(x, None, temperature)
    }
    fn gumbel_softmax_rows(
        x: FloatTensor<Self>,
        uniform: FloatTensor<Self>,
        temperature: f64,
    ) -> FloatTensor<Self> {
        autodiff_on::<B, C>(x, Some(uniform.into_primitive()), temperature)
    }
}
