//! A reach-and-grasp trial: the object, the cloud, the arm animated along the plan on a
//! `waypoint` timeline, the hand's final pose, and the costs over the planner's iterations on
//! an `iteration` timeline.

use nalgebra::Point3;

use super::grasps::marker;
use super::log_err;
use super::robot::RobotDrawing;
use crate::Result;
use crate::geometry::Pose;
use crate::objects::mesh::TriMesh;
use crate::plan::Plan;
use crate::robot::panda::FINGER_MAX_OPENING_M;

/// Logs one trial under `prefix`: `object` at `object_pose`, `cloud` (world; may be empty),
/// `robot` along `plan` (the start at waypoint 0), the final hand pose (green), the goal's
/// grasp pose when there is one (grey), and the cost curves under `{prefix}/costs`.
#[allow(clippy::too_many_arguments)]
pub fn log_plan(
    rec: &rerun::RecordingStream,
    prefix: &str,
    robot: &RobotDrawing,
    object: &TriMesh,
    object_pose: &Pose,
    cloud: &[Point3<f64>],
    plan: &Plan,
    goal_grasp: Option<&Pose>,
) -> Result<()> {
    let object_path = format!("{prefix}/object");
    super::object::log_object(rec, &object_path, object, &[])?;
    rec.log(object_path.as_str(), &super::transform(object_pose)).map_err(|e| log_err(&object_path, e))?;
    if !cloud.is_empty() {
        super::object::log_cloud(rec, &format!("{prefix}/cloud"), cloud)?;
    }
    let hand = crate::geometry::pose::from_raw(&plan.final_hand_pose)?;
    let mut markers = vec![("final_hand", hand, [40, 200, 70])];
    if let Some(g) = goal_grasp {
        markers.push(("goal_grasp", *g, [160, 160, 160]));
    }
    for (name, pose, rgb) in markers {
        let p = format!("{prefix}/{name}");
        let strips = rerun::LineStrips3D::new([marker(&pose)])
            .with_colors([rerun::Color::from_rgb(rgb[0], rgb[1], rgb[2])])
            .with_radii([0.0015f32]);
        rec.log(p.as_str(), &strips).map_err(|e| log_err(&p, e))?;
    }
    let configs = std::iter::once(&plan.trajectory.start).chain(&plan.trajectory.waypoints);
    for (i, q) in configs.enumerate() {
        rec.set_time_sequence("waypoint", i as i64);
        robot.log(rec, &format!("{prefix}/robot"), q, FINGER_MAX_OPENING_M)?;
    }
    for (t, h) in plan.history.iter().enumerate() {
        rec.set_time_sequence("iteration", t as i64 + 1);
        for (name, value) in [
            ("grasp", h.grasp),
            ("smoothness", h.smooth),
            ("obstacle", h.obstacle.cost),
            ("colliding_waypoints", h.obstacle.colliding_waypoints as f64),
        ] {
            let p = format!("{prefix}/costs/{name}");
            rec.log(p.as_str(), &rerun::Scalars::new([value])).map_err(|e| log_err(&p, e))?;
        }
    }
    Ok(())
}
