//! The access tables: API keys (secret digests only), the key that made each agent or sweep, and
//! the audit trail, written one record at a time and read back at start.

use rusqlite::{Connection, params};

use super::StoreError;
use super::columns::{Columns, json};
use crate::hub::Record;
use crate::hub::access::audit::AuditEntry;
use crate::hub::access::key::ApiKey;
use crate::hub::access::secret::SecretHash;
use crate::hub::repository::AccessRecords;
use crate::timestamp::Timestamp;

/// Executes an access record inside `tx` (other records are not this module's).
pub(super) fn apply(tx: &rusqlite::Transaction<'_>, record: &Record) -> rusqlite::Result<()> {
    let seconds = |t: Option<Timestamp>| t.map(Timestamp::unix_seconds);
    match record {
        Record::ApiKey(key) => {
            tx.execute(
                "INSERT OR REPLACE INTO api_keys (id, name, description, actions, agents,
                 expires_at, created_at, revoked_at, limits, secret_hash)
                 VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10)",
                params![
                    key.id,
                    key.name,
                    key.description,
                    json(&key.actions),
                    json(&key.agents),
                    seconds(key.expires_at),
                    key.created_at.unix_seconds(),
                    seconds(key.revoked_at),
                    json(&key.limits),
                    key.hash.to_hex(),
                ],
            )?;
        }
        Record::Owner { resource, key } => {
            tx.execute(
                "INSERT OR REPLACE INTO resource_owners (resource, key_id) VALUES (?1, ?2)",
                params![resource, key],
            )?;
        }
        Record::Audit {
            entry,
            retention_seconds,
            kept_from,
        } => {
            let at = entry.at.unix_seconds();
            tx.execute(
                "DELETE FROM audit WHERE at < ?1 OR id < ?2",
                params![at - retention_seconds, kept_from],
            )?;
            tx.execute(
                "INSERT OR REPLACE INTO audit (id, at, key_id, key_name, method, route, resource,
                 status, error) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9)",
                params![
                    entry.id,
                    at,
                    entry.key,
                    entry.key_name,
                    entry.method,
                    entry.route,
                    entry.resource,
                    entry.status,
                    entry.error,
                ],
            )?;
        }
        _ => {}
    }
    Ok(())
}

/// Everything the access tables hold, audit entries oldest first.
pub(super) fn load(conn: &Connection) -> Result<AccessRecords, StoreError> {
    let time = |s: Option<f64>| s.map(Timestamp::from_unix_seconds);
    let mut keys = Vec::new();
    let mut stmt = conn.prepare(
        "SELECT id, name, description, actions, agents, expires_at, created_at, revoked_at,
         limits, secret_hash FROM api_keys ORDER BY id",
    )?;
    let mut rows = stmt.query([])?;
    while let Some(r) = rows.next()? {
        let id: String = r.get(0)?;
        let columns = Columns {
            owner: format!("API key {id}"),
        };
        let hash: String = r.get(9)?;
        keys.push(ApiKey {
            name: r.get(1)?,
            description: r.get(2)?,
            actions: columns.json("actions", &r.get::<_, String>(3)?)?,
            agents: columns.json("agents", &r.get::<_, String>(4)?)?,
            expires_at: time(r.get(5)?),
            created_at: Timestamp::from_unix_seconds(r.get(6)?),
            revoked_at: time(r.get(7)?),
            limits: columns.json("limits", &r.get::<_, String>(8)?)?,
            hash: SecretHash::from_hex(&hash)
                .ok_or_else(|| columns.corrupt("secret digest", &"not 64 hex digits"))?,
            id,
        });
    }
    let owners = conn
        .prepare("SELECT resource, key_id FROM resource_owners")?
        .query_map([], |r| Ok((r.get(0)?, r.get(1)?)))?
        .collect::<Result<Vec<_>, _>>()?;
    let audit = conn
        .prepare(
            "SELECT id, at, key_id, key_name, method, route, resource, status, error
             FROM audit ORDER BY id",
        )?
        .query_map([], |r| {
            Ok(AuditEntry {
                id: r.get(0)?,
                at: Timestamp::from_unix_seconds(r.get(1)?),
                key: r.get(2)?,
                key_name: r.get(3)?,
                method: r.get(4)?,
                route: r.get(5)?,
                resource: r.get(6)?,
                status: r.get(7)?,
                error: r.get(8)?,
            })
        })?
        .collect::<Result<Vec<_>, _>>()?;
    Ok(AccessRecords {
        keys,
        owners,
        audit,
    })
}
