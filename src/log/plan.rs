//! A reach-and-grasp trial: the object, the cloud, the arm (its links nested as the kinematic
//! tree) animated along the plan on a `waypoint` timeline with its joint angles, the hand's
//! final pose coloured by the trial's outcome beside the goal's grasp, and the costs over the
//! planner's iterations on an `iteration` timeline.

use nalgebra::Point3;

use super::grasps::log_markers;
use super::palette::{self, Outcome};
use super::robot::RobotDrawing;
use super::{log_err, log_text, paths};
use crate::Result;
use crate::eval::reach::ReachTrial;
use crate::geometry::Pose;
use crate::objects::mesh::TriMesh;
use crate::plan::Plan;
use crate::robot::panda::FINGER_MAX_OPENING_M;

/// What a plan recording shows.
pub struct PlanScene<'a> {
    /// The Panda.
    pub robot: &'a RobotDrawing,
    /// The object's mesh (object frame).
    pub object: &'a TriMesh,
    /// Where the object sat (world frame).
    pub object_pose: Pose,
    /// The cloud the planner saw (world frame; may be empty).
    pub cloud: &'a [Point3<f64>],
    /// The plan.
    pub plan: &'a Plan,
    /// The goal's grasp pose, when the plan had one (world frame).
    pub goal_grasp: Option<Pose>,
    /// The executed trial, for the outcome's colour and the summary.
    pub trial: Option<&'a ReachTrial>,
}

/// Logs a trial of `world` (at its orientation, seen under `sensing`) and its plan under
/// `root`, as [`log_plan`] does: the object where it sat, the cloud the planner saw and the
/// plan's goal grasp, each read from the world. The one plan scene of `ngdf plan` and Table II.
pub fn log_trial(
    rec: &rerun::RecordingStream,
    root: &str,
    robot: &RobotDrawing,
    world: &crate::eval::reach::ReachWorld<'_>,
    trial: &ReachTrial,
    plan: &Plan,
    sensing: crate::eval::reach::Sensing,
) -> Result<()> {
    let k = trial.orientation;
    let object_pose = world.object_pose(k)?;
    let cloud = world.cloud(&object_pose, sensing, k)?;
    let goal_grasp = plan.final_goal.map(|_| world.chain.tip_pose(plan.trajectory.last())).transpose()?;
    let scene = PlanScene {
        robot,
        object: &world.asset.mesh,
        object_pose,
        cloud: &cloud,
        plan,
        goal_grasp,
        trial: Some(trial),
    };
    log_plan(rec, root, &scene)
}

/// Logs one trial under `root` (the robot at `{root}/robot`, the final hand and the goal under
/// `{root}/grasps`) and its series under [`paths::plots_of`]`(root)`: the joint
/// angles on `waypoint`, the costs on `iteration`.
pub fn log_plan(rec: &rerun::RecordingStream, root: &str, scene: &PlanScene<'_>) -> Result<()> {
    let plan = scene.plan;
    super::object::log_object(rec, root, &scene.object_pose, scene.object, &[])?;
    if !scene.cloud.is_empty() {
        super::object::log_cloud(rec, root, scene.cloud)?;
    }
    let outcome = scene.trial.map(|t| Outcome::of_trial(t.success, t.hand_overlaps));
    let grasps = paths::under(root, paths::GRASPS);
    let hand = crate::geometry::pose::from_raw(&plan.final_hand_pose)?;
    let label = match scene.trial {
        Some(t) => format!(
            "final hand: {}, goal cost {:.1} mm",
            outcome.map_or("", |o| o.name()).replace('_', " "),
            1e3 * t.final_goal_cost
        ),
        None => format!("final hand: grasp distance {:.1} mm", 1e3 * plan.final_grasp_distance),
    };
    let color = outcome.map_or(palette::color(palette::PENDING), Outcome::color);
    log_markers(rec, &format!("{grasps}/final_hand"), &[hand], color, vec![label])?;
    if let Some(g) = scene.goal_grasp {
        log_markers(
            rec,
            &format!("{grasps}/goal_grasp"),
            &[g],
            palette::color(palette::REFERENCE),
            vec!["the goal's grasp".into()],
        )?;
    }
    let plots = paths::plots_of(root);
    scene.robot.log_shapes(rec, root)?;
    let configs = std::iter::once(&plan.trajectory.start).chain(&plan.trajectory.waypoints);
    for (i, q) in configs.enumerate() {
        rec.set_time_sequence("waypoint", i as i64);
        scene.robot.log_configuration(rec, root, q, FINGER_MAX_OPENING_M, false)?;
        scene.robot.log_joint_angles(rec, &plots, q)?;
    }
    rec.reset_time();
    for (name, unit) in [("grasp", "m"), ("smoothness", ""), ("obstacle", ""), ("colliding_waypoints", "")] {
        let p = format!("{plots}/costs/{name}");
        let label = if unit.is_empty() { name.replace('_', " ") } else { format!("{name} ({unit})") };
        rec.log_static(p.as_str(), &rerun::SeriesLines::new().with_names([label]))
            .map_err(|e| log_err(&p, e))?;
    }
    for (t, h) in plan.history.iter().enumerate() {
        rec.set_time_sequence("iteration", t as i64 + 1);
        for (name, value) in [
            ("grasp", h.grasp),
            ("smoothness", h.smooth),
            ("obstacle", h.obstacle.cost),
            ("colliding_waypoints", h.obstacle.colliding_waypoints as f64),
        ] {
            let p = format!("{plots}/costs/{name}");
            rec.log(p.as_str(), &rerun::Scalars::new([value])).map_err(|e| log_err(&p, e))?;
        }
    }
    rec.reset_time();
    if let Some(t) = scene.trial {
        let mut text = format!(
            "# Reach and grasp: {} by {:?}, orientation {}\n\nclean success: {}, held: {}, hand overlaps the object: {}, plan penetrates: {}, {} iterations in {:.2} s\n\n",
            t.object,
            t.method,
            t.orientation,
            t.clean_success(),
            t.held,
            t.hand_overlaps,
            t.plan_penetrates,
            t.iterations,
            t.plan_s
        );
        text.push_str("| planner iteration | grasp cost | smoothness | obstacle | colliding waypoints |\n|---|---|---|---|---|\n");
        let n = plan.history.len();
        let mut shown: Vec<usize> = [1, 10, 100, n].into_iter().filter(|&i| i >= 1 && i <= n).collect();
        shown.dedup();
        for i in shown {
            let h = &plan.history[i - 1];
            text.push_str(&format!(
                "| {i} | {:.4} | {:.4} | {:.4} | {} |\n",
                h.grasp, h.smooth, h.obstacle.cost, h.obstacle.colliding_waypoints
            ));
        }
        text.push('\n');
        text.push_str(&palette::legend(&outcome.map(|o| vec![(o, 1)]).unwrap_or_default()));
        log_text(rec, &format!("{}/summary", paths::text_of(root)), text)?;
    }
    Ok(())
}

/// The plan layout of the trials logged under `roots`: for each, its scene beside its joint
/// angles, costs and summary (a tab per trial when there are several), on `waypoint`.
pub fn blueprint(roots: &[String]) -> rerun::blueprint::Blueprint {
    super::blueprint(layout(roots), Some("waypoint"))
}

/// [`blueprint`]'s layout, for recordings that put more beside it.
pub fn layout(roots: &[String]) -> rerun::blueprint::ContainerLike {
    use rerun::blueprint::{Horizontal, Tabs, TimeSeriesView, Vertical};
    super::per_run(roots, "reach and grasp", |root, name| {
        let plots = paths::plots_of(root);
        // A plot follows the time panel's timeline: the costs, on `iteration`, sit in a tab
        // behind the joint angles (on `waypoint`, which the recording opens on); the summary
        // tabulates them too.
        let plots_tabs = Tabs::new([
            TimeSeriesView::new("joint angles (rad) per waypoint")
                .with_origin(format!("/{plots}/joints"))
                .into(),
            TimeSeriesView::new("costs per planner iteration (timeline `iteration`)")
                .with_origin(format!("/{plots}/costs"))
                .into(),
        ]);
        let side = Vertical::new([
            plots_tabs.into(),
            super::text_view("trial", &format!("/{}/summary", paths::text_of(root))).into(),
        ]);
        Horizontal::new([super::world_view(&name, root, &[]).into(), side.into()])
            .with_column_shares([3.0, 2.0])
            .with_name(name)
            .into()
    })
}
