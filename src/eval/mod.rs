//! Evaluation: rates with Wilson intervals, and the level-set optimiser that drives query poses
//! onto the field's zero set.

pub mod levelset;
pub mod report;
pub mod stats;

pub use levelset::{LevelSetOptions, LevelSetPath, NearestGraspField, PoseField, optimise_poses};
pub use report::{LevelSetReport, QueryResult, evaluate_level_set};
pub use stats::{Rate, wilson_interval};
