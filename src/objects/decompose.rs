//! Convex decomposition for MuJoCo, which collides a mesh geom as its convex hull (that would
//! fill a mug or a bowl): V-HACD from parry3d splits the object into convex parts so that the
//! simulated cavity, rim and handle are really there.

use nalgebra::Point3;
use parry3d::shape::ConvexPolyhedron;
use parry3d::transformation::vhacd::{VHACD, VHACDParameters};

use super::mesh::TriMesh;
use crate::{Error, Result};

/// Settings of [`decompose`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DecomposeOptions {
    /// Voxels along the longest side of the object.
    pub resolution: u32,
    /// Largest concavity (m, relative to the object's size as V-HACD measures it) left in a part.
    pub concavity: f32,
    /// At most this many parts.
    pub max_parts: u32,
}

impl Default for DecomposeOptions {
    /// Chosen on bowl and mug seed 0: summed part volume 1.09x and 1.06x the mesh's with 84 and
    /// 50 parts, in 2.7 s and 1.4 s; resolution 96 or concavity 0.002 left the bowl at 1.14x.
    fn default() -> Self {
        DecomposeOptions { resolution: 128, concavity: 0.001, max_parts: 96 }
    }
}

/// How well the parts cover the mesh.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CoverReport {
    /// Number of convex parts.
    pub parts: usize,
    /// Summed volume of the parts (m^3); overlaps count twice.
    pub parts_volume_m3: f64,
    /// Volume of the mesh (m^3).
    pub mesh_volume_m3: f64,
    /// `parts_volume_m3 / mesh_volume_m3`.
    pub volume_ratio: f64,
}

/// A mesh whose convex hull is at most this much larger is treated as convex.
pub const CONVEX_RATIO: f64 = 1.01;

/// The error of a parry routine that panicked on this mesh.
fn decomposition_failed(what: &str, panic: Box<dyn std::any::Any + Send>) -> Error {
    let why = panic
        .downcast_ref::<String>()
        .cloned()
        .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
        .unwrap_or_else(|| "no message".into());
    Error::invalid(
        "convex decomposition",
        format!("{what} failed on this mesh (parry3d: {why}); try another seed, cell size or mesh"),
    )
}

thread_local! {
    /// Set while this thread runs a parry routine whose panic becomes an error.
    static QUIET: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Runs `f` catching its panic, without the panic hook printing it on this thread: parry's
/// message goes into the error instead (other threads' panics print as before). The hook is
/// wrapped once, around whatever hook the process had.
fn catch_quietly<T>(f: impl FnOnce() -> T) -> std::thread::Result<T> {
    static WRAP: std::sync::Once = std::sync::Once::new();
    WRAP.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !QUIET.with(|q| q.get()) {
                previous(info);
            }
        }));
    });
    QUIET.with(|q| q.set(true));
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
    QUIET.with(|q| q.set(false));
    result
}

/// parry's convex hull of `points`, its panic turned into an error naming `what`.
fn hull_of(
    points: &[parry3d::math::Vector],
    what: &str,
) -> Result<(Vec<parry3d::math::Vector>, Vec<[u32; 3]>)> {
    catch_quietly(|| parry3d::transformation::convex_hull(points)).map_err(|e| decomposition_failed(what, e))
}

/// A convex part as parry3d's convex polyhedron (what the hand's collider tests), from its
/// vertices in single precision, sorted and deduplicated first so that the part built in memory
/// and the part read back from its file (whose reader numbers vertices by first use) give the
/// same polyhedron: parry's hull of near-coplanar points depends on their order. `None` when
/// parry refuses it (flat, empty, or a T-junction).
pub fn part_polyhedron(part: &TriMesh) -> Option<ConvexPolyhedron> {
    let mut points: Vec<parry3d::math::Vector> =
        part.vertices.iter().map(super::mesh::parry_vector).collect();
    points.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)).then(a.z.total_cmp(&b.z)));
    points.dedup();
    catch_quietly(|| ConvexPolyhedron::from_convex_hull(&points)).ok().flatten()
}

/// Splits a closed mesh into convex parts (each a closed, outward-facing hull), with a report of
/// how well they cover it. A mesh within [`CONVEX_RATIO`] of its convex hull's volume is one part.
pub fn decompose(mesh: &TriMesh, opts: &DecomposeOptions) -> Result<(Vec<TriMesh>, CoverReport)> {
    let mesh_volume = mesh.signed_volume();
    if mesh_volume.is_nan() || mesh_volume <= 0.0 {
        return Err(Error::invalid("mesh to decompose", format!("volume {mesh_volume} m^3 is not positive")));
    }
    let points: Vec<parry3d::math::Vector> = mesh.vertices.iter().map(super::mesh::parry_vector).collect();
    // A convex object is its own hull: one part, where V-HACD would cut it into dozens (each
    // a contact pair more for MuJoCo to test).
    let (hull_verts, hull_tris) = hull_of(&points, "the mesh's convex hull")?;
    let mut hull = TriMesh {
        vertices: hull_verts.iter().map(|v| Point3::new(v.x as f64, v.y as f64, v.z as f64)).collect(),
        triangles: hull_tris,
    };
    if hull.signed_volume() < 0.0 {
        hull.flip();
    }
    let hull_volume = hull.signed_volume();
    if hull_volume <= CONVEX_RATIO * mesh_volume {
        let report = CoverReport {
            parts: 1,
            parts_volume_m3: hull_volume,
            mesh_volume_m3: mesh_volume,
            volume_ratio: hull_volume / mesh_volume,
        };
        return Ok((vec![hull], report));
    }
    let params = VHACDParameters {
        resolution: opts.resolution,
        concavity: opts.concavity,
        max_convex_hulls: opts.max_parts,
        ..VHACDParameters::default()
    };
    // parry's hull routine panics on some degenerate pieces (an unwrap inside V-HACD's clipping
    // search, seen on a procedural mug): that is this mesh's fault to report, not a crash.
    let hulls = catch_quietly(|| {
        VHACD::decompose(&params, &points, &mesh.triangles, true)
            .compute_exact_convex_hulls(&points, &mesh.triangles)
    })
    .map_err(|e| decomposition_failed("V-HACD", e))?;
    let mut parts = Vec::with_capacity(hulls.len());
    for (verts, tris) in hulls {
        if tris.len() < 4 {
            continue; // a flat or empty piece encloses nothing
        }
        let mut part = TriMesh {
            vertices: verts.iter().map(|v| Point3::new(v.x as f64, v.y as f64, v.z as f64)).collect(),
            triangles: tris,
        };
        if part.signed_volume() < 0.0 {
            part.flip();
        }
        // Slivers (under 1 mm^3) add nothing and MuJoCo refuses meshes of almost no volume.
        if part.signed_volume() < 1e-9 {
            continue;
        }
        // The hand's collider (grasps::hand) rebuilds every part as parry's convex polyhedron
        // from its single-precision points; a long, thin hull can come back with a T-junction
        // parry refuses (procedural bottle 11 at resolution 128: a wall slab 190 mm tall). Such a
        // voxelisation is reported as failed here, for decompose_retrying to try the next.
        if part_polyhedron(&part).is_none() {
            return Err(Error::invalid(
                "convex decomposition",
                format!(
                    "part {} ({:.3e} m^3) is not a convex polyhedron to parry3d in single precision",
                    parts.len(),
                    part.signed_volume()
                ),
            ));
        }
        parts.push(part);
    }
    if parts.is_empty() {
        return Err(Error::invalid("mesh to decompose", "V-HACD produced no convex part"));
    }
    let parts_volume: f64 = parts.iter().map(TriMesh::signed_volume).sum();
    let report = CoverReport {
        parts: parts.len(),
        parts_volume_m3: parts_volume,
        mesh_volume_m3: mesh_volume,
        volume_ratio: parts_volume / mesh_volume,
    };
    Ok((parts, report))
}

/// Voxel resolutions [`decompose_retrying`] tries, in order, after the requested one fails.
pub const RETRY_RESOLUTIONS: [u32; 4] = [120, 136, 112, 144];

/// [`decompose`], retried at the resolutions of [`RETRY_RESOLUTIONS`] when parry's V-HACD fails
/// on a voxelisation (its clipping-plane search unwraps a convex hull that a degenerate cut
/// can make fail: procedural mug seed 2 at resolution 128) or leaves a part parry cannot
/// collide (procedural bottle 11 at 128). Returns the options that
/// succeeded, to be recorded with the parts; the error of the first attempt if none did.
pub fn decompose_retrying(
    mesh: &TriMesh,
    opts: &DecomposeOptions,
) -> Result<(Vec<TriMesh>, DecomposeOptions, CoverReport)> {
    let first = match decompose(mesh, opts) {
        Ok((parts, report)) => return Ok((parts, *opts, report)),
        Err(e) => e,
    };
    let mut failed = opts.resolution;
    for resolution in RETRY_RESOLUTIONS.into_iter().filter(|&r| r != opts.resolution) {
        eprintln!("convex decomposition failed at resolution {failed} ({first}); retrying at {resolution}");
        failed = resolution;
        let retry = DecomposeOptions { resolution, ..*opts };
        match decompose(mesh, &retry) {
            Ok((parts, report)) => return Ok((parts, retry, report)),
            Err(_) => continue,
        }
    }
    Err(first)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_convex_mesh_is_one_part_its_own_hull() {
        let (parts, report) =
            decompose(&TriMesh::cylinder(0.03, 0.1, 32), &DecomposeOptions::default()).unwrap();
        assert_eq!(parts.len(), 1);
        assert!((report.volume_ratio - 1.0).abs() < 1e-6, "{report:?}");
    }
}
