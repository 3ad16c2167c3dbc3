//! The named recipes of a single-object field, as the CLI's defaults take them: the toolkit's
//! (Table I's settings, `experiments/configs/table1/table1.toml`, which its committed results
//! stand on: clean level-set success 1.00 / 0.95 / 0.91) and the paper's (docs/protocol.md:
//! queries uniform in the ball, no clearance, an 8 x 512 network on the quaternion at a
//! constant 1e-4, batch 20, 20 epochs; at this machine's budget its fields end inside the object
//! almost every time, 0.00-0.04 clean, `experiments/results/table1_protocol.md`).
//! A flag given on the command line replaces its recipe's value.

use serde::{Deserialize, Serialize};

use crate::dataset::{TrainingSetOptions, ViewOptions};
use crate::model::net::ngdf::{NgdfConfig, PoseInput};
use crate::model::optim::{AdamOptions, LrSchedule};
use crate::model::train::config::TrainOptions;
use crate::model::train::run::CONSTANT_LATENT_CHANNELS;

/// A field's recipe.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Recipe {
    /// Table I's: what the toolkit's results stand on.
    #[default]
    Toolkit,
    /// The original's, from its code (docs/protocol.md).
    Paper,
}

/// A training set's settings in a recipe.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DataRecipe {
    /// Query poses.
    pub queries: usize,
    /// Training views.
    pub views: usize,
    /// Share of the queries drawn near training positives.
    pub near_fraction: f64,
    /// Positives kept only when the open hand clears the object by this much (m).
    pub clearance_m: f64,
}

/// A field's network and training in a recipe.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelRecipe {
    /// Hidden layers.
    pub layers: usize,
    /// Their width.
    pub hidden: usize,
    /// How the network sees a pose.
    pub pose_input: PoseInput,
    /// Epochs.
    pub epochs: usize,
    /// Samples an epoch (`None`: one pass over the training set).
    pub epoch_samples: Option<usize>,
    /// Batch size.
    pub batch: usize,
    /// Peak learning rate.
    pub lr: f64,
    /// The cosine's final share of `lr` (`None`: constant).
    pub cosine_to: Option<f64>,
    /// Steps of linear warm-up.
    pub warmup_steps: u64,
}

impl Recipe {
    /// Its name on the command line and in configs.
    pub fn name(self) -> &'static str {
        match self {
            Recipe::Toolkit => "toolkit",
            Recipe::Paper => "paper",
        }
    }

    /// The training set's settings.
    pub fn data(self) -> DataRecipe {
        match self {
            Recipe::Toolkit => {
                DataRecipe { queries: 1_000_000, views: 8, near_fraction: 0.5, clearance_m: 0.003 }
            }
            Recipe::Paper => {
                DataRecipe { queries: 1_000_000, views: 8, near_fraction: 0.0, clearance_m: 0.0 }
            }
        }
    }

    /// The network and its training.
    pub fn model(self) -> ModelRecipe {
        match self {
            Recipe::Toolkit => ModelRecipe {
                layers: 4,
                hidden: 256,
                pose_input: PoseInput::ControlPoints,
                epochs: 4,
                epoch_samples: Some(3_000_000),
                batch: 256,
                lr: 1e-3,
                cosine_to: Some(0.01),
                warmup_steps: 500,
            },
            Recipe::Paper => ModelRecipe {
                layers: 8,
                hidden: 512,
                pose_input: PoseInput::Quaternion,
                epochs: 20,
                epoch_samples: None,
                batch: 20,
                lr: 1e-4,
                cosine_to: None,
                warmup_steps: 0,
            },
        }
    }
}

impl DataRecipe {
    /// A single object's training set of these settings (the rest at
    /// [`TrainingSetOptions::default`]).
    pub fn training_set_options(&self, seed: u64) -> TrainingSetOptions {
        TrainingSetOptions {
            queries: self.queries,
            views: ViewOptions { views: self.views, ..ViewOptions::default() },
            near_fraction: self.near_fraction,
            clearance_m: self.clearance_m,
            seed,
            ..TrainingSetOptions::default()
        }
    }
}

impl ModelRecipe {
    /// The steps of a run over training sets of `set_samples` samples in all (an epoch of
    /// `epoch_samples`, else one pass over the sets).
    pub fn steps(&self, set_samples: usize) -> u64 {
        self.train_options(0).steps(set_samples)
    }

    /// The same recipe with its warm-up at most a tenth of a run of `steps` (a warm-up longer
    /// than the run is refused by the trainer; Table I's 500 steps are far inside its 46 875).
    pub fn with_warmup_within(self, steps: u64) -> Self {
        ModelRecipe { warmup_steps: self.warmup_steps.min(steps / 10), ..self }
    }

    /// The network of a single-object field (a constant latent).
    pub fn network(&self) -> NgdfConfig {
        NgdfConfig {
            layers: self.layers,
            hidden: self.hidden,
            latent_dim: 3 * CONSTANT_LATENT_CHANNELS,
            input: self.pose_input,
        }
    }

    /// The training settings (the rest at [`TrainOptions::default`]).
    pub fn train_options(&self, seed: u64) -> TrainOptions {
        TrainOptions {
            epochs: self.epochs,
            epoch_samples: self.epoch_samples,
            batch: self.batch,
            adam: AdamOptions { lr: self.lr, ..AdamOptions::default() },
            schedule: self
                .cosine_to
                .map_or(LrSchedule::Constant, |final_fraction| LrSchedule::Cosine { final_fraction }),
            warmup_steps: self.warmup_steps,
            seed,
            ..TrainOptions::default()
        }
    }
}
