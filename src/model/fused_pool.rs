//! The maximum over the middle axis of [rows, M, C], PointNet's pooling, as one backend op with its own backward.
//!
//! Burn's `max_dim` over a middle axis keeps the argmax as an index tensor and differentiates through a scatter
//! into zeros; in a `dvae_train` step the two were about a sixth of the time. Here forward is one pass that keeps
//! the argmax on the host, and backward writes each gradient to its argmax in one pass.

// Burn 0.22 marks ndarray deprecated in favour of flex; the user asked for ndarray, so both get the op.
#![allow(deprecated)]

use std::sync::Arc;

use burn::backend::autodiff::checkpoint::{base::Checkpointer, strategy::CheckpointStrategy};
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::tensor::FloatTensor;
use burn::backend::{Autodiff, Backend, Dispatch, Flex, NdArray, backend_extension};
use burn::prelude::*;
use rayon::prelude::*;

use super::host::{HostBuffers, PARALLEL_MIN};
use crate::parallel::wide;

#[backend_extension(NdArray, Flex, Autodiff)]
pub trait FusedPoolBackend: Backend {
    /// The maximum of `x` ([rows, M, C]) over its middle axis: [rows, C].
    fn max_over_middle(x: FloatTensor<Self>) -> FloatTensor<Self>;
}

/// Per row and column, the maximum over the middle axis and where it is (the first, on ties).
fn max_host(x: &[f32], [rows, m, c]: [usize; 3]) -> (Vec<f32>, Vec<u32>) {
    let mut values = vec![0.0f32; rows * c];
    let mut args = vec![0u32; rows * c];
    let row = |((values, args), block): ((&mut [f32], &mut [u32]), &[f32])| {
        wide(
            #[inline(always)]
            || {
                values.copy_from_slice(&block[..c]);
                for (p, point) in block.chunks_exact(c).enumerate().skip(1) {
                    for ((v, a), &x) in values.iter_mut().zip(args.iter_mut()).zip(point) {
                        let more = x > *v;
                        *v = if more { x } else { *v };
                        *a = if more { p as u32 } else { *a };
                    }
                }
            },
        )
    };
    if rows * m * c == 0 {
        return (values, args);
    }
    let outputs = values.chunks_mut(c).zip(args.chunks_mut(c));
    if x.len() < PARALLEL_MIN {
        outputs.zip(x.chunks(m * c)).for_each(row);
    } else {
        values
            .par_chunks_mut(c)
            .zip(args.par_chunks_mut(c))
            .zip(x.par_chunks(m * c))
            .for_each(row);
    }
    (values, args)
}

/// [rows, M, C] zeros with each of `grad`'s [rows, C] values at its argmax.
fn scatter_host(grad: &[f32], args: &[u32], [rows, m, c]: [usize; 3]) -> Vec<f32> {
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

fn dims3(shape: &[usize]) -> [usize; 3] {
    [shape[0], shape[1], shape[2]]
}

macro_rules! host_impl {
    ($backend:ty) => {
        impl FusedPoolBackend for $backend {
            fn max_over_middle(x: FloatTensor<Self>) -> FloatTensor<Self> {
                let ([rows, _, c], values) = Self::with_values(&x, |shape, x| {
                    let dims = dims3(shape);
                    (dims, max_host(x, dims).0)
                });
                Self::from_values(values, vec![rows, c])
            }
        }
    };
}

host_impl!(Flex);
host_impl!(NdArray);

/// The op's node: the argmax of every output and the input's shape.
#[derive(Debug)]
struct MaxBackward;

impl<B: Backend + HostBuffers> Backward<B, 1> for MaxBackward {
    type State = (Arc<Vec<u32>>, [usize; 3]);

    fn backward(self, ops: Ops<Self::State, 1>, grads: &mut Gradients, _: &mut Checkpointer) {
        let (args, dims) = ops.state;
        let grad = grads.consume::<B>(&ops.node);
        let [parent] = ops.parents;
        if let Some(node) = parent {
            let d_x = B::with_values(&grad, |_, g| scatter_host(g, &args, dims));
            grads.register::<B>(node.id, B::from_values(d_x, dims.to_vec()));
        }
    }
}

impl<B: Backend + FusedPoolBackend + HostBuffers, C: CheckpointStrategy> FusedPoolBackend
    for Autodiff<B, C>
{
    fn max_over_middle(x: FloatTensor<Self>) -> FloatTensor<Self> {
        match MaxBackward
            .prepare::<C>([x.node()])
            .compute_bound()
            .stateful()
        {
            OpsKind::Tracked(prep) => {
                let (dims, values, args) = B::with_values(x.primitive(), |shape, x| {
                    let dims = dims3(shape);
                    let (values, args) = max_host(x, dims);
                    (dims, values, args)
                });
                let output = B::from_values(values, vec![dims[0], dims[2]]);
                prep.finish((Arc::new(args), dims), output)
            }
            OpsKind::UnTracked(prep) => {
                prep.finish(<B as FusedPoolBackend>::max_over_middle(x.into_primitive()))
            }
        }
    }
}

/// [`FusedPoolBackend::max_over_middle`] on tensors: `x` [rows, M, C] to [rows, C].
pub fn max_over_middle(x: Tensor<3>) -> Tensor<2> {
    Tensor::from_dispatch(<Dispatch as FusedPoolBackend>::max_over_middle(
        x.into_dispatch(),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::device::DeviceChoice;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn values_and_gradients_are_burns_max_dim() {
        for choice in [DeviceChoice::Ndarray, DeviceChoice::Flex] {
            // Small and parallel sizes; values on a grid of 0.5 so that ties occur.
            for (rows, m, c) in [(3, 4, 5), (64, 32, 96)] {
                let device = choice.device().autodiff();
                let mut rng = rand::rngs::StdRng::seed_from_u64(rows as u64);
                let values: Vec<f32> = (0..rows * m * c)
                    .map(|_| rng.random_range(-4i32..4) as f32 * 0.5)
                    .collect();
                let weights: Vec<f32> =
                    (0..rows * c).map(|_| rng.random_range(-1.0..1.0)).collect();
                let x = Tensor::<3>::from_data(TensorData::new(values, [rows, m, c]), &device)
                    .require_grad();
                let w = Tensor::<2>::from_data(TensorData::new(weights, [rows, c]), &device);
                let ours = max_over_middle(x.clone());
                let burns = x.clone().max_dim(1).reshape([rows, c]);
                crate::model::assert_close(ours.clone(), burns.clone(), 1e-7);
                let g_ours = x.grad(&(ours * w.clone()).sum().backward()).unwrap();
                let g_burn = x.grad(&(burns * w).sum().backward()).unwrap();
                // On a tie the gradient goes to one of the tied points; Burn's picks one too. Each output's
                // gradient is there once, on a point holding the maximum.
                let sum = |g: Tensor<3>| g.sum_dim(1).reshape([rows, c]);
                crate::model::assert_close(sum(g_ours.clone()), sum(g_burn), 1e-6);
                let max = x.clone().max_dim(1).expand([rows, m, c]);
                let off_max = g_ours.mask_fill(x.equal(max), 0.0).abs().sum();
                assert_eq!(off_max.into_scalar::<f32>(), 0.0);
            }
        }
    }

    #[test]
    fn runs_without_autodiff() {
        let device = DeviceChoice::Flex.device();
        let x = Tensor::<3>::from_floats([[[1.0, -2.0], [3.0, -4.0], [0.0, 5.0]]], &device);
        let max: Vec<f32> = max_over_middle(x).into_data().try_to_vec_as().unwrap();
        assert_eq!(max, vec![3.0, 5.0]);
    }
}
