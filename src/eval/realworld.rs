//! The paper's real-system protocol in simulation: an object settled in a random stable pose on
//! a table in front of the Panda, four time-of-flight cameras seeing the whole scene, the object's
//! cloud segmented out of theirs (RANSAC plane, outliers, DBSCAN), and a plan from that cloud
//! alone, executed with gravity on and scored honestly (held after the lift, the open hand never
//! inside the object).
//!
//! What reaches the planner is what a robot has: the segmented cloud (the field's input and, as
//! a distance grid joined with the fitted table plane, the collision cost) and nothing of the
//! object's mesh or pose. The exceptions are labelled methods: O1 and OMG plan to the mesh's
//! relabelled grasps placed by the true pose (an oracle), and a constant-latent field is given
//! the true pose ([`FieldView::KnownPose`], privileged). Scoring uses the truth, as it must.

use nalgebra::Point3;
use serde::{Deserialize, Serialize};

use super::reach::{FieldView, Method, ReachOptions, ReachTrial, ReachWorld, Sensing};
use crate::geometry::Pose;
use crate::geometry::random::{Stream, stream_rng};
use crate::objects::asset::ObjectAsset;
use crate::objects::sdf_grid::SdfGrid;
use crate::perception::scene::{SceneItem, SceneShape, SceneView, render_rig_scene};
use crate::perception::segment::{SegmentFailure, Segmentation, segment_object};
use crate::perception::{DepthNoise, FreeSpace, farthest_point_sample, planning_rig};
use crate::plan::{ObjectSdf, Plan, PlanningScene};
use crate::sim::execute::ExecutionScene;
use crate::sim::table::{DropFailure, PlacementOptions, StableClass, StablePose, TableScene, TableSpec};
use crate::{Error, Result};

/// Settings of the protocol; the defaults are this toolkit's reading of the paper's system.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RealWorldOptions {
    /// The table.
    pub table: TableSpec,
    /// Where and how objects are dropped on it.
    pub placement: PlacementOptions,
    /// The point the four cameras look at (robot base frame, m); they stand 0.9 m from a point
    /// 3.5 cm below it, as the original's planning rig.
    pub rig_target_m: [f64; 3],
    /// Depth range of the cameras (m).
    pub max_depth_m: f64,
    /// The cloud's collision grid: cell (m) ...
    pub obstacle_cell_m: f64,
    /// ... margin around the cloud (m; at least the obstacle potential's reach) ...
    pub obstacle_padding_m: f64,
    /// ... and the thickness given to each point (m).
    pub obstacle_radius_m: f64,
    /// Whether the collision grid has an inside: the points within the segmented cloud's bounds
    /// that no camera saw through ([`crate::perception::FreeSpace`]); off, the grid is the
    /// cloud's clearance alone, in which a hand deep in the object looks clear.
    pub carve_inside: bool,
    /// A point is seen through only this far (m) or more in front of a measured depth (about
    /// the depth noise: the time-of-flight model's axial sigma is 1.3 mm at the rig's 0.9 m).
    pub free_space_tolerance_m: f64,
    /// The table in the collision cost: a slab this deep under the fitted plane, over its
    /// inliers' extent (m; the cameras see its top only).
    pub table_thickness_m: f64,
    /// Planner, goal sets, execution, detector and clearing (their `orientations`,
    /// `rotation_seed` and `centre_m` are not used: the table draws the poses).
    pub reach: ReachOptions,
}

impl Default for RealWorldOptions {
    fn default() -> Self {
        RealWorldOptions {
            table: TableSpec::default(),
            placement: PlacementOptions::default(),
            rig_target_m: [0.525, 0.0, 0.485],
            max_depth_m: 3.0,
            obstacle_cell_m: 0.005,
            obstacle_padding_m: 0.2,
            obstacle_radius_m: 0.005,
            table_thickness_m: 0.05,
            carve_inside: true,
            free_space_tolerance_m: 0.003,
            reach: ReachOptions::default(),
        }
    }
}

impl RealWorldOptions {
    /// Checks every setting; the error names it.
    pub fn check(&self) -> Result<()> {
        self.table.check()?;
        self.placement.check(&self.table)?;
        self.reach.check()?;
        let bad = |name: &str, why: String| Err(Error::invalid(format!("real-world setting {name}"), why));
        if !self.rig_target_m.iter().all(|v| v.is_finite() && v.abs() <= 5.0) {
            return bad("rig_target_m", format!("{:?} is not within 5 m of the robot", self.rig_target_m));
        }
        let setting = |name: &str| format!("real-world setting {name}");
        Error::within(setting("max_depth_m"), self.max_depth_m, (0.5, 10.0), "m", "a depth camera's range")?;
        Error::within(
            setting("obstacle_cell_m"),
            self.obstacle_cell_m,
            (0.001, 0.05),
            "m",
            "an obstacle grid's cell",
        )?;
        if !(self.obstacle_padding_m >= self.reach.planner.obstacle.epsilon_m
            && self.obstacle_padding_m <= 1.0)
        {
            return bad(
                "obstacle_padding_m",
                format!(
                    "{} m is not between the obstacle potential's reach {} m and 1 m",
                    self.obstacle_padding_m, self.reach.planner.obstacle.epsilon_m
                ),
            );
        }
        Error::within(
            setting("free_space_tolerance_m"),
            self.free_space_tolerance_m,
            (0.0, 0.05),
            "m",
            "about the depth noise",
        )?;
        Error::within(
            setting("table_thickness_m"),
            self.table_thickness_m,
            (0.005, 0.5),
            "m",
            "a table top's thickness",
        )?;
        Error::within(
            setting("obstacle_radius_m"),
            self.obstacle_radius_m,
            (0.0, 0.05),
            "m",
            "an obstacle point's sphere",
        )
    }
}

/// What the cameras and the segmentation made of one trial's scene.
pub struct SensedScene {
    /// Each camera's view (its depth after the jump-edge filter).
    pub views: Vec<SceneView>,
    /// The fused scene cloud (world frame) with each point's ground-truth label (1 table,
    /// 2 object).
    pub scene_cloud: Vec<(Point3<f64>, u8)>,
    /// The segmentation, or why it found no object.
    pub segmentation: std::result::Result<Segmentation, SegmentFailure>,
    /// The object's cloud farthest-point sampled to the encoder's size (empty on a failure).
    pub cloud: Vec<Point3<f64>>,
    /// The planner's collision grid (world frame): the cloud's signed distance (its inside what
    /// no camera saw through, [`RealWorldOptions::carve_inside`]) joined with the table's slab
    /// ([`Segmentation::table_distance`]; `None` on a failure).
    pub grid: Option<SdfGrid>,
    /// The grid's surface bound ([`crate::plan::obstacle::surface_bound`]), found once for every
    /// method's plan.
    pub grid_bound: (Point3<f64>, f64),
    /// Of the segmented points, the share the object's own (ground truth).
    pub precision: f64,
    /// Of the object's points in the scene cloud, the share segmented.
    pub recall: f64,
    /// Wall time of rendering, segmenting and the grid (s).
    pub sense_s: f64,
}

/// The table scene of one object, ready for trials.
pub struct TableWorld<'a> {
    /// The object's trial machinery (scoring with its true mesh, the planner's arm).
    pub reach: ReachWorld<'a>,
    settle: TableScene,
    options: RealWorldOptions,
    classes: Vec<StableClass>,
}

/// One trial's outcome.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RealWorldTrial {
    /// The object.
    pub object: String,
    /// Its category (bottle, bowl, mug).
    pub category: String,
    /// The method.
    pub method: Method,
    /// The sensing condition.
    pub sensing: Sensing,
    /// The trial (0-based).
    pub trial: usize,
    /// The stable pose's class (`upright`, `sideways`, `upside_down`; empty if none was found).
    pub stable_pose: String,
    /// Drops before the one that stood; when none stood, every drop made.
    pub failed_drops: usize,
    /// Where the trial failed: `settle`, `segment`, `no_goal`, `hand_inside`, `not_held`, or
    /// empty for a clean success.
    pub failure_stage: String,
    /// Why, in words (the segmentation's or the settling's reason), where there is one.
    pub failure_reason: String,
    /// The paper's success (fingers still open after the lift).
    pub success: bool,
    /// Held after the lift, and the open hand never inside the object.
    pub clean_success: bool,
    /// Segmentation precision and recall (ground truth).
    pub precision: f64,
    /// ...
    pub recall: f64,
    /// Points of the segmented cloud.
    pub object_points: usize,
    /// Rendering and segmentation time (s).
    pub sense_s: f64,
    /// Planning time (s).
    pub plan_s: f64,
    /// The reach trial's measurements, when it got that far.
    pub reach: Option<ReachTrial>,
}

impl<'a> TableWorld<'a> {
    /// Prepares `asset` for table trials.
    pub fn new(asset: &'a ObjectAsset, options: RealWorldOptions) -> Result<Self> {
        options.check()?;
        let reach = ReachWorld::new(asset, options.reach)?;
        let settle = TableScene::new(asset, &options.table, &options.placement)?;
        Ok(TableWorld { reach, settle, options, classes: Vec::new() })
    }

    /// The settings.
    pub fn options(&self) -> &RealWorldOptions {
        &self.options
    }

    /// Trial `k`'s stable pose (seeded by `seed` and `k`), or why none stood: in one of the
    /// world's pose classes ([`TableWorld::with_classes`]; none named: any).
    pub fn stable_pose(
        &self,
        seed: u64,
        k: usize,
    ) -> Result<std::result::Result<StablePose, (DropFailure, usize)>> {
        let mut rng = stream_rng(seed, Stream::TableDrop(k as u64));
        self.settle.settle(self.reach.asset, &self.options.placement, &self.classes, &mut rng)
    }

    /// The world with its object placed in one of `classes` in each trial (the paper's
    /// protocol: each object in one of its graspable pose configurations, drawn per trial).
    pub fn with_classes(mut self, classes: &[StableClass]) -> Self {
        self.classes = classes.to_vec();
        self
    }

    /// What the cameras see of the object at `pose` on the table, and the segmentation of it.
    pub fn sense(&self, pose: &Pose, sensing: Sensing, seed: u64, k: usize) -> Result<SensedScene> {
        let began = std::time::Instant::now();
        let (half, table_pose) = self.options.table.as_box();
        let items = [
            SceneItem { name: "table".into(), shape: SceneShape::Cuboid(half), pose: table_pose },
            SceneItem {
                name: self.reach.asset.manifest.name.clone(),
                shape: SceneShape::Mesh(self.reach.ray_mesh().clone()),
                pose: *pose,
            },
        ];
        let rig = planning_rig(&Point3::from(self.options.rig_target_m))?;
        let noise = match sensing {
            Sensing::Noisy => self.options.reach.noise,
            Sensing::Clean => DepthNoise::none(),
        };
        let mut rng = stream_rng(seed, Stream::Sensing(k as u64));
        let (views, scene_cloud) = render_rig_scene(
            &rig,
            &items,
            self.options.max_depth_m,
            &noise,
            self.options.reach.edge_filter_m,
            &mut rng,
        )?;
        let points: Vec<Point3<f64>> = scene_cloud.iter().map(|(p, _)| *p).collect();
        let mut rng = stream_rng(seed, Stream::Segmentation(k as u64));
        let segmentation = segment_object(&points, &self.options.reach.segment, &mut rng)?;
        let truth = scene_cloud.iter().filter(|(_, l)| *l == 2).count();
        let (mut cloud, mut grid, mut precision, mut recall) = (Vec::new(), None, 0.0, 0.0);
        let mut grid_bound = (Point3::origin(), 0.0);
        if let Ok(s) = &segmentation {
            let hits = s.object_indices.iter().filter(|&&i| scene_cloud[i].1 == 2).count();
            precision = hits as f64 / s.object.len().max(1) as f64;
            recall = hits as f64 / truth.max(1) as f64;
            let n = self.options.reach.cloud_points.min(s.object.len());
            cloud = farthest_point_sample(&s.object, n, k % s.object.len())?;
            // The inside: what no camera saw through, within the segmented cloud's bounds.
            let free = FreeSpace::new(&rig, &views, self.options.free_space_tolerance_m)?;
            let (lo, hi) = crate::geometry::grid::bounds_of(&s.object)
                .ok_or_else(|| Error::invalid("segmented cloud", "is empty"))?;
            let carve = self.options.carve_inside;
            let inside =
                |p: &Point3<f64>| carve && crate::geometry::grid::within(p, &lo, &hi) && !free.seen_free(p);
            let mut g = SdfGrid::from_points_with_inside(
                &cloud,
                self.options.obstacle_cell_m,
                self.options.obstacle_padding_m,
                self.options.obstacle_radius_m,
                inside,
            )?;
            g.union_with(|p| s.table_distance(p, self.options.table_thickness_m));
            grid_bound = crate::plan::obstacle::surface_bound(&g);
            grid = Some(g);
        }
        Ok(SensedScene {
            views,
            scene_cloud,
            segmentation,
            cloud,
            grid,
            grid_bound,
            precision,
            recall,
            sense_s: began.elapsed().as_secs_f64(),
        })
    }

    /// The planning scene of a sensed trial: the arm and the cloud's grid (world frame); an error
    /// for a trial whose segmentation failed.
    pub fn planning_scene<'g>(&'g self, sensed: &'g SensedScene) -> Result<PlanningScene<'g>> {
        let grid =
            sensed.grid.as_ref().ok_or_else(|| Error::invalid("trial to plan", "has no segmented cloud"))?;
        Ok(PlanningScene {
            chain: &self.reach.chain,
            spheres: &self.reach.spheres,
            object: ObjectSdf::with_bound(grid, Pose::identity(), sensed.grid_bound),
        })
    }

    /// Plans trial `k` of `method` from `sensed` (the object truly at `pose`, for the oracle and
    /// the privileged rows only): the plan (`None`: no goal) and its time (s).
    pub fn plan(
        &self,
        method: Method,
        k: usize,
        view: Option<&FieldView>,
        grasps: &[Pose],
        pose: &Pose,
        sensed: &SensedScene,
    ) -> Result<(Option<Plan>, f64)> {
        let scene = self.planning_scene(sensed)?;
        let seen: Option<&[Point3<f64>]> = sensed.segmentation.as_ref().ok().map(|s| s.object.as_slice());
        if method.uses_goal_set() {
            return self.reach.plan_goal_set_in(method, grasps, k, &scene, pose, &sensed.cloud);
        }
        let view =
            view.ok_or_else(|| Error::invalid("method", format!("{} needs a model", method.label())))?;
        let field_method =
            if matches!(method, Method::NgdfApproach | Method::NgdfCleared | Method::NgdfCentred) {
                Method::Ngdf
            } else {
                method
            };
        let first = self.reach.plan_field_in(view, field_method, &scene, pose, &sensed.cloud)?;
        match method {
            Method::NgdfApproach => {
                self.reach.reach_field_grasp(&scene, &first, None, false).map(|(p, t)| (Some(p), t))
            }
            Method::NgdfCleared | Method::NgdfCentred => self
                .reach
                .reach_field_grasp(&scene, &first, seen, method == Method::NgdfCentred)
                .map(|(p, t)| (Some(p), t)),
            _ => {
                let t = first.time_s;
                Ok((Some(first), t))
            }
        }
    }

    /// Runs trial `k` of every `(method, view)` under `sensing`: settles, senses and segments
    /// once, then plans, executes on the table and scores each method. `grasps` are the mesh's
    /// relabelled positives (object frame) for O1 and OMG. Returns the stable pose, the sensed
    /// scene and each method's outcome and plan (what a recording needs).
    pub fn trial_group(
        &self,
        category: &str,
        methods: &[(Method, Option<&FieldView>)],
        grasps: &[Pose],
        sensing: Sensing,
        seed: u64,
        k: usize,
    ) -> Result<TrialGroup> {
        let object = self.reach.asset.manifest.name.clone();
        let base = |method: Method| RealWorldTrial {
            object: object.clone(),
            category: category.to_string(),
            method,
            sensing,
            trial: k,
            stable_pose: String::new(),
            failed_drops: 0,
            failure_stage: String::new(),
            failure_reason: String::new(),
            success: false,
            clean_success: false,
            precision: 0.0,
            recall: 0.0,
            object_points: 0,
            sense_s: 0.0,
            plan_s: 0.0,
            reach: None,
        };
        let stable = match self.stable_pose(seed, k)? {
            Ok(s) => s,
            Err((why, draws)) => {
                let reason = format!("no stable pose in {draws} drops (the last {why:?})");
                let trials = methods
                    .iter()
                    .map(|(m, _)| {
                        let t = RealWorldTrial {
                            failed_drops: draws,
                            failure_stage: "settle".into(),
                            failure_reason: reason.clone(),
                            ..base(*m)
                        };
                        (t, None)
                    })
                    .collect();
                return Ok(TrialGroup { stable: None, sensed: None, trials });
            }
        };
        let sensed = self.sense(&stable.pose, sensing, seed, k)?;
        let exec = ExecutionScene::on_table(
            self.reach.asset,
            &stable.pose,
            &self.options.table,
            &self.options.reach.execution,
        )?;
        let mut trials = Vec::with_capacity(methods.len());
        for (method, view) in methods {
            let mut t = RealWorldTrial {
                stable_pose: stable.class.label().into(),
                failed_drops: stable.failed_draws,
                precision: sensed.precision,
                recall: sensed.recall,
                object_points: sensed.segmentation.as_ref().map_or(0, |s| s.object.len()),
                sense_s: sensed.sense_s,
                ..base(*method)
            };
            if let Err(why) = &sensed.segmentation {
                t.failure_stage = "segment".into();
                t.failure_reason = why.to_string();
                trials.push((t, None));
                continue;
            }
            let (plan, plan_s) = self.plan(*method, k, *view, grasps, &stable.pose, &sensed)?;
            let trial = self.reach.measure_in(&exec, *method, k, plan.as_ref(), &stable.pose, plan_s)?;
            t.plan_s = plan_s;
            t.success = trial.success;
            t.clean_success = trial.held && !trial.hand_overlaps;
            t.failure_stage = if trial.no_goal {
                "no_goal"
            } else if trial.hand_overlaps {
                "hand_inside"
            } else if !trial.held {
                "not_held"
            } else {
                ""
            }
            .into();
            t.reach = Some(trial);
            trials.push((t, plan));
        }
        Ok(TrialGroup { stable: Some(stable), sensed: Some(sensed), trials })
    }
}

/// One trial of every method: the scene they shared and each one's outcome and plan.
pub struct TrialGroup {
    /// The stable pose (`None`: the object never stood).
    pub stable: Option<StablePose>,
    /// What the cameras saw (`None` likewise).
    pub sensed: Option<SensedScene>,
    /// Each method's outcome and plan (`None`: no plan was made).
    pub trials: Vec<(RealWorldTrial, Option<Plan>)>,
}
