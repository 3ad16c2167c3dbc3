//! Training data: labelled query poses (the per-control-point distance to the closest positive
//! grasp), the positives themselves, held-out evaluation queries and partial point clouds.
//!
//! The stages: [`labels`] (the nearest-grasp search) and [`views`] (training clouds) ->
//! [`training_set`] (sharded Parquet with a manifest, resumable).

pub mod labels;
pub mod training_set;
pub mod views;

pub use labels::{GraspSet, Label, Search};
pub use training_set::{NearGrasps, TrainingSet, TrainingSetManifest, TrainingSetOptions, split_validation};
pub use views::{View, ViewOptions, render_views};
