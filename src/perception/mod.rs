//! Perception: simulated depth cameras and the partial point clouds a robot sees.

pub mod camera;
pub mod cloud;

pub use camera::{
    Camera, DepthImage, Intrinsics, default_rig, fuse, fused_cloud, planning_rig, render_depth, render_rig,
};
pub use cloud::farthest_point_sample;
