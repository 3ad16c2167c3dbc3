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
    /// The element-wise part as one op ([`VnLeakyRelu::apply`]); off: the tensor ops.
    fused: bool,
}

impl VnLeakyRelu {
    /// Directions from the input's `c_dir_in` channels to `c` directions.
    pub fn new(c_dir_in: usize, c: usize, slope: f64, vb: VarBuilder) -> Result<Self> {
        Ok(VnLeakyRelu { map_to_dir: VnLinear::new(c_dir_in, c, vb.pp("map_to_dir"))?, slope, fused: true })
    }

    /// Applies the nonlinearity to `p` with directions taken from `x` (the same tensor for a
    /// plain activation; the layer's input for [`VnLinearLeakyRelu`]). On the CPU the
    /// element-wise part is one candle op with its own backward (a dozen tensor ops and their
    /// gradients otherwise, each a pass over the features); the tensor ops are the reference
    /// (`fused` off, tested to agree).
    pub fn apply(&self, p: &Tensor, x: &Tensor) -> candle_core::Result<Tensor> {
        let d = self.map_to_dir.forward(x)?;
        if self.fused && p.device().is_cpu() && p.dims().len() == 4 && p.dim(2)? == 3 {
            let op = VnReluOp { keep: (1.0 - self.slope) as f32 };
            return p.contiguous()?.apply_op2(&d.contiguous()?, op);
        }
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

impl VnLeakyRelu {
    /// Runs the element-wise part as one op (`true`, the default) or as the tensor ops.
    pub fn set_fused(&mut self, fused: bool) {
        self.fused = fused;
    }
}

impl Module for VnLeakyRelu {
    fn forward(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        self.apply(x, x)
    }
}

/// The VN leaky ReLU's element-wise part: features `p` and directions `d`, both
/// `(b, c, 3, m)`, to [`vn_clip`] of every vector; its backward by [`vn_clip_grad`].
struct VnReluOp {
    keep: f32,
}

impl candle_core::CustomOp2 for VnReluOp {
    fn name(&self) -> &'static str {
        "vn-leaky-relu"
    }

    fn cpu_fwd(
        &self,
        s1: &candle_core::CpuStorage,
        l1: &candle_core::Layout,
        s2: &candle_core::CpuStorage,
        l2: &candle_core::Layout,
    ) -> candle_core::Result<(candle_core::CpuStorage, candle_core::Shape)> {
        use candle_core::CpuStorage::F32;
        let (F32(p), F32(d)) = (s1, s2) else { candle_core::bail!("{}: f32 only", self.name()) };
        let (Some((p0, p1)), Some((d0, d1))) = (l1.contiguous_offsets(), l2.contiguous_offsets()) else {
            candle_core::bail!("{}: contiguous operands only", self.name())
        };
        let (_, _, three, m) = l1.shape().dims4()?;
        if three != 3 || l1.shape() != l2.shape() {
            candle_core::bail!("{}: features {:?} and directions {:?}", self.name(), l1.shape(), l2.shape());
        }
        let mut out = vec![0f32; p1 - p0];
        let keep = self.keep;
        // Rows of (b, c), each 3 planes of m points, over the threads.
        use rayon::prelude::*;
        out.par_chunks_mut(3 * m).zip(p[p0..p1].par_chunks(3 * m).zip(d[d0..d1].par_chunks(3 * m))).for_each(
            |(o, (pr, dr))| {
                for i in 0..m {
                    let q =
                        vn_clip([pr[i], pr[m + i], pr[2 * m + i]], [dr[i], dr[m + i], dr[2 * m + i]], keep);
                    (o[i], o[m + i], o[2 * m + i]) = (q[0], q[1], q[2]);
                }
            },
        );
        Ok((F32(out), l1.shape().clone()))
    }

    fn bwd(
        &self,
        p: &Tensor,
        d: &Tensor,
        _res: &Tensor,
        grad: &Tensor,
    ) -> candle_core::Result<(Option<Tensor>, Option<Tensor>)> {
        let m = p.dim(3)?;
        let (pv, dv, gv) = (cpu_values(p)?, cpu_values(d)?, cpu_values(grad)?);
        let keep = self.keep;
        // Both gradients in one pass: rows of 6 planes (3 for p, 3 for d).
        let mut both = vec![0f32; 2 * pv.len()];
        {
            use rayon::prelude::*;
            both.par_chunks_mut(6 * m)
                .zip(pv.par_chunks(3 * m).zip(dv.par_chunks(3 * m)).zip(gv.par_chunks(3 * m)))
                .for_each(|(o, ((pr, dr), gr))| {
                    for i in 0..m {
                        let at = |r: &[f32]| [r[i], r[m + i], r[2 * m + i]];
                        let (dp, dd) = vn_clip_grad(at(pr), at(dr), at(gr), keep);
                        for x in 0..3 {
                            o[x * m + i] = dp[x];
                            o[(3 + x) * m + i] = dd[x];
                        }
                    }
                });
        }
        let (mut gp, mut gd) = (Vec::with_capacity(pv.len()), Vec::with_capacity(pv.len()));
        for row in both.chunks_exact(6 * m) {
            gp.extend_from_slice(&row[..3 * m]);
            gd.extend_from_slice(&row[3 * m..]);
        }
        let shape = p.shape().clone();
        Ok((
            Some(Tensor::from_vec(gp, shape.clone(), p.device())?),
            Some(Tensor::from_vec(gd, shape, p.device())?),
        ))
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

impl VnResBlock {
    /// Fused ops (the default) or the tensor ops for its activations.
    pub fn set_fused(&mut self, fused: bool) {
        self.act_0.set_fused(fused);
        self.act_1.set_fused(fused);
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

/// The first VN layer and the mean over each point's neighbours, fused:
/// `mean_over_neighbours(VnLinearLeakyRelu(edges), k)` without the per-edge tensors (each
/// `(b, c_out, 3, n * k)`: 31 MB per op at 4 clouds of 256 points, and the layer made a dozen of
/// them forward and back). A candle custom op over (edges, feature weights, direction
/// weights), its backward recomputing each edge's features. Deterministic: the weight
/// gradients are summed over fixed chunks of points in a fixed order.
struct EdgeLayerMean {
    k: usize,
    slope: f32,
}

/// The edge features of one (cloud, edge) as 3 input channels x 3 coordinates.
#[inline(always)]
fn edge_at(edges: &[f32], m: usize, edge: usize) -> [[f32; 3]; 3] {
    std::array::from_fn(|ch| std::array::from_fn(|x| edges[(ch * 3 + x) * m + edge]))
}

/// `p = W_f e` and `d = W_d e` of channel `c`.
#[inline(always)]
fn edge_pd(wf: &[f32], wd: &[f32], c: usize, e: &[[f32; 3]; 3]) -> ([f32; 3], [f32; 3]) {
    let p = std::array::from_fn(|x| wf[3 * c] * e[0][x] + wf[3 * c + 1] * e[1][x] + wf[3 * c + 2] * e[2][x]);
    let d = std::array::from_fn(|x| wd[3 * c] * e[0][x] + wd[3 * c + 1] * e[1][x] + wd[3 * c + 2] * e[2][x]);
    (p, d)
}

#[inline(always)]
fn dot3(a: &[f32; 3], b: &[f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The VN leaky ReLU of one feature vector `p` against its direction `d`: `p` loses `keep`
/// (`1 - slope`) times its component along `d` where the two point apart. The same numbers as
/// [`VnLeakyRelu::apply`]'s tensor ops: `t = a / (|d|^2 + 1e-6)` for `a = p . d < 0`.
#[inline(always)]
fn vn_clip(p: [f32; 3], d: [f32; 3], keep: f32) -> [f32; 3] {
    let a = dot3(&p, &d);
    if a < 0.0 {
        let t = keep * (a / (dot3(&d, &d) + 1e-6));
        [p[0] - t * d[0], p[1] - t * d[1], p[2] - t * d[2]]
    } else {
        p
    }
}

/// The gradients of [`vn_clip`] with respect to `p` and `d` for an upstream gradient `g`
/// (the mask `a < 0` carries none, as in the tensor ops).
#[inline(always)]
fn vn_clip_grad(p: [f32; 3], d: [f32; 3], g: [f32; 3], keep: f32) -> ([f32; 3], [f32; 3]) {
    let a = dot3(&p, &d);
    if a >= 0.0 {
        return (g, [0.0; 3]);
    }
    let s = dot3(&d, &d) + 1e-6;
    let dg = dot3(&d, &g);
    let dp = std::array::from_fn(|x| g[x] - keep * dg / s * d[x]);
    let dd = std::array::from_fn(|x| -keep * (a / s * g[x] + dg * (p[x] / s - 2.0 * a * d[x] / (s * s))));
    (dp, dd)
}

/// Contiguous f32 values of a tensor on the CPU.
fn cpu_values(t: &Tensor) -> candle_core::Result<Vec<f32>> {
    t.flatten_all()?.to_vec1::<f32>()
}

impl candle_core::CustomOp3 for EdgeLayerMean {
    fn name(&self) -> &'static str {
        "vn-edge-layer-mean"
    }

    fn cpu_fwd(
        &self,
        s1: &candle_core::CpuStorage,
        l1: &candle_core::Layout,
        s2: &candle_core::CpuStorage,
        l2: &candle_core::Layout,
        s3: &candle_core::CpuStorage,
        l3: &candle_core::Layout,
    ) -> candle_core::Result<(candle_core::CpuStorage, candle_core::Shape)> {
        use candle_core::CpuStorage::F32;
        let (F32(edges), F32(wf), F32(wd)) = (s1, s2, s3) else {
            candle_core::bail!("{}: f32 only", self.name())
        };
        let (Some((e0, e1)), Some((f0, f1)), Some((d0, d1))) =
            (l1.contiguous_offsets(), l2.contiguous_offsets(), l3.contiguous_offsets())
        else {
            candle_core::bail!("{}: contiguous operands only", self.name())
        };
        let (edges, wf, wd) = (&edges[e0..e1], &wf[f0..f1], &wd[d0..d1]);
        let (b, ch, three, m) = l1.shape().dims4()?;
        let (c_out, c_in) = l2.shape().dims2()?;
        if ch != 3 || three != 3 || c_in != 3 || l3.shape().dims2()? != (c_out, 3) || m % self.k != 0 {
            candle_core::bail!(
                "{}: edges {:?}, weights {:?} and {:?}",
                self.name(),
                l1.shape(),
                l2.shape(),
                l3.shape()
            );
        }
        let (n, k) = (m / self.k, self.k);
        let keep = 1.0 - self.slope;
        let mut out = vec![0f32; b * c_out * 3 * n];
        use rayon::prelude::*;
        // One task per cloud and point: out[(cloud, c, x, point)].
        let cols: Vec<(usize, Vec<f32>)> = (0..b * n)
            .into_par_iter()
            .map(|bi| {
                let (cloud, i) = (bi / n, bi % n);
                let edges = &edges[cloud * 9 * m..(cloud + 1) * 9 * m];
                let mut acc = vec![0f32; 3 * c_out];
                for e in 0..k {
                    let ev = edge_at(edges, m, i * k + e);
                    for c in 0..c_out {
                        let (p, d) = edge_pd(wf, wd, c, &ev);
                        let p = vn_clip(p, d, keep);
                        for x in 0..3 {
                            acc[3 * c + x] += p[x];
                        }
                    }
                }
                (bi, acc)
            })
            .collect();
        for (bi, acc) in cols {
            let (cloud, i) = (bi / n, bi % n);
            for c in 0..c_out {
                for x in 0..3 {
                    out[((cloud * c_out + c) * 3 + x) * n + i] = acc[3 * c + x] / k as f32;
                }
            }
        }
        Ok((candle_core::CpuStorage::F32(out), candle_core::Shape::from((b, c_out, 3, n))))
    }

    fn bwd(
        &self,
        edges: &Tensor,
        wf: &Tensor,
        wd: &Tensor,
        _res: &Tensor,
        grad: &Tensor,
    ) -> candle_core::Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        let (b, _, _, m) = edges.dims4()?;
        let (c_out, _) = wf.dims2()?;
        let (n, k) = (m / self.k, self.k);
        let keep = 1.0 - self.slope;
        let (ev, wfv, wdv, g) = (cpu_values(edges)?, cpu_values(wf)?, cpu_values(wd)?, cpu_values(grad)?);
        use rayon::prelude::*;
        // d loss / d W_f and W_d (each c_out x 3) per fixed chunk of (cloud, point)s.
        const CHUNK: usize = 32;
        let parts: Vec<(Vec<f32>, Vec<f32>)> = (0..(b * n).div_ceil(CHUNK))
            .into_par_iter()
            .map(|chunk| {
                let (mut gf, mut gd) = (vec![0f32; 3 * c_out], vec![0f32; 3 * c_out]);
                for bi in chunk * CHUNK..((chunk + 1) * CHUNK).min(b * n) {
                    let (cloud, i) = (bi / n, bi % n);
                    let edges = &ev[cloud * 9 * m..(cloud + 1) * 9 * m];
                    for e in 0..k {
                        let x_e = edge_at(edges, m, i * k + e);
                        for c in 0..c_out {
                            let go: [f32; 3] =
                                std::array::from_fn(|x| g[((cloud * c_out + c) * 3 + x) * n + i] / k as f32);
                            let (p, d) = edge_pd(&wfv, &wdv, c, &x_e);
                            let (dp, dd) = vn_clip_grad(p, d, go, keep);
                            for j in 0..3 {
                                gf[3 * c + j] += dot3(&dp, &x_e[j]);
                                gd[3 * c + j] += dot3(&dd, &x_e[j]);
                            }
                        }
                    }
                }
                (gf, gd)
            })
            .collect();
        let (mut gf, mut gd) = (vec![0f32; 3 * c_out], vec![0f32; 3 * c_out]);
        for (a, b2) in parts {
            for i in 0..3 * c_out {
                gf[i] += a[i];
                gd[i] += b2[i];
            }
        }
        let dev = wf.device();
        Ok((None, Some(Tensor::from_vec(gf, (c_out, 3), dev)?), Some(Tensor::from_vec(gd, (c_out, 3), dev)?)))
    }
}

impl VnLinearLeakyRelu {
    /// Fused ops (the default) or the tensor ops, for its activation and
    /// [`VnLinearLeakyRelu::forward_edges_mean`].
    pub fn set_fused(&mut self, fused: bool) {
        self.act.set_fused(fused);
    }

    /// `mean_over_neighbours(self.forward(edges), k)` for edge features `(b, 3, 3, n * k)` (a
    /// layer with 3 input channels), by one fused op on the CPU; elsewhere by the layers.
    pub fn forward_edges_mean(&self, edges: &Tensor, k: usize) -> candle_core::Result<Tensor> {
        if !self.act.fused || !edges.device().is_cpu() || self.feat.weight.dim(1)? != 3 {
            return mean_over_neighbours(&self.forward(edges)?, k);
        }
        let op = EdgeLayerMean { k, slope: self.act.slope as f32 };
        edges.contiguous()?.apply_op3(
            &self.feat.weight.contiguous()?,
            &self.act.map_to_dir.weight.contiguous()?,
            op,
        )
    }
}

#[cfg(test)]
mod tests {
    use candle_core::{Device, Var};
    use candle_nn::VarMap;

    use super::*;

    #[test]
    fn the_fused_edge_layer_equals_the_layers_and_their_gradients() {
        let varmap = VarMap::new();
        let vb = VarBuilder::from_varmap(&varmap, DType::F32, &Device::Cpu);
        let layer = VnLinearLeakyRelu::new(3, 16, 0.0, vb.pp("l")).unwrap();
        crate::model::net::init::seeded_init_kaiming(&varmap, "", 4).unwrap();
        let points: Vec<[f32; 3]> = (0..40)
            .map(|i| {
                [
                    ((i * 37 % 17) as f32 - 8.0) * 0.1,
                    ((i * 11 % 7) as f32 - 3.0) * 0.2,
                    (i as f32 * 0.05).sin(),
                ]
            })
            .collect();
        let k = 6;
        let mut data = edge_features(&points, k);
        data.extend(edge_features(&points.iter().rev().map(|p| [p[1], p[2], -p[0]]).collect::<Vec<_>>(), k));
        let edges = Tensor::from_vec(data, (2, 3, 3, 40 * k), &Device::Cpu).unwrap();
        let target = Tensor::randn(0f32, 1.0, (2, 16, 3, 40), &Device::Cpu).unwrap();
        let vars: Vec<(String, Var)> = crate::model::named_vars(&varmap);
        let loss = |out: &Tensor| (out * &target).unwrap().sum_all().unwrap();
        let mut reference = layer.clone();
        reference.set_fused(false);
        let want = mean_over_neighbours(&reference.forward(&edges).unwrap(), k).unwrap();
        let got = layer.forward_edges_mean(&edges, k).unwrap();
        let (gw, gg) = (loss(&want).backward().unwrap(), loss(&got).backward().unwrap());
        let close = |what: &str, a: &Tensor, b: &Tensor| {
            let d = (a - b).unwrap().abs().unwrap().max_all().unwrap().to_scalar::<f32>().unwrap();
            let m = b.abs().unwrap().max_all().unwrap().to_scalar::<f32>().unwrap();
            assert!(d <= 1e-5 * m, "{what}: differs by {d} (scale {m})");
        };
        close("output", &got, &want);
        for (name, var) in &vars {
            close(name, gg.get(var).unwrap(), gw.get(var).unwrap());
        }
    }

    #[test]
    fn the_fused_vn_relu_equals_the_tensor_ops_and_their_gradients() {
        let varmap = VarMap::new();
        let vb = VarBuilder::from_varmap(&varmap, DType::F32, &Device::Cpu);
        for slope in [0.0, 0.2] {
            let act = VnLeakyRelu::new(8, 8, slope, vb.pp(format!("a{slope}"))).unwrap();
            crate::model::net::init::seeded_init_kaiming(&varmap, "", 5).unwrap();
            let x =
                Var::from_tensor(&Tensor::randn(0f32, 1.0, (2, 8, 3, 37), &Device::Cpu).unwrap()).unwrap();
            let target = Tensor::randn(0f32, 1.0, (2, 8, 3, 37), &Device::Cpu).unwrap();
            let mut reference = act.clone();
            reference.set_fused(false);
            let (got, want) =
                (act.forward(x.as_tensor()).unwrap(), reference.forward(x.as_tensor()).unwrap());
            let loss = |out: &Tensor| (out * &target).unwrap().sum_all().unwrap();
            let (gg, gw) = (loss(&got).backward().unwrap(), loss(&want).backward().unwrap());
            let close = |what: &str, a: &Tensor, b: &Tensor| {
                let d = (a - b).unwrap().abs().unwrap().max_all().unwrap().to_scalar::<f32>().unwrap();
                let m = b.abs().unwrap().max_all().unwrap().to_scalar::<f32>().unwrap();
                assert!(d <= 1e-5 * m, "slope {slope}, {what}: differs by {d} (scale {m})");
            };
            close("output", &got, &want);
            close("input gradient", gg.get(&x).unwrap(), gw.get(&x).unwrap());
            let w = varmap.data().lock().unwrap()[&format!("a{slope}.map_to_dir.weight")].clone();
            close("direction weights' gradient", gg.get(&w).unwrap(), gw.get(&w).unwrap());
        }
    }
}
