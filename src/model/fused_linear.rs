//! A Linear layer on rows, x·W + b, as one backend op with its own backward, its matrix products run by the gemm
//! crate straight on the host buffers.
//!
//! Burn's Linear is a matmul and a broadcast add, two graph nodes and two outputs. On flex each matmul output is
//! zero-filled, then copied once more to be aligned, and the add is one more pass; backward adds a reduction for
//! the bias and two more zero-filled, copied products. In an `mpnn_train` step, whose matrices are a few hundred
//! rows, that bookkeeping cost about as much as the products. Here forward writes the bias into the output and
//! the product adds onto it; backward is the two products and one column sum.

// Burn 0.22 marks ndarray deprecated in favour of flex; the user asked for ndarray, so both get the op.
#![allow(deprecated)]

use burn::backend::autodiff::checkpoint::{base::Checkpointer, strategy::CheckpointStrategy};
use burn::backend::autodiff::grads::Gradients;
use burn::backend::autodiff::ops::{Backward, Ops, OpsKind};
use burn::backend::tensor::FloatTensor;
use burn::backend::{Autodiff, Backend, Dispatch, Flex, NdArray, backend_extension};
use burn::nn::Linear;
use burn::prelude::*;

use std::mem::MaybeUninit;

use super::host::{HostBuffers, value_sums};

#[backend_extension(NdArray, Flex, Autodiff)]
pub trait FusedLinearBackend: Backend {
    /// `x` [m, k] · `weight` [k, n] + `bias` [n]: [m, n].
    fn linear_rows(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        bias: FloatTensor<Self>,
    ) -> FloatTensor<Self>;
}

/// Multiply-adds from which a product splits over the pool's threads. Below it, waking a second thread took
/// longer than it saved on this machine's two cores.
const PARALLEL_MIN: usize = 1 << 26;

/// A row-major or transposed read of a matrix's buffer: element (i, p) is `values[i · rs + p · cs]`.
#[derive(Clone, Copy)]
pub(crate) struct View<'a> {
    values: &'a [f32],
    rs: usize,
    cs: usize,
}

impl<'a> View<'a> {
    /// `values` as the row-major [rows, cols] matrix.
    pub(crate) fn rows(values: &'a [f32], cols: usize) -> Self {
        Self {
            values,
            rs: cols,
            cs: 1,
        }
    }

    /// The transpose of `values` as a row-major [rows, cols] matrix.
    pub(crate) fn transposed(values: &'a [f32], cols: usize) -> Self {
        Self {
            values,
            rs: 1,
            cs: cols,
        }
    }

    /// Whether every element of an [rows, cols] read lies in the buffer.
    fn holds(&self, rows: usize, cols: usize) -> bool {
        rows == 0 || cols == 0 || (rows - 1) * self.rs + (cols - 1) * self.cs < self.values.len()
    }
}

/// Output values from which a product is left to gemm's own threads whatever its multiply-adds: a tokenizer
/// layer's [65536, 64] output is, a message-passing one's [768, 256] weight gradient is not.
const LARGE_OUTPUT: usize = 1 << 20;

/// Multiply-adds from which a product below [`PARALLEL_MIN`] is split in two, half on [`helper`]'s thread.
const SPLIT_MIN: usize = 1 << 19;

/// `out` ([m, n], row-major) gets `a` · `b` added, `a` [m, k] and `b` [k, n].
///
/// # Panics
/// When a view or `out` is smaller than its shape: the op's callers check the shapes first.
pub(crate) fn add_product(out: &mut [f32], dims: [usize; 3], a: View, b: View) {
    // SAFETY: `out` is initialised, and the product reads it as it adds onto it.
    unsafe { product_into(out.as_mut_ptr(), out.len(), dims, a, b, true) }
}

/// `out` ([m, n], row-major) set to `a` · `b`: the product writes every value without reading any, so the buffer
/// need not be zeroed first. A fresh gradient's zero-fill was a twentieth of an `mpnn_train` step.
///
/// # Panics
/// As [`add_product`].
pub(crate) fn set_product(out: &mut [MaybeUninit<f32>], dims: [usize; 3], a: View, b: View) {
    // SAFETY: with `read_dst` false gemm writes each of the m · n values and reads none; k = 0 writes zeros.
    unsafe { product_into(out.as_mut_ptr().cast(), out.len(), dims, a, b, false) }
}

/// `a` · `b` in a new [m, n] buffer, written by [`set_product`].
pub(crate) fn product(dims: [usize; 3], a: View, b: View) -> Vec<f32> {
    let [m, _, n] = dims;
    let mut out = Vec::with_capacity(m * n);
    set_product(&mut out.spare_capacity_mut()[..m * n], dims, a, b);
    // SAFETY: `set_product` wrote all m · n values.
    unsafe { out.set_len(m * n) };
    out
}

/// The product into `len` values at `out`, added onto them when `read_dst`, written over them otherwise.
///
/// # Safety
/// `out` must be valid for `len` writes, and for reads too when `read_dst`, with nothing else using them meanwhile.
unsafe fn product_into(
    out: *mut f32,
    len: usize,
    [m, k, n]: [usize; 3],
    a: View,
    b: View,
    read_dst: bool,
) {
    assert!(
        len == m * n && a.holds(m, k) && b.holds(k, n),
        "linear: buffers too small for [{m}, {k}] · [{k}, {n}]"
    );
    if m * n == 0 {
        return;
    }
    if k == 0 {
        if !read_dst {
            // SAFETY: the caller's contract.
            unsafe { std::ptr::write_bytes(out, 0, len) };
        }
        return;
    }
    let work = m * k * n;
    // Large outputs come with other large ops, which keep the pool's workers awake: gemm splits those itself.
    let large = work >= PARALLEL_MIN || m * n >= LARGE_OUTPUT;
    let out = Out { ptr: out, rs: n };
    if !large && work >= SPLIT_MIN && m.max(n) >= 32 {
        // Two blocks of the output, split along its longer side: rows with their rows of `a`, or columns with
        // their columns of `b`. Measured on [128, 768] · [768, 256]: 425 µs whole, 254 by rows, 225 by columns;
        // on [384, 128] · [128, 128]: 88, 50 by rows, 64 by columns.
        let (first, second) = if n > m {
            let left = n / 2;
            let right_b = View {
                values: &b.values[left * b.cs..],
                ..b
            };
            let right = Out {
                ptr: out.ptr.wrapping_add(left),
                ..out
            };
            (
                (out, [m, k, left], a, b),
                (right, [m, k, n - left], a, right_b),
            )
        } else {
            let top = m / 2;
            let lower_a = View {
                values: &a.values[top * a.rs..],
                ..a
            };
            let lower = Out {
                ptr: out.ptr.wrapping_add(top * n),
                ..out
            };
            (
                (out, [top, k, n], a, b),
                (lower, [m - top, k, n], lower_a, b),
            )
        };
        // SAFETY: the two blocks are disjoint parts of `out`, inside it, and each view holds its block's reads
        // (a suffix of rows or columns of a checked view).
        super::helper::join(
            || unsafe {
                add_product_on(
                    first.0,
                    first.1,
                    first.2,
                    first.3,
                    read_dst,
                    gemm::Parallelism::None,
                )
            },
            || unsafe {
                add_product_on(
                    second.0,
                    second.1,
                    second.2,
                    second.3,
                    read_dst,
                    gemm::Parallelism::None,
                )
            },
        );
        return;
    }
    let parallelism = if large && rayon::current_num_threads() > 1 {
        gemm::Parallelism::Rayon(0)
    } else {
        gemm::Parallelism::None
    };
    // SAFETY: the assertion above.
    unsafe { add_product_on(out, [m, k, n], a, b, read_dst, parallelism) };
}

/// A block of a row-major output: its first element and the row stride.
#[derive(Clone, Copy)]
struct Out {
    ptr: *mut f32,
    rs: usize,
}

// SAFETY: `add_product` hands each thread its own block of one buffer it holds mutably until both are done.
unsafe impl Send for Out {}
unsafe impl Sync for Out {}

/// [`product_into`] on one block, on `parallelism`'s threads.
///
/// # Safety
/// `out` must point to an [m, n] block (row stride `out.rs`) that nothing else reads or writes meanwhile, and the
/// views must hold [m, k] and [k, n].
unsafe fn add_product_on(
    out: Out,
    [m, k, n]: [usize; 3],
    a: View,
    b: View,
    read_dst: bool,
    parallelism: gemm::Parallelism,
) {
    debug_assert!(a.holds(m, k) && b.holds(k, n));
    // SAFETY: the caller's contract.
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            out.ptr,
            1,
            out.rs as isize,
            read_dst,
            a.values.as_ptr(),
            a.cs as isize,
            a.rs as isize,
            b.values.as_ptr(),
            b.cs as isize,
            b.rs as isize,
            1.0,
            1.0,
            false,
            false,
            false,
            parallelism,
        );
    }
}

/// The shapes of x [m, k], weight [k, n] and bias [n], as [m, k, n].
///
/// # Panics
/// When they do not fit together, as Burn's matmul does: a model's layer widths are code, not user data.
fn dims(x: &[usize], weight: &[usize], bias: &[usize]) -> [usize; 3] {
    assert!(
        x.len() == 2 && weight.len() == 2 && x[1] == weight[0] && bias == [weight[1]],
        "linear: x {x:?}, weight {weight:?} and bias {bias:?} do not fit together"
    );
    [x[0], x[1], weight[1]]
}

/// x·W + b on a CPU backend's buffers.
fn forward_on<B: HostBuffers>(
    x: &FloatTensor<B>,
    weight: &FloatTensor<B>,
    bias: &FloatTensor<B>,
) -> FloatTensor<B> {
    let ([m, _, n], out) = B::with_values(x, |x_shape, x| {
        B::with_values(weight, |w_shape, w| {
            B::with_values(bias, |b_shape, b| {
                let [m, k, n] = dims(x_shape, w_shape, b_shape);
                let mut out = Vec::with_capacity(m * n);
                for _ in 0..m {
                    out.extend_from_slice(b);
                }
                add_product(&mut out, [m, k, n], View::rows(x, k), View::rows(w, n));
                ([m, k, n], out)
            })
        })
    });
    B::from_values(out, vec![m, n])
}

/// The gradients of x, W and b from the output's, each computed only where `want` asks for it.
fn backward_on<B: HostBuffers>(
    grad: &FloatTensor<B>,
    x: &FloatTensor<B>,
    weight: &FloatTensor<B>,
    want: [bool; 3],
) -> [Option<FloatTensor<B>>; 3] {
    B::with_values(grad, |_, g| {
        B::with_values(x, |x_shape, x| {
            B::with_values(weight, |w_shape, w| {
                let [m, k, n] = dims(x_shape, w_shape, &[w_shape[1]]);
                let d_x = want[0].then(|| {
                    let d_x = product([m, n, k], View::rows(g, n), View::transposed(w, n));
                    B::from_values(d_x, vec![m, k])
                });
                let d_w = want[1].then(|| {
                    let d_w = product([k, m, n], View::transposed(x, k), View::rows(g, n));
                    B::from_values(d_w, vec![k, n])
                });
                let d_b = want[2].then(|| {
                    let sums = value_sums(g, n).into_iter().map(|s| s as f32).collect();
                    B::from_values(sums, vec![n])
                });
                [d_x, d_w, d_b]
            })
        })
    })
}

/// Both CPU backends, through [`HostBuffers`].
macro_rules! host_impl {
    ($backend:ty) => {
        impl FusedLinearBackend for $backend {
            fn linear_rows(
                x: FloatTensor<Self>,
                weight: FloatTensor<Self>,
                bias: FloatTensor<Self>,
            ) -> FloatTensor<Self> {
                forward_on::<Self>(&x, &weight, &bias)
            }
        }
    };
}

host_impl!(Flex);
host_impl!(NdArray);

/// The op's node in the autodiff graph: it keeps x and W, each product's other factor.
#[derive(Debug)]
struct LinearBackward;

impl<B: HostBuffers> Backward<B, 3> for LinearBackward {
    type State = (FloatTensor<B>, FloatTensor<B>);

    fn backward(self, ops: Ops<Self::State, 3>, grads: &mut Gradients, _: &mut Checkpointer) {
        let grad = grads.consume::<B>(&ops.node);
        let (x, weight) = &ops.state;
        let want = ops.parents.each_ref().map(Option::is_some);
        let computed = backward_on::<B>(&grad, x, weight, want);
        for (node, g) in ops.parents.into_iter().zip(computed) {
            if let (Some(node), Some(g)) = (node, g) {
                grads.register::<B>(node.id, g);
            }
        }
    }
}

impl<B: FusedLinearBackend + HostBuffers, C: CheckpointStrategy> FusedLinearBackend
    for Autodiff<B, C>
{
    fn linear_rows(
        x: FloatTensor<Self>,
        weight: FloatTensor<Self>,
        bias: FloatTensor<Self>,
    ) -> FloatTensor<Self> {
        let output = forward_on::<B>(x.primitive(), weight.primitive(), bias.primitive());
        match LinearBackward
            .prepare::<C>([x.node(), weight.node(), bias.node()])
            .compute_bound()
            .stateful()
        {
            OpsKind::Tracked(prep) => {
                prep.finish((x.into_primitive(), weight.into_primitive()), output)
            }
            OpsKind::UnTracked(prep) => prep.finish(output),
        }
    }
}

/// `layer` on the rows of `x` ([m, d_input]): [m, d_output].
pub fn linear_rows(layer: &Linear, x: Tensor<2>) -> Tensor<2> {
    affine_rows(x, layer.weight.val(), layer.bias.as_ref().map(|b| b.val()))
}

/// `x` ([m, k]) · `weight` ([k, n]) + `bias` ([n]) as one op: a block of a Linear's weight, or a product with
/// no bias, whose zero bias takes no gradient.
pub fn affine_rows(x: Tensor<2>, weight: Tensor<2>, bias: Option<Tensor<1>>) -> Tensor<2> {
    let bias = bias.unwrap_or_else(|| Tensor::zeros([weight.dims()[1]], &weight.device()));
    Tensor::from_dispatch(<Dispatch as FusedLinearBackend>::linear_rows(
        x.into_dispatch(),
        weight.into_dispatch(),
        bias.into_dispatch(),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::device::DeviceChoice;
    use burn::nn::LinearConfig;
    use burn::tensor::Distribution;

    /// Values and the gradients of x, W and b equal Burn's Linear, on both backends, at a size small enough for
    /// one thread and two that are split in two, by rows and by columns. The tolerance is the f32 rounding of sums over 384 rows in another
    /// order; a wrong stride or a missed block is off by the values themselves.
    #[test]
    fn values_and_gradients_are_burns_linear() {
        for choice in [DeviceChoice::Ndarray, DeviceChoice::Flex] {
            for (m, k, n) in [(7, 5, 3), (384, 256, 128), (64, 96, 256)] {
                let device = choice.device().autodiff();
                let layer = LinearConfig::new(k, n).init(&device);
                let x = Tensor::<2>::random([m, k], Distribution::Normal(0.0, 1.0), &device)
                    .require_grad();
                let w = Tensor::<2>::random([m, n], Distribution::Normal(0.0, 1.0), &device);
                let ours = linear_rows(&layer, x.clone());
                let burns = layer.forward(x.clone());
                crate::model::assert_close_relative(ours.clone(), burns.clone(), 2e-4);
                let g_ours = (ours * w.clone()).sum().backward();
                let g_burn = (burns * w).sum().backward();
                let pairs = [
                    (x.grad(&g_ours), x.grad(&g_burn)),
                    (layer.weight.grad(&g_ours), layer.weight.grad(&g_burn)),
                ];
                for (a, b) in pairs {
                    crate::model::assert_close_relative(a.unwrap(), b.unwrap(), 2e-4);
                }
                let bias = layer.bias.as_ref().unwrap();
                crate::model::assert_close_relative(
                    bias.grad(&g_ours).unwrap(),
                    bias.grad(&g_burn).unwrap(),
                    2e-4,
                );
            }
        }
    }

    /// `set_product` overwrites whatever the buffer held (NaN here, as stale memory may be), on one thread and
    /// split in two either way, and writes zeros for k = 0; `add_product` adds onto the buffer.
    #[test]
    fn set_product_writes_every_value_and_reads_none() {
        for [m, k, n] in [[3, 4, 5], [384, 128, 128], [64, 96, 256], [6, 0, 4]] {
            let a: Vec<f32> = (0..m * k).map(|i| (i % 7) as f32 - 3.0).collect();
            let b: Vec<f32> = (0..k * n).map(|i| (i % 5) as f32 * 0.5 - 1.0).collect();
            let expected: Vec<f32> = (0..m * n)
                .map(|o| (0..k).map(|p| a[o / n * k + p] * b[p * n + o % n]).sum())
                .collect();
            let mut stale = vec![MaybeUninit::new(f32::NAN); m * n];
            set_product(&mut stale, [m, k, n], View::rows(&a, k), View::rows(&b, n));
            // SAFETY: every value was initialised (with NaN) before the product.
            let written: Vec<f32> = stale.iter().map(|v| unsafe { v.assume_init() }).collect();
            let mut added = vec![1.0f32; m * n];
            add_product(&mut added, [m, k, n], View::rows(&a, k), View::rows(&b, n));
            for ((&w, &s), &e) in written.iter().zip(&added).zip(&expected) {
                assert!(
                    (w - e).abs() <= 1e-3 * (1.0 + e.abs()),
                    "[{m}, {k}, {n}]: {w} vs {e}"
                );
                assert!(
                    (s - 1.0 - e).abs() <= 1e-3 * (1.0 + e.abs()),
                    "[{m}, {k}, {n}]: {s} vs 1 + {e}"
                );
            }
            assert_eq!(
                product([m, k, n], View::rows(&a, k), View::rows(&b, n)),
                written
            );
        }
    }

    /// Without autodiff, and with an input that does not need its gradient, the op still runs.
    #[test]
    fn runs_without_autodiff_and_without_an_input_gradient() {
        let device = DeviceChoice::Flex.device();
        let layer = LinearConfig::new(2, 2).init(&device);
        let x = Tensor::<2>::from_floats([[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]], &device);
        crate::model::assert_close_relative(linear_rows(&layer, x.clone()), layer.forward(x), 1e-6);
        let device = device.autodiff();
        let layer = LinearConfig::new(2, 2).init(&device);
        let x = Tensor::<2>::from_floats([[1.0, 2.0]], &device);
        let grads = linear_rows(&layer, x.clone()).sum().backward();
        assert!(x.grad(&grads).is_none());
        assert!(layer.weight.grad(&grads).is_some());
    }
}
