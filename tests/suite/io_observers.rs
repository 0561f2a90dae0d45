//! The observers' state goes into checkpoints and comes back bit for bit, so a run killed
//! mid-way and continued from its checkpoint reports what the uninterrupted run reports:
//!
//! - a `RheologySampler` with groups, the pressure tensor, a velocity profile, the bodies'
//!   temperatures and the radial distribution around the bodies, run N steps on a sheared
//!   suspension, saved with the simulation, restored and run N more (on another thread
//!   count), ends with the samples of 2N uninterrupted steps, and the viscosity, profile fit
//!   and exclusion radius it reports are the same bits;
//! - the Green-Kubo autocorrelation and the oscillatory-shear fit, saved and restored mid-way
//!   through a block, give the same estimates as the uninterrupted series;
//! - the bodies chosen at run time (`AnyBodies`: none, spring, frozen) round-trip, and a run
//!   of them restarts exactly;
//! - every truncation of a saved sampler is an error, never a panic.

mod common;

use common::{paper_force, PaperForce};
use dpd_core::bodies::{Placement, SiteLayout, SitePolicy, SuspensionSpec};
use dpd_core::compose::{AnyBodies, BodyModel};
use dpd_core::io::{Checkpoint, Decoder, Encoder, Persist, SaveState};
use dpd_core::observe::{
    BlockAverage, OscillatoryShear, RadialDistribution, StressAutocorrelation, StressComponents,
};
use dpd_core::prelude::*;

fn bytes<T: Persist>(x: &T) -> Vec<u8> {
    let mut e = Encoder::new();
    x.encode(&mut e);
    e.into_bytes()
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
            .bodies(bodies.clone())
            .seed(5)
    };
    // 2N uninterrupted steps
    let mut whole = make().threads(1).build().expect("build");
    let mut s_whole = sampler(&b);
    whole.run(300, &mut [&mut s_whole]).expect("run");
    // N steps, the simulation and the sampler saved in one checkpoint, both restored
    let mut first = make().threads(1).build().expect("build");
    let mut s_first = sampler(&b);
    first.run(150, &mut [&mut s_first]).expect("run");
    let mut c = first.to_checkpoint().expect("checkpoint");
    s_first.save_state("rheology", &mut c).expect("save");
    let c = Checkpoint::from_bytes(&c.to_bytes(), "mid-run").expect("read back");
    drop(first);
    type Restored = SimulationBuilder<D2, LeesEdwards<D2>, PaperForce, GrootWarren, AnyBodies<D2>>;
    let mut restored = Restored::restore(&c, force)
        .expect("restore")
        .threads(2)
        .build()
        .expect("build");
    // a fresh sampler, as a restarted program makes it, then its state from the file
    let mut s_restored = sampler(&b);
    assert!(
        bytes(&s_restored) != bytes(&s_whole),
        "the fresh sampler is empty"
    );
    s_restored
        .restore_state("rheology", &c)
        .expect("restore sampler");
    assert!(bytes(&s_restored) == bytes(&s_first), "restored as saved");
    restored.run(150, &mut [&mut s_restored]).expect("run");
    assert_eq!(s_whole.kbt.len(), 60);
    assert!(
        bytes(&s_restored) == bytes(&s_whole),
        "the continued sampler holds other samples than the uninterrupted one"
    );
    // what a report takes from it, bit for bit
    let eta = |s: &RheologySampler<D2>| s.shear_viscosity(0.3, 4).expect("eta");
    assert_eq!(eta(&s_restored), eta(&s_whole));
    assert_eq!(s_restored.profile_fit(4), s_whole.profile_fit(4));
    let rdf = |s: &RheologySampler<D2>| s.body_rdf(0.01).expect("rdf");
    let (g, among, r) = rdf(&s_whole);
    assert!(g.iter().any(|&(_, v)| v > 0.0), "the RDF was sampled");
    assert_eq!(rdf(&s_restored), (g, among, r));
    assert!(!s_whole.body_kbt.0.is_empty(), "body temperatures sampled");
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
    let new =
        || StressAutocorrelation::new(&b, 0.05, 20, 70, StressComponents::Traceless).expect("acf");
    let (mut whole, mut first) = (new(), new());
    for k in 0..500 {
        whole.push(&tensor(k)).expect("push");
    }
    // 233 samples: inside a block of 70, the ring of 21 not aligned
    for k in 0..233 {
        first.push(&tensor(k)).expect("push");
    }
    let mut c = Checkpoint::new::<D2>();
    first.save_state("acf", &mut c).expect("save");
    let mut second = new();
    second.restore_state("acf", &c).expect("restore");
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
    let mut c = Checkpoint::new::<D2>();
    first.save_state("osc", &mut c).expect("save");
    let mut second = osc();
    second.restore_state("osc", &c).expect("restore");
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
        let mut c = Checkpoint::new::<D2>();
        c.put("bodies", &bodies).expect("put");
        let back: AnyBodies<D2> = c.get("bodies").expect("get");
        assert!(bytes(&back) == bytes(&bodies), "{model}");
        assert_eq!(c.count("bodies"), Some(5));
        let make = || {
            SimulationBuilder::new(b, p.clone(), force)
                .bodies(bodies.clone())
                .threads(1)
        };
        let mut whole = make().build().expect("build");
        whole.run(120, &mut []).expect("run");
        let mut first = make().build().expect("build");
        first.run(60, &mut []).expect("run");
        let saved = first.to_checkpoint().expect("checkpoint");
        type Restored =
            SimulationBuilder<D2, LeesEdwards<D2>, PaperForce, GrootWarren, AnyBodies<D2>>;
        let mut again = Restored::restore(&saved, force)
            .expect("restore")
            .build()
            .expect("build");
        again.run(60, &mut []).expect("run");
        assert!(
            again.to_checkpoint().expect("c").to_bytes()
                == whole.to_checkpoint().expect("c").to_bytes(),
            "{model}: the restarted run ends elsewhere"
        );
    }
    let none: AnyBodies<D2> = AnyBodies::None;
    let mut d = Decoder::new(&[0], "test", "bodies");
    assert!(matches!(
        AnyBodies::<D2>::decode(&mut d, 1),
        Ok(AnyBodies::None)
    ));
    assert_eq!(bytes(&none), vec![0]);
    // an unknown body type is named
    let mut d = Decoder::new(&[7, 1, 0, 0, 0], "test", "bodies");
    let err = AnyBodies::<D2>::decode(&mut d, 1).expect_err("unknown type");
    assert!(err.to_string().contains("body type 7"), "{err}");
}

#[test]
fn every_truncation_of_a_saved_sampler_is_an_error_not_a_panic() {
    let b = Periodic::<D2>::cube(8.0).expect("box");
    let p = Particles::random_fluid(&b, 256, 1.0, 1.0, 2).expect("fluid");
    let mut sim = SimulationBuilder::new(b, p, paper_force(1.0))
        .threads(1)
        .build()
        .expect("build");
    let mut s = RheologySampler::<D2>::new(2)
        .expect("sampler")
        .with_group("all", &[0])
        .with_profile(4, 8.0)
        .expect("profile");
    let mut g = RadialDistribution::<D2>::new(&b, 0.1, 2.0).expect("rdf");
    sim.run(20, &mut [&mut s]).expect("run");
    g.sample_pairs(&b, sim.particles().positions())
        .expect("sample");
    let full = bytes(&s);
    for cut in 0..full.len() {
        let mut d = Decoder::new(&full[..cut], "test", "sampler");
        let r = RheologySampler::<D2>::decode(&mut d, 1).and_then(|_| d.finish());
        assert!(
            r.is_err(),
            "{cut} of {} bytes read as a sampler",
            full.len()
        );
    }
    let full = bytes(&g);
    for cut in 0..full.len() {
        let mut d = Decoder::new(&full[..cut], "test", "rdf");
        assert!(
            RadialDistribution::<D2>::decode(&mut d, 1).is_err(),
            "{cut}"
        );
    }
    // a block average reads back as its samples
    let a = BlockAverage::from_samples(vec![1.0, 2.5, -3.0]);
    let saved = bytes(&a);
    let mut d = Decoder::new(&saved, "test", "a");
    assert_eq!(BlockAverage::decode(&mut d, 1).expect("decode"), a);
}
