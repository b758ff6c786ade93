//! The Linear layer over rows: the forward pass on the host buffers, as NdArray and Flex run it.

// Burn 0.22 marks ndarray deprecated in favour of flex; the user asked for ndarray, so both get the op.
#![allow(deprecated)]

use super::*;
use crate::ops::host::HostBuffers;
use crate::ops::product::{View, add_product};
use burn::backend::tensor::FloatTensor;
use burn::backend::{Flex, NdArray};

/// The shapes of x [m, k], weight [k, n] and bias [n], as [m, k, n].
///
/// # Panics
/// When they do not fit together, as Burn's matmul does: a model's layer widths are code, not user data.
pub(super) fn dims(x: &[usize], weight: &[usize], bias: &[usize]) -> [usize; 3] {
    assert!(
        x.len() == 2 && weight.len() == 2 && x[1] == weight[0] && bias == [weight[1]],
        "linear: x {x:?}, weight {weight:?} and bias {bias:?} do not fit together"
    );
    [x[0], x[1], weight[1]]
}

/// x·W + b on a CPU backend's buffers.
pub(super) fn forward_on<B: HostBuffers>(
    x: &FloatTensor<B>,
    weight: &FloatTensor<B>,
    bias: &FloatTensor<B>,
) -> FloatTensor<B> {
    let ([m, _, n], out) = B::with_values(x, |x_shape, x| {
        B::with_values(weight, |w_shape, w| {
            B::with_values(bias, |b_shape, b| {
                let [m, k, n] = dims(x_shape, w_shape, b_shape);
                let mut out = Vec::with_capacity(m * n);
                for _ in 0..m {
                    out.extend_from_slice(b);
                }
                add_product(&mut out, [m, k, n], View::rows(x, k), View::rows(w, n));
                ([m, k, n], out)
            })
        })
    });
    B::from_values(out, vec![m, n])
}

/// Both CPU backends, through [`HostBuffers`].
macro_rules! host_impl {
    ($backend:ty) => {
        impl FusedLinearBackend for $backend {
            fn linear_rows(
                x: FloatTensor<Self>,
                weight: FloatTensor<Self>,
                bias: FloatTensor<Self>,
            ) -> FloatTensor<Self> {
                forward_on::<Self>(&x, &weight, &bias)
            }
        }
    };
}

host_impl!(Flex);

host_impl!(NdArray);
