//! Paper Fig. 6: relative viscosity `eta(phi) / eta(0)` of a sheared suspension (box 10 x 10,
//! dt = 0.01, the paper's fluid and colloids) for kBT = 1 and 0.5, with
//! `eta = -<P_xy> / shear_rate` from the full virial (pairs plus the tether or constraint
//! virial of the bodies) and error bars from block averages of both viscosities
//! (`dpd_core::rheology`).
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

use clap::Parser;
use common::figures::{self as fig, SuspensionArgs};
use common::{List, write_json};
use common::{fail, fraction_list, nonzero_list, or_fail, positive, positive_list, progress};
use dpd_core::bodies::BodyModel;

/// Paper Fig. 6: relative viscosity of a sheared suspension, phi from the exclusion and the
/// hydrodynamic radius.
#[derive(Parser, Debug)]
#[command(about, allow_negative_numbers = true, after_help = common::SWEEP_FILES)]
struct Cli {
    #[command(flatten)]
    suspension: SuspensionArgs,
    /// spring | spring-newton-euler | frozen.
    #[arg(long, default_value = "spring")]
    model: BodyModel,
    /// Area fractions (exclusion radius), each in [0, 1).
    #[arg(long, default_value = "0,0.05,0.1,0.2,0.3,0.4", value_parser = fraction_list)]
    phis: List,
    /// Temperatures.
    #[arg(long, default_value = "1,0.5", value_parser = positive_list)]
    kbts: List,
    /// Shear rates, non-zero (two or more: the zero-shear check).
    #[arg(long, default_value = "0.05,0.1", value_parser = nonzero_list)]
    rates: List,
    /// Largest phi_ex in the Einstein fit for r_h (the runs at phi 0.05 and 0.1).
    #[arg(long = "dilute-max", default_value_t = 0.12, value_parser = positive)]
    dilute_max: f64,
}

fn main() {
    let cli: Cli = common::parse();
    // under mpirun (feature `mpi`) the runs are shared out over the ranks (`dpd_core::study::farm`)
    #[cfg(feature = "mpi")]
    let _job = common::mpi::launched();
    let a = &cli.suspension;
    let s = a.suspensions();
    let (kbts, rates, phis) = (&cli.kbts.0, &cli.rates.0, &cli.phis.0);
    // the colloid counts are checked before anything runs (given radii)
    for r in (0..kbts.len()).filter_map(|k| a.given_radius(k)) {
        for &phi in phis {
            SuspensionArgs::check_colloids(&s, phi, r);
        }
    }
    let out = a;
    let steps = s.viscosity_steps(kbts, rates, phis) + a.rdf_cost(kbts.len());
    progress::start(steps, out.quiet);
    let rdf_runs = if a.r_eff.is_none() { kbts.len() } else { 0 };
    progress::expect_runs(dpd_core::study::viscosity_runs(kbts, rates, phis) + rdf_runs as u64);
    let r_eff: Vec<f64> = kbts
        .iter()
        .enumerate()
        .map(|(k, &t)| a.exclusion_radius(&s, k, t))
        .collect();
    progress::println(&format!(
        "r_eff = {r_eff:?} at kBT = {kbts:?} ({}); {} steps per run",
        a.r_eff_source(),
        s.steps
    ));
    let points = fig::viscosity_study(&s, cli.model, kbts, rates, phis, &r_eff);
    progress::finish();
    if !common::is_root() {
        return;
    }
    let (rel, radii) = or_fail(dpd_core::study::relative(&points, s.area(), cli.dilute_max));
    println!("{}", fig::viscosity_markdown(&rel, &radii));
    println!("{}", fig::rate_check(&rel));
    if let Some(dir) = &out.out {
        let caption = format!("{}, {} steps per run", cli.model.name(), s.steps);
        fig::viscosity_write(dir, &rel, &caption).unwrap_or_else(|e| fail(&e));
    }
    if let Some(path) = &out.json {
        write_json(path, &fig::viscosity_json(&rel));
    }
}
