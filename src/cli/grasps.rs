//! `ngdf grasps`

use std::path::PathBuf;

use ngdf::grasps::import::{GraspFrame, GraspsGivenIn, grasp_fit, read_grasp_file};
use ngdf::grasps::table::GraspSummary;
use ngdf::grasps::{
    CandidateOptions, GraspOrigin, RelabelOutcome, RunOptions, ShakeOptions, relabel, sample_candidates,
};
use ngdf::io::Artifact;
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
    /// Replace a finished table of other inputs in the output folder.
    #[arg(long)]
    replace: bool,
    /// The shaking trial's parameters: `default`, `first_release` (the trial of the first
    /// release, to compare with), or a JSON object of fields that replace the default's
    /// (e.g. '{"hand_lag_s": 0.05}'); every value is recorded in the table's manifest.
    #[arg(long, default_value = "default")]
    trial: String,
}

/// The trial parameters named by `--trial`.
fn trial_options(spec: &str) -> anyhow::Result<ShakeOptions> {
    let params = match spec {
        "default" => ShakeOptions::default(),
        "first_release" => ShakeOptions::first_release(),
        json => {
            let mut base = serde_json::to_value(ShakeOptions::default())?;
            let changes: serde_json::Value = serde_json::from_str(json).map_err(|e| {
                anyhow::anyhow!("--trial {json:?}: not default, first_release or a JSON object: {e}")
            })?;
            let (Some(fields), serde_json::Value::Object(changes)) = (base.as_object_mut(), changes) else {
                anyhow::bail!("--trial {json:?}: a JSON object of trial fields is expected");
            };
            for (k, v) in changes {
                if !fields.contains_key(&k) {
                    anyhow::bail!(
                        "--trial: {k:?} is not a trial parameter (known: {:?})",
                        fields.keys().collect::<Vec<_>>()
                    );
                }
                fields.insert(k, v);
            }
            serde_json::from_value(base).map_err(|e| anyhow::anyhow!("--trial {json:?}: {e}"))?
        }
    };
    params.check()?;
    Ok(params)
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
        #[arg(long, value_parser = super::library_enum::<GraspFrame>(super::GRASP_FRAMES), default_value = "acronym")]
        frame: GraspFrame,
        /// The frame the poses are given in: the source mesh file's (moved by the scale and
        /// shift the object's import applied, as its manifest records) or the object's.
        #[arg(long, value_enum, default_value = "mesh")]
        grasp_frame: GivenIn,
        /// Relabel even a set whose pads mostly close on nothing (it does not fit the object).
        #[arg(long)]
        force: bool,
        #[command(flatten)]
        common: Common,
    },
}

/// `--grasp-frame`: where a grasp file's poses are given.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum GivenIn {
    /// The source mesh file's frame.
    Mesh,
    /// The object asset's frame.
    Object,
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
        Command::Import { file, object, frame, grasp_frame, force, common } => {
            let (asset, candidates, origin) = import(&file, &object, frame, grasp_frame, force)?;
            (asset, candidates, origin, common)
        }
    };
    let shake = trial_options(&common.trial)?;
    let run = RunOptions {
        threads: common.threads,
        chunk_size: common.chunk,
        stop_after_chunks: None,
        overwrite: common.replace,
    };
    say_estimate(candidates.len(), common.threads);
    let bar = super::progress_bar(
        0,
        format!("shaking {} grasps of {}", candidates.len(), object.manifest.name),
        "chunks",
    );
    let start = std::time::Instant::now();
    // A finished table of these inputs is read back, not run again: say so, not "N trials run".
    let finished_before = !common.replace && common.out.join("manifest.json").is_file();
    let mut reused: Option<usize> = None;
    let outcome = relabel(&object, &candidates, origin, shake, &common.out, &run, &mut |done, total| {
        reused.get_or_insert(done);
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    })?;
    bar.finish_and_clear();
    let RelabelOutcome::Complete(table) = outcome else { anyhow::bail!("relabelling stopped early") };
    print_summary(&table.manifest.summary);
    let ran = if finished_before && reused.is_none() {
        0
    } else {
        candidates.len().saturating_sub(reused.unwrap_or(0) * common.chunk)
    };
    print_ran(ran, candidates.len(), start.elapsed().as_secs_f64(), &common.out);
    if let Some(path) = &common.rrd {
        record(path, &object, &table)?;
    }
    Ok(())
}

/// Before a run of over a minute, its estimated duration (at the measured pace a core).
fn say_estimate(trials: usize, threads: Option<usize>) {
    let secs = ngdf::grasps::relabel::estimated_seconds(trials, threads);
    if secs > 60.0 {
        println!(
            "about {} of shaking: {trials} trials at about {} trials/s a core, on {}; a kill resumes from the last chunk written",
            indicatif::HumanDuration(std::time::Duration::from_secs_f64(secs)),
            ngdf::grasps::relabel::TRIALS_PER_CORE_S,
            match threads {
                None => "every core".to_string(),
                Some(1) => "1 thread".to_string(),
                Some(t) => format!("{t} threads"),
            }
        );
    }
}

/// What the run did: the trials it ran and their pace, or that the table was finished already.
fn print_ran(ran: usize, candidates: usize, secs: f64, out: &std::path::Path) {
    if ran == 0 {
        println!(
            "the table in {} was finished already with these inputs: {candidates} trials read back, none run",
            out.display()
        );
    } else {
        println!(
            "{ran} trials run in {secs:.1} s ({:.0} trials/s), {} reused from an earlier run; wrote {}",
            ran as f64 / secs,
            candidates - ran,
            out.join("grasps.parquet").display()
        );
    }
}

/// `ngdf grasps import`: a published grasp file read into the object's frame, and how many of
/// its grasps close on the object (too few is refused unless forced).
fn import(
    file: &std::path::Path,
    object: &std::path::Path,
    frame: GraspFrame,
    grasp_frame: GivenIn,
    force: bool,
) -> anyhow::Result<(ObjectAsset, Vec<ngdf::grasps::Candidate>, GraspOrigin)> {
    let asset = ObjectAsset::load(object)?;
    let given_in = match grasp_frame {
        GivenIn::Mesh => GraspsGivenIn::SourceMesh,
        GivenIn::Object => GraspsGivenIn::Object,
    };
    let source = asset.source_frame();
    let (candidates, origin) = read_grasp_file(file, frame, given_in, &source)?;
    if given_in == GraspsGivenIn::SourceMesh && source != ngdf::objects::import::SourceFrame::IDENTITY {
        println!(
            "moved the grasps from the mesh file's frame: scale {}, shift {:?} m",
            source.scale, source.translation_m
        );
    }
    let fit = grasp_fit(&asset, &candidates)?;
    println!(
        "{} of {} grasps have the object between their pads",
        fit.grasps - fit.closing_on_nothing,
        fit.grasps
    );
    if !force {
        fit.check(&format!("grasp file {}", file.display()), &asset.manifest.name)?;
    }
    Ok((asset, candidates, origin))
}

/// The relabelled table's recording: the object and its grasps by outcome.
fn record(
    path: &std::path::Path,
    object: &ObjectAsset,
    table: &ngdf::grasps::GraspTable,
) -> anyhow::Result<()> {
    let name = &object.manifest.name;
    let rec = ngdf::log::Recording::create(
        path,
        "ngdf-grasps",
        &format!("grasps of {name}"),
        &[
            ("object", name.clone()),
            ("candidates", table.records.len().to_string()),
            ("command", "grasps relabel".into()),
        ],
    )?;
    let world = ngdf::log::paths::WORLD;
    let identity = ngdf::geometry::Pose::identity();
    ngdf::log::object::log_object(rec.stream(), world, &identity, &object.mesh, &[])?;
    ngdf::log::grasps::log_grasps(rec.stream(), world, &table.records, &table.manifest.summary)?;
    println!("wrote {}", rec.finish(ngdf::log::grasps::blueprint())?.display());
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
