//! BatchNorm and GroupNorm over channels-last rows, the layout every network here uses.
//!
//! Burn's modules take channels-first input, so rows had to be transposed into them and back, and its BatchNorm
//! in training transposes again to take its statistics; each copy is differentiated too. Here the statistics are
//! means over the rows as they lie. Same modules, same records, same maths. BatchNorm in training is one op with
//! its own backward ([`crate::ops::batch_norm`]), and takes the ReLU that follows it when there is one; measured on
//! flex, forward plus backward with ReLU: [65536, 64] 50 → 17 ms, [384, 128] 0.20 → 0.12 ms.

use burn::nn::{BatchNorm, GroupNorm};
use burn::prelude::*;

use crate::ops::batch_norm::batch_norm_train;
use crate::ops::group_norm::group_norm_leaky;

/// `norm` applied to `x` ([rows, C]); returns [rows, C].
pub fn batch_norm_rows(norm: &BatchNorm, x: Tensor<2>) -> Tensor<2> {
    normalise(norm, x, false)
}

/// ReLU(`norm`(`x`)), in training one op with [`batch_norm_rows`]: its backward masks the gradient itself.
pub fn batch_norm_relu_rows(norm: &BatchNorm, x: Tensor<2>) -> Tensor<2> {
    normalise(norm, x, true)
}

fn normalise(norm: &BatchNorm, x: Tensor<2>, relu: bool) -> Tensor<2> {
    if !(x.device().is_autodiff() && norm.training.is_enabled()) {
        let y = norm.forward(x);
        return if relu {
            burn::tensor::activation::relu(y)
        } else {
            y
        };
    }
    let (output, mean, variance) =
        batch_norm_train(x, norm.gamma.val(), norm.beta.val(), norm.epsilon, relu);
    let device = output.device();
    let momentum = norm.momentum;
    let update = |state: &burn::module::RunningState<Tensor<1>>, batch: Tensor<1>| {
        let running = state.value_sync().to_device(&device);
        state.update((running * (1.0 - momentum) + batch.detach() * momentum).detach());
    };
    update(&norm.running_mean, mean);
    update(&norm.running_var, variance);
    output
}

/// Whether `norm` normalises with its running statistics on `device`, as [`batch_norm_rows`] then does: outside
/// autodiff, or with the module set to inference.
pub fn uses_running_statistics(norm: &BatchNorm, device: &Device) -> bool {
    !(device.is_autodiff() && norm.training.is_enabled())
}

/// A Linear (`weight` [k, C], `bias` [C]) followed by `norm` with its running statistics, as one Linear:
/// W·diag(s) and b·s + t, with s = γ/√(σ² + ε) and t = β − μ·s. At inference that removes BatchNorm's four
/// passes over the rows, each a new [rows, C] tensor: on the candidate pairs of a 128-part object, 16,256 rows.
pub fn fold_batch_norm(
    weight: Tensor<2>,
    bias: Option<Tensor<1>>,
    norm: &BatchNorm,
) -> (Tensor<2>, Tensor<1>) {
    let device = weight.device();
    let mean = norm.running_mean.value().to_device(&device);
    let variance = norm.running_var.value().to_device(&device);
    let scale = norm.gamma.val() / (variance + norm.epsilon).sqrt();
    let shift = norm.beta.val() - mean * scale.clone();
    let channels = scale.dims()[0];
    let bias = match bias {
        Some(bias) => bias * scale.clone() + shift,
        None => shift,
    };
    (weight * scale.reshape([1, channels]), bias)
}

/// LeakyReLU(`norm`(`x`)) with `slope`, one op ([`crate::ops::group_norm`]) where `norm` is affine, as every
/// GroupNorm here is.
pub fn group_norm_leaky_rows(norm: &GroupNorm, x: Tensor<3>, slope: f64) -> Tensor<3> {
    match (&norm.gamma, &norm.beta) {
        (Some(gamma), Some(beta)) if norm.affine => group_norm_leaky(
            x,
            gamma.val(),
            beta.val(),
            norm.num_groups,
            norm.epsilon,
            slope,
        ),
        _ => {
            // LeakyReLU as (1 − a) · ReLU(x) + a · x, which differentiates faster than Burn's masked select.
            let y = group_norm_rows(norm, x);
            burn::tensor::activation::relu(y.clone()) * (1.0 - slope) + y * slope
        }
    }
}

/// `norm` applied per sample to `x` ([batch, L, C]), as Burn's GroupNorm on [batch, C, L]; returns the same shape.
pub fn group_norm_rows(norm: &GroupNorm, x: Tensor<3>) -> Tensor<3> {
    let [batch, len, channels] = x.dims();
    let groups = norm.num_groups;
    let x = x.reshape([batch, len, groups, channels / groups]);
    let mean = x.clone().mean_dim(3).mean_dim(1); // [batch, 1, G, 1]
    let centred = x - mean;
    let variance = centred.clone().powi_scalar(2).mean_dim(3).mean_dim(1);
    let normalised = (centred / (variance + norm.epsilon).sqrt()).reshape([batch, len, channels]);
    match (&norm.gamma, &norm.beta) {
        (Some(gamma), Some(beta)) if norm.affine => {
            normalised * gamma.val().reshape([1, 1, channels])
                + beta.val().reshape([1, 1, channels])
        }
        _ => normalised,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::nn::{BatchNormConfig, GroupNormConfig};
    use burn::tensor::Distribution;

    fn close(a: Tensor<2>, b: Tensor<2>) {
        crate::ops::assert_close(a, b, 1e-4);
    }

    #[test]
    fn rows_batch_norm_is_burns_in_training_and_in_inference() {
        let device = crate::device::DeviceChoice::Ndarray.device().autodiff();
        let ours = BatchNormConfig::new(5).init(&device);
        let burns = BatchNormConfig::new(5).init(&device);
        let x = Tensor::<2>::random([9, 5], Distribution::Normal(2.0, 3.0), &device).require_grad();
        close(batch_norm_rows(&ours, x.clone()), burns.forward(x.clone()));
        // The running statistics moved the same way: inference outputs agree.
        let plain = x.clone().without_autodiff();
        close(
            batch_norm_rows(&ours.valid(), plain.clone()),
            burns.valid().forward(plain),
        );
        // And so do the input gradients.
        let g_ours = x.grad(
            &batch_norm_rows(&ours, x.clone())
                .powi_scalar(3)
                .sum()
                .backward(),
        );
        let g_burn = x.grad(&burns.forward(x.clone()).powi_scalar(3).sum().backward());
        close(g_ours.unwrap(), g_burn.unwrap());
    }

    #[test]
    fn rows_group_norm_is_burns_on_the_transpose() {
        let device = crate::device::DeviceChoice::Ndarray.device();
        let norm = GroupNormConfig::new(2, 6).init(&device);
        let x = Tensor::<3>::random([3, 7, 6], Distribution::Normal(1.0, 2.0), &device);
        let burns = norm.forward(x.clone().swap_dims(1, 2)).swap_dims(1, 2);
        close(
            group_norm_rows(&norm, x).reshape([21, 6]),
            burns.reshape([21, 6]),
        );
    }
}
