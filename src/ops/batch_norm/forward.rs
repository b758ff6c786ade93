//! BatchNorm in training (with its ReLU): the forward pass on the host buffers, as NdArray and Flex run it.

// Burn 0.22 marks ndarray deprecated in favour of flex; the user asked for ndarray, so both get the op.
#![allow(deprecated)]

use super::*;
use crate::ops::host::{HostBuffers, fill_rows, squared_deviation_sums, value_sums};
use burn::backend::tensor::FloatTensor;
use burn::backend::{Flex, NdArray};

/// Per column: the factor and offset that normalise and scale, `y = x · scale + shift`.
pub(super) struct Affine {
    pub(super) inv_std: Vec<f32>,
    pub(super) scale: Vec<f32>,
    pub(super) shift: Vec<f32>,
}

impl Affine {
    pub(super) fn new(
        mean: &[f32],
        variance: &[f32],
        gamma: &[f32],
        beta: &[f32],
        epsilon: f64,
    ) -> Self {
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

pub(super) fn forward_host(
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

/// The forward on a CPU backend's buffers.
pub(super) fn forward_on<B: HostBuffers>(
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
