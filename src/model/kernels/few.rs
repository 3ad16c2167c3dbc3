//! The matrix product of a few rows (a few poses, a few planner seeds): `out = x w` with `x`
//! of `rows` x `k` and `w` of `k` x `n`, packed once ([`Packed`]); on the calling thread.
//!
//! The `gemm` crate packs its right operand on every call; with a few rows that packing is most
//! of the work (8 poses through the 8 x 512 field: 4.5 ms against candle's 2.4 ms, issue 42).
//! A frozen field's weights never change, so here they are packed once, when the evaluator is
//! built: strips of [`LANES`] columns, each strip's `k` rows contiguous. A block of rows walks a
//! strip (or two side by side) from its first row to its last, the block's sums held in
//! registers, so each weight is read once per block as one sequential stream. (Walking the
//! strips of the unpacked matrix instead, a stride of `n` floats a step, ran one 512 x 512
//! layer 2-3x slower than gemm on an AMD EPYC Zen 5: `cargo bench --bench field`.) Two threads,
//! each half of the strips, gained nothing there up to 16 rows of 512 x 512 (the rayon join
//! costs what the second core gives), so the product stays on one.
//!
//! Every element of the product is one sum in one order, `((0 + x_0 w_0) + x_1 w_1) + ...`,
//! fused where the CPU has FMA, whatever the block, the strip count or the thread split: the
//! same bits as [`reference`], which the tests hold it to (and to the `gemm` path,
//! [`super::matmul::matmul`], within rounding).

/// Columns of a strip: one AVX-512 register, two AVX2 ones.
pub const LANES: usize = 16;

/// The most rows of a block where the CPU has AVX-512: with two strips side by side, 16 of its
/// 32 registers hold sums, enough independent multiply-adds in flight to fill both FMA units.
const ROWS_AVX512: usize = 8;

/// The most rows of a block on AVX2: 12 of its 16 registers hold sums (two a row).
const ROWS_AVX2: usize = 6;

/// The most rows of a block without either.
const ROWS_GENERIC: usize = 4;

/// A `k` x `n` matrix (row-major) packed for [`product`]: `ceil(n / LANES)` strips of
/// [`LANES`] columns, each strip's `k` rows contiguous, the last strip padded with zeros.
#[derive(Debug, Clone, PartialEq)]
pub struct Packed {
    k: usize,
    n: usize,
    data: Vec<f32>,
}

impl Packed {
    /// `w` (`k` rows of `n`, row-major) in strips.
    ///
    /// # Panics
    /// If `w` is not `k * n` long (a bug of the caller, not of its input).
    pub fn new(k: usize, n: usize, w: &[f32]) -> Packed {
        assert_eq!(w.len(), k * n, "few::Packed: {} weights for {k} x {n}", w.len());
        let strips = n.div_ceil(LANES);
        let mut data = vec![0f32; strips * k * LANES];
        for (j, row) in w.chunks_exact(n.max(1)).enumerate().take(k) {
            for (c, v) in row.iter().enumerate() {
                data[(c / LANES) * k * LANES + j * LANES + c % LANES] = *v;
            }
        }
        Packed { k, n, data }
    }

    /// Rows of the matrix (the product's inner dimension).
    pub fn k(&self) -> usize {
        self.k
    }

    /// Columns of the matrix.
    pub fn n(&self) -> usize {
        self.n
    }

    fn strips(&self) -> usize {
        self.n.div_ceil(LANES)
    }
}

/// `out (rows x n) = x (rows x k) * w (k x n)`, `x` and `out` row-major and dense.
///
/// # Panics
/// If `x` or `out` is shorter than its matrix (a bug of the caller, not of its input).
pub fn product(rows: usize, x: &[f32], w: &Packed, out: &mut [f32]) {
    let (k, n) = (w.k, w.n);
    assert!(
        x.len() >= rows * k && out.len() >= rows * n,
        "few::product: {rows} x {k} x {n} past a slice ({}, {})",
        x.len(),
        out.len()
    );
    columns(rows, x, w, 0..w.strips(), out)
}

/// The product by its definition, one element at a time, each the same sum in the same order
/// as [`product`]'s (fused when `fma`): the reference its tests hold it to, bit for bit.
pub fn reference(rows: usize, k: usize, n: usize, x: &[f32], w: &[f32], out: &mut [f32], fma: bool) {
    for r in 0..rows {
        for c in 0..n {
            let mut acc = 0f32;
            for j in 0..k {
                acc = if fma {
                    x[r * k + j].mul_add(w[j * n + c], acc)
                } else {
                    x[r * k + j] * w[j * n + c] + acc
                };
            }
            out[r * n + c] = acc;
        }
    }
}

/// Whether [`product`] fuses its multiply-adds on this CPU (the `fma` of [`reference`] that
/// gives its bits).
pub fn fuses() -> bool {
    kernel() != Kernel::Portable
}

/// The kernels of [`product`], widest first (only the portable one off x86-64).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
enum Kernel {
    Avx512,
    Avx2,
    Portable,
}

/// The widest kernel this CPU runs.
fn kernel() -> Kernel {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            return Kernel::Avx512;
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
            return Kernel::Avx2;
        }
    }
    Kernel::Portable
}

type Strips = std::ops::Range<usize>;

/// Strips `strips` of the product, on the widest kernel the CPU runs.
fn columns(rows: usize, x: &[f32], w: &Packed, strips: Strips, out: &mut [f32]) {
    match kernel() {
        // SAFETY: the CPU has the features the function is compiled for; `product` checked the
        // slices' lengths.
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx512 => unsafe { avx512::columns(rows, x, w, strips, out) },
        // SAFETY: as above.
        #[cfg(target_arch = "x86_64")]
        Kernel::Avx2 => unsafe { avx2::columns(rows, x, w, strips, out) },
        _ => generic_columns(rows, x, w, strips, out),
    }
}

/// Rows `0..rows` in blocks of at most `most`, as even as they go (9 rows in blocks of at most
/// 8: 5 and 4, so no block of one re-reads the weights for a single row): `(first, rows)`.
fn blocks(rows: usize, most: usize) -> impl Iterator<Item = (usize, usize)> {
    let count = rows.div_ceil(most).max(1);
    (0..count).map(move |b| {
        let (start, end) = (b * rows / count, (b + 1) * rows / count);
        (start, end - start)
    })
}

/// Writes a block's sums (`R` rows of `LANES` columns from strip `s`) into `out`, the
/// padding columns of the last strip left out.
fn store<const R: usize>(sums: &[[f32; LANES]; R], r: usize, s: usize, n: usize, out: &mut [f32]) {
    let c0 = s * LANES;
    let len = LANES.min(n - c0);
    for (i, row) in sums.iter().enumerate() {
        out[(r + i) * n + c0..(r + i) * n + c0 + len].copy_from_slice(&row[..len]);
    }
}

/// Rows `r..r + R` times strip `s`, portably (unfused).
fn generic_block<const R: usize>(r: usize, s: usize, x: &[f32], w: &Packed, out: &mut [f32]) {
    let k = w.k;
    let strip = &w.data[s * k * LANES..(s + 1) * k * LANES];
    let mut acc = [[0f32; LANES]; R];
    for (j, wj) in strip.chunks_exact(LANES).enumerate() {
        for (i, a) in acc.iter_mut().enumerate() {
            let xi = x[(r + i) * k + j];
            for (v, b) in a.iter_mut().zip(wj) {
                *v += xi * b;
            }
        }
    }
    store(&acc, r, s, w.n, out);
}

fn generic_columns(rows: usize, x: &[f32], w: &Packed, strips: Strips, out: &mut [f32]) {
    for s in strips {
        for (r, len) in blocks(rows, ROWS_GENERIC) {
            match len {
                0 => {}
                1 => generic_block::<1>(r, s, x, w, out),
                2 => generic_block::<2>(r, s, x, w, out),
                3 => generic_block::<3>(r, s, x, w, out),
                _ => generic_block::<4>(r, s, x, w, out),
            }
        }
    }
}

/// Calls `$block::<R, S>(r, s, ..)` for a block of `$len` rows (1 to 8).
macro_rules! dispatch_rows {
    ($block:ident, $len:expr, $s_count:literal, $($arg:expr),*) => {
        match $len {
            0 => {}
            1 => $block::<1, $s_count>($($arg),*),
            2 => $block::<2, $s_count>($($arg),*),
            3 => $block::<3, $s_count>($($arg),*),
            4 => $block::<4, $s_count>($($arg),*),
            5 => $block::<5, $s_count>($($arg),*),
            6 => $block::<6, $s_count>($($arg),*),
            7 => $block::<7, $s_count>($($arg),*),
            _ => $block::<8, $s_count>($($arg),*),
        }
    };
}

#[cfg(target_arch = "x86_64")]
mod avx512 {
    use std::arch::x86_64::*;

    use super::{LANES, Packed, ROWS_AVX512, Strips, blocks, store};

    /// Rows `r..r + R` times strips `s..s + S`: `R * S` sums in registers, the strips read as
    /// `S` sequential streams.
    ///
    /// # Safety
    /// The CPU has AVX-512F; `x` holds rows `r..r + R` of `w.k` and `w` strips `s..s + S`.
    #[inline]
    #[target_feature(enable = "avx512f,avx2,fma")]
    unsafe fn block<const R: usize, const S: usize>(
        r: usize,
        s: usize,
        x: &[f32],
        w: &Packed,
        out: &mut [f32],
    ) {
        let k = w.k;
        debug_assert!(x.len() >= (r + R) * k && w.data.len() >= (s + S) * k * LANES);
        let mut acc = [[_mm512_setzero_ps(); S]; R];
        // SAFETY (the reads below): in bounds by the function's contract.
        let (wp, xp) = unsafe { (w.data.as_ptr().add(s * k * LANES), x.as_ptr().add(r * k)) };
        for j in 0..k {
            let mut wj = [_mm512_setzero_ps(); S];
            for (t, v) in wj.iter_mut().enumerate() {
                *v = unsafe { _mm512_loadu_ps(wp.add(t * k * LANES + j * LANES)) };
            }
            for (i, a) in acc.iter_mut().enumerate() {
                let xi = _mm512_set1_ps(unsafe { *xp.add(i * k + j) });
                for (v, b) in a.iter_mut().zip(&wj) {
                    *v = _mm512_fmadd_ps(xi, *b, *v);
                }
            }
        }
        for t in 0..S {
            let mut sums = [[0f32; LANES]; R];
            for (row, a) in sums.iter_mut().zip(&acc) {
                // SAFETY: a row of sums holds LANES floats.
                unsafe { _mm512_storeu_ps(row.as_mut_ptr(), a[t]) };
            }
            store(&sums, r, s + t, w.n, out);
        }
    }

    /// # Safety
    /// The CPU has AVX-512F; `x` holds `rows` rows of `w.k`.
    #[target_feature(enable = "avx512f,avx2,fma")]
    pub(super) unsafe fn columns(rows: usize, x: &[f32], w: &Packed, strips: Strips, out: &mut [f32]) {
        let mut s = strips.start;
        while s < strips.end {
            let two = s + 2 <= strips.end;
            for (r, len) in blocks(rows, ROWS_AVX512) {
                // SAFETY: the rows and strips are the product's.
                unsafe {
                    if two {
                        dispatch_rows!(block, len, 2, r, s, x, w, out)
                    } else {
                        dispatch_rows!(block, len, 1, r, s, x, w, out)
                    }
                }
            }
            s += if two { 2 } else { 1 };
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use std::arch::x86_64::*;

    use super::{LANES, Packed, ROWS_AVX2, Strips, blocks, store};

    /// Rows `r..r + R` times strip `s`: `2 R` sums in registers (a strip is two of them).
    ///
    /// # Safety
    /// The CPU has AVX2 and FMA; `x` holds rows `r..r + R` of `w.k` and `w` strip `s`.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn block<const R: usize, const S: usize>(
        r: usize,
        s: usize,
        x: &[f32],
        w: &Packed,
        out: &mut [f32],
    ) {
        let k = w.k;
        debug_assert!(S == 1 && x.len() >= (r + R) * k && w.data.len() >= (s + 1) * k * LANES);
        let mut acc = [[_mm256_setzero_ps(); 2]; R];
        // SAFETY (the reads below): in bounds by the function's contract.
        let (wp, xp) = unsafe { (w.data.as_ptr().add(s * k * LANES), x.as_ptr().add(r * k)) };
        for j in 0..k {
            let wj = unsafe { [_mm256_loadu_ps(wp.add(j * LANES)), _mm256_loadu_ps(wp.add(j * LANES + 8))] };
            for (i, a) in acc.iter_mut().enumerate() {
                let xi = _mm256_set1_ps(unsafe { *xp.add(i * k + j) });
                a[0] = _mm256_fmadd_ps(xi, wj[0], a[0]);
                a[1] = _mm256_fmadd_ps(xi, wj[1], a[1]);
            }
        }
        let mut sums = [[0f32; LANES]; R];
        for (row, a) in sums.iter_mut().zip(&acc) {
            // SAFETY: a row of sums holds LANES floats.
            unsafe {
                _mm256_storeu_ps(row.as_mut_ptr(), a[0]);
                _mm256_storeu_ps(row.as_mut_ptr().add(8), a[1]);
            }
        }
        store(&sums, r, s, w.n, out);
    }

    /// # Safety
    /// The CPU has AVX2 and FMA; `x` holds `rows` rows of `w.k`.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn columns(rows: usize, x: &[f32], w: &Packed, strips: Strips, out: &mut [f32]) {
        for s in strips {
            for (r, len) in blocks(rows, ROWS_AVX2) {
                // SAFETY: the rows and strip are the product's.
                unsafe { dispatch_rows!(block, len, 1, r, s, x, w, out) }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use rand::{Rng, SeedableRng};

    use super::*;

    #[test]
    fn blocks_cover_the_rows_evenly() {
        for most in [4, 6, 8] {
            for rows in 1..=40 {
                let b: Vec<_> = blocks(rows, most).collect();
                assert_eq!(b.iter().map(|(_, l)| l).sum::<usize>(), rows);
                assert!(b.windows(2).all(|p| p[0].0 + p[0].1 == p[1].0), "{b:?}");
                let (lo, hi) = (b.iter().map(|x| x.1).min().unwrap(), b.iter().map(|x| x.1).max().unwrap());
                assert!(hi <= most && hi - lo <= 1, "{rows} rows in blocks of at most {most}: {b:?}");
            }
        }
    }

    #[test]
    fn the_few_row_product_has_the_reference_bits_and_gemm_values_for_every_shape() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        // Rows 1..17 cover every block remainder on every kernel; columns a strip's multiple,
        // an odd count of strips, a tail, fewer than a strip; inner dimensions odd and even.
        for (k, n) in [(7, 512), (256, 40), (512, 5), (33, 16), (512, 512), (9, 48)] {
            let w: Vec<f32> = (0..k * n).map(|_| rng.random_range(-0.3..0.3)).collect();
            let packed = Packed::new(k, n, &w);
            for rows in 1..=17 {
                let x: Vec<f32> = (0..rows * k).map(|_| rng.random_range(-2.0..2.0)).collect();
                let mut want = vec![f32::NAN; rows * n];
                reference(rows, k, n, &x, &w, &mut want, fuses());
                let mut got = vec![f32::NAN; rows * n];
                product(rows, &x, &packed, &mut got);
                assert_eq!(got, want, "{rows} x {k} x {n}: the reference's bits");
                // Each kernel this CPU runs, whichever the dispatch picks: the fused reference's bits.
                #[cfg(target_arch = "x86_64")]
                {
                    let strips = 0..packed.strips();
                    let mut each = vec![f32::NAN; rows * n];
                    if std::arch::is_x86_feature_detected!("avx2")
                        && std::arch::is_x86_feature_detected!("fma")
                    {
                        // SAFETY: the CPU has the features; the slices hold the matrices.
                        unsafe { avx2::columns(rows, &x, &packed, strips.clone(), &mut each) };
                        assert_eq!(each, want, "{rows} x {k} x {n}: the AVX2 kernel");
                    }
                    if std::arch::is_x86_feature_detected!("avx512f") {
                        each.fill(f32::NAN);
                        // SAFETY: as above.
                        unsafe { avx512::columns(rows, &x, &packed, strips, &mut each) };
                        assert_eq!(each, want, "{rows} x {k} x {n}: the AVX-512 kernel");
                    }
                }
                // The portable kernel: the unfused reference's bits.
                let mut portable = vec![f32::NAN; rows * n];
                generic_columns(rows, &x, &packed, 0..packed.strips(), &mut portable);
                let mut unfused = vec![f32::NAN; rows * n];
                reference(rows, k, n, &x, &w, &mut unfused, false);
                assert_eq!(portable, unfused, "{rows} x {k} x {n}: the portable kernel");
                let mut gemm = vec![0f32; rows * n];
                super::super::matmul::matmul(1, (rows, n, k), &mut gemm, (1, n), &x, (1, k), &w, (1, n));
                for (i, (a, b)) in got.iter().zip(&gemm).enumerate() {
                    assert!(
                        (a - b).abs() <= 1e-5 * (1.0 + b.abs()) * k as f32,
                        "{rows} x {k} x {n}: element {i} is {a}, gemm's {b}"
                    );
                }
            }
        }
    }
}
