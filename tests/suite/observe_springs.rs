//! `observe::SpringForces`, the series of the paper's Fig. 3, against the spring forces
//! `F_S,k = -H (r_k - rbar_k)` (eq. 15) computed here from each step's positions and sites:
//! the first constituent's force and the sum over the first body, at every step, with the
//! balanced base (the sum zero to round-off) and the Newton-Euler one (not zero), in 2D and
//! 3D; the series continues through a checkpoint bit for bit.

use dpd_core::bodies::{Bodies, RigidDim, SiteLayout, SitePolicy, SpringColloid, SuspensionSpec};
use dpd_core::io::encode;
use dpd_core::observe::SpringForces;
use dpd_core::prelude::*;
use dpd_core::simulation::Flow;
use std::any::Any;

/// Computes, at every step, what `SpringForces` records, from the snapshot's positions and the
/// first body's sites: `-H minimum_image(r_k - rbar_k)` for its constituent 0 and summed over
/// its constituents; also the largest spring force seen.
#[derive(Debug, Default)]
struct Direct {
    rows: Vec<[f64; 4]>,
    largest: f64,
}

impl<D: RigidDim> Operation<D> for Direct {
    fn trigger(&self) -> Trigger {
        Trigger::every(1)
    }

    fn needs_virial(&self) -> bool {
        false
    }

    fn act(&mut self, s: &Snapshot<'_, D>) -> dpd_core::Result<Flow> {
        let set = (s.body_set as &dyn Any)
            .downcast_ref::<Bodies<SpringColloid<D>>>()
            .expect("spring colloids");
        let body = &set.bodies[0];
        let ids = s.particles.ids();
        let (mut first, mut sum) = (D::Vector::ZERO, D::Vector::ZERO);
        for (k, (&id, site)) in body.members().iter().zip(body.sites()).enumerate() {
            let at = ids.iter().position(|&i| i == id).expect("member");
            let (d, _) = s.boundary.minimum_image(s.particles.positions()[at] - site);
            let f = d * -body.stiffness();
            if k == 0 {
                first = f;
            }
            sum += f;
            self.largest = self.largest.max(f.length_squared().sqrt());
        }
        self.rows
            .push([first.get(0), first.get(1), sum.get(0), sum.get(1)]);
        Ok(Flow::Continue)
    }
}

/// A suspension of 6 spring colloids of `layout` with `policy` in a cube of side `l` at
/// density `density`, both recorders attached; `steps` steps. Returns the two series.
fn record<D: RigidDim>(
    layout: SiteLayout<D>,
    policy: SitePolicy,
    l: f64,
    density: f64,
    steps: u64,
) -> (SpringForces, Direct) {
    let boundary = Periodic::<D>::cube(l).expect("box");
    let spec = SuspensionSpec {
        n_bodies: 6,
        density,
        policy,
        seed: 4,
        ..SuspensionSpec::new(layout)
    };
    let (particles, bodies) = spec.springs(&boundary).expect("suspension");
    let mut sim = SimulationBuilder::new(boundary, particles, PaperDpd::paper(1.0).expect("force"))
        .bodies(bodies)
        .threads(1)
        .build()
        .expect("sim");
    let springs = sim.add(SpringForces::new());
    let direct = sim.add(Direct::default());
    sim.run(steps).expect("run");
    let springs = sim.operation(&springs).expect("springs").clone();
    let direct = sim.operation(&direct).expect("direct");
    let direct = Direct {
        rows: direct.rows.clone(),
        largest: direct.largest,
    };
    (springs, direct)
}

/// The recorded series is the direct computation at every step, to the round-off of the
/// positions (1e-9 of forces about 50); the sum over a balanced body vanishes to round-off
/// (1e-9 of the largest spring force), a Newton-Euler body's does not.
fn series_is_the_direct_computation(
    label: &str,
    rec: &SpringForces,
    direct: &Direct,
    sum_zero: bool,
) {
    assert_eq!(
        rec.series.len(),
        direct.rows.len(),
        "{label}: one row per step"
    );
    assert!(
        direct.largest > 1.0,
        "{label}: the springs should be stretched"
    );
    let mut largest_sum = 0.0f64;
    for (step, (a, b)) in rec.series.iter().zip(&direct.rows).enumerate() {
        for c in 0..4 {
            assert!(
                (a[c] - b[c]).abs() <= 1e-9 * direct.largest,
                "{label}, step {step}, column {c}: recorded {} vs direct {}",
                a[c],
                b[c]
            );
        }
        largest_sum = largest_sum.max(a[2].abs()).max(a[3].abs());
    }
    if sum_zero {
        assert!(
            largest_sum <= 1e-9 * direct.largest,
            "{label}: sum {largest_sum}"
        );
    } else {
        assert!(
            largest_sum > 0.1,
            "{label}: the springs should not cancel ({largest_sum})"
        );
    }
}

/// 2D, the paper's square colloid, both base policies, 300 steps.
#[test]
fn the_spring_series_is_eq_15_at_every_step_2d() {
    let square = || SiteLayout::<D2>::square(0.25).expect("layout");
    let (rec, direct) = record(square(), SitePolicy::Balanced, 10.0, 4.0, 300);
    assert_eq!(rec.series.len(), 300);
    series_is_the_direct_computation("2D balanced", &rec, &direct, true);
    let (rec, direct) = record(square(), SitePolicy::NewtonEuler, 10.0, 4.0, 300);
    series_is_the_direct_computation("2D Newton-Euler", &rec, &direct, false);
}

/// 3D, an octahedron of 6 sites in a cube of 6 at density 3, the balanced base, 100 steps (the
/// series holds x and y).
#[test]
fn the_spring_series_is_eq_15_at_every_step_3d() {
    let layout = SiteLayout::<D3>::octahedron(0.177).expect("layout");
    let (rec, direct) = record(layout, SitePolicy::Balanced, 6.0, 3.0, 100);
    series_is_the_direct_computation("3D balanced", &rec, &direct, true);
}

/// The recorder's description (acts every step, needs no virial, kind "springs") and its
/// state: saved and loaded it is the same series, and a run restored from a checkpoint
/// continues the series to the uninterrupted run's bit for bit.
#[test]
fn the_spring_series_survives_a_checkpoint() {
    let rec = SpringForces {
        series: vec![[1.0, -2.5, 1e-14, f64::MIN_POSITIVE], [3.0, 4.0, 0.0, -0.0]],
    };
    assert_eq!(Operation::<D2>::trigger(&rec), Trigger::every(1));
    assert_eq!(Operation::<D2>::kind(&rec), "springs");
    assert!(!Operation::<D2>::needs_virial(&rec));
    let bytes = Operation::<D2>::save(&rec).expect("save").expect("state");
    let mut back = SpringForces::new();
    Operation::<D2>::load(&mut back, &bytes, 7).expect("load");
    assert_eq!(back, rec);
    assert!(Operation::<D2>::load(&mut back, &bytes[..bytes.len() / 2], 7).is_err());

    let boundary = Periodic::<D2>::cube(10.0).expect("box");
    let spec = SuspensionSpec {
        n_bodies: 3,
        seed: 9,
        ..SuspensionSpec::new(SiteLayout::<D2>::square(0.25).expect("layout"))
    };
    let (particles, bodies) = spec.springs(&boundary).expect("suspension");
    let mut sim = SimulationBuilder::new(boundary, particles, PaperDpd::paper(1.0).expect("force"))
        .bodies(bodies)
        .threads(1)
        .build()
        .expect("sim");
    sim.attach("springs", Trigger::every(1), SpringForces::new())
        .expect("attach");
    sim.run(60).expect("run");
    let path = std::env::temp_dir().join(format!("dpd-springs-{}.ckpt", std::process::id()));
    sim.checkpoint(&path).expect("checkpoint");
    let mut again = Simulation::<D2>::restore(&path).expect("restore");
    let _ = std::fs::remove_file(&path);
    sim.run(40).expect("run on");
    again.run(40).expect("run the restored");
    let whole = sim.find::<SpringForces>("springs").expect("springs");
    let restored = again
        .find::<SpringForces>("springs")
        .expect("restored springs");
    assert_eq!(whole.series.len(), 100);
    assert!(
        encode(&whole.series).expect("bytes") == encode(&restored.series).expect("bytes"),
        "the restored series departs"
    );
}
