//! The trajectory the planner optimises: `n` waypoints of the 7 arm joints strictly between a
//! fixed start and a fixed end anchor (docs/planner.md section 1). The fingers stay open and are not
//! optimised.

use crate::robot::ArmConfig;
use crate::{Error, Result};

/// Waypoints `xi_1..xi_n` between `start` (`xi_0`) and `anchor` (`xi_{n+1}`); neither end is
/// optimised, and the executed plan is the waypoints alone.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Trajectory {
    /// Where the arm is (`xi_0`).
    pub start: ArmConfig,
    /// The end anchor (`xi_{n+1}`): the initial IK solution, the first goal, or the start.
    pub anchor: ArmConfig,
    /// The waypoints `xi_1..xi_n`.
    pub waypoints: Vec<ArmConfig>,
}

/// The clamped cubic spline through two points, which is the smoothstep `3 t^2 - 2 t^3`.
pub fn smoothstep(t: f64) -> f64 {
    t * t * (3.0 - 2.0 * t)
}

impl Trajectory {
    /// `n` waypoints from `start` to `anchor` on the clamped cubic through the two (the
    /// original's `interpolate_waypoints`): `xi_k = start + (anchor - start) smoothstep(k/(n+1))`.
    pub fn smoothstep(start: ArmConfig, anchor: ArmConfig, n: usize) -> Result<Self> {
        check_waypoint_count(n)?;
        let waypoints = (1..=n)
            .map(|k| {
                let s = smoothstep(k as f64 / (n + 1) as f64);
                std::array::from_fn(|j| start[j] + (anchor[j] - start[j]) * s)
            })
            .collect();
        Ok(Trajectory { start, anchor, waypoints })
    }

    /// Every waypoint at the start, anchored there too (the "no initial IK" start).
    pub fn at_rest(start: ArmConfig, n: usize) -> Result<Self> {
        check_waypoint_count(n)?;
        Ok(Trajectory { start, anchor: start, waypoints: vec![start; n] })
    }

    /// The last waypoint: where the hand is when the fingers close.
    pub fn last(&self) -> &ArmConfig {
        self.waypoints.last().expect("a trajectory has at least one waypoint")
    }
}

fn check_waypoint_count(n: usize) -> Result<()> {
    if n == 0 {
        return Err(Error::invalid("trajectory waypoints", "0 is not at least 1"));
    }
    Ok(())
}
