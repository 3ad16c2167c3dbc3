//! `ngdf demo`: the end-to-end default on one procedural mug, every stage through its files:
//! object -> relabelled grasps -> training set -> a small NGDF -> the level-set evaluation.
//! Each stage's output is reused when it is already in the run folder.

use std::path::PathBuf;

use indicatif::ProgressBar;
use ngdf::dataset::{TrainingSetSpec, ViewOptions, build_training_set, load_training_set};
use ngdf::eval::{LevelSetOptions, evaluate_level_set};
use ngdf::grasps::{
    CandidateOptions, GraspOrigin, GraspTable, RelabelOutcome, RunOptions, ShakeParams, relabel,
    sample_candidates,
};
use ngdf::model::adam::AdamParams;
use ngdf::model::checkpoint::{EncoderSpec, TrainConfig};
use ngdf::model::encoder::ConstantEncoder;
use ngdf::model::field::FieldModel;
use ngdf::model::ngdf::NgdfConfig;
use ngdf::model::train::{Trainer, prepare_object};
use ngdf::objects::asset::ObjectAsset;
use ngdf::objects::{DEFAULT_CELL_M, Family};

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
    #[arg(long, default_value_t = 200_000)]
    queries: usize,
    /// Training samples (drawn over 4 epochs).
    #[arg(long, default_value_t = 300_000)]
    samples: usize,
    /// Level-set queries.
    #[arg(long, default_value_t = 10)]
    eval_queries: usize,
    /// Level-set steps.
    #[arg(long, default_value_t = 3000)]
    steps: usize,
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

    let pb = stage(1, "object: mug");
    let asset = match ObjectAsset::load(dir("object")) {
        Ok(asset) => asset,
        Err(_) => {
            let asset =
                ObjectAsset::from_family("mug_demo", Family::Mug.sample(a.seed), a.seed, DEFAULT_CELL_M)?;
            asset.save(dir("object"))?;
            asset
        }
    };
    done(&pb, format!("object: {} ({} convex parts)", asset.manifest.name, asset.parts.len()));

    let pb = stage(2, "grasps: sampling and shaking in MuJoCo");
    let table = match GraspTable::load(dir("grasps")) {
        Ok(t) => t,
        Err(_) => {
            let options = CandidateOptions { count: a.candidates, ..CandidateOptions::default() };
            let candidates = sample_candidates(&asset, &options, a.seed)?;
            let outcome = relabel(
                &asset,
                &candidates,
                GraspOrigin::Sampled { seed: a.seed, options },
                ShakeParams::default(),
                dir("grasps"),
                &RunOptions::default(),
                &mut |done, total| {
                    pb.set_length(total as u64);
                    pb.set_position(done as u64);
                },
            )?;
            let RelabelOutcome::Complete(t) = outcome else { anyhow::bail!("relabelling stopped early") };
            *t
        }
    };
    let s = &table.manifest.summary;
    done(
        &pb,
        format!(
            "grasps: {} candidates, {} held, {} after the contact-normal filter",
            s.candidates, s.positives, s.positives_filtered
        ),
    );

    let pb = stage(3, "training set");
    let spec = TrainingSetSpec {
        queries: a.queries,
        shard_rows: 100_000,
        eval_queries: a.eval_queries.max(10),
        views: ViewOptions { views: 4, ..ViewOptions::default() },
        seed: a.seed,
        ..TrainingSetSpec::default()
    };
    build_training_set(&asset, &table, &spec, dir("dataset"), &mut |done, total| {
        pb.set_length(total as u64);
        pb.set_position(done as u64);
    })?;
    let set = load_training_set(dir("dataset"))?;
    done(&pb, format!("training set: {} queries, {} grasps with flips", set.queries.len(), set.grasps.len()));

    let pb = stage(4, "training a small NGDF (4 x 256, constant latent)");
    let model_dir = dir("model");
    let epochs = 4;
    let config = TrainConfig {
        epochs,
        epoch_samples: Some(a.samples / epochs),
        batch: 256,
        adam: AdamParams { lr: 1e-3, ..AdamParams::default() },
        seed: a.seed,
        ..TrainConfig::default()
    };
    let encoder = ConstantEncoder { channels: 256, device: ngdf::model::default_device()? };
    let objects = vec![prepare_object(&dir("dataset"), &set, &encoder, 1500)?];
    let refs = vec![objects[0].data.clone()];
    let mut trainer = match Trainer::resume(&model_dir, &refs, &config) {
        Ok(t) => t,
        Err(_) => Trainer::new(
            NgdfConfig { layers: 4, hidden: 256, latent_dim: 768 },
            EncoderSpec::Constant { channels: 256 },
            refs,
            config,
        )?,
    };
    pb.set_length((a.samples / 256) as u64);
    let report = trainer.train(&objects, &model_dir, &mut |step, _| pb.set_position(step), &mut |_, _| {})?;
    let val = trainer.validate(&objects)?;
    done(&pb, format!("model: validation L1 {val:.4} m after {} epochs", report.epochs));

    let pb = stage(5, "level-set evaluation");
    let model = FieldModel::load(&model_dir)?;
    let opts = LevelSetOptions { steps: a.steps, ..LevelSetOptions::default() };
    let (ls, paths, object_pose) = evaluate_level_set(&model, &set, &asset, a.eval_queries, 0, &opts)?;
    ngdf::io::write_json(dir("levelset.json"), &ls)?;
    done(&pb, format!("level set: {} queries x {} steps in {:.0} s", ls.success.n, a.steps, ls.optimise_s));

    let rrd = dir("demo.rrd");
    let rec = ngdf::log::Recording::create(&rrd, "ngdf-demo")?;
    ngdf::log::object::log_object(rec.stream(), "world/object", &asset.mesh, &[])?;
    rec.stream().log("world/object", &ngdf::log::transform(&object_pose))?;
    ngdf::log::object::log_cloud(rec.stream(), "world/cloud", &set.views[0].1)?;
    ngdf::log::levelset::log_paths(rec.stream(), "world/levelset", &paths)?;
    rec.finish()?;

    let table_md = ls.markdown();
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
