//! Uniform random rotations and positions, from a caller's seeded generator; and the seed
//! tree: every random generator of the toolkit comes from [`stream_rng`], a recorded seed and
//! a named [`Stream`], so which draws share a source, and which are independent, reads here.

use nalgebra::{Point3, Quaternion, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A named random stream under a seed. Each arm documents its derivation: they are the ones the
/// toolkit's artifacts were made with, kept exactly so that a seed gives the same objects,
/// candidates, sets and weights as before the tree was written down in one place.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stream {
    /// The seed as given, ChaCha8 stream 0: the single stream of a stage that draws from one
    /// source (grasp candidates, a reach trial's orientations, the detector, IK restarts, the
    /// goal set's IK seeds, a render's noise, weight initialisation, pretraining's batches).
    Main,
    /// A family member's shape parameters: the seed XOR the golden-ratio constant times
    /// (family index + 1), so bottle 7 and mug 7 are unrelated draws.
    Shape {
        /// The family's index (`Family as u64`).
        family: u64,
    },
    /// A training set's validation split of its positives (ChaCha8 stream 1).
    ValidationSplit,
    /// A training set's held-out evaluation queries (stream 2).
    EvalQueries,
    /// A training set's training views (stream 3; its first draw seeds the render).
    TrainingViews,
    /// A training set's query shard `s` (stream 1000 + s): each shard its own, so a resumed
    /// build makes the same files.
    QueryShard(u64),
    /// A training run's sample order in epoch `e` (stream 100 + e): a resumed run draws the
    /// same order as an uninterrupted one.
    EpochOrder(u64),
    /// The occupancy queries of one pretraining view set: its seed XOR 0x9e3779b9.
    OccupancyQueries,
    /// The goal set's IK seeds for grasp `k`: the seed XOR k.
    GoalSeeds(u64),
    /// Encoder pretraining's batch at step `s` (stream 1 000 000 + s): a resumed run draws the
    /// same batches as an uninterrupted one.
    PretrainStep(u64),
    /// The real-system protocol's trial `k`: where and how its object is dropped on the table
    /// (stream 2 000 000 + k), the same for every method and both sensing conditions.
    TableDrop(u64),
    /// ... its cameras' noise and calibration error (stream 3 000 000 + k).
    Sensing(u64),
    /// ... its segmentation's RANSAC (stream 4 000 000 + k).
    Segmentation(u64),
}

/// The generator of `stream` under `seed` (see [`Stream`] for each derivation).
pub fn stream_rng(seed: u64, stream: Stream) -> ChaCha8Rng {
    let with_stream = |s: u64| {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(s);
        rng
    };
    match stream {
        Stream::Main => ChaCha8Rng::seed_from_u64(seed),
        Stream::Shape { family } => {
            ChaCha8Rng::seed_from_u64(seed ^ 0x9E37_79B9_7F4A_7C15u64.wrapping_mul(family + 1))
        }
        Stream::ValidationSplit => with_stream(1),
        Stream::EvalQueries => with_stream(2),
        Stream::TrainingViews => with_stream(3),
        Stream::QueryShard(s) => with_stream(1000 + s),
        Stream::EpochOrder(e) => with_stream(100 + e),
        Stream::OccupancyQueries => ChaCha8Rng::seed_from_u64(seed ^ 0x9e37_79b9),
        Stream::GoalSeeds(k) => ChaCha8Rng::seed_from_u64(seed ^ k),
        Stream::PretrainStep(s) => with_stream(1_000_000 + s),
        Stream::TableDrop(k) => with_stream(2_000_000 + k),
        Stream::Sensing(k) => with_stream(3_000_000 + k),
        Stream::Segmentation(k) => with_stream(4_000_000 + k),
    }
}

/// A seed for a stage that takes a seed rather than a generator, drawn from `stream` (a
/// training set's views: `stream_seed(seed, Stream::TrainingViews)`).
pub fn stream_seed(seed: u64, stream: Stream) -> u64 {
    stream_rng(seed, stream).next_u64()
}

/// The seed of encoder pretraining's views of one shape (`shape` within family `family`): the
/// seed x 1000 + shape x 7 + family, wrapping; its views' occupancy queries then draw from
/// [`Stream::OccupancyQueries`] under it.
pub fn pretrain_shape_seed(seed: u64, shape: u64, family: u64) -> u64 {
    seed.wrapping_mul(1000).wrapping_add(shape.wrapping_mul(7).wrapping_add(family))
}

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

    #[test]
    fn named_streams_are_distinct_and_reproducible() {
        let draws = |s: Stream| stream_rng(42, s).next_u64();
        let all = [
            Stream::Main,
            Stream::Shape { family: 0 },
            Stream::Shape { family: 1 },
            Stream::ValidationSplit,
            Stream::EvalQueries,
            Stream::TrainingViews,
            Stream::QueryShard(0),
            Stream::QueryShard(1),
            Stream::EpochOrder(1),
            Stream::OccupancyQueries,
            Stream::GoalSeeds(3),
            Stream::PretrainStep(1),
        ];
        let firsts: std::collections::BTreeSet<u64> = all.iter().map(|&s| draws(s)).collect();
        assert_eq!(firsts.len(), all.len(), "two named streams give the same draws");
        assert_eq!(draws(Stream::QueryShard(5)), draws(Stream::QueryShard(5)));
        // The derivations the artifacts were made with (a change here changes every artifact).
        let mut old = ChaCha8Rng::seed_from_u64(42);
        old.set_stream(1003);
        assert_eq!(draws(Stream::QueryShard(3)), old.next_u64());
        assert_eq!(draws(Stream::Main), ChaCha8Rng::seed_from_u64(42).next_u64());
    }
}
