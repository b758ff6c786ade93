//! Host matrix products on the gemm crate, for the linear ops.

use std::mem::MaybeUninit;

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

/// Multiply-adds from which a product below [`PARALLEL_MIN`] is split in two, half on [`super::helper_thread`]'s thread.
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
        super::helper_thread::join(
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

#[cfg(test)]
mod tests {
    use super::*;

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
}
