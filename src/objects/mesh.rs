//! Triangle meshes in metres: the checks every object must pass (closed, consistently oriented,
//! positive volume) and the quantities later stages need.

use std::collections::HashMap;

use nalgebra::{Matrix3, Point3, Vector3};

use crate::{Error, Result};

/// Points drawn uniformly on a mesh's surface: a triangle in proportion to its area, then a
/// uniform point in it (grasp candidates, encoder pretraining's near-surface queries).
pub struct SurfaceSampler<'a> {
    mesh: &'a TriMesh,
    cumulative: Vec<f64>,
}

impl<'a> SurfaceSampler<'a> {
    /// The sampler of `mesh`; an error if it has no area.
    pub fn new(mesh: &'a TriMesh) -> Result<Self> {
        let mut total = 0.0;
        let cumulative = mesh
            .triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| mesh.vertices[i as usize]);
                total += 0.5 * (b - a).cross(&(c - a)).norm();
                total
            })
            .collect();
        if total.is_nan() || total <= 0.0 {
            return Err(Error::invalid("object mesh", "has no surface area to sample points on"));
        }
        Ok(SurfaceSampler { mesh, cumulative })
    }

    /// A uniform surface point and the index of its triangle (three draws from `rng`).
    pub fn sample<R: rand::Rng + ?Sized>(&self, rng: &mut R) -> (Point3<f64>, usize) {
        let total = *self.cumulative.last().expect("non-empty");
        let u = rng.random::<f64>() * total;
        let i = self.cumulative.partition_point(|&c| c < u).min(self.cumulative.len() - 1);
        let [a, b, c] = self.mesh.triangles[i].map(|k| self.mesh.vertices[k as usize]);
        let (mut r1, mut r2) = (rng.random::<f64>(), rng.random::<f64>());
        if r1 + r2 > 1.0 {
            (r1, r2) = (1.0 - r1, 1.0 - r2);
        }
        (a + (b - a) * r1 + (c - a) * r2, i)
    }
}

/// A triangle mesh: vertices in metres and triangles as vertex indices, counter-clockwise seen
/// from outside (so that `(b - a) x (c - a)` points out).
#[derive(Debug, Clone, PartialEq)]
pub struct TriMesh {
    /// Vertex positions (m).
    pub vertices: Vec<Point3<f64>>,
    /// Triangles, as indices into `vertices`.
    pub triangles: Vec<[u32; 3]>,
}

/// What [`TriMesh::topology`] found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Topology {
    /// Edges used by exactly one triangle (holes in the surface).
    pub boundary_edges: usize,
    /// Edges used by more than two triangles.
    pub non_manifold_edges: usize,
    /// Edges whose two triangles run them the same way (inconsistent orientation).
    pub misoriented_edges: usize,
    /// Triangles with a repeated vertex or zero area.
    pub degenerate_triangles: usize,
}

impl Topology {
    /// Closed, manifold and consistently oriented.
    pub fn is_watertight(&self) -> bool {
        self.boundary_edges == 0 && self.non_manifold_edges == 0 && self.misoriented_edges == 0
    }
}

impl TriMesh {
    /// An axis-aligned box centred at the origin with these half extents (m): 8 vertices,
    /// 12 outward triangles.
    pub fn cuboid(half: [f64; 3]) -> Self {
        let vertices = (0..8)
            .map(|i| {
                let s = |bit: usize, k: usize| if (i >> bit) & 1 == 1 { half[k] } else { -half[k] };
                Point3::new(s(0, 0), s(1, 1), s(2, 2))
            })
            .collect();
        let triangles = vec![
            [0, 2, 1],
            [1, 2, 3],
            [4, 5, 6],
            [5, 7, 6],
            [0, 1, 4],
            [1, 5, 4],
            [2, 6, 3],
            [3, 6, 7],
            [0, 4, 2],
            [2, 4, 6],
            [1, 3, 5],
            [3, 7, 5],
        ];
        TriMesh { vertices, triangles }
    }

    /// A closed cylinder about z from z = 0 to `height_m`, `segments` sides: outward triangles.
    pub fn cylinder(radius_m: f64, height_m: f64, segments: usize) -> Self {
        let n = segments.max(3);
        let mut vertices = Vec::with_capacity(2 * n + 2);
        for z in [0.0, height_m] {
            for i in 0..n {
                let a = std::f64::consts::TAU * i as f64 / n as f64;
                vertices.push(Point3::new(radius_m * a.cos(), radius_m * a.sin(), z));
            }
        }
        vertices.push(Point3::new(0.0, 0.0, 0.0));
        vertices.push(Point3::new(0.0, 0.0, height_m));
        let (bottom, top) = (2 * n as u32, 2 * n as u32 + 1);
        let mut triangles = Vec::with_capacity(4 * n);
        let n = n as u32;
        for i in 0..n {
            let j = (i + 1) % n;
            triangles.push([i, j, n + j]);
            triangles.push([i, n + j, n + i]);
            triangles.push([bottom, j, i]);
            triangles.push([top, n + i, n + j]);
        }
        TriMesh { vertices, triangles }
    }

    /// Counts the faults of the surface; see [`Topology`].
    pub fn topology(&self) -> Topology {
        // For each undirected edge: how often it is used in each direction.
        let mut edges: HashMap<(u32, u32), (u32, u32)> = HashMap::with_capacity(self.triangles.len() * 3 / 2);
        let mut t = Topology::default();
        for tri in &self.triangles {
            if tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2] || self.triangle_area(tri) == 0.0 {
                t.degenerate_triangles += 1;
            }
            for k in 0..3 {
                let (a, b) = (tri[k], tri[(k + 1) % 3]);
                let e = edges.entry((a.min(b), a.max(b))).or_default();
                if a < b {
                    e.0 += 1;
                } else {
                    e.1 += 1;
                }
            }
        }
        for &(fwd, back) in edges.values() {
            match fwd + back {
                1 => t.boundary_edges += 1,
                2 if fwd != 1 => t.misoriented_edges += 1,
                2 => {}
                _ => t.non_manifold_edges += 1,
            }
        }
        t
    }

    fn corners(&self, tri: &[u32; 3]) -> [Point3<f64>; 3] {
        tri.map(|i| self.vertices[i as usize])
    }

    fn triangle_area(&self, tri: &[u32; 3]) -> f64 {
        let [a, b, c] = self.corners(tri);
        0.5 * (b - a).cross(&(c - a)).norm()
    }

    /// Signed volume enclosed (m^3), by the divergence theorem: positive for a closed mesh
    /// whose triangles face outward.
    pub fn signed_volume(&self) -> f64 {
        self.triangles
            .iter()
            .map(|tri| {
                let [a, b, c] = self.corners(tri);
                a.coords.dot(&b.coords.cross(&c.coords)) / 6.0
            })
            .sum()
    }

    /// Total surface area (m^2).
    pub fn area(&self) -> f64 {
        self.triangles.iter().map(|t| self.triangle_area(t)).sum()
    }

    /// Axis-aligned bounds (min, max), or an error for an empty mesh.
    pub fn bounds(&self) -> Result<(Point3<f64>, Point3<f64>)> {
        crate::geometry::grid::bounds_of(&self.vertices)
            .ok_or_else(|| Error::invalid("mesh", "has no vertices"))
    }

    /// The centroid of the enclosed volume (m), for a closed mesh of non-zero volume.
    pub fn volume_centroid(&self) -> Option<Point3<f64>> {
        let mut v = 0.0;
        let mut c = Vector3::zeros();
        for tri in &self.triangles {
            let [a, b, cc] = self.corners(tri);
            let dv = a.coords.dot(&b.coords.cross(&cc.coords)) / 6.0;
            v += dv;
            c += (a.coords + b.coords + cc.coords) * (dv / 4.0);
        }
        (v.abs() > 0.0).then(|| Point3::from(c / v))
    }

    /// The inertia tensor (kg m^2) about the volume centroid of the solid at `mass_kg`, uniform
    /// density; for a closed mesh of non-zero volume. Exact for the polyhedron (each triangle's
    /// tetrahedron with the origin integrated in closed form).
    pub fn inertia_about_centroid(&self, mass_kg: f64) -> Option<Matrix3<f64>> {
        let canonical = Matrix3::new(2.0, 1.0, 1.0, 1.0, 2.0, 1.0, 1.0, 1.0, 2.0) / 120.0;
        let mut covariance = Matrix3::zeros();
        let mut volume = 0.0;
        for tri in &self.triangles {
            let [a, b, c] = self.corners(tri);
            let m = Matrix3::from_columns(&[a.coords, b.coords, c.coords]);
            let det = m.determinant();
            volume += det / 6.0;
            covariance += m * canonical * m.transpose() * det;
        }
        if volume.abs() <= 0.0 {
            return None;
        }
        let centroid = self.volume_centroid()?.coords;
        let density = mass_kg / volume;
        // Second moment about the centroid, then I = tr(C) 1 - C.
        let c = covariance * density - centroid * centroid.transpose() * mass_kg;
        Some(Matrix3::identity() * c.trace() - c)
    }

    /// The outward unit normal of each triangle (zero for degenerate ones).
    pub fn triangle_normals(&self) -> Vec<Vector3<f64>> {
        self.triangles
            .iter()
            .map(|tri| {
                let [a, b, c] = self.corners(tri);
                (b - a).cross(&(c - a)).try_normalize(0.0).unwrap_or_else(Vector3::zeros)
            })
            .collect()
    }

    /// Reverses every triangle's orientation.
    pub fn flip(&mut self) {
        for t in &mut self.triangles {
            t.swap(1, 2);
        }
    }

    /// Moves every vertex by `offset` (m).
    pub fn translate(&mut self, offset: &Vector3<f64>) {
        for v in &mut self.vertices {
            *v += offset;
        }
    }

    /// The mesh in parry3d's (f32, glam) form, for ray casts, distances and decomposition.
    pub fn to_parry(&self) -> Result<parry3d::shape::TriMesh> {
        self.to_parry_with(parry3d::shape::TriMeshFlags::empty())
    }

    /// [`TriMesh::to_parry`] with parry's flags (e.g. `ORIENTED` for inside/outside queries).
    pub fn to_parry_with(&self, flags: parry3d::shape::TriMeshFlags) -> Result<parry3d::shape::TriMesh> {
        let verts = self.vertices.iter().map(parry_vector).collect();
        parry3d::shape::TriMesh::with_flags(verts, self.triangles.clone(), flags)
            .map_err(|e| Error::invalid("mesh", format!("parry3d refused it: {e:?}")))
    }
}

/// A point in parry3d's single-precision vector type.
pub fn parry_vector(p: &Point3<f64>) -> parry3d::math::Vector {
    parry3d::math::Vector::new(p.x as f32, p.y as f32, p.z as f32)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A unit cube, 12 outward triangles.
    fn cube() -> TriMesh {
        TriMesh::cuboid([0.5; 3])
    }

    #[test]
    fn cube_is_watertight_with_unit_volume() {
        let c = cube();
        assert!(c.topology().is_watertight(), "{:?}", c.topology());
        assert!((c.signed_volume() - 1.0).abs() < 1e-12);
        assert!((c.area() - 6.0).abs() < 1e-12);
        let centroid = c.volume_centroid().unwrap();
        assert!(centroid.coords.norm() < 1e-12);
    }

    #[test]
    fn box_inertia_matches_the_closed_form() {
        // A 0.2 x 0.4 x 0.6 m box of 3 kg, moved off the origin: I_xx = m (b^2 + c^2) / 12, ...
        let mut b = TriMesh::cuboid([0.1, 0.2, 0.3]);
        b.translate(&Vector3::new(0.5, -1.0, 2.0));
        let i = b.inertia_about_centroid(3.0).unwrap();
        let expect = Matrix3::from_diagonal(&Vector3::new(
            3.0 * (0.16 + 0.36) / 12.0,
            3.0 * (0.04 + 0.36) / 12.0,
            3.0 * (0.04 + 0.16) / 12.0,
        ));
        assert!((i - expect).abs().max() < 1e-12, "{i}");
    }

    #[test]
    fn cylinder_is_watertight_with_the_prism_volume() {
        let c = TriMesh::cylinder(0.025, 0.12, 48);
        assert!(c.topology().is_watertight(), "{:?}", c.topology());
        // A regular 48-gon of circumradius r has area 24 r^2 sin(2 pi / 48).
        let area = 24.0 * 0.025f64.powi(2) * (std::f64::consts::TAU / 48.0).sin();
        assert!((c.signed_volume() - area * 0.12).abs() < 1e-12);
    }

    #[test]
    fn faults_are_counted() {
        let mut c = cube();
        c.triangles.pop();
        let t = c.topology();
        assert_eq!(t.boundary_edges, 3);
        assert!(!t.is_watertight());
        let mut c = cube();
        c.triangles[0].swap(1, 2);
        assert_eq!(c.topology().misoriented_edges, 3);
        let mut c = cube();
        c.flip();
        assert!(c.topology().is_watertight());
        assert!((c.signed_volume() + 1.0).abs() < 1e-12);
    }
}
