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
//! Queries: PROTOCOL.md's are uniform in a 0.5 m ball (`near_fraction` 0, the default). With
//! `near_fraction` > 0 that share of the queries are instead training positives (or their flips)
//! moved by a random offset and turn ([`NearGrasps`]): samples near the zero level set, where
//! the level-set optimiser ends, which uniform queries almost never reach. A model trained for
//! far fewer steps than the original's million needs them (see experiments/table1.toml).

use std::path::Path;

use polars::prelude::{Column, DataFrame};
use rand::Rng;
use rand::seq::SliceRandom;
use serde::{Deserialize, Serialize};

use super::labels::{GraspSet, Label, Search};
use super::views::{ViewOptions, render_views};
use crate::geometry::Pose;
use crate::geometry::pose::to_pos_quat_wxyz;
use crate::geometry::random::uniform_pose_in_ball;
use crate::geometry::random::{Stream, stream_rng, stream_seed};
use crate::grasps::table::{GraspTable, Positives};
use crate::io::table::{self, Precision, frame, pose_columns};
use crate::io::{Artifact, Listed, Manifest, artifact, file_sha256, parquet_bytes, read_json, write_json};
use crate::objects::asset::ObjectAsset;
use crate::{Error, Result};

/// Parameters of a training set.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrainingSetSpec {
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

impl Default for TrainingSetSpec {
    fn default() -> Self {
        TrainingSetSpec {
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
    pub spec: TrainingSetSpec,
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

impl TrainingSetSpec {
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
pub fn split_validation(positives: usize, spec: &TrainingSetSpec) -> Vec<bool> {
    let mut order: Vec<usize> = (0..positives).collect();
    order.shuffle(&mut stream_rng(spec.seed, Stream::ValidationSplit));
    let n_val = (positives as f64 * spec.val_fraction).round() as usize;
    let mut val = vec![false; positives];
    for &i in &order[..n_val] {
        val[i] = true;
    }
    val
}

/// What the query shards draw from: the grasp set, the grasps near-grasp queries start from
/// (training positives and their flips), the ball's centre.
struct QuerySource<'a> {
    set: &'a GraspSet,
    near_from: Vec<usize>,
    centre: nalgebra::Point3<f64>,
}

impl QuerySource<'_> {
    /// Query shard `s`: its poses from its own stream, their labels, and which validate (every
    /// `1 / val_fraction`-th query by global index).
    fn shard(&self, spec: &TrainingSetSpec, s: usize) -> (Vec<Pose>, Vec<(usize, Label)>, Vec<bool>) {
        let lo = s * spec.shard_rows;
        let rows = spec.shard_rows.min(spec.queries - lo);
        let mut rng = stream_rng(spec.seed, Stream::QueryShard(s as u64));
        let poses: Vec<Pose> = (0..rows)
            .map(|_| {
                if spec.near_fraction > 0.0 && rng.random_bool(spec.near_fraction) {
                    let g = self.near_from[rng.random_range(0..self.near_from.len())];
                    spec.near.sample(&mut rng, self.set.pose(g))
                } else {
                    uniform_pose_in_ball(&mut rng, &self.centre, spec.radius_m)
                }
            })
            .collect();
        let labels = self.set.label_all(&poses, Search::Tree);
        let val_every =
            if spec.val_fraction > 0.0 { (1.0 / spec.val_fraction).round() as usize } else { usize::MAX };
        let val: Vec<bool> = (lo..lo + rows).map(|i| i % val_every == val_every - 1).collect();
        (poses, labels, val)
    }

    /// The held-out evaluation queries, uniform in the ball, and their labels.
    fn eval_queries(&self, spec: &TrainingSetSpec) -> (Vec<Pose>, Vec<(usize, Label)>) {
        let mut rng = stream_rng(spec.seed, Stream::EvalQueries);
        let poses: Vec<Pose> = (0..spec.eval_queries)
            .map(|_| uniform_pose_in_ball(&mut rng, &self.centre, spec.radius_m))
            .collect();
        let labels = self.set.label_all(&poses, Search::Tree);
        (poses, labels)
    }
}

/// The training views as their two files: the points (`views.parquet`) and each view's object
/// pose and camera (`views.json`).
fn views_files(views: &[super::views::View]) -> Result<(Vec<u8>, Vec<u8>)> {
    let poses: Vec<([f64; 3], [f64; 4], usize)> = views
        .iter()
        .map(|v| (to_pos_quat_wxyz(&v.object_pose).0, to_pos_quat_wxyz(&v.object_pose).1, v.camera))
        .collect();
    let json = serde_json::to_vec_pretty(&poses).map_err(Error::json("training views"))?;
    let idx: Vec<u32> =
        views.iter().enumerate().flat_map(|(i, v)| std::iter::repeat_n(i as u32, v.points.len())).collect();
    let pts: Vec<_> = views.iter().flat_map(|v| v.points.iter().copied()).collect();
    let cols = vec![
        Column::new("view".into(), idx),
        Column::new("x".into(), pts.iter().map(|p| p.x as f32).collect::<Vec<f32>>()),
        Column::new("y".into(), pts.iter().map(|p| p.y as f32).collect::<Vec<f32>>()),
        Column::new("z".into(), pts.iter().map(|p| p.z as f32).collect::<Vec<f32>>()),
    ];
    let parquet = parquet_bytes(&mut frame(pts.len(), cols, "views table")?, "views table")?;
    Ok((parquet, json))
}

/// The files of a set being built, each reused only where a record vouches for it: the finished
/// set's manifest (a file that no longer matches it is an error: the set was altered), or the
/// progress record a killed build left, each file entered once it was written whole. Anything
/// else there is built again.
struct Files<'a> {
    out: &'a Path,
    finished: Option<TrainingSetManifest>,
    vouched: std::collections::BTreeMap<String, String>,
    progress: std::path::PathBuf,
    entries: Vec<ShardEntry>,
    total: usize,
    on_file: &'a mut dyn FnMut(usize, usize),
}

impl<'a> Files<'a> {
    fn open(out: &'a Path, total: usize, on_file: &'a mut dyn FnMut(usize, usize)) -> Result<Self> {
        let finished: Option<TrainingSetManifest> = if artifact::is_present::<TrainingSetManifest>(out) {
            Some(artifact::read_manifest_unverified(out)?)
        } else {
            None
        };
        let progress = out.join("progress.json");
        let vouched = match &finished {
            Some(m) => m.files.iter().map(|f| (f.file.clone(), f.sha256.clone())).collect(),
            None if progress.is_file() => read_json(&progress)?,
            None => Default::default(),
        };
        Ok(Files { out, finished, vouched, progress, entries: Vec::new(), total, on_file })
    }

    /// Whether a build told to stop after `stop_after` files has them.
    fn stopped(&self, stop_after: Option<usize>) -> bool {
        stop_after == Some(self.entries.len())
    }

    fn altered(&self, name: &str) -> Error {
        Error::invalid(
            format!("training set {}", self.out.display()),
            format!(
                "{name} does not match its manifest (its hash differs): the finished set was altered; build into a new folder"
            ),
        )
    }

    /// File `name` of `rows` rows: the one in the folder if vouched for, else `make()`'s bytes.
    /// A finished set from before its views' poses were hashed lists no `views.json`: its file
    /// is kept as it is.
    fn file(&mut self, name: &str, rows: usize, make: &mut dyn FnMut() -> Result<Vec<u8>>) -> Result<()> {
        if self.finished.as_ref().is_some_and(|m| !m.files.iter().any(|f| f.file == name))
            && name == "views.json"
        {
            return Ok(());
        }
        let path = self.out.join(name);
        let existing = if path.is_file() { Some(file_sha256(&path)?) } else { None };
        let sha = match existing {
            Some(sha) if self.vouched.get(name) == Some(&sha) => sha,
            Some(_) if self.finished.is_some() => return Err(self.altered(name)),
            _ => {
                let sha = artifact::write_file(self.out, name, &make()?)?;
                if self.finished.is_some() {
                    // A missing file of a finished set, built again: it must be the same.
                    if self.vouched.get(name) != Some(&sha) {
                        return Err(self.altered(name));
                    }
                } else {
                    self.vouched.insert(name.to_string(), sha.clone());
                    write_json(&self.progress, &self.vouched)?;
                }
                sha
            }
        };
        self.entries.push(ShardEntry { file: name.to_string(), rows, sha256: sha });
        (self.on_file)(self.entries.len(), self.total);
        Ok(())
    }
}

/// The folder must hold this spec's set or none: a folder holding another spec's shards would
/// mix two sets.
fn claim_folder(out: &Path, spec: &TrainingSetSpec, table: &GraspTable) -> Result<()> {
    let spec_path = out.join("spec.json");
    if spec_path.is_file() {
        let (old_spec, old_table): (TrainingSetSpec, String) = read_json(&spec_path)?;
        if (&old_spec, &old_table) != (spec, &table.manifest.table_sha256) {
            return Err(Error::invalid(
                format!("training-set folder {}", out.display()),
                "holds a set built with other parameters or grasps; choose another folder",
            ));
        }
        Ok(())
    } else {
        write_json(&spec_path, &(spec, &table.manifest.table_sha256))
    }
}

/// The table's positives of `spec.positives` kept by `spec.clearance_m`: an error naming the
/// clearance when it leaves none.
pub fn clear_positives(asset: &ObjectAsset, table: &GraspTable, spec: &TrainingSetSpec) -> Result<Vec<Pose>> {
    let positives = table.positives(spec.positives);
    if spec.clearance_m == 0.0 {
        return Ok(positives);
    }
    let collider = crate::grasps::HandCollider::new(asset)?;
    let n = positives.len();
    let kept: Vec<Pose> =
        positives.into_iter().filter(|g| !collider.open_hand_within(g, spec.clearance_m)).collect();
    if kept.is_empty() {
        return Err(Error::invalid(
            "positive clearance",
            format!(
                "{} m leaves none of {} {n} positives of {}: every one has the open hand nearer the object",
                spec.clearance_m,
                match spec.positives {
                    Positives::Filtered => "the filtered",
                    Positives::All => "the",
                },
                asset.manifest.name
            ),
        ));
    }
    Ok(kept)
}

impl TrainingSet {
    /// Builds (or resumes) the training set of `asset` from its grasp `table` into `out`, and
    /// returns its manifest. `on_file(done, total)` reports progress. A folder that already
    /// holds the finished set is checked file by file against its manifest (a missing file is
    /// made again and must come out the same) and its manifest returned unchanged.
    pub fn build(
        asset: &ObjectAsset,
        table: &GraspTable,
        spec: &TrainingSetSpec,
        out: impl AsRef<Path>,
        on_file: &mut dyn FnMut(usize, usize),
    ) -> Result<TrainingSetManifest> {
        let built = Self::build_until(asset, table, spec, out, on_file, None)?;
        Ok(built.expect("a build without a stop runs to the end"))
    }

    /// [`TrainingSet::build`], stopped once `stop_after` files are in place, as a kill then
    /// would stop it (for the tests that kill a build at every file); `None` when stopped.
    #[doc(hidden)]
    pub fn build_until(
        asset: &ObjectAsset,
        table: &GraspTable,
        spec: &TrainingSetSpec,
        out: impl AsRef<Path>,
        on_file: &mut dyn FnMut(usize, usize),
        stop_after: Option<usize>,
    ) -> Result<Option<TrainingSetManifest>> {
        let out = out.as_ref();
        spec.check()?;
        spec.check_size(out)?;
        if table.manifest.object_mesh_sha256 != asset.manifest.mesh_sha256 {
            return Err(Error::invalid(
                "grasp table",
                format!("was made for another mesh than object {}'s", asset.manifest.name),
            ));
        }
        let _lock = crate::io::FolderLock::acquire(out)?;
        claim_folder(out, spec, table)?;

        let positives = clear_positives(asset, table, spec)?;
        let set = GraspSet::new(&positives)?;
        let centre =
            asset.mesh.volume_centroid().ok_or_else(|| Error::invalid("object mesh", "has no volume"))?;
        let val_grasp = split_validation(positives.len(), spec);
        let near_from: Vec<usize> = (0..set.len()).filter(|&i| !val_grasp[i / 2]).collect();
        if spec.near_fraction > 0.0 && near_from.is_empty() {
            return Err(Error::invalid(
                "near fraction",
                "is above 0 but no training positive is left to sample near",
            ));
        }
        let source = QuerySource { set: &set, near_from, centre };
        let n_shards = spec.queries.div_ceil(spec.shard_rows);
        let mut files = Files::open(out, n_shards + 4, on_file)?;
        for s in 0..n_shards {
            let rows = spec.shard_rows.min(spec.queries - s * spec.shard_rows);
            files.file(&format!("queries_{s:03}.parquet"), rows, &mut || {
                let (poses, labels, val) = source.shard(spec, s);
                parquet_bytes(&mut pose_frame(&poses, &labels, &val)?, "training-set shard")
            })?;
            if files.stopped(stop_after) {
                return Ok(None);
            }
        }
        files.file("positives.parquet", set.len(), &mut || {
            let poses: Vec<Pose> = (0..set.len()).map(|i| *set.pose(i)).collect();
            let labels: Vec<(usize, Label)> = (0..set.len()).map(|i| (i, [0.0; 5])).collect();
            let val: Vec<bool> = (0..set.len()).map(|i| val_grasp[i / 2]).collect();
            parquet_bytes(&mut pose_frame(&poses, &labels, &val)?, "positives table")
        })?;
        if files.stopped(stop_after) {
            return Ok(None);
        }
        files.file("eval_queries.parquet", spec.eval_queries, &mut || {
            let (poses, labels) = source.eval_queries(spec);
            parquet_bytes(&mut pose_frame(&poses, &labels, &vec![true; poses.len()])?, "evaluation queries")
        })?;
        if files.stopped(stop_after) {
            return Ok(None);
        }
        // Both view files come from one render, made at most once.
        let mut rendered: Option<(Vec<u8>, Vec<u8>)> = None;
        let mut render = |json: bool| -> Result<Vec<u8>> {
            if rendered.is_none() {
                let views =
                    render_views(&asset.mesh, &spec.views, stream_seed(spec.seed, Stream::TrainingViews))?;
                rendered = Some(views_files(&views)?);
            }
            let (parquet, poses) = rendered.as_ref().expect("rendered above");
            Ok(if json { poses.clone() } else { parquet.clone() })
        };
        let view_points = spec.views.total() * spec.views.points;
        files.file("views.parquet", view_points, &mut || render(false))?;
        if files.stopped(stop_after) {
            return Ok(None);
        }
        files.file("views.json", spec.views.total(), &mut || render(true))?;
        if files.stopped(stop_after) {
            return Ok(None);
        }
        if let Some(finished) = files.finished.take() {
            return Ok(Some(finished));
        }
        let manifest = TrainingSetManifest {
            spec: *spec,
            object: asset.manifest.name.clone(),
            object_mesh_sha256: asset.manifest.mesh_sha256.clone(),
            grasp_table_sha256: table.manifest.table_sha256.clone(),
            centre_m: [centre.x, centre.y, centre.z],
            positives: positives.len(),
            files: files.entries,
            ngdf_version: crate::VERSION.to_string(),
        };
        artifact::write_manifest(out, &manifest)?;
        // The manifest vouches for the files now.
        let _ = std::fs::remove_file(out.join("progress.json"));
        Ok(Some(manifest))
    }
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
