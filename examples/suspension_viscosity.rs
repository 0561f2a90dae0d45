//! Paper Fig. 6: relative viscosity `eta(phi) / eta(0)` of a sheared suspension (box 10 x 10,
//! dt = 0.01, the paper's fluid and colloids) for kBT = 1 and 0.5, with
//! `eta = -<P_xy> / shear_rate` from the full virial (pairs plus the tether or constraint
//! virial of the bodies) and error bars from block averages of both viscosities.
//!
//! `phi` is given two ways: from the exclusion radius `r_eff` (measured by a single-colloid RDF
//! run unless `--r-eff`), and from the hydrodynamic radius `r_h` fitted to the dilute Einstein
//! slope `eta_r = 1 + 2 phi_h` on the runs with `phi_ex <= --dilute-max`.
//!
//! "Zero shear": run at two or more `--rates`; where `eta_r` agrees within its error bars
//! between them the suspension is Newtonian there and the value stands for zero shear.
//!
//! ```text
//! cargo run --release --example suspension_viscosity -- --help
//! cargo run --release --example suspension_viscosity -- --rates 0.05,0.1 --steps 300000 --out target/fig6
//! ```

mod common;

use common::colloid::Model;
use common::suspension::{suspension_flags, Study};
use common::{fail, flag, parse_list, progress, viscosity, write_json_rows, Flags};

fn main() {
    let mut spec = suspension_flags("50000");
    spec.push(flag(
        "model",
        "spring",
        "spring | spring-newton-euler | frozen",
    ));
    spec.push(flag(
        "phis",
        "0,0.05,0.1,0.2,0.3,0.4",
        "area fractions (exclusion radius)",
    ));
    spec.push(flag("kbts", "1,0.5", "temperatures"));
    spec.push(flag(
        "rates",
        "0.05,0.1",
        "shear rates (two or more: the zero-shear check)",
    ));
    spec.push(flag(
        "dilute-max",
        "0.12",
        "largest phi_ex in the Einstein fit for r_h (the runs at phi 0.05 and 0.1)",
    ));
    let f = Flags::parse(
        "Paper Fig. 6: relative viscosity of a sheared suspension, phi from the exclusion and the hydrodynamic radius.",
        &spec,
    );
    let s = Study::from_flags(&f);
    let model = Model::parse(&f.get::<String>("model"));
    let kbts = parse_list(&f.get::<String>("kbts"), "kbts");
    let rates = parse_list(&f.get::<String>("rates"), "rates");
    let phis = parse_list(&f.get::<String>("phis"), "phis");
    if rates.contains(&0.0) {
        fail("--rates must be non-zero");
    }
    progress::start(viscosity::cost(&s, &kbts, &rates, &phis), f.on("quiet"));
    let r_eff: Vec<f64> = kbts
        .iter()
        .enumerate()
        .map(|(k, &t)| s.exclusion_radius(k, t))
        .collect();
    progress::println(&format!(
        "r_eff = {r_eff:?} at kBT = {kbts:?} ({}); {} steps per run",
        s.r_eff_source(),
        s.steps
    ));
    let points = viscosity::study(&s, model, &kbts, &rates, &phis, &r_eff)
        .unwrap_or_else(|e| fail(&e.to_string()));
    progress::finish();
    let (rel, radii) = viscosity::relative(&points, s.area(), f.get("dilute-max"));
    println!("{}", viscosity::markdown(&rel, &radii));
    println!("{}", viscosity::rate_check(&rel));
    if let Some(dir) = f.opt("out") {
        let caption = format!("{}, {} steps per run", model.name(), s.steps);
        viscosity::write(&dir, &rel, &caption).unwrap_or_else(|e| fail(&e));
    }
    if let Some(path) = f.opt("json") {
        write_json_rows(&path, &viscosity::json_rows(&rel));
    }
}
