//! The planner against MuJoCo: its collision spheres on the geoms they cover, and plans on an
//! analytic field executed by the simulated arm.

use nalgebra::{Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use ngdf::eval::reach::{Method, ReachOptions, ReachWorld, Sensing};
use ngdf::geometry::NearestGraspField;
use ngdf::geometry::Pose;
use ngdf::objects::asset::{ObjectAsset, ObjectSource};
use ngdf::objects::mesh::TriMesh;
use ngdf::objects::sdf_grid::{SdfGrid, SdfGridOptions};
use ngdf::plan::{ObjectSdf, PlannerOptions, PlanningScene, plan_with_field};
use ngdf::robot::Panda;
use ngdf::robot::panda::{FINGER_MAX_OPENING_M, PLANNING_START_Q};
use ngdf::sim::arm::{PandaHandles, collision_spheres};
use ngdf::sim::execute::{ExecutionOptions, ExecutionScene};
use ngdf::sim::scene::ObjKind;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[test]
fn every_collision_sphere_rides_on_the_mujoco_geom_it_covers_at_any_configuration() {
    let chain = Panda::hand_chain().unwrap();
    let spheres = collision_spheres(&chain).unwrap();
    let bodies: std::collections::BTreeSet<&str> = spheres.iter().map(|s| s.body.as_str()).collect();
    assert_eq!(bodies.len(), 10, "{bodies:?}: link1..link7, hand and both fingers");
    assert!(spheres.iter().all(|s| s.finger == s.body.ends_with("_finger")));
    let scene = ngdf::sim::mjcf::panda_scene().unwrap();
    let panda = PandaHandles::find(&scene).unwrap();
    let mut data = scene.make_data();
    let m = scene.model();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for _ in 0..5 {
        let q: [f64; 7] = std::array::from_fn(|j| {
            let joint = chain.dof_joint(j);
            rng.random_range(joint.lower..joint.upper)
        });
        panda.set_state(&mut data, &q, FINGER_MAX_OPENING_M).unwrap();
        let frames = chain.fk(&q).unwrap();
        for s in &spheres {
            let centre = frames[s.frame] * Point3::from(s.centre);
            let body = scene.id(ObjKind::Body, &s.body).unwrap();
            // Some geom of its body holds the centre on its axis (capsule) or inside (box),
            // with the sphere's radius no larger than the geom's.
            let on_a_geom =
                (0..m.ffi().ngeom as usize).filter(|&g| m.geom_bodyid()[g] as usize == body).any(|g| {
                    let p = data.geom_xpos()[g];
                    let r = Rotation3::from_matrix_unchecked(Matrix3::from_row_slice(&data.geom_xmat()[g]));
                    let geom = Pose::from_parts(
                        Translation3::new(p[0], p[1], p[2]),
                        UnitQuaternion::from_rotation_matrix(&r),
                    );
                    let local = geom.inverse_transform_point(&centre);
                    let size = m.geom_size()[g];
                    let tol = 1e-9;
                    match m.geom_type()[g] as i32 {
                        3 => {
                            local.x.hypot(local.y) < tol
                                && local.z.abs() <= size[1] + tol
                                && s.radius <= size[0] + tol
                        }
                        6 => (0..3).all(|k| local[k].abs() <= size[k] - s.radius + tol),
                        _ => false,
                    }
                });
            assert!(on_a_geom, "a sphere of {} at {centre:?} lies on none of its geoms", s.body);
        }
    }
}

/// The arm to its hand frame, its collision spheres, and `asset`'s distance grid at `cell_m`
/// with the potential's 0.2 m of margin.
fn arm_and_grid(
    asset: &ObjectAsset,
    cell_m: f64,
) -> (ngdf::kinematics::SerialChain, Vec<ngdf::robot::Sphere>, SdfGrid) {
    let chain = Panda::hand_chain().unwrap();
    let spheres = collision_spheres(&chain).unwrap();
    let grid =
        SdfGrid::from_mesh(&asset.mesh, &SdfGridOptions { cell_m: Some(cell_m), padding_m: Some(0.2) })
            .unwrap();
    (chain, spheres, grid)
}

/// A 6 cm wide, 12 cm tall cylinder standing with its centre at (0.5, 0, 0.5), and a grasp from
/// the side across it at its centre.
fn cylinder_and_grasp() -> (ObjectAsset, Pose, Pose) {
    let asset = ObjectAsset::build(
        "cylinder",
        ObjectSource::Primitive { shape: "cylinder r 3 cm h 12 cm".into() },
        TriMesh::cylinder(0.03, 0.12, 32),
        Default::default(),
    )
    .unwrap();
    let object_pose = Pose::translation(0.5, 0.0, 0.44);
    // Hand z along +x (towards the cylinder), fingers along y; the tcp, 0.1034 m along z, on the
    // cylinder's axis.
    let r =
        Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[-Vector3::z(), Vector3::y(), Vector3::x()]));
    let grasp =
        Pose::from_parts(Translation3::new(0.5 - 0.1034, 0.0, 0.5), UnitQuaternion::from_rotation_matrix(&r));
    (asset, object_pose, grasp)
}

/// `side` turned to 8 grasps about the cylinder's axis (the vertical through (0.5, 0, 0.5)), 45
/// degrees apart, then by `turn`.
fn side_grasps_around_the_axis(turn: &Pose, side: &Pose) -> Vec<Pose> {
    let about_axis = |a: f64| {
        Pose::translation(0.5, 0.0, 0.5)
            * Pose::rotation(Vector3::z() * a)
            * Pose::translation(-0.5, 0.0, -0.5)
    };
    (0..8).map(|k| turn * about_axis(k as f64 * std::f64::consts::FRAC_PI_4) * side).collect()
}

#[test]
fn a_plan_to_a_known_grasp_of_a_cylinder_reaches_it_without_collision_and_lifts_the_cylinder() {
    let (asset, object_pose, grasp) = cylinder_and_grasp();
    let (chain, spheres, grid) = arm_and_grid(&asset, 0.005);
    let scene =
        PlanningScene { chain: &chain, spheres: &spheres, object: ObjectSdf::new(&grid, object_pose) };
    let field = NearestGraspField { grasps: vec![grasp] };
    let centre = Point3::new(0.5, 0.0, 0.5);
    let plan =
        plan_with_field(&scene, &field, &PLANNING_START_Q, &centre, &PlannerOptions::default()).unwrap();
    assert!(matches!(plan.init, ngdf::plan::InitialGuess::Ik { .. }), "{:?}", plan.init);
    assert_eq!(plan.history.len(), 500);
    // Adam's last steps are still 0.018 rad per joint (its rate decays only to 0.6 of the
    // first), so the hand ends within about a centimetre, not on the grasp.
    assert!(plan.final_grasp_distance < 0.02, "ended {:.4} m from the grasp", plan.final_grasp_distance);
    assert_eq!(plan.final_obstacle.penetrating_waypoints, 0, "{:?}", plan.final_obstacle);
    let exec = ExecutionScene::new(&asset, &object_pose, &ExecutionOptions::default()).unwrap();
    let run =
        exec.execute(&PLANNING_START_Q, &plan.trajectory.waypoints, &ExecutionOptions::default()).unwrap();
    assert!(!run.contact_during_reach, "{run:?}");
    assert!(run.success && run.held, "{run:?}");
    assert!(run.object_rise_m > 0.25, "{run:?}");
    // The same plan with the cylinder 20 cm aside closes on nothing.
    let away = ExecutionScene::new(
        &asset,
        &(Pose::translation(0.0, 0.2, 0.0) * object_pose),
        &ExecutionOptions::default(),
    )
    .unwrap();
    let miss =
        away.execute(&PLANNING_START_Q, &plan.trajectory.waypoints, &ExecutionOptions::default()).unwrap();
    assert!(!miss.success && !miss.held, "{miss:?}");
}

#[test]
fn from_seeded_orientations_chomp_adam_with_the_ik_start_reaches_an_analytic_fields_grasps() {
    // docs/planner.md 12.9 on an analytic field whose zero set is known: 8 side grasps around a
    // cylinder at (0.5, 0, 0.5), turned with it to 6 seeded orientations; "no Adam" beside it
    // (the paper: much worse). The original gives the fingers no obstacle cost, and here too
    // they sweep through the cylinder on some approaches: the count is printed, not asserted
    // (the arm's other bodies are what the cost keeps out).
    let (asset, _, side) = cylinder_and_grasp();
    let (chain, spheres, grid) = arm_and_grid(&asset, 0.005);
    let centre = Point3::new(0.5, 0.0, 0.5);
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let configs = [
        ("default", PlannerOptions::default()),
        ("no IK", PlannerOptions { initial_ik: false, ..PlannerOptions::default() }),
        ("no Adam", PlannerOptions { optimizer: ngdf::plan::Optimizer::Chomp, ..PlannerOptions::default() }),
    ];
    let (mut reached, mut penetrated) = ([0usize; 3], [0usize; 3]);
    for _ in 0..6 {
        let turn = Pose::translation(0.5, 0.0, 0.5)
            * Pose::from_parts(Translation3::identity(), ngdf::geometry::random::uniform_rotation(&mut rng))
            * Pose::translation(-0.5, 0.0, -0.5);
        let object_pose = turn * Pose::translation(0.5, 0.0, 0.44);
        let field = NearestGraspField { grasps: side_grasps_around_the_axis(&turn, &side) };
        let scene =
            PlanningScene { chain: &chain, spheres: &spheres, object: ObjectSdf::new(&grid, object_pose) };
        for (k, (_, cfg)) in configs.iter().enumerate() {
            let plan = plan_with_field(&scene, &field, &PLANNING_START_Q, &centre, cfg).unwrap();
            reached[k] += (plan.final_grasp_distance < 0.01) as usize;
            penetrated[k] += (plan.final_obstacle.penetrating_waypoints > 0) as usize;
            let closest = &spheres[plan.final_obstacle.closest.0];
            if k == 0 && plan.final_obstacle.penetrating_waypoints > 0 {
                assert!(
                    closest.finger,
                    "{} went {:.3} m into the object",
                    closest.body, -plan.final_obstacle.min_distance_m
                );
            }
        }
    }
    eprintln!(
        "within 1 cm of a grasp (default, no IK, no Adam): {reached:?} of 6; fingers through the object: {penetrated:?}"
    );
    assert!(reached[0] >= 5, "{reached:?}");
    assert!(reached[2] < reached[0], "{reached:?}");
}

#[test]
fn many_seeds_run_in_lockstep_keep_the_first_feasible_lowest_cost_and_seed_zero_is_the_one_seed_plan() {
    // The analytic field answers each pose alone, so a batch of seeds sees what one seed would:
    // seed 0 of four must end exactly where the one-seed plan does, and the plan kept is the
    // first by feasibility, then final cost, whatever the threads.
    let (asset, _, side) = cylinder_and_grasp();
    let (chain, spheres, grid) = arm_and_grid(&asset, 0.005);
    let centre = Point3::new(0.5, 0.0, 0.5);
    let field = NearestGraspField { grasps: side_grasps_around_the_axis(&Pose::identity(), &side) };
    let scene = PlanningScene {
        chain: &chain,
        spheres: &spheres,
        object: ObjectSdf::new(&grid, Pose::translation(0.5, 0.0, 0.44)),
    };
    let one = PlannerOptions { iterations: 150, ..PlannerOptions::default() };
    let four = PlannerOptions { seeds: 4, ..one };
    let p1 = plan_with_field(&scene, &field, &PLANNING_START_Q, &centre, &one).unwrap();
    let p4 = plan_with_field(&scene, &field, &PLANNING_START_Q, &centre, &four).unwrap();
    assert!(p1.seed == 0 && p1.seed_ends.is_empty(), "{} {:?}", p1.seed, p1.seed_ends);
    assert!((2..=4).contains(&p4.seed_ends.len()), "{:?}", p4.seed_ends);
    let smooth = ngdf::plan::smooth::Smoothness::new(one.waypoints, one.dt_s).unwrap();
    let cost = |p: &ngdf::plan::Plan| {
        one.grasp_weight * p.final_grasp_distance
            + one.obstacle_weight.at(one.iterations) * p.final_obstacle.cost
            + one.smooth_weight * smooth.cost(&p.trajectory)
    };
    let end = |p: &ngdf::plan::Plan| ngdf::plan::chomp::SeedEnd {
        penetrating_waypoints: p.final_obstacle.penetrating_waypoints,
        cost: cost(p),
        final_hand_pose: p.final_hand_pose,
    };
    assert_eq!(p4.seed_ends[0], end(&p1), "seed 0 of four against the one-seed plan");
    assert_eq!(p4.seed_ends[p4.seed], end(&p4));
    assert!(p4.seed_ends.iter().all(|e| e.rank(&end(&p4)).is_ge()), "{:?} kept {}", p4.seed_ends, p4.seed);
    let alone = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let p4_alone =
        alone.install(|| plan_with_field(&scene, &field, &PLANNING_START_Q, &centre, &four).unwrap());
    assert_eq!(p4_alone.trajectory, p4.trajectory);
    assert_eq!(p4_alone.seed_ends, p4.seed_ends);
    eprintln!("seeds ended {:?}, kept {}", p4.seed_ends, p4.seed);
}

#[test]
fn culling_spheres_far_from_the_object_changes_no_cost_gradient_or_collision() {
    let (asset, object_pose, grasp) = cylinder_and_grasp();
    let (chain, spheres, grid) = arm_and_grid(&asset, 0.005);
    let sdf = ObjectSdf::new(&grid, object_pose);
    let scene = PlanningScene { chain: &chain, spheres: &spheres, object: sdf.clone() };
    let field = NearestGraspField { grasps: vec![grasp] };
    let centre = Point3::new(0.5, 0.0, 0.5);
    let cfg = PlannerOptions { iterations: 60, ..PlannerOptions::default() };
    let plan = plan_with_field(&scene, &field, &PLANNING_START_Q, &centre, &cfg).unwrap();
    let soft = chain.with_limits_shrunk(0.2).unwrap();
    let (init, _) = ngdf::plan::chomp::initial_trajectory(&soft, &PLANNING_START_Q, &centre, &cfg).unwrap();
    let mut checked = 0;
    for t in [&init, &plan.trajectory] {
        let n = t.waypoints.len();
        let configs: Vec<&[f64; 7]> =
            std::iter::once(&t.start).chain(&t.waypoints).chain(std::iter::once(&t.anchor)).collect();
        let frames: Vec<Vec<Pose>> = configs.iter().map(|q| chain.fk(&q[..]).unwrap()).collect();
        let axes: Vec<[ngdf::kinematics::JointAxis; 7]> = frames[1..=n]
            .iter()
            .map(|f| {
                let mut a = [ngdf::kinematics::JointAxis::default(); 7];
                chain.joint_axes_into(f, &mut a);
                a
            })
            .collect();
        let run = |cull: bool| {
            let opts = ngdf::plan::ObstacleOptions { cull, ..Default::default() };
            let mut g = vec![[0.0; 7]; n];
            let mut ws = ngdf::plan::obstacle::ObstacleWorkspace::default();
            let e = ngdf::plan::obstacle::obstacle_gradient(
                &spheres, &sdf, &frames, &axes, 0.1, &opts, 0, &mut ws, &mut g,
            );
            (e, g)
        };
        let ((a, ga), (b, gb)) = (run(true), run(false));
        assert_eq!(
            (a.cost, a.colliding_waypoints, a.penetrating_waypoints),
            (b.cost, b.colliding_waypoints, b.penetrating_waypoints)
        );
        assert_eq!(ga, gb);
        assert!(a.min_distance_m <= b.min_distance_m + 1e-12);
        if b.min_distance_m < 0.2 {
            assert_eq!(a.min_distance_m, b.min_distance_m);
        }
        checked += (a.cost > 0.0) as usize;
    }
    assert!(checked >= 1, "no trajectory came near the object");
}

/// A field that answers NaN: what a broken model would give.
struct NanField;

impl ngdf::geometry::PoseField for NanField {
    fn mean_distance_and_gradient(&self, poses: &[[f64; 7]]) -> ngdf::Result<Vec<(f64, [f64; 7])>> {
        Ok(poses.iter().map(|_| (f64::NAN, [0.0; 7])).collect())
    }
}

#[test]
fn bad_starts_broken_fields_out_of_reach_objects_and_bad_settings_are_errors_or_reported_outcomes() {
    let (asset, object_pose, grasp) = cylinder_and_grasp();
    let (chain, spheres, grid) = arm_and_grid(&asset, 0.01);
    let scene =
        PlanningScene { chain: &chain, spheres: &spheres, object: ObjectSdf::new(&grid, object_pose) };
    let field = NearestGraspField { grasps: vec![grasp] };
    let centre = Point3::new(0.5, 0.0, 0.5);
    let cfg = PlannerOptions { iterations: 20, ..PlannerOptions::default() };
    // A start outside the joint limits.
    let mut bad = PLANNING_START_Q;
    bad[3] = 0.5;
    let e = plan_with_field(&scene, &field, &bad, &centre, &cfg).unwrap_err().to_string();
    assert!(e.contains("planning start") && e.contains("joint4"), "{e}");
    // A field that answers NaN stops the plan with an error naming it.
    let e = plan_with_field(&scene, &NanField, &PLANNING_START_Q, &centre, &cfg).unwrap_err().to_string();
    assert!(e.contains("grasp field") && e.contains("non-finite"), "{e}");
    // An object 3 m away: the initial IK fails, which the plan reports; the plan stays finite.
    let far = Point3::new(3.0, 0.0, 0.5);
    let plan = plan_with_field(&scene, &field, &PLANNING_START_Q, &far, &cfg).unwrap();
    assert!(matches!(plan.init, ngdf::plan::InitialGuess::IkFailed { .. }), "{:?}", plan.init);
    assert!(plan.trajectory.waypoints.iter().flatten().all(|v| v.is_finite()));
    // Settings out of their domain, by name.
    let e = ReachWorld::new(&asset, ReachOptions { orientations: 0, ..Default::default() })
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("reach setting orientations"), "{e}");
    let exec = ExecutionOptions { timestep_s: 0.5, ..Default::default() };
    let e = ExecutionScene::new(&asset, &object_pose, &exec).err().unwrap().to_string();
    assert!(e.contains("execution setting timestep_s"), "{e}");
    let world = ReachWorld::new(&asset, ReachOptions { orientations: 2, ..Default::default() }).unwrap();
    let e = world.object_pose(2).unwrap_err().to_string();
    assert!(e.contains("orientation") && e.contains("2"), "{e}");
    // O1 with no known grasps: no goal, reported as such.
    let (trial, plan) = world.trial(Method::O1, 0, None, &[], Sensing::Clean).unwrap();
    assert!(trial.no_goal && !trial.success && plan.is_none());
}

#[test]
fn the_detector_finds_antipodal_grasps_across_a_cylinder_that_hold_when_shaken() {
    let (asset, _, _) = cylinder_and_grasp();
    // A cloud of the cylinder's side and caps (object frame), 3 mm apart or so.
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut cloud = Vec::new();
    for _ in 0..3000 {
        let a = rng.random_range(0.0..std::f64::consts::TAU);
        cloud.push(Point3::new(0.03 * a.cos(), 0.03 * a.sin(), rng.random_range(0.0..0.12)));
    }
    for z in [0.0, 0.12] {
        for _ in 0..400 {
            let (r, a) =
                (0.03 * rng.random_range(0.0f64..1.0).sqrt(), rng.random_range(0.0..std::f64::consts::TAU));
            cloud.push(Point3::new(r * a.cos(), r * a.sin(), z));
        }
    }
    let found = ngdf::grasps::detect::detect_grasps(&cloud, &Default::default()).unwrap();
    assert!(found.len() >= 20, "{} detections", found.len());
    assert!(found.windows(2).all(|w| w[0].score >= w[1].score));
    for d in &found {
        // Across the axis (the caps are 12 cm apart: wider than the jaw), the tcp on the axis.
        let y = d.pose.rotation * Vector3::y();
        let tcp = d.pose * Point3::new(0.0, 0.0, 0.1034);
        assert!(y.z.abs() < 0.3, "closing axis {y:?}");
        assert!(tcp.x.hypot(tcp.y) < 0.006 && (0.0..0.12).contains(&tcp.z), "tcp {tcp:?}");
    }
    let shake = ngdf::grasps::ShakeScene::new(&asset, Default::default()).unwrap();
    let mut data = shake.make_data();
    let held = found.iter().take(5).filter(|d| shake.run(&mut data, &d.pose).unwrap().success).count();
    assert!(held >= 3, "{held} of the 5 best held");
    // Bad clouds are refused by name.
    assert!(ngdf::grasps::detect::detect_grasps(&cloud[..3], &Default::default()).is_err());
    let mut bad = cloud.clone();
    bad[7].x = f64::NAN;
    let e = ngdf::grasps::detect::detect_grasps(&bad, &Default::default()).unwrap_err().to_string();
    assert!(e.contains("point 7"), "{e}");
}

#[test]
fn the_goal_set_rules_end_on_a_goal_of_the_set_that_lifts_the_cylinder() {
    // O1, OMG's learner and B3's nearest rule over side grasps of the cylinder at every 45 deg.
    let (asset, object_pose, side) = cylinder_and_grasp();
    let world = ReachWorld::new(&asset, ReachOptions { orientations: 1, ..Default::default() }).unwrap();
    let about_axis = |a: f64| Pose::rotation(Vector3::z() * a);
    // Object frame: the cylinder's base at the origin, the grasp at its middle.
    let local = object_pose.inverse() * side;
    let grasps: Vec<Pose> =
        (0..8).map(|k| about_axis(k as f64 * std::f64::consts::FRAC_PI_4) * local).collect();
    for method in [Method::O1, Method::Omg] {
        let (trial, plan) = world.trial(method, 0, None, &grasps, Sensing::Clean).unwrap();
        let plan = plan.unwrap();
        assert!(
            plan.final_goal.is_some() && plan.final_grasp_distance < 1e-6,
            "{method:?}: {}",
            plan.final_grasp_distance
        );
        assert!(trial.success && trial.held, "{method:?}: {trial:?}");
    }
}

#[test]
fn a_grasp_with_a_pad_in_a_wide_cylinder_moved_clear_of_the_cameras_cloud_is_clear_of_its_parts_and_holds() {
    // The wide bottles' radius, 37 mm: the open pads leave 3 mm a side.
    let asset = ObjectAsset::build(
        "wide_cylinder",
        ObjectSource::Primitive { shape: "cylinder r 3.7 cm h 12 cm".into() },
        TriMesh::cylinder(0.037, 0.12, 48),
        Default::default(),
    )
    .unwrap();
    let world = ReachWorld::new(&asset, ReachOptions { orientations: 1, ..Default::default() }).unwrap();
    let object_pose = Pose::translation(0.5, 0.0, 0.44);
    let (_, _, centred) = cylinder_and_grasp();
    // 4 mm off the axis along the closing axis (world y): the right pad cuts 1 mm into the side.
    let grasp = Pose::translation(0.0, 0.004, 0.0) * centred;
    let collider = ngdf::grasps::HandCollider::new(&asset).unwrap();
    let local = |p: &Pose| object_pose.inverse() * p;
    assert!(collider.open_hand_collides(&local(&grasp)));
    let seen = world.observed(&object_pose, Sensing::Clean, 0).unwrap();
    assert!(seen.len() > 1000, "{} points", seen.len());
    // The noisy cameras see the same side near the surface, not on it; the same trial sees the
    // same points again, another trial other noise.
    let radial = |p: &nalgebra::Point3<f64>| ((p.x - 0.5).powi(2) + p.y.powi(2)).sqrt() - 0.037;
    let on_side = |c: &[nalgebra::Point3<f64>]| {
        c.iter().filter(|p| p.z > 0.445 && p.z < 0.555).map(radial).map(f64::abs).collect::<Vec<f64>>()
    };
    let noisy = world.observed(&object_pose, Sensing::Noisy, 0).unwrap();
    assert!(noisy.len() > 1000, "{} noisy points", noisy.len());
    let (clean_err, noisy_err) = (on_side(&seen), on_side(&noisy));
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    assert!(mean(&clean_err) < 5e-4, "clean points lie on the side: {}", mean(&clean_err));
    assert!(mean(&noisy_err) > 1e-3 && mean(&noisy_err) < 8e-3, "noisy: {} m off the side", mean(&noisy_err));
    assert!(noisy.iter().all(|p| radial(p) < 0.02), "the largest cluster is the cylinder, no flying pixel");
    assert_eq!(noisy, world.observed(&object_pose, Sensing::Noisy, 0).unwrap());
    assert_ne!(noisy, world.observed(&object_pose, Sensing::Noisy, 1).unwrap());
    let opts = ngdf::grasps::hand::ClearOptions::default();
    let cleared =
        ngdf::grasps::hand::clear_of_cloud(&grasp, &seen, &opts).unwrap().expect("a shift clears it");
    assert!(cleared.side_m < 0.0 && cleared.side_m > -0.006, "{cleared:?}");
    assert!(!collider.open_hand_collides(&local(&cleared.pose)), "{cleared:?}");
    let shake = ngdf::grasps::ShakeScene::new(&asset, Default::default()).unwrap();
    let outcome = shake.run(&mut shake.make_data(), &local(&cleared.pose)).unwrap();
    assert!(outcome.success, "{outcome:?}");
}
