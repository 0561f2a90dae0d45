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

use clap::Parser;
use common::figures::{self as fig, SuspensionArgs};
use common::{List, fail, fraction_list, progress, write_json};
use dpd_core::bodies::BodyModel;

/// Paper Fig. 5: kBT error of a sheared suspension against its area fraction.
#[derive(Parser, Debug)]
#[command(about, allow_negative_numbers = true, after_help = common::SWEEP_FILES)]
struct Cli {
    #[command(flatten)]
    suspension: SuspensionArgs,
    /// spring | spring-newton-euler | frozen (default: all three).
    #[arg(long)]
    model: Option<BodyModel>,
    /// Area fractions (exclusion radius), each in [0, 1).
    #[arg(long, default_value = "0,0.05,0.1,0.2,0.3,0.4", value_parser = fraction_list)]
    phis: List,
}

fn main() {
    let cli: Cli = common::parse();
    // under mpirun (feature `mpi`) the runs are shared out over the ranks (`dpd_core::study::farm`)
    #[cfg(feature = "mpi")]
    let _job = common::mpi::launched();
    let a = &cli.suspension;
    let s = a.suspensions();
    let models: Vec<BodyModel> = match cli.model {
        Some(m) => vec![m],
        None => BodyModel::ALL.to_vec(),
    };
    let phis = &cli.phis.0;
    // the colloid counts are checked before anything runs (a given r_eff)
    if let Some(r) = a.given_radius(0) {
        for &phi in phis {
            SuspensionArgs::check_colloids(&s, phi, r);
        }
    }
    let out = a;
    progress::start(
        s.temperature_steps(&models, phis) + a.rdf_cost(1),
        out.quiet,
    );
    progress::expect_runs(
        dpd_core::study::temperature_runs(&models, phis) + u64::from(a.r_eff.is_none()),
    );
    let r_eff = a.exclusion_radius(&s, 0, 1.0);
    progress::println(&format!(
        "r_eff = {r_eff:.2} at kBT = 1 ({}); {} steps per run",
        a.r_eff_source(),
        s.steps
    ));
    let rows = fig::temperature_study(&s, 1.0, r_eff, &models, phis);
    progress::finish();
    if !common::is_root() {
        return;
    }
    println!("{}", fig::temperature_markdown(&rows));
    if let Some(dir) = &out.out {
        let caption = format!("{} steps per run", s.steps);
        fig::temperature_write(dir, &rows, &caption).unwrap_or_else(|e| fail(&e));
    }
    if let Some(path) = &out.json {
        write_json(path, &fig::temperature_json(&rows));
    }
}
