//! Pretraining the shape encoder on occupancy: from a partial cloud of an object, predict
//! whether points of space are inside it. The procedural families' analytic signed distances
//! make the labels exact. The decoder sees only rotation-invariant features of the latent and
//! the point (the point's dot products with every latent vector, each latent vector's dot
//! product with a learned mix of them, the point's squared norm), as the vector-neuron
//! occupancy network does, so the predicted occupancy turns with the cloud.
//!
//! The recipe is ENCODER.md's (section 6), whose reasons are kept at each step: clouds as the
//! rig sees them (each camera's view and the four fused, all farthest-point sampled to the same
//! count, the count every later use encodes), queries that carry signal (a third uniform in the
//! padded box, two thirds near the surface at two noise levels), the originals' zeroed residual
//! branches, a warm-up, a cosine decay and gradient clipping; the IoU as the literature measures
//! it (box-uniform points, p > 0.5 and p > 0.2) per family, for single views and fused views,
//! next to the entropy of the base rate (what a shape-blind decoder reaches). A run writes its
//! state at every evaluation and a killed one resumes where that left it.

use std::path::Path;

use candle_core::{Device, Module, Tensor};
use candle_nn::{VarBuilder, VarMap};
use nalgebra::{Point3, Translation3, Vector3};
use rand::Rng;
use rand_distr::{Distribution, Normal};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::adam::{Adam, AdamParams};
use super::checkpoint::{LrSchedule, load_tensors, save_tensors};
use super::encoder::{POINT_SCALE, VnEncoder};
use super::init::{seeded_init, seeded_init_kaiming};
use super::named_vars;
pub use super::pretrained::{IouRow, LossRow, PretrainConfig, PretrainReport, PretrainedEncoder};
use super::vn::{DTYPE, VnLinear, edge_features};
use crate::geometry::Pose;
use crate::geometry::grid::Lattice;
use crate::geometry::random::{Stream, stream_rng, uniform_rotation};
use crate::model::candle_err;
use crate::objects::mesh::SurfaceSampler;
use crate::objects::{Family, ShapeParams, TriMesh, make_mesh};
use crate::perception::camera::{back_project, default_rig, fuse, render_rig};
use crate::perception::farthest_point_sample;
use crate::{Error, Result};

/// The occupancy decoder (NDF's `DecoderInner`, narrower): the invariant features, a linear
/// layer, residual blocks of two linear layers (ReLU before each; the second starts at zero, so
/// a block starts as its shortcut), a leaky ReLU (0.2) and a linear layer to one logit.
#[derive(Debug, Clone)]
pub struct OccupancyDecoder {
    z_in: VnLinear,
    fc_in: candle_nn::Linear,
    blocks: Vec<[candle_nn::Linear; 2]>,
    fc_out: candle_nn::Linear,
    /// The second head, regressing the clamped signed distance (ENCODER.md, section 6), when the
    /// decoder has one.
    fc_sdf: Option<candle_nn::Linear>,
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

/// The signed distance the decoder's second head regresses is clamped to +-this (m) and
/// divided by it, so its targets lie in [-1, 1] (ENCODER.md: 10 mm).
pub const SDF_CLAMP_M: f64 = 0.01;

/// Mean absolute difference of two tensors of one shape.
fn l1(a: &Tensor, b: &Tensor) -> candle_core::Result<Tensor> {
    (a - b)?.abs()?.mean_all()
}

/// Mean binary cross-entropy of logits against 0/1 targets, stable for large |logits|.
pub fn bce_with_logits(logits: &Tensor, target: &Tensor) -> candle_core::Result<Tensor> {
    // max(x, 0) - x y + ln(1 + e^-|x|)
    let loss = ((logits.relu()? - (logits * target)?)? + (logits.abs()?.neg()?.exp()? + 1.0)?.log()?)?;
    loss.mean_all()
}

/// The entropy (nats) of a coin with heads probability `p`: the BCE of always answering `p`.
pub fn base_rate_entropy(p: f64) -> f64 {
    if p <= 0.0 || p >= 1.0 { 0.0 } else { -(p * p.ln() + (1.0 - p) * (1.0 - p).ln()) }
}

/// One cloud of a shape with its occupancy queries, both in the cloud's mean frame.
#[derive(Debug, Clone)]
struct OccCloud {
    /// Index of the family in [`FAMILIES`].
    family: usize,
    /// The four views fused (else one camera's).
    fused: bool,
    /// Edge features `(3, 3, points * k)` of the cloud scaled by [`POINT_SCALE`].
    edges: Vec<f32>,
    /// Query points (m).
    points: Vec<[f32; 3]>,
    /// 1 inside, 0 outside.
    inside: Vec<f32>,
    /// The signed distance of each query clamped to +-[`SDF_CLAMP_M`] over it (inside negative).
    sdf: Vec<f32>,
}

/// The families, in the order of [`OccCloud::family`].
const FAMILIES: [Family; 3] = [Family::Bottle, Family::Bowl, Family::Mug];

/// Which queries a shape's clouds carry.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Queries {
    /// Training: a third uniform in the padded box, a third within N(0, 3 mm) of the surface,
    /// a third within N(0, 12 mm).
    Training,
    /// Evaluation: all uniform in the padded box.
    BoxUniform,
}

/// The box padding of the queries: 15 % of each side.
const BOX_PADDING: f64 = 0.15;

/// Depth noise of the pretraining views (m), as the training sets' views have.
const DEPTH_NOISE_M: f64 = 0.001;

/// A shape seen as pretraining sees it: the object's pose (object frame to world, its centroid
/// at the rig's centre) and the clouds of that orientation (world frame, farthest-point sampled):
/// each rig camera's in turn, then the four fused.
#[derive(Debug, Clone, PartialEq)]
pub struct RigViews {
    /// The object's pose.
    pub object_pose: Pose,
    /// `(fused, cloud)`: the four single views (cameras 0-3), then their fusion.
    pub clouds: Vec<(bool, Vec<Point3<f64>>)>,
}

/// `groups` orientations of `mesh` (each uniform on SO(3), drawn from `seed`), each seen by the
/// four cameras of the default rig with 1 mm depth noise, every cloud farthest-point sampled
/// (from a random start) to `points`: the clouds encoder pretraining learns from, and those a
/// reconstruction shows. An error naming the shape when a view has fewer than `points` points.
pub fn rig_views(
    mesh: &TriMesh,
    points: usize,
    seed: u64,
    groups: usize,
    what: &str,
) -> Result<Vec<RigViews>> {
    let centroid = mesh.volume_centroid().ok_or_else(|| Error::invalid(what, "has no volume"))?;
    let parry = mesh.to_parry()?;
    let rig = default_rig(&Point3::origin())?;
    let mut rng = stream_rng(seed, Stream::Main);
    let mut seen = Vec::with_capacity(groups);
    for _ in 0..groups {
        let rot = uniform_rotation(&mut rng);
        let object_pose = Pose::from_parts(Translation3::from(-(rot * centroid.coords)), rot);
        let images = render_rig(&rig, &parry, &object_pose, 3.0, Some((DEPTH_NOISE_M, &mut rng)))?;
        let mut clouds: Vec<(bool, Vec<Point3<f64>>)> =
            rig.iter().zip(&images).map(|(c, im)| (false, back_project(c, im))).collect();
        clouds.push((true, fuse(&rig, &images)?));
        for (fused, cloud) in &mut clouds {
            if cloud.len() < points {
                return Err(Error::invalid(
                    what,
                    format!(
                        "a {} cloud has {} points, fewer than the {points} to sample",
                        if *fused { "fused" } else { "single-view" },
                        cloud.len(),
                    ),
                ));
            }
            let start = rng.random_range(0..cloud.len());
            *cloud = farthest_point_sample(cloud, points, start)?;
        }
        seen.push(RigViews { object_pose, clouds });
    }
    Ok(seen)
}

/// The clouds of one shape: per orientation (`groups` of them, [`rig_views`]), the four rig
/// cameras' views and their fusion, with `queries` occupancy queries of the orientation
/// (`kind`), labelled by the signed distance. The clouds are drawn before the queries, so both
/// kinds give the same clouds for a seed.
fn shape_clouds(
    params: &ShapeParams,
    config: &PretrainConfig,
    seed: u64,
    groups: usize,
    queries: usize,
    kind: Queries,
) -> Result<Vec<OccCloud>> {
    let family = FAMILIES.iter().position(|f| *f == params.family()).expect("a known family");
    let what = format!("pretraining shape {} (view seed {seed})", params.family());
    let mesh = make_mesh(params, config.cell_m)?;
    let sdf = params.sdf();
    let (lo, hi) = mesh.bounds()?;
    let pad = (hi - lo) * BOX_PADDING;
    let (lo, hi) = (lo - pad, hi + pad);
    // Every cloud first (a pose, its four images, their clouds), then every query.
    let seen = rig_views(&mesh, config.points, seed, groups, &what)?;
    let surface = SurfaceSampler::new(&mesh)?;
    let mut qrng = stream_rng(seed, Stream::OccupancyQueries);
    let near = [Normal::new(0.0, 0.003).expect("valid"), Normal::new(0.0, 0.012).expect("valid")];
    let mut out = Vec::new();
    for RigViews { object_pose: pose, clouds } in seen {
        let mut local = Vec::with_capacity(queries);
        for i in 0..queries {
            let p = match (kind, i % 3) {
                (Queries::Training, 1) | (Queries::Training, 2) => {
                    let n = &near[i % 3 - 1];
                    surface.sample(&mut qrng).0 + Vector3::from_fn(|_, _| n.sample(&mut qrng))
                }
                _ => Point3::from(Vector3::from_fn(|a, _| qrng.random_range(lo[a]..hi[a]))),
            };
            local.push(p);
        }
        let distance: Vec<f64> = local.iter().map(|p| sdf.distance([p.x, p.y, p.z])).collect();
        let inside: Vec<f32> = distance.iter().map(|&d| if d < 0.0 { 1.0 } else { 0.0 }).collect();
        let clamped: Vec<f32> =
            distance.iter().map(|&d| (d.clamp(-SDF_CLAMP_M, SDF_CLAMP_M) / SDF_CLAMP_M) as f32).collect();
        let world: Vec<Point3<f64>> = local.iter().map(|p| pose * p).collect();
        for (fused, cloud) in clouds {
            let mean = cloud.iter().map(|p| p.coords).sum::<Vector3<f64>>() / cloud.len() as f64;
            let scaled: Vec<[f32; 3]> = cloud
                .iter()
                .map(|p| ((p.coords - mean) * POINT_SCALE as f64).map(|x| x as f32).into())
                .collect();
            out.push(OccCloud {
                family,
                fused,
                edges: edge_features(&scaled, config.encoder.k),
                points: world.iter().map(|p| (p.coords - mean).map(|x| x as f32).into()).collect(),
                inside: inside.clone(),
                sdf: clamped.clone(),
            });
        }
    }
    Ok(out)
}

/// The training clouds and the clouds the IoU is measured on (held-out shapes, or in an
/// overfit run the training clouds themselves with box-uniform points).
fn pretraining_clouds(config: &PretrainConfig) -> Result<(Vec<OccCloud>, Vec<OccCloud>)> {
    // (family, shape seed, held out)
    let mut jobs: Vec<(Family, u64, bool)> = Vec::new();
    for family in FAMILIES {
        if config.overfit {
            jobs.push((family, 0, false));
            jobs.push((family, 0, true));
        } else {
            let total = config.train_shapes + config.test_shapes;
            jobs.extend((0..total as u64).map(|s| (family, s, s >= config.train_shapes as u64)));
        }
    }
    let clouds: Vec<Vec<OccCloud>> = jobs
        .par_iter()
        .map(|&(family, s, test)| {
            let seed = crate::geometry::random::pretrain_shape_seed(config.seed, s, family as u64);
            let params = family.sample(s);
            if config.overfit {
                // Shape 0's fused view of its first orientation, trained on and measured on.
                let (queries, kind) = if test {
                    (config.eval_points, Queries::BoxUniform)
                } else {
                    (config.queries, Queries::Training)
                };
                let all = shape_clouds(&params, config, seed, 1, queries, kind)?;
                Ok(all.into_iter().filter(|c| c.fused).collect())
            } else if test {
                shape_clouds(&params, config, seed, 1, config.eval_points, Queries::BoxUniform)
            } else {
                shape_clouds(&params, config, seed, config.view_groups, config.queries, Queries::Training)
            }
        })
        .collect::<Result<_>>()?;
    let (mut train, mut test) = (Vec::new(), Vec::new());
    for (&(_, _, held_out), c) in jobs.iter().zip(clouds) {
        if held_out { test.extend(c) } else { train.extend(c) }
    }
    Ok((train, test))
}

/// What the decoder answers for a batch of queries, beside what it should.
struct Decoded {
    logits: Tensor,
    labels: Tensor,
    /// The second head's predicted clamped signed distances and the true ones.
    sdf: Option<(Tensor, Tensor)>,
}

/// The training clouds of each family (index of [`FAMILIES`]): all of them, and by kind.
struct Pools<'a> {
    all: Vec<Vec<&'a OccCloud>>,
    fused: Vec<Vec<&'a OccCloud>>,
    single: Vec<Vec<&'a OccCloud>>,
}

impl<'a> Pools<'a> {
    fn new(train: &'a [OccCloud]) -> Self {
        let of = |keep: &dyn Fn(&OccCloud) -> bool| -> Vec<Vec<&'a OccCloud>> {
            (0..FAMILIES.len()).map(|f| train.iter().filter(|c| c.family == f && keep(c)).collect()).collect()
        };
        Pools { all: of(&|_| true), fused: of(&|c| c.fused), single: of(&|c| !c.fused) }
    }

    /// A step's `batch` clouds, from each family in turn: with `fused_share`, a fused cloud with
    /// that probability where the family has both kinds (each pool drawn uniformly); without,
    /// any of the family's clouds alike.
    fn draw(&self, batch: usize, fused_share: Option<f64>, rng: &mut impl Rng) -> Vec<&'a OccCloud> {
        (0..batch)
            .map(|i| {
                let f = i % self.all.len();
                let pool = match fused_share {
                    Some(share) if !self.fused[f].is_empty() && !self.single[f].is_empty() => {
                        if rng.random_bool(share) { &self.fused[f] } else { &self.single[f] }
                    }
                    _ => &self.all[f],
                };
                pool[rng.random_range(0..pool.len())]
            })
            .collect()
    }
}

/// An encoder and an occupancy decoder being fitted, and the device they live on.
struct Occupancy {
    varmap: VarMap,
    encoder: VnEncoder,
    decoder: OccupancyDecoder,
    device: Device,
    points: usize,
    k: usize,
}

/// Sets every variable whose name ends with `suffix` to zero.
fn zero_vars(varmap: &VarMap, suffix: &str) -> Result<()> {
    for (name, var) in named_vars(varmap).into_iter().filter(|(n, _)| n.ends_with(suffix)) {
        var.set(&var.zeros_like().map_err(candle_err(&name))?).map_err(candle_err(&name))?;
    }
    Ok(())
}

impl Occupancy {
    /// Fresh networks initialised from the seed: Kaiming bounds in the encoder, PyTorch's in the
    /// decoder, every residual block's second layer zero (both originals), and the encoder's
    /// last layer scaled so that the latent vectors of `first` have unit RMS length.
    fn new(config: &PretrainConfig, first: &[&OccCloud]) -> Result<Self> {
        let device = super::default_device()?;
        let varmap = VarMap::new();
        let vb = VarBuilder::from_varmap(&varmap, DTYPE, &device);
        let encoder = VnEncoder::new(config.encoder, vb.pp("encoder"))?;
        let latent = config.encoder.latent;
        let decoder = OccupancyDecoder::new(
            latent,
            config.decoder_hidden,
            config.decoder_blocks,
            config.sdf_head(),
            vb.pp("decoder"),
        )?;
        seeded_init(&varmap, "decoder.", config.seed)?;
        seeded_init_kaiming(&varmap, "encoder.", config.seed)?;
        zero_vars(&varmap, ".fc_1.weight")?;
        zero_vars(&varmap, ".fc_1.bias")?;
        let nets = Occupancy { varmap, encoder, decoder, device, points: config.points, k: config.encoder.k };
        let z = nets.latents(first)?;
        let rms = z
            .sqr()
            .and_then(|s| s.mean_all())
            .and_then(|s| s.to_scalar::<f32>())
            .map_err(candle_err("latent"))?;
        let rms = (3.0 * rms as f64).sqrt();
        if !(rms.is_finite() && rms > 0.0) {
            return Err(Error::invalid(
                "pretraining initialisation",
                format!("the latent's RMS length is {rms}"),
            ));
        }
        for (name, var) in named_vars(&nets.varmap).into_iter().filter(|(n, _)| n == "encoder.fc_c.weight") {
            var.set(&(var.as_tensor() / rms).map_err(candle_err(&name))?).map_err(candle_err(&name))?;
        }
        Ok(nets)
    }

    /// Latents `(clouds, c, 3)`.
    fn latents(&self, clouds: &[&OccCloud]) -> Result<Tensor> {
        let (n, k) = (self.points, self.k);
        let edges: Vec<f32> = clouds.iter().flat_map(|c| c.edges.iter().copied()).collect();
        let edges = Tensor::from_vec(edges, (clouds.len(), 3, 3, n * k), &self.device)
            .map_err(candle_err("edges"))?;
        self.encoder.forward_edges(&edges).map_err(candle_err("encoder"))
    }

    /// Logits and labels of the queries `picks` of each cloud, for their latents; with the
    /// decoder's second head, its predicted and true clamped signed distances too.
    fn decode(&self, latent: &Tensor, clouds: &[&OccCloud], picks: &[Vec<usize>]) -> Result<Decoded> {
        let (b, t) = (clouds.len(), picks[0].len());
        let tensor = |values: Vec<f32>, what: &str, shape: &[usize]| {
            Tensor::from_vec(values, shape, &self.device).map_err(candle_err(what))
        };
        let pick = |of: &dyn Fn(&OccCloud, usize) -> f32| -> Vec<f32> {
            clouds.iter().zip(picks).flat_map(|(c, p)| p.iter().map(move |&i| of(c, i))).collect()
        };
        let pts: Vec<f32> =
            clouds.iter().zip(picks).flat_map(|(c, p)| p.iter().flat_map(|&i| c.points[i])).collect();
        let pts = tensor(pts, "points", &[b, t, 3])?;
        let labels = tensor(pick(&|c, i| c.inside[i]), "labels", &[b, t])?;
        let (logits, sdf) = self.decoder.forward_with_sdf(latent, &pts).map_err(candle_err("decoder"))?;
        let sdf = match sdf {
            Some(predicted) => Some((predicted, tensor(pick(&|c, i| c.sdf[i]), "distances", &[b, t])?)),
            None => None,
        };
        Ok(Decoded { logits, labels, sdf })
    }

    /// The IoU rows of `clouds` at `step`: per family and kind of cloud.
    fn evaluate(&self, clouds: &[OccCloud], step: usize) -> Result<Vec<IouRow>> {
        let mut rows = Vec::new();
        let logit_020 = (0.2f64 / 0.8).ln() as f32;
        for (f, family) in FAMILIES.iter().enumerate() {
            for fused in [false, true] {
                let these: Vec<&OccCloud> =
                    clouds.iter().filter(|c| c.family == f && c.fused == fused).collect();
                if these.is_empty() {
                    continue;
                }
                let (mut iou5, mut iou2, mut bce, mut positives, mut count) = (0.0, 0.0, 0.0, 0.0, 0usize);
                let mut grams: Vec<Vec<f64>> = Vec::new();
                for c in &these {
                    let latent = self.latents(&[c])?;
                    let z: Vec<Vec<f32>> =
                        latent.squeeze(0).and_then(|t| t.to_vec2()).map_err(candle_err("latent"))?;
                    grams.push(
                        z.iter()
                            .flat_map(|a| {
                                z.iter().map(move |b| (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]) as f64)
                            })
                            .collect(),
                    );
                    let (mut i5, mut u5, mut i2, mut u2) = (0usize, 0usize, 0usize, 0usize);
                    for chunk in (0..c.points.len()).collect::<Vec<_>>().chunks(4096) {
                        let Decoded { logits, labels: lab, .. } =
                            self.decode(&latent, &[c], &[chunk.to_vec()])?;
                        let loss = bce_with_logits(&logits, &lab).and_then(|l| l.to_scalar::<f32>());
                        bce += loss.map_err(candle_err("evaluation loss"))? as f64 * chunk.len() as f64;
                        let l: Vec<f32> =
                            logits.flatten_all().and_then(|t| t.to_vec1()).map_err(candle_err("logits"))?;
                        for (&x, &i) in l.iter().zip(chunk) {
                            let truth = c.inside[i] > 0.5;
                            positives += f64::from(c.inside[i]);
                            i5 += usize::from(x > 0.0 && truth);
                            u5 += usize::from(x > 0.0 || truth);
                            i2 += usize::from(x > logit_020 && truth);
                            u2 += usize::from(x > logit_020 || truth);
                        }
                        count += chunk.len();
                    }
                    let ratio = |i: usize, u: usize| if u == 0 { 1.0 } else { i as f64 / u as f64 };
                    iou5 += ratio(i5, u5);
                    iou2 += ratio(i2, u2);
                }
                let n = these.len() as f64;
                let mean: Vec<f64> =
                    (0..grams[0].len()).map(|j| grams.iter().map(|g| g[j]).sum::<f64>() / n).collect();
                let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
                let spread = grams
                    .iter()
                    .map(|g| norm(&g.iter().zip(&mean).map(|(a, b)| a - b).collect::<Vec<_>>()))
                    .sum::<f64>()
                    / n
                    / norm(&mean).max(1e-12);
                rows.push(IouRow {
                    step,
                    family: family.to_string(),
                    views: if fused { "four" } else { "single" }.into(),
                    clouds: these.len(),
                    iou_050: iou5 / n,
                    iou_020: iou2 / n,
                    bce: bce / count as f64,
                    base_rate_bce: base_rate_entropy(positives / count as f64),
                    latent_spread: spread,
                });
            }
        }
        Ok(rows)
    }
}

/// A decoded occupancy: the probability at every node of a regular grid (world frame).
#[derive(Debug, Clone, PartialEq)]
pub struct OccupancyGrid {
    /// Where the nodes are.
    pub lattice: Lattice,
    /// Probability of each node, in the lattice's order.
    pub p: Vec<f32>,
}

impl OccupancyGrid {
    /// The position of node `(i, j, k)`.
    pub fn node(&self, i: usize, j: usize, k: usize) -> Point3<f64> {
        self.lattice.node(i, j, k)
    }

    fn index(&self, i: usize, j: usize, k: usize) -> usize {
        self.lattice.index(i, j, k)
    }

    /// The decoded surface: every node above `threshold` with a 6-neighbour at or below it (or
    /// on the grid's edge), with its probability.
    pub fn surface(&self, threshold: f32) -> Vec<(Point3<f64>, f32)> {
        let [nx, ny, nz] = self.lattice.dims;
        let mut out = Vec::new();
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    let p = self.p[self.index(i, j, k)];
                    if p <= threshold {
                        continue;
                    }
                    let edge = i == 0 || j == 0 || k == 0 || i + 1 == nx || j + 1 == ny || k + 1 == nz;
                    let outside_next = edge
                        || [
                            self.index(i - 1, j, k),
                            self.index(i + 1, j, k),
                            self.index(i, j - 1, k),
                            self.index(i, j + 1, k),
                            self.index(i, j, k - 1),
                            self.index(i, j, k + 1),
                        ]
                        .iter()
                        .any(|&n| self.p[n] <= threshold);
                    if outside_next {
                        out.push((self.node(i, j, k), p));
                    }
                }
            }
        }
        out
    }

    /// IoU of the nodes above `threshold` against `inside(node)`.
    pub fn iou(&self, threshold: f32, inside: impl Fn(&Point3<f64>) -> bool) -> f64 {
        let [nx, ny, nz] = self.lattice.dims;
        let (mut inter, mut union) = (0usize, 0usize);
        for k in 0..nz {
            for j in 0..ny {
                for i in 0..nx {
                    let pred = self.p[self.index(i, j, k)] > threshold;
                    let truth = inside(&self.node(i, j, k));
                    inter += usize::from(pred && truth);
                    union += usize::from(pred || truth);
                }
            }
        }
        if union == 0 { 1.0 } else { inter as f64 / union as f64 }
    }
}

/// The occupancy `decoder` reads from `encoder`'s latent of `cloud` (world frame; farthest-point
/// sampled from its first point to `points` when longer, as every use of the encoder), at the
/// nodes of a `cell_m` grid over the box `lo..hi` (world frame).
pub fn decode_grid(
    encoder: &VnEncoder,
    decoder: &OccupancyDecoder,
    points: usize,
    cloud: &[Point3<f64>],
    lo: Point3<f64>,
    hi: Point3<f64>,
    cell_m: f64,
) -> Result<OccupancyGrid> {
    use super::encoder::ShapeEncoder;
    let lattice = Lattice::covering(&lo, &hi, cell_m, 0.0, "reconstruction grid")?;
    if cloud.len() < points {
        return Err(Error::invalid(
            "point cloud",
            format!("has {} points, fewer than the {points} the encoder encodes", cloud.len()),
        ));
    }
    let sampled = farthest_point_sample(cloud, points, 0)?;
    let mean = sampled.iter().map(|p| p.coords).sum::<Vector3<f64>>() / sampled.len() as f64;
    let centred: Vec<[f32; 3]> = sampled.iter().map(|p| (p.coords - mean).map(|x| x as f32).into()).collect();
    let latent = encoder.encode(&[centred])?;
    let total = lattice.len();
    crate::io::check_memory(
        &format!("reconstruction grid of {:?} nodes", lattice.dims),
        total as f64 * 16.0,
    )?;
    let mut p = Vec::with_capacity(total);
    let nodes: Vec<[f32; 3]> =
        (0..total).map(|n| (lattice.node_at(n).coords - mean).map(|x| x as f32).into()).collect();
    let device = latent.device().clone();
    for chunk in nodes.chunks(8192) {
        let pts = Tensor::from_vec(chunk.as_flattened().to_vec(), (1, chunk.len(), 3), &device)
            .map_err(candle_err("grid points"))?;
        let logits = decoder.forward(&latent, &pts).map_err(candle_err("decoder"))?;
        let probs = candle_nn::ops::sigmoid(&logits)
            .and_then(|t| t.flatten_all())
            .and_then(|t| t.to_vec1::<f32>())
            .map_err(candle_err("occupancy"))?;
        p.extend(probs);
    }
    Ok(OccupancyGrid { lattice, p })
}

/// A family member reconstructed by a pretrained encoder and its decoder.
#[derive(Debug, Clone)]
pub struct Reconstruction {
    /// The member's mesh (object frame).
    pub mesh: TriMesh,
    /// Its pose (object frame to world).
    pub object_pose: Pose,
    /// The cloud the encoder saw (world frame).
    pub cloud: Vec<Point3<f64>>,
    /// The decoded occupancy over the object's box, padded by 15 %.
    pub grid: OccupancyGrid,
    /// IoU of the grid's nodes against the member's signed distance, at p > 0.5 and p > 0.2.
    pub iou_050: f64,
    /// At p > 0.2.
    pub iou_020: f64,
}

/// Member `shape` of `family` as the encoder in `dir` was measured on it: its first
/// pretraining orientation (the view seed of pretraining: a held-out shape gets exactly the
/// clouds its IoU was measured on), the rig's four views fused (`fused`) or camera 0's alone;
/// the occupancy decoded on a `cell_m` grid.
pub fn reconstruct_member(
    dir: &Path,
    family: Family,
    shape: u64,
    fused: bool,
    cell_m: f64,
) -> Result<Reconstruction> {
    let device = super::default_device()?;
    let pretrained = PretrainedEncoder::load_on(dir, &device)?;
    let decoder = PretrainedEncoder::load_decoder(dir, &device)?;
    let config = pretrained.report.config;
    let params = family.sample(shape);
    let mesh = make_mesh(&params, config.cell_m)?;
    let seed = crate::geometry::random::pretrain_shape_seed(config.seed, shape, family as u64);
    let views = rig_views(&mesh, config.points, seed, 1, &format!("{family} {shape}"))?;
    let RigViews { object_pose, clouds } = views.into_iter().next().expect("one orientation");
    let cloud = clouds.into_iter().find(|(f, _)| *f == fused).expect("a fused and a single view").1;
    let (lo, hi) = mesh.bounds()?;
    let pad = (hi - lo) * BOX_PADDING;
    let corners: Vec<Point3<f64>> = (0..8)
        .map(|c| {
            let pick = |a: usize| if c >> a & 1 == 0 { lo[a] - pad[a] } else { hi[a] + pad[a] };
            object_pose * Point3::new(pick(0), pick(1), pick(2))
        })
        .collect();
    let wlo = corners.iter().fold(Point3::from([f64::INFINITY; 3]), |m, p| m.inf(p));
    let whi = corners.iter().fold(Point3::from([f64::NEG_INFINITY; 3]), |m, p| m.sup(p));
    let grid = decode_grid(&pretrained.encoder, &decoder, config.points, &cloud, wlo, whi, cell_m)?;
    let sdf = params.sdf();
    let to_object = object_pose.inverse();
    let inside = |p: &Point3<f64>| {
        let q = to_object * p;
        sdf.distance([q.x, q.y, q.z]) < 0.0
    };
    let (iou_050, iou_020) = (grid.iou(0.5, inside), grid.iou(0.2, inside));
    Ok(Reconstruction { mesh, object_pose, cloud, grid, iou_050, iou_020 })
}

/// The state of a pretraining run at its last evaluation (`pretrain_state.json`, naming its
/// tensors: the networks and Adam's moments, `pretrain_state_STEP.safetensors`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct PretrainState {
    config: PretrainConfig,
    step: usize,
    tensors: String,
    losses: Vec<LossRow>,
    evals: Vec<IouRow>,
    recent: Vec<f64>,
    seconds: f64,
}

const STATE_JSON: &str = "pretrain_state.json";

/// What [`pretrain_encoder`] reports as it goes.
pub enum PretrainEvent<'a> {
    /// The clouds are built: training and measured clouds, seconds.
    Data { train: usize, test: usize, seconds: f64 },
    /// A step's loss.
    Step { step: usize, bce: f64 },
    /// An evaluation.
    Eval { loss: &'a LossRow, rows: &'a [IouRow] },
}

/// Pretrains a VN encoder with an occupancy decoder on bottles, bowls and mugs, and writes it
/// into `dir` as a [`PretrainedEncoder`] (`encoder.safetensors`, then `encoder.json`). A
/// folder that holds a finished encoder of the same settings is returned as it is; one that
/// holds a killed run's state of the same settings resumes from it; another run's is an error.
pub fn pretrain_encoder(
    config: &PretrainConfig,
    dir: impl AsRef<Path>,
    on_event: &mut dyn FnMut(PretrainEvent),
) -> Result<PretrainReport> {
    config.check()?;
    let dir = dir.as_ref();
    if crate::io::artifact::is_present::<PretrainReport>(dir) {
        let done: PretrainReport = crate::io::artifact::read_manifest(dir)?;
        if done.config == *config {
            return Ok(done);
        }
        return Err(Error::invalid(
            format!("encoder folder {}", dir.display()),
            "holds an encoder pretrained with other settings (remove it or choose another folder)",
        ));
    }
    let state_path = dir.join(STATE_JSON);
    let state: Option<PretrainState> =
        match crate::io::input::read_input_if_present(&state_path, crate::io::input::InputKind::Config)? {
            Some(bytes) => {
                let s: PretrainState = serde_json::from_slice(&bytes)
                    .map_err(|e| Error::invalid(format!("{}", state_path.display()), e.to_string()))?;
                if s.config != *config {
                    return Err(Error::invalid(
                        format!("encoder folder {}", dir.display()),
                        "holds a pretraining run of other settings (remove it or choose another folder)",
                    ));
                }
                Some(s)
            }
            None => None,
        };
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;

    let data_start = std::time::Instant::now();
    let (train, test) = pretraining_clouds(config)?;
    let data_seconds = data_start.elapsed().as_secs_f64();
    on_event(PretrainEvent::Data { train: train.len(), test: test.len(), seconds: data_seconds });
    let pools = Pools::new(&train);
    let first: Vec<&OccCloud> = pools.all.iter().filter_map(|v| v.first().copied()).collect();
    let nets = Occupancy::new(config, &first)?;
    let mut adam =
        Adam::new(named_vars(&nets.varmap), AdamParams { lr: config.lr, ..AdamParams::default() })?;
    let mut state = match state {
        Some(s) => {
            let path = dir.join(&s.tensors);
            let tensors = load_tensors(&path, &nets.device)?;
            for (name, var) in named_vars(&nets.varmap) {
                let value = tensors
                    .get(&name)
                    .ok_or_else(|| Error::invalid(format!("{}", path.display()), format!("has no {name}")))?;
                var.set(value).map_err(candle_err(&name))?;
            }
            adam.load_state(&tensors)?;
            s
        }
        None => PretrainState {
            config: *config,
            step: 0,
            tensors: String::new(),
            losses: Vec::new(),
            evals: Vec::new(),
            recent: Vec::new(),
            seconds: 0.0,
        },
    };
    let schedule = LrSchedule::Cosine { final_fraction: config.lr_final_fraction };
    let (mut span_loss, mut span_sdf, mut span_pos, mut span_n) = (0.0, 0.0, 0.0, 0usize);
    let mut began = std::time::Instant::now();
    for step in state.step + 1..=config.steps {
        let ramp =
            if config.warmup_steps > 0 { (step as f64 / config.warmup_steps as f64).min(1.0) } else { 1.0 };
        let lr = ramp * schedule.rate(config.lr, step as u64, config.steps as u64);
        adam.params.lr = lr;
        let mut rng = stream_rng(config.seed, Stream::PretrainStep(step as u64));
        let clouds = pools.draw(config.batch, config.fused_share, &mut rng);
        let picks: Vec<Vec<usize>> = clouds
            .iter()
            .map(|c| (0..config.samples_per_step).map(|_| rng.random_range(0..c.points.len())).collect())
            .collect();
        let latent = nets.latents(&clouds)?;
        let Decoded { logits, labels: lab, sdf } = nets.decode(&latent, &clouds, &picks)?;
        let bce = bce_with_logits(&logits, &lab).map_err(candle_err("occupancy loss"))?;
        let (loss, sdf_l1) = match &sdf {
            Some((predicted, truth)) => {
                let l = l1(predicted, truth).map_err(candle_err("distance loss"))?;
                let total = (&bce + (&l * config.sdf_weight).map_err(candle_err("distance loss"))?)
                    .map_err(candle_err("loss"))?;
                (total, Some(l.to_scalar::<f32>().map_err(candle_err("distance loss"))? as f64))
            }
            None => (bce.clone(), None),
        };
        let value = bce.to_scalar::<f32>().map_err(candle_err("loss"))? as f64;
        let total = loss.to_scalar::<f32>().map_err(candle_err("loss"))? as f64;
        if !(value.is_finite() && total.is_finite()) {
            return Err(Error::Diverged {
                detail: format!("encoder pretraining at step {step}: the loss is {total} (BCE {value})"),
            });
        }
        let grads = loss.backward().map_err(candle_err("backward"))?;
        adam.step_clipped(&grads, config.clip_norm)?;
        span_loss += value;
        span_sdf += sdf_l1.unwrap_or(0.0);
        span_pos += lab.mean_all().and_then(|m| m.to_scalar::<f32>()).map_err(candle_err("labels"))? as f64;
        span_n += 1;
        state.recent.push(value);
        if state.recent.len() > 20 {
            state.recent.remove(0);
        }
        on_event(PretrainEvent::Step { step, bce: value });
        if step % config.eval_every == 0 || step == config.steps {
            let row = LossRow {
                step,
                bce: span_loss / span_n as f64,
                base_rate_bce: base_rate_entropy(span_pos / span_n as f64),
                lr,
                sdf_l1: config.sdf_head().then(|| span_sdf / span_n as f64),
            };
            (span_loss, span_sdf, span_pos, span_n) = (0.0, 0.0, 0.0, 0);
            let rows = nets.evaluate(&test, step)?;
            on_event(PretrainEvent::Eval { loss: &row, rows: &rows });
            state.losses.push(row);
            state.evals.extend(rows);
            state.step = step;
            state.seconds += began.elapsed().as_secs_f64();
            began = std::time::Instant::now();
            if step < config.steps {
                // This step's tensors under their own name, then the JSON that names them, then
                // the previous step's removed: a kill anywhere leaves a JSON and its tensors.
                let mut tensors = adam.state()?;
                for (name, var) in named_vars(&nets.varmap) {
                    tensors.insert(name, var.as_tensor().clone());
                }
                let previous =
                    std::mem::replace(&mut state.tensors, format!("pretrain_state_{step:07}.safetensors"));
                save_tensors(dir.join(&state.tensors), &tensors)?;
                let json = serde_json::to_vec_pretty(&state)
                    .map_err(|e| Error::invalid("pretraining state", e.to_string()))?;
                crate::io::write_atomic(dir.join(STATE_JSON), &json)?;
                remove_if_present(&dir.join(previous))?;
            }
        }
    }
    let last = state.evals.iter().map(|r| r.step).max().unwrap_or(0);
    let test_iou: Vec<(String, f64)> = state
        .evals
        .iter()
        .filter(|r| r.step == last && r.views == "four")
        .map(|r| (r.family.clone(), r.iou_050))
        .collect();
    let mean_test_iou = test_iou.iter().map(|x| x.1).sum::<f64>() / test_iou.len().max(1) as f64;
    let report = PretrainReport {
        config: *config,
        final_loss: state.recent.iter().sum::<f64>() / state.recent.len().max(1) as f64,
        losses: state.losses,
        evals: state.evals,
        test_iou,
        mean_test_iou,
        seconds: state.seconds,
        data_seconds,
        sha256: String::new(),
        decoder_sha256: String::new(),
    };
    let report = PretrainedEncoder::save(dir, &nets.varmap, report)?;
    remove_if_present(&dir.join(STATE_JSON))?;
    remove_if_present(&dir.join(&state.tensors))?;
    Ok(report)
}

/// Removes a file, if there is one (a folder name, as an empty `tensors`, is left alone).
fn remove_if_present(path: &Path) -> Result<()> {
    if !path.is_file() {
        return Ok(());
    }
    std::fs::remove_file(path).map_err(|e| Error::io(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cloud(family: usize, fused: bool) -> OccCloud {
        OccCloud { family, fused, edges: Vec::new(), points: Vec::new(), inside: Vec::new(), sdf: Vec::new() }
    }

    #[test]
    fn a_steps_clouds_take_the_families_in_turn_and_the_fused_share_asked_for() {
        // Per family four single views and one fused, as a pretraining orientation gives.
        let train: Vec<OccCloud> = (0..3).flat_map(|f| (0..5).map(move |i| cloud(f, i == 4))).collect();
        let pools = Pools::new(&train);
        let mut rng = stream_rng(3, Stream::Main);
        let share = |fused_share: Option<f64>, rng: &mut rand_chacha::ChaCha8Rng| {
            let mut fused = 0usize;
            for _ in 0..1000 {
                let drawn = pools.draw(6, fused_share, rng);
                assert_eq!(drawn.iter().map(|c| c.family).collect::<Vec<_>>(), [0, 1, 2, 0, 1, 2]);
                fused += drawn.iter().filter(|c| c.fused).count();
            }
            fused as f64 / 6000.0
        };
        assert_eq!(share(Some(1.0), &mut rng), 1.0);
        assert_eq!(share(Some(0.0), &mut rng), 0.0);
        let half = share(Some(0.5), &mut rng);
        assert!((0.47..0.53).contains(&half), "{half}");
        // Without a share every cloud alike: one in five fused.
        let alike = share(None, &mut rng);
        assert!((0.18..0.22).contains(&alike), "{alike}");
        // A family with one kind only (an overfit run's fused clouds) draws from what it has.
        let fused_only: Vec<OccCloud> = (0..3).map(|f| cloud(f, true)).collect();
        let pools = Pools::new(&fused_only);
        assert!(pools.draw(6, Some(0.0), &mut rng).iter().all(|c| c.fused));
    }
}
