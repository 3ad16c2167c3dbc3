//! The frozen field evaluated on the CPU without candle: distances and the gradient of each
//! pose's mean distance with respect to its network inputs (7 or 15 numbers, `PoseInput`), for batches of 1 to a few hundred poses,
//! with no allocation per call once its buffers have grown to the batch.
//!
//! The weights are stored input-major (row `j` holds the weights leaving input `j`), the layout
//! [`crate::model::infer::frozen::FrozenNgdf`] keeps too. One pose at a time, a layer is then a sum of the rows
//! of its active inputs (ReLU zeroes about half of them) and its backward pass a dot product
//! with the same rows, so forward and backward together read each active row twice and skip
//! the inactive ones (docs/planner.md, section 11). A few poses at once (planner seeds) go
//! through the few-row product (`kernels::few`: each weight read once for a group of poses),
//! many through the `gemm` crate on every thread. The candle path (`FrozenNgdf::forward_with_grad`) stays
//! the reference; a test checks this one against it.

use std::sync::Mutex;

use super::frozen::FrozenNgdf;
use crate::geometry::grasp::N_CONTROL_POINTS;
use crate::model::kernels::few;
use crate::model::kernels::matmul::matmul;
use crate::model::kernels::softplus_f32 as softplus;
use candle_core::Tensor;

use crate::model::candle_err;
use crate::model::kernels::rows::{Dense, Scratch, half_kernel_available, one_pose, sigmoid};
use crate::{Error, Result};

/// Batches up to this size run the one-pose kernel pose by pose; larger ones the GEMMs
/// (`cargo bench --bench field` prints both sides of the crossing).
pub const SPARSE_MAX_BATCH: usize = 4;

/// Batches smaller than this run the few-row product (`kernels::few`), larger ones the `gemm`
/// crate on every thread (`cargo bench --bench field` prints both sides).
pub const FEW_MAX_BATCH: usize = 16;

/// `out (rows x n) = x (rows x k) * w (k x n)`, all row-major: the few-row kernel below
/// [`FEW_MAX_BATCH`] rows (gemm's packing of `w` would dominate) on `packed`, `w` packed for it
/// (which knows `k` and `n`), else gemm on `threads`.
fn product(threads: usize, rows: usize, x: &[f32], w: &[f32], packed: &few::Packed, out: &mut [f32]) {
    if rows < FEW_MAX_BATCH {
        few::product(rows, x, packed, out);
    } else {
        let (k, n) = (packed.k(), packed.n());
        matmul(threads, (rows, n, k), out, (1, n), x, (1, k), w, (1, n));
    }
}

/// One layer as [`FastField::new`] takes it.
#[derive(Debug, Clone, PartialEq)]
pub struct LayerWeights {
    /// Inputs.
    pub d_in: usize,
    /// Outputs.
    pub d_out: usize,
    /// Input-major weights: `d_in` rows of `d_out`.
    pub w: Vec<f32>,
    /// `d_out` biases.
    pub bias: Vec<f32>,
}

/// How far the f16 weights move the field from f32 ([`FastField::half_precision_error`]).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct HalfPrecisionError {
    /// Poses compared.
    pub poses: usize,
    /// Largest difference of any control point's distance (m).
    pub max_distance_error_m: f64,
    /// Largest `|g16 - g32| / |g32|` of the input gradient over the poses.
    pub max_gradient_relative_error: f64,
    /// Its 99th percentile.
    pub p99_gradient_relative_error: f64,
    /// Its median.
    pub median_gradient_relative_error: f64,
}

/// The frozen network as this evaluator runs it.
#[derive(Debug)]
pub struct FastField {
    /// The first layer's pose rows (pose inputs x hidden), its bias with the latent folded in, then the
    /// weight-normalised layers with their effective weights, the output layer last.
    layers: Vec<Dense>,
    /// Whether single poses read the f16 copies of the weights after the first layer.
    half: bool,
    threads: usize,
    scratch: Mutex<Scratch>,
}

impl FastField {
    /// The evaluator of a frozen network (its weights copied out of candle).
    pub fn from_frozen(frozen: &FrozenNgdf) -> Result<FastField> {
        let flat = |t: &Tensor| t.flatten_all().and_then(|t| t.to_vec1::<f32>());
        let make = || -> candle_core::Result<Vec<LayerWeights>> {
            let mut layers = vec![LayerWeights {
                d_in: frozen.first_pose_t.dim(0)?,
                d_out: frozen.first_pose_t.dim(1)?,
                w: flat(&frozen.first_pose_t)?,
                bias: flat(&frozen.first_bias)?,
            }];
            for (w, b) in &frozen.layers {
                layers.push(LayerWeights { d_in: w.dim(0)?, d_out: w.dim(1)?, w: flat(w)?, bias: flat(b)? });
            }
            Ok(layers)
        };
        FastField::new(make().map_err(candle_err("the evaluator's weights"))?)
    }

    /// From each layer's weights, the first layer's pose rows first (with the latent folded
    /// into its bias); the last layer has the control points as outputs.
    pub fn new(layers: Vec<LayerWeights>) -> Result<Self> {
        let bad = |why: String| Err(Error::invalid("field evaluator weights", why));
        if layers.len() < 2 {
            return bad(format!("need at least 2 layers, got {}", layers.len()));
        }
        let mut prev = layers[0].d_in;
        if prev == 0 {
            return bad("the first layer has no inputs".to_string());
        }
        for (i, LayerWeights { d_in, d_out, w, bias: b }) in layers.iter().enumerate() {
            if *d_in != prev || w.len() != d_in * d_out || b.len() != *d_out {
                return bad(format!(
                    "layer {i} has {d_in} x {d_out} with {} weights and {} biases after a width of {prev}",
                    w.len(),
                    b.len()
                ));
            }
            prev = *d_out;
        }
        if prev != N_CONTROL_POINTS {
            return bad(format!("the last layer has {prev} outputs, not {N_CONTROL_POINTS}"));
        }
        Ok(FastField {
            layers: layers
                .into_iter()
                .map(|LayerWeights { d_in, d_out, w, bias }| {
                    let mut w_out_major = vec![0f32; w.len()];
                    for (i, row) in w.chunks_exact(d_out).enumerate() {
                        for (o, v) in row.iter().enumerate() {
                            w_out_major[o * d_in + i] = *v;
                        }
                    }
                    let w_strips = few::Packed::new(d_in, d_out, &w);
                    let w_out_major_strips = few::Packed::new(d_out, d_in, &w_out_major);
                    Dense { d_in, d_out, w, w_out_major, w_strips, w_out_major_strips, w16: Vec::new(), bias }
                })
                .collect(),
            half: false,
            threads: candle_core::utils::get_num_threads(),
            scratch: Mutex::new(Scratch::default()),
        })
    }

    /// The same evaluator, its single poses (batches up to [`SPARSE_MAX_BATCH`]) reading f16
    /// copies of the weights after the first layer (half the memory traffic; accumulation
    /// stays f32) where the CPU has F16C, AVX2 and FMA. Larger batches keep f32. Use it only
    /// where [`FastField::half_precision_error`] is within what the caller can accept.
    pub fn with_half_weights(mut self) -> Self {
        for layer in self.layers.iter_mut().skip(1) {
            layer.w16 = layer.w.iter().map(|v| half::f16::from_f32(*v).to_bits()).collect();
        }
        self.half = true;
        self
    }

    /// Network inputs per pose (the first layer's).
    pub fn input_dim(&self) -> usize {
        self.layers[0].d_in
    }

    /// The f16 weights' error against f32 on these poses (network inputs, rows of
    /// [`FastField::input_dim`]), one at a time.
    pub fn half_precision_error(&self, inputs: &[f32]) -> Result<HalfPrecisionError> {
        let dim = self.input_dim();
        if !inputs.len().is_multiple_of(dim) {
            return Err(Error::invalid(
                "field evaluation",
                format!("{} inputs are not rows of {dim}", inputs.len()),
            ));
        }
        if !half_kernel_available() {
            return Err(Error::invalid(
                "f16 weights",
                "this CPU lacks F16C, AVX2 or FMA, so single poses would read f32 weights: there is no f16 error to measure",
            ));
        }
        // One copy with the f16 weights serves both sides: the f32 kernel ignores them.
        let copy = (!self.half).then(|| {
            FastField {
                layers: self.layers.clone(),
                half: false,
                threads: self.threads,
                scratch: Mutex::default(),
            }
            .with_half_weights()
        });
        let layers = &copy.as_ref().unwrap_or(self).layers;
        let mut s = Scratch::default();
        let mut errs = Vec::with_capacity(inputs.len() / dim);
        let mut worst_d = 0f64;
        let (mut d32, mut g32) = ([0f32; N_CONTROL_POINTS], vec![0f32; dim]);
        let (mut d16, mut g16) = (d32, g32.clone());
        for x in inputs.chunks_exact(dim) {
            one_pose(layers, false, x, &mut s, &mut d32, &mut g32);
            one_pose(layers, true, x, &mut s, &mut d16, &mut g16);
            for (a, b) in d16.iter().zip(&d32) {
                worst_d = worst_d.max((a - b).abs() as f64);
            }
            let diff: f64 = g16.iter().zip(&g32).map(|(a, b)| ((a - b) as f64).powi(2)).sum::<f64>().sqrt();
            let norm: f64 = g32.iter().map(|b| (*b as f64).powi(2)).sum::<f64>().sqrt();
            errs.push(diff / norm.max(1e-12));
        }
        errs.sort_by(f64::total_cmp);
        let pick =
            |q: f64| errs.get(((errs.len() as f64 - 1.0) * q).round() as usize).copied().unwrap_or(0.0);
        Ok(HalfPrecisionError {
            poses: inputs.len() / dim,
            max_distance_error_m: worst_d,
            max_gradient_relative_error: pick(1.0),
            p99_gradient_relative_error: pick(0.99),
            median_gradient_relative_error: pick(0.5),
        })
    }

    /// Distances (a row of 5 per pose) and gradients of the mean distance (rows of
    /// [`FastField::input_dim`]) of poses given as the network's inputs (rows of the same).
    pub fn evaluate_into(
        &self,
        inputs: &[f32],
        distances: &mut [[f32; N_CONTROL_POINTS]],
        gradients: &mut [f32],
    ) -> Result<()> {
        let dim = self.input_dim();
        if !inputs.len().is_multiple_of(dim)
            || distances.len() * dim != inputs.len()
            || gradients.len() != inputs.len()
        {
            return Err(Error::invalid(
                "field evaluation",
                format!(
                    "{} inputs (rows of {dim}) but room for {} distances and {} gradient numbers",
                    inputs.len(),
                    distances.len(),
                    gradients.len()
                ),
            ));
        }
        let mut guard = self.scratch.lock().unwrap_or_else(|p| p.into_inner());
        let s = &mut *guard;
        if distances.len() <= SPARSE_MAX_BATCH {
            for ((x, d), g) in
                inputs.chunks_exact(dim).zip(distances.iter_mut()).zip(gradients.chunks_exact_mut(dim))
            {
                one_pose(&self.layers, self.half, x, s, d, g);
            }
        } else {
            self.batched(inputs, s, distances, gradients);
        }
        Ok(())
    }

    /// The batched path: every layer as one product over the batch ([`product`]).
    fn batched(
        &self,
        inputs: &[f32],
        s: &mut Scratch,
        distances: &mut [[f32; N_CONTROL_POINTS]],
        gradients: &mut [f32],
    ) {
        let rows = distances.len();
        let n = self.layers.len();
        s.acts.resize_with(n, Vec::new);
        for (l, layer) in self.layers.iter().enumerate() {
            let (done, rest) = s.acts.split_at_mut(l);
            let out = &mut rest[0];
            out.resize(rows * layer.d_out, 0.0);
            let input: &[f32] = if l == 0 { inputs } else { &done[l - 1] };
            // out = input (rows x d_in) * w (d_in x d_out).
            product(self.threads, rows, input, &layer.w, &layer.w_strips, out);
            let last = l == n - 1;
            for row in out.chunks_exact_mut(layer.d_out) {
                for (v, b) in row.iter_mut().zip(&layer.bias) {
                    *v += b;
                    if !last {
                        *v = v.max(0.0);
                    }
                }
            }
        }
        // Distances, and d mean / d z at the output: sigmoid(z) / points.
        let z = &s.acts[n - 1];
        s.grad_a.clear();
        for (r, d) in distances.iter_mut().enumerate() {
            for k in 0..N_CONTROL_POINTS {
                let zk = z[r * N_CONTROL_POINTS + k];
                d[k] = softplus(zk);
                s.grad_a.push(sigmoid(zk) / N_CONTROL_POINTS as f32);
            }
        }
        for l in (0..n).rev() {
            let layer = &self.layers[l];
            if l != n - 1 {
                for (g, h) in s.grad_a.iter_mut().zip(&s.acts[l]) {
                    if *h <= 0.0 {
                        *g = 0.0;
                    }
                }
            }
            s.grad_b.resize(rows * layer.d_in, 0.0);
            // grad_in = grad_out (rows x d_out) * w^T, w^T being the output-major copy.
            product(
                self.threads,
                rows,
                &s.grad_a,
                &layer.w_out_major,
                &layer.w_out_major_strips,
                &mut s.grad_b,
            );
            std::mem::swap(&mut s.grad_a, &mut s.grad_b);
        }
        gradients.copy_from_slice(&s.grad_a[..gradients.len()]);
    }
}

#[cfg(test)]
mod tests {
    use candle_core::{DType, Device, Tensor};
    use candle_nn::{VarBuilder, VarMap};
    use rand::{Rng, SeedableRng};

    use super::*;
    use crate::model::net::ngdf::{NgdfConfig, NgdfNet, PoseInput};

    #[test]
    fn the_evaluator_equals_the_candle_path_for_single_poses_and_batches() {
        for input in [PoseInput::Quaternion, PoseInput::ControlPoints, PoseInput::LatentFrame] {
            let config = NgdfConfig { input, ..NgdfConfig::default() };
            let dim = config.pose_columns();
            let varmap = VarMap::new();
            let net =
                NgdfNet::new(config, VarBuilder::from_varmap(&varmap, DType::F32, &Device::Cpu)).unwrap();
            crate::model::net::init::seeded_init(&varmap, "", 11).unwrap();
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
            let latent: Vec<f32> = (0..config.latent_dim).map(|_| rng.random_range(-0.3f32..0.3)).collect();
            let frozen = crate::model::infer::frozen::FrozenNgdf::new(&net, &latent).unwrap();
            let fast = FastField::from_frozen(&frozen).unwrap();
            assert_eq!(fast.input_dim(), dim);
            let n = 1000;
            let poses: Vec<f32> = (0..n * dim)
                .map(|i| rng.random_range(if i % dim < 3 { -0.5f32..0.5 } else { -1.0..1.0 }))
                .collect();
            let x = Tensor::from_vec(poses.clone(), (n, dim), &Device::Cpu).unwrap();
            let (want_d, want_g) = frozen.forward_with_grad(&x).unwrap();
            let (want_d, want_g): (Vec<Vec<f32>>, Vec<Vec<f32>>) =
                (want_d.to_vec2().unwrap(), want_g.to_vec2().unwrap());
            let scale_d = want_d.iter().flatten().fold(0f32, |m, v| m.max(v.abs()));
            let scale_g = want_g.iter().flatten().fold(0f32, |m, v| m.max(v.abs()));
            // Batches of 1 to 4 take the one-pose kernel, 5, 8 and 15 the few-row product,
            // 50 the GEMMs.
            for batch in [1, 2, 4, 5, 8, 15, 50] {
                let (mut worst_d, mut worst_g) = (0f32, 0f32);
                for start in (0..n).step_by(batch) {
                    let end = (start + batch).min(n);
                    let mut d = vec![[0f32; N_CONTROL_POINTS]; end - start];
                    let mut g = vec![0f32; (end - start) * dim];
                    fast.evaluate_into(&poses[start * dim..end * dim], &mut d, &mut g).unwrap();
                    for (i, r) in (start..end).enumerate() {
                        for k in 0..N_CONTROL_POINTS {
                            worst_d = worst_d.max((d[i][k] - want_d[r][k]).abs());
                        }
                        for k in 0..dim {
                            worst_g = worst_g.max((g[i * dim + k] - want_g[r][k]).abs());
                        }
                    }
                }
                assert!(
                    worst_d <= 1e-5 * scale_d,
                    "{input:?}, batch {batch}: distances differ by {worst_d} (scale {scale_d})"
                );
                assert!(
                    worst_g <= 1e-5 * scale_g,
                    "{input:?}, batch {batch}: gradients differ by {worst_g} (scale {scale_g})"
                );
            }
            // f16 weights: the same function to within f16's rounding (a wrong kernel is off by
            // the distances themselves); whether that is good enough is judged on trained weights.
            let half = FastField::from_frozen(&frozen).unwrap().with_half_weights();
            let err = half.half_precision_error(&poses[..200 * dim]).unwrap();
            assert_eq!(err.poses, 200);
            assert!(err.max_distance_error_m <= 1e-2 * scale_d as f64, "{err:?} (distance scale {scale_d})");
            assert!(err.median_gradient_relative_error <= 2e-2, "{err:?}");
            let mut d1 = [[0f32; N_CONTROL_POINTS]];
            let mut g1 = vec![0f32; dim];
            half.evaluate_into(&poses[..dim], &mut d1, &mut g1).unwrap();
            assert!(
                (d1[0][0] - want_d[0][0]).abs() <= 1e-2 * scale_d,
                "f16 distance {} vs {}",
                d1[0][0],
                want_d[0][0]
            );
            let mut short = vec![[0f32; N_CONTROL_POINTS]; 1];
            let mut g = vec![0f32; 2 * dim];
            assert!(fast.evaluate_into(&poses[..2 * dim], &mut short, &mut g).is_err());
        }
    }
}
