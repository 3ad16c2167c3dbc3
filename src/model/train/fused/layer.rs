//! One layer of the fused step: its variables, gradients and Adam moments, and the row-parallel
//! element-wise passes of the backward sweep.

use super::{ROWS_PER_TASK, read};
use crate::Result;
use crate::model::candle_err;
use candle_core::Var;
use rayon::prelude::*;

use super::adam_pass::{AdamPass, AdamStep};

/// One layer's variables, gradients and Adam moments. Layout as candle's: weight (out, in)
/// row-major, gain (out, 1), bias (out).
pub(crate) struct Layer {
    pub(crate) d_in: usize,
    pub(crate) d_out: usize,
    /// `weight` (the first layer) or `weight_v` (weight-normalised).
    pub(crate) weight: (String, Var),
    /// `weight_g` of a weight-normalised layer.
    pub(crate) gain: Option<(String, Var)>,
    pub(crate) bias: (String, Var),
    pub(crate) grad_w: Vec<f32>,
    pub(crate) grad_g: Vec<f32>,
    pub(crate) grad_b: Vec<f32>,
    /// Per row of `grad_w`: the coefficient of the row's own weights that completes the weight
    /// gradient of a weight-normalised layer (`-ds g / |v|^3`).
    pub(crate) row_coef: Vec<f32>,
    pub(crate) m: [Vec<f32>; 3],
    pub(crate) v: [Vec<f32>; 3],
    /// `|v|` of each row (weight-normalised layers), kept current by the Adam pass.
    pub(crate) norm: Vec<f32>,
    /// `g / |v|` of each row.
    pub(crate) scale: Vec<f32>,
}

/// `f(row index, row)` for each `width`-long row of `data`, the rows split over the threads
/// when there are enough of them to pay for it.
pub(crate) fn par_rows(data: &mut [f32], width: usize, f: impl Fn(usize, &mut [f32]) + Sync) {
    let rows = data.len() / width.max(1);
    if rows < 2 * ROWS_PER_TASK || rayon::current_num_threads() < 2 {
        for (r, row) in data.chunks_exact_mut(width).enumerate() {
            f(r, row);
        }
        return;
    }
    data.par_chunks_mut(ROWS_PER_TASK * width).enumerate().for_each(|(t, block)| {
        for (i, row) in block.chunks_exact_mut(width).enumerate() {
            f(t * ROWS_PER_TASK + i, row);
        }
    });
}

/// The element-wise part of a layer's backward pass over `grad` (rows of `width`): zero where
/// `h_out` is not positive (a ReLU layer), the column sums into `db` and, for a weight-normalised
/// layer (`wn` = its pre-scale products u and its scales s), `sum dz * u` into `ds` and
/// `grad = dz * s`. Rows are split in fixed blocks whose sums are added in block order, so the
/// result does not depend on the threads.
pub(crate) fn backward_rows(
    grad: &mut [f32],
    width: usize,
    h_out: Option<&[f32]>,
    wn: Option<(&[f32], &[f32])>,
    partials: &mut Vec<f32>,
    db: &mut [f32],
    ds: &mut [f32],
) {
    let rows = grad.len() / width;
    let blocks = rows.div_ceil(ROWS_PER_TASK);
    partials.clear();
    partials.resize(blocks * 2 * width, 0.0);
    let block = |t: usize, g: &mut [f32], part: &mut [f32]| {
        let (pb, ps) = part.split_at_mut(width);
        for (i, gr) in g.chunks_exact_mut(width).enumerate() {
            let r = t * ROWS_PER_TASK + i;
            if let Some(h) = h_out {
                for (g, h) in gr.iter_mut().zip(&h[r * width..(r + 1) * width]) {
                    if *h <= 0.0 {
                        *g = 0.0;
                    }
                }
            }
            for (b, g) in pb.iter_mut().zip(gr.iter()) {
                *b += g;
            }
            if let Some((u, scale)) = wn {
                for (((s_acc, g), u), s) in
                    ps.iter_mut().zip(gr.iter_mut()).zip(&u[r * width..(r + 1) * width]).zip(scale)
                {
                    *s_acc += *g * u;
                    *g *= s;
                }
            }
        }
    };
    if blocks < 2 || rayon::current_num_threads() < 2 {
        for (t, (g, part)) in
            grad.chunks_mut(ROWS_PER_TASK * width).zip(partials.chunks_exact_mut(2 * width)).enumerate()
        {
            block(t, g, part);
        }
    } else {
        grad.par_chunks_mut(ROWS_PER_TASK * width)
            .zip(partials.par_chunks_exact_mut(2 * width))
            .enumerate()
            .for_each(|(t, (g, part))| block(t, g, part));
    }
    db.iter_mut().for_each(|v| *v = 0.0);
    ds.iter_mut().for_each(|v| *v = 0.0);
    for part in partials.chunks_exact(2 * width) {
        for (d, p) in db.iter_mut().zip(&part[..width]) {
            *d += p;
        }
        for (d, p) in ds.iter_mut().zip(&part[width..]) {
            *d += p;
        }
    }
}

impl Layer {
    /// (index into m and v, variable): weight, gain (if any), bias.
    pub(crate) fn vars(&self) -> impl Iterator<Item = (usize, &(String, Var))> {
        std::iter::once((0, &self.weight))
            .chain(self.gain.iter().map(|g| (1, g)))
            .chain(std::iter::once((2, &self.bias)))
    }

    /// Recomputes `|v|` and `g / |v|` from the variables.
    pub(crate) fn refresh_norms(&mut self) -> Result<()> {
        let Some((gname, gvar)) = &self.gain else { return Ok(()) };
        let (guard, layout) = self.weight.1.as_tensor().storage_and_layout();
        let w = read(&guard, layout, &self.weight.0)?;
        let (gguard, glayout) = gvar.as_tensor().storage_and_layout();
        let g = read(&gguard, glayout, gname)?;
        for (j, row) in w.chunks_exact(self.d_in).enumerate() {
            // The same f32 sum, in the same order, as the Adam pass keeps: a resumed run
            // continues bit for bit.
            let mut sq = 0f32;
            for v in row {
                sq += v * v;
            }
            self.norm[j] = sq.sqrt();
            self.scale[j] = g[j] / self.norm[j];
        }
        Ok(())
    }

    /// One Adam step on the layer's variables, in place.
    pub(crate) fn adam(&mut self, hyper: &AdamStep) -> Result<()> {
        let d_in = self.d_in;
        let [mw, mg, mb] = &mut self.m;
        let [vw, vg, vb] = &mut self.v;
        let wn = self.gain.is_some();
        let op = AdamPass {
            hyper: *hyper,
            grad: &self.grad_w,
            row_len: d_in,
            row_coef: wn.then_some(self.row_coef.as_slice()),
            m: std::cell::RefCell::new(mw),
            v: std::cell::RefCell::new(vw),
            norms: std::cell::RefCell::new(if wn { Some(&mut self.norm) } else { None }),
        };
        self.weight
            .1
            .as_tensor()
            .inplace_op1(&op)
            .map_err(candle_err(format!("Adam step of {}", self.weight.0)))?;
        if let Some((name, var)) = &self.gain {
            let op = AdamPass {
                hyper: *hyper,
                grad: &self.grad_g,
                row_len: self.d_out,
                row_coef: None,
                m: std::cell::RefCell::new(mg),
                v: std::cell::RefCell::new(vg),
                norms: std::cell::RefCell::new(None),
            };
            var.as_tensor().inplace_op1(&op).map_err(candle_err(format!("Adam step of {name}")))?;
            let (gguard, glayout) = var.as_tensor().storage_and_layout();
            let g = read(&gguard, glayout, name)?;
            for ((s, g), n) in self.scale.iter_mut().zip(g).zip(&self.norm) {
                *s = g / n;
            }
        }
        let op = AdamPass {
            hyper: *hyper,
            grad: &self.grad_b,
            row_len: self.d_out,
            row_coef: None,
            m: std::cell::RefCell::new(mb),
            v: std::cell::RefCell::new(vb),
            norms: std::cell::RefCell::new(None),
        };
        self.bias.1.as_tensor().inplace_op1(&op).map_err(candle_err(format!("Adam step of {}", self.bias.0)))
    }
}
