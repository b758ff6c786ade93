//! BatchNorm in training (with its ReLU): the autodiff node, whose backward runs on the host buffers of the inner backend.

// Burn 0.22 marks ndarray deprecated in favour of flex; the user asked for ndarray, so both get the op.
#![allow(deprecated)]

use super::forward::*;
use super::*;
use crate::ops::autodiff::{backpropagate, record};
use crate::ops::host::{HostBuffers, column_sums, fill_rows, rows};
use burn::backend::autodiff::checkpoint::{base::Checkpointer, strategy::CheckpointStrategy};
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops};
use burn::backend::tensor::FloatTensor;
use burn::backend::{Autodiff, AutodiffBackend};

/// (dx, dγ, dβ) of [`forward_host`]'s output.
#[allow(clippy::too_many_arguments)]
pub(super) fn backward_host(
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

/// The gradients for x, γ and β on a CPU backend's buffers, from the output's gradient and what forward saved.
pub(super) fn backward_on<B: HostBuffers>(
    grad: FloatTensor<B>,
    saved: &SavedNorm<B>,
) -> (FloatTensor<B>, FloatTensor<B>, FloatTensor<B>) {
    let (x, gamma, beta, mean, variance, epsilon, relu) = saved;
    let (epsilon, relu) = (*epsilon, *relu);
    let values = |t: &FloatTensor<B>| B::with_values(t, |_, v| v.to_vec());
    let (gamma, beta, mean, variance) =
        (values(gamma), values(beta), values(mean), values(variance));
    let (shape, d_x, d_gamma, d_beta) = B::with_values(x, |shape, x| {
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

/// The op's node in the autodiff graph: it keeps its input, γ, β and the batch statistics for backward.
#[derive(Debug)]
pub(super) struct BatchNormBackward;

/// What backward needs: x, γ, β, mean, variance, ε, ReLU.
pub(super) type SavedNorm<B> = (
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
        backpropagate::<B, _, 3>(ops, grads, |saved, grad, _| {
            let (d_x, d_gamma, d_beta) = backward_on::<B>(grad, saved);
            [Some(d_x), Some(d_gamma), Some(d_beta)]
        });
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
        let parents = [x.node(), gamma.node(), beta.node()];
        let output = record::<B, C, _, 3>(BatchNormBackward, parents, y, |_| {
            (
                x.into_primitive(),
                gamma.into_primitive(),
                beta.into_primitive(),
                mean,
                variance,
                epsilon,
                relu,
            )
        });
        (output, mean_out, variance_out)
    }
}
