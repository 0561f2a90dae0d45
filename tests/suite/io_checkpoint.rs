//! The checkpoint container: round trip, atomic writes (the previous file kept when a save
//! fails, the disk full included), a named error for every bad file, and the serde encoding of
//! the state (postcard), bit for bit.

use crate::counting;
use dpd_core::bodies::{Placement, SiteLayout, SitePolicy, SuspensionSpec, crate_bodies};
use dpd_core::io::{Checkpoint, crc32, decode, encode};
use dpd_core::prelude::*;
use glam::{DQuat, DVec2, DVec3};
use std::path::PathBuf;

/// A fresh directory under the system's temporary directory.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("dpd-io-ckpt-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("dir");
    dir
}

/// Counters of a run, a state of the test's own (the crate's are private to the simulation:
/// any `serde` type goes into a section).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
struct Counters {
    step: u64,
    dt: f64,
    seed: u64,
    skin: f64,
    runaway_reference: f64,
    n_species: u64,
    auto_skin: bool,
}

fn counters(n_species: u64) -> Counters {
    Counters {
        step: 1234,
        dt: 0.01,
        seed: 42,
        skin: 0.3,
        runaway_reference: 1.0,
        n_species,
        auto_skin: true,
    }
}

fn spec(policy: SitePolicy, seed: u64) -> SuspensionSpec<D2> {
    SuspensionSpec {
        density: 1.0,
        n_bodies: 2,
        layout: SiteLayout::square(0.25).expect("layout"),
        min_distance: 2.0,
        stiffness: 3000.0,
        policy,
        kbt: 1.0,
        seed,
        placement: Placement::Random,
        solvent_clearance: 0.0,
        excluded_volume: None,
    }
}

/// A small but complete checkpoint: 2D particles, a sheared box, spring colloids (their
/// section of their kind, as a simulation writes it), an integrator and the run's counters.
fn sample() -> Checkpoint {
    let b = LeesEdwards::<D2>::steady(6.0, 0.1).expect("box");
    let (p, bodies) = spec(SitePolicy::NewtonEuler, 3)
        .springs(&b)
        .expect("suspension");
    let mut c = Checkpoint::new::<D2>();
    c.put("particles", &p).expect("particles");
    c.set_count("particles", p.len() as u64);
    c.put("boundary", &b).expect("boundary");
    let kind = BodyHooks::<D2>::kind(&bodies);
    let state = BodyHooks::<D2>::save(&bodies).expect("bodies");
    c.put_section("bodies", &kind, 1, state).expect("bodies");
    c.set_count("bodies", bodies.bodies.len() as u64);
    c.put("integrator", &GrootWarren::new(0.65).expect("lambda"))
        .expect("integrator");
    c.put("run", &counters(1)).expect("run");
    c
}

/// The kind of error, for `assert_eq!`.
fn kind(r: dpd_core::Result<Checkpoint>) -> &'static str {
    match r {
        Ok(_) => "ok",
        Err(e) => error_kind(&e),
    }
}

fn error_kind(e: &DpdError) -> &'static str {
    match e {
        DpdError::Truncated { .. } => "truncated",
        DpdError::WrongMagic { .. } => "wrong magic",
        DpdError::NewerVersion { .. } => "newer version",
        DpdError::ChecksumMismatch { .. } => "checksum",
        DpdError::MissingSection { .. } => "missing",
        DpdError::MalformedSection { .. } => "malformed",
        DpdError::Incompatible { .. } => "incompatible",
        DpdError::Io { .. } => "io",
        _ => "other",
    }
}

/// `bytes` with the trailing CRC-32 recomputed (to reach the checks after the checksum).
fn reseal(mut bytes: Vec<u8>) -> Vec<u8> {
    let n = bytes.len() - 4;
    let crc = crc32(&bytes[..n]);
    bytes[n..].copy_from_slice(&crc.to_le_bytes());
    bytes
}

#[test]
fn crc32_matches_the_standard_check_value() {
    // the CRC-32 check value of "123456789" (every CRC catalogue lists it)
    assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
    assert_eq!(crc32(b""), 0);
    // the bitwise definition (reflected polynomial 0xEDB88320) for every length around the
    // widths the library processes at once
    let data: Vec<u8> = (0..100u32).map(|i| (i * 37 + 11) as u8).collect();
    for n in 0..data.len() {
        let mut crc = !0u32;
        for &b in &data[..n] {
            crc ^= u32::from(b);
            for _ in 0..8 {
                crc = if crc & 1 != 0 {
                    0xEDB8_8320 ^ (crc >> 1)
                } else {
                    crc >> 1
                };
            }
        }
        assert_eq!(crc32(&data[..n]), !crc, "length {n}");
    }
}

#[test]
fn round_trip_through_a_file_keeps_every_section_and_state() {
    let dir = scratch("round-trip");
    let path = dir.join("state.ckpt");
    let c = sample();
    c.save_atomic(&path).expect("save");
    let back = Checkpoint::load(&path).expect("load");
    assert_eq!(back.sections(), c.sections());
    assert_eq!(back.counts(), c.counts());
    assert_eq!(back.writer(), c.writer());
    assert!(back.writer().starts_with("dpd-core "));
    assert_eq!(back.source(), path.display().to_string());
    assert_eq!(
        std::fs::metadata(&path).expect("meta").len(),
        c.to_bytes().expect("bytes").len() as u64
    );
    // states read back are the states saved, bit for bit
    let p0: Particles<D2> = c.get("particles").expect("particles");
    let p1: Particles<D2> = back.get("particles").expect("particles");
    for (a, b) in p0.positions().iter().zip(p1.positions()) {
        assert_eq!(a.x.to_bits(), b.x.to_bits());
        assert_eq!(a.y.to_bits(), b.y.to_bits());
    }
    assert_eq!(p0.ids(), p1.ids());
    let b0: LeesEdwards<D2> = back.get("boundary").expect("boundary");
    assert_eq!(b0, LeesEdwards::<D2>::steady(6.0, 0.1).expect("box"));
    let run: Counters = back.get("run").expect("run");
    assert_eq!(run, counters(1));
    assert_eq!(back.count("particles"), Some(p0.len() as u64));
    assert_eq!(back.count("bodies"), Some(2));
    // the checksum is zlib's CRC-32 of everything before it
    let bytes = std::fs::read(&path).expect("read");
    let n = bytes.len() - 4;
    assert_eq!(crc32(&bytes[..n]).to_le_bytes(), bytes[n..]);
    std::fs::remove_dir_all(&dir).expect("clean");
}

/// A value of the test's own with every kind of `f64` and glam vector a state holds.
#[derive(Debug, serde::Serialize, serde::Deserialize)]
struct Awkward {
    values: Vec<f64>,
    v2: DVec2,
    v3: DVec3,
    q: DQuat,
    pair: (f64, f32),
}

#[test]
fn serde_round_trips_every_f64_bit_for_bit() {
    // NaNs with payloads and signs, signed zeros, subnormals, the extremes, infinities
    let values = vec![
        f64::from_bits(0x7FF8_0000_0000_0001),
        f64::from_bits(0xFFF4_0000_DEAD_BEEF),
        f64::from_bits(0x7FF0_0000_0000_0001),
        f64::NAN,
        -0.0,
        0.0,
        f64::from_bits(1),
        -f64::from_bits(0x000F_FFFF_FFFF_FFFF),
        f64::MIN_POSITIVE,
        f64::MAX,
        f64::MIN,
        f64::EPSILON,
        f64::INFINITY,
        f64::NEG_INFINITY,
        0.1 + 0.2,
        std::f64::consts::PI,
    ];
    let bits = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    let a = Awkward {
        values: values.clone(),
        v2: DVec2::new(-0.0, f64::from_bits(0x7FF8_0000_0000_0042)),
        v3: DVec3::new(f64::MIN_POSITIVE / 8.0, f64::NEG_INFINITY, 1e-300),
        q: DQuat::from_xyzw(0.1, -0.0, f64::from_bits(3), f64::MAX),
        pair: (
            f64::from_bits(0x8000_0000_0000_0001),
            f32::from_bits(0x7FC0_0123),
        ),
    };
    let bytes = encode(&a).expect("encode");
    let b: Awkward = decode(&bytes, "awkward").expect("decode");
    assert_eq!(bits(&b.values), bits(&values));
    assert_eq!(bits(&b.v2.to_array()), bits(&a.v2.to_array()));
    assert_eq!(bits(&b.v3.to_array()), bits(&a.v3.to_array()));
    assert_eq!(bits(&b.q.to_array()), bits(&a.q.to_array()));
    assert_eq!(b.pair.0.to_bits(), a.pair.0.to_bits());
    assert_eq!(b.pair.1.to_bits(), a.pair.1.to_bits());
    // every f64 is its eight little-endian bytes in the encoding
    for v in &values {
        let one = encode(v).expect("encode");
        assert_eq!(one, v.to_le_bytes(), "{v:e}");
    }
    // and the encoding of the value read back is the same bytes
    assert_eq!(encode(&b).expect("encode"), bytes);

    // a whole set of particles (every array, storage order) and a sheared box with its clock
    let mut le = LeesEdwards::<D3>::new(
        DVec3::new(5.0, 6.0, 7.0),
        ShearProtocol::Oscillatory {
            strain_amplitude: 0.3,
            angular_frequency: 1.7,
        },
    )
    .expect("box");
    le.set_time(12.345_678_9).expect("clock");
    let mut p = Particles::random_fluid(&le, 200, 1.3, 1.0, 8).expect("fluid");
    p.add_streaming_velocity(&le);
    for (k, f) in p.forces_mut().iter_mut().enumerate() {
        *f = DVec3::new(k as f64 * 0.1 - 3.0, -0.0, f64::MIN_POSITIVE * k as f64);
    }
    let sim_box: SimBox<D3> = le.into();
    let back_box: SimBox<D3> = decode(&encode(&sim_box).expect("box"), "box").expect("box");
    assert_eq!(back_box, sim_box);
    let (SimBox::LeesEdwards(x), SimBox::LeesEdwards(y)) = (&back_box, &sim_box) else {
        panic!("the box changed kind: {back_box:?}");
    };
    assert_eq!(x.time().to_bits(), y.time().to_bits());
    assert_eq!(x.image_offset().to_bits(), y.image_offset().to_bits());
    assert_eq!(x.strain().to_bits(), y.strain().to_bits());
    assert_eq!(x.image_velocity().to_bits(), y.image_velocity().to_bits());
    let bytes = encode(&p).expect("particles");
    let q: Particles<D3> = decode(&bytes, "particles").expect("particles");
    let flat = |v: &[DVec3]| {
        v.iter()
            .flat_map(|x| x.to_array())
            .map(f64::to_bits)
            .collect::<Vec<_>>()
    };
    assert_eq!(flat(q.positions()), flat(p.positions()));
    assert_eq!(flat(q.velocities()), flat(p.velocities()));
    assert_eq!(flat(q.forces()), flat(p.forces()));
    assert_eq!(bits(q.masses()), bits(p.masses()));
    assert_eq!(q.ids(), p.ids());
    assert_eq!(q.species(), p.species());
    assert_eq!(q.groups(), p.groups());
    assert_eq!(encode(&q).expect("again"), bytes);
}

#[test]
fn a_file_cut_at_any_length_is_truncated() {
    let bytes = sample().to_bytes().expect("bytes");
    for len in 0..bytes.len() {
        let r = Checkpoint::from_bytes(&bytes[..len], "cut");
        assert_eq!(kind(r), "truncated", "cut at {len} of {}", bytes.len());
    }
    assert_eq!(kind(Checkpoint::from_bytes(&bytes, "whole")), "ok");
    // a byte too many is no valid file either
    let mut longer = bytes.clone();
    longer.push(0);
    assert_eq!(kind(Checkpoint::from_bytes(&longer, "long")), "malformed");
}

#[test]
fn every_flipped_byte_is_caught() {
    let bytes = sample().to_bytes().expect("bytes");
    for at in 0..bytes.len() {
        let mut bad = bytes.clone();
        bad[at] ^= 0x5A;
        let got = kind(Checkpoint::from_bytes(&bad, "flipped"));
        let want: &[&str] = match at {
            0..=7 => &["wrong magic"],
            8..=11 => &["newer version"],
            16..=23 => &["truncated", "malformed"],
            _ => &["checksum"],
        };
        assert!(want.contains(&got), "byte {at}: {got}, expected {want:?}");
    }
}

#[test]
fn wrong_magic_names_the_format_and_what_was_found() {
    let mut bytes = sample().to_bytes().expect("bytes");
    bytes[..3].copy_from_slice(b"GSD");
    match Checkpoint::from_bytes(&bytes, "x.ckpt") {
        Err(DpdError::WrongMagic {
            path,
            format,
            found,
        }) => {
            assert_eq!(path, "x.ckpt");
            assert_eq!(format, "dpd-core checkpoint");
            assert!(found.starts_with("0x475344"), "{found}");
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(
        kind(Checkpoint::from_bytes(b"step,time\n1,0.01\n", "log.csv")),
        "wrong magic"
    );
}

#[test]
fn a_newer_format_version_is_refused_before_anything_else() {
    let version = dpd_core::io::checkpoint::CHECKPOINT_VERSION;
    let mut bytes = sample().to_bytes().expect("bytes");
    assert_eq!(bytes[8..12], version.to_le_bytes());
    bytes[8..12].copy_from_slice(&(version + 1).to_le_bytes());
    match Checkpoint::from_bytes(&bytes, "new.ckpt") {
        Err(DpdError::NewerVersion {
            found, supported, ..
        }) => {
            assert_eq!(found, (version + 1).to_string());
            assert_eq!(supported, version.to_string());
        }
        other => panic!("{other:?}"),
    }
    // the layout of version 1 (hand-written sections, before the state went through serde) is
    // refused by name: such a file is continued with the crate that wrote it
    bytes[8..12].copy_from_slice(&1u32.to_le_bytes());
    match Checkpoint::from_bytes(&bytes, "old.ckpt") {
        Err(DpdError::Incompatible {
            path,
            what,
            expected,
            found,
        }) => {
            assert_eq!(path, "old.ckpt");
            assert_eq!(what, "checkpoint format version");
            assert_eq!(expected, version.to_string());
            assert!(found.starts_with('1'), "{found}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_corrupt_byte_is_a_checksum_mismatch() {
    let bytes = sample().to_bytes().expect("bytes");
    let mut bad = bytes.clone();
    let at = bytes.len() / 2;
    bad[at] = bad[at].wrapping_add(1);
    match Checkpoint::from_bytes(&bad, "bad.ckpt") {
        Err(DpdError::ChecksumMismatch {
            stored, computed, ..
        }) => assert_ne!(stored, computed),
        other => panic!("{other:?}"),
    }
}

/// The sections are dimension-free serde values; the header's dimension is checked before any
/// state is read ([`Checkpoint::expect_dimension`], which [`Simulation::restore`] and
/// [`Simulation::continue_from`] call first). The old container refused a state of another
/// dimension per section; now the header does, for every section at once.
#[test]
fn a_state_of_another_dimension_is_incompatible() {
    let c = sample();
    assert_eq!(c.dimension(), 2);
    assert!(c.expect_dimension::<D2>().is_ok());
    match c.expect_dimension::<D3>() {
        Err(DpdError::Incompatible {
            what,
            expected,
            found,
            ..
        }) => {
            assert_eq!(what, "dimension");
            assert_eq!((expected.as_str(), found.as_str()), ("3", "2"));
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(Checkpoint::new::<D3>().dimension(), 3);
    // a 2D simulation's checkpoint is refused by a 3D restore, by name, before anything else
    let (b, p) = crate::common::fluid::<D2>(6.0, 2.0, 1.0, 1);
    let sim = SimulationBuilder::new(b, p, crate::common::paper_force(1.0))
        .threads(1)
        .build()
        .expect("sim");
    let saved = sim.to_checkpoint().expect("checkpoint");
    match Simulation::<D3>::from_checkpoint(&saved) {
        Err(DpdError::Incompatible { what, .. }) => assert_eq!(what, "dimension"),
        other => panic!("{other:?}"),
    }
}

/// The kind of the bodies is the name of their section's kind, and the crate's registry rebuilds
/// them by it (what the hand-written codecs' per-type section kinds checked before). Another
/// box, integrator or species count is refused by the saved setup (`restart.rs`); here, the
/// container's own comparisons.
#[test]
fn another_body_type_or_species_count_is_incompatible() {
    let c = sample();
    let incompatible = |r: dpd_core::Result<()>, what: &str| match r {
        Err(DpdError::Incompatible { what: w, .. }) => assert!(w.contains(what), "{w}"),
        other => panic!("{what}: {other:?}"),
    };
    let run: Counters = c.get("run").expect("run");
    incompatible(
        c.expect_equal("species count", 2, run.n_species),
        "species count",
    );
    assert!(c.expect_equal("species count", 1, run.n_species).is_ok());
    // the bodies section says what it holds, and the right type reads it
    let section = c.section("bodies").expect("bodies");
    assert_eq!(section.kind(), "spring-colloid");
    let springs = crate_bodies::<D2>(section.kind(), section.data())
        .expect("a kind of the crate")
        .expect("spring colloids");
    assert_eq!(springs.kind(), "spring-colloid");
    assert_eq!(springs.body_members().len(), 2);
    let _: SpringColloids<D2> = decode(section.data(), "bodies").expect("bodies");
    // frozen bodies the other way round
    let b = Periodic::<D2>::cube(6.0).expect("box");
    let (_, frozen) = spec(SitePolicy::Balanced, 4).frozen(&b).expect("frozen");
    let mut f = Checkpoint::new::<D2>();
    let kind = BodyHooks::<D2>::kind(&frozen);
    let state = BodyHooks::<D2>::save(&frozen).expect("save");
    f.put_section("bodies", &kind, 1, state).expect("bodies");
    let s = f.section("bodies").expect("bodies");
    assert_eq!(s.kind(), "frozen-colloid");
    let back = crate_bodies::<D2>(s.kind(), s.data())
        .expect("a kind of the crate")
        .expect("frozen back");
    assert_eq!(back.kind(), "frozen-colloid");
    assert_eq!(back.body_members().len(), 2);
    let back: FrozenColloids<D2> = decode(s.data(), "bodies").expect("frozen back");
    assert_eq!(back.bodies.len(), 2);
    // spring colloids do not take the frozen bodies' state, nor no bodies any
    let mut springs = springs;
    incompatible_or_malformed(springs.load(s.data()));
    assert!(crate_bodies::<D2>("somebody-else's-bodies", s.data()).is_none());
}

fn incompatible_or_malformed(r: dpd_core::Result<()>) {
    match r {
        Err(DpdError::MalformedSection { .. } | DpdError::Incompatible { .. }) => {}
        other => panic!("expected the state refused, got {other:?}"),
    }
}

#[test]
fn a_missing_section_is_named() {
    match sample().get::<Periodic<D2>>("box") {
        Err(DpdError::MissingSection { section, .. }) => assert_eq!(section, "box"),
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_section_of_the_wrong_length_or_a_newer_layout_is_refused() {
    let c = sample();
    let data = c.section("particles").expect("particles").data().to_vec();
    let mut longer = c.clone();
    let mut more = data.clone();
    more.push(0);
    longer
        .put_section("particles", "postcard", 1, more)
        .expect("put");
    match longer.get::<Particles<D2>>("particles") {
        Err(DpdError::MalformedSection {
            section, reason, ..
        }) => {
            assert_eq!(section, "particles");
            assert!(reason.contains("1 bytes left"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
    let mut shorter = c.clone();
    shorter
        .put_section("particles", "postcard", 1, data[..data.len() - 1].to_vec())
        .expect("put");
    // postcard's words for bytes that end inside a value (the hand-written decoder said
    // "ends while reading")
    match shorter.get::<Particles<D2>>("particles") {
        Err(DpdError::MalformedSection { reason, .. }) => {
            assert!(reason.contains("end of buffer"), "{reason}")
        }
        other => panic!("{other:?}"),
    }
    let mut newer = c.clone();
    newer
        .put_section("particles", "postcard", 2, data)
        .expect("put");
    assert!(matches!(
        newer.get::<Particles<D2>>("particles"),
        Err(DpdError::NewerVersion { .. })
    ));
    // the same through a file: the container is valid, the section is not
    let bytes = longer.to_bytes().expect("bytes");
    let back = Checkpoint::from_bytes(&bytes, "long.ckpt").expect("container");
    match back.get::<Particles<D2>>("particles") {
        Err(DpdError::MalformedSection { path, .. }) => assert_eq!(path, "long.ckpt"),
        other => panic!("{other:?}"),
    }
}

/// The arrays of [`Particles`] in the order their serde form has them (the crate's own type is
/// private): bytes a buggy writer or a crafted file could hold.
#[derive(serde::Serialize)]
struct RawParticles {
    pos: Vec<DVec2>,
    vel: Vec<DVec2>,
    force: Vec<DVec2>,
    mass: Vec<f64>,
    inv_mass: Vec<f64>,
    species: Vec<u16>,
    id: Vec<u32>,
    group: Vec<u32>,
    grouped: bool,
}

/// The serde form of a Lees-Edwards box: lengths, protocol, clock.
#[derive(serde::Serialize)]
struct RawLeesEdwards {
    lengths: DVec2,
    protocol: ShearProtocol,
    time: f64,
}

#[test]
fn values_no_valid_state_has_are_refused_by_name() {
    // two particles with the same id
    let v = vec![DVec2::new(1.0, 1.0), DVec2::new(2.0, 2.0)];
    let raw = RawParticles {
        pos: v.clone(),
        vel: v.clone(),
        force: v.clone(),
        mass: vec![1.0, 1.0],
        inv_mass: vec![1.0, 1.0],
        species: vec![0, 0],
        id: vec![0, 0],
        group: vec![u32::MAX, u32::MAX],
        grouped: false,
    };
    let mut c = Checkpoint::new::<D2>();
    c.put("particles", &raw).expect("put");
    // postcard keeps no message of the type's own check (the hand-written decoder said
    // "permutation"): the error names the section and says that a check refused the value,
    // and the same arrays with distinct ids read, so the ids are what was refused
    match c.get::<Particles<D2>>("particles") {
        Err(DpdError::MalformedSection {
            section, reason, ..
        }) => {
            assert_eq!(section, "particles");
            assert!(reason.contains("no valid state"), "{reason}")
        }
        other => panic!("{other:?}"),
    }
    let good = RawParticles {
        id: vec![1, 0],
        ..raw
    };
    c.put("particles", &good).expect("put");
    let p: Particles<D2> = c.get("particles").expect("valid");
    assert_eq!(p.ids(), [1, 0]);
    // an array count far beyond the section's bytes does not allocate it
    let huge = encode(&(u64::MAX / 2)).expect("count");
    c.put_section("particles", "postcard", 1, huge)
        .expect("put");
    counting::reset();
    let r = c.get::<Particles<D2>>("particles");
    let used = counting::usage();
    match r {
        Err(DpdError::MalformedSection { section, .. }) => assert_eq!(section, "particles"),
        other => panic!("{other:?}"),
    }
    assert!(
        used.largest < 4 << 20,
        "{} bytes asked for at once",
        used.largest
    );
    // a Lees-Edwards clock that is not finite
    let raw = RawLeesEdwards {
        lengths: DVec2::splat(6.0),
        protocol: ShearProtocol::Steady { shear_rate: 0.1 },
        time: f64::NAN,
    };
    c.put("boundary", &raw).expect("put");
    assert!(matches!(
        c.get::<LeesEdwards<D2>>("boundary"),
        Err(DpdError::MalformedSection { .. })
    ));
    let finite = RawLeesEdwards { time: 2.5, ..raw };
    c.put("boundary", &finite).expect("put");
    let b: LeesEdwards<D2> = c.get("boundary").expect("valid");
    assert_eq!(b.time(), 2.5);
}

/// A small deterministic generator for the fuzzing below.
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        self.0 >> 33
    }
}

#[test]
fn corrupt_sections_behind_a_valid_checksum_never_panic() {
    // what a buggy writer or a crafted file could hold: every section of the sample, cut at
    // every length and with random bytes changed, inside a container with a valid checksum
    let c = sample();
    let mut rng = Lcg(7);
    let mut errors = 0usize;
    let mut tries = 0usize;
    for s in c.sections() {
        let data = s.data();
        let mut variants: Vec<Vec<u8>> = (0..data.len()).map(|n| data[..n].to_vec()).collect();
        for _ in 0..300 {
            let mut d = data.to_vec();
            for _ in 0..1 + rng.next() % 3 {
                let at = (rng.next() as usize) % d.len().max(1);
                if let Some(b) = d.get_mut(at) {
                    *b = rng.next() as u8;
                }
            }
            variants.push(d);
        }
        for v in variants {
            let mut bad = c.clone();
            bad.put_section(s.name(), s.kind(), s.version(), v)
                .expect("put");
            let bytes = reseal(bad.to_bytes().expect("bytes"));
            let back = Checkpoint::from_bytes(&bytes, "fuzz").expect("container");
            let r: dpd_core::Result<()> = match s.name() {
                "particles" => back.get::<Particles<D2>>("particles").map(|_| ()),
                "boundary" => back.get::<LeesEdwards<D2>>("boundary").map(|_| ()),
                "bodies" => {
                    let s = back.section("bodies").expect("bodies");
                    match crate_bodies::<D2>(s.kind(), s.data()).expect("kind") {
                        Ok(_) => Ok(()),
                        Err(e) => Err(back.located(e)),
                    }
                }
                "integrator" => back.get::<GrootWarren>("integrator").map(|_| ()),
                _ => back.get::<Counters>("run").map(|_| ()),
            };
            tries += 1;
            if let Err(e) = r {
                errors += 1;
                assert_eq!(error_kind(&e), "malformed", "{}: {e}", s.name());
            }
        }
    }
    // every cut is an error; most random changes are values a state can have
    let cuts: usize = c.sections().iter().map(|s| s.data().len()).sum();
    assert!(
        errors >= cuts,
        "{errors} errors in {tries} tries, {cuts} cuts"
    );
}

#[test]
fn a_stale_temporary_file_from_a_killed_write_does_not_matter() {
    let dir = scratch("stale");
    let path = dir.join("run.ckpt");
    let good = sample();
    good.save_atomic(&path).expect("save");
    // a run killed while writing its next checkpoint leaves half a file at PATH.tmp
    let newer = {
        let mut c = good.clone();
        c.put("run", &counters(3)).expect("run");
        c.to_bytes().expect("bytes")
    };
    let tmp = dir.join("run.ckpt.tmp");
    std::fs::write(&tmp, &newer[..newer.len() / 2]).expect("half");
    let back = Checkpoint::load(&path).expect("the previous checkpoint loads");
    assert_eq!(back.sections(), good.sections());
    assert_eq!(kind(Checkpoint::load(&tmp)), "truncated");
    // the next save replaces the stale file and completes
    let mut next = good.clone();
    next.put("run", &counters(3)).expect("run");
    next.save_atomic(&path).expect("save over");
    assert!(!tmp.exists());
    let run: Counters = Checkpoint::load(&path)
        .expect("load")
        .get("run")
        .expect("run");
    assert_eq!(run.n_species, 3);
    std::fs::remove_dir_all(&dir).expect("clean");
}

#[test]
fn a_failed_save_leaves_the_previous_file_intact() {
    let dir = scratch("failed");
    let path = dir.join("run.ckpt");
    let good = sample();
    good.save_atomic(&path).expect("save");
    let before = std::fs::read(&path).expect("read");
    // the temporary file cannot be created (a directory is in its way)
    std::fs::create_dir(dir.join("run.ckpt.tmp")).expect("blocker");
    let mut next = good.clone();
    next.put("run", &counters(5)).expect("run");
    match next.save_atomic(&path) {
        Err(DpdError::Io { path: p, .. }) => assert!(p.ends_with("run.ckpt.tmp"), "{p}"),
        other => panic!("{other:?}"),
    }
    assert_eq!(std::fs::read(&path).expect("read"), before);
    assert!(Checkpoint::load(&path).is_ok());
    // into a directory that does not exist: an error naming the file, nothing written
    let missing = dir.join("no-such-dir").join("run.ckpt");
    assert_eq!(
        next.save_atomic(&missing).map_err(|e| error_kind(&e)),
        Err("io")
    );
    assert!(!missing.exists());
    // loading a file that is not there is an i/o error naming it
    match Checkpoint::load(&missing) {
        Err(DpdError::Io { path: p, .. }) => assert!(p.contains("no-such-dir")),
        other => panic!("{other:?}"),
    }
    std::fs::remove_dir_all(&dir).expect("clean");
}

/// The disk fills up while the next checkpoint is written (its temporary file is a link to
/// `/dev/full`, on which every write fails with "No space left on device"): the save fails with
/// an error naming the temporary file and the system's message, removes the temporary file,
/// and the previous checkpoint still loads.
#[cfg(target_os = "linux")]
#[test]
fn a_write_that_fails_on_a_full_disk_leaves_the_previous_file_loadable() {
    let dir = scratch("full");
    let path = dir.join("run.ckpt");
    let mut good = Checkpoint::new::<D2>();
    good.put_section("a", "raw", 1, vec![1, 2, 3]).unwrap();
    good.save_atomic(&path).unwrap();
    let mut newer = good.clone();
    newer.put_section("c", "raw", 1, vec![9; 1000]).unwrap();
    std::os::unix::fs::symlink("/dev/full", dir.join("run.ckpt.tmp")).unwrap();
    let e = newer.save_atomic(&path).unwrap_err();
    assert!(
        matches!(&e, DpdError::Io { path: p, message } if p.ends_with("run.ckpt.tmp") && message.contains("No space left on device")),
        "{e}"
    );
    assert!(!dir.join("run.ckpt.tmp").exists());
    let back = Checkpoint::load(&path).unwrap();
    assert_eq!(back.sections(), good.sections());
    std::fs::remove_dir_all(&dir).unwrap();
}
