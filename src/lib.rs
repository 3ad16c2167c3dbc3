//! # ngdf: Neural Grasp Distance Fields in Rust
//!
//! Given a 6-D gripper pose and an object's point cloud, an NGDF predicts the distance from that
//! pose to the nearest valid grasp. This crate holds the whole pipeline, one module per stage:
//!
//! - [`geometry`]: poses, random rotations, the control points and the grasp distance (pure).
//! - [`kinematics`]: serial chains from URDF, FK, Jacobians, IK (pure).
//! - [`objects`]: procedural bottles, bowls and mugs as watertight meshes.
//! - [`dataset`]: training sets: labelled query poses, positives, evaluation queries, clouds.
//! - [`eval`]: success rates with Wilson intervals, the level-set optimiser.
//! - [`grasps`]: grasp candidates, MuJoCo shaking trials, the contact-normal filter.
//! - [`pipeline`]: the stages composed with a content-keyed cache (for the demo and experiments).
//! - [`perception`]: depth cameras by ray casting, point clouds.
//! - [`plan`]: reach-and-grasp planning, CHOMP with Adam and the field as goal cost (pure).
//! - [`robot`]: the Franka Panda's models (mjcf/panda.xml, mjcf/hand.xml, urdf/panda.urdf).
//! - [`sim`]: MuJoCo, provisioned offline; loading scenes and stepping them.
//! - [`model`]: the field itself, in candle (for now, the choice of device).
//! - [`log`]: Rerun recordings.
//! - [`io`]: atomic file writes.
//!
//! Conventions used everywhere: SI units (metres, radians, seconds, kilograms); quaternions are
//! w-first `(w, x, y, z)`, as MuJoCo writes them.

pub mod dataset;
pub mod error;
pub mod eval;
pub mod geometry;
pub mod grasps;
pub mod io;
pub mod kinematics;
pub mod log;
pub mod model;
pub mod objects;
pub mod perception;
pub mod pipeline;
pub mod plan;
pub mod robot;
pub mod sim;

pub use error::{Error, Result};

/// Makes mimalloc the program's global allocator; the toolkit's binaries, tests and benches call
/// it at their root. candle allocates a fresh buffer for every tensor op, and glibc's allocator
/// hands megabyte buffers back to the kernel each time, so that page faults and page zeroing took
/// a third of a training step (measured with perf). The library itself leaves the choice to its
/// host: evcxr loads the toolkit as a dynamic library into a process with its own allocator, and
/// an allocator declared in the library crashed the kernel on the first free.
#[macro_export]
macro_rules! use_mimalloc {
    () => {
        #[global_allocator]
        static ALLOCATOR: $crate::mimalloc::MiMalloc = $crate::mimalloc::MiMalloc;
    };
}

#[doc(hidden)]
pub use mimalloc;

/// The toolkit's version, from Cargo.toml.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
