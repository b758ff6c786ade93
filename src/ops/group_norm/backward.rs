//! GroupNorm with its LeakyReLU: the autodiff node, whose backward runs on the host buffers of the inner backend.

// Burn 0.22 marks ndarray deprecated in favour of flex; the user asked for ndarray, so both get the op.
#![allow(deprecated)]

use super::forward::*;
use super::*;
use crate::ops::autodiff::{backpropagate, record};
use crate::ops::host::{HostBuffers, column_sums, rows};
use crate::parallel::wide;
use burn::backend::Autodiff;
use burn::backend::autodiff::checkpoint::{base::Checkpointer, strategy::CheckpointStrategy};
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops};
use burn::backend::tensor::FloatTensor;
use std::sync::Arc;

/// (dx, dγ, dβ) of [`forward_host`]'s output.
pub(super) fn backward_host(
    grad: &[f32],
    x: &[f32],
    gamma: &[f32],
    beta: &[f32],
    stats: &Stats,
    layout: &Layout,
) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
    let (n, c, size) = (layout.len, layout.channels, layout.group_size());
    let (gamma, beta, slope) = (&gamma[..c], &beta[..c], layout.slope);
    let sample = layout.sample();
    let (d_x, sums) = each_sample(x, layout, |b, x, out| {
        let g = &grad[b * sample..(b + 1) * sample];
        let (mean, inv_std) = (
            &stats.mean[b * c..(b + 1) * c],
            &stats.inv_std[b * c..(b + 1) * c],
        );
        let (scale, shift) = affine(mean, inv_std, gamma, beta);
        let (scale, shift) = (&scale[..c], &shift[..c]);
        // The gradient that passed the activation, at the pre-activation value. Each loop takes the slope by
        // value: read through a captured reference, it was loaded again for every value and the loops stayed
        // scalar, with the select a branch.
        let passed = |slope: f32| {
            move |v: f32, g: f32, a: f32, b: f32| if v * a + b < 0.0 { g * slope } else { g }
        };
        // Per channel, Σ g' then Σ g' · x̂.
        let sums = column_sums(
            n,
            2 * c,
            #[inline(always)]
            |first, len, sums| {
                let passed = passed(slope);
                let (xs, gs) = (rows(x, c, first, len), rows(g, c, first, len));
                let (sum_g, sum_gx) = sums.split_at_mut(c);
                for (x, g) in xs.chunks_exact(c).zip(gs.chunks_exact(c)) {
                    let columns = x.iter().zip(g).zip(scale.iter().zip(shift));
                    let totals = sum_g.iter_mut().zip(sum_gx.iter_mut());
                    for ((((&v, &g), (&a, &b)), (s, sx)), (&m, &i)) in
                        columns.zip(totals).zip(mean.iter().zip(inv_std))
                    {
                        let g = passed(v, g, a, b);
                        *s += g;
                        *sx += g * (v - m) * i;
                    }
                }
            },
        );
        let (sum_g, sum_gx) = sums.split_at(c);
        // Per group: the means over its values of dx̂ = g' · γ and of dx̂ · x̂.
        let mut mean_d = vec![0.0f32; c];
        let mut mean_dx = vec![0.0f32; c];
        for group in 0..layout.groups {
            let range = group * size..(group + 1) * size;
            let m1: f64 = range
                .clone()
                .map(|j| gamma[j] as f64 * sum_g[j])
                .sum::<f64>()
                / layout.count();
            let m2: f64 = range
                .clone()
                .map(|j| gamma[j] as f64 * sum_gx[j])
                .sum::<f64>()
                / layout.count();
            mean_d[range.clone()].fill(m1 as f32);
            mean_dx[range].fill(m2 as f32);
        }
        let (mean_d, mean_dx) = (&mean_d[..c], &mean_dx[..c]);
        wide(
            #[inline(always)]
            || {
                let passed = passed(slope);
                for ((out, x), g) in out
                    .chunks_exact_mut(c)
                    .zip(x.chunks_exact(c))
                    .zip(g.chunks_exact(c))
                {
                    let columns = x.iter().zip(g).zip(scale.iter().zip(shift));
                    let per_channel = mean
                        .iter()
                        .zip(inv_std)
                        .zip(gamma.iter().zip(mean_d.iter().zip(mean_dx)));
                    for ((o, ((&v, &g), (&a, &b))), ((&m, &i), (&gm, (&md, &mdx)))) in
                        out.iter_mut().zip(columns).zip(per_channel)
                    {
                        let g = passed(v, g, a, b);
                        *o = i * (g * gm - md - (v - m) * i * mdx);
                    }
                }
            },
        );
        sums
    });
    // Each sample's sums, Σ g' then Σ g' · x̂ per channel, added over the batch: dβ and dγ.
    let mut total = vec![0.0f64; 2 * c];
    for sums in sums {
        total.iter_mut().zip(sums).for_each(|(t, s)| *t += s);
    }
    let f32s = |v: &[f64]| v.iter().map(|&v| v as f32).collect();
    (d_x, f32s(&total[c..]), f32s(&total[..c]))
}

/// The op's node: its input, γ, β, the statistics and the layout.
#[derive(Debug)]
pub(super) struct GroupNormBackward;

/// What backward needs: x, γ, β, the sample statistics and the layout.
pub(super) type SavedGroupNorm<B> = (
    FloatTensor<B>,
    FloatTensor<B>,
    FloatTensor<B>,
    Arc<Stats>,
    Layout,
);

impl<B: HostBuffers> Backward<B, 3> for GroupNormBackward {
    type State = SavedGroupNorm<B>;

    fn backward(self, ops: Ops<Self::State, 3>, grads: &mut Gradients, _: &mut Checkpointer) {
        backpropagate::<B, _, 3>(ops, grads, |(x, gamma, beta, stats, layout), grad, _| {
            let values = |t: &FloatTensor<B>| B::with_values(t, |_, v| v.to_vec());
            let (gamma, beta) = (values(gamma), values(beta));
            let (d_x, d_gamma, d_beta) = B::with_values(x, |_, x| {
                B::with_values(&grad, |_, g| {
                    backward_host(g, x, &gamma, &beta, stats, layout)
                })
            });
            let shape = vec![layout.batch, layout.len, layout.channels];
            let c = layout.channels;
            [
                Some(B::from_values(d_x, shape)),
                Some(B::from_values(d_gamma, vec![c])),
                Some(B::from_values(d_beta, vec![c])),
            ]
        });
    }
}

impl<B: FusedGroupNormBackend + HostBuffers, C: CheckpointStrategy> FusedGroupNormBackend
    for Autodiff<B, C>
{
    fn group_norm_leaky(
        x: FloatTensor<Self>,
        gamma: FloatTensor<Self>,
        beta: FloatTensor<Self>,
        groups: usize,
        epsilon: f64,
        slope: f64,
    ) -> FloatTensor<Self> {
        let (y, stats, layout) = forward_on::<B>(
            x.primitive(),
            gamma.primitive(),
            beta.primitive(),
            groups,
            epsilon,
            slope,
        );
        let parents = [x.node(), gamma.node(), beta.node()];
        record::<B, C, _, 3>(GroupNormBackward, parents, y, |_| {
            (
                x.into_primitive(),
                gamma.into_primitive(),
                beta.into_primitive(),
                Arc::new(stats),
                layout,
            )
        })
    }
}
