//! The merge: every shard's receipt and artifacts checked, then the combined artifact.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::shard::verify_receipt;
use super::{Plan, Receipt, error_path, receipt_path, stderr_path};
use crate::grasps::GraspTable;
use crate::io::{Artifact, Listed, Manifest, artifact, parquet_bytes};
use crate::{Error, Result};

/// Lines of a shard's stderr a fault report quotes.
const STDERR_TAIL_LINES: usize = 12;

/// Why a shard is not merged.
#[derive(Debug, Clone, PartialEq)]
pub struct ShardFault {
    /// Its index.
    pub index: usize,
    /// Its object.
    pub name: String,
    /// What is wrong: its error, or that no receipt is there (killed or never run), or that its
    /// artifacts do not verify; with the end of its stderr where an executor kept one.
    pub why: String,
}

/// Every shard of the plan in `dir` that is not finished and sound, in order (empty: all are).
pub fn shard_faults(dir: &Path, plan: &Plan) -> Vec<ShardFault> {
    sound_receipts(dir, plan).err().unwrap_or_default()
}

/// Every shard's receipt and its verified grasp table, in plan order, once each is read and its
/// artifacts verified; or every shard that is not finished and sound.
fn sound_receipts(
    dir: &Path,
    plan: &Plan,
) -> std::result::Result<Vec<(Receipt, GraspTable)>, Vec<ShardFault>> {
    let store = plan.store(dir);
    let mut receipts = Vec::new();
    let mut faults = Vec::new();
    for shard in &plan.shards {
        match sound_receipt(dir, &store, plan, shard) {
            Ok(r) => receipts.push(r),
            Err(why) => faults.push(ShardFault { index: shard.index, name: shard.name.clone(), why }),
        }
    }
    if faults.is_empty() { Ok(receipts) } else { Err(faults) }
}

/// A shard's receipt and grasp table once read and its artifacts verified, or why it is not
/// finished and sound (with the end of its stderr where an executor kept one).
fn sound_receipt(
    dir: &Path,
    store: &Path,
    plan: &Plan,
    shard: &super::Shard,
) -> std::result::Result<(Receipt, GraspTable), String> {
    let err_file = error_path(dir, shard.index);
    let receipt_file = receipt_path(dir, shard.index);
    // A sound receipt is the shard's result, whatever an earlier (or concurrent) failed
    // attempt left in its error file.
    // A receipt of the shard's key that does not verify is the fault now, whatever an
    // earlier attempt's error file says.
    let (receipt_fault, keyed) = if receipt_file.is_file() {
        match crate::io::read_json::<Receipt>(&receipt_file) {
            Err(e) => (format!("its receipt does not read: {e}"), false),
            Ok(r) if r.key != shard.key => {
                ("its receipt is of another plan: run it again".to_string(), false)
            }
            Ok(r) => match verify_receipt(store, plan, shard, &r) {
                Ok(table) => return Ok((r, table)),
                Err(e) => (format!("its artifacts do not verify: {e}"), true),
            },
        }
    } else {
        ("no receipt: killed mid-way or never run".to_string(), false)
    };
    let mut why = if err_file.is_file() && !keyed {
        format!(
            "failed: {}",
            crate::io::input::read_input_text(&err_file, crate::io::input::InputKind::Text)
                .unwrap_or_default()
                .trim()
        )
    } else {
        receipt_fault
    };
    if let Ok(text) =
        crate::io::input::read_input_text(&stderr_path(dir, shard.index), crate::io::input::InputKind::Text)
    {
        let lines: Vec<&str> = text.lines().filter(|l| !l.trim().is_empty()).collect();
        let tail = &lines[lines.len().saturating_sub(STDERR_TAIL_LINES)..];
        if !tail.is_empty() {
            why.push_str(&format!("; its stderr ends:\n    {}", tail.join("\n    ")));
        }
    }
    Err(why)
}

/// The manifest of a merged run (`merged/merged.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MergedManifest {
    /// The SHA-256 of the plan's config (as JSON): which run this merges.
    pub config_sha256: String,
    /// The toolkit version of the plan.
    pub ngdf_version: String,
    /// Every shard's receipt, in plan order (artifact folders relative to the store).
    pub shards: Vec<Receipt>,
    /// Trials over all shards, and how many held.
    pub trials: usize,
    /// Candidates that held.
    pub held: usize,
    /// SHA-256 of grasps.parquet: every shard's grasp table in plan order (the `object` column
    /// tells them apart).
    pub grasps_sha256: String,
}

impl Manifest for MergedManifest {
    const FILE: &'static str = "merged.json";
    const KIND: &'static str = "merged run";
    fn files(&self) -> Vec<Listed> {
        vec![Listed::new("grasps.parquet", &self.grasps_sha256, "grasps_sha256")]
    }
}

/// The combined artifact of a plan: the receipts and all objects' grasps in one table. The
/// training sets stay in the store, listed by the receipts (`ngdf model train --data` takes
/// several).
#[derive(Debug, Clone, PartialEq)]
pub struct MergedRun {
    /// Its manifest.
    pub manifest: MergedManifest,
}

impl Artifact for MergedRun {
    type Manifest = MergedManifest;
    fn load(dir: impl AsRef<Path>) -> Result<Self> {
        Ok(MergedRun { manifest: artifact::read_manifest(dir.as_ref())? })
    }
}

/// Merges the plan in `dir` into `dir/merged`: refused, with every unfinished or failed shard
/// named and nothing written, unless every shard's receipt is there and its artifacts verify.
/// The result depends only on the plan's config and the shards' artifacts (no paths outside
/// the store, no times), so any executor's run of one config merges to the same bytes.
pub fn merge(dir: &Path, plan: &Plan) -> Result<(MergedRun, std::path::PathBuf)> {
    let sound = sound_receipts(dir, plan).map_err(|faults| {
        let list: Vec<String> =
            faults.iter().map(|f| format!("shard {} ({}): {}", f.index, f.name, f.why)).collect();
        Error::invalid(
            format!("merge of plan {}", dir.display()),
            format!(
                "{} of {} shards are not finished, nothing was merged:\n  {}",
                faults.len(),
                plan.shards.len(),
                list.join("\n  ")
            ),
        )
    })?;
    let mut frame: Option<polars::prelude::DataFrame> = None;
    // The totals are counted from the verified tables, not summed from the receipts.
    let (mut trials, mut held) = (0, 0);
    for (shard, (_, table)) in plan.shards.iter().zip(&sound) {
        trials += table.records.len();
        held += table.records.iter().filter(|r| r.success).count();
        let df = crate::grasps::table::to_frame(
            &table.records,
            &table.manifest.object,
            table.manifest.origin.seed(),
        )?;
        match frame.as_mut() {
            None => frame = Some(df),
            Some(f) => {
                f.vstack_mut(&df).map_err(Error::table(format!("merged grasps, shard {}", shard.index)))?;
            }
        }
    }
    let mut frame = frame.ok_or_else(|| Error::invalid("merge", "the plan has no shard"))?;
    frame.align_chunks_par();
    let bytes = parquet_bytes(&mut frame, "merged grasps")?;
    let out = dir.join("merged");
    let grasps_sha256 = artifact::write_file(&out, "grasps.parquet", &bytes)?;
    let config_json = serde_json::to_vec(&plan.config).map_err(Error::json("plan config"))?;
    let manifest = MergedManifest {
        config_sha256: crate::io::sha256_hex(&config_json),
        ngdf_version: plan.ngdf_version.clone(),
        trials,
        held,
        shards: sound.into_iter().map(|(receipt, _)| receipt).collect(),
        grasps_sha256,
    };
    artifact::write_manifest(&out, &manifest)?;
    Ok((MergedRun::load(&out)?, out))
}
