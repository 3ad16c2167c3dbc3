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
