//! Objects: the procedural families as watertight meshes with graspable features.

use ngdf::objects::family::ShapeParams;
use ngdf::objects::{DEFAULT_CELL_M, Family, TriMesh, make_mesh};
use parry3d::math::Vector;
use parry3d::query::{Ray, RayCast};

fn ray_hit(mesh: &parry3d::shape::TriMesh, from: [f64; 3], dir: [f64; 3]) -> Option<f64> {
    let ray = Ray::new(
        Vector::new(from[0] as f32, from[1] as f32, from[2] as f32),
        Vector::new(dir[0] as f32, dir[1] as f32, dir[2] as f32),
    );
    mesh.cast_local_ray(&ray, 10.0, false).map(|t| t as f64)
}

/// The mesh may differ from the analytic surface by about a cell.
const TOL: f64 = 1.5 * DEFAULT_CELL_M;

fn check_member(family: Family, seed: u64) -> (ShapeParams, TriMesh) {
    let params = family.sample(seed);
    let mesh = make_mesh(&params, DEFAULT_CELL_M).unwrap();
    let topo = mesh.topology();
    assert!(topo.is_watertight(), "{family} seed {seed}: {topo:?}");
    assert!(mesh.signed_volume() > 0.0, "{family} seed {seed}: volume {}", mesh.signed_volume());
    let (lo, hi) = mesh.bounds().unwrap();
    let (plo, phi) = params.bounds();
    for k in 0..3 {
        assert!(
            (lo[k] - plo[k]).abs() < TOL && (hi[k] - phi[k]).abs() < TOL,
            "{family} seed {seed} axis {k}"
        );
    }
    assert!(lo.z.abs() < TOL, "{family} seed {seed}: base at z = {}", lo.z);
    // Sizes a hand-sized household object has.
    let extent = hi - lo;
    assert!(extent.max() < 0.35 && extent.min() > 0.04, "{family} seed {seed}: extent {extent}");
    for f in params.features() {
        assert!(f.width_m > 0.003 && f.width_m < 0.08, "{family} seed {seed}: {} is {} m", f.name, f.width_m);
    }
    (params, mesh)
}

#[test]
fn cups_are_watertight_open_cylinders_without_a_handle_of_the_mug_category() {
    for seed in 0..20 {
        let (params, mesh) = check_member(Family::Cup, seed);
        assert_eq!(params.family(), Family::Cup, "seed {seed}");
        assert_eq!(Family::Cup.category(), Family::Mug);
        let ShapeParams::Mug(m) = params else { unreachable!() };
        assert!(params.sdf().handle.is_none(), "seed {seed}");
        // Round: as wide along x (where a mug's handle is) as along y.
        let (lo, hi) = mesh.bounds().unwrap();
        assert!(((hi.x - lo.x) - (hi.y - lo.y)).abs() < 2.0 * TOL, "seed {seed}: {lo} {hi}");
        assert!((hi.y - lo.y - 2.0 * m.radius_m).abs() < 2.0 * TOL, "seed {seed}");
        // Open: a ray down the axis meets the floor, not the rim.
        let floor = 1.0 - ray_hit(&mesh.to_parry().unwrap(), [0.0, 0.0, 1.0], [0.0, 0.0, -1.0]).unwrap();
        assert!((floor - m.floor_m).abs() < TOL, "seed {seed}: floor at {floor}");
    }
    // A mug is not a cup.
    assert_eq!(Family::Mug.sample(0).family(), Family::Mug);
}

#[test]
fn flat_bottles_are_watertight_wide_along_x_graspable_across_y_and_of_the_bottle_category() {
    for seed in 0..20 {
        let (params, mesh) = check_member(Family::FlatBottle, seed);
        assert_eq!(params.family(), Family::FlatBottle, "seed {seed}");
        assert_eq!(Family::FlatBottle.category(), Family::Bottle);
        let ShapeParams::Bottle(b) = params else { unreachable!() };
        assert!((1.2..1.8).contains(&b.flat), "seed {seed}: flat {}", b.flat);
        let m = mesh.to_parry().unwrap();
        let z = b.body_height_m / 2.0;
        let across = |axis: usize| {
            let (mut from, mut dir) = ([0.0, 0.0, z], [0.0; 3]);
            from[axis] = -1.0;
            dir[axis] = 1.0;
            let a = ray_hit(&m, from, dir).unwrap() - 1.0;
            from[axis] = 1.0;
            dir[axis] = -1.0;
            (1.0 - ray_hit(&m, from, dir).unwrap()) - a
        };
        let (wide, thin) = (across(0), across(1));
        assert!(
            (thin - 2.0 * b.body_radius_m).abs() < 2.0 * TOL && thin < 0.08,
            "seed {seed}: thin {thin} m"
        );
        assert!((wide - 2.0 * b.body_radius_m * b.flat).abs() < 2.0 * TOL, "seed {seed}: wide {wide} m");
        // The stretched distance is of the right sign and never more than the true distance: at
        // points on the diagonal through the surface point (r flat c, r c), never more than the
        // distance along that line.
        let sdf = params.sdf();
        let c = std::f64::consts::FRAC_1_SQRT_2;
        let along = b.body_radius_m * c * (b.flat * b.flat + 1.0).sqrt();
        for t in [0.5, 0.9, 1.1, 1.5] {
            let d = sdf.distance([t * b.body_radius_m * b.flat * c, t * b.body_radius_m * c, z]);
            assert!(d.is_finite() && (d < 0.0) == (t < 1.0), "seed {seed}: t {t} d {d}");
            assert!(d.abs() <= (1.0 - t).abs() * along + 1e-12, "seed {seed}: t {t} d {d}");
            assert!(d.abs() >= (1.0 - t).abs() * along / (b.flat * 2.0), "seed {seed}: t {t} d {d}");
        }
    }
    // A round bottle's manifest has no `flat`: files written before flat bottles read the same.
    let round = serde_json::to_string(&Family::Bottle.sample(3)).unwrap();
    assert!(!round.contains("flat"), "{round}");
    let read: ShapeParams = serde_json::from_str(&round).unwrap();
    assert_eq!(read, Family::Bottle.sample(3));
}

#[test]
fn bottles_are_watertight_with_a_graspable_body() {
    for seed in 0..50 {
        let (params, mesh) = check_member(Family::Bottle, seed);
        let ShapeParams::Bottle(b) = params else { unreachable!() };
        let m = mesh.to_parry().unwrap();
        let z = b.body_height_m / 2.0;
        let left = ray_hit(&m, [-1.0, 0.0, z], [1.0, 0.0, 0.0]).unwrap() - 1.0;
        let right = 1.0 - ray_hit(&m, [1.0, 0.0, z], [-1.0, 0.0, 0.0]).unwrap();
        let width = right - left;
        assert!(
            (width - 2.0 * b.body_radius_m).abs() < 2.0 * TOL && width < 0.08,
            "seed {seed}: body {width} m"
        );
    }
}

#[test]
fn bowls_are_watertight_open_vessels_with_thin_walls() {
    for seed in 0..50 {
        let (params, mesh) = check_member(Family::Bowl, seed);
        let ShapeParams::Bowl(w) = params else { unreachable!() };
        let m = mesh.to_parry().unwrap();
        // Down the middle: the first surface is the inner floor, not a lid at the rim.
        let t = ray_hit(&m, [0.0, 0.0, w.depth_m + 0.1], [0.0, 0.0, -1.0]).unwrap();
        let floor_z = w.depth_m + 0.1 - t;
        assert!(
            (floor_z - w.floor_m).abs() < TOL,
            "seed {seed}: ray down the middle stopped at z = {floor_z}"
        );
        // The wall halfway up: from outside in, then from the axis out.
        let z = (w.floor_m + w.depth_m) / 2.0;
        let outer = 1.0 - ray_hit(&m, [1.0, 0.0, z], [-1.0, 0.0, 0.0]).unwrap();
        let inner = ray_hit(&m, [0.0, 0.0, z], [1.0, 0.0, 0.0]).unwrap();
        let wall = outer - inner;
        assert!(wall > 0.5 * w.wall_m && wall < 0.08, "seed {seed}: wall {wall} m");
    }
}

#[test]
fn mugs_are_watertight_with_a_hole_through_the_handle() {
    for seed in 0..50 {
        let (params, mesh) = check_member(Family::Mug, seed);
        let ShapeParams::Mug(mp) = params else { unreachable!() };
        let handle = params.sdf().handle.unwrap();
        let m = mesh.to_parry().unwrap();
        let [cx, _, zc] = handle.centre;
        // Through the middle of the ring, along y: nothing in the way.
        assert!(
            ray_hit(&m, [cx, -1.0, zc], [0.0, 1.0, 0.0]).is_none(),
            "seed {seed}: the handle has no hole"
        );
        // Through the tube at the far side of the ring: the handle is there.
        assert!(
            ray_hit(&m, [cx + handle.major, -1.0, zc], [0.0, 1.0, 0.0]).is_some(),
            "seed {seed}: no handle"
        );
        let t = ray_hit(&m, [0.0, 0.0, mp.height_m + 0.1], [0.0, 0.0, -1.0]).unwrap();
        let floor_z = mp.height_m + 0.1 - t;
        assert!(
            (floor_z - mp.floor_m).abs() < TOL,
            "seed {seed}: ray down the middle stopped at z = {floor_z}"
        );
    }
}

#[test]
fn the_same_seed_makes_the_same_mesh_and_seeds_differ() {
    for family in Family::ALL {
        let a = make_mesh(&family.sample(5), DEFAULT_CELL_M).unwrap();
        let b = make_mesh(&family.sample(5), DEFAULT_CELL_M).unwrap();
        assert_eq!(a, b, "{family}");
        assert_ne!(family.sample(5), family.sample(6), "{family}");
    }
    let e = make_mesh(&Family::Mug.sample(0), 0.0).unwrap_err().to_string();
    assert!(e.contains("cell size"), "{e}");
}

#[test]
fn a_mesh_on_which_parrys_vhacd_fails_is_decomposed_at_another_resolution_and_says_which() {
    use ngdf::objects::decompose::{DecomposeOptions, decompose, decompose_retrying};
    // Procedural mug seed 2: V-HACD's clipping search fails at the default resolution.
    let mesh = make_mesh(&Family::Mug.sample(2), DEFAULT_CELL_M).unwrap();
    let default = DecomposeOptions::default();
    let err = decompose(&mesh, &default).unwrap_err().to_string();
    assert!(err.contains("V-HACD failed"), "{err}");
    let (parts, used, report) = decompose_retrying(&mesh, &default).unwrap();
    assert_ne!(used.resolution, default.resolution);
    assert_eq!(DecomposeOptions { resolution: default.resolution, ..used }, default);
    assert!(report.parts > 1 && (report.volume_ratio - 1.0).abs() < 0.10, "{report:?}");
    assert!(parts.iter().all(|p| p.topology().is_watertight() && p.signed_volume() > 0.0));
    // A mesh that decomposes at the first try keeps the requested options.
    let mug0 = make_mesh(&Family::Mug.sample(0), DEFAULT_CELL_M).unwrap();
    assert_eq!(decompose_retrying(&mug0, &default).unwrap().1, default);
}

#[test]
fn mugs_and_bowls_decompose_into_parts_that_keep_the_cavity_in_mujoco() {
    use ngdf::geometry::Pose;
    use ngdf::objects::decompose::{DecomposeOptions, decompose};
    use ngdf::objects::mjcf::{ObjectPhysics, object_mjcf};
    use ngdf::sim::Scene;
    use ngdf::sim::mjcf::add_sections;
    use ngdf::sim::scene::ObjKind;

    // A solid bottle decomposes tightly too.
    let bottle = make_mesh(&Family::Bottle.sample(0), DEFAULT_CELL_M).unwrap();
    let (_, report) = decompose(&bottle, &DecomposeOptions::default()).unwrap();
    assert!((report.volume_ratio - 1.0).abs() < 0.10, "bottle: {report:?}");
    for family in [Family::Mug, Family::Bowl] {
        let params = family.sample(0);
        let mesh = make_mesh(&params, DEFAULT_CELL_M).unwrap();
        let (parts, report) = decompose(&mesh, &DecomposeOptions::default()).unwrap();
        eprintln!("{family}: {report:?}");
        assert!(report.parts > 1, "{family}: {report:?}");
        assert!((report.volume_ratio - 1.0).abs() < 0.10, "{family}: {report:?}");
        for p in &parts {
            assert!(p.topology().is_watertight() && p.signed_volume() > 0.0);
        }
        let (asset, body) =
            object_mjcf("obj", &parts, &ObjectPhysics::default(), None, &Pose::identity()).unwrap();
        let xml = add_sections(&ngdf::sim::mjcf::hand_scene_xml_with(&body).unwrap(), &asset).unwrap();
        let scene = Scene::from_xml_str(&xml, "hand with a decomposed object").unwrap();
        let obj = scene.id(ObjKind::Body, "obj").unwrap();
        // MuJoCo recomputes each part's volume from the written (7-decimal) vertices.
        assert!(
            (scene.model().body_mass()[obj] - 0.5).abs() < 5e-3,
            "mass {}",
            scene.model().body_mass()[obj]
        );
        let mut data = scene.make_data();
        let top = params.bounds().1[2];
        let floor = match params {
            ShapeParams::Mug(m) => m.floor_m,
            ShapeParams::Bowl(b) => b.floor_m,
            ShapeParams::Bottle(_) => unreachable!(),
        };
        let (geom, dist) = data.ray(&[0.0, 0.0, top + 0.05], &[0.0, 0.0, -1.0], None, true, None, None);
        assert!(geom.is_some(), "{family}: the ray hit nothing");
        let z = top + 0.05 - dist;
        assert!(
            (z - floor).abs() < 3e-3,
            "{family}: a ray down the middle stops at z = {z}, the floor is at {floor}"
        );
    }
}

#[test]
fn sdf_grid_agrees_with_exact_mesh_distance_and_signs_hollow_walls() {
    use nalgebra::{Point3, Vector3};
    use ngdf::objects::sdf_grid::{SdfGrid, SdfGridOptions};
    use parry3d::query::PointQuery;
    use parry3d::shape::TriMeshFlags;
    use rand::{Rng, SeedableRng};

    let params = Family::Mug.sample(0);
    let ShapeParams::Mug(m) = params else { unreachable!() };
    let mesh = make_mesh(&params, DEFAULT_CELL_M).unwrap();
    let cell = 0.003;
    let grid =
        SdfGrid::from_mesh(&mesh, &SdfGridOptions { cell_m: Some(cell), padding_m: Some(0.03) }).unwrap();
    let verts = mesh.vertices.iter().map(|p| Vector::new(p.x as f32, p.y as f32, p.z as f32)).collect();
    let exact_mesh =
        parry3d::shape::TriMesh::with_flags(verts, mesh.triangles.clone(), TriMeshFlags::ORIENTED).unwrap();
    let exact = |p: &Point3<f64>| {
        let q = Vector::new(p.x as f32, p.y as f32, p.z as f32);
        let proj = exact_mesh.project_local_point(q, false);
        let d = (proj.point - q).length() as f64;
        if proj.is_inside { -d } else { d }
    };
    let (lo, hi) = mesh.bounds().unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
    let mut worst = 0.0f64;
    for _ in 0..500 {
        let p = Point3::new(
            rng.random_range(lo.x - 0.02..hi.x + 0.02),
            rng.random_range(lo.y - 0.02..hi.y + 0.02),
            rng.random_range(lo.z - 0.02..hi.z + 0.02),
        );
        worst = worst.max((grid.distance(&p) - exact(&p)).abs());
        // The gradient is the interpolant's: it matches central differences.
        let (_, g) = grid.distance_and_gradient(&p);
        let h = 1e-6;
        let fd = Vector3::from_fn(|k, _| {
            let mut e = Vector3::zeros();
            e[k] = h;
            (grid.distance(&(p + e)) - grid.distance(&(p - e))) / (2.0 * h)
        });
        assert!((g - fd).norm() < 1e-3 * (1.0 + g.norm()), "gradient {g} vs finite differences {fd} at {p}");
    }
    assert!(worst < cell, "worst grid error {worst} m against the exact distance, cell {cell} m");
    // Inside the 4-7 mm wall: negative; in the cavity: positive, about the inner radius.
    let mid_wall = Point3::new(m.radius_m - m.wall_m / 2.0, 0.0, m.height_m / 2.0);
    assert!(grid.distance(&mid_wall) < 0.0, "wall: {}", grid.distance(&mid_wall));
    let cavity = Point3::new(0.0, -0.0, m.height_m * 0.6);
    let d = grid.distance(&cavity);
    assert!((d - (m.radius_m - m.wall_m)).abs() < cell, "cavity centre at {d} m from the wall");
    // Far outside, the value keeps growing with the distance.
    let far = Point3::new(0.0, 0.0, hi.z + 1.0);
    assert!(grid.distance(&far) > 0.9, "{}", grid.distance(&far));
}

#[test]
fn point_cloud_distance_grid_approximates_the_clearance() {
    use nalgebra::Point3;
    use ngdf::objects::sdf_grid::SdfGrid;
    // 2000 points on a 5 cm sphere: the clearance outside is |p| - 0.05 - radius.
    let n = 2000;
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    let points: Vec<Point3<f64>> = (0..n)
        .map(|i| {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
            let r = (1.0 - z * z).sqrt();
            let a = golden * i as f64;
            Point3::new(0.05 * r * a.cos(), 0.05 * r * a.sin(), 0.05 * z)
        })
        .collect();
    let (cell, radius) = (0.004, 0.005);
    let grid = SdfGrid::from_points(&points, cell, 0.05, radius).unwrap();
    for p in [Point3::new(0.08, 0.0, 0.0), Point3::new(0.0, -0.07, 0.03), Point3::new(0.02, 0.02, 0.09)] {
        let expect = p.coords.norm() - 0.05 - radius;
        let (d, g) = grid.distance_and_gradient(&p);
        assert!((d - expect).abs() < cell, "at {p}: {d} vs {expect}");
        assert!(g.normalize().dot(&p.coords.normalize()) > 0.9, "gradient {g} at {p} does not point away");
    }
    assert!(grid.distance(&points[7]) < 0.0, "on the cloud the clearance is negative");
    assert!(SdfGrid::from_points(&[], cell, 0.05, radius).is_err());
    // The k-d tree's grid is the exhaustive search's, node for node (to f32).
    let exhaustive = SdfGrid::from_points_exhaustive(&points, cell, 0.05, radius).unwrap();
    assert_eq!(grid.lattice, exhaustive.lattice);
    let worst = grid.values.iter().zip(&exhaustive.values).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max);
    assert!(worst < 1e-6, "the k-d tree's grid is {worst} m off the exhaustive one");
    // A table's half-space joins the grid: below the plane z = -0.03 every node is inside it.
    let mut with_table = grid.clone();
    with_table.union_with(|p| p.z + 0.03);
    let below = Point3::new(0.06, 0.06, -0.05);
    assert!((with_table.distance(&below) - (-0.02)).abs() < 1e-4, "{}", with_table.distance(&below));
    assert_eq!(
        with_table.distance(&Point3::new(0.08, 0.0, 0.0)),
        grid.distance(&Point3::new(0.08, 0.0, 0.0))
    );
    // With an inside (what no camera saw through: here the ball), the grid is the surface's
    // signed distance: deep inside is deep in the grid, outside is the clearance unchanged, and
    // the value runs on across the surface.
    let signed =
        SdfGrid::from_points_with_inside(&points, cell, 0.05, radius, |p| p.coords.norm() < 0.05).unwrap();
    let centre = signed.distance(&Point3::origin());
    assert!((centre - (-0.05 - radius)).abs() < cell, "the centre is {centre} m, not {}", -0.05 - radius);
    assert!(grid.distance(&Point3::origin()) > 0.04, "without an inside the centre looks clear");
    for p in [Point3::new(0.08, 0.0, 0.0), Point3::new(0.0, -0.07, 0.03)] {
        assert_eq!(signed.distance(&p), grid.distance(&p), "outside at {p}");
    }
    let (mut last, mut worst_step) = (signed.distance(&Point3::new(0.0, 0.0, 0.09)), 0.0f64);
    for i in 1..=90 {
        let d = signed.distance(&Point3::new(0.0, 0.0, 0.09 - 0.001 * i as f64));
        worst_step = worst_step.max((d - last).abs());
        last = d;
    }
    assert!(worst_step < 2.0 * cell, "the signed grid jumps by {worst_step} m across the surface");
}
