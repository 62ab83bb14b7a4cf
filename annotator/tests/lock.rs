//! One window per (folder, annotator name), across processes: a second window under the same
//! name refuses, naming the live holder; a holder killed with SIGKILL leaves a lock the next
//! start takes over at once; other names work side by side (issue 17, case 4).

use corridor_annotator::{AnnotatorApp, Mode};
use std::io::BufRead;
use std::path::Path;
use std::time::Duration;

const CHILD_ENV: &str = "CORRIDOR_ANNOTATOR_LOCK_CHILD";

fn make_image(dir: &Path) {
    image::RgbImage::from_pixel(32, 24, image::Rgb([90, 90, 90])).save(dir.join("a.png")).unwrap();
}

/// The child: opens the folder as "alice", says so, and waits to be killed.
#[test]
fn lock_child() {
    let Ok(dir) = std::env::var(CHILD_ENV) else { return };
    let _app = AnnotatorApp::open(Path::new(&dir), "alice", Mode::Annotate, None).unwrap();
    println!("LOCKED {}", std::process::id());
    use std::io::Write;
    std::io::stdout().flush().unwrap();
    loop {
        std::thread::sleep(Duration::from_secs(1));
    }
}

fn open_err(dir: &Path, who: &str, mode: Mode) -> String {
    match AnnotatorApp::open(dir, who, mode, Some(1)) {
        Ok(_) => panic!("a second window for {who} was allowed"),
        Err(e) => format!("{e:#}"),
    }
}

#[test]
fn a_second_window_under_the_same_name_refuses_and_a_killed_one_is_taken_over() {
    let dir = tempfile::tempdir().unwrap();
    make_image(dir.path());
    let mut child = std::process::Command::new(std::env::current_exe().unwrap())
        .args(["--exact", "lock_child", "--nocapture", "--test-threads=1"])
        .env(CHILD_ENV, dir.path())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let stdout = child.stdout.take().unwrap();
    let pid = std::io::BufReader::new(stdout)
        .lines()
        .map_while(Result::ok)
        // The harness prints "test lock_child ... " before it on the same line.
        .find_map(|l| l.split_once("LOCKED ").map(|(_, pid)| pid.trim().to_string()))
        .expect("the child never opened the folder");
    assert_eq!(pid, child.id().to_string());

    // Same name, same folder: refused, naming the holder (pid, host, start time), in both modes.
    let msg = open_err(dir.path(), "alice", Mode::Annotate);
    let host = corridor_annotator::lock::hostname();
    assert!(msg.contains(&format!("pid {pid} on host {host} since ")), "{msg}");
    assert!(msg.contains("annotator \"alice\""), "{msg}");
    assert!(open_err(dir.path(), "alice", Mode::Judge).contains(&format!("pid {pid}")));
    // Another name works side by side.
    let bob = AnnotatorApp::open(dir.path(), "bob", Mode::Annotate, None).expect("bob is not alice");

    // SIGKILL: the owner is gone without any cleanup; the next start takes the lock over.
    child.kill().unwrap();
    child.wait().unwrap();
    let app = AnnotatorApp::open(dir.path(), "alice", Mode::Annotate, None).expect("a dead owner's lock is taken over");
    let held = app.annotate().unwrap().session.took_over_lock().expect("the takeover is reported").clone();
    assert_eq!(held.pid.to_string(), pid);
    assert_eq!((held.annotator.as_str(), held.host.as_str()), ("alice", host.as_str()));
    drop(bob);
}
