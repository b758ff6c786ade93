//! The Chamfer loss's nearest distances: the forward pass on the host buffers, as NdArray and Flex run it.

// Burn 0.22 marks ndarray deprecated in favour of flex; the user asked for ndarray, so both get the op.
#![allow(deprecated)]

use super::*;
use crate::cloud::knn;
use crate::ops::host::HostBuffers;
use burn::backend::tensor::FloatTensor;
use burn::backend::{Flex, NdArray};

/// Which point is nearest, both ways, as rows of the flat [batch · P, 3] and [batch · Q, 3] buffers.
#[derive(Debug)]
pub(super) struct Nearest {
    /// For each row of `a`, a row of `b`.
    pub(super) a_to_b: Vec<usize>,
    /// For each row of `b`, a row of `a`.
    pub(super) b_to_a: Vec<usize>,
    pub(super) batch: usize,
    pub(super) p: usize,
    pub(super) q: usize,
}

/// The shapes of a [batch, P, 3] and b [batch, Q, 3] as (batch, P, Q).
///
/// # Panics
/// When they are not clouds of the same batch: the loss's tensors are the model's, not user data.
pub(super) fn dims(a: &[usize], b: &[usize]) -> (usize, usize, usize) {
    assert!(
        a.len() == 3 && b.len() == 3 && a[0] == b[0] && a[2] == 3 && b[2] == 3,
        "nearest distances: a {a:?} and b {b:?} are not batches of the same clouds"
    );
    (a[0], a[1], b[1])
}

pub(super) fn sq_distance(x: [f32; 3], y: [f32; 3]) -> f32 {
    (0..3).map(|c| (x[c] - y[c]) * (x[c] - y[c])).sum()
}

/// A flat buffer of coordinates as its points, in place.
pub(super) fn points(flat: &[f32]) -> &[[f32; 3]] {
    flat.as_chunks::<3>().0
}

/// Each point's nearest row in the other set, by the grouping's own [`knn`] (ties to the lower index); clouds
/// run in parallel.
pub(super) fn nearest(
    a: &[[f32; 3]],
    b: &[[f32; 3]],
    (batch, p, q): (usize, usize, usize),
) -> Nearest {
    use rayon::prelude::*;
    let (ab, ba): (Vec<Vec<usize>>, Vec<Vec<usize>>) = (0..batch)
        .into_par_iter()
        .map(|k| {
            let (xs, ys) = (&a[k * p..(k + 1) * p], &b[k * q..(k + 1) * q]);
            let rows = |nearest: Vec<u32>, first: usize| -> Vec<usize> {
                nearest.into_iter().map(|j| first + j as usize).collect()
            };
            (rows(knn(xs, ys, 1), k * q), rows(knn(ys, xs, 1), k * p))
        })
        .unzip();
    Nearest {
        a_to_b: ab.concat(),
        b_to_a: ba.concat(),
        batch,
        p,
        q,
    }
}

pub(super) fn forward_host(a: &[[f32; 3]], b: &[[f32; 3]], nearest: &Nearest) -> Vec<f32> {
    let Nearest { batch, p, q, .. } = *nearest;
    let mut out = Vec::with_capacity(batch * (p + q));
    for k in 0..batch {
        out.extend((k * p..(k + 1) * p).map(|i| sq_distance(a[i], b[nearest.a_to_b[i]])));
        out.extend((k * q..(k + 1) * q).map(|j| sq_distance(b[j], a[nearest.b_to_a[j]])));
    }
    out
}

/// The forward on a CPU backend's buffers, with the nearest rows that backward needs.
pub(super) fn forward_on<B: HostBuffers>(
    a: &FloatTensor<B>,
    b: &FloatTensor<B>,
) -> (FloatTensor<B>, Nearest) {
    let (out, nearest) = B::with_values(a, |a_shape, a| {
        B::with_values(b, |b_shape, b| {
            let dims = dims(a_shape, b_shape);
            let (a, b) = (points(a), points(b));
            let nearest = nearest(a, b, dims);
            (forward_host(a, b, &nearest), nearest)
        })
    });
    let shape = vec![nearest.batch, nearest.p + nearest.q];
    (B::from_values(out, shape), nearest)
}

macro_rules! host_impl {
    ($backend:ty) => {
        impl FusedNearestBackend for $backend {
            fn nearest_sq_distances(
                a: FloatTensor<Self>,
                b: FloatTensor<Self>,
            ) -> FloatTensor<Self> {
                forward_on::<Self>(&a, &b).0
            }
        }
    };
}

host_impl!(Flex);

host_impl!(NdArray);
