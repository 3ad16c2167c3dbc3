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
    /// How deep V-HACD splits: up to 2^(ceil(log2 max_parts) + 1) parts (parry3d's V-HACD does
    /// not merge them back), fewer where every part is already convex enough.
    pub max_parts: u32,
}

impl Default for DecomposeOptions {
    /// Chosen on bowl and mug seed 0: summed part volume 1.09x and 1.06x the mesh's with 84 and
    /// 50 parts, in 2.7 s and 1.4 s; resolution 96 or concavity 0.002 left the bowl at 1.14x.
    fn default() -> Self {
        DecomposeOptions { resolution: 128, concavity: 0.001, max_parts: 96 }
    }
}

impl DecomposeOptions {
    /// Whether these are a decomposition redone for its fit ([`REFINED`]'s concavity and depth,
    /// at any resolution [`decompose_retrying`] took), not the default's.
    pub fn is_refit(&self) -> bool {
        self.concavity == REFINED.concavity && self.max_parts == REFINED.max_parts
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
    /// The 99th percentile of the parts' union's surface outside the mesh (m,
    /// [`FitReport`]); absent in manifests written before it was measured.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fit_p99_m: Option<f64>,
}

/// A decomposition whose union stands out of the mesh by more than this at its 99th
/// percentile ([`FitReport::quantile`]) is redone at [`REFINED`]: parts that fill what the mesh
/// leaves open (V-HACD's parts of YCB's 025_mug filled its cup from 30 mm up, 27 mm out of the
/// mesh at the 99th percentile) make MuJoCo collide, and a trial score the hand against, solid
/// no camera sees. 5 mm keeps the first decomposition of every procedural object the committed
/// results stand on (the worst of 95 measured is 4.2 mm, bowl seed 102; the cached procedural
/// artifacts are keyed without the decomposition), so none of them changes; a tighter bound
/// would need them rebuilt.
pub const FIT_BOUND_M: f64 = 0.005;

/// The settings of a decomposition redone for its fit: a fifth of the concavity and a split
/// four levels deeper (YCB's mug and cups: 99th percentile 1.2-1.5 mm, 270-300 parts).
pub const REFINED: DecomposeOptions =
    DecomposeOptions { resolution: 128, concavity: 0.0002, max_parts: 1024 };

/// Points drawn on the parts' surfaces to measure a decomposition's fit.
pub const FIT_SAMPLES: usize = 20_000;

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
            fit_p99_m: None,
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
        fit_p99_m: None,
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

/// How closely convex parts follow their mesh from outside: the distance outside the mesh of
/// points drawn uniformly on the surface of the parts' union (0 where a point lies inside the
/// mesh). The parts are what MuJoCo collides and what a hand is scored against, the mesh what a
/// camera sees, so this is the solid a camera cannot see.
#[derive(Debug, Clone, PartialEq)]
pub struct FitReport {
    /// Each sample's distance outside the mesh (m), ascending.
    pub outside_m: Vec<f64>,
    /// The samples, object frame, in the order of `outside_m`.
    pub points: Vec<Point3<f64>>,
}

impl FitReport {
    /// The share of the union's surface more than `d_m` outside the mesh.
    pub fn share_outside(&self, d_m: f64) -> f64 {
        let n = self.outside_m.len();
        (n - self.outside_m.partition_point(|&x| x <= d_m)) as f64 / n as f64
    }

    /// The `q`-quantile (0..=1) of the distance outside the mesh (m).
    pub fn quantile(&self, q: f64) -> f64 {
        let n = self.outside_m.len();
        self.outside_m[((q.clamp(0.0, 1.0) * (n - 1) as f64).round() as usize).min(n - 1)]
    }
}

/// [`FitReport`] of `parts` against `mesh` (one object frame) from `samples` points on the parts'
/// surfaces (seeded by `seed`), those inside another part left out (they are not the union's
/// surface). An error when the mesh is not closed, a part is not a convex polyhedron, or no
/// sample lies on the union's surface.
pub fn fit_report(mesh: &TriMesh, parts: &[TriMesh], samples: usize, seed: u64) -> Result<FitReport> {
    use parry3d::query::PointQuery;
    if samples == 0 || samples > 10_000_000 {
        return Err(Error::invalid("fit samples", format!("{samples} is not in 1..=10000000")));
    }
    if !mesh.topology().is_watertight() {
        return Err(Error::invalid("mesh to fit parts to", "is not watertight"));
    }
    let shape = mesh.to_parry_with(parry3d::shape::TriMeshFlags::ORIENTED)?;
    let hulls: Vec<(ConvexPolyhedron, parry3d::bounding_volume::Aabb)> = parts
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let h = part_polyhedron(p).ok_or_else(|| {
                Error::invalid(format!("convex part {i}"), "is not a convex polyhedron to parry3d")
            })?;
            let aabb = h.local_aabb();
            Ok((h, aabb))
        })
        .collect::<Result<_>>()?;
    // One mesh of every part's triangles, each triangle knowing its part.
    let mut all = TriMesh { vertices: Vec::new(), triangles: Vec::new() };
    let mut owner = Vec::new();
    for (i, p) in parts.iter().enumerate() {
        let base = all.vertices.len() as u32;
        all.vertices.extend_from_slice(&p.vertices);
        all.triangles.extend(p.triangles.iter().map(|t| t.map(|v| v + base)));
        owner.extend(std::iter::repeat_n(i, p.triangles.len()));
    }
    let sampler = super::mesh::SurfaceSampler::new(&all)?;
    let mut rng = crate::geometry::random::stream_rng(seed, crate::geometry::random::Stream::Main);
    let mut fit: Vec<(f64, Point3<f64>)> = (0..samples)
        .filter_map(|_| {
            let (p, tri) = sampler.sample(&mut rng);
            let q = super::mesh::parry_vector(&p);
            // Inside another part by more than rounding: not on the union's surface.
            let buried = hulls.iter().enumerate().any(|(j, (h, aabb))| {
                j != owner[tri] && aabb.contains_local_point(q) && {
                    let proj = h.project_local_point(q, false);
                    proj.is_inside && (proj.point - q).length() > 1e-5
                }
            });
            (!buried).then(|| {
                let proj = shape.project_local_point(q, false);
                (if proj.is_inside { 0.0 } else { (proj.point - q).length() as f64 }, p)
            })
        })
        .collect();
    if fit.is_empty() {
        return Err(Error::invalid("convex parts", "no sample lies on the surface of their union"));
    }
    fit.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (outside_m, points) = fit.into_iter().unzip();
    Ok(FitReport { outside_m, points })
}

/// [`decompose_retrying`] at `opts`, its fit measured ([`fit_report`], seed 0) and recorded;
/// redone at [`REFINED`] when its 99th percentile stands out of the mesh by more than
/// [`FIT_BOUND_M`], and the better fitting of the two kept (a warning when even that one is
/// out of bounds). A single part (a convex mesh's own hull) is not measured.
pub fn decompose_fitted(
    mesh: &TriMesh,
    opts: &DecomposeOptions,
) -> Result<(Vec<TriMesh>, DecomposeOptions, CoverReport)> {
    let (parts, used, cover) = decompose_retrying(mesh, opts)?;
    if parts.len() == 1 {
        return Ok((parts, used, cover));
    }
    let p99 = fit_report(mesh, &parts, FIT_SAMPLES, 0)?.quantile(0.99);
    let first = (parts, used, CoverReport { fit_p99_m: Some(p99), ..cover });
    if p99 <= FIT_BOUND_M || *opts == REFINED {
        return Ok(first);
    }
    let (parts, used, cover) = decompose_retrying(mesh, &REFINED)?;
    let refined_p99 = fit_report(mesh, &parts, FIT_SAMPLES, 0)?.quantile(0.99);
    let kept = if refined_p99 < p99 {
        (parts, used, CoverReport { fit_p99_m: Some(refined_p99), ..cover })
    } else {
        first
    };
    let fit = kept.2.fit_p99_m.unwrap_or(p99);
    if fit > FIT_BOUND_M {
        eprintln!(
            "warning: convex parts stand {:.1} mm out of the mesh at the 99th percentile (bound {:.1} mm): \
             MuJoCo will collide solid the mesh does not have",
            1e3 * fit,
            1e3 * FIT_BOUND_M
        );
    }
    Ok(kept)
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
        // Its hull is its surface: nothing of it stands out of the mesh.
        let mesh = TriMesh::cylinder(0.03, 0.1, 32);
        let fit = fit_report(&mesh, &parts, 2000, 0).unwrap();
        assert!(fit.quantile(1.0) < 1e-5 && fit.share_outside(1e-6) == 0.0, "{:?}", fit.quantile(1.0));
        assert_eq!(fit.outside_m.len(), fit.points.len());
    }

    #[test]
    fn a_fit_refuses_no_samples_and_an_open_mesh() {
        let mesh = TriMesh::cylinder(0.03, 0.1, 16);
        assert!(fit_report(&mesh, std::slice::from_ref(&mesh), 0, 0).is_err());
        let open = TriMesh { vertices: mesh.vertices.clone(), triangles: mesh.triangles[1..].to_vec() };
        assert!(
            fit_report(&open, std::slice::from_ref(&mesh), 10, 0)
                .unwrap_err()
                .to_string()
                .contains("watertight")
        );
    }
}
