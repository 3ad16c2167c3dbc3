//! `ngdf model`

use std::path::PathBuf;

use anyhow::Context;
use ngdf::dataset::TrainingSet;
use ngdf::io::Artifact;
use ngdf::model::net::ngdf::PoseInput;
use ngdf::model::pretrain::artifact::PretrainConfig;
use ngdf::model::pretrain::run::{PretrainEvent, pretrain_encoder};
use ngdf::model::train::config::{TrainEngine, TrainOptions};
use ngdf::model::train::run::{Start, TrainObserver, TrainingRun};
use ngdf::objects::Family;
use ngdf::pipeline::recipe::Recipe;

/// Arguments of `ngdf model`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, clap::Subcommand)]
enum Command {
    /// Pretrain the vector-neuron shape encoder on occupancy of bottles, bowls and mugs
    /// (docs/encoder.md's recipe unless a config says otherwise); a killed run resumes.
    PretrainEncoder {
        /// Output folder (encoder.safetensors, encoder.json).
        #[arg(long)]
        out: PathBuf,
        /// Settings (TOML, every field of the pretraining config; default: the recipe).
        #[arg(long)]
        config: Option<PathBuf>,
        /// Optimiser steps (overrides the config).
        #[arg(long)]
        steps: Option<usize>,
        /// Training shapes per family (overrides the config).
        #[arg(long)]
        shapes: Option<usize>,
        /// Seed (overrides the config).
        #[arg(long)]
        seed: Option<u64>,
        /// Gate 0: fit three clouds (one per family) and measure the IoU on them.
        #[arg(long)]
        overfit: bool,
    },
    /// Record what a pretrained encoder's occupancy decoder reads from a family member's cloud,
    /// beside the true mesh (the member's first pretraining orientation: a held-out shape gets
    /// the cloud its IoU was measured on).
    Reconstruct {
        /// The pretrained encoder's folder (it must keep its decoder).
        #[arg(long)]
        encoder: PathBuf,
        /// Families to reconstruct (one run each).
        #[arg(long, num_args = 1.., value_parser = super::library_enum::<Family>(super::FAMILIES))]
        family: Vec<Family>,
        /// Which member (default: 60, the first held out by the default recipe).
        #[arg(long, default_value_t = 60)]
        seed: u64,
        /// The rig's four views fused ("four") or one camera's ("single").
        #[arg(long, default_value = "four", value_parser = ["four", "single"])]
        views: String,
        /// Grid spacing of the decoded occupancy (m).
        #[arg(long, default_value_t = 0.002)]
        cell: f64,
        /// The Rerun recording to write.
        #[arg(long)]
        rrd: PathBuf,
    },
    /// Train an NGDF on one or many objects' training sets.
    Train(TrainArgs),
}

/// Arguments of `ngdf model train`.
#[derive(Debug, clap::Args)]
struct TrainArgs {
    /// Training-set folders (from `ngdf dataset build`), one per object.
    #[arg(long, required = true, num_args = 1..)]
    data: Vec<PathBuf>,
    /// Output folder: the checkpoint (model-HASH.safetensors, train_log-HASH.parquet, model.json).
    #[arg(long)]
    out: PathBuf,
    /// Pretrained encoder folder; without it the latent is constant (one object only).
    #[arg(long)]
    encoder: Option<PathBuf>,
    #[command(flatten)]
    network: NetworkArgs,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// The train step's implementation: `fused` (hand-fused, CPU) or `reference` (candle's
    /// autograd). They agree to f32 rounding; the checkpoint records which ran.
    #[arg(long, default_value = "fused", value_parser = super::library_enum::<TrainEngine>(super::ENGINES))]
    engine: TrainEngine,
    /// Continue the run whose checkpoint is in --out.
    #[arg(long)]
    resume: bool,
    /// Start over even if --out holds a checkpoint (without, such a folder is refused).
    #[arg(long, conflicts_with = "resume")]
    replace: bool,
    /// Also write the training curves as a Rerun recording.
    #[arg(long)]
    rrd: Option<PathBuf>,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    match args.command {
        Command::PretrainEncoder { out, config, steps, shapes, seed, overfit } => {
            pretrain(out, config, steps, shapes, seed, overfit)
        }
        Command::Reconstruct { encoder, family, seed, views, cell, rrd } => {
            reconstruct(encoder, family, seed, views, cell, rrd)
        }
        Command::Train(args) => train(args),
    }
}

/// `ngdf model pretrain-encoder`: the settings (a file's, then the flags), a progress bar and
/// the report.
fn pretrain(
    out: PathBuf,
    config: Option<PathBuf>,
    steps: Option<usize>,
    shapes: Option<usize>,
    seed: Option<u64>,
    overfit: bool,
) -> anyhow::Result<()> {
    let mut c = match &config {
        Some(path) => ngdf::io::read_toml::<PretrainConfig>(path)
            .with_context(|| format!("pretraining settings {}", path.display()))?,
        None => PretrainConfig::default(),
    };
    c.steps = steps.unwrap_or(c.steps);
    c.train_shapes = shapes.unwrap_or(c.train_shapes);
    c.seed = seed.unwrap_or(c.seed);
    c.overfit |= overfit;
    let pb = super::progress_bar(c.steps as u64, "pretraining the encoder", "steps");
    let report = pretrain_encoder(&c, &out, &mut |event| match event {
        PretrainEvent::Data { train, test, seconds } => pb.println(format!(
            "{train} training clouds, {test} measured clouds ({}), built in {seconds:.0} s",
            if c.overfit { "the training shapes" } else { "held-out shapes" }
        )),
        PretrainEvent::Step { step, bce } => {
            pb.set_position(step as u64);
            pb.set_message(format!("BCE {bce:.3}"));
        }
        PretrainEvent::Eval { loss, rows } => {
            pb.println(format!(
                "step {}: training BCE {:.4} (base rate {:.4}), lr {:.1e}",
                loss.step, loss.bce, loss.base_rate_bce, loss.lr
            ));
            for r in rows {
                pb.println(format!(
                    "  {:<6} {:<6} n={:<3} IoU@0.5 {:.3}  IoU@0.2 {:.3}  BCE {:.4} (base rate {:.4})  latent spread {:.3}",
                    r.family, r.views, r.clouds, r.iou_050, r.iou_020, r.bce, r.base_rate_bce, r.latent_spread
                ));
            }
        }
    })?;
    pb.finish_and_clear();
    println!(
        "encoder: final BCE {:.4}; IoU (p > 0.5, four views) {} (mean {:.3}); {:.0} s of steps, {:.0} s of data; wrote {}",
        report.final_loss,
        report.test_iou.iter().map(|(f, v)| format!("{f} {v:.3}")).collect::<Vec<_>>().join(", "),
        report.mean_test_iou,
        report.seconds,
        report.data_seconds,
        out.join("encoder.json").display()
    );
    Ok(())
}

/// `ngdf model reconstruct`: each family member's reconstruction by the encoder, recorded.
fn reconstruct(
    encoder: PathBuf,
    family: Vec<ngdf::objects::Family>,
    seed: u64,
    views: String,
    cell: f64,
    rrd: PathBuf,
) -> anyhow::Result<()> {
    let fused = views == "four";
    let rec = ngdf::log::Recording::create(
        &rrd,
        "ngdf-reconstruct",
        "encoder reconstructions",
        &[("encoder", encoder.display().to_string()), ("views", views.clone()), ("seed", seed.to_string())],
    )?;
    let mut roots = Vec::new();
    for f in &family {
        let r = ngdf::model::pretrain::eval::reconstruct_member(&encoder, *f, seed, fused, cell)?;
        let surface = r.grid.surface(0.5);
        let root = format!("{}/{f}_{seed}_{views}", ngdf::log::paths::WORLD);
        let summary = format!(
            "**{f} {seed}**, {views} view(s): {} cloud points; IoU against the true shape on the {:?} grid of {cell} m: \
             {:.3} at p > 0.5, {:.3} at p > 0.2; {} surface nodes.",
            r.cloud.len(),
            r.grid.lattice.dims,
            r.iou_050,
            r.iou_020,
            surface.len()
        );
        let scene = ngdf::log::occupancy::ReconstructionScene {
            mesh: &r.mesh,
            object_pose: r.object_pose,
            cloud: &r.cloud,
            surface: &surface,
            summary,
        };
        ngdf::log::occupancy::log_reconstruction(rec.stream(), &root, &scene)?;
        println!("{f} {seed} ({views}): IoU {:.3} at p > 0.5, {:.3} at p > 0.2", r.iou_050, r.iou_020);
        roots.push(root);
    }
    let path = rec.finish(ngdf::log::occupancy::blueprint(&roots))?;
    println!("wrote {}", path.display());
    Ok(())
}

/// `ngdf model train`'s network and training flags, each defaulting to its recipe's value.
#[derive(Debug, clap::Args)]
struct NetworkArgs {
    /// The recipe whose settings the flags below default to: `toolkit` (Table I's, what the
    /// committed results stand on) or `paper` (the original's, docs/protocol.md).
    #[arg(long, value_parser = super::library_enum::<Recipe>(super::RECIPES), default_value = "toolkit")]
    recipe: Recipe,
    /// Epochs [toolkit: 4; paper: 20].
    #[arg(long)]
    epochs: Option<usize>,
    /// Samples per epoch [toolkit: 3000000; paper: every training sample once].
    #[arg(long)]
    epoch_samples: Option<usize>,
    /// Batch size [toolkit: 256; paper: 20].
    #[arg(long)]
    batch: Option<usize>,
    /// Adam's peak learning rate [toolkit: 1e-3; paper: 1e-4].
    #[arg(long)]
    lr: Option<f64>,
    /// Decay the rate by half a cosine to this share of --lr at the last step (1: constant)
    /// [toolkit: 0.01; paper: constant].
    #[arg(long)]
    cosine_to: Option<f64>,
    /// Ramp the rate up linearly over this many first steps [toolkit: 500, at most a tenth of
    /// the run; paper: 0].
    #[arg(long)]
    warmup_steps: Option<u64>,
    /// Hidden layers [toolkit: 4; paper: 8].
    #[arg(long)]
    layers: Option<usize>,
    /// Width of the hidden layers [toolkit: 256; paper: 512].
    #[arg(long)]
    hidden: Option<usize>,
    /// How the network sees a pose: `control_points` (the hand's five control points), `quaternion`
    /// (position and quaternion, the original's input) or `latent_frame` (with an encoder)
    /// [toolkit: control_points; paper: quaternion].
    #[arg(long, value_parser = super::library_enum::<PoseInput>(super::POSE_INPUTS))]
    pose_input: Option<PoseInput>,
}

impl NetworkArgs {
    /// The recipe with the given flags in place of its values; its warm-up at most a tenth of a
    /// short run over `sets` (the trainer refuses a warm-up longer than the run), a given
    /// `--warmup-steps` taken as it is.
    fn resolve(&self, sets: &[TrainingSet]) -> ngdf::pipeline::recipe::ModelRecipe {
        let r = self.recipe.model();
        let m = ngdf::pipeline::recipe::ModelRecipe {
            layers: self.layers.unwrap_or(r.layers),
            hidden: self.hidden.unwrap_or(r.hidden),
            pose_input: self.pose_input.unwrap_or(r.pose_input),
            epochs: self.epochs.unwrap_or(r.epochs),
            epoch_samples: self.epoch_samples.or(r.epoch_samples),
            batch: self.batch.unwrap_or(r.batch),
            lr: self.lr.unwrap_or(r.lr),
            cosine_to: self.cosine_to.or(r.cosine_to),
            warmup_steps: r.warmup_steps,
        };
        match self.warmup_steps {
            Some(w) => ngdf::pipeline::recipe::ModelRecipe { warmup_steps: w, ..m },
            None => m.with_warmup_within(m.steps(sets.iter().map(|s| s.queries.len()).sum())),
        }
    }
}

/// `ngdf model train`: the run prepared by the library, a progress bar and the report.
fn train(args: TrainArgs) -> anyhow::Result<()> {
    let TrainArgs { data, out, encoder, network, seed, engine, resume, replace, rrd } = args;
    let sets = load_sets(&data)?;
    let m = network.resolve(&sets);
    let config = TrainOptions { engine, ..m.train_options(seed) };
    let (layers, hidden, pose_input, epochs) = (m.layers, m.hidden, m.pose_input, m.epochs);
    let run = TrainingRun { encoder, layers, hidden, pose_input, config };
    let inputs: Vec<(&std::path::Path, &TrainingSet)> =
        data.iter().map(|d| d.as_path()).zip(sets.iter()).collect();
    let prepared = run.prepare(&inputs, &out, Start::from_flags(resume, replace))?;
    let per_epoch = prepared.steps_per_epoch();
    let done = prepared.trainer.epoch();
    let pb = super::progress_bar(
        ((epochs.saturating_sub(done)) * per_epoch) as u64,
        format!("training from epoch {done}"),
        "steps",
    );
    let rec = rrd.as_deref().map(|p| training_recording(p, &sets, &out)).transpose()?;
    let recorder =
        rec.as_ref().map(|r| ngdf::log::training::TrainingRecorder::new(r.stream())).transpose()?;
    let mut progress = Progress { pb: &pb, start_step: (done * per_epoch) as u64, recorder };
    let report = prepared.train(&out, &mut progress)?;
    pb.finish_and_clear();
    if let Some(recorder) = progress.recorder {
        recorder.finish()?;
    }
    if let Some(r) = rec {
        println!("wrote {}", r.finish(ngdf::log::training::blueprint())?.display());
    }
    println!("{}", trained_line(&report, &out));
    Ok(())
}

/// The training curves' recording of `ngdf model train --rrd`.
fn training_recording(
    path: &std::path::Path,
    sets: &[TrainingSet],
    out: &std::path::Path,
) -> anyhow::Result<ngdf::log::Recording> {
    let objects = sets.iter().map(|s| s.manifest.object.clone()).collect::<Vec<_>>().join(", ");
    Ok(ngdf::log::Recording::create(
        path,
        "ngdf-train",
        &format!("training on {objects}"),
        &[
            ("objects", objects.clone()),
            ("out", out.display().to_string()),
            ("command", "model train".into()),
        ],
    )?)
}

/// `ngdf model train`'s observer: the progress bar, each epoch's line and the optional recording.
struct Progress<'a> {
    pb: &'a indicatif::ProgressBar,
    start_step: u64,
    recorder: Option<ngdf::log::training::TrainingRecorder<'a>>,
}

impl TrainObserver for Progress<'_> {
    fn step(&mut self, step: u64, loss: f64) {
        self.pb.set_position(step.saturating_sub(self.start_step));
        self.pb.set_message(format!("L1 {loss:.4}"));
        if let Some(r) = &mut self.recorder {
            r.step(step, loss);
        }
    }

    fn epoch(&mut self, epoch: usize, validation: f64) {
        self.pb.suspend(|| println!("epoch {epoch}: validation L1 {validation:.5} m"));
        if let Some(r) = &mut self.recorder {
            r.epoch(epoch, validation);
        }
    }
}

/// The training sets of `--data`, each given once.
fn load_sets(data: &[PathBuf]) -> anyhow::Result<Vec<TrainingSet>> {
    for (i, d) in data.iter().enumerate() {
        if data[..i].iter().any(|e| e.canonicalize().ok() == d.canonicalize().ok() || e == d) {
            anyhow::bail!("training set {} is given twice in --data", d.display());
        }
    }
    data.iter()
        .map(|dir| TrainingSet::load(dir).with_context(|| format!("loading {}", dir.display())))
        .collect::<anyhow::Result<Vec<_>>>()
}

/// What a run did, in one line.
fn trained_line(report: &ngdf::model::train::trainer::TrainReport, out: &std::path::Path) -> String {
    match report.val_losses.last() {
        Some(val) => format!(
            "trained {} epochs ({} steps) in {:.0} s; validation L1 {val:.5} m; wrote {}",
            report.epochs,
            report.steps,
            report.seconds,
            out.join("model.json").display()
        ),
        // A resumed checkpoint already at its last epoch: nothing ran, so no loss was measured.
        None => format!(
            "the checkpoint in {} is at its last epoch already ({} steps): nothing trained",
            out.display(),
            report.steps
        ),
    }
}
