//! Host access to the CPU backends' f32 buffers, for the ops of [`super`] that run as one pass over memory where
//! Burn's tensor ops take several.

// Burn 0.22 marks ndarray deprecated in favour of flex; the user asked for ndarray, so both get the ops.
#![allow(deprecated)]

use crate::parallel::wide;
use burn::backend::flex::FlexTensor;
use burn::backend::ndarray::NdArrayTensor;
use burn::backend::tensor::FloatTensor;
use burn::backend::{Backend, Flex, NdArray};
use burn::prelude::*;
use rayon::prelude::*;

/// Below this many values a pass runs on the calling thread, where waking a second one costs more than the pass.
pub const PARALLEL_MIN: usize = 1 << 17;

/// Rows per parallel chunk of [`column_sums`] and [`fill_rows`]; sums within a chunk are f32, across them f64.
const CHUNK_ROWS: usize = 256;

/// Whether `device`'s backend hands out host buffers (ndarray and flex), so the fused ops run on it; every other
/// backend runs [`super::composed`]. A property of the backend, so a model's path is fixed by where it lives.
pub fn host_ops(device: &Device) -> bool {
    matches!(
        device.clone().without_autodiff().as_dispatch(),
        burn::backend::DispatchDevice::NdArray(_) | burn::backend::DispatchDevice::Flex(_)
    )
}

/// Host access to a CPU backend's f32 buffers, borrowed where they are contiguous f32 already.
pub trait HostBuffers: Backend {
    /// Calls `f` with the tensor's shape and values in row-major order.
    fn with_values<R>(tensor: &FloatTensor<Self>, f: impl FnOnce(&[usize], &[f32]) -> R) -> R;
    fn from_values(values: Vec<f32>, shape: Vec<usize>) -> FloatTensor<Self>;
    /// `tensor` with a buffer no other tensor holds, so that `into_data` hands its values out without a copy:
    /// itself when it has one, else a row-major copy made in one pass.
    fn unshared(tensor: FloatTensor<Self>) -> FloatTensor<Self>;
}

/// A row-major f32 copy, for buffers of another dtype or layout. A CPU backend's read cannot fail; if one did,
/// the values are NaN, which training's loss reports, rather than a panic here.
fn copied<B: Backend>(tensor: FloatTensor<B>) -> (Vec<usize>, Vec<f32>) {
    let shape = burn::backend::TensorMetadata::shape(&tensor).to_vec();
    let len = shape.iter().product();
    let values = burn::tensor::try_read_sync(B::float_into_data(tensor))
        .and_then(Result::ok)
        .and_then(|data| data.convert::<f32>().to_vec().ok())
        .filter(|v: &Vec<f32>| v.len() == len)
        .unwrap_or_else(|| vec![f32::NAN; len]);
    (shape, values)
}

impl HostBuffers for Flex {
    fn with_values<R>(tensor: &FlexTensor, f: impl FnOnce(&[usize], &[f32]) -> R) -> R {
        let shape = tensor.layout().shape().to_vec();
        match tensor.as_slice::<f32>() {
            Some(values) => f(&shape, values),
            None => {
                let (shape, values) = copied::<Self>(tensor.clone());
                f(&shape, &values)
            }
        }
    }
    fn from_values(values: Vec<f32>, shape: Vec<usize>) -> FlexTensor {
        FlexTensor::from_data(TensorData::new(values, shape))
    }
    /// Flex's own `into_data` copies a shared buffer with one `memcpy`, so it is left to do that.
    fn unshared(tensor: FlexTensor) -> FlexTensor {
        tensor
    }
}

impl HostBuffers for NdArray {
    fn with_values<R>(tensor: &NdArrayTensor, f: impl FnOnce(&[usize], &[f32]) -> R) -> R {
        if let NdArrayTensor::F32(storage) = tensor {
            let view = storage.view();
            if let Some(values) = view.as_slice() {
                return f(view.shape(), values);
            }
        }
        let (shape, values) = copied::<Self>(tensor.clone());
        f(&shape, &values)
    }
    fn from_values(values: Vec<f32>, shape: Vec<usize>) -> NdArrayTensor {
        NdArrayTensor::from_data(TensorData::new(values, shape))
    }
    /// ndarray's `into_data` copies a shared array through its n-dimensional iterator, element by element.
    fn unshared(tensor: NdArrayTensor) -> NdArrayTensor {
        if let NdArrayTensor::F32(storage) = &tensor
            && !storage.is_unique()
        {
            let view = storage.view();
            if let Some(values) = view.as_slice() {
                return Self::from_values(values.to_vec(), view.shape().to_vec());
            }
        }
        tensor
    }
}

/// Rows `first..first + len` of a row-major [rows, c] buffer.
pub fn rows(buffer: &[f32], c: usize, first: usize, len: usize) -> &[f32] {
    &buffer[first * c..(first + len) * c]
}

/// Column sums: `chunk(first_row, row_count, sums)` adds its rows' terms into `sums` ([width] f32, one chunk's
/// rows), and the chunks' sums are added in f64.
pub fn column_sums(
    rows_total: usize,
    width: usize,
    chunk: impl Fn(usize, usize, &mut [f32]) + Sync,
) -> Vec<f64> {
    let run = |k: usize| {
        let first = k * CHUNK_ROWS;
        let mut sums = vec![0.0f32; width];
        wide(
            #[inline(always)]
            || chunk(first, CHUNK_ROWS.min(rows_total - first), &mut sums),
        );
        sums
    };
    let add = |mut total: Vec<f64>, part: Vec<f32>| {
        total.iter_mut().zip(part).for_each(|(t, p)| *t += p as f64);
        total
    };
    let chunks = rows_total.div_ceil(CHUNK_ROWS);
    if rows_total * width < PARALLEL_MIN {
        return (0..chunks).map(run).fold(vec![0.0; width], add);
    }
    (0..chunks)
        .into_par_iter()
        .map(run)
        .fold(|| vec![0.0; width], add)
        .reduce(
            || vec![0.0; width],
            |mut a, b| {
                a.iter_mut().zip(b).for_each(|(a, b)| *a += b);
                a
            },
        )
}

/// A [rows, c] buffer written chunk by chunk: `chunk(first_row, out)` fills `out`, its rows.
pub fn fill_rows(
    rows_total: usize,
    c: usize,
    chunk: impl Fn(usize, &mut [f32]) + Sync,
) -> Vec<f32> {
    let mut out = vec![0.0f32; rows_total * c];
    let size = (CHUNK_ROWS * c).max(1);
    let run = |(k, out): (usize, &mut [f32])| {
        wide(
            #[inline(always)]
            || chunk(k * CHUNK_ROWS, out),
        )
    };
    if out.len() < PARALLEL_MIN {
        out.chunks_mut(size).enumerate().for_each(run);
    } else {
        out.par_chunks_mut(size).enumerate().for_each(run);
    }
    out
}

/// Per column of `x` ([rows, c]), Σ x.
pub fn value_sums(x: &[f32], c: usize) -> Vec<f64> {
    column_sums(
        x.len() / c.max(1),
        c,
        #[inline(always)]
        |first, len, sums| {
            for row in rows(x, c, first, len).chunks_exact(c) {
                sums.iter_mut().zip(row).for_each(|(s, &v)| *s += v);
            }
        },
    )
}

/// Per column of `x` ([rows, c]), Σ (x − centre)², `centre` one value per column: the two-pass variance's
/// second pass.
pub fn squared_deviation_sums(x: &[f32], c: usize, centre: &[f32]) -> Vec<f64> {
    let centre = &centre[..c];
    column_sums(
        x.len() / c.max(1),
        c,
        #[inline(always)]
        |first, len, sums| {
            for row in rows(x, c, first, len).chunks_exact(c) {
                for ((s, &v), &m) in sums.iter_mut().zip(row).zip(centre) {
                    *s += (v - m) * (v - m);
                }
            }
        },
    )
}
