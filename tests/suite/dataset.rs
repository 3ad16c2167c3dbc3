//! Training data: labels against brute force, the flip, zero labels on positives, resumable
//! sharded training sets.

use nalgebra::Point3;
use ngdf::dataset::{GraspSet, NearGrasps, Search, TrainingSet, TrainingSetOptions, ViewOptions};
use ngdf::geometry::grasp::{control_point_distances, flip_about_approach, grasp_distance};
use ngdf::geometry::random::uniform_pose_in_ball;
use ngdf::grasps::table::{GraspOrigin, GraspRecord, GraspTable, Positives};
use ngdf::grasps::{GraspSource, ShakeOptions};
use ngdf::io::{Artifact, read_parquet};
use ngdf::objects::TriMesh;
use ngdf::objects::asset::{ObjectAsset, ObjectSource};
use ngdf::objects::mjcf::ObjectPhysics;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn grasps(n: usize, seed: u64) -> Vec<ngdf::geometry::Pose> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n).map(|_| uniform_pose_in_ball(&mut rng, &Point3::new(0.0, 0.0, 0.06), 0.1)).collect()
}

#[test]
fn label_of_a_positive_and_of_its_flip_is_zero() {
    let positives = grasps(50, 1);
    let set = GraspSet::new(&positives).unwrap();
    assert_eq!(set.len(), 100);
    for g in &positives {
        for q in [*g, flip_about_approach(g)] {
            for search in [Search::Tree, Search::BruteForce] {
                let (_, label) = set.nearest(&q, search);
                assert!(label.iter().all(|d| *d < 1e-12), "{label:?}");
            }
        }
    }
    assert!(GraspSet::new(&[]).unwrap_err().to_string().contains("positive grasps"));
}

#[test]
fn labels_equal_a_brute_force_recomputation_over_grasps_and_flips() {
    let positives = grasps(300, 2);
    let set = GraspSet::new(&positives).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let queries: Vec<_> =
        (0..2000).map(|_| uniform_pose_in_ball(&mut rng, &Point3::new(0.0, 0.0, 0.06), 0.5)).collect();
    let tree = set.label_all(&queries, Search::Tree);
    let blocked = set.label_all(&queries, Search::BruteForce);
    for (q, ((_, lt), (_, lb))) in queries.iter().zip(tree.iter().zip(&blocked)) {
        // The plainest recomputation: every positive and its flip, the mean control-point distance.
        let best = positives
            .iter()
            .flat_map(|g| [*g, flip_about_approach(g)])
            .min_by(|a, b| grasp_distance(q, a).total_cmp(&grasp_distance(q, b)))
            .unwrap();
        let expect = control_point_distances(q, &best);
        let mean = |l: &[f64; 5]| l.iter().sum::<f64>() / 5.0;
        assert!((mean(lt) - mean(&expect)).abs() < 1e-12, "tree {lt:?} vs {expect:?}");
        assert!((mean(lb) - mean(&expect)).abs() < 1e-12, "blocked {lb:?} vs {expect:?}");
        for k in 0..5 {
            assert!((lt[k] - expect[k]).abs() < 1e-9 || (mean(lt) - mean(&expect)).abs() < 1e-12);
        }
    }
}

fn table_for(asset: &ObjectAsset, positives: &[ngdf::geometry::Pose]) -> GraspTable {
    let records: Vec<GraspRecord> = positives
        .iter()
        .enumerate()
        .map(|(i, p)| GraspRecord {
            id: i as u32,
            source: GraspSource::Imported,
            pose: *p,
            success: i % 3 != 0,
            failed_stage: (i % 3 == 0).then_some(ngdf::grasps::Stage::Roll),
            final_gap_m: 0.03,
            contact_cosine: Some(if i % 2 == 0 { -0.99 } else { -0.5 }),
        })
        .collect();
    let origin = GraspOrigin::Imported {
        path: "test".into(),
        sha256: "0".into(),
        frame: "ngdf".into(),
        moved_by: None,
    };
    GraspTable::new(asset, origin, ShakeOptions::default(), vec![], records)
}

/// A 6 cm cube at the origin.
fn cube() -> ObjectAsset {
    ObjectAsset::build(
        "box",
        ObjectSource::Primitive { shape: "box 6 cm".into() },
        TriMesh::cuboid([0.03; 3]),
        ObjectPhysics::default(),
    )
    .unwrap()
}

#[test]
fn training_set_is_labelled_split_and_resumes_to_the_same_files() {
    let asset = cube();
    let table = table_for(&asset, &grasps(60, 4));
    let spec = TrainingSetOptions {
        queries: 5000,
        shard_rows: 2000,
        eval_queries: 100,
        views: ViewOptions { views: 2, points: 200, noise_m: 0.001, ..ViewOptions::default() },
        seed: 9,
        ..TrainingSetOptions::default()
    };
    let root = std::env::temp_dir().join(format!("ngdf-dataset-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let full = TrainingSet::build(&asset, &table, &spec, root.join("full"), &mut |_, _| {}).unwrap();
    // Filtered positives: successes (i % 3 != 0) with cosine -0.99 (even i).
    let filtered = (0..60).filter(|i| i % 3 != 0 && i % 2 == 0).count();
    assert_eq!(full.positives, filtered);
    // Three shards, the positives, the evaluation queries, the views' points and their poses.
    assert_eq!(full.files.len(), 3 + 4);
    assert_eq!(full.files.last().unwrap().file, "views.json");
    let shard = read_parquet(root.join("full/queries_000.parquet")).unwrap();
    assert_eq!(shard.height(), 2000);
    let val = shard.column("val").unwrap().bool().unwrap().iter().filter(|v| *v == Some(true)).count();
    assert_eq!(val, 100, "5% of the queries validate");
    let pos = read_parquet(root.join("full/positives.parquet")).unwrap();
    assert_eq!(pos.height(), 2 * filtered);
    assert!(pos.column("d0").unwrap().f32().unwrap().iter().all(|d| d == Some(0.0)));

    // A build killed after any of its files (an injected stop, then a torn temporary of the
    // next file's write) resumes to the same set.
    for k in 1..full.files.len() {
        let killed = root.join(format!("killed_{k}"));
        let stopped =
            TrainingSet::build_until(&asset, &table, &spec, &killed, &mut |_, _| {}, Some(k)).unwrap();
        assert!(stopped.is_none() && !killed.join("manifest.json").exists(), "stopped after {k} files");
        std::fs::write(killed.join(format!("{}.tmp{}", full.files[k].file, 99_999)), b"torn").unwrap();
        let resumed = TrainingSet::build(&asset, &table, &spec, &killed, &mut |_, _| {}).unwrap();
        assert_eq!(resumed, full, "killed after {k} files");
        let stray: Vec<_> = std::fs::read_dir(&killed)
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| n.contains(".tmp") || n == "progress.json")
            .collect();
        assert!(stray.is_empty(), "killed after {k} files: {stray:?} left");
    }

    // Every file that decides a result is vouched for: an edited view pose is refused by name.
    let views_json = std::fs::read(root.join("full/views.json")).unwrap();
    std::fs::write(
        root.join("full/views.json"),
        String::from_utf8_lossy(&views_json).replacen('1', "2", 1).as_bytes(),
    )
    .unwrap();
    let err = TrainingSet::load(root.join("full")).unwrap_err().to_string();
    assert!(err.contains("views.json") && err.contains("training set"), "{err}");
    std::fs::write(root.join("full/views.json"), &views_json).unwrap();
    TrainingSet::load(root.join("full")).unwrap();

    // A build killed after its first shard (here: the other files removed) resumes to the same bytes.
    let part = root.join("part");
    TrainingSet::build(&asset, &table, &spec, &part, &mut |_, _| {}).unwrap();
    for f in [
        "queries_001.parquet",
        "queries_002.parquet",
        "positives.parquet",
        "views.parquet",
        "views.json",
        "manifest.json",
    ] {
        std::fs::remove_file(part.join(f)).unwrap();
    }
    let resumed = TrainingSet::build(&asset, &table, &spec, &part, &mut |_, _| {}).unwrap();
    assert_eq!(resumed, full);
    // A finished set rebuilt in place is checked, not re-blessed: a truncated shard, or one
    // shard copied over another, is refused by name, and nothing is rewritten.
    let manifest = std::fs::read(part.join("manifest.json")).unwrap();
    let shard = std::fs::read(part.join("queries_001.parquet")).unwrap();
    std::fs::write(part.join("queries_001.parquet"), &shard[..shard.len() / 2]).unwrap();
    let err = TrainingSet::build(&asset, &table, &spec, &part, &mut |_, _| {}).unwrap_err().to_string();
    assert!(err.contains("queries_001.parquet") && err.contains("altered"), "{err}");
    std::fs::copy(part.join("queries_000.parquet"), part.join("queries_001.parquet")).unwrap();
    let err = TrainingSet::build(&asset, &table, &spec, &part, &mut |_, _| {}).unwrap_err().to_string();
    assert!(err.contains("queries_001.parquet"), "{err}");
    assert_eq!(std::fs::read(part.join("manifest.json")).unwrap(), manifest);
    // A shard a killed build left without vouching for it (no progress record) is built again.
    std::fs::write(part.join("queries_001.parquet"), &shard).unwrap();
    std::fs::remove_file(part.join("manifest.json")).unwrap();
    std::fs::write(part.join("queries_002.parquet"), b"torn").unwrap();
    let resumed = TrainingSet::build(&asset, &table, &spec, &part, &mut |_, _| {}).unwrap();
    assert_eq!(resumed, full);
    assert!(!part.join("progress.json").exists());
    // Other parameters in the same folder are refused.
    let other = TrainingSetOptions { positives: Positives::All, ..spec };
    let err = TrainingSet::build(&asset, &table, &other, &part, &mut |_, _| {}).unwrap_err();
    assert!(err.to_string().contains("other parameters"), "{err}");

    // Near-grasp queries start from training positives only: with no spread each one is a
    // positive or a flip outside the validation split (label 0); with the default spread, half
    // of them pull the mean label well below the uniform ball's.
    let small = TrainingSetOptions { queries: 2000, shard_rows: 2000, eval_queries: 10, ..spec };
    let labels = |spec: &TrainingSetOptions, name: &str| {
        let dir = root.join(name);
        TrainingSet::build(&asset, &table, spec, &dir, &mut |_, _| {}).unwrap();
        let q = read_parquet(dir.join("queries_000.parquet")).unwrap();
        let col =
            |c: &str| q.column(c).unwrap().f32().unwrap().iter().map(|v| v.unwrap()).collect::<Vec<_>>();
        let d: Vec<f32> =
            (0..q.height()).map(|i| (0..5).map(|k| col(&format!("d{k}"))[i]).sum::<f32>() / 5.0).collect();
        let nearest: Vec<u32> =
            q.column("nearest").unwrap().u32().unwrap().iter().map(|v| v.unwrap()).collect();
        let val: Vec<bool> = read_parquet(dir.join("positives.parquet"))
            .unwrap()
            .column("val")
            .unwrap()
            .bool()
            .unwrap()
            .iter()
            .map(|v| v.unwrap())
            .collect();
        (d, nearest, val)
    };
    let exact = TrainingSetOptions {
        near_fraction: 1.0,
        near: NearGrasps { position_m: 0.0, angle_rad: 0.0 },
        ..small
    };
    let (d, nearest, val) = labels(&exact, "exact");
    assert!(d.iter().all(|&x| x < 1e-6), "every query sits on a grasp");
    assert!(nearest.iter().all(|&i| !val[i as usize]), "none on a validation grasp");
    let mean = |d: &[f32]| d.iter().sum::<f32>() / d.len() as f32;
    let (uniform, _, _) = labels(&small, "uniform");
    let (near, _, _) = labels(&TrainingSetOptions { near_fraction: 0.5, ..small }, "near");
    assert!(mean(&near) < 0.75 * mean(&uniform), "near {} vs uniform {}", mean(&near), mean(&uniform));
    let bad = TrainingSetOptions { near_fraction: 1.5, ..small };
    let err = TrainingSet::build(&asset, &table, &bad, root.join("bad"), &mut |_, _| {}).unwrap_err();
    assert!(err.to_string().contains("near fraction"), "{err}");
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn a_clearance_keeps_the_positives_whose_grown_hand_clears_the_object() {
    let asset = cube();
    let table = table_for(&asset, &grasps(90, 5));
    let collider = ngdf::grasps::HandCollider::new(&asset).unwrap();
    let spec = TrainingSetOptions { positives: Positives::All, ..TrainingSetOptions::default() };
    let all = ngdf::dataset::training_set::clear_positives(&asset, &table, &spec).unwrap();
    assert_eq!(all, table.positives(Positives::All), "no clearance keeps every positive");
    let margin = 0.01;
    let kept = ngdf::dataset::training_set::clear_positives(
        &asset,
        &table,
        &TrainingSetOptions { clearance_m: margin, ..spec },
    )
    .unwrap();
    let expected: Vec<_> = all.iter().copied().filter(|g| !collider.open_hand_within(g, margin)).collect();
    assert_eq!(kept, expected);
    assert!(!kept.is_empty() && kept.len() < all.len(), "{} of {} kept", kept.len(), all.len());
    // The set trains on those alone, and an absent clearance leaves older cache keys as they were.
    let root = std::env::temp_dir().join(format!("ngdf-clearance-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let small = TrainingSetOptions {
        queries: 500,
        shard_rows: 500,
        eval_queries: 10,
        views: ViewOptions { views: 1, points: 100, noise_m: 0.0, ..ViewOptions::default() },
        clearance_m: margin,
        ..spec
    };
    let built = TrainingSet::build(&asset, &table, &small, root.join("set"), &mut |_, _| {}).unwrap();
    assert_eq!(built.positives, kept.len());
    assert!(!serde_json::to_string(&spec).unwrap().contains("clearance"));
    // A margin no positive clears is an error naming it: a table of the ones it dropped.
    let dropped: Vec<_> = all.iter().copied().filter(|g| collider.open_hand_within(g, margin)).collect();
    let err = ngdf::dataset::training_set::clear_positives(
        &asset,
        &table_for(&asset, &dropped),
        &TrainingSetOptions { clearance_m: margin, ..spec },
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("positive clearance") && err.contains("leaves none"), "{err}");
    let bad = TrainingSetOptions { clearance_m: -0.001, ..small };
    let err = TrainingSet::build(&asset, &table, &bad, root.join("bad"), &mut |_, _| {}).unwrap_err();
    assert!(err.to_string().contains("positive clearance"), "{err}");
    let _ = std::fs::remove_dir_all(&root);
}
