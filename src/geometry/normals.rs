//! Surface normals of a point cloud: the direction of least spread of each point's nearest
//! neighbours (PCA), found through kiddo's k-d tree; the grasp detector and the centring's
//! contact check share them.

use kiddo::float::distance::SquaredEuclidean;
use kiddo::float::kdtree::KdTree;
use nalgebra::{Matrix3, Point3, Vector3};

/// A point as kiddo's key.
pub fn key(p: &Point3<f64>) -> [f64; 3] {
    [p.x, p.y, p.z]
}

/// The unit normal of the cloud's surface at `p` (PCA of its `k` nearest points in `tree`, which
/// holds `cloud`): the direction of least spread, its sign arbitrary.
pub fn pca_normal(
    p: &Point3<f64>,
    cloud: &[Point3<f64>],
    tree: &KdTree<f64, u64, 3, 32, u32>,
    k: usize,
) -> Vector3<f64> {
    let near = tree.nearest_n::<SquaredEuclidean>(&key(p), k);
    let mean = near.iter().map(|n| cloud[n.item as usize].coords).sum::<Vector3<f64>>() / near.len() as f64;
    let mut cov = Matrix3::zeros();
    for n in &near {
        let d = cloud[n.item as usize].coords - mean;
        cov += d * d.transpose();
    }
    let eig = cov.symmetric_eigen();
    eig.eigenvectors.column(eig.eigenvalues.imin()).into()
}

/// Refuses a cloud, named `what`, with fewer than the `k` points a normal is found from.
pub fn check_neighbours(cloud: &[Point3<f64>], k: usize, what: &str) -> crate::Result<()> {
    if cloud.len() < k {
        return Err(crate::Error::invalid(
            what,
            format!("has {} points, fewer than the {k} neighbours of a normal", cloud.len()),
        ));
    }
    Ok(())
}

/// A k-d tree of `cloud`'s points, each keyed by its index.
pub fn cloud_tree(cloud: &[Point3<f64>]) -> KdTree<f64, u64, 3, 32, u32> {
    let mut tree: KdTree<f64, u64, 3, 32, u32> = KdTree::with_capacity(cloud.len());
    for (i, p) in cloud.iter().enumerate() {
        tree.add(&key(p), i as u64);
    }
    tree
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_normal_of_a_tilted_plane_is_its_normal_and_a_sphere_s_is_radial() {
        // A plane through the origin whose normal is (1, 2, 2) / 3, points 1 mm apart.
        let n = Vector3::new(1.0, 2.0, 2.0) / 3.0;
        let (u, v) =
            (Vector3::new(2.0, -1.0, 0.0).normalize(), n.cross(&Vector3::new(2.0, -1.0, 0.0).normalize()));
        let plane: Vec<Point3<f64>> = (-10..=10)
            .flat_map(|i| {
                (-10..=10).map(move |j| Point3::from(u * (0.001 * i as f64) + v * (0.001 * j as f64)))
            })
            .collect();
        let tree = cloud_tree(&plane);
        let found = pca_normal(&plane[220], &plane, &tree, 16);
        assert!(found.dot(&n).abs() > 1.0 - 1e-9, "{found}");
        // A sphere of 30 mm: the normal at a point is along its radius.
        let sphere: Vec<Point3<f64>> = (0..2000)
            .map(|i| {
                let (z, a) = (1.0 - 2.0 * (i as f64 + 0.5) / 2000.0, 2.399963 * i as f64);
                let r = (1.0 - z * z).sqrt();
                Point3::new(0.03 * r * a.cos(), 0.03 * r * a.sin(), 0.03 * z)
            })
            .collect();
        let tree = cloud_tree(&sphere);
        let p = sphere[777];
        assert!(pca_normal(&p, &sphere, &tree, 16).dot(&p.coords.normalize()).abs() > 0.99);
    }
}
