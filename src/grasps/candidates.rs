//! Grasp candidates sampled on an object's mesh, with no dataset needed: antipodal grasps,
//! perturbations of them and random poses near the surface (so that the labels contain
//! failures), every one with an open hand clear of the object.

use nalgebra::{Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use parry3d::query::{Ray, RayCast};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

use super::hand::HandCollider;
use crate::geometry::Pose;
use crate::geometry::random::{uniform_in_ball, uniform_rotation};
use crate::objects::asset::ObjectAsset;
use crate::objects::mesh::{SurfaceSampler, parry_vector};
use crate::robot::panda::TCP_OFFSET_M;
use crate::{Error, Result};

/// How a candidate was made.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GraspSource {
    /// Antipodal sampling on the mesh.
    Antipodal,
    /// An antipodal grasp moved and turned at random.
    Perturbed,
    /// A random pose near the surface.
    Random,
    /// Read from a grasp file.
    Imported,
}

impl GraspSource {
    /// Its name in tables.
    pub fn name(self) -> &'static str {
        match self {
            GraspSource::Antipodal => "antipodal",
            GraspSource::Perturbed => "perturbed",
            GraspSource::Random => "random",
            GraspSource::Imported => "imported",
        }
    }

    /// The source called `name`.
    pub fn from_name(name: &str) -> Result<Self> {
        [GraspSource::Antipodal, GraspSource::Perturbed, GraspSource::Random, GraspSource::Imported]
            .into_iter()
            .find(|s| s.name() == name)
            .ok_or_else(|| {
                Error::invalid(
                    format!("grasp source {name:?}"),
                    "is not antipodal, perturbed, random or imported",
                )
            })
    }
}

/// A grasp to try: the hand's pose in the object frame and how it was made.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Candidate {
    /// Hand pose, object frame.
    pub pose: Pose,
    /// How it was made.
    pub source: GraspSource,
}

/// Settings of [`sample_candidates`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CandidateOptions {
    /// Candidates to make.
    pub count: usize,
    /// Share of perturbed antipodal grasps.
    pub perturbed_share: f64,
    /// Share of random poses near the surface.
    pub random_share: f64,
    /// Widest object span across the jaw an antipodal grasp may take (m); the jaw opens 0.08.
    pub max_width_m: f64,
    /// The contact midpoint is placed this far at most (uniform) from the pads' centre along
    /// the approach axis (m), so the pads straddle the contacts at varied depths.
    pub depth_jitter_m: f64,
    /// Standard deviation of a perturbation's translation, per axis (m).
    pub perturb_position_m: f64,
    /// Standard deviation of a perturbation's rotation angle (rad).
    pub perturb_angle_rad: f64,
    /// Random poses put the tcp within this distance of a surface point (m).
    pub random_reach_m: f64,
}

impl Default for CandidateOptions {
    fn default() -> Self {
        CandidateOptions {
            count: 2000,
            perturbed_share: 0.2,
            random_share: 0.1,
            max_width_m: 0.078,
            depth_jitter_m: 0.008,
            perturb_position_m: 0.01,
            perturb_angle_rad: 0.2,
            random_reach_m: 0.03,
        }
    }
}

/// The most candidates one object's sampling may ask for.
pub const MAX_CANDIDATES: usize = 1_000_000;

impl CandidateOptions {
    /// An error naming the first setting outside its domain, with the value (the count's
    /// memory is checked where the candidates are made).
    pub fn check(&self) -> Result<()> {
        let share_ok = |s: f64| (0.0..=1.0).contains(&s);
        if self.count == 0 {
            return Err(Error::invalid("candidate count", "must be at least 1"));
        }
        if self.count > MAX_CANDIDATES {
            return Err(Error::invalid(
                "candidate count",
                format!(
                    "{} is more than {MAX_CANDIDATES}: each candidate is a shaking trial in MuJoCo (Table I relabels 2000 an object)",
                    self.count
                ),
            ));
        }
        if !share_ok(self.perturbed_share)
            || !share_ok(self.random_share)
            || self.perturbed_share + self.random_share > 1.0
        {
            return Err(Error::invalid(
                "candidate shares",
                format!("perturbed {} + random {} must lie in 0..1", self.perturbed_share, self.random_share),
            ));
        }
        if self.max_width_m.is_nan() || self.max_width_m <= 0.0 || self.max_width_m > 0.08 {
            return Err(Error::invalid(
                "candidate max width",
                format!("{} m is not in (0, 0.08]", self.max_width_m),
            ));
        }
        for (name, v) in [
            ("depth jitter", self.depth_jitter_m),
            ("perturbation position", self.perturb_position_m),
            ("perturbation angle", self.perturb_angle_rad),
            ("random reach", self.random_reach_m),
        ] {
            if v.is_nan() || v < 0.0 || v.is_infinite() {
                return Err(Error::invalid(
                    format!("candidate {name}"),
                    format!("{v} is not a non-negative number"),
                ));
            }
        }
        Ok(())
    }
}

/// A hand pose with its fingers closing along `closing`, approaching along `approach`
/// (orthogonal unit vectors), the pads' centre at `centre`.
fn hand_pose(centre: &Point3<f64>, closing: &Vector3<f64>, approach: &Vector3<f64>, depth_m: f64) -> Pose {
    let x = closing.cross(approach);
    let r = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, *closing, *approach]));
    let origin = centre - approach * depth_m;
    Pose::from_parts(Translation3::from(origin.coords), UnitQuaternion::from_rotation_matrix(&r))
}

/// A random unit vector orthogonal to unit `v`.
fn random_orthogonal(v: &Vector3<f64>, rng: &mut ChaCha8Rng) -> Vector3<f64> {
    let helper = if v.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
    let e1 = v.cross(&helper).normalize();
    let e2 = v.cross(&e1);
    let phi = rng.random::<f64>() * std::f64::consts::TAU;
    e1 * phi.cos() + e2 * phi.sin()
}

/// One antipodal grasp attempt: a surface point, its normal, a ray through the object to the
/// opposite contact, a random roll about the closing axis. `None` when the span is too wide.
fn antipodal(
    sampler: &SurfaceSampler,
    collider: &HandCollider,
    opts: &CandidateOptions,
    rng: &mut ChaCha8Rng,
) -> Option<Pose> {
    let (p, tri) = sampler.sample(rng);
    let n = collider.normal(tri);
    let start = p - n * 1e-5;
    let ray = Ray::new(parry_vector(&start), parry_vector(&Point3::from(-n)));
    let toi = collider.mesh().cast_local_ray(&ray, opts.max_width_m as f32, false)? as f64;
    if toi < 1e-4 {
        return None;
    }
    let q = start - n * toi;
    let centre = Point3::from((p.coords + q.coords) * 0.5);
    let closing = if rng.random::<bool>() { -n } else { n };
    let approach = random_orthogonal(&closing, rng);
    let jitter = (rng.random::<f64>() * 2.0 - 1.0) * opts.depth_jitter_m;
    Some(hand_pose(&centre, &closing, &approach, TCP_OFFSET_M + jitter))
}

/// Samples `opts.count` candidates on `asset`'s mesh (object frame) from `seed`, in a fixed order: the
/// antipodal ones, then the perturbed, then the random. Deterministic for a seed. An error if
/// the object offers too few collision-free grasps.
pub fn sample_candidates(asset: &ObjectAsset, opts: &CandidateOptions, seed: u64) -> Result<Vec<Candidate>> {
    opts.check()?;
    // The candidates, their labels and the table's columns: a few copies of each.
    crate::io::check_memory(
        &format!("grasp candidate count {}", opts.count),
        opts.count as f64 * 4.0 * std::mem::size_of::<Candidate>() as f64,
    )?;
    let mesh = &asset.mesh;
    let collider = HandCollider::new(asset)?;
    let sampler = SurfaceSampler::new(mesh)?;
    let mut rng = crate::geometry::random::stream_rng(seed, crate::geometry::random::Stream::Main);
    let n_random = (opts.count as f64 * opts.random_share).round() as usize;
    let n_perturbed =
        ((opts.count as f64 * opts.perturbed_share).round() as usize).min(opts.count - n_random);
    let n_antipodal = opts.count - n_random - n_perturbed;
    let max_attempts = 500 * opts.count.max(10);
    let mut attempts = 0usize;
    let mut out = Vec::with_capacity(opts.count);
    let give_up = |attempts: &mut usize, what: &str, have: usize| -> Result<()> {
        *attempts += 1;
        if *attempts > max_attempts {
            return Err(Error::invalid(
                "object mesh",
                format!("gave only {have} collision-free {what} grasps in {max_attempts} attempts"),
            ));
        }
        Ok(())
    };
    let mut antipodal_poses = Vec::with_capacity(n_antipodal);
    while antipodal_poses.len() < n_antipodal.max(usize::from(n_perturbed > 0)) {
        give_up(&mut attempts, "antipodal", antipodal_poses.len())?;
        if let Some(g) = antipodal(&sampler, &collider, opts, &mut rng)
            && !collider.open_hand_collides(&g)
        {
            antipodal_poses.push(g);
        }
    }
    out.extend(
        antipodal_poses
            .iter()
            .take(n_antipodal)
            .map(|&pose| Candidate { pose, source: GraspSource::Antipodal }),
    );
    let pos_noise = Normal::new(0.0, opts.perturb_position_m).map_err(Error::external("perturbation"))?;
    let ang_noise = Normal::new(0.0, opts.perturb_angle_rad).map_err(Error::external("perturbation"))?;
    let mut made = 0;
    while made < n_perturbed {
        give_up(&mut attempts, "perturbed", made)?;
        // Perturb a fresh antipodal grasp (collision-free or not: the perturbation moves it).
        let Some(base) = antipodal(&sampler, &collider, opts, &mut rng) else { continue };
        let axis = nalgebra::Unit::new_normalize(
            uniform_in_ball(&mut rng, &Point3::origin(), 1.0).coords + Vector3::repeat(1e-12),
        );
        let turn = UnitQuaternion::from_axis_angle(&axis, ang_noise.sample(&mut rng));
        let shift = Vector3::from_fn(|_, _| pos_noise.sample(&mut rng));
        // Turn about the contact centre, where the pads are.
        let centre = base * Point3::new(0.0, 0.0, TCP_OFFSET_M);
        let rotated = Pose::from_parts(Translation3::from(centre.coords + shift), turn * base.rotation)
            * Pose::translation(0.0, 0.0, -TCP_OFFSET_M);
        if !collider.open_hand_collides(&rotated) {
            out.push(Candidate { pose: rotated, source: GraspSource::Perturbed });
            made += 1;
        }
    }
    let mut made = 0;
    while made < n_random {
        give_up(&mut attempts, "random", made)?;
        let (p, _) = sampler.sample(&mut rng);
        let tcp = uniform_in_ball(&mut rng, &p, opts.random_reach_m);
        let rot = uniform_rotation(&mut rng);
        let pose = Pose::from_parts(Translation3::from(tcp.coords - rot * Vector3::z() * TCP_OFFSET_M), rot);
        if !collider.open_hand_collides(&pose) {
            out.push(Candidate { pose, source: GraspSource::Random });
            made += 1;
        }
    }
    Ok(out)
}
