//! GroupNorm with its LeakyReLU: the forward pass on the host buffers, as NdArray and Flex run it.

// Burn 0.22 marks ndarray deprecated in favour of flex; the user asked for ndarray, so both get the op.
#![allow(deprecated)]

use super::*;
use crate::ops::host::{HostBuffers, PARALLEL_MIN};
use crate::parallel::wide;
use burn::backend::tensor::FloatTensor;
use burn::backend::{Flex, NdArray};
use rayon::prelude::*;

/// What a call is over: shapes and constants.
#[derive(Debug, Clone, Copy)]
pub(super) struct Layout {
    pub(super) batch: usize,
    pub(super) len: usize,
    pub(super) channels: usize,
    pub(super) groups: usize,
    pub(super) epsilon: f64,
    pub(super) slope: f32,
}

impl Layout {
    pub(super) fn group_size(&self) -> usize {
        self.channels / self.groups.max(1)
    }
    /// Values normalised together: L · C / G.
    pub(super) fn count(&self) -> f64 {
        (self.len * self.group_size()).max(1) as f64
    }
    pub(super) fn sample(&self) -> usize {
        self.len * self.channels
    }
}

/// Per-sample group statistics, expanded to each channel of its group: mean and 1/σ, [batch · C] each.
#[derive(Debug, Clone)]
pub(super) struct Stats {
    pub(super) mean: Vec<f32>,
    pub(super) inv_std: Vec<f32>,
}

/// One sample's group mean and 1/σ, expanded per channel. Two passes (the mean, then the squared deviations
/// from it), each a sum over every group's contiguous run of channels in every row: register sums in f32 within
/// a run, f64 across runs.
pub(super) fn sample_stats(x: &[f32], layout: &Layout) -> (Vec<f32>, Vec<f32>) {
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
pub(super) fn group_sums<const SQUARED: bool>(
    x: &[f32],
    layout: &Layout,
    centre: &[f32],
) -> Vec<f64> {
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
pub(super) fn each_sample<T: Send>(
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
pub(super) fn affine(
    mean: &[f32],
    inv_std: &[f32],
    gamma: &[f32],
    beta: &[f32],
) -> (Vec<f32>, Vec<f32>) {
    let scale: Vec<f32> = inv_std.iter().zip(gamma).map(|(s, g)| s * g).collect();
    let shift = (0..scale.len())
        .map(|j| beta[j] - mean[j] * scale[j])
        .collect();
    (scale, shift)
}

pub(super) fn forward_host(
    x: &[f32],
    gamma: &[f32],
    beta: &[f32],
    layout: &Layout,
) -> (Vec<f32>, Stats) {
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

pub(super) fn layout_of(shape: &[usize], groups: usize, epsilon: f64, slope: f64) -> Layout {
    Layout {
        batch: shape[0],
        len: shape[1],
        channels: shape[2],
        groups,
        epsilon,
        slope: slope as f32,
    }
}

pub(super) fn forward_on<B: HostBuffers>(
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
