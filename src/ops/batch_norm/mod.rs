//! BatchNorm over rows in training, optionally followed by ReLU, as one backend op with its own backward.
//!
//! Composed from tensor ops, a training BatchNorm is about ten passes over its input forward and twenty backward,
//! each allocating a tensor; on the tokenizer's [65536, 512] point features that is gigabytes of memory traffic a
//! step. Here forward is three reads and one write, backward two reads of the input and its gradient and one
//! write, on the host buffers the CPU backends hold. The maths are the composed form's (biased batch variance),
//! and a test holds values and gradients equal to it.

// Burn 0.22 marks ndarray deprecated in favour of flex; the user asked for ndarray, so both get the op.
#![allow(deprecated)]

use burn::backend::tensor::FloatTensor;
use burn::backend::{Backend, Dispatch, backend_extension};
use burn::prelude::*;

mod backward;
mod forward;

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

/// [`FusedNormBackend::batch_norm_train`] on tensors: (output, batch mean, biased batch variance).
pub fn batch_norm_train(
    x: Tensor<2>,
    gamma: Tensor<1>,
    beta: Tensor<1>,
    epsilon: f64,
    relu: bool,
) -> (Tensor<2>, Tensor<1>, Tensor<1>) {
    if !super::host_ops(&x.device()) {
        return super::composed::batch_norm_train(x, gamma, beta, epsilon, relu);
    }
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
    use rand::{RngExt, SeedableRng};

    /// The composed form the op replaces, which the backends without host buffers run.
    fn composed(x: Tensor<2>, gamma: Tensor<1>, beta: Tensor<1>, eps: f64, act: bool) -> Tensor<2> {
        crate::ops::composed::batch_norm_train(x, gamma, beta, eps, act).0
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
                crate::ops::assert_close_relative(ours.clone(), reference.clone(), 1e-4);
                crate::ops::assert_close_relative(
                    mean.reshape([1, c]),
                    x.clone().mean_dim(0),
                    1e-5,
                );
                let centred = x.clone() - x.clone().mean_dim(0);
                crate::ops::assert_close_relative(
                    variance.reshape([1, c]),
                    centred.powi_scalar(2).mean_dim(0),
                    1e-4,
                );

                let g_ours = (ours * weight.clone()).sum().backward();
                let g_ref = (reference * weight).sum().backward();
                crate::ops::assert_close_relative(
                    x.grad(&g_ours).unwrap(),
                    x.grad(&g_ref).unwrap(),
                    1e-4,
                );
                for p in [&gamma, &beta] {
                    crate::ops::assert_close_relative(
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
            crate::ops::assert_close(ours, reference, 1e-4);
        }
    }
}
