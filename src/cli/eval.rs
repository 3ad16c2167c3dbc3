//! `ngdf eval`

use std::path::PathBuf;

use anyhow::Context;

use nalgebra::Point3;
use ngdf::dataset::{GraspSet, Search, TrainingSet};
use ngdf::eval::{LevelSetOptions, evaluate_level_set};
use ngdf::io::Artifact;
use ngdf::log::levelset::LevelSetScene;
use ngdf::model::infer::field::FieldModel;
use ngdf::objects::asset::ObjectAsset;

/// Arguments of `ngdf eval`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, clap::Subcommand)]
enum Command {
    /// Level-set evaluation: optimise held-out queries onto the field's zero set and test them.
    Levelset {
        /// Model checkpoint folder.
        #[arg(long)]
        model: PathBuf,
        /// The training set (its held-out queries, views and positives).
        #[arg(long)]
        data: PathBuf,
        /// The object's asset folder (for the shaking trial).
        #[arg(long)]
        object: PathBuf,
        /// Queries.
        #[arg(long, default_value_t = 50)]
        queries: usize,
        /// Adam steps.
        #[arg(long, default_value_t = 3000)]
        steps: usize,
        /// Adam's learning rate.
        #[arg(long, default_value_t = 1e-3)]
        lr: f64,
        /// Output folder: report.json and queries.csv.
        #[arg(long)]
        out: PathBuf,
        /// Also write a Rerun recording of the run.
        #[arg(long)]
        rrd: Option<PathBuf>,
    },
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let Command::Levelset { model, data, object, queries, steps, lr, out, rrd } = args.command;
    let model_path = model.display().to_string();
    let model = FieldModel::load(&model)?;
    let set = TrainingSet::load(&data)?;
    let asset = ObjectAsset::load(&object)?;
    ngdf::io::artifact::same_object(
        &format!("training set {}", data.display()),
        &set.manifest.object_mesh_sha256,
        &object.display().to_string(),
        &asset.manifest.mesh_sha256,
    )?;
    // The output folders before the run, not after it.
    ngdf::io::create_folder(&out).with_context(|| format!("creating the output folder {}", out.display()))?;
    if let Some(dir) = rrd.as_ref().and_then(|p| p.parent()).filter(|d| !d.as_os_str().is_empty()) {
        ngdf::io::create_folder(dir).with_context(|| {
            format!("creating the recording's folder {} before the evaluation", dir.display())
        })?;
    }
    let opts = LevelSetOptions { steps, lr, ..LevelSetOptions::default() };
    let (report, paths, object_pose) = evaluate_level_set(&model, &set, &asset, queries, 0, &opts)?;
    ngdf::io::write_json(out.join("report.json"), &report)?;
    ngdf::io::write_atomic(out.join("queries.csv"), report.queries_csv().as_bytes())?;
    print!("{}", report.markdown());
    println!(
        "optimised {} queries x {steps} steps in {:.1} s; wrote {}",
        report.success.n,
        report.optimise_s,
        out.join("report.json").display()
    );
    if let Some(path) = rrd {
        record(&path, &model, &model_path, &set, &asset, &report, &paths, object_pose)?;
    }
    Ok(())
}

/// `--rrd`: the run's paths, each final pose's nearest known grasp and the field over the
/// horizontal plane through the cloud's mean.
#[allow(clippy::too_many_arguments)]
fn record(
    path: &std::path::Path,
    model: &FieldModel,
    model_path: &str,
    set: &TrainingSet,
    asset: &ObjectAsset,
    report: &ngdf::eval::LevelSetReport,
    paths: &[ngdf::eval::LevelSetPath],
    object_pose: ngdf::geometry::Pose,
) -> anyhow::Result<()> {
    let gs = GraspSet::new(&set.train_positives())?;
    let closest: Vec<_> = paths
        .iter()
        .map(|p| object_pose * gs.pose(gs.nearest(&(object_pose.inverse() * p.end), Search::Tree).0))
        .collect();
    // The field over the horizontal plane through the cloud's mean, at the first final
    // pose's orientation.
    let cloud = &set.views[0].1;
    let mean =
        Point3::from(cloud.iter().map(|p| p.coords).sum::<nalgebra::Vector3<f64>>() / cloud.len() as f64);
    let rot = paths.first().map(|p| p.end.rotation).unwrap_or_default();
    let (pts, d) = ngdf::eval::field_slice(&model.for_cloud(cloud)?, &mean, rot, 20, 0.01)?;
    let rec = ngdf::log::Recording::create(
        path,
        "ngdf-levelset",
        &format!("level set on {}", asset.manifest.name),
        &[
            ("object", asset.manifest.name.clone()),
            ("model", model_path.to_string()),
            ("command", "eval levelset".into()),
        ],
    )?;
    let scene = LevelSetScene {
        results: Some(&report.queries),
        closest: Some(&closest),
        slice: Some((&pts, &d)),
        summary: Some(report.markdown()),
        ..LevelSetScene::new(&asset.mesh, object_pose, cloud, paths)
    };
    ngdf::log::levelset::log_run(rec.stream(), ngdf::log::paths::WORLD, &scene)?;
    let written = rec.finish(ngdf::log::levelset::blueprint(&[ngdf::log::paths::WORLD.to_string()]))?;
    println!("wrote {} (open with `rerun {}`)", written.display(), path.display());
    Ok(())
}
