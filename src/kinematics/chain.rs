//! A serial chain from a URDF: the path of joints from a base link to a tip link.

use std::path::Path;

use nalgebra::{Unit, Vector3};

use crate::geometry::{Pose, pose::from_xyz_rpy};
use crate::{Error, Result};

/// How a chain joint moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    /// Rotation about the axis (radians).
    Revolute,
    /// Translation along the axis (metres).
    Prismatic,
    /// No motion: the origin transform alone.
    Fixed,
}

/// One joint on the path from base to tip.
#[derive(Debug, Clone)]
pub struct ChainJoint {
    /// The URDF joint name.
    pub name: String,
    /// The child link it moves.
    pub child_link: String,
    /// Parent link frame to joint frame at zero motion.
    pub origin: Pose,
    /// Motion axis in the joint frame (unit).
    pub axis: Unit<Vector3<f64>>,
    /// Revolute, prismatic or fixed.
    pub kind: JointKind,
    /// Lower position limit (rad or m); `-inf` when unlimited.
    pub lower: f64,
    /// Upper position limit (rad or m); `+inf` when unlimited.
    pub upper: f64,
    /// Velocity limit (rad/s or m/s) from the URDF.
    pub max_velocity: f64,
    /// Effort limit (N m or N) from the URDF.
    pub max_effort: f64,
}

/// A chain of joints from `base` to `tip`; the moving ones are the chain's degrees of freedom,
/// in path order.
#[derive(Debug, Clone)]
pub struct SerialChain {
    pub(crate) joints: Vec<ChainJoint>,
    /// Index into `joints` of each degree of freedom.
    pub(crate) dof_joint: Vec<usize>,
    base_link: String,
    /// Configurations may exceed a limit by this much (rad or m) and still count as inside.
    pub limit_tolerance: f64,
}

impl SerialChain {
    /// Reads the chain from `base` to `tip` in a URDF file.
    pub fn from_urdf_file(path: impl AsRef<Path>, base: &str, tip: &str) -> Result<Self> {
        let path = path.as_ref();
        let text = crate::io::input::read_input_text(path, crate::io::input::InputKind::Config)?;
        Self::from_urdf_str(&text, base, tip, &path.display().to_string())
    }

    /// Reads the chain from `base` to `tip` in URDF text; `origin` names it in errors.
    pub fn from_urdf_str(urdf: &str, base: &str, tip: &str, origin: &str) -> Result<Self> {
        let robot = urdf_rs::read_from_string(urdf)
            .map_err(|e| Error::invalid(format!("URDF {origin}"), format!("could not parse: {e}")))?;
        Self::from_urdf_robot(&robot, base, tip, origin)
    }

    /// Builds the chain from a parsed URDF.
    pub fn from_urdf_robot(robot: &urdf_rs::Robot, base: &str, tip: &str, origin: &str) -> Result<Self> {
        let has_link = |name: &str| robot.links.iter().any(|l| l.name == name);
        for (role, name) in [("base", base), ("tip", tip)] {
            if !has_link(name) {
                return Err(Error::NotFound {
                    kind: "link",
                    name: format!("{name} ({role})"),
                    origin: origin.into(),
                });
            }
        }
        // Walk from the tip up to the base through each link's parent joint.
        let mut path = Vec::new();
        let mut link = tip.to_string();
        while link != base {
            let Some(j) = robot.joints.iter().find(|j| j.child.link == link) else {
                return Err(Error::invalid(
                    format!("URDF {origin}"),
                    format!("link `{link}` has no parent joint, so `{tip}` is not below `{base}`"),
                ));
            };
            if path.len() > robot.joints.len() {
                return Err(Error::invalid(format!("URDF {origin}"), "the joint tree has a cycle"));
            }
            path.push(j);
            link = j.parent.link.clone();
        }
        path.reverse();

        let mut joints = Vec::with_capacity(path.len());
        let mut dof_joint = Vec::new();
        for j in path {
            let kind = match j.joint_type {
                urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => JointKind::Revolute,
                urdf_rs::JointType::Prismatic => JointKind::Prismatic,
                urdf_rs::JointType::Fixed => JointKind::Fixed,
                ref other => {
                    return Err(Error::invalid(
                        format!("joint `{}` of URDF {origin}", j.name),
                        format!("type {other:?} is not supported in a serial chain"),
                    ));
                }
            };
            let axis_v = Vector3::from(j.axis.xyz.0);
            if kind != JointKind::Fixed && !(axis_v.norm() > 1e-9 && axis_v.iter().all(|v| v.is_finite())) {
                return Err(Error::invalid(
                    format!("joint `{}` of URDF {origin}", j.name),
                    "axis is zero or non-finite",
                ));
            }
            let (lower, upper) = match j.joint_type {
                urdf_rs::JointType::Continuous => (f64::NEG_INFINITY, f64::INFINITY),
                _ => (j.limit.lower, j.limit.upper),
            };
            if kind != JointKind::Fixed && (lower.is_nan() || upper.is_nan() || lower > upper) {
                return Err(Error::invalid(
                    format!("joint `{}` of URDF {origin}", j.name),
                    format!("lower limit {lower} is above upper limit {upper}"),
                ));
            }
            if kind != JointKind::Fixed {
                dof_joint.push(joints.len());
            }
            joints.push(ChainJoint {
                name: j.name.clone(),
                child_link: j.child.link.clone(),
                origin: from_xyz_rpy(j.origin.xyz.0, j.origin.rpy.0),
                axis: Unit::new_normalize(if kind == JointKind::Fixed { Vector3::z() } else { axis_v }),
                kind,
                lower,
                upper,
                max_velocity: j.limit.velocity,
                max_effort: j.limit.effort,
            });
        }
        Ok(SerialChain { joints, dof_joint, base_link: base.to_string(), limit_tolerance: 1e-9 })
    }

    /// Number of degrees of freedom (moving joints).
    pub fn dof(&self) -> usize {
        self.dof_joint.len()
    }

    /// Number of link frames FK computes: the base, then one per joint on the path.
    pub fn n_frames(&self) -> usize {
        self.joints.len() + 1
    }

    /// The link names of the frames FK computes, base first, tip last.
    pub fn frame_names(&self) -> impl Iterator<Item = &str> {
        std::iter::once(self.base_link.as_str()).chain(self.joints.iter().map(|j| j.child_link.as_str()))
    }

    /// The frame index of link `name`.
    pub fn frame_index(&self, name: &str) -> Result<usize> {
        self.frame_names().position(|n| n == name).ok_or_else(|| Error::NotFound {
            kind: "link",
            name: name.to_string(),
            origin: format!("the chain from `{}`", self.base_link),
        })
    }

    /// All joints on the path, fixed ones included.
    pub fn joints(&self) -> &[ChainJoint] {
        &self.joints
    }

    /// The moving joints, in configuration order.
    pub fn dof_joints(&self) -> impl Iterator<Item = &ChainJoint> {
        self.dof_joint.iter().map(|&i| &self.joints[i])
    }

    /// The `i`-th moving joint.
    pub fn dof_joint(&self, i: usize) -> &ChainJoint {
        &self.joints[self.dof_joint[i]]
    }

    /// Checks a configuration: its length, finiteness, and each joint within its limits
    /// (plus [`SerialChain::limit_tolerance`]). The error names the joint and the value.
    pub fn check_config(&self, q: &[f64]) -> Result<()> {
        if q.len() != self.dof() {
            return Err(Error::invalid(
                "joint configuration",
                format!("has {} values, the chain has {} joints", q.len(), self.dof()),
            ));
        }
        for (v, j) in q.iter().zip(self.dof_joints()) {
            if !v.is_finite() {
                return Err(Error::invalid("joint configuration", format!("{} = {v} is not finite", j.name)));
            }
            if *v < j.lower - self.limit_tolerance || *v > j.upper + self.limit_tolerance {
                return Err(Error::invalid(
                    "joint configuration",
                    format!("{} = {v:?} is outside its limits [{}, {}]", j.name, j.lower, j.upper),
                ));
            }
        }
        Ok(())
    }

    /// The same chain with every finite joint limit moved `padding` inwards (rad or m): the
    /// "soft limits" a planner keeps to. Refused when a joint's range is narrower than twice
    /// the padding or the padding is negative or not finite.
    pub fn with_limits_shrunk(&self, padding: f64) -> Result<SerialChain> {
        if !(padding >= 0.0 && padding.is_finite()) {
            return Err(Error::invalid(
                "joint limit padding",
                format!("{padding} is not a finite value >= 0"),
            ));
        }
        let mut chain = self.clone();
        for &ji in &chain.dof_joint {
            let j = &mut chain.joints[ji];
            if j.upper - j.lower <= 2.0 * padding {
                return Err(Error::invalid(
                    "joint limit padding",
                    format!("{padding} leaves nothing of {}'s range [{}, {}]", j.name, j.lower, j.upper),
                ));
            }
            j.lower += padding;
            j.upper -= padding;
        }
        Ok(chain)
    }

    /// Clamps a configuration into the joint limits, in place.
    pub fn clamp_to_limits(&self, q: &mut [f64]) {
        for (v, j) in q.iter_mut().zip(self.dof_joints()) {
            *v = v.clamp(j.lower, j.upper);
        }
    }
}
