//! Objects: procedural shape families (bottles, bowls, mugs) made from a seed and imported
//! meshes, as watertight triangle meshes in the object frame (base on z = 0, axis of revolution
//! on z); their convex parts for MuJoCo, their signed distance grids, and asset folders on disk.
//!
//! The stages: [`family`] -> [`mesher`] -> [`mesh::TriMesh`] (or [`import`]) ->
//! ([`repair`] splits non-manifold edges and caps small holes) -> [`decompose`] -> [`asset::ObjectAsset`] (saved, loaded, placed into MuJoCo by [`mjcf`]);
//! [`sdf_grid`] for the planner.

pub mod asset;
pub mod decompose;
pub mod family;
pub mod import;
pub mod mesh;
pub mod mesher;
pub mod mjcf;
pub mod repair;
pub mod sdf_grid;
pub mod shape_sdf;

pub use family::{Family, ShapeParams};
pub use mesh::TriMesh;

use crate::Result;

/// Default mesh resolution (m): 1.5 mm resolves a 4 mm wall with 2.7 cells.
pub const DEFAULT_CELL_M: f64 = 0.0015;

/// Makes the mesh of a family member at `cell_m` resolution.
pub fn make_mesh(params: &ShapeParams, cell_m: f64) -> Result<TriMesh> {
    let sdf = params.sdf();
    let (lo, hi) = params.bounds();
    mesher::mesh_sdf(|p| sdf.distance(p), lo, hi, cell_m)
}
