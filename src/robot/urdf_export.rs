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

/// The Panda's velocity and effort limits (PROTOCOL.md).
#[derive(Debug, Clone, Copy)]
pub struct PandaLimits;

impl JointLimits for PandaLimits {
    fn limits(&self, name: &str) -> Option<(f64, f64)> {
        use super::panda::*;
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
    let m = scene.model();
    let nbody = m.ffi().nbody as usize;
    let name_of = |kind: MjtObjBase, id: usize, what: &str| -> Result<String> {
        match m.id_to_name(kind, id) {
            Some(n) if !n.is_empty() => Ok(n.to_string()),
            _ => Err(Error::invalid(format!("MJCF {}", scene.origin()), format!("{what} {id} has no name"))),
        }
    };
    let mut out = String::new();
    writeln!(out, "<?xml version=\"1.0\"?>").unwrap();
    writeln!(
        out,
        "<!-- Generated from {} by `ngdf robot` with its export-urdf option: do not edit; edit the MJCF and regenerate. -->",
        scene.origin()
    )
    .unwrap();
    writeln!(out, "<robot name=\"{robot_name}\">").unwrap();

    let body_names: Vec<String> = (0..nbody)
        .map(|b| if b == 0 { Ok("world".into()) } else { name_of(MjtObjBase::mjOBJ_BODY, b, "body") })
        .collect::<Result<_>>()?;

    for b in 1..nbody {
        let link = &body_names[b];
        writeln!(out, "  <link name=\"{link}\">").unwrap();
        let mass = m.body_mass()[b];
        if mass > 0.0 {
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
        for g in (0..m.ffi().ngeom as usize).filter(|&g| m.geom_bodyid()[g] as usize == b) {
            let size = m.geom_size()[g];
            let pos = m.geom_pos()[g];
            let q = m.geom_quat()[g];
            let rot = UnitQuaternion::new_normalize(Quaternion::new(q[0], q[1], q[2], q[3]));
            let rpy = to_rpy(&rot);
            let mut shapes: Vec<(String, [f64; 3])> = Vec::new();
            match m.geom_type()[g] {
                MjtGeomBase::mjGEOM_BOX => shapes.push((
                    format!("<box size=\"{} {} {}\"/>", 2.0 * size[0], 2.0 * size[1], 2.0 * size[2]),
                    pos,
                )),
                MjtGeomBase::mjGEOM_SPHERE => shapes.push((format!("<sphere radius=\"{}\"/>", size[0]), pos)),
                MjtGeomBase::mjGEOM_CYLINDER => shapes
                    .push((format!("<cylinder radius=\"{}\" length=\"{}\"/>", size[0], 2.0 * size[1]), pos)),
                MjtGeomBase::mjGEOM_CAPSULE => {
                    shapes.push((
                        format!("<cylinder radius=\"{}\" length=\"{}\"/>", size[0], 2.0 * size[1]),
                        pos,
                    ));
                    for s in [-1.0, 1.0] {
                        let end = Vector3::from(pos) + rot * Vector3::new(0.0, 0.0, s * size[1]);
                        shapes.push((format!("<sphere radius=\"{}\"/>", size[0]), [end.x, end.y, end.z]));
                    }
                }
                other => {
                    return Err(Error::invalid(
                        format!("geom {g} of body `{link}`"),
                        format!("type {other:?} has no URDF primitive"),
                    ));
                }
            }
            for tag in ["collision", "visual"] {
                for (shape, at) in &shapes {
                    writeln!(out, "    <{tag}>").unwrap();
                    writeln!(out, "      {}", origin(*at, rpy)).unwrap();
                    writeln!(out, "      <geometry>{shape}</geometry>").unwrap();
                    writeln!(out, "    </{tag}>").unwrap();
                }
            }
        }
        writeln!(out, "  </link>").unwrap();

        let parent = m.body_parentid()[b] as usize;
        if parent == 0 {
            let p = m.body_pos()[b];
            if p != [0.0; 3] || m.body_quat()[b] != [1.0, 0.0, 0.0, 0.0] {
                return Err(Error::invalid(
                    format!("root body `{link}`"),
                    "must sit at the world origin unrotated to be a URDF root",
                ));
            }
            continue;
        }
        let joints: Vec<usize> =
            (0..m.ffi().njnt as usize).filter(|&j| m.jnt_bodyid()[j] as usize == b).collect();
        let body_origin = origin(m.body_pos()[b], rpy_of(m.body_quat()[b]));
        match joints.as_slice() {
            [] => {
                writeln!(out, "  <joint name=\"{}_to_{link}\" type=\"fixed\">", body_names[parent]).unwrap();
            }
            [j] => {
                let j = *j;
                let jname = name_of(MjtObjBase::mjOBJ_JOINT, j, "joint")?;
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
                    return Err(Error::invalid(
                        format!("joint `{jname}`"),
                        "has no velocity/effort limits given",
                    ));
                };
                let axis = m.jnt_axis()[j];
                let range = m.jnt_range()[j];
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
            }
            _ => {
                return Err(Error::invalid(format!("body `{link}`"), "has several joints; URDF allows one"));
            }
        }
        writeln!(out, "    {body_origin}").unwrap();
        writeln!(out, "    <parent link=\"{}\"/>", body_names[parent]).unwrap();
        writeln!(out, "    <child link=\"{link}\"/>").unwrap();
        writeln!(out, "  </joint>").unwrap();
    }

    for s in 0..m.ffi().nsite as usize {
        let name = name_of(MjtObjBase::mjOBJ_SITE, s, "site")?;
        let body = &body_names[m.site_bodyid()[s] as usize];
        writeln!(out, "  <link name=\"{name}\"/>").unwrap();
        writeln!(out, "  <joint name=\"{body}_to_{name}\" type=\"fixed\">").unwrap();
        writeln!(out, "    {}", origin(m.site_pos()[s], rpy_of(m.site_quat()[s]))).unwrap();
        writeln!(out, "    <parent link=\"{body}\"/>").unwrap();
        writeln!(out, "    <child link=\"{name}\"/>").unwrap();
        writeln!(out, "  </joint>").unwrap();
    }
    writeln!(out, "</robot>").unwrap();
    Ok(out)
}
