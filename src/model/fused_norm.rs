//! BatchNorm over rows in training, optionally followed by ReLU, as one backend op with its own backward.
//!
//! Composed from tensor ops, a training BatchNorm is about ten passes over its input forward and twenty backward,
//! each allocating a tensor; on the tokenizer's [65536, 512] point features that is gigabytes of memory traffic a
//! step. Here forward is three reads and one write, backward two reads of the input and its gradient and one
//! write, on the host buffers the CPU backends hold. The maths are the composed form's (biased batch variance),
//! and a test holds values and gradients equal to it.

// Burn 0.22 marks ndarray deprecated in favour of flex; the user asked for ndarray, so both get the op.
#![allow(deprecated)]

use burn::backend::autodiff::checkpoint::{base::Checkpointer, strategy::CheckpointStrategy};
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::tensor::FloatTensor;
use burn::backend::{
    Autodiff, AutodiffBackend, Backend, Dispatch, Flex, NdArray, backend_extension,
};
use burn::prelude::*;

use super::host::{HostBuffers, column_sums, fill_rows, rows, squared_deviation_sums, value_sums};

#[backend_extension(NdArray, Flex, Autodiff)]
pub trait FusedNormBackend: Backend {
    /// BatchNorm of `x` ([rows, C]) with its batch statistics, scaled by `gamma` and shifted by `beta` ([C]),
    /// then ReLU when `relu`. Returns (output, batch mean, biased batch variance).
    fn batch_norm_train(
        x: FloatTensor<Self>,
        gamma: FloatTensor<Self>,
        beta: FloatTensor<Self>,
        epsilon: f64,
        relu: bool,
    ) -> (FloatTensor<Self>, FloatTensor<Self>, FloatTensor<Self>);
}

/// Per column: the factor and offset that normalise and scale, `y = x · scale + shift`.
struct Affine {
    inv_std: Vec<f32>,
    scale: Vec<f32>,
    shift: Vec<f32>,
}

impl Affine {
    fn new(mean: &[f32], variance: &[f32], gamma: &[f32], beta: &[f32], epsilon: f64) -> Self {
        let inv_std: Vec<f32> = variance
            .iter()
            .map(|&v| (1.0 / (v as f64 + epsilon).sqrt()) as f32)
            .collect();
        let scale: Vec<f32> = inv_std.iter().zip(gamma).map(|(s, g)| s * g).collect();
        let shift = (0..mean.len())
            .map(|j| beta[j] - mean[j] * scale[j])
            .collect();
        Self {
            inv_std,
            scale,
            shift,
        }
    }
}

fn forward_host(
    x: &[f32],
    c: usize,
    gamma: &[f32],
    beta: &[f32],
    epsilon: f64,
    relu: bool,
) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
    let n = x.len() / c.max(1);
    let per_row = |total: Vec<f64>| -> Vec<f32> {
        total.iter().map(|s| (s / n.max(1) as f64) as f32).collect()
    };
    let mean = per_row(value_sums(x, c));
    let variance = per_row(squared_deviation_sums(x, c, &mean));
    let affine = Affine::new(&mean, &variance, gamma, beta, epsilon);
    let (scale, shift) = (&affine.scale[..c], &affine.shift[..c]);
    let y = fill_rows(
        n,
        c,
        #[inline(always)]
        |first, out| {
            let x = &x[first * c..first * c + out.len()];
            for (out, x) in out.chunks_exact_mut(c).zip(x.chunks_exact(c)) {
                for ((o, &v), (&a, &b)) in out.iter_mut().zip(x).zip(scale.iter().zip(shift)) {
                    let y = v * a + b;
                    *o = if relu & (y <= 0.0) { 0.0 } else { y };
                }
            }
        },
    );
    (y, mean, variance)
}

/// (dx, dγ, dβ) of [`forward_host`]'s output.
#[allow(clippy::too_many_arguments)]
fn backward_host(
    grad: &[f32],
    x: &[f32],
    c: usize,
    gamma: &[f32],
    beta: &[f32],
    mean: &[f32],
    variance: &[f32],
    epsilon: f64,
    relu: bool,
) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
    let n = x.len() / c.max(1);
    let affine = Affine::new(mean, variance, gamma, beta, epsilon);
    let Affine {
        inv_std,
        scale,
        shift,
    } = &affine;
    let (scale, shift, mean, inv_std) = (&scale[..c], &shift[..c], &mean[..c], &inv_std[..c]);
    // Per column, Σ g then Σ g · x̂, g the gradient that passed ReLU.
    let sums = column_sums(
        n,
        2 * c,
        #[inline(always)]
        |first, len, sums| {
            let (xs, gs) = (rows(x, c, first, len), rows(grad, c, first, len));
            let (sum_g, sum_gx) = sums.split_at_mut(c);
            for (x, g) in xs.chunks_exact(c).zip(gs.chunks_exact(c)) {
                let columns = x.iter().zip(g).zip(scale.iter().zip(shift));
                let totals = sum_g.iter_mut().zip(sum_gx.iter_mut());
                for ((((&v, &g), (&a, &b)), (sg, sgx)), (&m, &s)) in
                    columns.zip(totals).zip(mean.iter().zip(inv_std))
                {
                    let g = if relu & (v * a + b <= 0.0) { 0.0 } else { g };
                    *sg += g;
                    *sgx += g * (v - m) * s;
                }
            }
        },
    );
    let d_beta: Vec<f32> = sums[..c].iter().map(|&s| s as f32).collect();
    let d_gamma: Vec<f32> = sums[c..].iter().map(|&s| s as f32).collect();
    let count = n.max(1) as f32;
    let mean_g: Vec<f32> = d_beta.iter().map(|s| s / count).collect();
    let mean_gx: Vec<f32> = d_gamma.iter().map(|s| s / count).collect();
    let (mean_g, mean_gx) = (&mean_g[..c], &mean_gx[..c]);
    let d_x = fill_rows(
        n,
        c,
        #[inline(always)]
        |first, out| {
            let len = out.len() / c.max(1);
            let (xs, gs) = (rows(x, c, first, len), rows(grad, c, first, len));
            for ((out, x), g) in out
                .chunks_exact_mut(c)
                .zip(xs.chunks_exact(c))
                .zip(gs.chunks_exact(c))
            {
                let columns = x.iter().zip(g).zip(scale.iter().zip(shift));
                let stats = mean.iter().zip(inv_std).zip(mean_g.iter().zip(mean_gx));
                for ((o, ((&v, &g), (&a, &b))), ((&m, &s), (&mg, &mgx))) in
                    out.iter_mut().zip(columns).zip(stats)
                {
                    let g = if relu & (v * a + b <= 0.0) { 0.0 } else { g };
                    *o = a * (g - mg - (v - m) * s * mgx);
                }
            }
        },
    );
    (d_x, d_gamma, d_beta)
}

/// The forward on a CPU backend's buffers.
fn forward_on<B: HostBuffers>(
    x: FloatTensor<B>,
    gamma: FloatTensor<B>,
    beta: FloatTensor<B>,
    epsilon: f64,
    relu: bool,
) -> (FloatTensor<B>, FloatTensor<B>, FloatTensor<B>) {
    let (y, shape, mean, variance) = B::with_values(&x, |shape, x| {
        B::with_values(&gamma, |_, gamma| {
            B::with_values(&beta, |_, beta| {
                let (y, m, v) = forward_host(x, shape[1], gamma, beta, epsilon, relu);
                (y, shape.to_vec(), m, v)
            })
        })
    });
    let c = shape[1];
    (
        B::from_values(y, shape),
        B::from_values(mean, vec![c]),
        B::from_values(variance, vec![c]),
    )
}

/// The gradients for x, γ and β on a CPU backend's buffers, from the output's gradient and what forward saved.
fn backward_on<B: HostBuffers>(
    grad: FloatTensor<B>,
    saved: SavedNorm<B>,
) -> (FloatTensor<B>, FloatTensor<B>, FloatTensor<B>) {
    let (x, gamma, beta, mean, variance, epsilon, relu) = saved;
    let values = |t: &FloatTensor<B>| B::with_values(t, |_, v| v.to_vec());
    let (gamma, beta, mean, variance) = (
        values(&gamma),
        values(&beta),
        values(&mean),
        values(&variance),
    );
    let (shape, d_x, d_gamma, d_beta) = B::with_values(&x, |shape, x| {
        B::with_values(&grad, |_, grad| {
            let (d_x, d_gamma, d_beta) = backward_host(
                grad, x, shape[1], &gamma, &beta, &mean, &variance, epsilon, relu,
            );
            (shape.to_vec(), d_x, d_gamma, d_beta)
        })
    });
    let c = shape[1];
    (
        B::from_values(d_x, shape),
        B::from_values(d_gamma, vec![c]),
        B::from_values(d_beta, vec![c]),
    )
}

/// Both CPU backends, through [`HostBuffers`].
macro_rules! host_impl {
    ($backend:ty) => {
        impl FusedNormBackend for $backend {
            fn batch_norm_train(
                x: FloatTensor<Self>,
                gamma: FloatTensor<Self>,
                beta: FloatTensor<Self>,
                epsilon: f64,
                relu: bool,
            ) -> (FloatTensor<Self>, FloatTensor<Self>, FloatTensor<Self>) {
                forward_on::<Self>(x, gamma, beta, epsilon, relu)
            }
        }
    };
}

host_impl!(Flex);
host_impl!(NdArray);

/// The op's node in the autodiff graph: it keeps its input, γ, β and the batch statistics for backward.
#[derive(Debug)]
struct BatchNormBackward;

/// What backward needs: x, γ, β, mean, variance, ε, ReLU.
type SavedNorm<B> = (
    FloatTensor<B>,
    FloatTensor<B>,
    FloatTensor<B>,
    FloatTensor<B>,
    FloatTensor<B>,
    f64,
    bool,
);

impl<B: HostBuffers> Backward<B, 3> for BatchNormBackward {
    type State = SavedNorm<B>;

    fn backward(self, ops: Ops<Self::State, 3>, grads: &mut Gradients, _: &mut Checkpointer) {
        let grad = grads.consume::<B>(&ops.node);
        let (d_x, d_gamma, d_beta) = backward_on::<B>(grad, ops.state);
        let [node_x, node_gamma, node_beta] = ops.parents;
        for (node, g) in [(node_x, d_x), (node_gamma, d_gamma), (node_beta, d_beta)] {
            if let Some(node) = node {
                grads.register::<B>(node.id, g);
            }
        }
    }
}

impl<B: FusedNormBackend + HostBuffers, C: CheckpointStrategy> FusedNormBackend for Autodiff<B, C> {
    fn batch_norm_train(
        x: FloatTensor<Self>,
        gamma: FloatTensor<Self>,
        beta: FloatTensor<Self>,
        epsilon: f64,
        relu: bool,
    ) -> (FloatTensor<Self>, FloatTensor<Self>, FloatTensor<Self>) {
        let (y, mean, variance) = <B as FusedNormBackend>::batch_norm_train(
            x.primitive().clone(),
            gamma.primitive().clone(),
            beta.primitive().clone(),
            epsilon,
            relu,
        );
        let stats = |t: &FloatTensor<B>| Self::from_inner(t.clone());
        let (mean_out, variance_out) = (stats(&mean), stats(&variance));
        let output = match BatchNormBackward
            .prepare::<C>([x.node(), gamma.node(), beta.node()])
            .compute_bound()
            .stateful()
        {
            OpsKind::Tracked(prep) => {
                let saved = (
                    x.into_primitive(),
                    gamma.into_primitive(),
                    beta.into_primitive(),
                    mean,
                    variance,
                    epsilon,
                    relu,
                );
                prep.finish(saved, y)
            }
            OpsKind::UnTracked(prep) => prep.finish(y),
        };
        (output, mean_out, variance_out)
    }
}

/// [`FusedNormBackend::batch_norm_train`] on tensors: (output, batch mean, biased batch variance).
pub fn batch_norm_train(
    x: Tensor<2>,
    gamma: Tensor<1>,
    beta: Tensor<1>,
    epsilon: f64,
    relu: bool,
) -> (Tensor<2>, Tensor<1>, Tensor<1>) {
    let (y, mean, variance) = <Dispatch as FusedNormBackend>::batch_norm_train(
        x.into_dispatch(),
        gamma.into_dispatch(),
        beta.into_dispatch(),
        epsilon,
        relu,
    );
    (
        Tensor::from_dispatch(y),
        Tensor::from_dispatch(mean),
        Tensor::from_dispatch(variance),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::device::DeviceChoice;
    use burn::tensor::Distribution;
    use burn::tensor::activation::relu;
    use rand::{RngExt, SeedableRng};

    /// The composed form the op replaces: Burn's tensor ops, biased batch variance.
    fn composed(x: Tensor<2>, gamma: Tensor<1>, beta: Tensor<1>, eps: f64, act: bool) -> Tensor<2> {
        let c = x.dims()[1];
        let mean = x.clone().mean_dim(0);
        let centred = x - mean;
        let variance = centred.clone().powi_scalar(2).mean_dim(0);
        let y = centred / (variance + eps).sqrt() * gamma.reshape([1, c]) + beta.reshape([1, c]);
        if act { relu(y) } else { y }
    }

    #[test]
    fn values_statistics_and_gradients_are_the_composed_forms() {
        for choice in [DeviceChoice::Ndarray, DeviceChoice::Flex] {
            for (rows, act) in [(7, false), (300, true), (30_000, true)] {
                let device = choice.device().autodiff();
                let c = 5;
                // Fixed inputs: a ReLU mask decided by rounding flips one element's gradient.
                let mut rng = rand::rngs::StdRng::seed_from_u64(rows as u64);
                let mut random = |shape: Vec<usize>, mean: f32| {
                    let count = shape.iter().product();
                    let values: Vec<f32> = (0..count)
                        .map(|_| mean + rng.random_range(-3.0f32..3.0))
                        .collect();
                    Tensor::<2>::from_data(TensorData::new(values, shape), &device)
                };
                let x = random(vec![rows, c], 1.5).require_grad();
                let gamma = random(vec![1, c], 1.0).reshape([c]).require_grad();
                let beta = random(vec![1, c], 0.0).reshape([c]).require_grad();
                // A weighting that differs per element, so every gradient term matters.
                let weight = random(vec![rows, c], 0.0);

                let (ours, mean, variance) =
                    batch_norm_train(x.clone(), gamma.clone(), beta.clone(), 1e-4, act);
                let reference = composed(x.clone(), gamma.clone(), beta.clone(), 1e-4, act);
                crate::model::assert_close_relative(ours.clone(), reference.clone(), 1e-4);
                crate::model::assert_close_relative(
                    mean.reshape([1, c]),
                    x.clone().mean_dim(0),
                    1e-5,
                );
                let centred = x.clone() - x.clone().mean_dim(0);
                crate::model::assert_close_relative(
                    variance.reshape([1, c]),
                    centred.powi_scalar(2).mean_dim(0),
                    1e-4,
                );

                let g_ours = (ours * weight.clone()).sum().backward();
                let g_ref = (reference * weight).sum().backward();
                crate::model::assert_close_relative(
                    x.grad(&g_ours).unwrap(),
                    x.grad(&g_ref).unwrap(),
                    1e-4,
                );
                for p in [&gamma, &beta] {
                    crate::model::assert_close_relative(
                        p.grad(&g_ours).unwrap().reshape([1, c]),
                        p.grad(&g_ref).unwrap().reshape([1, c]),
                        1e-4,
                    );
                }
            }
        }
    }

    #[test]
    fn runs_without_autodiff_and_on_non_contiguous_input() {
        for choice in [DeviceChoice::Ndarray, DeviceChoice::Flex] {
            let device = choice.device();
            let x = Tensor::<2>::random([6, 4], Distribution::Normal(0.0, 1.0), &device);
            let gamma = Tensor::<1>::ones([6], &device);
            let beta = Tensor::<1>::zeros([6], &device);
            let transposed = x.clone().transpose(); // [4, 6], a strided view
            let (ours, _, _) =
                batch_norm_train(transposed.clone(), gamma.clone(), beta.clone(), 1e-5, false);
            let reference = composed(transposed, gamma, beta, 1e-5, false);
            crate::model::assert_close(ours, reference, 1e-4);
        }
    }
}
