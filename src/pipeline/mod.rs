//! The pipeline's stages with a cache: each stage writes its artifact into a folder named by a
//! hash of everything that decides it (its inputs' hashes and its parameters), and a folder that
//! is already complete is read instead of rebuilt. A folder without its manifest is absent
//! (built, or resumed where its stage resumes); one with a manifest that does not load (a file
//! edited or half-written, another version's format) is an error naming the file, never
//! rebuilt over. The demo and the experiment programs compose these; any stage can still be run
//! alone from the CLI.

pub mod demo;
pub mod recipe;
pub mod shape_field;
pub mod table1;

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::dataset::{TrainingSet, TrainingSetOptions, ViewOptions};
use crate::grasps::Positives;
use crate::grasps::{
    CandidateOptions, GraspOrigin, GraspTable, RelabelOutcome, RunOptions, ShakeOptions, relabel,
    sample_candidates,
};
use crate::io::{Artifact, sha256_hex};
use crate::model::net::ngdf::{NgdfConfig, PoseInput};
use crate::model::optim::AdamOptions;
use crate::model::optim::LrSchedule;
use crate::model::train::config::TrainOptions;
use crate::model::train::run::{CONSTANT_LATENT_CHANNELS, Start, TrainingRun};
use crate::objects::asset::ObjectAsset;
use crate::objects::{DEFAULT_CELL_M, Family};
use crate::{Error, Result};

/// A training set's settings as the experiment and job configs write them; the rest of the
/// [`TrainingSetOptions`] at its defaults.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DatasetOptions {
    /// Training queries.
    pub queries: usize,
    /// Training views.
    pub views: usize,
    /// Share of the queries drawn near positives (0: docs/protocol.md's uniform ball).
    #[serde(default)]
    pub near_fraction: f64,
    /// Held-out evaluation queries.
    pub eval_queries: usize,
    /// The margin (m) by which a positive's open hand must clear the object to be trained on
    /// ([`TrainingSetOptions::clearance_m`]; 0 if absent: every positive).
    #[serde(default, skip_serializing_if = "crate::io::is_zero")]
    pub clearance_m: f64,
}

impl DatasetOptions {
    /// The training set of one choice of positives, seeded by `seed`.
    pub fn training_set_options(&self, seed: u64, positives: Positives) -> TrainingSetOptions {
        TrainingSetOptions {
            queries: self.queries,
            positives,
            views: ViewOptions { views: self.views, ..ViewOptions::default() },
            eval_queries: self.eval_queries,
            seed,
            near_fraction: self.near_fraction,
            clearance_m: self.clearance_m,
            ..TrainingSetOptions::default()
        }
    }
}

/// A single-object field's network and training as the experiment and job configs write them;
/// the rest of the [`TrainOptions`] at its defaults.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelOptions {
    /// Network size.
    pub layers: usize,
    /// Width of its hidden layers.
    pub hidden: usize,
    /// Epochs.
    pub epochs: usize,
    /// Samples per epoch.
    pub epoch_samples: usize,
    /// Batch.
    pub batch: usize,
    /// Learning rate, decayed by half a cosine to `lr * lr_final_fraction` (1: constant).
    pub lr: f64,
    /// See `lr`.
    pub lr_final_fraction: f64,
    /// Steps of linear learning-rate warm-up.
    #[serde(default)]
    pub warmup_steps: u64,
    /// How the network sees a pose (absent: the quaternion, which leaves the content keys of
    /// configs written before the choice unchanged).
    #[serde(default, skip_serializing_if = "PoseInput::is_quaternion")]
    pub pose_input: PoseInput,
}

impl ModelOptions {
    /// The network (constant latent).
    pub fn arch(&self) -> NgdfConfig {
        NgdfConfig {
            layers: self.layers,
            hidden: self.hidden,
            latent_dim: 3 * CONSTANT_LATENT_CHANNELS,
            input: self.pose_input,
        }
    }

    /// The training of one seed.
    pub fn train_options(&self, train_seed: u64) -> TrainOptions {
        TrainOptions {
            epochs: self.epochs,
            epoch_samples: Some(self.epoch_samples),
            batch: self.batch,
            adam: AdamOptions { lr: self.lr, ..AdamOptions::default() },
            schedule: if self.lr_final_fraction < 1.0 {
                LrSchedule::Cosine { final_fraction: self.lr_final_fraction }
            } else {
                LrSchedule::Constant
            },
            warmup_steps: self.warmup_steps,
            seed: train_seed,
            ..TrainOptions::default()
        }
    }

    /// Every field checked for the training seeds `seeds` (the error names the field).
    pub fn check(&self, seeds: &[u64]) -> Result<()> {
        let bad = |field: &str, why: String| Err(Error::invalid(format!("field `{field}`"), why));
        if !(self.lr_final_fraction > 0.0 && self.lr_final_fraction <= 1.0) {
            return bad(
                "lr_final_fraction",
                format!("{} is not in (0, 1] (1: a constant rate)", self.lr_final_fraction),
            );
        }
        self.arch().check()?;
        for &seed in seeds {
            self.train_options(seed).check()?;
        }
        let steps = (self.epochs * self.epoch_samples.div_ceil(self.batch.max(1))) as u64;
        if self.warmup_steps > steps {
            return bad(
                "warmup_steps",
                format!(
                    "{} is longer than the run's {steps} steps: the rate would never reach lr",
                    self.warmup_steps
                ),
            );
        }
        Ok(())
    }
}

/// A long stage's progress as lines, at most one every 30 s: the time so far and the time left
/// at the pace since the first step seen (a resumed run's first step is where it took up).
pub(crate) struct ProgressLines {
    began: std::time::Instant,
    last: std::time::Instant,
    /// The first step reported and when: the pace runs from it, so that the setup before the
    /// first step (reading and encoding the training sets) is not taken for the steps' pace.
    first: Option<(u64, std::time::Instant)>,
}

impl ProgressLines {
    pub(crate) fn new() -> Self {
        let now = std::time::Instant::now();
        ProgressLines { began: now, last: now, first: None }
    }

    /// At `step` of `total`: `(seconds so far, seconds left at the pace since the first step
    /// reported)` once 30 s have passed since the last line and a step since the first, else
    /// `None`.
    pub(crate) fn due(&mut self, step: u64, total: u64) -> Option<(f64, f64)> {
        let (from, at) = *self.first.get_or_insert((step, std::time::Instant::now()));
        if self.last.elapsed().as_secs() < 30 || step <= from {
            return None;
        }
        self.last = std::time::Instant::now();
        let pace = at.elapsed().as_secs_f64() / (step - from) as f64;
        Some((self.seconds(), pace * total.saturating_sub(step) as f64))
    }

    /// Seconds since it began.
    pub(crate) fn seconds(&self) -> f64 {
        self.began.elapsed().as_secs_f64()
    }
}

/// A short content key of a stage's inputs.
pub fn key<T: Serialize>(inputs: &T) -> Result<String> {
    let json = serde_json::to_vec(inputs).map_err(Error::json("stage inputs"))?;
    Ok(sha256_hex(&json)[..12].to_string())
}

/// The folder of a stage's artifact under `root`.
fn folder(root: &Path, stage: &str, name: &str, key: &str) -> PathBuf {
    root.join(stage).join(format!("{name}_{key}"))
}

/// The folder [`object`] keeps family member `family` `seed` in under `root`.
pub fn object_dir(root: &Path, family: Family, seed: u64) -> Result<PathBuf> {
    let inputs = (family.to_string(), seed, DEFAULT_CELL_M, crate::VERSION);
    Ok(folder(root, "objects", &format!("{family}_{seed}"), &key(&inputs)?))
}

/// The folder [`imported_object`] keeps object `name` in under `root`, for a file of hash
/// `file_sha256`.
pub fn imported_object_dir(
    root: &Path,
    name: &str,
    file_sha256: &str,
    options: &crate::objects::import::ImportOptions,
    physics: &crate::objects::mjcf::ObjectPhysics,
) -> Result<PathBuf> {
    // The decomposition's fit rule is an input: an object imported before it may hold parts
    // that fill its cavities (crate::objects::decompose::FIT_BOUND_M).
    let fit = (crate::objects::decompose::FIT_BOUND_M, crate::objects::decompose::REFINED);
    Ok(folder(root, "objects", name, &key(&(file_sha256, options, physics, crate::VERSION, fit))?))
}

/// The folder [`grasps`] keeps the candidates of the object of manifest `asset` in under `root`.
pub fn grasps_dir(
    root: &Path,
    asset: &crate::objects::asset::AssetManifest,
    options: &CandidateOptions,
    seed: u64,
) -> Result<PathBuf> {
    let inputs = (&asset.mesh_sha256, options, seed, ShakeOptions::default());
    // The parts are what the trials collide: a decomposition redone for its fit keys its own
    // table. The others (the default, or it at a retried resolution) keep the keys written
    // before the decomposition was part of them, and [`grasps`] refuses a table of other parts.
    let decomposition = &asset.decomposition.0;
    let key = if decomposition.is_refit() { key(&(inputs, decomposition))? } else { key(&inputs)? };
    Ok(folder(root, "grasps", &asset.name, &key))
}

/// The folder [`dataset`] keeps object `name`'s training set of the table of manifest `table`
/// in under `root`. The camera convention is part of the key: a set rendered under another one
/// holds other clouds for the same inputs, and must not be reused.
pub fn dataset_dir(
    root: &Path,
    name: &str,
    table: &crate::grasps::table::GraspManifest,
    spec: &TrainingSetOptions,
) -> Result<PathBuf> {
    let inputs = (&table.table_sha256, spec, crate::perception::camera::CAMERA_CONVENTION);
    Ok(folder(root, "datasets", name, &key(&inputs)?))
}

/// The training run of a single-object field.
fn single_object_run(arch: NgdfConfig, config: &TrainOptions) -> TrainingRun {
    TrainingRun {
        encoder: None,
        layers: arch.layers,
        hidden: arch.hidden,
        pose_input: arch.input,
        config: *config,
    }
}

/// The folder [`single_object_model`] keeps object `name`'s field in under `root`, trained on
/// the set of manifest hash `set_sha256` with `arch` and `config`.
pub fn single_object_model_dir(
    root: &Path,
    name: &str,
    set_sha256: &str,
    arch: NgdfConfig,
    config: &TrainOptions,
) -> Result<PathBuf> {
    let run = single_object_run(arch, config);
    Ok(folder(root, "models", name, &key(&(set_sha256, arch, run.config()))?))
}

/// A family member's asset (cached under `root/objects`).
pub fn object(root: &Path, family: Family, seed: u64) -> Result<(ObjectAsset, PathBuf)> {
    let name = format!("{family}_{seed}");
    let dir = object_dir(root, family, seed)?;
    if let Some(a) = ObjectAsset::load_if_present(&dir)? {
        return Ok((a, dir));
    }
    let asset = ObjectAsset::from_family(&name, family.sample(seed), seed, DEFAULT_CELL_M)?;
    asset.save(&dir)?;
    // Every run works on the asset as stored. The mesh is written in f32: a first run that kept
    // the f64 mesh it built simulated another object than its reruns, and borderline shaking
    // trials came out differently (the demo's level set: 6 of 20 held, then 7 of 20).
    Ok((ObjectAsset::load(&dir)?, dir))
}

/// An imported mesh's asset (cached under `root/objects`, keyed by the file's bytes, the import
/// settings and the physics), as `ngdf object import` makes it.
pub fn imported_object(
    root: &Path,
    name: &str,
    file: &Path,
    options: &crate::objects::import::ImportOptions,
    physics: &crate::objects::mjcf::ObjectPhysics,
) -> Result<(ObjectAsset, PathBuf)> {
    let dir = imported_object_dir(root, name, &crate::io::file_sha256(file)?, options, physics)?;
    if let Some(a) = ObjectAsset::load_if_present(&dir)? {
        return Ok((a, dir));
    }
    let asset = ObjectAsset::from_file(name, file, *options, *physics)?;
    asset.save(&dir)?;
    Ok((ObjectAsset::load(&dir)?, dir))
}

/// The object's relabelled candidates (cached under `root/grasps`; a killed run resumes).
pub fn grasps(
    root: &Path,
    asset: &ObjectAsset,
    options: &CandidateOptions,
    seed: u64,
    on_chunk: &mut dyn FnMut(usize, usize),
) -> Result<(GraspTable, PathBuf)> {
    let shake = ShakeOptions::default();
    let dir = grasps_dir(root, &asset.manifest, options, seed)?;
    if let Some(t) = GraspTable::load_if_present(&dir)? {
        let (held, now) = (&t.manifest.object_parts_sha256, &asset.manifest.parts_sha256);
        // Manifests written before the parts' hashes were recorded hold none to compare.
        if !held.is_empty() && !now.is_empty() && held != now {
            return Err(Error::invalid(
                format!("grasp table folder {}", dir.display()),
                format!(
                    "was labelled on other convex parts of {} than the object's now; remove it to relabel",
                    asset.manifest.name
                ),
            ));
        }
        return Ok((t, dir));
    }
    let candidates = sample_candidates(asset, options, seed)?;
    let origin = GraspOrigin::Sampled { seed, options: *options };
    match relabel(asset, &candidates, origin, shake, &dir, &RunOptions::default(), on_chunk)? {
        // As the object: what later stages get is what was written.
        RelabelOutcome::Complete(_) => Ok((GraspTable::load(&dir)?, dir)),
        RelabelOutcome::Stopped { .. } => Err(Error::invalid("relabelling", "stopped before the end")),
    }
}

/// The training set of a grasp table (cached under `root/datasets`; resumes).
pub fn dataset(
    root: &Path,
    asset: &ObjectAsset,
    table: &GraspTable,
    spec: &TrainingSetOptions,
    on_file: &mut dyn FnMut(usize, usize),
) -> Result<(TrainingSet, PathBuf)> {
    let dir = dataset_dir(root, &asset.manifest.name, &table.manifest, spec)?;
    if let Some(set) = TrainingSet::load_if_present(&dir)? {
        return Ok((set, dir));
    }
    TrainingSet::build(asset, table, spec, &dir, on_file)?;
    Ok((TrainingSet::load(&dir)?, dir))
}

/// A single-object NGDF (constant latent) trained on a training set (cached under
/// `root/models`; an interrupted run resumes from its last epoch). `arch.latent_dim` must be
/// the constant latent's (3 x [`CONSTANT_LATENT_CHANNELS`]).
pub fn single_object_model(
    root: &Path,
    set: &TrainingSet,
    set_dir: &Path,
    arch: NgdfConfig,
    config: &TrainOptions,
    on_step: &mut dyn FnMut(u64, f64),
) -> Result<PathBuf> {
    if arch.latent_dim != 3 * CONSTANT_LATENT_CHANNELS {
        return Err(Error::invalid(
            "single-object model",
            format!(
                "latent_dim {} is not the constant latent's {}",
                arch.latent_dim,
                3 * CONSTANT_LATENT_CHANNELS
            ),
        ));
    }
    let run = single_object_run(arch, config);
    let dir = single_object_model_dir(root, &set.manifest.object, &set.manifest_sha256, arch, config)?;
    let prepared = run.prepare(&[(set_dir, set)], &dir, Start::ResumeOrNew)?;
    prepared.train(&dir, &mut crate::model::train::run::OnStep(on_step))?;
    Ok(dir)
}

/// An NGDF over several objects' training sets, conditioned on the latents of `run`'s
/// pretrained encoder (cached under `root/models/NAME_KEY`, the key over the sets' manifests,
/// the encoder's tensors, the network and the training; an interrupted run resumes). With an
/// encoder the run turns 70 % of its samples by a random rotation ([`TrainingRun::config`]).
pub fn shape_model(
    root: &Path,
    name: &str,
    sets: &[(&Path, &TrainingSet)],
    run: &TrainingRun,
    on_step: &mut dyn FnMut(u64, f64),
) -> Result<PathBuf> {
    let encoder = run
        .encoder
        .as_ref()
        .ok_or_else(|| Error::invalid("shape-conditioned model", "the training run names no encoder"))?;
    let report: crate::model::pretrain::artifact::PretrainReport =
        crate::io::artifact::read_manifest(encoder)?;
    let hashes: Vec<&str> = sets.iter().map(|(_, s)| s.manifest_sha256.as_str()).collect();
    let dir = folder(root, "models", name, &shape_model_key(&hashes, &report.sha256, run)?);
    let prepared = run.prepare(sets, &dir, Start::ResumeOrNew)?;
    prepared.train(&dir, &mut crate::model::train::run::OnStep(on_step))?;
    Ok(dir)
}

/// The cache key of a shape-conditioned model: its training sets, encoder and run; the pose input
/// only where it is not the quaternion (so a model cached before the choice keeps its key).
fn shape_model_key(hashes: &[&str], encoder_sha256: &str, run: &TrainingRun) -> Result<String> {
    let inputs = (hashes, encoder_sha256, run.layers, run.hidden, run.config());
    if run.pose_input.is_quaternion() { key(&inputs) } else { key(&(inputs, run.pose_input)) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_shape_models_key_names_its_pose_input_and_keeps_the_quaternions_old_key() {
        let run = |pose_input| TrainingRun {
            encoder: Some("enc".into()),
            layers: 2,
            hidden: 8,
            pose_input,
            config: TrainOptions::default(),
        };
        let hashes = ["a", "b"];
        let q = run(PoseInput::Quaternion);
        // The key the models cached before the pose input was a choice were stored under.
        let old = key(&(&hashes[..], "e", q.layers, q.hidden, q.config())).unwrap();
        assert_eq!(shape_model_key(&hashes, "e", &q).unwrap(), old);
        let keys: Vec<String> = [PoseInput::Quaternion, PoseInput::ControlPoints, PoseInput::LatentFrame]
            .into_iter()
            .map(|p| shape_model_key(&hashes, "e", &run(p)).unwrap())
            .collect();
        assert!(keys[0] != keys[1] && keys[1] != keys[2] && keys[0] != keys[2], "{keys:?}");
    }

    #[test]
    fn the_object_stage_gives_the_same_asset_when_it_builds_and_when_it_reads() {
        let root = std::env::temp_dir().join(format!("ngdf-pipeline-object-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let (built, dir) = object(&root, Family::Bowl, 3).unwrap();
        let (read, again) = object(&root, Family::Bowl, 3).unwrap();
        assert_eq!(dir, again);
        assert_eq!(built.mesh.vertices, read.mesh.vertices, "the first run must see the stored mesh");
        assert_eq!(built.parts.len(), read.parts.len());
        for (a, b) in built.parts.iter().zip(&read.parts) {
            assert_eq!(a.vertices, b.vertices);
        }
        // A finished folder that no longer matches its manifest is an error naming the file,
        // not silently built over.
        std::fs::write(dir.join("part_000.obj"), b"v 0 0 0\n").unwrap();
        let e = object(&root, Family::Bowl, 3).unwrap_err().to_string();
        assert!(e.contains("part_000.obj") && e.contains("parts_sha256"), "{e}");
        std::fs::remove_dir_all(&root).unwrap();
    }
}
