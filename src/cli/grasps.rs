//! `ngdf grasps`

use std::path::PathBuf;

use ngdf::grasps::import::{GraspFrame, read_grasp_file};
use ngdf::grasps::table::GraspSummary;
use ngdf::grasps::{
    CandidateOptions, GraspOrigin, RelabelOutcome, RunOptions, ShakeParams, relabel, sample_candidates,
};
use ngdf::objects::asset::ObjectAsset;

/// Arguments of `ngdf grasps`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, clap::Args)]
struct Common {
    /// Output folder (grasps.parquet, manifest.json); a killed run resumes from it.
    #[arg(long)]
    out: PathBuf,
    /// Worker threads (default: every core); the table does not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Trials per chunk written to disk.
    #[arg(long, default_value_t = 256)]
    chunk: usize,
    /// Also write a Rerun recording of the object and the grasps coloured by outcome.
    #[arg(long)]
    rrd: Option<PathBuf>,
}

#[derive(Debug, clap::Subcommand)]
enum Command {
    /// Sample grasp candidates on an object and label them by shaking in MuJoCo.
    Relabel {
        /// Object asset folder (from `ngdf object make|import`).
        object: PathBuf,
        /// Candidates to sample.
        #[arg(long, default_value_t = 2000)]
        count: usize,
        /// Seed of the sampling.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        #[command(flatten)]
        common: Common,
    },
    /// Relabel a published grasp set: 4x4 transforms (16 columns, row by row) in CSV or Parquet.
    Import {
        /// The grasp file.
        file: PathBuf,
        /// Object asset folder the grasps are for (object frame).
        #[arg(long)]
        object: PathBuf,
        /// The file's frame convention.
        #[arg(long, value_enum, default_value = "acronym")]
        frame: GraspFrame,
        #[command(flatten)]
        common: Common,
    },
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let (object, candidates, origin, common) = match args.command {
        Command::Relabel { object, count, seed, common } => {
            let asset = ObjectAsset::load(&object)?;
            let options = CandidateOptions { count, ..CandidateOptions::default() };
            let start = std::time::Instant::now();
            let candidates = sample_candidates(&asset, &options, seed)?;
            println!(
                "sampled {count} collision-free candidates in {:.1} s (seed {seed})",
                start.elapsed().as_secs_f64()
            );
            (asset, candidates, GraspOrigin::Sampled { seed, options }, common)
        }
        Command::Import { file, object, frame, common } => {
            let asset = ObjectAsset::load(&object)?;
            let (candidates, origin) = read_grasp_file(&file, frame)?;
            (asset, candidates, origin, common)
        }
    };
    let run = RunOptions { threads: common.threads, chunk_size: common.chunk, stop_after_chunks: None };
    let bar = super::progress_bar(
        0,
        format!("shaking {} grasps of {}", candidates.len(), object.manifest.name),
        "chunks",
    );
    let start = std::time::Instant::now();
    let mut reused: Option<usize> = None;
    let outcome = relabel(
        &object,
        &candidates,
        origin,
        ShakeParams::default(),
        &common.out,
        &run,
        &mut |done, total| {
            reused.get_or_insert(done);
            bar.set_length(total as u64);
            bar.set_position(done as u64);
        },
    )?;
    bar.finish_and_clear();
    let RelabelOutcome::Complete(table) = outcome else { anyhow::bail!("relabelling stopped early") };
    let secs = start.elapsed().as_secs_f64();
    print_summary(&table.manifest.summary);
    let ran = candidates.len().saturating_sub(reused.unwrap_or(0) * common.chunk);
    println!(
        "{ran} trials run in {secs:.1} s ({:.0} trials/s), {} reused from an earlier run; wrote {}",
        ran as f64 / secs,
        candidates.len() - ran,
        common.out.join("grasps.parquet").display()
    );
    if let Some(path) = common.rrd {
        let rec = ngdf::log::Recording::create(&path, "ngdf-grasps")?;
        ngdf::log::object::log_object(rec.stream(), "object", &object.mesh, &[])?;
        ngdf::log::grasps::log_grasps(rec.stream(), "grasps", &table.records, &table.manifest.summary)?;
        println!("wrote {}", rec.finish()?.display());
    }
    Ok(())
}

fn print_summary(s: &GraspSummary) {
    let n = s.candidates.max(1) as f64;
    println!("| candidates | positives | after filter | failed: close | linear | roll | slow_linear |");
    println!("|---|---|---|---|---|---|---|");
    let fail = |k: &str| s.failures_by_stage.get(k).copied().unwrap_or(0);
    println!(
        "| {} | {} ({:.0}%) | {} ({:.0}%) | {} | {} | {} | {} |",
        s.candidates,
        s.positives,
        100.0 * s.positives as f64 / n,
        s.positives_filtered,
        100.0 * s.positives_filtered as f64 / n,
        fail("close"),
        fail("linear"),
        fail("roll"),
        fail("slow_linear")
    );
    for (source, (tried, ok)) in &s.by_source {
        println!("  {source}: {ok}/{tried} held");
    }
}
