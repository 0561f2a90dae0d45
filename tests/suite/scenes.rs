//! Scene files: every file in `examples/scenes/` parses and runs a few steps; a scene writes
//! and reads back as TOML; a bad file gives an error that names the key and its line.

use dpd_core::DpdError;
use dpd_core::bodies::BodyModel;
use dpd_core::integrators::IntegratorKind;
use dpd_core::io::Outputs;
use dpd_core::scene::{ProgressFn, RunEvent, Scene};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

fn scenes_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/scenes")
}

/// The long studies (`examples/scenes/spheres/`, `examples/scenes/kbt0.5/`, run by the
/// `spheres` example, and the calibrations of `examples/scenes/calibration/`, run by
/// tests/suite/calibration.rs) are too long to run here: each parses and validates, with its bodies'
/// counts within the box.
#[test]
fn every_study_scene_file_is_valid() {
    let mut n = 0;
    for dir in ["spheres", "kbt0.5", "calibration"] {
        for e in std::fs::read_dir(scenes_dir().join(dir)).expect("study folder") {
            let path = e.expect("entry").path();
            if path.extension().is_some_and(|x| x == "toml") {
                let mut scene = Scene::from_file(&path).unwrap_or_else(|e| panic!("{e}"));
                assert!(scene.output.csv.is_some(), "{}", path.display());
                // their files go under target/, which a clean checkout has not made yet
                scene.output = Default::default();
                scene
                    .validate()
                    .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
                n += 1;
            }
        }
    }
    assert!(n >= 10, "{n} study scenes");
}

#[test]
fn every_scene_file_parses_and_runs_a_few_steps() {
    let mut files: Vec<_> = std::fs::read_dir(scenes_dir())
        .expect("examples/scenes")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    assert!(files.len() >= 4, "one scene per paper figure: {files:?}");
    for path in files {
        let mut scene = Scene::from_file(&path).unwrap_or_else(|e| panic!("{e}"));
        // 1,000 steps after 200 (the random start's overlaps relax): 100 samples of the
        // fluid, whose velocities relax in a few steps (the paper fluid's friction), in 10
        // blocks
        scene.run.steps = 1000;
        scene.run.equilibrate = 200;
        scene.run.sample_every = 10;
        scene.run.blocks = 10;
        scene.output = Default::default();
        let steps = Arc::new(AtomicU64::new(0));
        let counted = steps.clone();
        let progress: ProgressFn = Arc::new(move |p: RunEvent<'_>| {
            if let RunEvent::Steps(n) = p {
                counted.fetch_add(n, Ordering::Relaxed);
            }
        });
        let report = scene
            .run_with(&Outputs::default(), &progress)
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert_eq!(
            steps.load(Ordering::Relaxed),
            scene.total_steps(),
            "{}",
            path.display()
        );
        assert_eq!(
            report.runs.len(),
            scene.body_counts().expect("counts").len()
        );
        let kbt = scene.fluid.kbt;
        let sites = scene.bodies.as_ref().map_or(0, |b| {
            b.layout
                .layout::<dpd_core::geometry::D2>()
                .expect("2D layout")
                .len()
        });
        for r in &report.runs {
            // every run holds the scene's temperature: within 5 standard errors, each at most
            // 2 % of kBT (a thermostat off by 10 % fails); the solvent too where it is at least
            // three quarters of the particles (at phi = 0.4 it is 48 of 400)
            let solvent = (4 * sites * r.n_bodies <= r.n_particles)
                .then_some(r.kbt_solvent)
                .flatten();
            for (what, e) in [("domain", Some(r.kbt)), ("solvent", solvent)] {
                let Some(e) = e else { continue };
                let se = e.stderr.expect("10 blocks");
                assert!(se < 0.02 * kbt, "{}: {what} kBT {e}", path.display());
                assert!(
                    (e.mean - kbt).abs() < 5.0 * se,
                    "{}, {} bodies: {what} kBT {e}, expected {kbt}",
                    path.display(),
                    r.n_bodies
                );
            }
            // the paper's fluid, alone or around one colloid, at its measured pressure
            // (docs/measurements.md: 40.53 +- 0.01, velocity Verlet, dt = 0.01, N = 3,994)
            let paper_fluid = scene.dim == 2
                && (scene.fluid.a, scene.fluid.sigma, scene.fluid.s, kbt) == (18.75, 3.0, 0.5, 1.0);
            if paper_fluid && r.n_bodies <= 1 {
                let se = r.pressure.stderr.expect("10 blocks");
                assert!(se < 1.0, "{}: pressure {}", path.display(), r.pressure);
                assert!(
                    (r.pressure.mean - 40.53).abs() < 5.0 * se,
                    "{}: pressure {}, expected 40.53",
                    path.display(),
                    r.pressure
                );
            }
            assert_eq!(
                r.viscosity.is_some(),
                scene.boundary.kind.to_string() == "lees-edwards"
            );
        }
        // the JSON holds a row per run
        assert_eq!(
            report.to_json().matches("\"n_bodies\"").count(),
            report.runs.len()
        );
    }
}

#[test]
fn a_scene_writes_and_reads_back() {
    let mut scene = Scene::default();
    scene.integrator = "shardlow-s1+tethers/4".parse().expect("integrator");
    scene.bodies = Some(dpd_core::scene::BodiesSpec {
        model: BodyModel::Frozen,
        fractions: vec![0.0, 0.1],
        radius: Some(0.38),
        ..Default::default()
    });
    let text = scene.to_toml().expect("toml");
    let back = Scene::from_toml(&text, "written").expect("read back");
    assert_eq!(back, scene);
    assert_eq!(
        back.integrator,
        "shardlow-s1+tethers/4"
            .parse::<IntegratorKind>()
            .expect("i")
    );
}

/// The error of a bad scene: its line and key.
fn bad(text: &str) -> (usize, String, String) {
    match Scene::from_toml(text, "bad.toml") {
        Err(DpdError::SceneFile {
            path,
            line,
            key,
            message,
        }) => {
            assert_eq!(path, "bad.toml");
            (line, key, message)
        }
        other => panic!("expected a scene-file error, got {other:?}"),
    }
}

#[test]
fn a_bad_scene_file_names_the_key_and_the_line() {
    let (line, key, msg) = bad("dim = 2\ndtt = 0.01\n");
    assert_eq!((line, key.as_str()), (2, "dtt"), "{msg}");
    assert!(msg.contains("unknown field"), "{msg}");

    let (line, key, msg) = bad("dim = 2\n\n[bodies]\nmodel = \"spring\"\nmodle = \"frozen\"\n");
    assert_eq!((line, key.as_str()), (5, "bodies.modle"), "{msg}");

    let (line, key, msg) = bad("seed = 3\ndt = \"fast\"\n");
    assert_eq!((line, key.as_str()), (2, "dt"), "{msg}");
    assert!(msg.contains("invalid type"), "{msg}");

    let (line, key, msg) = bad("dim = 2\n# the scheme\nintegrator = \"leapfrog\"\n");
    assert_eq!((line, key.as_str()), (3, "integrator"), "{msg}");
    assert!(msg.contains("leapfrog"), "{msg}");

    let (line, key, msg) = bad("dim = 2\nbox = 10.0\ndensity = -4.0\n");
    assert_eq!((line, key.as_str()), (3, "density"), "{msg}");
    assert!(msg.contains("-4"), "{msg}");

    let (line, key, msg) = bad("[fluid]\nkbt = 1.0\n\n[run]\nsteps = 100\nblocks = 1\n");
    assert_eq!((line, key.as_str()), (6, "run.blocks"), "{msg}");

    let (line, key, msg) = bad("[bodies]\nmodel = \"glass\"\ncount = 3\n");
    assert_eq!((line, key.as_str()), (2, "bodies.model"), "{msg}");

    let (line, key, msg) = bad("[bodies]\nlayout = \"paper\"\nradius = 0.001\nfractions = [0.2]\n");
    assert_eq!(key.as_str(), "bodies.fractions", "{msg}");
    assert_eq!(line, 4, "{msg}");

    let (line, _, msg) = bad("dim = 2\n[run\nsteps = 3\n");
    assert_eq!(line, 2, "a syntax error is located too: {msg}");
}
