//! Progress on stderr: one bar helper for the squeezes of `verify` and the jobs of `batch`.

use formcage::batch::{JobEvent, JobStatus};

/// A bar on stderr when it is a terminal and the run is not quiet, else nothing.
pub struct Bar(Option<indicatif::ProgressBar>);

impl Bar {
    /// A bar counting `what` (`squeezes`, `jobs`); `with_message`: a slot for the current
    /// item after the estimate. Its length is set by the first update.
    pub fn new(quiet: bool, what: &str, with_message: bool) -> Bar {
        use std::io::IsTerminal;
        Bar((!quiet && std::io::stderr().is_terminal()).then(|| {
            let b = indicatif::ProgressBar::new(0);
            let msg = if with_message { " {msg}" } else { "" };
            let template =
                format!("{{bar:40}} {{pos}}/{{len}} {what}, {{elapsed}} elapsed, eta {{eta}}{msg}");
            b.set_style(
                indicatif::ProgressStyle::with_template(&template)
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            b
        }))
    }

    pub fn is_shown(&self) -> bool {
        self.0.is_some()
    }

    /// `n` of `total` done.
    pub fn set(&self, n: usize, total: usize) {
        if let Some(b) = &self.0 {
            b.set_length(total as u64);
            b.set_position(n as u64);
        }
    }

    fn bar(&self, total: usize) -> Option<&indicatif::ProgressBar> {
        let b = self.0.as_ref()?;
        if b.length() != Some(total as u64) {
            b.set_length(total as u64);
        }
        Some(b)
    }

    pub fn finish(&self) {
        if let Some(b) = &self.0 {
            b.finish_and_clear();
        }
    }
}

/// How `batch` shows progress: the bar on a terminal, a line per job on a pipe, or
/// nothing when quiet.
pub struct JobProgress {
    bar: Bar,
    lines: bool,
}

impl JobProgress {
    pub fn new(quiet: bool) -> JobProgress {
        let bar = Bar::new(quiet, "jobs", true);
        let lines = !quiet && !bar.is_shown();
        JobProgress { bar, lines }
    }

    pub fn event(&mut self, e: &JobEvent) {
        let (n, total, key) = (e.index + 1, e.total, e.key);
        if self.lines {
            match e.status {
                JobStatus::Started => {}
                JobStatus::Skipped => eprintln!("[{n}/{total}] {key}: complete, skipped"),
                JobStatus::Done { seconds } => {
                    eprintln!("[{n}/{total}] {key}: done in {seconds:.2} s")
                }
                JobStatus::Failed { error } => eprintln!("[{n}/{total}] {key}: FAILED: {error}"),
            }
        } else if let Some(b) = self.bar.bar(total) {
            match e.status {
                JobStatus::Started => b.set_message(key.to_string()),
                JobStatus::Failed { error } => {
                    b.println(format!("[{n}/{total}] {key}: FAILED: {error}"));
                    b.inc(1);
                }
                JobStatus::Skipped | JobStatus::Done { .. } => b.inc(1),
            }
        }
    }

    pub fn finish(self) {
        self.bar.finish();
    }
}
