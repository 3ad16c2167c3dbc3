//! Every setting of the planner ([`PlannerOptions`]: the defaults are the original's,
//! docs/planner.md 10) and the checks that refuse settings past sense by name and range.

use serde::{Deserialize, Serialize};

use super::obstacle::ObstacleOptions;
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
/// The most seeds a plan may run at once (each holds a trajectory's buffers).
pub const MAX_SEEDS: usize = 64;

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
    /// Trajectories planned at once, in lockstep (cuRobo's many seeds; the field reads its
    /// weights once per iteration for all of them): seed 0 starts from the paper's initial IK,
    /// the others from its target turned about the vertical through the cloud's centre, out
    /// to a quarter turn either way (`chomp::seed_yaw`; a seed whose IK fails is dropped); the
    /// plan of lowest final cost is kept. 1: the paper's planner.
    pub seeds: usize,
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
            seeds: 1,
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
        if !(1..=MAX_SEEDS).contains(&self.seeds) {
            return bad("seeds", self.seeds.to_string(), &format!("in 1..={MAX_SEEDS}"));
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

#[cfg(test)]
mod tests {
    use super::*;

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
    fn settings_out_of_their_domain_are_refused_by_name() {
        for (cfg, name) in [
            (PlannerOptions { lr: -0.03, ..Default::default() }, "lr"),
            (PlannerOptions { iterations: 0, ..Default::default() }, "iterations"),
            (PlannerOptions { waypoints: 1, ..Default::default() }, "waypoints"),
            (PlannerOptions { seeds: 0, ..Default::default() }, "seeds"),
            (PlannerOptions { seeds: 1000, ..Default::default() }, "seeds"),
            (PlannerOptions { betas: (0.9, 1.0), ..Default::default() }, "betas.1"),
            (PlannerOptions { grasp_weight: f64::NAN, ..Default::default() }, "grasp_weight"),
        ] {
            let e = cfg.check().unwrap_err().to_string();
            assert!(e.contains(&format!("planner setting {name}")), "{e}");
        }
        PlannerOptions::default().check().unwrap();
    }
}
