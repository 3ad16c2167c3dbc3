//! A training run as every front end starts it (the CLI's `ngdf model train`, the pipeline, the
//! experiment programs, the notebooks): the policy that decides a run beyond its numbers lives
//! here, once. The encoder: a pretrained one when given, else a constant latent of
//! [`CONSTANT_LATENT_CHANNELS`] (one object only: a constant cannot tell objects apart). The
//! rotation augmentation: [`AUGMENT_WITH_ENCODER`] with a shape encoder, none with a constant
//! latent (it cannot turn with the cloud). Each view's cloud: its first points (farthest-point
//! ordered), as many as the encoder was pretrained on ([`PretrainedEncoder::points`]), or
//! [`CLOUD_POINTS`] for the constant latent (whose input is the pose in the cloud's mean frame).
//! The start rule ([`Start`]): a new run refuses a folder that holds a checkpoint, unless it is
//! told to resume it or to replace it. A run reports to a [`TrainObserver`] (the CLI's progress
//! bar, a Rerun recording: `log::training::TrainingRecorder`).

use std::path::{Path, PathBuf};

use crate::dataset::TrainingSet;
use crate::io::artifact;
use crate::model::net::encoder::{ConstantEncoder, ShapeEncoder};
use crate::model::net::ngdf::{NgdfConfig, PoseInput};
use crate::model::pretrain::artifact::PretrainedEncoder;
use crate::model::train::checkpoint::{EncoderSpec, NgdfCheckpoint};
use crate::model::train::config::TrainOptions;
use crate::model::train::data::{TrainObject, prepare_object};
use crate::model::train::trainer::{TrainReport, Trainer};
use crate::{Error, Result};

/// The channels of the constant latent of a single-object field (its latent is 3 x this).
pub const CONSTANT_LATENT_CHANNELS: usize = 256;

/// The share of samples turned by a random rotation when a shape encoder sees the cloud.
pub const AUGMENT_WITH_ENCODER: f64 = 0.7;

/// The points of each training view's cloud whose mean frames a constant-latent model's poses.
pub const CLOUD_POINTS: usize = 1500;

/// What a training run reports as it goes. Both default to nothing.
pub trait TrainObserver {
    /// After optimiser step `step` (counting a resumed run's earlier ones), its batch's L1.
    fn step(&mut self, _step: u64, _loss: f64) {}
    /// After epoch `epoch` (1-based), the validation L1 (m).
    fn epoch(&mut self, _epoch: usize, _validation: f64) {}
}

/// Observes nothing.
impl TrainObserver for () {}

/// Observes the steps through a closure (the pipeline's progress).
pub struct OnStep<'a>(pub &'a mut dyn FnMut(u64, f64));

impl TrainObserver for OnStep<'_> {
    fn step(&mut self, step: u64, loss: f64) {
        (self.0)(step, loss)
    }
}

/// How a run treats a checkpoint already in its folder.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Start {
    /// A new run: a folder that holds a checkpoint already is refused (resume it, or replace it).
    New,
    /// A new run whose first checkpoint replaces any there.
    Replace,
    /// Continue the checkpoint there (an error if there is none, or it is another run's).
    Resume,
    /// Continue the checkpoint there if there is one, else start: the pipeline's cache. A
    /// checkpoint there that is corrupt or another run's is an error, never silently replaced.
    ResumeOrNew,
}

impl Start {
    /// The start a front end's `--resume` and `--replace` flags ask for: resume wins, then
    /// replace, else a new run.
    pub fn from_flags(resume: bool, replace: bool) -> Self {
        match (resume, replace) {
            (true, _) => Start::Resume,
            (false, true) => Start::Replace,
            (false, false) => Start::New,
        }
    }
}

/// Everything that decides a training run, as a researcher states it.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainingRun {
    /// The pretrained encoder's folder; `None`: a constant latent (one object).
    pub encoder: Option<PathBuf>,
    /// Hidden layers of the NGDF.
    pub layers: usize,
    /// Their width.
    pub hidden: usize,
    /// How the NGDF sees a pose.
    pub pose_input: PoseInput,
    /// The optimisation (its `augment_prob` is set by the encoder rule above).
    pub config: TrainOptions,
}

/// A run ready to train: the trainer (fresh or resumed) and its objects' prepared samples.
pub struct PreparedRun {
    /// The network, its optimiser and its checkpoint's description.
    pub trainer: Trainer,
    /// The objects, their views encoded.
    pub objects: Vec<TrainObject>,
    config: TrainOptions,
}

impl TrainingRun {
    /// The run's training settings after the augmentation rule.
    pub fn config(&self) -> TrainOptions {
        let augment_prob = if self.encoder.is_some() { AUGMENT_WITH_ENCODER } else { 0.0 };
        TrainOptions { augment_prob, ..self.config }
    }

    /// Loads the encoder, encodes the sets' views and makes (or resumes, per `start`) the
    /// trainer whose checkpoints go to `out`. `sets`: each training set's folder and contents.
    pub fn prepare(&self, sets: &[(&Path, &TrainingSet)], out: &Path, start: Start) -> Result<PreparedRun> {
        if start == Start::New && out.join("model.json").is_file() {
            return Err(Error::invalid(
                format!("model folder {}", out.display()),
                "holds a checkpoint already: resume it (--resume) or start over (--replace)",
            ));
        }
        if sets.is_empty() {
            return Err(Error::invalid("training run", "has no training set"));
        }
        let device = crate::model::default_device()?;
        let (encoder, spec, points): (Box<dyn ShapeEncoder>, EncoderSpec, usize) = match &self.encoder {
            Some(dir) => {
                let pretrained = PretrainedEncoder::load_on(dir, &device)?;
                let config = pretrained.encoder.config();
                let points = pretrained.points();
                let spec = EncoderSpec::Vn {
                    config,
                    path: dir.display().to_string(),
                    path_from_model: relative_to(dir, out),
                    sha256: pretrained.report.sha256,
                    points,
                };
                for (dir, set) in sets {
                    if let Some(short) = set.views.iter().position(|(_, c)| c.len() < points) {
                        return Err(Error::invalid(
                            format!("training set {}", dir.display()),
                            format!(
                                "view {short} has {} points, fewer than the {points} the encoder was pretrained on",
                                set.views[short].1.len()
                            ),
                        ));
                    }
                }
                (Box::new(pretrained.encoder), spec, points)
            }
            None => {
                if self.pose_input == PoseInput::LatentFrame {
                    return Err(Error::invalid(
                        "training run",
                        "sees the pose in the latent's frame but has no shape encoder: a constant latent has no frame (give a pretrained encoder)",
                    ));
                }
                if sets.len() > 1 {
                    return Err(Error::invalid(
                        "training run",
                        format!(
                            "has {} training sets and no shape encoder: a constant latent cannot tell objects apart (give a pretrained encoder)",
                            sets.len()
                        ),
                    ));
                }
                let channels = CONSTANT_LATENT_CHANNELS;
                (
                    Box::new(ConstantEncoder { channels, device: device.clone() }),
                    EncoderSpec::Constant { channels },
                    CLOUD_POINTS,
                )
            }
        };
        let objects = sets
            .iter()
            .map(|(dir, set)| prepare_object(dir, set, encoder.as_ref(), points))
            .collect::<Result<Vec<_>>>()?;
        let refs: Vec<_> = objects.iter().map(|o| o.data.clone()).collect();
        let config = self.config();
        let arch = NgdfConfig {
            layers: self.layers,
            hidden: self.hidden,
            latent_dim: 3 * spec.channels(),
            input: self.pose_input,
        };
        let resume = match start {
            Start::New | Start::Replace => false,
            Start::Resume => true,
            Start::ResumeOrNew => artifact::is_present::<NgdfCheckpoint>(out),
        };
        let trainer = if resume {
            Trainer::resume(out, &arch, &refs, &config)?
        } else {
            Trainer::new(arch, spec, refs, config)?
        };
        Ok(PreparedRun { trainer, objects, config })
    }
}

/// `path` relative to the folder `from` (which need not exist yet), both made absolute first
/// (an existing one with its links resolved); `None` where no relative path leads there.
fn relative_to(path: &Path, from: &Path) -> Option<String> {
    let absolute = |p: &Path| std::fs::canonicalize(p).or_else(|_| std::path::absolute(p)).ok();
    pathdiff::diff_paths(absolute(path)?, absolute(from)?).map(|p| p.display().to_string())
}

impl PreparedRun {
    /// Optimiser steps in one epoch.
    pub fn steps_per_epoch(&self) -> usize {
        crate::model::train::data::steps_per_epoch(&self.config, &self.objects) as usize
    }

    /// Trains to the configured epochs, checkpointing into `out` after each, reporting every
    /// step and every epoch's validation loss to `observer`.
    pub fn train(mut self, out: &Path, observer: &mut dyn TrainObserver) -> Result<TrainReport> {
        let observer = std::cell::RefCell::new(observer);
        self.trainer.train(
            &self.objects,
            out,
            &mut |step, loss| observer.borrow_mut().step(step, loss),
            &mut |epoch, validation| observer.borrow_mut().epoch(epoch, validation),
        )
    }
}
