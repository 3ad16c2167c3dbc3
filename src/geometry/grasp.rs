//! The grasp metric of NGDF: control points on the Panda hand and the per-point L1 distance.
//!
//! Hand frame (the Panda `hand` body): origin at the flange, +z the approach direction, the
//! fingers sliding along +-y. The original code laid the control points along x, 90 degrees off
//! the fingers by an accident of frames; here they lie along the finger axis, so the metric
//! follows the physical jaw (docs/protocol.md).

use nalgebra::{Point3, Translation3, UnitQuaternion, Vector3};

use super::Pose;

/// Number of control points.
pub const N_CONTROL_POINTS: usize = 5;

/// Control points in the hand frame (m): the origin, then the inner (z = 0.0753) and outer
/// (z = 0.1053) pairs on the +y / -y fingers.
pub const CONTROL_POINTS_M: [[f64; 3]; N_CONTROL_POINTS] = [
    [0.0, 0.0, 0.0],
    [0.0, 0.0527, 0.0753],
    [0.0, -0.0527, 0.0753],
    [0.0, 0.0527, 0.1053],
    [0.0, -0.0527, 0.1053],
];

/// The control points of a hand at `pose`, in the pose's parent frame.
pub fn control_points(pose: &Pose) -> [Point3<f64>; N_CONTROL_POINTS] {
    CONTROL_POINTS_M.map(|p| pose * Point3::new(p[0], p[1], p[2]))
}

/// Per control point k, `d_k = sum over xyz |T_a p_k - T_b p_k|` (an L1 distance in metres).
pub fn control_point_distances(a: &Pose, b: &Pose) -> [f64; N_CONTROL_POINTS] {
    let pa = control_points(a);
    let pb = control_points(b);
    std::array::from_fn(|k| (pa[k] - pb[k]).abs().sum())
}

/// The scalar grasp distance: the mean of [`control_point_distances`].
pub fn grasp_distance(a: &Pose, b: &Pose) -> f64 {
    control_point_distances(a, b).iter().sum::<f64>() / N_CONTROL_POINTS as f64
}

/// The same parallel-jaw grasp turned 180 degrees about its approach axis (hand z): both
/// copies of a grasp hold the object the same way.
pub fn flip_about_approach(grasp: &Pose) -> Pose {
    grasp
        * Pose::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI),
        )
}

/// A grasp stored in the frame of the original work and ACRONYM (fingers closing along x)
/// converted to this toolkit's hand frame: `T_hand = T_stored * Rz(-pi/2)`.
pub fn from_fingers_along_x(stored: &Pose) -> Pose {
    stored * super::pose::rot_z(-std::f64::consts::FRAC_PI_2)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::random::uniform_pose_in_ball;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn distance_is_zero_to_itself_and_to_its_flip_only_via_the_flip_set() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let g = uniform_pose_in_ball(&mut rng, &Point3::origin(), 0.5);
        assert_eq!(grasp_distance(&g, &g), 0.0);
        let f = flip_about_approach(&g);
        // The flip moves the finger points (y -> -y) but not the origin.
        let d = control_point_distances(&g, &f);
        assert!(d[0] < 1e-12);
        assert!(d[1] > 0.05);
        // Flipping twice is the identity; the flipped copy's points are the original's, swapped.
        assert!(grasp_distance(&g, &flip_about_approach(&f)) < 1e-12);
        let (pg, pf) = (control_points(&g), control_points(&f));
        assert!((pg[1] - pf[2]).norm() < 1e-12 && (pg[3] - pf[4]).norm() < 1e-12);
    }

    #[test]
    fn distance_matches_a_hand_computed_case() {
        // Shift by 1 cm along x: every point moves 0.01 in L1.
        let a = Pose::identity();
        let b = Pose::translation(0.01, 0.0, 0.0);
        for d in control_point_distances(&a, &b) {
            assert!((d - 0.01).abs() < 1e-15);
        }
        // Turn 90 degrees about z: the finger points (0, +-0.0527, z) go to (-+0.0527, 0, z),
        // each moving 2 * 0.0527 in L1; the origin stays.
        let c = crate::geometry::pose::rot_z(std::f64::consts::FRAC_PI_2);
        let d = control_point_distances(&a, &c);
        assert!(d[0].abs() < 1e-15);
        for k in 1..5 {
            assert!((d[k] - 0.1054).abs() < 1e-12, "{d:?}");
        }
        assert!((grasp_distance(&a, &c) - 4.0 * 0.1054 / 5.0).abs() < 1e-12);
    }

    #[test]
    fn fingers_along_x_conversion_puts_the_fingers_on_y() {
        // In the stored frame the fingers close along x; after conversion along our y.
        let stored = Pose::identity();
        let hand = from_fingers_along_x(&stored);
        let y_in_stored = hand.rotation * Vector3::y();
        assert!((y_in_stored.abs() - Vector3::x()).norm() < 1e-12, "{y_in_stored}");
        assert!((hand.rotation * Vector3::z() - Vector3::z()).norm() < 1e-12);
    }
}
