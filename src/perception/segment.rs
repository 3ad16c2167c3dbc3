//! The object's cloud out of a scene cloud, as the paper's real system found it (its appendix,
//! "Point Cloud Processing"): crop to the workspace, fit the table plane by RANSAC and remove
//! it, remove statistical outliers, keep the object's DBSCAN cluster. Neighbour searches are
//! kiddo's k-d tree, the clustering petal-clustering's DBSCAN.
//!
//! The work runs on a voxel grid of the cropped cloud (one centroid a voxel, as Open3D's
//! pipelines do), so that a table of a million pixels costs what its surface does; the object's
//! cloud is then every input point whose voxel the object's cluster kept, so the encoder sees the
//! cameras' points, not voxel centres. A scene that leaves no table, no object or two objects is
//! a [`SegmentFailure`], an outcome to report, not an error.

use std::collections::HashMap;
use std::num::NonZero;

use kiddo::float::distance::SquaredEuclidean;
use kiddo::immutable::float::kdtree::ImmutableKdTree;
use nalgebra::{Point3, Vector3};
use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::{Error, Result};

/// Settings of [`segment_object`]; the defaults suit the table scene's four cameras at 0.9 m.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SegmentOptions {
    /// The workspace box's lower corner (world frame, m): points outside are cropped.
    pub workspace_min_m: [f64; 3],
    /// ... and its upper corner.
    pub workspace_max_m: [f64; 3],
    /// Voxel edge of the working cloud (m).
    pub voxel_m: f64,
    /// A point within this of the plane is the table's (m).
    pub plane_threshold_m: f64,
    /// RANSAC's hypotheses.
    pub plane_iterations: usize,
    /// The table's normal is within this of the world's up (deg): the robot knows gravity.
    pub plane_max_tilt_deg: f64,
    /// Points less than this above the plane (or below it) are removed with it (m).
    pub above_plane_m: f64,
    /// Neighbours of the statistical outlier removal.
    pub outlier_neighbours: usize,
    /// A point whose mean neighbour distance exceeds the mean by this many standard deviations
    /// is an outlier.
    pub outlier_std_ratio: f64,
    /// DBSCAN's neighbourhood radius (m).
    pub cluster_eps_m: f64,
    /// DBSCAN's core-point count (neighbours within the radius, itself included).
    pub cluster_min_points: usize,
    /// A cluster smaller than this (voxels) is not an object.
    pub min_object_voxels: usize,
    /// A second cluster at least this share of the largest makes the scene ambiguous.
    pub second_cluster_fraction: f64,
}

/// [`SegmentOptions::above_plane_m`]'s default (m): everything less than this above the fitted
/// table plane goes with the table (the training views of objects resting on a table lose the
/// same band, `dataset::views::RESTING_CUT_M`).
pub const ABOVE_PLANE_M: f64 = 0.015;

impl Default for SegmentOptions {
    fn default() -> Self {
        SegmentOptions {
            workspace_min_m: [0.2, -0.35, 0.3],
            workspace_max_m: [0.8, 0.35, 0.8],
            voxel_m: 0.003,
            // Four cameras each off by their calibration error fuse into a table some
            // millimetres thick (layers up to 13 mm above the fitted plane were measured with the
            // default noise): the plane takes them all, and the object starts above them.
            plane_threshold_m: 0.01,
            plane_iterations: 200,
            plane_max_tilt_deg: 20.0,
            above_plane_m: ABOVE_PLANE_M,
            outlier_neighbours: 16,
            outlier_std_ratio: 2.0,
            cluster_eps_m: 0.012,
            cluster_min_points: 8,
            min_object_voxels: 30,
            second_cluster_fraction: 0.3,
        }
    }
}

/// The most voxels the clustering takes (its neighbourhoods are kept in memory): a workspace
/// of 0.6 m x 0.7 m at 3 mm has ~47k surface voxels.
pub const MAX_VOXELS: usize = 400_000;

impl SegmentOptions {
    /// Checks every setting for sense; the error names it, its value and its range.
    pub fn check(&self) -> Result<()> {
        let bad = |name: &str, why: String| Err(Error::invalid(format!("segmentation setting {name}"), why));
        for k in 0..3 {
            let (lo, hi) = (self.workspace_min_m[k], self.workspace_max_m[k]);
            if !(lo.is_finite() && hi.is_finite() && lo < hi && hi - lo <= 10.0) {
                return bad("workspace", format!("axis {k}: {lo}..{hi} m is not a box of at most 10 m"));
            }
        }
        for (name, v, range, unit, sense) in [
            ("voxel_m", self.voxel_m, (1e-4, 0.05), "m", "a voxel of a tabletop cloud"),
            ("plane_threshold_m", self.plane_threshold_m, (1e-4, 0.1), "m", "a plane fit's inlier distance"),
            (
                "plane_max_tilt_deg",
                self.plane_max_tilt_deg,
                (0.0, 90.0),
                "deg",
                "the table's tilt from level",
            ),
            (
                "above_plane_m",
                self.above_plane_m,
                (0.0, 0.1),
                "m",
                "the height an object starts above the table",
            ),
            (
                "outlier_std_ratio",
                self.outlier_std_ratio,
                (0.1, 100.0),
                "",
                "standard deviations of an outlier",
            ),
            ("cluster_eps_m", self.cluster_eps_m, (1e-4, 0.2), "m", "the gap that splits two objects"),
            (
                "second_cluster_fraction",
                self.second_cluster_fraction,
                (0.0, 1.0),
                "",
                "a share of the points",
            ),
        ] {
            Error::within(format!("segmentation setting {name}"), v, range, unit, sense)?;
        }
        for (name, v, lo, hi) in [
            ("plane_iterations", self.plane_iterations, 1, 100_000),
            ("outlier_neighbours", self.outlier_neighbours, 1, 256),
            ("cluster_min_points", self.cluster_min_points, 1, 10_000),
            ("min_object_voxels", self.min_object_voxels, 1, MAX_VOXELS),
        ] {
            if !(lo..=hi).contains(&v) {
                return bad(name, format!("{v} is not in {lo}..={hi}"));
            }
        }
        Ok(())
    }
}

/// A plane `normal . p = offset`, the normal unit and pointing up.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Plane {
    /// Unit normal (world frame).
    pub normal: [f64; 3],
    /// Offset along it (m).
    pub offset_m: f64,
}

impl Plane {
    /// The signed height of `p` above the plane (m).
    pub fn height(&self, p: &Point3<f64>) -> f64 {
        Vector3::from(self.normal).dot(&p.coords) - self.offset_m
    }
}

impl Segmentation {
    /// The signed distance (m) from `p` to the table as the cameras saw it: a slab under the
    /// plane, `thickness_m` deep, over the extent of the plane's inliers (a box's exact distance,
    /// in the plane's heights and the world's x and y). The robot's base, off the table's edge,
    /// is outside it.
    pub fn table_distance(&self, p: &Point3<f64>, thickness_m: f64) -> f64 {
        let h = self.plane.height(p);
        let [lo, hi] = self.table_extent_m;
        let centre = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), -0.5 * thickness_m];
        let half = [0.5 * (hi[0] - lo[0]), 0.5 * (hi[1] - lo[1]), 0.5 * thickness_m];
        let q = [p.x - centre[0], p.y - centre[1], h - centre[2]].map(f64::abs);
        let d = Vector3::from_fn(|k, _| q[k] - half[k]);
        d.sup(&Vector3::zeros()).norm() + d.max().min(0.0)
    }
}

/// Why a scene gave no object cloud.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SegmentFailure {
    /// Nothing of the cloud is in the workspace.
    EmptyWorkspace,
    /// No plane near horizontal with enough support.
    NoTable,
    /// Nothing of the object's size is left above the table.
    NoObject {
        /// The largest cluster (voxels), if any.
        largest: usize,
    },
    /// Two clusters of an object's size.
    TwoObjects {
        /// The two largest clusters (voxels).
        sizes: [usize; 2],
    },
}

impl std::fmt::Display for SegmentFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SegmentFailure::EmptyWorkspace => write!(f, "no point of the scene is in the workspace"),
            SegmentFailure::NoTable => write!(f, "no table plane was found"),
            SegmentFailure::NoObject { largest } => {
                write!(f, "no object above the table (largest cluster {largest} voxels)")
            }
            SegmentFailure::TwoObjects { sizes } => {
                write!(f, "two objects above the table ({} and {} voxels)", sizes[0], sizes[1])
            }
        }
    }
}

/// What segmentation found, with the count of each step.
#[derive(Debug, Clone, PartialEq)]
pub struct Segmentation {
    /// The object's points (input points whose voxel the object's cluster holds).
    pub object: Vec<Point3<f64>>,
    /// Indices of those points in the input.
    pub object_indices: Vec<usize>,
    /// The table plane.
    pub plane: Plane,
    /// The table's extent seen: the lower and upper x, y of the plane's inliers (m).
    pub table_extent_m: [[f64; 2]; 2],
    /// Counts: input points, cropped points, voxels, plane inliers (voxels), voxels above the
    /// plane, outliers removed, clusters.
    pub counts: SegmentCounts,
}

/// The counts of each step of a segmentation.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct SegmentCounts {
    /// Points in.
    pub input: usize,
    /// Points inside the workspace.
    pub cropped: usize,
    /// Voxels of those.
    pub voxels: usize,
    /// Voxels on the table plane.
    pub plane_inliers: usize,
    /// Voxels above it.
    pub above_plane: usize,
    /// Of those, removed as statistical outliers.
    pub outliers: usize,
    /// DBSCAN's clusters.
    pub clusters: usize,
    /// Voxels of the kept cluster.
    pub object_voxels: usize,
}

/// Segments the object out of `cloud` (world frame), RANSAC drawing from `rng`. An error for
/// bad settings or a non-finite point; a [`SegmentFailure`] for a scene without one object.
pub fn segment_object<R: Rng + ?Sized>(
    cloud: &[Point3<f64>],
    opts: &SegmentOptions,
    rng: &mut R,
) -> Result<std::result::Result<Segmentation, SegmentFailure>> {
    let Some(w) = workspace(cloud, opts)? else {
        return Ok(Err(SegmentFailure::EmptyWorkspace));
    };
    let mut counts = w.counts;
    let Some(plane) = fit_plane(&w.voxels, opts, rng) else {
        return Ok(Err(SegmentFailure::NoTable));
    };
    let on_plane: Vec<&Point3<f64>> =
        w.voxels.iter().filter(|p| plane.height(p).abs() <= opts.plane_threshold_m).collect();
    counts.plane_inliers = on_plane.len();
    let mut table_extent_m = [[f64::INFINITY; 2], [f64::NEG_INFINITY; 2]];
    for p in &on_plane {
        for k in 0..2 {
            table_extent_m[0][k] = table_extent_m[0][k].min(p[k]);
            table_extent_m[1][k] = table_extent_m[1][k].max(p[k]);
        }
    }
    let above: Vec<usize> =
        (0..w.voxels.len()).filter(|&i| plane.height(&w.voxels[i]) > opts.above_plane_m).collect();
    counts.above_plane = above.len();
    let object_indices = match object_cluster(&w, &above, opts, &mut counts, true) {
        Ok(i) => i,
        Err(f) => return Ok(Err(f)),
    };
    let object = object_indices.iter().map(|&i| cloud[i]).collect();
    Ok(Ok(Segmentation { object, object_indices, plane, table_extent_m, counts }))
}

/// The object's points out of the cloud of a scene with no table (an object held or floating
/// in front of the cameras, as Table II's): the same crop, voxels, outlier removal and DBSCAN as
/// [`segment_object`], the largest cluster kept (a smaller one beside it, a handle the noise cut
/// off, is dropped). Returns the object's points, their indices in `cloud` and the counts (no
/// plane: `plane_inliers` 0, `above_plane` every voxel).
pub fn isolate_object(
    cloud: &[Point3<f64>],
    opts: &SegmentOptions,
) -> Result<std::result::Result<Isolated, SegmentFailure>> {
    let Some(w) = workspace(cloud, opts)? else {
        return Ok(Err(SegmentFailure::EmptyWorkspace));
    };
    let mut counts = w.counts;
    let all: Vec<usize> = (0..w.voxels.len()).collect();
    counts.above_plane = all.len();
    let object_indices = match object_cluster(&w, &all, opts, &mut counts, false) {
        Ok(i) => i,
        Err(f) => return Ok(Err(f)),
    };
    let object = object_indices.iter().map(|&i| cloud[i]).collect();
    Ok(Ok(Isolated { object, object_indices, counts }))
}

/// What `rig` sees of `items` (a scene with no table) through `noise`, each image through the
/// jump-edge filter at `edge_filter_m` ([`super::render_rig_scene`]), the object isolated from
/// the fused cloud ([`isolate_object`]): the cloud of Table II's noisy trials, and of the training
/// views made like it.
pub fn isolate_rendered<R: Rng + ?Sized>(
    rig: &[super::Camera],
    items: &[super::SceneItem],
    max_depth_m: f64,
    noise: &super::DepthNoise,
    edge_filter_m: f64,
    opts: &SegmentOptions,
    rng: &mut R,
) -> Result<std::result::Result<Isolated, SegmentFailure>> {
    let (_, seen) = super::render_rig_scene(rig, items, max_depth_m, noise, edge_filter_m, rng)?;
    let cloud: Vec<Point3<f64>> = seen.into_iter().map(|(p, _)| p).collect();
    isolate_object(&cloud, opts)
}

/// The object [`isolate_object`] found in a scene without a table.
#[derive(Debug, Clone, PartialEq)]
pub struct Isolated {
    /// Its points (input points whose voxel its cluster holds).
    pub object: Vec<Point3<f64>>,
    /// Their indices in the input.
    pub object_indices: Vec<usize>,
    /// The counts of each step.
    pub counts: SegmentCounts,
}

/// A cloud cropped to the workspace and voxelised.
struct Workspace {
    /// Indices of the input points inside the workspace.
    inside: Vec<usize>,
    /// The voxels' centroids.
    voxels: Vec<Point3<f64>>,
    /// Each inside point's voxel.
    voxel_of: Vec<usize>,
    counts: SegmentCounts,
}

/// `cloud` cropped to the workspace and voxelised; `None` when nothing is inside. An error for
/// bad settings, a non-finite point or more than [`MAX_VOXELS`] voxels.
fn workspace(cloud: &[Point3<f64>], opts: &SegmentOptions) -> Result<Option<Workspace>> {
    opts.check()?;
    if let Some(i) = cloud.iter().position(|p| !p.coords.iter().all(|c| c.is_finite())) {
        return Err(Error::invalid("scene cloud to segment", format!("point {i} is not finite")));
    }
    let mut counts = SegmentCounts { input: cloud.len(), ..SegmentCounts::default() };
    let (lo, hi) = (Point3::from(opts.workspace_min_m), Point3::from(opts.workspace_max_m));
    let inside: Vec<usize> =
        (0..cloud.len()).filter(|&i| (0..3).all(|k| cloud[i][k] >= lo[k] && cloud[i][k] <= hi[k])).collect();
    counts.cropped = inside.len();
    if inside.is_empty() {
        return Ok(None);
    }
    let (voxels, voxel_of) = voxelise(cloud, &inside, opts.voxel_m);
    counts.voxels = voxels.len();
    if voxels.len() > MAX_VOXELS {
        return Err(Error::invalid(
            "scene cloud to segment",
            format!(
                "fills {} voxels of {} m in the workspace, more than {MAX_VOXELS}: shrink the workspace or grow the voxel",
                voxels.len(),
                opts.voxel_m
            ),
        ));
    }
    Ok(Some(Workspace { inside, voxels, voxel_of, counts }))
}

/// The input points of the largest DBSCAN cluster of the voxels `candidates` after outlier
/// removal; with `one_object`, a second cluster of an object's size is a failure.
fn object_cluster(
    w: &Workspace,
    candidates: &[usize],
    opts: &SegmentOptions,
    counts: &mut SegmentCounts,
    one_object: bool,
) -> std::result::Result<Vec<usize>, SegmentFailure> {
    let kept = remove_outliers(&w.voxels, candidates, opts.outlier_neighbours, opts.outlier_std_ratio);
    counts.outliers = candidates.len() - kept.len();
    let clusters = dbscan(&w.voxels, &kept, opts.cluster_eps_m, opts.cluster_min_points);
    counts.clusters = clusters.len();
    let largest = clusters.first().map_or(0, Vec::len);
    if largest < opts.min_object_voxels {
        return Err(SegmentFailure::NoObject { largest });
    }
    if one_object
        && let Some(second) = clusters.get(1)
        && second.len() >= opts.min_object_voxels
        && second.len() as f64 >= opts.second_cluster_fraction * largest as f64
    {
        return Err(SegmentFailure::TwoObjects { sizes: [largest, second.len()] });
    }
    counts.object_voxels = largest;
    let mut in_object = vec![false; w.voxels.len()];
    for &v in &clusters[0] {
        in_object[v] = true;
    }
    Ok(w.inside.iter().zip(&w.voxel_of).filter(|(_, v)| in_object[**v]).map(|(i, _)| *i).collect())
}

/// The centroid of each occupied voxel of `cloud[inside]`, in order of first occupation, and
/// each inside point's voxel.
fn voxelise(cloud: &[Point3<f64>], inside: &[usize], voxel_m: f64) -> (Vec<Point3<f64>>, Vec<usize>) {
    let mut index: HashMap<[i64; 3], usize> = HashMap::new();
    let mut sums: Vec<(Vector3<f64>, usize)> = Vec::new();
    let mut voxel_of = Vec::with_capacity(inside.len());
    for &i in inside {
        let p = cloud[i];
        let key = [0, 1, 2].map(|k| (p[k] / voxel_m).floor() as i64);
        let v = *index.entry(key).or_insert_with(|| {
            sums.push((Vector3::zeros(), 0));
            sums.len() - 1
        });
        sums[v].0 += p.coords;
        sums[v].1 += 1;
        voxel_of.push(v);
    }
    (sums.into_iter().map(|(s, n)| Point3::from(s / n as f64)).collect(), voxel_of)
}

/// The plane of most inliers among `opts.plane_iterations` hypotheses through three points,
/// near horizontal, refined by least squares on its inliers; `None` when no hypothesis holds
/// a tenth of the points.
fn fit_plane<R: Rng + ?Sized>(points: &[Point3<f64>], opts: &SegmentOptions, rng: &mut R) -> Option<Plane> {
    if points.len() < 3 {
        return None;
    }
    let min_cos = opts.plane_max_tilt_deg.to_radians().cos();
    let inliers = |n: &Vector3<f64>, d: f64| {
        points.iter().filter(|p| (n.dot(&p.coords) - d).abs() <= opts.plane_threshold_m).count()
    };
    let mut best: Option<(usize, Vector3<f64>, f64)> = None;
    for _ in 0..opts.plane_iterations {
        let [a, b, c] = [0; 3].map(|_| points[rng.random_range(0..points.len())]);
        let Some(mut n) = (b - a).cross(&(c - a)).try_normalize(1e-12) else { continue };
        if n.z < 0.0 {
            n = -n;
        }
        if n.z < min_cos {
            continue;
        }
        let d = n.dot(&a.coords);
        let count = inliers(&n, d);
        if best.is_none_or(|(c, _, _)| count > c) {
            best = Some((count, n, d));
        }
    }
    let (count, n, d) = best?;
    if count * 10 < points.len() {
        return None;
    }
    // Least squares: the inliers' centroid and their covariance's smallest eigenvector.
    let near: Vec<&Point3<f64>> =
        points.iter().filter(|p| (n.dot(&p.coords) - d).abs() <= opts.plane_threshold_m).collect();
    let mean = near.iter().map(|p| p.coords).sum::<Vector3<f64>>() / near.len() as f64;
    let mut cov = nalgebra::Matrix3::zeros();
    for p in &near {
        let e = p.coords - mean;
        cov += e * e.transpose();
    }
    let eig = cov.symmetric_eigen();
    let mut refined: Vector3<f64> = eig.eigenvectors.column(eig.eigenvalues.imin()).into();
    if refined.z < 0.0 {
        refined = -refined;
    }
    let (n, d) = if refined.z >= min_cos { (refined, refined.dot(&mean)) } else { (n, d) };
    Some(Plane { normal: [n.x, n.y, n.z], offset_m: d })
}

/// `which` less the statistical outliers among them: points whose mean distance to their
/// `k` nearest (among `which`) is more than `ratio` standard deviations above the mean.
fn remove_outliers(points: &[Point3<f64>], which: &[usize], k: usize, ratio: f64) -> Vec<usize> {
    if which.len() <= k {
        return which.to_vec();
    }
    let coords: Vec<[f64; 3]> = which.iter().map(|&i| points[i].coords.into()).collect();
    let tree: ImmutableKdTree<f64, u64, 3, 32> = ImmutableKdTree::new_from_slice(&coords);
    let want = NonZero::new(k + 1).expect("k + 1 > 0");
    let mean_distance: Vec<f64> = coords
        .iter()
        .map(|q| {
            let near = tree.nearest_n::<SquaredEuclidean>(q, want);
            // The point itself is among them at distance 0.
            near.iter().map(|n| n.distance.sqrt()).sum::<f64>() / k as f64
        })
        .collect();
    let n = mean_distance.len() as f64;
    let mu = mean_distance.iter().sum::<f64>() / n;
    let sd = (mean_distance.iter().map(|d| (d - mu).powi(2)).sum::<f64>() / n).sqrt();
    which.iter().zip(&mean_distance).filter(|(_, d)| **d <= mu + ratio * sd).map(|(i, _)| *i).collect()
}

/// DBSCAN's clusters of `points[which]` (indices into `points`), largest first (ties by their
/// first point).
fn dbscan(points: &[Point3<f64>], which: &[usize], eps_m: f64, min_points: usize) -> Vec<Vec<usize>> {
    use petal_clustering::{Dbscan, Fit};
    if which.is_empty() {
        return Vec::new();
    }
    let data = ndarray::Array2::from_shape_fn((which.len(), 3), |(r, c)| points[which[r]][c]);
    let (clusters, _noise) =
        Dbscan::new(eps_m, min_points, petal_neighbors::distance::Euclidean::default()).fit(&data, None);
    let mut out: Vec<Vec<usize>> =
        clusters.into_values().map(|c| c.into_iter().map(|r| which[r]).collect()).collect();
    for c in &mut out {
        c.sort_unstable();
    }
    out.sort_by(|a, b| b.len().cmp(&a.len()).then(a[0].cmp(&b[0])));
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// A noisy table top at z = 0.4 (a 3 mm grid with 1 mm noise) and, above it, a cylinder's
    /// shell of radius 3 cm and height 10 cm at (0.5, 0), plus `extra` far-off specks.
    fn scene(second: bool) -> Vec<Point3<f64>> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let mut pts = Vec::new();
        let mut jitter = || rng.random_range(-0.001..0.001);
        for i in 0..200 {
            for j in 0..200 {
                let (x, y) = (0.2 + 0.003 * i as f64, -0.3 + 0.003 * j as f64);
                pts.push(Point3::new(x, y, 0.4 + jitter()));
            }
        }
        let mut cylinder = |cx: f64, cy: f64| {
            for a in 0..120 {
                for h in 0..50 {
                    let t = a as f64 / 120.0 * std::f64::consts::TAU;
                    pts.push(Point3::new(cx + 0.03 * t.cos(), cy + 0.03 * t.sin(), 0.402 + 0.002 * h as f64));
                }
            }
        };
        cylinder(0.5, 0.0);
        if second {
            cylinder(0.5, 0.2);
        }
        // Isolated specks above the table (flying pixels, dust).
        for k in 0..5 {
            pts.push(Point3::new(0.3 + 0.05 * k as f64, -0.25, 0.6));
        }
        pts
    }

    #[test]
    fn the_table_goes_and_the_cylinder_stays() {
        let cloud = scene(false);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let s = segment_object(&cloud, &SegmentOptions::default(), &mut rng).unwrap().unwrap();
        assert!((s.plane.offset_m - 0.4).abs() < 1e-3 && s.plane.normal[2] > 0.999, "{:?}", s.plane);
        // Every kept point is the cylinder's; nearly all of the cylinder is kept (its bottom
        // 15 mm, within the plane's margin, go with the table).
        assert!(s.object.iter().all(|p| ((p.x - 0.5).powi(2) + p.y.powi(2)).sqrt() < 0.032 && p.z > 0.41));
        let shell =
            cloud.iter().filter(|p| ((p.x - 0.5).powi(2) + p.y.powi(2)).sqrt() > 0.029 && p.z > 0.42).count();
        assert!(s.object.len() as f64 > 0.95 * shell as f64, "{} of {shell}", s.object.len());
    }

    #[test]
    fn a_bare_table_has_no_object_and_two_cylinders_are_two_objects() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let bare: Vec<Point3<f64>> = scene(false).into_iter().filter(|p| p.z < 0.401).collect();
        let r = segment_object(&bare, &SegmentOptions::default(), &mut rng).unwrap();
        assert!(matches!(r, Err(SegmentFailure::NoObject { .. })), "{r:?}");
        let r = segment_object(&scene(true), &SegmentOptions::default(), &mut rng).unwrap();
        assert!(matches!(r, Err(SegmentFailure::TwoObjects { .. })), "{r:?}");
        let r = segment_object(&[Point3::new(5.0, 5.0, 5.0)], &SegmentOptions::default(), &mut rng).unwrap();
        assert_eq!(r, Err(SegmentFailure::EmptyWorkspace));
        let e = segment_object(&[Point3::new(f64::NAN, 0.0, 0.0)], &SegmentOptions::default(), &mut rng);
        assert!(e.unwrap_err().to_string().contains("not finite"));
        let bad = SegmentOptions { voxel_m: -1.0, ..SegmentOptions::default() };
        assert!(segment_object(&bare, &bad, &mut rng).unwrap_err().to_string().contains("voxel_m"));
    }

    #[test]
    fn a_floating_cylinder_keeps_its_shell_and_loses_the_specks() {
        // The scene without its table: the cylinder and the specks.
        let cloud: Vec<Point3<f64>> = scene(true).into_iter().filter(|p| p.z > 0.401).collect();
        let Isolated { object, object_indices: indices, counts } =
            isolate_object(&cloud, &SegmentOptions::default()).unwrap().unwrap();
        // Of two cylinders the larger (here equal: the first found) is kept whole, nothing else.
        assert_eq!(indices.len(), object.len());
        assert!(counts.clusters >= 2 && counts.plane_inliers == 0, "{counts:?}");
        let first = object.iter().all(|p| ((p.x - 0.5).powi(2) + p.y.powi(2)).sqrt() < 0.032);
        let second = object.iter().all(|p| ((p.x - 0.5).powi(2) + (p.y - 0.2).powi(2)).sqrt() < 0.032);
        assert!(first ^ second, "one cylinder, not both");
        assert!(object.len() > 120 * 50 * 95 / 100 && object.len() <= 120 * 50, "{}", object.len());
        assert!(object.iter().all(|p| p.z < 0.6), "no speck");
        let r = isolate_object(&[Point3::new(0.5, 0.0, 0.5)], &SegmentOptions::default()).unwrap();
        assert!(matches!(r, Err(SegmentFailure::NoObject { .. })), "{r:?}");
    }
}
