//! `ngdf jobs`

use std::path::PathBuf;

use anyhow::Context;
use ngdf::jobs::slurm::SlurmOptions;
use ngdf::jobs::{JobConfig, Plan, ShardOutcome};

/// Arguments of `ngdf jobs`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, clap::Subcommand)]
enum Command {
    /// Turn a job config (or Table I's TOML) into a plan folder of independent shards.
    Plan {
        /// The config (TOML).
        config: PathBuf,
        /// The plan folder to write.
        #[arg(long)]
        out: PathBuf,
        /// The config is Table I's (`experiments/configs/table1/*.toml`): plan its stages up to its models into its cache.
        #[arg(long)]
        table1: bool,
        /// Replace another plan already in the folder.
        #[arg(long)]
        replace: bool,
    },
    /// Run one shard (what every executor runs); a finished shard does nothing.
    Shard {
        /// The plan folder.
        plan: PathBuf,
        /// The shard's index.
        #[arg(long)]
        index: usize,
    },
    /// The local executor: every unfinished shard in turn, then a summary (exit 1 if any failed).
    Run {
        /// The plan folder.
        plan: PathBuf,
    },
    /// Each shard's state: done, failed (with its error) or not run.
    Status {
        /// The plan folder.
        plan: PathBuf,
    },
    /// Check every shard and write the combined artifact to PLAN/merged (refused if any is unfinished).
    Merge {
        /// The plan folder.
        plan: PathBuf,
    },
    /// Write an `sbatch --array` script for the plan (Slurm runs the shards).
    Slurm {
        /// The plan folder, as the compute nodes see it.
        plan: PathBuf,
        /// The script to write.
        #[arg(long)]
        out: PathBuf,
        /// The ngdf binary, as the compute nodes see it.
        #[arg(long, default_value = "ngdf")]
        ngdf: String,
        /// Cores per shard.
        #[arg(long, default_value_t = 1)]
        cpus_per_task: usize,
        /// At most this many shards at once.
        #[arg(long)]
        max_parallel: Option<usize>,
        /// Time limit per shard.
        #[arg(long, default_value = "02:00:00")]
        time: String,
        /// Memory per shard.
        #[arg(long, default_value = "4G")]
        mem: String,
        /// Partition.
        #[arg(long)]
        partition: Option<String>,
        /// Attempts per shard inside its task.
        #[arg(long, default_value_t = 2)]
        attempts: usize,
    },
}

pub fn run(args: Args) -> anyhow::Result<()> {
    match args.command {
        Command::Plan { config, out, table1, replace } => plan(&config, &out, table1, replace),
        Command::Shard { plan: dir, index } => shard(&dir, index),
        Command::Run { plan: dir } => run_all(&dir),
        Command::Status { plan: dir } => status(&dir),
        Command::Merge { plan: dir } => merge(&dir),
        Command::Slurm {
            plan: dir,
            out,
            ngdf,
            cpus_per_task,
            max_parallel,
            time,
            mem,
            partition,
            attempts,
        } => {
            let plan = Plan::load(&dir)?;
            let options = SlurmOptions { ngdf, cpus_per_task, max_parallel, time, mem, partition, attempts };
            let text = ngdf::jobs::slurm::script(&dir, &plan, &options)?;
            let script = |p: &std::path::Path| {
                ngdf::io::input::read_input_text(p, ngdf::io::input::InputKind::Text)
                    .is_ok_and(|t| t.contains("#SBATCH"))
            };
            ngdf::io::check_replaceable(&out, "a Slurm script", &script)?;
            ngdf::io::write_atomic(&out, text.as_bytes())?;
            println!(
                "{}: {} array tasks; submit with `sbatch {}`",
                out.display(),
                plan.shards.len(),
                out.display()
            );
            Ok(())
        }
    }
}

/// `ngdf jobs plan`.
fn plan(config: &std::path::Path, out: &std::path::Path, table1: bool, replace: bool) -> anyhow::Result<()> {
    let text = ngdf::io::read_toml_text(config).with_context(|| format!("{}", config.display()))?;
    let what = config.display().to_string();
    let config = if table1 {
        JobConfig::from_table1(&ngdf::pipeline::table1::Table1Config::from_toml(&text, &what)?)?
    } else {
        JobConfig::from_toml(&text, &what)?
    };
    let plan = Plan::new(&config)?;
    let path = plan.write(out, replace)?;
    println!("{}: {} shards, store {}", path.display(), plan.shards.len(), plan.store(out).display());
    let trials = plan.shards.len() * config.candidates;
    let pace = ngdf::grasps::relabel::TRIALS_PER_CORE_S;
    let one_core = std::time::Duration::from_secs_f64(trials as f64 / pace);
    println!(
        "{trials} shaking trials in all: about {} on one core at {pace} trials/s, before training sets and training",
        indicatif::HumanDuration(one_core)
    );
    Ok(())
}

/// `ngdf jobs shard`.
fn shard(dir: &std::path::Path, index: usize) -> anyhow::Result<()> {
    let plan = Plan::load(dir)?;
    let started = std::time::Instant::now();
    let name = &plan.shard(index)?.name;
    let outcome = ngdf::jobs::run_shard(dir, &plan, index, &mut |stage| {
        eprintln!("shard {index} ({name}): {stage} from {:.1} s", started.elapsed().as_secs_f64());
    })?;
    let r = outcome.receipt();
    let verb = match outcome {
        ShardOutcome::Ran(_) => "done",
        ShardOutcome::AlreadyDone(_) => "already done, nothing to do",
    };
    println!(
        "shard {index} ({}): {verb} in {:.1} s: {} trials ({} held), {} training sets, {} models",
        r.name,
        started.elapsed().as_secs_f64(),
        r.trials,
        r.held,
        r.datasets.len(),
        r.models.len()
    );
    Ok(())
}

/// `ngdf jobs run`: every shard on this machine.
fn run_all(dir: &std::path::Path) -> anyhow::Result<()> {
    let plan = Plan::load(dir)?;
    let started = std::time::Instant::now();
    let results = ngdf::jobs::run_local(dir, &plan, &mut |shard, r| match r {
        Ok(o) => println!(
            "shard {} ({}): {} ({} trials), {:.1} s so far",
            shard.index,
            shard.name,
            if matches!(o, ShardOutcome::Ran(_)) { "done" } else { "already done" },
            o.receipt().trials,
            started.elapsed().as_secs_f64()
        ),
        Err(e) => eprintln!("shard {} ({}): failed: {e}", shard.index, shard.name),
    });
    let failed = results.iter().filter(|r| r.is_err()).count();
    if failed > 0 {
        anyhow::bail!(
            "{failed} of {} shards failed (errors in {}/shards/shard-K.error); run again to retry them",
            results.len(),
            dir.display()
        );
    }
    println!("all {} shards done in {:.1} s", results.len(), started.elapsed().as_secs_f64());
    Ok(())
}

/// `ngdf jobs status`.
fn status(dir: &std::path::Path) -> anyhow::Result<()> {
    let plan = Plan::load(dir)?;
    let faults = ngdf::jobs::shard_faults(dir, &plan);
    for shard in &plan.shards {
        match faults.iter().find(|f| f.index == shard.index) {
            Some(f) => println!("shard {} ({}): {}", shard.index, shard.name, f.why),
            None => println!("shard {} ({}): done", shard.index, shard.name),
        }
    }
    println!("{} of {} shards done", plan.shards.len() - faults.len(), plan.shards.len());
    Ok(())
}

/// `ngdf jobs merge`.
fn merge(dir: &std::path::Path) -> anyhow::Result<()> {
    let plan = Plan::load(dir)?;
    let (merged, out) = ngdf::jobs::merge(dir, &plan)?;
    let m = &merged.manifest;
    println!(
        "{}: {} shards, {} trials ({} held), grasps.parquet sha256 {}",
        out.display(),
        m.shards.len(),
        m.trials,
        m.held,
        m.grasps_sha256
    );
    Ok(())
}
