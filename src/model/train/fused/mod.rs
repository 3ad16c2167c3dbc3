//! The NGDF train step fused by hand: forward, backward and Adam for [`crate::model::net::ngdf::NgdfNet`]
//! in a handful of passes over contiguous buffers, GEMMs through the `gemm` crate (the one
//! candle's CPU backend calls), buffers reused between steps.
//!
//! Why: candle's autograd spends most of a step outside the GEMMs (a buffer per op, strided
//! copies of transposed gradients, Adam as ten element-wise tensor ops per variable). Here:
//! - a weight-normalised layer scales its outputs by `g / |v|` instead of forming its weight;
//!   its backward is one GEMM for `dV` and one for the input gradient, the `|v|` term of `dV`
//!   folded into Adam;
//! - each layer takes one element-wise pass forward (scale, bias, ReLU) and one backward (the
//!   ReLU's mask, the column sums of the bias and gain gradients, the scale), rows split over
//!   the threads in fixed blocks (the sums do not depend on the threads);
//! - Adam updates parameter and both moments in one pass over each tensor, split over the
//!   threads, and refreshes the rows' norms as it goes.
//!
//! The network's variables stay candle's: the [`VarMap`] the network was built from is the
//! source of truth, read in place each step and updated in place by a candle in-place op, so
//! checkpoints, validation (`NgdfNet::forward`) and resumption see exactly what was trained.
//! Adam's moments live here and export under the names [`crate::model::optim::Adam`] uses, so either
//! engine resumes the other's checkpoints. The autograd path (`NgdfNet` + `Adam`) is the
//! reference; a test checks this engine against it.

use std::collections::HashMap;

use candle_core::{CpuStorage, Device, Layout, Storage, Tensor, Var};
use candle_nn::VarMap;

use crate::geometry::grasp::N_CONTROL_POINTS;
use crate::model::candle_err;
use crate::model::kernels::matmul::matmul;
use crate::model::kernels::softplus_f32 as softplus;
use crate::model::net::ngdf::NgdfConfig;
use crate::model::optim::AdamOptions;
use crate::{Error, Result};

mod adam_pass;
mod layer;

use adam_pass::AdamStep;
use layer::{Layer, backward_rows, par_rows};

/// Rows per task when a pass is split over threads (weight rows in Adam, batch rows in the
/// element-wise passes).
pub(crate) const ROWS_PER_TASK: usize = 32;

/// Per-batch buffers: inputs, activations and their gradients.
#[derive(Default)]
struct Buffers {
    rows: usize,
    x: Vec<f32>,
    y: Vec<f32>,
    /// Pre-scale products `h_in V^T` of each weight-normalised layer (first layer: empty).
    u: Vec<Vec<f32>>,
    /// Activations after each layer (ReLU, softplus for the last).
    h: Vec<Vec<f32>>,
    /// The output layer's pre-activation.
    z_out: Vec<f32>,
    grad_a: Vec<f32>,
    grad_b: Vec<f32>,
    /// Per block of rows: its share of the column sums of a backward pass.
    partials: Vec<f32>,
}

/// Time spent in each part of the last steps (seconds), for the bench's profile.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StepProfile {
    /// Forward GEMMs.
    pub forward_gemm: f64,
    /// Backward GEMMs (weight and input gradients).
    pub backward_gemm: f64,
    /// Element-wise passes: scale, bias, ReLU, softplus, loss, their gradients, column sums.
    pub elementwise: f64,
    /// The Adam passes (with the weight-norm gradient terms and the norms).
    pub adam: f64,
    /// Steps measured.
    pub steps: u64,
}

/// The fused train step of one network.
pub struct FusedNgdf {
    config: NgdfConfig,
    layers: Vec<Layer>,
    buffers: Buffers,
    params: AdamOptions,
    step: u64,
    threads: usize,
    /// Accumulated timings, when enabled.
    pub profile: Option<StepProfile>,
}

fn var_of(varmap: &VarMap, name: &str) -> Result<(String, Var)> {
    let data = varmap.data().lock().expect("varmap lock");
    let var = data.get(name).ok_or_else(|| Error::invalid("NGDF variables", format!("have no {name}")))?;
    Ok((name.to_string(), var.clone()))
}

/// The variable's values: a contiguous f32 tensor on the CPU.
pub(crate) fn read<'a>(
    guard: &'a candle_core::StorageRef<'_>,
    layout: &Layout,
    what: &str,
) -> Result<&'a [f32]> {
    match (&**guard, layout.contiguous_offsets()) {
        (Storage::Cpu(CpuStorage::F32(v)), Some((a, b))) => Ok(&v[a..b]),
        _ => Err(Error::invalid(
            format!("variable {what}"),
            "is not a contiguous f32 tensor on the CPU (the fused train step runs on the CPU only)",
        )),
    }
}

impl FusedNgdf {
    /// The engine for the network built from `varmap` with `config` (variables `l0.weight`,
    /// `l0.bias`, `l{i}.weight_v`, `l{i}.weight_g`, `l{i}.bias`, `out.*`), Adam's moments zero.
    /// Reads the variables' current values; rebuild it after setting them from outside.
    pub fn new(config: NgdfConfig, varmap: &VarMap, params: AdamOptions) -> Result<Self> {
        let d_in = config.input_dim();
        let mut layers = Vec::with_capacity(config.layers + 1);
        let names: Vec<(String, usize, usize, bool)> =
            std::iter::once(("l0".to_string(), d_in, config.hidden, false))
                .chain((1..config.layers).map(|i| (format!("l{i}"), config.hidden, config.hidden, true)))
                .chain(std::iter::once(("out".to_string(), config.hidden, N_CONTROL_POINTS, true)))
                .collect();
        for (prefix, d_in, d_out, wn) in names {
            let weight = var_of(varmap, &format!("{prefix}.{}", if wn { "weight_v" } else { "weight" }))?;
            let gain = if wn { Some(var_of(varmap, &format!("{prefix}.weight_g"))?) } else { None };
            let bias = var_of(varmap, &format!("{prefix}.bias"))?;
            if weight.1.dims() != [d_out, d_in] || bias.1.dims() != [d_out] {
                return Err(Error::invalid(
                    format!("NGDF variables of {prefix}"),
                    format!(
                        "have shapes {:?} and {:?}; {config:?} needs ({d_out}, {d_in}) and ({d_out})",
                        weight.1.dims(),
                        bias.1.dims()
                    ),
                ));
            }
            let g_len = if wn { d_out } else { 0 };
            layers.push(Layer {
                d_in,
                d_out,
                weight,
                gain,
                bias,
                grad_w: vec![0.0; d_out * d_in],
                grad_g: vec![0.0; g_len],
                grad_b: vec![0.0; d_out],
                row_coef: vec![0.0; g_len],
                m: [vec![0.0; d_out * d_in], vec![0.0; g_len], vec![0.0; d_out]],
                v: [vec![0.0; d_out * d_in], vec![0.0; g_len], vec![0.0; d_out]],
                norm: vec![0.0; g_len],
                scale: vec![0.0; g_len],
            });
        }
        let mut me = FusedNgdf {
            config,
            layers,
            buffers: Buffers::default(),
            params,
            step: 0,
            threads: candle_core::utils::get_num_threads(),
            profile: None,
        };
        for layer in &mut me.layers {
            layer.refresh_norms()?;
        }
        Ok(me)
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.step
    }

    /// Sets the learning rate of the next steps.
    pub fn set_lr(&mut self, lr: f64) {
        self.params.lr = lr;
    }

    /// The learning rate in force.
    pub fn lr(&self) -> f64 {
        self.params.lr
    }

    /// Forward pass and L1 loss of a batch (`rows` inputs of pose + latent numbers, `rows` x 5
    /// labels); keeps what the backward pass needs. The mean absolute error, as the
    /// reference's `mean_all`.
    pub fn forward_loss(&mut self, input: &[f32], label: &[f32], rows: usize) -> Result<f64> {
        let width = self.config.input_dim();
        if rows == 0 || input.len() != rows * width || label.len() != rows * N_CONTROL_POINTS {
            return Err(Error::invalid(
                "fused train step",
                format!(
                    "got {} inputs and {} labels for {rows} rows of {width} and {N_CONTROL_POINTS}",
                    input.len(),
                    label.len()
                ),
            ));
        }
        let t0 = std::time::Instant::now();
        let (mut t_gemm, threads) = (0.0, self.threads);
        let b = &mut self.buffers;
        b.rows = rows;
        b.x.clear();
        b.x.extend_from_slice(input);
        b.y.clear();
        b.y.extend_from_slice(label);
        b.u.resize_with(self.layers.len(), Vec::new);
        b.h.resize_with(self.layers.len(), Vec::new);
        let last = self.layers.len() - 1;
        for (l, layer) in self.layers.iter().enumerate() {
            let (guard, layout) = layer.weight.1.as_tensor().storage_and_layout();
            let w = read(&guard, layout, &layer.weight.0)?;
            let (bguard, blayout) = layer.bias.1.as_tensor().storage_and_layout();
            let bias = read(&bguard, blayout, &layer.bias.0)?;
            let (d_in, d_out) = (layer.d_in, layer.d_out);
            let (done, rest) = b.h.split_at_mut(l);
            let h_in: &[f32] = if l == 0 { &b.x } else { &done[l - 1] };
            let u = if layer.gain.is_some() { &mut b.u[l] } else { &mut rest[0] };
            u.resize(rows * d_out, 0.0);
            let tg = std::time::Instant::now();
            // u = h_in W^T: W^T's element (k, j) is W[j, k].
            matmul(threads, (rows, d_out, d_in), u, (1, d_out), h_in, (1, d_in), w, (d_in, 1));
            t_gemm += tg.elapsed().as_secs_f64();
            if l == last {
                b.z_out.resize(rows * d_out, 0.0);
                let h = &mut rest[0];
                h.resize(rows * d_out, 0.0);
                for ((hr, zr), ur) in h
                    .chunks_exact_mut(d_out)
                    .zip(b.z_out.chunks_exact_mut(d_out))
                    .zip(b.u[l].chunks_exact(d_out))
                {
                    for (((h, z), u), (s, b)) in
                        hr.iter_mut().zip(zr).zip(ur).zip(layer.scale.iter().zip(bias))
                    {
                        *z = u * s + b;
                        *h = softplus(*z);
                    }
                }
            } else if layer.gain.is_some() {
                let h = &mut rest[0];
                h.resize(rows * d_out, 0.0);
                let (u, scale) = (&b.u[l], &layer.scale);
                par_rows(h, d_out, |r, hr| {
                    let ur = &u[r * d_out..(r + 1) * d_out];
                    for ((h, u), (s, b)) in hr.iter_mut().zip(ur).zip(scale.iter().zip(bias)) {
                        *h = (u * s + b).max(0.0);
                    }
                });
            } else {
                // The first layer: its product went straight into h.
                par_rows(&mut rest[0], d_out, |_, hr| {
                    for (h, b) in hr.iter_mut().zip(bias) {
                        *h = (*h + b).max(0.0);
                    }
                });
            }
        }
        let out = &b.h[last];
        let loss: f64 =
            out.iter().zip(&b.y).map(|(p, y)| (p - y).abs() as f64).sum::<f64>() / out.len() as f64;
        if let Some(p) = &mut self.profile {
            p.forward_gemm += t_gemm;
            p.elementwise += t0.elapsed().as_secs_f64() - t_gemm;
        }
        Ok(loss)
    }

    /// Backward pass of the last [`FusedNgdf::forward_loss`] and one Adam step on every variable.
    pub fn backward_step(&mut self) -> Result<()> {
        self.backward()?;
        self.adam_step()
    }

    /// The gradients of the last [`FusedNgdf::forward_loss`] (see [`FusedNgdf::gradients`]).
    pub fn backward(&mut self) -> Result<()> {
        if self.buffers.rows == 0 {
            return Err(Error::invalid("fused train step", "backward_step needs a forward_loss first"));
        }
        let t0 = std::time::Instant::now();
        let (mut t_gemm, threads) = (0.0, self.threads);
        let rows = self.buffers.rows;
        let last = self.layers.len() - 1;
        let b = &mut self.buffers;
        // d loss / d z_out = sign(p - y) sigmoid(z) / numel (sign(0) = +1, as candle's abs).
        let numel = (rows * N_CONTROL_POINTS) as f32;
        b.grad_a.clear();
        b.grad_a.extend(b.h[last].iter().zip(&b.y).zip(&b.z_out).map(|((p, y), z)| {
            let sign = if p - y >= 0.0 { 1.0 } else { -1.0 };
            sign / (1.0 + (-z).exp()) / numel
        }));
        for l in (0..=last).rev() {
            let layer = &mut self.layers[l];
            let (d_in, d_out) = (layer.d_in, layer.d_out);
            // grad_a holds d loss / d h of this layer. One pass: the ReLU's mask (hidden
            // layers) makes it d loss / d z, whose column sums are the bias gradient and, with
            // u, ds; a weight-normalised layer then turns it into d loss / d u = dz * s.
            let wn = layer.gain.is_some();
            backward_rows(
                &mut b.grad_a,
                d_out,
                (l != last).then(|| b.h[l].as_slice()),
                wn.then(|| (b.u[l].as_slice(), layer.scale.as_slice())),
                &mut b.partials,
                &mut layer.grad_b,
                &mut layer.grad_g,
            );
            if wn {
                let ds = &mut layer.grad_g;
                let (gguard, glayout) = layer.gain.as_ref().expect("gain").1.as_tensor().storage_and_layout();
                let g = read(&gguard, glayout, "weight_g")?;
                for j in 0..d_out {
                    let n = layer.norm[j];
                    layer.row_coef[j] = -ds[j] * g[j] / (n * n * n);
                    ds[j] /= n;
                }
            }
            let h_in: &[f32] = if l == 0 { &b.x } else { &b.h[l - 1] };
            let tg = std::time::Instant::now();
            // grad_w = du^T h_in: du^T's element (j, r) is du[r, j].
            matmul(
                threads,
                (d_out, d_in, rows),
                &mut layer.grad_w,
                (1, d_in),
                &b.grad_a,
                (d_out, 1),
                h_in,
                (1, d_in),
            );
            if l > 0 {
                let (guard, layout) = layer.weight.1.as_tensor().storage_and_layout();
                let w = read(&guard, layout, &layer.weight.0)?;
                b.grad_b.resize(rows * d_in, 0.0);
                // d h_in = du V.
                matmul(
                    threads,
                    (rows, d_in, d_out),
                    &mut b.grad_b,
                    (1, d_in),
                    &b.grad_a,
                    (1, d_out),
                    w,
                    (1, d_in),
                );
            }
            t_gemm += tg.elapsed().as_secs_f64();
            std::mem::swap(&mut b.grad_a, &mut b.grad_b);
        }
        if let Some(prof) = &mut self.profile {
            prof.backward_gemm += t_gemm;
            prof.elementwise += t0.elapsed().as_secs_f64() - t_gemm;
        }
        Ok(())
    }

    /// One Adam step on every variable from the gradients of the last [`FusedNgdf::backward`].
    pub fn adam_step(&mut self) -> Result<()> {
        let t_adam = std::time::Instant::now();
        self.step += 1;
        let t = self.step as i32;
        let p = self.params;
        let hyper = AdamStep {
            lr: p.lr as f32,
            b1: p.beta1 as f32,
            b2: p.beta2 as f32,
            one_minus_b1: (1.0 - p.beta1) as f32,
            one_minus_b2: (1.0 - p.beta2) as f32,
            inv_c1: (1.0 / (1.0 - p.beta1.powi(t))) as f32,
            inv_c2: (1.0 / (1.0 - p.beta2.powi(t))) as f32,
            eps: p.eps as f32,
        };
        for layer in &mut self.layers {
            layer.adam(&hyper)?;
        }
        if let Some(prof) = &mut self.profile {
            prof.adam += t_adam.elapsed().as_secs_f64();
            prof.steps += 1;
        }
        Ok(())
    }

    /// The gradients of the last [`FusedNgdf::backward`], by variable name, as the reference's
    /// autograd would give them (the weight-norm term included); valid until the Adam step.
    pub fn gradients(&self) -> Result<HashMap<String, Tensor>> {
        let mut out = HashMap::new();
        for layer in &self.layers {
            let (guard, layout) = layer.weight.1.as_tensor().storage_and_layout();
            let w = read(&guard, layout, &layer.weight.0)?;
            let mut gw = layer.grad_w.clone();
            if layer.gain.is_some() {
                for (j, row) in gw.chunks_exact_mut(layer.d_in).enumerate() {
                    for (g, v) in row.iter_mut().zip(&w[j * layer.d_in..]) {
                        *g += layer.row_coef[j] * v;
                    }
                }
            }
            let t = |v: Vec<f32>, shape: &[usize]| {
                Tensor::from_vec(v, shape, &Device::Cpu).map_err(candle_err("gradient"))
            };
            out.insert(layer.weight.0.clone(), t(gw, &[layer.d_out, layer.d_in])?);
            if let Some((name, _)) = &layer.gain {
                out.insert(name.clone(), t(layer.grad_g.clone(), &[layer.d_out, 1])?);
            }
            out.insert(layer.bias.0.clone(), t(layer.grad_b.clone(), &[layer.d_out])?);
        }
        Ok(out)
    }

    /// Adam's state under [`crate::model::optim::Adam::state`]'s names (`adam.m.NAME`, `adam.v.NAME`,
    /// `adam.step`).
    pub fn state(&self) -> Result<HashMap<String, Tensor>> {
        let mut out = HashMap::new();
        for layer in &self.layers {
            for (k, (name, var)) in layer.vars() {
                let shape = var.dims().to_vec();
                let t = |v: &[f32]| {
                    Tensor::from_slice(v, shape.as_slice(), &Device::Cpu).map_err(candle_err("Adam moments"))
                };
                out.insert(format!("adam.m.{name}"), t(&layer.m[k])?);
                out.insert(format!("adam.v.{name}"), t(&layer.v[k])?);
            }
        }
        let step = Tensor::new(&[self.step as f64], &Device::Cpu).map_err(candle_err("Adam step count"))?;
        out.insert("adam.step".into(), step);
        Ok(out)
    }

    /// Restores a state written by [`FusedNgdf::state`] or by the reference Adam.
    pub fn load_state(&mut self, state: &HashMap<String, Tensor>) -> Result<()> {
        for layer in &mut self.layers {
            let vars: Vec<(usize, String)> = layer.vars().map(|(k, (n, _))| (k, n.clone())).collect();
            for (k, name) in vars {
                for (which, dst) in [("m", &mut layer.m[k]), ("v", &mut layer.v[k])] {
                    let key = format!("adam.{which}.{name}");
                    let t = state
                        .get(&key)
                        .ok_or_else(|| Error::invalid("checkpoint", format!("has no {key}")))?;
                    let values =
                        t.flatten_all().and_then(|t| t.to_vec1::<f32>()).map_err(candle_err(&key))?;
                    if values.len() != dst.len() {
                        return Err(Error::invalid(
                            "checkpoint",
                            format!("{key} has {} numbers, not {}", values.len(), dst.len()),
                        ));
                    }
                    *dst = values;
                }
            }
            layer.refresh_norms()?;
        }
        let step = state.get("adam.step").ok_or_else(|| Error::invalid("checkpoint", "has no adam.step"))?;
        self.step = step.to_vec1::<f64>().map_err(candle_err("adam.step"))?[0] as u64;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use candle_core::{DType, Module};
    use candle_nn::VarBuilder;
    use rand::{Rng, SeedableRng};

    use super::*;
    use crate::model::named_vars;
    use crate::model::net::ngdf::{NgdfNet, PoseInput};
    use crate::model::optim::Adam;

    /// Tensors equal to `rel` of the larger one's largest magnitude.
    fn assert_close(what: &str, got: &Tensor, want: &Tensor, rel: f32) {
        let d = (got - want).unwrap().abs().unwrap().max_all().unwrap().to_scalar::<f32>().unwrap();
        let m = want.abs().unwrap().max_all().unwrap().to_scalar::<f32>().unwrap();
        assert!(d <= rel * m.max(1e-30), "{what}: differs by {d} (largest value {m})");
    }

    fn network(seed: u64, input: PoseInput) -> (NgdfConfig, VarMap, NgdfNet) {
        // Wide enough that the hidden layers' Adam runs split over threads (its parallel path).
        let config = NgdfConfig { layers: 4, hidden: 160, latent_dim: 12, input };
        let varmap = VarMap::new();
        let net = NgdfNet::new(config, VarBuilder::from_varmap(&varmap, DType::F32, &Device::Cpu)).unwrap();
        crate::model::net::init::seeded_init(&varmap, "", seed).unwrap();
        (config, varmap, net)
    }

    fn batch(rng: &mut impl Rng, rows: usize, width: usize) -> (Vec<f32>, Vec<f32>) {
        let x = (0..rows * width).map(|_| rng.random_range(-0.5f32..0.5)).collect();
        let y = (0..rows * N_CONTROL_POINTS).map(|_| rng.random_range(0f32..0.3)).collect();
        (x, y)
    }

    #[test]
    fn the_fused_step_equals_autograd_and_adam_over_twenty_steps() {
        // Control-point inputs: a first layer of 15 + 12 (the other test has 7 + 12).
        let (config, ref_map, ref_net) = network(7, PoseInput::ControlPoints);
        let (_, fused_map, _) = network(7, PoseInput::ControlPoints);
        let params = AdamOptions { lr: 1e-3, ..AdamOptions::default() };
        let mut adam = Adam::new(named_vars(&ref_map), params).unwrap();
        let mut fused = FusedNgdf::new(config, &fused_map, params).unwrap();
        let width = config.input_dim();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for step in 1..=20 {
            // 130 rows take the row passes' parallel path, 7 and 24 the sequential one.
            let rows = [7, 24, 130][step % 3];
            let (x, y) = batch(&mut rng, rows, width);
            let xt = Tensor::from_vec(x.clone(), (rows, width), &Device::Cpu).unwrap();
            let yt = Tensor::from_vec(y.clone(), (rows, N_CONTROL_POINTS), &Device::Cpu).unwrap();
            let loss = (ref_net.forward(&xt).unwrap() - yt).unwrap().abs().unwrap().mean_all().unwrap();
            let want_loss = loss.to_scalar::<f32>().unwrap() as f64;
            let got_loss = fused.forward_loss(&x, &y, rows).unwrap();
            assert!(
                (got_loss - want_loss).abs() <= 1e-5 * want_loss,
                "step {step}: loss {got_loss} vs {want_loss}"
            );
            let grads = loss.backward().unwrap();
            fused.backward().unwrap();
            if step == 1 || step == 20 {
                let got = fused.gradients().unwrap();
                for (name, var) in named_vars(&ref_map) {
                    let want = grads.get(&var).unwrap();
                    assert_close(&format!("step {step}: gradient of {name}"), &got[&name], want, 1e-5);
                }
            }
            adam.step(&grads).unwrap();
            fused.adam_step().unwrap();
        }
        let (want_state, got_state) = (adam.state().unwrap(), fused.state().unwrap());
        for ((name, want), (_, got)) in named_vars(&ref_map).into_iter().zip(named_vars(&fused_map)) {
            // 2e-5: twenty Adam steps divide f32-rounded gradients by their own running size, so
            // an element whose gradient is near zero carries the rounding into its step (a wrong
            // gradient moves a weight by about the learning rate, 1e-3, 50 times more).
            assert_close(&format!("{name} after 20 steps"), got.as_tensor(), want.as_tensor(), 2e-5);
            for k in ["m", "v"] {
                let key = format!("adam.{k}.{name}");
                assert_close(&key, &got_state[&key], &want_state[&key], 1e-5);
            }
        }
        assert_eq!(got_state["adam.step"].to_vec1::<f64>().unwrap(), vec![20.0]);
    }

    #[test]
    fn a_restored_state_continues_as_the_engine_that_saved_it() {
        let (config, map_a, _) = network(1, PoseInput::Quaternion);
        let (_, map_b, _) = network(1, PoseInput::Quaternion);
        let params = AdamOptions { lr: 1e-3, ..AdamOptions::default() };
        let width = config.input_dim();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let batches: Vec<_> = (0..6).map(|_| batch(&mut rng, 16, width)).collect();
        let mut a = FusedNgdf::new(config, &map_a, params).unwrap();
        for (x, y) in &batches {
            a.forward_loss(x, y, 16).unwrap();
            a.backward_step().unwrap();
        }
        // b: three steps, then a fresh engine over the same variables with the saved state.
        let mut b = FusedNgdf::new(config, &map_b, params).unwrap();
        for (x, y) in &batches[..3] {
            b.forward_loss(x, y, 16).unwrap();
            b.backward_step().unwrap();
        }
        let state = b.state().unwrap();
        let mut b = FusedNgdf::new(config, &map_b, params).unwrap();
        b.load_state(&state).unwrap();
        for (x, y) in &batches[3..] {
            b.forward_loss(x, y, 16).unwrap();
            b.backward_step().unwrap();
        }
        for ((name, va), (_, vb)) in named_vars(&map_a).into_iter().zip(named_vars(&map_b)) {
            let (ta, tb) = (va.as_tensor().flatten_all().unwrap(), vb.as_tensor().flatten_all().unwrap());
            assert_eq!(ta.to_vec1::<f32>().unwrap(), tb.to_vec1::<f32>().unwrap(), "{name}");
        }
        assert!(
            b.forward_loss(&batches[0].0, &batches[0].1, 3).is_err(),
            "a batch of the wrong size is refused"
        );
    }
}
