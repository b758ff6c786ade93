//! A Linear layer on rows, x·W + b, as one backend op with its own backward, its matrix products run by the gemm
//! crate straight on the host buffers.
//!
//! Burn's Linear is a matmul and a broadcast add, two graph nodes and two outputs. On flex each matmul output is
//! zero-filled, then copied once more to be aligned, and the add is one more pass; backward adds a reduction for
//! the bias and two more zero-filled, copied products. In an `mpnn_train` step, whose matrices are a few hundred
//! rows, that bookkeeping cost about as much as the products. Here forward writes the bias into the output and
//! the product adds onto it; backward is the two products and one column sum.

// Burn 0.22 marks ndarray deprecated in favour of flex; the user asked for ndarray, so both get the op.
#![allow(deprecated)]

use burn::backend::tensor::FloatTensor;
use burn::backend::{Backend, Dispatch, backend_extension};
use burn::nn::Linear;
use burn::prelude::*;

mod backward;
mod forward;

#[backend_extension(NdArray, Flex, Autodiff)]
pub trait FusedLinearBackend: Backend {
    /// `x` [m, k] · `weight` [k, n] + `bias` [n]: [m, n].
    fn linear_rows(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        bias: FloatTensor<Self>,
    ) -> FloatTensor<Self>;
}

/// `layer` on the rows of `x` ([m, d_input]): [m, d_output].
pub fn linear_rows(layer: &Linear, x: Tensor<2>) -> Tensor<2> {
    affine_rows(x, layer.weight.val(), layer.bias.as_ref().map(|b| b.val()))
}

/// `layer`'s bias, or zeros ([d_output]) for a layer without one: what the fused ops that take a bias need.
pub fn bias_or_zeros(layer: &Linear) -> Tensor<1> {
    match &layer.bias {
        Some(bias) => bias.val(),
        None => Tensor::zeros([layer.weight.dims()[1]], &layer.weight.device()),
    }
}

/// `x` ([m, k]) · `weight` ([k, n]) + `bias` ([n]) as one op: a block of a Linear's weight, or a product with
/// no bias, whose zero bias takes no gradient.
pub fn affine_rows(x: Tensor<2>, weight: Tensor<2>, bias: Option<Tensor<1>>) -> Tensor<2> {
    if !super::host_ops(&x.device()) {
        return super::composed::affine_rows(x, weight, bias);
    }
    let bias = bias.unwrap_or_else(|| Tensor::zeros([weight.dims()[1]], &weight.device()));
    Tensor::from_dispatch(<Dispatch as FusedLinearBackend>::linear_rows(
        x.into_dispatch(),
        weight.into_dispatch(),
        bias.into_dispatch(),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::device::DeviceChoice;
    use burn::nn::LinearConfig;
    use burn::tensor::Distribution;

    /// Values and the gradients of x, W and b equal Burn's Linear, on both backends, at a size small enough for
    /// one thread and two that are split in two, by rows and by columns. The tolerance is the f32 rounding of sums over 384 rows in another
    /// order; a wrong stride or a missed block is off by the values themselves.
    #[test]
    fn values_and_gradients_are_burns_linear() {
        for choice in [DeviceChoice::Ndarray, DeviceChoice::Flex] {
            for (m, k, n) in [(7, 5, 3), (384, 256, 128), (64, 96, 256)] {
                let device = choice.device().autodiff();
                let layer = LinearConfig::new(k, n).init(&device);
                let x = Tensor::<2>::random([m, k], Distribution::Normal(0.0, 1.0), &device)
                    .require_grad();
                let w = Tensor::<2>::random([m, n], Distribution::Normal(0.0, 1.0), &device);
                let ours = linear_rows(&layer, x.clone());
                let burns = layer.forward(x.clone());
                crate::ops::assert_close_relative(ours.clone(), burns.clone(), 2e-4);
                let g_ours = (ours * w.clone()).sum().backward();
                let g_burn = (burns * w).sum().backward();
                let pairs = [
                    (x.grad(&g_ours), x.grad(&g_burn)),
                    (layer.weight.grad(&g_ours), layer.weight.grad(&g_burn)),
                ];
                for (a, b) in pairs {
                    crate::ops::assert_close_relative(a.unwrap(), b.unwrap(), 2e-4);
                }
                let bias = layer.bias.as_ref().unwrap();
                crate::ops::assert_close_relative(
                    bias.grad(&g_ours).unwrap(),
                    bias.grad(&g_burn).unwrap(),
                    2e-4,
                );
            }
        }
    }

    /// Without autodiff, and with an input that does not need its gradient, the op still runs.
    #[test]
    fn runs_without_autodiff_and_without_an_input_gradient() {
        let device = DeviceChoice::Flex.device();
        let layer = LinearConfig::new(2, 2).init(&device);
        let x = Tensor::<2>::from_floats([[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]], &device);
        crate::ops::assert_close_relative(linear_rows(&layer, x.clone()), layer.forward(x), 1e-6);
        let device = device.autodiff();
        let layer = LinearConfig::new(2, 2).init(&device);
        let x = Tensor::<2>::from_floats([[1.0, 2.0]], &device);
        let grads = linear_rows(&layer, x.clone()).sum().backward();
        assert!(x.grad(&grads).is_none());
        assert!(layer.weight.grad(&grads).is_some());
    }
}
