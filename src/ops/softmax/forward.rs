//! The tokenizer's softmax and Gumbel-softmax: the forward pass on the host buffers, as NdArray and Flex run it.

// Burn 0.22 marks ndarray deprecated in favour of flex; the user asked for ndarray, so both get the op.
#![allow(deprecated)]

use super::*;
use crate::ops::host::{HostBuffers, fill_rows, rows};
use burn::backend::tensor::FloatTensor;
use burn::backend::{Flex, NdArray};

/// One row: `out` holds the logits scaled by 1/τ on entry and their softmax on return.
#[inline(always)]
pub(super) fn softmax_in_place(out: &mut [f32]) {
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
pub(super) fn forward_host(
    x: &[f32],
    uniform: Option<&[f32]>,
    n: usize,
    temperature: f64,
) -> Vec<f32> {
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

pub(super) fn width(shape: &[usize]) -> usize {
    shape.last().copied().unwrap_or(0)
}

pub(super) fn forward_on<B: HostBuffers>(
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
