//! The obstacle cost of CHOMP (docs/planner.md 5.3): spheres on the arm's links against the
//! object's signed distance grid, the CHOMP potential, and the arc-length weighted functional
//! gradient (OMG's form), keeping the `top_k` largest potentials.
//!
//! Spheres stand in for the original's 15 random surface points per link: the same role (the
//! arm's body in the workspace), a smooth distance (`SDF(centre) - radius`), and fewer lookups.

use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};

use crate::geometry::Pose;
use crate::kinematics::JointAxis;
use crate::objects::sdf_grid::SdfGrid;
use crate::robot::{ARM_DOF, ArmConfig, Sphere};

/// The curvature term of the functional gradient.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Curvature {
    /// `c P x'' / |x'|^2`, as OMG-Planner computes it (the original's).
    #[default]
    Omg,
    /// `c P x'' / |x'|`, as CHOMP (Zucker et al. 2013, eq. 4.14) writes it.
    Chomp,
}

/// Settings of the obstacle term.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ObstacleOptions {
    /// The potential's reach (m): no cost beyond this distance.
    pub epsilon_m: f64,
    /// Distances inside the object count this many times (the original scaled its grid's
    /// negative values by 5).
    pub penalize_inside: f64,
    /// Only the largest this many (sphere, waypoint) potentials enter the gradient.
    pub top_k: usize,
    /// A sphere closer than this to the object is a collision (m).
    pub clearance_m: f64,
    /// The curvature term's form.
    pub curvature: Curvature,
    /// Skip the grid for spheres whose centre is farther from the object's bounding sphere than
    /// the potential's reach (they have no cost and no collision); the same result, faster.
    pub cull: bool,
    /// Whether the finger spheres enter the cost and the gradient (the original: no,
    /// `consider_finger: False`, so its fingers could sweep through the object).
    pub finger_cost: bool,
}

impl Default for ObstacleOptions {
    fn default() -> Self {
        ObstacleOptions {
            epsilon_m: 0.2,
            penalize_inside: 5.0,
            top_k: 1000,
            clearance_m: 0.01,
            curvature: Curvature::Omg,
            cull: true,
            finger_cost: false,
        }
    }
}

/// A sphere (object frame: centre, radius) holding every sample of `grid` within a cell of the
/// surface; an infinite one when the grid holds no surface (nothing is then culled). One pass
/// over the grid.
pub fn surface_bound(grid: &SdfGrid) -> (Point3<f64>, f64) {
    let (mut lo, mut hi) = (Point3::from([f64::INFINITY; 3]), Point3::from([f64::NEG_INFINITY; 3]));
    let cell_m = grid.lattice.cell_m;
    for (i, v) in grid.values.iter().enumerate() {
        if (*v as f64) <= cell_m {
            let p = grid.lattice.node_at(i);
            lo = lo.inf(&p);
            hi = hi.sup(&p);
        }
    }
    if lo.x.is_finite() {
        (nalgebra::center(&lo, &hi), 0.5 * (hi - lo).norm() + cell_m)
    } else {
        (grid.lattice.origin, f64::INFINITY)
    }
}

/// The object as the planner sees it: its signed distance grid (object frame) at a pose.
#[derive(Debug, Clone)]
pub struct ObjectSdf<'a> {
    /// The grid, in the object's frame.
    pub grid: &'a SdfGrid,
    /// Object frame to world.
    pub pose: Pose,
    /// A sphere around the object's surface (world frame): centre and radius.
    bound: (Point3<f64>, f64),
}

impl<'a> ObjectSdf<'a> {
    /// The grid `grid` (object frame) placed at `pose`, with its [`surface_bound`] for culling.
    pub fn new(grid: &'a SdfGrid, pose: Pose) -> Self {
        Self::with_bound(grid, pose, surface_bound(grid))
    }

    /// The grid placed at `pose` with a bound already found by [`surface_bound`] (object frame):
    /// for callers that place one grid many times.
    pub fn with_bound(grid: &'a SdfGrid, pose: Pose, bound: (Point3<f64>, f64)) -> Self {
        ObjectSdf { grid, pose, bound: (pose * bound.0, bound.1) }
    }

    /// A lower bound on the distance from `p` (world) to the object, without the grid.
    pub fn distance_lower_bound(&self, p: &Point3<f64>) -> f64 {
        (p - self.bound.0).norm() - self.bound.1
    }

    /// Signed distance (m) at a world point and its gradient in the world frame.
    pub fn distance_and_gradient(&self, p: &Point3<f64>) -> (f64, Vector3<f64>) {
        let local = self.pose.inverse_transform_point(p);
        let (d, g) = self.grid.distance_and_gradient(&local);
        (d, self.pose.rotation * g)
    }
}

/// The CHOMP potential of a distance `d` and its derivative `dc/dd`:
/// `-d + eps/2` inside (`d <= 0`), `(d - eps)^2 / (2 eps)` up to `eps`, 0 beyond; continuous
/// with its slope at 0 and at `eps`.
pub fn potential(d: f64, eps: f64) -> (f64, f64) {
    if d <= 0.0 {
        (-d + 0.5 * eps, -1.0)
    } else if d <= eps {
        ((d - eps).powi(2) / (2.0 * eps), (d - eps) / eps)
    } else {
        (0.0, 0.0)
    }
}

/// What the obstacle term found on one trajectory.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ObstacleEval {
    /// The arc-length weighted cost of the selected potentials (unweighted).
    pub cost: f64,
    /// Waypoints with a sphere closer than the clearance to the object (the original's count,
    /// fingers included: at a grasp the open fingers are about this close).
    pub colliding_waypoints: usize,
    /// Waypoints with a sphere inside the object.
    pub penetrating_waypoints: usize,
    /// The smallest sphere-to-object distance over the waypoints (m); beyond the potential's
    /// reach, a culled sphere counts by a lower bound of its distance.
    pub min_distance_m: f64,
    /// The sphere (index into the model) and waypoint (1-based) where it is.
    pub closest: (usize, usize),
}

#[derive(Debug, Clone, Copy)]
struct Pair {
    waypoint: usize,
    sphere: usize,
    c: f64,
    grad_c: Vector3<f64>,
}

/// Buffers of the obstacle term, reused across iterations.
#[derive(Debug, Clone, Default)]
pub struct ObstacleWorkspace {
    centres: Vec<Point3<f64>>,
    pairs: Vec<Pair>,
}

/// The obstacle potential of one configuration (its frames): the sum of every sphere's
/// potential, the fingers' scaled by `finger_scale`, and whether a sphere other than a finger's
/// is closer than the clearance (the original's goal filter: finger potentials x0.1, finger
/// collisions ignored).
pub fn configuration_potential(
    spheres: &[Sphere],
    sdf: &ObjectSdf,
    frames: &[Pose],
    opts: &ObstacleOptions,
    finger_scale: f64,
) -> (f64, bool) {
    let (mut sum, mut collides) = (0.0, false);
    for s in spheres {
        let (d, _) = sdf.distance_and_gradient(&(frames[s.frame] * Point3::from(s.centre)));
        let d = d - s.radius;
        let d_eff = if d < 0.0 { opts.penalize_inside * d } else { d };
        let c = potential(d_eff, opts.epsilon_m).0;
        if s.finger {
            sum += finger_scale * c;
        } else {
            sum += c;
            collides |= d < opts.clearance_m;
        }
    }
    (sum, collides)
}

/// safe_div of OMG: 0 where the divisor vanishes.
fn safe_div(a: f64, b: f64) -> f64 {
    if b.abs() < 1e-12 { 0.0 } else { a / b }
}

/// The obstacle cost and its functional gradient, written into `grad` (one row per waypoint;
/// unweighted: the planner weights it and clips the sum elementwise, as the original does).
///
/// `frames[k]` are the chain's frames at configuration `k` of `start, xi_1..xi_n, anchor`
/// (`n + 2` of them); `axes[i]` the joint axes at waypoint `i + 1`. Waypoints among the last
/// `tail_without_cost` get no cost (the goal-set baselines' final approach).
#[allow(clippy::too_many_arguments)]
pub fn obstacle_gradient(
    spheres: &[Sphere],
    sdf: &ObjectSdf,
    frames: &[Vec<Pose>],
    axes: &[[JointAxis; ARM_DOF]],
    dt: f64,
    opts: &ObstacleOptions,
    tail_without_cost: usize,
    ws: &mut ObstacleWorkspace,
    grad: &mut [ArmConfig],
) -> ObstacleEval {
    let n = axes.len();
    debug_assert_eq!(frames.len(), n + 2);
    let s_count = spheres.len();
    grad.iter_mut().for_each(|g| *g = [0.0; ARM_DOF]);
    ws.centres.clear();
    for f in frames {
        for s in spheres {
            ws.centres.push(f[s.frame] * Point3::from(s.centre));
        }
    }
    ws.pairs.clear();
    let mut eval = ObstacleEval { min_distance_m: f64::INFINITY, ..ObstacleEval::default() };
    for k in 1..=n {
        let (mut collides, mut penetrates) = (false, false);
        for (si, s) in spheres.iter().enumerate() {
            let centre = &ws.centres[k * s_count + si];
            if opts.cull {
                let bound = sdf.distance_lower_bound(centre) - s.radius;
                if bound > opts.epsilon_m.max(opts.clearance_m) {
                    if bound < eval.min_distance_m {
                        eval.min_distance_m = bound;
                        eval.closest = (si, k);
                    }
                    continue;
                }
            }
            let (d, gd) = sdf.distance_and_gradient(centre);
            let d = d - s.radius;
            if d < eval.min_distance_m {
                eval.min_distance_m = d;
                eval.closest = (si, k);
            }
            collides |= d < opts.clearance_m;
            penetrates |= d < 0.0;
            if (s.finger && !opts.finger_cost) || k + tail_without_cost > n {
                continue;
            }
            let (scale, d_eff) =
                if d < 0.0 { (opts.penalize_inside, opts.penalize_inside * d) } else { (1.0, d) };
            let (c, dc) = potential(d_eff, opts.epsilon_m);
            if c > 0.0 {
                ws.pairs.push(Pair { waypoint: k, sphere: si, c, grad_c: gd * (dc * scale) });
            }
        }
        eval.colliding_waypoints += collides as usize;
        eval.penetrating_waypoints += penetrates as usize;
    }
    if ws.pairs.len() > opts.top_k {
        ws.pairs.select_nth_unstable_by(opts.top_k, |a, b| b.c.total_cmp(&a.c));
        ws.pairs.truncate(opts.top_k);
    }
    for p in &ws.pairs {
        let (k, si) = (p.waypoint, p.sphere);
        let x = ws.centres[k * s_count + si];
        let prev = ws.centres[(k - 1) * s_count + si];
        let next = ws.centres[(k + 1) * s_count + si];
        let vel = (x - prev) / dt;
        let acc = (prev - 2.0 * x.coords + next.coords).coords / (dt * dt);
        let vn = vel.norm();
        let vhat = vel.map(|v| safe_div(v, vn));
        let project = |v: Vector3<f64>| v - vhat * vhat.dot(&v);
        let curvature_div = match opts.curvature {
            Curvature::Omg => vn * vn,
            Curvature::Chomp => vn,
        };
        let pa = project(acc);
        let f = project(p.grad_c) * vn - pa.map(|v| safe_div(p.c * v, curvature_div));
        eval.cost += p.c * vn;
        let frame = spheres[si].frame;
        for (j, a) in axes[k - 1].iter().enumerate() {
            grad[k - 1][j] += a.generalised_force(frame, &x, &f);
        }
    }
    eval
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_potential_is_continuous_with_its_slope_and_its_derivative_is_right() {
        let eps = 0.2;
        // Continuity of value and slope at 0 and at eps.
        for at in [0.0, eps] {
            let (a, da) = potential(at - 1e-9, eps);
            let (b, db) = potential(at + 1e-9, eps);
            assert!((a - b).abs() < 1e-8 && (da - db).abs() < 1e-6, "at {at}: {a} {b} {da} {db}");
        }
        assert_eq!(potential(0.0, eps).0, 0.1);
        assert_eq!(potential(0.3, eps), (0.0, 0.0));
        for d in [-0.05, 0.01, 0.1, 0.19] {
            let h = 1e-7;
            let fd = (potential(d + h, eps).0 - potential(d - h, eps).0) / (2.0 * h);
            assert!((fd - potential(d, eps).1).abs() < 1e-6, "at {d}");
        }
    }

    #[test]
    fn inside_distances_count_five_times() {
        // One sphere of radius 0 at 1 cm inside a flat-walled grid: its potential is that of
        // 5 cm inside, and its gradient five times the wall's.
        let grid = SdfGrid {
            lattice: crate::geometry::grid::Lattice {
                origin: Point3::new(-1.0, -1.0, -1.0),
                cell_m: 0.5,
                dims: [5, 5, 5],
            },
            values: (0..125).map(|i| ((i % 5) as f32 * 0.5 - 1.0) - 0.2).collect(),
        };
        let sdf = ObjectSdf::new(&grid, Pose::identity());
        let spheres =
            [Sphere { frame: 0, centre: [0.19, 0.0, 0.0], radius: 0.0, finger: false, body: "b".into() }];
        // A chain frame that moves along x across the waypoints (so x' is not zero).
        let frames: Vec<Vec<Pose>> =
            (0..3).map(|k| vec![Pose::translation(0.01 * (k as f64 - 1.0), 0.0, 0.0)]).collect();
        let axis =
            JointAxis { origin: Point3::origin(), axis: Vector3::x(), prismatic: true, first_frame: 0 };
        let axes = vec![[axis; ARM_DOF]];
        let mut g = vec![[0.0; ARM_DOF]];
        let opts = ObstacleOptions::default();
        let e = obstacle_gradient(
            &spheres,
            &sdf,
            &frames,
            &axes,
            0.1,
            &opts,
            0,
            &mut ObstacleWorkspace::default(),
            &mut g,
        );
        let d = 0.19 - 0.2;
        let (c, _) = potential(5.0 * d, 0.2);
        let speed = 0.01 / 0.1;
        assert!((e.cost - c * speed).abs() < 1e-6, "{} vs {}", e.cost, c * speed);
        assert_eq!(e.colliding_waypoints, 1);
        // Along the motion the projected gradient vanishes: only the curvature term (0 here).
        assert!(g[0][0].abs() < 1e-9, "{:?}", g[0]);
    }
}
