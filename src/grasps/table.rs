//! Grasp tables: every tried grasp with its outcome, stored as Parquet with a JSON manifest.
//!
//! Columns: `id` (u32), `object` (str), `seed` (u64), `source` (str), `px py pz` (m) and
//! `qw qx qy qz` (the hand pose in the object frame), `success` (bool), `failed_stage` (str,
//! null on success), `final_gap_m` (f64), `contact_cosine` (f64, null when a pad closes on
//! nothing), `positive_filtered` (bool: a success that passes the contact-normal filter).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use polars::prelude::{Column, DataFrame, NamedFrom, Series};
use serde::{Deserialize, Serialize};

use super::candidates::GraspSource;
use super::contact::passes_filter;
use super::shake::{ShakeOptions, Stage};
use crate::geometry::Pose;
use crate::io::table::{self, Precision, frame, pose_columns};
use crate::io::{Artifact, Listed, Manifest, artifact, parquet_bytes, read_parquet};
use crate::{Error, Result};

/// One tried grasp.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GraspRecord {
    /// Index in the table.
    pub id: u32,
    /// How the candidate was made.
    pub source: GraspSource,
    /// Hand pose, object frame.
    pub pose: Pose,
    /// Whether it held through the shaking.
    pub success: bool,
    /// The stage that failed.
    pub failed_stage: Option<Stage>,
    /// Jaw gap at the end of the trial (m).
    pub final_gap_m: f64,
    /// Cosine between the mesh normals at the finger contacts.
    pub contact_cosine: Option<f64>,
}

impl GraspRecord {
    /// Whether it is a positive that passes the contact-normal filter.
    pub fn positive_filtered(&self) -> bool {
        passes_filter(self.success, self.contact_cosine)
    }
}

/// Which positives a later stage learns from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Positives {
    /// Successes whose contact normals are opposed (cosine <= -0.98): the paper's filter.
    Filtered,
    /// Every success.
    All,
}

impl Positives {
    /// Its name in configs, tables and messages (the serde name).
    pub fn name(self) -> &'static str {
        match self {
            Positives::Filtered => "filtered",
            Positives::All => "all",
        }
    }
}

/// Where the grasps of a table came from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum GraspOrigin {
    /// Sampled by [`super::sample_candidates`].
    Sampled {
        /// The seed.
        seed: u64,
        /// The sampler's settings.
        options: super::CandidateOptions,
    },
    /// Read from a file of 4x4 transforms.
    Imported {
        /// The file as given.
        path: String,
        /// SHA-256 of its bytes.
        sha256: String,
        /// The frame convention it was read in.
        frame: String,
        /// The transform from the source mesh's frame that moved the grasps into the object
        /// frame (`None`: given in the object frame; tables written before it was recorded).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        moved_by: Option<crate::objects::import::SourceFrame>,
    },
}

impl GraspOrigin {
    /// A short description for messages.
    pub fn describe(&self) -> String {
        match self {
            GraspOrigin::Sampled { seed, .. } => format!("sampled candidates, seed {seed}"),
            GraspOrigin::Imported { path, .. } => format!("grasps imported from {path}"),
        }
    }

    /// The seed recorded with the table (0 for imported grasps, which involve no randomness).
    pub fn seed(&self) -> u64 {
        match self {
            GraspOrigin::Sampled { seed, .. } => *seed,
            GraspOrigin::Imported { .. } => 0,
        }
    }
}

/// Counts of a table.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct GraspSummary {
    /// Grasps tried.
    pub candidates: usize,
    /// Successes.
    pub positives: usize,
    /// Successes that pass the filter.
    pub positives_filtered: usize,
    /// Failures per stage name.
    pub failures_by_stage: BTreeMap<String, usize>,
    /// (tried, successes) per source name.
    pub by_source: BTreeMap<String, (usize, usize)>,
}

/// The manifest of a grasp-table folder.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GraspManifest {
    /// Object name.
    pub object: String,
    /// The object's mesh hash (its asset manifest's `mesh_sha256`).
    pub object_mesh_sha256: String,
    /// The hashes of the convex parts the trials simulated (its manifest's `parts_sha256`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub object_parts_sha256: Vec<String>,
    /// Where the grasps came from.
    pub origin: GraspOrigin,
    /// The trial's parameters.
    pub shake: ShakeOptions,
    /// Every physical parameter of the trial, read from the compiled MuJoCo model.
    pub physical_parameters: Vec<(String, f64)>,
    /// Counts.
    pub summary: GraspSummary,
    /// SHA-256 of grasps.parquet.
    pub table_sha256: String,
    /// Toolkit version.
    pub ngdf_version: String,
    /// MuJoCo version that ran the trials.
    pub mujoco_version: String,
}

/// A grasp table and its manifest.
#[derive(Debug, Clone, PartialEq)]
pub struct GraspTable {
    /// The manifest.
    pub manifest: GraspManifest,
    /// The grasps, by id.
    pub records: Vec<GraspRecord>,
}

/// Counts of `records`.
pub fn summarize(records: &[GraspRecord]) -> GraspSummary {
    let mut failures_by_stage: BTreeMap<String, usize> =
        Stage::ALL.iter().map(|s| (s.name().to_string(), 0)).collect();
    let mut by_source: BTreeMap<String, (usize, usize)> = BTreeMap::new();
    for r in records {
        if let Some(s) = r.failed_stage {
            *failures_by_stage.entry(s.name().to_string()).or_default() += 1;
        }
        let e = by_source.entry(r.source.name().to_string()).or_default();
        e.0 += 1;
        e.1 += usize::from(r.success);
    }
    GraspSummary {
        candidates: records.len(),
        positives: records.iter().filter(|r| r.success).count(),
        positives_filtered: records.iter().filter(|r| r.positive_filtered()).count(),
        failures_by_stage,
        by_source,
    }
}

/// The records as a table, with the object's name and the seed in every row.
pub fn to_frame(records: &[GraspRecord], object: &str, seed: u64) -> Result<DataFrame> {
    let n = records.len();
    let poses: Vec<Pose> = records.iter().map(|r| r.pose).collect();
    let mut columns = vec![
        Column::new("id".into(), records.iter().map(|r| r.id).collect::<Vec<u32>>()),
        Column::new("object".into(), vec![object; n]),
        Column::new("seed".into(), vec![seed; n]),
        Column::new("source".into(), records.iter().map(|r| r.source.name()).collect::<Vec<_>>()),
    ];
    columns.extend(pose_columns(&poses, Precision::F64));
    columns.extend([
        Column::new("success".into(), records.iter().map(|r| r.success).collect::<Vec<bool>>()),
        Series::new(
            "failed_stage".into(),
            records.iter().map(|r| r.failed_stage.map(Stage::name)).collect::<Vec<_>>(),
        )
        .into(),
        Column::new("final_gap_m".into(), records.iter().map(|r| r.final_gap_m).collect::<Vec<f64>>()),
        Series::new("contact_cosine".into(), records.iter().map(|r| r.contact_cosine).collect::<Vec<_>>())
            .into(),
        Column::new(
            "positive_filtered".into(),
            records.iter().map(|r| r.positive_filtered()).collect::<Vec<bool>>(),
        ),
    ]);
    frame(n, columns, "grasp table")
}

/// Records read back from a table written by [`to_frame`] (named `what` in errors).
/// `failed_stage` and `contact_cosine` may be null (a success; a pad closing on nothing).
pub fn from_frame(df: &DataFrame, what: &str) -> Result<Vec<GraspRecord>> {
    let poses = table::read_poses(df, what)?;
    let ids = table::u32s(df, "id", what)?;
    let success = table::bools(df, "success", what)?;
    let gap = table::f64s(df, "final_gap_m", what)?;
    let cosine = table::optional_f64s(df, "contact_cosine", what)?;
    let stages = table::optional_strs(df, "failed_stage", what)?;
    let sources = table::strs(df, "source", what)?;
    (0..df.height())
        .map(|i| {
            Ok(GraspRecord {
                id: ids[i],
                source: GraspSource::from_name(&sources[i])?,
                pose: poses[i],
                success: success[i],
                failed_stage: stages[i].as_deref().map(Stage::from_name).transpose()?,
                final_gap_m: gap[i],
                contact_cosine: cosine[i],
            })
        })
        .collect()
}

impl GraspTable {
    /// A table of `records` tried on `asset` (summary counted, versions filled in; the table's
    /// hash is set by [`GraspTable::save`]).
    pub fn new(
        asset: &crate::objects::asset::ObjectAsset,
        origin: GraspOrigin,
        shake: ShakeOptions,
        physical_parameters: Vec<(String, f64)>,
        records: Vec<GraspRecord>,
    ) -> Self {
        GraspTable {
            manifest: GraspManifest {
                object: asset.manifest.name.clone(),
                object_mesh_sha256: asset.manifest.mesh_sha256.clone(),
                object_parts_sha256: asset.manifest.parts_sha256.clone(),
                origin,
                shake,
                physical_parameters,
                summary: summarize(&records),
                table_sha256: String::new(),
                ngdf_version: crate::VERSION.to_string(),
                mujoco_version: crate::sim::runtime::linked_version(),
            },
            records,
        }
    }

    /// Writes grasps.parquet, then manifest.json (with the table's hash) into `dir`.
    pub fn save(&mut self, dir: impl AsRef<Path>) -> Result<PathBuf> {
        let dir = dir.as_ref();
        let mut df = to_frame(&self.records, &self.manifest.object, self.manifest.origin.seed())?;
        let bytes = parquet_bytes(&mut df, "grasp table")?;
        self.manifest.table_sha256 = artifact::write_file(dir, "grasps.parquet", &bytes)?;
        artifact::write_manifest(dir, &self.manifest)
    }

    /// The positive grasps of the table, filtered or all.
    pub fn positives(&self, which: Positives) -> Vec<Pose> {
        self.records
            .iter()
            .filter(|r| match which {
                Positives::Filtered => r.positive_filtered(),
                Positives::All => r.success,
            })
            .map(|r| r.pose)
            .collect()
    }
}

impl Manifest for GraspManifest {
    const FILE: &'static str = "manifest.json";
    const KIND: &'static str = "grasp table";
    fn files(&self) -> Vec<Listed> {
        vec![Listed::new("grasps.parquet", &self.table_sha256, "table_sha256")]
    }
}

impl Artifact for GraspTable {
    type Manifest = GraspManifest;

    /// Reads a folder written by [`GraspTable::save`]; an error if the table is not the one the
    /// manifest describes.
    fn load(dir: impl AsRef<Path>) -> Result<Self> {
        let dir = dir.as_ref();
        let manifest: GraspManifest = artifact::read_manifest(dir)?;
        let table = dir.join("grasps.parquet");
        let records = from_frame(&read_parquet(&table)?, &table.display().to_string())?;
        // The counts are recomputed from the verified table, not taken from the manifest.
        let counted = summarize(&records);
        if counted != manifest.summary {
            return Err(Error::stale(
                format!("grasp table {}", dir.display()),
                format!(
                    "its manifest's summary is not its table's: {} candidates and {} positives recorded, the table holds {} and {}",
                    manifest.summary.candidates,
                    manifest.summary.positives,
                    counted.candidates,
                    counted.positives
                ),
            ));
        }
        Ok(GraspTable { manifest, records })
    }
}

#[cfg(test)]
mod tests {
    use super::Positives;

    #[test]
    fn a_positives_name_is_its_serde_name() {
        for p in [Positives::Filtered, Positives::All] {
            assert_eq!(serde_json::to_value(p).unwrap(), serde_json::Value::String(p.name().into()));
        }
    }
}
