//! The examples' command lines: every example run with a table of bad arguments exits with
//! status 2 and one line, `error: ...`, that names the flag, before any work starts, and never
//! panics; `--help` exits with 0.
//!
//! The example binaries are the ones cargo builds next to this test (`cargo test` builds every
//! example in the same profile, into `target/<profile>/examples/`). When one is missing (a
//! `cargo test --test suite cli::` that built no examples), the test builds them first with
//! `cargo build --examples` in its own profile.

use std::process::Command;

use crate::examples_bin::binary;

/// Run `name` with `args`; returns (status code, stdout, stderr).
fn run(name: &str, args: &[&str]) -> (Option<i32>, String, String) {
    let out = Command::new(binary(name))
        .args(args)
        .current_dir(std::env::temp_dir())
        .output()
        .expect("run example");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Bad arguments for every example that has these flags, and the flag each message must name.
const COMMON: &[(&[&str], &str)] = &[
    (&["--bogus"], "--bogus"),
    (&["--seed", "x"], "--seed"),
    (&["--threads", "0"], "--threads"),
    (&["--threads", "many"], "--threads"),
];

const SAMPLING: &[(&[&str], &str)] = &[
    (&["--steps", "0"], "--steps"),
    (&["--steps", "-5"], "--steps"),
    (&["--steps", "1e3"], "--steps"),
    (&["--blocks", "0"], "--blocks"),
    (&["--blocks", "1"], "--blocks"),
    (&["--sample-every", "0"], "--sample-every"),
    (&["--equilibrate", "lots"], "--equilibrate"),
    // 100 steps sampled every 10 give 10 samples, fewer than the 20 blocks
    (&["--steps", "100"], "--steps"),
];

const JSON: &[(&[&str], &str)] = &[
    (&["--json"], "--json"),
    // the next flag is not taken as the file name
    (&["--json", "--threads", "1"], "--json"),
];

/// The trajectory, log and checkpoint flags (`RunFiles`), which every example but
/// `fingerprint` and `scaling` has.
const RUN_FILES: &[(&[&str], &str)] = &[
    (&["--trajectory-every", "0"], "--trajectory-every"),
    (&["--trajectory-every", "-3"], "--trajectory-every"),
    (&["--trajectory-every", "often"], "--trajectory-every"),
    (&["--log-every", "0"], "--log-every"),
    (&["--log-every", "1.5"], "--log-every"),
    (&["--checkpoint-every", "x"], "--checkpoint-every"),
    (&["--checkpoint-every", "0"], "--checkpoint-every"),
    (&["--trajectory", "t.txt"], "--trajectory"),
    (&["--trajectory", "t"], "--trajectory"),
    (&["--trajectory", "/nonexistent-dir/t.gsd"], "--trajectory"),
    (&["--trajectory", "/nonexistent-dir/t.xyz"], "--trajectory"),
    (&["--trajectory", "/tmp"], "--trajectory"),
    (&["--trajectory"], "--trajectory"),
    (&["--log", "/nonexistent-dir/log.csv"], "--log"),
    (&["--log"], "--log"),
    (
        &["--checkpoint", "/nonexistent-dir/run.ckpt"],
        "--checkpoint",
    ),
    (&["--checkpoint", "/tmp"], "--checkpoint"),
    (&["--restart", "/nonexistent-dir/run.ckpt"], "--restart"),
    (&["--restart"], "--restart"),
];

/// Each example's own bad arguments.
fn own(name: &str) -> Vec<(&'static [&'static str], &'static str)> {
    match name {
        "shear" => {
            let mut v = own("fluid");
            v.push((&["--shear-rate", "0"], "--shear-rate"));
            v.push((&["--bins", "1"], "--bins"));
            v
        }
        "fluid" => vec![
            (&["--dim", "4"], "--dim"),
            (&["--box", "0"], "--box"),
            (&["--box", "1"], "--box"),
            (&["--density", "-1"], "--density"),
            (&["--density", "nan"], "--density"),
            (&["--dt", "0"], "--dt"),
            (&["--kbt", "-1"], "--kbt"),
            (&["--integrator", "leapfrog"], "--integrator"),
            (&["--s", "0"], "--s"),
            (&["--skin", "-0.1"], "--skin"),
            // at kBT = 0 a random force contradicts the fluctuation-dissipation relation
            (&["--kbt", "0"], "--sigma"),
        ],
        "single_colloid" | "colloid_rdf" => vec![
            // the colloid's 4 constituents alone exceed round(0.01 * 100) = 1 particle
            (&["--density", "0.01"], "--density"),
            (&["--density", "0"], "--density"),
            (&["--box", "2"], "--box"),
            (&["--dim", "1"], "--dim"),
            (&["--model", "glass"], "--model"),
            (&["--stiffness", "0"], "--stiffness"),
            (&["--kbt", "-0.5"], "--kbt"),
        ],
        "shear_temperature" | "suspension_viscosity" => vec![
            (&["--r-eff", "0", "--phis", "0,0.1"], "--r-eff"),
            (&["--r-eff", "0.001", "--phis", "0,0.1"], "--r-eff"),
            (&["--phis", "0,1.5"], "--phis"),
            (&["--phis", "a,b"], "--phis"),
            (&["--shape", "triangle"], "--shape"),
            (&["--shape", "octahedron:0.2"], "--shape"),
            (&["--model", "glass"], "--model"),
            (&["--rdf-steps", "0"], "--rdf-steps"),
            (&["--quiet", "maybe"], "--quiet"),
        ],
        "paper" => vec![
            (&["--steps", "5"], "--steps"),
            (&["--rates", "0"], "--rates"),
            (&["--blocks", "1"], "--blocks"),
            (&["--model", "glass"], "--model"),
            (&["--full", "maybe"], "--full"),
            (&["--keep-checkpoints", "maybe"], "--keep-checkpoints"),
        ],
        "soak" => vec![
            (&["--steps", "0"], "--steps"),
            (&["--rate", "nan"], "--rate"),
            (&["--blocks", "2"], "--blocks"),
            (&["--stiffness", "0"], "--stiffness"),
            (&["--sample-every", "0"], "--sample-every"),
            (&["--colloids", "x"], "--colloids"),
        ],
        "viscosity_two_ways" => vec![(&["--dim", "4"], "--dim"), (&["--blocks", "1"], "--blocks")],
        "accuracy_vs_cost" => vec![
            (&["--time", "0"], "--time"),
            (&["--scenes", "fluid-4d"], "--scenes"),
            (&["--quick", "perhaps"], "--quick"),
        ],
        "stability_map" => vec![
            (&["--iterations", "x"], "--iterations"),
            (&["--steps", "0"], "--steps"),
        ],
        "trajectory" => vec![
            (&["--dim", "5"], "--dim"),
            (&["--density", "0.01"], "--density"),
            (&["--colloids", "500"], "--colloids"),
        ],
        "run" => vec![],
        _ => vec![],
    }
}

/// Which shared tables apply to `name`.
fn tables(name: &str) -> Vec<(&'static [&'static str], &'static str)> {
    let mut t: Vec<(&'static [&'static str], &'static str)> = COMMON.to_vec();
    if !matches!(
        name,
        "run"
            | "paper"
            | "stability_map"
            | "accuracy_vs_cost"
            | "trajectory"
            | "soak"
            | "viscosity_two_ways"
    ) {
        t.extend_from_slice(SAMPLING);
    }
    t.extend_from_slice(JSON);
    t.extend_from_slice(RUN_FILES);
    t.extend(own(name));
    t
}

/// Every example that runs a simulation (`fingerprint` and `scaling`, a hash and a timing,
/// take none of the output flags and are checked by CI).
const EXAMPLES: [&str; 13] = [
    "fluid",
    "shear",
    "single_colloid",
    "colloid_rdf",
    "shear_temperature",
    "suspension_viscosity",
    "paper",
    "accuracy_vs_cost",
    "stability_map",
    "trajectory",
    "run",
    "soak",
    "viscosity_two_ways",
];

#[test]
fn every_example_refuses_bad_arguments_in_one_line_naming_the_flag() {
    let mut checked = 0;
    for name in EXAMPLES {
        for (args, flag) in tables(name) {
            let mut full: Vec<&str> = args.to_vec();
            if name == "run" {
                // the scene file is positional; a good one, so only the flag can be wrong
                full.insert(
                    0,
                    concat!(env!("CARGO_MANIFEST_DIR"), "/examples/scenes/fig3.toml"),
                );
            }
            let (code, _, err) = run(name, &full);
            let what = format!("{name} {}", full.join(" "));
            assert!(!err.contains("panicked"), "{what}: panicked: {err}");
            assert_eq!(code, Some(2), "{what}: exit code {code:?}, stderr {err}");
            let lines: Vec<&str> = err.lines().collect();
            assert_eq!(lines.len(), 1, "{what}: not one line: {err}");
            assert!(lines[0].starts_with("error: "), "{what}: {err}");
            assert!(
                lines[0].contains(flag),
                "{what}: `{}` does not name {flag}",
                lines[0]
            );
            checked += 1;
        }
    }
    assert!(checked > 400, "{checked} cases");
}

#[test]
fn every_example_prints_its_help() {
    for name in EXAMPLES {
        let (code, out, err) = run(name, &["--help"]);
        assert_eq!(code, Some(0), "{name} --help: {err}");
        assert!(out.contains("Usage:"), "{name} --help: {out}");
        assert!(out.contains("--threads"), "{name} --help lists --threads");
        for flag in [
            "--trajectory ",
            "--trajectory-every",
            "--log ",
            "--log-every",
            "--checkpoint ",
            "--checkpoint-every",
            "--restart",
        ] {
            assert!(out.contains(flag), "{name} --help lists {flag}");
        }
        // the examples of several runs say how their files are named
        let sweep = !matches!(
            name,
            "fluid" | "shear" | "single_colloid" | "trajectory" | "soak"
        );
        assert_eq!(
            out.contains(".runK"),
            sweep,
            "{name} --help on files per run"
        );
        assert!(
            !out.contains("stop-after-steps"),
            "{name}: the test flag is hidden"
        );
    }
}

#[test]
fn switches_take_an_optional_value() {
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/scenes/fig3.toml");
    for args in [
        vec![scene, "--check"],
        vec![scene, "--check", "true", "--quiet", "false"],
        vec!["--quiet", "false", "--check=true", scene],
    ] {
        let (code, out, err) = run("run", &args);
        assert_eq!(code, Some(0), "run {}: {err}", args.join(" "));
        assert!(out.contains("a valid scene"), "{out}");
    }
}

#[test]
fn a_bad_scene_file_is_reported_with_its_line() {
    let dir = std::env::temp_dir().join(format!("dpd-core-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let cases = [
        ("unknown.toml", "dim = 2\nboxx = 10.0\n", ":2:", "boxx"),
        (
            "type.toml",
            "dim = 2\n[run]\nsteps = \"many\"\n",
            ":3:",
            "run.steps",
        ),
        (
            "name.toml",
            "integrator = \"leapfrog\"\n",
            ":1:",
            "integrator",
        ),
        ("range.toml", "dim = 2\ndensity = -1.0\n", ":2:", "density"),
    ];
    for (file, text, line, key) in cases {
        let path = dir.join(file);
        std::fs::write(&path, text).expect("write");
        let (code, _, err) = run("run", &[path.to_str().expect("path")]);
        assert_eq!(code, Some(2), "{file}: {err}");
        assert_eq!(err.lines().count(), 1, "{file}: {err}");
        assert!(err.contains(line) && err.contains(key), "{file}: {err}");
        assert!(!err.contains("panicked"), "{file}: {err}");
    }
    let (code, _, err) = run("run", &["/nonexistent/scene.toml"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("/nonexistent/scene.toml"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// An example killed after a checkpoint and started again from it ends, bit for bit, where
/// the uninterrupted run ends: 150 steps and a checkpoint, then the remaining 150 from it on
/// two threads, against 300 steps on one (the final checkpoints are the same bytes).
#[test]
fn an_example_restarted_from_its_checkpoint_ends_where_the_whole_run_ends() {
    let dir = std::env::temp_dir().join(format!("dpd-core-restart-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let path = |name: &str| dir.join(name).to_string_lossy().into_owned();
    let common = [
        "--box",
        "8",
        "--equilibrate",
        "100",
        "--blocks",
        "5",
        "--shear-rate",
        "0.2",
    ];
    let go = |extra: &[&str]| {
        let mut args: Vec<&str> = common.to_vec();
        args.extend_from_slice(extra);
        let (code, _, err) = run("shear", &args);
        assert_eq!(code, Some(0), "shear {}: {err}", args.join(" "));
    };
    let (whole, half, continued) = (path("whole.ckpt"), path("half.ckpt"), path("cont.ckpt"));
    // a checkpoint holds the name of its own file (the checkpointer's state): the whole run
    // writes where the continued run will, and its file is moved aside
    go(&[
        "--steps",
        "200",
        "--threads",
        "1",
        "--checkpoint",
        &continued,
    ]);
    std::fs::rename(&continued, &whole).expect("move the whole run's checkpoint");
    go(&["--steps", "50", "--threads", "1", "--checkpoint", &half]);
    go(&[
        "--steps",
        "200",
        "--threads",
        "2",
        "--restart",
        &half,
        "--checkpoint",
        &continued,
    ]);
    let (a, b, h) = (
        std::fs::read(&whole).expect("whole"),
        std::fs::read(&continued).expect("continued"),
        std::fs::read(&half).expect("half"),
    );
    assert!(a == b, "the restarted run ends elsewhere");
    assert!(a != h, "the second half did not move");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `soak` killed after step 2,500 (a hidden flag stops it as a kill would, status 3; its last
/// checkpoint is that of step 2,000, its trajectory and log go on to 2,500) and restarted
/// from its checkpoint reports what the whole soak reports (every JSON number but the wall
/// time), ends on the same checkpoint bytes, and writes the same log and trajectory; its
/// checkpoint restores as a simulation (`Simulation::restore`) of the soak's box, force,
/// integrator and bodies.
#[test]
fn soak_killed_and_restarted_reports_what_the_whole_soak_reports() {
    use dpd_core::bodies::SpringColloids;
    use dpd_core::forces::PairKernel;
    use dpd_core::prelude::*;
    let dir = std::env::temp_dir().join(format!("dpd-core-soak-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let path = |name: &str| dir.join(name).to_string_lossy().into_owned();
    let go = |name: &str, extra: &[&str]| {
        let mut args: Vec<String> = [
            "--steps",
            "3000",
            "--equilibrate",
            "500",
            "--sample-every",
            "10",
            "--blocks",
            "5",
            "--colloids",
            "4",
            "--checkpoint-every",
            "1000",
            "--trajectory-every",
            "250",
            "--log-every",
            "100",
            "--quiet",
        ]
        .map(String::from)
        .to_vec();
        for (flag, ext) in [
            ("--checkpoint", "ckpt"),
            ("--json", "json"),
            ("--log", "csv"),
            ("--trajectory", "gsd"),
        ] {
            args.push(flag.into());
            args.push(path(&format!("{name}.{ext}")));
        }
        args.extend(extra.iter().map(|s| s.to_string()));
        let refs: Vec<&str> = args.iter().map(String::as_str).collect();
        let (code, _, err) = run("soak", &refs);
        assert!(!err.contains("panicked"), "{err}");
        code
    };
    // a checkpoint holds the names of the files its run writes (the writers' and the
    // checkpointer's states): the whole soak writes where the killed one will, and its files
    // are moved aside
    assert_eq!(go("killed", &[]), Some(0));
    for ext in ["ckpt", "json", "csv", "gsd"] {
        std::fs::rename(
            path(&format!("killed.{ext}")),
            path(&format!("whole.{ext}")),
        )
        .expect("move the whole soak's files");
    }
    assert_eq!(go("killed", &["--stop-after-steps", "2500"]), Some(3));
    let restart = path("killed.ckpt");
    assert_eq!(
        go("killed", &["--restart", &restart, "--threads", "2"]),
        Some(0)
    );
    let json = |name: &str| {
        std::fs::read_to_string(path(&format!("{name}.json")))
            .expect("json")
            .lines()
            .filter(|l| !l.contains("wall_seconds"))
            .map(String::from)
            .collect::<Vec<_>>()
    };
    assert_eq!(json("killed"), json("whole"));
    assert!(
        json("whole")
            .iter()
            .any(|l| l.contains("\"kbt\": 0.") || l.contains("\"kbt\": 1."))
    );
    for ext in ["ckpt", "csv"] {
        let (a, b) = (
            std::fs::read(path(&format!("whole.{ext}"))).expect("whole"),
            std::fs::read(path(&format!("killed.{ext}"))).expect("killed"),
        );
        assert!(a == b, "the {ext} files differ");
    }
    let frames = |name: &str| {
        let mut r = dpd_core::io::GsdReader::open(path(&format!("{name}.gsd"))).expect("gsd");
        (0..r.n_frames())
            .map(|k| r.read_frame(k).expect("frame"))
            .collect::<Vec<_>>()
    };
    assert_eq!(frames("whole").len(), 12);
    assert!(
        frames("whole") == frames("killed"),
        "the trajectories differ"
    );
    // the soak's checkpoint is a simulation's: a sheared 2D box, the paper's force, velocity
    // Verlet and spring colloids
    let c = PairCoefficients::from_sigma_kbt(18.75, 3.0, 1.0).expect("coefficients");
    let force: Dpd<WeightSHalf, OneSpecies> =
        Dpd::new(WeightSHalf, OneSpecies(c), 1.0).expect("force");
    let sim = Simulation::<D2>::restore(path("whole.ckpt")).expect("restore");
    assert!(matches!(sim.boundary(), SimBox::LeesEdwards(_)));
    assert_eq!(
        sim.interactions().kernel().spec(),
        PairKernel::<D2>::spec(&force)
    );
    assert_eq!(
        sim.integrator().kind(),
        Integrator::<D2>::kind(&VelocityVerlet)
    );
    assert!(sim.bodies_as::<SpringColloids<D2>>().is_some());
    assert_eq!(sim.step_count(), 3000);
    let _ = std::fs::remove_dir_all(&dir);
}
