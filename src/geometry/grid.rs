//! A regular lattice of sample points: where grid values live (the signed distance grid, the
//! decoded occupancy), the box-to-lattice rule and the node indexing in one place. Pure maths.

use nalgebra::{Point3, Vector3};

use crate::{Error, Result};

/// The most nodes a lattice may have (64M: 256 MB of f32 values).
pub const MAX_NODES: usize = 64_000_000;

/// The axis-aligned bounds (min, max) of `points`; `None` for none.
pub fn bounds_of<'a>(
    points: impl IntoIterator<Item = &'a Point3<f64>>,
) -> Option<(Point3<f64>, Point3<f64>)> {
    points.into_iter().fold(None, |b, p| match b {
        None => Some((*p, *p)),
        Some((lo, hi)) => Some((lo.inf(p), hi.sup(p))),
    })
}

/// Whether `p` lies within the bounds `lo`..`hi` (faces included), as [`bounds_of`] gives them.
pub fn within(p: &Point3<f64>, lo: &Point3<f64>, hi: &Point3<f64>) -> bool {
    (0..3).all(|a| p[a] >= lo[a] && p[a] <= hi[a])
}

/// Nodes `origin + (i, j, k) * cell_m` for `i < dims[0]`, `j < dims[1]`, `k < dims[2]`; values on
/// it are stored x fastest, then y, then z.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lattice {
    /// Position of node (0, 0, 0) (m).
    pub origin: Point3<f64>,
    /// Spacing of the nodes (m).
    pub cell_m: f64,
    /// Nodes along x, y, z.
    pub dims: [usize; 3],
}

impl Lattice {
    /// The lattice of spacing `cell_m` from `lo - padding_m` that covers `hi + padding_m` (its
    /// last node at or beyond it); `what` names it in errors. Refused beyond [`MAX_NODES`].
    pub fn covering(
        lo: &Point3<f64>,
        hi: &Point3<f64>,
        cell_m: f64,
        padding_m: f64,
        what: &str,
    ) -> Result<Self> {
        if !(cell_m > 0.0 && cell_m.is_finite() && padding_m >= 0.0 && padding_m.is_finite()) {
            return Err(Error::invalid(what, format!("cell {cell_m} m, padding {padding_m} m")));
        }
        if !(lo.iter().chain(hi.iter()).all(|c| c.is_finite()) && (0..3).all(|k| hi[k] >= lo[k])) {
            return Err(Error::invalid(what, format!("box {lo:?} .. {hi:?} is not a finite box")));
        }
        let origin = lo - Vector3::repeat(padding_m);
        let dims = [0, 1, 2].map(|k| (((hi[k] - lo[k]) + 2.0 * padding_m) / cell_m).ceil() as usize + 1);
        let total = dims.iter().try_fold(1usize, |acc, &d| acc.checked_mul(d));
        if total.is_none_or(|t| t > MAX_NODES) {
            return Err(Error::invalid(what, format!("{dims:?} nodes is too many; use a coarser cell")));
        }
        Ok(Lattice { origin, cell_m, dims })
    }

    /// The number of nodes.
    pub fn len(&self) -> usize {
        self.dims[0] * self.dims[1] * self.dims[2]
    }

    /// Whether the lattice has no node.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The storage index of node `(i, j, k)`.
    pub fn index(&self, i: usize, j: usize, k: usize) -> usize {
        i + self.dims[0] * (j + self.dims[1] * k)
    }

    /// The node `(i, j, k)` stored at index `n`.
    pub fn ijk(&self, n: usize) -> (usize, usize, usize) {
        (n % self.dims[0], (n / self.dims[0]) % self.dims[1], n / (self.dims[0] * self.dims[1]))
    }

    /// The position of node `(i, j, k)`.
    pub fn node(&self, i: usize, j: usize, k: usize) -> Point3<f64> {
        self.origin + Vector3::new(i as f64, j as f64, k as f64) * self.cell_m
    }

    /// The position of the node stored at index `n`.
    pub fn node_at(&self, n: usize) -> Point3<f64> {
        let (i, j, k) = self.ijk(n);
        self.node(i, j, k)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_covering_lattice_reaches_past_the_box_and_indexes_round_trip() {
        // Exact in binary: 1.5 / 0.25 = 6 cells along x, 1.1 / 0.25 rounds up to 5 along y.
        let l = Lattice::covering(&Point3::new(0.0, 0.0, 0.0), &Point3::new(1.0, 0.6, 0.0), 0.25, 0.25, "t")
            .unwrap();
        assert_eq!(l.dims, [7, 6, 3]);
        assert_eq!(l.origin, Point3::new(-0.25, -0.25, -0.25));
        let last = l.node(l.dims[0] - 1, l.dims[1] - 1, l.dims[2] - 1);
        assert!(last.x >= 1.25 && last.y >= 0.85 && last.z >= 0.25, "{last:?}");
        for n in 0..l.len() {
            let (i, j, k) = l.ijk(n);
            assert_eq!(l.index(i, j, k), n);
            assert_eq!(l.node_at(n), l.node(i, j, k));
        }
        assert!(
            Lattice::covering(&Point3::origin(), &Point3::new(10.0, 10.0, 10.0), 1e-3, 0.0, "big").is_err()
        );
        assert!(Lattice::covering(&Point3::origin(), &Point3::new(1.0, 1.0, 1.0), 0.0, 0.0, "zero").is_err());
    }
}
