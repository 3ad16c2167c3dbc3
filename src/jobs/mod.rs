//! Past one machine: the data stages as independent shards that any executor can run.
//!
//! A job config (a list of objects and the stages they go through, or Table I's TOML) becomes a
//! [`Plan`]: one [`Shard`] per object, each one idempotent invocation (`ngdf jobs shard PLAN
//! --index K`) that makes or imports the object, relabels its candidates in MuJoCo, builds its
//! training sets and trains its single-object fields through the content-keyed stages of
//! [`crate::pipeline`], in the plan's store. A
//! shard writes its receipt (its artifacts' folders and manifest hashes) atomically and last; a
//! shard with a receipt is done, and running it again does nothing. A killed shard resumes where
//! its stages resume (the relabelling's chunks, the training set's files). [`merge`] checks every
//! shard's receipt and artifacts and only then writes the combined artifact; a plan with an
//! unfinished or failed shard is refused, the shard and its error named, and nothing is written.
//!
//! The executors are existing engines, not a scheduler of ours: [`run_local`] (shards in turn,
//! rayon inside each), Ray (`tools/cluster/ray_run.py`, one task per shard) and Slurm
//! ([`slurm::script`], an `sbatch --array` script). They share one convention: every shard's
//! stderr goes to `logs/shard-K.stderr` in the plan folder, its error to `shards/shard-K.error`.
//!
//! Layout of a plan folder: `plan.json`, `store/` (the stages' artifacts, unless the config
//! names another store, e.g. Table I's cache), `shards/shard-K.json` (receipts), `logs/`,
//! `merged/` (the combined artifact, [`MergedRun`]).

mod merge;
mod shard;
pub mod slurm;

pub use merge::{MergedManifest, MergedRun, ShardFault, merge, shard_faults};
pub use shard::{ArtifactRef, ModelRef, Receipt, ShardOutcome, run_local, run_shard};

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::dataset::TrainingSetOptions;
use crate::grasps::{CandidateOptions, Positives};
use crate::io::{file_sha256, sha256_hex};
use crate::objects::Family;
use crate::objects::import::ImportOptions;
use crate::objects::mjcf::ObjectPhysics;
use crate::pipeline::{DatasetOptions, ModelOptions};
use crate::{Error, Result};

/// The plan file's name inside a plan folder.
pub const PLAN_FILE: &str = "plan.json";
/// The format of [`Plan`] as written.
pub const PLAN_FORMAT: u32 = 1;

/// What a cluster run makes: objects, their relabelled candidates and (optionally) their
/// training sets and single-object fields. Written as TOML (`experiments/configs/jobs/jobs_example.toml`), or
/// taken from Table I's config by [`JobConfig::from_table1`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JobConfig {
    /// Seed of the candidates and the training sets (the objects keep their own seeds).
    pub seed: u64,
    /// The artifact store, relative to the working directory (absent: `store/` in the plan
    /// folder). Naming Table I's cache fills it for the `table1` program.
    #[serde(default)]
    pub store: Option<PathBuf>,
    /// The objects, in shard order.
    pub objects: Vec<ObjectEntry>,
    /// Grasp candidates per object.
    pub candidates: usize,
    /// The training sets to build for each object, one per choice of `positives` (absent:
    /// relabelling only).
    #[serde(default)]
    pub dataset: Option<DatasetOptions>,
    /// Which positives the training sets learn from (default: the filtered ones).
    #[serde(default = "filtered")]
    pub positives: Vec<Positives>,
    /// A single-object field to train on each training set, once per training seed (absent: no
    /// training; needs `dataset`).
    #[serde(default)]
    pub train: Option<ModelOptions>,
    /// The training seeds (absent: `[seed]`).
    #[serde(default)]
    pub train_seeds: Vec<u64>,
}

fn filtered() -> Vec<Positives> {
    vec![Positives::Filtered]
}

/// Objects of a config: family members by seed (`family`, `seeds`), or one mesh file (`mesh`,
/// with `scale` and `mass_kg`), imported as `ngdf object import` does.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectEntry {
    /// bottle, bowl or mug.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub family: Option<Family>,
    /// The members' seeds.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub seeds: Vec<u64>,
    /// An OBJ or STL file (relative to the working directory).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mesh: Option<PathBuf>,
    /// The mesh's coordinates are multiplied by this (default 1).
    #[serde(default = "one")]
    pub scale: f64,
    /// The mesh object's mass in simulation (default: the protocol's 0.5 kg).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass_kg: Option<f64>,
}

impl ObjectEntry {
    /// Members `seeds` of `family`.
    pub fn members(family: Family, seeds: Vec<u64>) -> Self {
        ObjectEntry { family: Some(family), seeds, mesh: None, scale: 1.0, mass_kg: None }
    }

    fn check(&self, k: usize) -> Result<()> {
        let bad = |why: String| Err(Error::invalid(format!("job config objects[{k}]"), why));
        match (&self.family, &self.mesh) {
            (Some(_), Some(_)) => bad("names both a family and a mesh: one entry each".into()),
            (None, None) => bad("names neither a family (with seeds) nor a mesh".into()),
            (Some(f), None) if self.seeds.is_empty() => bad(format!("the {f} entry lists no seed")),
            (Some(f), None) if self.scale != 1.0 || self.mass_kg.is_some() => {
                bad(format!("the {f} entry sets scale or mass_kg, which are a mesh's"))
            }
            (None, Some(m)) if !self.seeds.is_empty() => {
                bad(format!("the mesh {} lists seeds, which are a family's", m.display()))
            }
            (None, Some(m)) if !(self.scale > 0.0 && self.scale.is_finite()) => {
                bad(format!("the mesh {}: scale {} is not a positive number", m.display(), self.scale))
            }
            (None, Some(m)) if self.mass_kg.is_some_and(|x| !(x > 0.0 && x.is_finite())) => bad(format!(
                "the mesh {}: mass_kg {} is not a positive number of kilograms",
                m.display(),
                self.mass_kg.unwrap_or_default()
            )),
            _ => Ok(()),
        }
    }
}

fn one() -> f64 {
    1.0
}

impl JobConfig {
    /// Reads a job config from TOML text (`what` names it in errors).
    pub fn from_toml(text: &str, what: &str) -> Result<Self> {
        let config: JobConfig = crate::io::parse_toml(text, &format!("job config {what}"))?;
        config.check()?;
        Ok(config)
    }

    /// The stages of Table I's config up to its models: its objects, candidates, both training
    /// sets of each and a model per training seed on each, in its cache, with the settings the
    /// `table1` program builds them with (so a cluster run fills the cache that program reads;
    /// its level sets stay the program's).
    pub fn from_table1(t: &crate::pipeline::table1::Table1Config) -> Result<Self> {
        let config = JobConfig {
            seed: t.seed,
            store: Some(t.cache.clone()),
            objects: t
                .families
                .iter()
                .map(|&family| ObjectEntry::members(family, t.object_seeds.clone()))
                .collect(),
            candidates: t.candidates,
            dataset: Some(t.dataset_options()),
            positives: t.positives.clone(),
            train: Some(t.model_options()),
            train_seeds: t.train_seeds(),
        };
        config.check()?;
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

    /// The training set of each choice of positives (none without `dataset`).
    pub fn specs(&self) -> Vec<TrainingSetOptions> {
        let Some(d) = &self.dataset else { return Vec::new() };
        self.positives.iter().map(|&p| d.training_set_options(self.seed, p)).collect()
    }

    /// Every field checked before any work, through the library's own checks.
    pub fn check(&self) -> Result<()> {
        if self.objects.is_empty() {
            return Err(Error::invalid("job config field `objects`", "lists no object"));
        }
        for (k, o) in self.objects.iter().enumerate() {
            o.check(k)?;
        }
        self.candidate_options().check()?;
        if self.dataset.is_some() && self.positives.is_empty() {
            return Err(Error::invalid("job config field `positives`", "lists no choice of positives"));
        }
        for spec in self.specs() {
            spec.check()?;
        }
        if let Some(t) = &self.train {
            if self.dataset.is_none() {
                return Err(Error::invalid("job config field `train`", "needs a `dataset` to train on"));
            }
            t.check(&self.train_seeds())?;
        }
        Ok(())
    }
}

/// The object of one shard, with what it was made from as planned.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObjectInput {
    /// A family member.
    Family {
        /// Its family.
        family: Family,
        /// Its seed.
        seed: u64,
    },
    /// A mesh file and its SHA-256 when the plan was made: a shard refuses a file that changed.
    Mesh {
        /// The file.
        path: PathBuf,
        /// Its hash at planning.
        sha256: String,
        /// Import settings.
        options: ImportOptions,
        /// Mass and friction.
        physics: ObjectPhysics,
    },
}

/// One shard: one object through every stage of the plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Shard {
    /// Its index in the plan (the array index of an executor).
    pub index: usize,
    /// The object's name (unique in the plan).
    pub name: String,
    /// The object.
    pub object: ObjectInput,
    /// A hash of everything that decides the shard's outputs: its receipt must carry it.
    pub key: String,
}

/// A work plan: the config, where its artifacts go, and its shards.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// [`PLAN_FORMAT`].
    pub format: u32,
    /// The toolkit that made the plan (a shard refuses to run under another).
    pub ngdf_version: String,
    /// The config as read.
    pub config: JobConfig,
    /// The shards, in order.
    pub shards: Vec<Shard>,
}

/// A hash of everything that decides shard `name`'s outputs under `config`.
fn shard_key(config: &JobConfig, name: &str, object: &ObjectInput) -> Result<String> {
    let models = config.train.map(|t| {
        (t.arch(), config.train_seeds().into_iter().map(|s| t.train_options(s)).collect::<Vec<_>>())
    });
    let inputs = (name, object, config.seed, config.candidate_options(), config.specs(), models);
    let json = serde_json::to_vec(&inputs).map_err(Error::json("shard inputs"))?;
    Ok(sha256_hex(&json)[..16].to_string())
}

impl Plan {
    /// The plan of `config`: one shard per object, mesh files hashed now.
    pub fn new(config: &JobConfig) -> Result<Plan> {
        config.check()?;
        let mut shards = Vec::new();
        for entry in &config.objects {
            if let Some(family) = entry.family {
                for &seed in &entry.seeds {
                    shards.push((format!("{family}_{seed}"), ObjectInput::Family { family, seed }));
                }
            }
            if let Some(mesh) = &entry.mesh {
                let name = crate::objects::import::asset_name(mesh).unwrap_or_else(|| "object".into());
                let physics = match entry.mass_kg {
                    Some(m) => ObjectPhysics { mass_kg: m, ..ObjectPhysics::default() },
                    None => ObjectPhysics::default(),
                };
                let object = ObjectInput::Mesh {
                    path: mesh.clone(),
                    sha256: file_sha256(mesh)?,
                    options: ImportOptions { scale: entry.scale, ..ImportOptions::default() },
                    physics,
                };
                shards.push((name, object));
            }
        }
        let mut names: Vec<&str> = shards.iter().map(|(n, _)| n.as_str()).collect();
        names.sort_unstable();
        if let Some(w) = names.windows(2).find(|w| w[0] == w[1]) {
            return Err(Error::invalid(
                "job config field `objects`",
                format!("names object {} twice: every shard needs its own object", w[0]),
            ));
        }
        let shards = shards
            .into_iter()
            .enumerate()
            .map(|(index, (name, object))| {
                let key = shard_key(config, &name, &object)?;
                Ok(Shard { index, name, object, key })
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(Plan {
            format: PLAN_FORMAT,
            ngdf_version: crate::VERSION.to_string(),
            config: config.clone(),
            shards,
        })
    }

    /// Writes the plan into `dir` (created): a folder that holds the same plan is left as it is;
    /// one that holds another plan is refused unless `replace` (its store and receipts stay: the
    /// receipts of shards whose key changed are not reused).
    pub fn write(&self, dir: &Path, replace: bool) -> Result<PathBuf> {
        let path = dir.join(PLAN_FILE);
        if path.is_file() {
            let old: Plan = crate::io::read_json(&path)?;
            if old == *self {
                for sub in ["shards", "logs"] {
                    crate::io::create_folder(dir.join(sub))?;
                }
                return Ok(path);
            }
            if !replace {
                return Err(Error::invalid(
                    format!("plan folder {}", dir.display()),
                    "holds another plan (other config, objects or toolkit version): pass --replace, or another folder",
                ));
            }
        }
        // Executors write into these (Slurm opens its log files before a task starts).
        for sub in ["shards", "logs"] {
            crate::io::create_folder(dir.join(sub))?;
        }
        crate::io::write_json(&path, self)?;
        Ok(path)
    }

    /// Reads the plan in `dir`, each shard's key recomputed from the plan's config (a plan
    /// edited by hand after it was made is stale: its finished shards were built from another).
    pub fn load(dir: &Path) -> Result<Plan> {
        let path = dir.join(PLAN_FILE);
        let plan: Plan = crate::io::read_json(&path)?;
        if plan.format != PLAN_FORMAT {
            return Err(Error::invalid(
                format!("plan {}", path.display()),
                format!("format {} is not this toolkit's {PLAN_FORMAT}", plan.format),
            ));
        }
        plan.config.check().map_err(|e| Error::invalid(format!("plan {}", path.display()), e.to_string()))?;
        for shard in &plan.shards {
            let key = shard_key(&plan.config, &shard.name, &shard.object)?;
            if key != shard.key {
                return Err(Error::stale(
                    format!("plan {}", path.display()),
                    format!(
                        "shard {} ({}) records key {} but the plan's config makes {key}: the plan was edited after it was made; make it again (`ngdf jobs plan CONFIG --out {} --replace`)",
                        shard.index,
                        shard.name,
                        shard.key,
                        dir.display()
                    ),
                ));
            }
        }
        Ok(plan)
    }

    /// The artifact store of the plan in `dir`.
    pub fn store(&self, dir: &Path) -> PathBuf {
        self.config.store.clone().unwrap_or_else(|| dir.join("store"))
    }

    /// Shard `index`, or an error naming the plan's range.
    pub fn shard(&self, index: usize) -> Result<&Shard> {
        self.shards.get(index).ok_or_else(|| {
            Error::invalid(
                format!("shard {index}"),
                format!(
                    "the plan has {} shards (0 to {})",
                    self.shards.len(),
                    self.shards.len().saturating_sub(1)
                ),
            )
        })
    }
}

/// A shard's receipt file in plan folder `dir`.
pub fn receipt_path(dir: &Path, index: usize) -> PathBuf {
    dir.join("shards").join(format!("shard-{index}.json"))
}

/// The file where a shard that failed left its error.
pub fn error_path(dir: &Path, index: usize) -> PathBuf {
    dir.join("shards").join(format!("shard-{index}.error"))
}

/// The file where executors send a shard's stderr.
pub fn stderr_path(dir: &Path, index: usize) -> PathBuf {
    dir.join("logs").join(format!("shard-{index}.stderr"))
}
