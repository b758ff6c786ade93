//! GINE's message sum: the forward pass on the host buffers, as NdArray and Flex run it.

// Burn 0.22 marks ndarray deprecated in favour of flex; the user asked for ndarray, so both get the op.
#![allow(deprecated)]

use super::*;
use crate::ops::host::HostBuffers;
use crate::parallel::wide;
use burn::backend::tensor::FloatTensor;
use burn::backend::{Flex, NdArray};
use std::sync::Arc;

/// Row `r` of a row-major buffer of width `d`.
pub(super) fn row(values: &[f32], d: usize, r: usize) -> &[f32] {
    &values[r * d..(r + 1) * d]
}

pub(super) fn row_mut(values: &mut [f32], d: usize, r: usize) -> &mut [f32] {
    &mut values[r * d..(r + 1) * d]
}

/// The width of x [num_nodes, d] and w [num_edges or 1, d], and whether w is one shared row.
///
/// # Panics
/// When they do not match the edge list: layer widths and edge lists are the model's, not user data.
pub(super) fn width(x: &[usize], w: &[usize], edges: &EdgeList) -> (usize, bool) {
    assert!(
        x.len() == 2
            && w.len() == 2
            && x[0] == edges.num_nodes()
            && (w[0] == edges.sources.len() || w[0] == 1)
            && x[1] == w[1],
        "message sum: x {x:?} and w {w:?} do not fit {} nodes and {} edges",
        edges.num_nodes(),
        edges.sources.len()
    );
    (x[1], w[0] == 1 && edges.sources.len() != 1)
}

pub(super) fn forward_host(
    x: &[f32],
    w: &[f32],
    (d, shared): (usize, bool),
    edges: &EdgeList,
    mean: bool,
) -> Vec<f32> {
    let mut out = vec![0.0f32; edges.num_nodes() * d];
    wide(
        #[inline(always)]
        || {
            for (e, (&s, &t)) in edges.sources.iter().zip(&edges.targets).enumerate() {
                let (x, w) = (row(x, d, s), row(w, d, if shared { 0 } else { e }));
                let scale = edges.weight(t, mean);
                for (o, (&x, &w)) in row_mut(&mut out, d, t).iter_mut().zip(x.iter().zip(w)) {
                    *o += (x + w).max(0.0) * scale;
                }
            }
        },
    );
    out
}

pub(super) fn forward_on<B: HostBuffers>(
    x: &FloatTensor<B>,
    w: &FloatTensor<B>,
    edges: &EdgeList,
    mean: bool,
) -> FloatTensor<B> {
    let (d, out) = B::with_values(x, |x_shape, x| {
        B::with_values(w, |w_shape, w| {
            let width = width(x_shape, w_shape, edges);
            (width.0, forward_host(x, w, width, edges, mean))
        })
    });
    B::from_values(out, vec![edges.num_nodes(), d])
}

macro_rules! host_impl {
    ($backend:ty) => {
        impl FusedMessageBackend for $backend {
            fn relu_message_sum(
                x: FloatTensor<Self>,
                w: FloatTensor<Self>,
                edges: Arc<EdgeList>,
                mean: bool,
            ) -> FloatTensor<Self> {
                forward_on::<Self>(&x, &w, &edges, mean)
            }
        }
    };
}

host_impl!(Flex);

host_impl!(NdArray);
