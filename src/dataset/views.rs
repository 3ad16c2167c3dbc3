//! Point clouds for training: the object turned to random orientations about its centroid and
//! seen by one camera of the default rig each time (and, where asked, by all four cameras of
//! the reach-and-grasp rig fused, as a trial sees it), as partial, noisy, farthest-point-sampled
//! clouds, stored with the object pose that produced them.

use nalgebra::{Point3, Translation3};
use rand::Rng;

use crate::geometry::Pose;
use crate::geometry::random::uniform_rotation;
use crate::objects::TriMesh;
use crate::perception::camera::PLANNING_CENTRE_M;
use crate::perception::camera::back_project;
use crate::perception::scene::EDGE_FILTER_M;
use crate::perception::segment::isolate_rendered;
use crate::perception::{
    DepthNoise, SceneItem, SceneShape, SegmentOptions, default_rig, farthest_point_sample, fused_cloud,
    planning_rig, render_depth,
};
use crate::sim::table::StableClass;
use crate::{Error, Result};

/// One training view.
#[derive(Debug, Clone, PartialEq)]
pub struct View {
    /// The object's pose in the world (object frame to world) when it was seen.
    pub object_pose: Pose,
    /// Which camera of the default rig saw it; [`FUSED`] for a view fused from every camera
    /// of the reach-and-grasp rig.
    pub camera: usize,
    /// The cloud, world frame (m).
    pub points: Vec<Point3<f64>>,
}

/// Settings of [`render_views`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ViewOptions {
    /// Single-camera views to make.
    pub views: usize,
    /// Points kept per view.
    pub points: usize,
    /// Depth noise, standard deviation (m).
    pub noise_m: f64,
    /// Views after those, each the four cameras of the reach-and-grasp rig
    /// ([`crate::perception::planning_rig`]) fused: the cloud a trial gives a shape-conditioned
    /// field. None by default (absent from older specs, whose keys it leaves unchanged).
    #[serde(default, skip_serializing_if = "crate::io::is_zero")]
    pub fused_views: usize,
    /// Fused views after those of the object resting as on a table, the cloud a table trial
    /// gives: turned into one of the classes of pose objects rest in (upright, on its side,
    /// upside down: [`StableClass::placement`], drawn uniformly, at a random turn about the
    /// vertical), seen by the four cameras from above as before, and its points less than
    /// [`RESTING_CUT_M`] above its lowest point dropped, as the table's removal drops them. None
    /// by default (absent from older specs, whose keys it leaves unchanged).
    #[serde(default, skip_serializing_if = "crate::io::is_zero")]
    pub resting_views: usize,
    /// Fused views after those through the cameras of a noisy trial ([`tof_view`]): the
    /// time-of-flight noise model ([`DepthNoise::azure_kinect`]), the jump-edge filter and the
    /// isolation of the object from what the cameras saw, the cloud a shape-conditioned field
    /// meets in Table II's noisy trials. `noise_m` does not apply to them. None by default
    /// (absent from older specs, whose keys it leaves unchanged).
    #[serde(default, skip_serializing_if = "crate::io::is_zero")]
    pub tof_views: usize,
}

/// How many orientations a [`tof_view`] tries before it is an error: a view whose noisy cloud
/// the isolation cannot make one object of is drawn again, as a camera would be asked for
/// another frame.
pub const TOF_VIEW_TRIES: usize = 8;

/// How far above its lowest point a resting view's cloud is cut: the band the real-system
/// protocol's segmentation removes with the table ([`crate::perception::segment::ABOVE_PLANE_M`]).
pub const RESTING_CUT_M: f64 = crate::perception::segment::ABOVE_PLANE_M;

/// [`View::camera`] of a fused view.
pub const FUSED: usize = usize::MAX;

impl Default for ViewOptions {
    fn default() -> Self {
        ViewOptions { views: 8, points: 1500, noise_m: 0.001, fused_views: 0, resting_views: 0, tof_views: 0 }
    }
}

impl ViewOptions {
    /// Views in all: single, fused, resting and time-of-flight.
    pub fn total(&self) -> usize {
        self.views + self.fused_views + self.resting_views + self.tof_views
    }
}

/// `opts.views` single-camera views of `mesh` (object frame), then `opts.fused_views` fused ones,
/// the rigs centred on the world origin, the object's centroid placed there in a random
/// orientation each time. Deterministic for a seed; the single views do not depend on the fused.
pub fn render_views(mesh: &TriMesh, opts: &ViewOptions, seed: u64) -> Result<Vec<View>> {
    if opts.points == 0 {
        return Err(Error::invalid("points per view", "must be at least 1"));
    }
    let centroid = mesh.volume_centroid().ok_or_else(|| Error::invalid("object mesh", "has no volume"))?;
    let parry = mesh.to_parry()?;
    let rig = default_rig(&Point3::origin())?;
    let mut rng = crate::geometry::random::stream_rng(seed, crate::geometry::random::Stream::Main);
    let planning =
        if opts.fused_views + opts.resting_views > 0 { Some(planning_rig(&Point3::origin())?) } else { None };
    let resting = opts.views + opts.fused_views;
    let tof = resting + opts.resting_views;
    let tof_scene = if opts.tof_views > 0 {
        Some((planning_rig(&Point3::from(PLANNING_CENTRE_M))?, std::sync::Arc::new(parry.clone())))
    } else {
        None
    };
    (0..opts.total())
        .map(|i| {
            if let Some((rig, shared)) = tof_scene.as_ref().filter(|_| i >= tof) {
                return tof_view(rig, shared, &centroid, opts.points, &mut rng).map_err(|e| {
                    Error::invalid(format!("training view {i} (time-of-flight)"), e.to_string())
                });
            }
            let rot = if i >= resting {
                let class = StableClass::ALL[rng.random_range(0..StableClass::ALL.len())];
                class.placement(rng.random::<f64>(), rng.random::<f64>())
            } else {
                uniform_rotation(&mut rng)
            };
            let object_pose = Pose::from_parts(Translation3::from(-(rot * centroid.coords)), rot);
            let (camera, cloud, seen_by) = match &planning {
                Some(planning) if i >= opts.views => {
                    let mut cloud =
                        fused_cloud(planning, &parry, &object_pose, 3.0, Some((opts.noise_m, &mut rng)))?;
                    if i >= resting {
                        let floor =
                            mesh.vertices.iter().map(|v| (object_pose * v).z).fold(f64::INFINITY, f64::min);
                        cloud.retain(|p| p.z >= floor + RESTING_CUT_M);
                    }
                    let seen_by = if i >= resting {
                        "the fused cameras, above the table's cut,"
                    } else {
                        "the fused cameras"
                    };
                    (FUSED, cloud, seen_by)
                }
                _ => {
                    let camera = rng.random_range(0..rig.len());
                    let mut image = render_depth(&rig[camera], &parry, &object_pose, 3.0);
                    image.add_noise(opts.noise_m, &mut rng)?;
                    (camera, back_project(&rig[camera], &image), "the camera")
                }
            };
            if cloud.is_empty() {
                return Err(Error::invalid("training view", format!("{seen_by} saw nothing of the object")));
            }
            let start = rng.random_range(0..cloud.len());
            let points = farthest_point_sample(&cloud, opts.points.min(cloud.len()), start)?;
            Ok(View { object_pose, camera, points })
        })
        .collect()
}

/// One fused view of the object (centroid `centroid` in its frame) through `rig`, the
/// reach-and-grasp cameras looking at [`PLANNING_CENTRE_M`], as a noisy Table II trial sees it:
/// the object turned to a random orientation with its centroid there, the scene rendered through
/// the time-of-flight noise model ([`DepthNoise::azure_kinect`], whose axial noise grows with
/// the depth, so the rig stands where a trial's does), each image's jump edges removed
/// ([`EDGE_FILTER_M`]), the fused cloud isolated ([`crate::perception::segment::isolate_object`] with the default settings),
/// farthest-point sampled to `points`, then moved back so that the centroid is at the origin, as
/// every other view's is. An orientation the isolation fails on is drawn again, up to
/// [`TOF_VIEW_TRIES`] times.
pub fn tof_view(
    rig: &[crate::perception::Camera],
    mesh: &std::sync::Arc<parry3d::shape::TriMesh>,
    centroid: &Point3<f64>,
    points: usize,
    rng: &mut impl Rng,
) -> Result<View> {
    let centre = Point3::from(PLANNING_CENTRE_M);
    let mut why = String::new();
    for _ in 0..TOF_VIEW_TRIES {
        let rot = uniform_rotation(rng);
        let at =
            |c: &Point3<f64>| Pose::from_parts(Translation3::from(c.coords - rot * centroid.coords), rot);
        let items =
            [SceneItem { name: "object".into(), shape: SceneShape::Mesh(mesh.clone()), pose: at(&centre) }];
        let noise = DepthNoise::azure_kinect();
        match isolate_rendered(rig, &items, 3.0, &noise, EDGE_FILTER_M, &SegmentOptions::default(), rng)? {
            Ok(isolated) => {
                let start = rng.random_range(0..isolated.object.len());
                let sampled =
                    farthest_point_sample(&isolated.object, points.min(isolated.object.len()), start)?;
                let points = sampled.iter().map(|p| Point3::from(p - centre.coords)).collect();
                return Ok(View { object_pose: at(&Point3::origin()), camera: FUSED, points });
            }
            Err(failure) => why = failure.to_string(),
        }
    }
    Err(Error::invalid(
        "time-of-flight view",
        format!("the object could not be isolated in {TOF_VIEW_TRIES} orientations (last: {why})"),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fused_views_follow_the_single_ones_unchanged_and_see_the_object_from_every_side() {
        let mesh = TriMesh::cuboid([0.03, 0.04, 0.05]);
        let single = ViewOptions { views: 3, points: 400, noise_m: 0.0, ..ViewOptions::default() };
        let both = ViewOptions { fused_views: 2, ..single };
        let a = render_views(&mesh, &single, 4).unwrap();
        let b = render_views(&mesh, &both, 4).unwrap();
        assert_eq!(b.len(), both.total());
        assert_eq!(&b[..3], &a[..], "the single views do not depend on the fused ones");
        let centroid = mesh.volume_centroid().unwrap();
        // The offset of a cloud's mean from the object's centroid (both in the world frame): a
        // single camera sees one side, so its mean leans towards it; four cameras round it see
        // them all.
        let lean = |v: &View| {
            let mean =
                v.points.iter().map(|p| p.coords).sum::<nalgebra::Vector3<f64>>() / v.points.len() as f64;
            (mean - (v.object_pose * centroid).coords).norm()
        };
        let single_lean = a.iter().map(lean).sum::<f64>() / a.len() as f64;
        for v in &b[3..] {
            assert_eq!(v.camera, FUSED);
            assert!(v.points.len() == 400, "{} points", v.points.len());
            // On the surface of the box (noise 0): some coordinate at its half-extent.
            for p in &v.points {
                let local = v.object_pose.inverse() * p;
                let on_face =
                    [0.03, 0.04, 0.05].iter().enumerate().any(|(i, h)| (local[i].abs() - h).abs() < 1e-3);
                assert!(on_face, "{local:?} is not on the box");
            }
            assert!(
                lean(v) < 0.5 * single_lean,
                "fused mean off by {} m, single views by {single_lean}",
                lean(v)
            );
        }
        // Resting views follow unchanged views; each object stands up, lies or stands on its
        // head with its +z vertical or level, and its cloud starts the table's cut above its
        // lowest point.
        let resting = ViewOptions { resting_views: 6, ..both };
        let c = render_views(&mesh, &resting, 4).unwrap();
        assert_eq!(c.len(), resting.total());
        assert!(c[..5] == b[..], "the single and fused views do not depend on the resting ones");
        let mut classes = std::collections::BTreeSet::new();
        for v in &c[5..] {
            let up = v.object_pose.rotation * nalgebra::Vector3::z();
            assert!((up.z.abs() - 1.0).abs() < 1e-9 || up.z.abs() < 1e-9, "object up {up:?}");
            classes.insert(StableClass::of(&v.object_pose).label());
            let floor = mesh.vertices.iter().map(|p| (v.object_pose * p).z).fold(f64::INFINITY, f64::min);
            let lowest = v.points.iter().map(|p| p.z).fold(f64::INFINITY, f64::min);
            assert!(lowest >= floor + RESTING_CUT_M, "a point {} m above the floor", lowest - floor);
            assert!(lowest < floor + RESTING_CUT_M + 0.01, "the cloud starts {} m up", lowest - floor);
        }
        assert!(classes.len() >= 2, "six resting views took only {classes:?}");
    }

    #[test]
    fn time_of_flight_views_follow_the_others_unchanged_and_lie_on_the_object_within_the_noise() {
        let mesh = TriMesh::cuboid([0.03, 0.04, 0.05]);
        let before =
            ViewOptions { views: 2, points: 300, noise_m: 0.0, fused_views: 1, ..ViewOptions::default() };
        let with = ViewOptions { tof_views: 3, ..before };
        let a = render_views(&mesh, &before, 9).unwrap();
        let b = render_views(&mesh, &with, 9).unwrap();
        assert_eq!(b.len(), with.total());
        assert!(b[..3] == a[..], "the earlier views do not depend on the time-of-flight ones");
        let half = [0.03, 0.04, 0.05];
        // A point's distance from the box's surface (its local frame).
        let off_box = |l: &Point3<f64>| {
            let out = nalgebra::Vector3::from_fn(|i, _| (l[i].abs() - half[i]).max(0.0));
            if out.norm() > 0.0 {
                out.norm()
            } else {
                (0..3).map(|i| half[i] - l[i].abs()).fold(f64::INFINITY, f64::min)
            }
        };
        for v in &b[3..] {
            assert_eq!(v.camera, FUSED);
            assert_eq!(v.points.len(), 300);
            // The centroid at the origin, as every view's is.
            assert!((v.object_pose * mesh.volume_centroid().unwrap()).coords.norm() < 1e-9);
            // Each point near the box's surface: the noise model's axial noise at 0.9 m is a
            // few millimetres, the calibration error and what the jump-edge filter leaves add
            // some; a point on the wrong side of the cloud (a failed isolation, a frame off by
            // the rig's centre) would be centimetres off.
            let dist: Vec<f64> = v.points.iter().map(|p| off_box(&(v.object_pose.inverse() * p))).collect();
            let near = dist.iter().filter(|d| **d < 0.008).count();
            assert!(near as f64 >= 0.95 * dist.len() as f64, "{near} of {} points within 8 mm", dist.len());
            assert!(
                dist.iter().all(|d| *d < 0.05),
                "a point {:?} m off",
                dist.iter().cloned().fold(0.0, f64::max)
            );
        }
        // Noisy: two draws of the same object differ by more than the noise-free views would.
        assert_ne!(b[3].points, b[4].points);
    }
}
