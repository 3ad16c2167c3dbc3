//! Uniform random rotations and positions, from a caller's seeded generator.

use nalgebra::{Point3, Quaternion, Translation3, UnitQuaternion, Vector3};
use rand::Rng;

use super::Pose;

/// A rotation drawn uniformly from SO(3) (Shoemake's method: uniform on the unit 3-sphere).
pub fn uniform_rotation<R: Rng + ?Sized>(rng: &mut R) -> UnitQuaternion<f64> {
    let u1: f64 = rng.random();
    let u2: f64 = rng.random::<f64>() * std::f64::consts::TAU;
    let u3: f64 = rng.random::<f64>() * std::f64::consts::TAU;
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    UnitQuaternion::new_unchecked(Quaternion::new(b * u3.cos(), a * u2.sin(), a * u2.cos(), b * u3.sin()))
}

/// A point drawn uniformly from the solid ball of `radius_m` about `centre`.
pub fn uniform_in_ball<R: Rng + ?Sized>(rng: &mut R, centre: &Point3<f64>, radius_m: f64) -> Point3<f64> {
    loop {
        let v = Vector3::new(
            rng.random_range(-1.0..=1.0),
            rng.random_range(-1.0..=1.0),
            rng.random_range(-1.0..=1.0),
        );
        if v.norm_squared() <= 1.0 {
            return centre + v * radius_m;
        }
    }
}

/// A pose with its position uniform in the ball and its rotation uniform on SO(3).
pub fn uniform_pose_in_ball<R: Rng + ?Sized>(rng: &mut R, centre: &Point3<f64>, radius_m: f64) -> Pose {
    let p = uniform_in_ball(rng, centre, radius_m);
    Pose::from_parts(Translation3::from(p.coords), uniform_rotation(rng))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn rotations_are_unit_and_spread_uniformly() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let n = 20_000;
        // Under the uniform (Haar) measure, the rotated z axis is uniform on the sphere: each
        // component has mean 0 and variance 1/3.
        let mut sum = Vector3::zeros();
        let mut sq = Vector3::zeros();
        for _ in 0..n {
            let q = uniform_rotation(&mut rng);
            assert!((q.quaternion().norm() - 1.0).abs() < 1e-12);
            let z = q * Vector3::z();
            sum += z;
            sq += z.component_mul(&z);
        }
        let mean = sum / n as f64;
        let var = sq / n as f64;
        assert!(mean.abs().max() < 0.02, "mean {mean}");
        assert!((var - Vector3::repeat(1.0 / 3.0)).abs().max() < 0.02, "var {var}");
    }

    #[test]
    fn ball_points_fill_the_ball_uniformly() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let c = Point3::new(0.5, 0.0, 0.5);
        let n = 20_000;
        let mut inner = 0;
        for _ in 0..n {
            let p = uniform_in_ball(&mut rng, &c, 0.5);
            let r = (p - c).norm();
            assert!(r <= 0.5 + 1e-12);
            if r < 0.25 {
                inner += 1;
            }
        }
        // Uniform in volume: an eighth of the points lie within half the radius.
        let frac = inner as f64 / n as f64;
        assert!((frac - 0.125).abs() < 0.01, "fraction within r/2: {frac}");
    }
}
