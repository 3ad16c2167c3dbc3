//! One reach-and-grasp trial as measured ([`ReachTrial`]) and trials as a table.

use super::options::Method;
use crate::Result;
use crate::sim::execute::Execution;
use serde::{Deserialize, Serialize};

/// One trial, measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReachTrial {
    /// The object.
    pub object: String,
    /// The method.
    pub method: Method,
    /// Which orientation (0-based).
    pub orientation: usize,
    /// The paper's success: both fingers still open after the lift.
    pub success: bool,
    /// Held: the fingers on the object and the object lifted.
    pub held: bool,
    /// The open hand at the last waypoint overlaps the object (the grasp starts inside it).
    pub hand_overlaps: bool,
    /// The hand pose at the last waypoint, put through the shaking trial that labelled the
    /// grasps (the floating hand): whether the plan ends on a grasp at all, apart from the reach.
    pub final_pose_holds: bool,
    /// A sphere of the plan inside the object at some waypoint.
    pub plan_penetrates: bool,
    /// The plan's goal cost at the end (m for the field; rad for a goal set); NaN with no plan
    /// (JSON writes it as null, read back as NaN).
    #[serde(deserialize_with = "nan_if_null")]
    pub final_goal_cost: f64,
    /// Plan iterations.
    pub iterations: usize,
    /// Plan time (s), goal-set IK included.
    pub plan_s: f64,
    /// The initial IK failed (the trajectory started at rest).
    pub ik_failed: bool,
    /// No goal could be planned to (a goal-set method with an empty set).
    pub no_goal: bool,
    /// The execution.
    pub execution: Option<Execution>,
}

/// A number that JSON wrote as null (serde_json writes NaN so) read back as NaN.
fn nan_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> std::result::Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

impl ReachTrial {
    /// A trial whose method found no goal to plan to.
    pub fn no_goal(object: String, method: Method, k: usize, plan_s: f64) -> Self {
        ReachTrial {
            object,
            method,
            orientation: k,
            success: false,
            held: false,
            hand_overlaps: false,
            final_pose_holds: false,
            plan_penetrates: false,
            final_goal_cost: f64::NAN,
            iterations: 0,
            plan_s,
            ik_failed: false,
            no_goal: true,
            execution: None,
        }
    }

    /// The honest outcome: the paper's success, and the hand did not end inside the object.
    pub fn clean_success(&self) -> bool {
        self.success && !self.hand_overlaps
    }
}

/// Trials as a table, one row per trial: `object`, `method` (its name in the code), `orientation`,
/// the outcomes (`success`, `clean_success`, `held`, `hand_overlaps`, `final_pose_holds`,
/// `plan_penetrates`, `contact_during_reach`, `ik_failed`, `no_goal`), `final_goal_cost`,
/// `plan_s`, `iterations`, and the execution's `pushed_before_close_m` and `object_rise_m` (NaN
/// for a trial that was not executed).
pub fn trials_frame(trials: &[ReachTrial]) -> Result<polars::prelude::DataFrame> {
    use polars::prelude::Column;
    let col_f = |name: &str, f: &dyn Fn(&ReachTrial) -> f64| {
        Column::new(name.into(), trials.iter().map(f).collect::<Vec<f64>>())
    };
    let col_b = |name: &str, f: &dyn Fn(&ReachTrial) -> bool| {
        Column::new(name.into(), trials.iter().map(f).collect::<Vec<bool>>())
    };
    let exec = |t: &ReachTrial, f: &dyn Fn(&Execution) -> f64| t.execution.as_ref().map_or(f64::NAN, f);
    let columns = vec![
        Column::new("object".into(), trials.iter().map(|t| t.object.clone()).collect::<Vec<_>>()),
        Column::new("method".into(), trials.iter().map(|t| t.method.name()).collect::<Vec<_>>()),
        Column::new("orientation".into(), trials.iter().map(|t| t.orientation as u64).collect::<Vec<_>>()),
        col_b("success", &|t| t.success),
        col_b("clean_success", &|t| t.clean_success()),
        col_b("held", &|t| t.held),
        col_b("hand_overlaps", &|t| t.hand_overlaps),
        col_b("final_pose_holds", &|t| t.final_pose_holds),
        col_b("plan_penetrates", &|t| t.plan_penetrates),
        col_b("contact_during_reach", &|t| t.execution.as_ref().is_some_and(|e| e.contact_during_reach)),
        col_b("ik_failed", &|t| t.ik_failed),
        col_b("no_goal", &|t| t.no_goal),
        col_f("final_goal_cost", &|t| t.final_goal_cost),
        col_f("plan_s", &|t| t.plan_s),
        Column::new("iterations".into(), trials.iter().map(|t| t.iterations as u64).collect::<Vec<_>>()),
        col_f("pushed_before_close_m", &|t| exec(t, &|e| e.pushed_before_close_m)),
        col_f("object_rise_m", &|t| exec(t, &|e| e.object_rise_m)),
    ];
    crate::io::table::frame(trials.len(), columns, "reach trials")
}
