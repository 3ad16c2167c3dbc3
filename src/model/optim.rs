//! The optimiser of the networks (NGDF training and encoder pretraining) and their learning-rate
//! schedule. Adam (Kingma and Ba) over candle variables, with its moments kept as tensors so that a
//! checkpoint can save them and a resumed run continues exactly (candle's optimiser keeps its
//! state private).

use std::collections::HashMap;

use candle_core::{Tensor, Var, backprop::GradStore};

use crate::model::candle_err;
use serde::{Deserialize, Serialize};

use crate::{Error, Result};

/// Adam's settings.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AdamOptions {
    /// Learning rate.
    pub lr: f64,
    /// First-moment decay.
    pub beta1: f64,
    /// Second-moment decay.
    pub beta2: f64,
    /// Denominator guard.
    pub eps: f64,
}

impl Default for AdamOptions {
    fn default() -> Self {
        AdamOptions { lr: 1e-4, beta1: 0.9, beta2: 0.999, eps: 1e-8 }
    }
}

/// The optimiser: named variables and their moments.
pub struct Adam {
    vars: Vec<(String, Var)>,
    m: Vec<Tensor>,
    v: Vec<Tensor>,
    step: u64,
    /// Its settings (the learning rate may change between steps).
    pub params: AdamOptions,
}

impl Adam {
    /// Adam over `vars` (sorted by name, so the state's order is fixed).
    pub fn new(mut vars: Vec<(String, Var)>, params: AdamOptions) -> Result<Self> {
        vars.sort_by(|a, b| a.0.cmp(&b.0));
        let zeros = |v: &Var| v.zeros_like().map_err(candle_err("Adam moments"));
        let m = vars.iter().map(|(_, v)| zeros(v)).collect::<Result<_>>()?;
        let v2 = vars.iter().map(|(_, v)| zeros(v)).collect::<Result<_>>()?;
        Ok(Adam { vars, m, v: v2, step: 0, params })
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.step
    }

    /// One step from the gradients of a backward pass.
    pub fn step(&mut self, grads: &GradStore) -> Result<()> {
        self.step_scaled(grads, 1.0)
    }

    /// The Euclidean norm of the gradients of all its variables together.
    pub fn gradient_norm(&self, grads: &GradStore) -> Result<f64> {
        let mut sum = 0.0f64;
        for (name, var) in &self.vars {
            if let Some(g) = grads.get(var) {
                let s = g.sqr().and_then(|s| s.sum_all()).and_then(|s| s.to_scalar::<f32>());
                sum += s.map_err(candle_err(format!("gradient norm of {name}")))? as f64;
            }
        }
        Ok(sum.sqrt())
    }

    /// [`Adam::step`] with the gradients scaled so that their joint norm is at most `max_norm`
    /// (PyTorch's `clip_grad_norm_`); returns the norm before clipping. A non-finite norm is an
    /// error (the step would poison every weight).
    pub fn step_clipped(&mut self, grads: &GradStore, max_norm: f64) -> Result<f64> {
        let norm = self.gradient_norm(grads)?;
        if !norm.is_finite() {
            return Err(Error::Diverged { detail: format!("the gradient's norm is {norm}") });
        }
        let scale = if max_norm > 0.0 && norm > max_norm { max_norm / (norm + 1e-6) } else { 1.0 };
        self.step_scaled(grads, scale)?;
        Ok(norm)
    }

    /// One step from gradients multiplied by `scale`.
    fn step_scaled(&mut self, grads: &GradStore, scale: f64) -> Result<()> {
        self.step += 1;
        let p = self.params;
        let t = self.step as i32;
        let (c1, c2) = (1.0 - p.beta1.powi(t), 1.0 - p.beta2.powi(t));
        for (i, (name, var)) in self.vars.iter().enumerate() {
            let Some(g) = grads.get(var) else { continue };
            let err = candle_err(format!("Adam step of {name}"));
            // Gradients of transposed operands come back strided; candle's element-wise ops on
            // strided tensors are many times slower than on contiguous ones.
            // Detached: a gradient remembers the ops that made it, and moments built from it would
            // keep every earlier step's graph alive (the memory grew to 24 GB in a minute).
            let g = g.detach().contiguous().map_err(&err)?;
            let g = &if scale == 1.0 { g } else { (g * scale).map_err(&err)? };
            let m = ((&self.m[i] * p.beta1).map_err(&err)? + (g * (1.0 - p.beta1)).map_err(&err)?)
                .map_err(&err)?;
            let v = ((&self.v[i] * p.beta2).map_err(&err)?
                + (g.sqr().map_err(&err)? * (1.0 - p.beta2)).map_err(&err)?)
            .map_err(&err)?;
            let denom = ((&v / c2).map_err(&err)?.sqrt().map_err(&err)? + p.eps).map_err(&err)?;
            let update = ((&m / c1).map_err(&err)? / denom).map_err(&err)?;
            let next = (var.as_tensor().detach() - (update * p.lr).map_err(&err)?).map_err(&err)?;
            var.set(&next).map_err(&err)?;
            self.m[i] = m;
            self.v[i] = v;
        }
        Ok(())
    }

    /// The state as named tensors (`adam.m.NAME`, `adam.v.NAME`, `adam.step`).
    pub fn state(&self) -> Result<HashMap<String, Tensor>> {
        let mut out = HashMap::new();
        for (i, (name, _)) in self.vars.iter().enumerate() {
            out.insert(format!("adam.m.{name}"), self.m[i].clone());
            out.insert(format!("adam.v.{name}"), self.v[i].clone());
        }
        let step = Tensor::new(
            &[self.step as f64],
            self.m.first().map_or(&candle_core::Device::Cpu, |t| t.device()),
        )
        .map_err(candle_err("Adam step count"))?;
        out.insert("adam.step".into(), step);
        Ok(out)
    }

    /// Restores a state written by [`Adam::state`].
    pub fn load_state(&mut self, state: &HashMap<String, Tensor>) -> Result<()> {
        for (i, (name, _)) in self.vars.iter().enumerate() {
            let get = |k: String| {
                state.get(&k).cloned().ok_or_else(|| Error::invalid("checkpoint", format!("has no {k}")))
            };
            self.m[i] = get(format!("adam.m.{name}"))?;
            self.v[i] = get(format!("adam.v.{name}"))?;
        }
        let step = state.get("adam.step").ok_or_else(|| Error::invalid("checkpoint", "has no adam.step"))?;
        self.step = step.to_vec1::<f64>().map_err(candle_err("adam.step"))?[0] as u64;
        Ok(())
    }
}

/// The learning rate over a run of `T` steps (`epochs` x batches per epoch).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub enum LrSchedule {
    /// Adam's `lr` throughout (the original's).
    #[default]
    Constant,
    /// Half a cosine from `lr` at the first step to `lr * final_fraction` at the last.
    Cosine {
        /// The last step's share of `lr`.
        final_fraction: f64,
    },
}

impl LrSchedule {
    /// The rate of step `step` (1-based) of `total`, for a base rate `lr`.
    pub fn rate(&self, lr: f64, step: u64, total: u64) -> f64 {
        match *self {
            LrSchedule::Constant => lr,
            LrSchedule::Cosine { final_fraction } => {
                let t = if total > 1 {
                    (step.saturating_sub(1) as f64 / (total - 1) as f64).min(1.0)
                } else {
                    1.0
                };
                lr * (final_fraction
                    + (1.0 - final_fraction) * 0.5 * (1.0 + (std::f64::consts::PI * t).cos()))
            }
        }
    }
}
