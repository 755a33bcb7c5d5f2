//! Reading the database back at start: agents with their histories and checkpoints, sweeps with
//! their trials, idempotency keys. A row that does not parse is an error naming what it belongs to.

use rusqlite::OptionalExtension;

use super::columns::Columns;
use super::{Store, StoreError, open_connection};
use crate::hub::idempotency::{KeyRecord, KeyScope};
use crate::hub::reason::Reason;
use crate::hub::sweep::{ClusterJob, SweepRecord, SweepSpec, SweepStatus, SweepTag, TrialState};
use crate::hub::{AgentRecord, CheckpointRecord, Job, Recorder, Status, TrainRequest};
use crate::rl::AgentConfig;
use crate::timestamp::Timestamp;

impl Store {
    /// Reads every stored agent with its history and checkpoint, in creation order.
    pub fn load_agents(&self) -> Result<Vec<AgentRecord>, StoreError> {
        let _ = self.flush();
        let conn = open_connection(&self.path)?;
        let mut agents = Vec::new();
        let mut stmt = conn.prepare(
            "SELECT id, name, preset, config, status, reason, created_at, sweep, job, episodes, steps
             FROM agents ORDER BY seq",
        )?;
        let rows = stmt.query_map([], |r| {
            Ok((
                r.get::<_, String>(0)?,
                r.get::<_, Option<String>>(1)?,
                r.get::<_, Option<String>>(2)?,
                r.get::<_, String>(3)?,
                r.get::<_, String>(4)?,
                r.get::<_, Option<String>>(5)?,
                r.get::<_, f64>(6)?,
                r.get::<_, Option<String>>(7)?,
                r.get::<_, Option<String>>(8)?,
                r.get::<_, i64>(9)? as u64,
                r.get::<_, i64>(10)? as u64,
            ))
        })?;
        for row in rows {
            let (
                id,
                name,
                preset,
                config,
                status,
                reason,
                created_at,
                sweep,
                job,
                at_episodes,
                at_steps,
            ) = row?;
            let columns = Columns {
                owner: format!("agent {id}"),
            };
            let corrupt = |what, e: &dyn std::fmt::Display| columns.corrupt(what, e);
            let config: AgentConfig = columns.json("config", &config)?;
            let status: Status = columns.name("status", status)?;
            let sweep: Option<SweepTag> = columns.optional("sweep", sweep)?;
            let job = job
                .map(|j| parse_job(&j, at_episodes, at_steps))
                .transpose()
                .map_err(|err| corrupt("job", &err))?;
            let checkpoint = conn
                .query_row(
                    "SELECT episodes, steps, job_remaining, data FROM checkpoints WHERE agent_id = ?1",
                    [&id],
                    |r| {
                        Ok((
                            r.get::<_, i64>(0)? as u64,
                            r.get::<_, i64>(1)? as u64,
                            r.get::<_, Option<String>>(2)?,
                            r.get::<_, Vec<u8>>(3)?,
                        ))
                    },
                )
                .optional()?;
            let checkpoint = match checkpoint {
                Some((episodes, steps, job, data)) => {
                    let job = job
                        .map(|j| parse_job(&j, episodes, steps))
                        .transpose()
                        .map_err(|err| corrupt("job", &err))?;
                    Some(CheckpointRecord {
                        episodes,
                        steps,
                        job,
                        data,
                    })
                }
                None => None,
            };
            let mut episodes = Vec::new();
            let mut q =
                conn.prepare("SELECT report FROM episodes WHERE agent_id = ?1 ORDER BY episode")?;
            for report in q.query_map([&id], |r| r.get::<_, String>(0))? {
                episodes.push(columns.json("episode", &report?)?);
            }
            let mut evaluations = Vec::new();
            let mut q =
                conn.prepare("SELECT report FROM evaluations WHERE agent_id = ?1 ORDER BY seq")?;
            for report in q.query_map([&id], |r| r.get::<_, String>(0))? {
                evaluations.push(columns.json("evaluation", &report?)?);
            }
            let data = |table: &str| {
                conn.query_row(
                    &format!("SELECT data FROM {table} WHERE agent_id = ?1"),
                    [&id],
                    |r| r.get::<_, String>(0),
                )
                .optional()
            };
            let policy = columns.optional("policy", data("policies")?)?;
            let derivation = columns.optional("derivation", data("derivations")?)?;
            agents.push(AgentRecord {
                policy,
                derivation,
                id,
                name,
                preset,
                sweep,
                config,
                status,
                reason: reason.as_deref().map(Reason::from_stored),
                job,
                created_at: Timestamp::from_unix_seconds(created_at),
                checkpoint,
                episodes,
                evaluations,
            });
        }
        Ok(agents)
    }

    /// Reads every stored sweep with its trials' states, in creation order.
    pub fn load_sweep_records(&self) -> Result<Vec<SweepRecord>, StoreError> {
        let _ = self.flush();
        let conn = open_connection(&self.path)?;
        let mut stmt =
            conn.prepare("SELECT id, spec, status, created_at, cluster FROM sweeps ORDER BY seq")?;
        let rows = stmt
            .query_map([], |r| {
                Ok((
                    r.get::<_, String>(0)?,
                    r.get::<_, String>(1)?,
                    r.get::<_, String>(2)?,
                    r.get::<_, f64>(3)?,
                    r.get::<_, Option<String>>(4)?,
                ))
            })?
            .collect::<Result<Vec<_>, _>>()?;
        let mut sweeps = Vec::new();
        for (id, spec, status, created_at, cluster) in rows {
            let columns = Columns {
                owner: format!("sweep {id}"),
            };
            let spec: SweepSpec = columns.json("sweep spec", &spec)?;
            let status: SweepStatus = columns.name("sweep status", status)?;
            let cluster: Option<ClusterJob> = columns.optional("sweep cluster job", cluster)?;
            let mut q = conn.prepare(
                "SELECT trial, state FROM sweep_trials WHERE sweep_id = ?1 ORDER BY trial",
            )?;
            let mut trials = Vec::new();
            for row in q.query_map([&id], |r| Ok((r.get::<_, i64>(0)?, r.get::<_, String>(1)?)))? {
                let (trial, state) = row?;
                let state: TrialState = columns.json("sweep trial", &state)?;
                trials.push((trial as usize, state));
            }
            sweeps.push(SweepRecord {
                id,
                spec,
                status,
                created_at: Timestamp::from_unix_seconds(created_at),
                trials,
                cluster,
            });
        }
        Ok(sweeps)
    }

    /// Every stored idempotency key (expired ones too: the hub drops those).
    pub fn idempotency_keys(&self) -> Result<Vec<KeyRecord>, StoreError> {
        let _ = self.flush();
        let conn = open_connection(&self.path)?;
        let mut stmt = conn.prepare(
            "SELECT scope, key, fingerprint, resource, created_at FROM idempotency_keys",
        )?;
        let rows = stmt
            .query_map([], |r| {
                Ok((
                    r.get::<_, String>(0)?,
                    r.get::<_, String>(1)?,
                    r.get::<_, String>(2)?,
                    r.get::<_, String>(3)?,
                    r.get::<_, f64>(4)?,
                ))
            })?
            .collect::<Result<Vec<_>, _>>()?;
        Ok(rows
            .into_iter()
            .filter_map(|(scope, key, fingerprint, resource, created_at)| {
                Some(KeyRecord {
                    scope: KeyScope::parse(&scope)?,
                    key,
                    fingerprint,
                    resource,
                    created_at: Timestamp::from_unix_seconds(created_at),
                })
            })
            .collect())
    }

    /// The ids of every stored agent.
    pub fn agent_ids(&self) -> Result<Vec<String>, StoreError> {
        let _ = self.flush();
        let conn = open_connection(&self.path)?;
        let mut stmt = conn.prepare("SELECT id FROM agents ORDER BY seq")?;
        let ids = stmt
            .query_map([], |r| r.get::<_, String>(0))?
            .collect::<Result<Vec<_>, _>>()?;
        Ok(ids)
    }
}

/// A stored job: a [`Job`], or (databases written before jobs kept their start) the remaining
/// request, which starts at the checkpoint's counters.
fn parse_job(text: &str, episodes: u64, steps: u64) -> Result<Job, serde_json::Error> {
    serde_json::from_str::<Job>(text).or_else(|e| {
        serde_json::from_str::<TrainRequest>(text)
            .map(|request| Job::start(request, episodes, steps))
            .map_err(|_| e)
    })
}
