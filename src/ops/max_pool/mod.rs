//! The maximum over the middle axis of [rows, M, C], PointNet's pooling, as one backend op with its own backward.
//!
//! Burn's `max_dim` over a middle axis keeps the argmax as an index tensor and differentiates through a scatter
//! into zeros; in a `dvae_train` step the two were about a sixth of the time. Here forward is one pass that keeps
//! the argmax on the host, and backward writes each gradient to its argmax in one pass.

// Burn 0.22 marks ndarray deprecated in favour of flex; the user asked for ndarray, so both get the op.
#![allow(deprecated)]

use burn::backend::tensor::FloatTensor;
use burn::backend::{Backend, Dispatch, backend_extension};
use burn::prelude::*;

mod backward;
mod forward;

#[backend_extension(NdArray, Flex, Autodiff)]
pub trait FusedPoolBackend: Backend {
    /// The maximum of `x` ([rows, M, C]) over its middle axis: [rows, C].
    fn max_over_middle(x: FloatTensor<Self>) -> FloatTensor<Self>;
}

/// [`FusedPoolBackend::max_over_middle`] on tensors: `x` [rows, M, C] to [rows, C].
pub fn max_over_middle(x: Tensor<3>) -> Tensor<2> {
    if !super::host_ops(&x.device()) {
        return super::composed::max_over_middle(x);
    }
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
                crate::ops::assert_close(ours.clone(), burns.clone(), 1e-7);
                let g_ours = x.grad(&(ours * w.clone()).sum().backward()).unwrap();
                let g_burn = x.grad(&(burns * w).sum().backward()).unwrap();
                // On a tie the gradient goes to one of the tied points; Burn's picks one too. Each output's
                // gradient is there once, on a point holding the maximum.
                let sum = |g: Tensor<3>| g.sum_dim(1).reshape([rows, c]);
                crate::ops::assert_close(sum(g_ours.clone()), sum(g_burn), 1e-6);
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
