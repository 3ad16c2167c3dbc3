//! Objects on disk: OBJ/STL import and export with repairs, and asset folders.

use ngdf::geometry::Pose;
use ngdf::objects::asset::ObjectAsset;
use ngdf::objects::import::{ImportOptions, import_mesh, to_obj, to_stl};
use ngdf::objects::{DEFAULT_CELL_M, Family, make_mesh};
use ngdf::robot::Panda;
use ngdf::robot::panda::add_sections;
use ngdf::sim::Scene;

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
    let e = ObjectAsset::from_file("open", &open_path, opts).unwrap_err().to_string();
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
    assert!(e.contains("flat.obj") && (e.contains("no volume") || e.contains("across")), "{e}");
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
    // Editing the mesh behind the manifest's back is caught.
    std::fs::write(dir.join("mug_3/mesh.obj"), "v 0 0 0\n").unwrap();
    let e = ObjectAsset::load(dir.join("mug_3")).unwrap_err().to_string();
    assert!(e.contains("mesh_sha256"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();

    let (assets, body) = back.to_mjcf(&Pose::translation(0.0, 0.0, 0.1)).unwrap();
    let xml = add_sections(&Panda::hand_scene_xml_with(&body).unwrap(), &assets).unwrap();
    let scene = Scene::from_xml_str(&xml, "hand and mug_3").unwrap();
    let summary = ngdf::sim::scene::step_summary(&scene, 10).unwrap();
    assert_eq!(summary.bodies, 1 + 1 + 3 + 1, "world, target, hand + fingers, mug");
}
