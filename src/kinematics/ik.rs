//! Inverse kinematics: damped least squares (Levenberg-Marquardt damping that grows with the
//! error) with joint limits kept by clamping, restarted from several seeds.

use nalgebra::{Matrix6, Point3, Vector6};
use rand::Rng;

use super::chain::SerialChain;
use super::fk::FkWorkspace;
use crate::geometry::Pose;
use crate::{Error, Result};

/// Settings of [`solve_ik`].
#[derive(Debug, Clone)]
pub struct IkOptions {
    /// Success when the tip is this close to the target position (m).
    pub position_tolerance_m: f64,
    /// ... and this close to the target orientation (rad).
    pub rotation_tolerance_rad: f64,
    /// Iterations per attempt.
    pub max_iterations: usize,
    /// Attempts from random configurations after the caller's seeds.
    pub random_restarts: usize,
    /// Seed of the generator of those random configurations.
    pub rng_seed: u64,
    /// Constant part of the damping; the error's squared norm is added to it each step.
    pub damping: f64,
    /// Whether the target's orientation counts; without it only the tip's position is solved
    /// for (and the rotation tolerance is not checked), as a "position only" IK.
    pub match_orientation: bool,
}

impl Default for IkOptions {
    fn default() -> Self {
        IkOptions {
            position_tolerance_m: 1e-5,
            rotation_tolerance_rad: 1e-4,
            max_iterations: 200,
            random_restarts: 15,
            rng_seed: 0,
            damping: 1e-4,
            match_orientation: true,
        }
    }
}

/// A configuration that reaches the target.
#[derive(Debug, Clone)]
pub struct IkSolution {
    /// The joint configuration, inside the limits.
    pub q: Vec<f64>,
    /// Remaining position error (m).
    pub position_error_m: f64,
    /// Remaining orientation error (rad).
    pub rotation_error_rad: f64,
    /// Iterations of the successful attempt.
    pub iterations: usize,
    /// Attempts made, the successful one included.
    pub attempts: usize,
}

struct Attempt {
    q: Vec<f64>,
    pos_err: f64,
    rot_err: f64,
    iterations: usize,
}

fn tip_error(tip: &Pose, target: &Pose) -> Vector6<f64> {
    let dp = target.translation.vector - tip.translation.vector;
    let dr = (target.rotation * tip.rotation.inverse()).scaled_axis();
    Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z)
}

fn attempt(
    chain: &SerialChain,
    target: &Pose,
    seed: &[f64],
    opts: &IkOptions,
    ws: &mut FkWorkspace,
) -> Attempt {
    let mut q = seed.to_vec();
    chain.clamp_to_limits(&mut q);
    let mut best = Attempt { q: q.clone(), pos_err: f64::INFINITY, rot_err: f64::INFINITY, iterations: 0 };
    let mut best_cost = f64::INFINITY;
    let mut stalled = 0;
    for it in 0..=opts.max_iterations {
        chain.fk_jacobian_into(&q, ws);
        let mut e = tip_error(ws.frames.last().expect("frames"), target);
        let (pos_err, mut rot_err) = (e.fixed_rows::<3>(0).norm(), e.fixed_rows::<3>(3).norm());
        if !opts.match_orientation {
            // Rows that are zero in the error and the Jacobian: the damping keeps the solve
            // well posed.
            e.fixed_rows_mut::<3>(3).fill(0.0);
            ws.jacobian.fixed_rows_mut::<3>(3).fill(0.0);
            rot_err = 0.0;
        }
        let cost = e.norm_squared();
        if cost < best_cost * (1.0 - 1e-6) {
            best_cost = cost;
            best = Attempt { q: q.clone(), pos_err, rot_err, iterations: it };
            stalled = 0;
        } else {
            stalled += 1;
        }
        if (pos_err <= opts.position_tolerance_m && rot_err <= opts.rotation_tolerance_rad)
            || stalled > 20
            || it == opts.max_iterations
        {
            break;
        }
        let j = &ws.jacobian;
        let a: Matrix6<f64> = j * j.transpose() + Matrix6::identity() * (opts.damping + cost);
        let Some(chol) = a.cholesky() else { break };
        let mut dq = j.transpose() * chol.solve(&e);
        let step = dq.amax();
        if step > 0.5 {
            dq *= 0.5 / step;
        }
        for (v, d) in q.iter_mut().zip(dq.iter()) {
            *v += d;
        }
        chain.clamp_to_limits(&mut q);
    }
    best
}

/// Finds a configuration whose tip pose is `target` (in the chain's base frame).
///
/// Tries each of `seeds` (configurations, clamped into the limits) and then
/// [`IkOptions::random_restarts`] random ones, and returns the first that reaches the
/// tolerances. When none does, the error says how far off the best attempt stayed, which
/// joints it had pressed against their limits, and whether the target lies beyond the
/// chain's reach.
pub fn solve_ik(
    chain: &SerialChain,
    target: &Pose,
    seeds: &[Vec<f64>],
    opts: &IkOptions,
) -> Result<IkSolution> {
    if !target.to_homogeneous().iter().all(|v| v.is_finite()) {
        return Err(Error::invalid("IK target", "pose is not finite"));
    }
    for (i, s) in seeds.iter().enumerate() {
        if s.len() != chain.dof() || !s.iter().all(|v| v.is_finite()) {
            return Err(Error::invalid(
                format!("IK seed {i}"),
                format!("needs {} finite values, got {:?}", chain.dof(), s),
            ));
        }
    }
    let mut rng = crate::geometry::random::stream_rng(opts.rng_seed, crate::geometry::random::Stream::Main);
    let mut ws = FkWorkspace::new(chain);
    let mut best: Option<Attempt> = None;
    let total = seeds.len() + opts.random_restarts;
    for k in 0..total {
        let seed: Vec<f64> = if k < seeds.len() {
            seeds[k].clone()
        } else {
            chain
                .dof_joints()
                .map(|j| {
                    let (lo, hi) = (j.lower.max(-std::f64::consts::PI), j.upper.min(std::f64::consts::PI));
                    rng.random_range(lo..=hi)
                })
                .collect()
        };
        let a = attempt(chain, target, &seed, opts, &mut ws);
        if a.pos_err <= opts.position_tolerance_m && a.rot_err <= opts.rotation_tolerance_rad {
            return Ok(IkSolution {
                q: a.q,
                position_error_m: a.pos_err,
                rotation_error_rad: a.rot_err,
                iterations: a.iterations,
                attempts: k + 1,
            });
        }
        let better = best.as_ref().is_none_or(|b| a.pos_err + 0.1 * a.rot_err < b.pos_err + 0.1 * b.rot_err);
        if better {
            best = Some(a);
        }
    }
    let Some(b) = best else {
        return Err(Error::invalid("IK", "no seeds and no random restarts: nothing was tried"));
    };
    Err(Error::IkUnreachable { detail: unreachable_detail(chain, target, &b, total) })
}

fn unreachable_detail(chain: &SerialChain, target: &Pose, best: &Attempt, attempts: usize) -> String {
    let mut s = format!(
        "target position {:.4?} m: the best of {attempts} attempts stays {:.1} mm and {:.4} rad off",
        target.translation.vector.as_slice(),
        best.pos_err * 1e3,
        best.rot_err
    );
    let at_limits: Vec<String> = best
        .q
        .iter()
        .zip(chain.dof_joints())
        .filter_map(|(v, j)| {
            if (v - j.lower).abs() < 1e-3 {
                Some(format!("{} at its lower limit {:.4}", j.name, j.lower))
            } else if (v - j.upper).abs() < 1e-3 {
                Some(format!("{} at its upper limit {:.4}", j.name, j.upper))
            } else {
                None
            }
        })
        .collect();
    if !at_limits.is_empty() {
        s.push_str(&format!("; there, {}", at_limits.join(", ")));
    }
    // Reach: distance from the first moving joint to the target against the summed lengths of
    // the links after it (an upper bound on how far the tip can get from it).
    let mut frames = vec![Pose::identity(); chain.n_frames()];
    chain.fk_into(&best.q, &mut frames);
    let first = chain.dof_joint[0];
    let shoulder = Point3::from((frames[first] * chain.joints[first].origin).translation.vector);
    let reach: f64 = chain.joints[first + 1..].iter().map(|j| j.origin.translation.vector.norm()).sum();
    let dist = (Point3::from(target.translation.vector) - shoulder).norm();
    if dist > reach {
        s.push_str(&format!(
            "; the target is {dist:.3} m from the first joint, beyond the chain's reach of {reach:.3} m"
        ));
    }
    s
}
