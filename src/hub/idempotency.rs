//! Idempotency keys of creates (`Idempotency-Key` on `POST /v1/agents` and `POST /v1/sweeps`): a
//! create retried with the same key and the same body answers with what the first one made instead
//! of making another, the same key with another body is refused, and a retry while the first is still
//! being made is told so. Keys are kept (and stored, so a restart keeps them) for
//! [`KEY_LIFETIME_SECONDS`].

use std::collections::HashMap;
use std::sync::{Mutex, MutexGuard, PoisonError};

use serde_json::Value;

use crate::timestamp::Timestamp;

/// How long a key is remembered: 24 hours, as Stripe's API does.
pub const KEY_LIFETIME_SECONDS: f64 = 86_400.0;

/// The longest key accepted.
pub const MAX_KEY_LEN: usize = 255;

/// Which kind of create a key belongs to (the same key may be used once per kind).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum KeyScope {
    /// `POST /v1/agents`.
    Agents,
    /// `POST /v1/sweeps`.
    Sweeps,
}

impl KeyScope {
    /// The scope's name in the store.
    pub fn as_str(self) -> &'static str {
        match self {
            KeyScope::Agents => "agents",
            KeyScope::Sweeps => "sweeps",
        }
    }

    /// The scope a stored name names.
    pub fn parse(name: &str) -> Option<Self> {
        match name {
            "agents" => Some(KeyScope::Agents),
            "sweeps" => Some(KeyScope::Sweeps),
            _ => None,
        }
    }
}

/// A key whose create succeeded: what it was sent with and what it made.
#[derive(Debug, Clone, PartialEq)]
pub struct KeyRecord {
    /// The kind of create.
    pub scope: KeyScope,
    /// The client's key.
    pub key: String,
    /// [`fingerprint`] of the request body.
    pub fingerprint: String,
    /// The id of the agent or sweep it made.
    pub resource: String,
    /// When it was made.
    pub created_at: Timestamp,
}

/// Whether a header value is a key: 1 to [`MAX_KEY_LEN`] visible ASCII characters.
pub fn is_valid_key(key: &str) -> bool {
    (1..=MAX_KEY_LEN).contains(&key.len()) && key.bytes().all(|b| b.is_ascii_graphic())
}

/// A stable digest of a JSON body (64-bit FNV-1a over its JSON text), so that the same document sent
/// with its keys in another order or other spacing is the same request: serde_json's objects keep
/// their keys sorted (its `preserve_order` feature is off), so the text is canonical.
pub fn fingerprint(body: &Value) -> String {
    let hash = body
        .to_string()
        .bytes()
        .fold(0xcbf2_9ce4_8422_2325_u64, |hash, b| {
            (hash ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
        });
    format!("{hash:016x}")
}

/// What a key allows the request that carries it.
#[derive(Debug, PartialEq)]
pub enum Claim {
    /// A new key: make the resource, then [`IdempotencyKeys::finish`] (or
    /// [`IdempotencyKeys::abandon`] when making it failed).
    Fresh,
    /// The same request was made before: answer with this resource.
    Replay(String),
    /// The key was used with another body.
    Reused,
    /// The first request with this key is still being made.
    InFlight,
}

#[derive(Debug)]
enum Entry {
    InFlight { fingerprint: String },
    Done(KeyRecord),
}

/// The keys a hub remembers.
#[derive(Debug, Default)]
pub struct IdempotencyKeys {
    entries: Mutex<HashMap<(KeyScope, String), Entry>>,
}

impl IdempotencyKeys {
    /// The remembered keys. A panic while another thread held them leaves no entry half-written (at
    /// worst a key forgotten, whose retry then runs again), so a poisoned lock is taken as it is, as
    /// the hub's other locks are.
    fn entries(&self) -> MutexGuard<'_, HashMap<(KeyScope, String), Entry>> {
        self.entries.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// Remembers the keys of `records` that have not expired by `now` (stored ones, at start).
    pub fn restore(&self, records: Vec<KeyRecord>, now: Timestamp) {
        let mut entries = self.entries();
        for record in records.into_iter().filter(|r| !expired(r, now)) {
            entries.insert((record.scope, record.key.clone()), Entry::Done(record));
        }
    }

    /// Claims `key` for a request whose body has `fingerprint`.
    pub fn claim(&self, scope: KeyScope, key: &str, fingerprint: &str, now: Timestamp) -> Claim {
        let mut entries = self.entries();
        let slot = (scope, key.to_string());
        match entries.get(&slot) {
            Some(Entry::Done(record)) if !expired(record, now) => {
                if record.fingerprint == fingerprint {
                    Claim::Replay(record.resource.clone())
                } else {
                    Claim::Reused
                }
            }
            Some(Entry::InFlight { fingerprint: first }) => {
                if first == fingerprint {
                    Claim::InFlight
                } else {
                    Claim::Reused
                }
            }
            _ => {
                entries.insert(
                    slot,
                    Entry::InFlight {
                        fingerprint: fingerprint.to_string(),
                    },
                );
                Claim::Fresh
            }
        }
    }

    /// The claimed key's create made `resource`; returns the record to store.
    pub fn finish(&self, scope: KeyScope, key: &str, resource: &str, now: Timestamp) -> KeyRecord {
        let mut entries = self.entries();
        let slot = (scope, key.to_string());
        let fingerprint = match entries.remove(&slot) {
            Some(Entry::InFlight { fingerprint }) => fingerprint,
            Some(Entry::Done(record)) => record.fingerprint,
            None => String::new(),
        };
        let record = KeyRecord {
            scope,
            key: key.to_string(),
            fingerprint,
            resource: resource.to_string(),
            created_at: now,
        };
        entries.insert(slot, Entry::Done(record.clone()));
        record
    }

    /// The claimed key's create failed: the key is free again (a retry may succeed).
    pub fn abandon(&self, scope: KeyScope, key: &str) {
        let mut entries = self.entries();
        let slot = (scope, key.to_string());
        if matches!(entries.get(&slot), Some(Entry::InFlight { .. })) {
            entries.remove(&slot);
        }
    }
}

fn expired(record: &KeyRecord, now: Timestamp) -> bool {
    now.unix_seconds() - record.created_at.unix_seconds() > KEY_LIFETIME_SECONDS
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_same_document_in_another_order_has_the_same_fingerprint() {
        let a: Value = serde_json::from_str(
            r#"{"preset": "cartpole-tm", "config": {"seed": 3, "gamma": 0.9}}"#,
        )
        .unwrap();
        let b: Value =
            serde_json::from_str(r#"{"config":{"gamma":0.9,"seed":3},"preset":"cartpole-tm"}"#)
                .unwrap();
        let c: Value =
            serde_json::from_str(r#"{"config":{"gamma":0.9,"seed":4},"preset":"cartpole-tm"}"#)
                .unwrap();
        assert_eq!(fingerprint(&a), fingerprint(&b));
        assert_ne!(fingerprint(&a), fingerprint(&c));
    }

    #[test]
    fn a_key_replays_refuses_another_body_and_frees_itself_on_failure() {
        let keys = IdempotencyKeys::default();
        let now = Timestamp::now();
        let scope = KeyScope::Agents;
        assert_eq!(keys.claim(scope, "k", "f1", now), Claim::Fresh);
        assert_eq!(keys.claim(scope, "k", "f1", now), Claim::InFlight);
        assert_eq!(keys.claim(scope, "k", "f2", now), Claim::Reused);
        keys.abandon(scope, "k");
        assert_eq!(keys.claim(scope, "k", "f2", now), Claim::Fresh);
        let record = keys.finish(scope, "k", "agent-1", now);
        assert_eq!(record.fingerprint, "f2");
        assert_eq!(
            keys.claim(scope, "k", "f2", now),
            Claim::Replay("agent-1".into())
        );
        assert_eq!(keys.claim(scope, "k", "f1", now), Claim::Reused);
        // The same key is another key for sweeps.
        assert_eq!(keys.claim(KeyScope::Sweeps, "k", "f1", now), Claim::Fresh);
    }

    #[test]
    fn keys_expire_after_their_lifetime() {
        let then = Timestamp::from_unix_seconds(1_000_000.0);
        let record = KeyRecord {
            scope: KeyScope::Sweeps,
            key: "k".into(),
            fingerprint: "f".into(),
            resource: "sweep-1".into(),
            created_at: then,
        };
        let soon = Timestamp::from_unix_seconds(1_000_000.0 + KEY_LIFETIME_SECONDS - 1.0);
        let later = Timestamp::from_unix_seconds(1_000_000.0 + KEY_LIFETIME_SECONDS + 1.0);
        let kept = IdempotencyKeys::default();
        kept.restore(vec![record.clone()], soon);
        assert_eq!(
            kept.claim(KeyScope::Sweeps, "k", "f", soon),
            Claim::Replay("sweep-1".into())
        );
        let dropped = IdempotencyKeys::default();
        dropped.restore(vec![record], later);
        assert_eq!(
            dropped.claim(KeyScope::Sweeps, "k", "f", later),
            Claim::Fresh
        );
    }

    #[test]
    fn keys_are_visible_ascii_of_bounded_length() {
        assert!(is_valid_key("3f6c1a9e-retry"));
        assert!(!is_valid_key(""));
        assert!(!is_valid_key("with space"));
        assert!(!is_valid_key(&"k".repeat(MAX_KEY_LEN + 1)));
    }
}
