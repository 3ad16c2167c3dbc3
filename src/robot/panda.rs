//! Names, limits and configurations of the Franka Panda, and its models as shipped.

use crate::Result;
use crate::kinematics::SerialChain;

/// The arm's joints, base to wrist.
pub const ARM_JOINTS: [&str; 7] = ["joint1", "joint2", "joint3", "joint4", "joint5", "joint6", "joint7"];
/// The two finger joints (each 0..0.04 m; they move together).
pub const FINGER_JOINTS: [&str; 2] = ["finger_joint1", "finger_joint2"];
/// Bodies of the MJCF, base to fingers (URDF links of the same names).
pub const BODIES: [&str; 11] = [
    "link0",
    "link1",
    "link2",
    "link3",
    "link4",
    "link5",
    "link6",
    "link7",
    "hand",
    "left_finger",
    "right_finger",
];
/// The usual home configuration: hand 0.5545 m ahead, 0.6245 m up, pointing down.
/// Written with the 4 decimals every public Panda model uses (not pi/2, pi/4), so that its
/// published hand pose checks out.
#[allow(clippy::approx_constant)]
pub const HOME_Q: [f64; 7] = [0.0, 0.0, 0.0, -1.5708, 0.0, 1.5708, -0.7853];
/// The start configuration of the reach-and-grasp experiments (docs/protocol.md).
pub const PLANNING_START_Q: [f64; 7] = [0.0, -1.285, 0.0, -2.356, 0.0, 1.571, 0.785];
/// Velocity limits of the arm joints (rad/s).
pub const ARM_MAX_VELOCITY: [f64; 7] = [2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61];
/// Torque limits of the arm joints (N m).
pub const ARM_MAX_TORQUE: [f64; 7] = [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0];
/// Velocity limit of each finger (m/s).
pub const FINGER_MAX_VELOCITY: f64 = 0.2;
/// Continuous grasp force of each finger (N), as the MJCF's finger actuator applies it.
pub const FINGER_FORCE_N: f64 = 70.0;
/// Largest opening of each finger (m): the jaw opens to twice this.
pub const FINGER_MAX_OPENING_M: f64 = 0.04;
/// The tool centre point's offset along the hand's z (m).
pub const TCP_OFFSET_M: f64 = 0.1034;

/// The Panda's MJCF, as shipped in mjcf/panda.xml.
pub const PANDA_MJCF: &str = include_str!("../../mjcf/panda.xml");
/// The floating Panda hand for grasp trials, as shipped in mjcf/hand.xml.
pub const HAND_MJCF: &str = include_str!("../../mjcf/hand.xml");
/// The Panda's URDF, as shipped in urdf/panda.urdf (generated from the MJCF).
pub const PANDA_URDF: &str = include_str!("../../urdf/panda.urdf");

/// Entry points to the robot's models.
#[derive(Debug, Clone, Copy)]
pub struct Panda;

impl Panda {
    /// The arm's kinematic chain from `link0` to the `tcp` frame, from the shipped URDF.
    /// Frames: link0..link7, hand, tcp.
    pub fn chain() -> Result<SerialChain> {
        SerialChain::from_urdf_str(PANDA_URDF, "link0", "tcp", "urdf/panda.urdf")
    }

    /// The arm's chain from `link0` to the `hand` frame (the flange, turned -45 deg about z):
    /// the frame the field's poses are in, and the planner's chain. Frames: link0..link7, hand.
    pub fn hand_chain() -> Result<SerialChain> {
        SerialChain::from_urdf_str(PANDA_URDF, "link0", "hand", "urdf/panda.urdf")
    }
}
