//! One window per (folder, annotator name): two windows under the same name would each append
//! from their own in-memory state and silently clobber each other's work (issue 17, case 4).
//!
//! The lock is an OS advisory lock (`flock`, std's `File::try_lock`) on
//! `DIR/.corridor-locks/<name>.lock`. The kernel drops it the moment its process ends, however
//! it ends — exit, SIGKILL, a crash — and a power loss forgets it, so a dead owner's lock is
//! taken over on the next start and nothing ever blocks: a live owner is refused at once, with
//! the pid, host and start time it wrote into the file. Where the file system offers no locks
//! (some network mounts), the same file is checked by hand: a holder on this host whose process
//! is gone (no `/proc/<pid>`, another process start time under that pid, or another boot) is
//! dead. The file itself is never deleted: deleting a lock file races with the next opener.
//! Different names lock different files and work side by side.

use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

/// Folder of the lock files inside the annotated folder (hidden: the image listing skips it).
pub const LOCK_DIR: &str = ".corridor-locks";

/// Who holds a lock, as written into the lock file.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Holder {
    pub annotator: String,
    pub pid: u32,
    pub host: String,
    /// RFC 3339 time the window opened.
    pub started: String,
    /// Linux: `/proc/sys/kernel/random/boot_id` and the process start time (clock ticks since
    /// boot), so a pid reused after the owner died is not mistaken for it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub boot_id: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub proc_start: Option<u64>,
}

impl std::fmt::Display for Holder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "pid {} on host {} since {}", self.pid, self.host, self.started)
    }
}

impl Holder {
    /// This process.
    pub fn me(annotator: &str) -> Holder {
        Holder {
            annotator: annotator.to_string(),
            pid: std::process::id(),
            host: hostname(),
            started: crate::journal::now_rfc3339(),
            boot_id: boot_id(),
            proc_start: proc_start_ticks(std::process::id()),
        }
    }

    /// Whether this holder's process still runs. Another host's process cannot be checked and
    /// counts as alive (the refusal names the file to delete if it is not).
    pub fn is_alive(&self) -> bool {
        if self.host != hostname() {
            return true;
        }
        if let (Some(theirs), Some(ours)) = (&self.boot_id, boot_id())
            && *theirs != ours
        {
            return false; // the machine rebooted since (power loss): nothing of it runs
        }
        if !Path::new("/proc/self").exists() {
            return true; // no procfs to ask: be safe
        }
        match (proc_start_ticks(self.pid), self.proc_start) {
            (None, _) => false,
            (Some(now), Some(then)) => now == then,
            (Some(_), None) => true,
        }
    }
}

/// Why a lock was not taken.
#[derive(Debug)]
pub enum LockError {
    /// Another live window holds it.
    Held {
        path: PathBuf,
        annotator: String,
        holder: Option<Box<Holder>>,
    },
    Io(anyhow::Error),
}

impl std::fmt::Display for LockError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LockError::Held { path, annotator, holder } => {
                let dir = path.parent().and_then(Path::parent).unwrap_or(path);
                let who = holder.as_ref().map(|h| h.to_string()).unwrap_or_else(|| "another window".into());
                write!(
                    f,
                    "{} is already open for annotator \"{annotator}\" ({who}; lock {}). Close that window, or \
                     open with another --annotator name. A lock whose window has died is taken over \
                     automatically.",
                    dir.display(),
                    path.display()
                )
            }
            LockError::Io(e) => write!(f, "{e:#}"),
        }
    }
}

impl std::error::Error for LockError {}

/// A held lock; dropping it releases the lock.
#[derive(Debug)]
pub struct FolderLock {
    file: File,
    path: PathBuf,
    /// The previous holder whose window died without releasing (a crash, SIGKILL, power loss).
    pub took_over: Option<Holder>,
}

/// The lock file of `annotator` in `dir`: the name made file-safe, plus a hash of the exact
/// name so `a/b` and `a_b` never share a lock.
pub fn lock_path(dir: &Path, annotator: &str) -> PathBuf {
    let safe: String = annotator
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' })
        .take(40)
        .collect();
    let hash = corridor_schema::image_io::sha256_hex(annotator.as_bytes());
    dir.join(LOCK_DIR).join(format!("{safe}.{}.lock", &hash[..12]))
}

fn read_holder(file: &mut File) -> Option<Holder> {
    let mut text = String::new();
    file.seek(SeekFrom::Start(0)).ok()?;
    file.read_to_string(&mut text).ok()?;
    serde_json::from_str(text.trim()).ok()
}

fn write_holder(file: &mut File, holder: &Holder) -> std::io::Result<()> {
    let text = serde_json::to_string(holder).map_err(std::io::Error::other)?;
    file.set_len(0)?;
    file.seek(SeekFrom::Start(0))?;
    file.write_all(text.as_bytes())?;
    file.write_all(b"\n")?;
    file.sync_data()
}

impl FolderLock {
    /// Take the lock of (`dir`, `annotator`) or say who holds it. Never waits.
    #[allow(clippy::result_large_err)] // taken once per window start; the error is shown, not propagated far
    pub fn acquire(dir: &Path, annotator: &str) -> Result<FolderLock, LockError> {
        let path = lock_path(dir, annotator);
        let io = |e: std::io::Error, what: &str| LockError::Io(anyhow::anyhow!("{what} {}: {e}", path.display()));
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).map_err(|e| io(e, "creating the lock folder for"))?;
        }
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(|e| io(e, "opening"))?;
        let previous = match file.try_lock() {
            Ok(()) => read_holder(&mut file),
            Err(std::fs::TryLockError::WouldBlock) => {
                let holder = read_holder(&mut file).map(Box::new);
                return Err(LockError::Held { holder, path, annotator: annotator.into() });
            }
            // No advisory locks here: judge the holder written in the file by hand.
            Err(std::fs::TryLockError::Error(_)) => match read_holder(&mut file) {
                Some(h) if h.is_alive() && h.pid != std::process::id() => {
                    return Err(LockError::Held { holder: Some(Box::new(h)), path, annotator: annotator.into() });
                }
                other => other,
            },
        };
        write_holder(&mut file, &Holder::me(annotator)).map_err(|e| io(e, "writing"))?;
        Ok(FolderLock { file, path, took_over: previous })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for FolderLock {
    fn drop(&mut self) {
        // A clean exit empties the file (no takeover to report next time) and unlocks it. Not
        // left to closing the file: a child forked meanwhile (any `Command::spawn` in this
        // process) holds a copy of the descriptor until it execs, and the lock lives as long as
        // any copy — an explicit unlock releases it for all of them (seen as a flaky refusal
        // when the tests spawn processes in parallel).
        let _ = self.file.set_len(0);
        let _ = self.file.unlock();
    }
}

/// Open the lock for a window and turn a refusal into the message the user sees.
pub fn lock_folder(dir: &Path, annotator: &str) -> Result<FolderLock> {
    FolderLock::acquire(dir, annotator).map_err(|e| anyhow::anyhow!("{e}")).context("cannot open the folder")
}

/// The host name (Linux: the kernel's; elsewhere the environment's).
pub fn hostname() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .or_else(|| std::env::var("HOSTNAME").ok().filter(|s| !s.is_empty()))
        .or_else(|| std::env::var("COMPUTERNAME").ok().filter(|s| !s.is_empty()))
        .unwrap_or_else(|| "unknown-host".into())
}

fn boot_id() -> Option<String> {
    std::fs::read_to_string("/proc/sys/kernel/random/boot_id").ok().map(|s| s.trim().to_string())
}

/// Start time of process `pid` in clock ticks since boot (`/proc/<pid>/stat`, field 22), or
/// `None` when no such process exists.
pub fn proc_start_ticks(pid: u32) -> Option<u64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // The command name (field 2) is in parentheses and may hold spaces: count after the last ')'.
    let rest = &stat[stat.rfind(')')? + 1..];
    rest.split_whitespace().nth(19)?.parse().ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_lock_under_the_same_name_is_refused_with_the_holder_and_other_names_work() {
        let dir = tempfile::tempdir().unwrap();
        let a = FolderLock::acquire(dir.path(), "alice").unwrap();
        assert!(a.took_over.is_none());
        let err = FolderLock::acquire(dir.path(), "alice").unwrap_err();
        let msg = err.to_string();
        let me = Holder::me("alice");
        assert!(msg.contains(&format!("pid {}", me.pid)) && msg.contains(&me.host), "{msg}");
        assert!(msg.contains("since 20"), "{msg}");
        let b = FolderLock::acquire(dir.path(), "bob").expect("another name works side by side");
        assert_ne!(a.path(), b.path());
        drop(a);
        let again = FolderLock::acquire(dir.path(), "alice").expect("released on drop");
        assert!(again.took_over.is_none(), "a clean exit leaves nothing to take over");
    }

    #[test]
    fn names_that_sanitise_alike_get_different_files() {
        let d = Path::new("/x");
        assert_ne!(lock_path(d, "a/b"), lock_path(d, "a_b"));
        assert!(lock_path(d, "../../etc").starts_with("/x/.corridor-locks"));
    }

    #[test]
    fn liveness_by_hand_knows_a_dead_pid_a_reused_pid_and_a_reboot() {
        let me = Holder::me("x");
        assert!(me.is_alive());
        // A child that has exited and been reaped: its pid names no process (until reused).
        let mut child = std::process::Command::new("true").spawn().unwrap();
        let pid = child.id();
        child.wait().unwrap();
        if proc_start_ticks(pid).is_none() {
            assert!(!Holder { pid, ..me.clone() }.is_alive());
        }
        // Our own pid but another start time: a reused pid, the holder is dead.
        let reused = Holder { proc_start: me.proc_start.map(|t| t + 1), ..me.clone() };
        assert_eq!(reused.is_alive(), me.proc_start.is_none());
        let rebooted = Holder { boot_id: Some("another-boot".into()), ..me.clone() };
        assert_eq!(rebooted.is_alive(), me.boot_id.is_none());
        // Another host cannot be asked: it counts as alive.
        assert!(Holder { host: "elsewhere".into(), pid, ..me }.is_alive());
    }
}
