//! The example binaries, for the tests that run them as a user would (`tests/cli.rs`,
//! `tests/paper_output.rs`): the ones cargo builds next to the test, built first when missing.
#![allow(dead_code)]

use std::path::PathBuf;
use std::process::Command;

/// `target/<profile>/examples/`, next to this test's own `target/<profile>/deps/`.
pub fn examples_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("test executable");
    exe.parent()
        .and_then(|deps| deps.parent())
        .expect("target/<profile>")
        .join("examples")
}

/// The built example `name` (built, with every example, when missing).
pub fn binary(name: &str) -> PathBuf {
    let path = examples_dir().join(name);
    if !path.exists() {
        let release = examples_dir().to_string_lossy().contains("release");
        let mut cargo = Command::new(env!("CARGO"));
        cargo
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .args(["build", "--examples"]);
        if release {
            cargo.arg("--release");
        }
        let status = cargo.status().expect("cargo build --examples");
        assert!(status.success(), "building the examples failed");
    }
    assert!(path.exists(), "no example binary at {}", path.display());
    path
}
