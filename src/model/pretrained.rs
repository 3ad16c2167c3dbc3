//! The pretrained shape encoder as an artifact: `encoder.safetensors` (the encoder's weights)
//! and `encoder.json` (its pretraining settings and what pretraining measured, with the tensors'
//! hash), written tensors first and JSON last. Made by [`super::occupancy::pretrain_encoder`],
//! read by the field ([`super::field::FieldModel`]) and training runs.

use std::collections::HashMap;
use std::path::Path;

use candle_core::{Device, Tensor};
use candle_nn::{VarBuilder, VarMap};
use serde::{Deserialize, Serialize};

use super::checkpoint::{load_tensors, save_tensors};
use super::encoder::{VnEncoder, VnEncoderConfig};
use super::named_vars;
use super::vn::DTYPE;
use crate::io::{Artifact, Listed, Manifest, artifact, file_sha256};
use crate::model::candle_err;
use crate::{Error, Result};

/// Settings of encoder pretraining ([`super::occupancy::pretrain_encoder`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PretrainConfig {
    /// Training shapes per family (seeds 0..).
    pub train_shapes: usize,
    /// Held-out shapes per family (the seeds after them).
    pub test_shapes: usize,
    /// Views of each shape.
    pub views: usize,
    /// Points of each cloud.
    pub points: usize,
    /// Occupancy samples of each view (half uniform in the bounding ball, half near the surface).
    pub samples: usize,
    /// Occupancy samples per cloud in a step.
    pub samples_per_step: usize,
    /// Clouds per step.
    pub batch: usize,
    /// Optimiser steps.
    pub steps: usize,
    /// Adam's learning rate.
    pub lr: f64,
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
            train_shapes: 12,
            test_shapes: 2,
            views: 4,
            points: 256,
            samples: 2048,
            samples_per_step: 512,
            batch: 4,
            steps: 200,
            lr: 1e-3,
            cell_m: crate::objects::DEFAULT_CELL_M,
            encoder: VnEncoderConfig::default(),
            seed: 0,
        }
    }
}

impl PretrainConfig {
    /// An error naming the first setting outside its domain.
    pub fn check(&self) -> Result<()> {
        if self.batch == 0 || self.steps == 0 || self.train_shapes == 0 || self.samples_per_step == 0 {
            return Err(Error::invalid(
                "pretraining config",
                "batch, steps, shapes and samples must be at least 1",
            ));
        }
        Ok(())
    }
}

/// What pretraining measured: the manifest (`encoder.json`) of a pretrained encoder.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PretrainReport {
    /// The settings.
    pub config: PretrainConfig,
    /// Mean binary cross-entropy of the last 20 steps.
    pub final_loss: f64,
    /// IoU of predicted and true occupancy on the held-out shapes, per family, and their mean.
    pub test_iou: Vec<(String, f64)>,
    /// Mean test IoU.
    pub mean_test_iou: f64,
    /// Wall-clock seconds.
    pub seconds: f64,
    /// SHA-256 of encoder.safetensors.
    pub sha256: String,
}

impl Manifest for PretrainReport {
    const FILE: &'static str = "encoder.json";
    const KIND: &'static str = "pretrained encoder";
    fn files(&self) -> Vec<Listed> {
        vec![Listed::new("encoder.safetensors", &self.sha256, "sha256")]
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
    /// Writes the encoder's tensors (the variables of `varmap` under `encoder.`) into `dir`, then
    /// `report` with their hash; returns the report as written.
    pub fn save(
        dir: impl AsRef<Path>,
        varmap: &VarMap,
        mut report: PretrainReport,
    ) -> Result<PretrainReport> {
        let dir = dir.as_ref();
        let tensors: HashMap<String, Tensor> = named_vars(varmap)
            .into_iter()
            .filter(|(n, _)| n.starts_with("encoder."))
            .map(|(n, v)| (n, v.as_tensor().clone()))
            .collect();
        let weights = dir.join("encoder.safetensors");
        save_tensors(&weights, &tensors)?;
        report.sha256 = file_sha256(&weights)?;
        artifact::write_manifest(dir, &report)?;
        Ok(report)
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

    /// Reads the encoder in `dir` onto the toolkit's device ([`super::default_device`]).
    fn load(dir: impl AsRef<Path>) -> Result<Self> {
        Self::load_on(dir, &super::default_device()?)
    }
}
