//! Perception: simulated depth cameras and the partial point clouds a robot sees; a
//! time-of-flight noise model, whole scenes rendered through it, and the segmentation of the
//! object's cloud out of a scene's (the real-system protocol).

pub mod camera;
pub mod cloud;
pub mod free_space;
pub mod noise;
pub mod scene;
pub mod segment;

pub use camera::{
    Camera, DepthImage, Intrinsics, default_rig, fuse, fused_cloud, planning_rig, render_depth, render_rig,
};
pub use cloud::farthest_point_sample;
pub use free_space::FreeSpace;
pub use noise::DepthNoise;
pub use scene::{SceneItem, SceneShape, SceneView, render_rig_scene, render_scene};
pub use segment::{Plane, SegmentFailure, SegmentOptions, Segmentation, segment_object};
