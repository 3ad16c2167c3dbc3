//! Rerun recordings: what each stage shows a researcher.
//!
//! A [`Recording`] writes an `.rrd` file atomically: to a temporary name first, renamed into
//! place by [`Recording::finish`], so a killed run never leaves a truncated recording behind
//! under the final name. Open one with `rerun FILE.rrd`.

pub mod grasps;
pub mod levelset;
pub mod object;
pub mod plan;
pub mod robot;
pub mod training;

use std::path::{Path, PathBuf};

use crate::geometry::Pose;
use crate::{Error, Result};

/// An `.rrd` recording being written.
pub struct Recording {
    stream: rerun::RecordingStream,
    tmp: PathBuf,
    path: PathBuf,
}

impl Recording {
    /// Starts a recording that [`Recording::finish`] will place at `path`.
    pub fn create(path: impl AsRef<Path>, application: &'static str) -> Result<Self> {
        let path = path.as_ref().to_path_buf();
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        }
        let mut tmp = path.clone().into_os_string();
        tmp.push(format!(".tmp{}", std::process::id()));
        let tmp = PathBuf::from(tmp);
        let stream = rerun::RecordingStreamBuilder::new(application)
            .save(&tmp)
            .map_err(|e| Error::invalid(format!("recording {}", path.display()), e.to_string()))?;
        Ok(Recording { stream, tmp, path })
    }

    /// The stream to log to.
    pub fn stream(&self) -> &rerun::RecordingStream {
        &self.stream
    }

    /// Flushes everything to disk and moves the file to its final name.
    pub fn finish(self) -> Result<PathBuf> {
        self.stream
            .flush_blocking()
            .map_err(|e| Error::invalid(format!("recording {}", self.path.display()), e.to_string()))?;
        drop(self.stream);
        std::fs::rename(&self.tmp, &self.path).map_err(|e| Error::io(&self.path, e))?;
        Ok(self.path)
    }
}

/// A rerun rigid transform of a pose.
pub fn transform(pose: &Pose) -> rerun::Transform3D {
    let t = pose.translation.vector;
    rerun::Transform3D::from_translation_rotation([t.x as f32, t.y as f32, t.z as f32], quaternion(pose))
}

/// A pose's rotation as rerun's quaternion (x-y-z-w, in f32).
pub fn quaternion(pose: &Pose) -> rerun::Quaternion {
    let q = pose.rotation.quaternion();
    rerun::Quaternion::from_xyzw([q.i as f32, q.j as f32, q.k as f32, q.w as f32])
}

/// Maps a rerun error to ours, naming what was being logged.
pub(crate) fn log_err(what: &str, e: impl std::fmt::Display) -> Error {
    Error::invalid(format!("rerun log of {what}"), e.to_string())
}
