//! Perception: depth rendering, back-projection, fusion and farthest-point sampling.

use nalgebra::{Point3, Vector3};
use ngdf::geometry::Pose;
use ngdf::objects::{DEFAULT_CELL_M, Family, TriMesh, make_mesh};
use ngdf::perception::camera::{Camera, Intrinsics, back_project, look_at};
use ngdf::perception::{default_rig, farthest_point_sample, render_depth};
use parry3d::query::PointQuery;
use rand::SeedableRng;
use rand::seq::IndexedRandom;

fn min_pairwise(points: &[Point3<f64>]) -> f64 {
    let mut best = f64::INFINITY;
    for i in 0..points.len() {
        for j in i + 1..points.len() {
            best = best.min((points[i] - points[j]).norm());
        }
    }
    best
}

#[test]
fn depth_of_a_box_face_is_its_distance_along_the_axis() {
    // A 0.2 m cube centred at the origin, seen from 1 m above: every hit pixel is 0.9 m deep.
    let cube = TriMesh::cuboid([0.1; 3]);
    assert!(cube.topology().is_watertight());
    let pose = look_at(&Point3::new(0.0, 0.0, 1.0), &Point3::origin(), &Vector3::y()).unwrap();
    let cam = Camera { intrinsics: Intrinsics::from_vertical_fov(64, 48, 60f64.to_radians()).unwrap(), pose };
    let img = render_depth(&cam, &cube.to_parry().unwrap(), &Pose::identity(), 5.0);
    // The face spans +-0.1 m at 0.9 m: tan^-1(0.111) each side of a 60 deg view, ~9 of 48 rows.
    assert!(img.valid_pixels() > 50, "{} pixels see the cube", img.valid_pixels());
    for d in img.depth.iter().filter(|d| **d > 0.0) {
        assert!((*d as f64 - 0.9).abs() < 1e-5, "depth {d}");
    }
    for p in back_project(&cam, &img) {
        assert!((p.z - 0.1).abs() < 1e-5 && p.x.abs() <= 0.1 + 1e-5 && p.y.abs() <= 0.1 + 1e-5, "{p}");
    }
    // Moving the object moves the depth.
    let img = render_depth(&cam, &cube.to_parry().unwrap(), &Pose::translation(0.0, 0.0, 0.3), 5.0);
    assert!(img.depth.iter().filter(|d| **d > 0.0).all(|d| (*d as f64 - 0.6).abs() < 1e-5));
}

#[test]
fn four_view_rig_sees_a_mug_and_fps_spreads_1500_points_over_it() {
    let mesh = make_mesh(&Family::Mug.sample(1), DEFAULT_CELL_M).unwrap();
    let parry = mesh.to_parry().unwrap();
    let centre = mesh.volume_centroid().unwrap();
    let rig = default_rig(&centre).unwrap();
    assert_eq!(rig.len(), 4);
    let mut cloud = Vec::new();
    for cam in &rig {
        // Each camera is 0.9 m from the centre, looking at it from 34 deg above.
        let eye = cam.pose.translation.vector;
        assert!(((eye - centre.coords).norm() - 0.9).abs() < 1e-9);
        assert!(((eye.z - centre.z) / 0.9 - 34f64.to_radians().sin()).abs() < 1e-9);
        let mut img = render_depth(cam, &parry, &Pose::identity(), 3.0);
        assert!(img.valid_pixels() > 100, "a view sees {} pixels", img.valid_pixels());
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for bad in [-1.0, f64::NAN] {
            let e = img.clone().add_noise(bad, &mut rng).unwrap_err().to_string();
            assert!(e.contains("depth noise"), "{bad}: {e}");
        }
        img.add_noise(0.0005, &mut rng).unwrap();
        cloud.extend(back_project(cam, &img));
    }
    // Back-projected points lie on the surface (noise 0.5 mm, sigma-scaled slack).
    for p in cloud.iter().step_by(7) {
        let q = parry3d::math::Vector::new(p.x as f32, p.y as f32, p.z as f32);
        let d = (parry.project_local_point(q, false).point - q).length();
        assert!(d < 0.004, "cloud point {p} is {d} m off the mug");
    }
    assert!(cloud.len() > 1500, "{} points", cloud.len());
    let fps = farthest_point_sample(&cloud, 1500, 0).unwrap();
    assert_eq!(fps.len(), 1500);
    let mut keys: Vec<[u64; 3]> = fps.iter().map(|p| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()]).collect();
    keys.sort();
    keys.dedup();
    assert_eq!(keys.len(), 1500, "FPS repeated points");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
    let random: Vec<Point3<f64>> = cloud.choose_multiple(&mut rng, 1500).copied().collect();
    let (spread_fps, spread_random) = (min_pairwise(&fps), min_pairwise(&random));
    assert!(spread_fps > 3.0 * spread_random, "FPS min gap {spread_fps} vs random {spread_random}");
    assert!(farthest_point_sample(&cloud[..10], 11, 0).is_err());
}

#[test]
fn rendered_depth_equals_a_parry_cast_of_the_posed_mesh_in_the_world() {
    // The renderer moves rays into the object frame; here the mesh is moved into the world
    // instead and cast against directly: the two must agree pixel for pixel.
    use nalgebra::{Translation3, UnitQuaternion};
    use parry3d::query::{Ray, RayCast};
    let mesh = make_mesh(&Family::Bowl.sample(2), DEFAULT_CELL_M).unwrap();
    let pose = Pose::from_parts(
        Translation3::new(0.4, -0.1, 0.3),
        UnitQuaternion::from_euler_angles(0.3, -0.2, 1.1),
    );
    let world = TriMesh {
        vertices: mesh.vertices.iter().map(|p| pose * p).collect(),
        triangles: mesh.triangles.clone(),
    };
    let world_parry = world.to_parry().unwrap();
    let rig = default_rig(&(pose * mesh.volume_centroid().unwrap())).unwrap();
    let cam = Camera {
        intrinsics: Intrinsics::from_vertical_fov(320, 240, 58f64.to_radians()).unwrap(),
        pose: rig[1].pose,
    };
    let img = render_depth(&cam, &mesh.to_parry().unwrap(), &pose, 3.0);
    assert!(img.valid_pixels() > 200, "{} pixels", img.valid_pixels());
    let k = cam.intrinsics;
    let (mut compared, mut disagree, mut worst) = (0, 0, 0.0f64);
    for v in 0..k.height {
        for u in 0..k.width {
            let d_cam = Vector3::new((u as f64 + 0.5 - k.cx) / k.fx, (v as f64 + 0.5 - k.cy) / k.fy, 1.0);
            let d = cam.pose.rotation * d_cam;
            let o = cam.pose.translation.vector;
            let ray = Ray::new(
                parry3d::math::Vector::new(o.x as f32, o.y as f32, o.z as f32),
                parry3d::math::Vector::new(d.x as f32, d.y as f32, d.z as f32),
            );
            let expect = world_parry.cast_local_ray(&ray, 3.0, true).unwrap_or(0.0) as f64;
            let got = img.depth[(v * k.width + u) as usize] as f64;
            if expect > 0.0 && got > 0.0 {
                compared += 1;
                worst = worst.max((expect - got).abs());
            } else if (expect > 0.0) != (got > 0.0) {
                disagree += 1;
            }
        }
    }
    assert!(compared > 200 && worst < 1e-4, "{compared} pixels compared, worst {worst} m");
    // A ray grazing an edge may hit in one frame and miss in the other (single precision).
    assert!(disagree * 100 <= compared, "{disagree} pixels hit in one frame only, of {compared}");
}

/// Projects a world point through `cam` to pixel coordinates (u right, v down the image).
fn project(cam: &Camera, p: &Point3<f64>) -> (f64, f64) {
    let c = cam.pose.inverse() * p;
    let k = cam.intrinsics;
    (k.fx * c.x / c.z + k.cx, k.fy * c.y / c.z + k.cy)
}

#[test]
fn a_point_above_the_target_projects_to_the_upper_half_of_every_rig_image() {
    // OpenCV's camera frame (x right, y down the image): world up must come out as image up, or
    // every depth image logged under a camera is upside down.
    let target = Point3::new(0.1, -0.2, 0.05);
    for cam in
        default_rig(&target).unwrap().iter().chain(ngdf::perception::planning_rig(&target).unwrap().iter())
    {
        let k = cam.intrinsics;
        let (_, v_above) = project(cam, &(target + Vector3::new(0.0, 0.0, 0.1)));
        let (_, v_below) = project(cam, &(target - Vector3::new(0.0, 0.0, 0.1)));
        assert!(v_above < k.cy && v_below > v_above, "above at row {v_above}, below at {v_below}");
        // The world's +x seen from the camera's right-hand side keeps its handedness: the
        // image's u grows along the camera's x = z x up.
        let right = cam.pose.rotation * Vector3::x();
        let (u_right, _) = project(cam, &(target + right * 0.05));
        assert!(u_right > k.cx, "right of the target at column {u_right}");
    }
    // A tall box rendered through a rig camera: its hit rows lie in the upper half for the part
    // above the target, i.e. the image's first valid row is the top of the box.
    let cube = TriMesh::cuboid([0.02, 0.02, 0.15]);
    let cam = default_rig(&Point3::origin()).unwrap()[0];
    let img = render_depth(&cam, &cube.to_parry().unwrap(), &Pose::identity(), 3.0);
    let rows: Vec<u32> =
        img.depth.iter().enumerate().filter(|(_, d)| **d > 0.0).map(|(i, _)| i as u32 / img.width).collect();
    let (top, bottom) = (*rows.first().unwrap(), *rows.last().unwrap());
    let top_point = back_project(&cam, &img).first().copied().unwrap();
    assert!(top < cam.intrinsics.height / 2 && bottom > cam.intrinsics.height / 2, "rows {top}..{bottom}");
    assert!(top_point.z > 0.1, "the first row's point is the box top ({top_point})");
}
