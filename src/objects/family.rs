//! Procedural shape families: bottles (round and flat), bowls, mugs and cups, each drawn from a
//! seed.
//!
//! Object frame: base on z = 0, axis of revolution on z, a mug's handle towards +x, a flat
//! bottle's wide side along x. Every member is defined by an analytic signed distance (negative
//! inside) and meshed by [`super::mesher`]; the parameter ranges keep a graspable feature (a
//! bottle's body across its thin side, a bowl's wall or rim, a mug's wall or handle) narrower
//! than the Panda's 0.08 m jaw.

use rand::Rng;
use serde::{Deserialize, Serialize};

use super::shape_sdf::{Revolved, torus_xz};

/// The families the toolkit makes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Family {
    /// A solid bottle: body, shoulder, neck.
    Bottle,
    /// An open bowl with a floor, slanted walls and a rim lip.
    Bowl,
    /// An open cylindrical mug with a floor and a ring handle (a real hole).
    Mug,
    /// A bottle of the bottle category whose cross-section is an ellipse, wider along x than
    /// along y (detergent, shampoo, sauce and cleaner bottles): the round family's profile
    /// stretched along x by [`BottleParams::flat`], 1.2-1.8, so the wide side (up to 0.12 m) is
    /// too wide for the jaw and only the thin side (0.044-0.068 m) can be grasped.
    #[serde(rename = "flat_bottle")]
    FlatBottle,
    /// A cup of the mug category: the mug's open cylinder with no handle (tumblers, stacking
    /// and paper cups), 0.056-0.09 m across, so a narrow one can be grasped across its body and
    /// every one by its wall.
    Cup,
}

impl Family {
    /// All families, in a fixed order.
    pub const ALL: [Family; 5] = [Family::Bottle, Family::Bowl, Family::Mug, Family::FlatBottle, Family::Cup];

    /// The family's name as written in files.
    pub fn name(self) -> &'static str {
        match self {
            Family::Bottle => "bottle",
            Family::Bowl => "bowl",
            Family::Mug => "mug",
            Family::FlatBottle => "flat_bottle",
            Family::Cup => "cup",
        }
    }

    /// The category whose field grasps its members: a flat bottle is a bottle, a cup a mug;
    /// every other family is its own.
    pub fn category(self) -> Family {
        match self {
            Family::FlatBottle => Family::Bottle,
            Family::Cup => Family::Mug,
            f => f,
        }
    }

    /// Draws a member's parameters from `seed`.
    pub fn sample(self, seed: u64) -> ShapeParams {
        // The family is mixed into the stream so bottle 7 and mug 7 are unrelated draws.
        let mut rng = crate::geometry::random::stream_rng(
            seed,
            crate::geometry::random::Stream::Shape { family: self as u64 },
        );
        match self {
            Family::Bottle => ShapeParams::Bottle(BottleParams {
                body_radius_m: rng.random_range(0.025..0.038),
                body_height_m: rng.random_range(0.12..0.20),
                shoulder_height_m: rng.random_range(0.02..0.05),
                neck_radius_m: rng.random_range(0.010..0.016),
                neck_height_m: rng.random_range(0.02..0.05),
                flat: 1.0,
            }),
            Family::FlatBottle => ShapeParams::Bottle(BottleParams {
                body_radius_m: rng.random_range(0.022..0.034),
                body_height_m: rng.random_range(0.12..0.22),
                shoulder_height_m: rng.random_range(0.02..0.05),
                neck_radius_m: rng.random_range(0.010..0.015),
                neck_height_m: rng.random_range(0.02..0.05),
                flat: rng.random_range(1.2..1.8),
            }),
            Family::Bowl => ShapeParams::Bowl(BowlParams {
                rim_radius_m: rng.random_range(0.06..0.09),
                depth_m: rng.random_range(0.04..0.07),
                wall_m: rng.random_range(0.004..0.008),
                base_ratio: rng.random_range(0.45..0.65),
                floor_m: rng.random_range(0.005..0.010),
                rim_lip_m: rng.random_range(0.0..0.004),
            }),
            Family::Cup => ShapeParams::Mug(MugParams {
                radius_m: rng.random_range(0.028..0.045),
                height_m: rng.random_range(0.06..0.12),
                wall_m: rng.random_range(0.003..0.006),
                floor_m: rng.random_range(0.005..0.010),
                handle_major_m: 0.0,
                handle_tube_m: 0.0,
                handle_height_ratio: 0.0,
            }),
            Family::Mug => {
                let radius_m = rng.random_range(0.035..0.045);
                let height_m = rng.random_range(0.08..0.11);
                let wall_m = rng.random_range(0.004..0.007);
                let floor_m = rng.random_range(0.006..0.010);
                let handle_tube_m = rng.random_range(0.006..0.009);
                let handle_height_ratio = rng.random_range(0.45..0.55);
                // The ring stays 4 mm inside the cup's height at both ends.
                let zc = height_m * handle_height_ratio;
                let handle_major_m = rng
                    .random_range(0.022f64..0.032)
                    .min(zc - handle_tube_m - 0.004)
                    .min(height_m - zc - handle_tube_m - 0.004);
                ShapeParams::Mug(MugParams {
                    radius_m,
                    height_m,
                    wall_m,
                    floor_m,
                    handle_major_m,
                    handle_tube_m,
                    handle_height_ratio,
                })
            }
        }
    }
}

impl std::fmt::Display for Family {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A bottle's dimensions (m).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BottleParams {
    /// Radius of the body.
    pub body_radius_m: f64,
    /// Height of the straight body.
    pub body_height_m: f64,
    /// Height of the shoulder, from body to neck.
    pub shoulder_height_m: f64,
    /// Radius of the neck.
    pub neck_radius_m: f64,
    /// Height of the neck.
    pub neck_height_m: f64,
    /// The cross-section's width along x over its width along y (the radii above are along y):
    /// 1 for a round bottle (absent in manifests that predate flat bottles, and never written
    /// for a round one, so their files are unchanged); over 1 for a [`Family::FlatBottle`].
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub flat: f64,
}

fn one() -> f64 {
    1.0
}

fn is_one(x: &f64) -> bool {
    *x == 1.0
}

/// A bowl's dimensions (m).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BowlParams {
    /// Outer radius at the rim.
    pub rim_radius_m: f64,
    /// Height from base to rim.
    pub depth_m: f64,
    /// Wall thickness.
    pub wall_m: f64,
    /// Outer radius of the base over the rim radius.
    pub base_ratio: f64,
    /// Floor thickness.
    pub floor_m: f64,
    /// Extra wall thickness of the lip over the top 8 mm.
    pub rim_lip_m: f64,
}

/// A mug's dimensions (m).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MugParams {
    /// Outer radius of the cup.
    pub radius_m: f64,
    /// Height of the cup.
    pub height_m: f64,
    /// Wall thickness.
    pub wall_m: f64,
    /// Floor thickness.
    pub floor_m: f64,
    /// Handle ring's major radius (centre of the tube).
    pub handle_major_m: f64,
    /// Handle tube's radius.
    pub handle_tube_m: f64,
    /// Height of the handle's centre over the cup's height.
    pub handle_height_ratio: f64,
}

impl MugParams {
    /// Whether it has a handle: a cup's tube is zero.
    pub fn has_handle(&self) -> bool {
        self.handle_tube_m > 0.0
    }
}

/// The parameters of one family member.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "family", rename_all = "lowercase")]
pub enum ShapeParams {
    /// A bottle.
    Bottle(BottleParams),
    /// A bowl.
    Bowl(BowlParams),
    /// A mug.
    Mug(MugParams),
}

/// A graspable feature of a shape and its width across the jaw (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Feature {
    /// What it is ("body", "wall", "rim", "handle").
    pub name: &'static str,
    /// Its width, which must be under the 0.08 m jaw to be graspable.
    pub width_m: f64,
}

impl ShapeParams {
    /// The family.
    pub fn family(&self) -> Family {
        match self {
            ShapeParams::Bottle(b) if b.flat != 1.0 => Family::FlatBottle,
            ShapeParams::Bottle(_) => Family::Bottle,
            ShapeParams::Bowl(_) => Family::Bowl,
            ShapeParams::Mug(m) if !m.has_handle() => Family::Cup,
            ShapeParams::Mug(_) => Family::Mug,
        }
    }

    /// The member as an analytic signed distance.
    pub fn sdf(&self) -> ShapeSdf {
        match *self {
            ShapeParams::Bottle(b) => {
                let mut half = vec![[0.0, 0.0], [b.body_radius_m, 0.0], [b.body_radius_m, b.body_height_m]];
                // A smooth (cosine) shoulder from the body to the neck.
                let n = 8;
                for i in 1..=n {
                    let s = i as f64 / n as f64;
                    let r = b.neck_radius_m
                        + (b.body_radius_m - b.neck_radius_m)
                            * 0.5
                            * (1.0 + (std::f64::consts::PI * s).cos());
                    half.push([r, b.body_height_m + s * b.shoulder_height_m]);
                }
                let top = b.body_height_m + b.shoulder_height_m + b.neck_height_m;
                half.push([b.neck_radius_m, top]);
                half.push([0.0, top]);
                ShapeSdf { body: Revolved::new(&trim_axis(&half)), handle: None, x_scale: b.flat }
            }
            ShapeParams::Bowl(w) => {
                let base = w.rim_radius_m * w.base_ratio;
                let n = 10;
                // Outer wall r(z) = base + (rim - base) (z / depth)^0.6, inner wall offset by the
                // wall (plus the lip near the top).
                let outer = |z: f64| base + (w.rim_radius_m - base) * (z / w.depth_m).powf(0.6);
                let lip_from = w.depth_m - 0.008;
                let inner =
                    |z: f64| outer(z) - w.wall_m - if z > lip_from + 5e-5 { w.rim_lip_m } else { 0.0 };
                let mut half = vec![[0.0, 0.0]];
                for i in 0..=n {
                    let z = w.depth_m * i as f64 / n as f64;
                    half.push([outer(z), z]);
                }
                // The inner wall, top down; the lip makes a step at `lip_from`.
                let mut zs: Vec<f64> =
                    (0..=n).map(|i| w.floor_m + (w.depth_m - w.floor_m) * i as f64 / n as f64).collect();
                if w.rim_lip_m > 0.0 {
                    zs.extend([lip_from, lip_from + 1e-4]);
                    zs.sort_by(f64::total_cmp);
                    zs.dedup();
                }
                half.extend(zs.iter().rev().map(|&z| [inner(z), z]));
                half.push([0.0, w.floor_m]);
                ShapeSdf { body: Revolved::new(&trim_axis(&half)), handle: None, x_scale: 1.0 }
            }
            ShapeParams::Mug(m) => {
                let half = vec![
                    [0.0, 0.0],
                    [m.radius_m, 0.0],
                    [m.radius_m, m.height_m],
                    [m.radius_m - m.wall_m, m.height_m],
                    [m.radius_m - m.wall_m, m.floor_m],
                    [0.0, m.floor_m],
                ];
                let (a, b) = (m.handle_major_m, m.handle_tube_m);
                // Ring centre so that the hole's inner edge stands 0.5 tube radii clear of the
                // cup while the ring's outer side sinks 1.5 tube radii into the wall.
                let cx = m.radius_m + a - 0.5 * b;
                let handle = m.has_handle().then_some(Handle {
                    centre: [cx, 0.0, m.height_m * m.handle_height_ratio],
                    major: a,
                    tube: b,
                    clip_x: m.radius_m - 0.5 * m.wall_m,
                });
                ShapeSdf { body: Revolved::new(&trim_axis(&half)), handle, x_scale: 1.0 }
            }
        }
    }

    /// The extent of the member's bounding box (m): (min corner, max corner).
    pub fn bounds(&self) -> ([f64; 3], [f64; 3]) {
        match *self {
            ShapeParams::Bottle(b) => {
                let (r, rx) = (b.body_radius_m, b.body_radius_m * b.flat);
                ([-rx, -r, 0.0], [rx, r, b.body_height_m + b.shoulder_height_m + b.neck_height_m])
            }
            ShapeParams::Bowl(w) => {
                let r = w.rim_radius_m;
                ([-r, -r, 0.0], [r, r, w.depth_m])
            }
            ShapeParams::Mug(m) => {
                let r = m.radius_m;
                let reach =
                    if m.has_handle() { r + 2.0 * m.handle_major_m + 0.5 * m.handle_tube_m } else { r };
                ([-r, -r, 0.0], [reach, r, m.height_m])
            }
        }
    }

    /// The graspable features and their widths across the jaw.
    pub fn features(&self) -> Vec<Feature> {
        match *self {
            ShapeParams::Bottle(b) => vec![
                Feature { name: "body", width_m: 2.0 * b.body_radius_m },
                Feature { name: "neck", width_m: 2.0 * b.neck_radius_m },
            ],
            ShapeParams::Bowl(w) => vec![
                Feature { name: "wall", width_m: w.wall_m },
                Feature { name: "rim", width_m: w.wall_m + w.rim_lip_m },
            ],
            ShapeParams::Mug(m) if !m.has_handle() => {
                let mut f = vec![Feature { name: "wall", width_m: m.wall_m }];
                if 2.0 * m.radius_m < 0.08 {
                    f.push(Feature { name: "body", width_m: 2.0 * m.radius_m });
                }
                f
            }
            ShapeParams::Mug(m) => vec![
                Feature { name: "wall", width_m: m.wall_m },
                Feature { name: "handle", width_m: 2.0 * m.handle_tube_m },
            ],
        }
    }
}

/// Drops a duplicated axis point, so the mirrored section has no zero-length edge.
fn trim_axis(half: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut v: Vec<[f64; 2]> = half.iter().copied().filter(|p| p[0] > 0.0).collect();
    v.dedup();
    v
}

/// A ring handle: a torus in the x-z plane, clipped to x >= `clip_x` so it stays out of the
/// cup's cavity.
#[derive(Debug, Clone, Copy)]
pub struct Handle {
    /// Centre of the ring (m).
    pub centre: [f64; 3],
    /// Major radius (m).
    pub major: f64,
    /// Tube radius (m).
    pub tube: f64,
    /// Only x >= this belongs to the handle (m).
    pub clip_x: f64,
}

/// The signed distance of a family member: a solid of revolution and, for mugs, a handle.
#[derive(Debug, Clone)]
pub struct ShapeSdf {
    body: Revolved,
    /// The mug's handle.
    pub handle: Option<Handle>,
    /// The body's stretch along x (a flat bottle's [`BottleParams::flat`]; 1 otherwise).
    x_scale: f64,
}

impl ShapeSdf {
    /// Signed distance at `p` (m): exact for the body alone; near the handle a close bound
    /// (the handle's clip and fillet make it inexact, never of the wrong sign far from the
    /// surface).
    ///
    /// A flat bottle's is the round profile's distance at x / `flat`: of the right sign and
    /// zero on the surface, and never more than the true distance (the map shrinks lengths),
    /// which is what the mesher and the clearance tests need of it.
    pub fn distance(&self, p: [f64; 3]) -> f64 {
        // x / 1 is x exactly, so a round shape's distance keeps its bits.
        let body = self.body.distance([p[0] / self.x_scale, p[1], p[2]]);
        match &self.handle {
            None => body,
            Some(h) => {
                let ring = torus_xz(p, h.centre, h.major, h.tube).max(h.clip_x - p[0]);
                // A 4 mm fillet where the handle meets the cup (polynomial smooth minimum):
                // real handles have one, and the sharp crease of a plain minimum made surface
                // nets emit non-manifold edges there.
                const K: f64 = 0.004;
                let t = (K - (body - ring).abs()).max(0.0) / K;
                body.min(ring) - t * t * K / 4.0
            }
        }
    }
}
