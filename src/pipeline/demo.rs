//! The demo's recipe, once: what `ngdf demo` (and a notebook that follows it) asks of each stage
//! for one object: the candidates, a training set with half its queries near the positives, a
//! 4 x 256 network on a constant latent trained for four epochs with a warm-up and half a cosine.
//! The front end states only the numbers a user may change.

use crate::dataset::{TrainingSetOptions, ViewOptions};
use crate::grasps::CandidateOptions;
use crate::model::net::ngdf::{NgdfConfig, PoseInput};
use crate::model::optim::{AdamOptions, LrSchedule};
use crate::model::train::config::TrainOptions;
use crate::model::train::run::CONSTANT_LATENT_CHANNELS;

/// The numbers of a demo run a user may change (`ngdf demo`'s flags).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DemoRecipe {
    /// Seed of every random choice.
    pub seed: u64,
    /// Grasp candidates.
    pub candidates: usize,
    /// Query poses of the training set.
    pub queries: usize,
    /// Training samples, drawn over four epochs.
    pub samples: usize,
    /// Level-set queries (the training set holds at least 10 evaluation queries).
    pub eval_queries: usize,
    /// Train only on positives whose open hand clears the object by this much (m).
    pub clearance_m: f64,
    /// How the network sees a pose.
    pub pose_input: PoseInput,
}

/// Epochs of the demo's training.
pub const DEMO_EPOCHS: usize = 4;

/// The demo's batch.
pub const DEMO_BATCH: usize = 256;

impl DemoRecipe {
    /// The candidate sampler's settings.
    pub fn candidate_options(&self) -> CandidateOptions {
        CandidateOptions { count: self.candidates, ..CandidateOptions::default() }
    }

    /// The training set: four views, half the queries near the positives (a field trained for a
    /// minute needs them).
    pub fn training_set_options(&self) -> TrainingSetOptions {
        TrainingSetOptions {
            queries: self.queries,
            shard_rows: 100_000,
            eval_queries: self.eval_queries.max(10),
            views: ViewOptions { views: 4, ..ViewOptions::default() },
            seed: self.seed,
            near_fraction: 0.5,
            clearance_m: self.clearance_m,
            ..TrainingSetOptions::default()
        }
    }

    /// The network: 4 x 256 on the constant latent.
    pub fn network(&self) -> NgdfConfig {
        NgdfConfig {
            layers: 4,
            hidden: 256,
            latent_dim: 3 * CONSTANT_LATENT_CHANNELS,
            input: self.pose_input,
        }
    }

    /// The training: Adam at 1e-3 over [`DEMO_EPOCHS`] epochs of batches of [`DEMO_BATCH`],
    /// half a cosine down to 1 %, a warm-up of 200 steps (a network that collapses at the first
    /// steps' full rate never recovers: Table I's mug), or a tenth of a shorter run (a warm-up
    /// never ends in a run shorter than it).
    pub fn train_options(&self) -> TrainOptions {
        TrainOptions {
            epochs: DEMO_EPOCHS,
            epoch_samples: Some(self.samples / DEMO_EPOCHS),
            batch: DEMO_BATCH,
            adam: AdamOptions { lr: 1e-3, ..AdamOptions::default() },
            schedule: LrSchedule::Cosine { final_fraction: 0.01 },
            warmup_steps: 200.min((self.samples / DEMO_BATCH / 10) as u64),
            seed: self.seed,
            ..TrainOptions::default()
        }
    }

    /// Optimiser steps of the training.
    pub fn train_steps(&self) -> u64 {
        (self.samples / DEMO_BATCH) as u64
    }
}
