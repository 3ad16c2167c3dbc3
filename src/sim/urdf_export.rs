//! MJCF -> URDF: writes the URDF of a MuJoCo model's body tree, so that the URDF used by the
//! kinematics (and by other tools) has exactly the MJCF's kinematics.
//!
//! Links are the bodies (the world excluded), joints their hinge/slide joints (fixed when a body
//! has none), inertials the bodies' masses and principal inertias, collisions (and identical
//! visuals) the geoms: boxes, spheres and cylinders as they are, capsules as a cylinder with a
//! sphere at each end (standard URDF has no capsule). Each site becomes a link on a fixed joint.

use std::fmt::Write;

use mujoco_rs::prelude::{MjtGeomBase, MjtJoint, MjtObjBase};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

use crate::geometry::pose::to_rpy;
use crate::sim::Scene;
use crate::{Error, Result};

/// Velocity and effort limits for a joint, which MJCF does not carry.
pub trait JointLimits {
    /// (max velocity, max effort) of joint `name`, or None to refuse the joint.
    fn limits(&self, name: &str) -> Option<(f64, f64)>;
}

/// The Panda's velocity and effort limits (docs/protocol.md).
#[derive(Debug, Clone, Copy)]
pub struct PandaLimits;

impl JointLimits for PandaLimits {
    fn limits(&self, name: &str) -> Option<(f64, f64)> {
        use crate::robot::panda::*;
        if let Some(i) = ARM_JOINTS.iter().position(|j| *j == name) {
            return Some((ARM_MAX_VELOCITY[i], ARM_MAX_TORQUE[i]));
        }
        FINGER_JOINTS.contains(&name).then_some((FINGER_MAX_VELOCITY, FINGER_FORCE_N))
    }
}

fn rpy_of(q: [f64; 4]) -> [f64; 3] {
    to_rpy(&UnitQuaternion::new_normalize(Quaternion::new(q[0], q[1], q[2], q[3])))
}

fn origin(xyz: [f64; 3], rpy: [f64; 3]) -> String {
    // Round-off below 1e-12 m or rad is written as 0 (no "-0", no 8.6e-18 in the file).
    let clean = |v: f64| if v.abs() < 1e-12 { 0.0 } else { v };
    format!(
        "<origin xyz=\"{} {} {}\" rpy=\"{} {} {}\"/>",
        clean(xyz[0]),
        clean(xyz[1]),
        clean(xyz[2]),
        clean(rpy[0]),
        clean(rpy[1]),
        clean(rpy[2])
    )
}

/// The URDF (robot name `robot_name`) of `scene`'s body tree. `mimic` lists joints that follow
/// another (`(follower, leader)`), as the Panda's second finger follows the first.
pub fn urdf_from_scene(
    scene: &Scene,
    robot_name: &str,
    limits: &dyn JointLimits,
    mimic: &[(&str, &str)],
) -> Result<String> {
    let w = Writer::new(scene)?;
    let mut out = String::new();
    writeln!(out, "<?xml version=\"1.0\"?>").unwrap();
    writeln!(
        out,
        "<!-- Generated from {} by `ngdf robot` with its export-urdf option: do not edit; edit the MJCF and regenerate. -->",
        scene.origin()
    )
    .unwrap();
    writeln!(out, "<robot name=\"{robot_name}\">").unwrap();
    for b in 1..w.body_names.len() {
        writeln!(out, "  <link name=\"{}\">", w.body_names[b]).unwrap();
        w.inertial(b, &mut out);
        w.geoms(b, &mut out)?;
        writeln!(out, "  </link>").unwrap();
        w.joint(b, limits, mimic, &mut out)?;
    }
    w.sites(&mut out)?;
    writeln!(out, "</robot>").unwrap();
    Ok(out)
}

/// A model's body tree being written as URDF, one part per method.
struct Writer<'a> {
    m: &'a mujoco_rs::prelude::MjModel,
    origin: &'a str,
    body_names: Vec<String>,
}

impl<'a> Writer<'a> {
    fn new(scene: &'a Scene) -> Result<Self> {
        let mut w = Writer { m: scene.model(), origin: scene.origin(), body_names: Vec::new() };
        let nbody = w.m.ffi().nbody as usize;
        w.body_names = (0..nbody)
            .map(|b| if b == 0 { Ok("world".into()) } else { w.name(MjtObjBase::mjOBJ_BODY, b, "body") })
            .collect::<Result<_>>()?;
        Ok(w)
    }

    fn name(&self, kind: MjtObjBase, id: usize, what: &str) -> Result<String> {
        match self.m.id_to_name(kind, id) {
            Some(n) if !n.is_empty() => Ok(n.to_string()),
            _ => Err(Error::invalid(format!("MJCF {}", self.origin), format!("{what} {id} has no name"))),
        }
    }

    /// Body `b`'s mass and principal inertia (none for a massless body).
    fn inertial(&self, b: usize, out: &mut String) {
        let m = self.m;
        let mass = m.body_mass()[b];
        if mass <= 0.0 {
            return;
        }
        let i = m.body_inertia()[b];
        writeln!(out, "    <inertial>").unwrap();
        writeln!(out, "      {}", origin(m.body_ipos()[b], rpy_of(m.body_iquat()[b]))).unwrap();
        writeln!(out, "      <mass value=\"{mass}\"/>").unwrap();
        writeln!(
            out,
            "      <inertia ixx=\"{}\" ixy=\"0\" ixz=\"0\" iyy=\"{}\" iyz=\"0\" izz=\"{}\"/>",
            i[0], i[1], i[2]
        )
        .unwrap();
        writeln!(out, "    </inertial>").unwrap();
    }

    /// Body `b`'s geoms as collisions and identical visuals.
    fn geoms(&self, b: usize, out: &mut String) -> Result<()> {
        let m = self.m;
        for g in (0..m.ffi().ngeom as usize).filter(|&g| m.geom_bodyid()[g] as usize == b) {
            let q = m.geom_quat()[g];
            let rot = UnitQuaternion::new_normalize(Quaternion::new(q[0], q[1], q[2], q[3]));
            let rpy = to_rpy(&rot);
            let shapes = self.shapes(g, &rot, &self.body_names[b])?;
            for tag in ["collision", "visual"] {
                for (shape, at) in &shapes {
                    writeln!(out, "    <{tag}>").unwrap();
                    writeln!(out, "      {}", origin(*at, rpy)).unwrap();
                    writeln!(out, "      <geometry>{shape}</geometry>").unwrap();
                    writeln!(out, "    </{tag}>").unwrap();
                }
            }
        }
        Ok(())
    }

    /// Geom `g` as URDF primitives and where each sits: a capsule as a cylinder and two spheres.
    fn shapes(&self, g: usize, rot: &UnitQuaternion<f64>, link: &str) -> Result<Vec<(String, [f64; 3])>> {
        let (size, pos) = (self.m.geom_size()[g], self.m.geom_pos()[g]);
        let cylinder = || format!("<cylinder radius=\"{}\" length=\"{}\"/>", size[0], 2.0 * size[1]);
        Ok(match self.m.geom_type()[g] {
            MjtGeomBase::mjGEOM_BOX => {
                vec![(format!("<box size=\"{} {} {}\"/>", 2.0 * size[0], 2.0 * size[1], 2.0 * size[2]), pos)]
            }
            MjtGeomBase::mjGEOM_SPHERE => vec![(format!("<sphere radius=\"{}\"/>", size[0]), pos)],
            MjtGeomBase::mjGEOM_CYLINDER => vec![(cylinder(), pos)],
            MjtGeomBase::mjGEOM_CAPSULE => {
                let mut shapes = vec![(cylinder(), pos)];
                for s in [-1.0, 1.0] {
                    let end = Vector3::from(pos) + rot * Vector3::new(0.0, 0.0, s * size[1]);
                    shapes.push((format!("<sphere radius=\"{}\"/>", size[0]), [end.x, end.y, end.z]));
                }
                shapes
            }
            other => {
                return Err(Error::invalid(
                    format!("geom {g} of body `{link}`"),
                    format!("type {other:?} has no URDF primitive"),
                ));
            }
        })
    }

    /// The joint from body `b`'s parent to it: its hinge or slide with limits (and mimic), or
    /// fixed; nothing for a root body, which must sit at the world origin.
    fn joint(
        &self,
        b: usize,
        limits: &dyn JointLimits,
        mimic: &[(&str, &str)],
        out: &mut String,
    ) -> Result<()> {
        let m = self.m;
        let link = &self.body_names[b];
        let parent = m.body_parentid()[b] as usize;
        if parent == 0 {
            if m.body_pos()[b] != [0.0; 3] || m.body_quat()[b] != [1.0, 0.0, 0.0, 0.0] {
                return Err(Error::invalid(
                    format!("root body `{link}`"),
                    "must sit at the world origin unrotated to be a URDF root",
                ));
            }
            return Ok(());
        }
        let joints: Vec<usize> =
            (0..m.ffi().njnt as usize).filter(|&j| m.jnt_bodyid()[j] as usize == b).collect();
        match joints.as_slice() {
            [] => {
                writeln!(out, "  <joint name=\"{}_to_{link}\" type=\"fixed\">", self.body_names[parent])
                    .unwrap();
            }
            [j] => self.moving_joint(*j, limits, mimic, out)?,
            _ => return Err(Error::invalid(format!("body `{link}`"), "has several joints; URDF allows one")),
        }
        writeln!(out, "    {}", origin(m.body_pos()[b], rpy_of(m.body_quat()[b]))).unwrap();
        writeln!(out, "    <parent link=\"{}\"/>", self.body_names[parent]).unwrap();
        writeln!(out, "    <child link=\"{link}\"/>").unwrap();
        writeln!(out, "  </joint>").unwrap();
        Ok(())
    }

    /// The opening of joint `j`'s element: its kind, axis, limits and mimic.
    fn moving_joint(
        &self,
        j: usize,
        limits: &dyn JointLimits,
        mimic: &[(&str, &str)],
        out: &mut String,
    ) -> Result<()> {
        let m = self.m;
        let jname = self.name(MjtObjBase::mjOBJ_JOINT, j, "joint")?;
        if m.jnt_pos()[j] != [0.0; 3] {
            return Err(Error::invalid(format!("joint `{jname}`"), "is not at its body's origin"));
        }
        let kind = match m.jnt_type()[j] {
            MjtJoint::mjJNT_HINGE => "revolute",
            MjtJoint::mjJNT_SLIDE => "prismatic",
            other => {
                return Err(Error::invalid(
                    format!("joint `{jname}`"),
                    format!("type {other:?} is not serial"),
                ));
            }
        };
        let Some((vel, effort)) = limits.limits(&jname) else {
            return Err(Error::invalid(format!("joint `{jname}`"), "has no velocity/effort limits given"));
        };
        let (axis, range) = (m.jnt_axis()[j], m.jnt_range()[j]);
        writeln!(out, "  <joint name=\"{jname}\" type=\"{kind}\">").unwrap();
        writeln!(out, "    <axis xyz=\"{} {} {}\"/>", axis[0], axis[1], axis[2]).unwrap();
        writeln!(
            out,
            "    <limit lower=\"{}\" upper=\"{}\" velocity=\"{vel}\" effort=\"{effort}\"/>",
            range[0], range[1]
        )
        .unwrap();
        if let Some((_, leader)) = mimic.iter().find(|(f, _)| *f == jname) {
            writeln!(out, "    <mimic joint=\"{leader}\"/>").unwrap();
        }
        Ok(())
    }

    /// Each site as a link on a fixed joint to its body.
    fn sites(&self, out: &mut String) -> Result<()> {
        let m = self.m;
        for s in 0..m.ffi().nsite as usize {
            let name = self.name(MjtObjBase::mjOBJ_SITE, s, "site")?;
            let body = &self.body_names[m.site_bodyid()[s] as usize];
            writeln!(out, "  <link name=\"{name}\"/>").unwrap();
            writeln!(out, "  <joint name=\"{body}_to_{name}\" type=\"fixed\">").unwrap();
            writeln!(out, "    {}", origin(m.site_pos()[s], rpy_of(m.site_quat()[s]))).unwrap();
            writeln!(out, "    <parent link=\"{body}\"/>").unwrap();
            writeln!(out, "    <child link=\"{name}\"/>").unwrap();
            writeln!(out, "  </joint>").unwrap();
        }
        Ok(())
    }
}
