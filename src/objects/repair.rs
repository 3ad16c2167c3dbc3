//! The two repairs real meshes need beyond clean-up (used by [`super::import`]): splitting
//! non-manifold edges and vertices (two sheets that touch along an edge or at a point become
//! two, each closed), and filling small holes (a boundary loop of a few edges, capped by a fan
//! from its centroid). Splitting moves no triangle, so it changes no volume; a cap's effect on
//! the volume is reported by the import.

use std::collections::HashMap;

use nalgebra::{Point3, Unit, Vector3};

/// What [`split_non_manifold`] changed.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SplitCount {
    /// Non-manifold edges whose triangles were paired into manifold sheets.
    pub edges: usize,
    /// Vertices added by splitting (an edge's ends, and bow-tie vertices).
    pub vertices: usize,
}

/// The triangles around each undirected edge, with whether each runs it from the smaller
/// vertex to the larger.
fn edge_uses(tris: &[[u32; 3]]) -> HashMap<(u32, u32), Vec<(usize, bool)>> {
    let mut uses: HashMap<(u32, u32), Vec<(usize, bool)>> = HashMap::with_capacity(tris.len() * 3 / 2);
    for (f, t) in tris.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            uses.entry((a.min(b), a.max(b))).or_default().push((f, a < b));
        }
    }
    uses
}

/// Splits every non-manifold edge whose triangles pair up into consistently oriented sheets
/// (sorted by angle about the edge, each with its neighbour), and every vertex whose triangles
/// form more than one fan across such pairs, so that each sheet gets its own copy of the vertex.
/// An edge whose triangles do not pair (an odd count, two running one way) is left as it is.
pub fn split_non_manifold(vertices: &mut Vec<Point3<f64>>, tris: &mut [[u32; 3]]) -> SplitCount {
    let mut count = SplitCount::default();
    let uses = edge_uses(tris);
    // partner[(f, a, b)]: the triangle across f's edge a-b.
    let mut partner: HashMap<(usize, u32, u32), usize> = HashMap::with_capacity(tris.len() * 3);
    let mut link = |f: usize, g: usize, e: (u32, u32)| {
        partner.insert((f, e.0, e.1), g);
        partner.insert((g, e.0, e.1), f);
    };
    let mut keys: Vec<&(u32, u32)> = uses.keys().collect();
    keys.sort_unstable();
    for e in keys {
        let list = &uses[e];
        match list.len() {
            2 if list[0].1 != list[1].1 => link(list[0].0, list[1].0, *e),
            n if n > 2 && n % 2 == 0 => {
                if let Some(pairs) = pair_about_edge(vertices, tris, *e, list) {
                    for (f, g) in pairs {
                        link(f, g, *e);
                    }
                    count.edges += 1;
                }
            }
            _ => {}
        }
    }
    // Each vertex's fans: its triangles joined across partnered edges through it.
    let mut around: HashMap<u32, Vec<usize>> = HashMap::new();
    for (f, t) in tris.iter().enumerate() {
        for &v in t {
            around.entry(v).or_default().push(f);
        }
    }
    let mut verts: Vec<u32> = around.keys().copied().collect();
    verts.sort_unstable();
    // The fans are read off the triangles as they were: a split vertex's new copy is not in
    // the partner map of the edges it ends.
    let orig = tris.to_vec();
    for v in verts {
        let faces = &around[&v];
        if faces.len() < 2 {
            continue;
        }
        let index: HashMap<usize, usize> = faces.iter().enumerate().map(|(i, f)| (*f, i)).collect();
        let mut parent: Vec<usize> = (0..faces.len()).collect();
        fn find(p: &mut [usize], mut i: usize) -> usize {
            while p[i] != i {
                p[i] = p[p[i]];
                i = p[i];
            }
            i
        }
        for (i, &f) in faces.iter().enumerate() {
            for &w in &orig[f] {
                if w == v {
                    continue;
                }
                if let Some(g) = partner.get(&(f, v.min(w), v.max(w)))
                    && let Some(&j) = index.get(g)
                {
                    let (a, b) = (find(&mut parent, i), find(&mut parent, j));
                    parent[a.max(b)] = a.min(b);
                }
            }
        }
        let roots: Vec<usize> = (0..faces.len()).map(|i| find(&mut parent, i)).collect();
        let mut copies: HashMap<usize, u32> = HashMap::new();
        let first = roots[0];
        for (i, &f) in faces.iter().enumerate() {
            if roots[i] == first {
                continue;
            }
            let id = *copies.entry(roots[i]).or_insert_with(|| {
                vertices.push(vertices[v as usize]);
                count.vertices += 1;
                (vertices.len() - 1) as u32
            });
            for c in tris[f].iter_mut() {
                if *c == v {
                    *c = id;
                }
            }
        }
    }
    count
}

/// The triangles of a non-manifold edge paired into sheets: sorted by the angle of their third
/// vertex about the edge, each paired with its neighbour across the solid between them (the
/// side its face looks away from), so that two bodies touching along the edge come apart;
/// `None` when no such pairing exists.
fn pair_about_edge(
    vertices: &[Point3<f64>],
    tris: &[[u32; 3]],
    (a, b): (u32, u32),
    list: &[(usize, bool)],
) -> Option<Vec<(usize, usize)>> {
    let (pa, pb) = (vertices[a as usize], vertices[b as usize]);
    let axis = Unit::try_new(pb - pa, 1e-15)?;
    let off = |f: usize| -> Vector3<f64> {
        let c = tris[f].iter().find(|&&v| v != a && v != b).map_or(pa, |&v| vertices[v as usize]);
        let w = c - pa;
        w - axis.into_inner() * w.dot(&axis)
    };
    // Whether the solid behind triangle f lies towards increasing angle about the axis.
    let solid_ahead = |f: usize| {
        let [p, q, r] = tris[f].map(|i| vertices[i as usize]);
        let normal = (q - p).cross(&(r - p));
        normal.dot(&axis.cross(&off(f))) < 0.0
    };
    let e1 = Unit::try_new(off(list[0].0), 1e-15)?;
    let e2 = axis.cross(&e1);
    let mut sorted: Vec<(f64, usize, bool)> =
        list.iter().map(|&(f, fwd)| (off(f).dot(&e2).atan2(off(f).dot(&e1)), f, fwd)).collect();
    sorted.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
    let n = sorted.len();
    for start in 0..2 {
        let pairs: Vec<(usize, usize)> = (0..n / 2)
            .map(|k| (sorted[(start + 2 * k) % n], sorted[(start + 2 * k + 1) % n]))
            .filter(|(x, y)| x.2 != y.2 && solid_ahead(x.1) && !solid_ahead(y.1))
            .map(|(x, y)| (x.1, y.1))
            .collect();
        if pairs.len() == n / 2 {
            return Some(pairs);
        }
    }
    None
}

/// What [`fill_small_holes`] changed and left.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct HoleCount {
    /// Holes capped.
    pub filled: usize,
    /// Triangles the caps added.
    pub triangles: usize,
    /// Area of the caps (m^2).
    pub area_m2: f64,
    /// Boundary loops left open (too long, or through a vertex where the boundary branches).
    pub left_open: usize,
    /// Edges of the longest loop left open.
    pub longest_left_edges: usize,
}

/// Caps every boundary loop of at most `max_edges` edges and `max_perimeter_m` around by a fan
/// from its centroid (a triangle for three edges), oriented as the surface around it.
pub fn fill_small_holes(
    vertices: &mut Vec<Point3<f64>>,
    tris: &mut Vec<[u32; 3]>,
    max_edges: usize,
    max_perimeter_m: f64,
) -> HoleCount {
    let mut count = HoleCount::default();
    let uses = edge_uses(tris);
    // Boundary edges as the surface runs them: a -> b; the cap runs b -> a.
    let mut next: HashMap<u32, Vec<u32>> = HashMap::new();
    let mut starts: Vec<(u32, u32)> = Vec::new();
    for (e, list) in &uses {
        if list.len() == 1 {
            let (a, b) = if list[0].1 { (e.0, e.1) } else { (e.1, e.0) };
            next.entry(a).or_default().push(b);
            starts.push((a, b));
        }
    }
    starts.sort_unstable();
    let mut used: HashMap<(u32, u32), bool> = HashMap::new();
    for &(a0, b0) in &starts {
        if used.contains_key(&(a0, b0)) {
            continue;
        }
        let mut lp = vec![a0];
        let mut cur = (a0, b0);
        let closed = loop {
            used.insert(cur, true);
            let (_, b) = cur;
            if b == a0 {
                break true;
            }
            if lp.len() > max_edges.max(3) * 4 + 16 {
                break false;
            }
            lp.push(b);
            match next.get(&b).map(Vec::as_slice) {
                Some([c]) => cur = (b, *c),
                _ => break false,
            }
        };
        let perimeter: f64 = (0..lp.len())
            .map(|i| (vertices[lp[(i + 1) % lp.len()] as usize] - vertices[lp[i] as usize]).norm())
            .sum();
        if !closed || lp.len() > max_edges || perimeter > max_perimeter_m || lp.len() < 3 {
            count.left_open += 1;
            count.longest_left_edges = count.longest_left_edges.max(lp.len());
            continue;
        }
        let area = |v: &[Point3<f64>], t: [u32; 3]| {
            let [p, q, r] = t.map(|i| v[i as usize]);
            0.5 * (q - p).cross(&(r - p)).norm()
        };
        if lp.len() == 3 {
            let t = [lp[2], lp[1], lp[0]];
            count.area_m2 += area(vertices, t);
            tris.push(t);
            count.triangles += 1;
        } else {
            let c = lp.iter().map(|&v| vertices[v as usize].coords).sum::<Vector3<f64>>() / lp.len() as f64;
            vertices.push(Point3::from(c));
            let id = (vertices.len() - 1) as u32;
            for i in 0..lp.len() {
                let t = [lp[(i + 1) % lp.len()], lp[i], id];
                count.area_m2 += area(vertices, t);
                tris.push(t);
                count.triangles += 1;
            }
        }
        count.filled += 1;
    }
    count
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::objects::mesh::TriMesh;

    #[test]
    fn two_boxes_sharing_an_edge_split_into_two_closed_boxes_of_the_same_volume() {
        // Box A on [0,1]^3 and box B on [1,2] x [1,2] x [0,1]: they share the edge x = y = 1.
        let a = TriMesh::cuboid([0.5; 3]);
        let mut vertices: Vec<Point3<f64>> =
            a.vertices.iter().map(|p| p + Vector3::new(0.5, 0.5, 0.5)).collect();
        let mut tris = a.triangles.clone();
        let map: Vec<u32> = a
            .vertices
            .iter()
            .map(|p| {
                let q = p + Vector3::new(1.5, 1.5, 0.5);
                match vertices.iter().position(|v| (v - q).norm() < 1e-12) {
                    Some(i) => i as u32,
                    None => {
                        vertices.push(q);
                        (vertices.len() - 1) as u32
                    }
                }
            })
            .collect();
        tris.extend(a.triangles.iter().map(|t| t.map(|i| map[i as usize])));
        let before = TriMesh { vertices: vertices.clone(), triangles: tris.clone() };
        assert_eq!(before.topology().non_manifold_edges, 1);
        let split = split_non_manifold(&mut vertices, &mut tris);
        let after = TriMesh { vertices, triangles: tris };
        assert_eq!(split, SplitCount { edges: 1, vertices: 2 });
        assert!(after.topology().is_watertight(), "{:?}", after.topology());
        assert!((after.signed_volume() - before.signed_volume()).abs() < 1e-12);
        assert!((after.signed_volume() - 2.0).abs() < 1e-12);
    }

    #[test]
    fn a_box_missing_a_corner_triangle_and_a_face_is_capped_with_the_right_orientation() {
        let mut m = TriMesh::cuboid([0.05; 3]);
        let full = m.signed_volume();
        // A one-triangle hole, and (on a second copy) a whole face's two triangles missing.
        m.triangles.remove(0);
        let (mut v, mut t) = (m.vertices.clone(), m.triangles.clone());
        let c = fill_small_holes(&mut v, &mut t, 8, 1.0);
        let capped = TriMesh { vertices: v, triangles: t };
        assert_eq!((c.filled, c.triangles, c.left_open), (1, 1, 0));
        assert!(capped.topology().is_watertight());
        assert!((capped.signed_volume() - full).abs() < 1e-15);
        let mut m = TriMesh::cuboid([0.05; 3]);
        m.triangles.drain(0..2);
        let (mut v, mut t) = (m.vertices.clone(), m.triangles.clone());
        let c = fill_small_holes(&mut v, &mut t, 8, 1.0);
        let capped = TriMesh { vertices: v, triangles: t };
        assert_eq!((c.filled, c.triangles), (1, 4));
        assert!(capped.topology().is_watertight());
        assert!((capped.signed_volume() - full).abs() < 1e-12);
        assert!((c.area_m2 - 0.01).abs() < 1e-12);
        // A loop longer than allowed stays open and is counted.
        let (mut v, mut t) = (m.vertices.clone(), m.triangles.clone());
        let c = fill_small_holes(&mut v, &mut t, 3, 1.0);
        assert_eq!((c.filled, c.left_open, c.longest_left_edges), (0, 1, 4));
    }
}
