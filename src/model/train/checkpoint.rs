//! Checkpoints: tensors in a safetensors file and a JSON description beside it (architecture,
//! control points, frames, encoder, data hashes, seed, epoch), written tensors first and JSON
//! last, each atomically: a folder whose JSON exists and matches its tensors' hash is complete.

use std::collections::HashMap;
use std::path::Path;

use candle_core::{Device, Tensor};
use serde::{Deserialize, Serialize};

use crate::geometry::grasp::CONTROL_POINTS_M;
use crate::io::{Artifact, Listed, Manifest, artifact, file_sha256};
use crate::model::net::encoder::VnEncoderConfig;
use crate::model::net::ngdf::NgdfConfig;
use crate::model::tensors::{load_tensors, save_tensors};
use crate::model::train::config::TrainOptions;
use crate::{Error, Result};

/// The steps of [`NgdfCheckpoint::save`], in order: a kill lands after one of them (or inside
/// the next one's write, which leaves only a temporary file).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SaveStep {
    /// The tensors written whole, under their staging name.
    TensorsStaged,
    /// The tensors renamed to `model-HASH.safetensors`.
    TensorsNamed,
    /// The new description written whole, under its temporary name.
    DescriptionStaged,
    /// The description renamed to `model.json`: the new checkpoint is the folder's.
    DescriptionNamed,
}

/// Which encoder made the latents.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum EncoderSpec {
    /// A constant zero latent (single-object models).
    Constant {
        /// Latent channels.
        channels: usize,
    },
    /// A pretrained vector-neuron encoder.
    Vn {
        /// Its architecture.
        config: VnEncoderConfig,
        /// Its checkpoint folder, as the training run was given it (relative paths: to the
        /// working folder of that run).
        path: String,
        /// The same folder relative to the model's own (absent in models trained before it was
        /// recorded): what loading tries first, so that a model loads from any working folder and
        /// after a tree holding both is moved.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        path_from_model: Option<String>,
        /// SHA-256 of its tensors.
        sha256: String,
        /// Points of every cloud it encoded (its pretraining clouds' count; each view's first
        /// ones, farthest-point ordered): the field encodes the same count.
        points: usize,
    },
}

impl EncoderSpec {
    /// Latent channels.
    pub fn channels(&self) -> usize {
        match self {
            EncoderSpec::Constant { channels } => *channels,
            EncoderSpec::Vn { config, .. } => config.latent,
        }
    }
}

/// A training set a model learned from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DataRef {
    /// Its folder.
    pub path: String,
    /// Its object.
    pub object: String,
    /// SHA-256 of its manifest.
    pub manifest_sha256: String,
}

/// The JSON half of an NGDF checkpoint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NgdfCheckpoint {
    /// The network's architecture.
    pub architecture: NgdfConfig,
    /// Control points of the labels, hand frame (m).
    pub control_points_m: [[f64; 3]; 5],
    /// The frames the inputs are in.
    pub frames: String,
    /// The encoder of the latents.
    pub encoder: EncoderSpec,
    /// The training sets.
    pub data: Vec<DataRef>,
    /// The training settings.
    pub train: TrainOptions,
    /// Epochs completed.
    pub epoch: usize,
    /// Optimiser steps taken.
    pub step: u64,
    /// SHA-256 of the tensors' file.
    pub tensors_sha256: String,
    /// The tensors' file in the folder, named by its hash: a new checkpoint's tensors never
    /// overwrite the file the JSON still names, so a kill at any instant leaves the old or the
    /// new checkpoint loadable (older checkpoints: `model.safetensors`).
    #[serde(default = "legacy_tensors_file")]
    pub tensors_file: String,
    /// The training log (`train_log-HASH.parquet`), named by its hash and verified like the
    /// tensors; `None` for a checkpoint saved without one (and for those written before logs
    /// were hashed, whose unverified `train_log.parquet` sits beside them).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub log: Option<LogFile>,
    /// Toolkit version.
    pub ngdf_version: String,
}

/// A checkpoint's training log file and its hash.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct LogFile {
    /// The file in the checkpoint's folder.
    pub file: String,
    /// Its SHA-256.
    pub sha256: String,
}

/// The log's name in checkpoints written before logs were hashed.
const LEGACY_LOG_FILE: &str = "train_log.parquet";

fn legacy_tensors_file() -> String {
    "model.safetensors".to_string()
}

/// Description of the inputs, stored with every checkpoint.
pub const FRAMES: &str = "query pose = hand frame (Panda `hand`, +z approach, fingers along y) in the frame of the \
                          point cloud's mean (world axes), as position (m) and unit quaternion w, x, y, z";

impl NgdfCheckpoint {
    /// A description for a run that has completed `epoch` epochs and `step` steps.
    pub fn new(
        architecture: NgdfConfig,
        encoder: EncoderSpec,
        data: Vec<DataRef>,
        train: TrainOptions,
    ) -> Self {
        NgdfCheckpoint {
            architecture,
            control_points_m: CONTROL_POINTS_M,
            frames: FRAMES.to_string(),
            encoder,
            data,
            train,
            epoch: 0,
            step: 0,
            tensors_sha256: String::new(),
            tensors_file: legacy_tensors_file(),
            log: None,
            ngdf_version: crate::VERSION.to_string(),
        }
    }

    /// Writes the tensors to `dir/model-HASH.safetensors` and the training log's bytes (a
    /// Parquet file, where given) to `dir/train_log-HASH.parquet`, then `dir/model.json` naming
    /// both with their hashes (each atomically), then removes the files it superseded. Until the
    /// JSON is renamed into place the previous checkpoint stays whole; after, the new one is: a
    /// log edited on disk is refused on load as tensors are.
    pub fn save(
        &mut self,
        dir: impl AsRef<Path>,
        tensors: &HashMap<String, Tensor>,
        log: Option<&[u8]>,
    ) -> Result<()> {
        self.save_until(dir, tensors, log, None).map(|_| ())
    }

    /// [`NgdfCheckpoint::save`], stopped after step `stop` as a kill there would stop it (for
    /// the tests that kill a save at every step); `Ok(true)` when it ran to the end.
    #[doc(hidden)]
    pub fn save_until(
        &mut self,
        dir: impl AsRef<Path>,
        tensors: &HashMap<String, Tensor>,
        log: Option<&[u8]>,
        stop: Option<SaveStep>,
    ) -> Result<bool> {
        let dir = dir.as_ref();
        let staged = dir.join(format!("model.safetensors.new{}", std::process::id()));
        save_tensors(&staged, tensors)?;
        // The tensor writer creates its file 0600; every other artifact is 0644.
        {
            use std::os::unix::fs::PermissionsExt;
            std::fs::set_permissions(&staged, std::fs::Permissions::from_mode(0o644))
                .map_err(|e| Error::io(&staged, e))?;
        }
        if stop == Some(SaveStep::TensorsStaged) {
            return Ok(false);
        }
        let sha = file_sha256(&staged)?;
        let name = format!("model-{}.safetensors", &sha[..16]);
        std::fs::rename(&staged, dir.join(&name)).map_err(|e| Error::io(dir.join(&name), e))?;
        if stop == Some(SaveStep::TensorsNamed) {
            return Ok(false);
        }
        let mut next = self.clone();
        next.tensors_sha256 = sha;
        next.tensors_file = name;
        next.log = match log {
            Some(bytes) => {
                let sha256 = crate::io::sha256_hex(bytes);
                let file = format!("train_log-{}.parquet", &sha256[..16]);
                crate::io::write_atomic(dir.join(&file), bytes)?;
                Some(LogFile { file, sha256 })
            }
            None => None,
        };
        let json = serde_json::to_vec_pretty(&next).map_err(Error::json("checkpoint description"))?;
        let description = dir.join(<Self as Manifest>::FILE);
        let tmp = dir.join(format!("{}.tmp{}", <Self as Manifest>::FILE, std::process::id()));
        std::fs::write(&tmp, &json)
            .and_then(|()| std::fs::File::open(&tmp)?.sync_all())
            .map_err(|e| Error::io(&tmp, e))?;
        if stop == Some(SaveStep::DescriptionStaged) {
            return Ok(false);
        }
        std::fs::rename(&tmp, &description).map_err(|e| Error::io(&description, e))?;
        *self = next;
        if stop == Some(SaveStep::DescriptionNamed) {
            return Ok(false);
        }
        // Superseded tensors and logs (a previous epoch's, a legacy model.safetensors or
        // train_log.parquet, those of a save killed before its JSON): the JSON no longer names them.
        let log_file = self.log.as_ref().map(|l| l.file.as_str());
        let entries = std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))?;
        for entry in entries.flatten() {
            let file = entry.file_name().to_string_lossy().into_owned();
            let tensors = file.starts_with("model") && file.ends_with(".safetensors");
            let log = file.starts_with("train_log") && file.ends_with(".parquet");
            if (tensors && file != self.tensors_file) || (log && Some(file.as_str()) != log_file) {
                let _ = std::fs::remove_file(entry.path());
            }
        }
        Ok(true)
    }

    /// The path of the training log of the checkpoint in `dir`: the hashed one it names (its
    /// hash checked when the checkpoint was loaded), else a legacy `train_log.parquet` if there.
    pub fn log_path(&self, dir: impl AsRef<Path>) -> Option<std::path::PathBuf> {
        let dir = dir.as_ref();
        match &self.log {
            Some(l) => Some(dir.join(&l.file)),
            None => Some(dir.join(LEGACY_LOG_FILE)).filter(|p| p.is_file()),
        }
    }

    /// The rows of the checkpoint's training log in `dir` (empty where it has none).
    pub fn read_log(&self, dir: impl AsRef<Path>) -> Result<Vec<crate::model::train::log::LogRow>> {
        match self.log_path(dir) {
            Some(path) => crate::model::train::log::read_log(&path),
            None => Ok(Vec::new()),
        }
    }

    /// The path of the tensors' file of the checkpoint in `dir`.
    pub fn tensors_path(&self, dir: impl AsRef<Path>) -> std::path::PathBuf {
        dir.as_ref().join(&self.tensors_file)
    }

    /// Reads a checkpoint folder and its tensors onto `device`; an error if the tensors are not
    /// the ones the JSON describes.
    pub fn load_with_tensors(
        dir: impl AsRef<Path>,
        device: &Device,
    ) -> Result<(Self, HashMap<String, Tensor>)> {
        let dir = dir.as_ref();
        let me = <Self as Artifact>::load(dir)?;
        let tensors = load_tensors(me.tensors_path(dir), device)?;
        Ok((me, tensors))
    }
}

impl Manifest for NgdfCheckpoint {
    const FILE: &'static str = "model.json";
    const KIND: &'static str = "checkpoint";
    fn files(&self) -> Vec<Listed> {
        let mut files = vec![Listed::new(&self.tensors_file, &self.tensors_sha256, "tensors_sha256")];
        if let Some(l) = &self.log {
            files.push(Listed::new(&l.file, &l.sha256, "log.sha256"));
        }
        files
    }
}

impl Artifact for NgdfCheckpoint {
    type Manifest = NgdfCheckpoint;

    /// Reads a checkpoint's description and verifies its tensors' file (without reading the
    /// tensors: [`NgdfCheckpoint::load_with_tensors`]); an error for other control points than
    /// this toolkit's.
    fn load(dir: impl AsRef<Path>) -> Result<Self> {
        let dir = dir.as_ref();
        let me: NgdfCheckpoint = artifact::read_manifest(dir)?;
        if me.control_points_m != CONTROL_POINTS_M {
            return Err(Error::invalid(
                format!("checkpoint {}", dir.display()),
                "was trained with other control points than this toolkit's",
            ));
        }
        Ok(me)
    }
}

#[cfg(test)]
mod tests {
    use crate::model::optim::LrSchedule;

    #[test]
    fn a_save_killed_at_any_step_leaves_the_old_or_the_new_checkpoint_loadable() {
        use super::*;
        let device = Device::Cpu;
        let version = |v: f32| -> HashMap<String, Tensor> {
            [("l0.weight".to_string(), Tensor::new(&[v, v + 1.0, v + 2.0], &device).unwrap())].into()
        };
        let arch = NgdfConfig { layers: 2, hidden: 8, latent_dim: 6, ..NgdfConfig::default() };
        let value = |t: &HashMap<String, Tensor>| t["l0.weight"].to_vec1::<f32>().unwrap()[0];
        let root = std::env::temp_dir().join(format!("ngdf-ckpt-kill-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let steps = [
            SaveStep::TensorsStaged,
            SaveStep::TensorsNamed,
            SaveStep::DescriptionStaged,
            SaveStep::DescriptionNamed,
        ];
        for (k, &stop) in steps.iter().enumerate() {
            let dir = root.join(format!("stop_{k}"));
            let mut old = NgdfCheckpoint::new(
                arch,
                EncoderSpec::Constant { channels: 2 },
                vec![],
                TrainOptions::default(),
            );
            old.epoch = 1;
            old.save(&dir, &version(1.0), Some(b"log of epoch 1")).unwrap();
            let mut new = old.clone();
            new.epoch = 2;
            assert!(!new.save_until(&dir, &version(10.0), Some(b"log of epochs 1-2"), Some(stop)).unwrap());
            // Killed inside the next step's write: a torn temporary beside the files.
            std::fs::write(dir.join(format!("model.json.tmp{}", 99_999)), b"{\"architecture\": {").unwrap();
            let (loaded, tensors) = NgdfCheckpoint::load_with_tensors(&dir, &device).unwrap();
            let renamed = stop == SaveStep::DescriptionNamed;
            assert_eq!(loaded.epoch, if renamed { 2 } else { 1 }, "stopped after {stop:?}");
            assert_eq!(value(&tensors), if renamed { 10.0 } else { 1.0 }, "stopped after {stop:?}");
            let log = std::fs::read(loaded.log_path(&dir).unwrap()).unwrap();
            assert_eq!(
                log,
                if renamed { &b"log of epochs 1-2"[..] } else { b"log of epoch 1" },
                "after {stop:?}"
            );
            // The next run holds the folder (its temporaries swept) and saves whole: the new
            // state, and no file of the killed save left.
            let _lock = crate::io::FolderLock::acquire(&dir).unwrap();
            let mut again = loaded.clone();
            again.epoch = 3;
            again.save(&dir, &version(20.0), Some(b"log of epochs 1-3")).unwrap();
            let (loaded, tensors) = NgdfCheckpoint::load_with_tensors(&dir, &device).unwrap();
            assert_eq!((loaded.epoch, value(&tensors)), (3, 20.0));
            let log_file = loaded.log.as_ref().unwrap().file.clone();
            // The tensors' file has every other artifact's mode.
            use std::os::unix::fs::PermissionsExt;
            let mode = std::fs::metadata(dir.join(&loaded.tensors_file)).unwrap().permissions().mode();
            assert_eq!(mode & 0o777, 0o644);
            let mut files: Vec<String> = std::fs::read_dir(&dir)
                .unwrap()
                .flatten()
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect();
            files.sort();
            let mut expected =
                vec![".lock".to_string(), "model.json".into(), loaded.tensors_file.clone(), log_file.clone()];
            expected.sort();
            assert_eq!(files, expected, "after {stop:?}");
            // The log is verified as the tensors are: an edited one is refused, naming it.
            std::fs::write(dir.join(&log_file), b"log of epochs 1-3, edited").unwrap();
            let e = NgdfCheckpoint::load_with_tensors(&dir, &device).unwrap_err().to_string();
            assert!(e.contains(&log_file), "{e}");
        }
        std::fs::remove_dir_all(&root).unwrap();
    }

    #[test]
    fn the_cosine_schedule_runs_from_the_rate_down_to_its_final_share() {
        let s = LrSchedule::Cosine { final_fraction: 0.01 };
        assert_eq!(s.rate(1e-3, 1, 101), 1e-3);
        assert!((s.rate(1e-3, 51, 101) - 1e-3 * 0.505).abs() < 1e-12);
        assert!((s.rate(1e-3, 101, 101) - 1e-5).abs() < 1e-15);
        assert!((1..101).all(|t| s.rate(1e-3, t + 1, 101) < s.rate(1e-3, t, 101)));
        assert_eq!(LrSchedule::Constant.rate(1e-3, 77, 101), 1e-3);
        let warm = super::TrainOptions {
            adam: crate::model::optim::AdamOptions { lr: 1e-3, ..Default::default() },
            schedule: LrSchedule::Constant,
            warmup_steps: 10,
            ..Default::default()
        };
        assert!((warm.rate(1, 101) - 1e-4).abs() < 1e-15 && (warm.rate(5, 101) - 5e-4).abs() < 1e-15);
        assert_eq!(warm.rate(10, 101), 1e-3);
        assert_eq!(warm.rate(50, 101), 1e-3);
        // A config without warm-up serialises as before the field existed (cache keys stay).
        let json = serde_json::to_string(&super::TrainOptions::default()).unwrap();
        assert!(!json.contains("warmup"), "{json}");
    }
}
