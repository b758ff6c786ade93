//! Chamfer distance, the one implementation used by the dVAE loss and by chamfer part pooling.

use burn::prelude::*;

use crate::ops::nearest::nearest_sq_distances_both;

/// For each point of `a` the squared distance to its nearest point of `b`, and the same from `b` to `a`.
///
/// Which point is nearest needs no gradient, so it is found on the host, and the distances to those points are
/// taken there too, as explicit differences, in one op with its own backward
/// ([`crate::ops::nearest`]). The gradient is the minimum's: it reaches each point and its nearest one only.
/// The [batch, P, Q] distance tensors, and their backward, are never built.
///
/// # Shapes
/// `a`: [batch, P, 3], `b`: [batch, Q, 3]; returns ([batch, P], [batch, Q]).
pub fn nearest_sq_distances(a: Tensor<3>, b: Tensor<3>) -> (Tensor<2>, Tensor<2>) {
    let [batch, p, _] = a.dims();
    let q = b.dims()[1];
    if p == 0 || q == 0 {
        // Nothing to be near: every point of the other set is infinitely far, and nothing panics.
        let device = a.device();
        let far = |n: usize| Tensor::full([batch, n], f32::INFINITY, &device);
        return (far(p), far(q));
    }
    nearest_sq_distances_both(a, b)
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

#[cfg(test)]
mod tests {
    use super::*;
    use burn::tensor::Distribution;

    /// A diverged reconstruction (a NaN point) gives a NaN loss for its cloud, not a panic, and leaves the other
    /// clouds' losses finite.
    #[test]
    fn a_nan_point_gives_a_nan_loss() {
        let device = crate::device::DeviceChoice::Ndarray.device();
        let a = Tensor::<3>::random([2, 5, 3], Distribution::Normal(0.0, 1.0), &device);
        let b = Tensor::<3>::random([2, 6, 3], Distribution::Normal(0.0, 1.0), &device);
        let nan = Tensor::<3>::full([1, 1, 3], f32::NAN, &device);
        let a = a.slice_assign([0..1, 2..3, 0..3], nan);
        let loss: Vec<f32> = chamfer_l1(a, b).into_data().try_to_vec().unwrap();
        assert!(loss[0].is_nan(), "{loss:?}");
        assert!(loss[1].is_finite(), "{loss:?}");
    }

    /// Squared distances between every point of `a` and every point of `b`.
    ///
    /// # Shapes
    /// `a`: [batch, P, 3], `b`: [batch, Q, 3]; returns [batch, P, Q].
    fn pairwise_sq_distances(a: Tensor<3>, b: Tensor<3>) -> Tensor<3> {
        let [batch, _, dims] = a.dims();
        let q = b.dims()[1];
        // Explicit differences, not |a|² + |b|² − 2a·b: that form cancels badly and leaves identical sets
        // apart. One coordinate at a time: three [batch, P, Q] broadcasts instead of a [batch, P, Q, 3] tensor
        // reduced over its last axis, the same sums and 2 to 4 times faster on both backends.
        (0..dims)
            .map(|c| {
                let a = a.clone().narrow(2, c, 1); // [batch, P, 1]
                let b = b.clone().narrow(2, c, 1).reshape([batch, 1, q]);
                (a - b).powi_scalar(2)
            })
            .reduce(|sum, d| sum + d)
            .expect("points have at least one coordinate")
    }

    /// The reference form: the minima of the whole [batch, P, Q] distance tensor.
    fn nearest_by_minimum(a: Tensor<3>, b: Tensor<3>) -> (Tensor<2>, Tensor<2>) {
        let d = pairwise_sq_distances(a, b);
        (
            d.clone().min_dim(2).squeeze_dim(2),
            d.min_dim(1).squeeze_dim(1),
        )
    }

    /// Values and gradients equal the minima of the whole distance tensor, on both backends.
    #[test]
    fn host_nearest_points_give_the_minimum_and_its_gradient() {
        for choice in [
            crate::device::DeviceChoice::Ndarray,
            crate::device::DeviceChoice::Flex,
        ] {
            let device = choice.device().autodiff();
            let random = |n: usize| {
                Tensor::<3>::random([3, n, 3], Distribution::Normal(0.0, 1.0), &device)
                    .require_grad()
            };
            let (a, b) = (random(5), random(7));
            let (ab, ba) = nearest_sq_distances(a.clone(), b.clone());
            let (ab_ref, ba_ref) = nearest_by_minimum(a.clone(), b.clone());
            crate::ops::assert_close(ab.clone(), ab_ref.clone(), 1e-5);
            crate::ops::assert_close(ba.clone(), ba_ref.clone(), 1e-5);
            // Weighted so that the two directions' gradients do not cancel into a match by accident.
            let grads = (ab.sum() + ba.sum() * 3.0).backward();
            let grads_ref = (ab_ref.sum() + ba_ref.sum() * 3.0).backward();
            for x in [&a, &b] {
                crate::ops::assert_close(
                    x.grad(&grads).unwrap(),
                    x.grad(&grads_ref).unwrap(),
                    1e-5,
                );
            }
        }
    }

    #[test]
    fn against_an_empty_set_every_point_is_infinitely_far() {
        let device = crate::device::DeviceChoice::Ndarray.device();
        let a = Tensor::<3>::zeros([2, 0, 3], &device);
        let b = Tensor::<3>::ones([2, 4, 3], &device);
        let (ab, ba) = nearest_sq_distances(a, b);
        assert_eq!((ab.dims(), ba.dims()), ([2, 0], [2, 4]));
        let ba: Vec<f32> = ba.into_data().try_to_vec_as().unwrap();
        assert!(ba.iter().all(|d| d.is_infinite()));
    }
}
