//! Paper Fig. 4: the radial distribution of the solvent around itself and around one colloid,
//! for kBT = 1 and 0.5, and the colloid's exclusion radius (the smallest q with
//! g(q) >= 0.01, `EXCLUSION_THRESHOLD`; the paper reads 0.4 at kBT = 1 and 0.5 at kBT = 0.5).
//!
//! Without `--kbt` both temperatures run; the paper's length is `--steps 300000`.
//!
//! ```text
//! cargo run --release --example colloid_rdf -- --help
//! cargo run --release --example colloid_rdf -- --steps 300000 --out target/rdf
//! ```

mod common;

use clap::Parser;
use common::colloid::{ColloidArgs, from_args, rdf_csv, summary_json};
use common::{Json, non_negative, or_fail, progress, write_file, write_json};

/// Radial distribution of the solvent around one colloid (paper Fig. 4) and exclusion radii.
#[derive(Parser, Debug)]
#[command(about, allow_negative_numbers = true, after_help = common::SWEEP_FILES)]
struct Cli {
    #[command(flatten)]
    colloid: ColloidArgs,
    /// One temperature (default: both 1 and 0.5).
    #[arg(long, value_parser = non_negative)]
    kbt: Option<f64>,
    /// Production steps.
    #[arg(long, default_value_t = 100_000, value_parser = clap::value_parser!(u64).range(1..))]
    steps: u64,
    /// Directory for the rdf_kbt*.csv files.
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
    // one run per temperature: run k writes (and restarts from) its own files
    let plan = cli.files.sweep(10_000);
    let temperatures = match cli.kbt {
        Some(t) => vec![t],
        None => vec![1.0, 0.5],
    };
    // every value is checked before the first run starts
    let setups: Vec<_> = temperatures
        .iter()
        .map(|&kbt| from_args(&cli.colloid, kbt, cli.steps, true))
        .collect();
    let blocks = cli.colloid.sampling.blocks();
    let mut rows = Vec::new();
    for (k, s) in setups.into_iter().enumerate() {
        let kbt = s.kbt;
        let m = or_fail(s.run(&plan.for_run_continuing(k), &progress::events()));
        let sum = m.summary(blocks);
        let (ts, tc, td) = (sum.kbt_solvent, sum.kbt_constituents, sum.kbt_domain);
        let r = m.exclusion_radius;
        let shown = r.map_or("none (g(q) never reached 0.01)".to_string(), |r| {
            format!("{r:.2}")
        });
        println!(
            "kBT = {kbt}: exclusion radius {shown} (g >= 0.01), kBT solvent {ts}, constituents {tc}, domain {td}"
        );
        if let Some(dir) = &cli.out {
            write_file(dir, &format!("rdf_kbt{kbt}.csv"), &rdf_csv(&m));
        }
        let mut j = Json::new();
        j.num("kbt_target", kbt)
            .str("model", s.model.name())
            .int("steps", s.steps)
            .opt(
                "exclusion_radius",
                r,
                "g(q) never reached 0.01 (run longer)",
            );
        summary_json(&sum, &mut j);
        rows.push(j);
    }
    if let Some(path) = &cli.json {
        write_json(path, &rows);
    }
}
