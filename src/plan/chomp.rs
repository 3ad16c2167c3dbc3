//! The optimiser (docs/planner.md 3-4): the initial IK and smoothstep trajectory, then per
//! iteration the grasp, smoothness and obstacle gradients, preconditioned by `A^-1`, a step of
//! Adam (CHOMP-Adam) or a fixed covariant step (the "no Adam" ablation), and the limit pass.

use std::time::Instant;

use nalgebra::{Point3, Translation3};
use serde::{Deserialize, Serialize};

use super::goal::field_goals;
use super::limits::{JointLimits, limit_pass};
use super::obstacle::{ObjectSdf, ObstacleEval, ObstacleWorkspace, obstacle_gradient};
use super::options::{Optimizer, PlannerOptions};
use super::smooth::Smoothness;
use super::trajectory::Trajectory;
use crate::geometry::optim::Adam;
use crate::geometry::{Pose, PoseField, pose};
use crate::kinematics::{IkOptions, JointAxis, SerialChain, solve_ik};
use crate::robot::{ARM_DOF, ArmConfig, Sphere};
use crate::{Error, Result};

/// The world the planner plans in: the arm (a chain from `link0` to `hand`, with its true
/// limits), its collision spheres and the object's distance grid at its pose.
#[derive(Debug, Clone)]
pub struct PlanningScene<'a> {
    /// The arm, base to the hand (flange) frame.
    pub chain: &'a SerialChain,
    /// Collision spheres on the chain's frames.
    pub spheres: &'a [Sphere],
    /// The object.
    pub object: ObjectSdf<'a>,
}

/// How the trajectory started.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum InitialGuess {
    /// IK reached the standoff pose: the anchor is its solution.
    Ik {
        /// The solution (the anchor).
        q: ArmConfig,
    },
    /// IK did not reach it: every waypoint at the start, as the original falls back.
    IkFailed {
        /// Why.
        reason: String,
    },
    /// Every waypoint at the start by choice (the "no initial IK" ablation).
    AtRest,
    /// Towards a goal of a goal set (the baselines): the anchor is its configuration.
    Goal {
        /// Its index in the goal set.
        index: usize,
        /// Its configuration (the anchor).
        q: ArmConfig,
    },
}

/// One iteration's costs (before its step).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct IterationRecord {
    /// The grasp cost (the field's mean distance, m).
    pub grasp: f64,
    /// The smoothness cost (unweighted).
    pub smooth: f64,
    /// The obstacle cost (unweighted) and collisions.
    pub obstacle: ObstacleEval,
    /// The obstacle weight used.
    pub obstacle_weight: f64,
}

/// How one of a plan's seeds ended.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SeedEnd {
    /// Waypoints with a sphere inside the object.
    pub penetrating_waypoints: usize,
    /// The final cost: the grasp, obstacle and smoothness terms at the last iteration's weights.
    pub cost: f64,
    /// The hand (flange) pose at its last waypoint (world; position, quaternion w x y z): the
    /// seed's grasp.
    #[serde(default)]
    pub final_hand_pose: [f64; 7],
}

impl SeedEnd {
    /// The order the plan is chosen by: feasible first (cuRobo's rule: the fewest waypoints
    /// with a sphere inside the object), then the lowest cost.
    pub fn rank(&self, other: &SeedEnd) -> std::cmp::Ordering {
        self.penetrating_waypoints.cmp(&other.penetrating_waypoints).then(self.cost.total_cmp(&other.cost))
    }
}

/// A planned trajectory and how it came about.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// The result: the last iterate.
    pub trajectory: Trajectory,
    /// How it started.
    pub init: InitialGuess,
    /// Per iteration.
    pub history: Vec<IterationRecord>,
    /// The hand (flange) pose at the last waypoint (world; position, quaternion w x y z).
    pub final_hand_pose: [f64; 7],
    /// The goal cost there: the field's mean distance (m) for a field goal; for a goal set,
    /// the last waypoint's joint-space distance to its goal (rad; 0 after the projection).
    pub final_grasp_distance: f64,
    /// The goal of a goal set the plan ended on (index into the set).
    pub final_goal: Option<usize>,
    /// The obstacle term on the final trajectory.
    pub final_obstacle: ObstacleEval,
    /// Which of the planner's seeds it is (0: the paper's initial IK; [`PlannerOptions::seeds`]).
    #[serde(default)]
    pub seed: usize,
    /// How every seed that ran ended, when more than one did (the plan is the first by
    /// [`SeedEnd::rank`]).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub seed_ends: Vec<SeedEnd>,
    /// Wall time of the plan, initialisation included (s).
    pub time_s: f64,
}

/// The initial trajectory: IK to the start's orientation `standoff` back from `centre` along
/// the approach axis (one seed, the start; the soft limits), smoothstep-interpolated; or every
/// waypoint at the start when IK fails or is off.
pub fn initial_trajectory(
    soft_chain: &SerialChain,
    start: &ArmConfig,
    centre: &Point3<f64>,
    cfg: &PlannerOptions,
) -> Result<(Trajectory, InitialGuess)> {
    initial_trajectory_turned(soft_chain, start, centre, 0.0, cfg)
}

/// [`initial_trajectory`] with its IK target turned `yaw` (rad) about the vertical through
/// `centre` (seed `k` of [`PlannerOptions::seeds`]: [`seed_yaw`]).
pub fn initial_trajectory_turned(
    soft_chain: &SerialChain,
    start: &ArmConfig,
    centre: &Point3<f64>,
    yaw: f64,
    cfg: &PlannerOptions,
) -> Result<(Trajectory, InitialGuess)> {
    if !cfg.initial_ik {
        return Ok((Trajectory::at_rest(*start, cfg.waypoints)?, InitialGuess::AtRest));
    }
    let mut frames = vec![Pose::identity(); soft_chain.n_frames()];
    soft_chain.fk_into(start, &mut frames);
    let hand = frames[frames.len() - 1];
    let about_centre = Pose::from_parts(Translation3::from(centre.coords), Default::default());
    let turn = about_centre
        * Pose::from_parts(Default::default(), nalgebra::UnitQuaternion::from_euler_angles(0.0, 0.0, yaw))
        * about_centre.inverse();
    let target = turn
        * Pose::from_parts(Translation3::from(centre.coords), hand.rotation)
        * Pose::translation(0.0, 0.0, -cfg.init_standoff_m);
    let opts = IkOptions { random_restarts: 0, ..IkOptions::default() };
    match solve_ik(soft_chain, &target, &[start.to_vec()], &opts) {
        Ok(sol) => {
            let q: ArmConfig = std::array::from_fn(|j| sol.q[j]);
            Ok((Trajectory::smoothstep(*start, q, cfg.waypoints)?, InitialGuess::Ik { q }))
        }
        Err(Error::IkUnreachable { detail }) => {
            Ok((Trajectory::at_rest(*start, cfg.waypoints)?, InitialGuess::IkFailed { reason: detail }))
        }
        Err(e) => Err(e),
    }
}

/// Buffers of one plan: frames and joint axes of every configuration, gradients.
pub(super) struct Workspace {
    pub(super) frames: Vec<Vec<Pose>>,
    pub(super) axes: Vec<[JointAxis; ARM_DOF]>,
    pub(super) g_obs: Vec<ArmConfig>,
    pub(super) g_smooth: Vec<ArmConfig>,
    pub(super) g: Vec<ArmConfig>,
    pub(super) u: Vec<ArmConfig>,
    pub(super) obstacle: ObstacleWorkspace,
    pub(super) limit_scratch: (Vec<ArmConfig>, Vec<ArmConfig>),
}

impl Workspace {
    pub(super) fn new(chain: &SerialChain, t: &Trajectory) -> Self {
        let n = t.waypoints.len();
        let mut frames = vec![vec![Pose::identity(); chain.n_frames()]; n + 2];
        chain.fk_into(&t.start, &mut frames[0]);
        chain.fk_into(&t.anchor, &mut frames[n + 1]);
        Workspace {
            frames,
            axes: vec![[JointAxis::default(); ARM_DOF]; n],
            g_obs: vec![[0.0; ARM_DOF]; n],
            g_smooth: vec![[0.0; ARM_DOF]; n],
            g: vec![[0.0; ARM_DOF]; n],
            u: vec![[0.0; ARM_DOF]; n],
            obstacle: ObstacleWorkspace::default(),
            limit_scratch: (Vec::new(), Vec::new()),
        }
    }

    /// FK and joint axes of every waypoint.
    pub(super) fn kinematics(&mut self, chain: &SerialChain, t: &Trajectory) {
        for (i, q) in t.waypoints.iter().enumerate() {
            chain.fk_into(q, &mut self.frames[i + 1]);
            chain.joint_axes_into(&self.frames[i + 1], &mut self.axes[i]);
        }
    }

    /// The obstacle term on the current kinematics into `g_obs` (none on the last
    /// `tail_without_cost` waypoints).
    pub(super) fn obstacle(
        &mut self,
        scene: &PlanningScene,
        cfg: &PlannerOptions,
        tail_without_cost: usize,
    ) -> ObstacleEval {
        obstacle_gradient(
            scene.spheres,
            &scene.object,
            &self.frames,
            &self.axes,
            cfg.dt_s,
            &cfg.obstacle,
            tail_without_cost,
            &mut self.obstacle,
            &mut self.g_obs,
        )
    }

    /// `g` = the obstacle gradient weighted by `w_obs` and clipped elementwise, plus the
    /// weighted smoothness gradient of `t`.
    pub(super) fn smooth_and_obstacle_gradient(
        &mut self,
        smooth: &Smoothness,
        t: &Trajectory,
        w_obs: f64,
        cfg: &PlannerOptions,
    ) {
        smooth.gradient_into(t, &mut self.g_smooth);
        for ((g, o), s) in self.g.iter_mut().zip(&self.g_obs).zip(&self.g_smooth) {
            for j in 0..ARM_DOF {
                g[j] = (w_obs * o[j]).clamp(-cfg.obstacle_clip, cfg.obstacle_clip) + cfg.smooth_weight * s[j];
            }
        }
    }

    /// The limit pass on `t`'s waypoints, then an error if any became non-finite.
    pub(super) fn keep_limits(
        &mut self,
        t: &mut Trajectory,
        limits: &JointLimits,
        smooth: &Smoothness,
        cfg: &PlannerOptions,
        iteration: usize,
    ) -> Result<()> {
        limit_pass(
            &mut t.waypoints,
            limits,
            smooth,
            cfg.limit_passes,
            cfg.limit_tolerance_rad,
            &mut self.limit_scratch,
        );
        if t.waypoints.iter().flatten().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(Error::numerical("plan", format!("a waypoint became non-finite at iteration {iteration}")))
        }
    }
}

/// One seed's trajectory and optimiser state.
struct Seed {
    traj: Trajectory,
    init: InitialGuess,
    ws: Workspace,
    adam: Adam<ARM_DOF>,
    history: Vec<IterationRecord>,
}

impl Seed {
    /// Iteration `t`'s step, the field's `grasp` distance and its joint gradient `g_goal` at
    /// the last waypoint given (the kinematics done).
    fn step(
        &mut self,
        scene: &PlanningScene,
        (smooth, limits): (&Smoothness, &JointLimits),
        cfg: &PlannerOptions,
        t: usize,
        (grasp, g_goal): (f64, ArmConfig),
    ) -> Result<()> {
        let (ws, traj) = (&mut self.ws, &mut self.traj);
        let n = traj.waypoints.len();
        let w_obs = cfg.obstacle_weight.at(t);
        let obstacle = ws.obstacle(scene, cfg, 0);
        ws.smooth_and_obstacle_gradient(smooth, traj, w_obs, cfg);
        for (g, goal) in ws.g[n - 1].iter_mut().zip(g_goal) {
            *g += cfg.grasp_weight * goal;
        }
        self.history.push(IterationRecord {
            grasp,
            smooth: smooth.cost(traj),
            obstacle,
            obstacle_weight: w_obs,
        });
        smooth.apply_a_inv(&ws.g, &mut ws.u);
        let lr = cfg.step_size(t);
        match cfg.optimizer {
            Optimizer::ChompAdam => self.adam.step(&ws.u, t, lr, &mut traj.waypoints),
            Optimizer::Chomp => {
                for (q, u) in traj.waypoints.iter_mut().zip(&ws.u) {
                    for j in 0..ARM_DOF {
                        q[j] -= lr * u[j];
                    }
                }
            }
        }
        ws.keep_limits(traj, limits, smooth, cfg, t)
    }
}

/// Runs `f` on every seed, on rayon's threads when there are several (each seed's work is its
/// own, so the result does not depend on the threads).
fn each_seed<T: Send>(seeds: &mut [T], f: impl Fn(&mut T) -> Result<()> + Sync + Send) -> Result<()> {
    use rayon::prelude::*;
    if seeds.len() == 1 { f(&mut seeds[0]) } else { seeds.par_iter_mut().try_for_each(f) }
}

/// The field's goal at every seed's last hand pose, asked once for all.
fn seed_goals(field: &dyn PoseField, seeds: &[Seed], hand: usize) -> Result<Vec<(f64, ArmConfig)>> {
    let hands: Vec<(Pose, &[JointAxis; ARM_DOF])> = seeds
        .iter()
        .map(|s| {
            let n = s.traj.waypoints.len();
            (s.ws.frames[n][hand], &s.ws.axes[n - 1])
        })
        .collect();
    field_goals(field, &hands, hand)
}

/// Seed `k`'s turn of the paper's IK target about the vertical through the cloud's centre
/// (rad), of `seeds`: 0 for seed 0, then alternately left and right in equal steps out to a
/// quarter turn (the front half of the object as the arm sees it; targets turned further
/// behind the object were out of IK's reach for most of them).
pub fn seed_yaw(k: usize, seeds: usize) -> f64 {
    if k == 0 {
        return 0.0;
    }
    let steps = (seeds - 1).div_ceil(2) as f64;
    let side = if k % 2 == 1 { 1.0 } else { -1.0 };
    side * k.div_ceil(2) as f64 / steps * std::f64::consts::FRAC_PI_2
}

/// The seeds' initial trajectories: seed 0 the paper's; seed `k` its IK target turned
/// [`seed_yaw`] about the vertical through `centre`, kept only where IK reaches it.
fn initial_seeds(
    chain: &SerialChain,
    soft: &SerialChain,
    start: &ArmConfig,
    centre: &Point3<f64>,
    cfg: &PlannerOptions,
) -> Result<Vec<Seed>> {
    let mut seeds = Vec::with_capacity(cfg.seeds);
    for k in 0..cfg.seeds {
        let yaw = seed_yaw(k, cfg.seeds);
        let (traj, init) = initial_trajectory_turned(soft, start, centre, yaw, cfg)?;
        if k > 0 && !matches!(init, InitialGuess::Ik { .. }) {
            continue;
        }
        let ws = Workspace::new(chain, &traj);
        let adam = Adam::<ARM_DOF>::new(traj.waypoints.len(), cfg.betas, cfg.adam_eps);
        seeds.push(Seed { traj, init, ws, adam, history: Vec::with_capacity(cfg.iterations) });
    }
    Ok(seeds)
}

/// Plans a reach and grasp with `field` as the goal cost from arm configuration `start`;
/// `cloud_centre` is the centre of the cloud the field was given (the initial IK aims at it).
/// With [`PlannerOptions::seeds`] above 1, the seeds run in lockstep and the first by
/// [`SeedEnd::rank`] (feasible first, then the lowest final cost) is
/// returned, [`Plan::seed_ends`] saying how every seed ended.
pub fn plan_with_field(
    scene: &PlanningScene,
    field: &dyn PoseField,
    start: &ArmConfig,
    cloud_centre: &Point3<f64>,
    cfg: &PlannerOptions,
) -> Result<Plan> {
    let began = Instant::now();
    cfg.check()?;
    let chain = scene.chain;
    chain.check_config(start).map_err(|e| Error::invalid("planning start", e.to_string()))?;
    if !cloud_centre.coords.iter().all(|v| v.is_finite()) {
        return Err(Error::invalid("cloud centre", format!("{cloud_centre:?} is not finite")));
    }
    let soft = chain.with_limits_shrunk(cfg.soft_limit_padding_rad)?;
    let limits = JointLimits::of(&soft)?;
    let smooth = Smoothness::new(cfg.waypoints, cfg.dt_s)?;
    let mut seeds = initial_seeds(chain, &soft, start, cloud_centre, cfg)?;
    let hand = chain.n_frames() - 1;
    let kinematics = |s: &mut Seed| {
        s.ws.kinematics(chain, &s.traj);
        Ok(())
    };
    for t in 1..=cfg.iterations {
        each_seed(&mut seeds, kinematics)?;
        let goals = seed_goals(field, &seeds, hand)?;
        let mut with_goals: Vec<(&mut Seed, (f64, ArmConfig))> = seeds.iter_mut().zip(goals).collect();
        each_seed(&mut with_goals, |(s, goal)| s.step(scene, (&smooth, &limits), cfg, t, *goal))?;
    }
    each_seed(&mut seeds, kinematics)?;
    let finals = seed_goals(field, &seeds, hand)?;
    let w_obs = cfg.obstacle_weight.at(cfg.iterations);
    let mut ends: Vec<(f64, ObstacleEval, SeedEnd)> = Vec::with_capacity(seeds.len());
    for (s, (d, _)) in seeds.iter_mut().zip(&finals) {
        let obstacle = s.ws.obstacle(scene, cfg, 0);
        let cost = cfg.grasp_weight * d + w_obs * obstacle.cost + cfg.smooth_weight * smooth.cost(&s.traj);
        let final_hand_pose = pose::to_raw(&s.ws.frames[s.traj.waypoints.len()][hand]);
        ends.push((
            *d,
            obstacle,
            SeedEnd { penetrating_waypoints: obstacle.penetrating_waypoints, cost, final_hand_pose },
        ));
    }
    let best = (0..seeds.len()).min_by(|&a, &b| ends[a].2.rank(&ends[b].2)).unwrap_or(0);
    let seed_ends = if seeds.len() > 1 { ends.iter().map(|e| e.2).collect() } else { Vec::new() };
    let (final_grasp_distance, final_obstacle, _) = ends.swap_remove(best);
    let s = seeds.swap_remove(best);
    let n = s.traj.waypoints.len();
    Ok(Plan {
        final_hand_pose: pose::to_raw(&s.ws.frames[n][hand]),
        trajectory: s.traj,
        init: s.init,
        history: s.history,
        final_grasp_distance,
        final_goal: None,
        final_obstacle,
        seed: best,
        seed_ends,
        time_s: began.elapsed().as_secs_f64(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::Panda;
    use crate::robot::panda::PLANNING_START_Q;

    #[test]
    fn the_seeds_turns_are_distinct_within_a_quarter_turn_and_reach_it() {
        for seeds in 1..=17 {
            let mut yaws: Vec<f64> = (0..seeds).map(|k| seed_yaw(k, seeds)).collect();
            assert_eq!(yaws[0], 0.0);
            assert!(yaws.iter().all(|y| y.abs() <= std::f64::consts::FRAC_PI_2 + 1e-12), "{yaws:?}");
            if seeds > 1 {
                assert!((yaws[1] - seed_yaw(1, seeds)).abs() < 1e-12 && yaws[1] > 0.0);
                let widest = yaws.iter().fold(0f64, |m, y| m.max(y.abs()));
                assert!((widest - std::f64::consts::FRAC_PI_2).abs() < 1e-12, "{seeds}: {yaws:?}");
            }
            yaws.sort_by(f64::total_cmp);
            assert!(yaws.windows(2).all(|w| w[1] - w[0] > 1e-3), "{seeds}: {yaws:?}");
        }
    }

    #[test]
    fn the_start_pose_and_the_initial_target_are_the_originals() {
        // docs/planner.md 12.3: hand origin (0.1461, 0, 0.7060), approach (0.4794, 0, -0.8776);
        // the target 0.28 m back from a cloud centred at (0.5, 0, 0.5): (0.3658, 0, 0.7457).
        let chain = Panda::hand_chain().unwrap();
        let hand = chain.tip_pose(&PLANNING_START_Q).unwrap();
        let p = hand.translation.vector;
        let z = hand.rotation * nalgebra::Vector3::z();
        for (got, want) in
            [(p.x, 0.1461), (p.y, 0.0), (p.z, 0.7060), (z.x, 0.4794), (z.y, 0.0), (z.z, -0.8776)]
        {
            assert!((got - want).abs() < 1e-4, "{got} vs {want}");
        }
        let soft = chain.with_limits_shrunk(0.2).unwrap();
        let cfg = PlannerOptions::default();
        let (t, init) =
            initial_trajectory(&soft, &PLANNING_START_Q, &Point3::new(0.5, 0.0, 0.5), &cfg).unwrap();
        let InitialGuess::Ik { q } = init else { panic!("IK failed: {init:?}") };
        assert_eq!(t.anchor, q);
        let reached = soft.tip_pose(&q).unwrap();
        let r = reached.translation.vector;
        for (got, want) in [(r.x, 0.3658), (r.y, 0.0), (r.z, 0.7457)] {
            assert!((got - want).abs() < 1e-4, "{got} vs {want}");
        }
        assert!(reached.rotation.angle_to(&hand.rotation) < 1e-4);
        // The smoothstep start: xi_30 = q_s + 0.99695 (q_e - q_s).
        for j in 0..ARM_DOF {
            let want = PLANNING_START_Q[j] + 0.996_946_9 * (q[j] - PLANNING_START_Q[j]);
            assert!((t.last()[j] - want).abs() < 1e-6);
        }
        let cfg = PlannerOptions { initial_ik: false, ..cfg };
        let (t, init) =
            initial_trajectory(&soft, &PLANNING_START_Q, &Point3::new(0.5, 0.0, 0.5), &cfg).unwrap();
        assert_eq!(init, InitialGuess::AtRest);
        assert!(t.waypoints.iter().all(|w| *w == PLANNING_START_Q) && t.anchor == PLANNING_START_Q);
    }

    #[test]
    fn adam_moves_every_element_by_the_step_size_at_first_and_the_schedule_is_the_originals() {
        let cfg = PlannerOptions::default();
        let mut adam = Adam::<ARM_DOF>::new(3, cfg.betas, cfg.adam_eps);
        let u = vec![[1.0, -2.0, 1e-3, 0.0, 5.0, -1e-4, 3.0]; 3];
        let mut xi = vec![[0.0; ARM_DOF]; 3];
        adam.step(&u, 1, cfg.step_size(1), &mut xi);
        for row in &xi {
            for (x, g) in row.iter().zip(&u[0]) {
                let want = if *g == 0.0 { 0.0 } else { -0.03 * 0.999 * g.signum() };
                // Exactly lr * g / (|g| + eps): the sign, up to Adam's epsilon.
                let tol = if *g == 0.0 { 0.0 } else { 0.03 * 2e-8 / g.abs() };
                assert!((x - want).abs() <= tol, "{x} vs {want}");
            }
        }
        // Bias correction: a constant gradient keeps moving by the step size.
        let before = xi.clone();
        adam.step(&u, 2, cfg.step_size(2), &mut xi);
        assert!((before[0][0] - xi[0][0] - 0.03 * 0.999f64.powi(2)).abs() < 1e-9);
        let w = |k| cfg.obstacle_weight.at(k);
        assert_eq!(w(1), 0.1);
        assert_eq!(w(462), 0.1);
        assert!((w(463) - 0.1002).abs() < 1e-4, "{}", w(463));
        assert!((w(500) - 0.1448).abs() < 1e-4, "{}", w(500));
        assert!((cfg.step_size(500) - 0.0182).abs() < 1e-4);
    }
}
