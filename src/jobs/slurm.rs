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

impl SlurmOptions {
    /// Checks every value that goes into the script: the time and memory in Slurm's own formats,
    /// a partition name of letters, digits and `_.-`, the binary's path without control
    /// characters, and counts within sense; the error names the option, its value (cut) and the
    /// form it must have. Nothing with a newline or shell syntax reaches an `#SBATCH` line.
    pub fn check(&self) -> Result<()> {
        let bad = |name: &str, value: &str, why: &str| {
            let shown: String = value.chars().take(40).collect();
            Err(Error::invalid(format!("Slurm option --{name} {shown:?}"), why.to_string()))
        };
        if !is_slurm_time(&self.time) {
            return bad(
                "time",
                &self.time,
                "is not a Slurm time (MM, MM:SS, HH:MM:SS, D-HH, D-HH:MM, D-HH:MM:SS or UNLIMITED)",
            );
        }
        if !is_slurm_mem(&self.mem) {
            return bad(
                "mem",
                &self.mem,
                "is not a Slurm memory size (a whole number, optionally K, M, G or T)",
            );
        }
        if let Some(p) = &self.partition
            && (!(1..=64).contains(&p.len())
                || !p.chars().all(|c| c.is_ascii_alphanumeric() || "_.-".contains(c)))
        {
            return bad("partition", p, "is not a partition name (1-64 letters, digits, `_`, `.` or `-`)");
        }
        if self.ngdf.is_empty() || self.ngdf.chars().any(char::is_control) {
            return bad("ngdf", &self.ngdf, "must be a path without control characters (newlines)");
        }
        if !(1..=1024).contains(&self.cpus_per_task) {
            return bad("cpus-per-task", &self.cpus_per_task.to_string(), "is not in 1..=1024");
        }
        if !(1..=100).contains(&self.attempts) {
            return bad("attempts", &self.attempts.to_string(), "is not in 1..=100");
        }
        if let Some(m) = self.max_parallel
            && !(1..=1_000_000).contains(&m)
        {
            return bad("max-parallel", &m.to_string(), "is not in 1..=1000000");
        }
        Ok(())
    }
}

/// Whether `t` is one of Slurm's time formats.
fn is_slurm_time(t: &str) -> bool {
    if matches!(t.to_ascii_lowercase().as_str(), "unlimited" | "infinite") {
        return true;
    }
    let number = |s: &str| (1..=6).contains(&s.len()) && s.bytes().all(|b| b.is_ascii_digit());
    let (days, rest) = match t.split_once('-') {
        Some((d, r)) => (Some(d), r),
        None => (None, t),
    };
    if days.is_some_and(|d| !number(d)) {
        return false;
    }
    let parts: Vec<&str> = rest.split(':').collect();
    (1..=3).contains(&parts.len()) && parts.iter().all(|p| number(p))
}

/// Whether `m` is a Slurm memory size.
fn is_slurm_mem(m: &str) -> bool {
    let digits = m.trim_end_matches(|c: char| "KMGTkmgt".contains(c));
    m.len() - digits.len() <= 1
        && (1..=12).contains(&digits.len())
        && digits.bytes().all(|b| b.is_ascii_digit())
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
    options.check()?;
    let dir_s = dir
        .to_str()
        .ok_or_else(|| Error::invalid(format!("plan folder {}", dir.display()), "is not UTF-8"))?;
    if dir_s.chars().any(char::is_control) {
        return Err(Error::invalid(
            format!("plan folder {dir_s:?}"),
            "has a control character (a newline) in its path: it would break the script's #SBATCH lines",
        ));
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_slurms_own_formats_reach_the_script() {
        for t in ["30", "30:00", "02:00:00", "1-12", "1-12:30", "2-00:00:00", "UNLIMITED"] {
            assert!(is_slurm_time(t), "{t}");
        }
        for t in ["", "soon; rm -rf /", "1:2:3:4", "$(reboot)", "02:00:00\n#SBATCH --x", "-1", "1-"] {
            assert!(!is_slurm_time(t), "{t}");
        }
        for m in ["4G", "4000", "512M", "1t"] {
            assert!(is_slurm_mem(m), "{m}");
        }
        for m in ["", "$(reboot)", "4GB", "G", "4 G", "4G\n"] {
            assert!(!is_slurm_mem(m), "{m}");
        }
        let ok = SlurmOptions::default();
        assert!(ok.check().is_ok());
        let e = SlurmOptions { time: "soon; rm -rf /".into(), ..ok.clone() }.check().unwrap_err().to_string();
        assert!(e.contains("--time") && e.contains("soon; rm -rf /") && e.contains("HH:MM:SS"), "{e}");
        let e = SlurmOptions { mem: "$(reboot)".into(), ..ok.clone() }.check().unwrap_err().to_string();
        assert!(e.contains("--mem") && e.contains("memory size"), "{e}");
        let e = SlurmOptions { partition: Some("gpu\n#SBATCH".into()), ..ok.clone() }.check().unwrap_err();
        assert!(e.to_string().contains("--partition"), "{e}");
        let e = SlurmOptions { ngdf: "ngdf\nrm".into(), ..ok.clone() }.check().unwrap_err();
        assert!(e.to_string().contains("control characters"), "{e}");
        let e = SlurmOptions { cpus_per_task: 1_000_000_000, ..ok.clone() }.check().unwrap_err();
        assert!(e.to_string().contains("1..=1024"), "{e}");
        // A huge value is shown cut.
        let e = SlurmOptions { time: "9".repeat(100_000), ..ok }.check().unwrap_err().to_string();
        assert!(e.len() < 300, "{} bytes", e.len());
    }
}
