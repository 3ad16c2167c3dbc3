//! The Panda inside a MuJoCo scene: where its joints, actuators and frames are in the model.

use mujoco_rs::prelude::{MjData, MjModel};
use nalgebra::{Matrix3, Rotation3, Translation3, UnitQuaternion};

use super::scene::{ObjKind, Scene};
use crate::geometry::Pose;
use crate::robot::panda::{ARM_JOINTS, FINGER_JOINTS, FINGER_MAX_OPENING_M};
use crate::{Error, Result};

/// Indices of the Panda's joints, actuators and frames in a scene built from mjcf/panda.xml.
#[derive(Debug, Clone)]
pub struct PandaHandles {
    arm_qpos: [usize; 7],
    arm_dof: [usize; 7],
    finger_qpos: [usize; 2],
    arm_actuators: [usize; 7],
    finger_actuator: usize,
    /// The `tcp` site.
    pub tcp_site: usize,
    /// The `hand` body.
    pub hand_body: usize,
}

impl PandaHandles {
    /// Looks the Panda up in `scene` by its conventional names.
    pub fn find(scene: &Scene) -> Result<Self> {
        let m = scene.model();
        let joint = |name: &str| scene.id(ObjKind::Joint, name);
        let mut arm_qpos = [0; 7];
        let mut arm_dof = [0; 7];
        let mut arm_actuators = [0; 7];
        for (i, name) in ARM_JOINTS.iter().enumerate() {
            let j = joint(name)?;
            arm_qpos[i] = m.jnt_qposadr()[j] as usize;
            arm_dof[i] = m.jnt_dofadr()[j] as usize;
            arm_actuators[i] = scene.id(ObjKind::Actuator, &format!("actuator{}", i + 1))?;
        }
        let mut finger_qpos = [0; 2];
        for (i, name) in FINGER_JOINTS.iter().enumerate() {
            finger_qpos[i] = m.jnt_qposadr()[joint(name)?] as usize;
        }
        Ok(PandaHandles {
            arm_qpos,
            arm_dof,
            finger_qpos,
            arm_actuators,
            finger_actuator: scene.id(ObjKind::Actuator, "fingers")?,
            tcp_site: scene.id(ObjKind::Site, "tcp")?,
            hand_body: scene.id(ObjKind::Body, "hand")?,
        })
    }

    /// The degree-of-freedom index of each arm joint (columns of MuJoCo Jacobians).
    pub fn arm_dofs(&self) -> [usize; 7] {
        self.arm_dof
    }

    /// Puts the robot at arm configuration `q` with each finger open `opening_m`, at rest, and
    /// commands its actuators to hold there. Runs forward kinematics.
    pub fn set_state(&self, data: &mut MjData<&MjModel>, q: &[f64; 7], opening_m: f64) -> Result<()> {
        self.command(data, q, opening_m)?;
        let qpos = data.qpos_mut();
        for (i, &a) in self.arm_qpos.iter().enumerate() {
            qpos[a] = q[i];
        }
        for &a in &self.finger_qpos {
            qpos[a] = opening_m;
        }
        data.qvel_mut().fill(0.0);
        data.forward();
        Ok(())
    }

    /// Commands the arm's position servos to `q` and the fingers to open `opening_m` each.
    pub fn command(&self, data: &mut MjData<&MjModel>, q: &[f64; 7], opening_m: f64) -> Result<()> {
        if !q.iter().all(|v| v.is_finite()) {
            return Err(Error::invalid("arm command", format!("{q:?} is not finite")));
        }
        if !(0.0..=FINGER_MAX_OPENING_M).contains(&opening_m) {
            return Err(Error::invalid("finger command", format!("{opening_m} m is outside 0..0.04 m")));
        }
        let ctrl = data.ctrl_mut();
        for (i, &a) in self.arm_actuators.iter().enumerate() {
            ctrl[a] = q[i];
        }
        ctrl[self.finger_actuator] = opening_m;
        Ok(())
    }

    /// The current arm configuration.
    pub fn arm_q(&self, data: &MjData<&MjModel>) -> [f64; 7] {
        let qpos = data.qpos();
        self.arm_qpos.map(|a| qpos[a])
    }

    /// The current opening of each finger (m).
    pub fn finger_openings(&self, data: &MjData<&MjModel>) -> [f64; 2] {
        let qpos = data.qpos();
        self.finger_qpos.map(|a| qpos[a])
    }

    /// World pose of the tcp site (needs kinematics done on `data`).
    pub fn tcp_pose(&self, data: &MjData<&MjModel>) -> Pose {
        site_pose(data, self.tcp_site)
    }
}

/// World pose of site `site` in `data` (needs kinematics done).
pub fn site_pose(data: &MjData<&MjModel>, site: usize) -> Pose {
    let p = data.site_xpos()[site];
    let m = data.site_xmat()[site];
    let r = Rotation3::from_matrix_unchecked(Matrix3::from_row_slice(&m));
    Pose::from_parts(Translation3::new(p[0], p[1], p[2]), UnitQuaternion::from_rotation_matrix(&r))
}

/// World pose of body `body` in `data` (needs kinematics done).
pub fn body_pose(data: &MjData<&MjModel>, body: usize) -> Pose {
    let p = data.xpos()[body];
    let q = data.xquat()[body];
    Pose::from_parts(
        Translation3::new(p[0], p[1], p[2]),
        UnitQuaternion::new_normalize(nalgebra::Quaternion::new(q[0], q[1], q[2], q[3])),
    )
}

/// The Panda's collision spheres for the planner, read off the MJCF's collision geometry
/// (mjcf/panda.xml): each capsule as spheres of its radius along its axis at most one radius
/// apart, each box as spheres of its smallest half-size on a grid over its other two axes.
/// Spheres ride on the frames of `chain` (link0 to hand: [`crate::robot::Panda::hand_chain`]);
/// the fingers' on the hand, open 0.04 m each (the planner keeps them open). `link0` never
/// moves and gets none, as in the original. The finger spheres are marked as such (the
/// original gave its fingers no cost: `plan::ObstacleOptions::finger_cost`).
pub fn collision_spheres(chain: &crate::kinematics::SerialChain) -> Result<Vec<crate::robot::Sphere>> {
    use mujoco_rs::prelude::MjtGeomBase as mjtGeom;

    use crate::robot::panda::{BODIES, HOME_Q};
    let scene = crate::sim::mjcf::panda_scene()?;
    let panda = PandaHandles::find(&scene)?;
    let mut data = scene.make_data();
    panda.set_state(&mut data, &HOME_Q, FINGER_MAX_OPENING_M)?;
    let frames = chain.fk(&HOME_Q)?;
    let m = scene.model();
    let mut spheres = Vec::new();
    for body in &BODIES[1..] {
        let is_finger = body.ends_with("_finger");
        let frame_name = if is_finger { "hand" } else { body };
        let frame = chain.frame_index(frame_name)?;
        let body_id = scene.id(ObjKind::Body, body)?;
        // The chain's frame and MuJoCo's body must agree, or the spheres would sit elsewhere.
        let mj = body_pose(&data, scene.id(ObjKind::Body, frame_name)?);
        let gap = (mj.translation.vector - frames[frame].translation.vector).norm()
            + mj.rotation.angle_to(&frames[frame].rotation);
        if gap > 1e-6 {
            return Err(Error::invalid(
                "planning chain",
                format!("its frame `{frame_name}` is {gap:.2e} off mjcf/panda.xml's body at the home pose"),
            ));
        }
        let to_frame = frames[frame].inverse();
        for g in (0..m.ffi().ngeom as usize).filter(|&g| m.geom_bodyid()[g] as usize == body_id) {
            let p = data.geom_xpos()[g];
            let r = Rotation3::from_matrix_unchecked(Matrix3::from_row_slice(&data.geom_xmat()[g]));
            let geom = to_frame
                * Pose::from_parts(
                    Translation3::new(p[0], p[1], p[2]),
                    UnitQuaternion::from_rotation_matrix(&r),
                );
            let size = m.geom_size()[g];
            let local: Vec<([f64; 3], f64)> = match m.geom_type()[g] {
                mjtGeom::mjGEOM_CAPSULE => {
                    let (radius, half) = (size[0], size[1]);
                    along(half, radius).into_iter().map(|z| ([0.0, 0.0, z], radius)).collect()
                }
                mjtGeom::mjGEOM_SPHERE => vec![([0.0; 3], size[0])],
                mjtGeom::mjGEOM_BOX => {
                    let radius = size.iter().copied().fold(f64::INFINITY, f64::min);
                    let axes: Vec<Vec<f64>> = size.iter().map(|&h| along(h - radius, radius)).collect();
                    let mut out = Vec::new();
                    for &x in &axes[0] {
                        for &y in &axes[1] {
                            for &z in &axes[2] {
                                out.push(([x, y, z], radius));
                            }
                        }
                    }
                    out
                }
                other => {
                    return Err(Error::invalid(
                        format!("collision geom {g} of body `{body}` in mjcf/panda.xml"),
                        format!(
                            "has type {other:?}; the planner's sphere model covers capsules, spheres and boxes"
                        ),
                    ));
                }
            };
            for (c, radius) in local {
                let centre = geom * nalgebra::Point3::from(c);
                spheres.push(crate::robot::Sphere {
                    frame,
                    centre: [centre.x, centre.y, centre.z],
                    radius,
                    finger: is_finger,
                    body: body.to_string(),
                });
            }
        }
    }
    Ok(spheres)
}

/// Points from `-half` to `half` at most `spacing` apart (one point, 0, when `half <= 0`).
fn along(half: f64, spacing: f64) -> Vec<f64> {
    if half <= 1e-12 {
        return vec![0.0];
    }
    let count = (2.0 * half / spacing).ceil() as usize + 1;
    (0..count).map(|i| -half + 2.0 * half * i as f64 / (count - 1) as f64).collect()
}
