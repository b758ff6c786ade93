//! The squared distance from each point to its nearest point of the other set, both ways, as one backend op with
//! its own backward: the dVAE loss's Chamfer terms.
//!
//! Composed, it was a read of both clouds into new host vectors (ndarray built them element by element), two
//! row gathers (ndarray's `select` appends row by row), a difference, a square and a sum, with a scatter-add for
//! each gather in backward: about a tenth of an ndarray `dvae_train` step. Here forward reads the buffers in
//! place and writes the distances; backward writes each pair's two gradient rows. The gradient is the
//! minimum's: it reaches each point and its nearest one only.

// Burn 0.22 marks ndarray deprecated in favour of flex; the user asked for ndarray, so both get the op.
#![allow(deprecated)]

use burn::backend::tensor::FloatTensor;
use burn::backend::{Backend, Dispatch, backend_extension};
use burn::prelude::*;

mod backward;
mod forward;

#[backend_extension(NdArray, Flex, Autodiff)]
pub trait FusedNearestBackend: Backend {
    /// For `a` [batch, P, 3] and `b` [batch, Q, 3], with P and Q above 0: [batch, P + Q], each row the squared
    /// distances from cloud k's points of `a` to their nearest of `b`, then from its points of `b` to `a`.
    fn nearest_sq_distances(a: FloatTensor<Self>, b: FloatTensor<Self>) -> FloatTensor<Self>;
}

/// [`FusedNearestBackend::nearest_sq_distances`] on tensors, split into its two directions: `a` [batch, P, 3]
/// and `b` [batch, Q, 3], P and Q above 0, to ([batch, P], [batch, Q]).
pub fn nearest_sq_distances_both(a: Tensor<3>, b: Tensor<3>) -> (Tensor<2>, Tensor<2>) {
    if !super::host_ops(&a.device()) {
        return super::composed::nearest_sq_distances_both(a, b);
    }
    let p = a.dims()[1];
    let q = b.dims()[1];
    let both: Tensor<2> =
        Tensor::from_dispatch(<Dispatch as FusedNearestBackend>::nearest_sq_distances(
            a.into_dispatch(),
            b.into_dispatch(),
        ));
    (both.clone().narrow(1, 0, p), both.narrow(1, p, q))
}
