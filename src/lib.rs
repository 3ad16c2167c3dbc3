//! # ngdf: Neural Grasp Distance Fields in Rust
//!
//! Given a 6-D gripper pose and an object's point cloud, an NGDF predicts the distance from that
//! pose to the nearest valid grasp. This crate holds the whole pipeline, one module per stage,
//! listed here in the order data flows through them (each artifact a folder on disk: see [`io`]):
//!
//! - [`geometry`]: poses, random rotations, the seed tree, control points, the grasp distance (pure).
//! - [`kinematics`]: serial chains from URDF, FK, Jacobians, IK (pure).
//! - [`robot`]: the Franka Panda as data: names, limits, its model texts and chains (pure).
//! - [`sim`]: MuJoCo: scenes from MJCF, the Panda in a scene, executing a plan, the URDF export.
//! - [`objects`]: procedural bottles, bowls and mugs and imported meshes -> object assets.
//! - [`grasps`]: candidates, the MuJoCo shaking trial, the contact filter -> grasp tables.
//! - [`perception`]: depth cameras by ray casting, fused and farthest-point sampled clouds.
//! - [`dataset`]: labelled query poses, positives, evaluation queries, views -> training sets.
//! - [`model`]: the shape encoder and the NGDF in candle, training runs -> checkpoints; the field.
//! - [`eval`]: the level-set evaluation (Table I), reach-and-grasp trials (Table II), rates.
//! - [`plan`]: CHOMP with Adam and the field as goal cost, the goal-set baselines (pure).
//! - [`pipeline`]: the stages composed with a content-keyed cache (the demo, experiments).
//! - [`jobs`]: the data stages as shards of a plan for a cluster engine (local, Ray, Slurm), and
//!   their merge.
//! - [`log`]: Rerun recordings of every stage.
//! - [`io`]: the artifact convention (files, then a manifest with their hashes), the Parquet
//!   codec, atomic writes, folder locks.
//! - [`error`]: the error type: every failure names its input and the fault.
//!
//! The modules form layers, and a module uses only its own layer's and the ones below
//! ([`LAYERS`], bottom first; the suite's `layers` test fails on any arrow up or any circle):
//! L0 `error`, `geometry`, `io`, `kinematics`, `robot` (pure foundations and the arm's types);
//! L1 `sim`, `objects`, `perception`; L2 `grasps`, `dataset`; L3 `model`; L4 `plan`;
//! L5 `eval`, `pipeline`, `jobs`; L6 `log`, `cli`, `fuzzing` (the fuzz targets' bodies).
//!
//! Conventions used everywhere: SI units (metres, radians, seconds, kilograms); quaternions are
//! w-first `(w, x, y, z)`, as MuJoCo writes them.

pub mod dataset;
pub mod error;
pub mod eval;
#[doc(hidden)]
pub mod fuzzing;
pub mod geometry;
pub mod grasps;
pub mod io;
pub mod jobs;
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

/// The layers of the modules, bottom first: a module may use a module of its own layer or of
/// one below, never one above, and no two modules may use each other.
pub const LAYERS: [&[&str]; 7] = [
    &["error", "geometry", "io", "kinematics", "robot"],
    &["sim", "objects", "perception"],
    &["grasps", "dataset"],
    &["model"],
    &["plan"],
    &["eval", "pipeline", "jobs"],
    &["log", "cli", "fuzzing"],
];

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

/// Sends the toolkit's and MuJoCo's log lines to stderr at the level `NGDF_LOG` names (`warn`
/// when unset, so warnings are never dropped): what the `ngdf` binary and every experiment
/// program do first. A program of your own may call it once, or install its own subscriber.
pub fn init_logging() {
    let filter = tracing_subscriber::EnvFilter::try_from_env("NGDF_LOG")
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn"));
    tracing_subscriber::fmt().with_env_filter(filter).with_writer(std::io::stderr).init();
}
