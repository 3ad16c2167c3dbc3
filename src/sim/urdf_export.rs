//! MJCF -> URDF: writes the URDF of a MuJoCo model's body tree, so that the URDF used by the
//! kinematics (and by other tools) has exactly the MJCF's kinematics.
//!
//! Links are the bodies (the world excluded), joints their hinge/slide joints (fixed when a body
//! has none), inertials the bodies' masses and principal inertias, collisions (and identical
//! visuals) the geoms: boxes, spheres and cylinders as they are, capsules as a cylinder with a
//! sphere at each end (standard URDF has no capsule). Each site becomes a link on a fixed joint.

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

/// A URDF pose; round-off below 1e-12 m or rad is written as 0 (no "-0", no 8.6e-18 in the file).
fn pose(xyz: [f64; 3], rpy: [f64; 3]) -> urdf_rs::Pose {
    let clean = |v: [f64; 3]| urdf_rs::Vec3(v.map(|x| if x.abs() < 1e-12 { 0.0 } else { x }));
    urdf_rs::Pose { xyz: clean(xyz), rpy: clean(rpy) }
}

/// The URDF (robot name `robot_name`) of `scene`'s body tree, written by urdf-rs. `mimic` lists
/// joints that follow another (`(follower, leader)`), as the Panda's second finger follows the
/// first.
pub fn urdf_from_scene(
    scene: &Scene,
    robot_name: &str,
    limits: &dyn JointLimits,
    mimic: &[(&str, &str)],
) -> Result<String> {
    let robot = robot_from_scene(scene, robot_name, limits, mimic)?;
    let body = urdf_rs::write_to_string(&robot)
        .map_err(|e| Error::invalid(format!("URDF of {}", scene.origin()), e.to_string()))?;
    Ok(format!(
        "<?xml version=\"1.0\"?>\n<!-- Generated from {} by `ngdf robot` with its export-urdf option: do not edit; edit the MJCF and regenerate. -->\n{body}\n",
        scene.origin()
    ))
}

/// The URDF model of `scene`'s body tree (see [`urdf_from_scene`]).
pub fn robot_from_scene(
    scene: &Scene,
    robot_name: &str,
    limits: &dyn JointLimits,
    mimic: &[(&str, &str)],
) -> Result<urdf_rs::Robot> {
    let w = Writer::new(scene)?;
    let mut robot = urdf_rs::Robot {
        name: robot_name.to_string(),
        version: None,
        links: Vec::new(),
        joints: Vec::new(),
        materials: Vec::new(),
    };
    for b in 1..w.body_names.len() {
        let (visual, collision) = w.geoms(b)?;
        robot.links.push(urdf_rs::Link {
            name: w.body_names[b].clone(),
            inertial: w.inertial(b),
            visual,
            collision,
        });
        if let Some(joint) = w.joint(b, limits, mimic)? {
            robot.joints.push(joint);
        }
    }
    w.sites(&mut robot)?;
    Ok(robot)
}

/// A model's body tree being read into URDF, one part per method.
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

    /// Body `b`'s mass and principal inertia (zero for a massless body).
    fn inertial(&self, b: usize) -> urdf_rs::Inertial {
        let m = self.m;
        let mass = m.body_mass()[b];
        if mass <= 0.0 {
            return urdf_rs::Inertial::default();
        }
        let i = m.body_inertia()[b];
        urdf_rs::Inertial {
            origin: pose(m.body_ipos()[b], rpy_of(m.body_iquat()[b])),
            mass: urdf_rs::Mass { value: mass },
            inertia: urdf_rs::Inertia { ixx: i[0], ixy: 0.0, ixz: 0.0, iyy: i[1], iyz: 0.0, izz: i[2] },
        }
    }

    /// Body `b`'s geoms as visuals and identical collisions.
    fn geoms(&self, b: usize) -> Result<(Vec<urdf_rs::Visual>, Vec<urdf_rs::Collision>)> {
        let m = self.m;
        let (mut visual, mut collision) = (Vec::new(), Vec::new());
        for g in (0..m.ffi().ngeom as usize).filter(|&g| m.geom_bodyid()[g] as usize == b) {
            let q = m.geom_quat()[g];
            let rot = UnitQuaternion::new_normalize(Quaternion::new(q[0], q[1], q[2], q[3]));
            let rpy = to_rpy(&rot);
            for (geometry, at) in self.shapes(g, &rot, &self.body_names[b])? {
                let origin = pose(at, rpy);
                visual.push(urdf_rs::Visual {
                    name: None,
                    origin: origin.clone(),
                    geometry: geometry.clone(),
                    material: None,
                });
                collision.push(urdf_rs::Collision { name: None, origin, geometry });
            }
        }
        Ok((visual, collision))
    }

    /// Geom `g` as URDF primitives and where each sits: a capsule as a cylinder and two spheres
    /// (a URDF capsule is not in the standard most readers take).
    fn shapes(
        &self,
        g: usize,
        rot: &UnitQuaternion<f64>,
        link: &str,
    ) -> Result<Vec<(urdf_rs::Geometry, [f64; 3])>> {
        use urdf_rs::Geometry;
        let (size, pos) = (self.m.geom_size()[g], self.m.geom_pos()[g]);
        let cylinder = || Geometry::Cylinder { radius: size[0], length: 2.0 * size[1] };
        Ok(match self.m.geom_type()[g] {
            MjtGeomBase::mjGEOM_BOX => {
                vec![(
                    Geometry::Box { size: urdf_rs::Vec3([2.0 * size[0], 2.0 * size[1], 2.0 * size[2]]) },
                    pos,
                )]
            }
            MjtGeomBase::mjGEOM_SPHERE => vec![(Geometry::Sphere { radius: size[0] }, pos)],
            MjtGeomBase::mjGEOM_CYLINDER => vec![(cylinder(), pos)],
            MjtGeomBase::mjGEOM_CAPSULE => {
                let mut shapes = vec![(cylinder(), pos)];
                for s in [-1.0, 1.0] {
                    let end = Vector3::from(pos) + rot * Vector3::new(0.0, 0.0, s * size[1]);
                    shapes.push((Geometry::Sphere { radius: size[0] }, [end.x, end.y, end.z]));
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
    /// fixed; none for a root body, which must sit at the world origin.
    fn joint(
        &self,
        b: usize,
        limits: &dyn JointLimits,
        mimic: &[(&str, &str)],
    ) -> Result<Option<urdf_rs::Joint>> {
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
            return Ok(None);
        }
        let joints: Vec<usize> =
            (0..m.ffi().njnt as usize).filter(|&j| m.jnt_bodyid()[j] as usize == b).collect();
        let mut joint = match joints.as_slice() {
            [] => fixed(&format!("{}_to_{link}", self.body_names[parent])),
            [j] => self.moving_joint(*j, limits, mimic)?,
            _ => return Err(Error::invalid(format!("body `{link}`"), "has several joints; URDF allows one")),
        };
        joint.origin = pose(m.body_pos()[b], rpy_of(m.body_quat()[b]));
        joint.parent = urdf_rs::LinkName { link: self.body_names[parent].clone() };
        joint.child = urdf_rs::LinkName { link: link.clone() };
        Ok(Some(joint))
    }

    /// Joint `j`: its kind, axis, limits and mimic (its place is [`Writer::joint`]'s).
    fn moving_joint(
        &self,
        j: usize,
        limits: &dyn JointLimits,
        mimic: &[(&str, &str)],
    ) -> Result<urdf_rs::Joint> {
        let m = self.m;
        let jname = self.name(MjtObjBase::mjOBJ_JOINT, j, "joint")?;
        if m.jnt_pos()[j] != [0.0; 3] {
            return Err(Error::invalid(format!("joint `{jname}`"), "is not at its body's origin"));
        }
        let kind = match m.jnt_type()[j] {
            MjtJoint::mjJNT_HINGE => urdf_rs::JointType::Revolute,
            MjtJoint::mjJNT_SLIDE => urdf_rs::JointType::Prismatic,
            other => {
                return Err(Error::invalid(
                    format!("joint `{jname}`"),
                    format!("type {other:?} is not serial"),
                ));
            }
        };
        let Some((velocity, effort)) = limits.limits(&jname) else {
            return Err(Error::invalid(format!("joint `{jname}`"), "has no velocity/effort limits given"));
        };
        let range = m.jnt_range()[j];
        let mimic = mimic.iter().find(|(f, _)| *f == jname).map(|(_, leader)| urdf_rs::Mimic {
            joint: leader.to_string(),
            multiplier: None,
            offset: None,
        });
        Ok(urdf_rs::Joint {
            joint_type: kind,
            axis: urdf_rs::Axis { xyz: urdf_rs::Vec3(m.jnt_axis()[j]) },
            limit: urdf_rs::JointLimit {
                lower: range[0],
                upper: range[1],
                effort,
                velocity,
                ..urdf_rs::JointLimit::default()
            },
            mimic,
            ..fixed(&jname)
        })
    }

    /// Each site as a link on a fixed joint to its body.
    fn sites(&self, robot: &mut urdf_rs::Robot) -> Result<()> {
        let m = self.m;
        for s in 0..m.ffi().nsite as usize {
            let name = self.name(MjtObjBase::mjOBJ_SITE, s, "site")?;
            let body = &self.body_names[m.site_bodyid()[s] as usize];
            robot.links.push(urdf_rs::Link {
                name: name.clone(),
                inertial: urdf_rs::Inertial::default(),
                visual: Vec::new(),
                collision: Vec::new(),
            });
            robot.joints.push(urdf_rs::Joint {
                origin: pose(m.site_pos()[s], rpy_of(m.site_quat()[s])),
                parent: urdf_rs::LinkName { link: body.clone() },
                child: urdf_rs::LinkName { link: name.clone() },
                ..fixed(&format!("{body}_to_{name}"))
            });
        }
        Ok(())
    }
}

/// A fixed joint named `name`, its place and links still to be set.
fn fixed(name: &str) -> urdf_rs::Joint {
    urdf_rs::Joint {
        name: name.to_string(),
        joint_type: urdf_rs::JointType::Fixed,
        origin: urdf_rs::Pose::default(),
        parent: urdf_rs::LinkName::default(),
        child: urdf_rs::LinkName::default(),
        axis: urdf_rs::Axis::default(),
        limit: urdf_rs::JointLimit::default(),
        calibration: None,
        dynamics: None,
        mimic: None,
        safety_controller: None,
    }
}
