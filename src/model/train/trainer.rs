//! Training an NGDF on one or many objects: L1 loss on the per-point distances, Adam, each
//! sample a query paired with a random training view of its object, the random-rotation
//! augmentation with its label recomputed, validation each epoch, a checkpoint after every
//! epoch, a Parquet log.
//!
//! The encoder is frozen, so each view's latent is computed once. The augmentation turns cloud,
//! query and grasp together; since the encoder is rotation-equivariant (tested), the turned
//! cloud's latent is the turned latent, and the views are not re-encoded.
//!
//! A query's label is recomputed in the network's frame from the query and its nearest grasp
//! (both moved by the view's object pose and the augmentation): the L1 control-point metric
//! depends on the axes, so a label from the object frame would be wrong in any other.

use std::path::{Path, PathBuf};

use candle_core::{Device, Module, Tensor};
use candle_nn::{VarBuilder, VarMap};
use rand::Rng;

use crate::geometry::grasp::N_CONTROL_POINTS;
use crate::geometry::random::uniform_rotation;
use crate::model::candle_err;
use crate::model::net::init::seeded_init;
use crate::model::net::ngdf::{NgdfConfig, NgdfNet};
use crate::model::net::vn::DTYPE;
use crate::model::optim::Adam;
use crate::model::train::checkpoint::{DataRef, EncoderSpec, NgdfCheckpoint};
use crate::model::train::config::{TrainEngine, TrainOptions};
use crate::model::train::data::*;
use crate::model::train::engine::Engine;
use crate::model::train::fused::FusedNgdf;
pub use crate::model::train::log::{LogRow, read_log};
use crate::model::train::log::{LogWindow, log_frame};
use crate::{Error, Result};

/// What a training run reports.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainReport {
    /// Epochs completed (in all, counting a resumed run's earlier ones).
    pub epochs: usize,
    /// Steps taken in all.
    pub steps: u64,
    /// Validation L1 after each epoch of this run.
    pub val_losses: Vec<f64>,
    /// The log of this run.
    pub log: Vec<LogRow>,
    /// Wall-clock seconds of this run.
    pub seconds: f64,
}

/// A run stops (and is not evaluated) when, after an epoch, its predictions over the validation
/// poses spread less than this share of the labels' spread: the network has collapsed to an
/// output that ignores the pose (the filtered mug of Table I once did, in its first epoch). An
/// undertrained network is not caught: its predictions are wrong, but they vary.
pub const COLLAPSE_SPREAD: f64 = 0.05;

/// The guard looks only at epochs of at least this many steps: a freshly initialised network's
/// predictions spread little too (weight-normalised layers start small), and a run of a few
/// steps (the suite's) has not had the time to leave that.
pub const COLLAPSE_GUARD_MIN_STEPS: u64 = 250;

/// An epoch's validation: the L1 loss, the constant predictor's on the same samples, and the
/// spreads of the labels and of the predictions (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Validation {
    /// Mean L1 (m).
    pub loss: f64,
    /// The best constant predictor's mean L1 (each control point's median label, m).
    pub constant_loss: f64,
    /// Standard deviation of the labels over the samples, mean over control points (m).
    pub label_spread: f64,
    /// The same of the network's predictions (m).
    pub prediction_spread: f64,
}

impl Validation {
    /// Whether the network's output ignores the pose (see [`COLLAPSE_SPREAD`]).
    pub fn collapsed(&self) -> bool {
        self.prediction_spread < COLLAPSE_SPREAD * self.label_spread
    }
}

/// A network, its variables and its optimiser.
pub struct Trainer {
    /// The network.
    pub net: NgdfNet,
    varmap: VarMap,
    engine: Engine,
    checkpoint: NgdfCheckpoint,
    device: Device,
}

impl Trainer {
    /// A fresh network initialised from `config.seed`.
    pub fn new(
        arch: NgdfConfig,
        encoder: EncoderSpec,
        data: Vec<DataRef>,
        config: TrainOptions,
    ) -> Result<Self> {
        config.check()?;
        // Weights, gradients and Adam's two moments (f32), and a batch's activations forward and
        // back; the epoch's sample order (16 bytes a sample).
        let (h, l) = (arch.hidden as f64, arch.layers as f64);
        let weights = (arch.input_dim() as f64 + 5.0) * h + (l - 1.0).max(0.0) * h * h;
        let activations = config.batch as f64 * h * l * 3.0;
        crate::io::check_memory(
            &format!("network of {} layers of {}", arch.layers, arch.hidden),
            (4.0 * weights + activations) * 4.0,
        )?;
        if let Some(n) = config.epoch_samples {
            crate::io::check_memory(&format!("training setting epoch_samples {n}"), n as f64 * 16.0)?;
        }
        if matches!(encoder, EncoderSpec::Constant { .. }) && config.augment_prob > 0.0 {
            // A rotated sample would teach the net a rotated object it cannot tell from the
            // upright one: the field would learn the rotation average of the object's grasps.
            return Err(Error::invalid(
                "training config",
                format!(
                    "augment_prob is {} but the latent is constant, so it cannot carry the rotation; set it to 0 or train with a shape encoder",
                    config.augment_prob
                ),
            ));
        }
        if arch.latent_dim != 3 * encoder.channels() {
            return Err(Error::invalid(
                "NGDF config",
                format!(
                    "latent_dim {} is not 3 x the encoder's {} channels",
                    arch.latent_dim,
                    encoder.channels()
                ),
            ));
        }
        let device = crate::model::default_device()?;
        let varmap = VarMap::new();
        let vb = VarBuilder::from_varmap(&varmap, DTYPE, &device);
        let net = NgdfNet::new(arch, vb)?;
        seeded_init(&varmap, "", config.seed)?;
        let mut config = config;
        if !device.is_cpu() {
            // The fused step is written for the CPU; the checkpoint records what ran.
            config.engine = TrainEngine::Reference;
        }
        let engine = match config.engine {
            TrainEngine::Reference => {
                Engine::Reference(Adam::new(crate::model::named_vars(&varmap), config.adam)?, None)
            }
            TrainEngine::Fused => Engine::Fused(Box::new(FusedNgdf::new(arch, &varmap, config.adam)?)),
        };
        Ok(Trainer {
            net,
            varmap,
            engine,
            checkpoint: NgdfCheckpoint::new(arch, encoder, data, config),
            device,
        })
    }

    /// Resumes from a checkpoint folder: weights, Adam's moments, epoch and step. An error if
    /// the folder was made with another network than `arch`'s layers and width, or with other
    /// settings or data than `config` and `data`.
    pub fn resume(
        dir: impl AsRef<Path>,
        arch: &NgdfConfig,
        data: &[DataRef],
        config: &TrainOptions,
    ) -> Result<Self> {
        let device = crate::model::default_device()?;
        let (ckpt, tensors) = NgdfCheckpoint::load_with_tensors(&dir, &device)?;
        let old = ckpt.architecture;
        if (old.layers, old.hidden) != (arch.layers, arch.hidden) {
            return Err(Error::invalid(
                format!("checkpoint {}", dir.as_ref().display()),
                format!(
                    "is a network of {} layers x {} hidden, not the {} x {} asked for: a resumed run keeps its network (give its layers and hidden, or start a new run)",
                    old.layers, old.hidden, arch.layers, arch.hidden
                ),
            ));
        }
        if old.input != arch.input {
            return Err(Error::invalid(
                format!("checkpoint {}", dir.as_ref().display()),
                format!(
                    "is a network taking the pose as {:?}, not as {:?}: a resumed run keeps its network (give its pose input, or start a new run)",
                    old.input, arch.input
                ),
            ));
        }
        if ckpt.data != data || ckpt.train.seed != config.seed || ckpt.train.batch != config.batch {
            return Err(Error::invalid(
                format!("checkpoint {}", dir.as_ref().display()),
                "was trained on other data or with another seed or batch; start a new run instead",
            ));
        }
        let mut t = Trainer::new(ckpt.architecture, ckpt.encoder.clone(), ckpt.data.clone(), *config)?;
        for (name, var) in crate::model::named_vars(&t.varmap) {
            let value =
                tensors.get(&name).ok_or_else(|| Error::invalid("checkpoint", format!("has no {name}")))?;
            var.set(value).map_err(candle_err(&name))?;
        }
        t.engine.load_state(&tensors)?;
        t.checkpoint.epoch = ckpt.epoch;
        t.checkpoint.step = ckpt.step;
        t.checkpoint.log = ckpt.log.clone();
        t.checkpoint.train.epochs = config.epochs;
        Ok(t)
    }

    /// The views a sample of `object` may be seen in. A constant latent cannot tell views
    /// apart, and each view holds the object in another pose: its samples are all seen in view 0,
    /// the view the level-set evaluation optimises in.
    fn usable_views(&self, object: &TrainObject) -> usize {
        match self.checkpoint.encoder {
            EncoderSpec::Constant { .. } => 1,
            EncoderSpec::Vn { .. } => object.views.len(),
        }
    }

    /// Epochs completed.
    pub fn epoch(&self) -> usize {
        self.checkpoint.epoch
    }

    /// The weights and Adam's state, named.
    pub fn tensors(&self) -> Result<std::collections::HashMap<String, Tensor>> {
        let mut out = self.engine.state()?;
        for (name, var) in crate::model::named_vars(&self.varmap) {
            out.insert(name, var.as_tensor().clone());
        }
        Ok(out)
    }

    fn batch_tensors(&self, input: Vec<f32>, label: Vec<f32>, rows: usize) -> Result<(Tensor, Tensor)> {
        let width = self.net.config().input_dim();
        let x = Tensor::from_vec(input, (rows, width), &self.device).map_err(candle_err("batch input"))?;
        let y = Tensor::from_vec(label, (rows, N_CONTROL_POINTS), &self.device)
            .map_err(candle_err("batch label"))?;
        Ok((x, y))
    }

    /// The L1 loss of a batch (`rows` input rows and labels); the backward pass is
    /// [`Trainer::backward_step`]'s.
    pub fn forward_loss(&mut self, input: Vec<f32>, label: Vec<f32>, rows: usize) -> Result<f64> {
        if let Engine::Fused(f) = &mut self.engine {
            return f.forward_loss(&input, &label, rows);
        }
        let (x, y) = self.batch_tensors(input, label, rows)?;
        let pred = self.net.forward(&x).map_err(candle_err("training forward"))?;
        let loss =
            (pred - y).and_then(|d| d.abs()).and_then(|d| d.mean_all()).map_err(candle_err("L1 loss"))?;
        let value = loss.to_scalar::<f32>().map_err(candle_err("loss value"))? as f64;
        if let Engine::Reference(_, pending) = &mut self.engine {
            *pending = Some(loss);
        }
        Ok(value)
    }

    /// The backward pass of the last [`Trainer::forward_loss`] and one Adam step.
    pub fn backward_step(&mut self) -> Result<()> {
        match &mut self.engine {
            Engine::Fused(f) => f.backward_step(),
            Engine::Reference(adam, pending) => {
                let loss = pending.take().ok_or_else(|| {
                    Error::invalid("train step", "backward_step needs a forward_loss first")
                })?;
                adam.step(&loss.backward().map_err(candle_err("backward pass"))?)
            }
        }
    }

    /// Mean validation L1 over the first `config.val_samples` validation samples of every object
    /// (each in view `i mod views`, view 0 for a constant latent; not augmented).
    pub fn validate(&self, objects: &[TrainObject]) -> Result<f64> {
        Ok(self.validate_against_constant(objects)?.loss)
    }

    /// The validation L1 of [`Trainer::validate`], with what tells a collapsed network: the
    /// spread (standard deviation over the samples, averaged over the control points) of its
    /// predictions and of the labels, and the L1 of the best constant predictor (each control
    /// point's median label).
    pub fn validate_against_constant(&self, objects: &[TrainObject]) -> Result<Validation> {
        let per_object = (self.checkpoint.train.val_samples / objects.len().max(1)).max(1);
        let draws: Vec<Draw> = objects
            .iter()
            .enumerate()
            .flat_map(|(o, obj)| {
                let views = self.usable_views(obj);
                (0..obj.val.len().min(per_object)).map(move |i| Draw {
                    object: o,
                    sample: i,
                    view: i % views,
                    rotation: None,
                    negate_quaternion: false,
                })
            })
            .collect();
        if draws.is_empty() {
            return Err(Error::invalid("validation", "the training sets hold no validation samples"));
        }
        let mut total = 0.0;
        let mut labels: Vec<f32> = Vec::with_capacity(draws.len() * N_CONTROL_POINTS);
        let mut predictions: Vec<f32> = Vec::with_capacity(draws.len() * N_CONTROL_POINTS);
        for chunk in draws.chunks(1024) {
            let (mut input, mut label) = (Vec::new(), Vec::new());
            for d in chunk {
                sample_rows(objects, d, true, self.net.config().input, &mut input, &mut label);
            }
            labels.extend_from_slice(&label);
            let (x, y) = self.batch_tensors(input, label, chunk.len())?;
            let pred = self.net.forward(&x).map_err(candle_err("validation forward"))?;
            predictions.extend(
                pred.flatten_all()
                    .and_then(|p| p.to_vec1::<f32>())
                    .map_err(candle_err("validation output"))?,
            );
            let l1 = (pred - y)
                .and_then(|d| d.abs())
                .and_then(|d| d.sum_all())
                .and_then(|s| s.to_scalar::<f32>())
                .map_err(candle_err("validation loss"))?;
            total += l1 as f64;
        }
        let n = (draws.len() * N_CONTROL_POINTS) as f64;
        let column = |v: &[f32], k: usize| -> Vec<f64> {
            v.iter().skip(k).step_by(N_CONTROL_POINTS).map(|&x| x as f64).collect()
        };
        let spread = |c: &[f64]| {
            let mean = c.iter().sum::<f64>() / c.len() as f64;
            (c.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / c.len() as f64).sqrt()
        };
        let (mut constant, mut label_spread, mut prediction_spread) = (0.0, 0.0, 0.0);
        for k in 0..N_CONTROL_POINTS {
            let mut c = column(&labels, k);
            label_spread += spread(&c) / N_CONTROL_POINTS as f64;
            prediction_spread += spread(&column(&predictions, k)) / N_CONTROL_POINTS as f64;
            c.sort_by(f64::total_cmp);
            let median = c[c.len() / 2];
            constant += c.iter().map(|v| (v - median).abs()).sum::<f64>();
        }
        Ok(Validation { loss: total / n, constant_loss: constant / n, label_spread, prediction_spread })
    }

    /// Trains until `config.epochs` epochs are complete, writing a checkpoint into `out_dir`
    /// after each with its log (`train_log-HASH.parquet`, named in `model.json`). `on_epoch(epoch, val_loss)` reports.
    pub fn train(
        &mut self,
        objects: &[TrainObject],
        out_dir: impl AsRef<Path>,
        on_step: &mut dyn FnMut(u64, f64),
        on_epoch: &mut dyn FnMut(usize, f64),
    ) -> Result<TrainReport> {
        crate::model::flush_subnormals();
        let out_dir: PathBuf = out_dir.as_ref().to_path_buf();
        let _lock = crate::io::FolderLock::acquire(&out_dir)?;
        let config = self.checkpoint.train;
        if objects.is_empty() || objects.iter().any(|o| o.train.is_empty() || o.views.is_empty()) {
            return Err(Error::invalid("training data", "every object needs training samples and views"));
        }
        let start = std::time::Instant::now();
        // A resumed run continues the log of the epochs it keeps.
        let mut log: Vec<LogRow> = if self.checkpoint.epoch > 0 {
            self.checkpoint
                .read_log(&out_dir)?
                .into_iter()
                .filter(|r| r.epoch <= self.checkpoint.epoch)
                .collect()
        } else {
            Vec::new()
        };
        let run_start = log.len();
        let mut val_losses = Vec::new();
        // The first epoch's mean loss (of this run): the divergence check's reference.
        let mut reference: Option<f64> = None;
        let total_steps = steps_per_epoch(&config, objects) * config.epochs as u64;
        if config.warmup_steps > total_steps {
            return Err(Error::invalid(
                "training setting warmup_steps",
                format!(
                    "{} is longer than the run's {total_steps} steps: the rate would never reach lr",
                    config.warmup_steps
                ),
            ));
        }
        while self.checkpoint.epoch < config.epochs {
            let epoch = self.checkpoint.epoch + 1;
            let (order, mut rng) = epoch_order(&config, objects, epoch);
            let mut window = LogWindow::new();
            let mut epoch_loss = (0.0, 0usize);
            for chunk in order.chunks(config.batch) {
                let (input, label) = self.draw_batch(objects, chunk, &mut rng);
                let value = self.train_step(input, label, chunk.len(), epoch, total_steps, reference)?;
                window.add(value, chunk.len());
                epoch_loss = (epoch_loss.0 + value * chunk.len() as f64, epoch_loss.1 + chunk.len());
                on_step(self.engine.steps(), value);
                log.extend(window.take_full(self.engine.steps(), epoch, self.engine.lr()));
            }
            let epoch_mean = epoch_loss.0 / epoch_loss.1.max(1) as f64;
            reference.get_or_insert(epoch_mean);
            let v = self.validate_against_constant(objects)?;
            if steps_per_epoch(&config, objects) >= COLLAPSE_GUARD_MIN_STEPS && v.collapsed() {
                // Not saved: the last checkpoint (if any) stays the last good one.
                return Err(Error::NotLearning {
                    detail: format!(
                        "after epoch {epoch} the network's predictions spread {:.2e} m over the validation poses against the labels' {:.4} m: it answers one value whatever the pose (a collapsed network; its L1 {:.5} m, a constant's {:.5} m); nothing was written for this epoch; try a learning-rate warm-up (warmup_steps, --warmup-steps) or a lower rate",
                        v.prediction_spread, v.label_spread, v.loss, v.constant_loss
                    ),
                });
            }
            let val = v.loss;
            log.push(window.epoch_row(self.engine.steps(), epoch, self.engine.lr(), epoch_mean, val));
            val_losses.push(val);
            self.end_epoch(epoch, &out_dir, &log)?;
            on_epoch(epoch, val);
        }
        Ok(TrainReport {
            epochs: self.checkpoint.epoch,
            steps: self.engine.steps(),
            val_losses,
            log: log.split_off(run_start),
            seconds: start.elapsed().as_secs_f64(),
        })
    }

    /// A batch's network inputs and labels: for each sample of `chunk` a view, the rotation
    /// augmentation and the quaternion's sign, drawn from `rng` in that order.
    fn draw_batch(
        &self,
        objects: &[TrainObject],
        chunk: &[(usize, usize)],
        rng: &mut impl Rng,
    ) -> (Vec<f32>, Vec<f32>) {
        let config = &self.checkpoint.train;
        let (mut input, mut label) = (
            Vec::with_capacity(chunk.len() * self.net.config().input_dim()),
            Vec::with_capacity(chunk.len() * 5),
        );
        for &(o, i) in chunk {
            let d = Draw {
                object: o,
                sample: i,
                view: rng.random_range(0..self.usable_views(&objects[o])),
                rotation: rng.random_bool(config.augment_prob).then(|| uniform_rotation(rng)),
                negate_quaternion: rng.random_bool(0.5),
            };
            sample_rows(objects, &d, false, self.net.config().input, &mut input, &mut label);
        }
        (input, label)
    }

    /// One optimiser step on a batch of `rows` samples: the rate of this step, the batch
    /// checked finite, forward, the loss checked against divergence (`reference`: the first
    /// epoch's mean), backward and update. Returns the batch's loss.
    fn train_step(
        &mut self,
        input: Vec<f32>,
        label: Vec<f32>,
        rows: usize,
        epoch: usize,
        total_steps: u64,
        reference: Option<f64>,
    ) -> Result<f64> {
        let config = self.checkpoint.train;
        let step = self.engine.steps() + 1;
        self.engine.set_lr(config.rate(step, total_steps));
        if let Some(bad) = input.iter().chain(label.iter()).position(|v| !v.is_finite()) {
            return Err(Error::invalid(
                format!("training batch at step {step} (epoch {epoch})"),
                format!(
                    "holds a non-finite value (sample {} of the batch); training stopped, the last good checkpoint (epoch {}) is intact",
                    bad / (input.len() / rows).max(1),
                    self.checkpoint.epoch
                ),
            ));
        }
        let value = self.forward_loss(input, label, rows)?;
        let diverged = reference.is_some_and(|r| value > config.divergence_factor * r);
        if !value.is_finite() || diverged {
            return Err(Error::Diverged {
                detail: format!(
                    "at step {step} (epoch {epoch}) the loss is {value} ({}); training stopped, the last good checkpoint (epoch {}) is intact; try a lower learning rate",
                    if diverged { "above the limit" } else { "not finite" },
                    self.checkpoint.epoch
                ),
            });
        }
        self.backward_step()?;
        Ok(value)
    }

    /// Ends epoch `epoch`: the checkpoint (tensors, then its JSON) and the log written.
    fn end_epoch(&mut self, epoch: usize, out_dir: &Path, log: &[LogRow]) -> Result<()> {
        self.checkpoint.epoch = epoch;
        self.checkpoint.step = self.engine.steps();
        let tensors = self.tensors()?;
        let log = crate::io::parquet_bytes(&mut log_frame(log)?, "training log")?;
        self.checkpoint.save(out_dir, &tensors, Some(&log))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Pose;
    use crate::model::optim::AdamOptions;
    use crate::model::optim::LrSchedule;
    use nalgebra::Vector3;

    /// One object at the origin, a constant latent of 2 channels, grasps around it and queries
    /// in a ball about it, labelled by their nearest grasp.
    fn object() -> TrainObject {
        let mut rng = crate::geometry::random::stream_rng(5, crate::geometry::random::Stream::Main);
        let centre = nalgebra::Point3::origin();
        let grasps: Vec<Pose> =
            (0..8).map(|_| crate::geometry::random::uniform_pose_in_ball(&mut rng, &centre, 0.1)).collect();
        let set = crate::dataset::GraspSet::new(&grasps).unwrap();
        let mut samples = |n: usize| -> Vec<(Pose, u32)> {
            (0..n)
                .map(|_| {
                    let q = crate::geometry::random::uniform_pose_in_ball(&mut rng, &centre, 0.3);
                    (q, set.nearest(&q, crate::dataset::Search::Tree).0 as u32)
                })
                .collect()
        };
        let (train, val) = (samples(4000), samples(300));
        TrainObject {
            data: DataRef {
                path: "synthetic".into(),
                object: "synthetic".into(),
                manifest_sha256: "0".into(),
            },
            views: vec![PreparedView {
                object_pose: Pose::identity(),
                mean: Vector3::zeros(),
                latent: vec![[0.0; 3]; 2],
            }],
            grasps: (0..set.len()).map(|i| *set.pose(i)).collect(),
            train,
            val,
        }
    }

    fn config(lr: f64) -> TrainOptions {
        TrainOptions {
            epochs: 1,
            epoch_samples: Some(4 * COLLAPSE_GUARD_MIN_STEPS as usize),
            batch: 4,
            adam: AdamOptions { lr, ..AdamOptions::default() },
            augment_prob: 0.0,
            val_samples: 300,
            schedule: LrSchedule::Constant,
            engine: TrainEngine::Reference,
            ..TrainOptions::default()
        }
    }

    fn trainer(lr: f64) -> Trainer {
        let arch = NgdfConfig { layers: 2, hidden: 32, latent_dim: 6, ..NgdfConfig::default() };
        Trainer::new(arch, EncoderSpec::Constant { channels: 2 }, vec![], config(lr)).unwrap()
    }

    #[test]
    fn a_network_that_answers_one_value_is_stopped_after_its_epoch_and_nothing_is_written() {
        let objects = vec![object()];
        let dir = std::env::temp_dir().join(format!("ngdf-collapse-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        // The output layer's scale at zero: the output is its bias, whatever the pose; at this
        // rate it stays so through the epoch.
        let mut t = trainer(1e-9);
        for (name, var) in crate::model::named_vars(&t.varmap) {
            if name == "out.weight_g" {
                var.set(&var.as_tensor().zeros_like().unwrap()).unwrap();
            }
        }
        let e = t.train(&objects, &dir, &mut |_, _| {}, &mut |_, _| {}).unwrap_err();
        assert!(matches!(e, Error::NotLearning { .. }), "{e}");
        let text = e.to_string();
        assert!(text.contains("epoch 1") && text.contains("one value"), "{text}");
        assert!(!dir.join("model.json").exists(), "a collapsed epoch must not become the checkpoint");
        // The same network trained at a learning rate learns the pose within the epoch.
        let mut t = trainer(3e-3);
        let v0 = t.validate_against_constant(&objects).unwrap();
        t.train(&objects, &dir, &mut |_, _| {}, &mut |_, _| {}).unwrap();
        let v = t.validate_against_constant(&objects).unwrap();
        assert!(!v.collapsed() && v.loss < v.constant_loss, "{v0:?} -> {v:?}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
