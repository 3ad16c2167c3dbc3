//! The goal-set baselines (docs/planner.md 7): grasps turned into goal configurations by IK with a
//! 5-row standoff, filtered; a goal chosen (O1: the nearest in joint space plus its obstacle
//! potential, fixed); and CHOMP's goal-set step, which keeps the last 5 waypoints on the goal's
//! approach exactly (a projected covariant step, no Adam), stopping once the path is clear and
//! smooth.

use std::time::Instant;

use nalgebra::{DMatrix, SMatrix};
use rand::seq::IndexedRandom;
use serde::{Deserialize, Serialize};

use super::chomp::{InitialGuess, IterationRecord, Plan, PlanningScene, Workspace};
use super::limits::JointLimits;
use super::obstacle::configuration_potential;
use super::options::PlannerOptions;
use super::smooth::Smoothness;
use super::trajectory::Trajectory;
use crate::geometry::{Pose, pose};
use crate::kinematics::{IkOptions, SerialChain, solve_ik};
use crate::robot::{ARM_DOF, ArmConfig};
use crate::{Error, Result};

/// Rows of the standoff: the goal's last 5 waypoints.
pub const STANDOFF_ROWS: usize = 5;

/// IK seeds of OMG-Planner after the start (`util_anchor_seeds[:12]` of `omg/util.py`, arm
/// joints only).
pub const ANCHOR_SEEDS: [ArmConfig; 12] = [
    [2.5, 0.23, -2.89, -1.69, 0.056, 1.46, -1.27],
    [2.8, 0.23, -2.89, -1.69, 0.056, 1.46, -1.27],
    [2.0, 0.23, -2.89, -1.69, 0.056, 1.46, -1.27],
    [2.5, 0.83, -2.89, -1.69, 0.056, 1.46, -1.27],
    [0.049, 1.22, -1.87, -0.67, 2.12, 0.99, -0.85],
    [-2.28, -0.43, 2.47, -1.35, 0.62, 2.28, -0.27],
    [-2.02, -1.29, 2.20, -0.83, 0.22, 1.18, 0.74],
    [-2.2, 0.03, -2.89, -1.69, 0.056, 1.46, -1.27],
    [-2.5, -0.71, -2.73, -0.82, -0.7, 0.62, -0.56],
    [-2.0, -0.71, -2.73, -0.82, -0.7, 0.62, -0.56],
    [-2.66, -0.55, 2.06, -1.77, 0.96, 1.77, -1.35],
    [1.51, -1.48, -1.12, -1.55, -1.57, 1.15, 0.24],
];

/// Settings of the goal sets and of the goal-set planner; the defaults are the original's.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GoalSetOptions {
    /// The standoff's farthest row lies this far back along the approach axis, times 0.8 (m).
    pub standoff_m: f64,
    /// IK seeds: the start and this many of [`ANCHOR_SEEDS`].
    pub anchor_seeds: usize,
    /// At most this many goals are kept (a seeded sample).
    pub max_goals: usize,
    /// A goal is kept only this far (rad, joint space) from every kept one.
    pub diversity_rad: f64,
    /// Add each goal turned by +-pi about joint 7 where that stays inside the soft limits.
    pub flips: bool,
    /// O1's rule: potential + this times the joint distance to the start.
    pub joint_distance_weight: f64,
    /// The fixed step of the goal-set update.
    pub step: f64,
    /// Stop once the path is clear and its smoothness cost is below this.
    pub smooth_threshold: f64,
    /// Seed of the goal sample.
    pub seed: u64,
}

impl Default for GoalSetOptions {
    fn default() -> Self {
        GoalSetOptions {
            standoff_m: 0.08,
            anchor_seeds: 12,
            max_goals: 100,
            diversity_rad: 0.5,
            flips: true,
            joint_distance_weight: 0.1,
            step: 0.03,
            smooth_threshold: 35.0,
            seed: 0,
        }
    }
}

/// A goal: a grasp's configuration and its approach.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Goal {
    /// The grasp it reaches (index into the grasps given).
    pub grasp: usize,
    /// The approach: configurations 6.4, 4.8, 3.2, 1.6 and 0 cm back from the grasp.
    pub approach: [ArmConfig; STANDOFF_ROWS],
    /// Its obstacle potential (the fingers' x0.1).
    pub potential: f64,
}

impl Goal {
    /// The configuration at the grasp.
    pub fn q(&self) -> &ArmConfig {
        &self.approach[STANDOFF_ROWS - 1]
    }
}

fn joint_distance(a: &ArmConfig, b: &ArmConfig) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>().sqrt()
}

/// The approach of one grasp from one seed: IK of the farthest standoff, then each nearer row
/// from the one before; `None` unless all 5 solve and the rows stay within 2 rad of each other.
fn approach_from(
    chain: &SerialChain,
    grasp: &Pose,
    seed: &ArmConfig,
    standoff_m: f64,
) -> Option<[ArmConfig; STANDOFF_ROWS]> {
    let opts = IkOptions { random_restarts: 0, ..IkOptions::default() };
    let mut rows = [[0.0; ARM_DOF]; STANDOFF_ROWS];
    let mut from = seed.to_vec();
    for (r, row) in rows.iter_mut().enumerate() {
        // Rows run from the farthest (-0.8 standoff) to the grasp.
        let back = standoff_m * 0.2 * (STANDOFF_ROWS - 1 - r) as f64;
        let target = grasp * Pose::translation(0.0, 0.0, -back);
        let sol = solve_ik(chain, &target, &[from.clone()], &opts).ok()?;
        *row = std::array::from_fn(|j| sol.q[j]);
        from = sol.q;
    }
    let spread: f64 = rows.windows(2).map(|w| joint_distance(&w[0], &w[1])).sum();
    (spread < 2.0).then_some(rows)
}

/// The goal set of `grasps` (hand poses, world): every seed's approach that solves; for `known`
/// grasps (the oracles) also the flips, without goals whose configuration collides, diverse, at
/// most `max_goals` (a seeded sample), each with its obstacle potential. A detector's grasps skip
/// all of that, as the original's did (potentials 0).
pub fn goal_set(
    scene: &PlanningScene,
    soft_chain: &SerialChain,
    grasps: &[Pose],
    start: &ArmConfig,
    cfg: &PlannerOptions,
    opts: &GoalSetOptions,
    known: bool,
) -> Result<Vec<Goal>> {
    let limits = JointLimits::of(soft_chain)?;
    let seeds: Vec<ArmConfig> =
        std::iter::once(*start).chain(ANCHOR_SEEDS.iter().copied().take(opts.anchor_seeds)).collect();
    let mut frames = vec![Pose::identity(); soft_chain.n_frames()];
    let mut kept: Vec<Goal> = Vec::new();
    for (gi, grasp) in grasps.iter().enumerate() {
        for seed in &seeds {
            let Some(approach) = approach_from(soft_chain, grasp, seed, opts.standoff_m) else { continue };
            if !known {
                kept.push(Goal { grasp: gi, approach, potential: 0.0 });
                continue;
            }
            let mut candidates = vec![approach];
            if opts.flips {
                for turn in [std::f64::consts::PI, -std::f64::consts::PI] {
                    let flipped = approach.map(|mut q| {
                        q[6] += turn;
                        q
                    });
                    if flipped.iter().all(|q| q[6] >= limits.lower[6] && q[6] <= limits.upper[6]) {
                        candidates.push(flipped);
                    }
                }
            }
            for approach in candidates {
                let q = approach[STANDOFF_ROWS - 1];
                soft_chain.fk_into(&q, &mut frames);
                let (potential, collides) =
                    configuration_potential(scene.spheres, &scene.object, &frames, &cfg.obstacle, 0.1);
                if collides || kept.iter().any(|k| joint_distance(k.q(), &q) < opts.diversity_rad) {
                    continue;
                }
                kept.push(Goal { grasp: gi, approach, potential });
            }
        }
    }
    if known && kept.len() > opts.max_goals {
        let mut rng = crate::geometry::random::stream_rng(opts.seed, crate::geometry::random::Stream::Main);
        kept = kept.choose_multiple(&mut rng, opts.max_goals).cloned().collect();
    }
    Ok(kept)
}

/// The goal of one grasp pose (world) reached from one seed: its approach by IK (the 5-row
/// standoff), its potential; `None` when the approach does not solve or its configuration
/// collides.
pub fn goal_of(
    scene: &PlanningScene,
    soft_chain: &SerialChain,
    grasp: &Pose,
    seed: &ArmConfig,
    cfg: &PlannerOptions,
    opts: &GoalSetOptions,
) -> Option<Goal> {
    let approach = approach_from(soft_chain, grasp, seed, opts.standoff_m)?;
    let frames = soft_chain.fk(&approach[STANDOFF_ROWS - 1]).ok()?;
    let (potential, collides) =
        configuration_potential(scene.spheres, &scene.object, &frames, &cfg.obstacle, 0.1);
    (!collides).then_some(Goal { grasp: 0, approach, potential })
}

/// O1's choice: the goal with the smallest potential plus `weight` times its joint distance to
/// the start.
pub fn nearest_goal(goals: &[Goal], start: &ArmConfig, weight: f64) -> Option<usize> {
    (0..goals.len()).min_by(|&a, &b| {
        let cost = |g: &Goal| g.potential + weight * joint_distance(start, g.q());
        cost(&goals[a]).total_cmp(&cost(&goals[b]))
    })
}

/// `M = A^-1 C^T (C A^-1 C^T)^-1` of the goal-set step, `C = [0 | I_5]` (n x 5).
fn projection(smooth: &Smoothness) -> Result<DMatrix<f64>> {
    let n = smooth.n();
    if n < STANDOFF_ROWS {
        return Err(Error::invalid(
            "goal-set planner",
            format!("{n} waypoints is fewer than the {STANDOFF_ROWS} standoff rows"),
        ));
    }
    let tail = n - STANDOFF_ROWS;
    let block =
        SMatrix::<f64, STANDOFF_ROWS, STANDOFF_ROWS>::from_fn(|r, c| smooth.a_inv_entry(tail + r, tail + c));
    let inv =
        block.try_inverse().ok_or_else(|| Error::invalid("goal-set planner", "C A^-1 C^T is singular"))?;
    Ok(DMatrix::from_fn(n, STANDOFF_ROWS, |i, c| {
        (0..STANDOFF_ROWS).map(|k| smooth.a_inv_entry(i, tail + k) * inv[(k, c)]).sum()
    }))
}

/// One goal-set step (docs/planner.md 7.2): `xi -= eta U - eta M C U + M b` with `U = A^-1 G` and
/// `b` the last rows' offset from the goal's approach; afterwards those rows equal it exactly.
fn goal_set_step(
    xi: &mut [ArmConfig],
    u: &[ArmConfig],
    m: &DMatrix<f64>,
    approach: &[ArmConfig; STANDOFF_ROWS],
    eta: f64,
) {
    let n = xi.len();
    let tail = n - STANDOFF_ROWS;
    let cu: Vec<ArmConfig> = u[tail..].to_vec();
    let b: Vec<ArmConfig> =
        (0..STANDOFF_ROWS).map(|r| std::array::from_fn(|j| xi[tail + r][j] - approach[r][j])).collect();
    for (i, q) in xi.iter_mut().enumerate() {
        for j in 0..ARM_DOF {
            let mut corr = 0.0;
            for k in 0..STANDOFF_ROWS {
                corr += m[(i, k)] * (eta * cu[k][j] - b[k][j]);
            }
            q[j] += -eta * u[i][j] + corr;
        }
    }
}

/// How the goal is chosen while planning.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GoalRule {
    /// The first goal, kept (O1, B1, B2).
    Fixed,
    /// Each iteration the goal nearest the last waypoint in joint space (B3, "Proj").
    Nearest,
    /// Each iteration the argmax of OMG's mirror-descent learner over the goals' path costs
    /// (OMG, B4).
    MirrorDescent,
}

/// OMG's online learner (`omg/online_learner.py`, docs/planner.md 7.3): mirror descent with a
/// shifted entropy over the goals, run by 5 experts of different step sizes mixed by their
/// losses. The intended rules: the mixture is updated once per iteration, after the experts.
#[derive(Debug, Clone)]
pub struct MirrorDescent {
    experts: Vec<Vec<f64>>,
    weights: [f64; 5],
    etas: [f64; 5],
    delta: f64,
}

impl MirrorDescent {
    /// A learner over `n` goals for a plan of `iterations`, uniform to begin with.
    pub fn new(n: usize, iterations: usize) -> Self {
        let eta0 = ((n as f64 + 1.0).ln() / iterations.max(1) as f64).sqrt();
        let etas = [-2, -1, 0, 2, 4].map(|e: i32| eta0 * 2f64.powi(e));
        MirrorDescent {
            experts: vec![vec![1.0 / n as f64; n]; 5],
            weights: [0.2; 5],
            etas,
            delta: 1.0 / (4.0 * n as f64 + 1.0),
        }
    }

    /// The shifted-entropy step of one expert, projected back on the simplex:
    /// `(p + delta) exp(-eta c - L) - delta`, clipped at 0, with `L` making it sum to 1.
    fn step(p: &[f64], cost: &[f64], eta: f64, delta: f64) -> Vec<f64> {
        let base: Vec<f64> = p.iter().zip(cost).map(|(pi, ci)| (pi + delta) * (-eta * ci).exp()).collect();
        let total = |l: f64| base.iter().map(|b| (b * (-l).exp() - delta).max(0.0)).sum::<f64>();
        let (mut lo, mut hi) = (-50.0f64, 50.0f64);
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            if total(mid) > 1.0 { lo = mid } else { hi = mid }
        }
        let l = 0.5 * (lo + hi);
        let mut q: Vec<f64> = base.iter().map(|b| (b * (-l).exp() - delta).max(0.0)).collect();
        let sum: f64 = q.iter().sum();
        if sum > 0.0 {
            q.iter_mut().for_each(|v| *v /= sum);
        } else {
            q = p.to_vec();
        }
        q
    }

    /// One round on the goals' costs (normalised to unit length); returns the chosen goal.
    pub fn update(&mut self, cost: &[f64]) -> usize {
        let norm = cost.iter().map(|c| c * c).sum::<f64>().sqrt();
        let c: Vec<f64> = cost.iter().map(|v| if norm > 0.0 { v / norm } else { 0.0 }).collect();
        let mut losses = [0.0; 5];
        for (e, loss) in losses.iter_mut().enumerate() {
            let next = Self::step(&self.experts[e], &c, self.etas[e], self.delta);
            let moved: f64 = next.iter().zip(&self.experts[e]).map(|(a, b)| (a - b).abs()).sum();
            *loss = next.iter().zip(&c).map(|(p, v)| p * v).sum::<f64>() + moved;
            self.experts[e] = next;
        }
        for (w, l) in self.weights.iter_mut().zip(losses) {
            *w *= (-l).exp();
        }
        let total: f64 = self.weights.iter().sum();
        self.weights.iter_mut().for_each(|w| *w /= total);
        let n = c.len();
        (0..n)
            .max_by(|&a, &b| {
                let p = |i: usize| (0..5).map(|e| self.weights[e] * self.experts[e][i]).sum::<f64>();
                p(a).total_cmp(&p(b))
            })
            .unwrap_or(0)
    }
}

/// OMG's path cost of each goal from waypoint `s` (0: the start): the straight line in joint
/// space from there to the goal in the remaining waypoints, its arc-length weighted obstacle
/// potentials (every sphere) times 0.1, plus a small pull to near goals.
fn path_costs(
    scene: &PlanningScene,
    from: &ArmConfig,
    steps: usize,
    goals: &[Goal],
    cfg: &PlannerOptions,
) -> Vec<f64> {
    use rayon::prelude::*;
    let reach = cfg.obstacle.epsilon_m.max(cfg.obstacle.clearance_m);
    goals
        .par_iter()
        .map_init(
            || vec![Pose::identity(); scene.chain.n_frames()],
            |frames, g| {
                let mut cost = 0.0;
                let mut prev: Vec<nalgebra::Point3<f64>> = Vec::with_capacity(scene.spheres.len());
                let mut points: Vec<nalgebra::Point3<f64>> = Vec::with_capacity(scene.spheres.len());
                for k in 0..=steps {
                    let t = k as f64 / steps.max(1) as f64;
                    let q: ArmConfig = std::array::from_fn(|j| from[j] + (g.q()[j] - from[j]) * t);
                    scene.chain.fk_into(&q, frames);
                    points.clear();
                    points.extend(
                        scene.spheres.iter().map(|s| frames[s.frame] * nalgebra::Point3::from(s.centre)),
                    );
                    if k > 0 {
                        for ((s, x), xp) in scene.spheres.iter().zip(&points).zip(&prev) {
                            // Beyond the potential's reach (the culling bound) the cost is 0.
                            if cfg.obstacle.cull && scene.object.distance_lower_bound(x) - s.radius > reach {
                                continue;
                            }
                            let (d, _) = scene.object.distance_and_gradient(x);
                            let d = d - s.radius;
                            let d_eff = if d < 0.0 { cfg.obstacle.penalize_inside * d } else { d };
                            let c = super::obstacle::potential(d_eff, cfg.obstacle.epsilon_m).0;
                            cost += c * (x - xp).norm() / cfg.dt_s;
                        }
                    }
                    std::mem::swap(&mut prev, &mut points);
                }
                0.1 * cost + 0.01 * 0.1 * 0.3 * joint_distance(from, g.q()).powi(2)
            },
        )
        .collect()
}

/// Plans to `goals`, starting towards goal `first`, with the goal-set step: smoothness and
/// obstacle gradients only (the obstacle's on the last 5 waypoints zeroed), a fixed step; the goal
/// chosen by `rule` each iteration (the anchor stays the first goal's); stopping after at least
/// 2 iterations once no waypoint before the approach collides, the smoothness cost is below the
/// threshold and the last waypoint is on its goal, or after `cfg.iterations`.
pub fn plan_with_goal(
    scene: &PlanningScene,
    goals: &[Goal],
    first: usize,
    rule: GoalRule,
    start: &ArmConfig,
    cfg: &PlannerOptions,
    opts: &GoalSetOptions,
) -> Result<Plan> {
    let began = Instant::now();
    cfg.check()?;
    let Some(initial) = goals.get(first) else {
        return Err(Error::invalid("goal", format!("index {first} is not in a goal set of {}", goals.len())));
    };
    let chain = scene.chain;
    chain.check_config(start).map_err(|e| Error::invalid("planning start", e.to_string()))?;
    let soft = chain.with_limits_shrunk(cfg.soft_limit_padding_rad)?;
    let limits = JointLimits::of(&soft)?;
    let smooth = Smoothness::new(cfg.waypoints, cfg.dt_s)?;
    let m = projection(&smooth)?;
    let mut traj = Trajectory::smoothstep(*start, *initial.q(), cfg.waypoints)?;
    let n = traj.waypoints.len();
    let hand = chain.n_frames() - 1;
    let mut ws = Workspace::new(chain, &traj);
    let mut history = Vec::new();
    let mut learner = MirrorDescent::new(goals.len(), cfg.iterations);
    let mut goal = first;
    for t in 1..=cfg.iterations {
        goal = match rule {
            GoalRule::Fixed => first,
            GoalRule::Nearest => (0..goals.len())
                .min_by(|&a, &b| {
                    joint_distance(traj.last(), goals[a].q())
                        .total_cmp(&joint_distance(traj.last(), goals[b].q()))
                })
                .unwrap_or(first),
            GoalRule::MirrorDescent => {
                let s = (n * t / cfg.iterations).min(n - 1);
                let from = if s == 0 { traj.start } else { traj.waypoints[s - 1] };
                let costs = path_costs(scene, &from, n - s, goals, cfg);
                learner.update(&costs)
            }
        };
        let chosen = &goals[goal];
        ws.kinematics(chain, &traj);
        let w_obs = cfg.obstacle_weight.min;
        let obstacle = ws.obstacle(scene, cfg, STANDOFF_ROWS);
        let dist = joint_distance(traj.last(), chosen.q());
        history.push(IterationRecord {
            grasp: dist,
            smooth: smooth.cost(&traj),
            obstacle,
            obstacle_weight: w_obs,
        });
        ws.smooth_and_obstacle_gradient(&smooth, &traj, w_obs, cfg);
        smooth.apply_a_inv(&ws.g, &mut ws.u);
        goal_set_step(&mut traj.waypoints, &ws.u, &m, &chosen.approach, opts.step);
        ws.keep_limits(&mut traj, &limits, &smooth, cfg, t)?;
        // The original's pre_terminate, on the goal just stepped to.
        ws.kinematics(chain, &traj);
        if t >= 2
            && joint_distance(traj.last(), chosen.q()) < 1e-7
            && smooth.cost(&traj) < opts.smooth_threshold
            && clear_before_approach(scene, &ws, cfg)
        {
            break;
        }
    }
    ws.kinematics(chain, &traj);
    let final_obstacle = ws.obstacle(scene, cfg, 0);
    Ok(Plan {
        final_hand_pose: pose::to_raw(&ws.frames[n][hand]),
        final_grasp_distance: joint_distance(traj.last(), goals[goal].q()),
        trajectory: traj,
        init: InitialGuess::Goal { index: first, q: *initial.q() },
        history,
        final_goal: Some(goal),
        final_obstacle,
        seed: 0,
        seed_ends: Vec::new(),
        time_s: began.elapsed().as_secs_f64(),
    })
}

/// No waypoint before the approach has a sphere (fingers included) within the clearance.
fn clear_before_approach(scene: &PlanningScene, ws: &Workspace, cfg: &PlannerOptions) -> bool {
    let n = ws.axes.len();
    ws.frames[1..=n - STANDOFF_ROWS].iter().all(|frames| {
        scene.spheres.iter().all(|s| {
            let (d, _) =
                scene.object.distance_and_gradient(&(frames[s.frame] * nalgebra::Point3::from(s.centre)));
            d - s.radius >= cfg.obstacle.clearance_m
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn after_a_goal_set_step_the_last_rows_are_the_goals_approach_exactly() {
        let smooth = Smoothness::new(30, 0.1).unwrap();
        let m = projection(&smooth).unwrap();
        let mut xi: Vec<ArmConfig> =
            (0..30).map(|i| std::array::from_fn(|j| 0.01 * (i * 7 + j) as f64)).collect();
        let u: Vec<ArmConfig> =
            (0..30).map(|i| std::array::from_fn(|j| ((i + 2 * j) as f64).sin())).collect();
        let approach: [ArmConfig; 5] =
            std::array::from_fn(|r| std::array::from_fn(|j| 1.0 + 0.1 * r as f64 - 0.05 * j as f64));
        let before = xi.clone();
        goal_set_step(&mut xi, &u, &m, &approach, 0.03);
        for r in 0..5 {
            for j in 0..ARM_DOF {
                assert!((xi[25 + r][j] - approach[r][j]).abs() < 1e-12, "row {} joint {j}", 25 + r);
            }
        }
        // The rest moved: by the projected covariant step, not left alone.
        assert!((xi[10][0] - before[10][0]).abs() > 1e-6);
    }

    #[test]
    fn mirror_descent_moves_its_weight_to_the_cheapest_goal_and_stays_on_the_simplex() {
        let mut md = MirrorDescent::new(4, 500);
        let cost = [1.0, 0.2, 0.9, 1.5];
        let mut chosen = 0;
        for _ in 0..50 {
            chosen = md.update(&cost);
        }
        assert_eq!(chosen, 1);
        for e in &md.experts {
            assert!((e.iter().sum::<f64>() - 1.0).abs() < 1e-9 && e.iter().all(|p| *p >= 0.0), "{e:?}");
        }
        assert!((md.weights.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        // The projection keeps a uniform vector under equal costs.
        let p = MirrorDescent::step(&[0.25; 4], &[0.5; 4], 0.3, 1.0 / 17.0);
        assert!(p.iter().all(|v| (v - 0.25).abs() < 1e-9), "{p:?}");
    }

    #[test]
    fn the_nearest_goal_weighs_potential_against_joint_distance() {
        let g = |q0: f64, potential: f64| Goal {
            grasp: 0,
            approach: [[q0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0]; 5],
            potential,
        };
        let goals = vec![g(1.0, 0.0), g(0.2, 0.5), g(0.3, 0.0)];
        let start = [0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0];
        assert_eq!(nearest_goal(&goals, &start, 0.1), Some(2));
        assert_eq!(nearest_goal(&[], &start, 0.1), None);
    }
}
