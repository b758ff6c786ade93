//! GroupNorm per sample over channels-last [batch, L, C], followed by LeakyReLU, as one backend op with its own
//! backward: the DGCNN's norm and activation in every EdgeConv and at its output.
//!
//! Composed from tensor ops, the norm was about ten passes and the activation three, each differentiated too;
//! in a default `dvae_train` step they were about a third of the time. Here forward is three reads and a write,
//! backward two reads of the input and its gradient and a write, one sample per task. The maths are the
//! composed form's (biased variance over each sample's group), and a test holds values and gradients to it.

// Burn 0.22 marks ndarray deprecated in favour of flex; the user asked for ndarray, so both get the op.
#![allow(deprecated)]

use std::sync::Arc;

use burn::backend::autodiff::checkpoint::{base::Checkpointer, strategy::CheckpointStrategy};
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::tensor::FloatTensor;
use burn::backend::{Autodiff, Backend, Dispatch, Flex, NdArray, backend_extension};
use burn::prelude::*;
use rayon::prelude::*;

use super::host::{HostBuffers, PARALLEL_MIN, column_sums, rows};
use crate::parallel::wide;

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

/// What a call is over: shapes and constants.
#[derive(Debug, Clone, Copy)]
struct Layout {
    batch: usize,
    len: usize,
    channels: usize,
    groups: usize,
    epsilon: f64,
    slope: f32,
}

impl Layout {
    fn group_size(&self) -> usize {
        self.channels / self.groups.max(1)
    }
    /// Values normalised together: L · C / G.
    fn count(&self) -> f64 {
        (self.len * self.group_size()).max(1) as f64
    }
    fn sample(&self) -> usize {
        self.len * self.channels
    }
}

/// Per-sample group statistics, expanded to each channel of its group: mean and 1/σ, [batch · C] each.
#[derive(Debug, Clone)]
struct Stats {
    mean: Vec<f32>,
    inv_std: Vec<f32>,
}

/// One sample's group mean and 1/σ, expanded per channel. Two passes (the mean, then the squared deviations
/// from it), each a sum over every group's contiguous run of channels in every row: register sums in f32 within
/// a run, f64 across runs.
fn sample_stats(x: &[f32], layout: &Layout) -> (Vec<f32>, Vec<f32>) {
    let size = layout.group_size();
    let means: Vec<f32> = group_sums::<false>(x, layout, &vec![0.0; layout.groups])
        .iter()
        .map(|s| (s / layout.count()) as f32)
        .collect();
    let inv_stds: Vec<f32> = group_sums::<true>(x, layout, &means)
        .iter()
        .map(|s| (1.0 / (s / layout.count() + layout.epsilon).sqrt()) as f32)
        .collect();
    let per_channel = |v: &[f32]| {
        v.iter()
            .flat_map(|&v| std::iter::repeat_n(v, size))
            .collect()
    };
    (per_channel(&means), per_channel(&inv_stds))
}

/// Per group of one sample ([L, C]): Σ x over its channels and rows, or with `SQUARED` Σ (x − centre)², with
/// `centre` one value per group.
fn group_sums<const SQUARED: bool>(x: &[f32], layout: &Layout, centre: &[f32]) -> Vec<f64> {
    let (c, size) = (layout.channels, layout.group_size().max(1));
    let groups = centre.len();
    let mut totals = vec![0.0f64; groups];
    wide(
        #[inline(always)]
        || {
            for row in x.chunks_exact(c) {
                for ((run, total), &m) in row.chunks_exact(size).zip(&mut totals).zip(centre) {
                    // Sixteen running sums, so that the adds do not wait on each other.
                    let mut lanes = [0.0f32; 16];
                    let mut blocks = run.chunks_exact(16);
                    let term = |v: f32| if SQUARED { (v - m) * (v - m) } else { v };
                    for block in &mut blocks {
                        for (lane, &v) in lanes.iter_mut().zip(block) {
                            *lane += term(v);
                        }
                    }
                    let tail: f32 = blocks.remainder().iter().map(|&v| term(v)).sum();
                    *total += (lanes.iter().sum::<f32>() + tail) as f64;
                }
            }
        },
    );
    totals
}

/// Runs `per_sample(index, sample, out)` over the batch, in parallel when it is large.
fn each_sample<T: Send>(
    x: &[f32],
    layout: &Layout,
    per_sample: impl Fn(usize, &[f32], &mut [f32]) -> T + Sync,
) -> (Vec<f32>, Vec<T>) {
    let size = layout.sample().max(1);
    let mut out = vec![0.0f32; x.len()];
    let results = if x.len() < PARALLEL_MIN {
        out.chunks_mut(size)
            .zip(x.chunks(size))
            .enumerate()
            .map(|(b, (out, x))| per_sample(b, x, out))
            .collect()
    } else {
        out.par_chunks_mut(size)
            .zip(x.par_chunks(size))
            .enumerate()
            .map(|(b, (out, x))| per_sample(b, x, out))
            .collect()
    };
    (out, results)
}

/// Per channel of one sample: the factor and offset that normalise and scale, `y = x · scale + shift`.
fn affine(mean: &[f32], inv_std: &[f32], gamma: &[f32], beta: &[f32]) -> (Vec<f32>, Vec<f32>) {
    let scale: Vec<f32> = inv_std.iter().zip(gamma).map(|(s, g)| s * g).collect();
    let shift = (0..scale.len())
        .map(|j| beta[j] - mean[j] * scale[j])
        .collect();
    (scale, shift)
}

fn forward_host(x: &[f32], gamma: &[f32], beta: &[f32], layout: &Layout) -> (Vec<f32>, Stats) {
    let c = layout.channels;
    let (gamma, beta) = (&gamma[..c], &beta[..c]);
    let (y, stats) = each_sample(x, layout, |_, x, out| {
        let (mean, inv_std) = sample_stats(x, layout);
        let (scale, shift) = affine(&mean, &inv_std, gamma, beta);
        let (scale, shift) = (&scale[..c], &shift[..c]);
        wide(
            #[inline(always)]
            || {
                // The slope as a local: read through the captured reference, it was loaded again for every
                // value, and the loop stayed scalar with the select a branch, mispredicted on every other sign.
                let slope = layout.slope;
                for (out, x) in out.chunks_exact_mut(c).zip(x.chunks_exact(c)) {
                    for ((o, &v), (&a, &b)) in out.iter_mut().zip(x).zip(scale.iter().zip(shift)) {
                        let y = v * a + b;
                        *o = if y < 0.0 { y * slope } else { y };
                    }
                }
            },
        );
        (mean, inv_std)
    });
    let (mean, inv_std): (Vec<_>, Vec<_>) = stats.into_iter().unzip();
    let stats = Stats {
        mean: mean.concat(),
        inv_std: inv_std.concat(),
    };
    (y, stats)
}

/// (dx, dγ, dβ) of [`forward_host`]'s output.
fn backward_host(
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

fn layout_of(shape: &[usize], groups: usize, epsilon: f64, slope: f64) -> Layout {
    Layout {
        batch: shape[0],
        len: shape[1],
        channels: shape[2],
        groups,
        epsilon,
        slope: slope as f32,
    }
}

fn forward_on<B: HostBuffers>(
    x: &FloatTensor<B>,
    gamma: &FloatTensor<B>,
    beta: &FloatTensor<B>,
    groups: usize,
    epsilon: f64,
    slope: f64,
) -> (FloatTensor<B>, Stats, Layout) {
    let (y, stats, layout) = B::with_values(x, |shape, x| {
        let layout = layout_of(shape, groups, epsilon, slope);
        B::with_values(gamma, |_, gamma| {
            B::with_values(beta, |_, beta| {
                let (y, stats) = forward_host(x, gamma, beta, &layout);
                (y, stats, layout)
            })
        })
    });
    let shape = vec![layout.batch, layout.len, layout.channels];
    (B::from_values(y, shape), stats, layout)
}

macro_rules! host_impl {
    ($backend:ty) => {
        impl FusedGroupNormBackend for $backend {
            fn group_norm_leaky(
                x: FloatTensor<Self>,
                gamma: FloatTensor<Self>,
                beta: FloatTensor<Self>,
                groups: usize,
                epsilon: f64,
                slope: f64,
            ) -> FloatTensor<Self> {
                forward_on::<Self>(&x, &gamma, &beta, groups, epsilon, slope).0
            }
        }
    };
}

host_impl!(Flex);
host_impl!(NdArray);

/// The op's node: its input, γ, β, the statistics and the layout.
#[derive(Debug)]
struct GroupNormBackward;

type SavedGroupNorm<B> = (
    FloatTensor<B>,
    FloatTensor<B>,
    FloatTensor<B>,
    Arc<Stats>,
    Layout,
);

impl<B: HostBuffers> Backward<B, 3> for GroupNormBackward {
    type State = SavedGroupNorm<B>;

    fn backward(self, ops: Ops<Self::State, 3>, grads: &mut Gradients, _: &mut Checkpointer) {
        let (x, gamma, beta, stats, layout) = ops.state;
        let grad = grads.consume::<B>(&ops.node);
        let values = |t: &FloatTensor<B>| B::with_values(t, |_, v| v.to_vec());
        let (gamma, beta) = (values(&gamma), values(&beta));
        let (d_x, d_gamma, d_beta) = B::with_values(&x, |_, x| {
            B::with_values(&grad, |_, g| {
                backward_host(g, x, &gamma, &beta, &stats, &layout)
            })
        });
        let shape = vec![layout.batch, layout.len, layout.channels];
        let c = layout.channels;
        let [node_x, node_gamma, node_beta] = ops.parents;
        let outputs = [
            (node_x, d_x, shape),
            (node_gamma, d_gamma, vec![c]),
            (node_beta, d_beta, vec![c]),
        ];
        for (node, g, shape) in outputs {
            if let Some(node) = node {
                grads.register::<B>(node.id, B::from_values(g, shape));
            }
        }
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
        match GroupNormBackward
            .prepare::<C>([x.node(), gamma.node(), beta.node()])
            .compute_bound()
            .stateful()
        {
            OpsKind::Tracked(prep) => {
                let saved = (
                    x.into_primitive(),
                    gamma.into_primitive(),
                    beta.into_primitive(),
                    Arc::new(stats),
                    layout,
                );
                prep.finish(saved, y)
            }
            OpsKind::UnTracked(prep) => prep.finish(y),
        }
    }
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
                crate::model::assert_close_relative(ours.clone(), reference.clone(), 1e-4);

                let g_ours = (ours * w.clone()).sum().backward();
                let g_ref = (reference * w).sum().backward();
                crate::model::assert_close_relative(
                    x.grad(&g_ours).unwrap(),
                    x.grad(&g_ref).unwrap(),
                    1e-3,
                );
                crate::model::assert_close_relative(
                    gamma.grad(&g_ours).unwrap(),
                    gamma.grad(&g_ref).unwrap(),
                    1e-4,
                );
                crate::model::assert_close_relative(
                    beta.grad(&g_ours).unwrap(),
                    beta.grad(&g_ref).unwrap(),
                    1e-4,
                );
            }
        }
    }
}
