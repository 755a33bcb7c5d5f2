//! SQLite persistence: agents, episodes, evaluations and checkpoints in one WAL-mode database in the
//! data directory, with schema migrations under `migrations/`.
//!
//! The store implements the hub's [`Repository`] port. Every [`Record`] arrives through its
//! [`Recorder`] half and is queued to one writer thread (`writer`), which commits them in batches
//! (one transaction per batch), so trainers and request handlers never wait for the disk. (Not through
//! the event bus: the bus lets a lagging subscriber skip events, and the store must see every
//! episode.) Each record's SQL is one arm of `apply`; reading everything back at start is
//! `loaders`. Checkpoints are rows replaced inside a transaction, so a crash leaves either the old
//! checkpoint or the new one, never half of one.

use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;
use std::sync::mpsc::{self, SyncSender};
use std::sync::{Arc, Mutex, PoisonError};
use std::thread::JoinHandle;
use std::time::Duration;

use rusqlite::Connection;

mod access;
mod apply;
mod columns;
mod loaders;
mod writer;

use writer::{FLUSH_TIMEOUT, Failures, QUEUE_CAPACITY, WAL_SIZE_LIMIT, Write, write_loop};

use crate::hub::idempotency::KeyRecord;
use crate::hub::repository::{AccessRecords, RepositoryError, StorageError, StorageHealth};
use crate::hub::sweep::SweepRecord;
use crate::hub::{AgentRecord, Record, Recorder, Repository};

/// The schema, one migration per entry, applied in order and tracked with `PRAGMA user_version`.
const MIGRATIONS: &[&str] = &[
    include_str!("migrations/001_init.sql"),
    include_str!("migrations/002_sweeps.sql"),
    include_str!("migrations/003_policies.sql"),
    include_str!("migrations/004_sweep_cluster.sql"),
    include_str!("migrations/005_derivations.sql"),
    include_str!("migrations/006_idempotency_keys.sql"),
    include_str!("migrations/007_access.sql"),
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
    fn load_access(&self) -> Result<AccessRecords, RepositoryError> {
        let _ = self.flush();
        Ok(access::load(&open_connection(&self.path)?)?)
    }
}

impl Recorder for Store {
    fn record(&self, record: Record) {
        self.send(Write::Record(record));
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
