//! The interface between a grasp distance field and its optimisers: [`PoseField`] gives the
//! mean control-point distance of raw 7-number poses and its gradient. The trained field
//! implements it (in `model::field`), the planner and the level-set optimiser consume it, and
//! [`NearestGraspField`] is an analytic one with a known zero set, for testing optimisers.

use crate::Result;
use crate::geometry::Pose;
use crate::geometry::grasp::grasp_distance;
use crate::geometry::pose;

/// Something that gives distances and their pose gradients for raw 7-number poses (position,
/// quaternion w x y z, normalised by the caller): the trained field, or an analytic one.
pub trait PoseField {
    /// Per pose: the mean predicted distance and its gradient with respect to the 7 numbers.
    fn mean_distance_and_gradient(&self, poses: &[[f64; 7]]) -> Result<Vec<(f64, [f64; 7])>>;
}

/// An analytic field with a known zero set: the mean control-point distance to the nearest of
/// a few grasps (and their flips), its gradient by central differences. For testing optimisers.
#[derive(Debug, Clone)]
pub struct NearestGraspField {
    /// The grasps whose poses are the zero set (world frame).
    pub grasps: Vec<Pose>,
}

impl NearestGraspField {
    fn value(&self, p: &[f64; 7]) -> Result<f64> {
        let pose = pose::from_raw(p)?;
        Ok(self
            .grasps
            .iter()
            .flat_map(|g| [*g, crate::geometry::grasp::flip_about_approach(g)])
            .map(|g| grasp_distance(&pose, &g))
            .fold(f64::INFINITY, f64::min))
    }
}

impl PoseField for NearestGraspField {
    fn mean_distance_and_gradient(&self, poses: &[[f64; 7]]) -> Result<Vec<(f64, [f64; 7])>> {
        poses
            .iter()
            .map(|p| {
                let v = self.value(p)?;
                let mut g = [0.0; 7];
                for i in 0..7 {
                    let h = 1e-6;
                    let (mut up, mut down) = (*p, *p);
                    up[i] += h;
                    down[i] -= h;
                    g[i] = (self.value(&up)? - self.value(&down)?) / (2.0 * h);
                }
                Ok((v, g))
            })
            .collect()
    }
}
