//! Table I's configuration and the artifacts it builds for one object (asset, grasp table,
//! training set, model), through the content-keyed cache of `ngdf::pipeline`: shared by the
//! `table1` program and the `table2` program, which plans with Table I's models.

use std::path::PathBuf;

use ngdf::dataset::{TrainingSet, TrainingSetSpec, ViewOptions};
use ngdf::grasps::{CandidateOptions, GraspTable, Positives};
use ngdf::model::adam::AdamParams;
use ngdf::model::checkpoint::{LrSchedule, TrainConfig};
use ngdf::model::ngdf::NgdfConfig;
use ngdf::objects::Family;
use ngdf::objects::asset::ObjectAsset;
use ngdf::pipeline;
use serde::{Deserialize, Serialize};

/// The experiment's parameters.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// Seed of every random choice.
    pub seed: u64,
    /// Results folder.
    pub out: PathBuf,
    /// Artifact cache folder.
    pub cache: PathBuf,
    /// Families.
    pub families: Vec<Family>,
    /// The objects of each family: these seeds of it.
    pub object_seeds: Vec<u64>,
    /// The training seeds (network initialisation and sample order) of each model; the
    /// candidates and training sets keep `seed`. Absent: `[seed]`.
    #[serde(default)]
    pub train_seeds: Vec<u64>,
    /// Grasp candidates per object.
    pub candidates: usize,
    /// Training queries per object.
    pub queries: usize,
    /// Training views per object.
    pub views: usize,
    /// Share of the training queries drawn near positives (0: PROTOCOL.md's uniform ball).
    pub near_fraction: f64,
    /// Epochs, and samples per epoch.
    pub epochs: usize,
    pub epoch_samples: usize,
    /// Batch and learning rate, decayed by half a cosine to `lr * lr_final_fraction` (1: constant).
    pub batch: usize,
    pub lr: f64,
    pub lr_final_fraction: f64,
    /// Steps of linear learning-rate warm-up (0 if absent).
    #[serde(default)]
    pub warmup_steps: u64,
    /// Network size.
    pub layers: usize,
    pub hidden: usize,
    /// Level-set queries and steps.
    pub eval_queries: usize,
    pub levelset_steps: usize,
}

/// What Table I builds for one object and one choice of positives.
pub struct Artifacts {
    /// The object.
    pub asset: ObjectAsset,
    /// Its relabelled candidates.
    pub table: GraspTable,
    /// The training set.
    pub set: TrainingSet,
    /// The trained model's folder.
    pub model_dir: PathBuf,
}

impl Config {
    /// The training seeds (`[seed]` when the config gives none).
    pub fn train_seeds(&self) -> Vec<u64> {
        if self.train_seeds.is_empty() { vec![self.seed] } else { self.train_seeds.clone() }
    }
}

/// Object `object_seed` of `family` and its model trained on `positives` with `train_seed`,
/// built or read from the cache.
pub fn artifacts(
    config: &Config,
    family: Family,
    object_seed: u64,
    train_seed: u64,
    positives: Positives,
) -> anyhow::Result<Artifacts> {
    let (asset, _) = pipeline::object(&config.cache, family, object_seed)?;
    let options = CandidateOptions { count: config.candidates, ..CandidateOptions::default() };
    let (table, _) = pipeline::grasps(&config.cache, &asset, &options, config.seed, &mut |_, _| {})?;
    let spec = TrainingSetSpec {
        queries: config.queries,
        positives,
        views: ViewOptions { views: config.views, ..ViewOptions::default() },
        eval_queries: config.eval_queries.max(1),
        seed: config.seed,
        near_fraction: config.near_fraction,
        ..TrainingSetSpec::default()
    };
    let (set, set_dir) = pipeline::dataset(&config.cache, &asset, &table, &spec, &mut |_, _| {})?;
    let arch = NgdfConfig { layers: config.layers, hidden: config.hidden, latent_dim: 768 };
    let train = TrainConfig {
        epochs: config.epochs,
        epoch_samples: Some(config.epoch_samples),
        batch: config.batch,
        adam: AdamParams { lr: config.lr, ..AdamParams::default() },
        schedule: if config.lr_final_fraction < 1.0 {
            LrSchedule::Cosine { final_fraction: config.lr_final_fraction }
        } else {
            LrSchedule::Constant
        },
        warmup_steps: config.warmup_steps,
        seed: train_seed,
        ..TrainConfig::default()
    };
    let model_dir =
        pipeline::single_object_model(&config.cache, &set, &set_dir, arch, &train, &mut |_, _| {})?;
    Ok(Artifacts { asset, table, set, model_dir })
}
