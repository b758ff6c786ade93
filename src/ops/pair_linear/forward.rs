//! The edge network's factored first layer: the forward pass on the host buffers, as NdArray and Flex run it.

// Burn 0.22 marks ndarray deprecated in favour of flex; the user asked for ndarray, so both get the op.
#![allow(deprecated)]

use super::*;
use crate::ops::host::HostBuffers;
use crate::ops::message::EdgeList;
use crate::ops::product::{View, add_product, product};
use crate::parallel::wide;
use burn::backend::tensor::FloatTensor;
use burn::backend::{Flex, NdArray};
use std::sync::Arc;

/// The widths [d, d_f, h] of x, f and the weight.
///
/// # Panics
/// When the shapes do not fit together or the edge list: the model's widths and edges, not user data.
pub(super) fn dims(x: &[usize], f: &[usize], weight: &[usize], edges: &EdgeList) -> [usize; 3] {
    let fits = x.len() == 2
        && f.len() == 2
        && weight.len() == 2
        && x[0] == edges.num_nodes()
        && f[0] == edges.sources.len()
        && weight[0] == 2 * x[1] + f[1];
    assert!(
        fits,
        "pair linear: x {x:?}, f {f:?} and weight {weight:?} do not fit together or {} edges",
        edges.sources.len()
    );
    [x[1], f[1], weight[1]]
}

/// The three row blocks of a [2d + d_f, h] weight (or its gradient): W₁, W₂, W₃.
pub(super) fn blocks(w: &[f32], d: usize, h: usize) -> (&[f32], &[f32], &[f32]) {
    let (w1, rest) = w.split_at(d * h);
    let (w2, w3) = rest.split_at(d * h);
    (w1, w2, w3)
}

pub(super) fn forward_host(
    x: &[f32],
    f: &[f32],
    w: &[f32],
    b: &[f32],
    [d, d_f, h]: [usize; 3],
    edges: &EdgeList,
) -> Vec<f32> {
    let n = edges.num_nodes();
    let (w1, w2, w3) = blocks(w, d, h);
    let p = product([n, d, h], View::rows(x, d), View::rows(w1, h));
    let q = product([n, d, h], View::rows(x, d), View::rows(w2, h));
    let num_edges = edges.sources.len();
    // Written row by row as it is gathered, not zeroed first.
    let mut out = Vec::with_capacity(num_edges * h);
    let b = &b[..h];
    wide(
        #[inline(always)]
        || {
            for (&i, &j) in edges.sources.iter().zip(&edges.targets) {
                let (p, q) = (&p[i * h..(i + 1) * h], &q[j * h..(j + 1) * h]);
                out.extend(p.iter().zip(q).zip(b).map(|((&p, &q), &b)| p + q + b));
            }
        },
    );
    add_product(
        &mut out,
        [num_edges, d_f, h],
        View::rows(f, d_f),
        View::rows(w3, h),
    );
    out
}

pub(super) fn forward_on<B: HostBuffers>(
    x: &FloatTensor<B>,
    f: &FloatTensor<B>,
    weight: &FloatTensor<B>,
    bias: &FloatTensor<B>,
    edges: &EdgeList,
) -> FloatTensor<B> {
    let (h, out) = B::with_values(x, |x_shape, x| {
        B::with_values(f, |f_shape, f| {
            B::with_values(weight, |w_shape, w| {
                B::with_values(bias, |_, b| {
                    let dims = dims(x_shape, f_shape, w_shape, edges);
                    (dims[2], forward_host(x, f, w, b, dims, edges))
                })
            })
        })
    });
    B::from_values(out, vec![edges.sources.len(), h])
}

macro_rules! host_impl {
    ($backend:ty) => {
        impl FusedPairLinearBackend for $backend {
            fn pair_linear(
                x: FloatTensor<Self>,
                f: FloatTensor<Self>,
                weight: FloatTensor<Self>,
                bias: FloatTensor<Self>,
                edges: Arc<EdgeList>,
            ) -> FloatTensor<Self> {
                forward_on::<Self>(&x, &f, &weight, &bias, &edges)
            }
        }
    };
}

host_impl!(Flex);

host_impl!(NdArray);
