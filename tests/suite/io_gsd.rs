//! GSD trajectories: the HOOMD schema's chunks and types, a round trip through the reader,
//! the box, tilt and wrapping of a Lees-Edwards box, image counts against the particles'
//! own paths, and files cut short or damaged.

use crate::common::paper_force;
use dpd_core::bodies::{SiteLayout, SitePolicy};
use dpd_core::io::{
    Chunk, GsdFrame, GsdReader, GsdTrajectory, GsdType, GsdWriter, HoomdFrames, Labels, LogEntry,
};
use dpd_core::prelude::*;
use std::path::PathBuf;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("dpd-io-gsd-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("dir");
    dir
}

/// Keeps every frame a trajectory writes.
struct Keep<D: Dim> {
    traj: GsdTrajectory<D>,
    frames: Vec<GsdFrame>,
    every: u64,
}

impl<D: Dim> Operation<D> for Keep<D> {
    fn trigger(&self) -> Trigger {
        Trigger::every(self.every)
    }
    fn act(&mut self, s: &Snapshot<'_, D>) -> dpd_core::Result<dpd_core::simulation::Flow> {
        self.traj.write(s)?;
        self.frames
            .push(self.traj.last_frame().expect("frame").clone());
        Ok(dpd_core::simulation::Flow::Continue)
    }
}

#[test]
fn frames_read_back_exactly_with_the_schema_types() {
    let dir = scratch("round-trip");
    let path = dir.join("fluid.gsd");
    let b = Periodic::<D2>::cube(10.0).expect("box");
    let layout = SiteLayout::square(0.25).expect("layout");
    let (p, bodies) = dpd_core::bodies::SuspensionSpec {
        density: 4.0,
        n_bodies: 5,
        layout: layout.clone(),
        min_distance: 2.0,
        stiffness: 3000.0,
        policy: SitePolicy::Balanced,
        kbt: 1.0,
        seed: 3,
        placement: dpd_core::bodies::Placement::Random,
        solvent_clearance: 0.0,
        excluded_volume: None,
    }
    .springs(&b)
    .expect("suspension");
    let labels = Labels::by_species(&p, &["solvent", "constituent"])
        .and_then(|l| l.with_members(&BodyHooks::<D2>::body_members(&bodies)))
        .expect("labels");
    let n = p.len();
    let mut sim = SimulationBuilder::new(b, p, paper_force(1.0))
        .bodies(bodies)
        .dt(0.005)
        .seed(2)
        .build()
        .expect("sim");
    let keep = sim.add(Keep {
        traj: GsdTrajectory::create(&path, labels, 10).expect("create"),
        frames: Vec::new(),
        every: 10,
    });
    // 20 frames of 17 chunks: the index outgrows its first 128 entries and moves
    sim.run(200).expect("run");
    let keep = sim.remove(keep).expect("keep");
    drop(keep.traj);
    let mut r = GsdReader::open(&path).expect("open");
    assert_eq!(r.n_frames(), 20);
    assert_eq!(r.schema(), ("hoomd", (1, 4)));
    assert_eq!(r.file_version(), (2, 1));
    assert!(r.application().starts_with("dpd-core"));
    for (k, want) in keep.frames.iter().enumerate() {
        let got = r.read_frame(k as u64).expect("frame");
        assert_eq!(&got, want, "frame {k}");
    }
    // the chunks have exactly the schema's types and shapes
    let shape = |r: &GsdReader, name: &str| {
        let e = r.find(19, name).unwrap_or_else(|| panic!("{name}"));
        (e.kind, e.n, e.m)
    };
    let n = n as u64;
    assert_eq!(shape(&r, "configuration/step"), (GsdType::U64, 1, 1));
    assert_eq!(shape(&r, "configuration/dimensions"), (GsdType::U8, 1, 1));
    assert_eq!(shape(&r, "configuration/box"), (GsdType::F32, 6, 1));
    assert_eq!(shape(&r, "particles/N"), (GsdType::U32, 1, 1));
    assert_eq!(
        shape(&r, "particles/types"),
        (GsdType::I8, 2, "constituent".len() as u32 + 1)
    );
    assert_eq!(shape(&r, "particles/typeid"), (GsdType::U32, n, 1));
    assert_eq!(shape(&r, "particles/body"), (GsdType::I32, n, 1));
    assert_eq!(shape(&r, "particles/position"), (GsdType::F32, n, 3));
    assert_eq!(shape(&r, "particles/velocity"), (GsdType::F32, n, 3));
    assert_eq!(shape(&r, "particles/image"), (GsdType::I32, n, 3));
    assert_eq!(shape(&r, "log/pressure_tensor"), (GsdType::F64, 6, 1));
    assert_eq!(shape(&r, "log/kbt"), (GsdType::F64, 1, 1));
    let last = r.read_frame(19).expect("last");
    assert_eq!(last.step, 200);
    assert_eq!(last.dimensions, 2);
    assert_eq!(last.cell, [10.0, 10.0, 0.0, 0.0, 0.0, 0.0]);
    assert_eq!(last.types, ["solvent", "constituent"]);
    // 5 bodies of 4 constituents, labelled by body index, solvent -1
    for k in 0..5 {
        assert_eq!(last.body.iter().filter(|&&b| b == k).count(), 4);
    }
    assert_eq!(
        last.body.iter().filter(|&&b| b == -1).count(),
        n as usize - 20
    );
    assert_eq!(last.typeid.iter().filter(|&&t| t == 1).count(), 20);
    // positions are the state's, by id, centred, in float32
    let parts = sim.particles();
    for (k, &id) in parts.ids().iter().enumerate() {
        // between list builds a position may stand outside the box: the file has it wrapped
        let (r0, v) = parts.wrapped(sim.boundary(), k).expect("particle");
        let w = last.position[id as usize];
        assert_eq!(w, [(r0.x - 5.0) as f32, (r0.y - 5.0) as f32, 0.0]);
        assert!(w.iter().take(2).all(|&x| (-5.0..5.0).contains(&x)));
        assert_eq!(last.velocity[id as usize], [v.x as f32, v.y as f32, 0.0]);
    }
    // log values are the run's
    let log = |name: &str| last.log_value(name).expect(name).values.clone();
    assert_eq!(log("step"), [200.0]);
    assert_eq!(log("time"), [sim.time()]);
    assert_eq!(
        log("kbt"),
        [kinetic_temperature(sim.particles(), sim.boundary())]
    );
    assert_eq!(log("shear_offset"), [0.0]);
    let t = log("pressure_tensor");
    assert!((log("pressure")[0] - 0.5 * (t[0] + t[3])).abs() < 1e-12);
    assert!(t[0] > 10.0 && t[3] > 10.0, "{t:?}");
    std::fs::remove_dir_all(&dir).expect("clean");
}

#[test]
fn a_sheared_box_is_the_tilted_cell_and_images_follow_the_particles() {
    let dir = scratch("shear");
    let path = dir.join("shear.gsd");
    let (lx, ly, rate, dt) = (8.0, 8.0, 0.5, 0.01);
    let b = LeesEdwards::<D2>::steady(lx, rate).expect("box");
    let mut p = Particles::random_fluid(&b, 256, 1.0, 1.0, 5).expect("particles");
    p.add_streaming_velocity(&b);
    let n = p.len();
    let labels = Labels::uniform(&["solvent"], n).expect("labels");
    let mut frames = HoomdFrames::<D2>::new(labels);
    let mut w = GsdWriter::create(&path, "test").expect("create");
    w.set_durable(false);
    let mut sim = SimulationBuilder::new(b, p, paper_force(1.0))
        .dt(dt)
        .seed(3)
        .build()
        .expect("sim");
    // each particle's path in the sheared infinite lattice, integrated step by step: the
    // minimum-image displacement in the box, plus the image's drift for every net crossing of
    // the y faces (the image above moves at U = rate L_y)
    let u = rate * ly;
    let by_id = |s: &Simulation<D2>| {
        let mut out = vec![glam::DVec2::ZERO; n];
        for (k, &id) in s.particles().ids().iter().enumerate() {
            out[id as usize] = s.particles().positions()[k];
        }
        out
    };
    let mut prev = by_id(&sim);
    let mut crossings = vec![0i64; n];
    let mut path_x: Vec<f64> = vec![0.0; n];
    let mut path_y: Vec<f64> = vec![0.0; n];
    let mut first: Option<(GsdFrame, Vec<f64>, Vec<f64>)> = None;
    let mut offsets_wrapped = 0;
    let mut last_offset = 0.0;
    let mut worst = 0.0f64;
    for step in 1..=800u64 {
        sim.step().expect("step");
        let now = by_id(&sim);
        for i in 0..n {
            let (d, _) = sim.boundary().minimum_image(now[i] - prev[i]);
            // the boundary's clock advanced before the drift: the old crossing count applies
            path_x[i] += d.x + crossings[i] as f64 * u * dt;
            path_y[i] += d.y;
            if now[i].y - prev[i].y < -0.5 * ly {
                crossings[i] += 1;
            } else if now[i].y - prev[i].y > 0.5 * ly {
                crossings[i] -= 1;
            }
        }
        prev = now;
        let offset = sim.boundary().image_offset();
        if offset < last_offset {
            offsets_wrapped += 1;
        }
        last_offset = offset;
        if step % 10 != 0 {
            continue;
        }
        let f = frames
            .frame(step, sim.particles(), sim.boundary())
            .expect("frame");
        w.write_frame(&f).expect("write");
        let xy = offset / ly;
        assert_eq!(f.cell, [lx as f32, ly as f32, 0.0, xy as f32, 0.0, 0.0]);
        if first.is_none() {
            // the first frame puts every particle's image in the primary cell: under shear
            // images at different heights drift apart, so crossings count from there
            crossings.iter_mut().for_each(|c| *c = 0);
        }
        let (f0, px0, py0) =
            first.get_or_insert_with(|| (f.clone(), path_x.clone(), path_y.clone()));
        let xy0 = f64::from(f0.cell[3]);
        for (k, &id) in sim.particles().ids().iter().enumerate() {
            let i = id as usize;
            let [x, y, _] = f.position[i].map(f64::from);
            // inside the tilted box centred on the origin
            assert!((-0.5 * ly..0.5 * ly).contains(&y), "y = {y}");
            let s = x - xy * y;
            assert!(
                s >= -0.5 * lx - 1e-5 && s < 0.5 * lx + 1e-5,
                "x - xy y = {s}"
            );
            // an image of the engine's position (wrapped into the box): a multiple of L_x
            // apart along x
            let (r, _) = sim
                .particles()
                .wrapped(sim.boundary(), k)
                .expect("particle");
            let shift = (x - (r.x - 0.5 * lx)) / lx;
            assert!((shift - shift.round()).abs() < 1e-5);
            assert!((y - (r.y - 0.5 * ly)).abs() < 1e-5);
            // unwrapped by the schema's formula, since the first frame: the particle's path
            let [ix, iy, iz] = f.image[i].map(f64::from);
            let [x0, y0, _] = f0.position[i].map(f64::from);
            let [ix0, iy0, _] = f0.image[i].map(f64::from);
            assert_eq!(iz, 0.0);
            let ux = x + ix * lx + xy * iy * ly - (x0 + ix0 * lx + xy0 * iy0 * ly);
            let uy = y + iy * ly - (y0 + iy0 * ly);
            let err = (ux - (path_x[i] - px0[i]))
                .abs()
                .max((uy - (path_y[i] - py0[i])).abs());
            worst = worst.max(err);
            assert!(
                err < 1e-4,
                "particle {i}, step {step}: unwrapped off by {err}"
            );
        }
    }
    // the test saw what it is about: offsets wrapping and particles crossing the sliding faces
    assert!(
        offsets_wrapped >= 2,
        "the offset wrapped {offsets_wrapped} times"
    );
    assert!(crossings.iter().any(|&c| c != 0));
    assert!(worst < 1e-4);
    drop(w);
    let mut r = GsdReader::open(&path).expect("open");
    assert_eq!(r.n_frames(), 80);
    let last = r.read_frame(79).expect("last");
    assert_eq!(
        f64::from(last.cell[3]),
        (sim.boundary().image_offset() / ly) as f32 as f64
    );
    std::fs::remove_dir_all(&dir).expect("clean");
}

/// A small 3D frame by hand.
fn frame3(step: u64, n: usize) -> GsdFrame {
    GsdFrame {
        step,
        dimensions: 3,
        cell: [4.0, 5.0, 6.0, 0.25, 0.0, 0.0],
        types: vec!["A".into(), "site".into()],
        typeid: (0..n).map(|k| (k % 2) as u32).collect(),
        body: (0..n).map(|k| k as i32 - 1).collect(),
        position: (0..n)
            .map(|k| [k as f32 * 0.1, -0.5, 1.25 + step as f32])
            .collect(),
        velocity: (0..n).map(|k| [0.5, k as f32, -1.0]).collect(),
        image: (0..n).map(|k| [k as i32, -1, 2]).collect(),
        log: vec![LogEntry::scalar("x", step as f64 * 0.5)],
    }
}

#[test]
fn appending_continues_a_trajectory_and_many_names_move_the_name_list() {
    let dir = scratch("append");
    let path = dir.join("t.gsd");
    let mut w = GsdWriter::create(&path, "test").expect("create");
    for s in 0..3 {
        w.write_frame(&frame3(s, 5)).expect("write");
    }
    drop(w);
    let mut w = GsdWriter::append(&path).expect("append");
    assert_eq!(w.n_frames(), 3);
    // a frame with 60 new long names: more than the first 1024 bytes of the name list
    let mut big = frame3(3, 5);
    for k in 0..60 {
        big.log.push(LogEntry::column(
            &format!("quantity_with_a_rather_long_name_{k:03}"),
            &[k as f64, 1.0],
        ));
    }
    w.write_frame(&big).expect("big");
    w.write_frame(&frame3(4, 7)).expect("write");
    drop(w);
    let mut r = GsdReader::open(&path).expect("open");
    assert_eq!(r.n_frames(), 5);
    for s in 0..3 {
        assert_eq!(r.read_frame(s).expect("frame"), frame3(s, 5));
    }
    assert_eq!(r.read_frame(3).expect("big"), big);
    assert_eq!(r.read_frame(4).expect("frame"), frame3(4, 7));
    assert_eq!(r.chunk_names().len(), 11 + 60);
    // chunks left out of a frame come from frame 0 when N agrees, else the defaults
    let mut w = GsdWriter::append(&path).expect("append");
    w.write_chunks(&[
        Chunk::new("configuration/step", &[99u64], 1),
        Chunk::new("particles/N", &[5u32], 1),
    ])
    .expect("sparse");
    w.write_chunks(&[
        Chunk::new("configuration/step", &[100u64], 1),
        Chunk::new("particles/N", &[2u32], 1),
    ])
    .expect("sparse");
    drop(w);
    let mut r = GsdReader::open(&path).expect("open");
    let sparse = r.read_frame(5).expect("sparse");
    let f0 = frame3(0, 5);
    assert_eq!(sparse.step, 99);
    assert_eq!(
        (sparse.position.clone(), sparse.cell, sparse.types.clone()),
        (f0.position, f0.cell, f0.types)
    );
    let other_n = r.read_frame(6).expect("other n");
    assert_eq!(other_n.position, vec![[0.0; 3]; 2]);
    assert_eq!(other_n.body, vec![-1; 2]);
    assert!(r.read_frame(7).is_err());
    // a frame that breaks the schema is refused before anything is written
    let mut w = GsdWriter::append(&path).expect("append");
    let mut bad = frame3(8, 3);
    bad.typeid[1] = 5;
    assert!(w.write_frame(&bad).is_err());
    let mut bad = frame3(8, 3);
    bad.velocity.pop();
    assert!(w.write_frame(&bad).is_err());
    assert_eq!(w.n_frames(), 7);
    // a frame refused after a new name was seen (a later chunk repeats a name) leaves no trace
    // of that name: the next frame's new names are in the file, and it reads back
    let refused = [
        Chunk::new("log/seen_in_a_refused_frame", &[1.0f64], 1),
        Chunk::new("log/twice", &[1.0f64], 1),
        Chunk::new("log/twice", &[2.0f64], 1),
    ];
    assert!(w.write_chunks(&refused).is_err());
    w.write_chunks(&[
        Chunk::new("configuration/step", &[101u64], 1),
        Chunk::new("particles/N", &[2u32], 1),
        Chunk::new("log/after", &[3.5f64], 1),
    ])
    .expect("the next frame");
    drop(w);
    let mut r = GsdReader::open(&path).expect("open");
    assert_eq!(r.n_frames(), 8);
    assert!(
        !r.chunk_names()
            .iter()
            .any(|n| n == "log/seen_in_a_refused_frame")
    );
    let after = r.read_frame(7).expect("frame");
    assert_eq!(after.step, 101);
    assert_eq!(after.log_value("after").expect("log").values, [3.5]);
    std::fs::remove_dir_all(&dir).expect("clean");
}

#[test]
fn a_run_killed_while_writing_a_frame_leaves_the_earlier_frames() {
    let dir = scratch("killed");
    let path = dir.join("t.gsd");
    let mut w = GsdWriter::create(&path, "test").expect("create");
    for s in 0..3 {
        w.write_frame(&frame3(s, 40)).expect("write");
    }
    let before = std::fs::read(&path).expect("read");
    w.write_frame(&frame3(3, 40)).expect("write");
    drop(w);
    let after = std::fs::read(&path).expect("read");
    // killed after k bytes of the fourth frame's data: the index does not list it yet
    for k in [0, 1, 100, 700, after.len() - before.len() - 1] {
        let mut cut = before.clone();
        cut.extend_from_slice(&after[before.len()..before.len() + k]);
        let killed = dir.join(format!("killed-{k}.gsd"));
        std::fs::write(&killed, &cut).expect("write");
        let mut r = GsdReader::open(&killed).expect("a killed run's file opens");
        assert_eq!(r.n_frames(), 3, "k = {k}");
        assert_eq!(r.read_frame(2).expect("frame"), frame3(2, 40));
    }
    std::fs::remove_dir_all(&dir).expect("clean");
}

#[test]
fn bad_files_get_named_errors() {
    let dir = scratch("bad");
    let path = dir.join("t.gsd");
    let mut w = GsdWriter::create(&path, "test").expect("create");
    for s in 0..2 {
        w.write_frame(&frame3(s, 30)).expect("write");
    }
    drop(w);
    let good = std::fs::read(&path).expect("read");
    let open = |bytes: &[u8], name: &str| {
        let p = dir.join(name);
        std::fs::write(&p, bytes).expect("write");
        GsdReader::open(&p).map(|r| r.n_frames())
    };
    let kind = |r: dpd_core::Result<u64>| match r {
        Ok(_) => "ok",
        Err(DpdError::Truncated { .. }) => "truncated",
        Err(DpdError::WrongMagic { .. }) => "wrong magic",
        Err(DpdError::NewerVersion { .. }) => "newer version",
        Err(DpdError::MalformedSection { .. }) => "malformed",
        Err(_) => "other",
    };
    assert_eq!(open(&good, "good.gsd").expect("good"), 2);
    // cut anywhere: the header, the index, the name list or a chunk ends too soon
    for len in (0..good.len()).step_by(37) {
        assert_eq!(
            kind(open(&good[..len], "cut.gsd")),
            "truncated",
            "cut at {len}"
        );
    }
    let mut bad = good.clone();
    bad[0] ^= 1;
    assert_eq!(kind(open(&bad, "magic.gsd")), "wrong magic");
    assert_eq!(
        kind(open(b"not a trajectory at all", "text.gsd")),
        "wrong magic"
    );
    // a checkpoint is not a trajectory
    let ckpt = dpd_core::io::Checkpoint::new::<D2>()
        .to_bytes()
        .expect("bytes");
    assert_eq!(kind(open(&ckpt, "ckpt.gsd")), "wrong magic");
    let mut newer = good.clone();
    newer[44..48].copy_from_slice(&(3u32 << 16).to_le_bytes());
    match open(&newer, "newer.gsd") {
        Err(DpdError::NewerVersion {
            found, supported, ..
        }) => {
            assert_eq!((found.as_str(), supported.as_str()), ("3.0", "2.1"))
        }
        other => panic!("{other:?}"),
    }
    // an index entry of an unknown type, or naming no name
    let mut bad = good.clone();
    bad[256 + 30] = 42;
    assert_eq!(kind(open(&bad, "type.gsd")), "malformed");
    let mut bad = good.clone();
    bad[256 + 28..256 + 30].copy_from_slice(&999u16.to_le_bytes());
    assert_eq!(kind(open(&bad, "id.gsd")), "malformed");
    // no byte changed anywhere makes the reader panic
    for at in (0..good.len()).step_by(7) {
        let mut bad = good.clone();
        bad[at] = bad[at].wrapping_add(0x81);
        let p = dir.join("flip.gsd");
        std::fs::write(&p, &bad).expect("write");
        if let Ok(mut r) = GsdReader::open(&p) {
            for f in 0..r.n_frames().min(3) {
                let _ = r.read_frame(f);
            }
        }
    }
    std::fs::remove_dir_all(&dir).expect("clean");
}
