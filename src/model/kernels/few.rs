//! The matrix product of a few rows (a few poses, a few planner seeds): `out = x w` with `x`
//! of `rows` x `k`, `w` of `k` x `n`, all row-major; on the calling thread, or a large one in
//! two column halves on two of rayon's threads.
//!
//! The `gemm` crate packs its right operand on every call; with a few rows that packing is most
//! of the work (8 poses through the 8 x 512 field: 4.5 ms against candle's 2.4 ms, issue 42).
//! Here `w` is read as it lies: a strip of [`LANES`] columns is walked down its `k` rows once per
//! group of [`GROUP`] rows of `x`, the group's products held in registers, so each weight is read
//! once per group and the strip stays in cache across the groups. The `gemm` path
//! ([`super::matmul::matmul`]) is the reference; the test below ties them.

/// Rows of `x` whose products share one read of a weight.
pub const GROUP: usize = 4;

/// Columns of a strip (two AVX2 registers).
pub const LANES: usize = 16;

/// Columns of a strip where the CPU has AVX-512 and the strip's weights fit in half of a 64 KiB
/// L1 ([`WIDE_STRIP_BYTES`]): two of its registers a row, so a group's 4 rows keep 8 independent
/// sums in flight as the AVX2 strip does. (With one register a row an AMD EPYC Zen 5 ran 8 poses
/// of the 4 x 256 field in 70-77 us, with two in 55-56; the 8 x 512 field's strip of 512 x 32
/// weights no longer stays in L1 and gained nothing, so it keeps 16; groups of 8 rows spilled.)
/// Every product element is the same sum in the same order whatever the strip, so the choice
/// changes no bit.
pub const LANES_AVX512_WIDE: usize = 32;

/// The most bytes of weights a wide strip may span (`k` x 32 x 4).
const WIDE_STRIP_BYTES: usize = 32 * 1024;

/// Products of at least this many multiply-adds are cut into column halves on two threads.
const SPLIT_MIN_MACS: usize = 1 << 20;

/// `out (rows x n) = x (rows x k) * w (k x n)`, every matrix row-major and dense; a large
/// product on two of rayon's threads, each its own columns (the same sums either way).
///
/// # Panics
/// If a slice is shorter than its matrix (a bug of the caller, not of its input).
pub fn product(rows: usize, k: usize, n: usize, x: &[f32], w: &[f32], out: &mut [f32]) {
    let half = (n / 2).next_multiple_of(LANES);
    let shared = Out(out.as_mut_ptr(), out.len());
    if rows * k * n < SPLIT_MIN_MACS || rayon::current_num_threads() < 2 || half >= n {
        return columns(rows, k, n, 0..n, x, w, shared);
    }
    // Each half writes its own columns of every row, through short-lived slices of exactly
    // those elements.
    rayon::join(|| columns(rows, k, n, 0..half, x, w, shared), || columns(rows, k, n, half..n, x, w, shared));
}

/// The product's `out`, shared by the two halves of [`product`].
#[derive(Clone, Copy)]
struct Out(*mut f32, usize);
// SAFETY: the halves write disjoint columns of out (each through `Out::range` of its own
// elements only) and only read x and w; out outlives both (rayon::join returns after them).
unsafe impl Send for Out {}
unsafe impl Sync for Out {}

impl Out {
    /// Elements `start..start + len`, which no other thread touches while the slice lives.
    #[allow(clippy::mut_from_ref)]
    fn range(&self, start: usize, len: usize) -> &mut [f32] {
        assert!(start + len <= self.1, "few::product: {start}+{len} past {}", self.1);
        // SAFETY: in bounds (above); the callers' ranges are disjoint between threads.
        unsafe { std::slice::from_raw_parts_mut(self.0.add(start), len) }
    }
}

/// Columns `cols` of the product (`cols.start` a multiple of [`LANES`]).
fn columns(rows: usize, k: usize, n: usize, cols: std::ops::Range<usize>, x: &[f32], w: &[f32], out: Out) {
    assert!(
        x.len() >= rows * k && w.len() >= k * n && out.1 >= rows * n,
        "few::product: {rows} x {k} x {n} past a slice ({}, {}, {})",
        x.len(),
        w.len(),
        out.1
    );
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU has the features the function is compiled for.
            return unsafe { product_avx512(rows, k, n, cols, x, w, out) };
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
            // SAFETY: as above.
            return unsafe { product_avx2(rows, k, n, cols, x, w, out) };
        }
    }
    product_generic::<false, LANES>(rows, k, n, cols, x, w, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma")]
unsafe fn product_avx512(rows: usize, k: usize, n: usize, cols: Cols, x: &[f32], w: &[f32], out: Out) {
    if k * LANES_AVX512_WIDE * 4 <= WIDE_STRIP_BYTES {
        product_generic::<true, LANES_AVX512_WIDE>(rows, k, n, cols, x, w, out)
    } else {
        product_generic::<true, LANES>(rows, k, n, cols, x, w, out)
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn product_avx2(rows: usize, k: usize, n: usize, cols: Cols, x: &[f32], w: &[f32], out: Out) {
    product_generic::<true, LANES>(rows, k, n, cols, x, w, out)
}

type Cols = std::ops::Range<usize>;

#[inline(always)]
fn product_generic<const FMA: bool, const L: usize>(
    rows: usize,
    k: usize,
    n: usize,
    cols: Cols,
    x: &[f32],
    w: &[f32],
    out: Out,
) {
    let full = cols.start + (cols.end - cols.start) / L * L;
    for c in (cols.start..full).step_by(L) {
        let mut r = 0;
        while r < rows {
            match rows - r {
                1 => strip::<1, FMA, L>(r, c, k, n, x, w, out),
                2 => strip::<2, FMA, L>(r, c, k, n, x, w, out),
                3 => strip::<3, FMA, L>(r, c, k, n, x, w, out),
                _ => strip::<GROUP, FMA, L>(r, c, k, n, x, w, out),
            }
            r += GROUP;
        }
    }
    // The last columns, fewer than a strip (the output layer's 5, the first layer's inputs).
    if full < cols.end {
        for r in 0..rows {
            let xr = &x[r * k..(r + 1) * k];
            let o = out.range(r * n + full, cols.end - full);
            o.fill(0.0);
            for (j, &a) in xr.iter().enumerate() {
                for (v, &b) in o.iter_mut().zip(&w[j * n + full..j * n + cols.end]) {
                    *v = super::rows::madd::<FMA>(a, b, *v);
                }
            }
        }
    }
}

/// Columns `c..c + L` of rows `r..r + R` of the product.
#[inline(always)]
fn strip<const R: usize, const FMA: bool, const L: usize>(
    r: usize,
    c: usize,
    k: usize,
    n: usize,
    x: &[f32],
    w: &[f32],
    out: Out,
) {
    let mut acc = [[0f32; L]; R];
    let xs: [&[f32]; R] = std::array::from_fn(|i| &x[(r + i) * k..(r + i + 1) * k]);
    for j in 0..k {
        let wj: &[f32; L] = w[j * n + c..j * n + c + L].try_into().expect("a strip of L");
        for i in 0..R {
            let a = xs[i][j];
            for l in 0..L {
                acc[i][l] = super::rows::madd::<FMA>(a, wj[l], acc[i][l]);
            }
        }
    }
    for (i, a) in acc.iter().enumerate() {
        out.range((r + i) * n + c, L).copy_from_slice(a);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_few_row_product_equals_the_gemm_one_for_every_remainder() {
        // Rows 1..17 cover every group remainder, several groups deep; columns a strip's multiple, with a tail, and
        // fewer than a strip.
        for (k, n) in [(7, 512), (256, 40), (512, 5), (33, 16), (512, 512)] {
            for rows in 1..=17 {
                let x: Vec<f32> = (0..rows * k).map(|i| ((i * 7919) % 13) as f32 * 0.25 - 1.5).collect();
                let w: Vec<f32> = (0..k * n).map(|i| ((i * 104_729) % 11) as f32 * 0.125 - 0.6).collect();
                let mut want = vec![0f32; rows * n];
                super::super::matmul::matmul(1, (rows, n, k), &mut want, (1, n), &x, (1, k), &w, (1, n));
                let mut got = vec![f32::NAN; rows * n];
                product(rows, k, n, &x, &w, &mut got);
                // Cut in two halves on two threads: the same sums.
                let mut halves = vec![f32::NAN; rows * n];
                let two = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
                two.install(|| product(rows, k, n, &x, &w, &mut halves));
                assert_eq!(halves, got, "{rows} x {k} x {n} in halves");
                // Every strip width gives the same bits (each element one sum in one order).
                for fma in [false, true] {
                    let (mut narrow, mut wide) = (vec![f32::NAN; rows * n], vec![f32::NAN; rows * n]);
                    let (o16, o32) =
                        (Out(narrow.as_mut_ptr(), narrow.len()), Out(wide.as_mut_ptr(), wide.len()));
                    if fma {
                        product_generic::<true, 16>(rows, k, n, 0..n, &x, &w, o16);
                        product_generic::<true, 32>(rows, k, n, 0..n, &x, &w, o32);
                    } else {
                        product_generic::<false, 16>(rows, k, n, 0..n, &x, &w, o16);
                        product_generic::<false, 32>(rows, k, n, 0..n, &x, &w, o32);
                    }
                    assert_eq!(narrow, wide, "{rows} x {k} x {n}: strips of 16 and 32 (fma {fma})");
                }
                for (i, (a, b)) in got.iter().zip(&want).enumerate() {
                    assert!(
                        (a - b).abs() <= 1e-4 * (1.0 + b.abs()),
                        "{rows} x {k} x {n}: element {i} is {a}, gemm's {b}"
                    );
                }
            }
        }
    }
}
