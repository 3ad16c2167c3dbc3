//! The NGDF network: (query pose in the cloud's mean frame, shape latent) -> one distance per
//! control point. 8 hidden layers of 512 with ReLU, weight normalisation on all but the first,
//! softplus on the output (PROTOCOL.md).

use candle_core::{Module, Tensor};
use candle_nn::VarBuilder;
use serde::{Deserialize, Serialize};

use crate::geometry::grasp::N_CONTROL_POINTS;
use crate::model::candle_err;
use crate::{Error, Result};

/// Numbers describing a pose to the network: position (m) and a unit quaternion (w, x, y, z).
pub const POSE_DIM: usize = 7;

/// Architecture of an [`NgdfNet`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct NgdfConfig {
    /// Hidden layers.
    pub layers: usize,
    /// Width of each.
    pub hidden: usize,
    /// Latent inputs (3 x the encoder's latent channels).
    pub latent_dim: usize,
}

impl Default for NgdfConfig {
    fn default() -> Self {
        NgdfConfig { layers: 8, hidden: 512, latent_dim: 3 * 256 }
    }
}

impl NgdfConfig {
    /// Weights of the network (f32 each).
    pub fn parameters(&self) -> f64 {
        let (h, l) = (self.hidden as f64, self.layers as f64);
        (POSE_DIM + self.latent_dim) as f64 * h
            + (l - 1.0).max(0.0) * (h * h + 2.0 * h)
            + h * (N_CONTROL_POINTS as f64 + 2.0)
    }

    /// An error for a zero size, or a network whose weights, gradients and two Adam moments
    /// would not fit in memory (with the estimate).
    pub fn check(&self) -> Result<()> {
        if self.layers == 0 || self.hidden == 0 {
            return Err(Error::invalid(
                "NGDF config",
                format!(
                    "{} layers of {} units: a network needs at least one layer of one unit",
                    self.layers, self.hidden
                ),
            ));
        }
        crate::io::check_memory(
            &format!(
                "an NGDF of {} layers of {} units ({:.3e} weights)",
                self.layers,
                self.hidden,
                self.parameters()
            ),
            self.parameters() * 4.0 * 4.0,
        )
    }
}

/// A linear layer whose weight is `g * v / |v|` row by row (weight normalisation).
#[derive(Debug, Clone)]
pub struct WeightNormLinear {
    v: Tensor,
    g: Tensor,
    bias: Tensor,
}

impl WeightNormLinear {
    /// `d_in -> d_out`; variables `weight_v` (d_out x d_in), `weight_g` (d_out x 1), `bias`.
    pub fn new(d_in: usize, d_out: usize, vb: VarBuilder) -> Result<Self> {
        Ok(WeightNormLinear {
            v: vb.get((d_out, d_in), "weight_v").map_err(candle_err("weight_v"))?,
            g: vb.get((d_out, 1), "weight_g").map_err(candle_err("weight_g"))?,
            bias: vb.get(d_out, "bias").map_err(candle_err("bias"))?,
        })
    }
}

impl WeightNormLinear {
    /// The effective weight `g v / |v|`, transposed to (in, out), and the bias as (1, out).
    fn effective_t(&self) -> candle_core::Result<(Tensor, Tensor)> {
        let norm = self.v.sqr()?.sum_keepdim(1)?.sqrt()?;
        let w = self.v.broadcast_mul(&(&self.g / norm)?)?;
        Ok((w.t()?.contiguous()?.detach(), self.bias.unsqueeze(0)?.detach()))
    }
}

impl Module for WeightNormLinear {
    /// `x (g v / |v|)^T + b`, computed as `(x v^T) * (g / |v|)^T + b`: scaling the outputs
    /// instead of the weight's rows is the same product and keeps the backward pass off the
    /// full weight matrix (5x faster training steps here).
    fn forward(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        let norm = self.v.sqr()?.sum_keepdim(1)?.sqrt()?;
        let scale = (&self.g / norm)?.t()?;
        x.matmul(&self.v.t()?)?.broadcast_mul(&scale)?.broadcast_add(&self.bias)
    }
}

/// Numerically stable softplus: `max(x, 0) + ln(1 + e^-|x|)`.
pub fn softplus(x: &Tensor) -> candle_core::Result<Tensor> {
    x.relu()? + (x.abs()?.neg()?.exp()? + 1.0)?.log()?
}

/// [`softplus`] of one f32, by the same formula (the hand-written paths match the tensor one).
#[inline]
pub(crate) fn softplus_f32(x: f32) -> f32 {
    x.max(0.0) + (1.0 + (-x.abs()).exp()).ln()
}

/// The NGDF network.
#[derive(Debug, Clone)]
pub struct NgdfNet {
    config: NgdfConfig,
    first: candle_nn::Linear,
    hidden: Vec<WeightNormLinear>,
    out: WeightNormLinear,
}

impl NgdfNet {
    /// Builds the layers from `vb` (`l0`, `l1`..`l{layers-1}`, `out`).
    pub fn new(config: NgdfConfig, vb: VarBuilder) -> Result<Self> {
        config.check()?;
        let d_in = POSE_DIM + config.latent_dim;
        let first = candle_nn::linear(d_in, config.hidden, vb.pp("l0")).map_err(candle_err("layer l0"))?;
        let hidden = (1..config.layers)
            .map(|i| WeightNormLinear::new(config.hidden, config.hidden, vb.pp(format!("l{i}"))))
            .collect::<Result<_>>()?;
        let out = WeightNormLinear::new(config.hidden, N_CONTROL_POINTS, vb.pp("out"))?;
        Ok(NgdfNet { config, first, hidden, out })
    }

    /// Its architecture.
    pub fn config(&self) -> NgdfConfig {
        self.config
    }
}

impl Module for NgdfNet {
    /// `(batch, 7 + latent_dim)` -> `(batch, 5)` distances (m), non-negative.
    fn forward(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        let mut h = self.first.forward(x)?.relu()?;
        for layer in &self.hidden {
            h = layer.forward(&h)?.relu()?;
        }
        softplus(&self.out.forward(&h)?)
    }
}

/// The network with its weights fixed and one shape latent folded into the first layer's bias:
/// the form the level-set optimiser and the planner evaluate thousands of times per cloud. Its
/// input is the 7 pose numbers alone, and [`FrozenNgdf::forward_with_grad`] gives the gradient
/// of each row's mean distance with respect to them by one backward sweep through the layers
/// (the weights' gradients, which autograd would also form, are never needed here).
#[derive(Debug, Clone)]
pub struct FrozenNgdf {
    /// First layer's pose columns, transposed: (7, hidden).
    first_pose_t: Tensor,
    /// First layer's bias plus its latent columns times the latent: (1, hidden).
    first_bias: Tensor,
    /// The weight-normalised layers, the output layer last: effective weight transposed to
    /// (in, out) and bias (1, out).
    layers: Vec<(Tensor, Tensor)>,
}

impl NgdfNet {
    /// Freezes the network for one latent (`latent_dim` numbers, the layout of the input row).
    pub fn freeze(&self, latent: &[f32]) -> Result<FrozenNgdf> {
        let l = self.config.latent_dim;
        if latent.len() != l {
            return Err(Error::invalid(
                "shape latent",
                format!("has {} numbers; the network takes {l}", latent.len()),
            ));
        }
        let make = || -> candle_core::Result<FrozenNgdf> {
            let w0 = self.first.weight();
            let device = w0.device();
            let lat = Tensor::from_slice(latent, (1, l), device)?;
            let first_pose_t = w0.narrow(1, 0, POSE_DIM)?.t()?.contiguous()?.detach();
            let b0 = match self.first.bias() {
                Some(b) => b.unsqueeze(0)?,
                None => Tensor::zeros((1, self.config.hidden), w0.dtype(), device)?,
            };
            let first_bias = lat.matmul(&w0.narrow(1, POSE_DIM, l)?.t()?)?.add(&b0)?.detach();
            let mut layers = Vec::with_capacity(self.hidden.len() + 1);
            for layer in self.hidden.iter().chain(std::iter::once(&self.out)) {
                layers.push(layer.effective_t()?);
            }
            Ok(FrozenNgdf { first_pose_t, first_bias, layers })
        };
        make().map_err(candle_err("freezing the network"))
    }
}

impl FrozenNgdf {
    /// The same network for [`super::fast_field::FastField`], the evaluator without candle.
    pub fn evaluator(&self) -> Result<super::fast_field::FastField> {
        let flat = |t: &Tensor| t.flatten_all().and_then(|t| t.to_vec1::<f32>());
        use super::fast_field::LayerWeights;
        let make = || -> candle_core::Result<Vec<LayerWeights>> {
            let mut layers = vec![LayerWeights {
                d_in: POSE_DIM,
                d_out: self.first_pose_t.dim(1)?,
                w: flat(&self.first_pose_t)?,
                bias: flat(&self.first_bias)?,
            }];
            for (w, b) in &self.layers {
                layers.push(LayerWeights { d_in: w.dim(0)?, d_out: w.dim(1)?, w: flat(w)?, bias: flat(b)? });
            }
            Ok(layers)
        };
        super::fast_field::FastField::new(make().map_err(candle_err("the evaluator's weights"))?)
    }

    /// Per-control-point distances of a (rows, 7) batch of poses.
    pub fn forward(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        let mut h = x.matmul(&self.first_pose_t)?.broadcast_add(&self.first_bias)?.relu()?;
        let last = self.layers.len() - 1;
        for (i, (w, b)) in self.layers.iter().enumerate() {
            let z = h.matmul(w)?.broadcast_add(b)?;
            h = if i == last { softplus(&z)? } else { z.relu()? };
        }
        Ok(h)
    }

    /// Distances of a (rows, 7) batch and the gradient of each row's mean distance with respect
    /// to its 7 inputs, (rows, 7).
    pub fn forward_with_grad(&self, x: &Tensor) -> candle_core::Result<(Tensor, Tensor)> {
        // Forward, keeping each hidden activation: ReLU's derivative is where it is positive.
        let mut acts = Vec::with_capacity(self.layers.len());
        acts.push(x.matmul(&self.first_pose_t)?.broadcast_add(&self.first_bias)?.relu()?);
        let last = self.layers.len() - 1;
        for (w, b) in &self.layers[..last] {
            let h = acts[acts.len() - 1].matmul(w)?.broadcast_add(b)?.relu()?;
            acts.push(h);
        }
        let (w_out, b_out) = &self.layers[last];
        let z = acts[last].matmul(w_out)?.broadcast_add(b_out)?;
        let out = softplus(&z)?;
        // Backward: d mean / d z = sigmoid(z) / points; then through each layer.
        let points = z.dim(1)? as f64;
        let sigmoid = (z.neg()?.exp()? + 1.0)?.recip()?;
        let mut grad = (sigmoid / points)?.matmul(&w_out.t()?)?;
        for i in (0..last).rev() {
            let mask = acts[i + 1].gt(0f64)?.to_dtype(grad.dtype())?;
            grad = (grad * mask)?.matmul(&self.layers[i].0.t()?)?;
        }
        let mask = acts[0].gt(0f64)?.to_dtype(grad.dtype())?;
        let dx = (grad * mask)?.matmul(&self.first_pose_t.t()?)?;
        Ok((out, dx))
    }
}

#[cfg(test)]
mod tests {
    use candle_core::{DType, Device, Var};
    use candle_nn::VarMap;

    use super::*;

    #[test]
    fn the_frozen_network_and_its_gradient_equal_the_network_and_autograd() {
        let config = NgdfConfig { layers: 3, hidden: 16, latent_dim: 6 };
        let varmap = VarMap::new();
        let net = NgdfNet::new(config, VarBuilder::from_varmap(&varmap, DType::F32, &Device::Cpu)).unwrap();
        crate::model::init::seeded_init(&varmap, "", 3).unwrap();
        let latent = [0.3f32, -0.2, 0.5, 0.1, -0.4, 0.25];
        let poses: Vec<f32> = (0..4 * POSE_DIM).map(|i| ((i * 37 % 11) as f32 - 5.0) * 0.05).collect();
        let mut rows = Vec::new();
        for p in poses.chunks(POSE_DIM) {
            rows.extend_from_slice(p);
            rows.extend_from_slice(&latent);
        }
        let full =
            Var::from_tensor(&Tensor::from_vec(rows, (4, POSE_DIM + 6), &Device::Cpu).unwrap()).unwrap();
        let want = net.forward(full.as_tensor()).unwrap();
        let grads = want.mean(1).unwrap().sum_all().unwrap().backward().unwrap();
        let want_grad = grads.get(&full).unwrap().narrow(1, 0, POSE_DIM).unwrap();

        let frozen = net.freeze(&latent).unwrap();
        let x = Tensor::from_vec(poses, (4, POSE_DIM), &Device::Cpu).unwrap();
        let (out, grad) = frozen.forward_with_grad(&x).unwrap();
        let close = |a: &Tensor, b: &Tensor| {
            let d = (a - b).unwrap().abs().unwrap().max_all().unwrap().to_scalar::<f32>().unwrap();
            let m = b.abs().unwrap().max_all().unwrap().to_scalar::<f32>().unwrap();
            assert!(d <= 1e-5 * m.max(1.0), "differ by {d} (scale {m})");
        };
        close(&out, &want);
        close(&frozen.forward(&x).unwrap(), &want);
        close(&grad, &want_grad);
        assert!(net.freeze(&latent[..5]).unwrap_err().to_string().contains("latent"));
    }
}
