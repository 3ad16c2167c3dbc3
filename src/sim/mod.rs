//! MuJoCo: the library at run time, scenes loaded from MJCF ([`scene`]), the toolkit's models as
//! scenes and their MJCF edited ([`mjcf`]), the Panda inside a scene ([`arm`]), the hand's contact model ([`hand`]), executing a
//! planned trajectory ([`execute`]), the real-system protocol's table and its settled objects
//! ([`table`]), the URDF written from the MJCF ([`urdf_export`]), and the
//! built-in self-test.
//!
//! Every entry point that touches MuJoCo goes through [`runtime::ensure`] first, which checks
//! the loaded library's version and routes MuJoCo's messages to `tracing` (MuJoCo would
//! otherwise write them to `MUJOCO_LOG.TXT` in the working directory).

pub mod arm;
pub mod execute;
pub mod hand;
pub mod mjcf;
pub mod runtime;
pub mod scene;
pub mod selftest;
pub mod table;
pub mod urdf_export;

pub use scene::Scene;
