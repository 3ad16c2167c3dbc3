//! Table I's configuration and the artifacts it builds for one object (asset, grasp table,
//! training set, model), through the content-keyed cache of [`crate::pipeline`]: read by the
//! `table1` program, the `table2` and `intra_category` programs (which start from Table I's
//! settings), and `ngdf jobs plan --table1` (which runs its stages as shards on a cluster).

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use super::{DatasetOptions, ModelOptions};
use crate::dataset::{TrainingSet, TrainingSetOptions};
use crate::eval::LevelSetOptions;
use crate::grasps::{CandidateOptions, GraspTable, Positives};
use crate::model::net::ngdf::{NgdfConfig, PoseInput};
use crate::model::train::config::TrainOptions;
use crate::objects::Family;
use crate::objects::asset::ObjectAsset;
use crate::pipeline;

/// The experiment's parameters.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Table1Config {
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
    /// The positives each object's models learn from, each its own model (absent: filtered and
    /// all, the paper's two rows).
    #[serde(default = "both_positives")]
    pub positives: Vec<Positives>,
    /// Grasp candidates per object.
    pub candidates: usize,
    /// Training queries per object.
    pub queries: usize,
    /// Training views per object.
    pub views: usize,
    /// Share of the training queries drawn near positives (0: docs/protocol.md's uniform ball).
    pub near_fraction: f64,
    /// Train only on positives whose open hand clears the object by this margin (m) on every
    /// side (0 if absent: every positive, as the paper).
    #[serde(default, skip_serializing_if = "crate::io::is_zero")]
    pub clearance_m: f64,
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
    /// How the network sees a pose: `quaternion` (the original's 7 numbers; the default) or
    /// `control_points` (its five control points).
    #[serde(default, skip_serializing_if = "PoseInput::is_quaternion")]
    pub pose_input: PoseInput,
    /// Level-set queries and steps.
    pub eval_queries: usize,
    pub levelset_steps: usize,
}

fn both_positives() -> Vec<Positives> {
    vec![Positives::Filtered, Positives::All]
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

impl Table1Config {
    /// Reads and checks a Table I config from TOML text (`what` names it in errors).
    pub fn from_toml(text: &str, what: &str) -> crate::Result<Self> {
        let config: Table1Config = crate::io::parse_toml(text, &format!("Table I config {what}"))?;
        config.check().map_err(|e| crate::Error::invalid(format!("Table I config {what}"), e.to_string()))?;
        Ok(config)
    }

    /// The training seeds (`[seed]` when the config gives none).
    pub fn train_seeds(&self) -> Vec<u64> {
        if self.train_seeds.is_empty() { vec![self.seed] } else { self.train_seeds.clone() }
    }

    /// The candidate sampler's settings.
    pub fn candidate_options(&self) -> CandidateOptions {
        CandidateOptions { count: self.candidates, ..CandidateOptions::default() }
    }

    /// The training-set settings.
    pub fn dataset_options(&self) -> DatasetOptions {
        DatasetOptions {
            queries: self.queries,
            views: self.views,
            near_fraction: self.near_fraction,
            eval_queries: self.eval_queries,
            clearance_m: self.clearance_m,
        }
    }

    /// The network and its training.
    pub fn model_options(&self) -> ModelOptions {
        ModelOptions {
            layers: self.layers,
            hidden: self.hidden,
            epochs: self.epochs,
            epoch_samples: self.epoch_samples,
            batch: self.batch,
            lr: self.lr,
            lr_final_fraction: self.lr_final_fraction,
            warmup_steps: self.warmup_steps,
            pose_input: self.pose_input,
        }
    }

    /// The training set of one choice of positives.
    pub fn training_set_options(&self, positives: Positives) -> TrainingSetOptions {
        self.dataset_options().training_set_options(self.seed, positives)
    }

    /// The network.
    pub fn arch(&self) -> NgdfConfig {
        self.model_options().arch()
    }

    /// The training of one seed.
    pub fn train_options(&self, train_seed: u64) -> TrainOptions {
        self.model_options().train_options(train_seed)
    }

    /// The level-set evaluation.
    pub fn levelset_options(&self) -> LevelSetOptions {
        LevelSetOptions { steps: self.levelset_steps, ..LevelSetOptions::default() }
    }

    /// Every field checked against its domain before any work: the error names the field, the
    /// value and the allowed range (through the library's own checks of what it builds).
    pub fn check(&self) -> crate::Result<()> {
        let bad = |field: &str, why: String| Err(crate::Error::invalid(format!("field `{field}`"), why));
        if self.families.is_empty() {
            return bad("families", "lists no family".into());
        }
        if let Some(f) = self.families.iter().find(|f| f.category() != **f) {
            return bad(
                "families",
                format!("lists {f}: Table I is the paper's families (bottle, bowl, mug)"),
            );
        }
        if self.object_seeds.is_empty() {
            return bad("object_seeds", "lists no object".into());
        }
        if self.eval_queries == 0 {
            return bad("eval_queries", "0 is not at least 1: the level set would measure nothing".into());
        }
        if self.pose_input == PoseInput::LatentFrame {
            return bad(
                "pose_input",
                "latent_frame needs a shape encoder; Table I's single-object models have a constant latent"
                    .into(),
            );
        }
        self.candidate_options().check()?;
        if self.positives.is_empty() {
            return bad("positives", "is empty: no model would be trained".into());
        }
        for (i, positives) in self.positives.iter().enumerate() {
            if self.positives[..i].contains(positives) {
                return bad("positives", format!("names {positives:?} twice"));
            }
            self.training_set_options(*positives).check()?;
        }
        self.model_options().check(&self.train_seeds())?;
        self.levelset_options().check()
    }
}

/// Object `object_seed` of `family` and its model trained on `positives` with `train_seed`,
/// built or read from the cache.
pub fn artifacts(
    config: &Table1Config,
    family: Family,
    object_seed: u64,
    train_seed: u64,
    positives: Positives,
) -> crate::Result<Artifacts> {
    artifacts_saying(config, family, object_seed, train_seed, positives, &mut |_| {})
}

/// What a Table I model is trained from: the object, its relabelled candidates and the training
/// set (with its folder).
pub struct Inputs {
    /// The object.
    pub asset: ObjectAsset,
    /// Its relabelled candidates.
    pub table: GraspTable,
    /// The training set.
    pub set: TrainingSet,
    /// The training set's folder.
    pub set_dir: PathBuf,
}

/// [`artifacts`], saying on `on_line` what it builds: at most a line every 30 s while it shakes,
/// writes the training set and trains (the count, the time and the time left), and one when ready.
pub fn artifacts_saying(
    config: &Table1Config,
    family: Family,
    object_seed: u64,
    train_seed: u64,
    positives: Positives,
    on_line: &mut dyn FnMut(String),
) -> crate::Result<Artifacts> {
    let began = std::time::Instant::now();
    let Inputs { asset, table, set, set_dir } =
        inputs_saying(config, family, object_seed, positives, on_line)?;
    let name = asset.manifest.name.clone();
    let train = config.train_options(train_seed);
    let total = train.steps(set.queries.len());
    let mut lines = super::ProgressLines::new();
    let model_dir = pipeline::single_object_model(
        &config.cache,
        &set,
        &set_dir,
        config.arch(),
        &train,
        &mut |step, _| {
            if let Some((_, left)) = lines.due(step, total) {
                on_line(format!(
                    "{name}: model: step {step}/{total}, {:.0} s, about {left:.0} s left",
                    began.elapsed().as_secs_f64()
                ));
            }
        },
    )?;
    on_line(format!("{name}: Table I's artifacts ready in {:.0} s", began.elapsed().as_secs_f64()));
    Ok(Artifacts { asset, table, set, model_dir })
}

/// Object `object_seed` of `family`, its relabelled candidates and the training set on
/// `positives`, built or read from the cache, without the model (what a run that plans on no
/// Table I model needs), saying on `on_line` what it builds as [`artifacts_saying`] does.
pub fn inputs_saying(
    config: &Table1Config,
    family: Family,
    object_seed: u64,
    positives: Positives,
    on_line: &mut dyn FnMut(String),
) -> crate::Result<Inputs> {
    let (asset, _) = pipeline::object(&config.cache, family, object_seed)?;
    let name = asset.manifest.name.clone();
    let options = config.candidate_options();
    // One clock for the stages; each line says its stage's count and the time left at the pace
    // since that stage's first report.
    let began = std::time::Instant::now();
    let mut say = |lines: &mut super::ProgressLines, what: &str, done: u64, total: u64| {
        if let Some((_, left)) = lines.due(done, total) {
            on_line(format!(
                "{name}: {what} {done}/{total}, {:.0} s, about {left:.0} s left",
                began.elapsed().as_secs_f64()
            ));
        }
    };
    let mut lines = super::ProgressLines::new();
    let (table, _) = pipeline::grasps(&config.cache, &asset, &options, config.seed, &mut |done, total| {
        say(&mut lines, "grasps: shaking, chunk", done as u64, total as u64)
    })?;
    let spec = config.training_set_options(positives);
    let mut lines = super::ProgressLines::new();
    let (set, set_dir) = pipeline::dataset(&config.cache, &asset, &table, &spec, &mut |done, total| {
        say(&mut lines, "training set: file", done as u64, total as u64)
    })?;
    Ok(Inputs { asset, table, set, set_dir })
}
