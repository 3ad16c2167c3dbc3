//! Mesh files: OBJ (tobj) and STL (stl_io) in and out, with the repairs scanned meshes need.
//!
//! Import scales (for files in other units), merges duplicate vertices, and removes what real
//! scanned and CAD meshes carry beside their surface: degenerate triangles, duplicate faces, a
//! face glued to its own reverse (a zero-volume sliver), needle triangles (their T-junction
//! closed by splitting the neighbour), fins hanging off a non-manifold edge and tiny
//! disconnected pieces. It then re-centres into the object frame (bounding-box centre on the z
//! axis, base on z = 0) and reports what it changed, with the transform from the file's frame
//! ([`SourceFrame`]). A mesh that cannot be used is an error naming the file and the fault; one
//! that is not watertight is accepted with a warning in the report (each later stage checks what
//! it needs: an object asset refuses it).

use std::io::Cursor;
use std::path::Path;

use nalgebra::{Point3, Vector3};

use super::mesh::TriMesh;
use crate::{Error, Result};

mod clean;

use clean::repair;

/// Settings of [`import_mesh`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ImportOptions {
    /// Multiplies every coordinate (e.g. 0.001 for a file in millimetres).
    pub scale: f64,
    /// Vertices closer than this (m, after scaling) are merged.
    pub merge_tolerance_m: f64,
    /// Connected pieces with less than this share of the surface area are dropped.
    pub min_piece_area_fraction: f64,
    /// Move the mesh into the object frame.
    pub recentre: bool,
    /// Boundary loops of at most this many edges are capped (0: no hole is filled).
    #[serde(default = "default_max_hole_edges")]
    pub max_hole_edges: usize,
    /// ... and at most this share of the bounding box's diagonal around.
    #[serde(default = "default_max_hole_perimeter")]
    pub max_hole_perimeter_fraction: f64,
}

fn default_max_hole_edges() -> usize {
    64
}

fn default_max_hole_perimeter() -> f64 {
    0.2
}

impl Default for ImportOptions {
    fn default() -> Self {
        ImportOptions {
            scale: 1.0,
            merge_tolerance_m: 1e-6,
            min_piece_area_fraction: 0.01,
            recentre: true,
            max_hole_edges: default_max_hole_edges(),
            max_hole_perimeter_fraction: default_max_hole_perimeter(),
        }
    }
}

/// What [`import_mesh`] read and changed.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ImportReport {
    /// Vertices and triangles in the file.
    pub vertices_in: usize,
    /// Triangles in the file (after triangulating polygons).
    pub triangles_in: usize,
    /// Vertices removed by merging duplicates.
    pub merged_vertices: usize,
    /// Triangles removed as degenerate (a corner repeated once vertices are merged).
    pub degenerate_triangles: usize,
    /// Extra copies of a face with the same corners and orientation, removed.
    #[serde(default)]
    pub duplicate_triangles: usize,
    /// Triangles removed in pairs with their own reverse (a zero-volume sliver).
    #[serde(default)]
    pub reversed_duplicate_triangles: usize,
    /// Needle triangles (a corner within the merge tolerance of the opposite edge) removed;
    /// the neighbour across the long edge is split at that corner so the surface stays closed.
    #[serde(default)]
    pub sliver_triangles: usize,
    /// Triangles of fins (hanging off a non-manifold edge by one edge) removed.
    #[serde(default)]
    pub fin_triangles: usize,
    /// Non-manifold edges split: their triangles paired into sheets, each with its own copy of
    /// the edge (no triangle moves, so the volume is unchanged).
    #[serde(default)]
    pub split_edges: usize,
    /// Vertices added by that split (the edges' ends, and vertices where sheets touch).
    #[serde(default)]
    pub split_vertices: usize,
    /// Small holes capped (a fan from the loop's centroid).
    #[serde(default)]
    pub filled_holes: usize,
    /// Triangles the caps added.
    #[serde(default)]
    pub hole_triangles: usize,
    /// Area of the caps (m^2).
    #[serde(default)]
    pub hole_area_m2: f64,
    /// The volume the caps changed (m^3): the capped surface's volume minus the open surface's
    /// (by the divergence theorem about the bounding box's centre: for a small hole, the cone
    /// from that centre to the cap).
    #[serde(default)]
    pub hole_volume_change_m3: f64,
    /// Boundary loops too long to fill, left open.
    #[serde(default)]
    pub open_loops: usize,
    /// Disconnected pieces dropped as tiny, and their triangles.
    pub dropped_pieces: usize,
    /// Triangles of the dropped pieces.
    pub dropped_triangles: usize,
    /// The orientation was inward and was flipped.
    pub flipped: bool,
    /// Translation applied to re-centre (m).
    pub recentred_by_m: [f64; 3],
    /// The result is closed, manifold and consistently oriented.
    pub watertight: bool,
    /// Problems that were accepted.
    pub warnings: Vec<String>,
}

/// The transform from a mesh file's frame to the object frame: `p_object = scale * p_file +
/// translation_m`, rotation unchanged. Grasps given in the file's frame move by it too.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SourceFrame {
    /// The import's scale.
    pub scale: f64,
    /// The re-centring shift after scaling (m).
    pub translation_m: [f64; 3],
}

impl SourceFrame {
    /// The identity: an object made in its own frame.
    pub const IDENTITY: SourceFrame = SourceFrame { scale: 1.0, translation_m: [0.0; 3] };

    /// A point of the file's frame in the object frame.
    pub fn point(&self, p: &Point3<f64>) -> Point3<f64> {
        Point3::from(p.coords * self.scale + Vector3::from(self.translation_m))
    }

    /// A pose (a hand, a camera) given in the file's frame, in the object frame: its origin
    /// moves as a point, its axes stay.
    pub fn pose(&self, pose: &crate::geometry::Pose) -> crate::geometry::Pose {
        let t = self.point(&Point3::from(pose.translation.vector));
        crate::geometry::Pose::from_parts(t.coords.into(), pose.rotation)
    }
}

impl ImportReport {
    /// The transform from the file's frame to the object frame that this import applied.
    pub fn source_frame(&self, opts: &ImportOptions) -> SourceFrame {
        SourceFrame { scale: opts.scale, translation_m: self.recentred_by_m }
    }
}

/// Largest and smallest sizes (m) of an object a Panda hand can deal with.
pub const OBJECT_SIZE_RANGE_M: (f64, f64) = (0.01, 1.0);

/// Reads an OBJ or STL file (by extension) into the object frame; see the module docs.
pub fn import_mesh(path: impl AsRef<Path>, opts: &ImportOptions) -> Result<(TriMesh, ImportReport)> {
    let path = path.as_ref();
    repair_mesh(read_mesh_file(path)?, opts, &format!("mesh file {}", path.display()))
}

/// Reads an OBJ or STL file as it is: no repair, no checks beyond the format's.
pub fn read_mesh_file(path: impl AsRef<Path>) -> Result<TriMesh> {
    let path = path.as_ref();
    let what = format!("mesh file {}", path.display());
    let bytes = crate::io::input::read_input(path, crate::io::input::InputKind::Mesh)?;
    parse_mesh_bytes(&bytes, path.extension().and_then(|e| e.to_str()).unwrap_or(""), &what)
}

/// Parses the bytes of an OBJ (`ext` "obj") or STL ("stl") file; `what` names it in errors.
pub fn parse_mesh_bytes(bytes: &[u8], ext: &str, what: &str) -> Result<TriMesh> {
    match ext.to_ascii_lowercase().as_str() {
        "obj" => read_obj(bytes, what),
        "stl" => read_stl(bytes, what),
        _ => Err(Error::invalid(what, "unknown format: the extension must be .obj or .stl")),
    }
}

/// Repairs and checks a mesh already in memory, as [`import_mesh`] does after reading.
pub fn repair_mesh(mesh: TriMesh, opts: &ImportOptions, what: &str) -> Result<(TriMesh, ImportReport)> {
    if !(opts.scale > 0.0 && opts.scale.is_finite()) {
        return Err(Error::invalid(what, format!("scale {} must be positive", opts.scale)));
    }
    // A scale past these turns a file's coordinates into overflow or underflow (1e300, 1e-300)
    // and the repair would then blame the mesh; millimetres (0.001) to kilometres fit.
    Error::within(
        format!("{what}: scale"),
        opts.scale,
        (1e-6, 1e6),
        "",
        "0.001 reads millimetres, 0.0254 inches",
    )?;
    repair(mesh.vertices, mesh.triangles, opts, what)
}

/// Keeps only what the toolkit reads of an OBJ file (`v` and `f` lines, faces reduced to their
/// position indices), so tobj never reaches its texture-coordinate path, which overflows on
/// hostile relative indices (found by fuzzing tobj 4.0.5: `f 1 8/-31 ...`).
fn positions_only(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for line in text.lines() {
        let line = line.trim_start();
        if let Some(rest) = line.strip_prefix("v ").or_else(|| line.strip_prefix("v\t")) {
            out.push_str("v ");
            out.push_str(rest);
            out.push('\n');
        } else if let Some(rest) = line.strip_prefix("f ").or_else(|| line.strip_prefix("f\t")) {
            out.push('f');
            for token in rest.split_whitespace() {
                out.push(' ');
                out.push_str(token.split('/').next().unwrap_or(""));
            }
            out.push('\n');
        }
    }
    out
}

fn read_obj(bytes: &[u8], what: &str) -> Result<TriMesh> {
    let text =
        std::str::from_utf8(bytes).map_err(|e| Error::invalid(what, format!("is not UTF-8 text: {e}")))?;
    let clean = positions_only(text);
    let opts = tobj::LoadOptions {
        triangulate: true,
        ignore_points: true,
        ignore_lines: true,
        ..Default::default()
    };
    // A parser bug must not take the process down: a panic inside tobj becomes this file's error.
    let parsed = std::panic::catch_unwind(|| {
        tobj::load_obj_buf(&mut Cursor::new(clean.as_bytes()), &opts, |_| {
            Err(tobj::LoadError::OpenFileFailed)
        })
    })
    .map_err(|_| Error::invalid(what, "the OBJ parser (tobj) failed on it"))?;
    let (models, _materials) =
        parsed.map_err(|e| Error::invalid(what, format!("not a readable OBJ file: {e}")))?;
    let mut vertices = Vec::new();
    let mut triangles = Vec::new();
    for m in &models {
        let base = vertices.len() as u32;
        for p in m.mesh.positions.chunks_exact(3) {
            vertices.push(Point3::new(p[0] as f64, p[1] as f64, p[2] as f64));
        }
        for t in m.mesh.indices.chunks_exact(3) {
            triangles.push([base + t[0], base + t[1], base + t[2]]);
        }
    }
    Ok(TriMesh { vertices, triangles })
}

fn read_stl(bytes: &[u8], what: &str) -> Result<TriMesh> {
    check_stl_length(bytes, what)?;
    let mesh = std::panic::catch_unwind(|| stl_io::read_stl(&mut Cursor::new(bytes)))
        .map_err(|_| Error::invalid(what, "the STL parser (stl_io) failed on it"))?
        .map_err(|e| Error::invalid(what, format!("not a readable STL file: {e}")))?;
    let vertices =
        mesh.vertices.iter().map(|v| Point3::new(v.0[0] as f64, v.0[1] as f64, v.0[2] as f64)).collect();
    let triangles = mesh.faces.iter().map(|f| f.vertices.map(|i| i as u32)).collect();
    Ok(TriMesh { vertices, triangles })
}

/// A binary STL's header states its facet count: the file must be 84 + 50 n bytes long (a few
/// bytes of padding after the last facet, less than one facet, are let pass; an ASCII STL,
/// starting `solid` and holding `facet`, is parsed as text).
fn check_stl_length(bytes: &[u8], what: &str) -> Result<()> {
    let ascii = bytes.starts_with(b"solid") && bytes.windows(5).take(1024).any(|w| w == b"facet");
    if ascii {
        return Ok(());
    }
    if bytes.len() < 84 {
        return Err(Error::invalid(
            what,
            format!(
                "not a readable STL file: {} bytes, shorter than a binary STL's 84-byte header",
                bytes.len()
            ),
        ));
    }
    let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as u64;
    let expected = 84 + 50 * n;
    let len = bytes.len() as u64;
    if !(len >= expected && len - expected < 50) {
        return Err(Error::invalid(
            what,
            format!(
                "not a readable STL file: its binary header says {n} facets (84 + 50 x {n} = {expected} bytes), but the file has {} bytes",
                bytes.len()
            ),
        ));
    }
    Ok(())
}

/// The asset name of a mesh file: its stem with every character other than a letter, a digit,
/// `_` or `-` as `_`; `None` for a path without a file name. `ngdf object import`, `ngdf fit`,
/// the job plans and the real-system protocol name their imported objects by it.
pub fn asset_name(path: &Path) -> Option<String> {
    let stem = path.file_stem()?.to_str()?;
    Some(
        stem.chars()
            .map(|c| if c.is_ascii_alphanumeric() || c == '_' || c == '-' { c } else { '_' })
            .collect(),
    )
}

/// The mesh as OBJ text (single precision, as STL stores it, so both formats round-trip alike).
pub fn to_obj(mesh: &TriMesh) -> String {
    use std::fmt::Write;
    let mut s = String::with_capacity(mesh.vertices.len() * 40 + mesh.triangles.len() * 24);
    s.push_str("# written by ngdf\n");
    for v in &mesh.vertices {
        writeln!(s, "v {} {} {}", v.x as f32, v.y as f32, v.z as f32).unwrap();
    }
    for t in &mesh.triangles {
        writeln!(s, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1).unwrap();
    }
    s
}

/// The mesh as binary STL.
pub fn to_stl(mesh: &TriMesh) -> Result<Vec<u8>> {
    let normals = mesh.triangle_normals();
    let tris: Vec<stl_io::Triangle> = mesh
        .triangles
        .iter()
        .zip(normals)
        .map(|(t, n)| stl_io::Triangle {
            normal: stl_io::Normal::new([n.x as f32, n.y as f32, n.z as f32]),
            vertices: t.map(|i| {
                let v = mesh.vertices[i as usize];
                stl_io::Vertex::new([v.x as f32, v.y as f32, v.z as f32])
            }),
        })
        .collect();
    let mut out = Vec::new();
    stl_io::write_stl(&mut out, tris.iter()).map_err(Error::external("STL export"))?;
    Ok(out)
}
