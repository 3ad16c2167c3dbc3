//! The real-system protocol: objects settled on the table by MuJoCo, the scene seen by noisy
//! cameras and segmented, and a plan from the segmented cloud executed with gravity on.

use nalgebra::{Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use ngdf::eval::reach::Method;
use ngdf::eval::reach::Sensing;
use ngdf::eval::realworld::{RealWorldOptions, TableWorld};
use ngdf::geometry::Pose;
use ngdf::objects::asset::{ObjectAsset, ObjectSource};
use ngdf::objects::mesh::TriMesh;
use ngdf::sim::table::{PlacementOptions, StableClass, TableScene, TableSpec};
use rand::SeedableRng;

/// A 6 cm wide, 12 cm tall cylinder (0.5 kg).
fn cylinder() -> ObjectAsset {
    ObjectAsset::build(
        "cylinder",
        ObjectSource::Primitive { shape: "cylinder r 3 cm h 12 cm".into() },
        TriMesh::cylinder(0.03, 0.12, 32),
        Default::default(),
    )
    .unwrap()
}

/// Grasps of the cylinder from above, 16 turns about its axis (object frame): hand z down, the
/// fingers across the axis, the tool centre point 2 cm below the top (so the palm keeps the goal
/// sets' 1 cm clearance from the cloud's 5 mm thick points).
fn top_grasps() -> Vec<Pose> {
    (0..16)
        .map(|i| {
            let a = std::f64::consts::PI * i as f64 / 16.0;
            let fingers = Vector3::new(a.cos(), a.sin(), 0.0);
            let down = -Vector3::z();
            let x = fingers.cross(&down);
            let r = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, fingers, down]));
            let origin = Vector3::new(0.0, 0.0, 0.10) - down * 0.1034;
            Pose::from_parts(Translation3::from(origin), UnitQuaternion::from_rotation_matrix(&r))
        })
        .collect()
}

#[test]
fn a_dropped_cylinder_comes_to_rest_on_the_table_and_one_dropped_off_it_is_reported() {
    let asset = cylinder();
    let table = TableSpec::default();
    let opts = PlacementOptions::default();
    let scene = TableScene::new(&asset, &table, &opts).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
    let mut classes = Vec::new();
    for _ in 0..4 {
        let s = scene.settle(&asset, &opts, &[], &mut rng).unwrap().unwrap();
        // At rest on the top: its lowest vertex on the table (within a millimetre of contact).
        let low = asset.mesh.vertices.iter().map(|p| (s.pose * p).z).fold(f64::INFINITY, f64::min);
        assert!((low - table.top_z_m).abs() < 2e-3, "lowest point {low} m, top {}", table.top_z_m);
        let c = s.pose * nalgebra::Point3::from(asset.manifest.centroid_m);
        assert!(table.over_top(&c), "{c}");
        classes.push(s.class);
    }
    // A cylinder rests standing, upside down (the same shape) or lying on its side.
    assert!(
        classes
            .iter()
            .all(|c| matches!(c, StableClass::Upright | StableClass::UpsideDown | StableClass::Sideways))
    );
    // Dropped beyond the table's edge it falls off: a reported outcome, not a pose.
    let off = scene.drop_pose(&asset, &UnitQuaternion::identity(), 0.9, 0.0, 0.01);
    let r = scene.let_go(&off, &opts).unwrap();
    assert!(r.is_err(), "{r:?}");
    // A region off the table is refused by name.
    let bad = PlacementOptions { region_max_m: [2.0, 0.1], ..opts };
    let e = TableScene::new(&asset, &table, &bad).err().unwrap().to_string();
    assert!(e.contains("placement setting region"), "{e}");
    // An object that never comes to rest (here: held to rest longer than a drop may take) is a
    // reported trial outcome naming every drop made, and no method runs on it.
    let never = PlacementOptions { max_settle_s: 0.2, rest_hold_s: 0.5, max_draws: 3, ..opts };
    let world = TableWorld::new(&asset, RealWorldOptions { placement: never, ..Default::default() }).unwrap();
    let group = world.trial_group("bottle", &[(Method::O1, None)], &[], Sensing::Clean, 7, 0).unwrap();
    let t = &group.trials[0].0;
    assert_eq!((t.failure_stage.as_str(), t.failed_drops, t.reach.is_none()), ("settle", 3, true), "{t:?}");
    assert!(t.failure_reason.contains("3 drops"), "{}", t.failure_reason);
}

#[test]
fn a_cylinder_on_the_table_is_segmented_from_noisy_cameras_and_grasped_from_its_cloud() {
    let asset = cylinder();
    let grasps = top_grasps();
    // Placed upright (the paper's protocol: each object in one of its graspable configurations).
    let world =
        TableWorld::new(&asset, RealWorldOptions::default()).unwrap().with_classes(&[StableClass::Upright]);
    let k = 2;
    let stable = world.stable_pose(7, k).unwrap().unwrap();
    assert_eq!(stable.class, StableClass::Upright);
    for sensing in [Sensing::Clean, Sensing::Noisy] {
        let sensed = world.sense(&stable.pose, sensing, 7, k).unwrap();
        let seg = sensed.segmentation.as_ref().unwrap();
        // The segmented cloud is the cylinder's (ground-truth labels), most of what the cameras saw
        // of it, and the table plane is the table's top.
        assert!(sensed.precision > 0.97, "{sensing:?}: precision {}", sensed.precision);
        assert!(sensed.recall > 0.8, "{sensing:?}: recall {}", sensed.recall);
        assert!((seg.plane.offset_m - 0.4).abs() < 3e-3 && seg.plane.normal[2] > 0.999, "{:?}", seg.plane);
        // The planner's grid: inside the table below its top, clear above it away from the cloud
        // and at the robot's base, off the table's edge.
        let grid = sensed.grid.as_ref().unwrap();
        let c = stable.pose.translation.vector;
        assert!(grid.distance(&nalgebra::Point3::new(c.x + 0.15, c.y, 0.37)) < 0.0);
        assert!(grid.distance(&nalgebra::Point3::new(c.x + 0.15, c.y, 0.55)) > 0.1);
        assert!(grid.distance(&nalgebra::Point3::new(0.0, 0.0, 0.2)) > 0.15);
    }
    // O1 with the known grasps, planned in the cloud's scene, executed with gravity on.
    let group = world.trial_group("bottle", &[(Method::O1, None)], &grasps, Sensing::Noisy, 7, k).unwrap();
    let t = &group.trials[0].0;
    assert_eq!(t.stable_pose, "upright");
    assert!(t.clean_success, "{t:?}");
    let run = t.reach.as_ref().unwrap().execution.as_ref().unwrap();
    assert!(run.held && run.object_rise_m > 0.25, "{run:?}");
    // Its recording: the table, each camera's depth, the scene cloud, the fitted plane, the kept
    // cluster, the arm along its plan.
    let path = std::env::temp_dir().join(format!("ngdf-table-trial-{}.rrd", std::process::id()));
    let written =
        ngdf::log::realworld::record_trial(&path, &world, &group, "test", &[("object", "cylinder".into())])
            .unwrap();
    assert_eq!(written.as_deref(), Some(path.as_path()));
    let rec = crate::recordings::decode(&path);
    crate::recordings::assert_conventions(&rec);
    for e in [
        "world/table",
        "world/cameras/3/depth",
        "world/scene_cloud",
        "world/table_plane",
        "world/cloud",
        "world/object/mesh",
    ] {
        assert!(rec.entity(e).is_static, "{e}");
    }
    assert!(
        rec.entities.keys().any(|k| k.starts_with("world/robot/link0")),
        "{:?}",
        rec.entities.keys().collect::<Vec<_>>()
    );
    let _ = std::fs::remove_file(&path);
}
