//! Forward kinematics and the geometric Jacobian.
//!
//! The `_into` functions are the hot path: they write into buffers the caller keeps (a
//! [`FkWorkspace`]) and allocate nothing; they assume a configuration already checked with
//! [`SerialChain::check_config`]. The plain functions check their input and allocate.

use nalgebra::{Matrix6xX, Point3, Translation3, UnitQuaternion, Vector3};
use rayon::prelude::*;

use super::chain::{JointKind, SerialChain};
use crate::geometry::Pose;
use crate::{Error, Result};

/// Buffers for FK and Jacobians of one chain: one per thread, reused across calls.
#[derive(Debug, Clone)]
pub struct FkWorkspace {
    /// World (base-frame) pose of every frame, base first (see [`SerialChain::frame_names`]).
    pub frames: Vec<Pose>,
    /// 6 x dof geometric Jacobian: rows 0..3 linear velocity of the point, 3..6 angular velocity,
    /// both in the base frame.
    pub jacobian: Matrix6xX<f64>,
}

impl FkWorkspace {
    /// Buffers sized for `chain`.
    pub fn new(chain: &SerialChain) -> Self {
        FkWorkspace {
            frames: vec![Pose::identity(); chain.n_frames()],
            jacobian: Matrix6xX::zeros(chain.dof()),
        }
    }
}

/// One moving joint's axis in the world at a configuration ([`SerialChain::joint_axes_into`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointAxis {
    /// A point on the axis (the joint frame's origin).
    pub origin: Point3<f64>,
    /// Unit direction.
    pub axis: Vector3<f64>,
    /// Whether the joint slides (else it turns).
    pub prismatic: bool,
    /// The first frame the joint moves: it moves this frame and every later one.
    pub first_frame: usize,
}

impl Default for JointAxis {
    fn default() -> Self {
        JointAxis { origin: Point3::origin(), axis: Vector3::z(), prismatic: false, first_frame: usize::MAX }
    }
}

impl JointAxis {
    /// This joint's entry of `J^T f`: the generalised force of a world force `f` applied at
    /// world point `point` of frame `frame` (0 when the joint does not move that frame).
    #[inline]
    pub fn generalised_force(&self, frame: usize, point: &Point3<f64>, f: &Vector3<f64>) -> f64 {
        if frame < self.first_frame {
            0.0
        } else if self.prismatic {
            self.axis.dot(f)
        } else {
            self.axis.dot(&(point - self.origin).cross(f))
        }
    }
}

impl SerialChain {
    /// FK of every frame into `frames` (length [`SerialChain::n_frames`]); `q` must be checked.
    pub fn fk_into(&self, q: &[f64], frames: &mut [Pose]) {
        debug_assert_eq!(q.len(), self.dof());
        debug_assert_eq!(frames.len(), self.n_frames());
        frames[0] = Pose::identity();
        let mut qi = 0;
        for (i, j) in self.joints.iter().enumerate() {
            let parent = frames[i] * j.origin;
            frames[i + 1] = match j.kind {
                JointKind::Fixed => parent,
                JointKind::Revolute => {
                    let m = Pose::from_parts(
                        Translation3::identity(),
                        UnitQuaternion::from_axis_angle(&j.axis, q[qi]),
                    );
                    qi += 1;
                    parent * m
                }
                JointKind::Prismatic => {
                    let m = Pose::from_parts(
                        Translation3::from(j.axis.into_inner() * q[qi]),
                        UnitQuaternion::identity(),
                    );
                    qi += 1;
                    parent * m
                }
            };
        }
    }

    /// Checked FK: the world pose of every frame, base first.
    pub fn fk(&self, q: &[f64]) -> Result<Vec<Pose>> {
        self.check_config(q)?;
        let mut frames = vec![Pose::identity(); self.n_frames()];
        self.fk_into(q, &mut frames);
        Ok(frames)
    }

    /// Checked FK of the tip frame.
    pub fn tip_pose(&self, q: &[f64]) -> Result<Pose> {
        Ok(*self.fk(q)?.last().expect("a chain has at least its base frame"))
    }

    /// The geometric Jacobian of a point rigidly attached to frame `frame`, given frames from
    /// [`SerialChain::fk_into`] for the same `q`. `point` is in world coordinates. Joints after
    /// `frame` on the path contribute zero columns.
    pub fn point_jacobian_into(
        &self,
        frames: &[Pose],
        frame: usize,
        point: &Point3<f64>,
        jac: &mut Matrix6xX<f64>,
    ) {
        debug_assert_eq!(jac.ncols(), self.dof());
        for (col, &ji) in self.dof_joint.iter().enumerate() {
            let mut c = jac.column_mut(col);
            // Joint ji moves frame ji + 1 and everything after it.
            if ji + 1 > frame {
                c.fill(0.0);
                continue;
            }
            let j = &self.joints[ji];
            let joint_frame = frames[ji] * j.origin;
            let axis = joint_frame.rotation * j.axis.into_inner();
            match j.kind {
                JointKind::Revolute => {
                    let r = point - Point3::from(joint_frame.translation.vector);
                    let v = axis.cross(&r);
                    c[0] = v.x;
                    c[1] = v.y;
                    c[2] = v.z;
                    c[3] = axis.x;
                    c[4] = axis.y;
                    c[5] = axis.z;
                }
                JointKind::Prismatic => {
                    c[0] = axis.x;
                    c[1] = axis.y;
                    c[2] = axis.z;
                    c[3] = 0.0;
                    c[4] = 0.0;
                    c[5] = 0.0;
                }
                JointKind::Fixed => unreachable!("dof_joint lists moving joints only"),
            }
        }
    }

    /// The world axis of every moving joint, given frames from [`SerialChain::fk_into`]: what
    /// the Jacobian of any point is made of, for callers that apply many forces on one
    /// configuration (a planner's obstacle term) and want `J^T f` without building `J`.
    pub fn joint_axes_into(&self, frames: &[Pose], out: &mut [JointAxis]) {
        debug_assert_eq!(out.len(), self.dof());
        for (a, &ji) in out.iter_mut().zip(&self.dof_joint) {
            let j = &self.joints[ji];
            let joint_frame = frames[ji] * j.origin;
            *a = JointAxis {
                origin: Point3::from(joint_frame.translation.vector),
                axis: joint_frame.rotation * j.axis.into_inner(),
                prismatic: j.kind == JointKind::Prismatic,
                first_frame: ji + 1,
            };
        }
    }

    /// FK and the Jacobian at the tip frame's origin, into `ws`; `q` must be checked.
    pub fn fk_jacobian_into(&self, q: &[f64], ws: &mut FkWorkspace) {
        self.fk_into(q, &mut ws.frames);
        let tip = self.n_frames() - 1;
        let p = Point3::from(ws.frames[tip].translation.vector);
        self.point_jacobian_into(&ws.frames, tip, &p, &mut ws.jacobian);
    }

    /// Checked tip Jacobian (6 x dof) at `q`.
    pub fn tip_jacobian(&self, q: &[f64]) -> Result<Matrix6xX<f64>> {
        self.check_config(q)?;
        let mut ws = FkWorkspace::new(self);
        self.fk_jacobian_into(q, &mut ws);
        Ok(ws.jacobian)
    }

    /// Tip poses of many configurations (`qs` holds them back to back, `dof` values each),
    /// written into `out`, in parallel over rayon's threads. Every configuration is checked.
    pub fn tip_poses_batch(&self, qs: &[f64], out: &mut [Pose]) -> Result<()> {
        let dof = self.dof();
        if qs.len() != out.len() * dof {
            return Err(Error::invalid(
                "batch of configurations",
                format!("{} values for {} poses of a {dof}-joint chain", qs.len(), out.len()),
            ));
        }
        for (i, q) in qs.chunks_exact(dof).enumerate() {
            self.check_config(q)
                .map_err(|e| Error::invalid(format!("configuration {i} of the batch"), e.to_string()))?;
        }
        const CHUNK: usize = 64;
        // One frame buffer per rayon job, none per configuration.
        out.par_chunks_mut(CHUNK).zip(qs.par_chunks(CHUNK * dof)).for_each_init(
            || vec![Pose::identity(); self.n_frames()],
            |frames, (poses, qs)| {
                for (pose, q) in poses.iter_mut().zip(qs.chunks_exact(dof)) {
                    self.fk_into(q, frames);
                    *pose = frames[frames.len() - 1];
                }
            },
        );
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use nalgebra::{Matrix6xX, Point3, Vector3};

    use super::JointAxis;
    use crate::robot::Panda;

    #[test]
    fn generalised_forces_equal_the_jacobian_transpose() {
        let chain = Panda::chain().unwrap();
        let q = [0.3, -0.5, 0.2, -2.0, 0.4, 1.8, -0.6];
        let frames = chain.fk(&q).unwrap();
        let mut axes = vec![JointAxis::default(); chain.dof()];
        chain.joint_axes_into(&frames, &mut axes);
        let f = Vector3::new(0.3, -1.2, 0.7);
        for frame in [3, 6, chain.n_frames() - 1] {
            let point = frames[frame] * Point3::new(0.02, -0.05, 0.1);
            let mut jac = Matrix6xX::zeros(chain.dof());
            chain.point_jacobian_into(&frames, frame, &point, &mut jac);
            let jt_f = jac.fixed_rows::<3>(0).transpose() * f;
            for (c, a) in axes.iter().enumerate() {
                assert!(
                    (a.generalised_force(frame, &point, &f) - jt_f[c]).abs() < 1e-12,
                    "frame {frame} joint {c}"
                );
            }
        }
    }
}
