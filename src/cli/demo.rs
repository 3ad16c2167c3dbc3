//! `ngdf demo`: the end-to-end default on one procedural mug, every stage through its files:
//! object -> relabelled grasps -> training set -> a small NGDF -> the level-set evaluation.
//! Each stage's artifact is cached by content under `OUT/cache` (see `ngdf::pipeline`).

use std::path::PathBuf;

use indicatif::ProgressBar;
use ngdf::dataset::{GraspSet, Search};
use ngdf::eval::{LevelSetOptions, evaluate_level_set};
use ngdf::model::infer::field::FieldModel;
use ngdf::model::net::ngdf::PoseInput;
use ngdf::objects::Family;
use ngdf::pipeline;
use ngdf::pipeline::demo::DemoRecipe;

/// Arguments of `ngdf demo`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Run folder.
    #[arg(long, default_value = "runs/demo")]
    out: PathBuf,
    /// Seed of every random choice.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Grasp candidates.
    #[arg(long, default_value_t = 1000)]
    candidates: usize,
    /// Query poses of the training set.
    #[arg(long, default_value_t = 500_000)]
    queries: usize,
    /// Training samples (drawn over 4 epochs): 12M train in about 4 minutes on 2 cores.
    #[arg(long, default_value_t = 12_000_000)]
    samples: usize,
    /// Level-set queries.
    #[arg(long, default_value_t = 50)]
    eval_queries: usize,
    /// Level-set steps.
    #[arg(long, default_value_t = 3000)]
    steps: usize,
    /// Train only on positives whose open hand clears the object by this margin (mm) on every
    /// side, so the zero set lies that far from colliding poses (0: every positive, the paper's
    /// choice; 3 lifts the mug's clean success from 0.78 to 0.92, experiments/results/table1_mug_clearance.md).
    #[arg(long, default_value_t = 3.0)]
    clearance_mm: f64,
    /// How the network sees a pose: `control_points` (the hand's five control points) or
    /// `quaternion` (position and quaternion, the original's input).
    #[arg(long, default_value = "control_points", value_parser = super::library_enum::<PoseInput>(super::POSE_INPUTS))]
    pose_input: PoseInput,
}

/// Ends a stage's bar with a line that stays in the terminal (and in logs, where bars are hidden).
fn done(pb: &ProgressBar, msg: String) {
    pb.finish_and_clear();
    println!("[{}] {msg}", pb.prefix());
}

fn stage(n: usize, name: &str) -> ProgressBar {
    let pb = super::progress_bar(1, format!("{n}/5"), "");
    pb.set_message(name.to_string());
    pb
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let start = std::time::Instant::now();
    let dir = |s: &str| a.out.join(s);
    println!("ngdf demo: one procedural mug end to end, in {} (seed {})", a.out.display(), a.seed);
    let recipe = DemoRecipe {
        seed: a.seed,
        candidates: a.candidates,
        queries: a.queries,
        samples: a.samples,
        eval_queries: a.eval_queries,
        clearance_m: a.clearance_mm * 1e-3,
        pose_input: a.pose_input,
    };

    let cache = dir("cache");
    let pb = stage(1, "object: mug");
    let (asset, _) = pipeline::object(&cache, Family::Mug, a.seed)?;
    done(&pb, format!("object: {} ({} convex parts)", asset.manifest.name, asset.parts.len()));

    let (set, model) = labels_set_and_model(&cache, &asset, &recipe)?;

    let pb = stage(5, "level-set evaluation");
    let opts = LevelSetOptions { steps: a.steps, ..LevelSetOptions::default() };
    let (ls, paths, object_pose) = evaluate_level_set(&model, &set, &asset, a.eval_queries, 0, &opts)?;
    ngdf::io::write_json(dir("levelset.json"), &ls)?;
    done(&pb, format!("level set: {} queries x {} steps in {:.0} s", ls.success.n, a.steps, ls.optimise_s));

    let rrd = dir("demo.rrd");
    let table_md = ls.markdown();
    let properties =
        [("seed", a.seed.to_string()), ("samples", a.samples.to_string()), ("command", "demo".into())];
    let level_set = LevelSetRun { asset: &asset, set: &set, report: &ls, paths: &paths, object_pose };
    record(
        &rrd,
        "ngdf-demo",
        &format!("demo: level set on {}", asset.manifest.name),
        &properties,
        &level_set,
        &table_md,
    )?;
    ngdf::io::write_atomic(dir("levelset.md"), table_md.as_bytes())?;
    println!("\n{table_md}");
    println!("table: {} (and levelset.json)", dir("levelset.md").display());
    println!(
        "recording: {} (open it with `rerun {}`; `pip install rerun-sdk==0.36.3`)",
        rrd.display(),
        rrd.display()
    );
    println!("demo finished in {:.0} s", start.elapsed().as_secs_f64());
    Ok(())
}

/// Stages 2-4: the grasps labelled in MuJoCo, the training set and the trained field (each
/// read from the cache when there).
fn labels_set_and_model(
    cache: &std::path::Path,
    asset: &ngdf::objects::asset::ObjectAsset,
    recipe: &DemoRecipe,
) -> anyhow::Result<(ngdf::dataset::TrainingSet, FieldModel)> {
    let pb = stage(2, "grasps: sampling and shaking in MuJoCo");
    let (table, _) =
        pipeline::grasps(cache, asset, &recipe.candidate_options(), recipe.seed, &mut |done, total| {
            pb.set_length(total as u64);
            pb.set_position(done as u64);
        })?;
    let s = &table.manifest.summary;
    done(
        &pb,
        format!(
            "grasps: {} candidates, {} held, {} after the contact-normal filter",
            s.candidates, s.positives, s.positives_filtered
        ),
    );

    let pb = stage(3, "training set");
    let spec = recipe.training_set_options();
    let (set, set_dir) = pipeline::dataset(cache, asset, &table, &spec, &mut |done, total| {
        pb.set_length(total as u64);
        pb.set_position(done as u64);
    })?;
    done(&pb, format!("training set: {} queries, {} grasps with flips", set.queries.len(), set.grasps.len()));

    let pb = stage(
        4,
        &format!(
            "training a small NGDF (4 x 256, constant latent, pose as {})",
            recipe.pose_input.describe()
        ),
    );
    let config = recipe.train_options();
    pb.set_length(recipe.train_steps());
    let arch = recipe.network();
    let model_dir = pipeline::single_object_model(cache, &set, &set_dir, arch, &config, &mut |step, _| {
        pb.set_position(step)
    })?;
    let model = FieldModel::load(&model_dir)?;
    done(&pb, format!("model: {} epochs, in {}", model.checkpoint.epoch, model_dir.display()));
    Ok((set, model))
}

/// A finished level-set run: the object, its training set, the report and the paths.
pub(super) struct LevelSetRun<'a> {
    pub asset: &'a ngdf::objects::asset::ObjectAsset,
    pub set: &'a ngdf::dataset::TrainingSet,
    pub report: &'a ngdf::eval::LevelSetReport,
    pub paths: &'a [ngdf::eval::LevelSetPath],
    pub object_pose: ngdf::geometry::Pose,
}

/// A level set's recording (the demo's and `ngdf fit`'s): the object, its cloud, the query
/// paths, each one's nearest known grasp and the table; `properties` beside the object's name.
pub(super) fn record(
    rrd: &std::path::Path,
    application: &'static str,
    title: &str,
    properties: &[(&'static str, String)],
    run: &LevelSetRun,
    table_md: &str,
) -> anyhow::Result<()> {
    let LevelSetRun { asset, set, report: ls, paths, object_pose } = *run;
    let mut props = vec![("object", asset.manifest.name.clone())];
    props.extend(properties.iter().cloned());
    let rec = ngdf::log::Recording::create(rrd, application, title, &props)?;
    let gs = GraspSet::new(&set.train_positives())?;
    let closest: Vec<_> = paths
        .iter()
        .map(|p| object_pose * gs.pose(gs.nearest(&(object_pose.inverse() * p.end), Search::Tree).0))
        .collect();
    let scene = ngdf::log::levelset::LevelSetScene {
        results: Some(&ls.queries),
        closest: Some(&closest),
        summary: Some(table_md.to_string()),
        ..ngdf::log::levelset::LevelSetScene::new(&asset.mesh, object_pose, &set.views[0].1, paths)
    };
    ngdf::log::levelset::log_run(rec.stream(), ngdf::log::paths::WORLD, &scene)?;
    rec.finish(ngdf::log::levelset::blueprint(&[ngdf::log::paths::WORLD.to_string()]))?;
    Ok(())
}
