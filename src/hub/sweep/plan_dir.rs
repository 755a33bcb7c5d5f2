//! A sweep's plan directory on a filesystem every cluster node shares: `plan.json`, the Slurm
//! job-array script `slurm.sbatch`, one result file per finished trial under `results/`, the trial's
//! agent under `agents/` and each array task's log under `logs/`. `clausal sweep plan|trial|collect`
//! and the server's Slurm executor read and write it through these functions only.

use std::io::Write;
use std::path::{Path, PathBuf};

use super::plan::Plan;
use super::table::TrialResult;

/// Why the plan directory could not be used.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct PlanDirError(pub String);

fn io_error(what: &str, path: &Path, e: impl std::fmt::Display) -> PlanDirError {
    PlanDirError(format!("cannot {what} {}: {e}", path.display()))
}

/// Writes `bytes` to `path` atomically: a temporary file in the same directory, then a rename, so a
/// reader never sees half a file and a re-run simply replaces it.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), PlanDirError> {
    let name = path
        .file_name()
        .and_then(|n| n.to_str())
        .ok_or_else(|| PlanDirError(format!("{} names no file", path.display())))?;
    let temporary = path.with_file_name(format!(".{name}.tmp-{}", std::process::id()));
    let write = || -> std::io::Result<()> {
        let mut file = std::fs::File::create(&temporary)?;
        file.write_all(bytes)?;
        file.sync_all()
    };
    write().map_err(|e| io_error("write", &temporary, e))?;
    std::fs::rename(&temporary, path).map_err(|e| io_error("rename into", path, e))
}

/// The Slurm job-array script of a plan: one CPU per task, a log per task, task i runs trial i with
/// `binary` (or `$CLAUSAL` when the job's environment sets it).
pub fn sbatch_script(dir: &Path, plan: &Plan, binary: &Path) -> String {
    let last = plan.trials.len().saturating_sub(1);
    let name: String = plan
        .spec
        .name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect();
    format!(
        "#!/bin/bash\n\
         # Clausal sweep {name:?}: {n} trials, one array task each (written by `clausal sweep plan`).\n\
         # Submit: sbatch {dir}/slurm.sbatch   (clusters cap arrays at MaxArraySize, often 1001: give\n\
         # `--array=1000-1999` etc. on the sbatch command line to submit the rest in parts).\n\
         # Then: clausal sweep collect {dir}\n\
         #SBATCH --job-name=clausal-{name}\n\
         #SBATCH --array=0-{last}\n\
         #SBATCH --ntasks=1\n\
         #SBATCH --cpus-per-task=1\n\
         #SBATCH --requeue\n\
         #SBATCH --output={dir}/logs/%A_%a.out\n\
         set -euo pipefail\n\
         CLAUSAL=\"${{CLAUSAL:-{binary}}}\"\n\
         exec \"$CLAUSAL\" sweep trial \"{dir}\" \"$SLURM_ARRAY_TASK_ID\"\n",
        n = plan.trials.len(),
        dir = dir.display(),
        binary = binary.display(),
    )
}

/// Writes a plan and its job-array script into `dir` (created with its subfolders); returns the
/// directory's canonical path, which the script names.
pub fn write(dir: &Path, plan: &Plan, binary: &Path) -> Result<PathBuf, PlanDirError> {
    for sub in ["results", "agents", "logs"] {
        let path = dir.join(sub);
        std::fs::create_dir_all(&path).map_err(|e| io_error("create", &path, e))?;
    }
    let dir = std::fs::canonicalize(dir).map_err(|e| io_error("resolve", dir, e))?;
    let json = serde_json::to_vec_pretty(plan).expect("plans serialize");
    write_atomic(&dir.join("plan.json"), &json)?;
    write_atomic(
        &script_path(&dir),
        sbatch_script(&dir, plan, binary).as_bytes(),
    )?;
    Ok(dir)
}

/// The job-array script's path.
pub fn script_path(dir: &Path) -> PathBuf {
    dir.join("slurm.sbatch")
}

/// Reads and checks a plan.
pub fn read_plan(dir: &Path) -> Result<Plan, PlanDirError> {
    let path = dir.join("plan.json");
    let text = std::fs::read_to_string(&path).map_err(|e| io_error("read", &path, e))?;
    let plan: Plan = serde_json::from_str(&text)
        .map_err(|e| PlanDirError(format!("invalid plan {}: {e}", path.display())))?;
    plan.check()
        .map_err(|e| PlanDirError(format!("{}: {e}", path.display())))?;
    Ok(plan)
}

/// Where trial `index` writes its result.
pub fn result_path(dir: &Path, index: usize) -> PathBuf {
    dir.join("results").join(format!("{index}.json"))
}

/// Where trial `index` writes its finished agent (an export file).
pub fn agent_path(dir: &Path, index: usize) -> PathBuf {
    dir.join("agents").join(format!("{index}.json"))
}

/// What a trial's result file holds.
#[derive(Debug, Clone, PartialEq)]
pub enum StoredResult {
    /// No file yet.
    Missing,
    /// A file that is not a result of this trial.
    Unreadable,
    /// The trial's result.
    Found(TrialResult),
}

/// Reads trial `index`'s result file.
pub fn read_result(dir: &Path, index: usize) -> StoredResult {
    match std::fs::read(result_path(dir, index)) {
        Err(_) => StoredResult::Missing,
        Ok(bytes) => match serde_json::from_slice::<TrialResult>(&bytes) {
            Ok(result) if result.index == index => StoredResult::Found(result),
            _ => StoredResult::Unreadable,
        },
    }
}

/// The last `lines` lines of array task `index`'s log of job `job` (empty when it has none).
pub fn log_tail(dir: &Path, job: &str, index: usize, lines: usize) -> String {
    let path = dir.join("logs").join(format!("{job}_{index}.out"));
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let all: Vec<&str> = text.lines().collect();
    all[all.len().saturating_sub(lines)..].join("\n")
}
