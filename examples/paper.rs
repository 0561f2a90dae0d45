//! The paper's figures in one command: Figs. 3 and 4 (one colloid: spring forces; radial
//! distributions and exclusion radii at kBT = 1 and 0.5), Fig. 5 (kBT error of a sheared
//! suspension against its area fraction, spring colloid with both site policies and the frozen
//! colloid) and Fig. 6 (relative viscosity at kBT = 1 and 0.5, phi from the exclusion and from
//! the hydrodynamic radius, with the Einstein, Krieger-Dougherty and Quemada curves).
//!
//! Writes under `--out` (default `target/paper`) a CSV and an SVG per figure and `summary.md`,
//! which opens with a five-line verdict (each figure reproduced or not, with the number that
//! says so) and puts every headline number next to the paper's. The default lengths finish in
//! about 3 minutes on 2 cores (estimated) and are chosen so that every figure's error bars are
//! smaller than its effect (`docs/paper-defaults.md` derives them from the measured
//! statistics); `--full` runs the paper's 300,000 steps per run. The exclusion radii measured
//! for Fig. 4 define phi in Figs. 5 and 6. Fig. 6 runs each kBT at a rate on its zero-shear
//! plateau (0.2 at kBT = 1, 0.1 at kBT = 0.5; `docs/suspensions.md`).
//!
//! Every run is checkpointed in `OUT/checkpoints` (every 100,000 steps by default, and at its
//! end, with its samplers' series): started again with the same flags after being killed,
//! `paper` continues each run from its checkpoint, brings finished runs back without
//! stepping, and writes the same files, bit for bit, as a run that was never interrupted.
//! A checkpoint of other flags is refused by name. The checkpoints are removed when
//! `summary.md` is written (`--keep-checkpoints` keeps them).
//!
//! ```text
//! cargo run --release --example paper
//! cargo run --release --example paper -- --full --out docs
//! ```

mod common;

use clap::Parser;
use common::figures as fig;
use common::plot::{Mark, Panel, Series, write_svg};
use common::{Json, List, fail, nonzero_list, or_fail, pm, positive, progress, write_file};
use common::{ThreadsArg, colloid};
use dpd_core::bodies::BodyModel;
use dpd_core::study::colloid::{Measured, OneColloid, Summary};
use dpd_core::study::{Suspensions, farm};
use std::fmt::Write as _;

/// The paper's Figs. 3-6 in one command: CSV + SVG per figure and summary.md.
#[derive(Parser, Debug)]
#[command(about, allow_negative_numbers = true, after_help = PAPER_FILES)]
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
    /// Shear rates of Fig. 6, the same for every kBT (two or more: the spread between them is
    /// the zero-shear check). Default: each kBT at the rate its zero-shear plateau reaches to
    /// (0.2 at kBT = 1, 0.1 at kBT = 0.5), the most signal for the cost.
    #[arg(long, value_parser = nonzero_list)]
    rates: Option<List>,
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
    /// Keep OUT/checkpoints when the run ends (`--keep-checkpoints`, or `--keep-checkpoints
    /// true|false`; default: removed once summary.md is written).
    #[arg(long = "keep-checkpoints", num_args = 0..=1, default_missing_value = "true",
          default_value = "false", value_parser = clap::builder::BoolishValueParser::new())]
    keep_checkpoints: bool,
    #[command(flatten)]
    files: common::RunFiles,
    /// Stop, as if killed (exit status 3), after this many steps in all: for the tests of the
    /// restart.
    #[arg(long = "stop-after-steps", hide = true)]
    stop_after_steps: Option<u64>,
}

/// What --help says of the files of the runs.
const PAPER_FILES: &str = "Files: every run k (Fig. 3 is run 0, Fig. 4 runs 1 and 2, then Fig. 5 and Fig. 6 in \
order) is checkpointed at OUT/checkpoints/paper.runK.ckpt (or --checkpoint PATH with .runK \
before its extension) every --checkpoint-every steps (default 100,000) and at its end; started \
again with the same flags, paper continues every run from its checkpoint (or from --restart \
PATH.runK). --trajectory and --log write one file per run the same way.";

/// Steps per run of each figure.
#[derive(Clone, Copy, Debug)]
struct Lengths {
    fig3: u64,
    fig4: u64,
    fig5: u64,
    fig6: u64,
    /// Fig. 6's fluid runs take this many times `fig6` (their error is in every eta_r).
    fig6_reference: u64,
    equilibrate: u64,
}

/// The default lengths (`docs/paper-defaults.md`): Figs. 3 to 5 need little (their effects
/// are tens of standard errors at these lengths); Fig. 6 gets the rest, enough for error bars
/// of eta_r below 0.05 at kBT = 1 at the zero-shear rates, its fluid runs twice as long (the
/// fluid's error enters all five relative viscosities of its kBT).
const DEFAULT: Lengths = Lengths {
    fig3: 20_000,
    fig4: 100_000,
    fig5: 20_000,
    fig6: 400_000,
    fig6_reference: 2,
    equilibrate: 2_000,
};

const FULL: Lengths = Lengths {
    fig3: 300_000,
    fig4: 300_000,
    fig5: 300_000,
    fig6: 300_000,
    fig6_reference: 1,
    equilibrate: 5_000,
};

const PHIS: [f64; 6] = [0.0, 0.05, 0.1, 0.2, 0.3, 0.4];
const KBTS: [f64; 2] = [1.0, 0.5];
/// The paper's exclusion radii (read from its Fig. 4).
const PAPER_R_EX: [f64; 2] = [0.4, 0.5];
/// The shear rate of Fig. 6 at each of `KBTS`: the largest rate still on the zero-shear
/// plateau in the study of `docs/suspensions.md` (at kBT = 1 eta_r is the same at 0.05, 0.1
/// and 0.2; at kBT = 0.5 it shear-thins by 0.2). The error of eta falls as 1 / rate.
const ZERO_SHEAR_RATES: [f64; 2] = [0.2, 0.1];

fn one_colloid(
    kbt: f64,
    steps: u64,
    lengths: Lengths,
    seed: u64,
    rdf: bool,
    threads: Option<usize>,
) -> OneColloid {
    OneColloid {
        equilibrate: lengths.equilibrate,
        threads,
        ..OneColloid::paper(kbt, steps, seed, BodyModel::default(), rdf)
    }
}

/// The runs' files: checkpoints in `OUT/checkpoints` unless `--checkpoint` says where, and
/// each run continued from its checkpoint when there is one (from `--restart` if given).
/// Returns the plan and the folder of default checkpoints (removed at the end).
fn plan_of(cli: &Cli) -> (dpd_core::io::Outputs, Option<std::path::PathBuf>) {
    let mut plan = cli.files.outputs(100_000);
    // every value is checked before the folder of the checkpoints is made
    common::or_fail(plan.validate_sweep());
    let mut own = None;
    if plan.checkpoint.is_none() {
        let dir = std::path::Path::new(&cli.out).join("checkpoints");
        std::fs::create_dir_all(&dir)
            .unwrap_or_else(|e| fail(&format!("cannot create {}: {e}", dir.display())));
        plan.checkpoint = Some(dir.join("paper.ckpt"));
        own = Some(dir);
    }
    if plan.restart.is_none() {
        plan.restart = plan.checkpoint.clone();
    }
    (plan, own)
}

fn main() {
    let cli: Cli = common::parse();
    // under mpirun (feature `mpi`) the runs are shared out over the ranks (`common::farm`)
    #[cfg(feature = "mpi")]
    let _job = common::mpi::launched();
    // every run samples every 10 steps
    let sampling = common::Sampling {
        equilibrate: 0,
        seed: cli.seed,
        sample_every: 10,
        blocks: cli.blocks,
    };
    if let Some(steps) = cli.steps {
        sampling.check_steps(steps);
    }
    let mut len = if cli.full { FULL } else { DEFAULT };
    if let Some(s) = cli.steps {
        len = Lengths {
            fig3: s,
            fig4: s,
            fig5: s,
            fig6: s,
            fig6_reference: 1,
            equilibrate: len.equilibrate.min(s.max(100)),
        };
    }
    let (plan, own_checkpoints) = plan_of(&cli);
    progress::stop_after(cli.stop_after_steps);
    let seed = cli.seed;
    let blocks = cli.blocks as usize;
    let out = cli.out.clone();
    let model6 = cli.model;
    // the rates of each kBT
    let rates: Vec<Vec<f64>> = match &cli.rates {
        Some(l) => KBTS.iter().map(|_| l.0.clone()).collect(),
        None => ZERO_SHEAR_RATES.iter().map(|&r| vec![r]).collect(),
    };
    let threads = cli.threads.get();
    let started = std::time::Instant::now();
    let models5 = BodyModel::ALL;
    // every run has its number (Fig. 3 is run 0, Fig. 4 runs 1 and 2)
    let runs = std::sync::Arc::new(std::sync::atomic::AtomicUsize::new(3));
    let study = |steps| Suspensions {
        equilibrate: len.equilibrate,
        blocks,
        threads,
        plan: plan.clone(),
        runs: runs.clone(),
        progress: progress::events(),
        ..Suspensions::paper(steps, seed)
    };
    let (s5, mut s6) = (study(len.fig5), study(len.fig6));
    s6.reference_factor = len.fig6_reference;
    let total = (len.fig3 + len.equilibrate)
        + 2 * (len.fig4 + len.equilibrate)
        + s5.temperature_steps(&models5, &PHIS)
        + (KBTS.iter().zip(&rates))
            .map(|(&t, r)| s6.viscosity_steps(&[t], r, &PHIS))
            .sum::<u64>();
    progress::start(total, cli.quiet);
    progress::expect_runs(
        3 + dpd_core::study::temperature_runs(&models5, &PHIS)
            + (KBTS.iter().zip(&rates))
                .map(|(&t, r)| dpd_core::study::viscosity_runs(&[t], r, &PHIS))
                .sum::<u64>(),
    );
    let mut md = String::new();
    let _ = writeln!(
        md,
        "Steps per run: Fig. 3 {}, Fig. 4 {}, Fig. 5 {}, Fig. 6 {}{} (after {} of equilibration); dt = 0.01, box 10 x 10, the paper's fluid (a = 18.75, sigma = 3, s = 1/2, n = 4) and colloids (4 constituents on a square of side 0.25, H = 3000). Error bars: standard errors of {blocks} block means.\n",
        len.fig3,
        len.fig4,
        len.fig5,
        len.fig6,
        if len.fig6_reference > 1 {
            format!(" (its fluid runs {})", len.fig6 * len.fig6_reference)
        } else {
            String::new()
        },
        len.equilibrate
    );
    let mut json = Json::new();

    // Fig. 3 and Fig. 4's two runs, side by side on the cores and the ranks
    let events = progress::events();
    let mut one = or_fail(farm::map(3, threads, |j| {
        let (kbt, steps, rdf) = match j {
            0 => (1.0, len.fig3, false),
            k => (KBTS[k - 1], len.fig4, true),
        };
        progress::run(&match j {
            0 => "Fig. 3: one colloid, spring forces".to_string(),
            _ => format!("Fig. 4: RDF at kBT {kbt}"),
        });
        one_colloid(kbt, steps, len, seed, rdf, threads).run(&plan.for_run_continuing(j), &events)
    }));
    let m4: Vec<Measured> = one.split_off(1);
    let m3 = one.remove(0);
    let sum3 = m3.summary(blocks);
    fig3(&out, &m3, &sum3);
    let _ = writeln!(
        md,
        "## Fig. 3: spring forces on one colloid (kBT = 1, no flow)\n\n![Fig. 3](fig3_spring_forces.svg)\n\n| quantity | measured | paper |\n|---|---|---|\n| spring force on a constituent, mean (x, y) | ({:.3}, {:.3}) | zero mean |\n| spring force on a constituent, rms (x, y) | ({:.2}, {:.2}) | shown, not quantified in the text |\n| sum of the spring forces over the body, rms (x, y) | ({:.1e}, {:.1e}) | very small |\n| kBT constituents / solvent / domain | {} / {} / {} | 1 |\n",
        sum3.spring_mean[0],
        sum3.spring_mean[1],
        sum3.spring_rms[0],
        sum3.spring_rms[1],
        sum3.sum_rms[0],
        sum3.sum_rms[1],
        sum3.kbt_constituents,
        sum3.kbt_solvent,
        sum3.kbt_domain
    );
    let mut j3 = Json::new();
    colloid::summary_json(&sum3, &mut j3);
    json.value("fig3", &j3);
    // Figs. 3 and 4 run together
    let mut took = vec![("Figs. 3 and 4", started.elapsed().as_secs_f64())];

    // Fig. 4
    let mut r_ex = Vec::new();
    for (m, &kbt) in m4.iter().zip(&KBTS) {
        let r = m
            .exclusion_radius
            .unwrap_or_else(|| fail("Fig. 4: no exclusion radius (run too short?)"));
        progress::println(&format!("Fig. 4: exclusion radius {r:.2} at kBT = {kbt}"));
        write_file(
            &out,
            &format!("fig4_rdf_kbt{kbt}.csv"),
            &colloid::rdf_csv(m),
        );
        r_ex.push(r);
    }
    fig4(&out, &m4);
    let _ = writeln!(
        md,
        "## Fig. 4: radial distributions and exclusion radius (no flow)\n\n![Fig. 4](fig4_rdf.svg)\n\nExclusion radius: the smallest q with g(q) >= 0.01 (bins of 0.01, lower edge).\n\n| kBT | measured r_ex | paper |\n|---|---|---|\n| 1 | {:.2} | {} |\n| 0.5 | {:.2} | {} |\n\nThese radii define phi = N_c pi r_ex^2 / A in Figs. 5 and 6.\n",
        r_ex[0], PAPER_R_EX[0], r_ex[1], PAPER_R_EX[1]
    );
    json.value("fig4_exclusion_radius", &r_ex);

    // Fig. 5
    let rows5 = fig::temperature_study(&s5, 1.0, r_ex[0], &models5, &PHIS);
    fig::temperature_write(&out, &rows5, &format!("{} steps per run", len.fig5))
        .unwrap_or_else(|e| fail(&e));
    let _ = writeln!(
        md,
        "## Fig. 5: kBT error under shear (kBT = 1, U = 0.5, rate 0.05)\n\n![Fig. 5](fig5_temperature.svg)\n\nThe paper shows the spring model's domain kBT much closer to the target than the frozen model's at every phi (values only in its plot).\n\n{}",
        fig::temperature_markdown(&rows5)
    );
    json.value("fig5", &fig::temperature_json(&rows5));
    took.push(("Fig. 5", started.elapsed().as_secs_f64()));

    // Fig. 6, each kBT at its rates
    let mut points = Vec::new();
    for (k, &kbt) in KBTS.iter().enumerate() {
        let r = [r_ex[k]];
        points.extend(fig::viscosity_study(
            &s6,
            model6,
            &[kbt],
            &rates[k],
            &PHIS,
            &r,
        ));
    }
    let (rel, radii) = or_fail(dpd_core::study::relative(
        &points,
        s6.area(),
        cli.dilute_max,
    ));
    fig::viscosity_write(
        &out,
        &rel,
        &format!("{}, {} steps per run", model6.name(), len.fig6),
    )
    .unwrap_or_else(|e| fail(&e));
    let _ = writeln!(
        md,
        "## Fig. 6: relative viscosity (model {})\n\n![Fig. 6](fig6_viscosity.svg)\n\neta = -<P_xy> / rate with the full virial (pairs and tethers or constraint forces); eta_r = eta(phi) / eta(0) at the same kBT and rate, errors of both propagated. Rates: {}. The paper reports good agreement with the Krieger-Dougherty and Quemada curves over the whole range. r_h from the dilute Einstein slope eta_r = 1 + 2 phi_h (fit through the origin on phi_ex <= {}).\n\n{}\n{}",
        model6.name(),
        rates_text(&rates),
        cli.dilute_max,
        fig::viscosity_markdown(&rel, &radii),
        fig::rate_check(&rel)
    );
    json.value("fig6", &fig::viscosity_json(&rel));
    json.value("fig6_hydrodynamic", &hydrodynamic_json(&radii));
    progress::finish();
    took.push(("Fig. 6", started.elapsed().as_secs_f64()));

    let md = format!(
        "# The paper's figures, reproduced\n\n{}\n{md}",
        verdict(&sum3, &r_ex, &rows5, &rel, &radii)
    );
    write_file(&out, "summary.md", &md);
    if let Some(path) = &cli.json {
        json.write(path);
    }
    if !common::is_root() {
        return;
    }
    if let (Some(dir), false) = (&own_checkpoints, cli.keep_checkpoints) {
        // every figure is written: the runs' checkpoints have served
        std::fs::remove_dir_all(dir)
            .unwrap_or_else(|e| fail(&format!("cannot remove {}: {e}", dir.display())));
    }
    println!("{md}");
    // the run time on stdout only: summary.md and the data files stay the same from run to run
    let mut at = 0.0;
    let each: Vec<String> = took
        .iter()
        .map(|&(fig, t)| {
            let d = t - at;
            at = t;
            format!("{fig} {d:.1} s")
        })
        .collect();
    println!(
        "wrote {out}/summary.md and the figures' CSV and SVG files in {:.1} s ({})",
        started.elapsed().as_secs_f64(),
        each.join(", ")
    );
}

/// "0.2 at kBT 1, 0.1 at kBT 0.5".
fn rates_text(rates: &[Vec<f64>]) -> String {
    let each: Vec<String> = KBTS
        .iter()
        .zip(rates)
        .map(|(t, r)| {
            let r: Vec<String> = r.iter().map(|x| x.to_string()).collect();
            format!("{} at kBT {t}", r.join(" and "))
        })
        .collect();
    each.join(", ")
}

/// The five-line verdict that opens `summary.md`: each figure reproduced or not, and the one
/// number that says so.
fn verdict(
    s3: &Summary,
    r_ex: &[f64],
    rows5: &[fig::TemperatureRow],
    rel: &[fig::Relative],
    radii: &[fig::Hydrodynamic],
) -> String {
    let mut v = String::from("## Verdict\n\n");
    // Fig. 3: the balanced base's springs cancel over the body
    let ratio = s3.sum_rms[0].max(s3.sum_rms[1]) / s3.spring_rms[0].min(s3.spring_rms[1]);
    let line3 = if !ratio.is_finite() {
        "not decided: no spring forces recorded".to_string()
    } else if ratio < 1e-6 {
        format!(
            "reproduced: over the body the spring forces sum to {ratio:.1e} of one constituent's (rms {:.1}; the paper: \"very small\")",
            s3.spring_rms[0]
        )
    } else {
        format!(
            "not reproduced: the springs' sum over the body is {ratio:.1e} of a constituent's spring force"
        )
    };
    let _ = writeln!(v, "1. **Fig. 3** {line3}.");
    // Fig. 4: the exclusion radii within the 0.01 bins and the threshold of the paper's reading
    let off = r_ex
        .iter()
        .zip(PAPER_R_EX)
        .map(|(r, p)| (r - p).abs())
        .fold(0.0, f64::max);
    // r_ex is a bin edge, k * 0.01 in floating point (0.4 - 0.37 = 0.030000000000000027):
    // three bins, with room for that round-off
    let word = if off <= 0.03 + 1e-9 {
        "reproduced"
    } else {
        "not reproduced"
    };
    let _ = writeln!(
        v,
        "2. **Fig. 4** {word}: exclusion radius {:.2} at kBT 1 and {:.2} at kBT 0.5 against the paper's {} and {} (largest difference {off:.2}; bins of 0.01).",
        r_ex[0], r_ex[1], PAPER_R_EX[0], PAPER_R_EX[1]
    );
    let _ = writeln!(v, "3. **Fig. 5** {}.", verdict5(rows5));
    let (l6a, l6b) = verdict6(rel, radii);
    let _ = writeln!(
        v,
        "4. **Fig. 6, phi from the exclusion radius** (as the paper) {l6a}."
    );
    let _ = writeln!(v, "5. **Fig. 6, phi from the hydrodynamic radius** {l6b}.");
    v
}

/// Fig. 5: the balanced spring colloid holds the domain kBT, the frozen one does not.
fn verdict5(rows: &[fig::TemperatureRow]) -> String {
    let errors = |m: BodyModel| -> Vec<(f64, f64, Option<f64>)> {
        rows.iter()
            .filter(|r| r.model == m && r.n_colloids > 0)
            .map(|r| {
                let (e, se) = fig::percent_error(r.domain, r.kbt_target);
                (r.phi, e, se)
            })
            .collect()
    };
    let (spring, frozen) = (errors(BodyModel::default()), errors(BodyModel::Frozen));
    let worst = spring.iter().max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()));
    let least = frozen.iter().min_by(|a, b| a.1.abs().total_cmp(&b.1.abs()));
    let most = frozen.iter().max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()));
    let (Some(w), Some(l), Some(m)) = (worst, least, most) else {
        return "not decided: no run with colloids".into();
    };
    let (Some(sw), Some(sl)) = (w.2, l.2) else {
        return format!("not decided: {}", common::NO_ERROR_BAR);
    };
    if sw.max(sl) > 1.0 {
        return format!(
            "not decided: error bars up to {:.1} % (run longer)",
            sw.max(sl)
        );
    }
    // apart by more than 3 standard errors each, and the spring's error under a third of the
    // frozen one's
    let held = w.1.abs() + 3.0 * sw < l.1.abs() - 3.0 * sl && w.1.abs() < l.1.abs() / 3.0;
    format!(
        "{}: the spring colloid's domain kBT is off by at most {:+.2} ± {sw:.2} % (phi {:.2}), the frozen colloid's by {:+.1} % (phi {:.2}) to {:+.1} % (phi {:.2})",
        if held { "reproduced" } else { "not reproduced" },
        w.1,
        w.0,
        l.1,
        l.0,
        m.1,
        m.0
    )
}

/// Fig. 6: the paper's agreement with Krieger-Dougherty and Quemada (phi from the exclusion
/// radius), and the hydrodynamic radius.
fn verdict6(rel: &[fig::Relative], radii: &[fig::Hydrodynamic]) -> (String, String) {
    use dpd_core::rheology::{DISK_PACKINGS, krieger_dougherty, quemada};
    let pm0 = DISK_PACKINGS[0];
    // each suspension point's distance in standard errors to the nearer of the two curves
    let mut worst: Option<(f64, &fig::Relative, f64)> = None;
    let mut missing = false;
    for r in rel.iter().filter(|r| !r.is_reference()) {
        let (Ok(kd), Ok(q)) = (
            krieger_dougherty(r.phi_ex, pm0, 2.0),
            quemada(r.phi_ex, pm0),
        ) else {
            continue;
        };
        let Some(se) = r.eta_r_stderr.filter(|&s| s > 0.0) else {
            missing = true;
            continue;
        };
        let near = if (r.eta_r - kd).abs() < (r.eta_r - q).abs() {
            kd
        } else {
            q
        };
        let z = (r.eta_r - near).abs() / se;
        if worst.is_none_or(|w| z > w.0) {
            worst = Some((z, r, kd));
        }
    }
    let widest = rel
        .iter()
        .filter(|r| !r.is_reference())
        .filter_map(|r| r.eta_r_stderr)
        .fold(0.0, f64::max);
    let a = match worst {
        Some(_) if widest > 0.1 => {
            format!("not decided: error bars of eta_r up to {widest:.2} (run longer)")
        }
        None if missing => format!("not decided: {}", common::NO_ERROR_BAR),
        None => "not decided: no suspension run".into(),
        Some((z, r, kd)) => format!(
            "{}: at phi_ex {:.2} (kBT {}) eta_r = {} against Krieger-Dougherty's {kd:.2} (phi_m {pm0}), {z:.1} standard errors from the nearer of it and Quemada",
            if z <= 3.0 {
                "reproduced"
            } else {
                "not reproduced"
            },
            r.phi_ex,
            r.p.kbt,
            pm(r.eta_r, r.eta_r_stderr, 3),
        ),
    };
    let largest = rel
        .iter()
        .filter(|r| !r.is_reference() && r.p.kbt == KBTS[0])
        .filter_map(|r| r.eta_r_stderr)
        .fold(None, |m: Option<f64>, x| Some(m.map_or(x, |m| m.max(x))));
    let each: Vec<String> = radii
        .iter()
        .map(|h| match &h.fit {
            Ok((r, _)) => format!(
                "r_h = {} = {:.2} r_ex at kBT {}",
                fig::radius_text(h),
                r / h.r_eff,
                h.kbt
            ),
            Err(_) => format!("no r_h at kBT {} ({})", h.kbt, fig::radius_text(h)),
        })
        .collect();
    let bars = match largest {
        Some(x) => format!("largest eta_r error bar at kBT 1: {x:.3}"),
        None => format!("kBT 1: {}", common::NO_ERROR_BAR),
    };
    // the message only where every fitted radius says it
    let smaller = radii.iter().any(|h| h.fit.is_ok())
        && radii
            .iter()
            .all(|h| h.fit.as_ref().map_or(true, |(r, _)| *r < h.r_eff));
    let lead = if smaller {
        "the colloid is smaller in the flow than in g(q): "
    } else {
        ""
    };
    let b = format!(
        "(our reading, not the paper's): {lead}{}; {bars}",
        each.join(", ")
    );
    (a, b)
}

/// JSON rows of the hydrodynamic radii: `r_h` and its error, `null` and a reason where the fit
/// failed.
fn hydrodynamic_json(radii: &[fig::Hydrodynamic]) -> Vec<Json> {
    let json = |h: &fig::Hydrodynamic| {
        let mut j = Json::new();
        j.num("kbt", h.kbt)
            .num("shear_rate", h.rate)
            .num("r_eff", h.r_eff)
            .int("fit_points", h.points as u64)
            .str("defines_phi_h", h.unused.as_deref().unwrap_or("yes"));
        match &h.fit {
            Ok((r, se)) => j
                .num("r_h", *r)
                .opt("r_h_stderr", *se, common::NO_ERROR_BAR),
            Err(why) => j.opt("r_h", None, why).opt("r_h_stderr", None, why),
        };
        j
    };
    radii.iter().map(json).collect()
}

/// Fig. 3: CSV of the spring-force series and a two-panel SVG (one constituent, the body sum).
fn fig3(out: &str, m: &Measured, sum: &Summary) {
    // at most about 30,000 rows (the --full series has 300,000 steps)
    write_file(
        out,
        "fig3_spring_forces.csv",
        &colloid::spring_csv(m, (m.spring.len() / 30_000).max(1)),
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
fn fig4(out: &str, m: &[Measured]) {
    let mut solvent = Panel::new("Fig. 4: solvent around solvent", "q", "g(q)");
    let mut around = Panel::new("solvent around the colloid", "q", "g(q)");
    for (k, (m, kbt)) in m.iter().zip(KBTS).enumerate() {
        let mut s = Series::new(format!("kBT = {kbt}"), Mark::Line, k);
        s.points = m.g_fluid.iter().map(|&(q, g)| (q, g, 0.0)).collect();
        solvent.series.push(s);
        let r = m
            .exclusion_radius
            .map_or("not found".into(), |r| format!("{r:.2}"));
        let mut c = Series::new(format!("kBT = {kbt}, r_ex = {r}"), Mark::Line, k);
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
