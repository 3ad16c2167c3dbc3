//! MuJoCo: the library, scene loading and contact physics.

use ngdf::Error;
use ngdf::sim::scene::{ObjKind, step_summary};
use ngdf::sim::{Scene, runtime, selftest};

#[test]
fn loaded_mujoco_is_the_version_the_bindings_expect() {
    runtime::ensure().expect("MuJoCo runtime check");
    assert_eq!(runtime::linked_version(), runtime::expected_version());
    assert_eq!(runtime::expected_version(), "3.17.0");
}

#[test]
fn free_box_comes_to_rest_on_the_plane_at_its_half_edge() {
    let scene = selftest::falling_box_scene().unwrap();
    let out = selftest::run_falling_box(&scene, 1500).unwrap();
    assert!((out.sim_time_s - 3.0).abs() < 1e-9, "simulated {} s", out.sim_time_s);
    // Soft contacts let the box sink a little into the plane, well under a millimetre.
    assert!(
        (out.final_height_m - selftest::BOX_HALF_EDGE_M).abs() < 1e-3,
        "box centre at {} m",
        out.final_height_m
    );
    assert!(out.final_speed_m_s < 1e-3, "box still moving at {} m/s", out.final_speed_m_s);
    assert!(out.tilt_rad < 1f64.to_radians(), "box tilted {} rad", out.tilt_rad);
    out.check().unwrap();
}

#[test]
fn box_in_mid_fall_is_not_at_rest() {
    // 0.1 s after release the box has fallen only ~5 cm: the outcome check must say so.
    let scene = selftest::falling_box_scene().unwrap();
    let out = selftest::run_falling_box(&scene, 50).unwrap();
    assert!(out.final_height_m > 0.2, "box centre at {} m", out.final_height_m);
    let err = out.check().unwrap_err().to_string();
    assert!(err.contains("box centre at z"), "{err}");
    assert!(err.contains("still moving"), "{err}");
}

#[test]
fn malformed_mjcf_error_names_the_fault() {
    let err = Scene::from_xml_str(
        "<mujoco><worldbody><geom type=\"box\" size=\"0.1 0.1 0.1\" typo=\"1\"/></worldbody></mujoco>",
        "test scene with a typo",
    )
    .unwrap_err();
    let text = err.to_string();
    assert!(matches!(err, Error::Mjcf { .. }), "{err:?}");
    assert!(text.contains("test scene with a typo"), "{text}");
    assert!(text.contains("typo"), "{text}");
    assert!(text.to_lowercase().contains("attribute"), "{text}");
}

#[test]
fn a_zero_or_negative_timestep_is_refused_naming_it() {
    for dt in ["0", "-0.01"] {
        let xml = format!("<mujoco><option timestep=\"{dt}\"/><worldbody/></mujoco>");
        let err = Scene::from_xml_str(&xml, "scene with a bad timestep").unwrap_err().to_string();
        assert!(err.contains("scene with a bad timestep") && err.contains("timestep"), "{dt}: {err}");
    }
}

#[test]
fn unbalanced_xml_is_refused_with_a_parse_error() {
    let err = Scene::from_xml_str("<mujoco><worldbody><body name=\"a\"></worldbody></mujoco>", "unbalanced")
        .unwrap_err()
        .to_string();
    assert!(err.contains("unbalanced"), "{err}");
    assert!(err.to_lowercase().contains("xml"), "{err}");
}

#[test]
fn empty_mjcf_is_refused() {
    let err = Scene::from_xml_str("  \n", "blank").unwrap_err().to_string();
    assert!(err.contains("blank") && err.contains("empty"), "{err}");
}

#[test]
fn missing_mjcf_file_error_names_the_path() {
    let err = Scene::from_file("/nonexistent/dir/scene.xml").unwrap_err();
    assert!(matches!(err, Error::Io { .. }), "{err:?}");
    assert!(err.to_string().contains("/nonexistent/dir/scene.xml"), "{err}");
}

#[test]
fn unknown_names_are_reported_with_their_kind() {
    let scene = selftest::falling_box_scene().unwrap();
    assert!(scene.id(ObjKind::Body, "box").is_ok());
    let err = scene.id(ObjKind::Joint, "elbow").unwrap_err().to_string();
    assert!(err.contains("joint") && err.contains("elbow"), "{err}");
    let err = scene.id(ObjKind::Site, "a\0b").unwrap_err().to_string();
    assert!(err.contains("NUL"), "{err}");
}

#[test]
fn scene_from_file_steps_with_contacts() {
    let dir = std::env::temp_dir().join(format!("ngdf-sim-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("box.xml");
    std::fs::write(&path, selftest::FALLING_BOX_MJCF).unwrap();
    let scene = Scene::from_file(&path).unwrap();
    let summary = step_summary(&scene, 1000).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    assert_eq!(summary.bodies, 2);
    assert!(summary.contacts >= 1, "the resting box touches the plane: {summary}");
    assert!((summary.sim_time_s - 2.0).abs() < 1e-9);
}
