//! `ngdf dataset`

use std::path::PathBuf;

use ngdf::dataset::{TrainingSet, TrainingSetOptions};
use ngdf::grasps::{GraspTable, Positives};
use ngdf::io::Artifact;
use ngdf::objects::asset::ObjectAsset;
use ngdf::pipeline::recipe::Recipe;

/// Arguments of `ngdf dataset`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, clap::Subcommand)]
enum Command {
    /// Build an object's training set: labelled query poses, positives, evaluation queries, views.
    Build {
        /// Object asset folder.
        #[arg(long)]
        object: PathBuf,
        /// Grasp-table folder (from `ngdf grasps relabel|import`).
        #[arg(long)]
        grasps: PathBuf,
        /// Output folder; a killed build resumes from it.
        #[arg(long)]
        out: PathBuf,
        /// The recipe whose settings the flags below default to: `toolkit` (Table I's, what the
        /// committed results stand on) or `paper` (the original's, docs/protocol.md).
        #[arg(long, value_parser = super::library_enum::<Recipe>(super::RECIPES), default_value = "toolkit")]
        recipe: Recipe,
        /// Query poses [toolkit: 1000000; paper: 1000000].
        #[arg(long)]
        queries: Option<usize>,
        /// Queries per shard.
        #[arg(long, default_value_t = 250_000)]
        shard_rows: usize,
        /// Filtered (the paper's) or all positives.
        #[arg(long, value_parser = super::library_enum::<Positives>(super::POSITIVES), default_value = "filtered")]
        positives: Positives,
        /// Held-out evaluation queries.
        #[arg(long, default_value_t = 1000)]
        eval_queries: usize,
        /// Training views (partial clouds) [toolkit: 8; paper: 8].
        #[arg(long)]
        views: Option<usize>,
        /// Seed of every random choice.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Share of the queries drawn near training positives [toolkit: 0.5; paper: 0, the
        /// uniform ball].
        #[arg(long)]
        near_fraction: Option<f64>,
        /// Train only on positives whose open hand clears the object by this margin (mm) on every
        /// side [toolkit: 3; paper: 0, every positive].
        #[arg(long)]
        clearance_mm: Option<f64>,
    },
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let Command::Build {
        object,
        grasps,
        out,
        recipe,
        queries,
        shard_rows,
        positives,
        eval_queries,
        views,
        seed,
        near_fraction,
        clearance_mm,
    } = args.command;
    let asset = ObjectAsset::load(&object)?;
    let table = GraspTable::load(&grasps)?;
    let r = recipe.data();
    let d = ngdf::pipeline::recipe::DataRecipe {
        queries: queries.unwrap_or(r.queries),
        views: views.unwrap_or(r.views),
        near_fraction: near_fraction.unwrap_or(r.near_fraction),
        clearance_m: clearance_mm.map_or(r.clearance_m, |mm| mm * 1e-3),
    };
    let (queries, views) = (d.queries, d.views);
    let spec = TrainingSetOptions { shard_rows, positives, eval_queries, ..d.training_set_options(seed) };
    let bar = super::progress_bar(0, format!("training set of {}", asset.manifest.name), "files");
    let start = std::time::Instant::now();
    let manifest = TrainingSet::build(&asset, &table, &spec, &out, &mut |done, total| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    })?;
    bar.finish_and_clear();
    println!(
        "{}: {} queries labelled against {} positives ({}) and their flips, {} evaluation queries, {} views, in {:.1} s; wrote {}",
        manifest.object,
        queries,
        manifest.positives,
        positives.name(),
        eval_queries,
        views,
        start.elapsed().as_secs_f64(),
        out.join("manifest.json").display()
    );
    Ok(())
}
