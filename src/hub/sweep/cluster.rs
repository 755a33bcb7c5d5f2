//! The Slurm executor of a sweep: the server writes the sweep's plan into its sweep directory,
//! submits the job array with `sbatch`, follows the tasks with `squeue`, turns each result file into
//! a trial result as it lands (announced as `sweep_progress`, like a local trial), marks a task that
//! ended without a result failed with its log's tail, and cancels with `scancel`. The plan directory
//! and job id are stored, so after a restart the scheduler follows the same job and never submits a
//! finished trial again.

use std::time::Duration;

use super::plan::Plan;
use super::plan_dir::{self, StoredResult};
use super::{ClusterJob, Executor, Sweep, SweepError, SweepStatus, TrialResult, TrialState, slurm};
use crate::hub::Hub;
use crate::hub::repository::Record;

/// How often the scheduler asks the cluster about its tasks (a cancel is noticed at once).
const POLL: Duration = Duration::from_millis(500);
/// Lines of a failed task's log kept in its result.
const LOG_TAIL_LINES: usize = 20;

impl Hub {
    /// Whether a sweep may run on Slurm here: the server has a sweep directory and `sbatch` runs.
    pub(super) fn check_cluster(&self) -> Result<(), SweepError> {
        if self.options().sweep_dir.is_none() {
            return Err(SweepError::Executor(
                "executor \"slurm\" needs a server started with --sweep-dir (a directory every \
                 cluster node shares)"
                    .into(),
            ));
        }
        if !slurm::available() {
            return Err(SweepError::Executor(
                "executor \"slurm\": sbatch cannot be run on the server's host".into(),
            ));
        }
        Ok(())
    }

    /// Where a sweep's plan goes: its folder in the server's sweep directory (none without one).
    pub(super) fn cluster_plan_dir(&self, sweep: &str) -> Option<std::path::PathBuf> {
        self.options()
            .sweep_dir
            .as_ref()
            .map(|root| root.join(sweep))
    }

    /// Writes the sweep's plan (once) and submits every trial without a result as a job array.
    pub(super) fn submit_to_cluster(&self, sweep: &Sweep) -> Result<(), SweepError> {
        debug_assert_eq!(sweep.spec.executor, Executor::Slurm);
        let failed = |e: &dyn std::fmt::Display| SweepError::Executor(e.to_string());
        let cluster = match sweep.cluster() {
            Some(cluster) => cluster,
            None => {
                let dir = self
                    .cluster_plan_dir(&sweep.id)
                    .ok_or_else(|| SweepError::Executor("the server has no --sweep-dir".into()))?;
                let plan = Plan::new(sweep.spec.clone(), sweep.expansion.clone());
                let binary = std::env::current_exe().map_err(|e| failed(&e))?;
                let dir = plan_dir::write(&dir, &plan, &binary).map_err(|e| failed(&e))?;
                ClusterJob { dir, job: None }
            }
        };
        if cluster.job.is_some() {
            return Ok(());
        }
        // A trial whose result is already there (from before a crash) is not submitted again.
        let mut waiting = Vec::new();
        for (index, state) in sweep.trials().into_iter().enumerate() {
            if state != TrialState::Pending {
                continue;
            }
            match plan_dir::read_result(&cluster.dir, index) {
                StoredResult::Found(result) => self.trial_done(sweep, index, result),
                _ => waiting.push(index),
            }
        }
        if waiting.is_empty() {
            // Every result is already there: keep the plan, submit nothing.
            self.inner.recorder.record(Record::SweepCluster {
                id: sweep.id.clone(),
                cluster: cluster.clone(),
            });
            sweep.lock().cluster = Some(cluster);
            return Ok(());
        }
        let all = waiting.len() == sweep.expansion.trials.len();
        let job = slurm::submit(
            &plan_dir::script_path(&cluster.dir),
            (!all).then_some(waiting.as_slice()),
        )
        .map_err(|e| failed(&e))?;
        let cluster = ClusterJob {
            job: Some(job.clone()),
            ..cluster
        };
        self.inner.recorder.record(Record::SweepCluster {
            id: sweep.id.clone(),
            cluster: cluster.clone(),
        });
        sweep.lock().cluster = Some(cluster);
        for index in waiting {
            self.set_trial(sweep, index, TrialState::Submitted { job: job.clone() });
        }
        Ok(())
    }

    /// The scheduler of a sweep on Slurm: runs on its own thread until the sweep ends or the hub
    /// shuts down (the job goes on; a restarted server follows it again).
    pub(super) fn schedule_on_cluster(&self, sweep: &Sweep) {
        let mut seen = self.inner.changes();
        loop {
            if self.inner.shutting_down() {
                return;
            }
            if sweep.lock().cancelling {
                self.cancel_on_cluster(sweep);
                self.finish_sweep(sweep, SweepStatus::Cancelled);
                return;
            }
            if let Err(e) = self.submit_to_cluster(sweep) {
                self.fail_unfinished(sweep, &e.to_string());
            }
            self.follow_cluster(sweep);
            let progress = sweep.progress();
            if progress.pending == 0 && progress.running == 0 {
                self.finish_sweep(sweep, SweepStatus::Finished);
                return;
            }
            seen = self.inner.wait_for_changes(seen, POLL);
        }
    }

    /// Collects the results that landed; a task the cluster no longer lists that left no result
    /// failed (with how it ended, where the cluster keeps accounting, and its log's tail).
    fn follow_cluster(&self, sweep: &Sweep) {
        let Some(ClusterJob {
            dir,
            job: Some(job),
        }) = sweep.cluster()
        else {
            return;
        };
        let submitted: Vec<usize> = sweep
            .trials()
            .iter()
            .enumerate()
            .filter(|(_, t)| matches!(t, TrialState::Submitted { .. }))
            .map(|(i, _)| i)
            .collect();
        if submitted.is_empty() {
            return;
        }
        // Ask the queue before reading results: a task it no longer lists wrote its result (if any)
        // before leaving it, so the read below sees that result.
        let Ok(active) = slurm::active_tasks(&job) else {
            return; // The controller did not answer; ask again at the next poll.
        };
        let mut ended = None;
        for index in submitted {
            match plan_dir::read_result(&dir, index) {
                StoredResult::Found(result) => self.trial_done(sweep, index, result),
                _ if active.contains_key(&index) => {}
                stored => {
                    let how = ended
                        .get_or_insert_with(|| slurm::ended_tasks(&job))
                        .get(&index)
                        .map_or_else(String::new, |s| format!(" ({s})"));
                    let what = if stored == StoredResult::Unreadable {
                        "an unreadable result"
                    } else {
                        "no result"
                    };
                    let tail = plan_dir::log_tail(&dir, &job, index, LOG_TAIL_LINES);
                    let reason = format!(
                        "array task {job}_{index} ended{how} with {what}; log tail:\n{tail}"
                    );
                    let result = TrialResult::failed(&sweep.expansion.trials[index], reason);
                    self.trial_done(sweep, index, result);
                }
            }
        }
    }

    /// Cancels the job; trials whose result already landed keep it, the others are cancelled.
    fn cancel_on_cluster(&self, sweep: &Sweep) {
        if let Some(ClusterJob { job: Some(job), .. }) = sweep.cluster()
            && let Err(e) = slurm::cancel(&job)
        {
            tracing::warn!(sweep = %sweep.id, error = %e, "scancel failed");
        }
        let dir = sweep.cluster().map(|c| c.dir);
        for (index, state) in sweep.trials().into_iter().enumerate() {
            if matches!(state, TrialState::Done { .. }) {
                continue;
            }
            match dir.as_deref().map(|d| plan_dir::read_result(d, index)) {
                Some(StoredResult::Found(result)) => self.trial_done(sweep, index, result),
                _ => self.set_trial(sweep, index, TrialState::Cancelled),
            }
        }
    }

    /// Marks every trial without a result failed for `reason` (the job could not be submitted).
    fn fail_unfinished(&self, sweep: &Sweep, reason: &str) {
        for (index, state) in sweep.trials().into_iter().enumerate() {
            if matches!(state, TrialState::Pending | TrialState::Submitted { .. }) {
                let result = TrialResult::failed(&sweep.expansion.trials[index], reason.into());
                self.trial_done(sweep, index, result);
            }
        }
    }
}
