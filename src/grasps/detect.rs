//! A grasp detector on a partial point cloud: the toolkit's stand-in for Contact-GraspNet in the
//! detector baselines B1-B4 (whose weights and TensorFlow cannot run here). Normals by PCA over
//! each point's neighbours, oriented away from the cloud's centre; antipodal pairs along the
//! normal within the jaw's opening; approach directions about the closing axis; the open hand
//! checked against the cloud; a score (antipodality, narrower grasps first). World frame in and
//! out; the hand frame of the grasp tables (tcp on the pair's midpoint).

use kiddo::float::distance::SquaredEuclidean;
use kiddo::float::kdtree::KdTree;
use nalgebra::{Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use rand::Rng;
use serde::{Deserialize, Serialize};

use super::hand::open_hand_contains;
use crate::geometry::Pose;
use crate::geometry::normals::{check_neighbours, cloud_tree, key, pca_normal};
use crate::robot::panda::{FINGER_MAX_OPENING_M, TCP_OFFSET_M};
use crate::{Error, Result};

/// Settings of [`detect_grasps`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DetectOptions {
    /// At most this many detections are returned, best first (each may give up to 13 goals,
    /// uncapped, and OMG's learner costs every goal's path every iteration).
    pub detections: usize,
    /// Points tried as the first contact.
    pub samples: usize,
    /// Neighbours for each normal.
    pub neighbours: usize,
    /// The second contact lies within this of the line along the first's normal (m).
    pub line_tolerance_m: f64,
    /// The two normals' cosine must be below minus this.
    pub min_antipodality: f64,
    /// Approach directions tried about each pair's closing axis.
    pub approaches: usize,
    /// Seed of the sampling.
    pub seed: u64,
}

impl Default for DetectOptions {
    fn default() -> Self {
        DetectOptions {
            detections: 50,
            samples: 500,
            neighbours: 16,
            line_tolerance_m: 0.004,
            min_antipodality: 0.9,
            approaches: 8,
            seed: 0,
        }
    }
}

/// One detected grasp.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Detection {
    /// The hand pose (world).
    pub pose: Pose,
    /// Its score (higher is better).
    pub score: f64,
}

/// Unit normals of every point (PCA of its neighbours), pointing away from the cloud's centre.
fn normals(cloud: &[Point3<f64>], tree: &KdTree<f64, u64, 3, 32, u32>, k: usize) -> Vec<Vector3<f64>> {
    let centre = cloud.iter().map(|p| p.coords).sum::<Vector3<f64>>() / cloud.len() as f64;
    cloud
        .iter()
        .map(|p| {
            let n = pca_normal(p, cloud, tree, k);
            if n.dot(&(p.coords - centre)) < 0.0 { -n } else { n }
        })
        .collect()
}

/// Whether a cloud point lies inside the open hand at `pose` (any of its boxes).
fn hand_hits_cloud(pose: &Pose, cloud: &[Point3<f64>], tree: &KdTree<f64, u64, 3, 32, u32>) -> bool {
    // Every box lies within 0.2 m of the hand's origin.
    let origin = Point3::from(pose.translation.vector);
    tree.within_unsorted::<SquaredEuclidean>(&key(&origin), 0.04)
        .iter()
        .any(|n| open_hand_contains(&pose.inverse_transform_point(&cloud[n.item as usize]), 0.0))
}

/// Grasps of the object a cloud shows, best first (see the module's description). Refuses an
/// empty or non-finite cloud.
pub fn detect_grasps(cloud: &[Point3<f64>], opts: &DetectOptions) -> Result<Vec<Detection>> {
    check_neighbours(cloud, opts.neighbours.max(3), "cloud for the grasp detector")?;
    if let Some(i) = cloud.iter().position(|p| !p.coords.iter().all(|v| v.is_finite())) {
        return Err(Error::invalid("cloud for the grasp detector", format!("point {i} is not finite")));
    }
    let tree = cloud_tree(cloud);
    let normals = normals(cloud, &tree, opts.neighbours.max(3));
    let max_width = 2.0 * FINGER_MAX_OPENING_M;
    let mut rng = crate::geometry::random::stream_rng(opts.seed, crate::geometry::random::Stream::Main);
    let mut found = Vec::new();
    for _ in 0..opts.samples {
        let i = rng.random_range(0..cloud.len());
        let (p, n) = (cloud[i], normals[i]);
        // The second contact: along -n, within the jaw, its normal opposed.
        let mut best: Option<(usize, f64)> = None;
        for c in tree.within_unsorted::<SquaredEuclidean>(&key(&p), max_width * max_width) {
            let j = c.item as usize;
            let d = cloud[j] - p;
            let t = -d.dot(&n);
            let off_line = (d + n * t).norm();
            let cos = n.dot(&normals[j]);
            if t > 0.005
                && t < max_width
                && off_line < opts.line_tolerance_m
                && cos < -opts.min_antipodality
                && best.is_none_or(|(_, b)| cos < b)
            {
                best = Some((j, cos));
            }
        }
        let Some((j, cos)) = best else { continue };
        let width = (cloud[j] - p).dot(&-n);
        let centre = Point3::from((p.coords + cloud[j].coords) * 0.5);
        let y = n;
        let any = if y.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
        let z0 = y.cross(&any).normalize();
        let start = rng.random_range(0.0..std::f64::consts::TAU);
        for a in 0..opts.approaches {
            let theta = start + std::f64::consts::TAU * a as f64 / opts.approaches as f64;
            let z = z0 * theta.cos() + y.cross(&z0) * theta.sin();
            let x = y.cross(&z);
            let r = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
            let pose = Pose::from_parts(
                Translation3::from(centre.coords - z * TCP_OFFSET_M),
                UnitQuaternion::from_rotation_matrix(&r),
            );
            if hand_hits_cloud(&pose, cloud, &tree) {
                continue;
            }
            let score = -cos * (1.0 - 0.5 * (width / max_width).powi(2));
            found.push(Detection { pose, score });
        }
    }
    found.sort_by(|a, b| b.score.total_cmp(&a.score));
    found.truncate(opts.detections);
    Ok(found)
}
