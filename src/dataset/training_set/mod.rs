//! A training set for one object: labelled query poses in shards, the positives as zero-label
//! samples, held-out evaluation queries and training views, with a JSON manifest of every
//! parameter, seed, version and content hash.
//!
//! Files of a training-set folder:
//! - `queries_NNN.parquet`: `px py pz qw qx qy qz` (the query pose, object frame), `d0..d4`
//!   (its label, m), `nearest` (index into the grasp set: 2i positive i, 2i+1 its flip), `val`
//!   (bool: in the 5% validation split);
//! - `positives.parquet`: the positives and their flips, same columns, labels 0;
//! - `eval_queries.parquet`: held-out queries (same columns, never trained on);
//! - `views.parquet`: `view`, `x y z` (world frame, m), and `views.json`: each view's object pose
//!   (listed in the manifest with its hash; a set built before it was listed lists only its
//!   Parquet files, and its views.json is read unverified);
//! - `manifest.json`, written last: a folder with it is complete (see [`crate::io::artifact`]).
//!
//! Each shard is written atomically and draws its queries from its own random stream, so a
//! killed build resumes at the first missing shard and produces the same files.
//!
//! Validation: 5% of the queries and 5% of the positives (chosen by the seed) are marked `val`;
//! every label is the distance to the whole positive set, the field's ground truth.
//!
//! Queries: docs/protocol.md's are uniform in a 0.5 m ball (`near_fraction` 0, the default). With
//! `near_fraction` > 0 that share of the queries are instead training positives (or their flips)
//! moved by a random offset and turn ([`NearGrasps`]): samples near the zero level set, where
//! the level-set optimiser ends, which uniform queries almost never reach. A model trained for
//! far fewer steps than the original's million needs them (see experiments/configs/table1/table1.toml).

use std::path::Path;

use polars::prelude::{Column, DataFrame};
use rand::seq::SliceRandom;
use serde::{Deserialize, Serialize};

use super::labels::Label;
use super::views::ViewOptions;
use crate::geometry::Pose;
use crate::geometry::random::{Stream, stream_rng};
use crate::grasps::table::Positives;
use crate::io::table::{self, Precision, frame, pose_columns};
use crate::io::{Artifact, Listed, Manifest, artifact, read_json};
use crate::{Error, Result};

mod build;

pub use build::clear_positives;

/// Parameters of a training set.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrainingSetOptions {
    /// Query poses (the original used about 1M).
    pub queries: usize,
    /// Queries per shard file.
    pub shard_rows: usize,
    /// Queries are uniform within this distance of the mesh centroid (m).
    pub radius_m: f64,
    /// Filtered or all positives.
    pub positives: Positives,
    /// Share of queries and positives held for validation.
    pub val_fraction: f64,
    /// Held-out evaluation queries.
    pub eval_queries: usize,
    /// Training views.
    pub views: ViewOptions,
    /// The seed of every random choice.
    pub seed: u64,
    /// Share of the queries drawn near training positives instead of in the ball.
    #[serde(default)]
    pub near_fraction: f64,
    /// How far from the positives those queries go.
    #[serde(default)]
    pub near: NearGrasps,
    /// Keep only positives whose open hand stays clear of the object with every box grown by
    /// this much on each side (m; [`crate::grasps::HandCollider::open_hand_within`]), so the
    /// zero set the field learns lies at least this far from a colliding pose (0: every
    /// positive, the paper's choice; absent from the cache key when 0).
    #[serde(default, skip_serializing_if = "crate::io::is_zero")]
    pub clearance_m: f64,
}

/// Queries near the positives: a positive (or flip) outside the validation split, moved by
/// `u * N(0, position_m^2 I)` and turned by `u * N(0, angle_rad^2)` about a uniform axis, with
/// one `u` uniform in [0, 1) per query, so that every scale from the grasp itself outwards is
/// sampled.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct NearGrasps {
    /// Standard deviation of the offset per axis at `u = 1` (m).
    pub position_m: f64,
    /// Standard deviation of the turn at `u = 1` (rad).
    pub angle_rad: f64,
}

impl Default for NearGrasps {
    fn default() -> Self {
        NearGrasps { position_m: 0.05, angle_rad: 0.5 }
    }
}

impl NearGrasps {
    /// A query near `grasp`.
    pub fn sample<R: rand::Rng + ?Sized>(&self, rng: &mut R, grasp: &Pose) -> Pose {
        use rand_distr::{Distribution, StandardNormal};
        let u: f64 = rng.random();
        let mut n = || -> f64 { StandardNormal.sample(rng) };
        let offset = nalgebra::Vector3::new(n(), n(), n()) * (u * self.position_m);
        let axis = nalgebra::Vector3::new(n(), n(), n());
        let angle = n() * u * self.angle_rad;
        let turn = nalgebra::UnitQuaternion::from_scaled_axis(
            axis.try_normalize(1e-12).unwrap_or_else(nalgebra::Vector3::x) * angle,
        );
        Pose::from_parts((grasp.translation.vector + offset).into(), turn * grasp.rotation)
    }
}

impl Default for TrainingSetOptions {
    fn default() -> Self {
        TrainingSetOptions {
            queries: 1_000_000,
            shard_rows: 250_000,
            radius_m: 0.5,
            positives: Positives::Filtered,
            val_fraction: 0.05,
            eval_queries: 1000,
            views: ViewOptions::default(),
            seed: 0,
            near_fraction: 0.0,
            near: NearGrasps::default(),
            clearance_m: 0.0,
        }
    }
}

/// A shard file and its hash.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShardEntry {
    /// File name in the folder.
    pub file: String,
    /// Rows (checked on load; for `views.parquet` the points asked for, for `views.json` the
    /// views).
    pub rows: usize,
    /// SHA-256 of the file.
    pub sha256: String,
}

/// The manifest of a training-set folder.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainingSetManifest {
    /// The parameters.
    pub spec: TrainingSetOptions,
    /// Object name.
    pub object: String,
    /// The object's mesh hash.
    pub object_mesh_sha256: String,
    /// The grasp table's hash.
    pub grasp_table_sha256: String,
    /// The ball's centre: the mesh centroid (object frame, m).
    pub centre_m: [f64; 3],
    /// Positives used (before flipping).
    pub positives: usize,
    /// Query shards, then positives, evaluation queries and views.
    pub files: Vec<ShardEntry>,
    /// Toolkit version.
    pub ngdf_version: String,
}

/// Rows of labelled poses as a table.
fn pose_frame(poses: &[Pose], labels: &[(usize, Label)], val: &[bool]) -> Result<DataFrame> {
    let mut cols = pose_columns(poses, Precision::F32);
    for k in 0..labels.first().map_or(5, |l| l.1.len()) {
        cols.push(Column::new(
            format!("d{k}").into(),
            labels.iter().map(|l| l.1[k] as f32).collect::<Vec<f32>>(),
        ));
    }
    cols.push(Column::new("nearest".into(), labels.iter().map(|l| l.0 as u32).collect::<Vec<u32>>()));
    cols.push(Column::new("val".into(), val.to_vec()));
    frame(poses.len(), cols, "training-set table")
}

impl TrainingSetOptions {
    /// An error naming the first setting outside its domain.
    pub fn check(&self) -> Result<()> {
        if self.shard_rows == 0 || self.queries == 0 {
            return Err(Error::invalid("training set", "queries and shard rows must be at least 1"));
        }
        if self.queries > MAX_QUERIES {
            return Err(Error::invalid(
                "training set queries",
                format!(
                    "{} is more than {MAX_QUERIES} (each query is about 60 bytes on disk: {:.0} GB for these)",
                    self.queries,
                    self.queries as f64 * 60.0 / 1e9
                ),
            ));
        }
        if self.radius_m.is_nan() || self.radius_m <= 0.0 {
            return Err(Error::invalid("query radius", format!("{} m is not positive", self.radius_m)));
        }
        if !(0.0..=1.0).contains(&self.near_fraction) {
            return Err(Error::invalid("near fraction", format!("{} is not in [0, 1]", self.near_fraction)));
        }
        if !(self.near.position_m >= 0.0 && self.near.angle_rad >= 0.0) {
            return Err(Error::invalid(
                "near-grasp spread",
                format!("{:?} is not finite and non-negative", self.near),
            ));
        }
        if !(0.0..=0.05).contains(&self.clearance_m) {
            return Err(Error::invalid(
                "positive clearance",
                format!("{} m is not in [0, 0.05] (a margin around the open hand)", self.clearance_m),
            ));
        }
        if !(0.0..1.0).contains(&self.val_fraction) {
            return Err(Error::invalid(
                "validation fraction",
                format!("{} is not in [0, 1)", self.val_fraction),
            ));
        }
        if self.views.total() == 0 || self.views.points == 0 {
            return Err(Error::invalid(
                "training views",
                format!(
                    "{} views of {} points: a set needs at least one view of at least one point (training and evaluation see the object through them)",
                    self.views.total(),
                    self.views.points
                ),
            ));
        }
        Ok(())
    }

    /// Refuses a set larger than the machine: in memory a shard's or the evaluation queries'
    /// poses, labels and columns (about 300 bytes a row); on the disk of `out`, about 60 bytes
    /// a query.
    fn check_size(&self, out: &Path) -> Result<()> {
        if self.views.total() > MAX_VIEWS {
            return Err(Error::invalid(
                "training views",
                format!(
                    "{} views: at most {MAX_VIEWS} (each is a depth image ray-cast in turn, about 0.1 s apiece)",
                    self.views.total()
                ),
            ));
        }
        // The views' points as rendered and written (about 40 bytes each).
        crate::io::check_memory(
            &format!("training views {} x {} points", self.views.total(), self.views.points),
            self.views.total() as f64 * self.views.points as f64 * 40.0,
        )?;
        crate::io::check_memory(
            &format!(
                "training set shard rows {} / eval queries {}",
                self.shard_rows.min(self.queries),
                self.eval_queries
            ),
            // A shard holds at most every query.
            self.shard_rows.min(self.queries).max(self.eval_queries) as f64 * 300.0,
        )?;
        crate::io::check_disk(
            out,
            &format!("training set queries {}", self.queries),
            self.queries as f64 * 60.0,
        )
    }
}

/// The most training views a set may ask for.
pub const MAX_VIEWS: usize = 10_000;

/// The most queries a training set may have (Table I's have 1M).
pub const MAX_QUERIES: usize = 1_000_000_000;

/// Which positives validate: `val_fraction` of them, chosen by the seed's split stream.
pub fn split_validation(positives: usize, spec: &TrainingSetOptions) -> Vec<bool> {
    let mut order: Vec<usize> = (0..positives).collect();
    order.shuffle(&mut stream_rng(spec.seed, Stream::ValidationSplit));
    let n_val = (positives as f64 * spec.val_fraction).round() as usize;
    let mut val = vec![false; positives];
    for &i in &order[..n_val] {
        val[i] = true;
    }
    val
}

/// A training set in memory (read back by [`Artifact::load`], every file checked against the
/// manifest's hashes).
#[derive(Debug, Clone)]
pub struct TrainingSet {
    /// The manifest.
    pub manifest: TrainingSetManifest,
    /// SHA-256 of manifest.json.
    pub manifest_sha256: String,
    /// Query poses (object frame), the index of their nearest grasp, and whether they validate.
    pub queries: Vec<(Pose, u32, bool)>,
    /// The grasp set: positives and their flips (object frame), and whether each validates.
    pub grasps: Vec<(Pose, bool)>,
    /// Held-out evaluation queries (object frame).
    pub eval_queries: Vec<Pose>,
    /// Training views: the object's pose in the world and the cloud (world frame).
    pub views: Vec<(Pose, Vec<nalgebra::Point3<f64>>)>,
}

impl TrainingSet {
    /// The positives (without their flips) outside the validation split.
    pub fn train_positives(&self) -> Vec<Pose> {
        self.grasps.iter().step_by(2).filter(|g| !g.1).map(|g| g.0).collect()
    }
}

impl Manifest for TrainingSetManifest {
    const FILE: &'static str = "manifest.json";
    const KIND: &'static str = "training set";
    fn files(&self) -> Vec<Listed> {
        self.files.iter().map(|f| Listed::new(&f.file, &f.sha256, "sha256")).collect()
    }
}

/// The views of a set: `views.json`'s object poses and `views.parquet`'s points by view.
fn read_views(dir: &Path, df: &DataFrame, what: &str) -> Result<Vec<(Pose, Vec<nalgebra::Point3<f64>>)>> {
    let poses: Vec<([f64; 3], [f64; 4], usize)> = read_json(dir.join("views.json"))?;
    let idx = table::u32s(df, "view", what)?;
    let xyz: Vec<Vec<f32>> =
        ["x", "y", "z"].iter().map(|c| table::f32s(df, c, what)).collect::<Result<_>>()?;
    poses
        .iter()
        .enumerate()
        .map(|(v, (p, q, _))| {
            let pose = crate::geometry::pose::from_pos_quat_wxyz("training view pose", *p, *q)?;
            let pts = (0..idx.len())
                .filter(|&i| idx[i] as usize == v)
                .map(|i| nalgebra::Point3::new(xyz[0][i] as f64, xyz[1][i] as f64, xyz[2][i] as f64))
                .collect();
            Ok((pose, pts))
        })
        .collect()
}

impl Artifact for TrainingSet {
    type Manifest = TrainingSetManifest;

    /// Reads a training-set folder written by [`TrainingSet::build`], every file checked
    /// against the manifest's hashes.
    fn load(dir: impl AsRef<Path>) -> Result<Self> {
        let dir = dir.as_ref();
        let manifest: TrainingSetManifest = artifact::read_manifest(dir)?;
        let manifest_sha256 = artifact::manifest_sha256::<TrainingSetManifest>(dir)?;
        let mut queries = Vec::new();
        let mut grasps = Vec::new();
        let mut eval_queries = Vec::new();
        let mut views = Vec::new();
        for entry in &manifest.files {
            let path = dir.join(&entry.file);
            let what = path.display().to_string();
            if !entry.file.ends_with(".parquet") {
                continue;
            }
            let df = crate::io::read_parquet(&path)?;
            // A view keeps fewer points than asked when its camera sees fewer: the views' row
            // count in the manifest is the one asked for.
            if entry.file != "views.parquet" && df.height() != entry.rows {
                return Err(Error::invalid(
                    format!("training set {}", dir.display()),
                    format!(
                        "{}: the manifest says {} rows, the file holds {}",
                        entry.file,
                        entry.rows,
                        df.height()
                    ),
                ));
            }
            if entry.file.starts_with("queries_") {
                let poses = table::read_poses(&df, &what)?;
                let nearest = table::u32s(&df, "nearest", &what)?;
                let val = table::bools(&df, "val", &what)?;
                queries.extend(poses.into_iter().zip(nearest).zip(val).map(|((p, n), v)| (p, n, v)));
            } else if entry.file == "positives.parquet" {
                let poses = table::read_poses(&df, &what)?;
                let val = table::bools(&df, "val", &what)?;
                grasps.extend(poses.into_iter().zip(val));
            } else if entry.file == "eval_queries.parquet" {
                eval_queries = table::read_poses(&df, &what)?;
            } else if entry.file == "views.parquet" {
                views = read_views(dir, &df, &what)?;
            }
        }
        if grasps.is_empty() || views.is_empty() || queries.is_empty() {
            return Err(Error::invalid(
                format!("training set {}", dir.display()),
                "lacks queries, positives or views",
            ));
        }
        if queries.iter().any(|q| q.1 as usize >= grasps.len()) {
            return Err(Error::invalid(
                format!("training set {}", dir.display()),
                "a query names a grasp it does not have",
            ));
        }
        Ok(TrainingSet { manifest, manifest_sha256, queries, grasps, eval_queries, views })
    }
}
