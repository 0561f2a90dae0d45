//! The measured hydrodynamic radii of the calibrated families, measured again: one ring in 2D
//! (`RING_CALIBRATION`: the ring of 12 sites at R = 0.5, r_h = 0.567 +- 0.047) and one filled
//! sphere in 3D (`SPHERE_CALIBRATION`'s table: filled-sphere:0.6 at rate 0.2, r_h = 0.688 +-
//! 0.028), each by the protocol its table states, from the scene files of
//! `examples/scenes/calibration/` (the fluid and suspensions at phi_ex 0.05 and 0.1 under
//! Lees-Edwards shear rate 0.2, r_h from the dilute Einstein slope through the origin, another
//! seed than the table's run).
//!
//! At the tables' lengths (1,000,000 steps per run in 2D, 100,000 in 3D: about 3 and 5
//! CPU-minutes) the runs are too long for the default suite: the two tests that run them are
//! ignored (`cargo test --release --test suite calibration:: -- --ignored`) and check the table's
//! value within 3 combined standard errors. CI runs the same files at a tenth of the length
//! with the `run` example and checks its JSON the same way (.ci/run, "calibrations"); at a
//! twentieth, 5,000 steps in 3D cannot tell the suspensions' viscosity from the fluid's
//! (measured: no r_h, slope -0.001), so a tenth is as short as the check goes. The default test
//! here checks that the files state the tables' protocol.

use dpd_core::bodies::{RING_CALIBRATION, SPHERE_CALIBRATION, SiteLayout};
use dpd_core::geometry::{D2, D3};
use dpd_core::scene::Scene;

/// r_h of filled-sphere:0.6 at shear rate 0.2, from `SPHERE_CALIBRATION`'s table (the
/// eta_r sweep of examples/scenes/spheres/viscosity_spring_rate0.2.toml, 100,000 steps per run).
const SPHERE_RATE_02: (f64, f64) = (0.688, 0.028);

fn scene(name: &str) -> Scene {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("examples/scenes/calibration")
        .join(name);
    let mut scene = Scene::from_file(&path).unwrap_or_else(|e| panic!("{e}"));
    // its files go under target/, which a clean checkout has not made yet
    scene.output = Default::default();
    scene.validate().expect("valid scene");
    scene
}

fn ring_table() -> (f64, f64) {
    let c = RING_CALIBRATION[3];
    (c.hydrodynamic_radius, c.hydrodynamic_stderr)
}

/// The calibration scenes state the tables' bodies, sizes, rate, fractions and lengths; the
/// sphere's is the dilute part of its study scene.
#[test]
fn the_calibration_scenes_state_the_tables_protocol() {
    let ring = scene("ring_r0.5.toml");
    let c = RING_CALIBRATION[3];
    let bodies = ring.bodies.as_ref().expect("bodies");
    let (ours, table) = (
        bodies.layout.layout::<D2>().expect("ring"),
        SiteLayout::<D2>::ring(c.ring_radius).expect("ring"),
    );
    assert_eq!(ours.len(), c.sites);
    for (a, b) in ours.offsets().iter().zip(table.offsets()) {
        assert!((*a - *b).length() < 1e-12, "site {a} vs {b}");
    }
    assert_eq!(bodies.radius, Some(c.exclusion_radius));
    assert_eq!(bodies.fractions, [0.0, 0.05, 0.1]);
    assert_eq!(ring.boundary.shear_rate, 0.2);
    assert_eq!(ring.run.steps, 1_000_000);
    assert_eq!(
        (ring.fluid.kbt, ring.dt, ring.box_length),
        (1.0, 0.01, 10.0)
    );

    let sphere = scene("sphere_r0.6.toml");
    let c = SPHERE_CALIBRATION[0];
    let bodies = sphere.bodies.as_ref().expect("bodies");
    assert_eq!(
        bodies.layout.to_string(),
        format!("filled-sphere:{}", c.shell_radius)
    );
    assert_eq!(bodies.layout.layout::<D3>().expect("sphere").len(), c.sites);
    assert_eq!(bodies.radius, Some(c.exclusion_radius));
    assert_eq!(bodies.fractions, [0.0, 0.05, 0.1]);
    let study_path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("examples/scenes/spheres/viscosity_spring_rate0.2.toml");
    let mut study = Scene::from_file(study_path).unwrap_or_else(|e| panic!("{e}"));
    study.output = Default::default();
    study.seed = sphere.seed;
    let b = study.bodies.as_mut().expect("bodies");
    b.fractions = bodies.fractions.clone();
    assert_eq!(study, sphere, "the dilute part of the study scene");
    assert_ne!(sphere.seed, 1, "another seed than the table's run");
}

/// Run `scene` and compare its r_h with the table's `(r_h, stderr)`: within 3 combined
/// standard errors, the measurement's error bar at most twice the table's.
fn remeasure(label: &str, scene: &Scene, table: (f64, f64)) {
    let report = scene.run().expect("run");
    for r in &report.runs {
        eprintln!(
            "{label}: {} bodies (phi {:.3}): eta {}",
            r.n_bodies,
            r.fraction.unwrap_or(0.0),
            r.viscosity.map_or("-".into(), |e| e.to_string())
        );
    }
    let fit = report
        .hydrodynamic
        .unwrap_or_else(|| panic!("{label}: no r_h: {:?}", report.hydrodynamic_failure));
    let se = fit.radius_stderr.expect("error bar");
    let combined = (se * se + table.1 * table.1).sqrt();
    let z = (fit.radius - table.0) / combined;
    eprintln!(
        "{label}: r_h = {:.4} +- {se:.4} from {} points, table {} +- {} (z = {z:+.2})",
        fit.radius, fit.points, table.0, table.1
    );
    assert_eq!(fit.points, 2, "{label}: two dilute suspensions");
    assert!(se < 2.0 * table.1, "{label}: error bar {se}");
    assert!(
        z.abs() < 3.0,
        "{label}: r_h = {} +- {se}, the table's {} +- {}",
        fit.radius,
        table.0,
        table.1
    );
}

#[test]
#[ignore = "the table's length: 3 x 1,000,000 steps of 400 particles, about 3 CPU-minutes"]
fn a_calibrated_ring_has_its_hydrodynamic_radius() {
    remeasure("ring R = 0.5", &scene("ring_r0.5.toml"), ring_table());
}

#[test]
#[ignore = "the table's length: 3 x 100,000 steps of 3,000 particles, about 5 CPU-minutes"]
fn a_calibrated_sphere_has_its_hydrodynamic_radius() {
    remeasure("sphere R = 0.6", &scene("sphere_r0.6.toml"), SPHERE_RATE_02);
}
