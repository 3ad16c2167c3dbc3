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

use std::path::Path;

use polars::prelude::{Column, DataFrame};
use rand::SeedableRng;
use rand::seq::SliceRandom;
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
    if spec.radius_m.is_nan() || spec.radius_m <= 0.0 {
        return Err(Error::invalid("query radius", format!("{} m is not positive", spec.radius_m)));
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
    std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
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
    let mut file = |name: String, rows: usize, make: &mut dyn FnMut() -> Result<DataFrame>| -> Result<()> {
        let path = out.join(&name);
        if !path.is_file() {
            write_parquet(&path, &mut make()?)?;
        }
        files.push(ShardEntry { file: name, rows, sha256: file_sha256(&path)? });
        done += 1;
        on_shard(done, total);
        Ok(())
    };
    let val_every =
        if spec.val_fraction > 0.0 { (1.0 / spec.val_fraction).round() as usize } else { usize::MAX };
    for s in 0..n_shards {
        let lo = s * spec.shard_rows;
        let rows = spec.shard_rows.min(spec.queries - lo);
        file(format!("queries_{s:03}.parquet"), rows, &mut || {
            let mut rng = stream_rng(spec.seed, STREAM_SHARD0 + s as u64);
            let poses: Vec<Pose> =
                (0..rows).map(|_| uniform_pose_in_ball(&mut rng, &centroid, spec.radius_m)).collect();
            let labels = set.label_all(&poses, Search::Tree);
            // Every `val_every`-th query, by global index, validates.
            let val: Vec<bool> = (lo..lo + rows).map(|i| i % val_every == val_every - 1).collect();
            pose_frame(&poses, &labels, &val)
        })?;
    }
    let mut order: Vec<usize> = (0..positives.len()).collect();
    order.shuffle(&mut stream_rng(spec.seed, STREAM_SPLIT));
    let n_val = (positives.len() as f64 * spec.val_fraction).round() as usize;
    let mut val_grasp = vec![false; positives.len()];
    for &i in &order[..n_val] {
        val_grasp[i] = true;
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
        let views =
            render_views(&asset.mesh, &spec.views, stream_rng(spec.seed, STREAM_VIEWS).next_u64_seed())?;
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
    Ok(manifest)
}

trait SeedFromRng {
    fn next_u64_seed(self) -> u64;
}

impl SeedFromRng for ChaCha8Rng {
    fn next_u64_seed(mut self) -> u64 {
        rand::RngCore::next_u64(&mut self)
    }
}
