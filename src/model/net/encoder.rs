//! Shape encoders: a point cloud (mean-centred) -> a latent of 3-D vectors, `(batch, 256, 3)`.
//!
//! [`VnEncoder`] is the original's vector-neuron PointNet (docs/protocol.md): kNN edge features
//! (k = 20), a VN linear + leaky ReLU layer 3 -> 128, five VN residual blocks of width 128 with
//! mean-pooled global features concatenated after each, a mean over points and a VN linear to
//! 256 channels; points multiplied by 10 inside. It is rotation-equivariant: turning the cloud
//! turns every latent vector the same way. The original's batch norm is left out (VN batch norm
//! needs batch statistics that a frozen encoder of one cloud at a time does not have).
//!
//! [`ConstantEncoder`] serves single-object models, where the shape never changes: a zero latent.

use candle_core::{Device, Module, Tensor};
use candle_nn::VarBuilder;
use serde::{Deserialize, Serialize};

use crate::model::candle_err;
use crate::model::net::vn::{
    DTYPE, VnLeakyRelu, VnLinear, VnLinearLeakyRelu, VnResBlock, edge_features, mean_over_points,
};
use crate::{Error, Result};

/// What every encoder does: clouds in, latents out.
pub trait ShapeEncoder: Send + Sync {
    /// Latent vectors per cloud.
    fn latent_channels(&self) -> usize;

    /// Encodes clouds (each a list of points in its mean frame, metres), all of one size, into
    /// a `(clouds, latent_channels, 3)` tensor.
    fn encode(&self, clouds: &[Vec<[f32; 3]>]) -> Result<Tensor>;
}

/// Architecture of a [`VnEncoder`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct VnEncoderConfig {
    /// Neighbours of each point in the edge graph.
    pub k: usize,
    /// Width of the residual blocks.
    pub hidden: usize,
    /// Latent channels (3-D vectors).
    pub latent: usize,
    /// Residual blocks.
    pub blocks: usize,
}

impl Default for VnEncoderConfig {
    fn default() -> Self {
        VnEncoderConfig { k: 20, hidden: 128, latent: 256, blocks: 5 }
    }
}

/// Points are multiplied by this inside the encoder (the original's scale).
pub const POINT_SCALE: f32 = 10.0;

/// The vector-neuron PointNet encoder.
#[derive(Debug, Clone)]
pub struct VnEncoder {
    config: VnEncoderConfig,
    device: Device,
    conv_pos: VnLinearLeakyRelu,
    fc_pos: VnLinear,
    blocks: Vec<VnResBlock>,
    act_c: VnLeakyRelu,
    fc_c: VnLinear,
}

impl VnEncoder {
    /// Builds the encoder's layers from `vb`.
    pub fn new(config: VnEncoderConfig, vb: VarBuilder) -> Result<Self> {
        let h = config.hidden;
        if config.k == 0 || h == 0 || config.latent == 0 || config.blocks == 0 {
            return Err(Error::invalid("VN encoder config", format!("{config:?} has a zero size")));
        }
        Ok(VnEncoder {
            device: vb.device().clone(),
            conv_pos: VnLinearLeakyRelu::new(3, h, 0.0, vb.pp("conv_pos"))?,
            fc_pos: VnLinear::new(h, 2 * h, vb.pp("fc_pos"))?,
            blocks: (0..config.blocks)
                .map(|i| VnResBlock::new(2 * h, h, h, vb.pp(format!("block_{i}"))))
                .collect::<Result<_>>()?,
            act_c: VnLeakyRelu::new(h, h, 0.0, vb.pp("actvn_c"))?,
            fc_c: VnLinear::new(h, config.latent, vb.pp("fc_c"))?,
            config,
        })
    }

    /// Its architecture.
    pub fn config(&self) -> VnEncoderConfig {
        self.config
    }

    /// The same encoder (the same variables) computed by candle's tensor ops alone: the first
    /// layer and its mean over neighbours as separate layers, the VN activations as a dozen
    /// ops each. The reference of the fused ops; slower.
    pub fn with_reference_ops(&self) -> VnEncoder {
        let mut e = self.clone();
        e.conv_pos.set_fused(false);
        for b in &mut e.blocks {
            b.set_fused(false);
        }
        e.act_c.set_fused(false);
        e
    }

    /// The encoder on precomputed edge features `(b, 3, 3, n * k)` of clouds already scaled by
    /// [`POINT_SCALE`] (see [`edge_features`]): latents `(b, latent, 3)`.
    pub fn forward_edges(&self, edges: &Tensor) -> candle_core::Result<Tensor> {
        let k = self.config.k;
        let net = self.conv_pos.forward_edges_mean(edges, k)?;
        let mut net = self.fc_pos.forward(&net)?;
        let last = self.blocks.len() - 1;
        for (i, block) in self.blocks.iter().enumerate() {
            net = block.forward(&net)?;
            if i < last {
                let pooled = mean_over_points(&net)?.broadcast_as(net.shape())?;
                net = Tensor::cat(&[&net, &pooled], 1)?;
            }
        }
        let net = mean_over_points(&net)?;
        let c = self.fc_c.forward(&self.act_c.forward(&net)?)?;
        c.squeeze(3)
    }
}

impl ShapeEncoder for VnEncoder {
    fn latent_channels(&self) -> usize {
        self.config.latent
    }

    fn encode(&self, clouds: &[Vec<[f32; 3]>]) -> Result<Tensor> {
        let Some(first) = clouds.first() else {
            return Err(Error::invalid("clouds to encode", "there are none"));
        };
        let n = first.len();
        if n == 0 || clouds.iter().any(|c| c.len() != n) {
            return Err(Error::invalid(
                "clouds to encode",
                "must all have the same, non-zero number of points",
            ));
        }
        if clouds.iter().flatten().flatten().any(|v| !v.is_finite()) {
            return Err(Error::invalid("clouds to encode", "contain a non-finite coordinate"));
        }
        let k = self.config.k.min(n);
        let mut data = Vec::with_capacity(clouds.len() * 9 * n * k);
        for c in clouds {
            let scaled: Vec<[f32; 3]> = c.iter().map(|p| p.map(|v| v * POINT_SCALE)).collect();
            data.extend(edge_features(&scaled, k));
        }
        let edges = Tensor::from_vec(data, (clouds.len(), 3, 3, n * k), &self.device)
            .map_err(candle_err("edge features"))?
            .to_dtype(DTYPE)
            .map_err(candle_err("edge features"))?;
        let encoder = VnEncoder { config: VnEncoderConfig { k, ..self.config }, ..self.clone() };
        encoder.forward_edges(&edges).map_err(candle_err("VN encoder forward"))
    }
}

/// A constant (zero) latent: for a model of one object, whose shape never changes.
#[derive(Debug, Clone)]
pub struct ConstantEncoder {
    /// Latent channels.
    pub channels: usize,
    /// Device of the latents.
    pub device: Device,
}

impl ShapeEncoder for ConstantEncoder {
    fn latent_channels(&self) -> usize {
        self.channels
    }

    fn encode(&self, clouds: &[Vec<[f32; 3]>]) -> Result<Tensor> {
        Tensor::zeros((clouds.len(), self.channels, 3), DTYPE, &self.device)
            .map_err(candle_err("constant latent"))
    }
}
