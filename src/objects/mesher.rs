//! Signed distance -> triangle mesh, by naive surface nets (the fast-surface-nets crate) on a
//! regular grid. A closed zero set inside the padded grid gives a closed mesh.

use fast_surface_nets::ndshape::{RuntimeShape, Shape};
use fast_surface_nets::{SurfaceNetsBuffer, surface_nets};
use nalgebra::Point3;

use super::mesh::TriMesh;
use crate::{Error, Result};

/// Sub-cell offsets of the sampling grid tried in turn (see [`mesh_sdf`]).
const GRID_OFFSETS: [f64; 5] = [0.37, 0.61, 0.13, 0.83, 0.29];

/// Meshes the zero set of `sdf` inside the box `lo..hi` (m), sampled every `cell_m` metres
/// with three empty cells of padding on every side, into a watertight mesh whose triangles
/// face outward (the orientation is checked by the signed volume and flipped when needed).
///
/// The grid is offset a fraction of a cell off the box, so that flat faces at round
/// coordinates (a base on z = 0) never fall on grid nodes, where exact zeros make degenerate
/// triangles. Naive surface nets can still join two sheets of a saddle (the inner side of a
/// mug handle) into one cell vertex, a non-manifold edge: the mesh is then remade on the next
/// offset of a fixed list, so the result stays deterministic. An error when none is watertight.
pub fn mesh_sdf(
    sdf: impl Fn([f64; 3]) -> f64 + Sync,
    lo: [f64; 3],
    hi: [f64; 3],
    cell_m: f64,
) -> Result<TriMesh> {
    if !(cell_m > 0.0 && cell_m.is_finite()) {
        return Err(Error::invalid("mesh cell size", format!("{cell_m} m is not positive")));
    }
    let mut last = None;
    for offset in GRID_OFFSETS {
        let mesh = mesh_on_grid(&sdf, lo, hi, cell_m, offset)?;
        let topo = mesh.topology();
        if topo.is_watertight() {
            return Ok(mesh);
        }
        last = Some(topo);
    }
    Err(Error::invalid(
        "signed distance",
        format!("no watertight mesh at {cell_m} m cells on {} grid offsets: {last:?}", GRID_OFFSETS.len()),
    ))
}

fn mesh_on_grid(
    sdf: &(impl Fn([f64; 3]) -> f64 + Sync),
    lo: [f64; 3],
    hi: [f64; 3],
    cell_m: f64,
    offset: f64,
) -> Result<TriMesh> {
    let pad = (3.0 + offset) * cell_m;
    let origin = [lo[0] - pad, lo[1] - pad, lo[2] - pad];
    let mut dims = [0u32; 3];
    for k in 0..3 {
        let n = ((hi[k] - lo[k] + 2.0 * pad) / cell_m).ceil() as u64 + 1;
        if !(2..=1024).contains(&n) {
            return Err(Error::invalid(
                "mesh grid",
                format!(
                    "{n} cells along axis {k} (extent {:.3} m at {cell_m} m): outside 2..1024",
                    hi[k] - lo[k]
                ),
            ));
        }
        dims[k] = n as u32;
    }
    let shape = RuntimeShape::<u32, 3>::new(dims);
    let size = shape.size() as usize;
    let samples: Vec<f32> = {
        use rayon::prelude::*;
        (0..size)
            .into_par_iter()
            .map(|i| {
                let [x, y, z] = shape.delinearize(i as u32);
                let p = [
                    origin[0] + x as f64 * cell_m,
                    origin[1] + y as f64 * cell_m,
                    origin[2] + z as f64 * cell_m,
                ];
                sdf(p) as f32
            })
            .collect()
    };
    if samples.iter().any(|v| !v.is_finite()) {
        return Err(Error::numerical("signed distance", "returned a non-finite value"));
    }
    let mut buffer = SurfaceNetsBuffer::default();
    surface_nets(&samples, &shape, [0; 3], [dims[0] - 1, dims[1] - 1, dims[2] - 1], &mut buffer);
    if buffer.indices.is_empty() {
        return Err(Error::invalid("signed distance", "has no zero crossing inside the grid"));
    }
    let vertices = buffer
        .positions
        .iter()
        .map(|p| {
            Point3::new(
                origin[0] + p[0] as f64 * cell_m,
                origin[1] + p[1] as f64 * cell_m,
                origin[2] + p[2] as f64 * cell_m,
            )
        })
        .collect();
    let triangles = buffer.indices.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect();
    let mut mesh = TriMesh { vertices, triangles };
    if mesh.signed_volume() < 0.0 {
        mesh.flip();
    }
    Ok(mesh)
}
