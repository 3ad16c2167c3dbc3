//! Adam on one variable of the fused step as a candle in-place op: parameter, moments and the
//! rows' new norms in one pass, in f32 as the reference's tensor ops compute it.

use super::ROWS_PER_TASK;
use candle_core::{CpuStorage, InplaceOp1, Layout};
use rayon::prelude::*;

/// Adam's numbers for one step, in f32 as the reference's tensor ops use them.
#[derive(Debug, Clone, Copy)]
pub(crate) struct AdamStep {
    pub(crate) lr: f32,
    pub(crate) b1: f32,
    pub(crate) b2: f32,
    pub(crate) one_minus_b1: f32,
    pub(crate) one_minus_b2: f32,
    pub(crate) inv_c1: f32,
    pub(crate) inv_c2: f32,
    pub(crate) eps: f32,
}

/// Adam on one variable as a candle in-place op: parameter, moments and (weight-normalised
/// weights) the rows' new norms in one pass, rows split over the threads.
pub(crate) struct AdamPass<'a> {
    pub(crate) hyper: AdamStep,
    pub(crate) grad: &'a [f32],
    pub(crate) row_len: usize,
    /// Per row: the multiple of the row's own weights added to its gradient.
    pub(crate) row_coef: Option<&'a [f32]>,
    pub(crate) m: std::cell::RefCell<&'a mut Vec<f32>>,
    pub(crate) v: std::cell::RefCell<&'a mut Vec<f32>>,
    pub(crate) norms: std::cell::RefCell<Option<&'a mut Vec<f32>>>,
}

impl AdamPass<'_> {
    /// One row: the update, then the row's new sum of squares (in order, as `refresh_norms`).
    #[inline(always)]
    fn row_generic(h: &AdamStep, p: &mut [f32], g: &[f32], m: &mut [f32], v: &mut [f32], coef: f32) -> f32 {
        for (((p, g), m), v) in p.iter_mut().zip(g).zip(m.iter_mut()).zip(v.iter_mut()) {
            let grad = g + coef * *p;
            let mi = *m * h.b1 + grad * h.one_minus_b1;
            let vi = *v * h.b2 + (grad * grad) * h.one_minus_b2;
            let denom = (vi * h.inv_c2).sqrt() + h.eps;
            *p -= ((mi * h.inv_c1) / denom) * h.lr;
            *m = mi;
            *v = vi;
        }
        let mut sq = 0f32;
        for p in p.iter() {
            sq += p * p;
        }
        sq
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    unsafe fn row_avx512(
        h: &AdamStep,
        p: &mut [f32],
        g: &[f32],
        m: &mut [f32],
        v: &mut [f32],
        coef: f32,
    ) -> f32 {
        Self::row_generic(h, p, g, m, v, coef)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn row_avx2(
        h: &AdamStep,
        p: &mut [f32],
        g: &[f32],
        m: &mut [f32],
        v: &mut [f32],
        coef: f32,
    ) -> f32 {
        Self::row_generic(h, p, g, m, v, coef)
    }

    /// [`AdamPass::row_generic`] in the widest vectors the CPU has. No FMA: the same roundings
    /// as the reference's separate multiplies and adds, on every CPU.
    fn row(h: &AdamStep, p: &mut [f32], g: &[f32], m: &mut [f32], v: &mut [f32], coef: f32) -> f32 {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") {
                // SAFETY: the CPU has the feature the function is compiled for.
                return unsafe { Self::row_avx512(h, p, g, m, v, coef) };
            }
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: as above.
                return unsafe { Self::row_avx2(h, p, g, m, v, coef) };
            }
        }
        Self::row_generic(h, p, g, m, v, coef)
    }
}

impl InplaceOp1 for AdamPass<'_> {
    fn name(&self) -> &'static str {
        "fused-adam"
    }

    fn cpu_fwd(&self, storage: &mut CpuStorage, layout: &Layout) -> candle_core::Result<()> {
        let (CpuStorage::F32(all), Some((a, b))) = (storage, layout.contiguous_offsets()) else {
            candle_core::bail!("fused Adam needs a contiguous f32 variable");
        };
        let p = &mut all[a..b];
        let mut m = self.m.borrow_mut();
        let mut v = self.v.borrow_mut();
        if p.len() != self.grad.len() || m.len() != p.len() || v.len() != p.len() {
            candle_core::bail!("fused Adam: {} parameters, {} gradients", p.len(), self.grad.len());
        }
        let h = &self.hyper;
        let n = self.row_len.max(1);
        let mut norms = self.norms.borrow_mut();
        let row_coef = self.row_coef;
        let coef = move |r: usize| row_coef.map_or(0.0, |c| c[r]);
        if p.len() < 4 * ROWS_PER_TASK * n || rayon::current_num_threads() < 2 {
            for (r, (((pr, gr), mr), vr)) in
                p.chunks_mut(n).zip(self.grad.chunks(n)).zip(m.chunks_mut(n)).zip(v.chunks_mut(n)).enumerate()
            {
                let sq = Self::row(h, pr, gr, mr, vr, coef(r));
                if let Some(norms) = norms.as_mut() {
                    norms[r] = sq.sqrt();
                }
            }
            return Ok(());
        }
        let task = ROWS_PER_TASK * n;
        let mut sums = vec![0f32; p.len().div_ceil(n)];
        p.par_chunks_mut(task)
            .zip(self.grad.par_chunks(task))
            .zip(m.par_chunks_mut(task))
            .zip(v.par_chunks_mut(task))
            .zip(sums.par_chunks_mut(ROWS_PER_TASK))
            .enumerate()
            .for_each(|(t, ((((pt, gt), mt), vt), st))| {
                for (i, (((pr, gr), mr), vr)) in
                    pt.chunks_mut(n).zip(gt.chunks(n)).zip(mt.chunks_mut(n)).zip(vt.chunks_mut(n)).enumerate()
                {
                    st[i] = Self::row(h, pr, gr, mr, vr, coef(t * ROWS_PER_TASK + i));
                }
            });
        if let Some(norms) = norms.as_mut() {
            for (d, s) in norms.iter_mut().zip(&sums) {
                *d = s.sqrt();
            }
        }
        Ok(())
    }
}
