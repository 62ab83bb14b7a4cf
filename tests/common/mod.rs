//! Helpers every end-to-end test of the CLI shares: run the real binary, read what it printed.
//! (A folder module, so Cargo does not take it for a test of its own; each test file uses a
//! part of it, hence the allow.)
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The checkout the tests run in (its sample_data/, models/, scripts), from Cargo at run time.
/// The compile-time `env!("CARGO_MANIFEST_DIR")` is the checkout that *built* the binary, and
/// Cargo reuses a test binary built from an identical checkout elsewhere when both share a
/// `CARGO_TARGET_DIR` (CI's warm cache): paths into that other folder, gone or stale.
pub fn checkout() -> PathBuf {
    std::env::var_os("CARGO_MANIFEST_DIR").unwrap_or_else(|| env!("CARGO_MANIFEST_DIR").into()).into()
}

/// `corridor ARGS…`, run to completion.
pub fn corridor(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_corridor")).args(args).output().expect("run corridor")
}

pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// stdout then stderr, for messages that may land on either.
pub fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

/// A path as the `&str` argument `corridor` takes (tests' temporary paths are UTF-8).
pub fn p(path: &Path) -> &str {
    path.to_str().unwrap()
}
