//! The real-system protocol's scene: a table in front of the Panda, an object dropped on it from
//! a seeded random orientation and settled by MuJoCo (gravity on) into a stable pose.
//!
//! The robot's base stays where Table II has it (the world origin); the table's top is 0.4 m
//! above it, so the objects rest where Table II's floated (0.5, 0, 0.5), and the table spans
//! x 0.25..0.85 m, y -0.35..0.35 m: in front of the arm, clear of its base. An object that rolls
//! off or never comes to rest is reported and drawn again, never scored.

use mujoco_rs::prelude::MjData;
use nalgebra::{Point3, Translation3, UnitQuaternion, Vector3};
use rand::Rng;
use serde::{Deserialize, Serialize};

use super::arm::body_pose;
use super::scene::{ObjKind, Scene};
use crate::geometry::Pose;
use crate::geometry::random::uniform_rotation;
use crate::objects::asset::ObjectAsset;
use crate::{Error, Result};

/// The table: a box whose top is level at `top_z_m`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TableSpec {
    /// The top's centre, x and y (robot base frame, m).
    pub centre_m: [f64; 2],
    /// Height of the top (m).
    pub top_z_m: f64,
    /// Half the top's extent along x and y (m).
    pub half_extent_m: [f64; 2],
    /// Thickness of the top (m).
    pub thickness_m: f64,
    /// Sliding friction of the top (wood on plastic or ceramic).
    pub friction: f64,
}

impl Default for TableSpec {
    fn default() -> Self {
        TableSpec {
            centre_m: [0.55, 0.0],
            top_z_m: 0.4,
            half_extent_m: [0.3, 0.35],
            thickness_m: 0.04,
            friction: 0.6,
        }
    }
}

impl TableSpec {
    /// Checks the table for sense; the error names the setting.
    pub fn check(&self) -> Result<()> {
        let bad = |name: &str, why: String| Err(Error::invalid(format!("table setting {name}"), why));
        if !self.centre_m.iter().chain([&self.top_z_m]).all(|v| v.is_finite() && v.abs() <= 5.0) {
            return bad(
                "centre_m/top_z_m",
                format!("{:?}, {} m is not within 5 m of the robot", self.centre_m, self.top_z_m),
            );
        }
        for v in self.half_extent_m {
            Error::within("table setting half_extent_m", v, (0.05, 2.0), "m", "a table top's half size")?;
        }
        Error::within(
            "table setting thickness_m",
            self.thickness_m,
            (0.005, 0.5),
            "m",
            "a table top's thickness",
        )?;
        Error::within("table setting friction", self.friction, (0.05, 2.0), "", "a real surface's range")
    }

    /// The top as a box: its half sizes and its centre's pose (robot base frame).
    pub fn as_box(&self) -> ([f64; 3], Pose) {
        let h = 0.5 * self.thickness_m;
        (
            [self.half_extent_m[0], self.half_extent_m[1], h],
            Pose::translation(self.centre_m[0], self.centre_m[1], self.top_z_m - h),
        )
    }

    /// The table's `<geom>` (it collides with the arm and with objects).
    pub fn mjcf_geom(&self) -> String {
        let (half, pose) = self.as_box();
        let p = pose.translation.vector;
        format!(
            "<geom name=\"table\" type=\"box\" pos=\"{} {} {}\" size=\"{} {} {}\" contype=\"3\" conaffinity=\"3\" \
             condim=\"4\" friction=\"{} 0.005 0.0001\" rgba=\"0.6 0.5 0.4 1\"/>",
            p.x, p.y, p.z, half[0], half[1], half[2], self.friction
        )
    }

    /// Whether `p` (x, y) is over the top.
    pub fn over_top(&self, p: &Point3<f64>) -> bool {
        (p.x - self.centre_m[0]).abs() <= self.half_extent_m[0]
            && (p.y - self.centre_m[1]).abs() <= self.half_extent_m[1]
    }
}

/// How objects are placed: where on the table, and when a drop counts as settled.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlacementOptions {
    /// The region the object's centroid is dropped over: lower corner (x, y; m).
    pub region_min_m: [f64; 2],
    /// ... and upper corner (the part of the table the arm reaches from above and the side).
    pub region_max_m: [f64; 2],
    /// Gap between the object's lowest point and the table when it is let go (m).
    pub drop_gap_m: f64,
    /// A drop not at rest by this time never settled (s).
    pub max_settle_s: f64,
    /// At rest: every point of the object slower than this (m/s) ...
    pub rest_speed_m_s: f64,
    /// ... for this long (s).
    pub rest_hold_s: f64,
    /// Draws for one trial before the object is reported as unable to stand.
    pub max_draws: usize,
    /// The simulation step (s).
    pub timestep_s: f64,
}

impl Default for PlacementOptions {
    fn default() -> Self {
        PlacementOptions {
            region_min_m: [0.45, -0.12],
            region_max_m: [0.6, 0.12],
            drop_gap_m: 0.01,
            max_settle_s: 4.0,
            rest_speed_m_s: 0.002,
            rest_hold_s: 0.25,
            max_draws: 8,
            timestep_s: 0.002,
        }
    }
}

impl PlacementOptions {
    /// Checks every setting for sense; the error names it.
    pub fn check(&self, table: &TableSpec) -> Result<()> {
        let bad = |name: &str, why: String| Err(Error::invalid(format!("placement setting {name}"), why));
        for k in 0..2 {
            let (lo, hi) = (self.region_min_m[k], self.region_max_m[k]);
            if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                return bad("region", format!("axis {k}: {lo}..{hi} m is not a range"));
            }
            for v in [lo, hi] {
                let p = if k == 0 {
                    Point3::new(v, table.centre_m[1], 0.0)
                } else {
                    Point3::new(table.centre_m[0], v, 0.0)
                };
                if !table.over_top(&p) {
                    return bad("region", format!("axis {k}: {v} m is off the table"));
                }
            }
        }
        for (name, v, range, unit, sense) in [
            ("drop_gap_m", self.drop_gap_m, (0.0, 0.5), "m", "the gap an object is dropped from"),
            ("max_settle_s", self.max_settle_s, (0.1, 60.0), "s", "an object settles in about a second"),
            ("rest_speed_m_s", self.rest_speed_m_s, (1e-5, 1.0), "m/s", "the speed taken as at rest"),
            ("rest_hold_s", self.rest_hold_s, (0.0, 10.0), "s", "how long it must stay at rest"),
            ("timestep_s", self.timestep_s, (1e-4, 0.01), "s", "MuJoCo's stable time steps"),
        ] {
            Error::within(format!("placement setting {name}"), v, range, unit, sense)?;
        }
        if !(1..=100).contains(&self.max_draws) {
            return bad("max_draws", format!("{} is not in 1..=100", self.max_draws));
        }
        Ok(())
    }
}

/// How an object rests: by the angle between its own up (+z of the object frame, the way a
/// bottle, bowl or mug stands) and the world's.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StableClass {
    /// Within 30 deg of standing.
    Upright,
    /// Lying on its side.
    Sideways,
    /// Within 30 deg of upside down.
    UpsideDown,
}

impl StableClass {
    /// Every class.
    pub const ALL: [StableClass; 3] = [StableClass::Upright, StableClass::Sideways, StableClass::UpsideDown];

    /// The class of an object at `pose` (object frame to world).
    pub fn of(pose: &Pose) -> Self {
        let up = pose.rotation * Vector3::z();
        if up.z >= 30f64.to_radians().cos() {
            StableClass::Upright
        } else if up.z <= -(30f64.to_radians().cos()) {
            StableClass::UpsideDown
        } else {
            StableClass::Sideways
        }
    }

    /// An orientation of an object placed in this class, from two uniform draws in [0, 1): a
    /// turn about the vertical and (lying on its side) a roll about its own axis first.
    pub fn placement(self, yaw_u: f64, roll_u: f64) -> UnitQuaternion<f64> {
        let tau = std::f64::consts::TAU;
        let yaw = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw_u * tau);
        match self {
            StableClass::Upright => yaw,
            StableClass::UpsideDown => {
                yaw * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
            }
            StableClass::Sideways => {
                yaw * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2)
                    * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), roll_u * tau)
            }
        }
    }

    /// Its name in tables.
    pub fn label(self) -> &'static str {
        match self {
            StableClass::Upright => "upright",
            StableClass::Sideways => "sideways",
            StableClass::UpsideDown => "upside_down",
        }
    }
}

/// Why one drop gave no stable pose.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DropFailure {
    /// It came to rest, or fell, off the table's top.
    RolledOff,
    /// It was still moving at the time limit.
    NeverSettled,
    /// It came to rest in another class of pose than the one it was placed in.
    OtherPose,
}

/// A settled object.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StablePose {
    /// Object frame to world, at rest.
    pub pose: Pose,
    /// Its class.
    pub class: StableClass,
    /// Simulated time to rest (s).
    pub settle_s: f64,
    /// Drops before this one that failed, and why the last did.
    pub failed_draws: usize,
    /// Why the last failed drop failed.
    pub last_failure: Option<DropFailure>,
}

/// The table and one object, gravity on: the scene in which objects settle.
pub struct TableScene {
    scene: Scene,
    object_body: usize,
    table: TableSpec,
    lowest: Vec<Point3<f64>>,
    centroid: Point3<f64>,
}

/// The MJCF of `table` with `asset` (free) at `pose`, gravity on, stepped at `timestep_s`.
pub fn table_scene_xml(
    asset: &ObjectAsset,
    table: &TableSpec,
    pose: &Pose,
    timestep_s: f64,
) -> Result<String> {
    let (asset_xml, body_xml) = asset.to_mjcf(pose)?;
    Ok(format!(
        "<mujoco model=\"table scene\">\n<option timestep=\"{timestep_s}\" gravity=\"0 0 -9.81\"/>\n{asset_xml}\n\
         <worldbody>\n{}\n{body_xml}\n</worldbody>\n</mujoco>",
        table.mjcf_geom()
    ))
}

impl TableScene {
    /// The table with `asset` on it (placed anew by each drop).
    pub fn new(asset: &ObjectAsset, table: &TableSpec, opts: &PlacementOptions) -> Result<Self> {
        table.check()?;
        opts.check(table)?;
        let xml = table_scene_xml(asset, table, &Pose::identity(), opts.timestep_s)?;
        let scene = Scene::from_xml_str(&xml, &format!("table scene of object {}", asset.manifest.name))?;
        let object_body = scene.id(ObjKind::Body, &asset.manifest.name)?;
        // The hull's vertices stand for the object when finding its lowest point.
        let lowest = asset.parts.iter().flat_map(|p| p.vertices.iter().copied()).collect();
        let centroid = Point3::from(asset.manifest.centroid_m);
        Ok(TableScene { scene, object_body, table: *table, lowest, centroid })
    }

    /// Drops the object with its centroid over a seeded point of the region, turned by a seeded
    /// rotation, until it rests; draws again (up to `max_draws`) when it rolls off or never
    /// settles. With `classes` (the paper's protocol: each object in one of its graspable pose
    /// configurations), each draw picks one of them, places the object in it at a seeded turn
    /// about the vertical ([`StableClass::placement`]), and a drop that rests in another class is
    /// drawn again too; empty `classes`: a uniform random orientation, any class. `Ok(Err(..))`:
    /// no draw stood (the last reason and the draws).
    pub fn settle<R: Rng + ?Sized>(
        &self,
        asset: &ObjectAsset,
        opts: &PlacementOptions,
        classes: &[StableClass],
        rng: &mut R,
    ) -> Result<std::result::Result<StablePose, (DropFailure, usize)>> {
        let mut last = None;
        for draw in 0..opts.max_draws {
            let wanted = (!classes.is_empty()).then(|| classes[rng.random_range(0..classes.len())]);
            let rotation = match wanted {
                Some(class) => class.placement(rng.random::<f64>(), rng.random::<f64>()),
                None => uniform_rotation(rng),
            };
            let x = rng.random_range(opts.region_min_m[0]..=opts.region_max_m[0]);
            let y = rng.random_range(opts.region_min_m[1]..=opts.region_max_m[1]);
            let start = self.drop_pose(asset, &rotation, x, y, opts.drop_gap_m);
            match self.let_go(&start, opts)? {
                Ok((pose, _)) if wanted.is_some_and(|w| w != StableClass::of(&pose)) => {
                    last = Some(DropFailure::OtherPose)
                }
                Ok((pose, settle_s)) => {
                    return Ok(Ok(StablePose {
                        pose,
                        class: StableClass::of(&pose),
                        settle_s,
                        failed_draws: draw,
                        last_failure: last,
                    }));
                }
                Err(why) => last = Some(why),
            }
        }
        Ok(Err((last.unwrap_or(DropFailure::NeverSettled), opts.max_draws)))
    }

    /// The object turned by `rotation` about its centroid, the centroid over (x, y), its lowest
    /// hull point `gap_m` above the table.
    pub fn drop_pose(
        &self,
        asset: &ObjectAsset,
        rotation: &UnitQuaternion<f64>,
        x: f64,
        y: f64,
        gap_m: f64,
    ) -> Pose {
        let c = Vector3::from(asset.manifest.centroid_m);
        let turned = Pose::from_parts(Translation3::from(Vector3::new(x, y, 0.0)), *rotation)
            * Pose::from_parts(Translation3::from(-c), UnitQuaternion::identity());
        let low = self.lowest.iter().map(|p| (turned * p).z).fold(f64::INFINITY, f64::min);
        Pose::translation(0.0, 0.0, self.table.top_z_m + gap_m - low) * turned
    }

    /// Lets the object go at `start` and steps until it rests, falls off or runs out of time.
    pub fn let_go(
        &self,
        start: &Pose,
        opts: &PlacementOptions,
    ) -> Result<std::result::Result<(Pose, f64), DropFailure>> {
        let mut data = self.scene.make_data();
        set_free_pose(&mut data, start);
        let dt = self.scene.timestep();
        let steps = (opts.max_settle_s / dt).ceil() as usize;
        let hold = (opts.rest_hold_s / dt).ceil().max(1.0) as usize;
        let mut still = 0usize;
        for s in 1..=steps {
            data.step();
            let q = data.qpos();
            if !q.iter().all(|v| v.is_finite()) {
                return Err(Error::numerical("table scene", "the simulation state became non-finite"));
            }
            let pose = body_pose(&data, self.object_body);
            if pose.translation.z < self.table.top_z_m - 0.05 {
                return Ok(Err(DropFailure::RolledOff));
            }
            // The fastest point of the hull: linear speed plus angular speed times its reach.
            let v = data.qvel();
            let (lin, ang) = (Vector3::new(v[0], v[1], v[2]).norm(), Vector3::new(v[3], v[4], v[5]).norm());
            if lin + ang * 0.15 < opts.rest_speed_m_s {
                still += 1;
            } else {
                still = 0;
            }
            if still >= hold {
                let centre = pose * self.centroid;
                if !self.table.over_top(&centre) {
                    return Ok(Err(DropFailure::RolledOff));
                }
                return Ok(Ok((pose, s as f64 * dt)));
            }
        }
        Ok(Err(DropFailure::NeverSettled))
    }
}

/// Sets the pose of the scene's one free joint (its first seven positions) and zeroes velocities.
fn set_free_pose(data: &mut MjData<&mujoco_rs::prelude::MjModel>, pose: &Pose) {
    let (p, q) = crate::geometry::pose::to_pos_quat_wxyz(pose);
    let qpos = data.qpos_mut();
    qpos[..3].copy_from_slice(&p);
    qpos[3..7].copy_from_slice(&q);
    data.qvel_mut().fill(0.0);
    data.forward();
}
