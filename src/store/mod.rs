//! SQLite persistence: agents, episodes, evaluations and checkpoints in one WAL-mode database in the
//! data directory, with schema migrations under `migrations/`.
//!
//! The store implements the hub's [`Repository`] port. Writes arrive through its [`Recorder`] half and are queued to one writer thread, which
//! commits them in batches (one transaction per batch), so trainers and request handlers never wait
//! for the disk. (Not through the event bus: the bus lets a lagging subscriber skip events, and the
//! store must see every episode.) Checkpoints are rows replaced inside a transaction, so a crash leaves either the old
//! checkpoint or the new one, never half of one.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, Sender, SyncSender};
use std::sync::{Arc, Mutex, PoisonError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use rusqlite::{Connection, OptionalExtension, params};

use crate::hub::idempotency::{KeyRecord, KeyScope};
use crate::hub::prune::Derivation;
use crate::hub::reason::Reason;
use crate::hub::repository::{RepositoryError, StorageError, StorageHealth};
use crate::hub::sweep::{ClusterJob, SweepRecord, SweepSpec, SweepStatus, SweepTag, TrialState};
use crate::hub::{AgentRecord, CheckpointRecord, Job, Recorder, Repository, Status, TrainRequest};
use crate::rl::policy::CompactPolicy;
use crate::rl::{AgentConfig, EpisodeReport, EvaluationReport};
use crate::timestamp::Timestamp;

/// The schema, one migration per entry, applied in order and tracked with `PRAGMA user_version`.
const MIGRATIONS: &[&str] = &[
    include_str!("migrations/001_init.sql"),
    include_str!("migrations/002_sweeps.sql"),
    include_str!("migrations/003_policies.sql"),
    include_str!("migrations/004_sweep_cluster.sql"),
    include_str!("migrations/005_derivations.sql"),
    include_str!("migrations/006_idempotency_keys.sql"),
];

/// Why the store could not do something.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    /// The data directory cannot be used.
    #[error("data directory {path}: {message}")]
    DataDir {
        /// The directory.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// SQLite failed.
    #[error("database: {0}")]
    Sqlite(#[from] rusqlite::Error),
    /// A stored row does not parse.
    #[error("stored {what} of {owner} is unreadable: {message}")]
    Corrupt {
        /// What kind of row.
        what: &'static str,
        /// Whose row it is: `agent <id>` or `sweep <id>`.
        owner: String,
        /// The parse error.
        message: String,
    },
}

/// One queued write.
enum Write {
    Agent {
        id: String,
        name: Option<String>,
        preset: Option<String>,
        sweep: Option<String>,
        config: String,
        created_at: f64,
    },
    SweepCreated {
        id: String,
        spec: String,
        created_at: f64,
    },
    SweepTrial {
        id: String,
        trial: usize,
        state: String,
    },
    SweepStatus {
        id: String,
        status: &'static str,
    },
    SweepDeleted {
        id: String,
    },
    SweepCluster {
        id: String,
        cluster: String,
    },
    Policy {
        id: String,
        data: String,
    },
    Derivation {
        id: String,
        data: String,
    },
    Status {
        id: String,
        status: Status,
        reason: Option<String>,
        job: Option<String>,
        episodes: u64,
        steps: u64,
    },
    Episode {
        id: String,
        episode: u64,
        report: String,
    },
    Evaluation {
        id: String,
        after_episode: u64,
        report: String,
    },
    Checkpoint {
        id: String,
        episodes: u64,
        steps: u64,
        job: Option<String>,
        data: std::sync::Arc<Vec<u8>>,
    },
    Truncate {
        id: String,
        episodes: u64,
    },
    IdempotencyKey {
        scope: &'static str,
        key: String,
        fingerprint: String,
        resource: String,
        created_at: f64,
    },
    Delete {
        id: String,
    },
    /// Answers once everything queued before it has been tried.
    Flush(Sender<()>),
}

impl Write {
    /// What the write is about, for failure reports: its kind and the agent or sweep.
    fn describe(&self) -> String {
        let (kind, id) = match self {
            Write::Agent { id, .. } => ("agent", id),
            Write::SweepCreated { id, .. } => ("sweep", id),
            Write::SweepTrial { id, .. } => ("sweep trial", id),
            Write::SweepStatus { id, .. } => ("sweep status", id),
            Write::SweepDeleted { id } => ("sweep deletion", id),
            Write::SweepCluster { id, .. } => ("sweep cluster job", id),
            Write::Policy { id, .. } => ("policy", id),
            Write::Derivation { id, .. } => ("derivation", id),
            Write::IdempotencyKey { key, .. } => ("idempotency key", key),
            Write::Status { id, .. } => ("status", id),
            Write::Episode { id, .. } => ("episode", id),
            Write::Evaluation { id, .. } => ("evaluation", id),
            Write::Checkpoint { id, .. } => ("checkpoint", id),
            Write::Truncate { id, .. } => ("history truncation", id),
            Write::Delete { id } => ("deletion", id),
            Write::Flush(_) => return "flush".into(),
        };
        format!("{kind} of {id}")
    }
}

/// Writes queued at most (senders wait beyond it: back-pressure instead of unbounded memory, since
/// checkpoints can be megabytes each).
const QUEUE_CAPACITY: usize = 256;
/// Longest [`Recorder::flush`] waits for the writer.
const FLUSH_TIMEOUT: Duration = Duration::from_secs(60);

/// Failures the writer thread has seen, and the writes it has yet to commit, shared with the store's
/// readers.
#[derive(Debug, Default)]
struct Failures {
    count: AtomicU64,
    detail: Mutex<FailureDetail>,
    queued: AtomicU64,
}

#[derive(Debug, Default)]
struct FailureDetail {
    failing: bool,
    last_error: Option<String>,
    unsaved_checkpoints: BTreeMap<String, String>,
}

impl Failures {
    /// Counts `write` as not stored, because of `error`.
    fn record(&self, write: &Write, error: &dyn std::fmt::Display) {
        let message = format!("{}: {error}", write.describe());
        tracing::error!(error = %message, "store: a write failed");
        self.count.fetch_add(1, Ordering::AcqRel);
        let mut detail = self.detail.lock().unwrap_or_else(PoisonError::into_inner);
        if let Write::Checkpoint { id, .. } = write {
            detail
                .unsaved_checkpoints
                .insert(id.clone(), error.to_string());
        }
        detail.last_error = Some(message);
        detail.failing = true;
    }

    /// Notes writes that were stored: a stored checkpoint (or a deletion) clears its agent's failure;
    /// `whole_batch` says the store is writing again.
    fn stored<'a>(&self, writes: impl IntoIterator<Item = &'a Write>, whole_batch: bool) {
        let mut detail = self.detail.lock().unwrap_or_else(PoisonError::into_inner);
        for write in writes {
            if let Write::Checkpoint { id, .. } | Write::Delete { id } = write {
                detail.unsaved_checkpoints.remove(id);
            }
        }
        if whole_batch {
            detail.failing = false;
        }
    }
}

/// The database and its writer thread.
pub struct Store {
    path: PathBuf,
    sender: Mutex<Option<SyncSender<Write>>>,
    writer: Mutex<Option<JoinHandle<()>>>,
    failures: Arc<Failures>,
}

fn open_connection(path: &Path) -> Result<Connection, StoreError> {
    let conn = Connection::open(path)?;
    conn.busy_timeout(Duration::from_secs(10))?;
    conn.pragma_update(None, "journal_mode", "WAL")?;
    conn.pragma_update(None, "synchronous", "NORMAL")?;
    conn.pragma_update(None, "foreign_keys", "ON")?;
    Ok(conn)
}

impl Store {
    /// Opens (creating if needed) the database in `data_dir`, applies migrations, proves it can write,
    /// and starts the writer thread. A read-only or full directory is an error here, at start.
    pub fn open(data_dir: &Path) -> Result<Self, StoreError> {
        let dir_error = |message: String| StoreError::DataDir {
            path: data_dir.to_path_buf(),
            message,
        };
        std::fs::create_dir_all(data_dir)
            .map_err(|e| dir_error(format!("cannot create it: {e}")))?;
        let path = data_dir.join("clausal.db");
        let conn = open_connection(&path)
            .map_err(|e| dir_error(format!("cannot open the database: {e}")))?;
        let version: usize = conn
            .pragma_query_value(None, "user_version", |r| r.get(0))
            .map_err(|e| dir_error(format!("cannot read the database: {e}")))?;
        if version > MIGRATIONS.len() {
            return Err(dir_error(format!(
                "the database has schema version {version}, newer than this Clausal ({})",
                MIGRATIONS.len()
            )));
        }
        for (i, sql) in MIGRATIONS.iter().enumerate().skip(version) {
            let migrate = || -> Result<(), rusqlite::Error> {
                let tx = conn.unchecked_transaction()?;
                tx.execute_batch(sql)?;
                tx.pragma_update(None, "user_version", i + 1)?;
                tx.commit()
            };
            migrate().map_err(|e| dir_error(format!("cannot initialise the database: {e}")))?;
        }
        // Prove the directory takes writes now rather than failing later, mid-training.
        conn.execute_batch("CREATE TABLE IF NOT EXISTS write_probe (x); DROP TABLE write_probe;")
            .map_err(|e| dir_error(format!("cannot write to the database: {e}")))?;
        // Keep the write-ahead log bounded: SQLite truncates it to this size after checkpointing it.
        conn.pragma_update(None, "journal_size_limit", WAL_SIZE_LIMIT)
            .map_err(|e| dir_error(format!("cannot configure the database: {e}")))?;
        let (sender, receiver) = mpsc::sync_channel(QUEUE_CAPACITY);
        let failures = Arc::new(Failures::default());
        let writer_failures = failures.clone();
        let writer = std::thread::Builder::new()
            .name("store-writer".into())
            .spawn(move || write_loop(conn, receiver, &writer_failures))
            .map_err(|e| dir_error(format!("cannot start the writer: {e}")))?;
        Ok(Self {
            path,
            sender: Mutex::new(Some(sender)),
            writer: Mutex::new(Some(writer)),
            failures,
        })
    }

    /// The database file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Queues a write, waiting while the queue is full; false when the writer is gone.
    fn send(&self, write: Write) -> bool {
        // Clone the sender so that a full queue does not hold the lock (and block `close`).
        let sender = self
            .sender
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .clone();
        self.failures.queued.fetch_add(1, Ordering::AcqRel);
        let unsent = match sender {
            Some(sender) => sender.send(write).err().map(|e| e.0),
            None => Some(write),
        };
        match unsent {
            Some(write) => {
                self.failures.queued.fetch_sub(1, Ordering::AcqRel);
                self.failures.record(&write, &"the store is closed");
                false
            }
            None => true,
        }
    }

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
            let corrupt = |what: &'static str, e: &dyn std::fmt::Display| StoreError::Corrupt {
                what,
                owner: format!("agent {id}"),
                message: e.to_string(),
            };
            let config: AgentConfig =
                serde_json::from_str(&config).map_err(|e| corrupt("config", &e))?;
            let status: Status = serde_json::from_value(serde_json::Value::String(status))
                .map_err(|e| corrupt("status", &e))?;
            let sweep: Option<SweepTag> = sweep
                .map(|s| serde_json::from_str(&s))
                .transpose()
                .map_err(|e| corrupt("sweep", &e))?;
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
                episodes.push(serde_json::from_str(&report?).map_err(|e| corrupt("episode", &e))?);
            }
            let mut evaluations = Vec::new();
            let mut q =
                conn.prepare("SELECT report FROM evaluations WHERE agent_id = ?1 ORDER BY seq")?;
            for report in q.query_map([&id], |r| r.get::<_, String>(0))? {
                evaluations
                    .push(serde_json::from_str(&report?).map_err(|e| corrupt("evaluation", &e))?);
            }
            let policy = conn
                .query_row(
                    "SELECT data FROM policies WHERE agent_id = ?1",
                    [&id],
                    |r| r.get::<_, String>(0),
                )
                .optional()?
                .map(|data| serde_json::from_str(&data))
                .transpose()
                .map_err(|e| corrupt("policy", &e))?;
            let derivation = conn
                .query_row(
                    "SELECT data FROM derivations WHERE agent_id = ?1",
                    [&id],
                    |r| r.get::<_, String>(0),
                )
                .optional()?
                .map(|data| serde_json::from_str(&data))
                .transpose()
                .map_err(|e| corrupt("derivation", &e))?;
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
            let corrupt = |what: &'static str, e: &dyn std::fmt::Display| StoreError::Corrupt {
                what,
                owner: format!("sweep {id}"),
                message: e.to_string(),
            };
            let spec: SweepSpec =
                serde_json::from_str(&spec).map_err(|e| corrupt("sweep spec", &e))?;
            let status: SweepStatus = serde_json::from_value(serde_json::Value::String(status))
                .map_err(|e| corrupt("sweep status", &e))?;
            let cluster: Option<ClusterJob> = cluster
                .map(|c| serde_json::from_str(&c))
                .transpose()
                .map_err(|e| corrupt("sweep cluster job", &e))?;
            let mut q = conn.prepare(
                "SELECT trial, state FROM sweep_trials WHERE sweep_id = ?1 ORDER BY trial",
            )?;
            let mut trials = Vec::new();
            for row in q.query_map([&id], |r| Ok((r.get::<_, i64>(0)?, r.get::<_, String>(1)?)))? {
                let (trial, state) = row?;
                let state: TrialState =
                    serde_json::from_str(&state).map_err(|e| corrupt("sweep trial", &e))?;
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

    /// Commits everything queued so far, then stops the writer thread; closing a closed store does
    /// nothing (the server closes it, and dropping it closes it again).
    pub fn close(&self) {
        let closed = self
            .sender
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .is_none();
        if closed {
            return;
        }
        if let Err(e) = self.flush() {
            tracing::error!(error = %e, "store: not everything was stored before closing");
        }
        self.sender
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .take();
        if let Some(writer) = self
            .writer
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .take()
        {
            let _ = writer.join();
        }
    }
}

impl Drop for Store {
    fn drop(&mut self) {
        self.close();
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

impl Repository for Store {
    fn load(&self) -> Result<Vec<AgentRecord>, RepositoryError> {
        Ok(self.load_agents()?)
    }

    fn ids(&self) -> Result<Vec<String>, RepositoryError> {
        Ok(self.agent_ids()?)
    }

    fn load_sweeps(&self) -> Result<Vec<SweepRecord>, RepositoryError> {
        Ok(self.load_sweep_records()?)
    }

    fn load_idempotency_keys(&self) -> Result<Vec<KeyRecord>, RepositoryError> {
        Ok(self.idempotency_keys()?)
    }
}

impl Recorder for Store {
    fn agent_created(
        &self,
        id: &str,
        name: Option<&str>,
        preset: Option<&str>,
        sweep: Option<&SweepTag>,
        config: &AgentConfig,
        created_at: Timestamp,
    ) {
        self.send(Write::Agent {
            id: id.to_string(),
            name: name.map(String::from),
            preset: preset.map(String::from),
            sweep: sweep.map(|t| serde_json::to_string(t).expect("tags serialize")),
            config: serde_json::to_string(config).expect("configs serialize"),
            created_at: created_at.unix_seconds(),
        });
    }

    fn status(
        &self,
        id: &str,
        status: Status,
        reason: Option<&Reason>,
        job: Option<&Job>,
        episodes: u64,
        steps: u64,
    ) {
        self.send(Write::Status {
            id: id.to_string(),
            status,
            reason: reason.map(Reason::to_stored),
            job: job.map(|j| serde_json::to_string(j).expect("jobs serialize")),
            episodes,
            steps,
        });
    }

    fn episode(&self, id: &str, report: &EpisodeReport) {
        self.send(Write::Episode {
            id: id.to_string(),
            episode: report.episode,
            report: serde_json::to_string(report).expect("reports serialize"),
        });
    }

    fn evaluation(&self, id: &str, report: &EvaluationReport) {
        self.send(Write::Evaluation {
            id: id.to_string(),
            after_episode: report.after_episode,
            report: serde_json::to_string(report).expect("reports serialize"),
        });
    }

    fn checkpoint(
        &self,
        id: &str,
        episodes: u64,
        steps: u64,
        job: Option<&Job>,
        data: std::sync::Arc<Vec<u8>>,
    ) {
        self.send(Write::Checkpoint {
            id: id.to_string(),
            episodes,
            steps,
            job: job.map(|j| serde_json::to_string(j).expect("jobs serialize")),
            data,
        });
    }

    fn truncate(&self, id: &str, episodes: u64) {
        self.send(Write::Truncate {
            id: id.to_string(),
            episodes,
        });
    }

    fn deleted(&self, id: &str) {
        self.send(Write::Delete { id: id.to_string() });
    }

    fn idempotency_key(&self, record: &KeyRecord) {
        self.send(Write::IdempotencyKey {
            scope: record.scope.as_str(),
            key: record.key.clone(),
            fingerprint: record.fingerprint.clone(),
            resource: record.resource.clone(),
            created_at: record.created_at.unix_seconds(),
        });
    }

    fn derivation(&self, id: &str, derivation: &Derivation) {
        self.send(Write::Derivation {
            id: id.to_string(),
            data: serde_json::to_string(derivation).expect("derivations serialize"),
        });
    }

    fn policy(&self, id: &str, policy: &CompactPolicy) {
        self.send(Write::Policy {
            id: id.to_string(),
            data: serde_json::to_string(policy).expect("policies serialize"),
        });
    }

    fn sweep_created(&self, id: &str, spec: &SweepSpec, created_at: Timestamp) {
        self.send(Write::SweepCreated {
            id: id.to_string(),
            spec: serde_json::to_string(spec).expect("specs serialize"),
            created_at: created_at.unix_seconds(),
        });
    }

    fn sweep_trial(&self, id: &str, index: usize, state: &TrialState) {
        self.send(Write::SweepTrial {
            id: id.to_string(),
            trial: index,
            state: serde_json::to_string(state).expect("trial states serialize"),
        });
    }

    fn sweep_status(&self, id: &str, status: SweepStatus) {
        let status = match status {
            SweepStatus::Running => "running",
            SweepStatus::Finished => "finished",
            SweepStatus::Cancelled => "cancelled",
        };
        self.send(Write::SweepStatus {
            id: id.to_string(),
            status,
        });
    }

    fn sweep_deleted(&self, id: &str) {
        self.send(Write::SweepDeleted { id: id.to_string() });
    }

    fn sweep_cluster(&self, id: &str, cluster: &ClusterJob) {
        self.send(Write::SweepCluster {
            id: id.to_string(),
            cluster: serde_json::to_string(cluster).expect("cluster jobs serialize"),
        });
    }

    fn flush(&self) -> Result<(), StorageError> {
        let (done, wait) = mpsc::channel();
        if !self.send(Write::Flush(done)) {
            return Err(StorageError::Closed);
        }
        wait.recv_timeout(FLUSH_TIMEOUT).map_err(|e| match e {
            mpsc::RecvTimeoutError::Timeout => StorageError::Timeout(FLUSH_TIMEOUT),
            mpsc::RecvTimeoutError::Disconnected => StorageError::Closed,
        })
    }

    fn health(&self) -> StorageHealth {
        let detail = self
            .failures
            .detail
            .lock()
            .unwrap_or_else(PoisonError::into_inner);
        StorageHealth {
            failed_writes: self.failures.count.load(Ordering::Acquire),
            last_error: detail.last_error.clone(),
            unsaved_checkpoints: detail.unsaved_checkpoints.clone(),
            failing: detail.failing,
            queued_writes: self.failures.queued.load(Ordering::Acquire),
        }
    }
}

/// Longest a write waits before its batch is committed.
const BATCH_WINDOW: Duration = Duration::from_millis(50);
/// Most writes in one transaction.
const BATCH_MAX: usize = 2000;

/// Largest write-ahead log kept on disk between checkpoints, in bytes.
const WAL_SIZE_LIMIT: i64 = 64 << 20;

fn write_loop(mut conn: Connection, receiver: Receiver<Write>, failures: &Failures) {
    while let Ok(first) = receiver.recv() {
        let mut batch = vec![first];
        let deadline = Instant::now() + BATCH_WINDOW;
        while batch.len() < BATCH_MAX {
            let left = deadline.saturating_duration_since(Instant::now());
            match receiver.recv_timeout(left) {
                Ok(Write::Flush(done)) => {
                    batch.push(Write::Flush(done));
                    break;
                }
                Ok(write) => batch.push(write),
                Err(_) => break,
            }
        }
        commit(&mut conn, &batch, failures);
        failures
            .queued
            .fetch_sub(batch.len() as u64, Ordering::AcqRel);
        for write in batch {
            if let Write::Flush(done) = write {
                let _ = done.send(());
            }
        }
    }
}

/// Commits a batch in one transaction; when that fails, commits each write on its own so that one bad
/// write loses only itself, and records each failure.
fn commit(conn: &mut Connection, batch: &[Write], failures: &Failures) {
    let all = conn.transaction().and_then(|tx| {
        batch.iter().try_for_each(|w| apply(&tx, w))?;
        tx.commit()
    });
    if all.is_ok() {
        failures.stored(batch, true);
        return;
    }
    for write in batch {
        let one = conn.transaction().and_then(|tx| {
            apply(&tx, write)?;
            tx.commit()
        });
        match one {
            Ok(()) => failures.stored([write], false),
            Err(e) => failures.record(write, &e),
        }
    }
}

/// Executes one write inside `tx`.
fn apply(tx: &rusqlite::Transaction<'_>, write: &Write) -> Result<(), rusqlite::Error> {
    match write {
        Write::Agent {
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
                params![id, name, preset, config, created_at, sweep],
            )?;
        }
        Write::SweepCreated {
            id,
            spec,
            created_at,
        } => {
            tx.execute(
                "INSERT OR REPLACE INTO sweeps (id, seq, spec, status, created_at, updated_at)
                 VALUES (?1, (SELECT COALESCE(MAX(seq), 0) + 1 FROM sweeps), ?2, 'running', ?3, ?3)",
                params![id, spec, created_at],
            )?;
        }
        Write::SweepTrial { id, trial, state } => {
            tx.execute(
                "INSERT OR REPLACE INTO sweep_trials (sweep_id, trial, state) SELECT ?1, ?2, ?3
                 WHERE EXISTS (SELECT 1 FROM sweeps WHERE id = ?1)",
                params![id, *trial as i64, state],
            )?;
        }
        Write::SweepStatus { id, status } => {
            tx.execute(
                "UPDATE sweeps SET status = ?2, updated_at = ?3 WHERE id = ?1",
                params![id, status, Timestamp::now().unix_seconds()],
            )?;
        }
        Write::SweepDeleted { id } => {
            tx.execute("DELETE FROM sweeps WHERE id = ?1", [id])?;
        }
        Write::SweepCluster { id, cluster } => {
            tx.execute(
                "UPDATE sweeps SET cluster = ?2, updated_at = ?3 WHERE id = ?1",
                params![id, cluster, Timestamp::now().unix_seconds()],
            )?;
        }
        Write::IdempotencyKey {
            scope,
            key,
            fingerprint,
            resource,
            created_at,
        } => {
            // Expired keys go as new ones come, so the table holds about a day of creates.
            tx.execute(
                "DELETE FROM idempotency_keys WHERE created_at < ?1",
                params![created_at - crate::hub::idempotency::KEY_LIFETIME_SECONDS],
            )?;
            tx.execute(
                "INSERT OR REPLACE INTO idempotency_keys
                 (scope, key, fingerprint, resource, created_at) VALUES (?1, ?2, ?3, ?4, ?5)",
                params![scope, key, fingerprint, resource, created_at],
            )?;
        }
        Write::Derivation { id, data } => {
            tx.execute(
                "INSERT OR REPLACE INTO derivations (agent_id, data) SELECT ?1, ?2
                 WHERE EXISTS (SELECT 1 FROM agents WHERE id = ?1)",
                params![id, data],
            )?;
        }
        Write::Policy { id, data } => {
            tx.execute(
                "INSERT OR REPLACE INTO policies (agent_id, data, created_at) SELECT ?1, ?2, ?3
                 WHERE EXISTS (SELECT 1 FROM agents WHERE id = ?1)",
                params![id, data, Timestamp::now().unix_seconds()],
            )?;
        }
        Write::Status {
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
                params![id, status.name(), reason, job, *episodes as i64, *steps as i64, Timestamp::now().unix_seconds()],
            )?;
        }
        Write::Episode {
            id,
            episode,
            report,
        } => {
            tx.execute(
                "INSERT OR REPLACE INTO episodes (agent_id, episode, report) SELECT ?1, ?2, ?3
                 WHERE EXISTS (SELECT 1 FROM agents WHERE id = ?1)",
                params![id, *episode as i64, report],
            )?;
        }
        Write::Evaluation {
            id,
            after_episode,
            report,
        } => {
            tx.execute(
                "INSERT INTO evaluations (agent_id, seq, after_episode, report)
                 SELECT ?1, (SELECT COALESCE(MAX(seq), 0) + 1 FROM evaluations WHERE agent_id = ?1), ?2, ?3
                 WHERE EXISTS (SELECT 1 FROM agents WHERE id = ?1)",
                params![id, *after_episode as i64, report],
            )?;
        }
        Write::Checkpoint {
            id,
            episodes,
            steps,
            job,
            data,
        } => {
            tx.execute(
                "INSERT OR REPLACE INTO checkpoints (agent_id, episodes, steps, job_remaining, created_at, data)
                 SELECT ?1, ?2, ?3, ?4, ?5, ?6 WHERE EXISTS (SELECT 1 FROM agents WHERE id = ?1)",
                params![id, *episodes as i64, *steps as i64, job, Timestamp::now().unix_seconds(), data.as_slice()],
            )?;
        }
        Write::Truncate { id, episodes } => {
            tx.execute(
                "DELETE FROM episodes WHERE agent_id = ?1 AND episode > ?2",
                params![id, *episodes as i64],
            )?;
            tx.execute(
                "DELETE FROM evaluations WHERE agent_id = ?1 AND after_episode > ?2",
                params![id, *episodes as i64],
            )?;
        }
        Write::Delete { id } => {
            tx.execute("DELETE FROM agents WHERE id = ?1", [id])?;
        }
        Write::Flush(_) => {}
    }
    Ok(())
}
