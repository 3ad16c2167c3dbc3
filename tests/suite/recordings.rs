//! Recordings read back with Rerun's own decoder: what a user relies on when a file opens (the
//! scene static, the entity tree, a blueprint, outcome colours that match the report).

use std::collections::BTreeMap;
use std::path::Path;

use ngdf::log::palette::Outcome;
use rerun::external::arrow::array::{Array, FixedSizeListArray, Float32Array, UInt32Array};
use rerun::log::{Chunk, LogMsg};

/// One entity's chunks in a recording, as the decoder gives them back.
#[derive(Default)]
pub struct Entity {
    /// Some chunk of it is static.
    pub is_static: bool,
    /// Some chunk of it is temporal.
    pub is_temporal: bool,
    /// The timelines its temporal chunks are on.
    pub timelines: Vec<String>,
    /// The names of the components logged to it (`Archetype:field`).
    pub components: Vec<String>,
    /// Every colour logged to it, as RGB.
    pub colors: Vec<[u8; 3]>,
    /// Rows logged to it.
    pub rows: usize,
    /// Line strips logged to it (markers, trails), over all rows.
    pub strips: usize,
    /// Its transforms' translations and rotations (x, y, z, w), in the order logged.
    pub translations: Vec<[f32; 3]>,
    pub quaternions: Vec<[f32; 4]>,
}

/// A decoded recording: its data entities by path (without the leading `/`), and whether a
/// blueprint came with it.
pub struct Decoded {
    pub entities: BTreeMap<String, Entity>,
    pub blueprint_chunks: usize,
}

impl Decoded {
    pub fn entity(&self, path: &str) -> &Entity {
        self.entities.get(path).unwrap_or_else(|| {
            panic!("no entity {path} in the recording; it has {:?}", self.entities.keys().collect::<Vec<_>>())
        })
    }
}

/// Reads `path` back through `re_log_encoding`'s decoder.
pub fn decode(path: &Path) -> Decoded {
    let file = std::io::BufReader::new(std::fs::File::open(path).unwrap());
    let mut entities: BTreeMap<String, Entity> = BTreeMap::new();
    let mut blueprint_chunks = 0;
    for msg in rerun::external::re_log_encoding::DecoderApp::decode_lazy(file) {
        let LogMsg::ArrowMsg(store, arrow) = msg.unwrap() else { continue };
        let chunk = Chunk::from_arrow_msg(&arrow).unwrap();
        if store.kind() == rerun::StoreKind::Blueprint {
            blueprint_chunks += 1;
            continue;
        }
        let path = chunk.entity_path().to_string().trim_start_matches('/').to_string();
        let e = entities.entry(path).or_default();
        e.rows += chunk.num_rows();
        if chunk.is_static() {
            e.is_static = true;
        } else {
            e.is_temporal = true;
            for t in chunk.timelines().keys() {
                if !e.timelines.contains(&t.to_string()) {
                    e.timelines.push(t.to_string());
                }
            }
        }
        for d in chunk.components().component_descriptors() {
            let name = d.component.to_string();
            if name.ends_with(":colors")
                && let Some(values) = chunk.raw_component_array(d.component)
                && let Some(u) = values.as_any().downcast_ref::<UInt32Array>()
            {
                e.colors.extend(u.values().iter().map(|c| {
                    let [r, g, b, _] = c.to_be_bytes();
                    [r, g, b]
                }));
            }
            if name.ends_with(":strips")
                && let Some(values) = chunk.raw_component_array(d.component)
            {
                e.strips += values.len();
            }
            if name == "Transform3D:translation" || name == "Transform3D:quaternion" {
                let values = chunk.raw_component_array(d.component).unwrap();
                let list = values.as_any().downcast_ref::<FixedSizeListArray>().unwrap();
                let flat = list.values().as_any().downcast_ref::<Float32Array>().unwrap().values().to_vec();
                if name.ends_with("translation") {
                    e.translations.extend(flat.chunks(3).map(|c| [c[0], c[1], c[2]]));
                } else {
                    e.quaternions.extend(flat.chunks(4).map(|c| [c[0], c[1], c[2], c[3]]));
                }
            }
            if !e.components.contains(&name) {
                e.components.push(name);
            }
        }
    }
    Decoded { entities, blueprint_chunks }
}

/// The checks every recording passes: Z up declared at the root, a blueprint, a name.
pub fn assert_conventions(rec: &Decoded) {
    let root = rec.entity("");
    assert!(
        root.is_static && root.components.iter().any(|c| c.contains("ViewCoordinates")),
        "{:?}",
        root.components
    );
    assert!(rec.blueprint_chunks > 0, "no blueprint in the recording");
    let props = rec.entities.keys().any(|k| k.starts_with("__properties"));
    assert!(props, "no recording properties");
}

/// Checks a level-set recording against its report: the scene static, the trails static, the
/// current poses on `iteration`, one distance series per query, and each final's colour its
/// outcome's.
pub fn assert_level_set_matches(rec: &Decoded, report: &ngdf::eval::report::LevelSetReport) {
    assert_conventions(rec);
    for scene in ["world/object", "world/object/mesh", "world/cloud", "world/levelset/trails"] {
        let e = rec.entity(scene);
        assert!(e.is_static && !e.is_temporal, "{scene} is not static only");
    }
    let current = rec.entity("world/levelset/current");
    assert!(
        current.is_temporal && current.timelines.contains(&"iteration".to_string()),
        "{:?}",
        current.timelines
    );
    let mut expected: BTreeMap<&str, usize> = BTreeMap::new();
    for (k, q) in report.queries.iter().enumerate() {
        *expected.entry(Outcome::of_trial(q.success, q.collides).name()).or_default() += 1;
        let series = rec.entity(&format!("plots/predicted_distance_mm/query_{k:02}"));
        assert!(series.is_temporal && series.timelines.contains(&"iteration".to_string()));
    }
    for o in Outcome::TRIAL {
        let path = format!("world/levelset/finals/{}", o.name());
        match expected.get(o.name()) {
            Some(&n) => {
                let e = rec.entity(&path);
                assert!(e.is_static, "{path} is not static");
                assert_eq!(e.colors, vec![o.rgb()], "{path}: one colour, its outcome's");
                assert_eq!(e.strips, n, "{path}: one marker per such query");
                let labels = e.components.iter().any(|c| c.ends_with(":labels"));
                assert!(labels, "{path} has no labels");
            }
            None => assert!(!rec.entities.contains_key(&path), "{path} logged without such a query"),
        }
    }
    assert!(rec.entity("text/summary").is_static);
}

#[test]
fn a_robot_recording_nests_the_links_as_the_kinematic_tree_and_is_static() {
    let dir = std::env::temp_dir().join(format!("ngdf-rec-robot-{}", std::process::id()));
    let rrd = dir.join("panda.rrd");
    let q = [0.3, -0.4, 0.2, -1.9, 0.1, 1.7, 0.5];
    let q_arg = q.map(|v| v.to_string()).join(",");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_ngdf"))
        .args(["robot", "--q", &q_arg, "--rrd", rrd.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let rec = decode(&rrd);
    assert_conventions(&rec);
    // Composing the logged parent-relative transforms down the tree gives the hand's FK pose.
    let mut path = "world/robot".to_string();
    let mut pose = ngdf::geometry::Pose::identity();
    for link in ["link0", "link1", "link2", "link3", "link4", "link5", "link6", "link7", "hand"] {
        path = format!("{path}/{link}");
        let e = rec.entity(&path);
        assert!(e.is_static && e.translations.len() == 1 && e.quaternions.len() == 1, "{path}");
        let (t, r) = (e.translations[0], e.quaternions[0]);
        let local = ngdf::geometry::Pose::from_parts(
            nalgebra::Translation3::new(t[0] as f64, t[1] as f64, t[2] as f64),
            nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                r[3] as f64,
                r[0] as f64,
                r[1] as f64,
                r[2] as f64,
            )),
        );
        pose *= local;
    }
    let hand = *ngdf::robot::panda::Panda::hand_chain().unwrap().fk(&q).unwrap().last().unwrap();
    let (dt, dr) =
        ((pose.translation.vector - hand.translation.vector).norm(), pose.rotation.angle_to(&hand.rotation));
    assert!(dt < 1e-5 && dr < 1e-5, "the recorded tree puts the hand {dt} m and {dr} rad from FK");
    for finger in ["left_finger", "right_finger"] {
        let geometry = rec.entities.keys().any(|k| k.starts_with(&format!("{path}/{finger}/geometry/")));
        assert!(geometry, "no shapes under {path}/{finger}");
    }
    assert!(rec.entities.keys().any(|k| k.starts_with("world/robot/link0/geometry/")));
    assert!(rec.entities.values().all(|e| !e.is_temporal), "a robot snapshot logged on a timeline");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_trajectory_animates_the_robot_on_its_timeline_over_static_shapes() {
    let dir = std::env::temp_dir().join(format!("ngdf-rec-traj-{}", std::process::id()));
    let rrd = dir.join("traj.rrd");
    let robot = ngdf::log::robot::RobotDrawing::panda().unwrap();
    let rec =
        ngdf::log::Recording::create(&rrd, "ngdf-test", "trajectory", &[("command", "test".into())]).unwrap();
    let world = ngdf::log::paths::WORLD;
    robot.log_shapes(rec.stream(), world).unwrap();
    let home = ngdf::robot::panda::HOME_Q;
    for k in 0..3 {
        let mut q = home;
        q[0] += 0.2 * k as f64;
        rec.stream().set_time_sequence("waypoint", k);
        robot.log_configuration(rec.stream(), world, &q, 0.04, false).unwrap();
        robot.log_joint_angles(rec.stream(), ngdf::log::paths::PLOTS, &q).unwrap();
    }
    rec.finish(ngdf::log::plan::blueprint(&[world.to_string()])).unwrap();
    let rec = decode(&rrd);
    assert_conventions(&rec);
    let link1 = rec.entity("world/robot/link0/link1");
    assert!(
        link1.is_temporal && !link1.is_static && link1.timelines.contains(&"waypoint".to_string()),
        "{:?}",
        link1.timelines
    );
    // Joint 1 turns link1 about z: three waypoints, three angles 0.2 rad apart.
    let yaw = |r: [f32; 4]| 2.0 * (r[2] as f64).atan2(r[3] as f64);
    let turns: Vec<f64> = link1.quaternions.iter().map(|r| yaw(*r)).collect();
    assert_eq!(turns.len(), 3);
    assert!(
        (turns[1] - turns[0] - 0.2).abs() < 1e-5 && (turns[2] - turns[1] - 0.2).abs() < 1e-5,
        "{turns:?}"
    );
    let shapes = rec.entities.iter().filter(|(k, _)| k.contains("/geometry/"));
    assert!(shapes.clone().count() > 5 && shapes.clone().all(|(_, e)| e.is_static && !e.is_temporal));
    assert_eq!(rec.entity("plots/joints/joint1").rows, 3);
    std::fs::remove_dir_all(&dir).unwrap();
}
