//! The Franka Panda as data: names, limits, standard configurations, the shipped model texts
//! (mjcf/panda.xml, mjcf/hand.xml, urdf/panda.urdf) and its kinematic chains. Pure: loading the
//! models into MuJoCo, editing their MJCF and exporting the URDF are in [`crate::sim`]
//! (`sim::mjcf`, `sim::urdf_export`).
//!
//! mjcf/panda.xml is the model written from docs/protocol.md; urdf/panda.urdf is generated from it
//! by `sim::urdf_export` (`ngdf robot --export-urdf`) and a test keeps the two identical.

pub mod panda;
pub mod types;

pub use panda::{ARM_JOINTS, HOME_Q, PLANNING_START_Q, Panda};
pub use types::{ARM_DOF, ArmConfig, Sphere};
