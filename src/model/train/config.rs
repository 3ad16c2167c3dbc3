//! The settings of a training run: the network's, the optimiser's and the schedule's
//! ([`TrainOptions`], its schedule a `model::optim::LrSchedule`) and the engine that steps it
//! ([`TrainEngine`]). A checkpoint records them; `train::run` decides a run from them.

use serde::{Deserialize, Serialize};

use crate::model::optim::{AdamOptions, LrSchedule};
use crate::{Error, Result};

/// Settings of a training run (everything that decides its result).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrainOptions {
    /// Epochs.
    pub epochs: usize,
    /// Samples drawn per epoch (`None`: every training sample once).
    pub epoch_samples: Option<usize>,
    /// Batch size.
    pub batch: usize,
    /// Adam's settings.
    pub adam: AdamOptions,
    /// Probability of the random-rotation augmentation per sample. Must be 0 with a constant
    /// latent, which cannot turn with the cloud (`Trainer::new` refuses anything else).
    pub augment_prob: f64,
    /// Validation samples evaluated each epoch.
    pub val_samples: usize,
    /// The run stops when a batch loss exceeds this multiple of the first epoch's mean.
    pub divergence_factor: f64,
    /// The seed of every random choice.
    pub seed: u64,
    /// How the learning rate changes over the run.
    #[serde(default)]
    pub schedule: LrSchedule,
    /// Steps over which the rate ramps up linearly from `lr / warmup_steps` (0: none). Left
    /// out of the JSON when 0, so configs from before it keep their cache keys.
    #[serde(default, skip_serializing_if = "crate::io::is_zero")]
    pub warmup_steps: u64,
    /// Which implementation runs the train step. The two agree to f32 rounding (tested), not
    /// bitwise, so the checkpoint records which one made it; a checkpoint from before this
    /// field was made by the reference.
    #[serde(default = "TrainEngine::before_the_choice")]
    pub engine: TrainEngine,
}

/// The most epochs a training run may ask for.
pub const MAX_EPOCHS: u64 = 100_000;
/// The most samples a training run may draw (epochs x epoch samples): 10^10, about 55 hours at
/// the demo's pace.
pub const MAX_TRAINING_SAMPLES: u64 = 10_000_000_000;

impl TrainOptions {
    /// An error naming the first setting outside its domain, with the value and the range.
    pub fn check(&self) -> Result<()> {
        let bad = |name: &str, v: String, range: &str| {
            Err(Error::invalid(format!("training setting {name}"), format!("{v} is not {range}")))
        };
        if self.batch == 0 {
            return bad("batch", self.batch.to_string(), "at least 1");
        }
        if self.epoch_samples == Some(0) {
            return bad("epoch_samples", "0".into(), "at least 1");
        }
        Error::count_within(
            "training setting epochs",
            self.epochs as u64,
            (1, MAX_EPOCHS),
            "Table I trains 20",
        )?;
        if let Some(n) = self.epoch_samples {
            let total = (n as u64).saturating_mul(self.epochs as u64);
            Error::count_within(
                "training setting epochs x epoch_samples",
                total,
                (1, MAX_TRAINING_SAMPLES),
                &format!(
                    "a run of {total} samples is about {:.0} hours at the demo's ~50000 samples/s; Table I's fields see 12M",
                    total as f64 / 50_000.0 / 3600.0
                ),
            )?;
        }
        let a = &self.adam;
        // Adam's step is about lr in every weight: 0 learns nothing, a negative rate climbs the
        // loss, and past 0.1 the steps throw the weights around.
        if a.lr.is_nan() || a.lr <= 0.0 {
            return bad(
                "lr",
                a.lr.to_string(),
                "positive (a negative rate climbs the loss, 0 learns nothing)",
            );
        }
        Error::within(
            "training setting lr",
            a.lr,
            (1e-12, 0.1),
            "",
            "the toolkit trains at 1e-3, the paper at 1e-4",
        )?;
        for (name, b) in [("beta1", a.beta1), ("beta2", a.beta2)] {
            if !(0.0..1.0).contains(&b) {
                return bad(name, b.to_string(), "in [0, 1)");
            }
        }
        if !(a.eps > 0.0 && a.eps.is_finite()) {
            return bad("eps", a.eps.to_string(), "a positive number");
        }
        if !(0.0..=1.0).contains(&self.augment_prob) {
            return bad("augment_prob", self.augment_prob.to_string(), "a probability in [0, 1]");
        }
        if !(self.divergence_factor > 0.0 && self.divergence_factor.is_finite()) {
            return bad("divergence_factor", self.divergence_factor.to_string(), "a positive number");
        }
        if let LrSchedule::Cosine { final_fraction } = self.schedule
            && !(0.0..=1.0).contains(&final_fraction)
        {
            return bad("the cosine's final share", final_fraction.to_string(), "in [0, 1]");
        }
        Ok(())
    }
}

/// The implementation of the train step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TrainEngine {
    /// `model::fused`: the step fused by hand over candle's variables (CPU only; on another
    /// device the trainer runs the reference and records that).
    #[default]
    Fused,
    /// candle's autograd through `NgdfNet` and `model::optim::Adam`.
    Reference,
}

impl TrainEngine {
    fn before_the_choice() -> Self {
        TrainEngine::Reference
    }
}

impl TrainOptions {
    /// The learning rate of step `step` (1-based) of `total`: the schedule times the warm-up.
    pub fn rate(&self, step: u64, total: u64) -> f64 {
        let ramp =
            if self.warmup_steps > 0 { (step as f64 / self.warmup_steps as f64).min(1.0) } else { 1.0 };
        ramp * self.schedule.rate(self.adam.lr, step, total)
    }

    /// Optimiser steps in one epoch over training sets of `set_samples` samples in all (an epoch
    /// of `epoch_samples`, else one pass over the sets).
    pub fn steps_per_epoch(&self, set_samples: usize) -> u64 {
        self.epoch_samples.unwrap_or(set_samples).div_ceil(self.batch.max(1)) as u64
    }

    /// Optimiser steps of the whole run over sets of `set_samples` samples in all.
    pub fn steps(&self, set_samples: usize) -> u64 {
        self.epochs as u64 * self.steps_per_epoch(set_samples)
    }
}

impl Default for TrainOptions {
    fn default() -> Self {
        TrainOptions {
            epochs: 20,
            epoch_samples: None,
            batch: 256,
            adam: AdamOptions::default(),
            augment_prob: 0.7,
            val_samples: 4096,
            divergence_factor: 100.0,
            seed: 0,
            schedule: LrSchedule::Constant,
            warmup_steps: 0,
            engine: TrainEngine::Fused,
        }
    }
}
