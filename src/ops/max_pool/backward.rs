//! PointNet's max pooling: the autodiff node, whose backward runs on the host buffers of the inner backend.

// Burn 0.22 marks ndarray deprecated in favour of flex; the user asked for ndarray, so both get the op.
#![allow(deprecated)]

use super::forward::*;
use super::*;
use crate::ops::autodiff::{backpropagate, record};
use crate::ops::host::{HostBuffers, PARALLEL_MIN};
use burn::backend::autodiff::checkpoint::{base::Checkpointer, strategy::CheckpointStrategy};
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops};
use burn::backend::tensor::FloatTensor;
use burn::backend::{Autodiff, Backend};
use rayon::prelude::*;
use std::sync::Arc;

/// [rows, M, C] zeros with each of `grad`'s [rows, C] values at its argmax.
pub(super) fn scatter_host(grad: &[f32], args: &[u32], [rows, m, c]: [usize; 3]) -> Vec<f32> {
    let mut out = vec![0.0f32; rows * m * c];
    if out.is_empty() {
        return out;
    }
    let row = |(block, (grad, args)): (&mut [f32], (&[f32], &[u32]))| {
        for (j, (&g, &a)) in grad.iter().zip(args).enumerate() {
            if let Some(slot) = block.get_mut(a as usize * c + j) {
                *slot = g;
            }
        }
    };
    if out.len() < PARALLEL_MIN {
        out.chunks_mut(m * c)
            .zip(grad.chunks(c).zip(args.chunks(c)))
            .for_each(row);
    } else {
        out.par_chunks_mut(m * c)
            .zip(grad.par_chunks(c).zip(args.par_chunks(c)))
            .for_each(row);
    }
    out
}

/// The op's node: the argmax of every output and the input's shape.
#[derive(Debug)]
pub(super) struct MaxBackward;

impl<B: Backend + HostBuffers> Backward<B, 1> for MaxBackward {
    type State = (Arc<Vec<u32>>, [usize; 3]);

    fn backward(self, ops: Ops<Self::State, 1>, grads: &mut Gradients, _: &mut Checkpointer) {
        backpropagate::<B, _, 1>(ops, grads, |(args, dims), grad, _| {
            let d_x = B::with_values(&grad, |_, g| scatter_host(g, args, *dims));
            [Some(B::from_values(d_x, dims.to_vec()))]
        });
    }
}

impl<B: Backend + FusedPoolBackend + HostBuffers, C: CheckpointStrategy> FusedPoolBackend
    for Autodiff<B, C>
{
    fn max_over_middle(x: FloatTensor<Self>) -> FloatTensor<Self> {
        // The argmax comes with the maximum; it is kept only where backward needs it.
        let (dims, values, args) = B::with_values(x.primitive(), |shape, x| {
            let dims = dims3(shape);
            let (values, args) = max_host(x, dims);
            (dims, values, args)
        });
        let output = B::from_values(values, vec![dims[0], dims[2]]);
        record::<B, C, _, 1>(MaxBackward, [x.node()], output, |_| (Arc::new(args), dims))
    }
}
