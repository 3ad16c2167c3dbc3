//! The Franka Panda: models, kinematics against MuJoCo, IK, and physics of the arm and hand.

use mujoco_rs::prelude::MjtObjBase;
use nalgebra::{Point3, Vector3};
use ngdf::geometry::Pose;
use ngdf::kinematics::{FkWorkspace, IkOptions, SerialChain, solve_ik};
use ngdf::robot::panda::{BODIES, HAND_MJCF, PANDA_URDF};
use ngdf::robot::{HOME_Q, Panda};
use ngdf::sim::Scene;
use ngdf::sim::arm::{PandaHandles, body_pose, site_pose};
use ngdf::sim::scene::ObjKind;
use ngdf::sim::urdf_export;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn random_q(chain: &SerialChain, rng: &mut ChaCha8Rng) -> Vec<f64> {
    chain.dof_joints().map(|j| rng.random_range(j.lower..=j.upper)).collect()
}

fn rot_err(a: &Pose, b: &Pose) -> f64 {
    a.rotation.angle_to(&b.rotation)
}

#[test]
fn hand_pose_at_zero_and_at_home() {
    let chain = Panda::chain().unwrap();
    let hand = chain.frame_index("hand").unwrap();
    // q = 0 is the kinematic reference, though joint4's limits exclude it: unchecked FK.
    let mut frames = vec![Pose::identity(); chain.n_frames()];
    chain.fk_into(&[0.0; 7], &mut frames);
    let p = frames[hand].translation.vector;
    assert!((p - Vector3::new(0.088, 0.0, 0.926)).norm() < 1e-12, "hand at q = 0: {p}");

    let frames = chain.fk(&HOME_Q).unwrap();
    let p = frames[hand].translation.vector;
    // docs/protocol.md gives 4 decimals, for the 4-decimal home angles.
    assert!((p - Vector3::new(0.5545, 0.0, 0.6245)).norm() < 2e-4, "hand at home: {p}");
    let approach = frames[hand].rotation * Vector3::z();
    assert!(approach.dot(&-Vector3::z()) > 1.0 - 1e-6, "approach at home: {approach}");
    // The tcp frame is 0.1034 m further along the approach.
    let tcp = frames.last().unwrap().translation.vector;
    assert!((tcp - p - approach * 0.1034).norm() < 1e-12);
}

#[test]
fn urdf_fk_equals_mujoco_kinematics_for_every_link_on_1000_configurations() {
    let chain = Panda::chain().unwrap();
    let scene = ngdf::sim::mjcf::panda_scene().unwrap();
    let handles = PandaHandles::find(&scene).unwrap();
    let mut data = scene.make_data();
    let body_ids: Vec<(usize, usize)> = BODIES[..9]
        .iter()
        .map(|b| (chain.frame_index(b).unwrap(), scene.id(ObjKind::Body, b).unwrap()))
        .collect();
    let tcp_frame = chain.frame_index("tcp").unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut ws = FkWorkspace::new(&chain);
    let (mut max_p, mut max_r) = (0.0f64, 0.0f64);
    for _ in 0..1000 {
        let q = random_q(&chain, &mut rng);
        let qa: [f64; 7] = q.clone().try_into().unwrap();
        handles.set_state(&mut data, &qa, rng.random_range(0.0..0.04)).unwrap();
        chain.fk_into(&q, &mut ws.frames);
        for &(f, b) in &body_ids {
            let mj = body_pose(&data, b);
            max_p = max_p.max((mj.translation.vector - ws.frames[f].translation.vector).norm());
            max_r = max_r.max(rot_err(&mj, &ws.frames[f]));
        }
        let mj = site_pose(&data, handles.tcp_site);
        max_p = max_p.max((mj.translation.vector - ws.frames[tcp_frame].translation.vector).norm());
        max_r = max_r.max(rot_err(&mj, &ws.frames[tcp_frame]));
    }
    eprintln!("URDF FK vs MuJoCo over 1000 configurations: max {max_p:e} m, {max_r:e} rad");
    assert!(max_p < 1e-9, "max position error {max_p} m");
    assert!(max_r < 1e-9, "max rotation error {max_r} rad");
}

#[test]
fn jacobian_equals_finite_differences_and_mujoco_jac_site() {
    let chain = Panda::chain().unwrap();
    let scene = ngdf::sim::mjcf::panda_scene().unwrap();
    let handles = PandaHandles::find(&scene).unwrap();
    let nv = scene.model().ffi().nv as usize;
    let mut data = scene.make_data();
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let mut ws = FkWorkspace::new(&chain);
    for _ in 0..50 {
        // Stay 1e-3 inside the limits so the central differences stay inside too.
        let q: Vec<f64> =
            chain.dof_joints().map(|j| rng.random_range(j.lower + 1e-3..=j.upper - 1e-3)).collect();
        chain.fk_jacobian_into(&q, &mut ws);
        let jac = ws.jacobian.clone();
        let h = 1e-6;
        for c in 0..7 {
            let (mut qp, mut qm) = (q.clone(), q.clone());
            qp[c] += h;
            qm[c] -= h;
            let (tp, tm) = (chain.tip_pose(&qp).unwrap(), chain.tip_pose(&qm).unwrap());
            let dv = (tp.translation.vector - tm.translation.vector) / (2.0 * h);
            let dw = (tp.rotation * tm.rotation.inverse()).scaled_axis() / (2.0 * h);
            for r in 0..3 {
                assert!((jac[(r, c)] - dv[r]).abs() < 1e-7, "linear ({r},{c}): {} vs {}", jac[(r, c)], dv[r]);
                assert!(
                    (jac[(r + 3, c)] - dw[r]).abs() < 1e-7,
                    "angular ({r},{c}): {} vs {}",
                    jac[(r + 3, c)],
                    dw[r]
                );
            }
        }
        let qa: [f64; 7] = q.clone().try_into().unwrap();
        handles.set_state(&mut data, &qa, 0.02).unwrap();
        let (jp, jr) = data.jac_site(true, true, handles.tcp_site);
        for (c, &dof) in handles.arm_dofs().iter().enumerate() {
            for r in 0..3 {
                assert!((jac[(r, c)] - jp[r * nv + dof]).abs() < 1e-9, "vs mj_jacSite linear ({r},{c})");
                assert!((jac[(r + 3, c)] - jr[r * nv + dof]).abs() < 1e-9, "vs mj_jacSite angular ({r},{c})");
            }
        }
    }
}

#[test]
fn ik_reaches_95_percent_of_random_reachable_poses() {
    let chain = Panda::chain().unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let opts = IkOptions::default();
    let n = 200;
    let mut reached = 0;
    let mut reasons = Vec::new();
    for i in 0..n {
        let q = random_q(&chain, &mut rng);
        let target = chain.tip_pose(&q).unwrap();
        match solve_ik(&chain, &target, &[HOME_Q.to_vec()], &IkOptions { rng_seed: i, ..opts.clone() }) {
            Ok(sol) => {
                chain.check_config(&sol.q).unwrap();
                let got = chain.tip_pose(&sol.q).unwrap();
                let (dp, dr) =
                    ((got.translation.vector - target.translation.vector).norm(), rot_err(&got, &target));
                if dp < 1e-3 && dr < 0.01 {
                    reached += 1;
                } else {
                    reasons.push(format!("claimed success but {dp} m, {dr} rad off"));
                }
            }
            Err(e) => {
                let text = e.to_string();
                assert!(text.contains("pose unreachable") && text.contains("mm"), "{text}");
                reasons.push(text);
            }
        }
    }
    let rate = reached as f64 / n as f64;
    eprintln!("IK reached {reached}/{n} random reachable poses within 1 mm and 0.01 rad");
    assert!(rate >= 0.95, "IK reached {reached}/{n}; failures: {reasons:#?}");
}

#[test]
fn unreachable_pose_says_why() {
    let chain = Panda::chain().unwrap();
    let target = Pose::translation(1.5, 0.0, 0.5);
    let opts = IkOptions { random_restarts: 3, ..IkOptions::default() };
    let err = solve_ik(&chain, &target, &[HOME_Q.to_vec()], &opts).unwrap_err().to_string();
    assert!(err.contains("pose unreachable"), "{err}");
    assert!(err.contains("beyond the chain's reach"), "{err}");
    assert!(err.contains("4 attempts"), "{err}");
}

#[test]
fn bad_configurations_and_models_are_refused_by_name() {
    let chain = Panda::chain().unwrap();
    let e = chain.fk(&[0.0; 6]).unwrap_err().to_string();
    assert!(e.contains("6 values") && e.contains("7 joints"), "{e}");
    let mut q = HOME_Q.to_vec();
    q[2] = f64::NAN;
    let e = chain.fk(&q).unwrap_err().to_string();
    assert!(e.contains("joint3") && e.contains("not finite"), "{e}");
    let mut q = HOME_Q.to_vec();
    q[3] = 0.5;
    let e = chain.fk(&q).unwrap_err().to_string();
    assert!(e.contains("joint4") && e.contains("outside its limits"), "{e}");

    let e = SerialChain::from_urdf_file("/nonexistent/panda.urdf", "link0", "tcp").unwrap_err().to_string();
    assert!(e.contains("/nonexistent/panda.urdf"), "{e}");
    let e = SerialChain::from_urdf_str("<robot name='x'><link name='a'/>", "a", "a", "broken.urdf")
        .unwrap_err()
        .to_string();
    assert!(e.contains("broken.urdf") && e.contains("parse"), "{e}");
    let e = SerialChain::from_urdf_str(PANDA_URDF, "link0", "gripper", "urdf/panda.urdf")
        .unwrap_err()
        .to_string();
    assert!(e.contains("gripper") && e.contains("link"), "{e}");

    let scene = ngdf::sim::mjcf::panda_scene().unwrap();
    let e = scene.id(ObjKind::Joint, "joint9").unwrap_err().to_string();
    assert!(e.contains("joint `joint9` not found in mjcf/panda.xml"), "{e}");
    let bad =
        ngdf::sim::mjcf::panda_scene_xml_with("<body name='x'><geom type='box' size='0.1'/></body>").unwrap();
    let e = Scene::from_xml_str(&bad, "panda with a bad box").unwrap_err().to_string();
    assert!(e.contains("panda with a bad box"), "{e}");
}

#[test]
fn shipped_urdf_is_the_one_generated_from_the_mjcf() {
    let generated = urdf_export::urdf_from_scene(
        &ngdf::sim::mjcf::panda_scene().unwrap(),
        "panda",
        &urdf_export::PandaLimits,
        &[("finger_joint2", "finger_joint1")],
    )
    .unwrap();
    assert!(
        generated == PANDA_URDF,
        "urdf/panda.urdf is stale: run `cargo run --release -- robot --export-urdf urdf/panda.urdf`"
    );
}

#[test]
fn floating_hand_has_the_arms_hand_geometry() {
    let arm = ngdf::sim::mjcf::panda_scene().unwrap();
    let hand = Scene::from_xml_str(HAND_MJCF, "mjcf/hand.xml").unwrap();
    for g in ["hand_body", "left_finger_body", "left_pad", "right_finger_body", "right_pad"] {
        let (ga, gh) = (arm.id(ObjKind::Geom, g).unwrap(), hand.id(ObjKind::Geom, g).unwrap());
        let (ma, mh) = (arm.model(), hand.model());
        assert_eq!(ma.geom_size()[ga], mh.geom_size()[gh], "{g} size");
        assert_eq!(ma.geom_pos()[ga], mh.geom_pos()[gh], "{g} pos");
        assert_eq!(ma.geom_quat()[ga], mh.geom_quat()[gh], "{g} quat");
        assert_eq!(ma.geom_friction()[ga], mh.geom_friction()[gh], "{g} friction");
    }
    for b in ["left_finger", "right_finger"] {
        let (ba, bh) = (arm.id(ObjKind::Body, b).unwrap(), hand.id(ObjKind::Body, b).unwrap());
        assert_eq!(arm.model().body_pos()[ba], hand.model().body_pos()[bh], "{b} pos");
        assert_eq!(arm.model().body_quat()[ba], hand.model().body_quat()[bh], "{b} quat");
    }
    let (sa, sh) = (arm.id(ObjKind::Site, "tcp").unwrap(), hand.id(ObjKind::Site, "tcp").unwrap());
    assert_eq!(arm.model().site_pos()[sa], hand.model().site_pos()[sh]);
    assert!(hand.model().name_to_id(MjtObjBase::mjOBJ_BODY, "hand_target").is_some());
}

#[test]
fn actuators_hold_home_within_a_millimetre_for_two_seconds_under_gravity() {
    let scene = ngdf::sim::mjcf::panda_scene().unwrap();
    assert!((scene.model().ffi().opt.gravity[2] + 9.81).abs() < 1e-9, "gravity is on");
    let handles = PandaHandles::find(&scene).unwrap();
    let mut data = scene.make_data();
    handles.set_state(&mut data, &HOME_Q, 0.04).unwrap();
    let start = handles.tcp_pose(&data).translation.vector;
    let mut worst = 0.0f64;
    for _ in 0..1000 {
        data.step();
        worst = worst.max((handles.tcp_pose(&data).translation.vector - start).norm());
    }
    assert!((data.time() - 2.0).abs() < 1e-9);
    assert!(worst < 1e-3, "tcp drifted {worst} m");
}

#[test]
fn closing_fingers_stop_on_a_5cm_box_and_hold_it() {
    // The box sits between the pads at the tcp, 5 cm across the jaw (hand y), weld-held to the
    // world while the fingers close; then the weld is released and gravity acts for 1 s.
    let chain = Panda::chain().unwrap();
    let tcp = chain.tip_pose(&HOME_Q).unwrap();
    let (p, q) = ngdf::geometry::pose::to_pos_quat_wxyz(&tcp);
    let box_xml = format!(
        "<body name='box' pos='{} {} {}' quat='{} {} {} {}'><freejoint/>\
         <geom name='box_geom' type='box' size='0.02 0.025 0.02' mass='0.2' contype='2' conaffinity='1' friction='0.9 0.005 0.0001'/></body>",
        p[0], p[1], p[2], q[0], q[1], q[2], q[3]
    );
    let mut xml = ngdf::sim::mjcf::panda_scene_xml_with(&box_xml).unwrap();
    xml = xml.replace(
        "</equality>",
        "  <weld name='box_hold' body1='box' solref='0.004 1' solimp='0.99 0.999 0.0001'/>\n  </equality>",
    );
    let scene = Scene::from_xml_str(&xml, "panda holding a 5 cm box").unwrap();
    let handles = PandaHandles::find(&scene).unwrap();
    let box_body = scene.id(ObjKind::Body, "box").unwrap();
    let mut data = scene.make_data();
    handles.set_state(&mut data, &HOME_Q, 0.04).unwrap();
    handles.command(&mut data, &HOME_Q, 0.0).unwrap();
    for _ in 0..250 {
        data.step();
    }
    let closed = handles.finger_openings(&data);
    for o in closed {
        assert!((o - 0.025).abs() < 1e-3, "fingers stopped at {closed:?}, the box face is at 0.025");
    }
    let weld = scene.model().name_to_id(MjtObjBase::mjOBJ_EQUALITY, "box_hold").unwrap();
    data.eq_active_mut()[weld] = false;
    let before = body_pose(&data, box_body).translation.vector;
    for _ in 0..500 {
        data.step();
    }
    let after = body_pose(&data, box_body).translation.vector;
    let tcp_now = handles.tcp_pose(&data);
    let offset = tcp_now.inverse_transform_point(&Point3::from(after));
    assert!((after - before).norm() < 2e-3, "box slipped {} m", (after - before).norm());
    assert!(offset.coords.norm() < 2e-3, "box left the jaw: {offset} in the tcp frame");
    let held = handles.finger_openings(&data);
    assert!(held.iter().all(|o| (o - 0.025).abs() < 1e-3), "fingers at {held:?}");
}

#[test]
fn batched_tip_poses_equal_one_at_a_time_fk() {
    let chain = Panda::chain().unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let n = 300;
    let qs: Vec<f64> = (0..n).flat_map(|_| random_q(&chain, &mut rng)).collect();
    let mut out = vec![Pose::identity(); n];
    chain.tip_poses_batch(&qs, &mut out).unwrap();
    for (q, pose) in qs.chunks_exact(7).zip(&out) {
        assert_eq!(chain.tip_pose(q).unwrap(), *pose);
    }
    let mut bad = qs.clone();
    bad[7 * 17 + 3] = f64::INFINITY;
    let e = chain.tip_poses_batch(&bad, &mut out).unwrap_err().to_string();
    assert!(e.contains("configuration 17") && e.contains("joint4"), "{e}");
    let e = chain.tip_poses_batch(&qs[..20], &mut out).unwrap_err().to_string();
    assert!(e.contains("20 values"), "{e}");
}

#[test]
fn hand_scene_gravity_is_off_and_can_be_switched_on() {
    let mut scene = Scene::from_xml_str(HAND_MJCF, "mjcf/hand.xml").unwrap();
    assert_eq!(scene.gravity(), [0.0; 3]);
    let hand = scene.id(ObjKind::Body, "hand").unwrap();
    {
        // Without gravity the welded hand stays where its target is.
        let mut data = scene.make_data();
        let z0 = data.xpos()[hand][2];
        for _ in 0..200 {
            data.step();
        }
        assert!((data.xpos()[hand][2] - z0).abs() < 1e-9);
    }
    assert!(scene.set_gravity([f64::NAN, 0.0, 0.0]).is_err());
    scene.set_gravity([0.0, 0.0, -9.81]).unwrap();
    let mut data = scene.make_data();
    let z0 = data.xpos()[hand][2];
    for _ in 0..200 {
        data.step();
    }
    // The weld holds it against gravity, sagging a little.
    let sag = z0 - data.xpos()[hand][2];
    assert!(sag > 0.0 && sag < 2e-3, "hand sagged {sag} m under gravity");
}

#[test]
fn robot_command_prints_the_tcp_and_writes_a_recording() {
    let dir = std::env::temp_dir().join(format!("ngdf-robot-test-{}", std::process::id()));
    let rrd = dir.join("panda.rrd");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_ngdf"))
        .args(["robot", "--opening", "0.02", "--rrd", rrd.to_str().unwrap()])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("tcp: position [  0.5545,  0.0000,  0.5211] m"), "{stdout}");
    let bytes = std::fs::read(&rrd).unwrap();
    assert_eq!(&bytes[..4], b"RRF2", "not a Rerun recording");
    // Every link with shapes (link0..link7, hand, two fingers) was logged.
    for link in BODIES {
        assert!(bytes.windows(link.len()).any(|w| w == link.as_bytes()), "no entity for {link}");
    }
    assert!(std::fs::read_dir(&dir).unwrap().count() == 1, "a temporary file was left behind");
    std::fs::remove_dir_all(&dir).unwrap();

    let out = std::process::Command::new(env!("CARGO_BIN_EXE_ngdf"))
        .args(["robot", "--q", "0,0,0,0.5,0,0,0"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(stderr.contains("joint4 = 0.5 is outside its limits"), "{stderr}");
}
