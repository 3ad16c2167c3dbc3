//! The matrix product of a few rows (a few poses, a few planner seeds): `out = x w` with `x`
//! of `rows` x `k`, `w` of `k` x `n`, all row-major, on the calling thread.
//!
//! The `gemm` crate packs its right operand on every call; with a few rows that packing is most
//! of the work (8 poses through the 8 x 512 field: 4.5 ms against candle's 2.4 ms, issue 42).
//! Here `w` is read as it lies: a strip of [`LANES`] columns is walked down its `k` rows once per
//! group of [`GROUP`] rows of `x`, the group's products held in registers, so each weight is read
//! once per group and the strip stays in cache across the groups. The `gemm` path
//! ([`super::matmul::matmul`]) is the reference; the test below ties them.

/// Rows of `x` whose products share one read of a weight.
pub const GROUP: usize = 4;

/// Columns of a strip (two AVX2 registers, one AVX-512 register).
pub const LANES: usize = 16;

/// `out (rows x n) = x (rows x k) * w (k x n)`, every matrix row-major and dense.
///
/// # Panics
/// If a slice is shorter than its matrix (a bug of the caller, not of its input).
pub fn product(rows: usize, k: usize, n: usize, x: &[f32], w: &[f32], out: &mut [f32]) {
    assert!(
        x.len() >= rows * k && w.len() >= k * n && out.len() >= rows * n,
        "few::product: {rows} x {k} x {n} past a slice ({}, {}, {})",
        x.len(),
        w.len(),
        out.len()
    );
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU has the features the function is compiled for.
            return unsafe { product_avx512(rows, k, n, x, w, out) };
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
            // SAFETY: as above.
            return unsafe { product_avx2(rows, k, n, x, w, out) };
        }
    }
    product_generic::<false>(rows, k, n, x, w, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma")]
unsafe fn product_avx512(rows: usize, k: usize, n: usize, x: &[f32], w: &[f32], out: &mut [f32]) {
    product_generic::<true>(rows, k, n, x, w, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn product_avx2(rows: usize, k: usize, n: usize, x: &[f32], w: &[f32], out: &mut [f32]) {
    product_generic::<true>(rows, k, n, x, w, out)
}

#[inline(always)]
fn product_generic<const FMA: bool>(rows: usize, k: usize, n: usize, x: &[f32], w: &[f32], out: &mut [f32]) {
    let full = n / LANES * LANES;
    for c in (0..full).step_by(LANES) {
        let mut r = 0;
        while r < rows {
            match rows - r {
                1 => strip::<1, FMA>(r, c, k, n, x, w, out),
                2 => strip::<2, FMA>(r, c, k, n, x, w, out),
                3 => strip::<3, FMA>(r, c, k, n, x, w, out),
                _ => strip::<GROUP, FMA>(r, c, k, n, x, w, out),
            }
            r += GROUP;
        }
    }
    // The last columns, fewer than a strip (the output layer's 5, the first layer's inputs).
    if full < n {
        for r in 0..rows {
            let xr = &x[r * k..(r + 1) * k];
            let o = &mut out[r * n + full..(r + 1) * n];
            o.fill(0.0);
            for (j, &a) in xr.iter().enumerate() {
                for (v, &b) in o.iter_mut().zip(&w[j * n + full..(j + 1) * n]) {
                    *v = super::rows::madd::<FMA>(a, b, *v);
                }
            }
        }
    }
}

/// Columns `c..c + LANES` of rows `r..r + R` of the product.
#[inline(always)]
fn strip<const R: usize, const FMA: bool>(
    r: usize,
    c: usize,
    k: usize,
    n: usize,
    x: &[f32],
    w: &[f32],
    out: &mut [f32],
) {
    let mut acc = [[0f32; LANES]; R];
    let xs: [&[f32]; R] = std::array::from_fn(|i| &x[(r + i) * k..(r + i + 1) * k]);
    for j in 0..k {
        let wj: &[f32; LANES] = w[j * n + c..j * n + c + LANES].try_into().expect("a strip of LANES");
        for i in 0..R {
            let a = xs[i][j];
            for l in 0..LANES {
                acc[i][l] = super::rows::madd::<FMA>(a, wj[l], acc[i][l]);
            }
        }
    }
    for (i, a) in acc.iter().enumerate() {
        out[(r + i) * n + c..(r + i) * n + c + LANES].copy_from_slice(a);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_few_row_product_equals_the_gemm_one_for_every_remainder() {
        // Rows 1..9 cover every group remainder; columns a strip's multiple, with a tail, and
        // fewer than a strip.
        for (k, n) in [(7, 512), (256, 40), (512, 5), (33, 16)] {
            for rows in 1..=9 {
                let x: Vec<f32> = (0..rows * k).map(|i| ((i * 7919) % 13) as f32 * 0.25 - 1.5).collect();
                let w: Vec<f32> = (0..k * n).map(|i| ((i * 104_729) % 11) as f32 * 0.125 - 0.6).collect();
                let mut want = vec![0f32; rows * n];
                super::super::matmul::matmul(1, (rows, n, k), &mut want, (1, n), &x, (1, k), &w, (1, n));
                let mut got = vec![f32::NAN; rows * n];
                product(rows, k, n, &x, &w, &mut got);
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
