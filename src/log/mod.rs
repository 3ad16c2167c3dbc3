//! Rerun recordings: what each stage shows a researcher, in one way.
//!
//! Every recording is Z-up (declared at the root), its scene (meshes, clouds, cameras, the
//! robot's shapes) static so it shows on every timeline, one entity tree for every command
//! ([`paths`]), outcome colours from one colour-blind-safe palette ([`palette`]), a name and
//! properties, and a blueprint that opens on the view that matters.
//!
//! A [`Recording`] writes an `.rrd` file atomically: to a temporary name first, renamed into
//! place by [`Recording::finish`], so a killed run never leaves a truncated recording behind
//! under the final name. Open one with `rerun FILE.rrd`; `scripts/snapshot.sh` renders one to a
//! PNG without a display.

pub mod grasps;
pub mod levelset;
pub mod object;
pub mod occupancy;
pub mod palette;
pub mod plan;
pub mod realworld;
pub mod robot;
pub mod training;

use std::path::{Path, PathBuf};

use crate::geometry::Pose;
use crate::{Error, Result};

/// The entity tree every command logs into: under [`paths::WORLD`] for a command's one scene,
/// under `world/<run>` for a table's several, the same names below.
pub mod paths {
    /// The 3D scene (Z up, metres).
    pub const WORLD: &str = "world";
    /// The object: its transform, `mesh` and `parts/NNN` below it.
    pub const OBJECT: &str = "object";
    /// The point cloud the field or the planner saw.
    pub const CLOUD: &str = "cloud";
    /// The cameras: `k` below, each a transform, a pinhole and its depth image.
    pub const CAMERAS: &str = "cameras";
    /// The robot, its links nested as the kinematic tree.
    pub const ROBOT: &str = "robot";
    /// Grasps and gripper poses, grouped by outcome.
    pub const GRASPS: &str = "grasps";
    /// Level-set paths and finals.
    pub const LEVELSET: &str = "levelset";
    /// Time series (outside the 3D scene).
    pub const PLOTS: &str = "plots";
    /// Text: summaries and legends (outside the 3D scene).
    pub const TEXT: &str = "text";

    /// `root/name`.
    pub fn under(root: &str, name: &str) -> String {
        format!("{root}/{name}")
    }

    /// The run a scene root names: `""` for [`WORLD`], `<run>` for `world/<run>`.
    pub fn run_of(root: &str) -> &str {
        root.strip_prefix(WORLD).map_or(root, |r| r.trim_start_matches('/'))
    }

    /// Where a run's series go: `plots` for the world's one run, `plots/<run>` for `world/<run>`.
    pub fn plots_of(root: &str) -> String {
        match run_of(root) {
            "" => PLOTS.to_string(),
            run => format!("{PLOTS}/{run}"),
        }
    }

    /// Where a run's text goes: `text` for the world's one run, `text/<run>` for `world/<run>`.
    pub fn text_of(root: &str) -> String {
        match run_of(root) {
            "" => TEXT.to_string(),
            run => format!("{TEXT}/{run}"),
        }
    }
}

/// Refuses a recording's path where a file is that is not a Rerun recording (an `.rrd` file
/// starts with `RRF`): only an earlier recording is written over. A program checks its
/// recording's path with this before its work; [`Recording::create`] checks again.
pub fn check_recording_path(path: &Path) -> Result<()> {
    crate::io::check_replaceable(path, "a Rerun recording", &|p| crate::io::starts_with(p, b"RRF"))
}

/// An `.rrd` recording being written.
pub struct Recording {
    stream: rerun::RecordingStream,
    tmp: PathBuf,
    path: PathBuf,
}

impl Recording {
    /// Starts a recording that [`Recording::finish`] will place at `path`, named `name` (what the
    /// viewer's sources panel shows), with `properties` (object, seed, command, ...) and the
    /// world declared right-handed, Z up.
    pub fn create(
        path: impl AsRef<Path>,
        application: &'static str,
        name: &str,
        properties: &[(&'static str, String)],
    ) -> Result<Self> {
        let path = path.as_ref().to_path_buf();
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            crate::io::create_folder(dir)?;
        }
        check_recording_path(&path)?;
        let mut tmp = path.clone().into_os_string();
        tmp.push(format!(".tmp{}", std::process::id()));
        let tmp = PathBuf::from(tmp);
        let stream = rerun::RecordingStreamBuilder::new(application)
            .recording_name(name)
            .save(&tmp)
            .map_err(Error::external(format!("recording {}", path.display())))?;
        let rec = Recording { stream, tmp, path };
        rec.stream
            .log_static("/", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())
            .map_err(|e| log_err("/", e))?;
        let mut values = rerun::AnyValues::default();
        for (key, value) in properties {
            values = values.with_component::<rerun::components::Text>(*key, [value.as_str()]);
        }
        rec.stream.send_property("ngdf", &values).map_err(|e| log_err("properties", e))?;
        Ok(rec)
    }

    /// The stream to log to.
    pub fn stream(&self) -> &rerun::RecordingStream {
        &self.stream
    }

    /// Sends `blueprint` (the layout the viewer opens on), flushes everything to disk and moves
    /// the file to its final name.
    pub fn finish(self, blueprint: rerun::blueprint::Blueprint) -> Result<PathBuf> {
        let what = format!("recording {}", self.path.display());
        blueprint
            .send(&self.stream, rerun::blueprint::BlueprintActivation::default())
            .map_err(Error::external(what.clone()))?;
        self.stream.flush_blocking().map_err(Error::external(what))?;
        drop(self.stream);
        std::fs::rename(&self.tmp, &self.path).map_err(|e| Error::io(&self.path, e))?;
        Ok(self.path)
    }
}

/// A blueprint with the time panel on `timeline` (collapsed when `None`), the blueprint and
/// selection panels collapsed (the recording opens on its views) and `root` as the layout.
pub fn blueprint(
    root: impl Into<rerun::blueprint::ContainerLike>,
    timeline: Option<&str>,
) -> rerun::blueprint::Blueprint {
    use rerun::blueprint::{BlueprintPanel, SelectionPanel, TimePanel};
    let time = match timeline {
        Some(t) => TimePanel::new().with_timeline(t),
        None => TimePanel::new().with_state(rerun::blueprint::components::PanelState::Collapsed),
    };
    rerun::blueprint::Blueprint::new(root)
        .with_time_panel(time)
        .with_blueprint_panel(
            BlueprintPanel::new().with_state(rerun::blueprint::components::PanelState::Collapsed),
        )
        .with_selection_panel(
            SelectionPanel::new().with_state(rerun::blueprint::components::PanelState::Collapsed),
        )
}

/// The layout of the runs at `roots`: `layout` of each run's root and name (`single` for the
/// world's one run), a tab per run when there are several.
pub fn per_run(
    roots: &[String],
    single: &str,
    layout: impl Fn(&str, String) -> rerun::blueprint::ContainerLike,
) -> rerun::blueprint::ContainerLike {
    let of = |root: &String| {
        let name = match paths::run_of(root) {
            "" => single.to_string(),
            run => run.to_string(),
        };
        layout(root, name)
    };
    match roots {
        [one] => of(one),
        many => rerun::blueprint::Tabs::new(many.iter().map(of)).into(),
    }
}

/// A 3D view named `name` of the scene at `root` (`world`, or `world/<run>` in a table's
/// recording), showing `contents` (entity queries; everything under `root` when empty).
pub fn world_view(name: &str, root: &str, contents: &[String]) -> rerun::blueprint::Spatial3DView {
    let view = rerun::blueprint::Spatial3DView::new(name).with_origin(format!("/{root}"));
    if contents.is_empty() { view } else { view.with_contents(contents.iter().cloned()) }
}

/// A text panel showing the documents under `path`.
pub fn text_view(name: &str, path: &str) -> rerun::blueprint::TextDocumentView {
    rerun::blueprint::TextDocumentView::new(name).with_origin(path)
}

/// Logs a markdown document at `path` (static).
pub fn log_text(rec: &rerun::RecordingStream, path: &str, markdown: String) -> Result<()> {
    rec.log_static(path, &rerun::TextDocument::from_markdown(markdown)).map_err(|e| log_err(path, e))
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
