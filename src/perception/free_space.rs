//! What the cameras saw through: the free space of a set of depth images, by which a cloud's
//! collision grid gets an inside (space carving, as volumetric fusion does it).
//!
//! A point is seen free by a camera when it projects into its image in front of the depth that
//! pixel measured (by more than a tolerance that absorbs the depth noise): the ray went through
//! it to a surface further on. A point no camera saw free is hidden: inside the object, inside
//! the table, or in a shadow no camera sees into. A pixel without a depth (dropout, the jump-edge
//! filter, nothing in range) says nothing, so its rays carve nothing: the hidden side is the
//! conservative one. The planner's collision grid of the real-system protocol takes the hidden
//! points within the segmented cloud's bounds as the object's inside
//! ([`crate::objects::SdfGrid::from_points_with_inside`]); a cloud's clearance alone has no
//! inside, and a hand deep in the object looked clear in it.

use nalgebra::Point3;

use super::camera::{Camera, DepthImage, Intrinsics};
use super::scene::SceneView;
use crate::geometry::Pose;
use crate::{Error, Result};

/// The free space of a rig's views.
pub struct FreeSpace<'a> {
    /// Each camera: its intrinsics, world to its calibrated frame, its depth image.
    cameras: Vec<(Intrinsics, Pose, &'a DepthImage)>,
    tolerance_m: f64,
}

impl<'a> FreeSpace<'a> {
    /// The free space of `views` (each with its calibrated pose: the one the cloud was
    /// back-projected through) of the cameras of `rig`; a point counts as seen free only
    /// `tolerance_m` or more in front of a measured depth.
    pub fn new(rig: &[Camera], views: &'a [SceneView], tolerance_m: f64) -> Result<Self> {
        if rig.len() != views.len() {
            return Err(Error::invalid(
                "views for free space",
                format!("{} views of a rig of {} cameras", views.len(), rig.len()),
            ));
        }
        Error::within("free-space tolerance", tolerance_m, (0.0, 0.05), "m", "about the depth noise")?;
        let cameras = rig
            .iter()
            .zip(views)
            .map(|(c, v)| {
                let k = c.intrinsics;
                if v.image.width != k.width || v.image.height != k.height {
                    return Err(Error::invalid(
                        "view for free space",
                        format!(
                            "is {}x{}, its camera {}x{}",
                            v.image.width, v.image.height, k.width, k.height
                        ),
                    ));
                }
                Ok((k, v.calibrated_pose.inverse(), &v.image))
            })
            .collect::<Result<_>>()?;
        Ok(FreeSpace { cameras, tolerance_m })
    }

    /// Whether some camera saw through `p` (world frame).
    pub fn seen_free(&self, p: &Point3<f64>) -> bool {
        (0..self.cameras.len()).any(|c| self.seen_by(c, p) == Seen::Free)
    }

    /// The cameras that saw a surface in front of `p` (world frame) by more than the tolerance,
    /// and none saw through it: the number of views that put `p` behind what they measured
    /// (0 where some camera saw through it).
    pub fn behind_count(&self, p: &Point3<f64>) -> usize {
        let mut behind = 0;
        for c in 0..self.cameras.len() {
            match self.seen_by(c, p) {
                Seen::Free => return 0,
                Seen::Behind => behind += 1,
                Seen::Unknown => {}
            }
        }
        behind
    }

    /// What camera `c` measured at `p`'s pixel.
    fn seen_by(&self, c: usize, p: &Point3<f64>) -> Seen {
        let (k, world_to_cam, image) = &self.cameras[c];
        let q = world_to_cam * p;
        if q.z <= 0.0 {
            return Seen::Unknown;
        }
        let (u, v) = (k.fx * q.x / q.z + k.cx, k.fy * q.y / q.z + k.cy);
        if !(u >= 0.0 && v >= 0.0 && u < k.width as f64 && v < k.height as f64) {
            return Seen::Unknown;
        }
        let depth = image.depth[v as usize * k.width as usize + u as usize] as f64;
        if depth <= 0.0 {
            Seen::Unknown
        } else if q.z < depth - self.tolerance_m {
            Seen::Free
        } else if q.z > depth + self.tolerance_m {
            Seen::Behind
        } else {
            Seen::Unknown
        }
    }
}

/// What one camera's depth says of a point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Seen {
    /// The ray went through it to a surface further on.
    Free,
    /// A surface stood in front of it.
    Behind,
    /// Out of the image, no depth at its pixel, or within the tolerance of the depth.
    Unknown,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::perception::camera::look_at;
    use crate::perception::noise::DepthNoise;
    use crate::perception::scene::{SceneItem, SceneShape, render_scene};
    use nalgebra::Vector3;
    use rand::SeedableRng;

    /// A 10 cm cube on a table seen by four cameras around it: its centre and a point just
    /// under its top are hidden, points beside it and above it are seen free, and points in
    /// the table are hidden.
    #[test]
    fn four_cameras_see_around_a_cube_but_not_into_it() {
        let target = Point3::new(0.0, 0.0, 0.05);
        let rig: Vec<Camera> = (0..4)
            .map(|i| {
                let a = i as f64 * std::f64::consts::FRAC_PI_2 + 0.3;
                let eye = Point3::new(0.8 * a.cos(), 0.8 * a.sin(), 0.6);
                Camera {
                    intrinsics: Intrinsics::from_vertical_fov(160, 120, 0.8).unwrap(),
                    pose: look_at(&eye, &target, &Vector3::z()).unwrap(),
                }
            })
            .collect();
        let items = [
            SceneItem {
                name: "table".into(),
                shape: SceneShape::Cuboid([0.5, 0.5, 0.02]),
                pose: Pose::translation(0.0, 0.0, -0.02),
            },
            SceneItem {
                name: "cube".into(),
                shape: SceneShape::Cuboid([0.05, 0.05, 0.05]),
                pose: Pose::translation(0.0, 0.0, 0.05),
            },
        ];
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let views: Vec<SceneView> = rig
            .iter()
            .map(|c| render_scene(c, &items, 3.0, &DepthNoise::none(), &mut rng).unwrap())
            .collect();
        let free = FreeSpace::new(&rig, &views, 0.002).unwrap();
        for hidden in [[0.0, 0.0, 0.05], [0.02, -0.03, 0.09], [0.04, 0.04, 0.01], [0.2, 0.1, -0.01]] {
            assert!(!free.seen_free(&Point3::from(hidden)), "{hidden:?} is inside");
        }
        for seen in [[0.08, 0.0, 0.05], [0.0, -0.07, 0.02], [0.0, 0.0, 0.12], [0.2, 0.1, 0.01]] {
            assert!(free.seen_free(&Point3::from(seen)), "{seen:?} is outside");
            assert_eq!(free.behind_count(&Point3::from(seen)), 0, "{seen:?} was seen through");
        }
        // The cube's centre lies behind the cube's faces in all four views; a point just under
        // its top, behind the top face, in every view that sees the top.
        assert_eq!(free.behind_count(&Point3::new(0.0, 0.0, 0.05)), 4);
        assert_eq!(free.behind_count(&Point3::new(0.0, 0.0, 0.097)), 4);
        // A point out of every camera's image is behind nothing.
        assert_eq!(free.behind_count(&Point3::new(5.0, 5.0, 5.0)), 0);
        // A view of another size than its camera's is refused.
        let mut wrong = views.clone();
        wrong[1].image.width = 10;
        assert!(FreeSpace::new(&rig, &wrong, 0.002).is_err());
        assert!(FreeSpace::new(&rig[..3], &views, 0.002).is_err());
    }
}
