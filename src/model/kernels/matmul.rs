//! The matrix product of the hand-fused paths (`fused`, `fast_field`): the `gemm` crate, as
//! candle's CPU backend calls it, over row- or column-strided f32 slices.
//!
//! Threads (measured on 2 cores by `cargo bench --bench train_step`): a product is cut along
//! the columns of its result into [`tasks_per_thread`] x threads single-threaded gemm calls,
//! which rayon spreads over its threads. On a quiet machine that ran a 256 x 512 x 512 product
//! at 183-230 GFLOP/s against 158-165 for gemm's own split, and the batch-256 train step 20-25%
//! faster. Beside a busy thread, though, gemm's own split slowed the step 1.42x (about the
//! 1.5x of three threads sharing two cores), the pieces 1.8-2.0x. `NGDF_GEMM_TASKS=0` (or
//! [`set_tasks_per_thread`]`(0)`) selects gemm's own split, for a machine shared with other
//! work; the default is for a machine of one's own, as every measurement here assumes.

use std::sync::atomic::{AtomicUsize, Ordering};

/// Products smaller than this many multiply-adds run on the calling thread alone.
const PARALLEL_MIN_MACS: usize = 1 << 18;

/// Pieces narrower than this (rows or columns) cost more in packing than they gain.
const MIN_PIECE: usize = 32;

/// The default of [`tasks_per_thread`].
pub const DEFAULT_TASKS_PER_THREAD: usize = 4;

/// `usize::MAX` until read from `NGDF_GEMM_TASKS`.
static TASKS_PER_THREAD: AtomicUsize = AtomicUsize::new(usize::MAX);

/// Pieces per thread a large product is cut into (0: gemm's own one-share-per-thread split):
/// `NGDF_GEMM_TASKS` if set to a number, else [`DEFAULT_TASKS_PER_THREAD`].
pub fn tasks_per_thread() -> usize {
    match TASKS_PER_THREAD.load(Ordering::Relaxed) {
        usize::MAX => {
            let tasks = std::env::var("NGDF_GEMM_TASKS")
                .ok()
                .and_then(|v| v.trim().parse().ok())
                .unwrap_or(DEFAULT_TASKS_PER_THREAD)
                .min(64);
            TASKS_PER_THREAD.store(tasks, Ordering::Relaxed);
            tasks
        }
        tasks => tasks,
    }
}

/// Sets [`tasks_per_thread`] for the whole process (at most 64).
pub fn set_tasks_per_thread(tasks: usize) {
    TASKS_PER_THREAD.store(tasks.min(64), Ordering::Relaxed);
}

/// Strides of a matrix in a slice: (between columns, between rows).
pub type Strides = (usize, usize);

fn span((cs, rs): Strides, rows: usize, cols: usize) -> usize {
    if rows == 0 || cols == 0 { 0 } else { (rows - 1) * rs + (cols - 1) * cs + 1 }
}

/// A pointer that may cross threads: each piece writes its own columns of `dst`.
#[derive(Clone, Copy)]
struct Shared(*mut f32);
// SAFETY: the pieces of one product write disjoint columns of dst and only read lhs and rhs.
unsafe impl Send for Shared {}
unsafe impl Sync for Shared {}

/// `dst (m x n) = lhs (m x k) * rhs (k x n)` on up to `threads` threads, cut as
/// [`tasks_per_thread`] says.
///
/// # Panics
/// If a stride reaches past the end of its slice (a bug of the caller, not of its input).
#[allow(clippy::too_many_arguments)]
pub fn matmul(
    threads: usize,
    dims: (usize, usize, usize),
    dst: &mut [f32],
    dst_s: Strides,
    lhs: &[f32],
    lhs_s: Strides,
    rhs: &[f32],
    rhs_s: Strides,
) {
    matmul_split(tasks_per_thread(), threads, dims, dst, dst_s, lhs, lhs_s, rhs, rhs_s)
}

/// [`matmul`] cut into `tasks_per_thread` x `threads` pieces (0: gemm's own split).
#[allow(clippy::too_many_arguments)]
pub fn matmul_split(
    tasks_per_thread: usize,
    threads: usize,
    (m, n, k): (usize, usize, usize),
    dst: &mut [f32],
    dst_s: Strides,
    lhs: &[f32],
    lhs_s: Strides,
    rhs: &[f32],
    rhs_s: Strides,
) {
    assert!(
        dst.len() >= span(dst_s, m, n) && lhs.len() >= span(lhs_s, m, k) && rhs.len() >= span(rhs_s, k, n),
        "matmul: strides reach past a slice ({m} x {n} x {k})"
    );
    if m == 0 || n == 0 {
        return;
    }
    // SAFETY (all calls below): the assert keeps every element a piece reaches inside its
    // slice; dst is borrowed mutably, so it aliases neither input.
    let piece = |dst: *mut f32,
                 lhs: *const f32,
                 rhs: *const f32,
                 (m, n): (usize, usize),
                 par: gemm::Parallelism| unsafe {
        gemm::gemm(
            m,
            n,
            k,
            dst,
            dst_s.0 as isize,
            dst_s.1 as isize,
            false,
            lhs,
            lhs_s.0 as isize,
            lhs_s.1 as isize,
            rhs,
            rhs_s.0 as isize,
            rhs_s.1 as isize,
            0.0,
            1.0,
            false,
            false,
            false,
            par,
        )
    };
    let tasks = tasks_per_thread * threads;
    if threads <= 1 || m * n * k < PARALLEL_MIN_MACS {
        return piece(dst.as_mut_ptr(), lhs.as_ptr(), rhs.as_ptr(), (m, n), gemm::Parallelism::None);
    }
    // Pieces cut along the columns of dst; with more rows than columns each piece would repack
    // the whole right operand, and gemm's own split did better (1024 x 512 x 512: 252 GFLOP/s
    // against 222 in 8 pieces; 256 x 512 x 512: 158 against 230).
    if tasks == 0 || m > n {
        return piece(
            dst.as_mut_ptr(),
            lhs.as_ptr(),
            rhs.as_ptr(),
            (m, n),
            gemm::Parallelism::Rayon(threads),
        );
    }
    let len = n;
    let size = len.div_ceil(tasks).max(MIN_PIECE).next_multiple_of(16).min(len);
    let pieces = len.div_ceil(size);
    let (d, l, r) =
        (Shared(dst.as_mut_ptr()), Shared(lhs.as_ptr() as *mut f32), Shared(rhs.as_ptr() as *mut f32));
    use rayon::prelude::*;
    (0..pieces).into_par_iter().for_each(|p| {
        let (d, l, r) = (d, l, r);
        let start = p * size;
        let width = size.min(len - start);
        // SAFETY: the offsets stay inside the spans checked above (start < n).
        unsafe {
            piece(
                d.0.add(start * dst_s.0),
                l.0,
                r.0.add(start * rhs_s.0),
                (m, width),
                gemm::Parallelism::None,
            )
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_split_product_equals_the_naive_one_for_every_layout() {
        // More columns than rows (cut into pieces) and more rows than columns (gemm's split).
        for (m, n, k) in [(70, 150, 40), (150, 70, 40)] {
            let a: Vec<f32> = (0..m * k).map(|i| ((i * 7919) % 13) as f32 - 6.0).collect();
            let b: Vec<f32> = (0..k * n).map(|i| ((i * 104_729) % 11) as f32 - 5.0).collect();
            let want = |i: usize, j: usize, a_s: Strides, b_s: Strides| -> f32 {
                (0..k).map(|t| a[i * a_s.1 + t * a_s.0] * b[t * b_s.1 + j * b_s.0]).sum()
            };
            for tasks in [0, 1, 4] {
                // a row-major or transposed, b row-major or transposed, dst row-major or transposed.
                for (a_s, b_s, d_s) in
                    [((1, k), (1, n), (1, n)), ((m, 1), (k, 1), (m, 1)), ((1, k), (k, 1), (1, n))]
                {
                    let mut c = vec![0f32; m * n];
                    matmul_split(tasks, 2, (m, n, k), &mut c, d_s, &a, a_s, &b, b_s);
                    for i in 0..m {
                        for j in 0..n {
                            assert_eq!(
                                c[i * d_s.1 + j * d_s.0],
                                want(i, j, a_s, b_s),
                                "{m} x {n}, tasks {tasks} at ({i}, {j})"
                            );
                        }
                    }
                }
            }
        }
    }
}
