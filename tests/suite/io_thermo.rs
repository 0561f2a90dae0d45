//! The thermo log: its columns are the run's quantities at the logged steps, each row is in
//! the file as soon as it is written, and bad column names are named errors.

use crate::common::{paper_force, standard_force};
use dpd_core::bodies::{SiteLayout, SitePolicy};
use dpd_core::io::{DEFAULT_THERMO_COLUMNS, THERMO_COLUMNS, ThermoLog};
use dpd_core::observe::{kinetic_temperature_where, pressure_tensor};
use dpd_core::prelude::*;
use glam::DVec3;

fn scratch(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("dpd-io-thermo-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("dir");
    dir
}

fn read_csv(path: &std::path::Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).expect("read");
    let mut lines = text.lines();
    let header = lines
        .next()
        .expect("header")
        .split(',')
        .map(String::from)
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(|v| v.parse().expect("number")).collect())
        .collect();
    (header, rows)
}

#[test]
fn the_default_columns_are_the_runs_quantities() {
    let dir = scratch("default");
    let path = dir.join("log.csv");
    let b = LeesEdwards::<D2>::steady(10.0, 0.1).expect("box");
    let layout = SiteLayout::square(0.25).expect("layout");
    let (mut p, bodies) = dpd_core::bodies::SuspensionSpec {
        density: 4.0,
        n_bodies: 6,
        layout: layout.clone(),
        min_distance: 2.0,
        stiffness: 3000.0,
        policy: SitePolicy::Balanced,
        kbt: 1.0,
        seed: 8,
        placement: dpd_core::bodies::Placement::Random,
        solvent_clearance: 0.0,
        excluded_volume: None,
    }
    .springs(&b)
    .expect("suspension");
    p.add_streaming_velocity(&b);
    let mut sim = SimulationBuilder::new(b, p, paper_force(1.0))
        .bodies(bodies)
        .dt(0.01)
        .seed(1)
        .build()
        .expect("sim");
    let log = sim.add(ThermoLog::create(&path, DEFAULT_THERMO_COLUMNS, 20).expect("create"));
    sim.run(200).expect("run");
    let log = sim.operation(&log).expect("log");
    let (header, rows) = read_csv(&path);
    assert_eq!(header, DEFAULT_THERMO_COLUMNS);
    assert_eq!(rows.len(), 10);
    assert_eq!(log.rows(), 10);
    for (k, r) in rows.iter().enumerate() {
        let step = 20.0 * (k + 1) as f64;
        assert_eq!((r[0], r[1]), (step, step * 0.01));
    }
    // the last row is the final state's, to the last bit (the last step was measured)
    let last = rows.last().expect("row");
    assert_eq!(log.last().expect("last"), last.as_slice());
    let (parts, bx) = (sim.particles(), sim.boundary());
    let t = pressure_tensor(parts, bx, sim.measured());
    assert_eq!(last[2], kinetic_temperature(parts, bx));
    assert_eq!(last[3], kinetic_temperature_where(parts, bx, |s| s == 0));
    assert_eq!(last[4], kinetic_temperature_where(parts, bx, |s| s != 0));
    assert_eq!(last[5], 0.5 * (t[0][0] + t[1][1]));
    assert_eq!(last[6], t[0][1]);
    assert_eq!(last[7], bx.image_offset());
    assert!(last[7] != 0.0);
    // solvent and constituents split the temperature over their shares of the degrees of
    // freedom (equal masses): (N_s - N_s / N) T_s + (N_c - N_c / N) T_c = (N - 1) T
    let n_c = 24.0;
    let n = parts.len() as f64;
    let n_s = n - n_c;
    for r in &rows {
        let split = (n_s - n_s / n) * r[3] + (n_c - n_c / n) * r[4];
        assert!(
            (split - (n - 1.0) * r[2]).abs() < 1e-9 * n,
            "{split} vs {}",
            (n - 1.0) * r[2]
        );
    }
    assert!(log.summary().starts_with("kbt "), "{}", log.summary());
    std::fs::remove_dir_all(&dir).expect("clean");
}

#[test]
fn every_column_in_3d_and_each_row_is_on_disk_at_once() {
    let dir = scratch("all");
    let path = dir.join("log.csv");
    let columns: Vec<&str> = THERMO_COLUMNS
        .iter()
        .map(|&c| {
            if c == "kbt_species_S" {
                "kbt_species_0"
            } else {
                c
            }
        })
        .collect();
    let b = LeesEdwards::<D3>::new(DVec3::splat(5.0), ShearProtocol::Steady { shear_rate: 0.2 })
        .expect("box");
    let p = Particles::random_fluid(&b, 375, 1.0, 1.0, 3).expect("particles");
    let mut sim = SimulationBuilder::new(b, p, standard_force(25.0))
        .dt(0.01)
        .seed(2)
        .build()
        .expect("sim");
    sim.add(ThermoLog::create(&path, &columns, 5).expect("create"));
    for k in 1..=4 {
        sim.run(5).expect("run");
        // the log is still open: the row is in the file already, as after a kill
        let (_, rows) = read_csv(&path);
        assert_eq!(rows.len(), k);
    }
    let (header, rows) = read_csv(&path);
    assert_eq!(header.len(), columns.len());
    let last = rows.last().expect("row");
    let col = |name: &str| last[columns.iter().position(|&c| c == name).expect(name)];
    let (parts, bx) = (sim.particles(), sim.boundary());
    let t = pressure_tensor(parts, bx, sim.measured());
    assert_eq!(col("p_zz"), t[2][2]);
    assert_eq!(col("p_yz"), t[1][2]);
    assert_eq!(col("kbt_species_0"), col("kbt_solvent"));
    assert_eq!(col("strain"), bx.strain());
    assert_eq!(col("potential_energy"), sim.measured().energy);
    assert_eq!(col("momentum_z"), parts.momentum().z);
    assert!(col("potential_energy") > 0.0);
    std::fs::remove_dir_all(&dir).expect("clean");
}

#[test]
fn bad_columns_and_mismatched_logs_are_named_errors() {
    let dir = scratch("bad");
    let path = dir.join("log.csv");
    let name = |r: dpd_core::Result<ThermoLog>| match r {
        Err(DpdError::InvalidParameter { value, reason, .. }) => (value, reason),
        other => panic!("{other:?}"),
    };
    let (v, reason) = name(ThermoLog::create(&path, &["step", "temprature"], 1));
    assert_eq!(v, "temprature");
    assert!(reason.contains("kbt_solvent"), "{reason}");
    assert_eq!(
        name(ThermoLog::create(&path, &["kbt", "kbt"], 1)).1,
        "named twice"
    );
    assert!(ThermoLog::create(&path, &["p_yx"], 1).is_err());
    assert!(ThermoLog::create(&path, &[], 1).is_err());
    // a z column in 2D fails at the first row
    let (b, p) = crate::common::fluid::<D2>(5.0, 3.0, 1.0, 1);
    let mut sim = SimulationBuilder::new(b, p, paper_force(1.0))
        .build()
        .expect("sim");
    let log = sim.add(ThermoLog::create(&path, &["step", "p_zz"], 1).expect("create"));
    match sim.run(1) {
        Err(DpdError::InvalidParameter { value, .. }) => assert_eq!(value, "p_zz"),
        other => panic!("{other:?}"),
    }
    sim.remove(log).expect("remove");
    // appending needs the same columns; then rows continue
    let log = sim.add(ThermoLog::create(&path, &["step", "kbt"], 1).expect("create"));
    sim.run(2).expect("run");
    drop(sim.remove(log).expect("remove"));
    assert!(matches!(
        ThermoLog::append(&path, &["step", "pressure"], 1),
        Err(DpdError::Incompatible { .. })
    ));
    sim.add(ThermoLog::append(&path, &["step", "kbt"], 1).expect("append"));
    sim.run(2).expect("run");
    let (_, rows) = read_csv(&path);
    let steps: Vec<f64> = rows.iter().map(|r| r[0]).collect();
    assert_eq!(steps, [2.0, 3.0, 4.0, 5.0]);
    std::fs::remove_dir_all(&dir).expect("clean");
}
