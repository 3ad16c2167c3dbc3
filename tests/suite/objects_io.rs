//! Objects on disk: OBJ/STL import and export with repairs, and asset folders.

use nalgebra::{Point3, Vector3};
use ngdf::geometry::Pose;
use ngdf::io::Artifact;
use ngdf::objects::TriMesh;
use ngdf::objects::asset::ObjectAsset;
use ngdf::objects::import::{ImportOptions, import_mesh, repair_mesh, to_obj, to_stl};
use ngdf::objects::{DEFAULT_CELL_M, Family, make_mesh};
use ngdf::sim::Scene;
use ngdf::sim::mjcf::add_sections;

fn tmp_dir(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("ngdf-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn obj_and_stl_exports_import_to_the_same_mesh() {
    let dir = tmp_dir("roundtrip");
    let mesh = make_mesh(&Family::Mug.sample(2), DEFAULT_CELL_M).unwrap();
    std::fs::write(dir.join("mug.obj"), to_obj(&mesh)).unwrap();
    std::fs::write(dir.join("mug.stl"), to_stl(&mesh).unwrap()).unwrap();
    let (from_obj, r_obj) = import_mesh(dir.join("mug.obj"), &ImportOptions::default()).unwrap();
    let (from_stl, r_stl) = import_mesh(dir.join("mug.stl"), &ImportOptions::default()).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    assert!(from_obj == from_stl, "the OBJ and STL imports differ");
    assert!(r_obj.watertight && r_stl.watertight, "{r_obj:?} {r_stl:?}");
    assert_eq!((r_obj.dropped_pieces, r_obj.degenerate_triangles, r_obj.flipped), (0, 0, false));
    assert_eq!(from_obj.triangles.len(), mesh.triangles.len());
    assert!((from_obj.signed_volume() / mesh.signed_volume() - 1.0).abs() < 1e-4);
    // Re-centred: the handle made the box asymmetric in x; now it is centred on the z axis.
    let (lo, hi) = from_obj.bounds().unwrap();
    assert!((lo.x + hi.x).abs() < 1e-6 && (lo.y + hi.y).abs() < 1e-6 && lo.z.abs() < 1e-6);
    assert!(r_obj.recentred_by_m[0] < -0.01, "{:?}", r_obj.recentred_by_m);
}

#[test]
fn import_repairs_seams_strays_and_units_and_says_so() {
    // A 10 cm cube in millimetres whose faces do not share vertices (a split seam on every
    // edge), inward-facing, plus a stray triangle far away.
    let corners: Vec<[f64; 3]> = (0..8)
        .map(|i| [((i & 1) * 100) as f64, (((i >> 1) & 1) * 100) as f64, (((i >> 2) & 1) * 100) as f64])
        .collect();
    let faces = [
        [0, 1, 2],
        [1, 3, 2],
        [4, 6, 5],
        [5, 6, 7],
        [0, 4, 1],
        [1, 4, 5],
        [2, 3, 6],
        [3, 7, 6],
        [0, 2, 4],
        [2, 6, 4],
        [1, 5, 3],
        [3, 5, 7],
    ];
    let mut obj = String::new();
    for f in faces {
        for v in f {
            let c = corners[v];
            obj.push_str(&format!("v {} {} {}\n", c[0], c[1], c[2]));
        }
    }
    obj.push_str("v 500 500 500\nv 500.1 500 500\nv 500 500.1 500\n");
    for k in 0..13 {
        obj.push_str(&format!("f {} {} {}\n", 3 * k + 1, 3 * k + 2, 3 * k + 3));
    }
    let dir = tmp_dir("repair");
    let path = dir.join("cube_mm.obj");
    std::fs::write(&path, &obj).unwrap();
    let opts = ImportOptions { scale: 0.001, ..ImportOptions::default() };
    let (mesh, report) = import_mesh(&path, &opts).unwrap();
    assert_eq!(report.vertices_in, 39);
    assert_eq!(report.merged_vertices, 39 - 8 - 3);
    assert_eq!((report.dropped_pieces, report.dropped_triangles), (1, 1));
    assert!(report.flipped && report.watertight, "{report:?}");
    assert_eq!((mesh.vertices.len(), mesh.triangles.len()), (8, 12));
    assert!((mesh.signed_volume() - 1e-3).abs() < 1e-12);
    // Without the scale it is 0.5 m of millimetres... and 100 m across: refused, with a hint.
    let e = import_mesh(&path, &ImportOptions::default()).unwrap_err().to_string();
    assert!(e.contains("cube_mm.obj") && e.contains("across") && e.contains("scale"), "{e}");

    // A cube with one face missing is accepted with a warning.
    let open: String = obj.lines().filter(|l| !l.starts_with("f 1 2 3")).map(|l| format!("{l}\n")).collect();
    let open_path = dir.join("open.obj");
    std::fs::write(&open_path, open).unwrap();
    let (_, report) = import_mesh(&open_path, &opts).unwrap();
    assert!(!report.watertight && report.warnings[0].contains("boundary_edges"), "{report:?}");
    let e = ObjectAsset::from_file("open", &open_path, opts, Default::default()).unwrap_err().to_string();
    assert!(e.contains("not watertight"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn unusable_mesh_files_are_refused_by_name_and_fault() {
    let dir = tmp_dir("badmesh");
    let cases: [(&str, &str, &str); 5] = [
        ("empty.obj", "# nothing\n", "no triangles"),
        ("nan.obj", "v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n", "non-finite"),
        ("index.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", ""),
        ("mesh.ply", "ply\n", "unknown format"),
        ("junk.stl", "this is not an stl", "STL"),
    ];
    for (name, text, expect) in cases {
        let path = dir.join(name);
        std::fs::write(&path, text).unwrap();
        let e = import_mesh(&path, &ImportOptions::default()).unwrap_err().to_string();
        assert!(e.contains(name) && e.contains(expect), "{name}: {e}");
    }
    // Found by fuzzing: tobj 4.0.5 overflows on relative texture indices like `8/-31`; the
    // importer must answer, not panic (texture indices are dropped before tobj sees them).
    let path = dir.join("hostile.obj");
    std::fs::write(
        &path,
        "v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nv 0 0 0.1\nvt 3 2\nf 1 8/-31 /-1/-1 / /-1/-1 /-112\nf /-31 / /-1\n",
    )
    .unwrap();
    let e = import_mesh(&path, &ImportOptions::default()).unwrap_err().to_string();
    assert!(e.contains("hostile.obj"), "{e}");
    let crash = std::fs::read(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/fuzz/seeds/mesh_import/regress_tobj_vt_overflow"
    ))
    .unwrap();
    std::fs::write(dir.join("crash.obj"), &crash[1..]).unwrap();
    let _ = import_mesh(dir.join("crash.obj"), &ImportOptions::default());
    // A closed surface of zero volume: a triangle and its reverse.
    let path = dir.join("flat.obj");
    std::fs::write(&path, "v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nf 1 2 3\nf 1 3 2\n").unwrap();
    let e = import_mesh(&path, &ImportOptions::default()).unwrap_err().to_string();
    assert!(e.contains("flat.obj") && e.contains("no triangle is left"), "{e}");
    let e = import_mesh(dir.join("missing.obj"), &ImportOptions::default()).unwrap_err().to_string();
    assert!(e.contains("missing.obj"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn asset_folder_round_trips_and_loads_into_mujoco() {
    let dir = tmp_dir("asset");
    let asset = ObjectAsset::from_family("mug_3", Family::Mug.sample(3), 3, DEFAULT_CELL_M).unwrap();
    asset.save(dir.join("mug_3")).unwrap();
    let back = ObjectAsset::load(dir.join("mug_3")).unwrap();
    assert_eq!(back.manifest, asset.manifest);
    assert_eq!(back.parts.len(), asset.parts.len());
    // The files hold single precision, and the OBJ reader numbers vertices by first use: the
    // same triangles, in order, each corner within 1e-8 m of the original.
    assert_eq!(back.mesh.triangles.len(), asset.mesh.triangles.len());
    let corner = |m: &ngdf::objects::TriMesh, t: usize, k: usize| m.vertices[m.triangles[t][k] as usize];
    let mut worst = 0.0f64;
    for t in 0..asset.mesh.triangles.len() {
        for k in 0..3 {
            worst = worst.max((corner(&back.mesh, t, k) - corner(&asset.mesh, t, k)).norm());
        }
    }
    assert!(worst < 1e-8, "corners moved {worst} m");
    let json = std::fs::read_to_string(dir.join("mug_3/manifest.json")).unwrap();
    assert!(json.contains("\"family\": \"mug\"") && json.contains("\"seed\": 3"), "{json}");
    // Swapping two convex parts (both valid meshes: what MuJoCo simulates) is caught.
    let (p0, p1) = (dir.join("mug_3/part_000.obj"), dir.join("mug_3/part_001.obj"));
    let (b0, b1) = (std::fs::read(&p0).unwrap(), std::fs::read(&p1).unwrap());
    std::fs::write(&p0, &b1).unwrap();
    std::fs::write(&p1, &b0).unwrap();
    let e = ObjectAsset::load(dir.join("mug_3")).unwrap_err().to_string();
    assert!(e.contains("part_000.obj") && e.contains("parts_sha256"), "{e}");
    std::fs::write(&p0, &b0).unwrap();
    std::fs::write(&p1, &b1).unwrap();
    // Editing the mesh behind the manifest's back is caught.
    std::fs::write(dir.join("mug_3/mesh.obj"), "v 0 0 0\n").unwrap();
    let e = ObjectAsset::load(dir.join("mug_3")).unwrap_err().to_string();
    assert!(e.contains("mesh_sha256"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();

    let (assets, body) = back.to_mjcf(&Pose::translation(0.0, 0.0, 0.1)).unwrap();
    let xml = add_sections(&ngdf::sim::mjcf::hand_scene_xml_with(&body).unwrap(), &assets).unwrap();
    let scene = Scene::from_xml_str(&xml, "hand and mug_3").unwrap();
    let summary = ngdf::sim::scene::step_summary(&scene, 10).unwrap();
    assert_eq!(summary.bodies, 1 + 1 + 3 + 1, "world, target, hand + fingers, mug");
    // MuJoCo simulates the mesh's own mass distribution (not the convex parts', which fill
    // the mug's cavity): the protocol's 0.5 kg, the principal moments of the mesh's inertia.
    let m = scene.model();
    let body = scene.id(ngdf::sim::scene::ObjKind::Body, "mug_3").unwrap();
    assert!((m.body_mass()[body] - 0.5).abs() < 1e-12);
    let inertia = nalgebra::Matrix3::from_fn(|r, c| back.manifest.inertia_kg_m2[r][c]);
    let mut expected: Vec<f64> = inertia.symmetric_eigenvalues().iter().copied().collect();
    let mut got = m.body_inertia()[body].to_vec();
    expected.sort_by(f64::total_cmp);
    got.sort_by(f64::total_cmp);
    for (g, e) in got.iter().zip(&expected) {
        assert!((g / e - 1.0).abs() < 1e-6, "principal moments {got:?} vs the mesh's {expected:?}");
    }
}

/// A closed 6 cm x 10 cm cylinder carrying every defect the import repairs, each once: a
/// duplicate face, a face glued to its reverse along a surface edge (the two-triangle sliver
/// of real household meshes), a fin hanging off an edge, and a needle triangle (a vertex
/// 1e-8 m off the edge it splits). Returns (the mesh, the clean cylinder's triangle count).
fn cylinder_with_defects() -> (TriMesh, usize) {
    let mut m = TriMesh::cylinder(0.03, 0.1, 24);
    let clean = m.triangles.len();
    let add = |m: &mut TriMesh, p: Point3<f64>| {
        m.vertices.push(p);
        (m.vertices.len() - 1) as u32
    };
    // The needle: triangle t1 = (a, b, c) becomes (a, n, c) + (n, b, c), and the needle
    // (n, a, b) fills the gap to the neighbour across a-b.
    let t1 = m.triangles[0];
    let [a, b, c] = t1;
    let (pa, pb) = (m.vertices[a as usize], m.vertices[b as usize]);
    let off = (pb - pa).cross(&Vector3::z()).normalize() * 1e-8;
    let n = add(&mut m, Point3::from((pa.coords + pb.coords) / 2.0 + off));
    m.triangles[0] = [a, n, c];
    m.triangles.push([n, b, c]);
    m.triangles.push([n, a, b]);
    // A duplicate of another face.
    let dup = m.triangles[5];
    m.triangles.push(dup);
    // The glued sliver: a face on a surface edge and its reverse.
    let [d, e, _] = m.triangles[9];
    let x = add(&mut m, Point3::new(0.0, 0.0, 0.3));
    m.triangles.push([d, e, x]);
    m.triangles.push([d, x, e]);
    // A fin on another edge.
    let [f, g, _] = m.triangles[14];
    let y = add(&mut m, Point3::new(0.2, 0.0, 0.05));
    m.triangles.push([f, g, y]);
    (m, clean)
}

#[test]
fn import_removes_duplicates_glued_slivers_fins_and_needles_and_counts_each() {
    let (mesh, clean) = cylinder_with_defects();
    let reference = TriMesh::cylinder(0.03, 0.1, 24).signed_volume();
    assert!(mesh.topology().non_manifold_edges > 0, "{:?}", mesh.topology());
    let opts = ImportOptions { recentre: false, ..ImportOptions::default() };
    let (fixed, report) = repair_mesh(mesh, &opts, "defect fixture").unwrap();
    assert!(report.watertight, "{report:?}");
    assert_eq!(
        (
            report.duplicate_triangles,
            report.reversed_duplicate_triangles,
            report.fin_triangles,
            report.sliver_triangles
        ),
        (1, 2, 1, 1),
        "{report:?}"
    );
    // The needle's neighbour was split at the needle's corner: two triangles more than the
    // clean cylinder, the same volume.
    assert_eq!(fixed.triangles.len(), clean + 2);
    // (The needle's corner sits 1e-8 m off the edge: the split moves the surface by that.)
    assert!((fixed.signed_volume() / reference - 1.0).abs() < 1e-7);
    // Each repair alone, too: the sliver pair by itself leaves the cylinder's own faces.
    let mut only_sliver = TriMesh::cylinder(0.03, 0.1, 24);
    let [d, e, _] = only_sliver.triangles[3];
    only_sliver.vertices.push(Point3::new(0.0, 0.1, 0.3));
    let x = (only_sliver.vertices.len() - 1) as u32;
    only_sliver.triangles.extend([[d, e, x], [d, x, e]]);
    let (fixed, report) = repair_mesh(only_sliver, &opts, "sliver fixture").unwrap();
    assert!(report.watertight && report.reversed_duplicate_triangles == 2, "{report:?}");
    assert_eq!(fixed.triangles.len(), clean);
}

#[test]
fn an_open_main_surface_is_still_refused_with_its_fault_named() {
    let (mut mesh, _) = cylinder_with_defects();
    mesh.triangles.remove(20); // a hole in the surface itself
    let (_, report) = repair_mesh(mesh.clone(), &ImportOptions::default(), "holed fixture").unwrap();
    assert!(!report.watertight, "{report:?}");
    // The fin stays when stripping it cannot close the surface: the report names the hole.
    assert_eq!(report.fin_triangles, 0);
    assert!(report.warnings.iter().any(|w| w.contains("boundary_edges")), "{report:?}");
    let dir = tmp_dir("holed");
    let path = dir.join("holed.obj");
    std::fs::write(&path, to_obj(&mesh)).unwrap();
    let e = ObjectAsset::from_file("holed", &path, ImportOptions::default(), Default::default())
        .unwrap_err()
        .to_string();
    std::fs::remove_dir_all(&dir).unwrap();
    assert!(e.contains("holed.obj") && e.contains("not watertight"), "{e}");
}

/// A closed UV sphere of radius `r` (m), `n_lon` segments about z, with rings at the polar
/// angles `rings` (rad, in (0, pi), increasing): a fine one near a pole has edges shorter than
/// the importer's 1 um merge tolerance.
fn uv_sphere(r: f64, n_lon: usize, rings: &[f64]) -> TriMesh {
    let mut vertices = vec![Point3::new(0.0, 0.0, r)];
    for &t in rings {
        for j in 0..n_lon {
            let a = std::f64::consts::TAU * j as f64 / n_lon as f64;
            vertices.push(Point3::new(r * t.sin() * a.cos(), r * t.sin() * a.sin(), r * t.cos()));
        }
    }
    vertices.push(Point3::new(0.0, 0.0, -r));
    let south = (vertices.len() - 1) as u32;
    let at = |ring: usize, j: usize| (1 + ring * n_lon + j % n_lon) as u32;
    let mut triangles = Vec::new();
    for j in 0..n_lon {
        triangles.push([0, at(0, j), at(0, j + 1)]);
        for ring in 0..rings.len() - 1 {
            triangles.push([at(ring, j), at(ring + 1, j), at(ring + 1, j + 1)]);
            triangles.push([at(ring, j), at(ring + 1, j + 1), at(ring, j + 1)]);
        }
        triangles.push([at(rings.len() - 1, j), south, at(rings.len() - 1, j + 1)]);
    }
    TriMesh { vertices, triangles }
}

#[test]
fn a_fine_mesh_the_vertex_merge_would_open_is_merged_finer_and_says_so() {
    // The probe's case in small: a 5 cm sphere whose first rings about the pole have edges of
    // 0.3-0.9 um (1000 segments), under the importer's 1 um merge tolerance.
    let pi = std::f64::consts::PI;
    let mut rings: Vec<f64> = (1..=3).map(|k| pi * k as f64 / 1000.0).collect();
    rings.extend((1..20).map(|k| pi * k as f64 / 20.0));
    let sphere = uv_sphere(0.05, 1000, &rings);
    assert!(sphere.topology().is_watertight());
    // Merging within the tolerance, as the importer did, collapsed 72 vertices and patched 172
    // holes; now none is merged and nothing repaired.
    let coarse = ImportOptions { merge_tolerance_m: 1e-6, ..ImportOptions::default() };
    let (mesh, report) = repair_mesh(sphere.clone(), &coarse, "fine sphere").unwrap();
    assert!(report.watertight, "{report:?}");
    assert_eq!(mesh.triangles.len(), sphere.triangles.len(), "{report:?}");
    assert!((mesh.signed_volume() / sphere.signed_volume() - 1.0).abs() < 1e-9);
    let said = report.warnings.join("; ");
    assert!(
        said.contains("shorter than the 1e-6 m vertex merge tolerance") && said.contains("none collapsed"),
        "{said}"
    );
    assert_eq!(
        (report.merged_vertices, report.sliver_triangles, report.filled_holes),
        (0, 0, 0),
        "{report:?}"
    );
    // A mesh that is open for itself says the merge is not the cause it could be.
    let mut holed = sphere;
    holed.triangles.remove(5000);
    let (_, report) =
        repair_mesh(holed, &ImportOptions { max_hole_edges: 0, ..coarse }, "holed sphere").unwrap();
    assert!(!report.watertight);
    let said = report.warnings.join("; ");
    assert!(said.contains("within it and within"), "{said}");
}

#[test]
fn object_import_of_a_sliver_glued_mesh_succeeds_with_the_repairs_in_its_manifest() {
    let dir = tmp_dir("sliver-cli");
    let (mesh, _) = cylinder_with_defects();
    // In millimetres, off-centre: the import scales and shifts it.
    let mm = TriMesh {
        vertices: mesh
            .vertices
            .iter()
            .map(|p| Point3::from((p.coords + Vector3::new(0.05, 0.0, 0.02)) * 1000.0))
            .collect(),
        triangles: mesh.triangles.clone(),
    };
    let path = dir.join("glued.stl");
    std::fs::write(&path, to_stl(&mm).unwrap()).unwrap();
    let out = dir.join("asset");
    let status = std::process::Command::new(env!("CARGO_BIN_EXE_ngdf"))
        .args([
            "object",
            "import",
            path.to_str().unwrap(),
            "--scale",
            "0.001",
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&status.stdout).to_string();
    assert!(status.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&status.stderr));
    let asset = ObjectAsset::load(&out).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    let ngdf::objects::asset::ObjectSource::File { report, .. } = &asset.manifest.source else {
        panic!("an imported asset records its file")
    };
    assert!(report.reversed_duplicate_triangles == 2 && report.fin_triangles == 1, "{report:?}");
    // The manifest records the frame: 1 mm per unit, and the shift that re-centred it.
    let frame = asset.source_frame();
    assert_eq!(frame.scale, 0.001);
    assert!(
        (frame.translation_m[0] + 0.05).abs() < 1e-6 && (frame.translation_m[2] + 0.02).abs() < 1e-6,
        "{frame:?}"
    );
}

#[test]
fn every_convex_part_of_procedural_bottle_11_is_one_the_hand_collider_accepts() {
    // At V-HACD's default resolution (128) this bottle's parts included a 190 mm wall slab whose
    // single-precision hull parry3d refused as a convex polyhedron, so labelling its grasps
    // stopped; the decomposition now reports that voxelisation as failed and retries another.
    let asset = ObjectAsset::from_family("bottle_11", Family::Bottle.sample(11), 11, DEFAULT_CELL_M).unwrap();
    let (opts, cover) = &asset.manifest.decomposition;
    assert_ne!(opts.resolution, 128, "the first voxelisation was kept");
    assert!((0.99..1.1).contains(&cover.volume_ratio), "{cover:?}");
    ngdf::grasps::HandCollider::new(&asset).unwrap();
    // ... and so does the asset read back from its files (single precision).
    let dir = tmp_dir("bottle_11");
    asset.save(dir.join("bottle_11")).unwrap();
    ngdf::grasps::HandCollider::new(&ObjectAsset::load(dir.join("bottle_11")).unwrap()).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A YCB mesh unpacked by scripts/setup-ycb.sh (scripts/test.sh runs it first).
fn ycb(name: &str) -> std::path::PathBuf {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(".ycb").join(format!("{name}.stl"));
    assert!(path.is_file(), "{} is missing: run scripts/setup-ycb.sh", path.display());
    path
}

#[test]
fn ycb_meshes_with_a_non_manifold_edge_or_a_hole_import_watertight_and_say_what_was_repaired() {
    // The paper's YCB bowl: two sheets touching at a vertex, and a tiny hole.
    let bowl = ycb("024_bowl");
    let (mesh, report) = import_mesh(&bowl, &ImportOptions::default()).unwrap();
    assert!(report.watertight && mesh.topology().is_watertight(), "{report:?}");
    assert!(report.split_vertices > 0 && report.filled_holes > 0, "{report:?}");
    // The cap is tiny (a fraction of a square millimetre), and so is what it changed.
    assert!(report.hole_area_m2 < 1e-6 && report.hole_volume_change_m3.abs() < 1e-9, "{report:?}");
    assert!(mesh.signed_volume() > 3e-5, "{}", mesh.signed_volume());
    // Without the repairs it is not watertight, and an asset refuses it.
    let off = ImportOptions { max_hole_edges: 0, ..ImportOptions::default() };
    let (_, unrepaired) = import_mesh(&bowl, &off).unwrap();
    assert!(!unrepaired.watertight, "{unrepaired:?}");
    // A cup whose two sheets share an edge: split, no hole, the volume of its triangles.
    let (cup, report) = import_mesh(ycb("065-i_cups"), &ImportOptions::default()).unwrap();
    assert!(report.watertight && report.split_edges == 1 && report.filled_holes == 0, "{report:?}");
    assert!(cup.signed_volume() > 4e-5, "{}", cup.signed_volume());
}

#[test]
fn convex_parts_that_fill_a_cavity_are_measured_and_the_decomposition_redone_to_leave_it_open() {
    use ngdf::objects::decompose::{
        DecomposeOptions, FIT_BOUND_M, FIT_SAMPLES, REFINED, decompose_fitted, decompose_retrying, fit_report,
    };
    // A procedural cup's convex hull fills its cup: the hull's lid stands centimetres from the
    // mesh, while the default decomposition leaves the cup open and is kept as it is.
    let cup = make_mesh(&Family::Cup.sample(0), DEFAULT_CELL_M).unwrap();
    let hull = vec![convex_hull(&cup)];
    let lid = fit_report(&cup, &hull, FIT_SAMPLES, 0).unwrap();
    assert!(lid.quantile(0.99) > 0.01 && lid.share_outside(FIT_BOUND_M) > 0.05, "{:?}", lid.quantile(0.99));
    let (parts, used, cover) = decompose_fitted(&cup, &DecomposeOptions::default()).unwrap();
    // (This cup's voxelisation at 128 fails; decompose_retrying takes the next resolution.)
    assert_eq!(used.concavity, DecomposeOptions::default().concavity);
    assert!(!used.is_refit() && !DecomposeOptions::default().is_refit() && REFINED.is_refit());
    let fit = cover.fit_p99_m.unwrap();
    assert!(fit <= FIT_BOUND_M && fit < 0.1 * lid.quantile(0.99), "{cover:?}");
    assert_eq!(cover.parts, parts.len());
    // YCB's mug: V-HACD's first parts fill its cup from 30 mm up; redone, they follow it.
    let (mug, _) = import_mesh(ycb("025_mug"), &ImportOptions::default()).unwrap();
    let (first, _, _) = decompose_retrying(&mug, &DecomposeOptions::default()).unwrap();
    let before = fit_report(&mug, &first, FIT_SAMPLES, 0).unwrap().quantile(0.99);
    assert!(before > 0.01, "{before}");
    let (parts, used, cover) = decompose_fitted(&mug, &DecomposeOptions::default()).unwrap();
    assert!(used.is_refit(), "{used:?}");
    let after = cover.fit_p99_m.unwrap();
    assert!(after <= FIT_BOUND_M && parts.len() > first.len(), "{before} -> {cover:?}");
}

/// The convex hull of `mesh`, outward.
fn convex_hull(mesh: &TriMesh) -> TriMesh {
    let points: Vec<parry3d::math::Vector> =
        mesh.vertices.iter().map(ngdf::objects::mesh::parry_vector).collect();
    let (v, t) = parry3d::transformation::convex_hull(&points);
    let mut hull = TriMesh {
        vertices: v.iter().map(|p| Point3::new(p.x as f64, p.y as f64, p.z as f64)).collect(),
        triangles: t,
    };
    if hull.signed_volume() < 0.0 {
        hull.flip();
    }
    hull
}
