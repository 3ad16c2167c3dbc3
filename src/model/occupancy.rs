//! Pretraining the shape encoder on occupancy: from a partial cloud of an object, predict
//! whether points of space are inside it. The toolkit's watertight family meshes make the
//! labels exact. The decoder sees only rotation-invariant features of the latent and the point
//! (the point's dot products with every latent vector, each latent vector's dot product with a
//! learned mix of them, the point's squared norm), as the vector-neuron occupancy network does,
//! so the predicted occupancy turns with the cloud.

use std::path::Path;

use candle_core::{Device, Module, Tensor};
use candle_nn::{VarBuilder, VarMap};
use nalgebra::{Point3, Vector3};
use parry3d::query::PointQuery;
use parry3d::shape::TriMeshFlags;
use rand::Rng;
use rand_distr::{Distribution, Normal};

use super::adam::{Adam, AdamParams};
use super::encoder::{POINT_SCALE, VnEncoder};
use super::init::{seeded_init, seeded_init_kaiming};
use super::named_vars;
pub use super::pretrained::{PretrainConfig, PretrainReport, PretrainedEncoder};
use super::vn::{DTYPE, VnLinear, edge_features};
use crate::dataset::{ViewOptions, render_views};
use crate::model::candle_err;
use crate::objects::{Family, TriMesh, make_mesh};
use crate::{Error, Result};

/// The occupancy decoder.
#[derive(Debug, Clone)]
pub struct OccupancyDecoder {
    z_in: VnLinear,
    layers: Vec<candle_nn::Linear>,
}

impl OccupancyDecoder {
    /// For `channels` latent vectors, `hidden` wide.
    pub fn new(channels: usize, hidden: usize, vb: VarBuilder) -> Result<Self> {
        let dims = [2 * channels + 1, hidden, hidden, hidden, 1];
        let layers = dims
            .windows(2)
            .enumerate()
            .map(|(i, w)| {
                candle_nn::linear(w[0], w[1], vb.pp(format!("fc_{i}"))).map_err(candle_err("decoder layer"))
            })
            .collect::<Result<_>>()?;
        Ok(OccupancyDecoder { z_in: VnLinear::new(channels, channels, vb.pp("z_in"))?, layers })
    }

    /// Logits `(b, t)` of points `(b, t, 3)` (the cloud's mean frame, m) given latents `(b, c, 3)`.
    pub fn forward(&self, latent: &Tensor, points: &Tensor) -> candle_core::Result<Tensor> {
        let (b, t, _) = points.dims3()?;
        let c = latent.dim(1)?;
        let p = (points * POINT_SCALE as f64)?;
        let net_z = p.matmul(&latent.transpose(1, 2)?)?;
        let z_dir = self.z_in.forward(&latent.unsqueeze(3)?)?.squeeze(3)?;
        let z_inv = (latent * z_dir)?.sum(2)?.unsqueeze(1)?.broadcast_as((b, t, c))?;
        let pp = p.sqr()?.sum_keepdim(2)?;
        let mut h = Tensor::cat(&[&pp, &net_z, &z_inv.contiguous()?], 2)?.reshape((b * t, 2 * c + 1))?;
        let last = self.layers.len() - 1;
        for (i, l) in self.layers.iter().enumerate() {
            h = l.forward(&h)?;
            if i < last {
                h = h.relu()?;
            }
        }
        h.reshape((b, t))
    }
}

/// One view of a shape with its occupancy samples, in the cloud's mean frame.
#[derive(Debug, Clone)]
struct OccupancyView {
    edges: Vec<f32>,
    points: Vec<[f32; 3]>,
    inside: Vec<f32>,
    cloud_len: usize,
}

fn make_views(mesh: &TriMesh, config: &PretrainConfig, seed: u64) -> Result<Vec<OccupancyView>> {
    let oriented = mesh.to_parry_with(TriMeshFlags::ORIENTED)?;
    let centroid = mesh.volume_centroid().ok_or_else(|| Error::invalid("shape", "has no volume"))?;
    let radius = mesh.vertices.iter().map(|v| (v - centroid).norm()).fold(0.0, f64::max) * 1.1;
    let opts = ViewOptions { views: config.views, points: config.points, noise_m: 0.001 };
    let views = render_views(mesh, &opts, seed)?;
    let mut rng =
        crate::geometry::random::stream_rng(seed, crate::geometry::random::Stream::OccupancyQueries);
    let noise = Normal::new(0.0, 0.005).expect("valid");
    views
        .iter()
        .map(|v| {
            let n = v.points.len();
            let mean = v.points.iter().map(|p| p.coords).sum::<Vector3<f64>>() / n as f64;
            let cloud: Vec<[f32; 3]> = v
                .points
                .iter()
                .map(|p| ((p.coords - mean) * POINT_SCALE as f64).map(|x| x as f32).into())
                .collect();
            let mut points = Vec::with_capacity(config.samples);
            let mut inside = Vec::with_capacity(config.samples);
            for i in 0..config.samples {
                let local = if i % 2 == 0 {
                    crate::geometry::random::uniform_in_ball(&mut rng, &centroid, radius)
                } else {
                    let t = mesh.triangles[rng.random_range(0..mesh.triangles.len())];
                    let [a, b, c] = t.map(|k| mesh.vertices[k as usize]);
                    let (mut r1, mut r2) = (rng.random::<f64>(), rng.random::<f64>());
                    if r1 + r2 > 1.0 {
                        (r1, r2) = (1.0 - r1, 1.0 - r2);
                    }
                    let s = a + (b - a) * r1 + (c - a) * r2;
                    s + Vector3::from_fn(|_, _| noise.sample(&mut rng))
                };
                let world = v.object_pose * local;
                let inside_now = oriented
                    .contains_local_point(crate::objects::mesh::parry_vector(&Point3::from(local.coords)));
                points.push((world.coords - mean).map(|x| x as f32).into());
                inside.push(if inside_now { 1.0 } else { 0.0 });
            }
            let k = config.encoder.k.min(n);
            Ok(OccupancyView { edges: edge_features(&cloud, k), points, inside, cloud_len: n })
        })
        .collect()
}

/// Mean binary cross-entropy of logits against 0/1 targets, stable for large |logits|.
pub fn bce_with_logits(logits: &Tensor, target: &Tensor) -> candle_core::Result<Tensor> {
    // max(x, 0) - x y + ln(1 + e^-|x|)
    let loss = ((logits.relu()? - (logits * target)?)? + (logits.abs()?.neg()?.exp()? + 1.0)?.log()?)?;
    loss.mean_all()
}

/// The pretraining clouds: every view of the training shapes, and the held-out shapes' views
/// by family.
type PretrainViews = (Vec<OccupancyView>, Vec<(String, Vec<OccupancyView>)>);

/// The views pretraining learns from and is tested on: `train_shapes` shapes of each family
/// (seeds 0..), then `test_shapes` held out.
fn pretraining_views(config: &PretrainConfig) -> Result<PretrainViews> {
    let mut train_views = Vec::new();
    let mut test_views: Vec<(String, Vec<OccupancyView>)> = Vec::new();
    for family in [Family::Bottle, Family::Bowl, Family::Mug] {
        for s in 0..config.train_shapes + config.test_shapes {
            let seed = s as u64;
            let mesh = make_mesh(&family.sample(seed), config.cell_m)?;
            let views = make_views(
                &mesh,
                config,
                crate::geometry::random::pretrain_shape_seed(config.seed, seed, family as u64),
            )?;
            if s < config.train_shapes {
                train_views.extend(views);
            } else {
                test_views.push((family.to_string(), views));
            }
        }
    }
    Ok((train_views, test_views))
}

/// An encoder and an occupancy decoder being fitted, and the device they live on.
struct Occupancy {
    varmap: VarMap,
    encoder: VnEncoder,
    decoder: OccupancyDecoder,
    device: Device,
    k: usize,
}

impl Occupancy {
    /// Fresh networks initialised from the seed.
    fn new(config: &PretrainConfig) -> Result<Self> {
        let device = super::default_device()?;
        let varmap = VarMap::new();
        let vb = VarBuilder::from_varmap(&varmap, DTYPE, &device);
        let encoder = VnEncoder::new(config.encoder, vb.pp("encoder"))?;
        let decoder = OccupancyDecoder::new(config.encoder.latent, 256, vb.pp("decoder"))?;
        seeded_init(&varmap, "decoder.", config.seed)?;
        seeded_init_kaiming(&varmap, "encoder.", config.seed)?;
        Ok(Occupancy { varmap, encoder, decoder, device, k: config.encoder.k.min(config.points) })
    }

    /// Logits and labels of the samples `picks` of each view.
    fn forward(&self, views: &[&OccupancyView], picks: &[Vec<usize>]) -> Result<(Tensor, Tensor)> {
        let (device, k) = (&self.device, self.k);
        let n = views[0].cloud_len;
        if views.iter().any(|v| v.cloud_len != n) {
            return Err(Error::invalid(
                "pretraining views",
                "clouds differ in size; an object was seen too small",
            ));
        }
        let edges: Vec<f32> = views.iter().flat_map(|v| v.edges.iter().copied()).collect();
        let edges =
            Tensor::from_vec(edges, (views.len(), 3, 3, n * k), device).map_err(candle_err("edges"))?;
        let t = picks[0].len();
        let pts: Vec<f32> =
            views.iter().zip(picks).flat_map(|(v, p)| p.iter().flat_map(|&i| v.points[i])).collect();
        let lab: Vec<f32> =
            views.iter().zip(picks).flat_map(|(v, p)| p.iter().map(|&i| v.inside[i])).collect();
        let pts = Tensor::from_vec(pts, (views.len(), t, 3), device).map_err(candle_err("points"))?;
        let lab = Tensor::from_vec(lab, (views.len(), t), device).map_err(candle_err("labels"))?;
        let latent = self.encoder.forward_edges(&edges).map_err(candle_err("encoder"))?;
        let logits = self.decoder.forward(&latent, &pts).map_err(candle_err("decoder"))?;
        Ok((logits, lab))
    }

    /// `config.steps` Adam steps on random batches of `train`; the mean loss of the last 20.
    fn fit(
        &self,
        config: &PretrainConfig,
        train: &[OccupancyView],
        on_step: &mut dyn FnMut(usize, f64),
    ) -> Result<f64> {
        let mut adam =
            Adam::new(named_vars(&self.varmap), AdamParams { lr: config.lr, ..AdamParams::default() })?;
        let mut rng = crate::geometry::random::stream_rng(config.seed, crate::geometry::random::Stream::Main);
        let mut recent = Vec::new();
        for step in 1..=config.steps {
            let views: Vec<&OccupancyView> =
                (0..config.batch).map(|_| &train[rng.random_range(0..train.len())]).collect();
            let picks: Vec<Vec<usize>> = views
                .iter()
                .map(|v| (0..config.samples_per_step).map(|_| rng.random_range(0..v.points.len())).collect())
                .collect();
            let (logits, lab) = self.forward(&views, &picks)?;
            let loss = bce_with_logits(&logits, &lab).map_err(candle_err("occupancy loss"))?;
            let value = loss.to_scalar::<f32>().map_err(candle_err("loss"))? as f64;
            if !value.is_finite() {
                return Err(Error::Diverged {
                    detail: format!("encoder pretraining at step {step}: the loss is {value}"),
                });
            }
            let grads = loss.backward().map_err(candle_err("backward"))?;
            adam.step(&grads)?;
            recent.push(value);
            on_step(step, value);
        }
        let tail = &recent[recent.len().saturating_sub(20)..];
        Ok(tail.iter().sum::<f64>() / tail.len() as f64)
    }

    /// IoU of predicted (logit > 0) and true occupancy on the uniform samples of each family's
    /// held-out views.
    fn test_iou(&self, test: &[(String, Vec<OccupancyView>)]) -> Result<Vec<(String, f64)>> {
        let mut test_iou: Vec<(String, f64)> = Vec::new();
        for (family, views) in test {
            let (mut inter, mut union) = (0usize, 0usize);
            for v in views {
                let idx: Vec<usize> = (0..v.points.len()).step_by(2).collect(); // the uniform samples
                let (logits, lab) = self.forward(&[v], &[idx])?;
                let l: Vec<f32> =
                    logits.flatten_all().and_then(|t| t.to_vec1()).map_err(candle_err("logits"))?;
                let y: Vec<f32> =
                    lab.flatten_all().and_then(|t| t.to_vec1()).map_err(candle_err("labels"))?;
                for (p, t) in l.iter().zip(&y) {
                    let (pred, truth) = (*p > 0.0, *t > 0.5);
                    inter += usize::from(pred && truth);
                    union += usize::from(pred || truth);
                }
            }
            let iou = if union == 0 { 1.0 } else { inter as f64 / union as f64 };
            match test_iou.iter_mut().find(|(f, _)| f == family) {
                Some(e) => e.1 = 0.5 * (e.1 + iou),
                None => test_iou.push((family.clone(), iou)),
            }
        }
        Ok(test_iou)
    }
}

/// Pretrains a VN encoder with an occupancy decoder on bottles, bowls and mugs, and writes it
/// into `dir` as a [`PretrainedEncoder`] (`encoder.safetensors`, then `encoder.json`).
/// `on_step(step, loss)` reports.
pub fn pretrain_encoder(
    config: &PretrainConfig,
    dir: impl AsRef<Path>,
    on_step: &mut dyn FnMut(usize, f64),
) -> Result<PretrainReport> {
    let start = std::time::Instant::now();
    config.check()?;
    let (train_views, test_views) = pretraining_views(config)?;
    let nets = Occupancy::new(config)?;
    let final_loss = nets.fit(config, &train_views, on_step)?;
    let test_iou = nets.test_iou(&test_views)?;
    let mean_test_iou = test_iou.iter().map(|x| x.1).sum::<f64>() / test_iou.len().max(1) as f64;
    let report = PretrainReport {
        config: *config,
        final_loss,
        test_iou,
        mean_test_iou,
        seconds: start.elapsed().as_secs_f64(),
        sha256: String::new(),
    };
    PretrainedEncoder::save(dir, &nets.varmap, report)
}
