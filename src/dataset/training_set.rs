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
//! - `views.parquet`: `view`, `x y z` (world frame, m), and `views.json`: each view's object pose;
//! - `manifest.json`, written last: a folder with it is complete.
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
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::labels::{GraspSet, Label, Search};
use super::views::{ViewOptions, render_views};
use crate::geometry::Pose;
use crate::geometry::pose::to_pos_quat_wxyz;
use crate::geometry::random::uniform_pose_in_ball;
use crate::grasps::table::{GraspTable, Positives};
use crate::io::{file_sha256, read_json, write_json, write_parquet};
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
        }
    }
}

/// A shard file and its hash.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShardEntry {
    /// File name in the folder.
    pub file: String,
    /// Rows.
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

fn stream_rng(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    rng
}

const STREAM_SPLIT: u64 = 1;
const STREAM_EVAL: u64 = 2;
const STREAM_VIEWS: u64 = 3;
const STREAM_SHARD0: u64 = 1000;

/// Rows of labelled poses as a table.
fn pose_frame(poses: &[Pose], labels: &[(usize, Label)], val: &[bool]) -> Result<DataFrame> {
    let n = poses.len();
    let pq: Vec<([f64; 3], [f64; 4])> = poses.iter().map(to_pos_quat_wxyz).collect();
    let mut cols = Vec::with_capacity(14);
    for (k, name) in ["px", "py", "pz"].iter().enumerate() {
        cols.push(Column::new((*name).into(), pq.iter().map(|p| p.0[k] as f32).collect::<Vec<f32>>()));
    }
    for (k, name) in ["qw", "qx", "qy", "qz"].iter().enumerate() {
        cols.push(Column::new((*name).into(), pq.iter().map(|p| p.1[k] as f32).collect::<Vec<f32>>()));
    }
    for k in 0..labels.first().map_or(5, |l| l.1.len()) {
        cols.push(Column::new(
            format!("d{k}").into(),
            labels.iter().map(|l| l.1[k] as f32).collect::<Vec<f32>>(),
        ));
    }
    cols.push(Column::new("nearest".into(), labels.iter().map(|l| l.0 as u32).collect::<Vec<u32>>()));
    cols.push(Column::new("val".into(), val.to_vec()));
    DataFrame::new(n, cols).map_err(|e| Error::invalid("training-set table", e.to_string()))
}

/// Builds (or resumes) the training set of `asset` from its grasp `table` into `out_dir`.
/// `on_shard(done, total)` reports progress.
pub fn build_training_set(
    asset: &ObjectAsset,
    table: &GraspTable,
    spec: &TrainingSetSpec,
    out_dir: impl AsRef<Path>,
    on_shard: &mut dyn FnMut(usize, usize),
) -> Result<TrainingSetManifest> {
    let out = out_dir.as_ref();
    if spec.shard_rows == 0 || spec.queries == 0 {
        return Err(Error::invalid("training set", "queries and shard rows must be at least 1"));
    }
    // In memory: a shard's or the evaluation queries' poses and labels, and their columns (about
    // 300 bytes a row); on disk, about 60 bytes a query.
    crate::io::check_memory(
        &format!("training set shard rows {} / eval queries {}", spec.shard_rows, spec.eval_queries),
        spec.shard_rows.max(spec.eval_queries) as f64 * 300.0,
    )?;
    crate::io::check_disk(
        out,
        &format!("training set queries {}", spec.queries),
        spec.queries as f64 * 60.0,
    )?;
    if spec.radius_m.is_nan() || spec.radius_m <= 0.0 {
        return Err(Error::invalid("query radius", format!("{} m is not positive", spec.radius_m)));
    }
    if !(0.0..=1.0).contains(&spec.near_fraction) {
        return Err(Error::invalid("near fraction", format!("{} is not in [0, 1]", spec.near_fraction)));
    }
    if !(spec.near.position_m >= 0.0 && spec.near.angle_rad >= 0.0) {
        return Err(Error::invalid(
            "near-grasp spread",
            format!("{:?} is not finite and non-negative", spec.near),
        ));
    }
    if !(0.0..1.0).contains(&spec.val_fraction) {
        return Err(Error::invalid("validation fraction", format!("{} is not in [0, 1)", spec.val_fraction)));
    }
    if table.manifest.object_mesh_sha256 != asset.manifest.mesh_sha256 {
        return Err(Error::invalid(
            "grasp table",
            format!("was made for another mesh than object {}'s", asset.manifest.name),
        ));
    }
    let _lock = crate::io::FolderLock::acquire(out)?;
    // A folder holding another spec's shards would mix two sets: refuse it.
    let spec_path = out.join("spec.json");
    let key = (spec, &table.manifest.table_sha256);
    if spec_path.is_file() {
        let (old_spec, old_table): (TrainingSetSpec, String) = read_json(&spec_path)?;
        if (&old_spec, &old_table) != (spec, &table.manifest.table_sha256) {
            return Err(Error::invalid(
                format!("training-set folder {}", out.display()),
                "holds a set built with other parameters or grasps; choose another folder",
            ));
        }
    } else {
        write_json(&spec_path, &key)?;
    }

    let positives = table.positives(spec.positives);
    let set = GraspSet::new(&positives)?;
    let centroid =
        asset.mesh.volume_centroid().ok_or_else(|| Error::invalid("object mesh", "has no volume"))?;
    let n_shards = spec.queries.div_ceil(spec.shard_rows);
    let total = n_shards + 3;
    let mut files = Vec::with_capacity(total);
    let mut done = 0usize;
    // Files already in the folder are reused only where a record vouches for them: the finished
    // set's manifest (a file that no longer matches it is an error: the set was altered), or the
    // progress record a killed build left, each file entered once it was written whole. Anything
    // else there is built again.
    let manifest_path = out.join("manifest.json");
    let finished: Option<TrainingSetManifest> =
        if manifest_path.is_file() { Some(read_json(&manifest_path)?) } else { None };
    let progress_path = out.join("progress.json");
    let mut vouched: std::collections::BTreeMap<String, String> = match &finished {
        Some(m) => m.files.iter().map(|f| (f.file.clone(), f.sha256.clone())).collect(),
        None if progress_path.is_file() => read_json(&progress_path)?,
        None => Default::default(),
    };
    let altered = |name: &str| {
        Error::invalid(
            format!("training set {}", out.display()),
            format!(
                "{name} does not match its manifest (its hash differs): the finished set was altered; build into a new folder"
            ),
        )
    };
    let mut file = |name: String, rows: usize, make: &mut dyn FnMut() -> Result<DataFrame>| -> Result<()> {
        let path = out.join(&name);
        let existing = if path.is_file() { Some(file_sha256(&path)?) } else { None };
        let sha = match existing {
            Some(sha) if vouched.get(&name) == Some(&sha) => sha,
            Some(_) if finished.is_some() => return Err(altered(&name)),
            _ => {
                write_parquet(&path, &mut make()?)?;
                let sha = file_sha256(&path)?;
                if finished.is_some() {
                    // A missing file of a finished set, built again: it must be the same.
                    if vouched.get(&name) != Some(&sha) {
                        return Err(altered(&name));
                    }
                } else {
                    vouched.insert(name.clone(), sha.clone());
                    write_json(&progress_path, &vouched)?;
                }
                sha
            }
        };
        files.push(ShardEntry { file: name, rows, sha256: sha });
        done += 1;
        on_shard(done, total);
        Ok(())
    };
    let mut order: Vec<usize> = (0..positives.len()).collect();
    order.shuffle(&mut stream_rng(spec.seed, STREAM_SPLIT));
    let n_val = (positives.len() as f64 * spec.val_fraction).round() as usize;
    let mut val_grasp = vec![false; positives.len()];
    for &i in &order[..n_val] {
        val_grasp[i] = true;
    }
    // The grasps near-grasp queries start from: training positives and their flips.
    let near_from: Vec<usize> = (0..set.len()).filter(|&i| !val_grasp[i / 2]).collect();
    if spec.near_fraction > 0.0 && near_from.is_empty() {
        return Err(Error::invalid(
            "near fraction",
            "is above 0 but no training positive is left to sample near",
        ));
    }
    let val_every =
        if spec.val_fraction > 0.0 { (1.0 / spec.val_fraction).round() as usize } else { usize::MAX };
    for s in 0..n_shards {
        let lo = s * spec.shard_rows;
        let rows = spec.shard_rows.min(spec.queries - lo);
        file(format!("queries_{s:03}.parquet"), rows, &mut || {
            let mut rng = stream_rng(spec.seed, STREAM_SHARD0 + s as u64);
            let poses: Vec<Pose> = (0..rows)
                .map(|_| {
                    if spec.near_fraction > 0.0 && rng.random_bool(spec.near_fraction) {
                        let g = near_from[rng.random_range(0..near_from.len())];
                        spec.near.sample(&mut rng, set.pose(g))
                    } else {
                        uniform_pose_in_ball(&mut rng, &centroid, spec.radius_m)
                    }
                })
                .collect();
            let labels = set.label_all(&poses, Search::Tree);
            // Every `val_every`-th query, by global index, validates.
            let val: Vec<bool> = (lo..lo + rows).map(|i| i % val_every == val_every - 1).collect();
            pose_frame(&poses, &labels, &val)
        })?;
    }
    file("positives.parquet".into(), set.len(), &mut || {
        let poses: Vec<Pose> = (0..set.len()).map(|i| *set.pose(i)).collect();
        let labels: Vec<(usize, Label)> = (0..set.len()).map(|i| (i, [0.0; 5])).collect();
        let val: Vec<bool> = (0..set.len()).map(|i| val_grasp[i / 2]).collect();
        pose_frame(&poses, &labels, &val)
    })?;
    file("eval_queries.parquet".into(), spec.eval_queries, &mut || {
        let mut rng = stream_rng(spec.seed, STREAM_EVAL);
        let poses: Vec<Pose> = (0..spec.eval_queries)
            .map(|_| uniform_pose_in_ball(&mut rng, &centroid, spec.radius_m))
            .collect();
        let labels = set.label_all(&poses, Search::Tree);
        pose_frame(&poses, &labels, &vec![true; poses.len()])
    })?;
    let views_json = out.join("views.json");
    file("views.parquet".into(), spec.views.views * spec.views.points, &mut || {
        let views = render_views(
            &asset.mesh,
            &spec.views,
            rand::RngCore::next_u64(&mut stream_rng(spec.seed, STREAM_VIEWS)),
        )?;
        let poses: Vec<([f64; 3], [f64; 4], usize)> = views
            .iter()
            .map(|v| (to_pos_quat_wxyz(&v.object_pose).0, to_pos_quat_wxyz(&v.object_pose).1, v.camera))
            .collect();
        write_json(&views_json, &poses)?;
        let idx: Vec<u32> = views
            .iter()
            .enumerate()
            .flat_map(|(i, v)| std::iter::repeat_n(i as u32, v.points.len()))
            .collect();
        let pts: Vec<_> = views.iter().flat_map(|v| v.points.iter().copied()).collect();
        let n = pts.len();
        let cols = vec![
            Column::new("view".into(), idx),
            Column::new("x".into(), pts.iter().map(|p| p.x as f32).collect::<Vec<f32>>()),
            Column::new("y".into(), pts.iter().map(|p| p.y as f32).collect::<Vec<f32>>()),
            Column::new("z".into(), pts.iter().map(|p| p.z as f32).collect::<Vec<f32>>()),
        ];
        DataFrame::new(n, cols).map_err(|e| Error::invalid("views table", e.to_string()))
    })?;
    let manifest = TrainingSetManifest {
        spec: *spec,
        object: asset.manifest.name.clone(),
        object_mesh_sha256: asset.manifest.mesh_sha256.clone(),
        grasp_table_sha256: table.manifest.table_sha256.clone(),
        centre_m: [centroid.x, centroid.y, centroid.z],
        positives: positives.len(),
        files,
        ngdf_version: crate::VERSION.to_string(),
    };
    write_json(out.join("manifest.json"), &manifest)?;
    // The manifest vouches for the files now.
    let _ = std::fs::remove_file(&progress_path);
    Ok(manifest)
}

/// A training set read back into memory, every file checked against the manifest's hashes.
#[derive(Debug, Clone)]
pub struct LoadedSet {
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

impl LoadedSet {
    /// The positives (without their flips) outside the validation split.
    pub fn train_positives(&self) -> Vec<Pose> {
        self.grasps.iter().step_by(2).filter(|g| !g.1).map(|g| g.0).collect()
    }
}

fn column_f32(df: &DataFrame, name: &str, what: &str) -> Result<Vec<f32>> {
    let bad = |e: polars::error::PolarsError| Error::invalid(what.to_string(), e.to_string());
    df.column(name)
        .map_err(bad)?
        .f32()
        .map_err(bad)?
        .iter()
        .enumerate()
        .map(|(i, v)| v.ok_or_else(|| Error::invalid(what.to_string(), format!("row {i}: {name} is null"))))
        .collect()
}

fn read_poses(df: &DataFrame, what: &str) -> Result<Vec<Pose>> {
    let cols: Vec<Vec<f32>> = ["px", "py", "pz", "qw", "qx", "qy", "qz"]
        .iter()
        .map(|c| column_f32(df, c, what))
        .collect::<Result<_>>()?;
    (0..df.height())
        .map(|i| {
            let q = nalgebra::Quaternion::new(
                cols[3][i] as f64,
                cols[4][i] as f64,
                cols[5][i] as f64,
                cols[6][i] as f64,
            );
            if (q.norm() - 1.0).abs() > 1e-4 {
                return Err(Error::invalid(
                    what.to_string(),
                    format!("row {i}: quaternion of norm {}", q.norm()),
                ));
            }
            Ok(Pose::from_parts(
                nalgebra::Translation3::new(cols[0][i] as f64, cols[1][i] as f64, cols[2][i] as f64),
                nalgebra::UnitQuaternion::new_normalize(q),
            ))
        })
        .collect()
}

fn read_flags(df: &DataFrame, name: &str, what: &str) -> Result<Vec<bool>> {
    let bad = |e: polars::error::PolarsError| Error::invalid(what.to_string(), e.to_string());
    Ok(df.column(name).map_err(bad)?.bool().map_err(bad)?.iter().map(|v| v.unwrap_or(false)).collect())
}

fn read_u32(df: &DataFrame, name: &str, what: &str) -> Result<Vec<u32>> {
    let bad = |e: polars::error::PolarsError| Error::invalid(what.to_string(), e.to_string());
    Ok(df.column(name).map_err(bad)?.u32().map_err(bad)?.iter().map(|v| v.unwrap_or(0)).collect())
}

/// Reads a training-set folder written by [`build_training_set`].
pub fn load_training_set(dir: impl AsRef<Path>) -> Result<LoadedSet> {
    let dir = dir.as_ref();
    let manifest_path = dir.join("manifest.json");
    let manifest: TrainingSetManifest = read_json(&manifest_path)?;
    let manifest_sha256 = file_sha256(&manifest_path)?;
    let mut queries = Vec::new();
    let mut grasps = Vec::new();
    let mut eval_queries = Vec::new();
    let mut views = Vec::new();
    for entry in &manifest.files {
        let path = dir.join(&entry.file);
        crate::io::verify_file_sha256(&path, &entry.sha256, "training-set file", "sha256")?;
        let what = path.display().to_string();
        let df = crate::io::read_parquet(&path)?;
        if entry.file.starts_with("queries_") {
            let poses = read_poses(&df, &what)?;
            let nearest = read_u32(&df, "nearest", &what)?;
            let val = read_flags(&df, "val", &what)?;
            queries.extend(poses.into_iter().zip(nearest).zip(val).map(|((p, n), v)| (p, n, v)));
        } else if entry.file == "positives.parquet" {
            let poses = read_poses(&df, &what)?;
            let val = read_flags(&df, "val", &what)?;
            grasps.extend(poses.into_iter().zip(val));
        } else if entry.file == "eval_queries.parquet" {
            eval_queries = read_poses(&df, &what)?;
        } else if entry.file == "views.parquet" {
            let poses: Vec<([f64; 3], [f64; 4], usize)> = read_json(dir.join("views.json"))?;
            let idx = read_u32(&df, "view", &what)?;
            let xyz: Vec<Vec<f32>> =
                ["x", "y", "z"].iter().map(|c| column_f32(&df, c, &what)).collect::<Result<_>>()?;
            views = poses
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
                .collect::<Result<_>>()?;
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
    Ok(LoadedSet { manifest, manifest_sha256, queries, grasps, eval_queries, views })
}
