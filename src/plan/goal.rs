//! The NGDF goal cost (docs/planner.md 5.2): the field's mean distance at the last waypoint's hand
//! pose, and its gradient carried into joint space through the analytic Jacobian, the
//! quaternion part included.

use nalgebra::{Point3, Vector3};

use crate::geometry::{Pose, PoseField, pose};
use crate::kinematics::JointAxis;
use crate::robot::{ARM_DOF, ArmConfig};
use crate::{Error, Result};

/// `F_g = |mean distance|` of the field at `hand` (world frame, the `hand` frame of the chain:
/// the flange, no tool offset) and `dF_g/dq` at the configuration whose joint axes are `axes`.
///
/// The quaternion goes to the field as the chain's products make it, never canonicalised:
/// the planning start is a half turn (w = 5e-5), where a `w >= 0` rule would flip the input
/// between iterations. With `q = (w, v)` and `quat_dot = 1/2 (0, omega) * quat`, the rotation
/// part is `J_w^T G^T g_q` with `G = 1/2 [-v^T; w I - [v]x]`.
pub fn field_goal(
    field: &dyn PoseField,
    hand: &Pose,
    hand_frame: usize,
    axes: &[JointAxis; ARM_DOF],
) -> Result<(f64, ArmConfig)> {
    let mut out = field_goals(field, &[(*hand, axes)], hand_frame)?;
    out.pop().ok_or_else(|| Error::invalid("grasp field", "gave no output"))
}

/// [`field_goal`] of several hand poses (the planner's seeds), the field asked once for all.
pub fn field_goals(
    field: &dyn PoseField,
    hands: &[(Pose, &[JointAxis; ARM_DOF])],
    hand_frame: usize,
) -> Result<Vec<(f64, ArmConfig)>> {
    let raws: Vec<[f64; 7]> = hands.iter().map(|(h, _)| pose::to_raw(h)).collect();
    let out = field.mean_distance_and_gradient(&raws)?;
    if out.len() != raws.len() {
        return Err(Error::invalid(
            "grasp field",
            format!("gave {} outputs for {} poses", out.len(), raws.len()),
        ));
    }
    let goal = |(raw, (d, g)): (&[f64; 7], (f64, [f64; 7])), axes: &[JointAxis; ARM_DOF]| {
        if !(d.is_finite() && g.iter().all(|v| v.is_finite())) {
            return Err(Error::numerical(
                "grasp field",
                format!("gave a non-finite distance {d} or gradient {g:?} at hand pose {raw:?}"),
            ));
        }
        let sign = if d < 0.0 { -1.0 } else { 1.0 };
        let p = Point3::new(raw[0], raw[1], raw[2]);
        let g_p = Vector3::new(g[0], g[1], g[2]) * sign;
        let (g_w, g_v) = (g[3] * sign, Vector3::new(g[4], g[5], g[6]) * sign);
        let (w, v) = (raw[3], Vector3::new(raw[4], raw[5], raw[6]));
        // G^T g_q = 1/2 (-g_w v + w g_v + v x g_v): the torque-like vector of the rotation part.
        let h = 0.5 * (-g_w * v + w * g_v + v.cross(&g_v));
        let grad = std::array::from_fn(|j| {
            let a = &axes[j];
            let rot = if a.prismatic || hand_frame < a.first_frame { 0.0 } else { a.axis.dot(&h) };
            a.generalised_force(hand_frame, &p, &g_p) + rot
        });
        Ok((d.abs(), grad))
    };
    raws.iter().zip(out).zip(hands).map(|(o, (_, axes))| goal(o, axes)).collect()
}

/// A field that takes poses in another frame, seen from the world: `frame` is that frame's pose
/// in the world (an object's pose, for a field trained in the object's frame). World poses go
/// in as `frame^-1 * pose`; gradients come back by the chain rule (`R g_p` for the position;
/// for the quaternion, left multiplication by `frame`'s conjugate is orthogonal, so its
/// transpose is left multiplication by `frame`'s rotation).
pub struct FieldInFrame<'a> {
    /// The field, in `frame`'s coordinates.
    pub field: &'a dyn PoseField,
    /// The frame, in the world.
    pub frame: Pose,
}

impl PoseField for FieldInFrame<'_> {
    fn mean_distance_and_gradient(&self, poses: &[[f64; 7]]) -> Result<Vec<(f64, [f64; 7])>> {
        let (r, inv) = (self.frame.rotation, self.frame.rotation.inverse());
        let t = self.frame.translation.vector;
        let local: Vec<[f64; 7]> = poses
            .iter()
            .map(|p| {
                let pos = inv * (Vector3::new(p[0], p[1], p[2]) - t);
                let q = inv.quaternion() * nalgebra::Quaternion::new(p[3], p[4], p[5], p[6]);
                [pos.x, pos.y, pos.z, q.w, q.i, q.j, q.k]
            })
            .collect();
        let out = self.field.mean_distance_and_gradient(&local)?;
        Ok(out
            .into_iter()
            .map(|(d, g)| {
                let gp = r * Vector3::new(g[0], g[1], g[2]);
                let gq = r.quaternion() * nalgebra::Quaternion::new(g[3], g[4], g[5], g[6]);
                (d, [gp.x, gp.y, gp.z, gq.w, gq.i, gq.j, gq.k])
            })
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::NearestGraspField;
    use crate::robot::Panda;

    #[test]
    fn the_joint_space_gradient_matches_central_differences() {
        let chain = Panda::hand_chain().unwrap();
        let hand = chain.n_frames() - 1;
        let grasp = Pose::from_parts(
            nalgebra::Translation3::new(0.5, 0.05, 0.45),
            nalgebra::UnitQuaternion::from_euler_angles(2.8, 0.3, 0.6),
        );
        let field = NearestGraspField { grasps: vec![grasp] };
        let value = |q: &ArmConfig| {
            let frames = chain.fk(q).unwrap();
            let mut axes = [JointAxis::default(); ARM_DOF];
            chain.joint_axes_into(&frames, &mut axes);
            field_goal(&field, &frames[hand], hand, &axes).unwrap()
        };
        for q in [
            crate::robot::panda::PLANNING_START_Q,
            [0.3, 0.2, -0.4, -1.9, 0.5, 2.1, -0.3],
            [-0.6, 0.6, 0.2, -1.2, -0.8, 1.4, 1.9],
        ] {
            let (_, g) = value(&q);
            for j in 0..ARM_DOF {
                let h = 1e-6;
                let (mut up, mut down) = (q, q);
                up[j] += h;
                down[j] -= h;
                let fd = (value(&up).0 - value(&down).0) / (2.0 * h);
                assert!((fd - g[j]).abs() < 1e-4 * fd.abs().max(1e-2), "q {q:?} joint {j}: {} vs {fd}", g[j]);
            }
        }
    }

    #[test]
    fn a_field_in_an_objects_frame_answers_as_the_field_there_with_the_gradient_of_the_world_pose() {
        let grasp = Pose::from_parts(
            nalgebra::Translation3::new(0.02, -0.01, 0.05),
            nalgebra::UnitQuaternion::from_euler_angles(0.4, -0.2, 1.1),
        );
        let local = NearestGraspField { grasps: vec![grasp] };
        let frame = Pose::from_parts(
            nalgebra::Translation3::new(0.5, 0.1, 0.4),
            nalgebra::UnitQuaternion::from_euler_angles(1.3, 0.7, -2.0),
        );
        let seen = FieldInFrame { field: &local, frame };
        // The L1 metric is not rotation invariant: the answer is the local field's at the local
        // pose, and the gradient is that of the composition (central differences).
        let world_pose = frame * Pose::translation(0.05, 0.03, -0.02) * grasp;
        let raw = pose::to_raw(&world_pose);
        let (a, g) = seen.mean_distance_and_gradient(&[raw]).unwrap()[0];
        let b =
            local.mean_distance_and_gradient(&[pose::to_raw(&(frame.inverse() * world_pose))]).unwrap()[0].0;
        assert!((a - b).abs() < 1e-12, "{a} vs {b}");
        for k in 0..7 {
            let h = 1e-5;
            let (mut up, mut down) = (raw, raw);
            up[k] += h;
            down[k] -= h;
            let f = |p| seen.mean_distance_and_gradient(&[p]).unwrap()[0].0;
            let fd = (f(up) - f(down)) / (2.0 * h);
            assert!((fd - g[k]).abs() < 1e-4, "d/dx{k}: {} vs {fd}", g[k]);
        }
    }
}
