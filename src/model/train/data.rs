//! The training data as a step sees it: each object's views prepared (pose, cloud mean, latent),
//! the network's input rows, the draws of a batch and the order of an epoch.

use crate::Result;
use crate::dataset::TrainingSet;
use crate::geometry::Pose;
use crate::geometry::grasp::control_point_distances;
use crate::model::candle_err;
use crate::model::net::encoder::ShapeEncoder;
use crate::model::net::ngdf::PoseInput;
use crate::model::train::checkpoint::DataRef;
use crate::model::train::config::TrainOptions;
pub use crate::model::train::log::{LogRow, read_log};
use nalgebra::{Translation3, UnitQuaternion, Vector3};
use rand::Rng;
use rand::seq::SliceRandom;
use std::path::Path;

/// One training view, ready: the object's pose, the cloud's mean (world) and its latent.
#[derive(Debug, Clone)]
pub struct PreparedView {
    /// Object frame to world.
    pub object_pose: Pose,
    /// The cloud's mean, world frame (m).
    pub mean: Vector3<f64>,
    /// The latent vectors of the mean-centred cloud.
    pub latent: Vec<[f32; 3]>,
}

/// One object's data, ready for training.
#[derive(Debug, Clone)]
pub struct TrainObject {
    /// Where it came from.
    pub data: DataRef,
    /// Its views.
    pub views: Vec<PreparedView>,
    /// Its grasp set (positives and flips), object frame.
    pub grasps: Vec<Pose>,
    /// Training samples: a query (object frame) and its nearest grasp's index.
    pub train: Vec<(Pose, u32)>,
    /// Validation samples.
    pub val: Vec<(Pose, u32)>,
}

/// Encodes the views of a loaded training set (at most `points` points each, the cloud's first
/// ones: they are farthest-point ordered; [`crate::model::train::run::TrainingRun`] refuses a set whose views
/// are shorter than a pretrained encoder's count) and splits its samples.
pub fn prepare_object(
    dir: &Path,
    set: &TrainingSet,
    encoder: &dyn ShapeEncoder,
    points: usize,
) -> Result<TrainObject> {
    let mut views = Vec::with_capacity(set.views.len());
    for (pose, cloud) in &set.views {
        let n = points.min(cloud.len());
        let mean = cloud[..n].iter().map(|p| p.coords).sum::<Vector3<f64>>() / n as f64;
        let centred: Vec<[f32; 3]> =
            cloud[..n].iter().map(|p| (p.coords - mean).map(|v| v as f32).into()).collect();
        let latent = encoder.encode(&[centred])?;
        let rows: Vec<Vec<f32>> =
            latent.squeeze(0).and_then(|t| t.to_vec2()).map_err(candle_err("view latent"))?;
        views.push(PreparedView {
            object_pose: *pose,
            mean,
            latent: rows.iter().map(|r| [r[0], r[1], r[2]]).collect(),
        });
    }
    let mut train = Vec::new();
    let mut val = Vec::new();
    for &(q, g, is_val) in &set.queries {
        if is_val { val.push((q, g)) } else { train.push((q, g)) }
    }
    for (i, &(g, is_val)) in set.grasps.iter().enumerate() {
        if is_val { val.push((g, i as u32)) } else { train.push((g, i as u32)) }
    }
    Ok(TrainObject {
        data: DataRef {
            path: dir.display().to_string(),
            object: set.manifest.object.clone(),
            manifest_sha256: set.manifest_sha256.clone(),
        },
        views,
        grasps: set.grasps.iter().map(|g| g.0).collect(),
        train,
        val,
    })
}

/// The network input of a pose (in the cloud's mean frame) and a latent: the pose as `input`
/// gives it ([`PoseInput::dim`] numbers), then the 3 C numbers of the latent where the input
/// takes them ([`PoseInput::takes_latent`]).
pub fn input_row(input: PoseInput, pose: &Pose, latent: &[[f32; 3]], out: &mut Vec<f32>) {
    input.extend(&crate::geometry::pose::to_raw(pose), latent.as_flattened(), out);
    if input.takes_latent() {
        out.extend(latent.iter().flatten());
    }
}

/// One sample made concrete: the view it is seen in and the augmentation drawn for it.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Draw {
    pub(crate) object: usize,
    pub(crate) sample: usize,
    pub(crate) view: usize,
    pub(crate) rotation: Option<UnitQuaternion<f64>>,
    pub(crate) negate_quaternion: bool,
}

/// Appends the input and label rows of a drawn sample.
pub(crate) fn sample_rows(
    objects: &[TrainObject],
    d: &Draw,
    val: bool,
    pose_input: PoseInput,
    input: &mut Vec<f32>,
    label: &mut Vec<f32>,
) {
    let o = &objects[d.object];
    let (q, g) = if val { o.val[d.sample] } else { o.train[d.sample] };
    let v = &o.views[d.view];
    let to_cloud = Pose::from_parts(Translation3::from(-v.mean), UnitQuaternion::identity()) * v.object_pose;
    let (mut qc, mut gc) = (to_cloud * q, to_cloud * o.grasps[g as usize]);
    let mut latent = v.latent.clone();
    if let Some(r) = d.rotation {
        let turn = Pose::from_parts(Translation3::identity(), r);
        qc = turn * qc;
        gc = turn * gc;
        let m = r.to_rotation_matrix();
        for l in &mut latent {
            let t = m * Vector3::new(l[0] as f64, l[1] as f64, l[2] as f64);
            *l = [t.x as f32, t.y as f32, t.z as f32];
        }
    }
    let start = input.len();
    input_row(pose_input, &qc, &latent, input);
    if d.negate_quaternion && pose_input == PoseInput::Quaternion {
        // q and -q are one rotation: the network sees both (control points are the same for
        // both; the draw is made either way, so the stream of samples does not depend on it).
        for x in &mut input[start + 3..start + 7] {
            *x = -*x;
        }
    }
    label.extend(control_point_distances(&qc, &gc).map(|x| x as f32));
}

/// Optimiser steps in one epoch of `config` over `objects`.
pub fn steps_per_epoch(config: &TrainOptions, objects: &[TrainObject]) -> u64 {
    config.steps_per_epoch(objects.iter().map(|o| o.train.len()).sum())
}

/// Epoch `epoch`'s sample order (object, sample), and the generator its batches draw on from.
/// Each epoch draws from its own stream: a run resumed at an epoch boundary repeats what the
/// uninterrupted run would have done.
pub(crate) fn epoch_order(
    config: &TrainOptions,
    objects: &[TrainObject],
    epoch: usize,
) -> (Vec<(usize, usize)>, rand_chacha::ChaCha8Rng) {
    let mut rng = crate::geometry::random::stream_rng(
        config.seed,
        crate::geometry::random::Stream::EpochOrder(epoch as u64),
    );
    let mut order: Vec<(usize, usize)> =
        objects.iter().enumerate().flat_map(|(o, obj)| (0..obj.train.len()).map(move |i| (o, i))).collect();
    match config.epoch_samples {
        Some(n) => order = (0..n).map(|_| order[rng.random_range(0..order.len())]).collect(),
        None => order.shuffle(&mut rng),
    }
    (order, rng)
}
