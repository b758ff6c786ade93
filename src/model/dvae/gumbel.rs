//! Gumbel-softmax over the codebook: soft samples in training, hard one-hot ones (straight-through) on request.

use burn::prelude::*;
use burn::tensor::Distribution;

use crate::ops::softmax::gumbel_softmax_last;

/// softmax((logits + g) / τ) over the last dimension, g ~ Gumbel(0, 1). With `hard`, the forward value is the
/// one-hot argmax and the gradient is the soft sample's.
///
/// # Shapes
/// `logits`: [batch, G, num_tokens]; returns the same.
pub fn gumbel_softmax(logits: Tensor<3>, temperature: f64, hard: bool) -> Tensor<3> {
    let u = logits.random_like(Distribution::Uniform(1e-10, 1.0));
    gumbel_softmax_with(logits, u, temperature, hard)
}

/// [`gumbel_softmax`] with its noise from `uniform` ([batch, G, num_tokens], in (0, 1]): the same samples on
/// any backend, whose random streams differ.
pub fn gumbel_softmax_with(
    logits: Tensor<3>,
    uniform: Tensor<3>,
    temperature: f64,
    hard: bool,
) -> Tensor<3> {
    let soft = gumbel_softmax_last(logits, uniform, temperature);
    if !hard {
        return soft;
    }
    let one_hot = one_hot_argmax(soft.clone());
    one_hot - soft.clone().detach() + soft
}

/// The one-hot of the last dimension's argmax.
///
/// # Shapes
/// `x`: [batch, G, N]; returns the same.
pub fn one_hot_argmax(x: Tensor<3>) -> Tensor<3> {
    let [b, g, n] = x.dims();
    x.argmax(2)
        .reshape([b * g])
        .one_hot::<2>(n)
        .reshape([b, g, n])
        .float()
}

/// Point-BERT's cosine schedule from `start` to `end` as `progress` goes from 0 to 1.
pub fn cosine_schedule(start: f64, end: f64, progress: f64) -> f64 {
    let p = progress.clamp(0.0, 1.0);
    end + 0.5 * (start - end) * (1.0 + (std::f64::consts::PI * p).cos())
}
