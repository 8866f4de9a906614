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
