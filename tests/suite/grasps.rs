//! Grasp data: the shaking trial's physics, candidates, the filter, tables and relabelling.

use nalgebra::{Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use ngdf::geometry::Pose;
use ngdf::grasps::hand::OPEN_HAND;
use ngdf::grasps::import::{GraspFrame, GraspsGivenIn, grasp_fit, read_grasp_file};
use ngdf::grasps::table::GraspTable;
use ngdf::grasps::{
    CandidateOptions, GraspOrigin, GraspSource, HandCollider, RelabelOutcome, RunOptions, ShakeOptions,
    ShakeScene, Stage, finger_contacts, relabel, sample_candidates,
};
use ngdf::io::Artifact;
use ngdf::objects::TriMesh;
use ngdf::objects::asset::{ObjectAsset, ObjectSource};
use ngdf::objects::import::SourceFrame;
use ngdf::objects::mjcf::ObjectPhysics;
use ngdf::robot::panda::HAND_MJCF;
use ngdf::robot::panda::TCP_OFFSET_M;
use ngdf::sim::Scene;
use ngdf::sim::arm::body_pose;
use ngdf::sim::scene::ObjKind;

fn primitive(name: &str, shape: &str, mesh: TriMesh) -> ObjectAsset {
    ObjectAsset::build(name, ObjectSource::Primitive { shape: shape.into() }, mesh, ObjectPhysics::default())
        .unwrap()
}

/// A 5 cm cylinder, 12 cm tall, base on z = 0.
fn cylinder() -> ObjectAsset {
    primitive("cylinder", "cylinder r=0.025 h=0.12", TriMesh::cylinder(0.025, 0.12, 48))
}

/// A grasp whose tcp is at `tcp`, approaching along `approach`, fingers closing along `closing`.
fn grasp_at(tcp: Point3<f64>, approach: Vector3<f64>, closing: Vector3<f64>) -> Pose {
    let z = approach.normalize();
    let y = closing.normalize();
    let x = y.cross(&z);
    let r = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
    let origin = tcp - z * TCP_OFFSET_M;
    Pose::from_parts(Translation3::from(origin.coords), UnitQuaternion::from_rotation_matrix(&r))
}

/// A 10 x 10 cm plate, 3 mm thick (z).
fn plate() -> ObjectAsset {
    primitive("plate", "box 0.1 x 0.1 x 0.003", TriMesh::cuboid([0.05, 0.05, 0.0015]))
}

fn centred_cylinder_grasp() -> Pose {
    grasp_at(Point3::new(0.0, 0.0, 0.06), Vector3::x(), Vector3::y())
}

/// How far the hand really travelled in a traced trial, in its rest frame: (linear shake,
/// slow linear shake (m), roll (rad)).
fn reached(trace: &[ngdf::grasps::shake::TraceStep], rest: &Pose) -> (f64, f64, f64) {
    let reach = |stage: Stage| {
        trace
            .iter()
            .filter(|s| s.stage == stage)
            .map(|s| (rest.inverse() * s.hand).translation.z)
            .fold(0.0, f64::max)
    };
    let roll = trace
        .iter()
        .filter(|s| s.stage == Stage::Roll)
        .map(|s| {
            let r = (rest.inverse() * s.hand).rotation;
            let x = r * Vector3::x();
            // Signed, with a half turn read as +pi: a lagging hand rolls back a little past 0.
            let a = x.y.atan2(x.x);
            if a < -std::f64::consts::FRAC_PI_2 { a + std::f64::consts::TAU } else { a }
        })
        .fold(0.0, f64::max);
    (reach(Stage::Linear), reach(Stage::SlowLinear), roll)
}

/// Where a first-order lag of time constant `tau` (s) is at the end of a ramp of `amplitude`
/// over `duration` (s), starting at rest on the ramp's start.
fn lagged_ramp(amplitude: f64, duration: f64, tau: f64) -> f64 {
    amplitude / duration * (duration - tau * (1.0 - (-duration / tau).exp()))
}

#[test]
fn centred_grasp_across_a_5cm_cylinder_holds_and_the_hand_travels_as_the_original_arm_did() {
    let params = ShakeOptions::default();
    let shake = ShakeScene::new(&cylinder(), params).unwrap();
    let mut data = shake.make_data();
    let (outcome, trace) = shake.run_traced(&mut data, &centred_cylinder_grasp()).unwrap();
    assert!(outcome.success, "{outcome:?}");
    assert!((outcome.final_gap_m - 0.05).abs() < 0.005, "jaw gap {} on a 5 cm cylinder", outcome.final_gap_m);
    // The hand lags its commands as the original's position-controlled arm did (0.1 s), at
    // no more than the Panda's speeds and accelerations: along the axis it travels at least
    // what a first-order lag travels of each ramp (about half the commanded shake), and a
    // little more, since it cannot stop dead when a leg turns back. About the axis the
    // Panda's joint 7 (20 rad/s^2, 2.61 rad/s) allows less than a third of the original's roll.
    let (linear, slow, roll) = reached(&trace, &shake.rest_pose());
    let tau = params.hand_lag_s;
    let expect = [
        (linear, lagged_ramp(params.linear_m, params.linear_s, tau), "linear shake"),
        (slow, lagged_ramp(params.linear_m, params.linear_s * params.slow_factor, tau), "slow shake"),
    ];
    for (got, lag, what) in expect {
        assert!(got > lag - 0.002 && got < lag + 0.03, "{what} reached {got}, a 0.1 s lag {lag}");
    }
    assert!(roll > 0.3 && roll < 0.5, "roll reached {roll} rad");
    // Speeds and accelerations of the setpoints' path (10 ms differences), within the bounds.
    let rest = shake.rest_pose();
    let dt = params.timestep_s;
    let w = 5;
    let along: Vec<f64> = trace.iter().map(|s| (rest.inverse() * s.target).translation.z).collect();
    let about: Vec<f64> = trace
        .iter()
        .map(|s| {
            let x = (rest.inverse() * s.target).rotation * Vector3::x();
            x.y.atan2(x.x)
        })
        .collect();
    let peak = |x: &[f64], order: i32| {
        (w..x.len() - w)
            .map(|i| {
                let d =
                    if order == 1 { (x[i + w] - x[i - w]) / 2.0 } else { x[i + w] - 2.0 * x[i] + x[i - w] };
                (d / (w as f64 * dt).powi(order)).abs()
            })
            .fold(0.0, f64::max)
    };
    let bounds = [
        (peak(&along, 1), params.hand_max_speed_m_s, "speed (m/s)"),
        (peak(&along, 2), params.hand_max_accel_m_s2, "acceleration (m/s^2)"),
        (peak(&about, 1), params.hand_max_angular_speed_rad_s, "angular speed (rad/s)"),
        (peak(&about, 2), params.hand_max_angular_accel_rad_s2, "angular acceleration (rad/s^2)"),
    ];
    for (got, bound, what) in bounds {
        assert!(
            got <= bound * 1.01 && got > 0.3 * bound,
            "the hand's peak {what} {got} against its bound {bound}"
        );
    }
    // The weld follows the lagging setpoint closely.
    let worst = trace
        .iter()
        .map(|s| (s.hand.translation.vector - s.target.translation.vector).norm())
        .fold(0.0, f64::max);
    assert!(worst < 0.01, "the hand trailed its setpoint by {worst} m");
    // The object is still across the jaw: the cylinder's axis passes within 3 mm of the tcp
    // (it may slide along its own axis).
    let last = trace.last().unwrap();
    let held = last.hand.inverse() * last.object;
    let axis = held.rotation * Vector3::z();
    let to_tcp = Vector3::new(0.0, 0.0, TCP_OFFSET_M) - held.translation.vector;
    let off_axis = (to_tcp - axis * to_tcp.dot(&axis)).norm();
    assert!(off_axis < 0.003, "the cylinder's axis is {off_axis} m from the tcp");

    // The squeeze: each finger presses with the Panda hand's 70 N, give or take the drive's
    // proportional band (0.3 s: long enough for the fingers to reach the cylinder and settle).
    let settle = ShakeScene::new(&cylinder(), ShakeOptions { close_s: 0.3, ..params }).unwrap();
    let mut data = settle.make_data();
    settle.close_only(&mut data, &centred_cylinder_grasp()).unwrap();
    for f in settle.finger_forces_n(&data) {
        assert!((60.0..=90.0).contains(&f), "finger force {f} N");
    }
}

#[test]
fn the_first_release_trial_tracks_its_commands_exactly() {
    let shake = ShakeScene::new(&cylinder(), ShakeOptions::first_release()).unwrap();
    let mut data = shake.make_data();
    let (outcome, trace) = shake.run_traced(&mut data, &centred_cylinder_grasp()).unwrap();
    assert!(outcome.success, "{outcome:?}");
    let (linear, slow, roll) = reached(&trace, &shake.rest_pose());
    assert!((linear - 0.15).abs() < 0.002, "linear shake reached {linear}");
    assert!((slow - 0.15).abs() < 0.002, "slow shake reached {slow}");
    assert!((roll.to_degrees() - 180.0).abs() < 2.0, "roll reached {} deg", roll.to_degrees());
    // The weld is a stiff spring, not a rigid link: at the shake's peak speed (1.6 m/s) the
    // hand trails its target by about a centimetre, and still reaches the amplitude.
    let worst = trace
        .iter()
        .map(|s| (s.hand.translation.vector - s.target.translation.vector).norm())
        .fold(0.0, f64::max);
    assert!(worst < 0.02, "the hand lagged its target by {worst} m");
}

#[test]
fn grasp_on_empty_air_fails_once_the_jaw_has_shut() {
    let air = grasp_at(Point3::new(0.5, 0.5, 0.5), Vector3::x(), Vector3::y());
    // The original's 0.13 s leaves the fingers still travelling (0.2 m/s): the jaw shuts
    // during the linear shake, and the trial fails there, as the original's did.
    let shake = ShakeScene::new(&cylinder(), ShakeOptions::default()).unwrap();
    let outcome = shake.run(&mut shake.make_data(), &air).unwrap();
    assert_eq!(outcome.failed_stage, Some(Stage::Linear), "{outcome:?}");
    assert!(outcome.final_gap_m < 0.002, "the jaw should have closed: gap {}", outcome.final_gap_m);
    // The first release gave the fingers 0.3 s and failed it at the close.
    let first = ShakeScene::new(&cylinder(), ShakeOptions::first_release()).unwrap();
    let outcome = first.run(&mut first.make_data(), &air).unwrap();
    assert_eq!(outcome.failed_stage, Some(Stage::Close), "{outcome:?}");
}

#[test]
fn trial_parameters_out_of_their_domain_are_refused_by_name() {
    let cases = [
        (ShakeOptions { hand_lag_s: -0.1, ..ShakeOptions::default() }, "hand_lag_s"),
        (ShakeOptions { timestep_s: 0.05, ..ShakeOptions::default() }, "timestep_s"),
        (ShakeOptions { pad_torsion_m: f64::NAN, ..ShakeOptions::default() }, "pad_torsion_m"),
        (ShakeOptions { close_s: 0.0, ..ShakeOptions::default() }, "close_s"),
    ];
    for (params, name) in cases {
        let e = ShakeScene::new(&cylinder(), params).unwrap_err().to_string();
        assert!(e.contains(name), "{name}: {e}");
    }
    // What the scene runs is what the manifest says: the timestep and the pads' torsion.
    let p = ShakeOptions { timestep_s: 0.001, pad_torsion_m: 0.004, ..ShakeOptions::default() };
    let shake = ShakeScene::new(&cylinder(), p).unwrap();
    let read: std::collections::HashMap<_, _> = shake.physical_parameters().into_iter().collect();
    assert_eq!(read["solver.timestep_s"], 0.001);
    assert_eq!(read["pad.friction_torsion"], 0.004);
}

#[test]
fn pinching_a_thin_edge_with_the_pads_edge_fails_during_shaking() {
    // The hand approaches along the plate's edge (y), closing across its 3 mm thickness (z);
    // the pads (17.5 mm wide along the plate's x) overlap the plate by `overlap`.
    let shake = ShakeScene::new(&plate(), ShakeOptions::default()).unwrap();
    let edge_grasp =
        |overlap: f64| grasp_at(Point3::new(-0.05 - 0.00875 + overlap, 0.0, 0.0), Vector3::y(), Vector3::z());
    let thin = shake.run(&mut shake.make_data(), &edge_grasp(0.002)).unwrap();
    assert!(!thin.success, "{thin:?}");
    assert!(
        matches!(thin.failed_stage, Some(Stage::Linear | Stage::Roll | Stage::SlowLinear)),
        "a 2 mm pinch closes fine and fails in the shaking: {thin:?}"
    );
    // Across the whole pad the same edge survives the linear shake that the pinch did not.
    let full = shake.run(&mut shake.make_data(), &edge_grasp(0.016)).unwrap();
    assert!(full.failed_stage.is_none_or(|s| s > thin.failed_stage.unwrap()), "{full:?} vs {thin:?}");
}

#[test]
fn open_hand_boxes_are_the_mjcf_geoms_with_fingers_open() {
    let scene = Scene::from_xml_str(HAND_MJCF, "mjcf/hand.xml").unwrap();
    let mut data = scene.make_data();
    for j in ["finger_joint1", "finger_joint2"] {
        let adr = scene.model().jnt_qposadr()[scene.id(ObjKind::Joint, j).unwrap()] as usize;
        data.qpos_mut()[adr] = 0.04;
    }
    data.forward();
    let hand = body_pose(&data, scene.id(ObjKind::Body, "hand").unwrap());
    for b in OPEN_HAND {
        let g = scene.id(ObjKind::Geom, b.geom).unwrap();
        let p = data.geom_xpos()[g];
        let local = hand.inverse() * Point3::new(p[0], p[1], p[2]);
        assert!((local - Point3::from(b.centre_m)).norm() < 1e-9, "{}: {local} vs {:?}", b.geom, b.centre_m);
        let size = scene.model().geom_size()[g];
        for (s, h) in size.iter().zip(b.half_m) {
            assert!((s - h).abs() < 1e-12, "{} size", b.geom);
        }
    }
}

#[test]
fn contact_cosine_is_minus_one_across_the_centre_and_follows_the_chord_off_it() {
    let c = cylinder();
    let collider = HandCollider::new(&c).unwrap();
    let centred = finger_contacts(&collider, &centred_cylinder_grasp()).unwrap();
    // The 48-gon's faces are 7.5 deg apart: across a vertex the normals are 7.5 deg off.
    assert!(centred.cosine() < -0.99, "{}", centred.cosine());
    // Closing along y on a chord at x = r/2: normals (d, +-s)/r, cosine 2 d^2 / r^2 - 1 = -0.5.
    let off = grasp_at(Point3::new(0.0125, 0.0, 0.06), -Vector3::z(), Vector3::y());
    let cos = finger_contacts(&collider, &off).unwrap().cosine();
    // (Within the facets' quantisation of the normals.)
    assert!((cos + 0.5).abs() < 0.12, "{cos}");
    let air = grasp_at(Point3::new(0.5, 0.5, 0.5), Vector3::x(), Vector3::y());
    assert!(finger_contacts(&collider, &air).is_none());
}

#[test]
fn the_hand_grown_by_a_margin_collides_once_the_margin_passes_its_clearance() {
    let c = cylinder();
    let collider = HandCollider::new(&c).unwrap();
    // Fingers open to +-40 mm around a 25 mm radius: 15 mm either side (the palm is 20 mm off).
    let g = centred_cylinder_grasp();
    assert!(!collider.open_hand_collides(&g));
    assert!(!collider.open_hand_within(&g, 0.0));
    assert!(!collider.open_hand_within(&g, 0.014));
    assert!(collider.open_hand_within(&g, 0.016));
    // 10 mm to the side: 5 mm from the near finger.
    let shifted = grasp_at(Point3::new(0.0, 0.01, 0.06), Vector3::x(), Vector3::y());
    assert!(!collider.open_hand_within(&shifted, 0.004));
    assert!(collider.open_hand_within(&shifted, 0.006));
}

#[test]
fn candidates_are_deterministic_collision_free_and_antipodal() {
    let c = cylinder();
    let opts = CandidateOptions { count: 60, ..CandidateOptions::default() };
    let a = sample_candidates(&c, &opts, 7).unwrap();
    assert_eq!(a, sample_candidates(&c, &opts, 7).unwrap());
    assert_ne!(a, sample_candidates(&c, &opts, 8).unwrap());
    assert_eq!(a.len(), 60);
    let collider = HandCollider::new(&c).unwrap();
    assert!(a.iter().all(|g| !collider.open_hand_collides(&g.pose)));
    let count = |s: GraspSource| a.iter().filter(|g| g.source == s).count();
    assert_eq!(
        (count(GraspSource::Antipodal), count(GraspSource::Perturbed), count(GraspSource::Random)),
        (42, 12, 6)
    );
    // Antipodal grasps close on nearly opposed faces; the depth jitter moves the pads off the
    // sampled chord, so on a curved side the normals are up to some 30 deg apart.
    let opposed = a
        .iter()
        .filter(|g| g.source == GraspSource::Antipodal)
        .filter(|g| finger_contacts(&collider, &g.pose).is_some_and(|f| f.cosine() < -0.85))
        .count();
    assert!(opposed >= 38, "{opposed} of 42 antipodal grasps have opposed contacts");
    let bad = CandidateOptions { perturbed_share: 0.8, random_share: 0.5, ..opts };
    assert!(sample_candidates(&c, &bad, 7).unwrap_err().to_string().contains("candidate shares"));
}

fn relabel_into(dir: &std::path::Path, threads: usize, stop: Option<usize>) -> RelabelOutcome {
    let c = cylinder();
    let options = CandidateOptions { count: 40, ..CandidateOptions::default() };
    let candidates = sample_candidates(&c, &options, 3).unwrap();
    let run = RunOptions { threads: Some(threads), chunk_size: 8, stop_after_chunks: stop, overwrite: false };
    relabel(
        &c,
        &candidates,
        GraspOrigin::Sampled { seed: 3, options },
        ShakeOptions::default(),
        dir,
        &run,
        &mut |_, _| {},
    )
    .unwrap()
}

#[test]
fn relabelling_is_identical_for_1_and_2_threads_and_after_a_resumed_kill() {
    let root = std::env::temp_dir().join(format!("ngdf-relabel-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let RelabelOutcome::Complete(one) = relabel_into(&root.join("one"), 1, None) else { panic!() };
    relabel_into(&root.join("two"), 2, None);
    let bytes = |d: &str| std::fs::read(root.join(d).join("grasps.parquet")).unwrap();
    assert_eq!(bytes("one"), bytes("two"), "grasp tables differ between 1 and 2 threads");
    // Killed after 2 of 5 chunks, then restarted: the same table, with no chunk left behind.
    let stopped = relabel_into(&root.join("resumed"), 2, Some(2));
    assert_eq!(stopped, RelabelOutcome::Stopped { chunks_done: 2, chunks_total: 5 });
    // A chunk a killed run of other inputs left there is not reused, and goes with the rest.
    std::fs::copy(
        std::fs::read_dir(root.join("resumed/chunks")).unwrap().next().unwrap().unwrap().path(),
        root.join("resumed/chunks/0123456789abcdef_00000.parquet"),
    )
    .unwrap();
    let RelabelOutcome::Complete(resumed) = relabel_into(&root.join("resumed"), 2, None) else { panic!() };
    assert_eq!(bytes("one"), bytes("resumed"));
    assert!(!root.join("resumed/chunks").exists());
    assert_eq!(one, resumed);
    // The table reads back as written; a tampered table is refused.
    let loaded = GraspTable::load(root.join("one")).unwrap();
    assert_eq!(loaded, *one);
    let s = &one.manifest.summary;
    assert_eq!(s.candidates, 40);
    assert_eq!(s.positives, one.records.iter().filter(|r| r.success).count());
    assert!(s.positives > 0 && s.positives < 40, "{s:?}");
    assert_eq!(s.failures_by_stage.values().sum::<usize>(), 40 - s.positives);
    assert!(
        one.manifest.physical_parameters.iter().any(|(k, v)| k == "object.mass_kg" && (v - 0.5).abs() < 0.01)
    );
    // A rerun on the finished folder gives its table back without simulating (no chunk
    // written); other inputs are refused unless asked to replace it.
    let RelabelOutcome::Complete(again) = relabel_into(&root.join("one"), 2, Some(0)) else {
        panic!("a finished table is returned, not recomputed")
    };
    assert_eq!(again, one);
    let c = cylinder();
    let fewer =
        sample_candidates(&c, &CandidateOptions { count: 10, ..CandidateOptions::default() }, 3).unwrap();
    let origin = GraspOrigin::Sampled {
        seed: 3,
        options: CandidateOptions { count: 10, ..CandidateOptions::default() },
    };
    let mut run = RunOptions { threads: Some(2), chunk_size: 8, stop_after_chunks: None, overwrite: false };
    let e =
        relabel(&c, &fewer, origin.clone(), ShakeOptions::default(), root.join("one"), &run, &mut |_, _| {})
            .unwrap_err()
            .to_string();
    assert!(e.contains("already holds a finished table") && e.contains("40 grasps"), "{e}");
    assert_eq!(GraspTable::load(root.join("one")).unwrap(), *one, "the refused rerun left the table alone");
    run.overwrite = true;
    let RelabelOutcome::Complete(replaced) =
        relabel(&c, &fewer, origin, ShakeOptions::default(), root.join("one"), &run, &mut |_, _| {}).unwrap()
    else {
        panic!()
    };
    assert_eq!(replaced.records.len(), 10);
    std::fs::write(root.join("one/grasps.parquet"), b"not a table").unwrap();
    assert!(GraspTable::load(root.join("one")).unwrap_err().to_string().contains("table_sha256"));
    // A table that no longer loads is not silently replaced either.
    let candidates =
        sample_candidates(&c, &CandidateOptions { count: 40, ..CandidateOptions::default() }, 3).unwrap();
    run.overwrite = false;
    let origin = GraspOrigin::Sampled {
        seed: 3,
        options: CandidateOptions { count: 40, ..CandidateOptions::default() },
    };
    let e = relabel(&c, &candidates, origin, ShakeOptions::default(), root.join("one"), &run, &mut |_, _| {})
        .unwrap_err()
        .to_string();
    assert!(e.contains("does not load") && e.contains("table_sha256"), "{e}");
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn imported_acronym_transforms_become_hand_frame_grasps() {
    let ours = centred_cylinder_grasp();
    // ACRONYM's frame: fingers along x, i.e. ours turned +90 deg about the approach axis.
    let stored = ours * ngdf::geometry::pose::rot_z(std::f64::consts::FRAC_PI_2);
    let m = ngdf::geometry::pose::to_matrix(&stored);
    let header: Vec<String> = (0..16).map(|k| format!("m{}{}", k / 4, k % 4)).collect();
    let row: Vec<String> = (0..16).map(|k| format!("{:.17}", m[(k / 4, k % 4)])).collect();
    let dir = std::env::temp_dir().join(format!("ngdf-import-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("grasps.csv");
    std::fs::write(&path, format!("{}\n{}\n", header.join(","), row.join(","))).unwrap();
    let (grasps, origin) =
        read_grasp_file(&path, GraspFrame::Acronym, GraspsGivenIn::Object, &SourceFrame::IDENTITY).unwrap();
    assert_eq!(grasps.len(), 1);
    assert!(ngdf::geometry::grasp::grasp_distance(&grasps[0].pose, &ours) < 1e-12);
    assert!(matches!(origin, GraspOrigin::Imported { .. }));
    // A file of bare numbers has no header: its first line is its first grasp.
    std::fs::write(&path, format!("{}\n{}\n", row.join(","), row.join(","))).unwrap();
    let (bare, _) =
        read_grasp_file(&path, GraspFrame::Acronym, GraspsGivenIn::Object, &SourceFrame::IDENTITY).unwrap();
    assert_eq!(bare.len(), 2);
    // Wrong shapes and values are refused by name.
    std::fs::write(&path, "a,b\n1,2\n").unwrap();
    assert!(
        read_grasp_file(&path, GraspFrame::Acronym, GraspsGivenIn::Object, &SourceFrame::IDENTITY)
            .unwrap_err()
            .to_string()
            .contains("16")
    );
    let mut bad = row.clone();
    bad[0] = "2.0".into();
    std::fs::write(&path, format!("{}\n{}\n", header.join(","), bad.join(","))).unwrap();
    assert!(
        read_grasp_file(&path, GraspFrame::Ngdf, GraspsGivenIn::Object, &SourceFrame::IDENTITY)
            .unwrap_err()
            .to_string()
            .contains("row 1")
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn grasps_given_in_the_source_mesh_frame_land_where_they_were_on_the_imported_object() {
    // The cylinder as a file would hold it: in millimetres, 4 cm off its axis and 3 cm up.
    let source = TriMesh::cylinder(0.025, 0.12, 48);
    let offset = Vector3::new(0.04, -0.01, 0.03);
    let to_file = |p: &Point3<f64>| Point3::from((p.coords + offset) * 1000.0);
    let file_mesh = TriMesh {
        vertices: source.vertices.iter().map(to_file).collect(),
        triangles: source.triangles.clone(),
    };
    let opts = ngdf::objects::import::ImportOptions { scale: 0.001, ..Default::default() };
    let (mesh, report) =
        ngdf::objects::import::repair_mesh(file_mesh.clone(), &opts, "cylinder file").unwrap();
    let frame = report.source_frame(&opts);
    let asset = ObjectAsset::build(
        "cylinder",
        ObjectSource::File { path: "cylinder.stl".into(), sha256: "0".into(), options: opts, report },
        mesh,
        ObjectPhysics::default(),
    )
    .unwrap();
    assert_eq!(asset.source_frame(), frame);
    // Grasps across the cylinder at several heights and angles (tcp on its axis, pads closing
    // on the surface points either side), given in the file's frame (ngdf hand frame).
    let grasps: Vec<(Pose, Point3<f64>)> = (0..8)
        .map(|k| {
            let angle = k as f64 * 0.7;
            let radial = Vector3::new(angle.cos(), angle.sin(), 0.0);
            let centre = Point3::new(0.0, 0.0, 0.02 + 0.01 * k as f64);
            let g = grasp_at(centre, -radial, Vector3::z().cross(&radial));
            let in_file = Pose::from_parts(
                Translation3::from(to_file(&Point3::from(g.translation.vector)).coords),
                g.rotation,
            );
            (in_file, centre)
        })
        .collect();
    let header: Vec<String> = (0..16).map(|k| format!("m{}{}", k / 4, k % 4)).collect();
    let mut csv = header.join(",") + "\n";
    for (g, _) in &grasps {
        let m = ngdf::geometry::pose::to_matrix(g);
        csv += &(0..16).map(|k| format!("{:.17e}", m[(k / 4, k % 4)])).collect::<Vec<_>>().join(",");
        csv += "\n";
    }
    let dir = std::env::temp_dir().join(format!("ngdf-frames-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("grasps.csv");
    std::fs::write(&path, csv).unwrap();
    let (moved, origin) =
        read_grasp_file(&path, GraspFrame::Ngdf, GraspsGivenIn::SourceMesh, &asset.source_frame()).unwrap();
    let (unmoved, _) =
        read_grasp_file(&path, GraspFrame::Ngdf, GraspsGivenIn::Object, &SourceFrame::IDENTITY).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    assert!(matches!(origin, GraspOrigin::Imported { moved_by: Some(_), .. }));
    // Mesh and grasps move together: every file vertex lands on the imported mesh's vertex,
    // and every grasp on the same point of the object (here the cylinder's own frame again).
    for v in &file_mesh.vertices {
        let moved_v = frame.point(v);
        let nearest = asset.mesh.vertices.iter().map(|w| (w - moved_v).norm()).fold(f64::INFINITY, f64::min);
        assert!(nearest < 1e-9, "file vertex {v} lands {nearest} m from the imported mesh");
    }
    for (c, (g, centre)) in moved.iter().zip(&grasps) {
        let tcp = c.pose * Point3::new(0.0, 0.0, TCP_OFFSET_M);
        assert!((tcp - frame.point(&to_file(centre))).norm() < 1e-9);
        assert!((tcp - centre).norm() < 1e-9, "tcp {tcp} for {centre}");
        assert!(c.pose.rotation.angle_to(&g.rotation) < 1e-12);
    }
    // The moved set fits its object; the same file taken as object-frame poses does not, and
    // the refusal names the count.
    let fit = grasp_fit(&asset, &moved).unwrap();
    assert!(fit.fits() && fit.closing_on_nothing == 0, "{fit:?}");
    let misfit = grasp_fit(&asset, &unmoved).unwrap();
    assert!(!misfit.fits(), "{misfit:?}");
    let e = misfit.check("grasp file grasps.csv", "cylinder").unwrap_err().to_string();
    assert!(e.contains("grasps.csv") && e.contains(&format!("{} of 8", misfit.closing_on_nothing)), "{e}");
}

#[test]
fn the_hand_physics_default_is_the_shaking_trials_so_executed_grasps_are_held_as_labelled() {
    assert_eq!(ShakeOptions::default().hand_physics(), ngdf::sim::hand::HandPhysics::default());
}

#[test]
fn a_grasp_file_of_more_grasps_than_relabelling_takes_is_refused_with_its_cost() {
    // The probe's 10-million-row file was accepted whole; the cap is sampled candidates' own.
    let n = ngdf::grasps::candidates::MAX_CANDIDATES + 1;
    let identity = ngdf::geometry::pose::to_matrix(&Pose::identity());
    let columns: Vec<polars::prelude::Column> = (0..16)
        .map(|k| polars::prelude::Column::new(format!("m{k}").into(), vec![identity[(k / 4, k % 4)]; n]))
        .collect();
    let mut df = polars::prelude::DataFrame::new(n, columns).unwrap();
    let dir = std::env::temp_dir().join(format!("ngdf-import-cap-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("many.parquet");
    ngdf::io::write_parquet(&path, &mut df).unwrap();
    let e = read_grasp_file(&path, GraspFrame::Ngdf, GraspsGivenIn::Object, &SourceFrame::IDENTITY)
        .unwrap_err()
        .to_string();
    assert!(e.contains("many.parquet") && e.contains("1000001 grasps") && e.contains("core-hours"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}
