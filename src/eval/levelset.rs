//! The level-set optimiser: from query poses, Adam on the 7 pose numbers (position, quaternion)
//! down the field's mean predicted distance, the quaternion renormalised before every forward
//! pass (docs/protocol.md: lr 1e-3, 3000 steps). All queries run together as one batch.

use serde::{Deserialize, Serialize};

use crate::geometry::optim::Adam;
use crate::geometry::{Pose, PoseField, pose};
use crate::{Error, Result};

/// Settings of [`optimise_poses`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LevelSetOptions {
    /// Adam steps.
    pub steps: usize,
    /// Adam's learning rate (the original's code used 1e-3; its paper says 1e-4).
    pub lr: f64,
    /// Adam's moment decays.
    pub betas: (f64, f64),
    /// Every this many steps a pose is kept for the path (0: none).
    pub record_every: usize,
}

impl Default for LevelSetOptions {
    fn default() -> Self {
        LevelSetOptions { steps: 3000, lr: 1e-3, betas: (0.9, 0.999), record_every: 50 }
    }
}

/// The most level-set steps a run may ask for (the paper's 3000, 300 times over).
pub const MAX_LEVEL_SET_STEPS: u64 = 1_000_000;

impl LevelSetOptions {
    /// An error naming the first setting outside its domain, with the value and the range.
    pub fn check(&self) -> Result<()> {
        Error::within(
            "level-set learning rate",
            self.lr,
            (1e-8, 0.1),
            "",
            "Adam's step on a pose in metres and a unit quaternion; the original's 1e-3",
        )?;
        if self.steps == 0 {
            return Err(Error::invalid("level-set steps", "0 is not at least 1: no step would be taken"));
        }
        Error::count_within(
            "level-set steps",
            self.steps as u64,
            (1, MAX_LEVEL_SET_STEPS),
            "the paper's level set takes 3000; each step is one field evaluation of every query",
        )?;
        if !(0.0..1.0).contains(&self.betas.0) || !(0.0..1.0).contains(&self.betas.1) {
            return Err(Error::invalid(
                "level-set Adam betas",
                format!("{:?} are not in [0, 1)", self.betas),
            ));
        }
        Ok(())
    }
}

/// One optimised query.
#[derive(Debug, Clone, PartialEq)]
pub struct LevelSetPath {
    /// Where it started.
    pub start: Pose,
    /// Where it ended.
    pub end: Pose,
    /// The predicted mean distance at the end (m).
    pub final_distance: f64,
    /// The pose and its predicted distance every `record_every` steps, from step 0.
    pub path: Vec<PathPoint>,
}

/// A recorded point of a level-set path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathPoint {
    /// Optimiser steps taken.
    pub step: usize,
    /// The pose after them.
    pub pose: Pose,
    /// Its predicted mean distance (m).
    pub distance_m: f64,
}

/// Optimises every query down `field` together.
pub fn optimise_poses(
    field: &dyn PoseField,
    queries: &[Pose],
    opts: &LevelSetOptions,
) -> Result<Vec<LevelSetPath>> {
    opts.check()?;
    let mut x: Vec<[f64; 7]> = queries.iter().map(pose::to_raw).collect();
    let mut adam = Adam::<7>::new(x.len(), opts.betas, 1e-8);
    // A recorded pose's distance is the next step's evaluation of it (the final's, the last).
    let mut paths: Vec<Vec<PathPoint>> =
        queries.iter().map(|q| vec![PathPoint { step: 0, pose: *q, distance_m: f64::NAN }]).collect();
    let mut last = vec![0.0; x.len()];
    for step in 1..=opts.steps {
        for p in &mut x {
            let n = (p[3] * p[3] + p[4] * p[4] + p[5] * p[5] + p[6] * p[6]).sqrt();
            if n.is_nan() || n < 1e-12 {
                return Err(Error::numerical(
                    "level-set optimisation",
                    format!("a quaternion collapsed at step {step}"),
                ));
            }
            for c in &mut p[3..] {
                *c /= n;
            }
        }
        let out = field.mean_distance_and_gradient(&x)?;
        for (path, (d, _)) in paths.iter_mut().zip(&out) {
            if let Some(last) = path.last_mut().filter(|p| p.step == step - 1) {
                last.distance_m = *d;
            }
        }
        let grads: Vec<[f64; 7]> = out.iter().map(|(_, g)| *g).collect();
        for (last, (d, _)) in last.iter_mut().zip(&out) {
            *last = *d;
        }
        adam.step(&grads, step, opts.lr, &mut x);
        if opts.record_every > 0 && step % opts.record_every == 0 {
            for (i, p) in x.iter().enumerate() {
                paths[i].push(PathPoint { step, pose: pose::from_raw(p)?, distance_m: f64::NAN });
            }
        }
    }
    // The distance of the final (renormalised) poses.
    let ends: Vec<Pose> = x.iter().map(pose::from_raw).collect::<Result<_>>()?;
    let end_raw: Vec<[f64; 7]> = ends.iter().map(pose::to_raw).collect();
    let finals = if opts.steps > 0 { field.mean_distance_and_gradient(&end_raw)? } else { vec![] };
    Ok(queries
        .iter()
        .enumerate()
        .map(|(i, q)| {
            let final_distance = finals.get(i).map_or(last[i], |f| f.0);
            let mut path = std::mem::take(&mut paths[i]);
            if let Some(last) = path.last_mut().filter(|p| p.step == opts.steps) {
                last.distance_m = final_distance;
            }
            LevelSetPath { start: *q, end: ends[i], final_distance, path }
        })
        .collect())
}
