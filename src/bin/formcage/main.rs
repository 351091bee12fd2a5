//! The `formcage` command line: parses flags (`args`), runs the command over the library's
//! job layer (`commands`), prints (`print`, `progress`), and turns an error into one line on
//! stderr and an exit status: 0 ok, 1 error, NOT_FOUND (2) nothing found, `args::USAGE`
//! (64) a command line that does not parse, 130 interrupted.

use std::process::ExitCode;

use clap::Parser;

/// Writes to stdout, returning an error instead of panicking when stdout is closed or
/// full: a closed pipe (`formcage analyze --json | head`) ends the run quietly (see
/// `main`), any other write error is a one-line error.
macro_rules! out {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        anyhow::Context::context(write!(std::io::stdout().lock(), $($t)*), "writing to stdout")
    }};
}

macro_rules! outln {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        anyhow::Context::context(writeln!(std::io::stdout().lock(), $($t)*), "writing to stdout")
    }};
}

mod args;
mod commands;
mod print;
mod progress;

use args::Cli;

/// Exit status of a run that worked but found nothing to recommend: `adjust` without a
/// V-bottom in form closure, `design` without a placement (1 is an error, 0 success).
pub const NOT_FOUND: u8 = 2;

fn main() -> ExitCode {
    // Mesa's Vulkan device-select layer complains on stderr on headless machines (no
    // XDG_RUNTIME_DIR); it adds nothing here. Set before any thread exists.
    if std::env::var_os("NODEVICE_SELECT").is_none() {
        std::env::set_var("NODEVICE_SELECT", "1");
    }
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => return args::usage_error(&e),
    };
    tracing_subscriber::fmt()
        .with_env_filter(tracing_subscriber::EnvFilter::from_env("FORMCAGE_LOG"))
        .with_writer(std::io::stderr)
        .init();
    // Ctrl-C and SIGTERM remove the temporaries being written (a SIGKILL's are removed
    // by the next run into the folder), then exit as the shell expects.
    let _ = ctrlc::set_handler(|| {
        formcage::output::atomic::remove_all_temporaries();
        std::process::exit(130);
    });
    match commands::run(cli) {
        Ok(code) => code,
        Err(e) if is_broken_pipe(&e) => {
            // The reader went away (`| head`): nothing is wrong, as with ripgrep.
            ExitCode::SUCCESS
        }
        Err(e) => {
            // One line: the chain of contexts joined by ': '.
            let msg = format!("{e:#}").replace('\n', " ");
            eprintln!("formcage: error: {msg}");
            ExitCode::FAILURE
        }
    }
}

fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}
