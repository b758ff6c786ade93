//! Softmax over the last axis, plain or with Gumbel noise, as one backend op with its own backward.
//!
//! The tokenizer takes two softmaxes of its [batch · G, num_tokens] logits each step: the Gumbel-softmax sample
//! and the token distribution of the KL term. At Point-BERT's 8192 tokens each is a 67 MB tensor, and composed
//! from tensor ops the noise, the shift, the division, the softmax and their backward were some twenty passes
//! over it, each allocating. Here forward is one read and one write per softmax, and backward one read of the
//! output and its gradient and one write.

// Burn 0.22 marks ndarray deprecated in favour of flex; the user asked for ndarray, so both get the op.
#![allow(deprecated)]

use burn::backend::tensor::FloatTensor;
use burn::backend::{Backend, Dispatch, backend_extension};
use burn::prelude::*;

mod backward;
mod forward;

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

/// softmax(`x` / τ) over the last axis of `x` ([batch, G, n]).
pub fn softmax_last(x: Tensor<3>, temperature: f64) -> Tensor<3> {
    if !super::host_ops(&x.device()) {
        return super::composed::softmax_last(x, temperature);
    }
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
    if !super::host_ops(&x.device()) {
        return super::composed::gumbel_softmax_last(x, uniform, temperature);
    }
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
                    crate::ops::assert_close(ours.clone(), composed.clone(), 1e-5);
                    let g_ours = x.grad(&(ours * w.clone()).sum().backward()).unwrap();
                    let g_composed = x.grad(&(composed * w.clone()).sum().backward()).unwrap();
                    crate::ops::assert_close(g_ours, g_composed, 1e-4);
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
