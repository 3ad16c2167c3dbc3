//! A signed distance grid of an object (m; negative inside), with trilinear lookup and its
//! gradient: the planner's collision cost reads it. Built from the exact point-to-mesh
//! distance, signed by the mesh's angle-weighted pseudo-normals (parry3d), so the sign is right
//! inside thin hollow walls too.

use nalgebra::{Point3, Vector3};
use parry3d::query::PointQuery;
use parry3d::shape::TriMeshFlags;
use rayon::prelude::*;

use super::mesh::{TriMesh, parry_vector};
use crate::geometry::grid::Lattice;
use crate::{Error, Result};

/// A regular grid of signed distances.
#[derive(Debug, Clone, PartialEq)]
pub struct SdfGrid {
    /// Where the samples are.
    pub lattice: Lattice,
    /// Signed distances, in the lattice's order (x fastest, then y, then z).
    pub values: Vec<f32>,
}

/// Resolution and reach of an [`SdfGrid`]; the default chooses both from the object's size.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SdfGridOptions {
    /// Sample spacing (m); `None`: the object's longest side over 64.
    pub cell_m: Option<f64>,
    /// Margin around the object's bounds (m); `None`: half its longest side, at least 5 cm.
    pub padding_m: Option<f64>,
}

impl SdfGrid {
    /// Samples the signed distance of a closed mesh.
    pub fn from_mesh(mesh: &TriMesh, opts: &SdfGridOptions) -> Result<Self> {
        let topo = mesh.topology();
        if !topo.is_watertight() {
            return Err(Error::invalid(
                "mesh for a signed distance grid",
                format!("is not watertight: {topo:?}"),
            ));
        }
        let (lo, hi) = mesh.bounds()?;
        let longest = (hi - lo).max();
        let cell_m = opts.cell_m.unwrap_or(longest / 64.0);
        let padding = opts.padding_m.unwrap_or((0.5 * longest).max(0.05));
        let lattice = Lattice::covering(&lo, &hi, cell_m, padding, "distance grid")?;
        let shape = mesh.to_parry_with(TriMeshFlags::ORIENTED)?;
        let values: Vec<f32> = (0..lattice.len())
            .into_par_iter()
            .map(|i| {
                let q = parry_vector(&lattice.node_at(i));
                let proj = shape.project_local_point(q, false);
                let d = (proj.point - q).length();
                if proj.is_inside { -d } else { d }
            })
            .collect();
        Ok(SdfGrid { lattice, values })
    }

    /// An approximate distance field from a point cloud alone (the unknown-object case): the
    /// distance to the nearest point minus `radius_m`, so the cloud stands for a surface
    /// `radius_m` thick. A partial cloud has no inside: this is a clearance, not a true signed
    /// distance, and it is negative only within `radius_m` of a point. Samples every `cell_m`,
    /// `padding_m` around the cloud's bounds.
    pub fn from_points(points: &[Point3<f64>], cell_m: f64, padding_m: f64, radius_m: f64) -> Result<Self> {
        Self::from_points_with_inside(points, cell_m, padding_m, radius_m, |_| false)
    }

    /// [`Self::from_points`] with an inside: where `inside(node)` holds (what no camera saw
    /// through, [`crate::perception::FreeSpace`]), the value is minus the distance to the nearest
    /// point minus `radius_m`, so the grid is a signed distance of the cloud's surface made
    /// `radius_m` thick, continuous across it, and a hand deep in the object is deep in the grid.
    pub fn from_points_with_inside(
        points: &[Point3<f64>],
        cell_m: f64,
        padding_m: f64,
        radius_m: f64,
        inside: impl Fn(&Point3<f64>) -> bool + Sync,
    ) -> Result<Self> {
        if points.is_empty() {
            return Err(Error::invalid("point cloud for a distance grid", "is empty"));
        }
        if !points.iter().all(|p| p.coords.iter().all(|c| c.is_finite())) {
            return Err(Error::invalid("point cloud for a distance grid", "has a non-finite point"));
        }
        if !(cell_m > 0.0 && cell_m.is_finite() && padding_m >= 0.0 && radius_m >= 0.0) {
            return Err(Error::invalid(
                "distance grid options",
                format!("cell {cell_m}, padding {padding_m}, radius {radius_m}"),
            ));
        }
        let (lo, hi) = crate::geometry::grid::bounds_of(points)
            .ok_or_else(|| Error::invalid("point cloud for a distance grid", "is empty"))?;
        let lattice = Lattice::covering(&lo, &hi, cell_m, padding_m, "distance grid")?;
        // The nearest point of each node by kiddo's k-d tree ([`Self::from_points_exhaustive`]
        // is the reference it is tested against).
        let coords: Vec<[f64; 3]> = points.iter().map(|p| [p.x, p.y, p.z]).collect();
        let tree: kiddo::immutable::float::kdtree::ImmutableKdTree<f64, u64, 3, 32> =
            kiddo::immutable::float::kdtree::ImmutableKdTree::new_from_slice(&coords);
        let values: Vec<f32> = (0..lattice.len())
            .into_par_iter()
            .map(|i| {
                let q = lattice.node_at(i);
                let near = tree.nearest_one::<kiddo::float::distance::SquaredEuclidean>(&[q.x, q.y, q.z]);
                let d = near.distance.sqrt();
                (if inside(&q) { -d - radius_m } else { d - radius_m }) as f32
            })
            .collect();
        Ok(SdfGrid { lattice, values })
    }

    /// [`Self::from_points`] by an exhaustive search over the points for every node: the
    /// reference of the k-d tree's path (O(nodes x points)).
    pub fn from_points_exhaustive(
        points: &[Point3<f64>],
        cell_m: f64,
        padding_m: f64,
        radius_m: f64,
    ) -> Result<Self> {
        let mut grid = Self::from_points(points, cell_m, padding_m, radius_m)?;
        let lattice = grid.lattice;
        grid.values = (0..lattice.len())
            .into_par_iter()
            .map(|i| {
                let q = lattice.node_at(i);
                let d2 = points.iter().map(|p| (p - q).norm_squared()).fold(f64::INFINITY, f64::min);
                (d2.sqrt() - radius_m) as f32
            })
            .collect();
        Ok(grid)
    }

    /// Lowers every node's value to `f(node)` where that is smaller: the union of the grid's
    /// obstacle with another given by its signed distance (a table's half-space below its plane).
    pub fn union_with(&mut self, f: impl Fn(&Point3<f64>) -> f64 + Sync) {
        let lattice = self.lattice;
        self.values.par_iter_mut().enumerate().for_each(|(i, v)| {
            let d = f(&lattice.node_at(i)) as f32;
            if d < *v {
                *v = d;
            }
        });
    }

    fn at(&self, x: usize, y: usize, z: usize) -> f64 {
        self.values[self.lattice.index(x, y, z)] as f64
    }

    /// The signed distance at `p` (m) and its gradient, by trilinear interpolation. Outside the
    /// grid the value at the nearest grid point is extended by the distance to the grid
    /// (an upper bound that keeps growing away from the object), and the gradient points away.
    pub fn distance_and_gradient(&self, p: &Point3<f64>) -> (f64, Vector3<f64>) {
        let mut u = [0.0f64; 3];
        let mut outside = Vector3::zeros();
        let Lattice { origin, cell_m, dims } = self.lattice;
        for k in 0..3 {
            let max = (dims[k] - 1) as f64;
            let t = (p[k] - origin[k]) / cell_m;
            let c = t.clamp(0.0, max);
            outside[k] = (t - c) * cell_m;
            u[k] = c;
        }
        // `u` is clamped to [0, max] (or NaN, which casts to 0 as its floor does): the cast is
        // its floor, without a call into libm where the build has no SSE4.1.
        let i = [0, 1, 2].map(|k| (u[k] as usize).min(dims[k].saturating_sub(2)));
        let f = [0, 1, 2].map(|k| u[k] - i[k] as f64);
        let c = |dx: usize, dy: usize, dz: usize| self.at(i[0] + dx, i[1] + dy, i[2] + dz);
        let (fx, fy, fz) = (f[0], f[1], f[2]);
        let c00 = c(0, 0, 0) * (1.0 - fx) + c(1, 0, 0) * fx;
        let c10 = c(0, 1, 0) * (1.0 - fx) + c(1, 1, 0) * fx;
        let c01 = c(0, 0, 1) * (1.0 - fx) + c(1, 0, 1) * fx;
        let c11 = c(0, 1, 1) * (1.0 - fx) + c(1, 1, 1) * fx;
        let c0 = c00 * (1.0 - fy) + c10 * fy;
        let c1 = c01 * (1.0 - fy) + c11 * fy;
        let value = c0 * (1.0 - fz) + c1 * fz;
        // Derivatives of the trilinear interpolant.
        let dx = {
            let d00 = c(1, 0, 0) - c(0, 0, 0);
            let d10 = c(1, 1, 0) - c(0, 1, 0);
            let d01 = c(1, 0, 1) - c(0, 0, 1);
            let d11 = c(1, 1, 1) - c(0, 1, 1);
            ((d00 * (1.0 - fy) + d10 * fy) * (1.0 - fz) + (d01 * (1.0 - fy) + d11 * fy) * fz) / cell_m
        };
        let dy = ((c10 - c00) * (1.0 - fz) + (c11 - c01) * fz) / cell_m;
        let dz = (c1 - c0) / cell_m;
        let out = outside.norm();
        if out > 0.0 { (value + out, outside / out) } else { (value, Vector3::new(dx, dy, dz)) }
    }

    /// The signed distance at `p` (m); see [`SdfGrid::distance_and_gradient`].
    pub fn distance(&self, p: &Point3<f64>) -> f64 {
        self.distance_and_gradient(p).0
    }
}
