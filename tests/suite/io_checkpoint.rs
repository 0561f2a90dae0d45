//! The checkpoint container: round trip, atomic writes, and a named error for every bad file.

mod common;

use dpd_core::bodies::{FrozenColloids, NoBodies, SiteLayout, SitePolicy, SpringColloids};
use dpd_core::io::{Checkpoint, Encoder, RunState};
use dpd_core::prelude::*;
use std::path::PathBuf;

/// A fresh directory under the system's temporary directory.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("dpd-io-ckpt-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("dir");
    dir
}

/// A small but complete checkpoint: 2D particles, a sheared box, spring colloids, an
/// integrator and the run's counters.
fn sample() -> Checkpoint {
    let b = LeesEdwards::<D2>::steady(6.0, 0.1).expect("box");
    let layout = SiteLayout::square(0.25).expect("layout");
    let (p, bodies) = dpd_core::bodies::SuspensionSpec {
        density: 1.0,
        n_bodies: 2,
        layout: layout.clone(),
        min_distance: 2.0,
        stiffness: 3000.0,
        policy: SitePolicy::NewtonEuler,
        kbt: 1.0,
        seed: 3,
        placement: dpd_core::bodies::Placement::Random,
        solvent_clearance: 0.0,
        excluded_volume: None,
    }
    .springs(&b)
    .expect("suspension");
    let mut c = Checkpoint::new::<D2>();
    c.put("particles", &p).expect("particles");
    c.put("boundary", &b).expect("boundary");
    c.put("bodies", &bodies).expect("bodies");
    c.put("integrator", &GrootWarren::new(0.65).expect("lambda"))
        .expect("integrator");
    c.put("run", &run_state(1)).expect("run");
    c
}

fn run_state(n_species: u64) -> RunState {
    RunState {
        step: 1234,
        dt: 0.01,
        seed: 42,
        skin: 0.3,
        max_step_displacement: 0.5,
        runaway_factor: 10.0,
        runaway_reference: 1.0,
        n_species,
        auto_skin: true,
    }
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
    let crc = dpd_core::io::crc32(&bytes[..n]);
    bytes[n..].copy_from_slice(&crc.to_le_bytes());
    bytes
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
        c.to_bytes().len() as u64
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
    let run: RunState = back.get("run").expect("run");
    assert_eq!(run, run_state(1));
    assert_eq!(back.count("particles"), Some(p0.len() as u64));
    assert_eq!(back.count("bodies"), Some(2));
    // the checksum is zlib's CRC-32 of everything before it
    let bytes = std::fs::read(&path).expect("read");
    let n = bytes.len() - 4;
    assert_eq!(dpd_core::io::crc32(&bytes[..n]).to_le_bytes(), bytes[n..]);
    std::fs::remove_dir_all(&dir).expect("clean");
}

#[test]
fn a_file_cut_at_any_length_is_truncated() {
    let bytes = sample().to_bytes();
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
    let bytes = sample().to_bytes();
    for at in 0..bytes.len() {
        let mut bad = bytes.clone();
        bad[at] ^= 0x5A;
        let got = kind(Checkpoint::from_bytes(&bad, "flipped"));
        let want: &[&str] = match at {
            0..=7 => &["wrong magic"],
            8..=11 => &["newer version", "malformed"],
            16..=23 => &["truncated", "malformed"],
            _ => &["checksum"],
        };
        assert!(want.contains(&got), "byte {at}: {got}, expected {want:?}");
    }
}

#[test]
fn wrong_magic_names_the_format_and_what_was_found() {
    let mut bytes = sample().to_bytes();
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
    let mut bytes = sample().to_bytes();
    bytes[8..12].copy_from_slice(&2u32.to_le_bytes());
    match Checkpoint::from_bytes(&bytes, "new.ckpt") {
        Err(DpdError::NewerVersion {
            found, supported, ..
        }) => {
            assert_eq!(found, "2");
            assert_eq!(supported, "1");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_corrupt_byte_is_a_checksum_mismatch() {
    let bytes = sample().to_bytes();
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

#[test]
fn a_state_of_another_dimension_is_incompatible() {
    let c = sample();
    match c.get::<Particles<D3>>("particles") {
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
    assert!(c.expect_dimension::<D2>().is_ok());
    assert_eq!(
        c.expect_dimension::<D3>().map_err(|e| error_kind(&e)),
        Err("incompatible")
    );
    // a 3D state cannot be put into a 2D checkpoint
    let mut c2 = Checkpoint::new::<D2>();
    let b3 = Periodic::<D3>::cube(4.0).expect("box");
    assert!(c2.put("boundary", &b3).is_err());
}

#[test]
fn another_box_body_type_integrator_or_species_count_is_incompatible() {
    let c = sample();
    let incompatible = |r: dpd_core::Result<()>, what: &str| match r {
        Err(DpdError::Incompatible { what: w, .. }) => assert!(w.contains(what), "{w}"),
        other => panic!("{what}: {other:?}"),
    };
    incompatible(c.get::<Periodic<D2>>("boundary").map(|_| ()), "boundary");
    incompatible(c.get::<FrozenColloids<D2>>("bodies").map(|_| ()), "bodies");
    incompatible(c.get::<NoBodies>("bodies").map(|_| ()), "bodies");
    incompatible(c.get::<Shardlow>("integrator").map(|_| ()), "integrator");
    incompatible(
        c.get::<TetherSplit<GrootWarren>>("integrator").map(|_| ()),
        "integrator",
    );
    let run: RunState = c.get("run").expect("run");
    incompatible(
        c.expect_equal("species count", 2, run.n_species),
        "species count",
    );
    // and the right types read
    let _: SpringColloids<D2> = c.get("bodies").expect("bodies");
    let _: GrootWarren = c.get("integrator").expect("integrator");
    // frozen bodies the other way round
    let b = Periodic::<D2>::cube(6.0).expect("box");
    let layout = SiteLayout::square(0.25).expect("layout");
    let (_, frozen) = dpd_core::bodies::SuspensionSpec {
        density: 1.0,
        n_bodies: 2,
        layout: layout.clone(),
        min_distance: 2.0,
        stiffness: 3000.0,
        policy: dpd_core::bodies::SitePolicy::Balanced,
        kbt: 1.0,
        seed: 4,
        placement: dpd_core::bodies::Placement::Random,
        solvent_clearance: 0.0,
        excluded_volume: None,
    }
    .frozen(&b)
    .expect("frozen");
    let mut f = Checkpoint::new::<D2>();
    f.put("bodies", &frozen).expect("bodies");
    incompatible(f.get::<SpringColloids<D2>>("bodies").map(|_| ()), "bodies");
    let back: FrozenColloids<D2> = f.get("bodies").expect("frozen back");
    assert_eq!(back.bodies.len(), 2);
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
        .put_section("particles", "particles", 1, more)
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
        .put_section("particles", "particles", 1, data[..data.len() - 1].to_vec())
        .expect("put");
    match shorter.get::<Particles<D2>>("particles") {
        Err(DpdError::MalformedSection { reason, .. }) => {
            assert!(reason.contains("ends while reading"), "{reason}")
        }
        other => panic!("{other:?}"),
    }
    let mut newer = c.clone();
    newer
        .put_section("particles", "particles", 2, data)
        .expect("put");
    assert!(matches!(
        newer.get::<Particles<D2>>("particles"),
        Err(DpdError::NewerVersion { .. })
    ));
    // the same through a file: the container is valid, the section is not
    let bytes = longer.to_bytes();
    let back = Checkpoint::from_bytes(&bytes, "long.ckpt").expect("container");
    assert!(matches!(
        back.get::<Particles<D2>>("particles"),
        Err(DpdError::MalformedSection { .. })
    ));
}

#[test]
fn values_no_valid_state_has_are_refused_by_name() {
    // two particles with the same id
    let mut e = Encoder::new();
    e.put_u32(2);
    let v = [glam::DVec2::new(1.0, 1.0), glam::DVec2::new(2.0, 2.0)];
    e.put_vectors(&v);
    e.put_vectors(&v);
    e.put_vectors(&v);
    e.put_f64s(&[1.0, 1.0]);
    e.put_f64s(&[1.0, 1.0]);
    e.put_u16s(&[0, 0]);
    e.put_u32s(&[0, 0]);
    e.put_u32s(&[u32::MAX, u32::MAX]);
    e.put_bool(false);
    let mut c = Checkpoint::new::<D2>();
    c.put_section("particles", "particles", 1, e.into_bytes())
        .expect("put");
    match c.get::<Particles<D2>>("particles") {
        Err(DpdError::MalformedSection { reason, .. }) => {
            assert!(reason.contains("permutation"), "{reason}")
        }
        other => panic!("{other:?}"),
    }
    // an array count far beyond the section's bytes does not allocate it
    let mut e = Encoder::new();
    e.put_u32(2);
    e.put_u64(u64::MAX / 2);
    c.put_section("particles", "particles", 1, e.into_bytes())
        .expect("put");
    match c.get::<Particles<D2>>("particles") {
        Err(DpdError::MalformedSection { reason, .. }) => {
            assert!(reason.contains("announces"), "{reason}")
        }
        other => panic!("{other:?}"),
    }
    // a Lees-Edwards clock that is not finite
    let b = LeesEdwards::<D2>::steady(6.0, 0.1).expect("box");
    let mut e = Encoder::new();
    e.put_u32(2);
    e.put_vector(b.lengths());
    e.put_u8(0);
    e.put_f64(0.1);
    e.put_f64(f64::NAN);
    c.put_section("boundary", "lees-edwards", 1, e.into_bytes())
        .expect("put");
    assert!(matches!(
        c.get::<LeesEdwards<D2>>("boundary"),
        Err(DpdError::MalformedSection { .. })
    ));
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
            let bytes = reseal(bad.to_bytes());
            let back = Checkpoint::from_bytes(&bytes, "fuzz").expect("container");
            let r: dpd_core::Result<()> = match s.name() {
                "particles" => back.get::<Particles<D2>>("particles").map(|_| ()),
                "boundary" => back.get::<LeesEdwards<D2>>("boundary").map(|_| ()),
                "bodies" => back.get::<SpringColloids<D2>>("bodies").map(|_| ()),
                "integrator" => back.get::<GrootWarren>("integrator").map(|_| ()),
                _ => back.get::<RunState>("run").map(|_| ()),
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
        c.put("run", &run_state(3)).expect("run");
        c.to_bytes()
    };
    let tmp = dir.join("run.ckpt.tmp");
    std::fs::write(&tmp, &newer[..newer.len() / 2]).expect("half");
    let back = Checkpoint::load(&path).expect("the previous checkpoint loads");
    assert_eq!(back.sections(), good.sections());
    assert_eq!(kind(Checkpoint::load(&tmp)), "truncated");
    // the next save replaces the stale file and completes
    let mut next = good.clone();
    next.put("run", &run_state(3)).expect("run");
    next.save_atomic(&path).expect("save over");
    assert!(!tmp.exists());
    let run: RunState = Checkpoint::load(&path)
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
    next.put("run", &run_state(5)).expect("run");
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
