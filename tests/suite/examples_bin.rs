//! The example binaries, for the tests that run them as a user would (`tests/cli.rs`,
//! `tests/paper_output.rs`): the ones cargo builds next to the test, brought up to date once
//! per run of the test binary (`cargo test --test suite` builds no examples, so binaries
//! left from an older checkout would otherwise run; an up-to-date build costs cargo's check
//! of its fingerprints alone).
//!
//! They are built into the target directory and profile this test binary was built in, read
//! from its own path (`<target>/<profile>/deps/suite-*`), and with the environment it was
//! started with: so `cargo test --release` finds `target/release/examples/`, and
//! `cargo llvm-cov`, which passes `--target-dir <target>/llvm-cov-target` on its command line
//! (not in the environment) and its instrumentation in `RUSTFLAGS`, gets instrumented examples
//! next to the instrumented test, whose profiles it merges.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

/// `<target>/<profile>`, the grandparent of this test binary (`<target>/<profile>/deps/`).
fn profile_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("test executable");
    exe.parent()
        .and_then(Path::parent)
        .expect("target/<profile>")
        .to_path_buf()
}

/// `target/<profile>/examples/`, next to this test's own `target/<profile>/deps/`.
pub fn examples_dir() -> PathBuf {
    profile_dir().join("examples")
}

/// The arguments that make cargo build into [`profile_dir`]: `--target-dir <target>` and the
/// profile (`--release`, none for `debug`, `--profile <name>` otherwise). A test built for an
/// explicit `--target <triple>` lives one level deeper (`<target>/<triple>/<profile>`): that
/// triple is passed on too.
fn build_args() -> Vec<String> {
    let profile_dir = profile_dir();
    let profile = profile_dir
        .file_name()
        .and_then(|p| p.to_str())
        .expect("profile directory name")
        .to_string();
    let above = profile_dir.parent().expect("target directory");
    // cargo marks the root of a target directory with CACHEDIR.TAG
    let (target_dir, triple) = match above.parent() {
        Some(root)
            if !above.join("CACHEDIR.TAG").exists() && root.join("CACHEDIR.TAG").exists() =>
        {
            let triple = above.file_name().and_then(|t| t.to_str()).map(String::from);
            (root.to_path_buf(), triple)
        }
        _ => (above.to_path_buf(), None),
    };
    let mut args = vec![
        "build".to_string(),
        "--examples".to_string(),
        "--target-dir".to_string(),
        target_dir.to_string_lossy().into_owned(),
    ];
    if let Some(triple) = triple {
        args.extend(["--target".to_string(), triple]);
    }
    match profile.as_str() {
        "debug" => {}
        "release" => args.push("--release".to_string()),
        other => args.extend(["--profile".to_string(), other.to_string()]),
    }
    args
}

/// The built example `name` (every example built, or found up to date, at the first call).
pub fn binary(name: &str) -> PathBuf {
    static BUILT: OnceLock<Result<(), String>> = OnceLock::new();
    let built = BUILT.get_or_init(|| {
        let args = build_args();
        let status = Command::new(env!("CARGO"))
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .args(&args)
            .status()
            .map_err(|e| format!("cargo {args:?}: {e}"))?;
        if status.success() {
            Ok(())
        } else {
            Err(format!("building the examples failed: cargo {args:?}"))
        }
    });
    if let Err(e) = built {
        panic!("{e}");
    }
    let path = examples_dir().join(name);
    assert!(path.exists(), "no example binary at {}", path.display());
    path
}
