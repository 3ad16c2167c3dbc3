//! The occupancy decoder that pretrains the shape encoder (NDF's `DecoderInner`, narrower): it
//! reads only rotation-invariant features of the latent and a point, so that the predicted
//! occupancy turns with the cloud. `model::pretrain` fits it.

use crate::Result;
use crate::model::candle_err;
use crate::model::net::encoder::POINT_SCALE;
use crate::model::net::vn::VnLinear;
use candle_core::{Module, Tensor};
use candle_nn::VarBuilder;

/// The occupancy decoder (NDF's `DecoderInner`, narrower): the invariant features, a linear
/// layer, residual blocks of two linear layers (ReLU before each; the second starts at zero, so
/// a block starts as its shortcut), a leaky ReLU (0.2) and a linear layer to one logit.
#[derive(Debug, Clone)]
pub struct OccupancyDecoder {
    pub(crate) z_in: VnLinear,
    pub(crate) fc_in: candle_nn::Linear,
    pub(crate) blocks: Vec<[candle_nn::Linear; 2]>,
    pub(crate) fc_out: candle_nn::Linear,
    /// The second head, regressing the clamped signed distance (docs/encoder.md, section 6), when the
    /// decoder has one.
    pub(crate) fc_sdf: Option<candle_nn::Linear>,
}

impl OccupancyDecoder {
    /// For `channels` latent vectors: `blocks` residual blocks `hidden` wide, and with
    /// `sdf_head` a second output beside the occupancy logit (the clamped signed distance).
    pub fn new(
        channels: usize,
        hidden: usize,
        blocks: usize,
        sdf_head: bool,
        vb: VarBuilder,
    ) -> Result<Self> {
        let linear = |i: usize, o: usize, name: String| {
            candle_nn::linear(i, o, vb.pp(&name)).map_err(candle_err(format!("decoder {name}")))
        };
        Ok(OccupancyDecoder {
            z_in: VnLinear::new(channels, channels, vb.pp("z_in"))?,
            fc_in: linear(2 * channels + 1, hidden, "fc_in".into())?,
            blocks: (0..blocks)
                .map(|b| {
                    Ok([
                        linear(hidden, hidden, format!("block_{b}.fc_0"))?,
                        linear(hidden, hidden, format!("block_{b}.fc_1"))?,
                    ])
                })
                .collect::<Result<_>>()?,
            fc_out: linear(hidden, 1, "fc_out".into())?,
            fc_sdf: if sdf_head { Some(linear(hidden, 1, "fc_sdf".into())?) } else { None },
        })
    }

    /// Logits `(b, t)` of points `(b, t, 3)` (the cloud's mean frame, m) given latents `(b, c, 3)`.
    pub fn forward(&self, latent: &Tensor, points: &Tensor) -> candle_core::Result<Tensor> {
        let (b, t, _) = points.dims3()?;
        self.fc_out.forward(&self.trunk(latent, points)?)?.reshape((b, t))
    }

    /// The logits, and with a second head the predicted signed distance `(b, t)` as a share of
    /// [`SDF_CLAMP_M`] (inside negative).
    pub fn forward_with_sdf(
        &self,
        latent: &Tensor,
        points: &Tensor,
    ) -> candle_core::Result<(Tensor, Option<Tensor>)> {
        let (b, t, _) = points.dims3()?;
        let h = self.trunk(latent, points)?;
        let logits = self.fc_out.forward(&h)?.reshape((b, t))?;
        let sdf = match &self.fc_sdf {
            Some(fc) => Some(fc.forward(&h)?.reshape((b, t))?),
            None => None,
        };
        Ok((logits, sdf))
    }

    /// The last hidden features `(b t, hidden)`, after the leaky ReLU.
    fn trunk(&self, latent: &Tensor, points: &Tensor) -> candle_core::Result<Tensor> {
        let (b, t, _) = points.dims3()?;
        let c = latent.dim(1)?;
        let p = (points * POINT_SCALE as f64)?;
        let net_z = p.matmul(&latent.transpose(1, 2)?)?;
        let z_dir = self.z_in.forward(&latent.unsqueeze(3)?)?.squeeze(3)?;
        let z_inv = (latent * z_dir)?.sum(2)?.unsqueeze(1)?.broadcast_as((b, t, c))?;
        let pp = p.sqr()?.sum_keepdim(2)?;
        let features = Tensor::cat(&[&pp, &net_z, &z_inv.contiguous()?], 2)?.reshape((b * t, 2 * c + 1))?;
        let mut h = self.fc_in.forward(&features)?;
        for [fc_0, fc_1] in &self.blocks {
            let net = fc_0.forward(&h.relu()?)?;
            h = (h + fc_1.forward(&net.relu()?)?)?;
        }
        h.maximum(&(&h * 0.2)?)
    }
}
