//! Mesh files: OBJ (tobj) and STL (stl_io) in and out, with the repairs scanned meshes need.
//!
//! Import scales (for files in other units), merges duplicate vertices, drops degenerate
//! triangles and tiny disconnected pieces, re-centres into the object frame (bounding-box
//! centre on the z axis, base on z = 0) and reports what it changed. A mesh that cannot be used
//! is an error naming the file and the fault; one that is not watertight is accepted with a
//! warning in the report (each later stage checks what it needs).

use std::collections::HashMap;
use std::io::Cursor;
use std::path::Path;

use nalgebra::{Point3, Vector3};

use super::mesh::TriMesh;
use crate::{Error, Result};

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
}

impl Default for ImportOptions {
    fn default() -> Self {
        ImportOptions { scale: 1.0, merge_tolerance_m: 1e-6, min_piece_area_fraction: 0.01, recentre: true }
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
    /// Triangles removed as degenerate (repeated vertex, zero area).
    pub degenerate_triangles: usize,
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
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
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
    let mesh = std::panic::catch_unwind(|| stl_io::read_stl(&mut Cursor::new(bytes)))
        .map_err(|_| Error::invalid(what, "the STL parser (stl_io) failed on it"))?
        .map_err(|e| Error::invalid(what, format!("not a readable STL file: {e}")))?;
    let vertices =
        mesh.vertices.iter().map(|v| Point3::new(v.0[0] as f64, v.0[1] as f64, v.0[2] as f64)).collect();
    let triangles = mesh.faces.iter().map(|f| f.vertices.map(|i| i as u32)).collect();
    Ok(TriMesh { vertices, triangles })
}

fn repair(
    vertices: Vec<Point3<f64>>,
    triangles: Vec<[u32; 3]>,
    opts: &ImportOptions,
    what: &str,
) -> Result<(TriMesh, ImportReport)> {
    if triangles.is_empty() {
        return Err(Error::invalid(what, "has no triangles"));
    }
    if let Some(p) = vertices.iter().find(|p| !p.coords.iter().all(|c| c.is_finite())) {
        return Err(Error::invalid(what, format!("has a vertex with a non-finite coordinate: {p}")));
    }
    if let Some(t) = triangles.iter().find(|t| t.iter().any(|&i| i as usize >= vertices.len())) {
        return Err(Error::invalid(
            what,
            format!("triangle {t:?} indexes past its {} vertices", vertices.len()),
        ));
    }
    let mut report = ImportReport {
        vertices_in: vertices.len(),
        triangles_in: triangles.len(),
        merged_vertices: 0,
        degenerate_triangles: 0,
        dropped_pieces: 0,
        dropped_triangles: 0,
        flipped: false,
        recentred_by_m: [0.0; 3],
        watertight: false,
        warnings: Vec::new(),
    };
    // Merge vertices that fall into the same tolerance cell (first one wins).
    let mut keys: HashMap<[i64; 3], u32> = HashMap::with_capacity(vertices.len());
    let mut remap = Vec::with_capacity(vertices.len());
    let mut merged: Vec<Point3<f64>> = Vec::with_capacity(vertices.len());
    for v in &vertices {
        let p = v * opts.scale;
        let key = [0, 1, 2].map(|k| (p[k] / opts.merge_tolerance_m).round() as i64);
        let id = *keys.entry(key).or_insert_with(|| {
            merged.push(p);
            (merged.len() - 1) as u32
        });
        remap.push(id);
    }
    report.merged_vertices = vertices.len() - merged.len();
    let mut tris: Vec<[u32; 3]> = Vec::with_capacity(triangles.len());
    for t in &triangles {
        let t = t.map(|i| remap[i as usize]);
        let [a, b, c] = t.map(|i| merged[i as usize]);
        if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] || (b - a).cross(&(c - a)).norm() == 0.0 {
            report.degenerate_triangles += 1;
        } else {
            tris.push(t);
        }
    }
    if tris.is_empty() {
        return Err(Error::invalid(what, "every triangle is degenerate"));
    }
    // Connected pieces (through shared vertices); drop the tiny ones.
    let pieces = pieces_of(merged.len(), &tris);
    let area = |t: &[u32; 3]| {
        let [a, b, c] = t.map(|i| merged[i as usize]);
        0.5 * (b - a).cross(&(c - a)).norm()
    };
    let mut piece_area: HashMap<usize, (f64, usize)> = HashMap::new();
    for (t, p) in tris.iter().zip(&pieces) {
        let e = piece_area.entry(*p).or_default();
        e.0 += area(t);
        e.1 += 1;
    }
    let total: f64 = piece_area.values().map(|v| v.0).sum();
    let keep: Vec<bool> =
        pieces.iter().map(|p| piece_area[p].0 >= opts.min_piece_area_fraction * total).collect();
    for (a, n) in piece_area.values() {
        if *a < opts.min_piece_area_fraction * total {
            report.dropped_pieces += 1;
            report.dropped_triangles += n;
        }
    }
    let tris: Vec<[u32; 3]> = tris.into_iter().zip(keep).filter(|(_, k)| *k).map(|(t, _)| t).collect();
    // Compact the vertices that are still used.
    let mut used = vec![u32::MAX; merged.len()];
    let mut out_vertices = Vec::new();
    let mut out_tris = Vec::with_capacity(tris.len());
    for t in &tris {
        out_tris.push(t.map(|i| {
            if used[i as usize] == u32::MAX {
                used[i as usize] = out_vertices.len() as u32;
                out_vertices.push(merged[i as usize]);
            }
            used[i as usize]
        }));
    }
    let mut mesh = TriMesh { vertices: out_vertices, triangles: out_tris };
    let topo = mesh.topology();
    report.watertight = topo.is_watertight();
    if !report.watertight {
        report.warnings.push(format!("not watertight: {topo:?}"));
    }
    let volume = mesh.signed_volume();
    if report.watertight && volume < 0.0 {
        mesh.flip();
        report.flipped = true;
    }
    let (lo, hi) = mesh.bounds()?;
    let size = (hi - lo).max();
    let (min_size, max_size) = OBJECT_SIZE_RANGE_M;
    if !(min_size..=max_size).contains(&size) {
        return Err(Error::invalid(
            what,
            format!(
                "is {size:.4} m across after scaling by {}: a graspable object is {min_size}..{max_size} m \
                 (is the file in other units? set the scale)",
                opts.scale
            ),
        ));
    }
    if report.watertight && mesh.signed_volume().abs() < 1e-9 {
        return Err(Error::invalid(what, "encloses no volume"));
    }
    if opts.recentre {
        let shift = Vector3::new(-(lo.x + hi.x) / 2.0, -(lo.y + hi.y) / 2.0, -lo.z);
        mesh.translate(&shift);
        report.recentred_by_m = [shift.x, shift.y, shift.z];
    }
    Ok((mesh, report))
}

/// The piece (a representative vertex) of each triangle, by union-find over shared vertices.
fn pieces_of(n_vertices: usize, tris: &[[u32; 3]]) -> Vec<usize> {
    let mut parent: Vec<usize> = (0..n_vertices).collect();
    fn find(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    for t in tris {
        let a = find(&mut parent, t[0] as usize);
        for &v in &t[1..] {
            let b = find(&mut parent, v as usize);
            if a != b {
                parent[b] = a;
            }
        }
    }
    tris.iter().map(|t| find(&mut parent, t[0] as usize)).collect()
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
    stl_io::write_stl(&mut out, tris.iter()).map_err(|e| Error::invalid("STL export", e.to_string()))?;
    Ok(out)
}
