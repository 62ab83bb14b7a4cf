//! `corridor`: the command line (DESIGN §6) — argument parsing and one file per command in
//! `cli/`; every stage lives in its own crate (see the README's layout table).

mod cli;

fn main() -> std::process::ExitCode {
    restore_sigpipe();
    cli::main()
}

/// `corridor predict … | head -3` must end the way `cat … | head -3` does: killed by SIGPIPE,
/// silently. Rust's runtime ignores SIGPIPE, so a write to a closed pipe returned EPIPE instead,
/// and each `println!` panicked with a backtrace ("failed printing to stdout") or the command
/// printed "error: Broken pipe". Nothing corridor saves goes through stdout (files are written
/// atomically under their own names), so dying there loses nothing.
#[cfg(unix)]
fn restore_sigpipe() {
    // SAFETY: called first in main, before any thread exists; SIG_DFL is always a valid handler.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

#[cfg(not(unix))]
fn restore_sigpipe() {}
