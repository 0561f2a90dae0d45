//! The paper's Figs. 5 and 6 as tables and plots: the sheared-suspension studies are runs of the
//! library's `Scene`, reduced with `dpd_core::rheology`; what is here is the flags, the loops
//! over kBT, rate, model and phi, and the CSV, SVG, markdown and JSON of the figures. Shared by
//! `shear_temperature`, `suspension_viscosity` and `paper`.

use super::plot::{write_svg, Mark, Panel, Series};
use super::{cell, fail, or_fail, pm, pm_est, positive, positive_list, progress, write_file};
use super::{Json, List, Outputs, Sampling, ThreadsArg, NO_ERROR_BAR};
use clap::Args;
use dpd_core::bodies::{BodyModel, LayoutKind};
use dpd_core::observe::Estimate;
use dpd_core::rheology::{einstein, krieger_dougherty, quemada, DISK_PACKINGS};
pub use dpd_core::study::{
    percent_error, temperature_runs, viscosity_runs, Hydrodynamic, Relative, Suspensions,
    TemperatureRow,
};
use dpd_core::DpdError;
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
    #[command(flatten)]
    pub outputs: Outputs,
    #[command(flatten)]
    pub threads: ThreadsArg,
    #[command(flatten)]
    pub files: super::RunFiles,
}

/// A study of sheared suspensions from the flags: the library's settings, and the exclusion
/// radius of each kBT (given, or measured by a one-colloid run of `rdf_steps`).
#[derive(Clone, Debug)]
pub struct Study {
    pub s: Suspensions,
    pub r_eff: Vec<f64>,
    pub rdf_steps: u64,
}

impl Study {
    /// From the flags.
    pub fn from_args(a: &SuspensionArgs) -> Study {
        a.sampling.check_steps(a.steps);
        if !a.shape.fits(2) {
            fail(&format!("--shape {}: the suspensions are 2D", a.shape));
        }
        Study {
            s: Suspensions {
                steps: a.steps,
                equilibrate: a.sampling.equilibrate,
                box_length: a.l,
                stiffness: a.stiffness,
                shape: a.shape,
                every: a.sampling.sample_every,
                blocks: a.sampling.blocks(),
                threads: a.threads.get(),
                plan: a.files.sweep(10_000),
                progress: progress::events(),
                ..Suspensions::paper(a.steps, a.sampling.seed)
            },
            r_eff: a.r_eff.as_ref().map_or_else(Vec::new, |l| l.0.clone()),
            rdf_steps: a.rdf_steps,
        }
    }

    /// The exclusion radius at the `k`-th temperature `kbt`: from `--r-eff`, or measured with
    /// the balanced spring colloid (the one radius that defines phi for every model).
    pub fn exclusion_radius(&self, k: usize, kbt: f64) -> f64 {
        if let Some(&r) = self.r_eff.get(k).or(self.r_eff.last()) {
            return r;
        }
        let run = self.s.take_runs(1);
        or_fail(self.s.exclusion_radius(kbt, self.rdf_steps, run))
    }

    /// Check before any work that `phi` with the given radius `r` (`--r-eff`) makes a
    /// suspension that fits the box, or fail in one line naming both flags.
    pub fn check_colloids(&self, phi: f64, r: f64) {
        match self.s.colloids(phi, r) {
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
        if self.r_eff.is_empty() {
            "measured"
        } else {
            "given"
        }
    }

    /// Steps one r_eff measurement takes (0 when given by a flag, or when the caller measures
    /// it, `rdf_steps = 0`, as `paper` does in its Fig. 4).
    pub fn rdf_cost(&self) -> u64 {
        if self.r_eff.is_empty() && self.rdf_steps > 0 {
            self.rdf_steps + 1000
        } else {
            0
        }
    }
}

/// Steps the Fig. 5 study takes (for the progress bar).
pub fn temperature_cost(s: &Suspensions, models: &[BodyModel], phis: &[f64]) -> u64 {
    (s.steps + s.equilibrate) * temperature_runs(models, phis)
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
    for row in &rows {
        progress::println(&temperature_line(row));
    }
    rows
}

/// `"+x.xx ± y.yy"` percent error of `e` (or the error and why it has no error bar).
fn percent_text(e: Estimate, target: f64) -> String {
    match percent_error(e, target) {
        _ if e.blocks == 0 => super::NO_SAMPLES.into(),
        (p, Some(se)) => format!("{p:+.2} ± {se:.2}"),
        (p, None) => format!("{p:+.2} ({NO_ERROR_BAR})"),
    }
}

/// The (domain, solvent, constituents) percent errors of a row as text, "-" without bodies.
fn errors_text(r: &TemperatureRow) -> [String; 3] {
    let c = if r.n_colloids > 0 {
        percent_text(r.constituents, r.kbt_target)
    } else {
        "-".into()
    };
    [
        percent_text(r.domain, r.kbt_target),
        percent_text(r.solvent, r.kbt_target),
        c,
    ]
}

fn temperature_line(r: &TemperatureRow) -> String {
    let [d, s, c] = errors_text(r);
    format!(
        "{:<20} phi {:.3} ({:>2} colloids): kBT error (%) domain {d}, solvent {s}, constituents {c}",
        r.model.name(),
        r.phi,
        r.n_colloids,
    )
}

/// The Fig. 5 rows as a markdown table.
pub fn temperature_markdown(rows: &[TemperatureRow]) -> String {
    let mut t = String::from(
        "| model | phi | colloids | kBT domain | error domain % | error solvent % | error constituents % |\n|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let [d, s, c] = errors_text(r);
        let _ = writeln!(
            t,
            "| {} | {:.3} | {} | {} | {d} | {s} | {c} |",
            r.model.name(),
            r.phi,
            r.n_colloids,
            pm_est(&r.domain, 4),
        );
    }
    t
}

/// One JSON object per Fig. 5 row.
pub fn temperature_json(rows: &[TemperatureRow]) -> Vec<Json> {
    rows.iter()
        .map(|r| {
            let (p, se) = percent_error(r.domain, r.kbt_target);
            let (ps, ses) = percent_error(r.solvent, r.kbt_target);
            let (pc, sec) = percent_error(r.constituents, r.kbt_target);
            let mut j = Json::new();
            j.num("phi", r.phi)
                .num("kbt_target", r.kbt_target)
                .str("model", r.model.name())
                .mean("kbt_domain", &r.domain)
                .num("kbt_error_percent", p)
                .opt("kbt_error_stderr", se, NO_ERROR_BAR)
                .int("n_colloids", r.n_colloids as u64)
                .num("kbt_solvent_error_percent", ps)
                .opt("kbt_solvent_error_stderr", ses, NO_ERROR_BAR);
            if r.n_colloids > 0 {
                j.num("kbt_constituents_error_percent", pc).opt(
                    "kbt_constituents_error_stderr",
                    sec,
                    NO_ERROR_BAR,
                );
            }
            j
        })
        .collect()
}

/// `fig5_temperature.csv` and `fig5_temperature.svg` in `dir`.
pub fn temperature_write(dir: &str, rows: &[TemperatureRow], caption: &str) -> Result<(), String> {
    let mut csv = String::from(
        "model,phi,n_colloids,kbt_target,kbt_domain,kbt_domain_stderr,kbt_solvent,kbt_solvent_stderr,kbt_constituents,kbt_constituents_stderr,note\n",
    );
    for r in rows {
        let has = r.n_colloids > 0;
        let mean = |e: &Estimate, on: bool| cell(Some(e.mean).filter(|_| on && e.blocks > 0));
        let err = |e: &Estimate, on: bool| cell(e.stderr.filter(|_| on));
        let mut notes = Vec::new();
        if !has {
            notes.push("no constituents at phi 0".to_string());
        }
        for (what, e, on) in [
            ("domain", &r.domain, true),
            ("solvent", &r.solvent, true),
            ("constituents", &r.constituents, has),
        ] {
            if on && e.stderr.is_none() {
                notes.push(format!("{what}: {NO_ERROR_BAR}"));
            }
        }
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{},{},{},{}",
            r.model.name(),
            r.phi,
            r.n_colloids,
            r.kbt_target,
            mean(&r.domain, true),
            err(&r.domain, true),
            mean(&r.solvent, true),
            err(&r.solvent, true),
            mean(&r.constituents, has),
            err(&r.constituents, has),
            notes.join("; ")
        );
    }
    write_file(dir, "fig5_temperature.csv", &csv);
    let mut models: Vec<BodyModel> = Vec::new();
    for r in rows {
        if !models.contains(&r.model) {
            models.push(r.model);
        }
    }
    type Pick = fn(&TemperatureRow) -> Estimate;
    let parts: [(&str, Pick); 3] = [
        ("whole domain", |r| r.domain),
        ("solvent", |r| r.solvent),
        ("constituents", |r| r.constituents),
    ];
    let panels: Vec<Panel> = parts
        .iter()
        .map(|(what, pick)| {
            let mut p = Panel::new(
                format!("Fig. 5: kBT error, {what} ({caption})"),
                "area fraction phi (exclusion radius)",
                "error of kBT (%)",
            );
            for (c, m) in models.iter().enumerate() {
                let mut s = Series::new(m.name(), Mark::Points, c);
                s.points = rows
                    .iter()
                    .filter(|r| r.model == *m && (r.n_colloids > 0 || *what != "constituents"))
                    .map(|r| {
                        // no error bar is drawn as none
                        let (e, se) = percent_error(pick(r), r.kbt_target);
                        (r.phi, e, se.unwrap_or(0.0))
                    })
                    .collect();
                p.series.push(s);
            }
            p.series
                .push(Series::curve("exact", Mark::Dashed, 7, (0.0, 0.4), |_| 0.0));
            p
        })
        .collect();
    write_svg(
        &format!("{dir}/fig5_temperature.svg"),
        &panels,
        3,
        (560, 420),
    )
}

/// `r_h ± se` as text, or why there is none.
pub fn radius_text(h: &Hydrodynamic) -> String {
    match &h.fit {
        Ok((r, se)) => pm(*r, *se, 3),
        Err(why) => format!("none: {why}"),
    }
}

/// Steps the Fig. 6 study takes.
pub fn viscosity_cost(study: &Study, kbts: &[f64], rates: &[f64], phis: &[f64]) -> u64 {
    let s = &study.s;
    let references = (kbts.len() * rates.len()) as u64;
    viscosity_runs(kbts, rates, phis) * (s.steps + s.equilibrate)
        + references * s.steps * (s.reference_factor.max(1) - 1)
        + kbts.len() as u64 * study.rdf_cost()
}

/// Fig. 6 ([`dpd_core::study::viscosity_study`]), each point printed.
pub fn viscosity_study(
    s: &Suspensions,
    model: BodyModel,
    kbts: &[f64],
    rates: &[f64],
    phis: &[f64],
    r_eff: &[f64],
) -> Vec<dpd_core::study::EtaPoint> {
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
            or_fail(dpd_core::rheology::fraction_of(2, p.n_colloids, p.r_eff, s.area())),
            pm_est(&p.eta, 3),
            pm_est(&p.kbt_domain, 4),
        ));
    }
    points
}

/// Relative viscosities and hydrodynamic radii ([`dpd_core::study::relative`]).
pub fn relative(
    points: &[dpd_core::study::EtaPoint],
    area: f64,
    dilute_max: f64,
) -> (Vec<Relative>, Vec<Hydrodynamic>) {
    or_fail(dpd_core::study::relative(points, area, dilute_max))
}

/// A reference curve at `phi`, or NaN where it is not defined (the plot drops those points).
fn curve(r: dpd_core::Result<f64>) -> f64 {
    r.unwrap_or(f64::NAN)
}

/// A reference curve's value for a table cell, or "undefined" (beyond its maximum packing).
fn curve_text(r: dpd_core::Result<f64>) -> String {
    match r {
        Ok(v) if v.is_finite() => format!("{v:.3}"),
        _ => "undefined".into(),
    }
}

/// JSON rows, one per run and definition of phi (`exclusion`, and `hydrodynamic` where `r_h`
/// is known).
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

/// JSON rows of the hydrodynamic radii: `r_h` and its error, `null` and a reason where the fit
/// failed.
pub fn hydrodynamic_json(radii: &[Hydrodynamic]) -> Vec<Json> {
    radii
        .iter()
        .map(|h| {
            let mut j = Json::new();
            j.num("kbt", h.kbt)
                .num("shear_rate", h.rate)
                .num("r_eff", h.r_eff);
            match &h.fit {
                Ok((r, se)) => j.num("r_h", *r).opt("r_h_stderr", *se, NO_ERROR_BAR),
                Err(why) => j.opt("r_h", None, why).opt("r_h_stderr", None, why),
            };
            j.int("fit_points", h.points as u64)
                .str("defines_phi_h", h.unused.as_deref().unwrap_or("yes"));
            j
        })
        .collect()
}

/// `eta_r ± se` as a table cell ("1 (reference)" for the fluid).
fn eta_r_text(r: &Relative) -> String {
    if r.is_reference() {
        "1 (reference)".into()
    } else {
        pm(r.eta_r, r.eta_r_stderr, 3)
    }
}

/// Markdown tables: relative viscosity by run, and the hydrodynamic radii.
pub fn viscosity_markdown(rel: &[Relative], radii: &[Hydrodynamic]) -> String {
    let mut t = String::from(
        "| kBT | rate | colloids | phi_ex | phi_h | eta | eta_r | Einstein(phi_ex) | KD 0.82 (phi_ex) |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rel {
        let _ = writeln!(
            t,
            "| {} | {} | {} | {:.3} | {} | {} | {} | {} | {} |",
            r.p.kbt,
            r.p.rate,
            r.p.n_colloids,
            r.phi_ex,
            r.phi_h.map_or("-".into(), |x| format!("{x:.3}")),
            pm_est(&r.p.eta, 3),
            eta_r_text(r),
            curve_text(einstein(r.phi_ex, 2)),
            curve_text(krieger_dougherty(r.phi_ex, DISK_PACKINGS[0], 2.0))
        );
    }
    t.push_str("\n| kBT | rate | r_eff (exclusion) | r_h (dilute Einstein slope) | r_h / r_eff | fit points (phi_ex <=) | defines phi_h |\n|---|---|---|---|---|---|---|\n");
    for h in radii {
        let ratio = match &h.fit {
            Ok((r, _)) => format!("{:.2}", r / h.r_eff),
            Err(_) => "-".into(),
        };
        let fit_range = if h.points > 0 {
            format!("{} ({:.3})", h.points, h.phi_ex_max)
        } else {
            "none".into()
        };
        let _ = writeln!(
            t,
            "| {} | {} | {:.2} | {} | {ratio} | {fit_range} | {} |",
            h.kbt,
            h.rate,
            h.r_eff,
            radius_text(h),
            h.unused.as_deref().unwrap_or("yes"),
        );
    }
    t
}

/// `fig6_viscosity.csv` and `fig6_viscosity.svg` (two panels: phi from the exclusion radius and
/// from the hydrodynamic radius) in `dir`.
pub fn viscosity_write(dir: &str, rel: &[Relative], caption: &str) -> Result<(), String> {
    let mut csv = String::from(
        "kbt,shear_rate,model,n_colloids,r_eff,phi_exclusion,phi_hydrodynamic,eta,eta_stderr,eta_r,eta_r_stderr,note\n",
    );
    for r in rel {
        let mut notes = Vec::new();
        if r.is_reference() {
            notes.push("the reference: eta_r = 1 exactly".to_string());
        }
        if r.phi_h.is_none() {
            notes.push(
                "no phi_hydrodynamic: no r_h measured to 50 % at this kBT and rate".to_string(),
            );
        }
        if r.p.eta.stderr.is_none() || r.eta_r_stderr.is_none() {
            notes.push(NO_ERROR_BAR.to_string());
        }
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{},{},{},{},{}",
            r.p.kbt,
            r.p.rate,
            r.p.model.name(),
            r.p.n_colloids,
            r.p.r_eff,
            r.phi_ex,
            cell(r.phi_h),
            cell(Some(r.p.eta.mean).filter(|_| r.p.eta.blocks > 0)),
            cell(r.p.eta.stderr),
            cell(Some(r.eta_r)),
            cell(r.eta_r_stderr),
            notes.join("; ")
        );
    }
    write_file(dir, "fig6_viscosity.csv", &csv);
    let mut keys: Vec<(f64, f64)> = Vec::new();
    for r in rel {
        if !keys.contains(&(r.p.kbt, r.p.rate)) {
            keys.push((r.p.kbt, r.p.rate));
        }
    }
    type Pick = fn(&Relative) -> Option<f64>;
    let defs: [(&str, Pick); 2] = [
        ("exclusion radius", |r| Some(r.phi_ex)),
        ("hydrodynamic radius", |r| r.phi_h),
    ];
    let panels: Vec<Panel> = defs
        .iter()
        .map(|(what, pick)| {
            let mut p = Panel::new(
                format!("Fig. 6: eta(phi)/eta(0), phi from the {what} ({caption})"),
                &format!("area fraction phi ({what})"),
                "relative viscosity",
            );
            for (c, &(kbt, rate)) in keys.iter().enumerate() {
                let mut s = Series::new(format!("kBT = {kbt}, rate {rate}"), Mark::Points, c);
                s.points = rel
                    .iter()
                    .filter(|r| r.p.kbt == kbt && r.p.rate == rate)
                    .filter_map(|r| {
                        pick(r).map(|phi| (phi, r.eta_r, r.eta_r_stderr.unwrap_or(0.0)))
                    })
                    .collect();
                p.series.push(s);
            }
            // the data's range, not its error bars, sets the axes (0.8 to at most 4)
            let top = rel
                .iter()
                .map(|r| r.eta_r)
                .filter(|x| x.is_finite())
                .fold(2.0, f64::max)
                .min(4.0);
            p.y_range = Some((0.8, top + 0.1));
            let x1 = rel.iter().filter_map(pick).fold(0.1, f64::max);
            let range = (0.0, x1);
            p.series.push(Series::curve(
                "Einstein 1 + 2 phi",
                Mark::Line,
                7,
                range,
                |x| curve(einstein(x, 2)),
            ));
            for (k, &pm) in DISK_PACKINGS.iter().enumerate() {
                let mark = if k == 0 { Mark::Line } else { Mark::Dashed };
                p.series.push(Series::curve(
                    format!("Krieger-Dougherty, phi_m = {pm}"),
                    mark,
                    4,
                    range,
                    move |x| curve(krieger_dougherty(x, pm, 2.0)),
                ));
                p.series.push(Series::curve(
                    format!("Quemada, phi_m = {pm}"),
                    mark,
                    5,
                    range,
                    move |x| curve(quemada(x, pm)),
                ));
            }
            p
        })
        .collect();
    write_svg(&format!("{dir}/fig6_viscosity.svg"), &panels, 2, (640, 480))
}

/// The zero-shear check: for each kBT and phi run at more than one rate, the spread of `eta_r`
/// between the lowest and every other rate in standard errors (a sentence saying so where
/// every kBT was run at one rate).
pub fn rate_check(rel: &[Relative]) -> String {
    let mut t = String::new();
    for r in rel.iter().filter(|r| !r.is_reference()) {
        let lowest = rel
            .iter()
            .filter(|o| o.p.kbt == r.p.kbt && o.p.n_colloids == r.p.n_colloids)
            .min_by(|a, b| a.p.rate.total_cmp(&b.p.rate));
        let Some(low) = lowest else { continue };
        if low.p.rate == r.p.rate {
            continue;
        }
        let diff = r.eta_r - low.eta_r;
        let se = r
            .eta_r_stderr
            .zip(low.eta_r_stderr)
            .map(|(a, b)| a.hypot(b))
            .filter(|&s| s > 0.0);
        let spread = match se {
            Some(se) => format!("{:.1} standard errors", diff.abs() / se),
            None => NO_ERROR_BAR.to_string(),
        };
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
