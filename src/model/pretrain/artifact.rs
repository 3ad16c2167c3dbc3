//! The pretrained shape encoder as an artifact: `encoder.safetensors` (the encoder's weights)
//! and `encoder.json` (its pretraining settings and what pretraining measured, with the tensors'
//! hash), written tensors first and JSON last. Made by [`crate::model::pretrain::run::pretrain_encoder`],
//! read by the field ([`crate::model::infer::field::FieldModel`]) and training runs.

use std::collections::HashMap;
use std::path::Path;

use candle_core::{Device, Tensor};
use candle_nn::{VarBuilder, VarMap};
use serde::{Deserialize, Serialize};

use crate::io::{Artifact, Listed, Manifest, artifact, file_sha256};
use crate::model::candle_err;
use crate::model::named_vars;
use crate::model::net::encoder::{VnEncoder, VnEncoderConfig};
use crate::model::net::vn::DTYPE;
use crate::model::tensors::{load_tensors, save_tensors};
use crate::{Error, Result};

/// Settings of encoder pretraining ([`crate::model::pretrain::run::pretrain_encoder`]). The defaults are
/// docs/encoder.md's CPU recipe (section 6): 60 training and 10 held-out shapes of each family; per
/// shape two orientations, each seen by the four rig cameras (four single views and their
/// fusion, each farthest-point sampled to 256 points); queries a third box-uniform, a third
/// within ~3 mm and a third within ~12 mm of the surface, labelled by the exact signed distance;
/// a narrow encoder (k 10, width 64, latent 256) and a residual decoder (3 x 128); Adam at
/// 5e-4 with a 300-step warm-up and half a cosine to 1e-5, the gradient clipped at norm 1; six
/// clouds of 1024 queries a step (two of each family), 6000 steps.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PretrainConfig {
    /// Training shapes per family (seeds 0..).
    pub train_shapes: usize,
    /// Held-out shapes per family (the seeds after them).
    pub test_shapes: usize,
    /// Orientations of each training shape; each gives the four rig views and their fusion.
    pub view_groups: usize,
    /// Points of each cloud (farthest-point sampled). Every use of the encoder encodes this
    /// many ([`PretrainedEncoder::points`]).
    pub points: usize,
    /// Occupancy queries of each training orientation.
    pub queries: usize,
    /// Box-uniform points of each held-out orientation, for the IoU.
    pub eval_points: usize,
    /// Occupancy queries per cloud in a step.
    pub samples_per_step: usize,
    /// Clouds per step (drawn in turn from the three families).
    pub batch: usize,
    /// Optimiser steps.
    pub steps: usize,
    /// Adam's peak learning rate.
    pub lr: f64,
    /// The last step's share of the peak rate (half a cosine down to it).
    pub lr_final_fraction: f64,
    /// Steps of the linear warm-up.
    pub warmup_steps: usize,
    /// The gradient's norm is clipped to this (0: no clipping).
    pub clip_norm: f64,
    /// Held-out IoU every this many steps (and at the last).
    pub eval_every: usize,
    /// Width of the occupancy decoder's residual blocks.
    pub decoder_hidden: usize,
    /// Residual blocks of the decoder.
    pub decoder_blocks: usize,
    /// Weight of the decoder's second head, an L1 loss on the signed distance clamped to +-10 mm
    /// over 10 mm (docs/encoder.md, section 6: dense gradients near thin walls), beside the BCE. 0 (or
    /// absent): no second head.
    #[serde(default, skip_serializing_if = "crate::io::is_zero")]
    pub sdf_weight: f64,
    /// The probability that a step's cloud is a fused four-view one (absent: every cloud of the
    /// family alike, so a fifth are fused). The trials and the planner encode fused clouds.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fused_share: Option<f64>,
    /// Clouds of each family (bottle, bowl, mug) in a step, summing to `batch`, in place of the
    /// families taken in turn (absent): `[1, 1, 4]` weighs the mugs, whose thin handles the
    /// recipe's even mix leaves unseen (docs/encoder.md, section 7).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub family_batch: Option<[usize; 3]>,
    /// A pretrained encoder's folder whose encoder and decoder start the run (a warm start: the
    /// same architecture), in place of the seeded initialisation (absent). Adam starts afresh.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub init: Option<String>,
    /// Gate 0 (docs/encoder.md): fit three clouds (one per family: shape 0's fused view) and measure
    /// the IoU on those same clouds. A recipe that cannot overfit them has a bug.
    pub overfit: bool,
    /// Mesh resolution of the shapes (m).
    pub cell_m: f64,
    /// The encoder's architecture.
    pub encoder: VnEncoderConfig,
    /// The seed of every random choice.
    pub seed: u64,
}

impl Default for PretrainConfig {
    fn default() -> Self {
        PretrainConfig {
            train_shapes: 60,
            test_shapes: 10,
            view_groups: 2,
            points: 256,
            queries: 4096,
            eval_points: 8192,
            samples_per_step: 1024,
            batch: 6,
            steps: 6000,
            lr: 5e-4,
            lr_final_fraction: 0.02,
            warmup_steps: 300,
            clip_norm: 1.0,
            eval_every: 1000,
            decoder_hidden: 128,
            decoder_blocks: 3,
            sdf_weight: 0.0,
            fused_share: None,
            family_batch: None,
            init: None,
            overfit: false,
            cell_m: crate::objects::DEFAULT_CELL_M,
            encoder: VnEncoderConfig { k: 10, hidden: 64, latent: 256, blocks: 5 },
            seed: 0,
        }
    }
}

impl PretrainConfig {
    /// Whether the occupancy decoder has its second head (a positive `sdf_weight`).
    pub fn sdf_head(&self) -> bool {
        self.sdf_weight > 0.0
    }

    /// An error naming the first setting outside its domain.
    pub fn check(&self) -> Result<()> {
        let bad =
            |field: &str, why: String| Err(Error::invalid("pretraining config", format!("{field} {why}")));
        for (field, v) in [
            ("batch", self.batch),
            ("steps", self.steps),
            ("train_shapes", self.train_shapes),
            ("samples_per_step", self.samples_per_step),
            ("view_groups", self.view_groups),
            ("queries", self.queries),
            ("eval_points", self.eval_points),
            ("eval_every", self.eval_every),
            ("decoder_hidden", self.decoder_hidden),
        ] {
            if v == 0 {
                return bad(field, "must be at least 1".into());
            }
        }
        if !self.overfit && self.test_shapes == 0 {
            return bad("test_shapes", "must be at least 1 (the IoU is measured on held-out shapes)".into());
        }
        if self.points < self.encoder.k {
            return bad(
                "points",
                format!("{} is fewer than the encoder's k = {}", self.points, self.encoder.k),
            );
        }
        if !(self.lr.is_finite() && self.lr > 0.0) {
            return bad("lr", format!("{} is not a positive rate", self.lr));
        }
        if !(self.lr_final_fraction > 0.0 && self.lr_final_fraction <= 1.0) {
            return bad("lr_final_fraction", format!("{} is not in (0, 1]", self.lr_final_fraction));
        }
        if self.warmup_steps > self.steps {
            return bad(
                "warmup_steps",
                format!("{} is longer than the run ({} steps)", self.warmup_steps, self.steps),
            );
        }
        if !(self.clip_norm.is_finite() && self.clip_norm >= 0.0) {
            return bad("clip_norm", format!("{} is not a norm (0 turns clipping off)", self.clip_norm));
        }
        if !(self.sdf_weight.is_finite() && self.sdf_weight >= 0.0) {
            return bad(
                "sdf_weight",
                format!("{} is not a weight (0 turns the distance head off)", self.sdf_weight),
            );
        }
        if let Some(share) = self.fused_share
            && !(0.0..=1.0).contains(&share)
        {
            return bad("fused_share", format!("{share} is not a probability"));
        }
        if let Some(counts) = self.family_batch
            && counts.iter().sum::<usize>() != self.batch
        {
            return bad(
                "family_batch",
                format!(
                    "{counts:?} sums to {}, not to the batch of {}",
                    counts.iter().sum::<usize>(),
                    self.batch
                ),
            );
        }
        if self.init.as_deref().is_some_and(|p| p.trim().is_empty()) {
            return bad("init", "is an empty path (leave it out to start from the seed)".into());
        }
        let field = |name: &str| format!("pretraining config {name}");
        Error::within(field("cell_m"), self.cell_m, (5e-4, 0.02), "m", "the shapes are meshed at 1.5 mm")?;
        for (name, v, lo, hi, sense) in [
            (
                "train_shapes",
                self.train_shapes,
                1,
                10_000,
                "the recipe trains on 60 a family, each meshed and rendered",
            ),
            ("test_shapes", self.test_shapes, 0, 10_000, "the recipe holds out 10 a family"),
            ("view_groups", self.view_groups, 1, 100, "the recipe turns each shape 2 ways"),
            ("points", self.points, 1, 100_000, "the recipe's clouds have 256 points"),
            ("queries", self.queries, 1, 1_000_000, "the recipe keeps 4096 an orientation"),
            ("eval_points", self.eval_points, 1, 1_000_000, "the recipe's IoU reads 8192"),
            ("samples_per_step", self.samples_per_step, 1, 1_000_000, "the recipe's 1024 a cloud"),
            ("batch", self.batch, 1, 1024, "the recipe's 6 clouds a step"),
            ("steps", self.steps, 1, 10_000_000, "the recipe's 6000"),
            ("decoder_hidden", self.decoder_hidden, 1, 8192, "the recipe's 128"),
            ("decoder_blocks", self.decoder_blocks, 0, 64, "the recipe's 3"),
        ] {
            Error::count_within(field(name), v as u64, (lo, hi), sense)?;
        }
        // What the data holds in memory: every orientation's five clouds and its occupancy queries.
        let orientations = 3.0 * (self.train_shapes + self.test_shapes) as f64 * self.view_groups as f64;
        let bytes = orientations
            * (5.0 * self.points as f64 * 12.0 + self.queries.max(self.eval_points) as f64 * 16.0);
        crate::io::check_memory(
            &format!(
                "pretraining data of {} + {} shapes a family, {} orientations each",
                self.train_shapes, self.test_shapes, self.view_groups
            ),
            bytes,
        )
    }
}

/// The held-out IoU of one family and kind of cloud at one step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IouRow {
    /// Optimiser steps done.
    pub step: usize,
    /// The family.
    pub family: String,
    /// "single" (one camera's view) or "four" (the rig's four views fused).
    pub views: String,
    /// Clouds measured.
    pub clouds: usize,
    /// Mean over the clouds of the IoU of predicted (p > 0.5) and true occupancy, on points
    /// uniform in the shape's bounding box padded by 15 %.
    pub iou_050: f64,
    /// The same at p > 0.2 (VN-OccNet's test threshold).
    pub iou_020: f64,
    /// Mean binary cross-entropy on those points.
    pub bce: f64,
    /// The entropy of always answering those points' base rate (what a shape-blind decoder
    /// reaches).
    pub base_rate_bce: f64,
    /// How much the clouds' invariant latent Gram matrices (Z Z^T) differ: the mean over clouds
    /// of |G - mean G| / |mean G|. Near 0: the latent does not depend on the shape.
    pub latent_spread: f64,
}

/// The training loss between two evaluations.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LossRow {
    /// The last step of the span.
    pub step: usize,
    /// Mean training BCE over the span.
    pub bce: f64,
    /// The entropy of the span's base rate.
    pub base_rate_bce: f64,
    /// The learning rate at its last step.
    pub lr: f64,
    /// Mean L1 error of the decoder's second head (clamped signed distance over its clamp), when
    /// it has one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sdf_l1: Option<f64>,
}

/// What pretraining measured: the manifest (`encoder.json`) of a pretrained encoder.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PretrainReport {
    /// The settings.
    pub config: PretrainConfig,
    /// Mean binary cross-entropy of the last 20 steps.
    pub final_loss: f64,
    /// The training loss at each evaluation.
    pub losses: Vec<LossRow>,
    /// Held-out IoU per family and kind of cloud at each evaluation (the training clouds in an
    /// overfit run).
    pub evals: Vec<IouRow>,
    /// The last evaluation's IoU (p > 0.5, four views) per family.
    pub test_iou: Vec<(String, f64)>,
    /// Their mean.
    pub mean_test_iou: f64,
    /// Wall-clock seconds of the training steps (a resumed run: all its parts).
    pub seconds: f64,
    /// Wall-clock seconds of building the clouds and labels (the last part).
    pub data_seconds: f64,
    /// SHA-256 of encoder.safetensors.
    pub sha256: String,
    /// SHA-256 of decoder.safetensors, the occupancy decoder (for reconstructions; empty in
    /// folders written before it was kept).
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub decoder_sha256: String,
    /// SHA-256 of the warm start's encoder.safetensors (`config.init`; empty: from the seed).
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub init_sha256: String,
}

impl Manifest for PretrainReport {
    const FILE: &'static str = "encoder.json";
    const KIND: &'static str = "pretrained encoder";
    fn files(&self) -> Vec<Listed> {
        let mut files = vec![Listed::new("encoder.safetensors", &self.sha256, "sha256")];
        if !self.decoder_sha256.is_empty() {
            files.push(Listed::new("decoder.safetensors", &self.decoder_sha256, "decoder_sha256"));
        }
        files
    }
}

/// A pretrained encoder: its report and the encoder itself.
pub struct PretrainedEncoder {
    /// The manifest.
    pub report: PretrainReport,
    /// The encoder, its weights loaded.
    pub encoder: VnEncoder,
}

impl PretrainedEncoder {
    /// The points of every cloud it encodes: its pretraining clouds' count.
    pub fn points(&self) -> usize {
        self.report.config.points
    }

    /// Writes the encoder's tensors (the variables of `varmap` under `encoder.`) and the
    /// decoder's (under `decoder.`) into `dir`, then `report` with their hashes; returns the
    /// report as written.
    pub fn save(
        dir: impl AsRef<Path>,
        varmap: &VarMap,
        mut report: PretrainReport,
    ) -> Result<PretrainReport> {
        let dir = dir.as_ref();
        let part = |prefix: &str| -> HashMap<String, Tensor> {
            named_vars(varmap)
                .into_iter()
                .filter(|(n, _)| n.starts_with(prefix))
                .map(|(n, v)| (n, v.as_tensor().clone()))
                .collect()
        };
        let weights = dir.join("encoder.safetensors");
        save_tensors(&weights, &part("encoder."))?;
        report.sha256 = file_sha256(&weights)?;
        let decoder = part("decoder.");
        if !decoder.is_empty() {
            let path = dir.join("decoder.safetensors");
            save_tensors(&path, &decoder)?;
            report.decoder_sha256 = file_sha256(&path)?;
        }
        artifact::write_manifest(dir, &report)?;
        Ok(report)
    }

    /// The occupancy decoder pretrained with the encoder in `dir` (an error for a folder written
    /// before the decoder was kept).
    pub fn load_decoder(
        dir: impl AsRef<Path>,
        device: &Device,
    ) -> Result<crate::model::net::decoder::OccupancyDecoder> {
        let dir = dir.as_ref();
        let report: PretrainReport = artifact::read_manifest(dir)?;
        if report.decoder_sha256.is_empty() {
            return Err(Error::invalid(
                format!("pretrained encoder {}", dir.display()),
                "keeps no decoder (written before decoders were kept): pretrain it again",
            ));
        }
        let tensors = load_tensors(dir.join("decoder.safetensors"), device)?;
        let vb = VarBuilder::from_tensors(tensors, DTYPE, device);
        let c = &report.config;
        crate::model::net::decoder::OccupancyDecoder::new(
            c.encoder.latent,
            c.decoder_hidden,
            c.decoder_blocks,
            c.sdf_head(),
            vb.pp("decoder"),
        )
    }

    /// Reads the encoder in `dir` onto `device`.
    pub fn load_on(dir: impl AsRef<Path>, device: &Device) -> Result<Self> {
        let dir = dir.as_ref();
        let report: PretrainReport = artifact::read_manifest(dir)?;
        let tensors = load_tensors(dir.join("encoder.safetensors"), device)?;
        let varmap = VarMap::new();
        let vb = VarBuilder::from_varmap(&varmap, DTYPE, device);
        let encoder = VnEncoder::new(report.config.encoder, vb.pp("encoder"))?;
        for (name, var) in named_vars(&varmap) {
            let value = tensors.get(&name).ok_or_else(|| {
                Error::invalid(format!("pretrained encoder {}", dir.display()), format!("has no {name}"))
            })?;
            var.set(value).map_err(candle_err(&name))?;
        }
        Ok(PretrainedEncoder { report, encoder })
    }
}

impl Artifact for PretrainedEncoder {
    type Manifest = PretrainReport;

    /// Reads the encoder in `dir` onto the toolkit's device ([`crate::model::default_device`]).
    fn load(dir: impl AsRef<Path>) -> Result<Self> {
        Self::load_on(dir, &crate::model::default_device()?)
    }
}
