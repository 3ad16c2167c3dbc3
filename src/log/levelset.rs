//! A level-set run: each query's path of gripper poses over the iterations on an `iteration`
//! timeline, the final poses with their closest training grasps, and a slice of the field.

use nalgebra::Point3;

use super::grasps::marker;
use super::log_err;
use crate::Result;
use crate::eval::LevelSetPath;
use crate::geometry::Pose;

/// Logs the paths under `{path}/queries/NN` (world frame).
pub fn log_paths(rec: &rerun::RecordingStream, path: &str, paths: &[LevelSetPath]) -> Result<()> {
    let steps: Vec<usize> = paths.first().map(|p| p.path.iter().map(|s| s.0).collect()).unwrap_or_default();
    for (k, step) in steps.iter().enumerate() {
        rec.set_time_sequence("iteration", *step as i64);
        let strips =
            rerun::LineStrips3D::new(paths.iter().filter_map(|p| p.path.get(k).map(|s| marker(&s.1))))
                .with_colors([rerun::Color::from_rgb(90, 140, 255)])
                .with_radii([0.0008f32]);
        let p = format!("{path}/queries");
        rec.log(p.as_str(), &strips).map_err(|e| log_err(&p, e))?;
    }
    Ok(())
}

/// Logs final poses (green) and the closest training grasp of each (grey) under `path`.
pub fn log_finals(rec: &rerun::RecordingStream, path: &str, finals: &[Pose], closest: &[Pose]) -> Result<()> {
    for (name, poses, rgb) in
        [("final", finals, [40, 200, 70]), ("closest_training_grasp", closest, [160, 160, 160])]
    {
        let strips = rerun::LineStrips3D::new(poses.iter().map(marker))
            .with_colors([rerun::Color::from_rgb(rgb[0], rgb[1], rgb[2])])
            .with_radii([0.001f32]);
        let p = format!("{path}/{name}");
        rec.log(p.as_str(), &strips).map_err(|e| log_err(&p, e))?;
    }
    Ok(())
}

/// Logs a slice of the field: `points` coloured from blue (distance 0) to red (`max_m` and
/// beyond), with the distances as the points' labels' source.
pub fn log_slice(
    rec: &rerun::RecordingStream,
    path: &str,
    points: &[Point3<f64>],
    distances: &[f64],
    max_m: f64,
) -> Result<()> {
    let colors = distances.iter().map(|d| {
        let t = (d / max_m).clamp(0.0, 1.0);
        rerun::Color::from_rgb((255.0 * t) as u8, (80.0 * (1.0 - t)) as u8, (255.0 * (1.0 - t)) as u8)
    });
    let pts = rerun::Points3D::new(points.iter().map(|p| [p.x as f32, p.y as f32, p.z as f32]))
        .with_colors(colors)
        .with_radii([0.003f32]);
    rec.log(path, &pts).map_err(|e| log_err(path, e))
}

/// What a level-set recording shows: the object where the evaluation saw it, the cloud, each
/// query's path, and (when given) the final poses with their closest training grasps and a
/// slice of the field.
pub struct LevelSetScene<'a> {
    /// The object's mesh (object frame).
    pub mesh: &'a crate::objects::TriMesh,
    /// Where the object sat (world frame).
    pub object_pose: Pose,
    /// The cloud the field saw (world frame).
    pub cloud: &'a [Point3<f64>],
    /// The optimised paths (world frame).
    pub paths: &'a [LevelSetPath],
    /// The final poses' closest training grasps (world frame), one per path.
    pub closest: Option<&'a [Pose]>,
    /// A slice of the field: positions and mean distances (m).
    pub slice: Option<(&'a [Point3<f64>], &'a [f64])>,
}

impl<'a> LevelSetScene<'a> {
    /// The object, the cloud and the paths, without finals' grasps or a slice.
    pub fn new(
        mesh: &'a crate::objects::TriMesh,
        object_pose: Pose,
        cloud: &'a [Point3<f64>],
        paths: &'a [LevelSetPath],
    ) -> Self {
        LevelSetScene { mesh, object_pose, cloud, paths, closest: None, slice: None }
    }
}

/// Logs a level-set run under `root` (`{root}/object`, `{root}/cloud`, `{root}/levelset`,
/// `{root}/field_slice`): the one block the CLI, the demo and Table I record.
pub fn log_run(rec: &rerun::RecordingStream, root: &str, scene: &LevelSetScene<'_>) -> Result<()> {
    let object = format!("{root}/object");
    super::object::log_object(rec, &object, scene.mesh, &[])?;
    rec.log(object.as_str(), &super::transform(&scene.object_pose)).map_err(|e| log_err(&object, e))?;
    super::object::log_cloud(rec, &format!("{root}/cloud"), scene.cloud)?;
    log_paths(rec, &format!("{root}/levelset"), scene.paths)?;
    if let Some(closest) = scene.closest {
        let finals: Vec<Pose> = scene.paths.iter().map(|p| p.end).collect();
        log_finals(rec, &format!("{root}/levelset"), &finals, closest)?;
    }
    if let Some((points, distances)) = scene.slice {
        log_slice(rec, &format!("{root}/field_slice"), points, distances, 0.1)?;
    }
    Ok(())
}
