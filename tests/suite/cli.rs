//! The `ngdf` binary: exit codes and error messages as a user sees them.

use ngdf::log::palette::Outcome;
use std::process::Command;

fn ngdf(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_ngdf")).args(args).output().expect("run ngdf");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn info_reports_versions_and_passes_the_self_test() {
    let (ok, stdout, stderr) = ngdf(&["info"]);
    assert!(ok, "stdout: {stdout}\nstderr: {stderr}");
    assert!(stdout.contains(&format!("ngdf {}", ngdf::VERSION)), "{stdout}");
    assert!(stdout.contains("MuJoCo 3.17.0"), "{stdout}");
    assert!(stdout.contains("candle device: cpu"), "{stdout}");
    assert!(stdout.contains("self-test: ok"), "{stdout}");
}

#[test]
fn missing_file_is_an_error_not_a_panic() {
    let (ok, _, stderr) = ngdf(&["step", "/nonexistent/scene.xml"]);
    assert!(!ok);
    assert!(stderr.starts_with("error: /nonexistent/scene.xml"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[test]
fn bad_mjcf_is_an_error_naming_the_fault() {
    let dir = std::env::temp_dir().join(format!("ngdf-cli-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bad.xml");
    std::fs::write(&path, "<mujoco><worldbody><geom type=\"sphere\" bogus=\"2\"/></worldbody></mujoco>")
        .unwrap();
    let (ok, _, stderr) = ngdf(&["step", path.to_str().unwrap()]);
    std::fs::remove_dir_all(&dir).unwrap();
    assert!(!ok);
    assert!(stderr.contains("could not load MJCF") && stderr.contains("bogus"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[test]
fn object_make_and_render_write_an_asset_and_a_cloud() {
    let dir = std::env::temp_dir().join(format!("ngdf-cli-object-{}", std::process::id()));
    let asset = dir.join("bottle_4");
    let (ok, stdout, stderr) =
        ngdf(&["object", "make", "--family", "bottle", "--seed", "4", "--out", asset.to_str().unwrap()]);
    assert!(ok, "{stdout}\n{stderr}");
    assert!(stdout.contains("bottle_4:") && stdout.contains("convex parts"), "{stdout}");
    assert!(asset.join("manifest.json").is_file() && asset.join("part_000.obj").is_file());
    let rrd = dir.join("cloud.rrd");
    let (ok, stdout, stderr) = ngdf(&[
        "object",
        "render",
        asset.to_str().unwrap(),
        "--points",
        "500",
        "--rrd",
        rrd.to_str().unwrap(),
    ]);
    assert!(ok, "{stdout}\n{stderr}");
    assert!(stdout.contains("500 kept by farthest-point sampling"), "{stdout}");
    assert_eq!(&std::fs::read(&rrd).unwrap()[..4], b"RRF2");
    let (ok, _, stderr) = ngdf(&["object", "render", dir.join("nothing").to_str().unwrap()]);
    assert!(!ok && stderr.contains("manifest.json") && !stderr.contains("caused by"), "{stderr}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn grasps_relabel_then_dataset_build_compose_through_files() {
    use ngdf::objects::TriMesh;
    use ngdf::objects::asset::{ObjectAsset, ObjectSource};
    let dir = std::env::temp_dir().join(format!("ngdf-cli-grasps-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let asset = ObjectAsset::build(
        "box",
        ObjectSource::Primitive { shape: "box 5 cm".into() },
        TriMesh::cuboid([0.025; 3]),
        Default::default(),
    )
    .unwrap();
    asset.save(dir.join("object")).unwrap();
    let p = |s: &str| dir.join(s).to_str().unwrap().to_string();
    let (ok, stdout, stderr) = ngdf(&[
        "grasps",
        "relabel",
        &p("object"),
        "--count",
        "24",
        "--chunk",
        "8",
        "--out",
        &p("grasps"),
        "--rrd",
        &p("g.rrd"),
    ]);
    assert!(ok, "stdout: {stdout}\nstderr: {stderr}");
    assert!(stdout.contains("| 24 |") && stdout.contains("24 trials run"), "{stdout}");
    // Read back: each grasp group in its outcome's colour, as many markers as the table has.
    let rec = super::recordings::decode(&dir.join("g.rrd"));
    super::recordings::assert_conventions(&rec);
    let table = <ngdf::grasps::table::GraspTable as ngdf::io::Artifact>::load(dir.join("grasps")).unwrap();
    assert!(rec.entity("world/object/mesh").is_static);
    for o in [Outcome::Held, Outcome::FilteredOut, Outcome::Dropped] {
        let n = table.records.iter().filter(|r| ngdf::log::grasps::outcome(r) == o).count();
        let path = format!("world/grasps/{}", o.name());
        if n == 0 {
            assert!(!rec.entities.contains_key(&path));
            continue;
        }
        let e = rec.entity(&path);
        assert!(
            e.is_static && e.colors == vec![o.rgb()] && e.strips == n,
            "{path}: {:?}, {} markers",
            e.colors,
            e.strips
        );
    }
    let (ok, stdout, stderr) = ngdf(&[
        "dataset",
        "build",
        "--object",
        &p("object"),
        "--grasps",
        &p("grasps"),
        "--out",
        &p("set"),
        "--queries",
        "3000",
        "--shard-rows",
        "1000",
        "--eval-queries",
        "10",
        "--views",
        "1",
        "--positives",
        "all",
    ]);
    assert!(ok, "stdout: {stdout}\nstderr: {stderr}");
    assert!(dir.join("set/manifest.json").is_file() && dir.join("set/queries_002.parquet").is_file());
    // A grasp folder that is not one is refused by name.
    let (ok, _, stderr) =
        ngdf(&["dataset", "build", "--object", &p("object"), "--grasps", &p("object"), "--out", &p("x")]);
    assert!(!ok && stderr.contains("manifest.json") && !stderr.contains("panicked"), "{stderr}");
    // A model trains on the set; a second run into its folder without --resume is refused (the
    // finished checkpoint is kept), with --replace it starts over.
    let train = |extra: &[&str]| {
        let mut args = vec![
            "model",
            "train",
            "--data",
            &p("set"),
            "--out",
            &p("model"),
            "--epochs",
            "1",
            "--epoch-samples",
            "256",
            "--layers",
            "2",
            "--hidden",
            "16",
        ]
        .into_iter()
        .map(String::from)
        .collect::<Vec<_>>();
        args.extend(extra.iter().map(|s| s.to_string()));
        let refs: Vec<&str> = args.iter().map(|s| s.as_str()).collect();
        ngdf(&refs)
    };
    let (ok, stdout, stderr) = train(&[]);
    assert!(ok, "stdout: {stdout}\nstderr: {stderr}");
    let before = std::fs::read(dir.join("model/model.json")).unwrap();
    let (ok, _, stderr) = train(&[]);
    assert!(!ok && stderr.contains("holds a checkpoint already") && stderr.contains("--resume"), "{stderr}");
    assert_eq!(std::fs::read(dir.join("model/model.json")).unwrap(), before);
    let (ok, _, stderr) = train(&["--replace"]);
    assert!(ok, "{stderr}");
    // The same set twice, zero evaluation queries and an output that is a file: each named.
    let (ok, _, stderr) = ngdf(&["model", "train", "--data", &p("set"), &p("set"), "--out", &p("m2")]);
    assert!(!ok && stderr.contains("given twice"), "{stderr}");
    let eval = |queries: &str, out: &str| {
        ngdf(&[
            "eval",
            "levelset",
            "--model",
            &p("model"),
            "--data",
            &p("set"),
            "--object",
            &p("object"),
            "--queries",
            queries,
            "--steps",
            "5",
            "--out",
            out,
        ])
    };
    let (ok, _, stderr) = eval("0", &p("ev"));
    assert!(!ok && stderr.contains("0 were asked for"), "{stderr}");
    let (ok, _, stderr) = eval("2", &p("set/manifest.json"));
    assert!(!ok && stderr.contains("is a regular file, not a folder"), "{stderr}");
    let (ok, stdout, stderr) = eval("2", &p("ev"));
    assert!(ok && dir.join("ev/report.json").is_file(), "{stdout}\n{stderr}");
    // Sizes beyond the machine are refused before anything is reserved, naming the input.
    let sized = |flag: &str, n: &str| {
        let other = if flag == "--hidden" { ["--epoch-samples", "256"] } else { ["--hidden", "16"] };
        ngdf(&[
            "model",
            "train",
            "--data",
            &p("set"),
            "--out",
            &p("model_big"),
            "--epochs",
            "1",
            "--layers",
            "2",
            other[0],
            other[1],
            flag,
            n,
        ])
    };
    let (ok, _, stderr) = sized("--hidden", "1000000000");
    assert!(!ok && stderr.contains("layers of 1000000000") && stderr.contains("memory"), "{stderr}");
    let (ok, _, stderr) = sized("--epoch-samples", "1000000000000");
    assert!(!ok && stderr.contains("epochs x epoch_samples") && stderr.contains("hours"), "{stderr}");
    let (ok, _, stderr) =
        ngdf(&["grasps", "relabel", &p("object"), "--count", "1000000000000", "--out", &p("g2")]);
    assert!(!ok && stderr.contains("candidate count") && stderr.contains("more than 1000000"), "{stderr}");
    let big = |flag: &str, n: &str, out: &str| {
        ngdf(&[
            "dataset",
            "build",
            "--object",
            &p("object"),
            "--grasps",
            &p("grasps"),
            "--out",
            &p(out),
            flag,
            n,
        ])
    };
    let (ok, _, stderr) = big("--queries", "1000000000000000", "big_q");
    assert!(
        !ok && stderr.contains("queries: 1000000000000000 is more than 1000000000") && stderr.contains("GB"),
        "{stderr}"
    );
    let (ok, _, stderr) = big("--eval-queries", "1000000000000", "big_e");
    assert!(!ok && stderr.contains("eval queries 1000000000000") && stderr.contains("memory"), "{stderr}");
    // A cloud of no points is refused.
    let (ok, _, stderr) = ngdf(&["object", "render", &p("object"), "--points", "0"]);
    assert!(!ok && stderr.contains("--points 0"), "{stderr}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn demo_runs_end_to_end_on_a_small_budget_and_reuses_its_stages() {
    let dir = std::env::temp_dir().join(format!("ngdf-cli-demo-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = dir.to_str().unwrap();
    let args = [
        "demo",
        "--out",
        out,
        "--candidates",
        "60",
        "--queries",
        "5000",
        "--samples",
        "4000",
        "--eval-queries",
        "2",
        "--steps",
        "50",
    ];
    let (ok, stdout, stderr) = ngdf(&args);
    assert!(ok, "stdout: {stdout}\nstderr: {stderr}");
    for stage in [
        "[1/5] object",
        "[2/5] grasps: 60 candidates",
        "[3/5] training set: 5000 queries",
        "[4/5] model",
        "[5/5] level set: 2 queries",
    ] {
        assert!(stdout.contains(stage), "{stage} missing in:\n{stdout}");
    }
    assert!(stdout.contains("(n=2)"), "{stdout}");
    let table = std::fs::read_to_string(dir.join("levelset.md")).unwrap();
    assert!(table.contains("| mug_0 | 2 |"), "{table}");
    // The recording opens on the mug, its trails and the finals coloured as the report says.
    let report: ngdf::eval::report::LevelSetReport =
        serde_json::from_str(&std::fs::read_to_string(dir.join("levelset.json")).unwrap()).unwrap();
    super::recordings::assert_level_set_matches(&super::recordings::decode(&dir.join("demo.rrd")), &report);
    // Again: every stage's artifact is reused, and the table is the same.
    let (ok, _, stderr) = ngdf(&args);
    assert!(ok, "{stderr}");
    assert_eq!(std::fs::read_to_string(dir.join("levelset.md")).unwrap(), table);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn fit_takes_a_real_mesh_to_a_field_a_level_set_and_a_planned_grasp_and_resumes() {
    // YCB's mug (scripts/setup-ycb.sh), on a small budget.
    let mesh = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(".ycb/025_mug.stl");
    assert!(mesh.is_file(), "{} is missing: run scripts/setup-ycb.sh", mesh.display());
    let dir = std::env::temp_dir().join(format!("ngdf-cli-fit-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let args = [
        "fit",
        mesh.to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
        "--candidates",
        "80",
        "--queries",
        "5000",
        "--samples",
        "4000",
        "--eval-queries",
        "2",
        "--steps",
        "50",
        "--trials",
        "1",
    ];
    let (ok, stdout, stderr) = ngdf(&args);
    assert!(ok, "stdout: {stdout}\nstderr: {stderr}");
    for stage in [
        "[1/5] object: 025_mug",
        "[2/5] grasps: 80 candidates",
        "[3/5] training set of 5000",
        "[4/5] level set: 2 queries",
        "[5/5] reach and grasp",
    ] {
        assert!(stdout.contains(stage), "{stage} missing in:\n{stdout}");
    }
    assert!(stdout.contains("privileged"), "the reach rows are labelled: {stdout}");
    let fit = std::fs::read_to_string(dir.join("fit.md")).unwrap();
    assert!(fit.contains("| 025_mug | 2 |") && fit.contains("Made by `ngdf fit"), "{fit}");
    let report: ngdf::eval::report::LevelSetReport =
        serde_json::from_str(&std::fs::read_to_string(dir.join("levelset.json")).unwrap()).unwrap();
    super::recordings::assert_level_set_matches(
        &super::recordings::decode(&dir.join("levelset.rrd")),
        &report,
    );
    assert!(dir.join("plan.rrd").is_file());
    // Again: every stage is read back from the cache, and the level set's table is the same.
    let table = std::fs::read_to_string(dir.join("levelset.md")).unwrap();
    let (ok, _, stderr) = ngdf(&args);
    assert!(ok, "{stderr}");
    assert_eq!(std::fs::read_to_string(dir.join("levelset.md")).unwrap(), table);
    let _ = std::fs::remove_dir_all(&dir);
}
