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

fn sq_distance(x: [f32; 3], y: [f32; 3]) -> f32 {
    (0..3).map(|c| (x[c] - y[c]) * (x[c] - y[c])).sum()
}

/// A flat buffer of coordinates as its points, in place.
fn points(flat: &[f32]) -> &[[f32; 3]] {
    flat.as_chunks::<3>().0
}

/// Each point's nearest row in the other set, by the grouping's own [`knn`] (ties to the lower index); clouds
/// run in parallel.
fn nearest(a: &[[f32; 3]], b: &[[f32; 3]], (batch, p, q): (usize, usize, usize)) -> Nearest {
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

fn forward_host(a: &[[f32; 3]], b: &[[f32; 3]], nearest: &Nearest) -> Vec<f32> {
    let Nearest { batch, p, q, .. } = *nearest;
    let mut out = Vec::with_capacity(batch * (p + q));
    for k in 0..batch {
        out.extend((k * p..(k + 1) * p).map(|i| sq_distance(a[i], b[nearest.a_to_b[i]])));
        out.extend((k * q..(k + 1) * q).map(|j| sq_distance(b[j], a[nearest.b_to_a[j]])));
    }
    out
}

/// One direction's share of the gradients: for each of cloud k's points x (rows `rows` of `xs`), with `g` its
/// distances' gradient, 2 (x − y) · g onto x and its negative onto its nearest y of `ys`.
fn add_pair_gradients(
    (d_x, d_y): (&mut [[f32; 3]], &mut [[f32; 3]]),
    (xs, ys): (&[[f32; 3]], &[[f32; 3]]),
    rows: std::ops::Range<usize>,
    nearest: &[usize],
    g: &[f32],
) {
    for (i, &g) in rows.zip(g) {
        let j = nearest[i];
        for c in 0..3 {
            let v = 2.0 * (xs[i][c] - ys[j][c]) * g;
            d_x[i][c] += v;
            d_y[j][c] -= v;
        }
    }
}

/// The gradients of a and b from the output's `grad` ([batch, P + Q]), both directions.
fn backward_host(
    grad: &[f32],
    a: &[[f32; 3]],
    b: &[[f32; 3]],
    nearest: &Nearest,
) -> (Vec<f32>, Vec<f32>) {
    let Nearest { batch, p, q, .. } = *nearest;
    let (mut d_a, mut d_b) = (vec![[0.0f32; 3]; a.len()], vec![[0.0f32; 3]; b.len()]);
    for k in 0..batch {
        let (g_ab, g_ba) = grad[k * (p + q)..(k + 1) * (p + q)].split_at(p);
        let (rows_a, rows_b) = (k * p..(k + 1) * p, k * q..(k + 1) * q);
        add_pair_gradients((&mut d_a, &mut d_b), (a, b), rows_a, &nearest.a_to_b, g_ab);
        add_pair_gradients((&mut d_b, &mut d_a), (b, a), rows_b, &nearest.b_to_a, g_ba);
    }
    (d_a.into_flattened(), d_b.into_flattened())
}

/// The forward on a CPU backend's buffers, with the nearest rows that backward needs.
fn forward_on<B: HostBuffers>(a: &FloatTensor<B>, b: &FloatTensor<B>) -> (FloatTensor<B>, Nearest) {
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
                    let (d_a, d_b) = backward_host(g, points(a), points(b), nearest);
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
