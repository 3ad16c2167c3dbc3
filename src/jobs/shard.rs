//! Running one shard, and the local executor.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::{ObjectInput, Plan, Shard, error_path, receipt_path};
use crate::dataset::TrainingSetManifest;
use crate::grasps::GraspTable;
use crate::grasps::table::{GraspManifest, GraspOrigin};
use crate::io::artifact::{manifest_sha256, read_manifest};
use crate::io::{Artifact, Manifest, file_sha256};
use crate::model::train::checkpoint::NgdfCheckpoint;
use crate::objects::asset::{AssetManifest, ObjectSource};
use crate::{Error, Result, pipeline};

/// An artifact a shard made: its folder relative to the store, and its manifest's SHA-256.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ArtifactRef {
    /// The folder, relative to the plan's store.
    pub dir: PathBuf,
    /// The SHA-256 of its manifest file.
    pub manifest_sha256: String,
}

impl ArtifactRef {
    fn of<M: Manifest>(store: &Path, dir: &Path) -> Result<ArtifactRef> {
        let rel = dir.strip_prefix(store).map_err(|_| {
            Error::invalid(
                format!("artifact {}", dir.display()),
                format!("is not inside the store {}", store.display()),
            )
        })?;
        Ok(ArtifactRef { dir: rel.to_path_buf(), manifest_sha256: manifest_sha256::<M>(dir)? })
    }

    /// Verifies the artifact in `store`: its manifest is the one recorded and every file it
    /// names matches its hash. Returns the manifest.
    pub fn verify<M: Manifest>(&self, store: &Path) -> Result<M> {
        let manifest = read_manifest::<M>(&store.join(&self.dir))?;
        self.check_recorded::<M>(store)?;
        Ok(manifest)
    }

    /// That the artifact's manifest in `store` is the one recorded (its files are checked by
    /// whatever reads the artifact: [`ArtifactRef::verify`], or its own `Artifact::load`).
    fn check_recorded<M: Manifest>(&self, store: &Path) -> Result<()> {
        let dir = store.join(&self.dir);
        let actual = manifest_sha256::<M>(&dir)?;
        if actual != self.manifest_sha256 {
            return Err(Error::stale(
                format!("{} {}", M::KIND, dir.display()),
                format!(
                    "its manifest is not the one the receipt records ({actual} against {})",
                    self.manifest_sha256
                ),
            ));
        }
        Ok(())
    }
}

/// What a finished shard made, written last (atomically) as `shards/shard-K.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Receipt {
    /// The shard's index.
    pub index: usize,
    /// Its object's name.
    pub name: String,
    /// The shard's key in the plan it ran under.
    pub key: String,
    /// The object asset.
    pub object: ArtifactRef,
    /// The relabelled candidates.
    pub grasps: ArtifactRef,
    /// Trials run (candidates) and how many held.
    pub trials: usize,
    /// Candidates that held in the trial.
    pub held: usize,
    /// The training sets, one per choice of positives in the config's order.
    pub datasets: Vec<ArtifactRef>,
    /// The trained fields: for each training set in turn, one per training seed.
    #[serde(default)]
    pub models: Vec<ModelRef>,
}

/// A trained field a shard made: its folder relative to the store and the SHA-256 of its
/// weights. (Its `model.json` names the training set's path, which differs from one store to
/// another; the weights do not, and they are what a merge compares.)
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ModelRef {
    /// The folder, relative to the plan's store.
    pub dir: PathBuf,
    /// The SHA-256 of its tensors file (weights and Adam's moments).
    pub tensors_sha256: String,
}

impl ModelRef {
    fn of(store: &Path, dir: &Path) -> Result<ModelRef> {
        let rel = dir.strip_prefix(store).map_err(|_| {
            Error::invalid(
                format!("model {}", dir.display()),
                format!("is not inside the store {}", store.display()),
            )
        })?;
        let checkpoint = read_manifest::<NgdfCheckpoint>(dir)?;
        Ok(ModelRef { dir: rel.to_path_buf(), tensors_sha256: checkpoint.tensors_sha256 })
    }

    /// Verifies the checkpoint in `store`: its tensors match its `model.json` and are the ones
    /// recorded.
    pub fn verify(&self, store: &Path) -> Result<NgdfCheckpoint> {
        let dir = store.join(&self.dir);
        let checkpoint = read_manifest::<NgdfCheckpoint>(&dir)?;
        if checkpoint.tensors_sha256 != self.tensors_sha256 {
            return Err(Error::stale(
                format!("checkpoint {}", dir.display()),
                format!(
                    "its weights are not the ones the receipt records ({} against {})",
                    checkpoint.tensors_sha256, self.tensors_sha256
                ),
            ));
        }
        Ok(checkpoint)
    }
}

/// How a call of [`run_shard`] ended.
#[derive(Debug, Clone, PartialEq)]
pub enum ShardOutcome {
    /// The shard ran (or resumed) to its end now.
    Ran(Receipt),
    /// Its receipt was already there and its artifacts verify: nothing was done.
    AlreadyDone(Receipt),
}

impl ShardOutcome {
    /// The receipt.
    pub fn receipt(&self) -> &Receipt {
        match self {
            ShardOutcome::Ran(r) | ShardOutcome::AlreadyDone(r) => r,
        }
    }
}

/// Runs shard `index` of the plan in `dir`: idempotent (a shard with a receipt whose artifacts
/// verify does nothing), resumable (a killed shard continues from its stages' files), atomic (the
/// receipt is written last). A failure leaves its error in `shards/shard-K.error` (removed when
/// the shard later succeeds) and is returned. `on_stage` hears each stage's name as it starts.
pub fn run_shard(
    dir: &Path,
    plan: &Plan,
    index: usize,
    on_stage: &mut dyn FnMut(&str),
) -> Result<ShardOutcome> {
    let shard = plan.shard(index)?;
    let result = run_shard_inner(dir, plan, shard, on_stage);
    let err_file = error_path(dir, index);
    match &result {
        Ok(_) => {
            if err_file.is_file() {
                std::fs::remove_file(&err_file).map_err(|e| Error::io(&err_file, e))?;
            }
        }
        Err(e) => {
            // The error is what the merge reports; failing to write it must not hide it.
            let _ = crate::io::write_atomic(&err_file, format!("{e}\n").as_bytes());
        }
    }
    result
}

fn run_shard_inner(
    dir: &Path,
    plan: &Plan,
    shard: &Shard,
    on_stage: &mut dyn FnMut(&str),
) -> Result<ShardOutcome> {
    if plan.ngdf_version != crate::VERSION {
        return Err(Error::invalid(
            format!("plan {}", dir.display()),
            format!("was made by ngdf {}, this is {}: plan it again", plan.ngdf_version, crate::VERSION),
        ));
    }
    let store = plan.store(dir);
    let receipt_file = receipt_path(dir, shard.index);
    if receipt_file.is_file() {
        let receipt: Receipt = crate::io::read_json(&receipt_file)?;
        if receipt.key == shard.key {
            verify_receipt(&store, plan, shard, &receipt)?;
            return Ok(ShardOutcome::AlreadyDone(receipt));
        }
        // A receipt of an older plan of this folder: its artifacts may still serve (the stages
        // are content-keyed), the receipt does not.
    }
    on_stage("object");
    let (asset, object_dir) = match &shard.object {
        ObjectInput::Family { family, seed } => pipeline::object(&store, *family, *seed)?,
        ObjectInput::Mesh { path, sha256, options, physics } => {
            let actual = file_sha256(path)?;
            if actual != *sha256 {
                return Err(Error::stale(
                    format!("shard {} input {}", shard.index, path.display()),
                    format!(
                        "changed since the plan was made (sha256 {actual}, planned {sha256}): restore it or plan again"
                    ),
                ));
            }
            pipeline::imported_object(&store, &shard.name, path, options, physics)?
        }
    };
    on_stage("grasps");
    let options = plan.config.candidate_options();
    let (table, grasps_dir) = pipeline::grasps(&store, &asset, &options, plan.config.seed, &mut |_, _| {})?;
    let mut datasets = Vec::new();
    let mut models = Vec::new();
    for spec in plan.config.specs() {
        on_stage("dataset");
        let (set, set_dir) = pipeline::dataset(&store, &asset, &table, &spec, &mut |_, _| {})?;
        datasets.push(ArtifactRef::of::<TrainingSetManifest>(&store, &set_dir)?);
        if let Some(train) = &plan.config.train {
            for seed in plan.config.train_seeds() {
                on_stage("model");
                let config = train.train_options(seed);
                let dir = pipeline::single_object_model(
                    &store,
                    &set,
                    &set_dir,
                    train.arch(),
                    &config,
                    &mut |_, _| {},
                )?;
                models.push(ModelRef::of(&store, &dir)?);
            }
        }
    }
    let receipt = Receipt {
        index: shard.index,
        name: shard.name.clone(),
        key: shard.key.clone(),
        object: ArtifactRef::of::<AssetManifest>(&store, &object_dir)?,
        grasps: ArtifactRef::of::<GraspManifest>(&store, &grasps_dir)?,
        trials: table.records.len(),
        held: table.records.iter().filter(|r| r.success).count(),
        datasets,
        models,
    };
    crate::io::write_json(&receipt_file, &receipt)?;
    Ok(ShardOutcome::Ran(receipt))
}

/// Every artifact a receipt names, verified in `store` and checked against the plan's shard:
/// each folder is the one the shard's inputs key (the stages are content-keyed), each manifest
/// records those inputs, the training sets and fields are as many as the plan makes, and the
/// trial counts are the grasp table's own. A receipt that verifies but was made under another
/// plan (copied in with its folders) is refused, naming what differs. Returns the verified grasp
/// table (the merge's rows).
pub(super) fn verify_receipt(
    store: &Path,
    plan: &Plan,
    shard: &Shard,
    receipt: &Receipt,
) -> Result<GraspTable> {
    let what = format!("receipt of shard {} ({})", shard.index, shard.name);
    let stale = |detail: String| {
        Error::stale(
            &what,
            format!("{detail}: it is not this plan's receipt; remove it and run the shard again"),
        )
    };
    let same_dir = |field: &str, recorded: &Path, expected: PathBuf| -> Result<()> {
        let expected = expected.strip_prefix(store).map(Path::to_path_buf).unwrap_or(expected);
        if recorded == expected {
            Ok(())
        } else {
            Err(stale(format!(
                "its {field} is {} where the shard's inputs make {}",
                recorded.display(),
                expected.display()
            )))
        }
    };
    if (receipt.index, receipt.name.as_str()) != (shard.index, shard.name.as_str()) {
        return Err(stale(format!("it is the receipt of shard {} ({})", receipt.index, receipt.name)));
    }
    let asset = receipt.object.verify::<AssetManifest>(store)?;
    let expected = match &shard.object {
        ObjectInput::Family { family, seed } => pipeline::object_dir(store, *family, *seed)?,
        ObjectInput::Mesh { sha256, options, physics, .. } => {
            pipeline::imported_object_dir(store, &shard.name, sha256, options, physics)?
        }
    };
    same_dir("object", &receipt.object.dir, expected)?;
    let made_here = match (&shard.object, &asset.source) {
        (ObjectInput::Family { family, seed }, ObjectSource::Family { seed: s, params, .. }) => {
            s == seed && params.family() == *family
        }
        (
            ObjectInput::Mesh { sha256, options, physics, .. },
            ObjectSource::File { sha256: s, options: o, .. },
        ) => s == sha256 && o == options && asset.physics == *physics,
        _ => false,
    };
    if asset.name != shard.name || !made_here {
        return Err(stale(format!("its object {} was made from other inputs than the shard's", asset.name)));
    }
    let table = GraspTable::load(store.join(&receipt.grasps.dir))?;
    receipt.grasps.check_recorded::<GraspManifest>(store)?;
    let (options, seed) = (plan.config.candidate_options(), plan.config.seed);
    same_dir("grasp table", &receipt.grasps.dir, pipeline::grasps_dir(store, &asset, &options, seed)?)?;
    let sampled_here = table.manifest.origin == GraspOrigin::Sampled { seed, options };
    if table.manifest.object_mesh_sha256 != asset.mesh_sha256 || !sampled_here {
        return Err(stale("its grasp table was sampled for other inputs than the shard's".to_string()));
    }
    let held = table.records.iter().filter(|r| r.success).count();
    if (receipt.trials, receipt.held) != (table.records.len(), held) {
        return Err(stale(format!(
            "it records {} trials and {} held, its grasp table holds {} and {held}",
            receipt.trials,
            receipt.held,
            table.records.len()
        )));
    }
    let specs = plan.config.specs();
    if receipt.datasets.len() != specs.len() {
        return Err(stale(format!(
            "it lists {} training sets, the plan makes {}",
            receipt.datasets.len(),
            specs.len()
        )));
    }
    for (d, spec) in receipt.datasets.iter().zip(&specs) {
        let set = d.verify::<TrainingSetManifest>(store)?;
        same_dir("training set", &d.dir, pipeline::dataset_dir(store, &shard.name, &table.manifest, spec)?)?;
        if set.spec != *spec || set.grasp_table_sha256 != table.manifest.table_sha256 {
            return Err(stale(format!("its training set {} was built from other inputs", d.dir.display())));
        }
    }
    let fields: Vec<(&ArtifactRef, u64)> = match &plan.config.train {
        Some(_) => receipt
            .datasets
            .iter()
            .flat_map(|d| plan.config.train_seeds().into_iter().map(move |s| (d, s)))
            .collect(),
        None => Vec::new(),
    };
    if receipt.models.len() != fields.len() {
        return Err(stale(format!(
            "it lists {} fields, the plan trains {}",
            receipt.models.len(),
            fields.len()
        )));
    }
    if let Some(train) = &plan.config.train {
        for (m, (d, seed)) in receipt.models.iter().zip(fields) {
            let checkpoint = m.verify(store)?;
            let expected = pipeline::single_object_model_dir(
                store,
                &shard.name,
                &d.manifest_sha256,
                train.arch(),
                &train.train_options(seed),
            )?;
            same_dir("field", &m.dir, expected)?;
            let data: Vec<&str> = checkpoint.data.iter().map(|r| r.manifest_sha256.as_str()).collect();
            if data != [d.manifest_sha256.as_str()] || checkpoint.architecture != train.arch() {
                return Err(stale(format!("its field {} was trained on other inputs", m.dir.display())));
            }
        }
    }
    Ok(table)
}

/// The local executor: every shard of the plan in `dir` in turn (those done are skipped by
/// their receipts), rayon's threads inside each. A failed shard does not stop the others; the
/// result lists each shard's outcome or error, in order. `on_shard` hears each as it ends.
pub fn run_local(
    dir: &Path,
    plan: &Plan,
    on_shard: &mut dyn FnMut(&Shard, &Result<ShardOutcome>),
) -> Vec<Result<ShardOutcome>> {
    plan.shards
        .iter()
        .map(|shard| {
            let r = run_shard(dir, plan, shard.index, &mut |_| {});
            on_shard(shard, &r);
            r
        })
        .collect()
}
