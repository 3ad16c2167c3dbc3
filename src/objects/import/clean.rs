//! The clean-up of an imported mesh, step by step: merged vertices, degenerate triangles,
//! duplicate and reversed faces, slivers (their T-junctions closed), fins on non-manifold edges
//! and tiny pieces removed, then the surface compacted, oriented, checked and recentred.

use super::{ImportOptions, ImportReport, OBJECT_SIZE_RANGE_M};
use crate::objects::mesh::TriMesh;
use crate::{Error, Result};
use nalgebra::{Point3, Vector3};
use std::collections::HashMap;

/// The repair pipeline, step by step: check the input, merge vertices, drop degenerate
/// triangles, duplicate and reversed faces, slivers, tiny pieces and (where that closes the
/// surface) fins, compact, orient outwards, check the size, recentre.
///
/// A fine mesh whose own edges are shorter than the merge tolerance (a UV sphere's pole) is
/// damaged by the merge itself (its short edges collapse, the repair then opens or patches the
/// surface): where the file has such edges, vertices are merged within a quarter of its shortest
/// edge instead, and the merge tolerance is used only if that leaves the surface open. Either way
/// the report's warnings say so, so a refusal names the merge, not the file.
pub(super) fn repair(
    vertices: Vec<Point3<f64>>,
    triangles: Vec<[u32; 3]>,
    opts: &ImportOptions,
    what: &str,
) -> Result<(TriMesh, ImportReport)> {
    check_input(&vertices, &triangles, what)?;
    let (short, shortest) = short_edges(&vertices, &triangles, opts.scale, opts.merge_tolerance_m);
    if short == 0 {
        return repair_merging_within(&vertices, &triangles, opts, opts.merge_tolerance_m, what);
    }
    let finer = shortest / 4.0;
    let said = format!(
        "{short} triangles of the file have an edge shorter than the {:e} m vertex merge tolerance (the shortest {shortest:.2e} m)",
        opts.merge_tolerance_m
    );
    if let Ok((mesh, mut report)) = repair_merging_within(&vertices, &triangles, opts, finer, what)
        && report.watertight
    {
        report
            .warnings
            .push(format!("{said}: vertices were merged within {finer:.2e} m, so that none collapsed"));
        return Ok((mesh, report));
    }
    let (mesh, mut report) =
        repair_merging_within(&vertices, &triangles, opts, opts.merge_tolerance_m, what)?;
    report.warnings.push(if report.watertight {
        format!("{said}: merged within {finer:.2e} m the surface is open, so within the tolerance")
    } else {
        format!("{said}: the surface is open merging within it and within {finer:.2e} m too")
    });
    Ok((mesh, report))
}

/// How many triangles have an edge of length in (0, `tol_m`) after scaling, and the shortest
/// such edge.
fn short_edges(vertices: &[Point3<f64>], triangles: &[[u32; 3]], scale: f64, tol_m: f64) -> (usize, f64) {
    let mut count = 0;
    let mut shortest = f64::INFINITY;
    for t in triangles {
        let p = t.map(|i| vertices[i as usize] * scale);
        let lengths = [(p[1] - p[0]).norm(), (p[2] - p[1]).norm(), (p[0] - p[2]).norm()];
        let short: Vec<f64> = lengths.into_iter().filter(|&l| l > 0.0 && l < tol_m).collect();
        if !short.is_empty() {
            count += 1;
            shortest = short.into_iter().fold(shortest, f64::min);
        }
    }
    (count, shortest)
}

/// [`repair`] with vertices merged (and needles judged) within `tol_m`.
fn repair_merging_within(
    vertices: &[Point3<f64>],
    triangles: &[[u32; 3]],
    opts: &ImportOptions,
    tol_m: f64,
    what: &str,
) -> Result<(TriMesh, ImportReport)> {
    let mut report = ImportReport {
        vertices_in: vertices.len(),
        triangles_in: triangles.len(),
        merged_vertices: 0,
        degenerate_triangles: 0,
        duplicate_triangles: 0,
        reversed_duplicate_triangles: 0,
        sliver_triangles: 0,
        fin_triangles: 0,
        split_edges: 0,
        split_vertices: 0,
        filled_holes: 0,
        hole_triangles: 0,
        hole_area_m2: 0.0,
        hole_volume_change_m3: 0.0,
        open_loops: 0,
        dropped_pieces: 0,
        dropped_triangles: 0,
        flipped: false,
        recentred_by_m: [0.0; 3],
        watertight: false,
        warnings: Vec::new(),
    };
    if opts.max_hole_edges > 100_000 || !(0.0..=1.0).contains(&opts.max_hole_perimeter_fraction) {
        return Err(Error::invalid(
            what,
            format!(
                "hole filling of at most {} edges and {} of the diagonal: the limits are 100000 edges and 0..=1",
                opts.max_hole_edges, opts.max_hole_perimeter_fraction
            ),
        ));
    }
    let (mut merged, remap) = merge_vertices(vertices, opts.scale, tol_m);
    report.merged_vertices = vertices.len() - merged.len();
    let tris = drop_degenerate(triangles, &remap, &mut report);
    if tris.is_empty() {
        return Err(Error::invalid(what, "every triangle is degenerate"));
    }
    let tris = remove_duplicate_faces(tris, &mut report);
    let tris = remove_slivers(&merged, tris, tol_m, &mut report);
    if tris.is_empty() {
        return Err(Error::invalid(what, "no triangle is left once duplicates and slivers are removed"));
    }
    let tris = drop_small_pieces(&merged, tris, opts.min_piece_area_fraction, &mut report);
    let mut tris = strip_fins_if_closing(&merged, tris, &mut report);
    split_and_fill(&mut merged, &mut tris, opts, &mut report);
    let mut mesh = compact(&merged, &tris);
    let topo = mesh.topology();
    report.watertight = topo.is_watertight();
    if !report.watertight {
        report.warnings.push(format!("not watertight: {topo:?}"));
    }
    if report.watertight && mesh.signed_volume() < 0.0 {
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

/// Splits the non-manifold edges and vertices, then caps the small holes (see
/// [`super::repair`]), counting both into the report.
fn split_and_fill(
    vertices: &mut Vec<Point3<f64>>,
    tris: &mut Vec<[u32; 3]>,
    opts: &ImportOptions,
    report: &mut ImportReport,
) {
    let topology = |v: &[Point3<f64>], t: &[[u32; 3]]| {
        TriMesh { vertices: v.to_vec(), triangles: t.to_vec() }.topology()
    };
    let before = topology(vertices, tris);
    if before.non_manifold_edges > 0 {
        let split = crate::objects::repair::split_non_manifold(vertices, tris);
        report.split_edges = split.edges;
        report.split_vertices = split.vertices;
    }
    if opts.max_hole_edges == 0 || topology(vertices, tris).boundary_edges == 0 {
        return;
    }
    let Some((lo, hi)) =
        crate::geometry::grid::bounds_of(tris.iter().flatten().map(|&i| &vertices[i as usize]))
    else {
        return;
    };
    let centre = nalgebra::center(&lo, &hi);
    let volume = |v: &[Point3<f64>], t: &[[u32; 3]]| {
        let shifted: Vec<Point3<f64>> = v.iter().map(|p| Point3::from(p - centre)).collect();
        TriMesh { vertices: shifted, triangles: t.to_vec() }.signed_volume()
    };
    let open = volume(vertices, tris);
    let holes = crate::objects::repair::fill_small_holes(
        vertices,
        tris,
        opts.max_hole_edges,
        opts.max_hole_perimeter_fraction * (hi - lo).norm(),
    );
    report.filled_holes = holes.filled;
    report.hole_triangles = holes.triangles;
    report.hole_area_m2 = holes.area_m2;
    report.hole_volume_change_m3 = volume(vertices, tris) - open;
    report.open_loops = holes.left_open;
}

/// Refuses an empty mesh, a non-finite vertex, an index past the vertices.
fn check_input(vertices: &[Point3<f64>], triangles: &[[u32; 3]], what: &str) -> Result<()> {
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
    Ok(())
}

/// The vertices scaled and merged where they fall into the same cell of side `tol_m` (the first
/// one wins), and each input vertex's index among them.
fn merge_vertices(vertices: &[Point3<f64>], scale: f64, tol_m: f64) -> (Vec<Point3<f64>>, Vec<u32>) {
    let mut keys: HashMap<[i64; 3], u32> = HashMap::with_capacity(vertices.len());
    let mut remap = Vec::with_capacity(vertices.len());
    let mut merged: Vec<Point3<f64>> = Vec::with_capacity(vertices.len());
    for v in vertices {
        let p = v * scale;
        let key = [0, 1, 2].map(|k| (p[k] / tol_m).round() as i64);
        let id = *keys.entry(key).or_insert_with(|| {
            merged.push(p);
            (merged.len() - 1) as u32
        });
        remap.push(id);
    }
    (merged, remap)
}

/// The triangles on the merged vertices, less those with a repeated corner. Three distinct
/// corners on one line stay for the sliver repair, which closes the T-junction they leave; a
/// repeated corner has no neighbour to mend.
fn drop_degenerate(triangles: &[[u32; 3]], remap: &[u32], report: &mut ImportReport) -> Vec<[u32; 3]> {
    let mut tris = Vec::with_capacity(triangles.len());
    for t in triangles {
        let t = t.map(|i| remap[i as usize]);
        if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
            report.degenerate_triangles += 1;
        } else {
            tris.push(t);
        }
    }
    tris
}

/// Drops the connected pieces (through shared vertices) whose area is below `min_fraction` of
/// the whole.
fn drop_small_pieces(
    vertices: &[Point3<f64>],
    tris: Vec<[u32; 3]>,
    min_fraction: f64,
    report: &mut ImportReport,
) -> Vec<[u32; 3]> {
    let pieces = pieces_of(vertices.len(), &tris);
    let area = |t: &[u32; 3]| {
        let [a, b, c] = t.map(|i| vertices[i as usize]);
        0.5 * (b - a).cross(&(c - a)).norm()
    };
    let mut piece_area: HashMap<usize, (f64, usize)> = HashMap::new();
    for (t, p) in tris.iter().zip(&pieces) {
        let e = piece_area.entry(*p).or_default();
        e.0 += area(t);
        e.1 += 1;
    }
    let total: f64 = piece_area.values().map(|v| v.0).sum();
    let keep: Vec<bool> = pieces.iter().map(|p| piece_area[p].0 >= min_fraction * total).collect();
    for (a, n) in piece_area.values() {
        if *a < min_fraction * total {
            report.dropped_pieces += 1;
            report.dropped_triangles += n;
        }
    }
    tris.into_iter().zip(keep).filter(|(_, k)| *k).map(|(t, _)| t).collect()
}

/// Strips fins only where that closes the surface: an open surface keeps its faults, so the
/// report (and an asset's refusal) names what is really wrong with it.
fn strip_fins_if_closing(
    vertices: &[Point3<f64>],
    tris: Vec<[u32; 3]>,
    report: &mut ImportReport,
) -> Vec<[u32; 3]> {
    let with = |triangles: Vec<[u32; 3]>| TriMesh { vertices: vertices.to_vec(), triangles };
    if with(tris.clone()).topology().non_manifold_edges > 0 {
        let (stripped, removed) = strip_fins(&tris);
        if removed > 0 && with(stripped.clone()).topology().is_watertight() {
            report.fin_triangles = removed;
            return stripped;
        }
    }
    tris
}

/// The mesh of `tris` on only the vertices they use, in order of first use.
fn compact(vertices: &[Point3<f64>], tris: &[[u32; 3]]) -> TriMesh {
    let mut used = vec![u32::MAX; vertices.len()];
    let mut out_vertices = Vec::new();
    let mut out_tris = Vec::with_capacity(tris.len());
    for t in tris {
        out_tris.push(t.map(|i| {
            if used[i as usize] == u32::MAX {
                used[i as usize] = out_vertices.len() as u32;
                out_vertices.push(vertices[i as usize]);
            }
            used[i as usize]
        }));
    }
    TriMesh { vertices: out_vertices, triangles: out_tris }
}

/// Removes repeated faces: of the faces on one set of three corners, each one facing the other
/// way from another cancels with it (a face glued to its reverse encloses nothing), and of
/// those left, one stays.
fn remove_duplicate_faces(tris: Vec<[u32; 3]>, report: &mut ImportReport) -> Vec<[u32; 3]> {
    // Corners sorted, and the orientation: whether the face is an even rotation of them.
    let key = |t: &[u32; 3]| {
        let mut s = *t;
        s.sort_unstable();
        let even = [[t[0], t[1], t[2]], [t[1], t[2], t[0]], [t[2], t[0], t[1]]].contains(&s);
        (s, even)
    };
    let mut groups: HashMap<[u32; 3], (usize, usize)> = HashMap::with_capacity(tris.len());
    for t in &tris {
        let (s, even) = key(t);
        let g = groups.entry(s).or_default();
        if even {
            g.0 += 1;
        } else {
            g.1 += 1;
        }
    }
    // Per group: the orientation that stays (or none), counted on the way.
    let mut keep: HashMap<[u32; 3], Option<bool>> = HashMap::with_capacity(groups.len());
    for (s, (even, odd)) in groups {
        let pairs = even.min(odd);
        report.reversed_duplicate_triangles += 2 * pairs;
        let left = even.max(odd) - pairs;
        report.duplicate_triangles += left.saturating_sub(1);
        keep.insert(s, (left > 0).then_some(even > odd));
    }
    tris.into_iter()
        .filter(|t| {
            let (s, even) = key(t);
            let slot = keep.get_mut(&s).expect("every face was grouped");
            if *slot == Some(even) {
                *slot = None; // the first of its orientation stays; later copies go
                true
            } else {
                false
            }
        })
        .collect()
}

/// Removes needle triangles, whose corner lies within `tol_m` of the opposite (longest) edge,
/// and splits the face across that edge at the corner, so the surface around stays closed (the
/// T-junction a needle leaves when dropped alone).
fn remove_slivers(
    vertices: &[Point3<f64>],
    mut tris: Vec<[u32; 3]>,
    tol_m: f64,
    report: &mut ImportReport,
) -> Vec<[u32; 3]> {
    // A needle is split at most this many times over (a fan of needles on one edge).
    for _ in 0..8 {
        // Directed edge -> face, to find the neighbour across an edge.
        let mut by_edge: HashMap<(u32, u32), Vec<usize>> = HashMap::with_capacity(tris.len() * 3);
        for (f, t) in tris.iter().enumerate() {
            for k in 0..3 {
                by_edge.entry((t[k], t[(k + 1) % 3])).or_default().push(f);
            }
        }
        let mut removed = vec![false; tris.len()];
        let mut added: Vec<[u32; 3]> = Vec::new();
        let mut changed = false;
        for f in 0..tris.len() {
            if removed[f] {
                continue;
            }
            let t = tris[f];
            let p = t.map(|i| vertices[i as usize]);
            // k: the corner opposite the longest edge (from corner k+1 to corner k+2).
            let k = (0..3)
                .max_by(|&a, &b| {
                    let la = (p[(a + 2) % 3] - p[(a + 1) % 3]).norm();
                    let lb = (p[(b + 2) % 3] - p[(b + 1) % 3]).norm();
                    la.total_cmp(&lb)
                })
                .expect("three corners");
            let (a, b) = (t[(k + 1) % 3], t[(k + 2) % 3]);
            let long = (vertices[b as usize] - vertices[a as usize]).norm();
            let area = 0.5 * (p[1] - p[0]).cross(&(p[2] - p[0])).norm();
            if long == 0.0 || 2.0 * area / long >= tol_m {
                continue;
            }
            // The neighbour holds the long edge the other way round (b -> a).
            let neighbours: Vec<usize> = by_edge
                .get(&(b, a))
                .map(|v| v.iter().copied().filter(|&g| !removed[g] && g != f).collect())
                .unwrap_or_default();
            removed[f] = true;
            report.sliver_triangles += 1;
            changed = true;
            if let [g] = neighbours[..] {
                // Neighbour (b, a, x) becomes (b, c, x) and (c, a, x), c the needle's corner.
                let n = tris[g];
                let j = (0..3).find(|&j| n[j] == b && n[(j + 1) % 3] == a).expect("edge b -> a");
                let x = n[(j + 2) % 3];
                let c = t[k];
                removed[g] = true;
                added.push([b, c, x]);
                added.push([c, a, x]);
            }
        }
        if !changed {
            break;
        }
        tris = tris.into_iter().zip(removed).filter(|(_, r)| !r).map(|(t, _)| t).chain(added).collect();
    }
    tris
}

/// Removes fins: faces with two or more edges that no other face uses, over and over (a strip
/// of faces hanging off the surface by one edge goes from its free end in). Returns the faces
/// left and how many went.
fn strip_fins(tris: &[[u32; 3]]) -> (Vec<[u32; 3]>, usize) {
    let edge = |a: u32, b: u32| (a.min(b), a.max(b));
    let mut uses: HashMap<(u32, u32), usize> = HashMap::with_capacity(tris.len() * 3 / 2);
    for t in tris {
        for k in 0..3 {
            *uses.entry(edge(t[k], t[(k + 1) % 3])).or_default() += 1;
        }
    }
    let mut alive = vec![true; tris.len()];
    let mut removed = 0;
    loop {
        let mut changed = false;
        for (f, t) in tris.iter().enumerate() {
            if !alive[f] {
                continue;
            }
            let free = (0..3).filter(|&k| uses[&edge(t[k], t[(k + 1) % 3])] == 1).count();
            if free >= 2 {
                alive[f] = false;
                removed += 1;
                changed = true;
                for k in 0..3 {
                    *uses.get_mut(&edge(t[k], t[(k + 1) % 3])).expect("counted") -= 1;
                }
            }
        }
        if !changed {
            break;
        }
    }
    (tris.iter().zip(&alive).filter(|(_, a)| **a).map(|(t, _)| *t).collect(), removed)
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
