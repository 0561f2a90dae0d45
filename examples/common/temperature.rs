//! Paper Fig. 5: the temperature of a sheared suspension against its area fraction, for the
//! spring colloid (both site policies) and the frozen colloid. Shared by `shear_temperature`
//! and `paper`.

use super::colloid::Model;
use super::plot::{write_svg, Mark, Panel, Series};
use super::suspension::{area_fraction, colloids_for, run, Study};
use super::{progress, write_file, Json};
use dpd_core::observe::Estimate;
use std::fmt::Write as _;

/// Image speed of the paper's Fig. 5 (`U = 0.5` over a box of 10: shear rate 0.05).
pub const PAPER_RATE: f64 = 0.05;

/// One run's temperatures.
#[derive(Clone, Copy, Debug)]
pub struct TemperatureRow {
    /// Area fraction `N_c pi r_eff^2 / A` of the whole number of colloids run.
    pub phi: f64,
    pub n_colloids: usize,
    pub model: Model,
    pub kbt_target: f64,
    pub domain: Estimate,
    pub solvent: Estimate,
    pub constituents: Estimate,
}

/// `100 (x - target) / target` with its standard error.
pub fn percent_error(e: Estimate, target: f64) -> (f64, f64) {
    (
        100.0 * (e.mean - target) / target,
        100.0 * e.stderr.unwrap_or(f64::NAN) / target,
    )
}

/// Steps the study takes (for the progress bar).
pub fn cost(study: &Study, models: &[Model], phis: &[f64]) -> u64 {
    (study.steps + study.equilibrate) * (models.len() * phis.len()) as u64
}

/// Run every model at every area fraction at `kbt`, with `phi` defined by `r_eff`.
pub fn study(
    s: &Study,
    kbt: f64,
    r_eff: f64,
    models: &[Model],
    phis: &[f64],
) -> dpd_core::Result<Vec<TemperatureRow>> {
    let mut rows = Vec::new();
    for &model in models {
        for &phi in phis {
            let n = colloids_for(phi, r_eff, s.area());
            progress::message(&format!("Fig. 5: {} phi = {phi}", model.name()));
            let m = run(s.run(kbt, PAPER_RATE, model, n, r_eff))?;
            let row = TemperatureRow {
                phi: area_fraction(n, r_eff, s.area()),
                n_colloids: n,
                model,
                kbt_target: kbt,
                domain: m.kbt_domain.estimate(s.blocks),
                solvent: m.kbt_solvent.estimate(s.blocks),
                constituents: m.kbt_constituents.estimate(s.blocks),
            };
            progress::println(&line(&row));
            rows.push(row);
        }
    }
    Ok(rows)
}

/// `"+x.xx ± y.yy"` percent error of `e`.
fn percent_text(e: Estimate, target: f64) -> String {
    let (p, se) = percent_error(e, target);
    format!("{p:+.2} ± {se:.2}")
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

fn line(r: &TemperatureRow) -> String {
    let [d, s, c] = errors_text(r);
    format!(
        "{:<20} phi {:.3} ({:>2} colloids): kBT error (%) domain {d}, solvent {s}, constituents {c}",
        r.model.name(),
        r.phi,
        r.n_colloids,
    )
}

/// The rows as a markdown table.
pub fn markdown(rows: &[TemperatureRow]) -> String {
    let mut t = String::from(
        "| model | phi | colloids | kBT domain | error domain % | error solvent % | error constituents % |\n|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let [d, s, c] = errors_text(r);
        let _ = writeln!(
            t,
            "| {} | {:.3} | {} | {:.4} ± {:.4} | {d} | {s} | {c} |",
            r.model.name(),
            r.phi,
            r.n_colloids,
            r.domain.mean,
            r.domain.stderr.unwrap_or(f64::NAN),
        );
    }
    t
}

/// One JSON object per row: `{phi, kbt_target, model, kbt_domain, kbt_error_percent,
/// kbt_error_stderr}` plus the solvent and constituent errors.
pub fn json_rows(rows: &[TemperatureRow]) -> Vec<String> {
    rows.iter()
        .map(|r| {
            let (p, se) = percent_error(r.domain, r.kbt_target);
            let (ps, ses) = percent_error(r.solvent, r.kbt_target);
            let (pc, sec) = percent_error(r.constituents, r.kbt_target);
            let mut j = Json::new();
            j.num("phi", r.phi)
                .num("kbt_target", r.kbt_target)
                .str("model", r.model.name())
                .num("kbt_domain", r.domain.mean)
                .num("kbt_error_percent", p)
                .num("kbt_error_stderr", se)
                .int("n_colloids", r.n_colloids as u64)
                .num("kbt_solvent_error_percent", ps)
                .num("kbt_solvent_error_stderr", ses);
            if r.n_colloids > 0 {
                j.num("kbt_constituents_error_percent", pc)
                    .num("kbt_constituents_error_stderr", sec);
            }
            j.finish()
        })
        .collect()
}

/// `fig5_temperature.csv` and `fig5_temperature.svg` (three panels: domain, solvent,
/// constituents) in `dir`.
pub fn write(dir: &str, rows: &[TemperatureRow], caption: &str) -> Result<(), String> {
    let mut csv = String::from(
        "model,phi,n_colloids,kbt_target,kbt_domain,kbt_domain_stderr,kbt_solvent,kbt_solvent_stderr,kbt_constituents,kbt_constituents_stderr\n",
    );
    for r in rows {
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{},{},{}",
            r.model.name(),
            r.phi,
            r.n_colloids,
            r.kbt_target,
            r.domain.mean,
            r.domain.stderr.unwrap_or(f64::NAN),
            r.solvent.mean,
            r.solvent.stderr.unwrap_or(f64::NAN),
            r.constituents.mean,
            r.constituents.stderr.unwrap_or(f64::NAN)
        );
    }
    write_file(dir, "fig5_temperature.csv", &csv);
    let mut models: Vec<Model> = Vec::new();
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
                        let (e, se) = percent_error(pick(r), r.kbt_target);
                        (r.phi, e, se)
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
