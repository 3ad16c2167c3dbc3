//! Pure geometry on nalgebra: poses, random rotations and positions, the grasp metric, the
//! field interface its optimisers share ([`PoseField`]) and their scalar Adam ([`optim`]).
//!
//! One pose type everywhere: [`Pose`] (`nalgebra::Isometry3<f64>`), a rigid transform that
//! maps points of a child frame into its parent (`p_parent = pose * p_child`). Quaternions in
//! arrays are **w-first** `(w, x, y, z)`, as MuJoCo writes them.

pub mod field;
pub mod grasp;
pub mod grid;
pub mod normals;
pub mod optim;
pub mod pose;
pub mod random;

pub use field::{NearestGraspField, PoseField};
pub use grasp::{CONTROL_POINTS_M, control_point_distances, flip_about_approach, grasp_distance};
pub use pose::Pose;
