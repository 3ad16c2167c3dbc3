//! The label of a query pose: the per-control-point distance vector to its closest positive
//! grasp, closest by the mean control-point distance (docs/protocol.md), every positive counted also
//! in its 180-degree flipped copy.
//!
//! The mean control-point distance is the L1 distance between the 15 stacked control-point
//! coordinates of two poses (divided by 5), so the nearest grasp is an L1 nearest neighbour in
//! 15 dimensions: found with a k-d tree (kiddo, Manhattan metric), or by a blocked brute force
//! kept as the reference and for the benchmark that compares them.

use kiddo::float::distance::Manhattan;
use kiddo::float::kdtree::KdTree;
use nalgebra::Point3;
use rayon::prelude::*;

use crate::geometry::Pose;
use crate::geometry::grasp::{N_CONTROL_POINTS, control_points, flip_about_approach};
use crate::{Error, Result};

/// Stacked control-point coordinates of a pose (15 numbers).
pub const DIM: usize = 3 * N_CONTROL_POINTS;

/// A per-control-point distance vector (m).
pub type Label = [f64; N_CONTROL_POINTS];

/// The 15 stacked control-point coordinates of `pose`.
pub fn stacked_points(pose: &Pose) -> [f64; DIM] {
    let pts: [Point3<f64>; N_CONTROL_POINTS] = control_points(pose);
    std::array::from_fn(|i| pts[i / 3][i % 3])
}

/// Per-point L1 distances between two stacked control-point vectors.
fn per_point(a: &[f64; DIM], b: &[f64; DIM]) -> Label {
    std::array::from_fn(|k| (0..3).map(|c| (a[3 * k + c] - b[3 * k + c]).abs()).sum())
}

/// How [`GraspSet::nearest`] searches.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Search {
    /// The k-d tree (64 points a leaf: 16 and 32 were slower, and so were kiddo's immutable
    /// tree and a single-precision tree refined exactly; benches/grasp_data.rs).
    Tree,
    /// Every grasp, in blocks.
    BruteForce,
}

/// The positive grasps (and their flips) prepared for nearest-grasp queries.
pub struct GraspSet {
    poses: Vec<Pose>,
    points: Vec<[f64; DIM]>,
    tree: KdTree<f64, u64, DIM, 64, u32>,
}

impl std::fmt::Debug for GraspSet {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GraspSet").field("grasps", &self.poses.len()).finish()
    }
}

impl GraspSet {
    /// The set of `positives` and their flipped copies (entry `2i` is positive `i`, `2i + 1`
    /// its flip). An error if there are none.
    pub fn new(positives: &[Pose]) -> Result<Self> {
        if positives.is_empty() {
            return Err(Error::invalid(
                "positive grasps",
                "there are none to label queries against (relabel more candidates, or use unfiltered positives)",
            ));
        }
        let poses: Vec<Pose> = positives.iter().flat_map(|g| [*g, flip_about_approach(g)]).collect();
        let points: Vec<[f64; DIM]> = poses.iter().map(stacked_points).collect();
        let mut tree: KdTree<f64, u64, DIM, 64, u32> = KdTree::with_capacity(points.len());
        for (i, p) in points.iter().enumerate() {
            tree.add(p, i as u64);
        }
        Ok(GraspSet { poses, points, tree })
    }

    /// Grasps in the set (twice the positives).
    pub fn len(&self) -> usize {
        self.poses.len()
    }

    /// Whether the set is empty (never, by construction).
    pub fn is_empty(&self) -> bool {
        self.poses.is_empty()
    }

    /// Grasp `i` of the set.
    pub fn pose(&self, i: usize) -> &Pose {
        &self.poses[i]
    }

    /// The closest grasp to `query` and the label (per-point distances to it). Ties go to the
    /// lower index.
    pub fn nearest(&self, query: &Pose, search: Search) -> (usize, Label) {
        let q = stacked_points(query);
        let best = match search {
            Search::Tree => self.tree.nearest_one::<Manhattan>(&q).item as usize,
            Search::BruteForce => self.brute_force(&q),
        };
        (best, per_point(&q, &self.points[best]))
    }

    fn brute_force(&self, q: &[f64; DIM]) -> usize {
        let mut best = (f64::INFINITY, 0usize);
        for (i, p) in self.points.iter().enumerate() {
            // Partial sums stop a grasp as soon as it cannot win.
            let mut d = 0.0;
            for c in 0..DIM {
                d += (q[c] - p[c]).abs();
                if d >= best.0 {
                    break;
                }
            }
            if d < best.0 {
                best = (d, i);
            }
        }
        best.1
    }

    /// Labels of many queries, on every core.
    pub fn label_all(&self, queries: &[Pose], search: Search) -> Vec<(usize, Label)> {
        queries.par_iter().with_min_len(1024).map(|q| self.nearest(q, search)).collect()
    }
}
