//! Reach-and-grasp trials (the paper's Table II, one trial): the object floating at one of 30
//! seeded orientations, a plan by the NGDF or a baseline, its execution by the simulated arm,
//! scored as the paper does and honestly (a hand that ends inside the object has failed).
//! The cameras are perfect ([`Sensing::Clean`], the paper's simulation) or those of the
//! real-system protocol ([`Sensing::Noisy`]: [`ReachOptions::noise`], the jump-edge filter and
//! the object's DBSCAN cluster, as the table's scenes are processed).

use nalgebra::{Point3, Translation3, UnitQuaternion, Vector3};
use rand::seq::IndexedRandom;

use crate::dataset::TrainingSet;
use crate::eval::stats::Rate;
use crate::geometry::Pose;
use crate::geometry::random::uniform_rotation;
use crate::grasps::HandCollider;
use crate::kinematics::SerialChain;
use crate::model::infer::field::FieldModel;
use crate::model::train::checkpoint::EncoderSpec;
use crate::objects::asset::ObjectAsset;
use crate::objects::sdf_grid::{SdfGrid, SdfGridOptions};
use crate::perception::scene::{SceneItem, SceneShape};
use crate::perception::segment::isolate_rendered;
use crate::perception::{farthest_point_sample, fused_cloud, planning_rig};
use crate::plan::goal::FieldInFrame;
use crate::plan::goalset::{GoalRule, goal_set, nearest_goal, plan_with_goal};
use crate::plan::{ObjectSdf, Plan, PlanningScene, plan_with_field};
use crate::robot::Panda;
use crate::robot::Sphere;
use crate::robot::panda::PLANNING_START_Q;
use crate::sim::arm::collision_spheres;
use crate::sim::execute::ExecutionScene;
use crate::{Error, Result};

mod options;
mod trial;

pub use options::{Method, ReachOptions, Sensing};
pub use trial::{ReachTrial, trials_frame};

/// How far the cameras see (m).
const MAX_DEPTH_M: f64 = 6.0;

/// The `n` orientations of the trials, from `seed`.
pub fn trial_rotations(n: usize, seed: u64) -> Vec<UnitQuaternion<f64>> {
    let mut rng = crate::geometry::random::stream_rng(seed, crate::geometry::random::Stream::Main);
    (0..n).map(|_| uniform_rotation(&mut rng)).collect()
}

/// The object's pose with its centroid at `centre`, turned by `rotation` about it (the original
/// put its mesh origin there; a centroid is where the cloud's centre is).
pub fn placed(asset: &ObjectAsset, rotation: &UnitQuaternion<f64>, centre: &Point3<f64>) -> Pose {
    let c = Vector3::from(asset.manifest.centroid_m);
    Pose::from_parts(Translation3::from(centre.coords), *rotation)
        * Pose::from_parts(Translation3::from(-c), UnitQuaternion::identity())
}

/// What one object needs for every trial: the arm, its spheres, the object's grid and collider.
pub struct ReachWorld<'a> {
    /// The object.
    pub asset: &'a ObjectAsset,
    /// The arm to its hand frame.
    pub chain: SerialChain,
    /// Its collision spheres.
    pub spheres: Vec<Sphere>,
    /// The object's signed distance grid (object frame).
    pub grid: SdfGrid,
    /// The grid's surface bound (object frame), found once.
    surface: (Point3<f64>, f64),
    collider: HandCollider,
    shake: crate::grasps::ShakeScene,
    /// The object's mesh for the cameras' rays.
    mesh: std::sync::Arc<parry3d::shape::TriMesh>,
    options: ReachOptions,
}

/// How a model sees the object in a trial.
pub enum FieldView<'a> {
    /// A constant-latent model knows one object as one training view showed it: the object's
    /// pose is given (privileged, as the original's obstacle grid was) and hand poses go to the
    /// field in that view's frame.
    KnownPose {
        /// The model.
        model: &'a FieldModel,
        /// The training view: the object's pose in it and its cloud.
        view: (Pose, Vec<Point3<f64>>),
    },
    /// An encoder sees the trial's own four-camera cloud.
    Cloud(&'a FieldModel),
}

impl<'a> FieldView<'a> {
    /// The view a model needs: with a constant latent, training view 0 of its set.
    pub fn of(model: &'a FieldModel, set: Option<&TrainingSet>) -> Result<Self> {
        match model.checkpoint.encoder {
            EncoderSpec::Constant { .. } => {
                let set = set.ok_or_else(|| {
                    Error::invalid("reach trial", "a constant-latent model needs its training set (view 0)")
                })?;
                model.check_trained_on(set)?;
                let view = set
                    .views
                    .first()
                    .cloned()
                    .ok_or_else(|| Error::invalid("training set", "has no views"))?;
                Ok(FieldView::KnownPose { model, view })
            }
            EncoderSpec::Vn { .. } => Ok(FieldView::Cloud(model)),
        }
    }
}

impl<'a> ReachWorld<'a> {
    /// Prepares `asset` for trials.
    pub fn new(asset: &'a ObjectAsset, options: ReachOptions) -> Result<Self> {
        options.check()?;
        let chain = Panda::hand_chain()?;
        let spheres = collision_spheres(&chain)?;
        let grid = SdfGrid::from_mesh(
            &asset.mesh,
            &SdfGridOptions { cell_m: Some(options.sdf_cell_m), padding_m: Some(options.sdf_padding_m) },
        )?;
        let shake = crate::grasps::ShakeScene::new(asset, crate::grasps::ShakeOptions::default())?;
        let surface = crate::plan::obstacle::surface_bound(&grid);
        Ok(ReachWorld {
            asset,
            chain,
            spheres,
            grid,
            surface,
            collider: HandCollider::new(asset)?,
            shake,
            mesh: std::sync::Arc::new(asset.mesh.to_parry()?),
            options,
        })
    }

    /// The settings.
    pub fn options(&self) -> &ReachOptions {
        &self.options
    }

    /// The object's mesh as the cameras' rays meet it (built once per world).
    pub fn ray_mesh(&self) -> &std::sync::Arc<parry3d::shape::TriMesh> {
        &self.mesh
    }

    /// The object's pose in trial `k`.
    pub fn object_pose(&self, k: usize) -> Result<Pose> {
        let rotations = trial_rotations(self.options.orientations, self.options.rotation_seed);
        let r = rotations.get(k).ok_or_else(|| {
            Error::invalid("orientation", format!("{k} is not below the {} orientations", rotations.len()))
        })?;
        Ok(placed(self.asset, r, &Point3::from(self.options.centre_m)))
    }

    /// Every point the four cameras see of the object at `pose` (world frame) in trial `k`:
    /// perfect cameras' points, or the noisy cameras' (their noise drawn from the rotation seed's
    /// [`Stream::Sensing`](crate::geometry::random::Stream::Sensing)`(k)`) after the jump-edge
    /// filter, outliers and all but the largest DBSCAN cluster are removed.
    pub fn observed(&self, pose: &Pose, sensing: Sensing, k: usize) -> Result<Vec<Point3<f64>>> {
        let rig = planning_rig(&Point3::from(self.options.centre_m))?;
        if sensing == Sensing::Clean {
            return fused_cloud(&rig, &self.mesh, pose, MAX_DEPTH_M, None);
        }
        let items = [SceneItem {
            name: self.asset.manifest.name.clone(),
            shape: SceneShape::Mesh(self.mesh.clone()),
            pose: *pose,
        }];
        let mut rng = crate::geometry::random::stream_rng(
            self.options.rotation_seed,
            crate::geometry::random::Stream::Sensing(k as u64),
        );
        match isolate_rendered(
            &rig,
            &items,
            MAX_DEPTH_M,
            &self.options.noise,
            self.options.edge_filter_m,
            &self.options.segment,
            &mut rng,
        )? {
            Ok(isolated) => Ok(isolated.object),
            Err(why) => Err(Error::invalid(
                format!("noisy cloud of {} in trial {k}", self.asset.manifest.name),
                why.to_string(),
            )),
        }
    }

    /// The four-camera cloud of the object at `pose` in trial `k`, farthest-point sampled (start
    /// point from `k`).
    pub fn cloud(&self, pose: &Pose, sensing: Sensing, k: usize) -> Result<Vec<Point3<f64>>> {
        self.sampled(&self.observed(pose, sensing, k)?, k as u64)
    }

    /// `points` (what the cameras saw) farthest-point sampled to the encoder's cloud.
    fn sampled(&self, points: &[Point3<f64>], seed: u64) -> Result<Vec<Point3<f64>>> {
        let n = self.options.cloud_points.min(points.len());
        let start = (seed as usize) % points.len();
        farthest_point_sample(points, n, start)
    }

    /// The planning scene with the object at `pose`.
    pub fn scene(&self, pose: &Pose) -> PlanningScene<'_> {
        PlanningScene {
            chain: &self.chain,
            spheres: &self.spheres,
            object: ObjectSdf::with_bound(&self.grid, *pose, self.surface),
        }
    }

    /// Plans trial `k` with an NGDF method; returns the plan and the object's pose.
    pub fn plan_ngdf(
        &self,
        view: &FieldView,
        method: Method,
        k: usize,
        sensing: Sensing,
    ) -> Result<(Plan, Pose)> {
        let pose = self.object_pose(k)?;
        Ok((self.plan_ngdf_at(view, method, k, &pose, sensing, None)?, pose))
    }

    /// [`Self::plan_ngdf`] with the object at `pose` (trial `k`'s) and, if rendered already,
    /// what the cameras saw of it.
    fn plan_ngdf_at(
        &self,
        view: &FieldView,
        method: Method,
        k: usize,
        pose: &Pose,
        sensing: Sensing,
        observed: Option<&[Point3<f64>]>,
    ) -> Result<Plan> {
        let cloud = match (view, observed) {
            (FieldView::KnownPose { .. }, _) => Vec::new(),
            (FieldView::Cloud(_), Some(points)) => self.sampled(points, k as u64)?,
            (FieldView::Cloud(_), None) => self.cloud(pose, sensing, k)?,
        };
        self.plan_field_in(view, method, &self.scene(pose), pose, &cloud)
    }

    /// Plans with an NGDF method in `scene` (its obstacle: the object's grid, or what the cameras
    /// saw): a constant-latent model is given the object's `pose` (privileged), an encoder the
    /// `cloud` (world frame, already sampled to the encoder's points).
    pub fn plan_field_in(
        &self,
        view: &FieldView,
        method: Method,
        scene: &PlanningScene,
        pose: &Pose,
        cloud: &[Point3<f64>],
    ) -> Result<Plan> {
        if method.uses_goal_set() {
            return Err(Error::invalid(
                "method",
                format!("{} plans with a goal set, not a field", method.label()),
            ));
        }
        let pose = *pose;
        let cfg = method.planner(&self.options.planner);
        Ok(match view {
            FieldView::KnownPose { model, view: (view_pose, cloud) } => {
                let field = model.for_cloud(cloud)?;
                let seen = FieldInFrame { field: &field, frame: pose * view_pose.inverse() };
                let mean = cloud.iter().map(|p| p.coords).sum::<Vector3<f64>>() / cloud.len() as f64;
                let centre = pose * view_pose.inverse() * Point3::from(mean);
                plan_with_field(scene, &seen, &PLANNING_START_Q, &centre, &cfg)?
            }
            FieldView::Cloud(model) => {
                if cloud.is_empty() {
                    return Err(Error::invalid("cloud for the field", "is empty"));
                }
                let field = model.for_cloud(cloud)?;
                let mean = cloud.iter().map(|p| p.coords).sum::<Vector3<f64>>() / cloud.len() as f64;
                plan_with_field(scene, &field, &PLANNING_START_Q, &Point3::from(mean), &cfg)?
            }
        })
    }

    /// Plans trial `k` with a goal-set method: O1 and OMG over `grasps` (object frame: the
    /// object's known positives, a seeded sample of `goal_set_grasps`), B1-B4 over the detector's
    /// grasps on the trial's cloud. `None` when no grasp has a reachable (collision-free, for
    /// known grasps) goal. Returns the plan, the object's pose and the time (s) from the goal set
    /// (the detector included) to the plan.
    pub fn plan_goal_set(
        &self,
        method: Method,
        grasps: &[Pose],
        k: usize,
        sensing: Sensing,
    ) -> Result<(Option<Plan>, Pose, f64)> {
        let began = std::time::Instant::now();
        let pose = self.object_pose(k)?;
        let cloud = if matches!(method, Method::O1 | Method::Omg) {
            Vec::new()
        } else {
            self.cloud(&pose, sensing, k)?
        };
        let (plan, _) = self.plan_goal_set_in(method, grasps, k, &self.scene(&pose), &pose, &cloud)?;
        Ok((plan, pose, began.elapsed().as_secs_f64()))
    }

    /// [`Self::plan_goal_set`] in `scene` with the object at `pose` (O1 and OMG place the known
    /// grasps by it: privileged) and the detector on `cloud` (world frame, sampled). Returns the
    /// plan and the time (s) from the goal set to the plan.
    pub fn plan_goal_set_in(
        &self,
        method: Method,
        grasps: &[Pose],
        k: usize,
        scene: &PlanningScene,
        pose: &Pose,
        cloud: &[Point3<f64>],
    ) -> Result<(Option<Plan>, f64)> {
        if !method.uses_goal_set() {
            return Err(Error::invalid(
                "method",
                format!("{} plans with a field, not a goal set", method.label()),
            ));
        }
        let began = std::time::Instant::now();
        let known = matches!(method, Method::O1 | Method::Omg);
        let (world, scores): (Vec<Pose>, Vec<f64>) = if known {
            let mut rng = crate::geometry::random::stream_rng(
                self.options.goal_set.seed,
                crate::geometry::random::Stream::GoalSeeds(k as u64),
            );
            let chosen: Vec<Pose> = if grasps.len() > self.options.goal_set_grasps {
                grasps.choose_multiple(&mut rng, self.options.goal_set_grasps).copied().collect()
            } else {
                grasps.to_vec()
            };
            (chosen.iter().map(|g| pose * g).collect(), vec![0.0; chosen.len()])
        } else {
            let detections = crate::grasps::detect::detect_grasps(cloud, &self.options.detector)?;
            detections.iter().map(|d| (d.pose, d.score)).unzip()
        };
        let cfg = &self.options.planner;
        let soft = self.chain.with_limits_shrunk(cfg.soft_limit_padding_rad)?;
        let goals = goal_set(scene, &soft, &world, &PLANNING_START_Q, cfg, &self.options.goal_set, known)?;
        let first = match method {
            // The intended rule (the release read its scores under a misspelt name and took the
            // first feasible grasp).
            Method::B1 => {
                (0..goals.len()).max_by(|&a, &b| scores[goals[a].grasp].total_cmp(&scores[goals[b].grasp]))
            }
            _ => nearest_goal(&goals, &PLANNING_START_Q, self.options.goal_set.joint_distance_weight),
        };
        let Some(first) = first else {
            return Ok((None, began.elapsed().as_secs_f64()));
        };
        let rule = match method {
            Method::B3 => GoalRule::Nearest,
            Method::Omg | Method::B4 => GoalRule::MirrorDescent,
            _ => GoalRule::Fixed,
        };
        let plan =
            plan_with_goal(scene, &goals, first, rule, &PLANNING_START_Q, cfg, &self.options.goal_set)?;
        Ok((Some(plan), began.elapsed().as_secs_f64()))
    }

    /// Executes `plan` with the object at `pose` and measures the trial.
    pub fn measure(
        &self,
        method: Method,
        k: usize,
        plan: Option<&Plan>,
        pose: &Pose,
        plan_s: f64,
    ) -> Result<ReachTrial> {
        let Some(plan) = plan else {
            return Ok(ReachTrial::no_goal(self.asset.manifest.name.clone(), method, k, plan_s));
        };
        let exec = ExecutionScene::new(self.asset, pose, &self.options.execution)?;
        self.measure_in(&exec, method, k, Some(plan), pose, plan_s)
    }

    /// [`Self::measure`] with the plan executed in `exec` (the floating object's scene, or the
    /// table's).
    pub fn measure_in(
        &self,
        exec: &ExecutionScene,
        method: Method,
        k: usize,
        plan: Option<&Plan>,
        pose: &Pose,
        plan_s: f64,
    ) -> Result<ReachTrial> {
        let object = self.asset.manifest.name.clone();
        let Some(plan) = plan else {
            return Ok(ReachTrial::no_goal(object, method, k, plan_s));
        };
        let hand = crate::geometry::pose::from_raw(&plan.final_hand_pose)?;
        let local = pose.inverse() * hand;
        let hand_overlaps = self.collider.open_hand_collides(&local);
        let final_pose_holds = self.shake.run(&mut self.shake.make_data(), &local)?.success && !hand_overlaps;
        let run = exec.execute(&PLANNING_START_Q, &plan.trajectory.waypoints, &self.options.execution)?;
        Ok(ReachTrial {
            object,
            method,
            orientation: k,
            success: run.success,
            held: run.held,
            hand_overlaps,
            final_pose_holds,
            plan_penetrates: plan.final_obstacle.penetrating_waypoints > 0,
            final_goal_cost: plan.final_grasp_distance,
            iterations: plan.history.len(),
            plan_s,
            ik_failed: matches!(plan.init, crate::plan::InitialGuess::IkFailed { .. }),
            no_goal: false,
            execution: Some(run),
        })
    }

    /// The field's grasp (`first`'s last hand pose) reached along its approach in `scene`, moved
    /// clear of `seen` first when given ([`Method::NgdfApproach`], [`Method::NgdfCleared`]), or
    /// onto it with `centre` ([`Method::NgdfCentred`]: clear of it and holding some of it between
    /// the pads, else clear of it): the plan, and the planning time of both plans and the move (s).
    pub fn reach_field_grasp(
        &self,
        scene: &PlanningScene,
        first: &Plan,
        seen: Option<&[Point3<f64>]>,
        centre: bool,
    ) -> Result<(Plan, f64)> {
        let cfg = &self.options.planner;
        let soft = self.chain.with_limits_shrunk(cfg.soft_limit_padding_rad)?;
        let mut grasp = crate::geometry::pose::from_raw(&first.final_hand_pose)?;
        let (mut clear_s, mut goal_cfg) = (0.0, *cfg);
        let goal_for = |grasp: &Pose, goal_cfg: &crate::plan::PlannerOptions| {
            crate::plan::goalset::goal_of(
                scene,
                &soft,
                grasp,
                first.trajectory.last(),
                goal_cfg,
                &self.options.goal_set,
            )
        };
        let mut goal = None;
        if let Some(seen) = seen {
            // The rendering is outside the timed planning, as the encoder's cloud is.
            let began = std::time::Instant::now();
            // The cleared hand has been checked against the cloud by its own boxes, so its
            // goal asks only that no sphere be inside the object, not the goal sets' 1 cm,
            // which refuses a palm a few millimetres from a wide object.
            goal_cfg.obstacle.clearance_m = 0.0;
            if centre {
                // The kept seed's grasp first, then the other seeds' in their rank, up to
                // `candidates`: the first that centres on the cloud and has an approach; where
                // none does as it stands, each turned about its approach in the centring's steps.
                let mut order: Vec<usize> = (0..first.seed_ends.len()).filter(|&i| i != first.seed).collect();
                order.sort_by(|&a, &b| first.seed_ends[a].rank(&first.seed_ends[b]));
                let others = order.into_iter().map(|i| first.seed_ends[i].final_hand_pose);
                let raws: Vec<[f64; 7]> = std::iter::once(first.final_hand_pose)
                    .chain(others)
                    .take(self.options.centre.candidates)
                    .collect();
                'turns: for turn in self.options.centre.turns() {
                    let turn = Pose::from_parts(
                        Translation3::identity(),
                        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), turn),
                    );
                    for raw in &raws {
                        let candidate = crate::geometry::pose::from_raw(raw)? * turn;
                        if let Some(c) =
                            crate::grasps::hand::centre_on_cloud(&candidate, seen, &self.options.centre)?
                        {
                            goal = goal_for(&c.pose, &goal_cfg);
                            if goal.is_some() {
                                grasp = c.pose;
                                break 'turns;
                            }
                        }
                    }
                }
            }
            if goal.is_none() {
                if let Some(c) = crate::grasps::hand::clear_of_cloud(&grasp, seen, &self.options.clear)? {
                    grasp = c.pose;
                }
                goal = goal_for(&grasp, &goal_cfg);
            }
            clear_s = began.elapsed().as_secs_f64();
        } else {
            goal = goal_for(&grasp, &goal_cfg);
        }
        let plan = match goal {
            Some(g) => plan_with_goal(
                scene,
                &[g],
                0,
                GoalRule::Fixed,
                &PLANNING_START_Q,
                cfg,
                &self.options.goal_set,
            )?,
            // No collision-free approach to the field's grasp: the field's own plan runs.
            None => first.clone(),
        };
        let t = first.time_s + clear_s + if plan.final_goal.is_some() { plan.time_s } else { 0.0 };
        Ok((plan, t))
    }

    /// Clean and raw success of `method` over every configured orientation, each trial as
    /// [`ReachWorld::trial`] runs it: the rate loop of an experiment that journals nothing.
    pub fn rates(
        &self,
        method: Method,
        view: Option<&FieldView>,
        grasps: &[Pose],
        sensing: Sensing,
    ) -> Result<(Rate, Rate)> {
        let (mut clean, mut raw) = (0, 0);
        let n = self.options.orientations;
        for k in 0..n {
            let (trial, _) = self.trial(method, k, view, grasps, sensing)?;
            clean += trial.clean_success() as usize;
            raw += trial.success as usize;
        }
        Ok((Rate::new(clean, n), Rate::new(raw, n)))
    }

    /// Plans, executes and measures trial `k` of `method` (`view` for the NGDF methods, `grasps`
    /// for O1) with the cameras of `sensing` (for the methods that read the cloud: B1-B4, an
    /// encoder's field, the clearing).
    pub fn trial(
        &self,
        method: Method,
        k: usize,
        view: Option<&FieldView>,
        grasps: &[Pose],
        sensing: Sensing,
    ) -> Result<(ReachTrial, Option<Plan>)> {
        match method {
            m if m.uses_goal_set() => {
                let (plan, pose, plan_s) = self.plan_goal_set(m, grasps, k, sensing)?;
                Ok((self.measure(method, k, plan.as_ref(), &pose, plan_s)?, plan))
            }
            Method::NgdfApproach | Method::NgdfCleared | Method::NgdfCentred => {
                let view = view
                    .ok_or_else(|| Error::invalid("method", format!("{} needs a model", method.label())))?;
                let pose = self.object_pose(k)?;
                // What the cameras saw, rendered once: the encoder's cloud and the clearing's.
                let seen = if matches!(method, Method::NgdfCleared | Method::NgdfCentred) {
                    Some(self.observed(&pose, sensing, k)?)
                } else {
                    None
                };
                let first = self.plan_ngdf_at(view, Method::Ngdf, k, &pose, sensing, seen.as_deref())?;
                let (plan, t) = self.reach_field_grasp(
                    &self.scene(&pose),
                    &first,
                    seen.as_deref(),
                    method == Method::NgdfCentred,
                )?;
                Ok((self.measure(method, k, Some(&plan), &pose, t)?, Some(plan)))
            }
            _ => {
                let view = view
                    .ok_or_else(|| Error::invalid("method", format!("{} needs a model", method.label())))?;
                let (plan, pose) = self.plan_ngdf(view, method, k, sensing)?;
                let t = plan.time_s;
                Ok((self.measure(method, k, Some(&plan), &pose, t)?, Some(plan)))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{Method, ReachTrial};

    #[test]
    fn a_trial_without_a_goal_reads_back_from_json_with_its_nan_cost() {
        let t = ReachTrial::no_goal("bottle_0".into(), Method::B1, 3, 0.5);
        let json = serde_json::to_string(&t).unwrap();
        assert!(json.contains("\"final_goal_cost\":null"), "{json}");
        let back: ReachTrial = serde_json::from_str(&json).unwrap();
        assert!(back.final_goal_cost.is_nan() && back.no_goal && back.orientation == 3);
    }
}
