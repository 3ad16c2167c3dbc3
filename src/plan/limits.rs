//! Joint limits the planner keeps (docs/planner.md 4, step 6): the arm's limits shrunk by a padding
//! ("soft limits"), enforced after every step by CHOMP's smooth correction (the violation
//! preconditioned by `A^-1`, scaled so its largest element is undone), not by a clamp.

use super::smooth::Smoothness;
use crate::kinematics::SerialChain;
use crate::robot::{ARM_DOF, ArmConfig};
use crate::{Error, Result};

/// Lower and upper limits of the 7 arm joints (rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    /// Lower limits.
    pub lower: ArmConfig,
    /// Upper limits.
    pub upper: ArmConfig,
}

impl JointLimits {
    /// The limits of a 7-joint chain.
    pub fn of(chain: &SerialChain) -> Result<Self> {
        if chain.dof() != ARM_DOF {
            return Err(Error::invalid(
                "planning chain",
                format!("has {} joints, not {ARM_DOF}", chain.dof()),
            ));
        }
        Ok(JointLimits {
            lower: std::array::from_fn(|j| chain.dof_joint(j).lower),
            upper: std::array::from_fn(|j| chain.dof_joint(j).upper),
        })
    }

    /// Per element: how far inside the limits it must move (0 where it is inside).
    fn violation(&self, q: &ArmConfig) -> ArmConfig {
        std::array::from_fn(|j| {
            if q[j] < self.lower[j] {
                self.lower[j] - q[j]
            } else if q[j] > self.upper[j] {
                self.upper[j] - q[j]
            } else {
                0.0
            }
        })
    }
}

/// The original's `handle_joint_limit`: while the violation's Frobenius norm exceeds `tol`
/// and fewer than `max_passes` were made, add the violation preconditioned by `A^-1`, scaled
/// so that its largest element is undone exactly. Returns the passes made.
pub fn limit_pass(
    waypoints: &mut [ArmConfig],
    limits: &JointLimits,
    smooth: &Smoothness,
    max_passes: usize,
    tol: f64,
    scratch: &mut (Vec<ArmConfig>, Vec<ArmConfig>),
) -> usize {
    let (v, vs) = scratch;
    v.resize(waypoints.len(), [0.0; ARM_DOF]);
    vs.resize(waypoints.len(), [0.0; ARM_DOF]);
    for pass in 0..max_passes {
        for (vi, q) in v.iter_mut().zip(waypoints.iter()) {
            *vi = limits.violation(q);
        }
        let norm = v.iter().flatten().map(|x| x * x).sum::<f64>().sqrt();
        if norm <= tol {
            return pass;
        }
        let (mut r, mut c, mut max) = (0, 0, 0.0);
        for (i, row) in v.iter().enumerate() {
            for (j, x) in row.iter().enumerate() {
                if x.abs() > max {
                    (r, c, max) = (i, j, x.abs());
                }
            }
        }
        smooth.apply_a_inv(v, vs);
        let scale = max / (vs[r][c].abs() + 1e-8);
        for (q, d) in waypoints.iter_mut().zip(vs.iter()) {
            for j in 0..ARM_DOF {
                q[j] += scale * d[j];
            }
        }
    }
    max_passes
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::Panda;

    #[test]
    fn the_limit_pass_brings_waypoints_inside_smoothly_and_never_past_the_true_limits() {
        let chain = Panda::hand_chain().unwrap();
        let soft = JointLimits::of(&chain.with_limits_shrunk(0.2).unwrap()).unwrap();
        let hard = JointLimits::of(&chain).unwrap();
        assert!((soft.upper[3] - -0.2698).abs() < 1e-9 && (soft.lower[5] - 0.1825).abs() < 1e-9);
        let smooth = Smoothness::new(30, 0.1).unwrap();
        let mut xi: Vec<ArmConfig> = (0..30)
            .map(|i| {
                let s = i as f64 / 29.0;
                [2.9 * s, 0.0, 0.0, -1.0 + 0.95 * s, 0.0, 1.5, 0.0]
            })
            .collect();
        let before = xi.clone();
        let mut scratch = (Vec::new(), Vec::new());
        let passes = limit_pass(&mut xi, &soft, &smooth, 10, 1e-2, &mut scratch);
        assert!(passes >= 1);
        let residual: f64 = xi.iter().flat_map(|q| soft.violation(q)).map(|v| v * v).sum::<f64>().sqrt();
        assert!(passes == 10 || residual <= 1e-2, "{passes} passes left {residual}");
        for q in &xi {
            for (j, v) in q.iter().enumerate() {
                assert!(*v >= hard.lower[j] && *v <= hard.upper[j], "joint {j} at {v} beyond its limit");
            }
        }
        // Smooth, not a clamp: waypoints that were inside moved too, by less the farther away.
        assert!(xi[10][0] < before[10][0] && (before[10][0] - xi[10][0]) < (before[29][0] - xi[29][0]));
        // A trajectory inside the limits is left alone.
        let mut inside = vec![[0.0, 0.0, 0.0, -1.0, 0.0, 1.5, 0.0]; 30];
        assert_eq!(limit_pass(&mut inside, &soft, &smooth, 10, 1e-2, &mut scratch), 0);
        assert_eq!(inside, vec![[0.0, 0.0, 0.0, -1.0, 0.0, 1.5, 0.0]; 30]);
    }
}
