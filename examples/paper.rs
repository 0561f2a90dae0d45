//! The paper's figures in one command: Figs. 3 and 4 (one colloid: spring forces; radial
//! distributions and exclusion radii at kBT = 1 and 0.5), Fig. 5 (kBT error of a sheared
//! suspension against its area fraction, spring colloid with both site policies and the frozen
//! colloid) and Fig. 6 (relative viscosity at kBT = 1 and 0.5, phi from the exclusion and from
//! the hydrodynamic radius, with the Einstein, Krieger-Dougherty and Quemada curves).
//!
//! Writes under `--out` (default `target/paper`) a CSV and an SVG per figure and `summary.md`,
//! every headline number next to the paper's. The default lengths finish in a few minutes;
//! `--full` runs the paper's 300,000 steps per run. The exclusion radii measured for Fig. 4
//! define phi in Figs. 5 and 6.
//!
//! ```text
//! cargo run --release --example paper
//! cargo run --release --example paper -- --full --out docs
//! ```

mod common;

use clap::Parser;
use common::colloid::{self, Setup, Summary};
use common::figures::{self as fig, Study};
use common::plot::{write_svg, Mark, Panel, Series};
use common::{fail, nonzero_list, positive, progress, write_file, Json, List, ThreadsArg};
use dpd_core::compose::{BodyModel, LayoutKind};
use std::fmt::Write as _;

/// The paper's Figs. 3-6 in one command: CSV + SVG per figure and summary.md.
#[derive(Parser, Debug)]
#[command(about, allow_negative_numbers = true)]
struct Cli {
    /// The paper's lengths: 300,000 steps per run (`--full`, or `--full true|false`).
    #[arg(long, num_args = 0..=1, default_missing_value = "true", default_value = "false",
          value_parser = clap::builder::BoolishValueParser::new())]
    full: bool,
    /// Production steps of every run (overrides the defaults; samples every 10 steps, at
    /// least as many samples as blocks).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    steps: Option<u64>,
    /// Seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Output directory.
    #[arg(long, default_value = "target/paper", value_name = "DIR")]
    out: String,
    /// Also write every figure's rows as one JSON object.
    #[arg(long, value_name = "PATH")]
    json: Option<String>,
    /// Colloid model of Fig. 6: spring | spring-newton-euler | frozen.
    #[arg(long, default_value = "spring")]
    model: BodyModel,
    /// Shear rates of Fig. 6 (the spread between them is the zero-shear check).
    #[arg(long, default_value = "0.05,0.1", value_parser = nonzero_list)]
    rates: List,
    /// Largest phi_ex in the Einstein fit for r_h (the runs at phi 0.05 and 0.1).
    #[arg(long = "dilute-max", default_value_t = 0.12, value_parser = positive)]
    dilute_max: f64,
    /// Blocks for the standard errors (at least 2).
    #[arg(long, default_value_t = 20, value_parser = clap::value_parser!(u64).range(2..))]
    blocks: u64,
    /// No progress bar (`--quiet`, or `--quiet true|false`).
    #[arg(long, num_args = 0..=1, default_missing_value = "true", default_value = "false",
          value_parser = clap::builder::BoolishValueParser::new())]
    quiet: bool,
    #[command(flatten)]
    threads: ThreadsArg,
}

/// Steps per run of each figure.
#[derive(Clone, Copy, Debug)]
struct Lengths {
    fig3: u64,
    fig4: u64,
    fig5: u64,
    fig6: u64,
    equilibrate: u64,
}

const DEFAULT: Lengths = Lengths {
    fig3: 20_000,
    fig4: 100_000,
    fig5: 50_000,
    fig6: 100_000,
    equilibrate: 2_000,
};

const FULL: Lengths = Lengths {
    fig3: 300_000,
    fig4: 300_000,
    fig5: 300_000,
    fig6: 300_000,
    equilibrate: 5_000,
};

const PHIS: [f64; 6] = [0.0, 0.05, 0.1, 0.2, 0.3, 0.4];
const KBTS: [f64; 2] = [1.0, 0.5];
/// The paper's exclusion radii (read from its Fig. 4).
const PAPER_R_EX: [f64; 2] = [0.4, 0.5];

fn one_colloid(
    kbt: f64,
    steps: u64,
    lengths: Lengths,
    seed: u64,
    rdf: bool,
    threads: Option<usize>,
) -> colloid::Measured {
    let mut s = Setup::paper(kbt, steps, seed, BodyModel::default(), rdf);
    s.equilibrate = lengths.equilibrate;
    s.threads = threads;
    colloid::run(s)
}

fn main() {
    let cli: Cli = common::parse();
    if let Some(st) = cli.steps {
        if st / 10 < cli.blocks {
            fail(&format!(
                "--steps {st}: gives {} samples (every 10 steps), fewer than the {} blocks of --blocks",
                st / 10,
                cli.blocks
            ));
        }
    }
    let mut len = if cli.full { FULL } else { DEFAULT };
    if let Some(s) = cli.steps {
        len = Lengths {
            fig3: s,
            fig4: s,
            fig5: s,
            fig6: s,
            equilibrate: len.equilibrate.min(s.max(100)),
        };
    }
    let seed = cli.seed;
    let blocks = cli.blocks as usize;
    let out = cli.out.clone();
    let model6 = cli.model;
    let rates = cli.rates.0.clone();
    let threads = cli.threads.get();
    let models5 = BodyModel::ALL;
    let study = |steps| Study {
        steps,
        equilibrate: len.equilibrate,
        seed,
        l: 10.0,
        stiffness: 3000.0,
        shape: LayoutKind::Paper,
        every: 10,
        blocks,
        r_eff: Vec::new(),
        rdf_steps: 0,
        threads,
    };
    let (s5, s6) = (study(len.fig5), study(len.fig6));
    let total = (len.fig3 + len.equilibrate)
        + 2 * (len.fig4 + len.equilibrate)
        + fig::temperature_cost(&s5, &models5, &PHIS)
        + fig::viscosity_cost(&s6, &KBTS, &rates, &PHIS);
    progress::start(total, cli.quiet);
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# The paper's figures, reproduced\n\nSteps per run: Fig. 3 {}, Fig. 4 {}, Fig. 5 {}, Fig. 6 {} (after {} of equilibration); dt = 0.01, box 10 x 10, the paper's fluid (a = 18.75, sigma = 3, s = 1/2, n = 4) and colloids (4 constituents on a square of side 0.25, H = 3000). Error bars: standard errors of {blocks} block means.\n",
        len.fig3, len.fig4, len.fig5, len.fig6, len.equilibrate
    );
    let mut json = Json::new();

    // Fig. 3
    progress::message("Fig. 3: one colloid, spring forces");
    let m3 = one_colloid(1.0, len.fig3, len, seed, false, threads);
    let sum3 = m3.summary(blocks);
    fig3(&out, &m3, &sum3);
    let _ = writeln!(
        md,
        "## Fig. 3: spring forces on one colloid (kBT = 1, no flow)\n\n![Fig. 3](fig3_spring_forces.svg)\n\n| quantity | measured | paper |\n|---|---|---|\n| spring force on a constituent, mean (x, y) | ({:.3}, {:.3}) | zero mean |\n| spring force on a constituent, rms (x, y) | ({:.2}, {:.2}) | shown, not quantified in the text |\n| sum of the spring forces over the body, rms (x, y) | ({:.1e}, {:.1e}) | very small |\n| kBT constituents / solvent / domain | {} / {} / {} | 1 |\n",
        sum3.spring_mean[0], sum3.spring_mean[1], sum3.spring_rms[0], sum3.spring_rms[1],
        sum3.sum_rms[0], sum3.sum_rms[1], sum3.kbt_constituents, sum3.kbt_solvent, sum3.kbt_domain
    );
    let mut j3 = Json::new();
    sum3.write_json(&mut j3);
    json.raw("fig3", j3.finish().trim_end());

    // Fig. 4
    let mut r_ex = Vec::new();
    let mut m4 = Vec::new();
    for &kbt in &KBTS {
        progress::message(&format!("Fig. 4: RDF at kBT = {kbt}"));
        let m = one_colloid(kbt, len.fig4, len, seed, true, threads);
        let r = m
            .exclusion_radius
            .unwrap_or_else(|| fail("Fig. 4: no exclusion radius (run too short?)"));
        progress::println(&format!("Fig. 4: exclusion radius {r:.2} at kBT = {kbt}"));
        write_file(&out, &format!("fig4_rdf_kbt{kbt}.csv"), &m.rdf_csv());
        r_ex.push(r);
        m4.push(m);
    }
    fig4(&out, &m4);
    let _ = writeln!(
        md,
        "## Fig. 4: radial distributions and exclusion radius (no flow)\n\n![Fig. 4](fig4_rdf.svg)\n\nExclusion radius: the smallest q with g(q) >= 0.01 (bins of 0.01, lower edge).\n\n| kBT | measured r_ex | paper |\n|---|---|---|\n| 1 | {:.2} | {} |\n| 0.5 | {:.2} | {} |\n\nThese radii define phi = N_c pi r_ex^2 / A in Figs. 5 and 6.\n",
        r_ex[0], PAPER_R_EX[0], r_ex[1], PAPER_R_EX[1]
    );
    json.raw(
        "fig4_exclusion_radius",
        &format!("[{}, {}]", r_ex[0], r_ex[1]),
    );

    // Fig. 5
    let rows5 = fig::temperature_study(&s5, 1.0, r_ex[0], &models5, &PHIS);
    fig::temperature_write(&out, &rows5, &format!("{} steps per run", len.fig5))
        .unwrap_or_else(|e| fail(&e));
    let _ = writeln!(
        md,
        "## Fig. 5: kBT error under shear (kBT = 1, U = 0.5, rate 0.05)\n\n![Fig. 5](fig5_temperature.svg)\n\nThe paper shows the spring model's domain kBT much closer to the target than the frozen model's at every phi (values only in its plot).\n\n{}",
        fig::temperature_markdown(&rows5)
    );
    json.raw("fig5", &rows_array(&fig::temperature_json(&rows5)));

    // Fig. 6
    let points = fig::viscosity_study(&s6, model6, &KBTS, &rates, &PHIS, &r_ex);
    let (rel, radii) = fig::relative(&points, s6.area(), cli.dilute_max);
    fig::viscosity_write(
        &out,
        &rel,
        &format!("{}, {} steps per run", model6.name(), len.fig6),
    )
    .unwrap_or_else(|e| fail(&e));
    let _ = writeln!(
        md,
        "## Fig. 6: relative viscosity (model {})\n\n![Fig. 6](fig6_viscosity.svg)\n\neta = -<P_xy> / rate with the full virial (pairs and tethers or constraint forces); eta_r = eta(phi) / eta(0) at the same kBT and rate, errors of both propagated. The paper reports good agreement with the Krieger-Dougherty and Quemada curves over the whole range. r_h from the dilute Einstein slope eta_r = 1 + 2 phi_h (fit through the origin on phi_ex <= {}).\n\n{}\n{}",
        model6.name(),
        cli.dilute_max,
        fig::viscosity_markdown(&rel, &radii),
        fig::rate_check(&rel)
    );
    json.raw("fig6", &rows_array(&fig::viscosity_json(&rel)));
    progress::finish();

    write_file(&out, "summary.md", &md);
    if let Some(path) = &cli.json {
        json.write(path);
    }
    println!("{md}");
    println!("wrote {out}/summary.md and the figures' CSV and SVG files");
}

fn rows_array(rows: &[String]) -> String {
    format!("[\n{}]", rows.join(",\n"))
}

/// Fig. 3: CSV of the spring-force series and a two-panel SVG (one constituent, the body sum).
fn fig3(out: &str, m: &colloid::Measured, sum: &Summary) {
    // at most about 30,000 rows (the --full series has 300,000 steps)
    write_file(
        out,
        "fig3_spring_forces.csv",
        &m.spring_csv((m.spring.len() / 30_000).max(1)),
    );
    let stride = (m.spring.len() / 2000).max(1);
    let panel = |title: &str, col: usize| {
        let mut p = Panel::new(title, "time step", "spring force");
        for (k, axis) in ["x", "y"].iter().enumerate() {
            let mut s = Series::new(axis.to_string(), Mark::Line, k);
            s.points = m
                .spring
                .iter()
                .enumerate()
                .step_by(stride)
                .map(|(i, r)| (i as f64, r[col + k], 0.0))
                .collect();
            p.series.push(s);
        }
        p
    };
    let panels = [
        panel(
            &format!(
                "Fig. 3: on one constituent (rms {:.1}, {:.1})",
                sum.spring_rms[0], sum.spring_rms[1]
            ),
            0,
        ),
        panel(
            &format!(
                "sum over the colloid (rms {:.1e}, {:.1e})",
                sum.sum_rms[0], sum.sum_rms[1]
            ),
            2,
        ),
    ];
    write_svg(
        &format!("{out}/fig3_spring_forces.svg"),
        &panels,
        2,
        (640, 400),
    )
    .unwrap_or_else(|e| fail(&e));
}

/// Fig. 4: two panels, g(q) of the solvent around itself and around the colloid.
fn fig4(out: &str, m: &[colloid::Measured]) {
    let mut solvent = Panel::new("Fig. 4: solvent around solvent", "q", "g(q)");
    let mut around = Panel::new("solvent around the colloid", "q", "g(q)");
    for (k, (m, kbt)) in m.iter().zip(KBTS).enumerate() {
        let mut s = Series::new(format!("kBT = {kbt}"), Mark::Line, k);
        s.points = m.g_fluid.iter().map(|&(q, g)| (q, g, 0.0)).collect();
        solvent.series.push(s);
        let mut c = Series::new(
            format!(
                "kBT = {kbt}, r_ex = {:.2}",
                m.exclusion_radius.unwrap_or(f64::NAN)
            ),
            Mark::Line,
            k,
        );
        c.points = m.g_body.iter().map(|&(q, g)| (q, g, 0.0)).collect();
        around.series.push(c);
    }
    write_svg(
        &format!("{out}/fig4_rdf.svg"),
        &[solvent, around],
        2,
        (560, 420),
    )
    .unwrap_or_else(|e| fail(&e));
}
