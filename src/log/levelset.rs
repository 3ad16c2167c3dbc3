//! A level-set run: the object and the cloud, each query's path as a faint static trail, its
//! pose over the iterations on an `iteration` timeline, the finals coloured by outcome beside
//! their closest training grasps, the predicted distance per iteration as a series, a slice of
//! the field, and the summary with the legend.

use nalgebra::Point3;

use super::grasps::{log_markers, marker};
use super::palette::{self, Outcome};
use super::{log_err, log_text, paths};
use crate::Result;
use crate::eval::LevelSetPath;
use crate::eval::report::QueryResult;
use crate::geometry::Pose;

/// What a level-set recording shows: the object where the evaluation saw it, the cloud, each
/// query's path and (when given) the outcomes, the finals' closest training grasps, a slice
/// of the field and the summary table.
pub struct LevelSetScene<'a> {
    /// The object's mesh (object frame).
    pub mesh: &'a crate::objects::TriMesh,
    /// Where the object sat (world frame).
    pub object_pose: Pose,
    /// The cloud the field saw (world frame).
    pub cloud: &'a [Point3<f64>],
    /// The optimised paths (world frame).
    pub paths: &'a [LevelSetPath],
    /// Each path's measured result (the report's queries, in the paths' order).
    pub results: Option<&'a [QueryResult]>,
    /// The final poses' closest training grasps (world frame), one per path.
    pub closest: Option<&'a [Pose]>,
    /// A slice of the field: positions and mean distances (m).
    pub slice: Option<(&'a [Point3<f64>], &'a [f64])>,
    /// The run's summary (markdown), shown beside the scene with the legend.
    pub summary: Option<String>,
}

impl<'a> LevelSetScene<'a> {
    /// The object, the cloud and the paths, without outcomes, grasps, slice or summary.
    pub fn new(
        mesh: &'a crate::objects::TriMesh,
        object_pose: Pose,
        cloud: &'a [Point3<f64>],
        paths: &'a [LevelSetPath],
    ) -> Self {
        LevelSetScene {
            mesh,
            object_pose,
            cloud,
            paths,
            results: None,
            closest: None,
            slice: None,
            summary: None,
        }
    }

    /// Path `k`'s outcome, when the results are known.
    fn outcome(&self, k: usize) -> Option<Outcome> {
        self.results.and_then(|r| r.get(k)).map(|q| Outcome::of_trial(q.success, q.collides))
    }

    /// The paths whose outcome is `o`.
    fn with_outcome(&self, o: Outcome) -> Vec<usize> {
        (0..self.paths.len()).filter(|&k| self.outcome(k) == Some(o)).collect()
    }

    /// Path `k`'s colour: its outcome's, or the pending colour before the trials.
    fn color(&self, k: usize) -> rerun::Color {
        self.outcome(k).map_or(palette::color(palette::PENDING), Outcome::color)
    }
}

/// Logs a level-set run under `root` (`{root}/object`, `{root}/cloud`, `{root}/levelset/...`,
/// `{root}/field_slice`, the series under [`paths::plots_of`], the summary under
/// [`paths::text_of`]): the one
/// block the CLI, the demo and Table I record.
pub fn log_run(rec: &rerun::RecordingStream, root: &str, scene: &LevelSetScene<'_>) -> Result<()> {
    super::object::log_object(rec, root, &scene.object_pose, scene.mesh, &[])?;
    super::object::log_cloud(rec, root, scene.cloud)?;
    let base = paths::under(root, paths::LEVELSET);
    log_trails(rec, &base, scene)?;
    log_current(rec, &base, scene)?;
    log_finals(rec, &base, scene)?;
    log_distances(rec, &paths::plots_of(root), scene)?;
    let mut text = scene.summary.clone().unwrap_or_default();
    if let Some((points, distances)) = scene.slice {
        text.push_str(&log_slice(rec, root, points, distances)?);
    }
    if scene.results.is_some() {
        let counts: Vec<(Outcome, usize)> =
            Outcome::TRIAL.into_iter().map(|o| (o, scene.with_outcome(o).len())).collect();
        text.push_str("\n## Final poses\n\n");
        text.push_str(&palette::legend(&counts));
        text.push_str("\nFaint lines: each query's hand path. Grey markers: the closest training grasp of each final pose, joined to it.\n");
    }
    if !text.is_empty() {
        log_text(rec, &format!("{}/summary", paths::text_of(root)), text)?;
    }
    Ok(())
}

/// Each query's hand origin over its path, static and faint, in its outcome's colour.
fn log_trails(rec: &rerun::RecordingStream, base: &str, scene: &LevelSetScene<'_>) -> Result<()> {
    let strips = scene.paths.iter().map(|p| {
        p.path
            .iter()
            .map(|s| {
                let t = s.pose.translation.vector;
                [t.x as f32, t.y as f32, t.z as f32]
            })
            .collect::<Vec<_>>()
    });
    let colors = (0..scene.paths.len()).map(|k| {
        let [r, g, b, _] = scene.color(k).to_array();
        rerun::Color::from_unmultiplied_rgba(r, g, b, 110)
    });
    let path = format!("{base}/trails");
    let trails = rerun::LineStrips3D::new(strips)
        .with_colors(colors)
        .with_radii([rerun::Radius::new_ui_points(1.0)])
        .with_labels((0..scene.paths.len()).map(|k| format!("query {k}")))
        .with_show_labels(false);
    rec.log_static(path.as_str(), &trails).map_err(|e| log_err(&path, e))
}

/// The gripper of every query at each recorded iteration, on the `iteration` timeline.
fn log_current(rec: &rerun::RecordingStream, base: &str, scene: &LevelSetScene<'_>) -> Result<()> {
    let steps: Vec<usize> =
        scene.paths.first().map(|p| p.path.iter().map(|s| s.step).collect()).unwrap_or_default();
    let path = format!("{base}/current");
    let colors: Vec<rerun::Color> = (0..scene.paths.len()).map(|k| scene.color(k)).collect();
    for (i, step) in steps.iter().enumerate() {
        rec.set_time_sequence("iteration", *step as i64);
        let strips = rerun::LineStrips3D::new(
            scene.paths.iter().filter_map(|p| p.path.get(i).map(|s| marker(&s.pose))),
        )
        .with_colors(colors.clone())
        .with_radii([rerun::Radius::new_ui_points(1.0)]);
        rec.log(path.as_str(), &strips).map_err(|e| log_err(&path, e))?;
    }
    rec.reset_time();
    Ok(())
}

/// The finals grouped by outcome (or all under `final` before the trials), labelled with the
/// query, the outcome and the distances; each one's closest training grasp, joined to it.
fn log_finals(rec: &rerun::RecordingStream, base: &str, scene: &LevelSetScene<'_>) -> Result<()> {
    let label = |k: usize| {
        let p = &scene.paths[k];
        match scene.results.and_then(|r| r.get(k)) {
            Some(q) => format!(
                "query {k}: {}, predicted {:.1} mm, {:.1} mm from the closest training grasp",
                Outcome::of_trial(q.success, q.collides).name().replace('_', " "),
                1e3 * q.predicted_distance,
                1e3 * q.train_set_error
            ),
            None => format!("query {k}: predicted {:.1} mm", 1e3 * p.final_distance),
        }
    };
    let groups: Vec<(String, Vec<usize>, rerun::Color)> = if scene.results.is_some() {
        Outcome::TRIAL.into_iter().map(|o| (o.name().to_string(), scene.with_outcome(o), o.color())).collect()
    } else {
        vec![("final".into(), (0..scene.paths.len()).collect(), palette::color(palette::PENDING))]
    };
    for (name, members, color) in groups.into_iter().filter(|g| !g.1.is_empty()) {
        let poses: Vec<Pose> = members.iter().map(|&k| scene.paths[k].end).collect();
        log_markers(
            rec,
            &format!("{base}/finals/{name}"),
            &poses,
            color,
            members.iter().map(|&k| label(k)).collect(),
        )?;
    }
    if let Some(closest) = scene.closest {
        let labels = (0..closest.len()).map(|k| format!("closest training grasp of query {k}")).collect();
        log_markers(
            rec,
            &format!("{base}/closest_training_grasp"),
            closest,
            palette::color(palette::REFERENCE),
            labels,
        )?;
        let links = scene.paths.iter().zip(closest).map(|(p, c)| {
            let (a, b) = (p.end.translation.vector, c.translation.vector);
            vec![[a.x as f32, a.y as f32, a.z as f32], [b.x as f32, b.y as f32, b.z as f32]]
        });
        let path = format!("{base}/closest_training_grasp/links");
        let strips = rerun::LineStrips3D::new(links)
            .with_colors([palette::color(palette::REFERENCE)])
            .with_radii([rerun::Radius::new_ui_points(0.75)]);
        rec.log_static(path.as_str(), &strips).map_err(|e| log_err(&path, e))?;
    }
    Ok(())
}

/// Each query's predicted distance (mm) per recorded iteration, one named series per query in
/// its outcome's colour.
fn log_distances(rec: &rerun::RecordingStream, plots: &str, scene: &LevelSetScene<'_>) -> Result<()> {
    for (k, p) in scene.paths.iter().enumerate() {
        let path = format!("{plots}/predicted_distance_mm/query_{k:02}");
        let name = match scene.outcome(k) {
            Some(o) => format!("query {k} ({})", o.name().replace('_', " ")),
            None => format!("query {k}"),
        };
        let style =
            rerun::SeriesLines::new().with_names([name]).with_colors([scene.color(k)]).with_widths([1.5]);
        rec.log_static(path.as_str(), &style).map_err(|e| log_err(&path, e))?;
        for s in &p.path {
            rec.set_time_sequence("iteration", s.step as i64);
            rec.log(path.as_str(), &rerun::Scalars::new([1e3 * s.distance_m]))
                .map_err(|e| log_err(&path, e))?;
        }
    }
    rec.reset_time();
    Ok(())
}

/// Logs a slice of the field at `{root}/field_slice`: `points` coloured from blue (distance 0)
/// to yellow (the 90th percentile of `distances` and beyond), each labelled with its distance.
/// Returns its legend (markdown).
pub fn log_slice(
    rec: &rerun::RecordingStream,
    root: &str,
    points: &[Point3<f64>],
    distances: &[f64],
) -> Result<String> {
    let path = format!("{root}/field_slice");
    let path = path.as_str();
    let mut sorted: Vec<f64> = distances.iter().copied().filter(|d| d.is_finite()).collect();
    sorted.sort_by(f64::total_cmp);
    let max_m = sorted.get(sorted.len() * 9 / 10).copied().unwrap_or(0.1).max(1e-3);
    let [b0, b1, b2] = palette::BLUE;
    let [y0, y1, y2] = palette::YELLOW;
    let mix = |a: u8, b: u8, t: f64| (a as f64 + (b as f64 - a as f64) * t) as u8;
    let colors = distances.iter().map(|d| {
        let t = (d / max_m).clamp(0.0, 1.0);
        rerun::Color::from_rgb(mix(b0, y0, t), mix(b1, y1, t), mix(b2, y2, t))
    });
    let pts = rerun::Points3D::new(points.iter().map(|p| [p.x as f32, p.y as f32, p.z as f32]))
        .with_colors(colors)
        .with_radii([rerun::Radius::new_ui_points(1.5)])
        .with_labels(distances.iter().map(|d| format!("{:.1} mm", 1e3 * d)))
        .with_show_labels(false);
    rec.log_static(path, &pts).map_err(|e| log_err(path, e))?;
    Ok(format!(
        "\nField slice (`field_slice`): the predicted distance over a horizontal plane, blue 0 mm to yellow {:.0} mm (its 90th percentile) and beyond.\n",
        1e3 * max_m
    ))
}

/// The level-set layout of the runs logged under `roots`: for each, a close-up of the finals on
/// the object (the view frames what it shows, so the trails stay out of it), the whole scene
/// with the trails, and the distance plot over the summary (a tab per run when there are
/// several), on `iteration`.
pub fn blueprint(roots: &[String]) -> rerun::blueprint::Blueprint {
    use rerun::blueprint::{Horizontal, TimeSeriesView, Vertical};
    let root = super::per_run(roots, "level set", |root, name| {
        let side = Vertical::new([
            TimeSeriesView::new("predicted distance (mm)")
                .with_origin(format!("/{}", paths::plots_of(root)))
                .into(),
            super::text_view("summary", &format!("/{}/summary", paths::text_of(root))).into(),
        ]);
        let close_up: Vec<String> =
            [paths::OBJECT, paths::CLOUD, "levelset/finals", "levelset/closest_training_grasp"]
                .iter()
                .map(|p| format!("/{root}/{p}/**"))
                .collect();
        Horizontal::new([
            super::world_view(&format!("{name}: final poses"), root, &close_up).into(),
            super::world_view(&format!("{name}: paths"), root, &[]).into(),
            side.into(),
        ])
        .with_column_shares([2.0, 2.0, 2.0])
        .with_name(name)
        .into()
    });
    super::blueprint(root, Some("iteration"))
}
