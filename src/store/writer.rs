//! The store's writer thread: writes queue up (bounded, so a stalled disk pushes back instead of
//! filling memory), and one thread commits them in batches, one transaction a batch, falling back to
//! one write a transaction when a batch fails so that a bad write loses only itself. What failed is
//! kept for the health report.

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, Sender};
use std::sync::{Mutex, PoisonError};
use std::time::{Duration, Instant};

use rusqlite::Connection;

use super::apply::apply;
use crate::hub::Record;

/// One queued write.
pub(super) enum Write {
    /// Something to store.
    Record(Record),
    /// Answers once everything queued before it has been tried.
    Flush(Sender<()>),
}

impl Write {
    fn describe(&self) -> String {
        match self {
            Write::Record(record) => record.describe(),
            Write::Flush(_) => "flush".into(),
        }
    }
}

/// Writes queued at most (senders wait beyond it: back-pressure instead of unbounded memory, since
/// checkpoints can be megabytes each).
pub(super) const QUEUE_CAPACITY: usize = 256;
/// Longest [`Recorder::flush`] waits for the writer.
pub(super) const FLUSH_TIMEOUT: Duration = Duration::from_secs(60);

/// Failures the writer thread has seen, and the writes it has yet to commit, shared with the store's
/// readers.
#[derive(Debug, Default)]
pub(super) struct Failures {
    pub(super) count: AtomicU64,
    pub(super) detail: Mutex<FailureDetail>,
    pub(super) queued: AtomicU64,
}

#[derive(Debug, Default)]
pub(super) struct FailureDetail {
    pub(super) failing: bool,
    pub(super) last_error: Option<String>,
    pub(super) unsaved_checkpoints: BTreeMap<String, String>,
}

impl Failures {
    /// Counts `write` as not stored, because of `error`.
    pub(super) fn record(&self, write: &Write, error: &dyn std::fmt::Display) {
        let message = format!("{}: {error}", write.describe());
        tracing::error!(error = %message, "store: a write failed");
        self.count.fetch_add(1, Ordering::AcqRel);
        let mut detail = self.detail.lock().unwrap_or_else(PoisonError::into_inner);
        if let Write::Record(Record::Checkpoint { id, .. }) = write {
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
            if let Write::Record(Record::Checkpoint { id, .. } | Record::Deleted { id }) = write {
                detail.unsaved_checkpoints.remove(id);
            }
        }
        if whole_batch {
            detail.failing = false;
        }
    }
}

/// Longest a write waits before its batch is committed.
const BATCH_WINDOW: Duration = Duration::from_millis(50);
/// Most writes in one transaction.
const BATCH_MAX: usize = 2000;

/// Largest write-ahead log kept on disk between checkpoints, in bytes.
pub(super) const WAL_SIZE_LIMIT: i64 = 64 << 20;

pub(super) fn write_loop(mut conn: Connection, receiver: Receiver<Write>, failures: &Failures) {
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
        batch.iter().try_for_each(|w| apply_write(&tx, w))?;
        tx.commit()
    });
    if all.is_ok() {
        failures.stored(batch, true);
        return;
    }
    for write in batch {
        let one = conn.transaction().and_then(|tx| {
            apply_write(&tx, write)?;
            tx.commit()
        });
        match one {
            Ok(()) => failures.stored([write], false),
            Err(e) => failures.record(write, &e),
        }
    }
}

/// Executes one queued write inside `tx` (a flush has nothing to store).
fn apply_write(tx: &rusqlite::Transaction<'_>, write: &Write) -> Result<(), rusqlite::Error> {
    match write {
        Write::Record(record) => apply(tx, record),
        Write::Flush(_) => Ok(()),
    }
}
