//! Helpers shared by the end-to-end tests: where the real recordings and the peer fixtures are.
#![allow(dead_code)]

use std::path::PathBuf;

/// The repository root (tests run with the app crate's manifest dir as their cwd).
pub fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// A file of the real recordings in `../shared/data`.
pub fn shared_data(rel: &str) -> PathBuf {
    let p = repo_root().join("../shared/data").join(rel);
    assert!(
        p.exists(),
        "real recording {} is missing: the tests expect ../shared beside the repo",
        p.display()
    );
    p
}

/// The fixtures written by the Python peers (`tests/run.sh` generates them).
pub fn fixtures_dir() -> PathBuf {
    let dir = std::env::var_os("SITESCAN_FIXTURES")
        .map(PathBuf::from)
        .unwrap_or_else(|| repo_root().join("target/fixtures"));
    assert!(
        dir.join("manifest.json").exists(),
        "peer fixtures not found in {}: run the tests with tests/run.sh, which generates them",
        dir.display()
    );
    dir
}

/// The Python interpreter that has the peers installed.
pub fn peer_python() -> PathBuf {
    let p = std::env::var_os("SITESCAN_PEER_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| repo_root().join("target/peers-venv/bin/python"));
    assert!(
        p.exists(),
        "Python peers not installed at {}: run the tests with tests/run.sh",
        p.display()
    );
    p
}

/// A fresh scratch directory for one test.
pub fn scratch_dir(name: &str) -> PathBuf {
    let dir = repo_root().join("target/test-scratch").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}

/// Whether the tests run under CI (`CI` set to anything but empty, `0` or `false`).
pub fn in_ci() -> bool {
    std::env::var("CI").is_ok_and(|v| !v.is_empty() && v != "0" && !v.eq_ignore_ascii_case("false"))
}

/// The peers' Python for a test that may skip: None (with a message saying why) only when
/// `SITESCAN_PEER_PYTHON` is unset and not under CI; under CI a missing peer fails the test.
pub fn peer_python_or_skip(test: &str) -> Option<PathBuf> {
    if std::env::var_os("SITESCAN_PEER_PYTHON").is_none() && !in_ci() {
        eprintln!(
            "{test}: SKIPPED: SITESCAN_PEER_PYTHON is unset; run tests/run.sh (or set it to the \
             python of target/peers-venv) to check against the Python peers"
        );
        return None;
    }
    Some(peer_python())
}
