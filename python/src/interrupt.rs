//! Long calls that Ctrl-C stops: the work runs on a thread of its own under a
//! `formcage::cancel` flag, with the GIL released, while the calling thread wakes every
//! [`POLL`] to run Python's signal handlers (`py.check_signals()`). When a handler raises
//! (KeyboardInterrupt on Ctrl-C), the flag is set, the work stops at its next poll (per row,
//! phase, basin or squeeze: well within 0.5 s), and that exception is raised; the work's
//! partial results are dropped. The calls write no files, so nothing is left half-written.

use std::sync::mpsc::{channel, RecvTimeoutError};
use std::time::Duration;

use formcage::cancel;
use pyo3::prelude::*;

use crate::lib_err;

/// How often the calling thread runs the signal handlers while the work goes on.
pub(crate) const POLL: Duration = Duration::from_millis(50);

/// The worker's stack: as large as a main thread's (the work it runs is written for one).
const STACK: usize = 8 << 20;

/// Runs `work` with the GIL released and Ctrl-C honoured (see the module's notes); a
/// library error raises `formcage.Error`, a panic in `work` resumes here (pyo3 raises it
/// as PanicException).
pub(crate) fn run<T, F>(py: Python<'_>, work: F) -> PyResult<T>
where
    T: Send,
    F: FnOnce() -> formcage::Result<T> + Send,
{
    let flag = cancel::Flag::new();
    let (done_tx, done_rx) = channel::<()>();
    std::thread::scope(|s| {
        let worker_flag = flag.clone();
        let worker = std::thread::Builder::new()
            .name("formcage".into())
            .stack_size(STACK)
            .spawn_scoped(s, move || {
                let r = cancel::with(&worker_flag, work);
                // The receiver outlives this thread (it is joined below).
                let _ = done_tx.send(());
                r
            })
            .map_err(|e| crate::invalid(format!("starting the worker thread: {e}")))?;
        let mut raised: Option<PyErr> = None;
        let mut done_rx = done_rx;
        loop {
            // (The receiver is not Sync: it goes into the GIL-free closure and back.)
            let (finished, rx) = py.detach(move || {
                let r = done_rx.recv_timeout(POLL);
                (!matches!(r, Err(RecvTimeoutError::Timeout)), done_rx)
            });
            done_rx = rx;
            if finished {
                break;
            }
            if raised.is_none() {
                if let Err(e) = py.check_signals() {
                    flag.set();
                    raised = Some(e);
                }
            }
        }
        let result = match py.detach(move || worker.join()) {
            Ok(r) => r,
            Err(panic) => std::panic::resume_unwind(panic),
        };
        match raised {
            Some(e) => Err(e),
            None => result.map_err(lib_err),
        }
    })
}
