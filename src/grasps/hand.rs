//! The open Panda hand as collision boxes (pure geometry, parry3d): candidates whose open hand
//! would cut into the object are rejected before any simulation.
//!
//! The boxes are mjcf/hand.xml's geoms with both fingers open 0.04 m, in the hand frame; a test
//! checks them against MuJoCo's compiled model.

use nalgebra::{Point3, Vector3};
use parry3d::query::{PointQuery, intersection_test};
use parry3d::shape::{Cuboid, TriMesh as ParryMesh, TriMeshFlags};

use crate::geometry::Pose;
use crate::objects::TriMesh;
use crate::objects::mesh::parry_vector;
use crate::{Error, Result};

/// One box of the open hand: its geom name, centre and half extents in the hand frame (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandBox {
    /// The MJCF geom it stands for.
    pub geom: &'static str,
    /// Centre, hand frame (m).
    pub centre_m: [f64; 3],
    /// Half extents along the hand axes (m).
    pub half_m: [f64; 3],
}

/// The open hand (fingers at 0.04 m each), hand frame.
pub const OPEN_HAND: [HandBox; 5] = [
    HandBox { geom: "hand_body", centre_m: [0.0, -0.002, 0.016], half_m: [0.0316, 0.102, 0.042] },
    HandBox { geom: "left_finger_body", centre_m: [0.0, 0.056, 0.0854], half_m: [0.0105, 0.008, 0.027] },
    HandBox { geom: "left_pad", centre_m: [0.0, 0.0476, 0.10315], half_m: [0.00875, 0.0076, 0.00925] },
    HandBox { geom: "right_finger_body", centre_m: [0.0, -0.056, 0.0854], half_m: [0.0105, 0.008, 0.027] },
    HandBox { geom: "right_pad", centre_m: [0.0, -0.0476, 0.10315], half_m: [0.00875, 0.0076, 0.00925] },
];

/// Height of the pads' centres above the hand origin, along the approach axis (m).
pub const PAD_CENTRE_Z_M: f64 = 0.10315;

/// An object's mesh prepared for hand-collision and contact queries.
pub struct HandCollider {
    mesh: ParryMesh,
    normals: Vec<Vector3<f64>>,
}

impl std::fmt::Debug for HandCollider {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("HandCollider").field("triangles", &self.normals.len()).finish()
    }
}

fn parry_pose(pose: &Pose) -> parry3d::math::Pose {
    let t = pose.translation.vector;
    let q = pose.rotation.quaternion();
    parry3d::math::Pose::from_parts(
        parry3d::math::Vector::new(t.x as f32, t.y as f32, t.z as f32),
        parry3d::math::Rotation::from_xyzw(q.i as f32, q.j as f32, q.k as f32, q.w as f32).normalize(),
    )
}

impl HandCollider {
    /// Prepares a closed mesh (object frame).
    pub fn new(mesh: &TriMesh) -> Result<Self> {
        let parry = mesh.to_parry_with(TriMeshFlags::ORIENTED)?;
        if parry.num_triangles() != mesh.triangles.len() {
            return Err(Error::invalid(
                "object mesh",
                "parry3d changed its triangles; repair the mesh first",
            ));
        }
        Ok(HandCollider { mesh: parry, normals: mesh.triangle_normals() })
    }

    /// The mesh in parry3d's form.
    pub fn mesh(&self) -> &ParryMesh {
        &self.mesh
    }

    /// The outward normal of triangle `i`.
    pub fn normal(&self, i: usize) -> Vector3<f64> {
        self.normals[i]
    }

    /// Whether the open hand at `grasp` (hand pose, object frame) overlaps the object: a box
    /// crossing the surface, or a box wholly inside.
    pub fn open_hand_collides(&self, grasp: &Pose) -> bool {
        let identity = parry3d::math::Pose::IDENTITY;
        OPEN_HAND.iter().any(|b| {
            let centre = grasp * Point3::from(b.centre_m);
            let box_pose = parry_pose(&Pose::from_parts(centre.coords.into(), grasp.rotation));
            let cuboid = Cuboid::new(parry3d::math::Vector::new(
                b.half_m[0] as f32,
                b.half_m[1] as f32,
                b.half_m[2] as f32,
            ));
            intersection_test(&identity, &self.mesh, &box_pose, &cuboid).map_or(true, |i| i.intersecting)
                || self.mesh.contains_local_point(parry_vector(&centre))
        })
    }
}
