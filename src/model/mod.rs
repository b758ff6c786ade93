//! Burn modules: the Point-BERT tokenizer, chamfer part pooling, and the shared Chamfer distance.

pub mod asdf;
pub mod chamfer;
pub mod dvae;
pub mod edge_update;
pub mod fused_group_norm;
pub mod fused_linear;
pub mod fused_message;
pub mod fused_nearest;
pub mod fused_norm;
pub mod fused_pair_linear;
pub mod fused_pool;
pub mod fused_softmax;
pub mod gine;
pub mod helper;
pub mod host;
pub mod loss;
pub mod mpnn;
pub mod norm;
pub mod pooling;

/// Asserts that two tensors hold the same shape and values within `tolerance`: the unit tests' check that a
/// rewritten layer computes what the plain one does.
#[cfg(test)]
pub(crate) fn assert_close<const D: usize>(
    a: burn::prelude::Tensor<D>,
    b: burn::prelude::Tensor<D>,
    tolerance: f32,
) {
    assert_eq!(a.dims(), b.dims());
    let a: Vec<f32> = a.into_data().try_to_vec_as().unwrap();
    let b: Vec<f32> = b.into_data().try_to_vec_as().unwrap();
    for (a, b) in a.iter().zip(&b) {
        assert!((a - b).abs() < tolerance, "{a} vs {b}");
    }
}

/// As [`assert_close`], within `relative` of each reference value's magnitude (1 + |b|): for sums over many rows,
/// which the reference adds in f32.
#[cfg(test)]
pub(crate) fn assert_close_relative<const D: usize>(
    ours: burn::prelude::Tensor<D>,
    reference: burn::prelude::Tensor<D>,
    relative: f32,
) {
    assert_eq!(ours.dims(), reference.dims());
    let ours: Vec<f32> = ours.into_data().try_to_vec_as().unwrap();
    let reference: Vec<f32> = reference.into_data().try_to_vec_as().unwrap();
    for (a, b) in ours.iter().zip(&reference) {
        assert!((a - b).abs() <= relative * (1.0 + b.abs()), "{a} vs {b}");
    }
}
