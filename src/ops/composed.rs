//! Every op of [`super`] in Burn's own tensor ops: what a backend without host buffers (wgpu, CUDA) runs, and
//! the reference each fused op's tests hold it to.
//!
//! Each function computes what its op's doc says, with autodiff's own gradients; the fused ops differ from
//! these by rounding only. The choice between them is made per call by the tensors' backend
//! ([`super::host_ops`]), never by a setting.

use std::sync::Arc;

use burn::prelude::*;
use burn::tensor::IndexingUpdateOp;
use burn::tensor::activation::{leaky_relu, relu, softmax};

use super::message::EdgeList;

/// `x` [m, k] · `weight` [k, n] + `bias` [n].
pub fn affine_rows(x: Tensor<2>, weight: Tensor<2>, bias: Option<Tensor<1>>) -> Tensor<2> {
    let n = weight.dims()[1];
    let product = x.matmul(weight);
    match bias {
        Some(bias) => product + bias.reshape([1, n]),
        None => product,
    }
}

/// BatchNorm with batch statistics (biased variance), scaled and shifted, then ReLU when `relu`: (output,
/// mean, variance). The statistics feed the running averages and take no gradient, as the fused op's.
pub fn batch_norm_train(
    x: Tensor<2>,
    gamma: Tensor<1>,
    beta: Tensor<1>,
    epsilon: f64,
    act: bool,
) -> (Tensor<2>, Tensor<1>, Tensor<1>) {
    let c = x.dims()[1];
    let mean = x.clone().mean_dim(0);
    let centred = x - mean.clone();
    let variance = centred.clone().powi_scalar(2).mean_dim(0);
    let y = centred / (variance.clone() + epsilon).sqrt() * gamma.reshape([1, c])
        + beta.reshape([1, c]);
    let y = if act { relu(y) } else { y };
    (
        y,
        mean.reshape([c]).detach(),
        variance.reshape([c]).detach(),
    )
}

/// GroupNorm of `x` ([batch, L, C]) over `groups` groups of channels per sample, scaled, shifted, then
/// LeakyReLU with `slope`.
pub fn group_norm_leaky(
    x: Tensor<3>,
    gamma: Tensor<1>,
    beta: Tensor<1>,
    groups: usize,
    epsilon: f64,
    slope: f64,
) -> Tensor<3> {
    let [batch, len, channels] = x.dims();
    let x = x.reshape([batch, len, groups, channels / groups]);
    let mean = x.clone().mean_dim(3).mean_dim(1);
    let centred = x - mean;
    let variance = centred.clone().powi_scalar(2).mean_dim(3).mean_dim(1);
    let normalised = (centred / (variance + epsilon).sqrt()).reshape([batch, len, channels]);
    let y = normalised * gamma.reshape([1, 1, channels]) + beta.reshape([1, 1, channels]);
    if slope == 1.0 {
        y
    } else {
        leaky_relu(y, slope)
    }
}

/// The maximum of `x` ([rows, M, C]) over its middle axis: [rows, C].
pub fn max_over_middle(x: Tensor<3>) -> Tensor<2> {
    let [rows, _, c] = x.dims();
    x.max_dim(1).reshape([rows, c])
}

/// The edge list's sources and targets as index tensors on `device`.
fn endpoints(edges: &EdgeList, device: &Device) -> (Tensor<1, Int>, Tensor<1, Int>) {
    let index = |nodes: &[usize]| {
        let values: Vec<i64> = nodes.iter().map(|&n| n as i64).collect();
        Tensor::<1, Int>::from_data(TensorData::new(values, [nodes.len()]), device)
    };
    (index(&edges.sources), index(&edges.targets))
}

/// Per node, the sum (or mean) over its incoming edges (j → i) of ReLU(`x`_j + `w`_ji); `w` may be one row
/// shared by every edge.
pub fn relu_message_sum(
    x: Tensor<2>,
    w: Tensor<2>,
    edges: &Arc<EdgeList>,
    mean: bool,
) -> Tensor<2> {
    let device = x.device();
    let [nodes, d] = x.dims();
    let (sources, targets) = endpoints(edges, &device);
    let messages = relu(x.select(0, sources) + w);
    let sums = Tensor::<2>::zeros([nodes, d], &device).select_assign(
        0,
        targets,
        messages,
        IndexingUpdateOp::Add,
    );
    if !mean {
        return sums;
    }
    let weights: Vec<f32> = (0..nodes).map(|t| edges.weight(t, true)).collect();
    sums * Tensor::<1>::from_data(TensorData::new(weights, [nodes]), &device).reshape([nodes, 1])
}

/// W·[x_i, x_j, f_e] + b for every edge e = (i, j).
pub fn pair_linear(
    x: Tensor<2>,
    f: Tensor<2>,
    weight: Tensor<2>,
    bias: Tensor<1>,
    edges: &Arc<EdgeList>,
) -> Tensor<2> {
    let (sources, targets) = endpoints(edges, &x.device());
    let rows = Tensor::cat(
        vec![x.clone().select(0, sources), x.select(0, targets), f],
        1,
    );
    affine_rows(rows, weight, Some(bias))
}

/// Squared distances from each point of `a` ([batch, P, 3]) to its nearest of `b` ([batch, Q, 3]) and back,
/// from the whole [batch, P, Q] distance tensor, as explicit differences (|a|² + |b|² − 2a·b cancels badly).
pub fn nearest_sq_distances_both(a: Tensor<3>, b: Tensor<3>) -> (Tensor<2>, Tensor<2>) {
    let [batch, _, dims] = a.dims();
    let q = b.dims()[1];
    let d = (0..dims)
        .map(|c| {
            let a = a.clone().narrow(2, c, 1);
            let b = b.clone().narrow(2, c, 1).reshape([batch, 1, q]);
            (a - b).powi_scalar(2)
        })
        .reduce(|sum, d| sum + d)
        .expect("points have at least one coordinate");
    (
        d.clone().min_dim(2).squeeze_dim(2),
        d.min_dim(1).squeeze_dim(1),
    )
}

/// softmax(`x` / τ) over the last axis.
pub fn softmax_last(x: Tensor<3>, temperature: f64) -> Tensor<3> {
    softmax(x / temperature, 2)
}

/// softmax((`x` + g) / τ) over the last axis, g = −ln(−ln u) from `uniform`, which takes no gradient.
pub fn gumbel_softmax_last(x: Tensor<3>, uniform: Tensor<3>, temperature: f64) -> Tensor<3> {
    let gumbel = uniform.detach().log().neg().log().neg();
    softmax((x + gumbel) / temperature, 2)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::device::DeviceChoice;
    use burn::tensor::Distribution;

    /// Inputs of `shapes` (2-D; an op that takes 3-D ones reshapes them), fused against composed: the outputs,
    /// and every input's gradient under a weighting of the outputs, agree within `tolerance` of their size.
    fn agree(
        shapes: &[[usize; 2]],
        fused: impl Fn(&[Tensor<2>]) -> Tensor<2>,
        composed: impl Fn(&[Tensor<2>]) -> Tensor<2>,
        tolerance: f32,
    ) {
        let device = DeviceChoice::Ndarray.device().autodiff();
        let inputs: Vec<Tensor<2>> = shapes
            .iter()
            .map(|&s| Tensor::random(s, Distribution::Normal(0.5, 1.0), &device).require_grad())
            .collect();
        let (ours, reference) = (fused(&inputs), composed(&inputs));
        let weights = Tensor::<2>::random(ours.dims(), Distribution::Normal(0.0, 1.0), &device);
        crate::ops::assert_close_relative(ours.clone(), reference.clone(), tolerance);
        let g_ours = (ours * weights.clone()).sum().backward();
        let g_reference = (reference * weights).sum().backward();
        for x in &inputs {
            match (x.grad(&g_ours), x.grad(&g_reference)) {
                (Some(a), Some(b)) => crate::ops::assert_close_relative(a, b, tolerance),
                (a, b) => assert_eq!(a.is_some(), b.is_some(), "a gradient only one form has"),
            }
        }
    }

    fn edges(device: &Device) -> Arc<EdgeList> {
        let index =
            Tensor::<2, Int>::from_ints([[0, 1, 2, 0, 4, 4, 2], [1, 0, 0, 2, 1, 0, 4]], device);
        Arc::new(EdgeList::new(&index, 5))
    }

    #[test]
    fn linear_and_pair_linear() {
        agree(
            &[[9, 4], [4, 3], [1, 3]],
            |t| {
                super::super::affine_rows(
                    t[0].clone(),
                    t[1].clone(),
                    Some(t[2].clone().reshape([3])),
                )
            },
            |t| affine_rows(t[0].clone(), t[1].clone(), Some(t[2].clone().reshape([3]))),
            1e-5,
        );
        let device = DeviceChoice::Ndarray.device();
        let e = edges(&device);
        let run =
            |f: fn(Tensor<2>, Tensor<2>, Tensor<2>, Tensor<1>, &Arc<EdgeList>) -> Tensor<2>| {
                let e = e.clone();
                move |t: &[Tensor<2>]| {
                    f(
                        t[0].clone(),
                        t[1].clone(),
                        t[2].clone(),
                        t[3].clone().reshape([6]),
                        &e,
                    )
                }
            };
        agree(
            &[[5, 4], [7, 2], [10, 6], [1, 6]],
            run(super::super::pair_linear),
            run(pair_linear),
            1e-5,
        );
    }

    #[test]
    fn messages_by_sum_by_mean_and_with_a_shared_row() {
        let device = DeviceChoice::Ndarray.device();
        let e = edges(&device);
        for (mean, w_rows) in [(false, 7), (true, 7), (true, 1)] {
            let run = |f: fn(Tensor<2>, Tensor<2>, &Arc<EdgeList>, bool) -> Tensor<2>| {
                let e = e.clone();
                move |t: &[Tensor<2>]| f(t[0].clone(), t[1].clone(), &e, mean)
            };
            agree(
                &[[5, 6], [w_rows, 6]],
                run(super::super::relu_message_sum),
                run(relu_message_sum),
                1e-5,
            );
        }
    }

    #[test]
    fn norms_pooling_and_softmax() {
        agree(
            &[[40, 6], [1, 6], [1, 6]],
            |t| {
                let (y, mean, variance) = super::super::batch_norm_train(
                    t[0].clone(),
                    t[1].clone().reshape([6]),
                    t[2].clone().reshape([6]),
                    1e-5,
                    true,
                );
                Tensor::cat(vec![y, mean.reshape([1, 6]), variance.reshape([1, 6])], 0)
            },
            |t| {
                let (y, mean, variance) = batch_norm_train(
                    t[0].clone(),
                    t[1].clone().reshape([6]),
                    t[2].clone().reshape([6]),
                    1e-5,
                    true,
                );
                Tensor::cat(vec![y, mean.reshape([1, 6]), variance.reshape([1, 6])], 0)
            },
            1e-4,
        );
        for slope in [0.2, 1.0] {
            let run = |f: fn(Tensor<3>, Tensor<1>, Tensor<1>, usize, f64, f64) -> Tensor<3>| {
                move |t: &[Tensor<2>]| {
                    f(
                        t[0].clone().reshape([2, 10, 8]),
                        t[1].clone().reshape([8]),
                        t[2].clone().reshape([8]),
                        4,
                        1e-5,
                        slope,
                    )
                    .reshape([20, 8])
                }
            };
            agree(
                &[[20, 8], [1, 8], [1, 8]],
                run(super::super::group_norm_leaky),
                run(group_norm_leaky),
                1e-3,
            );
        }
        agree(
            &[[24, 5]],
            |t| super::super::max_over_middle(t[0].clone().reshape([3, 8, 5])),
            |t| max_over_middle(t[0].clone().reshape([3, 8, 5])),
            1e-6,
        );
        for temperature in [1.0, 0.25] {
            agree(
                &[[6, 9]],
                |t| {
                    super::super::softmax_last(t[0].clone().reshape([2, 3, 9]), temperature)
                        .reshape([6, 9])
                },
                |t| softmax_last(t[0].clone().reshape([2, 3, 9]), temperature).reshape([6, 9]),
                1e-5,
            );
            let device = DeviceChoice::Ndarray.device().autodiff();
            let u = Tensor::<3>::random([2, 3, 9], Distribution::Uniform(1e-6, 1.0), &device);
            agree(
                &[[6, 9]],
                |t| {
                    super::super::gumbel_softmax_last(
                        t[0].clone().reshape([2, 3, 9]),
                        u.clone(),
                        temperature,
                    )
                    .reshape([6, 9])
                },
                |t| {
                    gumbel_softmax_last(t[0].clone().reshape([2, 3, 9]), u.clone(), temperature)
                        .reshape([6, 9])
                },
                1e-4,
            );
        }
    }

    #[test]
    fn nearest_distances_both_ways() {
        let run = |f: fn(Tensor<3>, Tensor<3>) -> (Tensor<2>, Tensor<2>)| {
            move |t: &[Tensor<2>]| {
                let (ab, ba) = f(
                    t[0].clone().reshape([2, 6, 3]),
                    t[1].clone().reshape([2, 9, 3]),
                );
                Tensor::cat(vec![ab, ba], 1)
            }
        };
        agree(
            &[[12, 3], [18, 3]],
            run(super::super::nearest_sq_distances_both),
            run(nearest_sq_distances_both),
            1e-5,
        );
    }

    /// The CPU backends run the fused ops; the routing sees through autodiff.
    #[test]
    fn the_cpu_backends_have_host_ops() {
        for choice in [DeviceChoice::Ndarray, DeviceChoice::Flex] {
            assert!(super::super::host_ops(&choice.device()));
            assert!(super::super::host_ops(&choice.device().autodiff()));
        }
    }
}
