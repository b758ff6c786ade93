//! The squared distance from each point to its nearest point of the other set, both ways, as one backend op with
//! its own backward: the dVAE loss's Chamfer terms.
//!
//! Composed, it was a read of both clouds into new host vectors (ndarray builds them element by element), two
//! row gathers (ndarray's `select` appends row by row), a difference, a square and a sum, with a scatter-add for
//! each gather in backward: about a tenth of an ndarray `dvae_train` step. Here forward reads the buffers in
//! place and writes the distances; backward writes each pair's two gradient rows. The gradient is the
//! minimum's: it reaches each point and its nearest one only.

// Burn 0.22 marks ndarray deprecated in favour of flex; the user asked for ndarray, so both get the op.
#![allow(deprecated)]

use std::sync::Arc;

use burn::backend::autodiff::checkpoint::{base::Checkpointer, strategy::CheckpointStrategy};
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::tensor::FloatTensor;
use burn::backend::{Autodiff, Backend, Dispatch, Flex, NdArray, backend_extension};
use burn::prelude::*;

use super::host::HostBuffers;
use crate::cloud::knn;

#[backend_extension(NdArray, Flex, Autodiff)]
pub trait FusedNearestBackend: Backend {
    /// For `a` [batch, P, 3] and `b` [batch, Q, 3], with P and Q above 0: [batch, P + Q], each row the squared
    /// distances from cloud k's points of `a` to their nearest of `b`, then from its points of `b` to `a`.
    fn nearest_sq_distances(a: FloatTensor<Self>, b: FloatTensor<Self>) -> FloatTensor<Self>;
}

/// Which point is nearest, both ways, as rows of the flat [batch · P, 3] and [batch · Q, 3] buffers.
#[derive(Debug)]
struct Nearest {
    /// For each row of `a`, a row of `b`.
    a_to_b: Vec<usize>,
    /// For each row of `b`, a row of `a`.
    b_to_a: Vec<usize>,
    batch: usize,
    p: usize,
    q: usize,
}

/// The shapes of a [batch, P, 3] and b [batch, Q, 3] as (batch, P, Q).
///
/// # Panics
/// When they are not clouds of the same batch: the loss's tensors are the model's, not user data.
fn dims(a: &[usize], b: &[usize]) -> (usize, usize, usize) {
    assert!(
        a.len() == 3 && b.len() == 3 && a[0] == b[0] && a[2] == 3 && b[2] == 3,
        "nearest distances: a {a:?} and b {b:?} are not batches of the same clouds"
    );
    (a[0], a[1], b[1])
}

fn point(values: &[f32], row: usize) -> [f32; 3] {
    [values[3 * row], values[3 * row + 1], values[3 * row + 2]]
}

fn sq_distance(x: [f32; 3], y: [f32; 3]) -> f32 {
    (0..3).map(|c| (x[c] - y[c]) * (x[c] - y[c])).sum()
}

/// Each point's nearest row in the other set, by the grouping's own [`knn`] (ties to the lower index); clouds
/// run in parallel.
fn nearest(a: &[f32], b: &[f32], (batch, p, q): (usize, usize, usize)) -> Nearest {
    use rayon::prelude::*;
    let points = |flat: &[f32]| -> Vec<[f32; 3]> {
        flat.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect()
    };
    let (pa, pb) = (points(a), points(b));
    let (ab, ba): (Vec<Vec<usize>>, Vec<Vec<usize>>) = (0..batch)
        .into_par_iter()
        .map(|k| {
            let (xs, ys) = (&pa[k * p..(k + 1) * p], &pb[k * q..(k + 1) * q]);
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

fn forward_host(a: &[f32], b: &[f32], nearest: &Nearest) -> Vec<f32> {
    let Nearest { batch, p, q, .. } = *nearest;
    let mut out = Vec::with_capacity(batch * (p + q));
    for k in 0..batch {
        let to_b =
            (k * p..(k + 1) * p).map(|i| sq_distance(point(a, i), point(b, nearest.a_to_b[i])));
        out.extend(to_b);
        let to_a =
            (k * q..(k + 1) * q).map(|j| sq_distance(point(b, j), point(a, nearest.b_to_a[j])));
        out.extend(to_a);
    }
    out
}

/// The gradients of a and b from the output's `grad` ([batch, P + Q]): 2 (x − y) · g onto each point x and its
/// negative onto its nearest y.
fn backward_host(grad: &[f32], a: &[f32], b: &[f32], nearest: &Nearest) -> (Vec<f32>, Vec<f32>) {
    let Nearest { batch, p, q, .. } = *nearest;
    let (mut d_a, mut d_b) = (vec![0.0f32; a.len()], vec![0.0f32; b.len()]);
    let add = |d: &mut [f32], row: usize, v: [f32; 3], scale: f32| {
        for c in 0..3 {
            d[3 * row + c] += v[c] * scale;
        }
    };
    for k in 0..batch {
        let g = &grad[k * (p + q)..(k + 1) * (p + q)];
        for (r, i) in (k * p..(k + 1) * p).enumerate() {
            let j = nearest.a_to_b[i];
            let (x, y) = (point(a, i), point(b, j));
            let diff = [x[0] - y[0], x[1] - y[1], x[2] - y[2]];
            add(&mut d_a, i, diff, 2.0 * g[r]);
            add(&mut d_b, j, diff, -2.0 * g[r]);
        }
        for (r, j) in (k * q..(k + 1) * q).enumerate() {
            let i = nearest.b_to_a[j];
            let (y, x) = (point(b, j), point(a, i));
            let diff = [y[0] - x[0], y[1] - x[1], y[2] - x[2]];
            add(&mut d_b, j, diff, 2.0 * g[p + r]);
            add(&mut d_a, i, diff, -2.0 * g[p + r]);
        }
    }
    (d_a, d_b)
}

/// The forward on a CPU backend's buffers, with the nearest rows that backward needs.
fn forward_on<B: HostBuffers>(a: &FloatTensor<B>, b: &FloatTensor<B>) -> (FloatTensor<B>, Nearest) {
    let (out, nearest) = B::with_values(a, |a_shape, a| {
        B::with_values(b, |b_shape, b| {
            let nearest = nearest(a, b, dims(a_shape, b_shape));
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

/// The op's node: it keeps both clouds and which point was nearest.
#[derive(Debug)]
struct NearestBackward;

impl<B: HostBuffers> Backward<B, 2> for NearestBackward {
    type State = (FloatTensor<B>, FloatTensor<B>, Arc<Nearest>);

    fn backward(self, ops: Ops<Self::State, 2>, grads: &mut Gradients, _: &mut Checkpointer) {
        let grad = grads.consume::<B>(&ops.node);
        let (a, b, nearest) = &ops.state;
        let (shapes, d_a, d_b) = B::with_values(&grad, |_, g| {
            B::with_values(a, |a_shape, a| {
                B::with_values(b, |b_shape, b| {
                    let (d_a, d_b) = backward_host(g, a, b, nearest);
                    ((a_shape.to_vec(), b_shape.to_vec()), d_a, d_b)
                })
            })
        });
        let [node_a, node_b] = ops.parents;
        if let Some(node) = node_a {
            grads.register::<B>(node.id, B::from_values(d_a, shapes.0));
        }
        if let Some(node) = node_b {
            grads.register::<B>(node.id, B::from_values(d_b, shapes.1));
        }
    }
}

impl<B: FusedNearestBackend + HostBuffers, C: CheckpointStrategy> FusedNearestBackend
    for Autodiff<B, C>
{
    fn nearest_sq_distances(a: FloatTensor<Self>, b: FloatTensor<Self>) -> FloatTensor<Self> {
        let (output, nearest) = forward_on::<B>(a.primitive(), b.primitive());
        match NearestBackward
            .prepare::<C>([a.node(), b.node()])
            .compute_bound()
            .stateful()
        {
            OpsKind::Tracked(prep) => prep.finish(
                (a.into_primitive(), b.into_primitive(), Arc::new(nearest)),
                output,
            ),
            OpsKind::UnTracked(prep) => prep.finish(output),
        }
    }
}

/// [`FusedNearestBackend::nearest_sq_distances`] on tensors, split into its two directions: `a` [batch, P, 3]
/// and `b` [batch, Q, 3], P and Q above 0, to ([batch, P], [batch, Q]).
pub fn nearest_sq_distances_both(a: Tensor<3>, b: Tensor<3>) -> (Tensor<2>, Tensor<2>) {
    let p = a.dims()[1];
    let q = b.dims()[1];
    let both: Tensor<2> =
        Tensor::from_dispatch(<Dispatch as FusedNearestBackend>::nearest_sq_distances(
            a.into_dispatch(),
            b.into_dispatch(),
        ));
    (both.clone().narrow(1, 0, p), both.narrow(1, p, q))
}
