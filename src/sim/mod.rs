//! MuJoCo: the library at run time, scenes loaded from MJCF, and the built-in self-test.
//!
//! Every entry point that touches MuJoCo goes through [`runtime::ensure`] first, which checks
//! the loaded library's version and routes MuJoCo's messages to `tracing` (MuJoCo would
//! otherwise write them to `MUJOCO_LOG.TXT` in the working directory).

pub mod execute;
pub mod panda;
pub mod runtime;
pub mod scene;
pub mod selftest;

pub use scene::Scene;
