//! The Slurm executor: an `sbatch --array` script over a plan's shards, and the merge as a job
//! that waits for the array.

use std::path::Path;

use super::Plan;
use crate::{Error, Result};

/// Settings of the generated script.
#[derive(Debug, Clone, PartialEq)]
pub struct SlurmOptions {
    /// The `ngdf` binary as the compute nodes see it.
    pub ngdf: String,
    /// Cores per shard (`--cpus-per-task`, and rayon's threads inside it).
    pub cpus_per_task: usize,
    /// At most this many shards at once (`%N` of `--array`; `None`: as many as Slurm gives).
    pub max_parallel: Option<usize>,
    /// Time limit per shard (`--time`, Slurm's format).
    pub time: String,
    /// Memory per shard (`--mem`).
    pub mem: String,
    /// Partition (`--partition`), if any.
    pub partition: Option<String>,
    /// Attempts per shard inside its task before the task fails (a killed attempt resumes).
    pub attempts: usize,
}

impl Default for SlurmOptions {
    fn default() -> Self {
        SlurmOptions {
            ngdf: "ngdf".into(),
            cpus_per_task: 1,
            max_parallel: None,
            time: "02:00:00".into(),
            mem: "4G".into(),
            partition: None,
            attempts: 2,
        }
    }
}

/// Quotes `s` for a POSIX shell.
fn quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

/// The `sbatch` array script of the plan in `dir` (`dir` as the compute nodes see it: a shared
/// filesystem). Each array task runs its shard (`ngdf jobs shard DIR --index $SLURM_ARRAY_TASK_ID`)
/// up to `attempts` times, its stderr in `logs/shard-K.stderr`; `--requeue` lets Slurm rerun a
/// task whose node failed. Submitting the script again reruns only what has no receipt.
pub fn script(dir: &Path, plan: &Plan, options: &SlurmOptions) -> Result<String> {
    if plan.shards.is_empty() {
        return Err(Error::invalid("Slurm script", "the plan has no shard"));
    }
    if options.cpus_per_task == 0 || options.attempts == 0 || options.max_parallel == Some(0) {
        return Err(Error::invalid(
            "Slurm script options",
            "cpus per task, attempts and the parallel limit must each be at least 1",
        ));
    }
    let dir_s = dir
        .to_str()
        .ok_or_else(|| Error::invalid(format!("plan folder {}", dir.display()), "is not UTF-8"))?;
    let last = plan.shards.len() - 1;
    let array = match options.max_parallel {
        Some(m) => format!("0-{last}%{m}"),
        None => format!("0-{last}"),
    };
    let mut s = String::new();
    s.push_str("#!/bin/bash\n");
    s.push_str(&format!("# ngdf jobs: {} shards of the plan in {dir_s}\n", plan.shards.len()));
    s.push_str("# Submit: sbatch THIS_FILE; then the merge, once the array is done:\n");
    s.push_str(&format!(
        "#   sbatch --dependency=afterany:JOBID --wrap {}\n",
        quote(&format!("{} jobs merge {}", options.ngdf, quote(dir_s)))
    ));
    s.push_str("#SBATCH --job-name=ngdf-shards\n");
    s.push_str(&format!("#SBATCH --array={array}\n"));
    s.push_str(&format!("#SBATCH --cpus-per-task={}\n", options.cpus_per_task));
    s.push_str(&format!("#SBATCH --mem={}\n", options.mem));
    s.push_str(&format!("#SBATCH --time={}\n", options.time));
    if let Some(p) = &options.partition {
        s.push_str(&format!("#SBATCH --partition={p}\n"));
    }
    s.push_str(&format!("#SBATCH --output={dir_s}/logs/shard-%a.stdout\n"));
    s.push_str(&format!("#SBATCH --error={dir_s}/logs/shard-%a.stderr\n"));
    s.push_str("#SBATCH --requeue\n");
    s.push_str("set -u\n");
    s.push_str("export RAYON_NUM_THREADS=\"${SLURM_CPUS_PER_TASK:-1}\"\n");
    s.push_str(&format!("for attempt in $(seq 1 {}); do\n", options.attempts));
    s.push_str(&format!(
        "    {} jobs shard {} --index \"$SLURM_ARRAY_TASK_ID\" && exit 0\n",
        quote(&options.ngdf),
        quote(dir_s)
    ));
    s.push_str("    echo \"ngdf jobs: shard $SLURM_ARRAY_TASK_ID attempt $attempt failed\" >&2\n");
    s.push_str("done\n");
    s.push_str("exit 1\n");
    Ok(s)
}
