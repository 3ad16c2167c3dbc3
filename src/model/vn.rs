//! Vector-neuron layers (Deng et al., 2021): features are lists of 3-D vectors, shaped
//! `(batch, channels, 3, points)`, and every layer commutes with rotations of the 3-D axis:
//! linear maps mix channels, never coordinates; the nonlinearity clips each vector against a
//! learned direction.

use candle_core::{DType, Module, Tensor};
use candle_nn::VarBuilder;

use crate::Result;
use crate::model::candle_err;

/// `x` of shape `(b, c_in, 3, m)` -> `(b, c_out, 3, m)` by a channel-mixing matrix.
#[derive(Debug, Clone)]
pub struct VnLinear {
    weight: Tensor,
}

impl VnLinear {
    /// A `c_in -> c_out` layer, weights at `vb` `weight` (`c_out x c_in`).
    pub fn new(c_in: usize, c_out: usize, vb: VarBuilder) -> Result<Self> {
        Ok(VnLinear { weight: vb.get((c_out, c_in), "weight").map_err(candle_err("VN linear weight"))? })
    }
}

impl Module for VnLinear {
    fn forward(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        let (b, c, d, m) = x.dims4()?;
        let flat = x.reshape((b, c, d * m))?;
        let out = self.weight.broadcast_matmul(&flat)?;
        out.reshape((b, self.weight.dim(0)?, d, m))
    }
}

/// The vector-neuron leaky ReLU: each feature vector keeps its component along a learned
/// direction `k` when it points the same way, and loses it otherwise (times `1 - slope`).
#[derive(Debug, Clone)]
pub struct VnLeakyRelu {
    map_to_dir: VnLinear,
    slope: f64,
}

impl VnLeakyRelu {
    /// Directions from the input's `c_dir_in` channels to `c` directions.
    pub fn new(c_dir_in: usize, c: usize, slope: f64, vb: VarBuilder) -> Result<Self> {
        Ok(VnLeakyRelu { map_to_dir: VnLinear::new(c_dir_in, c, vb.pp("map_to_dir"))?, slope })
    }

    /// Applies the nonlinearity to `p` with directions taken from `x` (the same tensor for a
    /// plain activation; the layer's input for [`VnLinearLeakyRelu`]).
    pub fn apply(&self, p: &Tensor, x: &Tensor) -> candle_core::Result<Tensor> {
        let d = self.map_to_dir.forward(x)?;
        let dot = (p * &d)?.sum_keepdim(2)?;
        let d_sq = d.sqr()?.sum_keepdim(2)?;
        let negative = dot.lt(0.0)?.to_dtype(p.dtype())?;
        let along = (dot / (d_sq + 1e-6)?)?;
        let clipped = (p - (negative * along)?.broadcast_mul(&d)?)?;
        if self.slope == 0.0 {
            Ok(clipped)
        } else {
            p.affine(self.slope, 0.0)? + clipped.affine(1.0 - self.slope, 0.0)?
        }
    }
}

impl Module for VnLeakyRelu {
    fn forward(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        self.apply(x, x)
    }
}

/// A VN linear layer followed by a VN leaky ReLU whose directions come from the layer's input.
#[derive(Debug, Clone)]
pub struct VnLinearLeakyRelu {
    feat: VnLinear,
    act: VnLeakyRelu,
}

impl VnLinearLeakyRelu {
    /// `c_in -> c_out`.
    pub fn new(c_in: usize, c_out: usize, slope: f64, vb: VarBuilder) -> Result<Self> {
        Ok(VnLinearLeakyRelu {
            feat: VnLinear::new(c_in, c_out, vb.pp("map_to_feat"))?,
            act: VnLeakyRelu::new(c_in, c_out, slope, vb)?,
        })
    }
}

impl Module for VnLinearLeakyRelu {
    fn forward(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        let p = self.feat.forward(x)?;
        self.act.apply(&p, x)
    }
}

/// A VN residual block: `x + fc_1(act(fc_0(act(x))))`, with a linear shortcut when the widths
/// differ.
#[derive(Debug, Clone)]
pub struct VnResBlock {
    act_0: VnLeakyRelu,
    fc_0: VnLinear,
    act_1: VnLeakyRelu,
    fc_1: VnLinear,
    shortcut: Option<VnLinear>,
}

impl VnResBlock {
    /// `c_in -> c_out` through `c_h` hidden channels.
    pub fn new(c_in: usize, c_out: usize, c_h: usize, vb: VarBuilder) -> Result<Self> {
        Ok(VnResBlock {
            act_0: VnLeakyRelu::new(c_in, c_in, 0.0, vb.pp("actvn_0"))?,
            fc_0: VnLinear::new(c_in, c_h, vb.pp("fc_0"))?,
            act_1: VnLeakyRelu::new(c_h, c_h, 0.0, vb.pp("actvn_1"))?,
            fc_1: VnLinear::new(c_h, c_out, vb.pp("fc_1"))?,
            shortcut: if c_in == c_out { None } else { Some(VnLinear::new(c_in, c_out, vb.pp("shortcut"))?) },
        })
    }
}

impl Module for VnResBlock {
    fn forward(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        let net = self.fc_0.forward(&self.act_0.forward(x)?)?;
        let dx = self.fc_1.forward(&self.act_1.forward(&net)?)?;
        let xs = match &self.shortcut {
            Some(s) => s.forward(x)?,
            None => x.clone(),
        };
        xs + dx
    }
}

/// Edge features of a cloud for the first VN layer: for each point i and each of its `k`
/// nearest neighbours j (i itself among them), the vectors `x_j - x_i`, `x_i` and
/// `x_j x x_i` (cross product), as a `(3, 3, n * k)` array in channel, coordinate, edge order.
/// All three turn with the cloud, so the features are rotation-equivariant.
pub fn edge_features(points: &[[f32; 3]], k: usize) -> Vec<f32> {
    let n = points.len();
    let k = k.min(n);
    let mut out = vec![0f32; 9 * n * k];
    let mut dist: Vec<(f32, usize)> = Vec::with_capacity(n);
    for (i, xi) in points.iter().enumerate() {
        dist.clear();
        dist.extend(points.iter().enumerate().map(|(j, xj)| {
            let d = (0..3).map(|c| (xj[c] - xi[c]).powi(2)).sum::<f32>();
            (d, j)
        }));
        // Ties broken by index, so the graph does not depend on the sort's whims.
        dist.select_nth_unstable_by(k - 1, |a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let mut nearest: Vec<(f32, usize)> = dist[..k].to_vec();
        nearest.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        for (e, &(_, j)) in nearest.iter().enumerate() {
            let xj = points[j];
            let cross =
                [xj[1] * xi[2] - xj[2] * xi[1], xj[2] * xi[0] - xj[0] * xi[2], xj[0] * xi[1] - xj[1] * xi[0]];
            let edge = i * k + e;
            for c in 0..3 {
                out[c * n * k + edge] = xj[c] - xi[c];
                out[(3 + c) * n * k + edge] = xi[c];
                out[(6 + c) * n * k + edge] = cross[c];
            }
        }
    }
    out
}

/// Mean over the last axis of a `(b, c, 3, n * k)` tensor grouped by `k`: `(b, c, 3, n)`.
pub fn mean_over_neighbours(x: &Tensor, k: usize) -> candle_core::Result<Tensor> {
    let (b, c, d, nk) = x.dims4()?;
    x.reshape((b, c, d, nk / k, k))?.mean(4)
}

/// `(b, c, 3, n)` -> `(b, c, 3, 1)`: the mean over points.
pub fn mean_over_points(x: &Tensor) -> candle_core::Result<Tensor> {
    x.mean_keepdim(3)
}

/// The dtype all models use.
pub const DTYPE: DType = DType::F32;
