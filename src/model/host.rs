//! Host access to the CPU backends' f32 buffers, for the ops in [`super::fused_norm`] and [`super::fused_pool`]
//! that run as one pass over memory where Burn's tensor ops take several.

// Burn 0.22 marks ndarray deprecated in favour of flex; the user asked for ndarray, so both get the ops.
#![allow(deprecated)]

use burn::backend::flex::FlexTensor;
use burn::backend::ndarray::NdArrayTensor;
use burn::backend::tensor::FloatTensor;
use burn::backend::{Backend, Flex, NdArray};
use burn::prelude::*;

/// Below this many values a pass runs on the calling thread, where waking a second one costs more than the pass.
pub const PARALLEL_MIN: usize = 1 << 17;

/// Host access to a CPU backend's f32 buffers, borrowed where they are contiguous f32 already.
pub trait HostBuffers: Backend {
    /// Calls `f` with the tensor's shape and values in row-major order.
    fn with_values<R>(tensor: &FloatTensor<Self>, f: impl FnOnce(&[usize], &[f32]) -> R) -> R;
    fn from_values(values: Vec<f32>, shape: Vec<usize>) -> FloatTensor<Self>;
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
}

/// Runs `pass`, a pass over a chunk of rows, compiled for AVX2 and FMA where the CPU has them. The crate is built
/// for baseline x86-64 (SSE2), where the passes' selects became branches; `pass` is inlined here, so its loops
/// take the wider instructions. Elsewhere it runs as built.
#[inline(always)]
pub fn wide<R>(pass: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    {
        #[target_feature(enable = "avx2,fma")]
        fn avx2<R>(pass: impl FnOnce() -> R) -> R {
            pass()
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: both features were detected on this CPU.
            return unsafe { avx2(pass) };
        }
    }
    pass()
}
