//! The Slurm commands the server's Slurm executor runs: `sbatch` to submit a plan's job array,
//! `squeue` to see which array tasks are still queued or running, `sacct` (where the cluster keeps
//! accounting) for how a task ended, and `scancel`. Each is a blocking child process: call these from
//! a sweep's scheduler thread, never on the async runtime.

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

/// Why a Slurm command failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{command}: {message}")]
pub struct SlurmError {
    /// The command line's first words.
    pub command: String,
    /// What went wrong (its standard error, or why it could not start).
    pub message: String,
}

fn run(program: &str, args: &[&str]) -> Result<String, SlurmError> {
    let failed = |message: String| SlurmError {
        command: format!("{program} {}", args.first().copied().unwrap_or_default()),
        message,
    };
    let output = Command::new(program)
        .args(args)
        .output()
        .map_err(|e| failed(e.to_string()))?;
    if output.status.success() {
        Ok(String::from_utf8_lossy(&output.stdout).into_owned())
    } else {
        let stderr = String::from_utf8_lossy(&output.stderr);
        Err(failed(format!("{} ({})", stderr.trim(), output.status)))
    }
}

/// Whether `sbatch` can be run here (it is on the PATH and answers `--version`).
pub fn available() -> bool {
    run("sbatch", &["--version"]).is_ok()
}

/// Submits `script` as a job array of the given task indices (all of the script's when `None`);
/// returns the job id.
pub fn submit(script: &Path, tasks: Option<&[usize]>) -> Result<String, SlurmError> {
    let array = tasks.map(|t| {
        let list: Vec<String> = t.iter().map(usize::to_string).collect();
        format!("--array={}", list.join(","))
    });
    let script = script.to_string_lossy();
    let mut args = vec!["--parsable"];
    if let Some(array) = &array {
        args.push(array);
    }
    args.push(&script);
    let out = run("sbatch", &args)?;
    // `--parsable` prints `jobid` or `jobid;cluster`.
    let job = out.trim().split(';').next().unwrap_or_default().to_string();
    if job.is_empty() || !job.chars().all(|c| c.is_ascii_digit()) {
        return Err(SlurmError {
            command: "sbatch".into(),
            message: format!("unexpected answer {:?}", out.trim()),
        });
    }
    Ok(job)
}

/// The array tasks of `job` that are still queued, running or requeued, with their state
/// (`PENDING`, `RUNNING`, …), by task index.
pub fn active_tasks(job: &str) -> Result<BTreeMap<usize, String>, SlurmError> {
    let out = run("squeue", &["-h", "-r", "-j", job, "-o", "%i %T"])?;
    Ok(parse_squeue(job, &out))
}

fn parse_squeue(job: &str, out: &str) -> BTreeMap<usize, String> {
    let prefix = format!("{job}_");
    out.lines()
        .filter_map(|line| {
            let (id, state) = line.trim().split_once(' ')?;
            let index = id.strip_prefix(&prefix)?.parse().ok()?;
            Some((index, state.trim().to_string()))
        })
        .collect()
}

/// How each ended array task of `job` ended (`COMPLETED`, `FAILED`, `CANCELLED`, …, with its exit
/// code), by task index; empty where the cluster keeps no accounting.
pub fn ended_tasks(job: &str) -> BTreeMap<usize, String> {
    let Ok(out) = run(
        "sacct",
        &["-n", "-P", "-X", "-j", job, "-o", "JobID,State,ExitCode"],
    ) else {
        return BTreeMap::new();
    };
    let prefix = format!("{job}_");
    out.lines()
        .filter_map(|line| {
            let mut fields = line.split('|');
            let index = fields.next()?.strip_prefix(&prefix)?.parse().ok()?;
            let state = fields.next()?;
            let code = fields.next().unwrap_or_default();
            Some((index, format!("{state} (exit {code})")))
        })
        .collect()
}

/// Cancels every task of `job` still queued or running.
pub fn cancel(job: &str) -> Result<(), SlurmError> {
    run("scancel", &[job]).map(|_| ())
}

#[cfg(test)]
mod tests {
    use super::parse_squeue;

    #[test]
    fn squeue_lines_of_other_jobs_and_unexpanded_ranges_are_skipped() {
        let out = "17_0 RUNNING\n17_3 PENDING\n18_1 RUNNING\n17_[4-5] PENDING\n";
        let tasks = parse_squeue("17", out);
        assert_eq!(tasks.len(), 2);
        assert_eq!(tasks[&0], "RUNNING");
        assert_eq!(tasks[&3], "PENDING");
    }
}
