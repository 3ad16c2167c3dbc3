//! Relabelling: the shaking trial run on every candidate, over all cores, in chunks written
//! atomically as they finish, so that a killed run resumes where it stopped.
//!
//! Each worker owns one MuJoCo state; a trial resets it and depends on its grasp alone, so the
//! table is the same for any number of threads. Chunk files are named by a fingerprint of
//! everything that decides their content (object mesh, candidates, trial parameters, chunk
//! size): a restart with other inputs never reuses them.

use std::path::{Path, PathBuf};

use rayon::prelude::*;
use serde::Serialize;

use super::candidates::Candidate;
use super::contact::finger_contacts;
use super::hand::HandCollider;
use super::shake::{ShakeOptions, ShakeScene};
use super::table::{GraspOrigin, GraspRecord, GraspTable, from_frame, to_frame};
use crate::io::{Artifact, read_parquet, sha256_hex, write_parquet};
use crate::objects::asset::ObjectAsset;
use crate::{Error, Result};

/// How a relabelling run is carried out (none of it changes the table).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunOptions {
    /// Worker threads (`None`: every core).
    pub threads: Option<usize>,
    /// Trials per chunk file.
    pub chunk_size: usize,
    /// Stop after this many chunks have been computed in this call (for budgets, and to test
    /// resumption); `None` runs to the end.
    pub stop_after_chunks: Option<usize>,
    /// Replace a finished table of other inputs already in the folder (otherwise an error).
    pub overwrite: bool,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions { threads: None, chunk_size: 256, stop_after_chunks: None, overwrite: false }
    }
}

/// The end of a relabelling call.
#[derive(Debug, Clone, PartialEq)]
pub enum RelabelOutcome {
    /// Every chunk is done; the table was written.
    Complete(Box<GraspTable>),
    /// Stopped early (see [`RunOptions::stop_after_chunks`]); run again to resume.
    Stopped {
        /// Chunks on disk.
        chunks_done: usize,
        /// Chunks in all.
        chunks_total: usize,
    },
}

#[derive(Serialize)]
struct Fingerprint<'a> {
    mesh_sha256: &'a str,
    parts_sha256: &'a [String],
    origin: &'a GraspOrigin,
    shake: &'a ShakeOptions,
    chunk_size: usize,
    candidates_sha256: String,
}

/// The tag of a relabelling's chunk files: a hash of everything that decides them (the
/// object's mesh and convex parts, the origin, the trial's settings, the chunk size, every
/// candidate's pose and source).
fn chunk_tag(
    asset: &ObjectAsset,
    candidates: &[Candidate],
    origin: &GraspOrigin,
    shake: &ShakeOptions,
    chunk_size: usize,
) -> Result<String> {
    let mut pose_bytes = Vec::with_capacity(candidates.len() * 7 * 8);
    for c in candidates {
        let (p, q) = crate::geometry::pose::to_pos_quat_wxyz(&c.pose);
        for v in p.iter().chain(q.iter()) {
            pose_bytes.extend_from_slice(&v.to_le_bytes());
        }
        pose_bytes.push(c.source as u8);
    }
    let fingerprint = Fingerprint {
        mesh_sha256: &asset.manifest.mesh_sha256,
        parts_sha256: &asset.manifest.parts_sha256,
        origin,
        shake,
        chunk_size,
        candidates_sha256: sha256_hex(&pose_bytes),
    };
    let json = serde_json::to_vec(&fingerprint).map_err(Error::json("relabelling inputs"))?;
    Ok(sha256_hex(&json)[..16].to_string())
}

/// A finished table already in `out_dir`: the same inputs give it back as it is; other inputs
/// (or a table that no longer loads) are refused.
fn finished_table(
    out_dir: &Path,
    asset: &ObjectAsset,
    candidates: &[Candidate],
    origin: &GraspOrigin,
    shake: &ShakeOptions,
) -> Result<GraspTable> {
    let table = GraspTable::load(out_dir).map_err(|e| {
        Error::invalid(
            format!("grasp table folder {}", out_dir.display()),
            format!("holds a table that does not load ({e}); replace it (`--replace`) or remove it"),
        )
    })?;
    let m = &table.manifest;
    let same = m.object_mesh_sha256 == asset.manifest.mesh_sha256
        && m.object_parts_sha256 == asset.manifest.parts_sha256
        && m.origin == *origin
        && m.shake == *shake
        && table.records.len() == candidates.len()
        && table.records.iter().zip(candidates).all(|(r, c)| r.pose == c.pose && r.source == c.source);
    if !same {
        return Err(Error::invalid(
            format!("grasp table folder {}", out_dir.display()),
            format!(
                "already holds a finished table of other inputs ({} grasps of {}, {}); \
                 choose another folder or replace it (`--replace`)",
                table.records.len(),
                m.object,
                m.origin.describe()
            ),
        ));
    }
    Ok(table)
}

/// Shaking trials one core runs a second: the pace a run's duration is estimated at before it
/// starts (41-52 measured on one core of an AMD EPYC Zen 2 and an Intel Xeon, docs/grasps.md).
pub const TRIALS_PER_CORE_S: f64 = 45.0;

/// This machine's cores (1 where the system does not say).
fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// The estimated wall seconds of `trials` shaking trials on `threads` threads (`None`: every
/// core; threads past the cores do not run faster).
pub fn estimated_seconds(trials: usize, threads: Option<usize>) -> f64 {
    let cores = cores();
    let used = threads.unwrap_or(cores).clamp(1, cores);
    trials as f64 / (TRIALS_PER_CORE_S * used as f64)
}

/// The trial and the contact filter on candidates `range` (ids are their indices), over the
/// threads of `pool`, one MuJoCo data per thread.
fn label_chunk(
    scene: &ShakeScene,
    collider: &HandCollider,
    candidates: &[Candidate],
    range: std::ops::Range<usize>,
    pool: &rayon::ThreadPool,
) -> Result<Vec<GraspRecord>> {
    pool.install(|| {
        range
            .into_par_iter()
            .map_init(
                || scene.make_data(),
                |data, k| {
                    let c = &candidates[k];
                    let outcome = scene.run(data, &c.pose)?;
                    Ok(GraspRecord {
                        id: k as u32,
                        source: c.source,
                        pose: c.pose,
                        success: outcome.success,
                        failed_stage: outcome.failed_stage,
                        final_gap_m: outcome.final_gap_m,
                        contact_cosine: finger_contacts(collider, &c.pose).map(|f| f.cosine()),
                    })
                },
            )
            .collect::<Result<Vec<_>>>()
    })
}

/// Relabels `candidates` of `asset` by shaking, writing `out_dir/grasps.parquet` and its
/// manifest. Finished chunks already in `out_dir/chunks` (of these inputs: their names carry
/// [`chunk_tag`]) are reused; once the table is written every chunk file is removed, those a run
/// of other inputs left too. `on_chunk(done, total)` is called as chunks finish.
pub fn relabel(
    asset: &ObjectAsset,
    candidates: &[Candidate],
    origin: GraspOrigin,
    shake: ShakeOptions,
    out_dir: impl AsRef<Path>,
    run: &RunOptions,
    on_chunk: &mut dyn FnMut(usize, usize),
) -> Result<RelabelOutcome> {
    let out_dir = out_dir.as_ref();
    if run.chunk_size == 0 {
        return Err(Error::invalid("relabelling chunk size", "must be at least 1"));
    }
    if candidates.is_empty() {
        return Err(Error::invalid("grasps to relabel", "there are none"));
    }
    let cores = cores();
    if let Some(t) = run.threads
        && !(1..=4 * cores).contains(&t)
    {
        return Err(Error::invalid(
            "relabelling threads",
            format!(
                "{t} is not at least 1 and at most {} (four per core of this machine's {cores})",
                4 * cores
            ),
        ));
    }
    let _lock = crate::io::FolderLock::acquire(out_dir)?;
    let scene = ShakeScene::new(asset, shake)?;
    let collider = HandCollider::new(asset)?;
    let tag = chunk_tag(asset, candidates, &origin, &shake, run.chunk_size)?;
    if out_dir.join("manifest.json").is_file() && !run.overwrite {
        let table = finished_table(out_dir, asset, candidates, &origin, &shake)?;
        return Ok(RelabelOutcome::Complete(Box::new(table)));
    }
    let chunk_dir = out_dir.join("chunks");
    crate::io::create_folder(&chunk_dir)?;
    let chunk_path = |i: usize| -> PathBuf { chunk_dir.join(format!("{tag}_{i:05}.parquet")) };
    let total = candidates.len().div_ceil(run.chunk_size);
    let (object, seed) = (asset.manifest.name.clone(), origin.seed());
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(run.threads.unwrap_or(0))
        .build()
        .map_err(Error::external("relabelling threads"))?;
    let mut computed = 0usize;
    let mut done = (0..total).filter(|&i| chunk_path(i).is_file()).count();
    on_chunk(done, total);
    for i in 0..total {
        let path = chunk_path(i);
        if path.is_file() {
            continue;
        }
        if run.stop_after_chunks.is_some_and(|n| computed >= n) {
            return Ok(RelabelOutcome::Stopped { chunks_done: done, chunks_total: total });
        }
        let range = i * run.chunk_size..((i + 1) * run.chunk_size).min(candidates.len());
        let records = label_chunk(&scene, &collider, candidates, range, &pool)?;
        write_parquet(&path, &mut to_frame(&records, &object, seed)?)?;
        computed += 1;
        done += 1;
        on_chunk(done, total);
    }
    let mut records = Vec::with_capacity(candidates.len());
    for i in 0..total {
        let path = chunk_path(i);
        records.extend(from_frame(&read_parquet(&path)?, &path.display().to_string())?);
    }
    if records.len() != candidates.len() || records.iter().enumerate().any(|(k, r)| r.id as usize != k) {
        return Err(Error::invalid(
            format!("chunks in {}", chunk_dir.display()),
            "do not hold each candidate exactly once; delete the folder and run again",
        ));
    }
    let mut table = GraspTable::new(asset, origin, shake, scene.physical_parameters(), records);
    table.save(out_dir)?;
    // The folder holds a finished table now: no chunk in it is of use (this run's, or those a
    // run of other inputs left behind).
    if let Ok(entries) = std::fs::read_dir(&chunk_dir) {
        for entry in entries.flatten() {
            if entry.file_name().to_str().is_some_and(|n| n.ends_with(".parquet")) {
                let _ = std::fs::remove_file(entry.path());
            }
        }
    }
    let _ = std::fs::remove_dir(&chunk_dir);
    Ok(RelabelOutcome::Complete(Box::new(table)))
}
