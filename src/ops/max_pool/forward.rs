//! PointNet's max pooling: the forward pass on the host buffers, as NdArray and Flex run it.

// Burn 0.22 marks ndarray deprecated in favour of flex; the user asked for ndarray, so both get the op.
#![allow(deprecated)]

use super::*;
use crate::ops::host::{HostBuffers, PARALLEL_MIN};
use crate::parallel::wide;
use burn::backend::tensor::FloatTensor;
use burn::backend::{Flex, NdArray};
use rayon::prelude::*;

/// Per row and column, the maximum over the middle axis and where it is (the first, on ties).
pub(super) fn max_host(x: &[f32], [rows, m, c]: [usize; 3]) -> (Vec<f32>, Vec<u32>) {
    let mut values = vec![0.0f32; rows * c];
    let mut args = vec![0u32; rows * c];
    let row = |((values, args), block): ((&mut [f32], &mut [u32]), &[f32])| {
        wide(
            #[inline(always)]
            || {
                values.copy_from_slice(&block[..c]);
                for (p, point) in block.chunks_exact(c).enumerate().skip(1) {
                    for ((v, a), &x) in values.iter_mut().zip(args.iter_mut()).zip(point) {
                        let more = x > *v;
                        *v = if more { x } else { *v };
                        *a = if more { p as u32 } else { *a };
                    }
                }
            },
        )
    };
    if rows * m * c == 0 {
        return (values, args);
    }
    let outputs = values.chunks_mut(c).zip(args.chunks_mut(c));
    if x.len() < PARALLEL_MIN {
        outputs.zip(x.chunks(m * c)).for_each(row);
    } else {
        values
            .par_chunks_mut(c)
            .zip(args.par_chunks_mut(c))
            .zip(x.par_chunks(m * c))
            .for_each(row);
    }
    (values, args)
}

pub(super) fn dims3(shape: &[usize]) -> [usize; 3] {
    [shape[0], shape[1], shape[2]]
}

macro_rules! host_impl {
    ($backend:ty) => {
        impl FusedPoolBackend for $backend {
            fn max_over_middle(x: FloatTensor<Self>) -> FloatTensor<Self> {
                let ([rows, _, c], values) = Self::with_values(&x, |shape, x| {
                    let dims = dims3(shape);
                    (dims, max_host(x, dims).0)
                });
                Self::from_values(values, vec![rows, c])
            }
        }
    };
}

host_impl!(Flex);

host_impl!(NdArray);
