//! The operations' state goes into checkpoints and comes back bit for bit, so a run killed
//! mid-way and continued from its checkpoint reports what the uninterrupted run reports:
//!
//! - a `RheologySampler` with groups, the pressure tensor, a velocity profile, the bodies'
//!   temperatures and the radial distribution around the bodies, run N steps on a sheared
//!   suspension, saved with the simulation (by name, with every operation), restored and run N
//!   more (on another thread count), ends with the samples of 2N uninterrupted steps, and the
//!   viscosity, profile fit and exclusion radius it reports are the same bits;
//! - the Green-Kubo autocorrelation and the oscillatory-shear fit, saved and restored mid-way
//!   through a block, give the same estimates as the uninterrupted series;
//! - the bodies chosen at run time (none, spring, frozen) round-trip, and a run of them
//!   restarts exactly;
//! - every truncation of a saved sampler is an error, never a panic.

use crate::common::paper_force;
use dpd_core::bodies::{Placement, SiteLayout, SitePolicy, SuspensionSpec, crate_bodies};
use dpd_core::io::{Checkpoint, decode, encode};
use dpd_core::observe::{
    BlockAverage, OscillatoryShear, RadialDistribution, StressAutocorrelation, StressComponents,
};
use dpd_core::prelude::*;

/// The bytes of an operation's saved state (what a checkpoint holds of it).
fn bytes<T: serde::Serialize>(x: &T) -> Vec<u8> {
    encode(x).expect("encode")
}

fn suspension() -> SuspensionSpec<D2> {
    SuspensionSpec {
        density: 4.0,
        n_bodies: 5,
        layout: SiteLayout::square(0.25).expect("layout"),
        min_distance: 1.0,
        stiffness: 3000.0,
        policy: SitePolicy::Balanced,
        kbt: 1.0,
        seed: 21,
        placement: Placement::Random,
        solvent_clearance: 0.0,
        excluded_volume: None,
    }
}

fn sampler<B: Boundary<D2>>(boundary: &B) -> RheologySampler<D2> {
    RheologySampler::<D2>::new(5)
        .expect("sampler")
        .with_group("solvent", &[0])
        .with_group("constituents", &[1])
        .with_profile(8, 8.0)
        .expect("profile")
        .with_body_rdf(boundary, &[0], 0.05, 2.0, 3)
        .expect("rdf")
}

#[test]
fn a_rheology_sampler_saved_and_restored_mid_run_ends_with_the_uninterrupted_samples() {
    let b = LeesEdwards::<D2>::steady(8.0, 0.3).expect("box");
    let (mut p, bodies) = BodyModel::default()
        .suspension(&suspension(), &b)
        .expect("suspension");
    p.add_streaming_velocity(&b);
    let force = paper_force(1.0);
    let make = || {
        SimulationBuilder::new(b, p.clone(), force)
            .bodies_boxed(bodies.clone())
            .seed(5)
    };
    // 2N uninterrupted steps
    let mut whole = make().threads(1).build().expect("build");
    let h_whole = whole.add(sampler(&b));
    whole.run(300).expect("run");
    let s_whole = whole.operation(&h_whole).expect("sampler");
    // N steps, the simulation and the sampler saved in one checkpoint
    let mut first = make().threads(1).build().expect("build");
    let h_first = first.add(sampler(&b));
    first.run(150).expect("run");
    let s_first = bytes(first.operation(&h_first).expect("sampler"));
    let c = first.to_checkpoint().expect("checkpoint");
    let c = Checkpoint::from_bytes(&c.to_bytes().expect("bytes"), "mid-run").expect("read back");
    drop(first);
    // (1) the program builds its run again with a fresh sampler (as a restarted program makes
    // it), and the checkpoint gives the sampler its state by name
    let mut continued = make().threads(2).build().expect("build");
    let h_continued = continued.attach("rheology", Trigger::every(5), sampler(&b));
    let h_continued = h_continued.expect("attach");
    assert!(
        bytes(continued.operation(&h_continued).expect("sampler")) != bytes(s_whole),
        "the fresh sampler is empty"
    );
    continued
        .continue_from_checkpoint(&c)
        .expect("continue the run");
    assert!(
        bytes(continued.operation(&h_continued).expect("sampler")) == s_first,
        "restored as saved"
    );
    continued.run(150).expect("run");
    // (2) the simulation rebuilt from the file alone re-attaches the sampler itself
    let mut restored = Simulation::<D2>::from_checkpoint(&c).expect("restore");
    restored.set_threads(2).expect("threads");
    assert!(
        bytes(
            restored
                .find::<RheologySampler<D2>>("rheology")
                .expect("re-attached")
        ) == s_first
    );
    restored.run(150).expect("run");
    assert_eq!(s_whole.kbt.len(), 60);
    for (label, sim) in [("continued", &continued), ("restored", &restored)] {
        let s = sim
            .find::<RheologySampler<D2>>("rheology")
            .expect("sampler");
        assert!(
            bytes(s) == bytes(s_whole),
            "{label}: the continued sampler holds other samples than the uninterrupted one"
        );
        // what a report takes from it, bit for bit
        let eta = |s: &RheologySampler<D2>| s.shear_viscosity(0.3, 4).expect("eta");
        assert_eq!(eta(s), eta(s_whole), "{label}");
        assert_eq!(s.profile_fit(4), s_whole.profile_fit(4), "{label}");
        let rdf = |s: &RheologySampler<D2>| s.body_rdf(0.01).expect("rdf");
        let (g, among, r) = rdf(s_whole);
        assert!(g.iter().any(|&(_, v)| v > 0.0), "the RDF was sampled");
        assert_eq!(rdf(s), (g, among, r), "{label}");
    }
    assert!(!s_whole.body_kbt.0.is_empty(), "body temperatures sampled");
}

/// `op`'s state through the operation's own save and load, inside a checkpoint file's bytes
/// (what a checkpoint does with every operation).
fn through_a_checkpoint<T: Operation<D2>>(op: &T, into: &mut T) {
    let state = op.save().expect("save").expect("a state to save");
    let mut c = Checkpoint::new::<D2>();
    c.put_section("op", op.kind(), 1, state).expect("put");
    let c = Checkpoint::from_bytes(&c.to_bytes().expect("bytes"), "op.ckpt").expect("read");
    into.load(c.section("op").expect("op").data(), 0)
        .expect("load");
}

#[test]
fn the_green_kubo_and_oscillatory_estimators_continue_exactly_mid_block() {
    let b = Periodic::<D2>::cube(6.0).expect("box");
    // a made-up stress series: a decaying oscillation with a few incommensurate tones
    let tensor = |k: usize| {
        let t = k as f64 * 0.05;
        let x = (1.3 * t).sin() * (-0.01 * t).exp() + 0.3 * (7.1 * t).cos();
        let y = (2.9 * t + 0.4).sin();
        [[y, x, 0.0], [0.8 * x, -y, 0.0], [0.0, 0.0, 0.0]]
    };
    let new = || {
        StressAutocorrelation::<D2>::new(&b, 0.05, 20, 70, StressComponents::Traceless)
            .expect("acf")
    };
    let (mut whole, mut first) = (new(), new());
    for k in 0..500 {
        whole.push(&tensor(k)).expect("push");
    }
    // 233 samples: inside a block of 70, the ring of 21 not aligned
    for k in 0..233 {
        first.push(&tensor(k)).expect("push");
    }
    let mut second = new();
    through_a_checkpoint(&first, &mut second);
    for k in 233..500 {
        second.push(&tensor(k)).expect("push");
    }
    assert!(bytes(&second) == bytes(&whole));
    assert_eq!(
        second.viscosity(1.0, 0.5).expect("eta"),
        whole.viscosity(1.0, 0.5).expect("eta")
    );
    assert!(whole.n_blocks() >= 7);

    let osc = || OscillatoryShear::new(0.5, 2.0, 1).expect("fit");
    let (mut whole, mut first) = (osc(), osc());
    let stress = |k: usize| {
        let t = k as f64 * 0.05;
        (
            t,
            -(0.2 * (2.0 * t).sin() + 1.1 * (2.0 * t).cos()) + 0.01 * (13.0 * t).sin(),
        )
    };
    for k in 0..800 {
        let (t, p) = stress(k);
        whole.push(t, p).expect("push");
    }
    for k in 0..377 {
        let (t, p) = stress(k);
        first.push(t, p).expect("push");
    }
    let mut second = osc();
    through_a_checkpoint::<OscillatoryShear>(&first, &mut second);
    for k in 377..800 {
        let (t, p) = stress(k);
        second.push(t, p).expect("push");
    }
    assert!(whole.n_blocks() >= 5);
    assert_eq!(second.loss_modulus(), whole.loss_modulus());
    assert_eq!(second.storage_modulus(), whole.storage_modulus());
    assert!(bytes(&second) == bytes(&whole));
}

#[test]
fn bodies_chosen_at_run_time_round_trip_and_restart_exactly() {
    let b = LeesEdwards::<D2>::steady(8.0, 0.2).expect("box");
    let force = paper_force(1.0);
    for model in BodyModel::ALL {
        let (mut p, bodies) = model.suspension(&suspension(), &b).expect("suspension");
        p.add_streaming_velocity(&b);
        // the bodies' state, rebuilt by their kind, is the state saved
        let saved = bodies.save().expect("save");
        let back = crate_bodies::<D2>(&bodies.kind(), &saved)
            .expect("a kind of the crate")
            .expect("bodies back");
        assert_eq!(back.kind(), bodies.kind(), "{model}");
        assert!(back.save().expect("save") == saved, "{model}");
        assert_eq!(back.body_members().len(), 5, "{model}");
        let make = || {
            SimulationBuilder::new(b, p.clone(), force)
                .bodies_boxed(bodies.clone())
                .threads(1)
        };
        let mut whole = make().build().expect("build");
        whole.run(120).expect("run");
        let mut first = make().build().expect("build");
        first.run(60).expect("run");
        let saved = first.to_checkpoint().expect("checkpoint");
        let mut again = Simulation::<D2>::from_checkpoint(&saved).expect("restore");
        again.run(60).expect("run");
        assert!(
            again.to_checkpoint().expect("c").to_bytes().expect("bytes")
                == whole.to_checkpoint().expect("c").to_bytes().expect("bytes"),
            "{model}: the restarted run ends elsewhere"
        );
    }
    // no bodies: no state, rebuilt by its kind
    let none = crate_bodies::<D2>("none", &[])
        .expect("a kind of the crate")
        .expect("none");
    assert!(!none.active());
    assert_eq!(
        BodyHooks::<D2>::save(&NoBodies).expect("save"),
        Vec::<u8>::new()
    );
    // an unknown body type is named (the registry does not know it, and a restore says so)
    assert!(crate_bodies::<D2>("body type 7", &[1, 0, 0, 0]).is_none());
    let (bx, p) = crate::common::fluid::<D2>(6.0, 2.0, 1.0, 2);
    let sim = SimulationBuilder::new(bx, p, force)
        .threads(1)
        .build()
        .expect("sim");
    let c = sim.to_checkpoint().expect("checkpoint");
    let mut odd = Checkpoint::new::<D2>();
    for s in c.sections() {
        let kind = if s.name() == "bodies" {
            "body type 7"
        } else {
            s.kind()
        };
        odd.put_section(s.name(), kind, s.version(), s.data().to_vec())
            .expect("section");
    }
    match Simulation::<D2>::from_checkpoint(&odd) {
        Err(DpdError::Incompatible { what, found, .. }) => {
            assert_eq!(what, "bodies");
            assert!(found.contains("body type 7"), "{found}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn every_truncation_of_a_saved_sampler_is_an_error_not_a_panic() {
    let b = Periodic::<D2>::cube(8.0).expect("box");
    let p = Particles::random_fluid(&b, 256, 1.0, 1.0, 2).expect("fluid");
    let mut sim = SimulationBuilder::new(b, p, paper_force(1.0))
        .threads(1)
        .build()
        .expect("build");
    let s = RheologySampler::<D2>::new(2)
        .expect("sampler")
        .with_group("all", &[0])
        .with_profile(4, 8.0)
        .expect("profile");
    let s = sim.add(s);
    let mut g = RadialDistribution::<D2>::new(&b, 0.1, 2.0).expect("rdf");
    sim.run(20).expect("run");
    g.sample_pairs(&b, sim.particles().positions())
        .expect("sample");
    let full = bytes(sim.operation(&s).expect("sampler"));
    assert!(decode::<RheologySampler<D2>>(&full, "sampler").is_ok());
    for cut in 0..full.len() {
        let r = decode::<RheologySampler<D2>>(&full[..cut], "sampler");
        assert!(
            r.is_err(),
            "{cut} of {} bytes read as a sampler",
            full.len()
        );
    }
    let full = bytes(&g);
    assert!(decode::<RadialDistribution<D2>>(&full, "rdf").is_ok());
    for cut in 0..full.len() {
        assert!(
            decode::<RadialDistribution<D2>>(&full[..cut], "rdf").is_err(),
            "{cut}"
        );
    }
    // a block average reads back as its samples
    let a = BlockAverage::from_samples(vec![1.0, 2.5, -3.0]);
    let saved = bytes(&a);
    assert_eq!(decode::<BlockAverage>(&saved, "a").expect("decode"), a);
}
