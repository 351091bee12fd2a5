//! Cooperative cancellation: a caller that may want to stop a long computation (the Python
//! extension on Ctrl-C) runs it inside [`with`] and sets the [`Flag`] from another thread;
//! the long loops poll the flag and the computation returns [`Error::Interrupted`].
//!
//! Contract:
//! - The flag belongs to the thread that called [`with`] (for the duration of the call), not
//!   to the process: computations on other threads, and tests running beside each other,
//!   are not affected by it.
//! - A loop that runs on rayon's threads takes its [`Check`] with [`current`] on the calling
//!   thread before it fans out, and polls that; a nested call made from a rayon task (an
//!   analysis per placement in `design`) is wrapped in [`with`] again by the loop that makes
//!   it ([`Check::scope`]).
//! - Polls are one relaxed atomic load, made per row, per phase, per basin or per squeeze:
//!   never per cell. With no [`with`] around it a computation polls nothing that can be set.
//! - A computation that sees the flag stops as soon as it can and returns
//!   [`Error::Interrupted`]: what it had computed is discarded, and it writes no file (the
//!   writers of `output` write whole files by rename or not at all).
//! - Where a loop has no way to return the error (a row writer), it skips its remaining
//!   work; the function that owns the loop then reports [`Error::Interrupted`] itself.

use std::cell::RefCell;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use crate::error::{Error, Result};

/// A request to stop, shared between the thread that sets it and the computation.
#[derive(Debug, Clone, Default)]
pub struct Flag(Arc<AtomicBool>);

impl Flag {
    pub fn new() -> Flag {
        Flag::default()
    }

    /// Asks the computation running under this flag to stop.
    pub fn set(&self) {
        self.0.store(true, Ordering::Relaxed);
    }

    pub fn is_set(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}

thread_local! {
    static CURRENT: RefCell<Option<Flag>> = const { RefCell::new(None) };
}

/// Runs `f` with `flag` as this thread's cancellation flag (the previous one, if any, is
/// restored afterwards, also when `f` panics).
pub fn with<T>(flag: &Flag, f: impl FnOnce() -> T) -> T {
    struct Restore(Option<Flag>);
    impl Drop for Restore {
        fn drop(&mut self) {
            let prev = self.0.take();
            CURRENT.with(|c| *c.borrow_mut() = prev);
        }
    }
    let prev = CURRENT.with(|c| c.borrow_mut().replace(flag.clone()));
    let _restore = Restore(prev);
    f()
}

/// This thread's cancellation flag as a [`Check`] (one that never fires outside [`with`]).
pub fn current() -> Check {
    Check(CURRENT.with(|c| c.borrow().clone()))
}

/// The poll of a loop: cheap to clone and to send to rayon's threads.
#[derive(Debug, Clone, Default)]
pub struct Check(Option<Flag>);

impl Check {
    /// Whether a stop was asked for.
    #[inline]
    pub fn stopped(&self) -> bool {
        self.0.as_ref().is_some_and(Flag::is_set)
    }

    /// `Err(Error::Interrupted)` once a stop was asked for.
    #[inline]
    pub fn check(&self) -> Result<()> {
        if self.stopped() {
            Err(Error::Interrupted)
        } else {
            Ok(())
        }
    }

    /// Runs `f` (on any thread, a rayon task's included) under this check's flag, so that
    /// the computations `f` makes poll it too.
    pub fn scope<T>(&self, f: impl FnOnce() -> T) -> T {
        match &self.0 {
            Some(flag) => with(flag, f),
            None => f(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_flag_is_seen_inside_with_only_and_on_this_thread_only() {
        let flag = Flag::new();
        flag.set();
        assert!(!current().stopped());
        with(&flag, || {
            assert!(matches!(current().check(), Err(Error::Interrupted)));
            let check = current();
            // Another thread sees it through the check it was given, not on its own.
            std::thread::scope(|s| {
                s.spawn(|| {
                    assert!(!current().stopped());
                    assert!(check.stopped());
                    check.scope(|| assert!(current().stopped()));
                    assert!(!current().stopped());
                });
            });
        });
        assert!(current().check().is_ok());
    }
}
