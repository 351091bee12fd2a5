//! One short function per subcommand over the job layer (`formcage::jobs`) and the
//! library's jobs; what they print is in `print`.

mod analyze;
mod plan;
mod search;
mod tools;

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;

use crate::args::{Cli, Cmd};
use crate::print::print_warnings;
use formcage::{BackendChoice, Evaluator, GpuOptions};

/// Runs the command; its exit status (0, or NOT_FOUND for a search that found nothing).
pub fn run(cli: Cli) -> Result<ExitCode> {
    let ok = |r: Result<()>| r.map(|()| ExitCode::SUCCESS);
    match cli.cmd {
        Cmd::Surface(a) => ok(analyze::surface(a)),
        Cmd::Analyze(a) => ok(analyze::analyze(a)),
        Cmd::Verify(a) => ok(analyze::verify(a)),
        Cmd::Adjust(a) => search::adjust(a),
        Cmd::Design(a) => search::design(a),
        Cmd::Demo(a) => ok(analyze::demo(a)),
        Cmd::GpuInfo => ok(out!("{}", formcage::eval::gpu::gpu_info_text())),
        Cmd::Bench(a) => ok(tools::bench(a)),
        Cmd::Batch(a) => ok(tools::batch(a)),
        Cmd::Import(a) => ok(tools::import(a)),
        Cmd::Parts => ok(tools::parts()),
        Cmd::Plan(a) => plan::plan(a),
    }
}

/// Opens the run's evaluator once and prints the warnings of opening it.
pub fn open_evaluator(choice: BackendChoice, gpu: &GpuOptions) -> Result<Evaluator> {
    let ev = Evaluator::open(choice, gpu)?;
    print_warnings(&ev);
    Ok(ev)
}

/// The default output folder of a part: out/<name as a safe path component><suffix>; a
/// name such as "../../etc/evil" or "/etc/evil" stays inside out/.
pub fn default_out(name: &str, suffix: &str) -> PathBuf {
    PathBuf::from("out").join(format!(
        "{}{suffix}",
        formcage::output::names::safe_component(name)
    ))
}
