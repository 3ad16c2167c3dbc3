//! Serial-chain kinematics, pure and thread-safe: a chain loaded from URDF (urdf-rs), forward
//! kinematics of every link, the geometric Jacobian at the tip, and inverse kinematics.
//!
//! No MuJoCo here: the tests check this module against MuJoCo's kinematics of mjcf/panda.xml.

pub mod chain;
pub mod fk;
pub mod ik;

pub use chain::{ChainJoint, JointKind, SerialChain};
pub use fk::{FkWorkspace, JointAxis};
pub use ik::{IkOptions, IkSolution, solve_ik};
