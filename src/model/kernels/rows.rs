//! The frozen field's one-pose kernels: a layer's rows read as f32 (with FMA or without) or f16,
//! forward as a sum of the rows of the active inputs and backward as dot products with them
//! (`infer::fast` drives them; its tests check them against the candle reference).

use crate::geometry::grasp::N_CONTROL_POINTS;
use crate::model::kernels::softplus_f32 as softplus;

/// One layer: input-major weights (`d_in` rows of `d_out`), the same output-major (`d_out`
/// rows of `d_in`: the batched backward reads them so, and gemm would otherwise repack the
/// whole matrix on every call), and the bias.
#[derive(Debug, Clone)]
pub(crate) struct Dense {
    pub(crate) d_in: usize,
    pub(crate) d_out: usize,
    pub(crate) w: Vec<f32>,
    pub(crate) w_out_major: Vec<f32>,
    /// `w` and `w_out_major` packed for the few-row product.
    pub(crate) w_strips: super::few::Packed,
    pub(crate) w_out_major_strips: super::few::Packed,
    /// `w` in half precision (f16 bits), when the evaluator reads f16 weights.
    pub(crate) w16: Vec<u16>,
    pub(crate) bias: Vec<f32>,
}

/// Buffers of one call.
#[derive(Debug, Default)]
pub(crate) struct Scratch {
    /// Activations of every layer, batch-major (rows x width), the output layer's last.
    pub(crate) acts: Vec<Vec<f32>>,
    pub(crate) grad_a: Vec<f32>,
    pub(crate) grad_b: Vec<f32>,
    pub(crate) active: Vec<u32>,
}

#[inline]
pub(crate) fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + (-x).exp())
}

/// How a layer's rows are read: f32 weights (with FMA or without) or f16 weights.
pub(crate) trait RowKernel {
    /// `out += a * row j of the layer`.
    fn axpy(layer: &Dense, j: usize, a: f32, out: &mut [f32]);
    /// `row j of the layer . v`.
    fn dot(layer: &Dense, j: usize, v: &[f32]) -> f32;
}

/// f32 weights; `FMA` where the caller's target features have it.
pub(crate) struct F32Rows<const FMA: bool>;

impl<const FMA: bool> RowKernel for F32Rows<FMA> {
    #[inline(always)]
    fn axpy(layer: &Dense, j: usize, a: f32, out: &mut [f32]) {
        for (o, w) in out.iter_mut().zip(&layer.w[j * layer.d_out..(j + 1) * layer.d_out]) {
            *o = madd::<FMA>(a, *w, *o);
        }
    }

    #[inline(always)]
    fn dot(layer: &Dense, j: usize, v: &[f32]) -> f32 {
        let row = &layer.w[j * layer.d_out..(j + 1) * layer.d_out];
        let mut acc = [0f32; 16];
        let (rc, vc) = (row.chunks_exact(16), v.chunks_exact(16));
        let (rr, vr) = (rc.remainder(), vc.remainder());
        for (a, b) in rc.zip(vc) {
            for l in 0..16 {
                acc[l] = madd::<FMA>(a[l], b[l], acc[l]);
            }
        }
        let mut sum = 0.0;
        for (a, b) in rr.iter().zip(vr) {
            sum = madd::<FMA>(*a, *b, sum);
        }
        acc.iter().sum::<f32>() + sum
    }
}

/// f16 weights (`Dense::w16`), converted by F16C, accumulated in f32. Only instantiated inside
/// [`one_pose_f16`], whose caller has checked AVX2, FMA and F16C.
#[cfg(target_arch = "x86_64")]
pub(crate) struct F16Rows;

#[cfg(target_arch = "x86_64")]
impl RowKernel for F16Rows {
    #[inline(always)]
    fn axpy(layer: &Dense, j: usize, a: f32, out: &mut [f32]) {
        use std::arch::x86_64::*;
        let row = &layer.w16[j * layer.d_out..(j + 1) * layer.d_out];
        let n = out.len().min(row.len());
        let mut i = 0;
        // SAFETY: the features were checked before one_pose_f16 was called (this kernel is
        // inlined into it); every load and store stays below n.
        unsafe {
            let va = _mm256_set1_ps(a);
            while i + 8 <= n {
                let w = _mm256_cvtph_ps(_mm_loadu_si128(row.as_ptr().add(i) as *const __m128i));
                let o = out.as_mut_ptr().add(i);
                _mm256_storeu_ps(o, _mm256_fmadd_ps(va, w, _mm256_loadu_ps(o)));
                i += 8;
            }
        }
        for k in i..n {
            out[k] += a * half::f16::from_bits(row[k]).to_f32();
        }
    }

    #[inline(always)]
    fn dot(layer: &Dense, j: usize, v: &[f32]) -> f32 {
        use std::arch::x86_64::*;
        let row = &layer.w16[j * layer.d_out..(j + 1) * layer.d_out];
        let n = v.len().min(row.len());
        let mut i = 0;
        let mut sum = 0f32;
        // SAFETY: as in axpy.
        unsafe {
            let mut acc = [_mm256_setzero_ps(); 4];
            while i + 32 <= n {
                for (q, a) in acc.iter_mut().enumerate() {
                    let w = _mm256_cvtph_ps(_mm_loadu_si128(row.as_ptr().add(i + 8 * q) as *const __m128i));
                    *a = _mm256_fmadd_ps(w, _mm256_loadu_ps(v.as_ptr().add(i + 8 * q)), *a);
                }
                i += 32;
            }
            let t = _mm256_add_ps(_mm256_add_ps(acc[0], acc[1]), _mm256_add_ps(acc[2], acc[3]));
            let mut lanes = [0f32; 8];
            _mm256_storeu_ps(lanes.as_mut_ptr(), t);
            sum += lanes.iter().sum::<f32>();
        }
        for k in i..n {
            sum += half::f16::from_bits(row[k]).to_f32() * v[k];
        }
        sum
    }
}

/// Whether the CPU runs the f16 kernel (F16C, AVX2 and FMA); elsewhere f16 weights go unread.
pub(crate) fn half_kernel_available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("fma")
            && std::arch::is_x86_feature_detected!("f16c")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// One pose, forward and backward, with the widest vector instructions the CPU has, reading
/// the hidden and output layers' f16 weights if `half` (and the CPU has F16C).
pub(crate) fn one_pose(
    layers: &[Dense],
    half: bool,
    x: &[f32],
    s: &mut Scratch,
    d: &mut [f32; N_CONTROL_POINTS],
    g: &mut [f32],
) {
    #[cfg(target_arch = "x86_64")]
    {
        let fma = std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma");
        if half && half_kernel_available() {
            // SAFETY: the CPU has the features the function is compiled for.
            return unsafe { one_pose_f16(layers, x, s, d, g) };
        }
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: as above.
            return unsafe { one_pose_avx512(layers, x, s, d, g) };
        }
        if fma {
            // SAFETY: as above.
            return unsafe { one_pose_avx2(layers, x, s, d, g) };
        }
    }
    one_pose_generic::<F32Rows<false>, F32Rows<false>>(layers, x, s, d, g)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma")]
unsafe fn one_pose_avx512(
    layers: &[Dense],
    x: &[f32],
    s: &mut Scratch,
    d: &mut [f32; N_CONTROL_POINTS],
    g: &mut [f32],
) {
    one_pose_generic::<F32Rows<true>, F32Rows<true>>(layers, x, s, d, g)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn one_pose_avx2(
    layers: &[Dense],
    x: &[f32],
    s: &mut Scratch,
    d: &mut [f32; N_CONTROL_POINTS],
    g: &mut [f32],
) {
    one_pose_generic::<F32Rows<true>, F32Rows<true>>(layers, x, s, d, g)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,f16c")]
unsafe fn one_pose_f16(
    layers: &[Dense],
    x: &[f32],
    s: &mut Scratch,
    d: &mut [f32; N_CONTROL_POINTS],
    g: &mut [f32],
) {
    one_pose_generic::<F32Rows<true>, F16Rows>(layers, x, s, d, g)
}

/// `a * b + c`, fused where the CPU has FMA (the caller's target features).
#[inline(always)]
pub(crate) fn madd<const FMA: bool>(a: f32, b: f32, c: f32) -> f32 {
    if FMA { a.mul_add(b, c) } else { a * b + c }
}

/// The one-pose pass: `First` reads the first layer's rows (the pose inputs'), `Rest` the
/// others'.
#[inline(always)]
pub(crate) fn one_pose_generic<First: RowKernel, Rest: RowKernel>(
    layers: &[Dense],
    x: &[f32],
    s: &mut Scratch,
    d: &mut [f32; N_CONTROL_POINTS],
    g: &mut [f32],
) {
    let n = layers.len();
    s.acts.resize_with(n, Vec::new);
    for l in 0..n {
        let layer = &layers[l];
        let (done, rest) = s.acts.split_at_mut(l);
        let out = &mut rest[0];
        out.clear();
        out.extend_from_slice(&layer.bias);
        if l == 0 {
            for (j, &a) in x.iter().enumerate() {
                First::axpy(layer, j, a, out);
            }
        } else {
            for (j, &a) in done[l - 1].iter().enumerate() {
                if a > 0.0 {
                    Rest::axpy(layer, j, a, out);
                }
            }
        }
        if l != n - 1 {
            for v in out.iter_mut() {
                *v = v.max(0.0);
            }
        }
    }
    let z = &s.acts[n - 1];
    s.grad_a.clear();
    for k in 0..N_CONTROL_POINTS {
        d[k] = softplus(z[k]);
        s.grad_a.push(sigmoid(z[k]) / N_CONTROL_POINTS as f32);
    }
    // Backward: the gradient reaching a hidden input that ReLU zeroed is zero, so only the
    // active rows are read.
    for l in (1..n).rev() {
        let layer = &layers[l];
        let h_in = &s.acts[l - 1];
        s.active.clear();
        s.active.extend((0..layer.d_in as u32).filter(|&j| h_in[j as usize] > 0.0));
        s.grad_b.clear();
        s.grad_b.resize(layer.d_in, 0.0);
        for &j in &s.active {
            s.grad_b[j as usize] = Rest::dot(layer, j as usize, &s.grad_a);
        }
        std::mem::swap(&mut s.grad_a, &mut s.grad_b);
    }
    for (j, gj) in g.iter_mut().enumerate() {
        *gj = First::dot(&layers[0], j, &s.grad_a);
    }
}
