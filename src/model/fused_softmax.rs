//! Softmax over the last axis, plain or with Gumbel noise, as one backend op with its own backward.
//!
//! The tokenizer takes two softmaxes of its [batch · G, num_tokens] logits each step: the Gumbel-softmax sample
//! and the token distribution of the KL term. At Point-BERT's 8192 tokens each is a 67 MB tensor, and composed
//! from tensor ops the noise, the shift, the division, the softmax and their backward were some twenty passes
//! over it, each allocating. Here forward is one read and one write per softmax, and backward one read of the
//! output and its gradient and one write.

// Burn 0.22 marks ndarray deprecated in favour of flex; the user asked for ndarray, so both get the op.
#![allow(deprecated)]

use burn::backend::autodiff::checkpoint::{base::Checkpointer, strategy::CheckpointStrategy};
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::tensor::FloatTensor;
use burn::backend::{Autodiff, Backend, Dispatch, Flex, NdArray, backend_extension};
use burn::prelude::*;

use super::host::{HostBuffers, fill_rows, rows};

#[backend_extension(NdArray, Flex, Autodiff)]
pub trait FusedSoftmaxBackend: Backend {
    /// softmax(`x` / τ) over the last axis of `x` ([rows, n]).
    fn softmax_rows(x: FloatTensor<Self>, temperature: f64) -> FloatTensor<Self>;
    /// softmax((`x` + g) / τ) over the last axis, g = −ln(−ln u) the Gumbel noise of `uniform` ([rows, n], in
    /// (0, 1]). The noise takes no gradient.
    fn gumbel_softmax_rows(
        x: FloatTensor<Self>,
        uniform: FloatTensor<Self>,
        temperature: f64,
    ) -> FloatTensor<Self>;
}

/// One row: `out` holds the logits scaled by 1/τ on entry and their softmax on return.
#[inline(always)]
fn softmax_in_place(out: &mut [f32]) {
    let max = out.iter().fold(f32::NEG_INFINITY, |m, &v| m.max(v));
    // A row of −∞ (or an empty one) stays as it is rather than turning into NaN through ∞ − ∞.
    if !max.is_finite() {
        return;
    }
    let mut sum = 0.0f32;
    for v in out.iter_mut() {
        *v = (*v - max).exp();
        sum += *v;
    }
    let inv = 1.0 / sum;
    out.iter_mut().for_each(|v| *v *= inv);
}

/// The softmax of every row of `x` ([rows, n]) over (x + g) / τ, g from `uniform` when given.
fn forward_host(x: &[f32], uniform: Option<&[f32]>, n: usize, temperature: f64) -> Vec<f32> {
    let inv_t = (1.0 / temperature) as f32;
    let total = x.len() / n.max(1);
    fill_rows(
        total,
        n,
        #[inline(always)]
        |first, out| {
            let len = out.len() / n.max(1);
            let x = rows(x, n, first, len);
            match uniform {
                Some(u) => {
                    let u = rows(u, n, first, len);
                    for ((o, &x), &u) in out.iter_mut().zip(x).zip(u) {
                        *o = (x - (-u.ln()).ln()) * inv_t;
                    }
                }
                None => out.iter_mut().zip(x).for_each(|(o, &x)| *o = x * inv_t),
            }
            out.chunks_exact_mut(n).for_each(softmax_in_place);
        },
    )
}

/// d x = y ⊙ (d y − ⟨y, d y⟩) / τ per row: softmax's backward, through the division by τ.
fn backward_host(y: &[f32], grad: &[f32], n: usize, temperature: f64) -> Vec<f32> {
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

fn width(shape: &[usize]) -> usize {
    shape.last().copied().unwrap_or(0)
}

fn forward_on<B: HostBuffers>(
    x: &FloatTensor<B>,
    uniform: Option<&FloatTensor<B>>,
    temperature: f64,
) -> FloatTensor<B> {
    let (shape, values) = B::with_values(x, |shape, x| {
        let n = width(shape);
        let values = match uniform {
            Some(u) => B::with_values(u, |_, u| forward_host(x, Some(u), n, temperature)),
            None => forward_host(x, None, n, temperature),
        };
        (shape.to_vec(), values)
    });
    B::from_values(values, shape)
}

macro_rules! host_impl {
    ($backend:ty) => {
        impl FusedSoftmaxBackend for $backend {
            fn softmax_rows(x: FloatTensor<Self>, temperature: f64) -> FloatTensor<Self> {
                forward_on::<Self>(&x, None, temperature)
            }
            fn gumbel_softmax_rows(
                x: FloatTensor<Self>,
                uniform: FloatTensor<Self>,
                temperature: f64,
            ) -> FloatTensor<Self> {
                forward_on::<Self>(&x, Some(&uniform), temperature)
            }
        }
    };
}

host_impl!(Flex);
host_impl!(NdArray);

/// The op's node: it keeps the output, from which the backward is computed, and τ.
#[derive(Debug)]
struct SoftmaxBackward;

impl<B: HostBuffers> Backward<B, 1> for SoftmaxBackward {
    type State = (FloatTensor<B>, f64);

    fn backward(self, ops: Ops<Self::State, 1>, grads: &mut Gradients, _: &mut Checkpointer) {
        let grad = grads.consume::<B>(&ops.node);
        let (y, temperature) = &ops.state;
        let [parent] = ops.parents;
        if let Some(node) = parent {
            let (shape, d_x) = B::with_values(y, |shape, y| {
                let d_x = B::with_values(&grad, |_, g| {
                    backward_host(y, g, width(shape), *temperature)
                });
                (shape.to_vec(), d_x)
            });
            grads.register::<B>(node.id, B::from_values(d_x, shape));
        }
    }
}

fn autodiff_on<B: FusedSoftmaxBackend + HostBuffers, C: CheckpointStrategy>(
    x: FloatTensor<Autodiff<B, C>>,
    uniform: Option<FloatTensor<B>>,
    temperature: f64,
) -> FloatTensor<Autodiff<B, C>> {
    let output = forward_on::<B>(x.primitive(), uniform.as_ref(), temperature);
    match SoftmaxBackward
        .prepare::<C>([x.node()])
        .compute_bound()
        .stateful()
    {
        OpsKind::Tracked(prep) => prep.finish((output.clone(), temperature), output),
        OpsKind::UnTracked(prep) => prep.finish(output),
    }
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

/// softmax(`x` / τ) over the last axis of `x` ([batch, G, n]).
pub fn softmax_last(x: Tensor<3>, temperature: f64) -> Tensor<3> {
    let [b, g, n] = x.dims();
    let y = Tensor::<2>::from_dispatch(<Dispatch as FusedSoftmaxBackend>::softmax_rows(
        x.reshape([b * g, n]).into_dispatch(),
        temperature,
    ));
    y.reshape([b, g, n])
}

/// softmax((`x` + g) / τ) over the last axis of `x` ([batch, G, n]), g = −ln(−ln u) for `uniform` of the same
/// shape with values in (0, 1].
pub fn gumbel_softmax_last(x: Tensor<3>, uniform: Tensor<3>, temperature: f64) -> Tensor<3> {
    let [b, g, n] = x.dims();
    let y = Tensor::<2>::from_dispatch(<Dispatch as FusedSoftmaxBackend>::gumbel_softmax_rows(
        x.reshape([b * g, n]).into_dispatch(),
        uniform.reshape([b * g, n]).into_dispatch(),
        temperature,
    ));
    y.reshape([b, g, n])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::device::DeviceChoice;
    use burn::tensor::Distribution;
    use burn::tensor::activation::softmax;

    /// Values and gradients equal the composed ops, on both backends, plain and with noise, at a size on one
    /// thread and one split over chunks of rows.
    #[test]
    fn values_and_gradients_are_the_composed_ops() {
        for choice in [DeviceChoice::Ndarray, DeviceChoice::Flex] {
            for (b, g, n) in [(2, 3, 5), (4, 64, 600)] {
                let device = choice.device().autodiff();
                let normal = Distribution::Normal(0.0, 2.0);
                let x = Tensor::<3>::random([b, g, n], normal, &device).require_grad();
                let u = Tensor::<3>::random([b, g, n], Distribution::Uniform(1e-10, 1.0), &device);
                let w = Tensor::<3>::random([b, g, n], normal, &device);
                for (noise, t) in [(false, 1.0), (false, 0.3), (true, 1.0), (true, 0.0625)] {
                    let (ours, composed) = if noise {
                        let gumbel = u.clone().log().neg().log().neg();
                        (
                            gumbel_softmax_last(x.clone(), u.clone(), t),
                            softmax((x.clone() + gumbel) / t, 2),
                        )
                    } else {
                        (softmax_last(x.clone(), t), softmax(x.clone() / t, 2))
                    };
                    crate::model::assert_close(ours.clone(), composed.clone(), 1e-5);
                    let g_ours = x.grad(&(ours * w.clone()).sum().backward()).unwrap();
                    let g_composed = x.grad(&(composed * w.clone()).sum().backward()).unwrap();
                    crate::model::assert_close(g_ours, g_composed, 1e-4);
                }
            }
        }
    }

    #[test]
    fn rows_sum_to_one_without_autodiff() {
        let device = DeviceChoice::Flex.device();
        let x = Tensor::<3>::from_floats([[[1.0, 2.0, 3.0], [-1e4, 0.0, 1e4]]], &device);
        let y = softmax_last(x, 1.0);
        let sums: Vec<f32> = y.clone().sum_dim(2).into_data().to_vec().unwrap();
        assert!(sums.iter().all(|s| (s - 1.0).abs() < 1e-6), "{sums:?}");
        let last: Vec<f32> = y.into_data().to_vec().unwrap();
        assert_eq!(&last[3..], &[0.0, 0.0, 1.0]);
    }
}
