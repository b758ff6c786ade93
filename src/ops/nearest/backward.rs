//! The Chamfer loss's nearest distances: the autodiff node, whose backward runs on the host buffers of the inner backend.

// Burn 0.22 marks ndarray deprecated in favour of flex; the user asked for ndarray, so both get the op.
#![allow(deprecated)]

use super::forward::*;
use super::*;
use crate::ops::autodiff::{backpropagate, record};
use crate::ops::host::HostBuffers;
use burn::backend::Autodiff;
use burn::backend::autodiff::checkpoint::{base::Checkpointer, strategy::CheckpointStrategy};
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops};
use burn::backend::tensor::FloatTensor;
use std::sync::Arc;

/// One direction's share of the gradients: for each of cloud k's points x (rows `rows` of `xs`), with `g` its
/// distances' gradient, 2 (x − y) · g onto x and its negative onto its nearest y of `ys`.
pub(super) fn add_pair_gradients(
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
pub(super) fn backward_host(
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

/// The op's node: it keeps both clouds and which point was nearest.
#[derive(Debug)]
pub(super) struct NearestBackward;

impl<B: HostBuffers> Backward<B, 2> for NearestBackward {
    type State = (FloatTensor<B>, FloatTensor<B>, Arc<Nearest>);

    fn backward(self, ops: Ops<Self::State, 2>, grads: &mut Gradients, _: &mut Checkpointer) {
        backpropagate::<B, _, 2>(ops, grads, |(a, b, nearest), grad, _| {
            let (shapes, d_a, d_b) = B::with_values(&grad, |_, g| {
                B::with_values(a, |a_shape, a| {
                    B::with_values(b, |b_shape, b| {
                        let (d_a, d_b) = backward_host(g, points(a), points(b), nearest);
                        ((a_shape.to_vec(), b_shape.to_vec()), d_a, d_b)
                    })
                })
            });
            [
                Some(B::from_values(d_a, shapes.0)),
                Some(B::from_values(d_b, shapes.1)),
            ]
        });
    }
}

impl<B: FusedNearestBackend + HostBuffers, C: CheckpointStrategy> FusedNearestBackend
    for Autodiff<B, C>
{
    fn nearest_sq_distances(a: FloatTensor<Self>, b: FloatTensor<Self>) -> FloatTensor<Self> {
        let (output, nearest) = forward_on::<B>(a.primitive(), b.primitive());
        let parents = [a.node(), b.node()];
        record::<B, C, _, 2>(NearestBackward, parents, output, |_| {
            (a.into_primitive(), b.into_primitive(), Arc::new(nearest))
        })
    }
}
