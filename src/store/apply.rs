//! One record written inside a transaction: the SQL of each stored thing, its values serialized
//! here, on the writer thread, so whoever records never waits for JSON.

use rusqlite::params;

use super::columns::json;

use crate::hub::Record;
use crate::hub::reason::Reason;
use crate::hub::sweep::SweepStatus;
use crate::timestamp::Timestamp;

/// Executes one record inside `tx`.
pub(super) fn apply(
    tx: &rusqlite::Transaction<'_>,
    record: &Record,
) -> Result<(), rusqlite::Error> {
    let now = || Timestamp::now().unix_seconds();
    match record {
        Record::AgentCreated {
            id,
            name,
            preset,
            sweep,
            config,
            created_at,
        } => {
            tx.execute(
                "INSERT OR REPLACE INTO agents (id, seq, name, preset, config, status, created_at, updated_at, sweep)
                 VALUES (?1, (SELECT COALESCE(MAX(seq), 0) + 1 FROM agents), ?2, ?3, ?4, 'created', ?5, ?5, ?6)",
                params![id, name, preset, json(config), created_at.unix_seconds(), sweep.as_ref().map(json)],
            )?;
        }
        Record::SweepCreated {
            id,
            spec,
            created_at,
        } => {
            tx.execute(
                "INSERT OR REPLACE INTO sweeps (id, seq, spec, status, created_at, updated_at)
                 VALUES (?1, (SELECT COALESCE(MAX(seq), 0) + 1 FROM sweeps), ?2, 'running', ?3, ?3)",
                params![id, json(spec), created_at.unix_seconds()],
            )?;
        }
        Record::SweepTrial { id, index, state } => {
            tx.execute(
                "INSERT OR REPLACE INTO sweep_trials (sweep_id, trial, state) SELECT ?1, ?2, ?3
                 WHERE EXISTS (SELECT 1 FROM sweeps WHERE id = ?1)",
                params![id, *index as i64, json(state)],
            )?;
        }
        Record::SweepStatus { id, status } => {
            let status = match status {
                SweepStatus::Running => "running",
                SweepStatus::Finished => "finished",
                SweepStatus::Cancelled => "cancelled",
            };
            tx.execute(
                "UPDATE sweeps SET status = ?2, updated_at = ?3 WHERE id = ?1",
                params![id, status, now()],
            )?;
        }
        Record::SweepDeleted { id } => {
            tx.execute("DELETE FROM sweeps WHERE id = ?1", [id])?;
        }
        Record::SweepCluster { id, cluster } => {
            tx.execute(
                "UPDATE sweeps SET cluster = ?2, updated_at = ?3 WHERE id = ?1",
                params![id, json(cluster), now()],
            )?;
        }
        Record::IdempotencyKey(key) => {
            let created_at = key.created_at.unix_seconds();
            // Expired keys go as new ones come, so the table holds about a day of creates.
            tx.execute(
                "DELETE FROM idempotency_keys WHERE created_at < ?1",
                params![created_at - crate::hub::idempotency::KEY_LIFETIME_SECONDS],
            )?;
            tx.execute(
                "INSERT OR REPLACE INTO idempotency_keys
                 (scope, key, fingerprint, resource, created_at) VALUES (?1, ?2, ?3, ?4, ?5)",
                params![
                    key.scope.as_str(),
                    key.key,
                    key.fingerprint,
                    key.resource,
                    created_at
                ],
            )?;
        }
        Record::Derivation { id, derivation } => {
            tx.execute(
                "INSERT OR REPLACE INTO derivations (agent_id, data) SELECT ?1, ?2
                 WHERE EXISTS (SELECT 1 FROM agents WHERE id = ?1)",
                params![id, json(derivation)],
            )?;
        }
        Record::Policy { id, policy } => {
            tx.execute(
                "INSERT OR REPLACE INTO policies (agent_id, data, created_at) SELECT ?1, ?2, ?3
                 WHERE EXISTS (SELECT 1 FROM agents WHERE id = ?1)",
                params![id, json(&**policy), now()],
            )?;
        }
        Record::Status {
            id,
            status,
            reason,
            job,
            episodes,
            steps,
        } => {
            tx.execute(
                "UPDATE agents SET status = ?2, reason = ?3, job = ?4, episodes = ?5, steps = ?6, updated_at = ?7
                 WHERE id = ?1",
                params![
                    id,
                    status.name(),
                    reason.as_ref().map(Reason::to_stored),
                    job.as_ref().map(json),
                    *episodes as i64,
                    *steps as i64,
                    now()
                ],
            )?;
        }
        Record::Episode { id, report } => {
            tx.execute(
                "INSERT OR REPLACE INTO episodes (agent_id, episode, report) SELECT ?1, ?2, ?3
                 WHERE EXISTS (SELECT 1 FROM agents WHERE id = ?1)",
                params![id, report.episode as i64, json(report)],
            )?;
        }
        Record::Evaluation { id, report } => {
            tx.execute(
                "INSERT INTO evaluations (agent_id, seq, after_episode, report)
                 SELECT ?1, (SELECT COALESCE(MAX(seq), 0) + 1 FROM evaluations WHERE agent_id = ?1), ?2, ?3
                 WHERE EXISTS (SELECT 1 FROM agents WHERE id = ?1)",
                params![id, report.after_episode as i64, json(report)],
            )?;
        }
        Record::Checkpoint {
            id,
            episodes,
            steps,
            job,
            data,
        } => {
            tx.execute(
                "INSERT OR REPLACE INTO checkpoints (agent_id, episodes, steps, job_remaining, created_at, data)
                 SELECT ?1, ?2, ?3, ?4, ?5, ?6 WHERE EXISTS (SELECT 1 FROM agents WHERE id = ?1)",
                params![id, *episodes as i64, *steps as i64, job.as_ref().map(json), now(), data.as_slice()],
            )?;
        }
        Record::Truncate { id, episodes } => {
            tx.execute(
                "DELETE FROM episodes WHERE agent_id = ?1 AND episode > ?2",
                params![id, *episodes as i64],
            )?;
            tx.execute(
                "DELETE FROM evaluations WHERE agent_id = ?1 AND after_episode > ?2",
                params![id, *episodes as i64],
            )?;
        }
        Record::Deleted { id } => {
            tx.execute("DELETE FROM agents WHERE id = ?1", [id])?;
        }
        Record::ApiKey(_) | Record::Owner { .. } | Record::Audit { .. } => {
            super::access::apply(tx, record)?;
        }
    }
    Ok(())
}
