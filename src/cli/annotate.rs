//! `corridor annotate`: start the annotator, the product's first step, from the one command
//! users know. The annotator is its own program (`annotator/`, egui: no burn, no plotters, so
//! it builds in a fraction of the CLI's time); this only finds it and hands it the arguments.

use anyhow::{Result, bail};
use std::path::PathBuf;
use std::process::ExitCode;

/// Where the annotator is looked for, in order: this variable, the folder of this `corridor`
/// binary (where `cargo build --release -p corridor-annotator` puts it), then PATH.
pub const ANNOTATOR_ENV: &str = "CORRIDOR_ANNOTATOR";

#[derive(Debug, clap::Args)]
#[command(
    after_help = "Runs corridor-annotator with the same arguments (its own --help lists them: DIR, \
--annotator NAME, --mode judge, ...). It is found as $CORRIDOR_ANNOTATOR, beside this corridor binary, \
or on PATH; build it once with `cargo build --release -p corridor-annotator`.\n\nExamples:\n  \
corridor annotate sample_data --annotator alice\n  corridor annotate sample_data --annotator alice --mode judge",
    disable_help_flag = true
)]
pub struct Args {
    /// corridor-annotator's arguments (`corridor annotate --help` shows its own help)
    #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
    pub args: Vec<std::ffi::OsString>,
}

fn annotator() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os(ANNOTATOR_ENV) {
        return Some(PathBuf::from(p));
    }
    let name = format!("corridor-annotator{}", std::env::consts::EXE_SUFFIX);
    let beside = std::env::current_exe().ok().and_then(|e| e.parent().map(|d| d.join(&name)));
    beside.filter(|p| p.is_file()).or_else(|| {
        std::env::var_os("PATH")
            .and_then(|path| std::env::split_paths(&path).map(|d| d.join(&name)).find(|p| p.is_file()))
    })
}

pub fn run(a: Args) -> Result<ExitCode> {
    let Some(bin) = annotator() else {
        bail!(
            "corridor-annotator is not built: `cargo build --release -p corridor-annotator` puts it beside \
             this corridor, or run it as `cargo run --release -p corridor-annotator -- DIR --annotator NAME`"
        );
    };
    let mut cmd = std::process::Command::new(&bin);
    cmd.args(&a.args);
    let starting = || format!("starting {} (${ANNOTATOR_ENV} or beside corridor)", bin.display());
    // On Unix the annotator takes this process's place: its pid, its signals (a `kill` of the pid
    // the user sees reaches the window that holds the journal's lock) and its exit code.
    #[cfg(unix)]
    {
        use std::os::unix::process::CommandExt;
        let e = cmd.exec();
        Err(anyhow::Error::new(e).context(starting()))
    }
    #[cfg(not(unix))]
    {
        use anyhow::Context as _;
        let status = cmd.status().with_context(starting)?;
        // Its own exit code (1 for bad input, 2 for a usage error), or 1 if a signal ended it.
        Ok(ExitCode::from(status.code().map_or(1, |c| u8::try_from(c).unwrap_or(1))))
    }
}
