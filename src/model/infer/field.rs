//! The trained field as the evaluation and the planner use it: load a checkpoint, give it a
//! point cloud once (its latent is cached), then ask for distances and their gradient with
//! respect to the 7 pose numbers (position, quaternion w x y z) for a batch of poses. The
//! network may see the pose as those 7 numbers or as its control points (`PoseInput`); the
//! gradient is always the 7 numbers'.

use std::path::Path;

use candle_core::{Device, Tensor};
use candle_nn::VarBuilder;
use nalgebra::{Point3, Vector3};

use crate::geometry::Pose;
use crate::geometry::grasp::N_CONTROL_POINTS;
use crate::model::candle_err;
use crate::model::infer::fast::FastField;
use crate::model::infer::frozen::FrozenNgdf;
use crate::model::net::encoder::{ConstantEncoder, ShapeEncoder};
use crate::model::net::ngdf::{NgdfNet, POSE_DIM, PoseInput};
use crate::model::net::vn::DTYPE;
use crate::model::pretrain::artifact::PretrainReport;
use crate::model::pretrain::artifact::PretrainedEncoder;
use crate::model::train::checkpoint::{EncoderSpec, NgdfCheckpoint};
use crate::{Error, Result};

/// A trained NGDF and its encoder.
pub struct FieldModel {
    /// The checkpoint's description.
    pub checkpoint: NgdfCheckpoint,
    net: NgdfNet,
    encoder: Box<dyn ShapeEncoder>,
    /// The points a cloud is sampled to before encoding (a pretrained encoder's count).
    encoder_points: Option<usize>,
    device: Device,
}

impl std::fmt::Debug for FieldModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FieldModel").field("checkpoint", &self.checkpoint).finish_non_exhaustive()
    }
}

/// The field for one cloud: the model with the cloud's latent folded into its first layer,
/// evaluated by [`FastField`] (the candle path beside it is the reference).
pub struct Field<'a> {
    model: &'a FieldModel,
    net: FrozenNgdf,
    fast: FastField,
    mean: Vector3<f64>,
    /// The cloud's latent (3 C numbers), which [`PoseInput::LatentFrame`] inputs read.
    latent: Vec<f32>,
}

/// The folder of the encoder a model in `dir` names: relative to the model's folder where it
/// recorded that and the encoder is there, else as its training run was given it. An error names
/// both places where neither holds one.
fn encoder_folder(dir: &Path, given: &str, from_model: Option<&str>) -> Result<String> {
    let holds = |p: &Path| crate::io::artifact::read_manifest::<PretrainReport>(p).is_ok();
    if let Some(rel) = from_model {
        let beside = dir.join(rel);
        if holds(&beside) {
            return Ok(beside.display().to_string());
        }
    }
    if holds(Path::new(given)) || from_model.is_none() {
        return Ok(given.to_string());
    }
    Err(Error::invalid(
        format!("model {}", dir.display()),
        format!(
            "names an encoder at {given} (from the working folder of its training) and {} (from the model's folder): neither holds one",
            from_model.unwrap_or_default()
        ),
    ))
}

impl FieldModel {
    /// Loads a checkpoint folder (and the encoder it names).
    pub fn load(dir: impl AsRef<Path>) -> Result<Self> {
        crate::model::flush_subnormals();
        let device = crate::model::default_device()?;
        let (checkpoint, tensors) = NgdfCheckpoint::load_with_tensors(&dir, &device)?;
        // Plain tensors, not variables: a pose gradient then differentiates the input only,
        // never the 2M weights.
        let weights: std::collections::HashMap<String, Tensor> =
            tensors.into_iter().filter(|(name, _)| !name.starts_with("adam.")).collect();
        let vb = VarBuilder::from_tensors(weights, DTYPE, &device);
        let net = NgdfNet::new(checkpoint.architecture, vb)?;
        let (encoder, encoder_points): (Box<dyn ShapeEncoder>, _) = match &checkpoint.encoder {
            EncoderSpec::Constant { channels } => {
                (Box::new(ConstantEncoder { channels: *channels, device: device.clone() }), None)
            }
            EncoderSpec::Vn { path, path_from_model, sha256, points, .. } => {
                let path = &encoder_folder(dir.as_ref(), path, path_from_model.as_deref())?;
                let PretrainedEncoder { report, encoder: enc } = PretrainedEncoder::load_on(path, &device)?;
                if &report.sha256 != sha256 {
                    return Err(Error::stale(
                        format!("encoder {path}"),
                        "is not the one the model was trained with (its hash differs)",
                    ));
                }
                if report.config.points != *points {
                    return Err(Error::invalid(
                        format!("encoder {path}"),
                        format!(
                            "encodes clouds of {} points, but the model {} was trained on latents of {points}-point clouds",
                            report.config.points,
                            dir.as_ref().display()
                        ),
                    ));
                }
                (Box::new(enc), Some(*points))
            }
        };
        Ok(FieldModel { checkpoint, net, encoder, encoder_points, device })
    }

    /// Checks that a training set is one the model was trained on (its manifest's hash among
    /// the checkpoint's): a constant-latent model knows nothing else, so it must be. A model with
    /// an encoder may meet other objects and is not checked.
    pub fn check_trained_on(&self, set: &crate::dataset::TrainingSet) -> Result<()> {
        if matches!(self.checkpoint.encoder, EncoderSpec::Constant { .. })
            && !self.checkpoint.data.iter().any(|d| d.manifest_sha256 == set.manifest_sha256)
        {
            let trained: Vec<&str> = self.checkpoint.data.iter().map(|d| d.object.as_str()).collect();
            return Err(Error::invalid(
                "model",
                format!(
                    "has a constant latent and was trained on {trained:?}, not on this training set of {}: it knows no other object",
                    set.manifest.object
                ),
            ));
        }
        Ok(())
    }

    /// The field of a cloud (world frame), its latent computed once. With a pretrained
    /// encoder the cloud is first farthest-point sampled (from its first point) to the count the
    /// encoder was pretrained and the model trained on; a smaller cloud is refused.
    pub fn for_cloud(&self, cloud: &[Point3<f64>]) -> Result<Field<'_>> {
        if cloud.is_empty() {
            return Err(Error::invalid("point cloud", "is empty"));
        }
        if let Some(i) = cloud.iter().position(|p| !p.coords.iter().all(|v| v.is_finite())) {
            return Err(Error::invalid("point cloud", format!("point {i} is not finite: {:?}", cloud[i])));
        }
        let sampled;
        let cloud = match self.encoder_points {
            Some(n) if cloud.len() < n => {
                return Err(Error::invalid(
                    "point cloud",
                    format!("has {} points, fewer than the {n} the model's encoder encodes", cloud.len()),
                ));
            }
            Some(n) if cloud.len() > n => {
                sampled = crate::perception::farthest_point_sample(cloud, n, 0)?;
                &sampled[..]
            }
            _ => cloud,
        };
        let mean = cloud.iter().map(|p| p.coords).sum::<Vector3<f64>>() / cloud.len() as f64;
        let centred: Vec<[f32; 3]> =
            cloud.iter().map(|p| (p.coords - mean).map(|v| v as f32).into()).collect();
        let latent = self.encoder.encode(&[centred])?;
        let rows: Vec<Vec<f32>> =
            latent.squeeze(0).and_then(|t| t.to_vec2()).map_err(candle_err("latent"))?;
        let flat: Vec<f32> = rows.iter().flat_map(|r| r.iter().copied()).collect();
        let net = FrozenNgdf::new(&self.net, &flat)?;
        Ok(Field { model: self, fast: FastField::from_frozen(&net)?, net, mean, latent: flat })
    }
}

/// Distances and gradients of a batch.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldOutput {
    /// Per-control-point distances of each pose (m).
    pub distances: Vec<[f64; N_CONTROL_POINTS]>,
    /// Gradient of each pose's mean distance with respect to (px, py, pz, qw, qx, qy, qz).
    pub gradients: Vec<[f64; POSE_DIM]>,
}

impl Field<'_> {
    /// The (rows, pose inputs) network input of raw poses ([`Field::network_inputs`]).
    fn input(&self, poses: &[[f64; POSE_DIM]]) -> Result<Tensor> {
        let mut rows = Vec::with_capacity(poses.len() * self.pose_columns());
        self.network_inputs(poses, &mut rows)?;
        Tensor::from_vec(rows, (poses.len(), self.pose_columns()), &self.model.device)
            .map_err(candle_err("field input"))
    }

    /// How the network sees a pose.
    pub fn pose_input(&self) -> PoseInput {
        self.model.checkpoint.architecture.input
    }

    /// Network inputs per pose ([`NgdfConfig::pose_columns`](crate::model::net::ngdf::NgdfConfig::pose_columns)).
    pub fn pose_columns(&self) -> usize {
        self.model.checkpoint.architecture.pose_columns()
    }

    /// Per-control-point distances of world-frame hand poses.
    pub fn distances(&self, poses: &[Pose]) -> Result<Vec<[f64; N_CONTROL_POINTS]>> {
        if poses.is_empty() {
            return Ok(Vec::new());
        }
        let out = self.net.forward(&self.input(&raw(poses))?).map_err(candle_err("field forward"))?;
        let rows: Vec<Vec<f32>> = out.to_vec2().map_err(candle_err("field output"))?;
        Ok(rows.iter().map(|r| std::array::from_fn(|k| r[k] as f64)).collect())
    }

    /// The network inputs of raw poses, one row of [`Field::pose_columns`] numbers each: the
    /// pose with its position relative to the cloud's mean, as 7 numbers (quaternion as given),
    /// as its control points, or as their products with the latent's channels.
    pub fn network_inputs(&self, poses: &[[f64; POSE_DIM]], out: &mut Vec<f32>) -> Result<()> {
        out.clear();
        let input = self.pose_input();
        for p in poses {
            if !p.iter().all(|v| v.is_finite()) {
                return Err(Error::invalid("query pose", format!("{p:?} is not finite")));
            }
            if input != PoseInput::Quaternion && p[3..].iter().map(|v| v * v).sum::<f64>() < 1e-18 {
                return Err(Error::invalid("query pose", format!("{p:?} has a zero quaternion")));
            }
            input.extend(&self.relative(p), &self.latent, out);
        }
        Ok(())
    }

    /// A raw pose with its position relative to the cloud's mean.
    fn relative(&self, p: &[f64; POSE_DIM]) -> [f64; POSE_DIM] {
        std::array::from_fn(|k| if k < 3 { p[k] - self.mean[k] } else { p[k] })
    }

    /// Gradients with respect to the network inputs (rows of [`Field::pose_columns`]) as gradients
    /// with respect to the poses' 7 numbers.
    fn pull_back(&self, poses: &[[f64; POSE_DIM]], g: &[f32]) -> Vec<[f64; POSE_DIM]> {
        let input = self.pose_input();
        poses
            .iter()
            .zip(g.chunks_exact(self.pose_columns()))
            .map(|(p, g)| input.pull_back(&self.relative(p), &self.latent, g))
            .collect()
    }

    /// The evaluator itself, for callers that keep their own buffers (no allocation per call):
    /// it takes [`Field::network_inputs`].
    pub fn evaluator(&self) -> &FastField {
        &self.fast
    }

    /// A copy of the evaluator whose single poses read f16 weights
    /// ([`FastField::with_half_weights`]); the field itself stays f32.
    pub fn evaluator_with_half_weights(&self) -> Result<FastField> {
        Ok(FastField::from_frozen(&self.net)?.with_half_weights())
    }

    /// Distances of raw 7-number poses (position in the world, quaternion w x y z, taken as
    /// given, normalised or not) and the gradient of each mean distance with respect to them.
    pub fn evaluate_raw(&self, poses: &[[f64; POSE_DIM]]) -> Result<FieldOutput> {
        self.evaluate_raw_on(&self.fast, poses)
    }

    /// [`Field::evaluate_raw`] on another evaluator of this field's network (such as
    /// [`Field::evaluator_with_half_weights`]).
    pub fn evaluate_raw_on(&self, evaluator: &FastField, poses: &[[f64; POSE_DIM]]) -> Result<FieldOutput> {
        let mut inputs = Vec::with_capacity(poses.len() * self.pose_columns());
        self.network_inputs(poses, &mut inputs)?;
        let mut d = vec![[0f32; N_CONTROL_POINTS]; poses.len()];
        let mut g = vec![0f32; inputs.len()];
        evaluator.evaluate_into(&inputs, &mut d, &mut g)?;
        Ok(FieldOutput {
            distances: d.iter().map(|r| r.map(|v| v as f64)).collect(),
            gradients: self.pull_back(poses, &g),
        })
    }

    /// [`Field::evaluate_raw`] through candle (`FrozenNgdf::forward_with_grad`): the reference
    /// the evaluator is tested against.
    pub fn evaluate_raw_reference(&self, poses: &[[f64; POSE_DIM]]) -> Result<FieldOutput> {
        if poses.is_empty() {
            return Ok(FieldOutput { distances: vec![], gradients: vec![] });
        }
        let (out, grad) =
            self.net.forward_with_grad(&self.input(poses)?).map_err(candle_err("field forward"))?;
        let g: Vec<f32> =
            grad.flatten_all().and_then(|t| t.to_vec1()).map_err(candle_err("field gradient"))?;
        let d: Vec<Vec<f32>> = out.to_vec2().map_err(candle_err("field output"))?;
        Ok(FieldOutput {
            distances: d.iter().map(|r| std::array::from_fn(|k| r[k] as f64)).collect(),
            gradients: self.pull_back(poses, &g),
        })
    }

    /// [`Field::evaluate_raw`] of poses.
    pub fn evaluate(&self, poses: &[Pose]) -> Result<FieldOutput> {
        self.evaluate_raw(&raw(poses))
    }
}

/// The 7 numbers of each pose (`geometry::pose::to_raw`).
fn raw(poses: &[Pose]) -> Vec<[f64; POSE_DIM]> {
    poses.iter().map(crate::geometry::pose::to_raw).collect()
}

impl crate::geometry::PoseField for Field<'_> {
    fn mean_distance_and_gradient(&self, poses: &[[f64; 7]]) -> Result<Vec<(f64, [f64; 7])>> {
        let out = self.evaluate_raw(poses)?;
        Ok(out
            .distances
            .iter()
            .zip(out.gradients)
            .map(|(d, g)| (d.iter().sum::<f64>() / crate::geometry::grasp::N_CONTROL_POINTS as f64, g))
            .collect())
    }
}
