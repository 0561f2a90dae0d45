//! Extended XYZ: frames parsed back exactly, the sheared box as its triclinic cell, 2D cells,
//! and named errors for malformed text.

use crate::common::paper_force;
use dpd_core::io::frames::placed_by_id;
use dpd_core::io::{Cell, Labels, XyzWriter, parse_xyz, read_xyz};
use dpd_core::prelude::*;
use glam::DVec3;

fn scratch(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("dpd-io-xyz-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("dir");
    dir
}

#[test]
fn a_sheared_2d_run_reads_back_bit_for_bit_in_its_tilted_cell() {
    let dir = scratch("shear");
    let path = dir.join("shear.xyz");
    let (l, rate) = (8.0, 0.37);
    let b = LeesEdwards::<D2>::steady(l, rate).expect("box");
    let mut p = Particles::random_fluid(&b, 256, 1.0, 1.0, 9).expect("particles");
    p.add_streaming_velocity(&b);
    let mut labels = Labels::uniform(&["solvent", "tracer"], p.len()).expect("labels");
    labels.set(7, 1, 3).expect("label");
    let mut sim = SimulationBuilder::new(b, p, paper_force(1.0))
        .dt(0.01)
        .seed(4)
        .build()
        .expect("sim");
    let w = sim.add(XyzWriter::<D2>::create(&path, labels, 25).expect("create"));
    sim.run(150).expect("run");
    let w = sim.remove(w).expect("writer");
    assert_eq!(w.n_frames(), 6);
    drop(w);
    let frames = read_xyz(&path).expect("parse");
    assert_eq!(frames.len(), 6);
    let f = &frames[5];
    let cell = Cell::of::<D2, _>(sim.boundary());
    assert!(cell.offset.abs() > 0.1, "offset {}", cell.offset);
    assert_eq!(f.n, 256);
    assert_eq!(f.lattice, cell.vectors());
    assert_eq!(f.lattice[1], [cell.offset, l, 0.0]);
    assert_eq!(f.lattice[2], [0.0, 0.0, 1.0]);
    assert_eq!(f.pbc, [true, true, false]);
    assert_eq!(f.info["Step"], "150");
    assert_eq!(f.info["Time"].parse::<f64>().expect("time"), sim.time());
    // positions and velocities by id, to the last bit
    let pos = f.vectors("pos").expect("pos");
    assert_eq!(pos, placed_by_id(sim.particles(), sim.boundary(), 0.0));
    let vel = f.vectors("velo").expect("velo");
    for (k, &id) in sim.particles().ids().iter().enumerate() {
        let v = sim.particles().velocities()[k];
        assert_eq!(vel[id as usize], [v.x, v.y, 0.0]);
        // inside the cell from the origin, an image of the engine's position along x
        let [x, y, z] = pos[id as usize];
        let r = sim.particles().positions()[k];
        let s = x - cell.tilt_xy() * y;
        assert!((0.0..l).contains(&s), "x - xy y = {s}");
        assert_eq!((y, z), (r.y, 0.0));
        let k_lx = (r.x - x) / l;
        assert!((k_lx - k_lx.round()).abs() < 1e-12);
    }
    let ids = &f.column("id").expect("id").numbers;
    assert_eq!(ids, &(0..256).map(f64::from).collect::<Vec<_>>());
    let species = &f.column("species").expect("species").strings;
    assert_eq!(species[7], "tracer");
    assert_eq!(species.iter().filter(|s| *s == "solvent").count(), 255);
    let body = &f.column("body").expect("body").numbers;
    assert_eq!((body[7], body[8]), (3.0, -1.0));
    std::fs::remove_dir_all(&dir).expect("clean");
}

#[test]
fn a_3d_box_has_its_three_vectors_and_full_periodicity() {
    let b = Periodic::<D3>::new(DVec3::new(4.0, 5.0, 6.0)).expect("box");
    let p = Particles::random_fluid(&b, 30, 1.0, 1.0, 2).expect("particles");
    let dir = scratch("3d");
    let path = dir.join("t.xyz");
    let mut w = XyzWriter::<D3>::create(&path, Labels::uniform(&["A"], 30).expect("labels"), 1)
        .expect("create");
    w.write_frame(0, 0.0, &p, &b).expect("write");
    w.write_frame(1, 0.5, &p, &b).expect("write");
    drop(w);
    let frames = read_xyz(&path).expect("parse");
    assert_eq!(frames.len(), 2);
    assert_eq!(
        frames[1].lattice,
        [[4.0, 0.0, 0.0], [0.0, 5.0, 0.0], [0.0, 0.0, 6.0]]
    );
    assert_eq!(frames[1].pbc, [true; 3]);
    let pos = frames[1].vectors("pos").expect("pos");
    for (k, &id) in p.ids().iter().enumerate() {
        let r = p.positions()[k];
        assert_eq!(pos[id as usize], [r.x, r.y, r.z]);
    }
    // a particle count other than the labels' is refused
    let mut w =
        XyzWriter::<D3>::create(dir.join("u.xyz"), Labels::uniform(&["A"], 3).expect("l"), 1)
            .expect("create");
    assert!(matches!(
        w.write_frame(0, 0.0, &p, &b),
        Err(DpdError::LengthMismatch { .. })
    ));
    std::fs::remove_dir_all(&dir).expect("clean");
}

#[test]
fn malformed_text_is_a_named_error() {
    let good = "2\nLattice=\"1 0 0 0 1 0 0 0 1\" Properties=species:S:1:pos:R:3 pbc=\"T T F\"\nA 0 0 0\nB 0.5 0.5 0\n";
    let f = parse_xyz(good, "good").expect("good");
    assert_eq!(f[0].n, 2);
    let bad = |text: &str, what: &str| match parse_xyz(text, "bad.xyz") {
        Err(DpdError::MalformedSection {
            path,
            section,
            reason,
        }) => {
            assert_eq!(path, "bad.xyz");
            assert!(section.starts_with("frame 0, line"), "{section}");
            assert!(reason.contains(what), "{reason}");
        }
        other => panic!("{what}: {other:?}"),
    };
    bad("two\n\n", "not a particle count");
    bad(
        "3\nProperties=species:S:1:pos:R:3\nA 0 0 0\n",
        "ends after 1 of 3",
    );
    bad("1\nLattice=\"1 0 0\"\nA 0 0 0\n", "not 9");
    bad(
        "1\nLattice=\"1 0 0 0 1 0 0 0 x\"\nA 0 0 0\n",
        "nine numbers",
    );
    bad("1\nProperties=species:S:1:pos:R:3\nA 0 0\n", "fields");
    bad(
        "1\nProperties=species:S:1:pos:R:3\nA 0 0 zero\n",
        "not a number",
    );
    bad("1\npbc=\"T T\"\nA 0 0 0\n", "three flags");
    bad("1\nLattice=\"1 0 0 0 1 0 0 0 1\n", "unterminated quote");
    bad(
        "1\nProperties=species:S:1:pos:Q:3\nA 0 0 0\n",
        "property type",
    );
    assert!(matches!(
        read_xyz("/no/such/file.xyz"),
        Err(DpdError::Io { .. })
    ));
}
