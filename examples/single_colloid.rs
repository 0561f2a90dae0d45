//! One colloid in the paper's fluid (paper Fig. 3): spring forces on a constituent and on the
//! whole body, and the temperatures of the solvent, the constituents and the domain.
//!
//! ```text
//! cargo run --release --example single_colloid -- --help
//! cargo run --release --example single_colloid -- --model spring-newton-euler --kbt 0.5
//! ```

mod common;

use clap::Parser;
use common::colloid::{ColloidArgs, from_args, spring_csv, summary_json};
use common::{Json, non_negative, or_fail, progress, write_file};

/// One colloid in the paper's DPD fluid (Fig. 3): spring forces and temperatures.
#[derive(Parser, Debug)]
#[command(about, allow_negative_numbers = true)]
struct Cli {
    #[command(flatten)]
    colloid: ColloidArgs,
    /// Temperature; gamma = sigma^2 / (2 kBT) with sigma = 3.
    #[arg(long, default_value_t = 1.0, value_parser = non_negative)]
    kbt: f64,
    /// Production steps.
    #[arg(long, default_value_t = 20_000, value_parser = clap::value_parser!(u64).range(1..))]
    steps: u64,
    /// Directory for spring_forces.csv.
    #[arg(long, value_name = "DIR")]
    out: Option<String>,
    /// Write the results as JSON to this path.
    #[arg(long, value_name = "PATH")]
    json: Option<String>,
    #[command(flatten)]
    files: common::RunFiles,
}

fn main() {
    let cli: Cli = common::parse();
    let plan = cli.files.plan();
    let s = from_args(&cli.colloid, cli.kbt, cli.steps, false);
    let m = or_fail(s.run(&plan, &progress::events()));
    let sum = m.summary(cli.colloid.sampling.blocks());
    let (ts, tc, td) = (sum.kbt_solvent, sum.kbt_constituents, sum.kbt_domain);
    let ([fx_mean, fy_mean], [fx_rms, fy_rms]) = (sum.spring_mean, sum.spring_rms);
    let [sx_rms, sy_rms] = sum.sum_rms;
    let model = match s.model {
        dpd_core::bodies::BodyModel::Spring(p) => format!("Spring({p:?})"),
        dpd_core::bodies::BodyModel::Frozen => "Frozen".into(),
    };
    println!(
        "One colloid ({model}), {}D box {}, kBT = {}, dt = {}, H = {}, {} steps",
        s.dim, s.box_length, s.kbt, s.dt, s.stiffness, s.steps
    );
    println!("  kBT solvent      = {ts}");
    println!("  kBT constituents = {tc}");
    println!("  kBT domain       = {td}");
    if !m.spring.is_empty() {
        println!(
            "  spring force on constituent 0: mean ({fx_mean:.3}, {fy_mean:.3}), rms ({fx_rms:.3}, {fy_rms:.3})"
        );
        println!("  sum over the body: rms ({sx_rms:.3e}, {sy_rms:.3e})");
    }
    if let Some(dir) = &cli.out {
        write_file(dir, "spring_forces.csv", &spring_csv(&m, 1));
    }
    if let Some(path) = &cli.json {
        let mut j = Json::new();
        j.str("model", s.model.name())
            .num("kbt_target", s.kbt)
            .num("dt", s.dt)
            .int("steps", s.steps);
        summary_json(&sum, &mut j);
        j.write(path);
    }
}
