//! Evaluation: rates with their intervals, the level-set optimiser that drives query poses
//! onto the field's zero set (Table I), reach-and-grasp trials (Table II), and the real-system
//! protocol's trials on a table seen by noisy cameras ([`realworld`]).

pub mod levelset;
pub mod reach;
pub mod realworld;
pub mod report;
pub mod show;
pub mod split;
pub mod stats;

pub use levelset::{LevelSetOptions, LevelSetPath, PathPoint, optimise_poses};
pub use reach::{FieldView, Method, ReachOptions, ReachTrial, ReachWorld, Sensing};
pub use report::{LevelSetReport, QueryResult, evaluate_level_set, field_slice};
pub use stats::{Rate, clopper_pearson_interval, difference_interval, wilson_interval};
