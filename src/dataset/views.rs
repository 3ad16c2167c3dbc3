//! Point clouds for training: the object turned to random orientations about its centroid and
//! seen by one camera of the default rig each time, as partial, noisy, farthest-point-sampled
//! clouds, stored with the object pose that produced them.

use nalgebra::{Point3, Translation3};
use rand::Rng;

use crate::geometry::Pose;
use crate::geometry::random::uniform_rotation;
use crate::objects::TriMesh;
use crate::perception::camera::back_project;
use crate::perception::{default_rig, farthest_point_sample, render_depth};
use crate::{Error, Result};

/// One training view.
#[derive(Debug, Clone, PartialEq)]
pub struct View {
    /// The object's pose in the world (object frame to world) when it was seen.
    pub object_pose: Pose,
    /// Which camera of the default rig saw it.
    pub camera: usize,
    /// The cloud, world frame (m).
    pub points: Vec<Point3<f64>>,
}

/// Settings of [`render_views`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ViewOptions {
    /// Views to make.
    pub views: usize,
    /// Points kept per view.
    pub points: usize,
    /// Depth noise, standard deviation (m).
    pub noise_m: f64,
}

impl Default for ViewOptions {
    fn default() -> Self {
        ViewOptions { views: 8, points: 1500, noise_m: 0.001 }
    }
}

/// `opts.views` views of `mesh` (object frame), the rig centred on the world origin, the
/// object's centroid placed there in a random orientation each time. Deterministic for a seed.
pub fn render_views(mesh: &TriMesh, opts: &ViewOptions, seed: u64) -> Result<Vec<View>> {
    if opts.points == 0 {
        return Err(Error::invalid("points per view", "must be at least 1"));
    }
    let centroid = mesh.volume_centroid().ok_or_else(|| Error::invalid("object mesh", "has no volume"))?;
    let parry = mesh.to_parry()?;
    let rig = default_rig(&Point3::origin())?;
    let mut rng = crate::geometry::random::stream_rng(seed, crate::geometry::random::Stream::Main);
    (0..opts.views)
        .map(|_| {
            let rot = uniform_rotation(&mut rng);
            let object_pose = Pose::from_parts(Translation3::from(-(rot * centroid.coords)), rot);
            let camera = rng.random_range(0..rig.len());
            let mut image = render_depth(&rig[camera], &parry, &object_pose, 3.0);
            image.add_noise(opts.noise_m, &mut rng)?;
            let cloud = back_project(&rig[camera], &image);
            if cloud.is_empty() {
                return Err(Error::invalid("training view", "the camera saw nothing of the object"));
            }
            let start = rng.random_range(0..cloud.len());
            let points = farthest_point_sample(&cloud, opts.points.min(cloud.len()), start)?;
            Ok(View { object_pose, camera, points })
        })
        .collect()
}
