//! Scoped API keys for a server many people share: keys that grant some actions on some agents
//! until they expire or are revoked, who made which agent or sweep, per-key limits, and the audit
//! trail. The server's master token stays outside this (it is the API's, and all-powerful); this
//! module knows keys only.
//!
//! Keys, owners and audit entries survive restarts through the hub's recorder; the registry holds
//! them in memory, so checking a request never waits for the disk.

pub mod audit;
mod bucket;
pub mod key;
pub mod scope;
pub mod secret;

pub use key::{ApiKey, KeyLimits, Lapse};

use std::collections::{BTreeMap, HashMap};
use std::sync::{Arc, Mutex, PoisonError, RwLock};
use std::time::{Duration, Instant};

use self::audit::{AuditEntry, AuditLog};
use self::bucket::TokenBucket;
use self::scope::{ActionGrant, AgentPattern};
use self::secret::SecretHash;
use super::repository::{Record, Recorder, StorageError};
use crate::timestamp::Timestamp;

/// What a new key is made of (validated by the API).
#[derive(Debug, Clone)]
pub struct NewKey {
    /// A name for people.
    pub name: String,
    /// What it is for.
    pub description: Option<String>,
    /// The actions it grants (at least one).
    pub actions: Vec<ActionGrant>,
    /// The agents it reaches (at least one).
    pub agents: Vec<AgentPattern>,
    /// When it stops working, if ever (in the future).
    pub expires_at: Option<Timestamp>,
    /// Its limits.
    pub limits: KeyLimits,
}

/// Why a key could not be made or changed.
#[derive(Debug, thiserror::Error)]
pub enum KeyError {
    /// The operating system gave no randomness for a secret.
    #[error("{0}")]
    Randomness(String),
    /// The change could not be stored (a revocation holds in memory all the same).
    #[error("{0}")]
    Storage(#[from] StorageError),
}

/// Why a token does not open anything.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Refusal {
    /// No key has this token.
    Unknown,
    /// The key lapsed.
    Lapsed(Lapse),
}

/// The server's keys, who made what, the limits' state and the audit trail.
pub struct Access {
    keys: RwLock<BTreeMap<String, Arc<ApiKey>>>,
    /// Agent or sweep id → the id of the key that made it.
    owners: RwLock<HashMap<String, String>>,
    /// Agent id → the key that started its current job.
    jobs: Mutex<HashMap<String, String>>,
    buckets: Mutex<HashMap<String, TokenBucket>>,
    audit: AuditLog,
    /// Counts revocations; streams wait on it to close when their key is revoked.
    revocations: tokio::sync::watch::Sender<u64>,
    recorder: Arc<dyn Recorder>,
}

/// How many of `ids` `by_id` maps to `key`.
fn count_of_key<'a>(
    by_id: &HashMap<String, String>,
    key: &str,
    ids: impl IntoIterator<Item = &'a str>,
) -> usize {
    ids.into_iter()
        .filter(|id| by_id.get(*id).is_some_and(|k| k == key))
        .count()
}

/// Days audit entries are kept by default.
pub const DEFAULT_AUDIT_DAYS: u32 = 30;

impl Access {
    /// An empty registry recording into `recorder`, keeping audit entries `audit_days` days.
    pub fn new(recorder: Arc<dyn Recorder>, audit_days: u32) -> Self {
        Self {
            keys: RwLock::new(BTreeMap::new()),
            owners: RwLock::new(HashMap::new()),
            jobs: Mutex::new(HashMap::new()),
            buckets: Mutex::new(HashMap::new()),
            audit: AuditLog::new(audit_days),
            revocations: tokio::sync::watch::Sender::new(0),
            recorder,
        }
    }

    /// Restores what the store kept.
    pub fn restore(
        &self,
        keys: Vec<ApiKey>,
        owners: Vec<(String, String)>,
        audit: Vec<AuditEntry>,
    ) {
        let mut map = self.keys.write().unwrap_or_else(PoisonError::into_inner);
        for key in keys {
            map.insert(key.id.clone(), Arc::new(key));
        }
        self.owners
            .write()
            .unwrap_or_else(PoisonError::into_inner)
            .extend(owners);
        self.audit.restore(audit, Timestamp::now());
    }

    /// Makes a key; returns it with its token, which is shown this once and kept nowhere.
    /// Answers once the key is stored.
    pub fn create(&self, new: NewKey) -> Result<(Arc<ApiKey>, String), KeyError> {
        let secret = secret::generate().map_err(KeyError::Randomness)?;
        let mut keys = self.keys.write().unwrap_or_else(PoisonError::into_inner);
        let id = loop {
            let id = format!(
                "k-{}",
                &secret::generate().map_err(KeyError::Randomness)?[..8]
            );
            if !keys.contains_key(&id) {
                break id;
            }
        };
        let key = Arc::new(ApiKey {
            id: id.clone(),
            name: new.name,
            description: new.description,
            actions: new.actions,
            agents: new.agents,
            expires_at: new.expires_at,
            created_at: Timestamp::now(),
            revoked_at: None,
            limits: new.limits,
            hash: SecretHash::of(&secret),
        });
        keys.insert(id.clone(), key.clone());
        self.recorder
            .record(Record::ApiKey(Box::new((*key).clone())));
        drop(keys);
        self.recorder.flush()?;
        Ok((key, secret::token(&id, &secret)))
    }

    /// Every key, revoked ones too, by id.
    pub fn list(&self) -> Vec<Arc<ApiKey>> {
        self.keys
            .read()
            .unwrap_or_else(PoisonError::into_inner)
            .values()
            .cloned()
            .collect()
    }

    /// The key with `id`.
    pub fn get(&self, id: &str) -> Option<Arc<ApiKey>> {
        self.keys
            .read()
            .unwrap_or_else(PoisonError::into_inner)
            .get(id)
            .cloned()
    }

    /// Changes a key's name and description (`None`: unchanged; `Some(None)`: cleared); the key as
    /// it is now (once stored), or `None` when there is no such key.
    pub fn update(
        &self,
        id: &str,
        name: Option<String>,
        description: Option<Option<String>>,
    ) -> Result<Option<Arc<ApiKey>>, KeyError> {
        self.replace(id, |key| {
            if let Some(name) = name {
                key.name = name;
            }
            if let Some(description) = description {
                key.description = description;
            }
        })
    }

    /// Revokes a key for good: every request with it is refused from now on and its streams close.
    /// The key as it is now (once stored), or `None` when there is no such key.
    pub fn revoke(&self, id: &str) -> Result<Option<Arc<ApiKey>>, KeyError> {
        let revoked = self.replace(id, |key| {
            key.revoked_at.get_or_insert_with(Timestamp::now);
        });
        if revoked.as_ref().is_ok_and(Option::is_some) {
            self.revocations.send_modify(|n| *n += 1);
        }
        revoked
    }

    /// Applies `change` to key `id` and stores it; `None` when there is no such key.
    fn replace(
        &self,
        id: &str,
        change: impl FnOnce(&mut ApiKey),
    ) -> Result<Option<Arc<ApiKey>>, KeyError> {
        let changed = {
            let mut keys = self.keys.write().unwrap_or_else(PoisonError::into_inner);
            let Some(slot) = keys.get_mut(id) else {
                return Ok(None);
            };
            let mut key = (**slot).clone();
            change(&mut key);
            *slot = Arc::new(key);
            self.recorder
                .record(Record::ApiKey(Box::new((**slot).clone())));
            slot.clone()
        };
        self.recorder.flush()?;
        Ok(Some(changed))
    }

    /// The live key a token opens.
    pub fn authenticate(&self, token: &str) -> Result<Arc<ApiKey>, Refusal> {
        let (id, secret) = secret::split_token(token).ok_or(Refusal::Unknown)?;
        let key = self.get(id).ok_or(Refusal::Unknown)?;
        if !key.hash.verifies(secret) {
            return Err(Refusal::Unknown);
        }
        match key.lapse(Timestamp::now()) {
            Some(lapse) => Err(Refusal::Lapsed(lapse)),
            None => Ok(key),
        }
    }

    /// Takes one request from `key`'s rate; when it is spent, how long until the next request may
    /// come.
    pub fn admit(&self, key: &ApiKey) -> Result<(), Duration> {
        let Some(per_minute) = key.limits.requests_per_minute else {
            return Ok(());
        };
        let now = Instant::now();
        self.buckets
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .entry(key.id.clone())
            .or_insert_with(|| TokenBucket::new(per_minute, now))
            .take(now)
    }

    /// Resolves when `key` lapses (is revoked or passes its expiry), with why.
    pub async fn lapsed(&self, key: &ApiKey) -> Lapse {
        let mut revocations = self.revocations.subscribe();
        let until_expiry = async {
            match key.expires_at {
                Some(at) => {
                    let left = at.unix_seconds() - Timestamp::now().unix_seconds();
                    tokio::time::sleep(Duration::from_secs_f64(left.max(0.0))).await;
                }
                None => std::future::pending().await,
            }
        };
        let until_revoked = async {
            loop {
                if self.get(&key.id).is_none_or(|k| k.revoked_at.is_some()) {
                    return;
                }
                if revocations.changed().await.is_err() {
                    std::future::pending::<()>().await;
                }
            }
        };
        tokio::select! {
            () = until_expiry => Lapse::Expired,
            () = until_revoked => Lapse::Revoked,
        }
    }

    /// Records that `key` made the agent or sweep `resource`.
    pub fn set_owner(&self, resource: &str, key: &str) {
        self.owners
            .write()
            .unwrap_or_else(PoisonError::into_inner)
            .insert(resource.to_string(), key.to_string());
        self.recorder.record(Record::Owner {
            resource: resource.to_string(),
            key: key.to_string(),
        });
    }

    /// The id of the key that made the agent or sweep `resource`, if a key did.
    pub fn owner(&self, resource: &str) -> Option<String> {
        self.owners
            .read()
            .unwrap_or_else(PoisonError::into_inner)
            .get(resource)
            .cloned()
    }

    /// How many of `resources` the key `key` made.
    pub fn owned_by<'a>(&self, key: &str, resources: impl IntoIterator<Item = &'a str>) -> usize {
        let owners = self.owners.read().unwrap_or_else(PoisonError::into_inner);
        count_of_key(&owners, key, resources)
    }

    /// Records that `key` started agent `agent`'s current job.
    pub fn set_job_starter(&self, agent: &str, key: &str) {
        self.jobs
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .insert(agent.to_string(), key.to_string());
    }

    /// How many of `running` (agents whose jobs run or wait) had their job started by `key`.
    pub fn jobs_started_by<'a>(
        &self,
        key: &str,
        running: impl IntoIterator<Item = &'a str>,
    ) -> usize {
        let jobs = self.jobs.lock().unwrap_or_else(PoisonError::into_inner);
        count_of_key(&jobs, key, running)
    }

    /// Appends an audit entry (and stores it).
    pub fn audit(&self, entry: AuditEntry) {
        let (entry, kept_from) = self.audit.append(entry);
        self.recorder.record(Record::Audit {
            entry: Box::new(entry),
            retention_seconds: self.audit.retention_seconds(),
            kept_from,
        });
    }

    /// The audit trail.
    pub fn audit_log(&self) -> &AuditLog {
        &self.audit
    }
}
