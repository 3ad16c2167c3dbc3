//! The NGDF network: (query pose in the cloud's mean frame, shape latent) -> one distance per
//! control point. 8 hidden layers of 512 with ReLU, weight normalisation on all but the first,
//! softplus on the output (docs/protocol.md). The pose reaches the network as its 7 numbers
//! (position, quaternion: the original's) or as its five control points ([`PoseInput`]).

use candle_core::{Module, Tensor};
use candle_nn::VarBuilder;
use serde::{Deserialize, Serialize};

use crate::geometry::grasp::{CONTROL_POINTS_M, N_CONTROL_POINTS};
use crate::model::candle_err;
use crate::{Error, Result};

/// Numbers of a raw pose: position (m) and a unit quaternion (w, x, y, z).
pub const POSE_DIM: usize = 7;

/// How the network sees a pose (in the cloud's mean frame).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PoseInput {
    /// Position and unit quaternion, 7 numbers (docs/protocol.md: the original's input). `q` and
    /// `-q` are one rotation but two inputs: training shows the network both.
    #[default]
    Quaternion,
    /// The five control points `T p_k` ([`crate::geometry::grasp::CONTROL_POINTS_M`]), 15
    /// numbers. The label is an L1 distance between these same coordinates and the nearest
    /// grasp's, so over the input it is piecewise linear, the family of functions a ReLU network
    /// represents; and one rotation is one input. A departure from the original: on the demo's
    /// mug at the same budget it ends the level set nearer the training grasps
    /// (experiments/results/pose_input.md).
    ControlPoints,
    /// The control points seen from the shape latent: `<z_c, T p_k>` for every latent channel
    /// `z_c` (a 3-vector of the equivariant encoder) and control point, 5 C numbers, and no other
    /// input (the latent enters only through them). Turning the object and the hand together
    /// turns every `z_c` and every point alike, so the field is invariant by construction and
    /// need not learn each orientation from the latent; with at least three of the points not
    /// coplanar with the cloud's mean the numbers determine the latent in the hand's frame. For
    /// shape-conditioned fields (a departure from the original, whose field takes the pose and
    /// the latent side by side); a constant latent carries nothing here.
    LatentFrame,
}

impl PoseInput {
    /// Whether this is the original's input (skipped when configs are written, so a config or
    /// cache key that predates the choice is unchanged).
    pub fn is_quaternion(&self) -> bool {
        *self == PoseInput::Quaternion
    }

    /// What the network is given, in words (for tables and logs).
    pub fn describe(self) -> &'static str {
        match self {
            PoseInput::Quaternion => "position and quaternion (7 numbers)",
            PoseInput::ControlPoints => "its five control points (15 numbers)",
            PoseInput::LatentFrame => {
                "its five control points' products with each latent channel (5 C numbers)"
            }
        }
    }

    /// Numbers the network takes for a pose, with a latent of `latent_dim` numbers (3 C).
    pub fn dim(self, latent_dim: usize) -> usize {
        match self {
            PoseInput::Quaternion => POSE_DIM,
            PoseInput::ControlPoints => 3 * N_CONTROL_POINTS,
            PoseInput::LatentFrame => N_CONTROL_POINTS * (latent_dim / 3),
        }
    }

    /// Whether the latent is also an input of its own (after the pose's numbers).
    pub fn takes_latent(self) -> bool {
        self != PoseInput::LatentFrame
    }

    /// Appends the network inputs of a raw pose (position in the network's frame, quaternion
    /// w x y z) with the shape latent (3 C numbers, channel by channel; read only by
    /// [`PoseInput::LatentFrame`]). Control points take the rotation of the normalised quaternion.
    pub fn extend(self, raw: &[f64; POSE_DIM], latent: &[f32], out: &mut Vec<f32>) {
        match self {
            PoseInput::Quaternion => out.extend(raw.iter().map(|v| *v as f32)),
            PoseInput::ControlPoints => {
                out.extend(control_points_of(raw).iter().flatten().map(|v| *v as f32))
            }
            PoseInput::LatentFrame => {
                let points = control_points_of(raw);
                for z in latent.chunks_exact(3) {
                    for p in &points {
                        out.push((z[0] as f64 * p[0] + z[1] as f64 * p[1] + z[2] as f64 * p[2]) as f32);
                    }
                }
            }
        }
    }

    /// The gradient with respect to the raw pose's 7 numbers of a function whose gradient
    /// with respect to this pose's network inputs is `g` (`dim()` numbers): `J^T g`, `J` the
    /// inputs' Jacobian at `raw` (the latent held fixed). For [`PoseInput::Quaternion`], `g`
    /// itself; for the others, through the control points and the normalisation (so the
    /// quaternion's part is tangent to the unit sphere).
    pub fn pull_back(self, raw: &[f64; POSE_DIM], latent: &[f32], g: &[f32]) -> [f64; POSE_DIM] {
        match self {
            PoseInput::Quaternion => std::array::from_fn(|k| g[k] as f64),
            PoseInput::ControlPoints => control_points_pull_back(raw, &std::array::from_fn(|i| g[i] as f64)),
            PoseInput::LatentFrame => {
                // d/dp_k of sum_c g_ck <z_c, p_k> = sum_c g_ck z_c.
                let mut gp = [0.0; 3 * N_CONTROL_POINTS];
                for (z, gc) in latent.chunks_exact(3).zip(g.chunks_exact(N_CONTROL_POINTS)) {
                    for (k, gk) in gc.iter().enumerate() {
                        for a in 0..3 {
                            gp[3 * k + a] += *gk as f64 * z[a] as f64;
                        }
                    }
                }
                control_points_pull_back(raw, &gp)
            }
        }
    }
}

/// The control points of a raw pose (its quaternion normalised).
fn control_points_of(raw: &[f64; POSE_DIM]) -> [[f64; 3]; N_CONTROL_POINTS] {
    let r = rotation_of(&raw[3..].try_into().expect("4 numbers"));
    CONTROL_POINTS_M
        .map(|c| std::array::from_fn(|a| r[a][0] * c[0] + r[a][1] * c[1] + r[a][2] * c[2] + raw[a]))
}

/// `J^T g` for the control points' Jacobian `J` at `raw` and `g` by point and axis.
fn control_points_pull_back(raw: &[f64; POSE_DIM], g: &[f64; 3 * N_CONTROL_POINTS]) -> [f64; POSE_DIM] {
    let q: [f64; 4] = raw[3..].try_into().expect("4 numbers");
    let norm = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    let n = q.map(|v| v / norm);
    let dr = rotation_derivatives(&n);
    let mut out = [0.0; POSE_DIM];
    // d/dn_j of sum_k g_k . (R c_k + t).
    let mut dn = [0.0; 4];
    for (k, c) in CONTROL_POINTS_M.iter().enumerate() {
        for a in 0..3 {
            let gk = g[3 * k + a];
            out[a] += gk;
            for (j, d) in dr.iter().enumerate() {
                dn[j] += gk * (d[a][0] * c[0] + d[a][1] * c[1] + d[a][2] * c[2]);
            }
        }
    }
    // Through n = q / |q|: dq = (dn - n (n . dn)) / |q|.
    let dot: f64 = n.iter().zip(&dn).map(|(a, b)| a * b).sum();
    for j in 0..4 {
        out[3 + j] = (dn[j] - n[j] * dot) / norm;
    }
    out
}

/// The rotation matrix of the normalised quaternion (w, x, y, z).
fn rotation_of(q: &[f64; 4]) -> [[f64; 3]; 3] {
    let norm = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    let [w, x, y, z] = q.map(|v| v / norm);
    [
        [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
        [2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)],
        [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)],
    ]
}

/// The derivatives of [`rotation_of`]'s polynomial form with respect to w, x, y and z, at a unit
/// quaternion.
fn rotation_derivatives(n: &[f64; 4]) -> [[[f64; 3]; 3]; 4] {
    let [w, x, y, z] = *n;
    let m = |r: [[f64; 3]; 3]| r.map(|row| row.map(|v| 2.0 * v));
    [
        m([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]]),
        m([[0.0, y, z], [y, -2.0 * x, -w], [z, w, -2.0 * x]]),
        m([[-2.0 * y, x, w], [x, 0.0, z], [-w, z, -2.0 * y]]),
        m([[-2.0 * z, -w, x], [w, -2.0 * z, y], [x, y, 0.0]]),
    ]
}

/// Architecture of an [`NgdfNet`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct NgdfConfig {
    /// Hidden layers.
    pub layers: usize,
    /// Width of each.
    pub hidden: usize,
    /// Latent inputs (3 x the encoder's latent channels).
    pub latent_dim: usize,
    /// How the pose is given (a checkpoint that predates the choice: the quaternion).
    #[serde(default, skip_serializing_if = "PoseInput::is_quaternion")]
    pub input: PoseInput,
}

impl Default for NgdfConfig {
    fn default() -> Self {
        NgdfConfig { layers: 8, hidden: 512, latent_dim: 3 * 256, input: PoseInput::Quaternion }
    }
}

impl NgdfConfig {
    /// Numbers of one input row: the pose's ([`NgdfConfig::pose_columns`]), then the latent's
    /// ([`NgdfConfig::latent_columns`]).
    pub fn input_dim(&self) -> usize {
        self.pose_columns() + self.latent_columns()
    }

    /// Numbers of a row that depend on the pose ([`PoseInput::dim`]).
    pub fn pose_columns(&self) -> usize {
        self.input.dim(self.latent_dim)
    }

    /// Numbers of a row that are the latent itself (none for [`PoseInput::LatentFrame`]).
    pub fn latent_columns(&self) -> usize {
        if self.input.takes_latent() { self.latent_dim } else { 0 }
    }

    /// Weights of the network (f32 each).
    pub fn parameters(&self) -> f64 {
        let (h, l) = (self.hidden as f64, self.layers as f64);
        self.input_dim() as f64 * h
            + (l - 1.0).max(0.0) * (h * h + 2.0 * h)
            + h * (N_CONTROL_POINTS as f64 + 2.0)
    }

    /// An error for a zero size, or a network whose weights, gradients and two Adam moments
    /// would not fit in memory (with the estimate).
    pub fn check(&self) -> Result<()> {
        if self.input == PoseInput::LatentFrame
            && (self.latent_dim == 0 || !self.latent_dim.is_multiple_of(3))
        {
            return Err(Error::invalid(
                "NGDF config",
                format!(
                    "the latent frame input needs a latent of 3-vectors; latent_dim is {}",
                    self.latent_dim
                ),
            ));
        }
        if self.layers == 0 || self.hidden == 0 {
            return Err(Error::invalid(
                "NGDF config",
                format!(
                    "{} layers of {} units: a network needs at least one layer of one unit",
                    self.layers, self.hidden
                ),
            ));
        }
        Error::count_within(
            "NGDF layers",
            self.layers as u64,
            (1, 64),
            "the paper's field has 8, the toolkit's 4",
        )?;
        Error::count_within(
            "NGDF hidden units",
            self.hidden as u64,
            (1, 16_384),
            "the paper's field has 512",
        )?;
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
    pub(crate) fn effective_t(&self) -> candle_core::Result<(Tensor, Tensor)> {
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

/// The NGDF network.
#[derive(Debug, Clone)]
pub struct NgdfNet {
    pub(crate) config: NgdfConfig,
    pub(crate) first: candle_nn::Linear,
    pub(crate) hidden: Vec<WeightNormLinear>,
    pub(crate) out: WeightNormLinear,
}

impl NgdfNet {
    /// Builds the layers from `vb` (`l0`, `l1`..`l{layers-1}`, `out`).
    pub fn new(config: NgdfConfig, vb: VarBuilder) -> Result<Self> {
        config.check()?;
        let d_in = config.input_dim();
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
    /// `(batch, input_dim)` -> `(batch, 5)` distances (m), non-negative.
    fn forward(&self, x: &Tensor) -> candle_core::Result<Tensor> {
        let mut h = self.first.forward(x)?.relu()?;
        for layer in &self.hidden {
            h = layer.forward(&h)?.relu()?;
        }
        softplus(&self.out.forward(&h)?)
    }
}

#[cfg(test)]
mod tests {
    use candle_core::{DType, Device, Var};
    use candle_nn::VarMap;

    use super::*;

    #[test]
    fn the_frozen_network_and_its_gradient_equal_the_network_and_autograd() {
        for input in [PoseInput::Quaternion, PoseInput::ControlPoints, PoseInput::LatentFrame] {
            let config = NgdfConfig { layers: 3, hidden: 16, latent_dim: 6, input };
            let varmap = VarMap::new();
            let net =
                NgdfNet::new(config, VarBuilder::from_varmap(&varmap, DType::F32, &Device::Cpu)).unwrap();
            crate::model::net::init::seeded_init(&varmap, "", 3).unwrap();
            let latent = [0.3f32, -0.2, 0.5, 0.1, -0.4, 0.25];
            let (p, l) = (config.pose_columns(), config.latent_columns());
            let poses: Vec<f32> = (0..4 * p).map(|i| ((i * 37 % 11) as f32 - 5.0) * 0.05).collect();
            let mut rows = Vec::new();
            for x in poses.chunks(p) {
                rows.extend_from_slice(x);
                rows.extend_from_slice(&latent[..l]);
            }
            let full = Var::from_tensor(&Tensor::from_vec(rows, (4, p + l), &Device::Cpu).unwrap()).unwrap();
            let want = net.forward(full.as_tensor()).unwrap();
            let grads = want.mean(1).unwrap().sum_all().unwrap().backward().unwrap();
            let want_grad = grads.get(&full).unwrap().narrow(1, 0, p).unwrap();

            let frozen = crate::model::infer::frozen::FrozenNgdf::new(&net, &latent).unwrap();
            let x = Tensor::from_vec(poses, (4, p), &Device::Cpu).unwrap();
            let (out, grad) = frozen.forward_with_grad(&x).unwrap();
            let close = |a: &Tensor, b: &Tensor| {
                let d = (a - b).unwrap().abs().unwrap().max_all().unwrap().to_scalar::<f32>().unwrap();
                let m = b.abs().unwrap().max_all().unwrap().to_scalar::<f32>().unwrap();
                assert!(d <= 1e-5 * m.max(1.0), "{input:?}: differ by {d} (scale {m})");
            };
            close(&out, &want);
            close(&frozen.forward(&x).unwrap(), &want);
            close(&grad, &want_grad);
            assert!(
                crate::model::infer::frozen::FrozenNgdf::new(&net, &latent[..5])
                    .unwrap_err()
                    .to_string()
                    .contains("latent")
            );
        }
    }

    #[test]
    fn control_point_inputs_are_the_control_points_and_their_pull_back_is_the_chain_rule() {
        use crate::geometry::grasp::control_points;
        use crate::geometry::pose;
        let raw = [0.1, -0.2, 0.3, 0.8, -0.3, 0.4, 0.2];
        let unit = pose::to_raw(&pose::from_raw(&raw).unwrap());
        let mut x = Vec::new();
        PoseInput::ControlPoints.extend(&raw, &[], &mut x);
        let want = control_points(&pose::from_raw(&raw).unwrap());
        for (k, p) in want.iter().enumerate() {
            for a in 0..3 {
                assert!(
                    (x[3 * k + a] as f64 - p[a]).abs() < 1e-6,
                    "point {k} axis {a}: {} vs {}",
                    x[3 * k + a],
                    p[a]
                );
            }
        }
        // q and -q: one rotation, one input; the unnormalised quaternion the same as its unit.
        let mut neg = raw;
        for v in &mut neg[3..] {
            *v = -*v;
        }
        let (mut xn, mut xu) = (Vec::new(), Vec::new());
        PoseInput::ControlPoints.extend(&neg, &[], &mut xn);
        PoseInput::ControlPoints.extend(&unit, &[], &mut xu);
        for ((a, b), c) in x.iter().zip(&xn).zip(&xu) {
            assert!((a - b).abs() < 1e-6 && (a - c).abs() < 1e-6);
        }
        // J^T g against central differences of g . inputs(raw).
        let g: Vec<f32> = (0..15).map(|i| ((i * 7 % 5) as f32 - 2.0) * 0.3).collect();
        let f = |r: &[f64; 7]| {
            let points = control_points(&pose::from_raw(r).unwrap());
            (0..15).map(|i| points[i / 3][i % 3] * g[i] as f64).sum::<f64>()
        };
        let got = PoseInput::ControlPoints.pull_back(&raw, &[], &g);
        assert_is_the_gradient_of(&got, &raw, f);
        assert_eq!(PoseInput::Quaternion.pull_back(&raw, &[], &g[..7]), std::array::from_fn(|k| g[k] as f64));
    }

    /// `got` against central differences of `f` at `raw`, number by number.
    fn assert_is_the_gradient_of(got: &[f64; 7], raw: &[f64; 7], f: impl Fn(&[f64; 7]) -> f64) {
        for k in 0..7 {
            let h = 1e-5;
            let (mut up, mut down) = (*raw, *raw);
            up[k] += h;
            down[k] -= h;
            let fd = (f(&up) - f(&down)) / (2.0 * h);
            assert!((got[k] - fd).abs() < 1e-6 * (1.0 + fd.abs()), "number {k}: {} vs {fd}", got[k]);
        }
    }

    /// A rotation's matrix applied to each 3-vector of a latent.
    fn turn_latent(m: &nalgebra::Matrix3<f64>, latent: &[f32]) -> Vec<f32> {
        latent
            .chunks_exact(3)
            .flat_map(|z| {
                let t = m * nalgebra::Vector3::new(z[0] as f64, z[1] as f64, z[2] as f64);
                [t.x as f32, t.y as f32, t.z as f32]
            })
            .collect()
    }

    #[test]
    fn latent_frame_inputs_are_invariant_when_object_and_hand_turn_together_and_pull_back_by_the_chain_rule()
    {
        use crate::geometry::grasp::control_points;
        use crate::geometry::pose;
        let raw = [0.1, -0.2, 0.3, 0.8, -0.3, 0.4, 0.2];
        let latent = [0.3f32, -0.2, 0.5, 0.1, -0.4, 0.25, -0.6, 0.05, 0.2];
        let input = PoseInput::LatentFrame;
        assert_eq!(input.dim(latent.len()), 15);
        let mut x = Vec::new();
        input.extend(&raw, &latent, &mut x);
        let points = control_points(&pose::from_raw(&raw).unwrap());
        for c in 0..3 {
            for (k, p) in points.iter().enumerate() {
                let want: f64 = (0..3).map(|a| latent[3 * c + a] as f64 * p[a]).sum();
                assert!((x[5 * c + k] as f64 - want).abs() < 1e-6, "channel {c} point {k}");
            }
        }
        // Turned together about the cloud's mean (the frame's origin): the same inputs.
        let turn = nalgebra::UnitQuaternion::from_scaled_axis(nalgebra::Vector3::new(0.7, -1.9, 0.4));
        let turned = pose::to_raw(
            &(nalgebra::Isometry3::from_parts(nalgebra::Translation3::identity(), turn)
                * pose::from_raw(&raw).unwrap()),
        );
        let mut xt = Vec::new();
        input.extend(&turned, &turn_latent(turn.to_rotation_matrix().matrix(), &latent), &mut xt);
        for (a, b) in x.iter().zip(&xt) {
            assert!((a - b).abs() < 1e-5, "{a} vs {b}");
        }
        // The pose alone turned: other inputs (the field sees the hand move relative to the shape).
        let mut xp = Vec::new();
        input.extend(&turned, &latent, &mut xp);
        assert!(x.iter().zip(&xp).any(|(a, b)| (a - b).abs() > 1e-2));
        // J^T g against central differences of g . inputs(raw), the latent fixed.
        let g: Vec<f32> = (0..15).map(|i| ((i * 7 % 5) as f32 - 2.0) * 0.3).collect();
        let f = |r: &[f64; 7]| {
            let points = control_points(&pose::from_raw(r).unwrap());
            let mut s = 0.0;
            for c in 0..3 {
                for (k, p) in points.iter().enumerate() {
                    s += g[5 * c + k] as f64 * (0..3).map(|a| latent[3 * c + a] as f64 * p[a]).sum::<f64>();
                }
            }
            s
        };
        let got = input.pull_back(&raw, &latent, &g);
        assert_is_the_gradient_of(&got, &raw, f);
        // A latent that is not 3-vectors is refused by the config.
        let bad = NgdfConfig { layers: 2, hidden: 8, latent_dim: 4, input };
        assert!(bad.check().unwrap_err().to_string().contains("latent frame"));
    }
}
