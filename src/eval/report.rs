//! The level-set evaluation of a trained field on one object (the paper's Table I, one row):
//! held-out queries optimised onto the zero set, then each final pose measured against the
//! training positives, run through the shaking trial and checked for collision.

use serde::{Deserialize, Serialize};

use super::levelset::{LevelSetOptions, LevelSetPath, optimise_poses};
use super::stats::Rate;
use crate::dataset::{GraspSet, Search, TrainingSet};
use crate::geometry::Pose;
use crate::grasps::{HandCollider, ShakeOptions, ShakeScene};
use crate::model::infer::field::FieldModel;
use crate::objects::asset::ObjectAsset;
use crate::{Error, Result};

/// One optimised query, measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct QueryResult {
    /// Final pose, object frame: position and quaternion w x y z.
    pub final_pose: [f64; 7],
    /// The field's mean distance there (m).
    pub predicted_distance: f64,
    /// Mean control-point distance to the closest training positive (m).
    pub train_set_error: f64,
    /// Whether the shaking trial held.
    pub success: bool,
    /// Whether the open hand overlaps the object there.
    pub collides: bool,
}

impl QueryResult {
    /// The honest outcome: the trial held and the open hand did not start inside the object.
    /// A hand that starts in the object is not a grasp, whatever the simulator makes of it
    /// (MuJoCo pushes the two apart, and the fingers may then close on something).
    pub fn clean_success(&self) -> bool {
        self.success && !self.collides
    }
}

/// A level-set evaluation of one model on one object.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LevelSetReport {
    /// Object name.
    pub object: String,
    /// Clean grasp success ([`QueryResult::clean_success`]): the headline rate.
    pub clean_success: Rate,
    /// Grasp success as the trial alone scores it, collisions at the start included.
    pub success: Rate,
    /// Open-hand collisions.
    pub collision: Rate,
    /// Mean train-set error (m).
    pub mean_train_set_error: f64,
    /// Mean final predicted distance (m).
    pub mean_predicted_distance: f64,
    /// Per query.
    pub queries: Vec<QueryResult>,
    /// The optimiser's settings.
    pub options: LevelSetOptions,
    /// Seconds spent optimising.
    pub optimise_s: f64,
}

impl LevelSetReport {
    /// The rates and means of measured queries.
    pub fn from_results(
        object: String,
        queries: Vec<QueryResult>,
        options: LevelSetOptions,
        optimise_s: f64,
    ) -> Self {
        let n = queries.len();
        let count = |f: &dyn Fn(&QueryResult) -> bool| Rate::new(queries.iter().filter(|q| f(q)).count(), n);
        let mean = |f: &dyn Fn(&QueryResult) -> f64| queries.iter().map(f).sum::<f64>() / n.max(1) as f64;
        LevelSetReport {
            object,
            clean_success: count(&|q| q.clean_success()),
            success: count(&|q| q.success),
            collision: count(&|q| q.collides),
            mean_train_set_error: mean(&|q| q.train_set_error),
            mean_predicted_distance: mean(&|q| q.predicted_distance),
            queries,
            options,
            optimise_s,
        }
    }

    /// Each query's final pose and measurements as CSV (a header row, then one row per query):
    /// `px,py,pz,qw,qx,qy,qz` (object frame), `predicted_distance`, `train_set_error` (m),
    /// `success`, `collides`, `clean_success`.
    pub fn queries_csv(&self) -> String {
        let mut csv = String::from(
            "px,py,pz,qw,qx,qy,qz,predicted_distance,train_set_error,success,collides,clean_success\n",
        );
        for q in &self.queries {
            let p = q.final_pose;
            csv.push_str(&format!(
                "{},{},{},{},{},{},{},{},{},{},{},{}\n",
                p[0],
                p[1],
                p[2],
                p[3],
                p[4],
                p[5],
                p[6],
                q.predicted_distance,
                q.train_set_error,
                q.success,
                q.collides,
                q.clean_success()
            ));
        }
        csv
    }

    /// The report as a markdown table of one row (the paper's Table I columns and ours).
    pub fn markdown(&self) -> String {
        format!(
            "| object | n | clean success (95% CI) | raw trial success | train set error (m) | predicted distance (m) | collision rate |\n\
             |---|---|---|---|---|---|---|\n| {} | {} | {} | {} | {:.4} | {:.2e} | {} |\n",
            self.object,
            self.success.n,
            self.clean_success,
            self.success,
            self.mean_train_set_error,
            self.mean_predicted_distance,
            self.collision
        )
    }
}

/// Optimises the first `n` held-out queries of `set` on `model`, the object seen in training
/// view `view` (0 for a constant-latent model: the only view it was trained in), and measures
/// them. Returns the report and the paths (world frame).
pub fn evaluate_level_set(
    model: &FieldModel,
    set: &TrainingSet,
    asset: &ObjectAsset,
    n: usize,
    view: usize,
    opts: &LevelSetOptions,
) -> Result<(LevelSetReport, Vec<LevelSetPath>, Pose)> {
    if view != 0
        && matches!(model.checkpoint.encoder, crate::model::train::checkpoint::EncoderSpec::Constant { .. })
    {
        return Err(Error::invalid(
            "evaluation view",
            format!(
                "is {view}, but a constant-latent model knows the object only as training view 0 shows it"
            ),
        ));
    }
    model.check_trained_on(set)?;
    let (object_pose, cloud) = set
        .views
        .get(view)
        .ok_or_else(|| Error::invalid("evaluation view", format!("the set has no view {view}")))?;
    let queries: Vec<Pose> = set.eval_queries.iter().take(n).map(|q| object_pose * q).collect();
    if queries.is_empty() {
        return Err(Error::invalid(
            "evaluation queries",
            if n == 0 {
                "0 were asked for: at least 1".to_string()
            } else {
                "the training set holds none".to_string()
            },
        ));
    }
    let field = model.for_cloud(cloud)?;
    let start = std::time::Instant::now();
    let paths = optimise_poses(&field, &queries, opts)?;
    let optimise_s = start.elapsed().as_secs_f64();
    let train_set = GraspSet::new(&set.train_positives())?;
    let shake = ShakeScene::new(asset, ShakeOptions::default())?;
    let collider = HandCollider::new(asset)?;
    let mut data = shake.make_data();
    let mut results = Vec::with_capacity(paths.len());
    for p in &paths {
        let local = object_pose.inverse() * p.end;
        let (_, label) = train_set.nearest(&local, Search::Tree);
        let outcome = shake.run(&mut data, &local)?;
        results.push(QueryResult {
            final_pose: crate::geometry::pose::to_raw(&local),
            predicted_distance: p.final_distance,
            train_set_error: label.iter().sum::<f64>() / label.len() as f64,
            success: outcome.success,
            collides: collider.open_hand_collides(&local),
        });
    }
    let report = LevelSetReport::from_results(set.manifest.object.clone(), results, *opts, optimise_s);
    Ok((report, paths, *object_pose))
}

/// The field's mean distance over a horizontal square slice: `(2 half + 1)^2` positions `step_m`
/// apart centred on `centre`, each at orientation `rotation` (world frame, as the field sees
/// it). Returns the positions and the distances.
pub fn field_slice(
    field: &crate::model::infer::field::Field<'_>,
    centre: &nalgebra::Point3<f64>,
    rotation: nalgebra::UnitQuaternion<f64>,
    half: usize,
    step_m: f64,
) -> Result<(Vec<nalgebra::Point3<f64>>, Vec<f64>)> {
    let h = half as f64 * step_m;
    let mut pts = Vec::with_capacity((2 * half + 1).pow(2));
    for i in 0..=2 * half {
        for j in 0..=2 * half {
            pts.push(nalgebra::Point3::new(
                centre.x - h + step_m * i as f64,
                centre.y - h + step_m * j as f64,
                centre.z,
            ));
        }
    }
    let poses: Vec<Pose> = pts.iter().map(|p| Pose::from_parts(p.coords.into(), rotation)).collect();
    let n = crate::geometry::grasp::N_CONTROL_POINTS as f64;
    let d = field.distances(&poses)?.iter().map(|d| d.iter().sum::<f64>() / n).collect();
    Ok((pts, d))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn query(success: bool, collides: bool) -> QueryResult {
        QueryResult {
            final_pose: [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0],
            predicted_distance: 0.01,
            train_set_error: 0.02,
            success,
            collides,
        }
    }

    #[test]
    fn a_final_pose_that_starts_in_collision_fails_in_the_clean_column() {
        let queries = vec![query(true, true), query(true, false), query(false, true), query(false, false)];
        let r = LevelSetReport::from_results("box".into(), queries, LevelSetOptions::default(), 0.0);
        assert_eq!((r.success.successes, r.clean_success.successes, r.collision.successes), (2, 1, 2));
        assert_eq!(r.clean_success.n, 4);
        assert!(!query(true, true).clean_success() && query(true, false).clean_success());
        let md = r.markdown();
        assert!(md.contains("clean success") && md.contains("raw trial success"), "{md}");
    }
}
