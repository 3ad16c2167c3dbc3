//! The Franka Panda: its MJCF and URDF models, names, limits and standard configurations.
//!
//! mjcf/panda.xml is the model written from PROTOCOL.md; urdf/panda.urdf is generated from it
//! by [`urdf_export`] (`ngdf robot --export-urdf`) and a test keeps the two identical.

pub mod panda;
pub mod urdf_export;

pub use panda::{ARM_JOINTS, HOME_Q, PLANNING_START_Q, Panda};
