//! The open Panda hand as collision boxes (pure geometry, parry3d): candidates whose open hand
//! would cut into the object's convex parts are rejected before any simulation.
//!
//! The boxes are mjcf/hand.xml's geoms with both fingers open 0.04 m, in the hand frame; a test
//! checks them against MuJoCo's compiled model.

use nalgebra::{Point3, Vector3};
use parry3d::bounding_volume::{Aabb, BoundingVolume};
use parry3d::query::intersection_test;
use parry3d::shape::{ConvexPolyhedron, Cuboid, TriMesh as ParryMesh};

use crate::geometry::Pose;
use crate::objects::asset::ObjectAsset;
use crate::objects::decompose::part_polyhedron;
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

/// An object prepared for hand-collision and contact queries: its convex parts (what MuJoCo
/// collides, so a candidate clear of them starts its trial without contact) and its mesh (whose
/// normals the filter reads).
pub struct HandCollider {
    mesh: ParryMesh,
    normals: Vec<Vector3<f64>>,
    parts: Vec<(ConvexPolyhedron, Aabb)>,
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
    /// Prepares an object (object frame).
    pub fn new(asset: &ObjectAsset) -> Result<Self> {
        let mesh = &asset.mesh;
        let parry = mesh.to_parry()?;
        if parry.num_triangles() != mesh.triangles.len() {
            return Err(Error::invalid(
                "object mesh",
                "parry3d changed its triangles; repair the mesh first",
            ));
        }
        let parts = asset
            .parts
            .iter()
            .enumerate()
            .map(|(i, part)| {
                let hull = part_polyhedron(part).ok_or_else(|| {
                    Error::invalid(
                        format!("convex part {i} of {}", asset.manifest.name),
                        "is not a convex polyhedron to parry3d (flat, empty or with a T-junction in single \
                         precision); rebuild the object",
                    )
                })?;
                let aabb = hull.local_aabb();
                Ok((hull, aabb))
            })
            .collect::<Result<_>>()?;
        Ok(HandCollider { mesh: parry, normals: mesh.triangle_normals(), parts })
    }

    /// The mesh in parry3d's form.
    pub fn mesh(&self) -> &ParryMesh {
        &self.mesh
    }

    /// The outward normal of triangle `i`.
    pub fn normal(&self, i: usize) -> Vector3<f64> {
        self.normals[i]
    }

    /// Whether the open hand at `grasp` (hand pose, object frame) overlaps any convex part of
    /// the object (crossing it or inside it: convex tests are solid).
    pub fn open_hand_collides(&self, grasp: &Pose) -> bool {
        self.open_hand_within(grasp, 0.0)
    }

    /// Whether the open hand at `grasp`, every box grown by `margin_m` on each side, overlaps
    /// the object: `true` when some shift of the hand by up to `margin_m` along each of its axes
    /// would make it collide (0: [`Self::open_hand_collides`]).
    pub fn open_hand_within(&self, grasp: &Pose, margin_m: f64) -> bool {
        let identity = parry3d::math::Pose::IDENTITY;
        OPEN_HAND.iter().any(|b| {
            let centre = grasp * Point3::from(b.centre_m);
            let box_pose = parry_pose(&Pose::from_parts(centre.coords.into(), grasp.rotation));
            let h = |i: usize| (b.half_m[i] + margin_m) as f32;
            let half = parry3d::math::Vector::new(h(0), h(1), h(2));
            let cuboid = Cuboid::new(half);
            let box_aabb = cuboid.aabb(&box_pose);
            self.parts.iter().any(|(hull, aabb)| {
                aabb.intersects(&box_aabb)
                    && intersection_test(&identity, hull, &box_pose, &cuboid).map_or(true, |i| i.intersecting)
            })
        })
    }
}
