//! The CPU fast paths: what makes the paper's modules fast on the ndarray and flex backends, apart from the modules
//! themselves.
//!
//! - Backend-extension ops, one folder each, laid out as Burn's custom-kernel examples are: `mod.rs` declares the
//!   op (the extension trait), the tensor-level function the model calls, and the test that holds it to the same
//!   computation in plain tensor ops; `forward.rs` is the host pass the CPU backends run; `backward.rs` the
//!   autodiff node and its host pass.
//! - [`host`]: borrowed access to the CPU backends' f32 buffers, which every op reads and writes through.
//! - [`product`]: the host matrix products (gemm), and [`helper_thread`], the spinning second thread that takes
//!   half of a small one.
//! - [`autodiff`]: recording an op in the autodiff graph and registering its gradients, shared by every op.
//! - [`adam`]: Adam as one pass over each parameter.
//! - [`composed`]: every op in Burn's tensor ops, for the backends without host buffers (wgpu, CUDA), and the
//!   reference each op is tested against. [`host_ops`] picks between them by the tensors' backend.
//!
//! The model reaches this module only through the functions re-exported here.

pub mod adam;
pub mod autodiff;
pub mod batch_norm;
pub mod composed;
pub mod group_norm;
pub mod helper_thread;
pub mod host;
pub mod linear;
pub mod max_pool;
pub mod message;
pub mod nearest;
pub mod pair_linear;
pub mod product;
pub mod softmax;

pub use adam::{FusedAdam, adam_optimizer};
pub use batch_norm::batch_norm_train;
pub use group_norm::group_norm_leaky;
pub use host::host_ops;
pub use linear::{affine_rows, linear_rows};
pub use max_pool::max_over_middle;
pub use message::{EdgeList, relu_message_sum};
pub use nearest::nearest_sq_distances_both;
pub use pair_linear::pair_linear;
pub use softmax::{gumbel_softmax_last, softmax_last};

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
