//! Building a training set into its folder, shard by shard and resumable: the query source, the
//! files written in order, the claim on the folder and the positives kept clear of the object.

use crate::dataset::labels::{GraspSet, Label, Search};
use crate::dataset::views::render_views;
use crate::geometry::Pose;
use crate::geometry::pose::to_pos_quat_wxyz;
use crate::geometry::random::uniform_pose_in_ball;
use crate::geometry::random::{Stream, stream_rng, stream_seed};
use crate::grasps::table::{GraspTable, Positives};
use crate::io::table::frame;
use crate::io::{artifact, file_sha256, parquet_bytes, read_json, write_json};
use crate::objects::asset::ObjectAsset;
use crate::{Error, Result};
use polars::prelude::Column;
use rand::Rng;
use std::path::Path;

use super::*;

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
    fn shard(&self, spec: &TrainingSetOptions, s: usize) -> (Vec<Pose>, Vec<(usize, Label)>, Vec<bool>) {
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
    fn eval_queries(&self, spec: &TrainingSetOptions) -> (Vec<Pose>, Vec<(usize, Label)>) {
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
fn views_files(views: &[crate::dataset::views::View]) -> Result<(Vec<u8>, Vec<u8>)> {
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
        Error::stale(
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
fn claim_folder(out: &Path, spec: &TrainingSetOptions, table: &GraspTable) -> Result<()> {
    let spec_path = out.join("spec.json");
    if spec_path.is_file() {
        let (old_spec, old_table): (TrainingSetOptions, String) = read_json(&spec_path)?;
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
pub fn clear_positives(
    asset: &ObjectAsset,
    table: &GraspTable,
    spec: &TrainingSetOptions,
) -> Result<Vec<Pose>> {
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
        spec: &TrainingSetOptions,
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
        spec: &TrainingSetOptions,
        out: impl AsRef<Path>,
        on_file: &mut dyn FnMut(usize, usize),
        stop_after: Option<usize>,
    ) -> Result<Option<TrainingSetManifest>> {
        let out = out.as_ref();
        spec.check()?;
        spec.check_size(out)?;
        crate::io::artifact::same_object(
            "grasp table",
            &table.manifest.object_mesh_sha256,
            &asset.manifest.name,
            &asset.manifest.mesh_sha256,
        )?;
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
