//! Pinhole depth cameras rendered by ray casting in pure Rust (parry3d's BVH): no GPU, no
//! OpenGL. Camera frame as OpenCV's: +z the optical axis, +x right, +y down the image.

use nalgebra::{Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use parry3d::query::{Ray, RayCast};
use rand::Rng;
use rand_distr::{Distribution, Normal};
use rayon::prelude::*;

use crate::geometry::Pose;
use crate::{Error, Result};

/// Pinhole intrinsics (pixels).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Intrinsics {
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// Focal length along x.
    pub fx: f64,
    /// Focal length along y.
    pub fy: f64,
    /// Principal point, x.
    pub cx: f64,
    /// Principal point, y.
    pub cy: f64,
}

impl Intrinsics {
    /// Square pixels and a centred principal point for a vertical field of view.
    pub fn from_vertical_fov(width: u32, height: u32, fov_rad: f64) -> Result<Self> {
        if width == 0 || height == 0 || !(fov_rad > 0.0 && fov_rad < std::f64::consts::PI) {
            return Err(Error::invalid(
                "camera intrinsics",
                format!("{width}x{height}, vertical fov {fov_rad} rad"),
            ));
        }
        let f = 0.5 * height as f64 / (0.5 * fov_rad).tan();
        Ok(Intrinsics { width, height, fx: f, fy: f, cx: 0.5 * width as f64, cy: 0.5 * height as f64 })
    }
}

/// A camera: intrinsics and its pose (camera frame to world).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Intrinsics.
    pub intrinsics: Intrinsics,
    /// Camera to world.
    pub pose: Pose,
}

/// The version of the camera convention (of [`look_at`]): 2 has the image's up along the world's
/// up; 1 (until December 2026) rolled every camera 180 deg about its axis, so its images were
/// upside down and its clouds came in the reverse pixel order. Cached training sets are keyed
/// on it.
pub const CAMERA_CONVENTION: u32 = 2;

/// A pose looking from `eye` at `target`, image "up" (-y of the camera frame) as close to `up`
/// as it can be: x = z x up points right of the view, y = z x x down the image.
pub fn look_at(eye: &Point3<f64>, target: &Point3<f64>, up: &Vector3<f64>) -> Result<Pose> {
    let z = (target - eye)
        .try_normalize(1e-12)
        .ok_or_else(|| Error::invalid("camera", "eye and target coincide"))?;
    let x = z
        .cross(up)
        .try_normalize(1e-9)
        .ok_or_else(|| Error::invalid("camera", "looks along its up vector"))?;
    let y = z.cross(&x);
    let r = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
    Ok(Pose::from_parts(Translation3::from(eye.coords), UnitQuaternion::from_rotation_matrix(&r)))
}

/// Cameras 0.9 m from `target` at each of `yaws_deg` (this module's convention: yaw 0 looks
/// from +x), looking down 34 deg at it, z up.
fn ring(target: &Point3<f64>, yaws_deg: &[f64], intrinsics: Intrinsics) -> Result<Vec<Camera>> {
    yaws_deg
        .iter()
        .map(|yaw_deg| {
            let (yaw, pitch) = (yaw_deg.to_radians(), 34f64.to_radians());
            let dir = Vector3::new(yaw.cos() * pitch.cos(), yaw.sin() * pitch.cos(), pitch.sin());
            let eye = target + dir * 0.9;
            Ok(Camera { intrinsics, pose: look_at(&eye, target, &Vector3::z())? })
        })
        .collect()
}

/// The default rig of docs/protocol.md: four 640x480 cameras (58 deg vertical field of view)
/// 0.9 m from `centre`, at yaw 45, 135, 225 and 315 deg, looking down 34 deg.
pub fn default_rig(centre: &Point3<f64>) -> Result<Vec<Camera>> {
    ring(centre, &[45.0, 135.0, 225.0, 315.0], Intrinsics::from_vertical_fov(640, 480, 58f64.to_radians())?)
}

/// The point the reach-and-grasp rig looks at in Table II's scene (robot base frame, m): where
/// the object's centroid floats (the original's `tgt_pos`, docs/planner.md 2). The segmentation's
/// default workspace ([`super::SegmentOptions`]) is the box around it.
pub const PLANNING_CENTRE_M: [f64; 3] = [0.5, 0.0, 0.5];

/// The original's reach-and-grasp cameras (docs/planner.md 2): four 640x480 cameras with
/// fx = fy = 450 px (56.1 deg vertical field of view), 0.9 m from a point 3.5 cm below
/// `centre`, looking down 34 deg, at PyBullet yaws 45, 225, 135 and 325 deg, which are 315, 135,
/// 45 and 235 deg in this module's convention (PyBullet's yaw is 90 deg off).
pub fn planning_rig(centre: &Point3<f64>) -> Result<Vec<Camera>> {
    let intrinsics = Intrinsics::from_vertical_fov(640, 480, 2.0 * (240.0f64 / 450.0).atan())?;
    ring(&(centre - Vector3::new(0.0, 0.0, 0.035)), &[315.0, 135.0, 45.0, 235.0], intrinsics)
}

/// A depth image: metres along the optical axis, 0 where the ray hit nothing.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthImage {
    /// Width (pixels).
    pub width: u32,
    /// Height (pixels).
    pub height: u32,
    /// Row-major depths (m).
    pub depth: Vec<f32>,
}

impl DepthImage {
    /// Adds zero-mean Gaussian noise of `sigma_m` to every valid pixel.
    pub fn add_noise<R: Rng + ?Sized>(&mut self, sigma_m: f64, rng: &mut R) -> Result<()> {
        Error::within(
            "depth noise's standard deviation",
            sigma_m,
            (0.0, MAX_DEPTH_NOISE_M),
            "m",
            "a depth camera's noise is millimetres",
        )?;
        let normal = Normal::new(0.0, sigma_m as f32)
            .map_err(|e| Error::invalid("depth noise", format!("sigma {sigma_m}: {e}")))?;
        for d in self.depth.iter_mut().filter(|d| **d > 0.0) {
            *d = (*d + normal.sample(rng)).max(1e-4);
        }
        Ok(())
    }

    /// Number of pixels that see the object.
    pub fn valid_pixels(&self) -> usize {
        self.depth.iter().filter(|d| **d > 0.0).count()
    }
}

/// The ray of pixel (u, v) through its centre, in the camera frame, scaled so its z is 1
/// (a time of impact along it is then the depth).
fn pixel_ray(k: &Intrinsics, u: u32, v: u32) -> Vector3<f64> {
    Vector3::new((u as f64 + 0.5 - k.cx) / k.fx, (v as f64 + 0.5 - k.cy) / k.fy, 1.0)
}

/// Renders the depth of `mesh` (placed at `object_pose` in the world) seen by `camera`, up to
/// `max_depth_m`. Only the object is in the scene, so the image is already masked to it.
pub fn render_depth(
    camera: &Camera,
    mesh: &parry3d::shape::TriMesh,
    object_pose: &Pose,
    max_depth_m: f64,
) -> DepthImage {
    let k = camera.intrinsics;
    // Rays go into the object's frame, where the mesh is.
    let cam_in_obj = object_pose.inverse() * camera.pose;
    let origin = cam_in_obj.translation.vector;
    let depth: Vec<f32> = (0..k.width * k.height)
        .into_par_iter()
        .map(|i| {
            let d = cam_in_obj.rotation * pixel_ray(&k, i % k.width, i / k.width);
            let ray = Ray::new(
                parry3d::math::Vector::new(origin.x as f32, origin.y as f32, origin.z as f32),
                parry3d::math::Vector::new(d.x as f32, d.y as f32, d.z as f32),
            );
            mesh.cast_local_ray(&ray, max_depth_m as f32, true).unwrap_or(0.0)
        })
        .collect();
    DepthImage { width: k.width, height: k.height, depth }
}

/// The largest depth noise accepted (m): a standard deviation beyond it is a unit error, not a
/// camera (real ones are a few millimetres at a metre).
pub const MAX_DEPTH_NOISE_M: f64 = 0.1;

/// The world points of every valid pixel.
pub fn back_project(camera: &Camera, image: &DepthImage) -> Vec<Point3<f64>> {
    let k = camera.intrinsics;
    image
        .depth
        .iter()
        .enumerate()
        .filter(|(_, d)| **d > 0.0)
        .map(|(i, d)| {
            let (u, v) = (i as u32 % image.width, i as u32 / image.width);
            camera.pose * Point3::from(pixel_ray(&k, u, v) * *d as f64)
        })
        .collect()
}

/// The depth image of `mesh` placed at `object_pose` from every camera of `rig` (depth up to
/// `max_depth_m`); with `noise = Some((sigma_m, rng))` each gets Gaussian depth noise.
pub fn render_rig(
    rig: &[Camera],
    mesh: &parry3d::shape::TriMesh,
    object_pose: &Pose,
    max_depth_m: f64,
    mut noise: Option<(f64, &mut dyn rand::RngCore)>,
) -> Result<Vec<DepthImage>> {
    rig.iter()
        .map(|camera| {
            let mut image = render_depth(camera, mesh, object_pose, max_depth_m);
            if let Some((sigma_m, rng)) = noise.as_mut() {
                image.add_noise(*sigma_m, *rng)?;
            }
            Ok(image)
        })
        .collect()
}

/// The cloud of every valid pixel of `images`, each back-projected through its camera of
/// `rig`. An error if no camera sees the object.
pub fn fuse(rig: &[Camera], images: &[DepthImage]) -> Result<Vec<Point3<f64>>> {
    let cloud: Vec<Point3<f64>> = rig.iter().zip(images).flat_map(|(c, im)| back_project(c, im)).collect();
    if cloud.is_empty() {
        return Err(Error::invalid("camera rig", "sees nothing of the object"));
    }
    Ok(cloud)
}

/// The fused cloud of `mesh` placed at `object_pose` as every camera of `rig` sees it (depth up
/// to `max_depth_m`; `noise` as [`render_rig`]'s). An error if no camera sees the object.
pub fn fused_cloud(
    rig: &[Camera],
    mesh: &parry3d::shape::TriMesh,
    object_pose: &Pose,
    max_depth_m: f64,
    noise: Option<(f64, &mut dyn rand::RngCore)>,
) -> Result<Vec<Point3<f64>>> {
    fuse(rig, &render_rig(rig, mesh, object_pose, max_depth_m, noise)?)
}
