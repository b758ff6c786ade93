//! Chamfer distance, the one implementation used by the dVAE loss and by chamfer part pooling.

use burn::prelude::*;

/// Squared distances between every point of `a` and every point of `b`.
///
/// # Shapes
/// `a`: [batch, P, 3], `b`: [batch, Q, 3]; returns [batch, P, Q].
pub fn pairwise_sq_distances(a: Tensor<3>, b: Tensor<3>) -> Tensor<3> {
    let [batch, _, dims] = a.dims();
    let q = b.dims()[1];
    // Explicit differences, not |a|² + |b|² − 2a·b: that form cancels badly and leaves identical sets apart.
    // One coordinate at a time: three [batch, P, Q] broadcasts instead of a [batch, P, Q, 3] tensor reduced over
    // its last axis, the same sums and 2 to 4 times faster on both backends, forward and backward.
    (0..dims)
        .map(|c| {
            let a = a.clone().narrow(2, c, 1); // [batch, P, 1]
            let b = b.clone().narrow(2, c, 1).reshape([batch, 1, q]);
            (a - b).powi_scalar(2)
        })
        .reduce(|sum, d| sum + d)
        .expect("points have at least one coordinate")
}

/// For each point of `a` the squared distance to its nearest point of `b`, and the same from `b` to `a`.
///
/// # Shapes
/// `a`: [batch, P, 3], `b`: [batch, Q, 3]; returns ([batch, P], [batch, Q]).
pub fn nearest_sq_distances(a: Tensor<3>, b: Tensor<3>) -> (Tensor<2>, Tensor<2>) {
    let d = pairwise_sq_distances(a, b);
    let a_to_b = d.clone().min_dim(2).squeeze_dim(2);
    let b_to_a = d.min_dim(1).squeeze_dim(1);
    (a_to_b, b_to_a)
}

/// Chamfer-L1 as Point-BERT defines it: the mean of the two directions' mean Euclidean nearest distances.
///
/// # Shapes
/// `a`: [batch, P, 3], `b`: [batch, Q, 3]; returns [batch].
pub fn chamfer_l1(a: Tensor<3>, b: Tensor<3>) -> Tensor<1> {
    let (ab, ba) = nearest_sq_distances(a, b);
    // The clamp keeps the square root's gradient finite where a point sits exactly on its neighbour.
    let ab = ab.clamp_min(1e-12).sqrt().mean_dim(1).squeeze_dim(1);
    let ba = ba.clamp_min(1e-12).sqrt().mean_dim(1).squeeze_dim(1);
    (ab + ba) / 2.0
}

/// Chamfer-L2: the sum of the two directions' mean squared nearest distances.
///
/// # Shapes
/// `a`: [batch, P, 3], `b`: [batch, Q, 3]; returns [batch].
pub fn chamfer_l2(a: Tensor<3>, b: Tensor<3>) -> Tensor<1> {
    let (ab, ba) = nearest_sq_distances(a, b);
    ab.mean_dim(1).squeeze_dim(1) + ba.mean_dim(1).squeeze_dim(1)
}
