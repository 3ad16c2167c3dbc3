//! Where the closing fingers first touch the object, and the paper's filter on it: the cosine
//! between the mesh normals at the two finger contacts. Opposed normals (cosine near -1) make
//! a stable pinch; the paper keeps positives with cosine <= -0.98.

use nalgebra::{Point3, Vector3};
use parry3d::query::{Ray, RayCast};

use super::hand::{HandCollider, PAD_CENTRE_Z_M};
use crate::geometry::Pose;
use crate::objects::mesh::parry_vector;
use crate::robot::panda::FINGER_MAX_OPENING_M;

/// The paper's threshold: positives whose contact cosine is above it are filtered out.
pub const FILTER_MAX_COSINE: f64 = -0.98;

/// The two finger contacts of a grasp: where each pad, closing from fully open along the hand's
/// y axis through its centre, first meets the mesh (object frame), with the outward normals.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FingerContacts {
    /// Contact of the +y (left) pad and the mesh normal there.
    pub left: (Point3<f64>, Vector3<f64>),
    /// Contact of the -y (right) pad and the mesh normal there.
    pub right: (Point3<f64>, Vector3<f64>),
}

impl FingerContacts {
    /// Cosine between the two contact normals.
    pub fn cosine(&self) -> f64 {
        self.left.1.dot(&self.right.1)
    }
}

/// The finger contacts of `grasp` (hand pose, object frame); `None` when a pad would close on
/// nothing.
pub fn finger_contacts(collider: &HandCollider, grasp: &Pose) -> Option<FingerContacts> {
    let jaw = 2.0 * FINGER_MAX_OPENING_M;
    let cast = |side: f64| {
        let start = grasp * Point3::new(0.0, side * FINGER_MAX_OPENING_M, PAD_CENTRE_Z_M);
        let dir = grasp.rotation * Vector3::new(0.0, -side, 0.0);
        let ray = Ray::new(parry_vector(&start), parry_vector(&Point3::from(dir)));
        let hit = collider.mesh().cast_local_ray_and_get_normal(&ray, jaw as f32, false)?;
        Some((start + dir * hit.time_of_impact as f64, collider.normal(hit.subshape as usize)))
    };
    Some(FingerContacts { left: cast(1.0)?, right: cast(-1.0)? })
}

/// Whether a grasp with this outcome and contact cosine is a positive after the filter.
pub fn passes_filter(success: bool, cosine: Option<f64>) -> bool {
    success && cosine.is_some_and(|c| c <= FILTER_MAX_COSINE)
}
