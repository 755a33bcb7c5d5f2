//! The audit trail: one entry per state-changing request (who, with which key, what, when, and the
//! outcome), kept for a configurable number of days, in memory for queries and in the store for
//! restarts.

use std::collections::VecDeque;
use std::sync::{Mutex, PoisonError};

use serde::Serialize;

use crate::timestamp::Timestamp;

/// One state-changing request.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AuditEntry {
    /// Its id: a number that grows with every entry, as text.
    pub id: String,
    /// When the request was answered.
    pub at: Timestamp,
    /// The key that made it: a key id, `master` for the server's token, or null on a server without
    /// one (or when no valid key was given).
    pub key: Option<String>,
    /// That key's name when it was made.
    pub key_name: Option<String>,
    /// The HTTP method.
    pub method: String,
    /// The route's path template, e.g. `/v1/agents/{id}/train`.
    pub route: String,
    /// The agent, sweep or key the request named, if any.
    pub resource: Option<String>,
    /// The HTTP status it was answered with.
    pub status: u16,
    /// The error code, when it was refused or failed.
    pub error: Option<String>,
}

/// How a request ended, as the audit trail says it and filters on it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// Answered 2xx.
    Ok,
    /// Refused: 401, 403, 404 or 429.
    Refused,
    /// Any other status.
    Failed,
}

impl AuditEntry {
    /// How the request ended, by its status.
    pub fn outcome(&self) -> Outcome {
        match self.status {
            200..=299 => Outcome::Ok,
            401 | 403 | 404 | 429 => Outcome::Refused,
            _ => Outcome::Failed,
        }
    }
}

/// What `GET /v1/audit` filters on (every field optional).
#[derive(Debug, Clone, Default)]
pub struct AuditFilter {
    /// Only this key's requests.
    pub key: Option<String>,
    /// Only requests about this agent, sweep or key.
    pub resource: Option<String>,
    /// Only this method.
    pub method: Option<String>,
    /// Only this outcome.
    pub outcome: Option<Outcome>,
    /// Only requests answered at or after this time.
    pub since: Option<Timestamp>,
    /// Only requests answered before this time.
    pub until: Option<Timestamp>,
}

impl AuditFilter {
    /// Whether `entry` passes every filter set.
    pub fn admits(&self, entry: &AuditEntry) -> bool {
        let at = entry.at.unix_seconds();
        self.key
            .as_ref()
            .is_none_or(|k| entry.key.as_ref() == Some(k))
            && self
                .resource
                .as_ref()
                .is_none_or(|r| entry.resource.as_ref() == Some(r))
            && self
                .method
                .as_ref()
                .is_none_or(|m| m.eq_ignore_ascii_case(&entry.method))
            && self.outcome.is_none_or(|o| o == entry.outcome())
            && self.since.is_none_or(|s| at >= s.unix_seconds())
            && self.until.is_none_or(|u| at < u.unix_seconds())
    }
}

/// The most entries kept, however young: a flood of refused requests cannot fill memory or the disk.
pub const MAX_ENTRIES: u64 = 200_000;

/// An entry id as text: its number, zero-padded so that ids sort as numbers do.
fn entry_id(n: u64) -> String {
    format!("{n:012}")
}

/// The entries of the last `retention_days` (at most [`MAX_ENTRIES`]), oldest first.
#[derive(Debug)]
pub struct AuditLog {
    retention_seconds: f64,
    /// The most entries kept ([`MAX_ENTRIES`]).
    max_entries: u64,
    entries: Mutex<(u64, VecDeque<AuditEntry>)>,
}

impl AuditLog {
    /// An empty log keeping entries `retention_days` days.
    pub fn new(retention_days: u32) -> Self {
        Self {
            retention_seconds: f64::from(retention_days) * 86_400.0,
            max_entries: MAX_ENTRIES,
            entries: Mutex::new((0, VecDeque::new())),
        }
    }

    /// How long entries are kept, in seconds.
    pub fn retention_seconds(&self) -> f64 {
        self.retention_seconds
    }

    /// Restores stored entries (oldest first), dropping those past retention.
    pub fn restore(&self, stored: Vec<AuditEntry>, now: Timestamp) {
        let mut guard = self.entries.lock().unwrap_or_else(PoisonError::into_inner);
        for entry in stored {
            guard.0 = guard.0.max(entry.id.parse::<u64>().unwrap_or(0));
            guard.1.push_back(entry);
        }
        self.expire(&mut guard.1, now);
    }

    /// Adds an entry answered at `at`, giving it the next id; the entry as kept, and the id below
    /// which entries are no longer kept because there are too many.
    pub fn append(&self, mut entry: AuditEntry) -> (AuditEntry, String) {
        let mut guard = self.entries.lock().unwrap_or_else(PoisonError::into_inner);
        guard.0 += 1;
        let newest = guard.0;
        entry.id = entry_id(newest);
        guard.1.push_back(entry.clone());
        while guard.1.len() as u64 > self.max_entries {
            guard.1.pop_front();
        }
        self.expire(&mut guard.1, entry.at);
        (
            entry,
            entry_id((newest + 1).saturating_sub(self.max_entries)),
        )
    }

    /// The kept entries `filter` admits, oldest first.
    pub fn query(&self, filter: &AuditFilter) -> Vec<AuditEntry> {
        let mut guard = self.entries.lock().unwrap_or_else(PoisonError::into_inner);
        self.expire(&mut guard.1, Timestamp::now());
        guard
            .1
            .iter()
            .filter(|e| filter.admits(e))
            .cloned()
            .collect()
    }

    fn expire(&self, entries: &mut VecDeque<AuditEntry>, now: Timestamp) {
        let oldest = now.unix_seconds() - self.retention_seconds;
        while entries
            .front()
            .is_some_and(|e| e.at.unix_seconds() < oldest)
        {
            entries.pop_front();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn entry(at: f64, key: &str, status: u16) -> AuditEntry {
        AuditEntry {
            id: String::new(),
            at: Timestamp::from_unix_seconds(at),
            key: Some(key.into()),
            key_name: None,
            method: "POST".into(),
            route: "/v1/agents".into(),
            resource: None,
            status,
            error: None,
        }
    }

    #[test]
    fn entries_are_numbered_filtered_and_expire_after_retention() {
        let log = AuditLog::new(1);
        let now = Timestamp::now().unix_seconds();
        let (first, kept_from) = log.append(entry(now - 2.0 * 86_400.0, "k-a", 201));
        assert_eq!(first.id, "000000000001");
        assert_eq!(
            kept_from, "000000000000",
            "far from the cap, everything is kept"
        );
        log.append(entry(now, "k-a", 403));
        log.append(entry(now, "k-b", 201));
        // The first is past a day old: the next append dropped it.
        let all = log.query(&AuditFilter::default());
        assert_eq!(all.len(), 2);
        assert_eq!(all[0].id, "000000000002");
        let refused = AuditFilter {
            outcome: Some(Outcome::Refused),
            ..AuditFilter::default()
        };
        assert_eq!(log.query(&refused).len(), 1);
        let of_b = AuditFilter {
            key: Some("k-b".into()),
            ..AuditFilter::default()
        };
        assert_eq!(log.query(&of_b)[0].status, 201);
    }

    #[test]
    fn past_the_most_entries_kept_the_oldest_go_and_the_store_is_told_from_which_id() {
        let log = AuditLog {
            max_entries: 3,
            ..AuditLog::new(30)
        };
        let now = Timestamp::now().unix_seconds();
        let mut kept_from = String::new();
        for _ in 0..5 {
            kept_from = log.append(entry(now, "k-a", 201)).1;
        }
        let ids: Vec<String> = log
            .query(&AuditFilter::default())
            .into_iter()
            .map(|e| e.id)
            .collect();
        assert_eq!(ids, [entry_id(3), entry_id(4), entry_id(5)]);
        assert_eq!(
            kept_from,
            entry_id(3),
            "the store drops ids below the oldest kept"
        );
    }

    #[test]
    fn restored_entries_keep_their_ids_and_numbering_goes_on() {
        let log = AuditLog::new(30);
        let mut stored = entry(Timestamp::now().unix_seconds(), "k-a", 201);
        stored.id = entry_id(41);
        log.restore(vec![stored], Timestamp::now());
        let (next, _) = log.append(entry(Timestamp::now().unix_seconds(), "k-a", 201));
        assert_eq!(next.id, "000000000042");
    }
}
