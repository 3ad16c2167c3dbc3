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
