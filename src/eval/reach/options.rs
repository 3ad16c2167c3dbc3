//! What a reach-and-grasp trial runs: the methods of Table II ([`Method`]), the cameras
//! ([`Sensing`]) and every setting of a trial ([`ReachOptions`]: the scene, the planner, the goal
//! set, the execution, the sensing and segmentation).

use crate::perception::noise::DepthNoise;
use crate::perception::segment::SegmentOptions;
use crate::plan::goalset::GoalSetOptions;
use crate::plan::{Optimizer, PlannerOptions};
use crate::sim::execute::ExecutionOptions;
use crate::{Error, Result};
use serde::{Deserialize, Serialize};

/// The methods of Table II this toolkit runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// CHOMP-Adam with the NGDF as goal cost.
    Ngdf,
    /// The same without Adam (plain covariant steps).
    NgdfNoAdam,
    /// The same from a trajectory at rest (no initial IK).
    NgdfNoIk,
    /// Known grasps (the object's relabelled positives), the nearest goal, fixed.
    O1,
    /// Known grasps, the goal chosen anew each iteration by OMG's online learner.
    Omg,
    /// This toolkit's detector on the trial's cloud: its highest-scored grasp, fixed.
    B1,
    /// The detector's grasps: the nearest goal, fixed.
    B2,
    /// The detector's grasps: the nearest goal to the last waypoint, each iteration.
    B3,
    /// The detector's grasps: OMG's online learner.
    B4,
    /// The NGDF with the fingers in the obstacle cost and an obstacle weight of 1 (this
    /// toolkit's variant: the original's fingers sweep through objects on the approach).
    NgdfGuarded,
    /// The NGDF chooses the grasp (its plan's last hand pose), then the goal-set planner reaches
    /// it along its approach axis, as O1 reaches a known grasp (this toolkit's variant).
    NgdfApproach,
    /// As [`Method::NgdfApproach`], the grasp first moved clear of the trial's cloud (the
    /// shortest shift along its closing axis or back along its approach that leaves every point
    /// the cameras saw outside the open hand: `grasps::hand::clear_of_cloud`), its goal then
    /// refused only for a sphere inside the object (not within the goal sets' 1 cm clearance,
    /// which the hand's boxes have replaced); this toolkit's variant.
    NgdfCleared,
    /// As [`Method::NgdfCleared`], the grasp moved to the nearest shift along its closing and
    /// approach axes that both clears the cloud and holds some of it between the pads
    /// (`grasps::hand::centre_on_cloud`; where none within reach does, moved clear as
    /// [`Method::NgdfCleared`] moves it): a field's grasp beside the object closes on nothing;
    /// this toolkit's variant.
    NgdfCentred,
}

impl Method {
    /// Every method, in the table's order.
    pub const ALL: [Method; 13] = [
        Method::O1,
        Method::Omg,
        Method::B1,
        Method::B2,
        Method::B3,
        Method::B4,
        Method::Ngdf,
        Method::NgdfNoAdam,
        Method::NgdfNoIk,
        Method::NgdfGuarded,
        Method::NgdfApproach,
        Method::NgdfCleared,
        Method::NgdfCentred,
    ];

    /// The method's one name: in configs (its serde name), on the command line (`--method`), in
    /// recordings' entity paths and in the tables' `method` column.
    pub fn name(self) -> &'static str {
        match self {
            Method::Ngdf => "ngdf",
            Method::NgdfNoAdam => "ngdf_no_adam",
            Method::NgdfNoIk => "ngdf_no_ik",
            Method::O1 => "o1",
            Method::Omg => "omg",
            Method::B1 => "b1",
            Method::B2 => "b2",
            Method::B3 => "b3",
            Method::B4 => "b4",
            Method::NgdfGuarded => "ngdf_guarded",
            Method::NgdfApproach => "ngdf_approach",
            Method::NgdfCleared => "ngdf_cleared",
            Method::NgdfCentred => "ngdf_centred",
        }
    }

    /// Whether the method plans to a goal set (known grasps or a detector's), not a field.
    pub fn uses_goal_set(self) -> bool {
        matches!(self, Method::O1 | Method::Omg | Method::B1 | Method::B2 | Method::B3 | Method::B4)
    }

    /// The row's name.
    pub fn label(self) -> &'static str {
        match self {
            Method::Ngdf => "NGDF",
            Method::NgdfNoAdam => "NGDF, no Adam",
            Method::NgdfNoIk => "NGDF, no initial IK",
            Method::O1 => "O1 (known grasps, fixed goal)",
            Method::Omg => "OMG (known grasps, online learner)",
            Method::B1 => "B1 (ngdf-rs detector on the cloud, max score, fixed)",
            Method::B2 => "B2 (ngdf-rs detector, nearest, fixed)",
            Method::B3 => "B3 (ngdf-rs detector, nearest each iteration)",
            Method::B4 => "B4 (ngdf-rs detector, online learner)",
            Method::NgdfGuarded => "NGDF, fingers in the obstacle cost, obstacle weight 1 (ngdf-rs)",
            Method::NgdfApproach => "NGDF grasp, reached along its approach (ngdf-rs)",
            Method::NgdfCleared => {
                "NGDF grasp, moved clear of the cloud, reached along its approach (ngdf-rs)"
            }
            Method::NgdfCentred => "NGDF grasp, centred on the cloud, reached along its approach (ngdf-rs)",
        }
    }

    /// The paper's success rate for the method (Tables II and III), where it has one.
    pub fn paper_success(self) -> Option<f64> {
        match self {
            Method::Ngdf => Some(0.61),
            Method::NgdfNoAdam => Some(0.18),
            Method::NgdfNoIk => Some(0.44),
            Method::O1 => Some(0.96),
            Method::Omg => Some(0.99),
            Method::B1 => Some(0.37),
            Method::B2 => Some(0.39),
            Method::B3 => Some(0.38),
            Method::B4 => Some(0.31),
            Method::NgdfGuarded | Method::NgdfApproach | Method::NgdfCleared | Method::NgdfCentred => None,
        }
    }

    /// The planner settings of the method.
    pub fn planner(self, base: &PlannerOptions) -> PlannerOptions {
        match self {
            Method::NgdfNoAdam => PlannerOptions { optimizer: Optimizer::Chomp, ..*base },
            Method::NgdfNoIk => PlannerOptions { initial_ik: false, ..*base },
            Method::NgdfGuarded => {
                let mut c = *base;
                c.obstacle.finger_cost = true;
                c.obstacle_weight = crate::plan::ObstacleSchedule { base: 0.01, rate: 1.01, min: 1.0 };
                c
            }
            _ => *base,
        }
    }
}

/// Settings of reach-and-grasp trials; the defaults are the paper's protocol.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReachOptions {
    /// Orientations per object.
    pub orientations: usize,
    /// Seed of the orientations (uniform on SO(3)); the same for every object.
    pub rotation_seed: u64,
    /// Where the object's centroid floats (robot base frame, m).
    pub centre_m: [f64; 3],
    /// The object's distance grid: cell (m).
    pub sdf_cell_m: f64,
    /// ... and its margin (m): at least the potential's reach, so the cost never leaves it.
    pub sdf_padding_m: f64,
    /// Points of the cloud the encoder gets (farthest-point sampled).
    pub cloud_points: usize,
    /// The planner.
    pub planner: PlannerOptions,
    /// The goal-set baselines.
    pub goal_set: GoalSetOptions,
    /// At most this many known grasps go into a goal set (a seeded sample; each costs up to 65
    /// IK solves).
    pub goal_set_grasps: usize,
    /// The execution.
    pub execution: ExecutionOptions,
    /// The grasp detector of the baselines B1-B4.
    pub detector: crate::grasps::detect::DetectOptions,
    /// How [`Method::NgdfCleared`] moves the field's grasp clear of the cloud.
    pub clear: crate::grasps::hand::ClearOptions,
    /// How [`Method::NgdfCentred`] moves the field's grasp onto the cloud (left out of a
    /// config's record when it is the default, so configs written before it keep their keys).
    #[serde(skip_serializing_if = "crate::io::is_zero")]
    pub centre: crate::grasps::hand::CentreOptions,
    /// The cameras' noise under [`Sensing::Noisy`] (clean cameras have none).
    pub noise: DepthNoise,
    /// The jump-edge filter's threshold on each noisy depth image before fusion (m; 0: off): the
    /// flying pixels a time-of-flight camera leaves at depth edges.
    pub edge_filter_m: f64,
    /// How a noisy cloud is cleaned (crop, voxels, outliers, DBSCAN; and on a table the plane).
    pub segment: SegmentOptions,
}

/// Which cameras a trial's planner sees through.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Sensing {
    /// The time-of-flight noise model ([`ReachOptions::noise`]).
    Noisy,
    /// Perfect cameras (the same scene, for the cost of sensing).
    Clean,
}

impl Sensing {
    /// Its name in tables.
    pub fn label(self) -> &'static str {
        match self {
            Sensing::Noisy => "noisy",
            Sensing::Clean => "noise-free",
        }
    }
}

impl ReachOptions {
    /// Checks every setting (the planner's and the execution's too); the error names it.
    pub fn check(&self) -> Result<()> {
        self.planner.check()?;
        self.execution.check()?;
        self.clear.check()?;
        self.centre.check()?;
        self.noise.check()?;
        self.segment.check()?;
        let bad = |name: &str, why: String| Err(Error::invalid(format!("reach setting {name}"), why));
        Error::within(
            "reach setting edge_filter_m",
            self.edge_filter_m,
            (0.0, 0.2),
            "m",
            "the depth jump a camera's edge filter drops",
        )?;
        let count = |name: &str, v: usize, hi: u64, sense: &str| {
            Error::count_within(format!("reach setting {name}"), v as u64, (1, hi), sense)
        };
        count(
            "orientations",
            self.orientations,
            10_000,
            "Table II runs 30 an object; each is a planned and executed trial",
        )?;
        count("cloud_points", self.cloud_points, 1_000_000, "the encoder reads 1500-3000")?;
        count("goal_set_grasps", self.goal_set_grasps, 100_000, "the toolkit's goal set holds 200")?;
        if !self.centre_m.iter().all(|v| v.is_finite()) {
            return bad("centre_m", format!("{:?} is not finite", self.centre_m));
        }
        if !(self.sdf_cell_m > 0.0 && self.sdf_cell_m.is_finite()) {
            return bad("sdf_cell_m", format!("{} is not a positive finite number", self.sdf_cell_m));
        }
        if !(self.sdf_padding_m >= self.planner.obstacle.epsilon_m && self.sdf_padding_m.is_finite()) {
            return bad(
                "sdf_padding_m",
                format!(
                    "{} m is less than the obstacle potential's reach {} m",
                    self.sdf_padding_m, self.planner.obstacle.epsilon_m
                ),
            );
        }
        let g = &self.goal_set;
        for (name, v) in [
            ("goal_set.standoff_m", g.standoff_m),
            ("goal_set.step", g.step),
            ("goal_set.smooth_threshold", g.smooth_threshold),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return bad(name, format!("{v} is not a positive finite number"));
            }
        }
        if !(g.diversity_rad >= 0.0
            && g.joint_distance_weight >= 0.0
            && g.diversity_rad.is_finite()
            && g.joint_distance_weight.is_finite())
        {
            return bad(
                "goal_set",
                format!(
                    "diversity {} and joint distance weight {} must be finite and >= 0",
                    g.diversity_rad, g.joint_distance_weight
                ),
            );
        }
        if g.max_goals == 0 {
            return bad("goal_set.max_goals", "0 is not at least 1".into());
        }
        Ok(())
    }
}

impl Default for ReachOptions {
    fn default() -> Self {
        ReachOptions {
            orientations: 30,
            rotation_seed: 0,
            centre_m: crate::perception::camera::PLANNING_CENTRE_M,
            sdf_cell_m: 0.005,
            sdf_padding_m: 0.2,
            cloud_points: 1500,
            planner: PlannerOptions::default(),
            goal_set: GoalSetOptions::default(),
            goal_set_grasps: 200,
            execution: ExecutionOptions::default(),
            detector: crate::grasps::detect::DetectOptions::default(),
            clear: crate::grasps::hand::ClearOptions::default(),
            centre: crate::grasps::hand::CentreOptions::default(),
            noise: DepthNoise::azure_kinect(),
            edge_filter_m: crate::perception::scene::EDGE_FILTER_M,
            segment: SegmentOptions::default(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_methods_name_is_its_serde_name() {
        for m in Method::ALL {
            assert_eq!(serde_json::to_value(m).unwrap(), serde_json::Value::String(m.name().into()));
        }
    }
}
