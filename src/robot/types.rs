//! The arm's shared types, at the bottom of the layers so that the simulator, the planner and
//! the evaluation speak of the same joint vector and the same body spheres.

use serde::{Deserialize, Serialize};

/// Arm joints (the Panda's seven; the fingers are apart).
pub const ARM_DOF: usize = 7;

/// A joint configuration of the arm (rad), joint 1 first.
pub type ArmConfig = [f64; ARM_DOF];

/// A sphere fixed to one frame of the arm's chain: the arm's body as the planner's obstacle cost
/// and its collision checks see it ([`crate::sim::arm::collision_spheres`] reads them off the MJCF).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sphere {
    /// The chain frame it rides on.
    pub frame: usize,
    /// Its centre in that frame (m).
    pub centre: [f64; 3],
    /// Radius (m).
    pub radius: f64,
    /// Whether it covers a finger: finger spheres enter the cost only with
    /// `plan::ObstacleOptions::finger_cost`, and always count for collisions.
    pub finger: bool,
    /// The body it covers (for recordings and messages).
    pub body: String,
}
