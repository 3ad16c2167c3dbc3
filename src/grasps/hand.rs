//! The open Panda hand as collision boxes (pure geometry, parry3d): candidates whose open hand
//! would cut into the object's convex parts are rejected before any simulation.
//!
//! The boxes are mjcf/hand.xml's geoms with both fingers open 0.04 m, in the hand frame; a test
//! checks them against MuJoCo's compiled model.

use nalgebra::{Point3, Vector3};
use parry3d::bounding_volume::{Aabb, BoundingVolume};
use parry3d::query::intersection_test;
use parry3d::shape::{ConvexPolyhedron, Cuboid, TriMesh as ParryMesh};
use serde::{Deserialize, Serialize};

use crate::geometry::{Pose, normals};
use crate::objects::asset::ObjectAsset;
use crate::objects::decompose::part_polyhedron;
use crate::{Error, Result};

/// One box of the open hand: its geom name, centre and half extents in the hand frame (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandBox {
    /// The MJCF geom it stands for.
    pub geom: &'static str,
    /// Centre, hand frame (m).
    pub centre_m: [f64; 3],
    /// Half extents along the hand axes (m).
    pub half_m: [f64; 3],
}

/// The open hand (fingers at 0.04 m each), hand frame.
pub const OPEN_HAND: [HandBox; 5] = [
    HandBox { geom: "hand_body", centre_m: [0.0, -0.002, 0.016], half_m: [0.0316, 0.102, 0.042] },
    HandBox { geom: "left_finger_body", centre_m: [0.0, 0.056, 0.0854], half_m: [0.0105, 0.008, 0.027] },
    HandBox { geom: "left_pad", centre_m: [0.0, 0.0476, 0.10315], half_m: [0.00875, 0.0076, 0.00925] },
    HandBox { geom: "right_finger_body", centre_m: [0.0, -0.056, 0.0854], half_m: [0.0105, 0.008, 0.027] },
    HandBox { geom: "right_pad", centre_m: [0.0, -0.0476, 0.10315], half_m: [0.00875, 0.0076, 0.00925] },
];

/// Height of the pads' centres above the hand origin, along the approach axis (m).
pub const PAD_CENTRE_Z_M: f64 = 0.10315;

/// An object prepared for hand-collision and contact queries: its convex parts (what MuJoCo
/// collides, so a candidate clear of them starts its trial without contact) and its mesh (whose
/// normals the filter reads).
pub struct HandCollider {
    mesh: ParryMesh,
    normals: Vec<Vector3<f64>>,
    parts: Vec<(ConvexPolyhedron, Aabb)>,
}

impl std::fmt::Debug for HandCollider {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("HandCollider").field("triangles", &self.normals.len()).finish()
    }
}

fn parry_pose(pose: &Pose) -> parry3d::math::Pose {
    let t = pose.translation.vector;
    let q = pose.rotation.quaternion();
    parry3d::math::Pose::from_parts(
        parry3d::math::Vector::new(t.x as f32, t.y as f32, t.z as f32),
        parry3d::math::Rotation::from_xyzw(q.i as f32, q.j as f32, q.k as f32, q.w as f32).normalize(),
    )
}

impl HandCollider {
    /// Prepares an object (object frame).
    pub fn new(asset: &ObjectAsset) -> Result<Self> {
        let mesh = &asset.mesh;
        let parry = mesh.to_parry()?;
        if parry.num_triangles() != mesh.triangles.len() {
            return Err(Error::invalid(
                "object mesh",
                "parry3d changed its triangles; repair the mesh first",
            ));
        }
        let parts = asset
            .parts
            .iter()
            .enumerate()
            .map(|(i, part)| {
                let hull = part_polyhedron(part).ok_or_else(|| {
                    Error::invalid(
                        format!("convex part {i} of {}", asset.manifest.name),
                        "is not a convex polyhedron to parry3d (flat, empty or with a T-junction in single \
                         precision); rebuild the object",
                    )
                })?;
                let aabb = hull.local_aabb();
                Ok((hull, aabb))
            })
            .collect::<Result<_>>()?;
        Ok(HandCollider { mesh: parry, normals: mesh.triangle_normals(), parts })
    }

    /// The mesh in parry3d's form.
    pub fn mesh(&self) -> &ParryMesh {
        &self.mesh
    }

    /// The outward normal of triangle `i`.
    pub fn normal(&self, i: usize) -> Vector3<f64> {
        self.normals[i]
    }

    /// Whether the open hand at `grasp` (hand pose, object frame) overlaps any convex part of
    /// the object (crossing it or inside it: convex tests are solid).
    pub fn open_hand_collides(&self, grasp: &Pose) -> bool {
        self.open_hand_within(grasp, 0.0)
    }

    /// Whether the open hand at `grasp`, every box grown by `margin_m` on each side, overlaps
    /// the object: `true` when some shift of the hand by up to `margin_m` along each of its axes
    /// would make it collide (0: [`Self::open_hand_collides`]).
    pub fn open_hand_within(&self, grasp: &Pose, margin_m: f64) -> bool {
        let identity = parry3d::math::Pose::IDENTITY;
        OPEN_HAND.iter().any(|b| {
            let centre = grasp * Point3::from(b.centre_m);
            let box_pose = parry_pose(&Pose::from_parts(centre.coords.into(), grasp.rotation));
            let h = |i: usize| (b.half_m[i] + margin_m) as f32;
            let half = parry3d::math::Vector::new(h(0), h(1), h(2));
            let cuboid = Cuboid::new(half);
            let box_aabb = cuboid.aabb(&box_pose);
            self.parts.iter().any(|(hull, aabb)| {
                aabb.intersects(&box_aabb)
                    && intersection_test(&identity, hull, &box_pose, &cuboid).map_or(true, |i| i.intersecting)
            })
        })
    }
}

/// Whether `local` (a point in the hand frame) lies inside the open hand, every box grown by
/// `margin_m` on each side.
pub fn open_hand_contains(local: &Point3<f64>, margin_m: f64) -> bool {
    OPEN_HAND.iter().any(|b| (0..3).all(|k| (local[k] - b.centre_m[k]).abs() <= b.half_m[k] + margin_m))
}

/// How [`clear_of_cloud`] moves a grasp off the points a camera saw.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ClearOptions {
    /// Every point must lie at least this far outside each of the open hand's boxes (m): the
    /// cloud samples the surface, which lies between its points.
    pub margin_m: f64,
    /// The largest shift along the closing axis, either way (m).
    pub max_side_m: f64,
    /// The largest shift back along the approach axis (m).
    pub max_back_m: f64,
    /// The shifts tried are multiples of this (m).
    pub step_m: f64,
}

impl Default for ClearOptions {
    fn default() -> Self {
        ClearOptions { margin_m: 0.0015, max_side_m: 0.01, max_back_m: 0.02, step_m: 0.0005 }
    }
}

impl ClearOptions {
    /// Checks the settings; the error names the one at fault.
    pub fn check(&self) -> Result<()> {
        check_lengths(
            "clearance",
            [("margin_m", self.margin_m), ("max_side_m", self.max_side_m), ("max_back_m", self.max_back_m)],
            self.step_m,
        )
    }
}

/// Checks a shift search's lengths (each in [0, 0.1) m) and its step (in [1e-4, 0.1) m); the error
/// names the `kind` of setting and the one at fault.
fn check_lengths(kind: &str, lengths: [(&str, f64); 3], step_m: f64) -> Result<()> {
    for (name, v) in lengths {
        if !(0.0..0.1).contains(&v) {
            return Err(Error::invalid(
                format!("{kind} setting {name}"),
                format!("{v} m is not in [0, 0.1)"),
            ));
        }
    }
    if !(1e-4..0.1).contains(&step_m) {
        return Err(Error::invalid(
            format!("{kind} setting step_m"),
            format!("{step_m} m is not in [1e-4, 0.1)"),
        ));
    }
    Ok(())
}

/// A grasp moved clear of a cloud.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cleared {
    /// The moved grasp (the cloud's frame).
    pub pose: Pose,
    /// Its shift along the hand's closing axis `y` (m).
    pub side_m: f64,
    /// Its shift back along the approach axis, against `z` (m, >= 0).
    pub back_m: f64,
}

/// The points of `cloud` in the hand frame of `grasp` that the open hand, its boxes grown by
/// `margin_m` and shifted by up to `shift_m`, can reach; an error naming `what` (the grasp's
/// name, the cloud's) for a non-finite grasp or point.
fn near_points(
    grasp: &Pose,
    cloud: &[Point3<f64>],
    margin_m: f64,
    shift_m: f64,
    what: (&str, &str),
) -> Result<Vec<(usize, Point3<f64>)>> {
    let t = grasp.translation.vector;
    if !(t.iter().all(|v| v.is_finite()) && grasp.rotation.coords.iter().all(|v| v.is_finite())) {
        return Err(Error::invalid(what.0, "is not finite"));
    }
    if let Some(i) = cloud.iter().position(|p| !p.coords.iter().all(|v| v.is_finite())) {
        return Err(Error::invalid(what.1, format!("point {i} is not finite")));
    }
    // A point any shifted, grown box can hold lies within this of the hand's origin.
    let corner = |b: &HandBox| {
        (0..3).map(|k| (b.centre_m[k].abs() + b.half_m[k] + margin_m).powi(2)).sum::<f64>().sqrt()
    };
    let reach = OPEN_HAND.iter().map(corner).fold(0.0, f64::max) + shift_m;
    Ok(cloud
        .iter()
        .map(|p| grasp.inverse_transform_point(p))
        .enumerate()
        .filter(|(_, l)| l.coords.norm() <= reach)
        .collect())
}

/// Whole steps of `step_m` within `length_m`.
fn grid_steps(length_m: f64, step_m: f64) -> i64 {
    (length_m / step_m + 1e-9).floor() as i64
}

/// The grid shifts `(along the closing axis, along the approach)` of a search, in steps: up to
/// `sides` either way across, from `back` steps back to `forward` steps forward along the
/// approach; in order of their length (ties: the smaller move along the approach first, then the
/// smaller across, the negative first).
fn shifts_by_length(sides: i64, (back, forward): (i64, i64)) -> Vec<(i64, i64)> {
    let mut shifts: Vec<(i64, i64)> =
        (-sides..=sides).flat_map(|s| (-back..=forward).map(move |d| (s, d))).collect();
    shifts.sort_by_key(|&(s, d)| (s * s + d * d, d.abs(), s.abs(), s, d));
    shifts
}

/// The first of the [`shifts_by_length`] (steps of `step_m`) that `accept` takes: the hand at
/// `grasp` moved by it, the move in the hand frame (`y` across, `z` along the approach) and what
/// `accept` returned for it.
fn first_shift<T>(
    grasp: &Pose,
    step_m: f64,
    sides: i64,
    along: (i64, i64),
    mut accept: impl FnMut(&Vector3<f64>) -> Option<T>,
) -> Option<(Pose, Vector3<f64>, T)> {
    shifts_by_length(sides, along).into_iter().find_map(|(s, d)| {
        let offset = Vector3::new(0.0, s as f64 * step_m, d as f64 * step_m);
        accept(&offset).map(|t| {
            (grasp * Pose::from_parts(offset.into(), nalgebra::UnitQuaternion::identity()), offset, t)
        })
    })
}

/// The smallest shift of the open hand at `grasp` (hand pose, in the frame of `cloud`) along its
/// closing axis and back along its approach that leaves every point of `cloud` at least
/// `margin_m` outside its boxes: the grasp unchanged when it is already clear, `None` when no
/// shift within the bounds clears it (an object wider than the open hand, a hand deep inside).
/// Shifts are tried in order of their length (ties: the smaller back-off first), on a grid of
/// `step_m`. Refuses a non-finite grasp or cloud point.
pub fn clear_of_cloud(grasp: &Pose, cloud: &[Point3<f64>], opts: &ClearOptions) -> Result<Option<Cleared>> {
    opts.check()?;
    let shift = opts.max_side_m.hypot(opts.max_back_m);
    let near = near_points(
        grasp,
        cloud,
        opts.margin_m,
        shift,
        ("grasp to clear of the cloud", "cloud to clear the grasp of"),
    )?;
    let sides = grid_steps(opts.max_side_m, opts.step_m);
    let backs = grid_steps(opts.max_back_m, opts.step_m);
    let clear = |offset: &Vector3<f64>| {
        near.iter().all(|(_, l)| !open_hand_contains(&(l - offset), opts.margin_m)).then_some(())
    };
    Ok(first_shift(grasp, opts.step_m, sides, (backs, 0), clear).map(|(pose, offset, ())| Cleared {
        pose,
        side_m: offset.y,
        back_m: -offset.z,
    }))
}

/// How [`centre_on_cloud`] moves a grasp onto the points a camera saw.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CentreOptions {
    /// Every point must lie at least this far outside each of the open hand's boxes (m).
    pub margin_m: f64,
    /// The largest shift along the closing axis, either way (m).
    pub max_side_m: f64,
    /// The largest shift along the approach axis, either way (m).
    pub max_depth_m: f64,
    /// The shifts tried are multiples of this (m).
    pub step_m: f64,
    /// Points of the cloud that must lie between the pads (the jaw closes on them).
    pub min_points: usize,
    /// How many of a many-seed plan's grasps are tried, the kept seed's first and then the
    /// others in their rank, until one centres on the cloud and has a collision-free approach
    /// (1: the kept seed's only, else it is moved clear as `ngdf_cleared` moves it).
    pub candidates: usize,
    /// The pads' friction cone (deg). When set, the cloud where each pad first meets it (the
    /// points between the pads within [`CONTACT_BAND_M`] of the farthest out on its side; their
    /// normals by PCA of [`NORMAL_NEIGHBOURS`] neighbours, averaged) must not push the object out
    /// of an evenly squeezing jaw by more than the sine of this angle per unit of squeeze: a jaw
    /// that meets a convex body off its widest part wedges it out instead of holding it (the
    /// antipodal condition of a parallel-jaw grasp; a thin wall, whose faces are opposed, always
    /// passes). `None`: not checked (every committed result before 2026-12-25).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub contact_cone_deg: Option<f64>,
    /// Turns of the grasps about their approach axes, in steps of this (deg). When set and none
    /// of the `candidates` centres as it stands, each is tried again turned by one step, then
    /// minus one, two, minus two, ... up to a quarter turn (a parallel jaw is the same half a
    /// turn on; [`Self::turns`]): a jaw across a body's wide side, or off a rim, can often close
    /// once turned. `None`: the grasps as they stand (every committed result before
    /// 2026-12-25's `realworld_turns`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub turn_step_deg: Option<f64>,
}

/// How far from the farthest-out point between the pads, across the jaw, a point still counts
/// as where that pad first meets the cloud (m): about the cameras' axial noise twice.
pub const CONTACT_BAND_M: f64 = 0.002;

/// Neighbours of a cloud point whose spread gives its normal (the detector's default).
pub const NORMAL_NEIGHBOURS: usize = 16;

impl Default for CentreOptions {
    fn default() -> Self {
        CentreOptions {
            margin_m: 0.0015,
            max_side_m: 0.02,
            max_depth_m: 0.02,
            step_m: 0.001,
            min_points: 10,
            candidates: 1,
            contact_cone_deg: None,
            turn_step_deg: None,
        }
    }
}

impl CentreOptions {
    /// Checks the settings; the error names the one at fault.
    pub fn check(&self) -> Result<()> {
        check_lengths(
            "centring",
            [("margin_m", self.margin_m), ("max_side_m", self.max_side_m), ("max_depth_m", self.max_depth_m)],
            self.step_m,
        )?;
        Error::count_within(
            "centring setting candidates",
            self.candidates as u64,
            (1, 1024),
            "a plan has at most that many seeds",
        )?;
        Error::count_within(
            "centring setting min_points",
            self.min_points as u64,
            (1, 100_000),
            "the recipe asks ten points between the pads",
        )?;
        if let Some(t) = self.turn_step_deg
            && !(1.0..=90.0).contains(&t)
        {
            return Err(Error::invalid(
                "centring setting turn_step_deg",
                format!("{t} deg is not in [1, 90]: a step of turns up to a quarter turn"),
            ));
        }
        match self.contact_cone_deg {
            Some(a) if !(a > 0.0 && a < 90.0) => Err(Error::invalid(
                "centring setting contact_cone_deg",
                format!("{a} deg is not in (0, 90): a friction cone's half-angle"),
            )),
            _ => Ok(()),
        }
    }

    /// The turns about the approach axis tried, in order (rad): none, then one step either way,
    /// two, ... up to a quarter turn ([`Self::turn_step_deg`]).
    pub fn turns(&self) -> Vec<f64> {
        let mut out = vec![0.0];
        if let Some(step) = self.turn_step_deg {
            for k in 1..=grid_steps(90.0, step) {
                let t = k as f64 * step;
                out.push(t.to_radians());
                if t < 90.0 - 1e-9 {
                    out.push(-t.to_radians());
                }
            }
        }
        out
    }
}

/// Whether `local` (hand frame) lies between the open pads: within the pads' faces across the
/// jaw's opening, where the closing fingers meet it.
pub fn between_pads(local: &Point3<f64>) -> bool {
    let pad = &OPEN_HAND[2];
    let inner = pad.centre_m[1] - pad.half_m[1];
    local.x.abs() <= pad.half_m[0]
        && local.y.abs() < inner
        && (local.z - pad.centre_m[2]).abs() <= pad.half_m[2]
}

/// A grasp moved onto a cloud.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Centred {
    /// The moved grasp (the cloud's frame).
    pub pose: Pose,
    /// Its shift along the hand's closing axis `y` (m).
    pub side_m: f64,
    /// Its shift along the approach axis `z` (m; negative: backed off).
    pub depth_m: f64,
    /// The cloud's points between the pads there.
    pub between: usize,
}

/// The smallest shift of the open hand at `grasp` (hand pose, in the frame of `cloud`) along its
/// closing and approach axes that leaves every point of `cloud` at least `margin_m` outside its
/// boxes AND at least `min_points` of them between the pads: a grasp that closes on what the
/// cameras saw, where [`clear_of_cloud`] asks only that the hand not cut into it (a field's grasp
/// a centimetre beside a cup is clear and closes on nothing). The grasp unchanged when it already
/// holds; `None` when no shift within the bounds does. Shifts are tried in order of their length
/// (ties: the smaller depth change first), on a grid of `step_m`. Refuses a non-finite grasp or
/// cloud point.
pub fn centre_on_cloud(grasp: &Pose, cloud: &[Point3<f64>], opts: &CentreOptions) -> Result<Option<Centred>> {
    opts.check()?;
    let shift = opts.max_side_m.hypot(opts.max_depth_m);
    let near = near_points(
        grasp,
        cloud,
        opts.margin_m,
        shift,
        ("grasp to centre on the cloud", "cloud to centre the grasp on"),
    )?;
    let sides = grid_steps(opts.max_side_m, opts.step_m);
    let depths = grid_steps(opts.max_depth_m, opts.step_m);
    // When the contacts are checked: the cloud's k-d tree, and each near point's normal (hand
    // frame), found the first time a shift puts the point where a pad meets the cloud.
    let cone = match opts.contact_cone_deg {
        Some(deg) => {
            normals::check_neighbours(cloud, NORMAL_NEIGHBOURS, "cloud to centre the grasp on")?;
            Some((deg.to_radians().sin(), normals::cloud_tree(cloud)))
        }
        None => None,
    };
    let to_hand = grasp.rotation.inverse();
    let mut normals: Vec<Option<Vector3<f64>>> = vec![None; near.len()];
    let mut pads: Vec<(f64, usize)> = Vec::new();
    let mut holds = |offset: &Vector3<f64>| {
        pads.clear();
        let clear = near.iter().enumerate().all(|(k, (_, l))| {
            let moved = l - offset;
            if between_pads(&moved) {
                pads.push((moved.y, k));
            }
            !open_hand_contains(&moved, opts.margin_m)
        });
        if !clear || pads.len() < opts.min_points {
            return None;
        }
        if let Some((max_push, tree)) = &cone {
            let mut normal = |k: usize| {
                *normals[k].get_or_insert_with(|| {
                    to_hand * normals::pca_normal(&cloud[near[k].0], cloud, tree, NORMAL_NEIGHBOURS)
                })
            };
            if !contacts_within_cone(&pads, &mut normal, *max_push) {
                return None;
            }
        }
        Some(pads.len())
    };
    Ok(first_shift(grasp, opts.step_m, sides, (depths, depths), &mut holds)
        .map(|(pose, offset, between)| Centred { pose, side_m: offset.y, depth_m: offset.z, between }))
}

/// Whether an even squeeze of the jaw holds what the pads meet first. Of the points between the
/// pads (`pads`: each one's coordinate across the jaw and its index `k`, whose hand-frame normal
/// is `normal(k)`), those within [`CONTACT_BAND_M`] of the farthest out on each side are where that
/// pad meets the cloud; their normals, each turned to face its pad and averaged, are the two
/// contacts' normals. Squeezed evenly, the object is pushed by their mean (per unit of squeeze):
/// nothing for opposed normals, `sin a` out of the jaw for a convex body the pads meet `a` off
/// its widest part. It holds when that push is at most `max_push` (the sine of the friction
/// cone's half-angle). A thin wall between the pads (a bowl's rim) pushes nothing whatever its
/// slope: its two faces' normals are opposed, and the pads meet it at its edges.
fn contacts_within_cone(
    pads: &[(f64, usize)],
    normal: &mut impl FnMut(usize) -> Vector3<f64>,
    max_push: f64,
) -> bool {
    let (lo, hi) =
        pads.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &(y, _)| (lo.min(y), hi.max(y)));
    let mut facing = |side: f64, edge: f64| {
        let sum: Vector3<f64> = pads
            .iter()
            .filter(|(y, _)| (y - edge).abs() <= CONTACT_BAND_M)
            .map(|&(_, k)| {
                let n = normal(k);
                n * (n.y.signum() * side)
            })
            .sum();
        sum.try_normalize(0.0)
    };
    match (facing(1.0, hi), facing(-1.0, lo)) {
        (Some(left), Some(right)) => 0.5 * (left + right).norm() <= max_push,
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};

    /// Points on a vertical cylinder of radius `r` about the z axis, 1 mm apart, |z| <= 0.1.
    fn cylinder(r: f64) -> Vec<Point3<f64>> {
        let n = (std::f64::consts::TAU * r / 0.001) as usize;
        (0..=200)
            .flat_map(|k| {
                (0..n).map(move |i| {
                    let a = std::f64::consts::TAU * i as f64 / n as f64;
                    Point3::new(r * a.cos(), r * a.sin(), -0.1 + 0.001 * k as f64)
                })
            })
            .collect()
    }

    /// A side grasp of the cylinder: approach along +x, fingers closing along y, the pads'
    /// centre `side` off the axis along y.
    fn side_grasp(side: f64) -> Pose {
        let r = nalgebra::Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_columns(&[
            -Vector3::z(),
            Vector3::y(),
            Vector3::x(),
        ]));
        Pose::from_parts(
            Translation3::new(-PAD_CENTRE_Z_M, side, 0.0),
            UnitQuaternion::from_rotation_matrix(&r),
        )
    }

    fn hits(pose: &Pose, cloud: &[Point3<f64>], margin: f64) -> bool {
        cloud.iter().any(|p| open_hand_contains(&pose.inverse_transform_point(p), margin))
    }

    #[test]
    fn a_finger_in_a_wide_cylinder_is_moved_to_clear_it_by_about_its_overlap() {
        // Radius 36.8 mm: the open pads' inner faces are at +-40 mm, 3.2 mm a side.
        let cloud = cylinder(0.0368);
        let grasp = side_grasp(0.004);
        assert!(hits(&grasp, &cloud, 0.0), "the test grasp must start with a pad in the cylinder");
        let c = clear_of_cloud(&grasp, &cloud, &ClearOptions::default()).unwrap().expect("a shift clears it");
        assert!(!hits(&c.pose, &cloud, 0.0015));
        // The shortest shift on the 0.5 mm grid into the band that clears by the 1.5 mm margin
        // (within 1.7 mm of the axis): 2.5 mm back towards it, none along the approach.
        assert_eq!(c.back_m, 0.0);
        assert!((c.side_m + 0.0025).abs() < 1e-12, "{}", c.side_m);
        assert!((c.pose.translation.vector.y - 0.0015).abs() < 1e-12);
        // Already clear: unchanged.
        let again = clear_of_cloud(&c.pose, &cloud, &ClearOptions::default()).unwrap().unwrap();
        assert_eq!((again.side_m, again.back_m), (0.0, 0.0));
        assert_eq!(again.pose, c.pose);
    }

    #[test]
    fn a_palm_in_the_cylinder_is_backed_off_and_a_cylinder_wider_than_the_hand_is_not_cleared() {
        let cloud = cylinder(0.02);
        // 30 mm too deep: the palm's face (58 mm up the approach) 4.85 mm into the cylinder.
        let deep =
            side_grasp(0.0) * Pose::from_parts(Translation3::new(0.0, 0.0, 0.03), UnitQuaternion::identity());
        assert!(hits(&deep, &cloud, 0.0));
        let c = clear_of_cloud(&deep, &cloud, &ClearOptions::default()).unwrap().unwrap();
        // 4.85 mm + the 1.5 mm margin, on the 0.5 mm grid; a sideways shift does not help.
        assert_eq!(c.side_m, 0.0);
        assert!((c.back_m - 0.0065).abs() < 1e-12, "{}", c.back_m);
        assert!(!hits(&c.pose, &cloud, 0.0015));
        // 81 mm across against the pads' 80 mm: no sideways shift clears it, nor a back-off
        // that leaves the pads about its widest part.
        let wide = cylinder(0.0405);
        let short = ClearOptions { max_back_m: 0.005, ..ClearOptions::default() };
        assert_eq!(clear_of_cloud(&side_grasp(0.0), &wide, &short).unwrap(), None);
    }

    fn between(pose: &Pose, cloud: &[Point3<f64>]) -> usize {
        cloud.iter().filter(|p| between_pads(&pose.inverse_transform_point(p))).count()
    }

    #[test]
    fn a_grasp_beside_a_cylinder_is_moved_onto_it_and_one_that_holds_it_stays() {
        // Radius 20 mm: the centred side grasp clears it and holds it...
        let cloud = cylinder(0.02);
        let opts = CentreOptions::default();
        let holds = side_grasp(0.0);
        assert!(!hits(&holds, &cloud, 0.0015) && between(&holds, &cloud) >= opts.min_points);
        let c = centre_on_cloud(&holds, &cloud, &opts).unwrap().expect("it holds already");
        assert_eq!((c.side_m, c.depth_m, c.pose), (0.0, 0.0, holds));
        // ... and 90 mm beside it nothing lies between the pads: clear, but closing on nothing.
        let beside = side_grasp(0.09);
        assert!(!hits(&beside, &cloud, 0.0) && between(&beside, &cloud) == 0);
        assert_eq!(clear_of_cloud(&beside, &cloud, &ClearOptions::default()).unwrap().unwrap().pose, beside);
        // 30 mm off, a pad cuts the cylinder; within reach of the shifts (20 mm) the nearest that
        // clears it and holds 10 points: about 12 mm back towards the axis, the pad's inner face
        // then 2 mm outside the cylinder.
        let near = side_grasp(0.03);
        assert!(hits(&near, &cloud, 0.0));
        let c = centre_on_cloud(&near, &cloud, &opts).unwrap().expect("a shift holds it");
        assert!(!hits(&c.pose, &cloud, opts.margin_m), "the moved hand cuts the cylinder");
        assert!(c.between >= opts.min_points && between(&c.pose, &cloud) == c.between);
        assert!((-0.013..=-0.011).contains(&c.side_m) && c.depth_m == 0.0, "{} {}", c.side_m, c.depth_m);
        // The far one is out of reach.
        assert_eq!(centre_on_cloud(&beside, &cloud, &opts).unwrap(), None);
        let bad = CentreOptions { min_points: 0, ..opts };
        let e = centre_on_cloud(&near, &cloud, &bad).unwrap_err().to_string();
        assert!(e.contains("min_points"), "{e}");
    }

    /// Points 1 mm apart on a cylinder of radius `r` along the hand's `x` axis (|x| <= 30 mm),
    /// its axis `ahead` beyond the pads' centres along the approach: the hand frame is the cloud's.
    fn bar_ahead(r: f64, ahead: f64) -> Vec<Point3<f64>> {
        let n = (std::f64::consts::TAU * r / 0.001) as usize;
        (0..=60)
            .flat_map(|k| {
                (0..n).map(move |i| {
                    let a = std::f64::consts::TAU * i as f64 / n as f64;
                    Point3::new(-0.03 + 0.001 * k as f64, r * a.cos(), PAD_CENTRE_Z_M + ahead + r * a.sin())
                })
            })
            .collect()
    }

    #[test]
    fn a_jaw_on_the_near_edge_of_a_bar_is_refused_by_the_friction_cone_and_moved_onto_its_widest_part_and_a_rim_passes()
     {
        // A 20 mm bar whose axis lies 25 mm beyond the pads' centres: the pads reach only its
        // near edge, where the surface faces the jaw 50-60 deg off the closing axis, both sides
        // tilted alike: a squeeze pushes it out of the jaw.
        let cloud = bar_ahead(0.02, 0.025);
        let grasp = Pose::identity();
        assert!(!hits(&grasp, &cloud, 0.0015) && between(&grasp, &cloud) >= 10);
        let fixed = CentreOptions { max_side_m: 0.0, max_depth_m: 0.0, ..CentreOptions::default() };
        // Without the cone the edge is taken as it is...
        let c = centre_on_cloud(&grasp, &cloud, &fixed).unwrap().expect("clear, points between the pads");
        assert_eq!(c.pose, grasp);
        // ... with it, refused ...
        let cone = CentreOptions { contact_cone_deg: Some(20.0), ..fixed };
        assert_eq!(centre_on_cloud(&grasp, &cloud, &cone).unwrap(), None);
        // ... and, free to move, the hand goes forward until the pads' band holds the bar's
        // widest part within 20 deg (its centre within 20 sin 20 = 6.8 mm of the band: at least
        // 25 - 9.25 - 6.8 = 9 mm forward), still clear of it.
        let free = CentreOptions { contact_cone_deg: Some(20.0), ..CentreOptions::default() };
        let c = centre_on_cloud(&grasp, &cloud, &free).unwrap().expect("a shift forward holds it");
        assert!(
            (0.0085..=0.016).contains(&c.depth_m) && c.side_m.abs() < 1e-12,
            "{} {}",
            c.depth_m,
            c.side_m
        );
        assert!(!hits(&c.pose, &cloud, free.margin_m));
        // A wall 4 mm thick leaning 40 deg across the jaw (a bowl's rim): each face is steeper
        // than the cone, but the faces are opposed, so an even squeeze pushes it nowhere.
        let (c40, s40) = (40f64.to_radians().cos(), 40f64.to_radians().sin());
        let wall: Vec<Point3<f64>> = (0..=40)
            .flat_map(|i| (0..=30).flat_map(move |j| [-0.002, 0.002].map(move |t| (i, j, t))))
            .map(|(i, j, t)| {
                let (x, along) = (-0.02 + 0.001 * i as f64, -0.015 + 0.001 * j as f64);
                Point3::new(x, along * s40 + t * c40, PAD_CENTRE_Z_M + along * c40 - t * s40)
            })
            .collect();
        assert!(!hits(&grasp, &wall, 0.0015) && between(&grasp, &wall) >= 10);
        assert_eq!(centre_on_cloud(&grasp, &wall, &cone).unwrap().expect("the rim holds").pose, grasp);
        // A side grasp of an upright cylinder meets it square: the cone changes nothing there.
        let square = centre_on_cloud(&side_grasp(0.0), &cylinder(0.02), &free).unwrap().unwrap();
        assert_eq!(square.pose, side_grasp(0.0));
        // Bad settings and too small a cloud are refused by name.
        for a in [0.0, 90.0, f64::NAN] {
            let bad = CentreOptions { contact_cone_deg: Some(a), ..fixed };
            let e = centre_on_cloud(&grasp, &cloud, &bad).unwrap_err().to_string();
            assert!(e.contains("contact_cone_deg"), "{e}");
        }
        let e = centre_on_cloud(&grasp, &cloud[..5], &cone).unwrap_err().to_string();
        assert!(e.contains("fewer than the 16 neighbours"), "{e}");
    }

    #[test]
    fn a_jaw_across_a_boxs_wide_side_holds_it_once_turned_about_its_approach() {
        // A box 100 mm across the jaw (wider than its 80 mm opening), 40 mm the other way and
        // 60 mm along the approach, centred between the pads, its six faces seen: no shift
        // clears it ...
        let (hx, hy, hz) = (0.02, 0.05, 0.03);
        let mut cloud = Vec::new();
        for i in 0..=20 {
            for j in 0..=20 {
                let (u, v) = (i as f64 / 20.0 * 2.0 - 1.0, j as f64 / 20.0 * 2.0 - 1.0);
                let faces = [
                    (hx, u * hy, v * hz),
                    (-hx, u * hy, v * hz),
                    (u * hx, hy, v * hz),
                    (u * hx, -hy, v * hz),
                    (u * hx, v * hy, hz),
                    (u * hx, v * hy, -hz),
                ];
                for (x, y, z) in faces {
                    cloud.push(Point3::new(x, y, PAD_CENTRE_Z_M + z));
                }
            }
        }
        let opts = CentreOptions { turn_step_deg: Some(15.0), ..CentreOptions::default() };
        let turns = opts.turns();
        // 0, then 15, -15, ..., 75, -75, and 90 once (the jaw is the same half a turn on).
        assert_eq!(turns.len(), 12);
        assert!(
            turns[0] == 0.0
                && (turns[1] + turns[2]).abs() < 1e-12
                && (turns[11] - std::f64::consts::FRAC_PI_2).abs() < 1e-12
        );
        assert_eq!(CentreOptions::default().turns(), vec![0.0]);
        let turned = |t: f64| {
            Pose::from_parts(Translation3::identity(), UnitQuaternion::from_axis_angle(&Vector3::z_axis(), t))
        };
        assert_eq!(centre_on_cloud(&Pose::identity(), &cloud, &opts).unwrap(), None);
        // ... and the first turn that holds it (as the reach tries them) closes the jaw across a
        // narrow section: from 45 deg, where the jaw's plane cuts the box 2 x 20 / sin 45 = 57 mm
        // wide (at 30 deg, 80 mm).
        let first = turns
            .iter()
            .find(|&&t| centre_on_cloud(&turned(t), &cloud, &opts).unwrap().is_some())
            .expect("a turn holds it");
        assert!(first.abs() >= 40f64.to_radians() && first.abs() <= std::f64::consts::FRAC_PI_2, "{first}");
        for bad in [0.5, 91.0, f64::NAN] {
            let e = centre_on_cloud(
                &Pose::identity(),
                &cloud,
                &CentreOptions { turn_step_deg: Some(bad), ..opts },
            )
            .unwrap_err()
            .to_string();
            assert!(e.contains("turn_step_deg"), "{e}");
        }
    }

    #[test]
    fn bad_input_is_refused_with_its_name() {
        let mut cloud = cylinder(0.03);
        cloud[7].x = f64::NAN;
        let e = clear_of_cloud(&side_grasp(0.0), &cloud, &ClearOptions::default()).unwrap_err().to_string();
        assert!(e.contains("point 7") && e.contains("not finite"), "{e}");
        let bad = ClearOptions { step_m: 0.0, ..ClearOptions::default() };
        let e = clear_of_cloud(&side_grasp(0.0), &cylinder(0.03), &bad).unwrap_err().to_string();
        assert!(e.contains("step_m"), "{e}");
    }
}
