//! Rendering a whole scene (a table and an object, or any set of shapes) through the noise model
//! of a time-of-flight camera, as the real-system protocol's four cameras see it: the depth
//! images, each pixel's ground-truth label, and the fused cloud back-projected through each
//! camera's calibrated (not its true) pose.

use nalgebra::{Point3, Vector3};
use parry3d::query::{Ray, RayCast};
use rayon::prelude::*;

use super::camera::{Camera, DepthImage};
use super::noise::DepthNoise;
use crate::geometry::Pose;
use crate::{Error, Result};

/// A shape in a rendered scene.
pub enum SceneShape {
    /// A triangle mesh (an object), in its own frame; shared, so a scene rendered every trial
    /// does not copy its mesh and tree.
    Mesh(std::sync::Arc<parry3d::shape::TriMesh>),
    /// A box of these half extents (m), centred on its frame (a table).
    Cuboid([f64; 3]),
}

/// A shape placed in the world.
pub struct SceneItem {
    /// What it is called (in errors and recordings).
    pub name: String,
    /// Its shape.
    pub shape: SceneShape,
    /// Its pose in the world.
    pub pose: Pose,
}

/// One camera's view of a scene.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneView {
    /// The depth image as the camera reports it (noise applied).
    pub image: DepthImage,
    /// Per pixel: 1 + the index of the item the ray hit, 0 for none (ground truth, for scoring
    /// a segmentation; a perception pipeline never reads it).
    pub labels: Vec<u8>,
    /// The pose the camera was calibrated at (what back-projection uses).
    pub calibrated_pose: Pose,
}

/// The depth of `items` seen by `camera` up to `max_depth_m`, with `noise` drawn from `rng`:
/// lateral offsets and the calibration error first (in pixel order), then dropout, axial noise
/// and flying pixels ([`DepthNoise::corrupt`]). At most 255 items.
pub fn render_scene<R: rand::Rng + ?Sized>(
    camera: &Camera,
    items: &[SceneItem],
    max_depth_m: f64,
    noise: &DepthNoise,
    rng: &mut R,
) -> Result<SceneView> {
    noise.check()?;
    if items.is_empty() || items.len() > 255 {
        return Err(Error::invalid("scene to render", format!("has {} items (1..=255)", items.len())));
    }
    if !(max_depth_m > 0.0 && max_depth_m.is_finite()) {
        return Err(Error::invalid("render depth range", format!("{max_depth_m} m is not positive")));
    }
    let k = camera.intrinsics;
    let n = (k.width * k.height) as usize;
    let calibrated_pose = noise.calibrated(&camera.pose, rng);
    let offsets: Vec<(f64, f64)> = (0..n).map(|_| noise.lateral_offset(rng)).collect();
    // Each item's view of the camera: rays go into the item's frame.
    let local: Vec<Pose> = items.iter().map(|it| it.pose.inverse() * camera.pose).collect();
    let cuboids: Vec<Option<parry3d::shape::Cuboid>> = items
        .iter()
        .map(|it| match it.shape {
            SceneShape::Cuboid(h) => Some(parry3d::shape::Cuboid::new(parry3d::math::Vector::new(
                h[0] as f32,
                h[1] as f32,
                h[2] as f32,
            ))),
            SceneShape::Mesh(_) => None,
        })
        .collect();
    let hits: Vec<(f32, f32, u8)> = (0..n)
        .into_par_iter()
        .map(|i| {
            let (du, dv) = offsets[i];
            let (u, v) = ((i as u32 % k.width) as f64 + 0.5 + du, (i as u32 / k.width) as f64 + 0.5 + dv);
            // z = 1: a time of impact along it is the depth.
            let dir_cam = Vector3::new((u - k.cx) / k.fx, (v - k.cy) / k.fy, 1.0);
            let mut best: (f32, f32, u8) = (0.0, f32::NAN, 0);
            for (j, (item, view)) in items.iter().zip(&local).enumerate() {
                let d = view.rotation * dir_cam;
                let o = view.translation.vector;
                let ray = Ray::new(
                    parry3d::math::Vector::new(o.x as f32, o.y as f32, o.z as f32),
                    parry3d::math::Vector::new(d.x as f32, d.y as f32, d.z as f32),
                );
                let reach = if best.2 == 0 { max_depth_m as f32 } else { best.0 };
                let hit = match (&item.shape, &cuboids[j]) {
                    (SceneShape::Mesh(mesh), _) => mesh.cast_local_ray_and_get_normal(&ray, reach, true),
                    (SceneShape::Cuboid(_), Some(c)) => c.cast_local_ray_and_get_normal(&ray, reach, true),
                    (SceneShape::Cuboid(_), None) => None,
                };
                if let Some(h) = hit
                    && h.time_of_impact > 0.0
                    && (best.2 == 0 || h.time_of_impact < best.0)
                {
                    let nrm = Vector3::new(h.normal.x as f64, h.normal.y as f64, h.normal.z as f64);
                    let cos = (nrm.dot(&d).abs() / (nrm.norm() * d.norm()).max(1e-12)).min(1.0);
                    best = (h.time_of_impact, cos.acos() as f32, j as u8 + 1);
                }
            }
            best
        })
        .collect();
    let mut depth: Vec<f32> = hits.iter().map(|h| h.0).collect();
    let incidence: Vec<f32> = hits.iter().map(|h| h.1).collect();
    let labels: Vec<u8> = hits.iter().map(|h| h.2).collect();
    noise.corrupt(&mut depth, &incidence, k.width as usize, rng)?;
    Ok(SceneView { image: DepthImage { width: k.width, height: k.height, depth }, labels, calibrated_pose })
}

/// [`remove_jump_edges`]'s threshold in the real-system protocol and Table II's noisy trials (m):
/// a 1 cm step between neighbouring pixels at 0.9 m is a depth edge.
pub const EDGE_FILTER_M: f64 = 0.01;

/// The jump-edge filter of time-of-flight pipelines (Fuchs and May, "Calibration and
/// registration for precise surface reconstruction with ToF cameras", IJISTA 2008): a pixel whose
/// depth differs from one of its 8 neighbours' by more than `threshold_m` is on a depth edge,
/// where flying pixels are, and is dropped (a neighbour without a return does not count).
/// Returns how many were dropped; a threshold of 0 drops none.
pub fn remove_jump_edges(image: &mut DepthImage, threshold_m: f64) -> usize {
    if threshold_m <= 0.0 {
        return 0;
    }
    let (w, h) = (image.width as usize, image.height as usize);
    let d = &image.depth;
    let edge: Vec<bool> = (0..w * h)
        .map(|i| {
            let (u, v) = (i % w, i / w);
            if d[i] <= 0.0 {
                return false;
            }
            (-1i64..=1).any(|dv| {
                (-1i64..=1).any(|du| {
                    let (x, y) = (u as i64 + du, v as i64 + dv);
                    if (du == 0 && dv == 0) || x < 0 || y < 0 || x >= w as i64 || y >= h as i64 {
                        return false;
                    }
                    let e = d[y as usize * w + x as usize];
                    e > 0.0 && ((e - d[i]).abs() as f64) > threshold_m
                })
            })
        })
        .collect();
    let mut dropped = 0;
    for (depth, is_edge) in image.depth.iter_mut().zip(edge) {
        if is_edge {
            *depth = 0.0;
            dropped += 1;
        }
    }
    dropped
}

/// The world points of every valid pixel of `view`, back-projected through its calibrated pose,
/// each with its ground-truth label.
pub fn back_project_view(camera: &Camera, view: &SceneView) -> Vec<(Point3<f64>, u8)> {
    let calibrated = Camera { intrinsics: camera.intrinsics, pose: view.calibrated_pose };
    let points = super::camera::back_project(&calibrated, &view.image);
    let labels = view.labels.iter().zip(&view.image.depth).filter(|(_, d)| **d > 0.0).map(|(l, _)| *l);
    points.into_iter().zip(labels).collect()
}

/// A fused scene cloud (world frame), each point with its ground-truth label.
pub type LabelledCloud = Vec<(Point3<f64>, u8)>;

/// Every camera of `rig` rendering `items` (see [`render_scene`]), each depth image through the
/// jump-edge filter at `edge_filter_m` ([`remove_jump_edges`]; 0: off), fused into one scene
/// cloud in the world frame with its ground-truth labels; the filtered views are returned too
/// (for recordings).
pub fn render_rig_scene<R: rand::Rng + ?Sized>(
    rig: &[Camera],
    items: &[SceneItem],
    max_depth_m: f64,
    noise: &DepthNoise,
    edge_filter_m: f64,
    rng: &mut R,
) -> Result<(Vec<SceneView>, LabelledCloud)> {
    let mut views = Vec::with_capacity(rig.len());
    for camera in rig {
        let mut view = render_scene(camera, items, max_depth_m, noise, rng)?;
        remove_jump_edges(&mut view.image, edge_filter_m);
        views.push(view);
    }
    let cloud = rig.iter().zip(&views).flat_map(|(c, v)| back_project_view(c, v)).collect();
    Ok((views, cloud))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::perception::camera::{Intrinsics, look_at};
    use rand::SeedableRng;

    fn camera() -> Camera {
        let eye = Point3::new(0.0, -0.6, 0.6);
        Camera {
            intrinsics: Intrinsics::from_vertical_fov(64, 48, 1.0).unwrap(),
            pose: look_at(&eye, &Point3::new(0.0, 0.0, 0.0), &Vector3::z()).unwrap(),
        }
    }

    fn table() -> SceneItem {
        SceneItem {
            name: "table".into(),
            shape: SceneShape::Cuboid([0.5, 0.5, 0.02]),
            pose: Pose::translation(0.0, 0.0, -0.02),
        }
    }

    #[test]
    fn the_jump_edge_filter_drops_both_sides_of_a_step_and_a_flying_pixel_but_not_a_slope() {
        // Rows of 0.5 m then 1.0 m (a step between columns 4 and 5), one pixel flying at 0.75 m.
        let (w, h) = (10u32, 6u32);
        let mut depth: Vec<f32> = (0..w * h).map(|i| if i % w < 5 { 0.5 } else { 1.0 }).collect();
        depth[2 * w as usize + 7] = 0.75;
        let mut image = DepthImage { width: w, height: h, depth };
        let dropped = remove_jump_edges(&mut image, 0.01);
        for v in 0..h as usize {
            for u in 0..w as usize {
                let gone = image.depth[v * w as usize + u] == 0.0;
                let near_step = u == 4 || u == 5;
                let near_flyer = (6..=8).contains(&u) && (1..=3).contains(&v);
                assert_eq!(gone, near_step || near_flyer, "pixel ({u}, {v})");
            }
        }
        assert_eq!(dropped, 2 * 6 + 9);
        // A gentle slope (2 mm a pixel) stays whole; a threshold of 0 is off.
        let mut slope = DepthImage {
            width: w,
            height: h,
            depth: (0..w * h).map(|i| 0.8 + 0.002 * (i % w) as f32).collect(),
        };
        assert_eq!(remove_jump_edges(&mut slope, 0.01), 0);
        let mut step = DepthImage { width: 2, height: 1, depth: vec![0.5, 1.0] };
        assert_eq!(remove_jump_edges(&mut step, 0.0), 0);
    }

    #[test]
    fn a_noise_free_render_of_a_table_puts_every_point_on_its_top() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let (_, cloud) =
            render_rig_scene(&[camera()], &[table()], 3.0, &DepthNoise::none(), 0.0, &mut rng).unwrap();
        assert!(cloud.len() > 1000);
        assert!(cloud.iter().all(|(p, l)| *l == 1 && p.z.abs() < 1e-5), "{:?}", cloud[0]);
    }

    #[test]
    fn the_nearer_item_wins_and_noise_stays_within_its_millimetres() {
        let cube = crate::objects::mesh::TriMesh::cuboid([0.05, 0.05, 0.05]).to_parry().unwrap();
        let items = [
            table(),
            SceneItem {
                name: "cube".into(),
                shape: SceneShape::Mesh(std::sync::Arc::new(cube)),
                pose: Pose::translation(0.0, 0.0, 0.05),
            },
        ];
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let (_, clean) =
            render_rig_scene(&[camera()], &items, 3.0, &DepthNoise::none(), 0.0, &mut rng).unwrap();
        let on_cube: Vec<_> = clean.iter().filter(|(_, l)| *l == 2).collect();
        assert!(!on_cube.is_empty());
        // The cube's points lie on its surface (its top at 0.1 m or a side at |x| or |y| 0.05).
        for (p, _) in &on_cube {
            let on_face = (p.z - 0.1).abs() < 1e-4
                || (p.x.abs() - 0.05).abs() < 1e-4
                || (p.y.abs() - 0.05).abs() < 1e-4;
            assert!(on_face, "{p}");
        }
        let noise =
            DepthNoise { flying_probability: 0.0, dropout_probability: 0.0, ..DepthNoise::azure_kinect() };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let (_, noisy) = render_rig_scene(&[camera()], &items, 3.0, &noise, 0.0, &mut rng).unwrap();
        let table_z: Vec<f64> = noisy.iter().filter(|(_, l)| *l == 1).map(|(p, _)| p.z).collect();
        let rms = (table_z.iter().map(|z| z * z).sum::<f64>() / table_z.len() as f64).sqrt();
        // Axial ~1.4 mm at ~0.85 m along rays 45 deg down, plus the calibration's millimetres.
        assert!(rms > 2e-4 && rms < 0.01, "rms {rms}");
        // The same seed, the same cloud.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let (_, again) = render_rig_scene(&[camera()], &items, 3.0, &noise, 0.0, &mut rng).unwrap();
        assert_eq!(noisy, again);
    }
}
