//! GroupNorm per sample over channels-last [batch, L, C], followed by LeakyReLU, as one backend op with its own
//! backward: the DGCNN's norm and activation in every EdgeConv and at its output.
//!
//! Composed from tensor ops, the norm was about ten passes and the activation three, each differentiated too;
//! in a default `dvae_train` step they were about a third of the time. Here forward is three reads and a write,
//! backward two reads of the input and its gradient and a write, one sample per task. The maths are the
//! composed form's (biased variance over each sample's group), and a test holds values and gradients to it.

// Burn 0.22 marks ndarray deprecated in favour of flex; the user asked for ndarray, so both get the op.
#![allow(deprecated)]

use burn::backend::tensor::FloatTensor;
use burn::backend::{Backend, Dispatch, backend_extension};
use burn::prelude::*;

mod backward;
mod forward;

#[backend_extension(NdArray, Flex, Autodiff)]
pub trait FusedGroupNormBackend: Backend {
    /// GroupNorm of `x` ([batch, L, C]) over `groups` groups of channels per sample, scaled by `gamma` and
    /// shifted by `beta` ([C]), then LeakyReLU with `slope` (1 leaves it linear).
    fn group_norm_leaky(
        x: FloatTensor<Self>,
        gamma: FloatTensor<Self>,
        beta: FloatTensor<Self>,
        groups: usize,
        epsilon: f64,
        slope: f64,
    ) -> FloatTensor<Self>;
}

/// [`FusedGroupNormBackend::group_norm_leaky`] on tensors.
pub fn group_norm_leaky(
    x: Tensor<3>,
    gamma: Tensor<1>,
    beta: Tensor<1>,
    groups: usize,
    epsilon: f64,
    slope: f64,
) -> Tensor<3> {
    if !super::host_ops(&x.device()) {
        return super::composed::group_norm_leaky(x, gamma, beta, groups, epsilon, slope);
    }
    Tensor::from_dispatch(<Dispatch as FusedGroupNormBackend>::group_norm_leaky(
        x.into_dispatch(),
        gamma.into_dispatch(),
        beta.into_dispatch(),
        groups,
        epsilon,
        slope,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::device::DeviceChoice;
    use burn::nn::GroupNormConfig;
    use burn::tensor::activation::relu;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn values_and_gradients_are_the_composed_group_norm_and_leaky_relu() {
        for choice in [DeviceChoice::Ndarray, DeviceChoice::Flex] {
            // One sample and a batch large enough to run in parallel, in groups of 3 channels, and one sample
            // in groups of 513: the sums' 16-lane blocks and a tail.
            for (batch, len, channels) in [(1, 7, 12), (40, 300, 12), (1, 30, 2052)] {
                let device = choice.device().autodiff();
                let mut rng = rand::rngs::StdRng::seed_from_u64(len as u64);
                let mut random = |count: usize, mean: f32| -> Vec<f32> {
                    (0..count)
                        .map(|_| mean + rng.random_range(-3.0f32..3.0))
                        .collect()
                };
                let shape = [batch, len, channels];
                let x = Tensor::<3>::from_data(
                    TensorData::new(random(batch * len * channels, 1.0), shape),
                    &device,
                )
                .require_grad();
                let w = Tensor::<3>::from_data(
                    TensorData::new(random(batch * len * channels, 0.0), shape),
                    &device,
                );
                let mut norm = GroupNormConfig::new(4, channels).init(&device);
                let affine = |v: Vec<f32>| {
                    burn::module::Param::from_tensor(Tensor::<1>::from_floats(
                        v.as_slice(),
                        &device,
                    ))
                };
                norm.gamma = Some(affine(random(channels, 1.0)));
                norm.beta = Some(affine(random(channels, 0.0)));
                let (gamma, beta) = (
                    norm.gamma.as_ref().unwrap().val(),
                    norm.beta.as_ref().unwrap().val(),
                );

                let ours =
                    group_norm_leaky(x.clone(), gamma.clone(), beta.clone(), 4, norm.epsilon, 0.2);
                let pre = crate::model::norm::group_norm_rows(&norm, x.clone());
                let reference = relu(pre.clone()) * 0.8 + pre * 0.2;
                crate::ops::assert_close_relative(ours.clone(), reference.clone(), 1e-4);

                let g_ours = (ours * w.clone()).sum().backward();
                let g_ref = (reference * w).sum().backward();
                crate::ops::assert_close_relative(
                    x.grad(&g_ours).unwrap(),
                    x.grad(&g_ref).unwrap(),
                    1e-3,
                );
                crate::ops::assert_close_relative(
                    gamma.grad(&g_ours).unwrap(),
                    gamma.grad(&g_ref).unwrap(),
                    1e-4,
                );
                crate::ops::assert_close_relative(
                    beta.grad(&g_ours).unwrap(),
                    beta.grad(&g_ref).unwrap(),
                    1e-4,
                );
            }
        }
    }
}
