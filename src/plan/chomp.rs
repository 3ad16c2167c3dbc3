//! The optimiser (docs/planner.md 3-4): the initial IK and smoothstep trajectory, then per
//! iteration the grasp, smoothness and obstacle gradients, preconditioned by `A^-1`, a step of
//! Adam (CHOMP-Adam) or a fixed covariant step (the "no Adam" ablation), and the limit pass.

use std::time::Instant;

use nalgebra::{Point3, Translation3};
use serde::{Deserialize, Serialize};

use super::goal::field_goal;
use super::limits::{JointLimits, limit_pass};
use super::obstacle::{ObjectSdf, ObstacleEval, ObstacleOptions, ObstacleWorkspace, obstacle_gradient};
use super::smooth::Smoothness;
use super::trajectory::Trajectory;
use crate::geometry::optim::Adam;
use crate::geometry::{Pose, PoseField, pose};
use crate::kinematics::{IkOptions, JointAxis, SerialChain, solve_ik};
use crate::robot::{ARM_DOF, ArmConfig, Sphere};
use crate::{Error, Result};

/// How a step is taken from the preconditioned gradient `U = A^-1 G`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Optimizer {
    /// Adam on `U` with a decaying rate (the paper's CHOMP-Adam).
    #[default]
    ChompAdam,
    /// `xi -= lr U` (CHOMP's covariant step; the "no Adam" ablation).
    Chomp,
}

/// An exponential schedule `base * rate^k` held beyond a bound.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObstacleSchedule {
    /// The value at iteration 0.
    pub base: f64,
    /// Growth per iteration.
    pub rate: f64,
    /// The floor (the original's `min_obstacle_weight`).
    pub min: f64,
}

impl ObstacleSchedule {
    /// The weight at iteration `k`: `max(base rate^k, min)`.
    pub fn at(&self, k: usize) -> f64 {
        (self.base * self.rate.powi(k as i32)).max(self.min)
    }
}

/// The most waypoints a plan may have.
pub const MAX_WAYPOINTS: usize = 1000;
/// The most iterations a plan may run.
pub const MAX_ITERATIONS: usize = 100_000;

/// Every setting of the planner; the defaults are the original's (docs/planner.md 10).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlannerOptions {
    /// Waypoints between start and anchor.
    pub waypoints: usize,
    /// Time between waypoints in the smoothness cost (s).
    pub dt_s: f64,
    /// Iterations (the NGDF planner never stops early).
    pub iterations: usize,
    /// CHOMP-Adam or plain covariant steps.
    pub optimizer: Optimizer,
    /// Step size at iteration 0.
    pub lr: f64,
    /// The step size's decay per iteration.
    pub lr_decay: f64,
    /// Adam's moment decays.
    pub betas: (f64, f64),
    /// Adam's epsilon.
    pub adam_eps: f64,
    /// Weight of the grasp cost.
    pub grasp_weight: f64,
    /// Weight of the smoothness cost.
    pub smooth_weight: f64,
    /// Weight of the obstacle cost, per iteration.
    pub obstacle_weight: ObstacleSchedule,
    /// The obstacle term.
    pub obstacle: ObstacleOptions,
    /// The weighted obstacle gradient is clipped elementwise to this.
    pub obstacle_clip: f64,
    /// The soft limits lie this far inside the arm's (rad).
    pub soft_limit_padding_rad: f64,
    /// At most this many limit passes per iteration.
    pub limit_passes: usize,
    /// The limit pass stops below this violation (Frobenius norm, rad).
    pub limit_tolerance_rad: f64,
    /// Start from IK to a pose `init_standoff_m` back from the cloud's centre (else every
    /// waypoint at the start: the "no initial IK" ablation).
    pub initial_ik: bool,
    /// How far back along the start's approach axis the initial hand pose sits (m).
    pub init_standoff_m: f64,
}

impl Default for PlannerOptions {
    fn default() -> Self {
        PlannerOptions {
            waypoints: 30,
            dt_s: 0.1,
            iterations: 500,
            optimizer: Optimizer::ChompAdam,
            lr: 0.03,
            lr_decay: 0.999,
            betas: (0.9, 0.999),
            adam_eps: 1e-8,
            grasp_weight: 1000.0,
            smooth_weight: 0.01,
            obstacle_weight: ObstacleSchedule { base: 0.001, rate: 1.01, min: 0.1 },
            obstacle: ObstacleOptions::default(),
            obstacle_clip: 10.0,
            soft_limit_padding_rad: 0.2,
            limit_passes: 10,
            limit_tolerance_rad: 1e-2,
            initial_ik: true,
            init_standoff_m: 0.28,
        }
    }
}

impl PlannerOptions {
    /// Checks every setting; the error names it, its value and its range.
    pub fn check(&self) -> Result<()> {
        let bad = |name: &str, value: String, range: &str| {
            Err(Error::invalid(format!("planner setting {name}"), format!("{value} is not {range}")))
        };
        let positive = |v: f64| v > 0.0 && v.is_finite();
        let non_negative = |v: f64| v >= 0.0 && v.is_finite();
        // Upper bounds from sense: the original plans 30 waypoints in 500 iterations; a
        // trajectory's memory and an iteration's time grow with the waypoints.
        if !(2..=MAX_WAYPOINTS).contains(&self.waypoints) {
            return bad("waypoints", self.waypoints.to_string(), &format!("in 2..={MAX_WAYPOINTS}"));
        }
        if !(1..=MAX_ITERATIONS).contains(&self.iterations) {
            return bad("iterations", self.iterations.to_string(), &format!("in 1..={MAX_ITERATIONS}"));
        }
        if self.limit_passes > 1000 {
            return bad("limit_passes", self.limit_passes.to_string(), "in 0..=1000");
        }
        for (name, v) in [
            ("dt_s", self.dt_s),
            ("lr", self.lr),
            ("lr_decay", self.lr_decay),
            ("adam_eps", self.adam_eps),
            ("obstacle_clip", self.obstacle_clip),
            ("obstacle.epsilon_m", self.obstacle.epsilon_m),
            ("obstacle.penalize_inside", self.obstacle.penalize_inside),
            ("obstacle_weight.rate", self.obstacle_weight.rate),
            ("limit_tolerance_rad", self.limit_tolerance_rad),
        ] {
            if !positive(v) {
                return bad(name, v.to_string(), "a positive finite number");
            }
        }
        for (name, v) in [
            ("grasp_weight", self.grasp_weight),
            ("smooth_weight", self.smooth_weight),
            ("obstacle_weight.base", self.obstacle_weight.base),
            ("obstacle_weight.min", self.obstacle_weight.min),
            ("obstacle.clearance_m", self.obstacle.clearance_m),
            ("soft_limit_padding_rad", self.soft_limit_padding_rad),
            ("init_standoff_m", self.init_standoff_m),
        ] {
            if !non_negative(v) {
                return bad(name, v.to_string(), "a finite number >= 0");
            }
        }
        Error::within(
            "planner setting dt_s",
            self.dt_s,
            (1e-4, 10.0),
            "s",
            "the original's waypoints are 0.1 s apart",
        )?;
        if self.lr > 1.0 {
            return bad("lr", self.lr.to_string(), "in (0, 1] (a step in radians)");
        }
        if self.lr_decay > 1.0 {
            return bad("lr_decay", self.lr_decay.to_string(), "in (0, 1]");
        }
        for (name, b) in [("betas.0", self.betas.0), ("betas.1", self.betas.1)] {
            if !(0.0..1.0).contains(&b) {
                return bad(name, b.to_string(), "in [0, 1)");
            }
        }
        if !(1..=10_000_000).contains(&self.obstacle.top_k) {
            return bad("obstacle.top_k", self.obstacle.top_k.to_string(), "in 1..=10000000");
        }
        // The schedule's last weight must stay a number a step can take.
        let last = self.obstacle_weight.at(self.iterations);
        if !(last.is_finite() && last <= 1e6) {
            return bad(
                "obstacle_weight",
                format!("{:?}", self.obstacle_weight),
                &format!(
                    "a schedule whose weight stays under 1e6 (it reaches {last:e} at iteration {})",
                    self.iterations
                ),
            );
        }
        Ok(())
    }

    /// The step size at iteration `t` (1-based): `lr * lr_decay^t`.
    pub fn step_size(&self, t: usize) -> f64 {
        self.lr * self.lr_decay.powi(t as i32)
    }
}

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
    if !cfg.initial_ik {
        return Ok((Trajectory::at_rest(*start, cfg.waypoints)?, InitialGuess::AtRest));
    }
    let mut frames = vec![Pose::identity(); soft_chain.n_frames()];
    soft_chain.fk_into(start, &mut frames);
    let hand = frames[frames.len() - 1];
    let target = Pose::from_parts(Translation3::from(centre.coords), hand.rotation)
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

/// Plans a reach and grasp with `field` as the goal cost from arm configuration `start`;
/// `cloud_centre` is the centre of the cloud the field was given (the initial IK aims at it).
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
    let (mut traj, init) = initial_trajectory(&soft, start, cloud_centre, cfg)?;
    let n = traj.waypoints.len();
    let hand = chain.n_frames() - 1;
    let mut ws = Workspace::new(chain, &traj);
    let mut adam = Adam::<ARM_DOF>::new(n, cfg.betas, cfg.adam_eps);
    let mut history = Vec::with_capacity(cfg.iterations);
    for t in 1..=cfg.iterations {
        ws.kinematics(chain, &traj);
        let (grasp, g_goal) = field_goal(field, &ws.frames[n][hand], hand, &ws.axes[n - 1])?;
        let w_obs = cfg.obstacle_weight.at(t);
        let obstacle = ws.obstacle(scene, cfg, 0);
        ws.smooth_and_obstacle_gradient(&smooth, &traj, w_obs, cfg);
        for (g, goal) in ws.g[n - 1].iter_mut().zip(g_goal) {
            *g += cfg.grasp_weight * goal;
        }
        history.push(IterationRecord { grasp, smooth: smooth.cost(&traj), obstacle, obstacle_weight: w_obs });
        smooth.apply_a_inv(&ws.g, &mut ws.u);
        let lr = cfg.step_size(t);
        match cfg.optimizer {
            Optimizer::ChompAdam => adam.step(&ws.u, t, lr, &mut traj.waypoints),
            Optimizer::Chomp => {
                for (q, u) in traj.waypoints.iter_mut().zip(&ws.u) {
                    for j in 0..ARM_DOF {
                        q[j] -= lr * u[j];
                    }
                }
            }
        }
        ws.keep_limits(&mut traj, &limits, &smooth, cfg, t)?;
    }
    ws.kinematics(chain, &traj);
    let (final_grasp_distance, _) = field_goal(field, &ws.frames[n][hand], hand, &ws.axes[n - 1])?;
    let final_obstacle = ws.obstacle(scene, cfg, 0);
    Ok(Plan {
        final_hand_pose: pose::to_raw(&ws.frames[n][hand]),
        trajectory: traj,
        init,
        history,
        final_grasp_distance,
        final_goal: None,
        final_obstacle,
        time_s: began.elapsed().as_secs_f64(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::Panda;
    use crate::robot::panda::PLANNING_START_Q;

    #[test]
    fn sizes_and_schedules_past_sense_are_refused_by_name_with_their_range() {
        let c = PlannerOptions::default();
        assert!(c.check().is_ok());
        let e = PlannerOptions { waypoints: 1_000_000_000, ..c }.check().unwrap_err().to_string();
        assert!(e.contains("waypoints") && e.contains("1000000000") && e.contains("2..=1000"), "{e}");
        let e = PlannerOptions { iterations: 1_000_000_000_000, ..c }.check().unwrap_err().to_string();
        assert!(e.contains("iterations") && e.contains("1..=100000"), "{e}");
        // 0.001 x 1.01^100000 overflows: refused before any step.
        let e = PlannerOptions { iterations: 100_000, ..c }.check().unwrap_err().to_string();
        assert!(e.contains("obstacle_weight") && e.contains("under 1e6"), "{e}");
        assert!(PlannerOptions { iterations: 1000, ..c }.check().is_ok());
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

    #[test]
    fn settings_out_of_their_domain_are_refused_by_name() {
        for (cfg, name) in [
            (PlannerOptions { lr: -0.03, ..Default::default() }, "lr"),
            (PlannerOptions { iterations: 0, ..Default::default() }, "iterations"),
            (PlannerOptions { waypoints: 1, ..Default::default() }, "waypoints"),
            (PlannerOptions { betas: (0.9, 1.0), ..Default::default() }, "betas.1"),
            (PlannerOptions { grasp_weight: f64::NAN, ..Default::default() }, "grasp_weight"),
        ] {
            let e = cfg.check().unwrap_err().to_string();
            assert!(e.contains(&format!("planner setting {name}")), "{e}");
        }
        PlannerOptions::default().check().unwrap();
    }
}
