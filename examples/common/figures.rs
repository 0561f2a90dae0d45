//! The paper's Figs. 5 and 6 (`dpd_core::study`'s sheared suspensions) as the flags, the CSV,
//! SVG, markdown and JSON of `shear_temperature`, `suspension_viscosity` and `paper`.

use super::plot::{Mark, Panel, Series, write_svg};
use super::{Json, List, NO_ERROR_BAR, NO_SAMPLES, Sampling, ThreadsArg};
use super::{cell, fail, or_fail, pm, pm_est, positive, positive_list, progress, write_file};
use clap::Args;
use dpd_core::DpdError;
use dpd_core::bodies::{BodyModel, LayoutKind};
use dpd_core::observe::Estimate;
use dpd_core::rheology::{DISK_PACKINGS, einstein, fraction_of, krieger_dougherty, quemada};
pub use dpd_core::study::{
    EtaPoint, Hydrodynamic, RDF_EQUILIBRATE, Relative, Suspensions, TemperatureRow, percent_error,
};
use std::fmt::Write as _;

/// The flags shared by the suspension examples.
#[derive(Args, Clone, Debug)]
pub struct SuspensionArgs {
    /// Production steps (per run).
    #[arg(long, default_value_t = 50_000, value_parser = clap::value_parser!(u64).range(1..))]
    pub steps: u64,
    #[command(flatten)]
    pub sampling: Sampling,
    /// Side of the square box.
    #[arg(long = "box", default_value_t = 10.0, value_parser = positive)]
    pub l: f64,
    /// Spring stiffness H.
    #[arg(long, default_value_t = 3000.0, value_parser = positive)]
    pub stiffness: f64,
    /// Colloid sites: paper (square of side 0.25) | ring:N:RADIUS | rh:R_H (calibrated ring of
    /// hydrodynamic radius R_H) | square:SIDE.
    #[arg(long, default_value = "paper")]
    pub shape: LayoutKind,
    /// Exclusion radius per kBT, comma-separated (default: measured by a single-colloid RDF run).
    #[arg(long = "r-eff", value_parser = positive_list)]
    pub r_eff: Option<List>,
    /// Steps of the RDF run that measures r_eff.
    #[arg(long = "rdf-steps", default_value_t = 30_000, value_parser = clap::value_parser!(u64).range(1..))]
    pub rdf_steps: u64,
    /// Directory for the CSV (and SVG) files.
    #[arg(long, value_name = "DIR")]
    pub out: Option<String>,
    /// Write the results as JSON to this path.
    #[arg(long, value_name = "PATH")]
    pub json: Option<String>,
    /// No progress bar (`--quiet`, or `--quiet true|false`).
    #[arg(long, num_args = 0..=1, default_missing_value = "true", default_value = "false",
          value_parser = clap::builder::BoolishValueParser::new())]
    pub quiet: bool,
    #[command(flatten)]
    pub threads: ThreadsArg,
    #[command(flatten)]
    pub files: super::RunFiles,
}

impl SuspensionArgs {
    /// The library's settings of the flags (checked before any work).
    pub fn suspensions(&self) -> Suspensions {
        self.sampling.check_steps(self.steps);
        if !self.shape.fits(2) {
            fail(&format!("--shape {}: the suspensions are 2D", self.shape));
        }
        Suspensions {
            steps: self.steps,
            equilibrate: self.sampling.equilibrate,
            box_length: self.l,
            stiffness: self.stiffness,
            shape: self.shape,
            every: self.sampling.sample_every,
            blocks: self.sampling.blocks(),
            threads: self.threads.get(),
            plan: self.files.sweep(10_000),
            progress: progress::events(),
            ..Suspensions::paper(self.steps, self.sampling.seed)
        }
    }

    /// The `--r-eff` of the `k`-th temperature (the last one for the rest), if given.
    pub fn given_radius(&self, k: usize) -> Option<f64> {
        let r = &self.r_eff.as_ref()?.0;
        r.get(k).or(r.last()).copied()
    }

    /// The exclusion radius at the `k`-th temperature `kbt`: from `--r-eff`, or measured with
    /// the balanced spring colloid (the one radius that defines phi for every model).
    pub fn exclusion_radius(&self, s: &Suspensions, k: usize, kbt: f64) -> f64 {
        self.given_radius(k).unwrap_or_else(|| {
            let run = s.take_runs(1);
            or_fail(s.exclusion_radius(kbt, self.rdf_steps, run))
        })
    }

    /// Check before any work that `phi` with the given radius `r` (`--r-eff`) makes a
    /// suspension of `s` that fits the box, or fail in one line naming both flags.
    pub fn check_colloids(s: &Suspensions, phi: f64, r: f64) {
        match s.colloids(phi, r) {
            Ok(_) => {}
            Err(DpdError::InvalidParameter {
                name: "phi",
                reason,
                ..
            }) => fail(&format!("--phis {phi} with --r-eff {r}: {reason}")),
            Err(e) => fail(&super::message(&e)),
        }
    }

    /// Where r_eff comes from, for the printout.
    pub fn r_eff_source(&self) -> &'static str {
        match self.r_eff {
            Some(_) => "given",
            None => "measured",
        }
    }

    /// Steps the r_eff measurements of `kbts` temperatures take (none when given).
    pub fn rdf_cost(&self, kbts: usize) -> u64 {
        match self.r_eff {
            Some(_) => 0,
            None => kbts as u64 * (self.rdf_steps + RDF_EQUILIBRATE),
        }
    }
}

/// One column of a figure's table: its header and its cell of a row.
type Col<R> = (&'static str, fn(&R) -> String);

/// `rows` as a markdown table (`md`) or as CSV, a column per entry of `cols`.
fn table<R>(rows: &[R], cols: &[Col<R>], md: bool) -> String {
    let line = |cells: Vec<String>| match md {
        true => format!("| {} |\n", cells.join(" | ")),
        false => cells.join(",") + "\n",
    };
    let mut t = line(cols.iter().map(|c| c.0.to_string()).collect());
    if md {
        t += &format!("|{}\n", "---|".repeat(cols.len()));
    }
    for r in rows {
        t += &line(cols.iter().map(|c| (c.1)(r)).collect());
    }
    t
}

/// A CSV row's note: the texts whose condition holds, joined with "; ".
fn note(parts: &[(bool, &str)]) -> String {
    let held: Vec<&str> = parts.iter().filter(|p| p.0).map(|p| p.1).collect();
    held.join("; ")
}

/// The mean of `e` for a CSV cell (empty without samples).
fn mean_cell(e: &Estimate) -> String {
    cell(Some(e.mean).filter(|_| e.blocks > 0))
}

/// Fig. 5 ([`dpd_core::study::temperature_study`]), each row printed.
pub fn temperature_study(
    s: &Suspensions,
    kbt: f64,
    r_eff: f64,
    models: &[BodyModel],
    phis: &[f64],
) -> Vec<TemperatureRow> {
    let rows = or_fail(dpd_core::study::temperature_study(
        s, kbt, r_eff, models, phis,
    ));
    for r in &rows {
        let [d, s, c] = errors_text(r);
        progress::println(&format!(
            "{:<20} phi {:.3} ({:>2} colloids): kBT error (%) domain {d}, solvent {s}, constituents {c}",
            r.model.name(),
            r.phi,
            r.n_colloids,
        ));
    }
    rows
}

/// `"+x.xx ± y.yy"` percent error of `e` (or the error and why it has no error bar).
fn percent_text(e: Estimate, target: f64) -> String {
    match percent_error(e, target) {
        _ if e.blocks == 0 => NO_SAMPLES.into(),
        (p, Some(se)) => format!("{p:+.2} ± {se:.2}"),
        (p, None) => format!("{p:+.2} ({NO_ERROR_BAR})"),
    }
}

/// The (domain, solvent, constituents) percent errors of a row as text, "-" without bodies.
fn errors_text(r: &TemperatureRow) -> [String; 3] {
    let c = match r.n_colloids {
        0 => "-".into(),
        _ => percent_text(r.constituents, r.kbt_target),
    };
    let t = r.kbt_target;
    [percent_text(r.domain, t), percent_text(r.solvent, t), c]
}

/// The Fig. 5 rows as a markdown table.
pub fn temperature_markdown(rows: &[TemperatureRow]) -> String {
    let cols: [Col<TemperatureRow>; 7] = [
        ("model", |r| r.model.name().into()),
        ("phi", |r| format!("{:.3}", r.phi)),
        ("colloids", |r| r.n_colloids.to_string()),
        ("kBT domain", |r| pm_est(&r.domain, 4)),
        ("error domain %", |r| errors_text(r)[0].clone()),
        ("error solvent %", |r| errors_text(r)[1].clone()),
        ("error constituents %", |r| errors_text(r)[2].clone()),
    ];
    table(rows, &cols, true)
}

/// One JSON object per Fig. 5 row.
pub fn temperature_json(rows: &[TemperatureRow]) -> Vec<Json> {
    let json = |r: &TemperatureRow| {
        let mut j = Json::new();
        j.num("phi", r.phi)
            .num("kbt_target", r.kbt_target)
            .str("model", r.model.name())
            .mean("kbt_domain", &r.domain)
            .int("n_colloids", r.n_colloids as u64);
        let groups = [
            ("kbt", r.domain),
            ("kbt_solvent", r.solvent),
            ("kbt_constituents", r.constituents),
        ];
        // the constituents' only with bodies
        for (k, e) in &groups[..2 + usize::from(r.n_colloids > 0)] {
            let (p, se) = percent_error(*e, r.kbt_target);
            j.num(&format!("{k}_error_percent"), p).opt(
                &format!("{k}_error_stderr"),
                se,
                NO_ERROR_BAR,
            );
        }
        j
    };
    rows.iter().map(json).collect()
}

/// `fig5_temperature.csv` and `fig5_temperature.svg` in `dir`.
pub fn temperature_write(dir: &str, rows: &[TemperatureRow], caption: &str) -> Result<(), String> {
    let cols: [Col<TemperatureRow>; 11] = [
        ("model", |r| r.model.name().into()),
        ("phi", |r| r.phi.to_string()),
        ("n_colloids", |r| r.n_colloids.to_string()),
        ("kbt_target", |r| r.kbt_target.to_string()),
        ("kbt_domain", |r| mean_cell(&r.domain)),
        ("kbt_domain_stderr", |r| cell(r.domain.stderr)),
        ("kbt_solvent", |r| mean_cell(&r.solvent)),
        ("kbt_solvent_stderr", |r| cell(r.solvent.stderr)),
        ("kbt_constituents", |r| match r.n_colloids {
            0 => String::new(),
            _ => mean_cell(&r.constituents),
        }),
        ("kbt_constituents_stderr", |r| {
            cell(r.constituents.stderr.filter(|_| r.n_colloids > 0))
        }),
        ("note", |r| {
            let (has, none) = (r.n_colloids > 0, |e: &Estimate| e.stderr.is_none());
            note(&[
                (!has, "no constituents at phi 0"),
                (none(&r.domain), &format!("domain: {NO_ERROR_BAR}")),
                (none(&r.solvent), &format!("solvent: {NO_ERROR_BAR}")),
                (
                    has && none(&r.constituents),
                    &format!("constituents: {NO_ERROR_BAR}"),
                ),
            ])
        }),
    ];
    write_file(dir, "fig5_temperature.csv", &table(rows, &cols, false));
    type Pick = fn(&TemperatureRow) -> Estimate;
    let parts: [(&str, Pick); 3] = [
        ("whole domain", |r| r.domain),
        ("solvent", |r| r.solvent),
        ("constituents", |r| r.constituents),
    ];
    let panel = |(what, pick): &(&str, Pick)| {
        let mut p = Panel::new(
            format!("Fig. 5: kBT error, {what} ({caption})"),
            "area fraction phi (exclusion radius)",
            "error of kBT (%)",
        );
        p.groups(
            rows,
            |r| r.model,
            |m| m.name().into(),
            |r| {
                // no error bar is drawn as none
                let (e, se) = percent_error(pick(r), r.kbt_target);
                let drawn = r.n_colloids > 0 || *what != "constituents";
                drawn.then_some((r.phi, e, se.unwrap_or(0.0)))
            },
        );
        p.series
            .push(Series::curve("exact", Mark::Dashed, 7, (0.0, 0.4), |_| 0.0));
        p
    };
    let panels: Vec<Panel> = parts.iter().map(panel).collect();
    let path = format!("{dir}/fig5_temperature.svg");
    write_svg(&path, &panels, 3, (560, 420))
}

/// `r_h ± se` as text, or why there is none.
pub fn radius_text(h: &Hydrodynamic) -> String {
    match &h.fit {
        Ok((r, se)) => pm(*r, *se, 3),
        Err(why) => format!("none: {why}"),
    }
}

/// Fig. 6 ([`dpd_core::study::viscosity_study`]), each point printed.
pub fn viscosity_study(
    s: &Suspensions,
    model: BodyModel,
    kbts: &[f64],
    rates: &[f64],
    phis: &[f64],
    r_eff: &[f64],
) -> Vec<EtaPoint> {
    let points = or_fail(dpd_core::study::viscosity_study(
        s, model, kbts, rates, phis, r_eff,
    ));
    for p in &points {
        let measured = match p.rate_measured {
            Some((m, se)) => pm(m, se, 4),
            None => "not fitted".into(),
        };
        progress::println(&format!(
            "kBT {} rate {} {:>2} colloids (phi_ex {:.3}): eta = {}, kBT {}, measured rate {measured}",
            p.kbt,
            p.rate,
            p.n_colloids,
            or_fail(fraction_of(2, p.n_colloids, p.r_eff, s.area())),
            pm_est(&p.eta, 3),
            pm_est(&p.kbt_domain, 4),
        ));
    }
    points
}

/// A reference curve's value for a table cell, or "undefined" (beyond its maximum packing).
fn curve_text(r: dpd_core::Result<f64>) -> String {
    match r {
        Ok(v) if v.is_finite() => format!("{v:.3}"),
        _ => "undefined".into(),
    }
}

/// JSON rows, one per run and definition of phi (`exclusion`, `hydrodynamic` with an `r_h`).
pub fn viscosity_json(rel: &[Relative]) -> Vec<Json> {
    let mut rows = Vec::new();
    for r in rel {
        let defs = [("exclusion", Some(r.phi_ex)), ("hydrodynamic", r.phi_h)];
        for (def, phi) in defs {
            let Some(phi) = phi else { continue };
            let mut j = Json::new();
            j.num("phi", phi)
                .str("phi_definition", def)
                .num("kbt_target", r.p.kbt)
                .mean("eta", &r.p.eta)
                .num("eta_r", r.eta_r)
                .opt("eta_r_stderr", r.eta_r_stderr, NO_ERROR_BAR)
                .num("shear_rate", r.p.rate)
                .stderr("eta_stderr", &r.p.eta)
                .int("n_colloids", r.p.n_colloids as u64)
                .str("model", r.p.model.name());
            rows.push(j);
        }
    }
    rows
}

/// `eta_r ± se` as a table cell ("1 (reference)" for the fluid).
fn eta_r_text(r: &Relative) -> String {
    match r.is_reference() {
        true => "1 (reference)".into(),
        false => pm(r.eta_r, r.eta_r_stderr, 3),
    }
}

/// Markdown tables: relative viscosity by run, and the hydrodynamic radii.
pub fn viscosity_markdown(rel: &[Relative], radii: &[Hydrodynamic]) -> String {
    let runs: [Col<Relative>; 9] = [
        ("kBT", |r| r.p.kbt.to_string()),
        ("rate", |r| r.p.rate.to_string()),
        ("colloids", |r| r.p.n_colloids.to_string()),
        ("phi_ex", |r| format!("{:.3}", r.phi_ex)),
        ("phi_h", |r| {
            r.phi_h.map_or("-".into(), |x| format!("{x:.3}"))
        }),
        ("eta", |r| pm_est(&r.p.eta, 3)),
        ("eta_r", eta_r_text),
        ("Einstein(phi_ex)", |r| curve_text(einstein(r.phi_ex, 2))),
        ("KD 0.82 (phi_ex)", |r| {
            curve_text(krieger_dougherty(r.phi_ex, DISK_PACKINGS[0], 2.0))
        }),
    ];
    let fits: [Col<Hydrodynamic>; 7] = [
        ("kBT", |h| h.kbt.to_string()),
        ("rate", |h| h.rate.to_string()),
        ("r_eff (exclusion)", |h| format!("{:.2}", h.r_eff)),
        ("r_h (dilute Einstein slope)", radius_text),
        ("r_h / r_eff", |h| match &h.fit {
            Ok((r, _)) => format!("{:.2}", r / h.r_eff),
            Err(_) => "-".into(),
        }),
        ("fit points (phi_ex <=)", |h| match h.points {
            0 => "none".into(),
            n => format!("{n} ({:.3})", h.phi_ex_max),
        }),
        ("defines phi_h", |h| {
            h.unused.as_deref().unwrap_or("yes").into()
        }),
    ];
    table(rel, &runs, true) + "\n" + &table(radii, &fits, true)
}

/// `fig6_viscosity.csv` and `fig6_viscosity.svg` (phi from the exclusion and the hydrodynamic
/// radius) in `dir`.
pub fn viscosity_write(dir: &str, rel: &[Relative], caption: &str) -> Result<(), String> {
    let cols: [Col<Relative>; 12] = [
        ("kbt", |r| r.p.kbt.to_string()),
        ("shear_rate", |r| r.p.rate.to_string()),
        ("model", |r| r.p.model.name().into()),
        ("n_colloids", |r| r.p.n_colloids.to_string()),
        ("r_eff", |r| r.p.r_eff.to_string()),
        ("phi_exclusion", |r| r.phi_ex.to_string()),
        ("phi_hydrodynamic", |r| cell(r.phi_h)),
        ("eta", |r| mean_cell(&r.p.eta)),
        ("eta_stderr", |r| cell(r.p.eta.stderr)),
        ("eta_r", |r| cell(Some(r.eta_r))),
        ("eta_r_stderr", |r| cell(r.eta_r_stderr)),
        ("note", |r| {
            note(&[
                (r.is_reference(), "the reference: eta_r = 1 exactly"),
                (
                    r.phi_h.is_none(),
                    "no phi_hydrodynamic: no r_h measured to 50 % at this kBT and rate",
                ),
                (
                    r.p.eta.stderr.is_none() || r.eta_r_stderr.is_none(),
                    NO_ERROR_BAR,
                ),
            ])
        }),
    ];
    write_file(dir, "fig6_viscosity.csv", &table(rel, &cols, false));
    type Pick = fn(&Relative) -> Option<f64>;
    let defs: [(&str, Pick); 2] = [
        ("exclusion radius", |r| Some(r.phi_ex)),
        ("hydrodynamic radius", |r| r.phi_h),
    ];
    // the data's range, not its error bars, sets the axes (0.8 to at most 4)
    let finite = rel.iter().map(|r| r.eta_r).filter(|x| x.is_finite());
    let top = finite.fold(2.0, f64::max).min(4.0);
    let panel = |(what, pick): &(&str, Pick)| {
        let mut p = Panel::new(
            format!("Fig. 6: eta(phi)/eta(0), phi from the {what} ({caption})"),
            &format!("area fraction phi ({what})"),
            "relative viscosity",
        );
        let key = |r: &Relative| (r.p.kbt, r.p.rate);
        let label = |&(kbt, rate): &(f64, f64)| format!("kBT = {kbt}, rate {rate}");
        p.groups(rel, key, label, |r| {
            pick(r).map(|phi| (phi, r.eta_r, r.eta_r_stderr.unwrap_or(0.0)))
        });
        p.y_range = Some((0.8, top + 0.1));
        // a reference curve is NaN where it is not defined (the plot drops those points)
        let range = (0.0, rel.iter().filter_map(pick).fold(0.1, f64::max));
        let curve = |r: dpd_core::Result<f64>| r.unwrap_or(f64::NAN);
        let einstein = move |x| curve(einstein(x, 2));
        p.series.push(Series::curve(
            "Einstein 1 + 2 phi",
            Mark::Line,
            7,
            range,
            einstein,
        ));
        for (k, &pm) in DISK_PACKINGS.iter().enumerate() {
            let mark = if k == 0 { Mark::Line } else { Mark::Dashed };
            let kd = move |x| curve(krieger_dougherty(x, pm, 2.0));
            let q = move |x| curve(quemada(x, pm));
            let name = |who: &str| format!("{who}, phi_m = {pm}");
            p.series
                .push(Series::curve(name("Krieger-Dougherty"), mark, 4, range, kd));
            p.series
                .push(Series::curve(name("Quemada"), mark, 5, range, q));
        }
        p
    };
    let panels: Vec<Panel> = defs.iter().map(panel).collect();
    write_svg(&format!("{dir}/fig6_viscosity.svg"), &panels, 2, (640, 480))
}

/// The zero-shear check: the spread of `eta_r` between the lowest and every other rate of each
/// kBT and phi, in standard errors (or a sentence saying that each kBT ran at one rate).
pub fn rate_check(rel: &[Relative]) -> String {
    let mut t = String::new();
    for r in rel.iter().filter(|r| !r.is_reference()) {
        let lowest = (rel.iter())
            .filter(|o| o.p.kbt == r.p.kbt && o.p.n_colloids == r.p.n_colloids)
            .min_by(|a, b| a.p.rate.total_cmp(&b.p.rate));
        let Some(low) = lowest.filter(|low| low.p.rate != r.p.rate) else {
            continue;
        };
        let diff = r.eta_r - low.eta_r;
        let se = (r.eta_r_stderr.zip(low.eta_r_stderr))
            .map(|(a, b)| a.hypot(b))
            .filter(|&s| s > 0.0);
        let spread = se.map_or(NO_ERROR_BAR.to_string(), |se| {
            format!("{:.1} standard errors", diff.abs() / se)
        });
        let _ = writeln!(
            t,
            "zero-shear check, kBT {} phi_ex {:.3}: eta_r {} at rate {} against {} at rate {}: difference {diff:+.3} ({spread})",
            r.p.kbt,
            r.phi_ex,
            eta_r_text(r),
            r.p.rate,
            eta_r_text(low),
            low.p.rate,
        );
    }
    if t.is_empty() {
        t.push_str("Zero shear: each kBT was run at one rate (no check between rates here; `--rates A,B` runs one).\n");
    }
    t
}
