//! A counting semaphore for training slots: at most `--workers` agents train at once, the rest wait in
//! `queued` and can be cancelled while they wait.

use std::sync::{Condvar, Mutex, PoisonError};

/// Training slots.
#[derive(Debug)]
pub struct Slots {
    free: Mutex<usize>,
    changed: Condvar,
}

/// A held slot, returned when dropped.
pub struct Permit<'a> {
    slots: &'a Slots,
}

impl Drop for Permit<'_> {
    fn drop(&mut self) {
        *self
            .slots
            .free
            .lock()
            .unwrap_or_else(PoisonError::into_inner) += 1;
        self.slots.changed.notify_all();
    }
}

impl Slots {
    /// `n` slots.
    pub fn new(n: usize) -> Self {
        Self {
            free: Mutex::new(n),
            changed: Condvar::new(),
        }
    }

    /// Waits for a slot; gives up (None) as soon as `cancelled()` is true. Call [`Slots::wake`] after
    /// making `cancelled` true so that waiters re-check it.
    pub fn acquire(&self, cancelled: impl Fn() -> bool) -> Option<Permit<'_>> {
        let mut free = self.free.lock().unwrap_or_else(PoisonError::into_inner);
        loop {
            if cancelled() {
                return None;
            }
            if *free > 0 {
                *free -= 1;
                return Some(Permit { slots: self });
            }
            free = self
                .changed
                .wait(free)
                .unwrap_or_else(PoisonError::into_inner);
        }
    }

    /// Wakes every waiter so it re-checks its cancellation.
    pub fn wake(&self) {
        let _guard = self.free.lock().unwrap_or_else(PoisonError::into_inner);
        self.changed.notify_all();
    }
}
