//! The network frozen for one latent: the latent's contribution folded into the first layer's
//! bias and every weight normalisation applied, so that a pose's distances are a plain MLP over
//! its pose inputs. The candle reference of inference; the evaluator without candle
//! ([`super::fast::FastField::from_frozen`]) is built from it.

use crate::model::candle_err;
use crate::model::net::ngdf::{NgdfNet, softplus};
use crate::{Error, Result};
use candle_core::Tensor;

/// The network with its weights fixed and one shape latent folded into the first layer's bias
/// (with [`PoseInput::LatentFrame`] the latent is in the pose's inputs instead, and the bias is
/// the layer's own): the form the level-set optimiser and the planner evaluate thousands of times per cloud. Its
/// input is the pose's numbers alone ([`PoseInput::dim`]), and [`FrozenNgdf::forward_with_grad`]
/// gives the gradient of each row's mean distance with respect to them by one backward sweep through the layers
/// (the weights' gradients, which autograd would also form, are never needed here).
#[derive(Debug, Clone)]
pub struct FrozenNgdf {
    /// First layer's pose columns, transposed: (pose inputs, hidden).
    pub(super) first_pose_t: Tensor,
    /// First layer's bias plus its latent columns times the latent: (1, hidden).
    pub(super) first_bias: Tensor,
    /// The weight-normalised layers, the output layer last: effective weight transposed to
    /// (in, out) and bias (1, out).
    pub(super) layers: Vec<(Tensor, Tensor)>,
}

impl FrozenNgdf {
    /// Freezes `net` for one latent (`latent_dim` numbers, the layout of the input row).
    pub fn new(net: &NgdfNet, latent: &[f32]) -> Result<FrozenNgdf> {
        let l = net.config.latent_dim;
        if latent.len() != l {
            return Err(Error::invalid(
                "shape latent",
                format!("has {} numbers; the network takes {l}", latent.len()),
            ));
        }
        let make = || -> candle_core::Result<FrozenNgdf> {
            let w0 = net.first.weight();
            let device = w0.device();
            let lat = Tensor::from_slice(latent, (1, l), device)?;
            let p = net.config.pose_columns();
            let first_pose_t = w0.narrow(1, 0, p)?.t()?.contiguous()?.detach();
            let b0 = match net.first.bias() {
                Some(b) => b.unsqueeze(0)?,
                None => Tensor::zeros((1, net.config.hidden), w0.dtype(), device)?,
            };
            let first_bias = if net.config.latent_columns() == 0 {
                b0.detach()
            } else {
                lat.matmul(&w0.narrow(1, p, l)?.t()?)?.add(&b0)?.detach()
            };
            let mut layers = Vec::with_capacity(net.hidden.len() + 1);
            for layer in net.hidden.iter().chain(std::iter::once(&net.out)) {
                layers.push(layer.effective_t()?);
            }
            Ok(FrozenNgdf { first_pose_t, first_bias, layers })
        };
        make().map_err(candle_err("freezing the network"))
    }
}

impl FrozenNgdf {
    /// Per-control-point distances of a (rows, pose inputs) batch of poses.
    pub fn forward(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        let mut h = x.matmul(&self.first_pose_t)?.broadcast_add(&self.first_bias)?.relu()?;
        let last = self.layers.len() - 1;
        for (i, (w, b)) in self.layers.iter().enumerate() {
            let z = h.matmul(w)?.broadcast_add(b)?;
            h = if i == last { softplus(&z)? } else { z.relu()? };
        }
        Ok(h)
    }

    /// Distances of a (rows, pose inputs) batch and the gradient of each row's mean distance
    /// with respect to its inputs, of the same shape.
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
