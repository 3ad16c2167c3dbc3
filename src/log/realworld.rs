//! A real-system protocol trial: the table, each camera with its noisy depth image, the fused
//! scene cloud, the fitted table plane and the object's kept cluster, then the plan and the
//! grasp as [`super::plan`] draws them.

use super::plan::{PlanScene, log_plan};
use super::{log_err, palette, paths};
use crate::Result;
use crate::eval::realworld::{SensedScene, TableWorld, TrialGroup};
use crate::perception::Camera;
use crate::sim::table::TableSpec;

/// What a table-trial recording shows beside the plan.
pub struct TableTrialScene<'a> {
    /// The plan, the arm, the object and the segmented cloud.
    pub plan: PlanScene<'a>,
    /// The table.
    pub table: &'a TableSpec,
    /// The cameras (their true poses).
    pub rig: &'a [Camera],
    /// What the cameras and the segmentation made of the scene.
    pub sensed: &'a SensedScene,
}

/// Logs the trial under `root`: the plan as [`log_plan`] does, and `table`, `cameras/k` (with
/// their depth images), `scene_cloud` (every fused point, grey), `table_plane` (the fitted plane
/// over its inliers' extent).
pub fn log_table_trial(rec: &rerun::RecordingStream, root: &str, scene: &TableTrialScene<'_>) -> Result<()> {
    log_plan(rec, root, &scene.plan)?;
    let (half, pose) = scene.table.as_box();
    let c = pose.translation.vector;
    let path = paths::under(root, "table");
    let table = rerun::Boxes3D::from_centers_and_half_sizes(
        [[c.x as f32, c.y as f32, c.z as f32]],
        [[half[0] as f32, half[1] as f32, half[2] as f32]],
    )
    .with_colors([palette::color([160, 130, 100])])
    .with_fill_mode(rerun::components::FillMode::Solid);
    rec.log_static(path.as_str(), &table).map_err(|e| log_err(&path, e))?;
    let images: Vec<crate::perception::DepthImage> =
        scene.sensed.views.iter().map(|v| v.image.clone()).collect();
    super::object::log_cameras(rec, root, scene.rig, Some(&images))?;
    let path = paths::under(root, "scene_cloud");
    let pts = rerun::Points3D::new(
        scene.sensed.scene_cloud.iter().map(|(p, _)| [p.x as f32, p.y as f32, p.z as f32]),
    )
    .with_radii([rerun::Radius::new_ui_points(1.0)])
    .with_colors([palette::color(palette::REFERENCE)]);
    rec.log_static(path.as_str(), &pts).map_err(|e| log_err(&path, e))?;
    if let Ok(seg) = &scene.sensed.segmentation {
        let [lo, hi] = seg.table_extent_m;
        let centre = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])];
        let n = nalgebra::Vector3::from(seg.plane.normal);
        // The plane's height over the extent's centre: n . p = offset.
        let z = (seg.plane.offset_m - n.x * centre[0] - n.y * centre[1]) / n.z.max(1e-9);
        let path = paths::under(root, "table_plane");
        let plane = rerun::Boxes3D::from_centers_and_half_sizes(
            [[centre[0] as f32, centre[1] as f32, z as f32]],
            [[(0.5 * (hi[0] - lo[0])) as f32, (0.5 * (hi[1] - lo[1])) as f32, 0.0005]],
        )
        .with_colors([palette::color(palette::SKY_BLUE)]);
        rec.log_static(path.as_str(), &plane).map_err(|e| log_err(&path, e))?;
    }
    Ok(())
}

/// The layout of a table trial at `root`: the plan's (scene, joint angles, costs, summary) above
/// the four cameras' depth images.
pub fn blueprint(root: &str, cameras: usize) -> rerun::blueprint::Blueprint {
    use rerun::blueprint::{Horizontal, Spatial2DView, Vertical};
    let plan = super::plan::layout(&[root.to_string()]);
    let depth: Vec<rerun::blueprint::ContainerLike> = (0..cameras)
        .map(|k| {
            let cam = format!("/{}/{k}", paths::under(root, paths::CAMERAS));
            Spatial2DView::new(format!("camera {k} depth (m)")).with_origin(cam).into()
        })
        .collect();
    super::blueprint(
        Vertical::new([plan, Horizontal::new(depth).into()]).with_row_shares([3.0, 1.0]),
        Some("waypoint"),
    )
}

/// Records one trial of `group` into the file `path` (named `name`, with `properties`): its last
/// method that made a plan, drawn by [`log_table_trial`] under `world` with [`blueprint`]'s
/// layout. `None` when no method made a plan (nothing is written).
pub fn record_trial(
    path: &std::path::Path,
    world: &TableWorld,
    group: &TrialGroup,
    name: &str,
    properties: &[(&'static str, String)],
) -> Result<Option<std::path::PathBuf>> {
    let (Some(stable), Some(sensed)) = (&group.stable, &group.sensed) else { return Ok(None) };
    let Some((trial, Some(plan))) = group.trials.iter().rev().find(|(_, p)| p.is_some()) else {
        return Ok(None);
    };
    let asset = world.reach.asset;
    let robot = super::robot::RobotDrawing::panda()?;
    let rig = crate::perception::planning_rig(&nalgebra::Point3::from(world.options().rig_target_m))?;
    let goal = plan.final_goal.map(|_| world.reach.chain.tip_pose(plan.trajectory.last())).transpose()?;
    let rec = super::Recording::create(path, "ngdf-realworld", name, properties)?;
    let scene = TableTrialScene {
        plan: PlanScene {
            robot: &robot,
            object: &asset.mesh,
            object_pose: stable.pose,
            cloud: &sensed.cloud,
            plan,
            goal_grasp: goal,
            trial: trial.reach.as_ref(),
        },
        table: &world.options().table,
        rig: &rig,
        sensed,
    };
    log_table_trial(rec.stream(), paths::WORLD, &scene)?;
    Ok(Some(rec.finish(blueprint(paths::WORLD, rig.len()))?))
}
