//! Paper Fig. 5: the temperature of a sheared suspension (box 10 x 10, kBT = 1, Lees-Edwards
//! image speed U = 0.5, shear rate 0.05, dt = 0.01, the paper's fluid and colloids) against the
//! area fraction `phi = N_c pi r_eff^2 / A`, for the spring colloid with both site policies and
//! the frozen colloid: percentage error of the domain kBT (peculiar velocities, relative to the
//! streaming profile), and separately of the solvent and of the constituents (each group over
//! its share of the degrees of freedom, `kinetic_temperature_where`, so that all three read kBT
//! at equilibrium and at phi = 0 the solvent is the domain to the last digit).
//!
//! `r_eff` is the exclusion radius of the balanced spring colloid at kBT = 1, measured by a
//! single-colloid RDF run first (`--rdf-steps`), unless `--r-eff` gives it.
//!
//! ```text
//! cargo run --release --example shear_temperature -- --help
//! cargo run --release --example shear_temperature -- --model frozen --steps 300000 --out target/fig5
//! ```

mod common;

use common::colloid::Model;
use common::suspension::{suspension_flags, Study};
use common::{fail, flag, parse_list, progress, temperature, write_json_rows, Flags};

fn main() {
    let mut spec = suspension_flags("50000");
    spec.push(flag(
        "model",
        "",
        "spring | spring-newton-euler | frozen (default: all three)",
    ));
    spec.push(flag("phis", "0,0.05,0.1,0.2,0.3,0.4", "area fractions"));
    let f = Flags::parse(
        "Paper Fig. 5: kBT error of a sheared suspension against its area fraction.",
        &spec,
    );
    let s = Study::from_flags(&f);
    let models: Vec<Model> = match f.opt("model") {
        Some(m) => vec![Model::parse(&m)],
        None => ["spring", "spring-newton-euler", "frozen"]
            .map(Model::parse)
            .to_vec(),
    };
    let phis = parse_list(&f.get::<String>("phis"), "phis");
    progress::start(
        temperature::cost(&s, &models, &phis) + s.rdf_cost(),
        f.on("quiet"),
    );
    let r_eff = s.exclusion_radius(0, 1.0);
    progress::println(&format!(
        "r_eff = {r_eff:.2} at kBT = 1 ({}); {} steps per run",
        s.r_eff_source(),
        s.steps
    ));
    let rows =
        temperature::study(&s, 1.0, r_eff, &models, &phis).unwrap_or_else(|e| fail(&e.to_string()));
    progress::finish();
    println!("{}", temperature::markdown(&rows));
    if let Some(dir) = f.opt("out") {
        let caption = format!("{} steps per run", s.steps);
        temperature::write(&dir, &rows, &caption).unwrap_or_else(|e| fail(&e));
    }
    if let Some(path) = f.opt("json") {
        write_json_rows(&path, &temperature::json_rows(&rows));
    }
}
