//! Paper Fig. 6: relative viscosity `eta(phi) / eta(0)` of a sheared suspension, with the area
//! fraction from the exclusion radius and from the hydrodynamic radius (dilute Einstein slope),
//! against the Einstein, Krieger-Dougherty and Quemada curves. Shared by
//! `suspension_viscosity` and `paper`.

use super::colloid::Model;
use super::plot::{write_svg, Mark, Panel, Series};
use super::suspension::{area_fraction, colloids_for, run, Study};
use super::{progress, write_file, Json};
use dpd_core::observe::Estimate;
use std::f64::consts::PI;
use std::fmt::Write as _;

/// Maximum packings of disks for the reference curves: random close packing and hexagonal.
pub const PHI_MAX: [f64; 2] = [0.82, 0.9069];

/// Einstein in 2D: `eta_r = 1 + 2 phi` (intrinsic viscosity 2 for disks).
pub fn einstein(phi: f64) -> f64 {
    1.0 + 2.0 * phi
}

/// Krieger-Dougherty with `[eta] = 2`: `(1 - phi/phi_m)^(-2 phi_m)`.
pub fn krieger_dougherty(phi: f64, phi_m: f64) -> f64 {
    (1.0 - phi / phi_m).powf(-2.0 * phi_m)
}

/// Quemada: `(1 - phi/phi_m)^-2`.
pub fn quemada(phi: f64, phi_m: f64) -> f64 {
    (1.0 - phi / phi_m).powi(-2)
}

/// One sheared run's viscosity.
#[derive(Clone, Copy, Debug)]
pub struct EtaPoint {
    pub kbt: f64,
    pub rate: f64,
    pub model: Model,
    pub n_colloids: usize,
    /// Exclusion radius at this kBT (defines `phi_ex`).
    pub r_eff: f64,
    /// `-<P_xy> / rate` (full virial).
    pub eta: Estimate,
    pub kbt_domain: Estimate,
    /// Shear rate measured from the velocity profile, and its standard error.
    pub rate_measured: (f64, f64),
}

/// A point relative to the fluid (`n_colloids = 0`) at the same kBT and rate.
#[derive(Clone, Copy, Debug)]
pub struct Relative {
    pub p: EtaPoint,
    pub phi_ex: f64,
    /// `phi_h = N_c pi r_h^2 / A`, once `r_h` is known for this kBT and rate.
    pub phi_h: Option<f64>,
    pub eta_r: f64,
    /// Errors of both viscosities propagated: `eta_r sqrt((se/eta)^2 + (se_0/eta_0)^2)`.
    pub eta_r_stderr: f64,
}

/// The hydrodynamic radius from the dilute Einstein slope at one kBT and rate.
#[derive(Clone, Copy, Debug)]
pub struct Hydrodynamic {
    pub kbt: f64,
    pub rate: f64,
    pub r_h: f64,
    pub r_h_stderr: f64,
    /// Largest `phi_ex` used in the fit, and the number of suspension points.
    pub phi_ex_max: f64,
    pub points: usize,
}

/// Steps the study takes.
pub fn cost(study: &Study, kbts: &[f64], rates: &[f64], phis: &[f64]) -> u64 {
    let runs = (kbts.len() * rates.len() * phis.len()) as u64;
    runs * (study.steps + study.equilibrate) + kbts.len() as u64 * study.rdf_cost()
}

/// Run `model` at every kBT, rate and area fraction (`phi` from the exclusion radius; phi = 0
/// is always run, as the reference). `r_eff` per kBT is given or measured (`Study`).
pub fn study(
    s: &Study,
    model: Model,
    kbts: &[f64],
    rates: &[f64],
    phis: &[f64],
    r_eff: &[f64],
) -> dpd_core::Result<Vec<EtaPoint>> {
    let mut out = Vec::new();
    let mut phis = phis.to_vec();
    if !phis.contains(&0.0) {
        phis.insert(0, 0.0);
    }
    for (k, &kbt) in kbts.iter().enumerate() {
        let r = r_eff[k];
        for &rate in rates {
            for &phi in &phis {
                let n = colloids_for(phi, r, s.area());
                progress::message(&format!("Fig. 6: kBT = {kbt}, rate {rate}, phi = {phi}"));
                let m = run(s.run(kbt, rate, model, n, r))?;
                let fit = m.profile.fit(s.blocks);
                let p = EtaPoint {
                    kbt,
                    rate,
                    model,
                    n_colloids: n,
                    r_eff: r,
                    eta: m.viscosity(rate, s.blocks),
                    kbt_domain: m.kbt_domain.estimate(s.blocks),
                    rate_measured: (fit.slope, fit.slope_stderr.unwrap_or(f64::NAN)),
                };
                progress::println(&format!(
                    "kBT {kbt} rate {rate} {:>2} colloids (phi_ex {:.3}): eta = {:.3} ± {:.3}, kBT {:.4}, measured rate {:.4} ± {:.4}",
                    n,
                    area_fraction(n, r, s.area()),
                    p.eta.mean,
                    p.eta.stderr.unwrap_or(f64::NAN),
                    p.kbt_domain.mean,
                    fit.slope,
                    fit.slope_stderr.unwrap_or(f64::NAN)
                ));
                out.push(p);
            }
        }
    }
    Ok(out)
}

/// Relative viscosities against the fluid at the same kBT and rate; `phi_h` is filled from the
/// hydrodynamic radius of each kBT and rate fitted on the points with `phi_ex <= dilute_max`,
/// where that radius is known to better than 50 % (the radii are returned either way).
pub fn relative(
    points: &[EtaPoint],
    area: f64,
    dilute_max: f64,
) -> (Vec<Relative>, Vec<Hydrodynamic>) {
    let mut rel = Vec::new();
    for p in points {
        let Some(f) = points
            .iter()
            .find(|f| f.n_colloids == 0 && f.kbt == p.kbt && f.rate == p.rate)
        else {
            continue;
        };
        let eta_r = p.eta.mean / f.eta.mean;
        let se = if p.n_colloids == 0 {
            0.0
        } else {
            eta_r.abs()
                * ((p.eta.stderr.unwrap_or(f64::NAN) / p.eta.mean).powi(2)
                    + (f.eta.stderr.unwrap_or(f64::NAN) / f.eta.mean).powi(2))
                .sqrt()
        };
        rel.push(Relative {
            p: *p,
            phi_ex: area_fraction(p.n_colloids, p.r_eff, area),
            phi_h: None,
            eta_r,
            eta_r_stderr: se,
        });
    }
    let mut radii = Vec::new();
    for f in points.iter().filter(|f| f.n_colloids == 0) {
        if let Some(h) = hydrodynamic_radius(points, f, area, dilute_max) {
            // phi_h only where the slope is measured (r_h to better than 50 %)
            let measured = h.r_h_stderr.is_finite() && h.r_h_stderr < 0.5 * h.r_h;
            for r in rel
                .iter_mut()
                .filter(|r| measured && r.p.kbt == f.kbt && r.p.rate == f.rate)
            {
                r.phi_h = Some(area_fraction(r.p.n_colloids, h.r_h, area));
            }
            radii.push(h);
        }
    }
    (rel, radii)
}

/// The dilute Einstein slope: `eta_r - 1 = 2 phi_h = (2 pi r_h^2 / A) N_c`, fitted through the
/// origin (least squares in `N_c`) on the suspensions with `phi_ex <= dilute_max` at the fluid
/// `f`'s kBT and rate. The slope's error carries the suspensions' errors and, correlated over
/// all points, the fluid's.
pub fn hydrodynamic_radius(
    points: &[EtaPoint],
    f: &EtaPoint,
    area: f64,
    dilute_max: f64,
) -> Option<Hydrodynamic> {
    let pts: Vec<&EtaPoint> = points
        .iter()
        .filter(|p| p.kbt == f.kbt && p.rate == f.rate && p.n_colloids > 0)
        .filter(|p| area_fraction(p.n_colloids, p.r_eff, area) <= dilute_max + 1e-9)
        .collect();
    if pts.is_empty() {
        return None;
    }
    let eta0 = f.eta.mean;
    let sxx: f64 = pts.iter().map(|p| (p.n_colloids as f64).powi(2)).sum();
    let sxy: f64 = pts
        .iter()
        .map(|p| p.n_colloids as f64 * (p.eta.mean / eta0 - 1.0))
        .sum();
    let slope = sxy / sxx;
    // d slope / d eta_k = x_k / (eta0 sxx); d slope / d eta0 = -sum x_k eta_k / (eta0^2 sxx)
    let var_k: f64 = pts
        .iter()
        .map(|p| (p.n_colloids as f64 * p.eta.stderr.unwrap_or(f64::NAN) / (eta0 * sxx)).powi(2))
        .sum();
    let d0: f64 = pts
        .iter()
        .map(|p| p.n_colloids as f64 * p.eta.mean)
        .sum::<f64>()
        / (eta0 * eta0 * sxx);
    let slope_se = (var_k + (d0 * f.eta.stderr.unwrap_or(f64::NAN)).powi(2)).sqrt();
    let r_h = (slope.max(0.0) * area / (2.0 * PI)).sqrt();
    // r_h = sqrt(c slope): dr/dslope = r_h / (2 slope)
    let r_h_se = if slope > 0.0 {
        r_h * slope_se / (2.0 * slope)
    } else {
        f64::NAN
    };
    Some(Hydrodynamic {
        kbt: f.kbt,
        rate: f.rate,
        r_h,
        r_h_stderr: r_h_se,
        phi_ex_max: pts
            .iter()
            .map(|p| area_fraction(p.n_colloids, p.r_eff, area))
            .fold(0.0, f64::max),
        points: pts.len(),
    })
}

/// JSON rows `{phi, phi_definition, kbt_target, eta, eta_r, eta_r_stderr, shear_rate}`, one
/// per run and definition of phi (`exclusion`, and `hydrodynamic` where `r_h` is known).
pub fn json_rows(rel: &[Relative]) -> Vec<String> {
    let mut rows = Vec::new();
    for r in rel {
        let defs = [("exclusion", Some(r.phi_ex)), ("hydrodynamic", r.phi_h)];
        for (def, phi) in defs {
            let Some(phi) = phi else { continue };
            let mut j = Json::new();
            j.num("phi", phi)
                .str("phi_definition", def)
                .num("kbt_target", r.p.kbt)
                .num("eta", r.p.eta.mean)
                .num("eta_r", r.eta_r)
                .num("eta_r_stderr", r.eta_r_stderr)
                .num("shear_rate", r.p.rate)
                .num("eta_stderr", r.p.eta.stderr.unwrap_or(f64::NAN))
                .int("n_colloids", r.p.n_colloids as u64)
                .str("model", r.p.model.name());
            rows.push(j.finish());
        }
    }
    rows
}

/// Markdown tables: relative viscosity by run, and the hydrodynamic radii.
pub fn markdown(rel: &[Relative], radii: &[Hydrodynamic]) -> String {
    let mut t = String::from(
        "| kBT | rate | colloids | phi_ex | phi_h | eta | eta_r | Einstein(phi_ex) | KD 0.82 (phi_ex) |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rel {
        let _ = writeln!(
            t,
            "| {} | {} | {} | {:.3} | {} | {:.3} ± {:.3} | {:.3} ± {:.3} | {:.3} | {:.3} |",
            r.p.kbt,
            r.p.rate,
            r.p.n_colloids,
            r.phi_ex,
            r.phi_h.map_or("-".into(), |x| format!("{x:.3}")),
            r.p.eta.mean,
            r.p.eta.stderr.unwrap_or(f64::NAN),
            r.eta_r,
            r.eta_r_stderr,
            einstein(r.phi_ex),
            krieger_dougherty(r.phi_ex, PHI_MAX[0])
        );
    }
    t.push_str("\n| kBT | rate | r_eff (exclusion) | r_h (dilute Einstein slope) | r_h / r_eff | fit points (phi_ex <=) |\n|---|---|---|---|---|---|\n");
    for h in radii {
        let r_eff = rel
            .iter()
            .find(|r| r.p.kbt == h.kbt)
            .map_or(f64::NAN, |r| r.p.r_eff);
        let _ = writeln!(
            t,
            "| {} | {} | {:.2} | {:.3} ± {:.3} | {:.2} | {} ({:.3}) |",
            h.kbt,
            h.rate,
            r_eff,
            h.r_h,
            h.r_h_stderr,
            h.r_h / r_eff,
            h.points,
            h.phi_ex_max
        );
    }
    t
}

/// `fig6_viscosity.csv` and `fig6_viscosity.svg` (two panels: phi from the exclusion radius and
/// from the hydrodynamic radius) in `dir`.
pub fn write(dir: &str, rel: &[Relative], caption: &str) -> Result<(), String> {
    let mut csv = String::from(
        "kbt,shear_rate,model,n_colloids,r_eff,phi_exclusion,phi_hydrodynamic,eta,eta_stderr,eta_r,eta_r_stderr\n",
    );
    for r in rel {
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{},{},{},{}",
            r.p.kbt,
            r.p.rate,
            r.p.model.name(),
            r.p.n_colloids,
            r.p.r_eff,
            r.phi_ex,
            r.phi_h.map_or(String::new(), |x| x.to_string()),
            r.p.eta.mean,
            r.p.eta.stderr.unwrap_or(f64::NAN),
            r.eta_r,
            r.eta_r_stderr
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
                    .filter_map(|r| pick(r).map(|phi| (phi, r.eta_r, r.eta_r_stderr)))
                    .collect();
                p.series.push(s);
            }
            // the data's range, not its error bars, sets the axes (0.8 to at most 4)
            let top = rel.iter().map(|r| r.eta_r).fold(2.0, f64::max).min(4.0);
            p.y_range = Some((0.8, top + 0.1));
            let x1 = rel.iter().filter_map(pick).fold(0.1, f64::max);
            let range = (0.0, x1);
            p.series.push(Series::curve(
                "Einstein 1 + 2 phi",
                Mark::Line,
                7,
                range,
                einstein,
            ));
            for (k, &pm) in PHI_MAX.iter().enumerate() {
                let mark = if k == 0 { Mark::Line } else { Mark::Dashed };
                p.series.push(Series::curve(
                    format!("Krieger-Dougherty, phi_m = {pm}"),
                    mark,
                    4,
                    range,
                    move |x| krieger_dougherty(x, pm),
                ));
                p.series.push(Series::curve(
                    format!("Quemada, phi_m = {pm}"),
                    mark,
                    5,
                    range,
                    move |x| quemada(x, pm),
                ));
            }
            p
        })
        .collect();
    write_svg(&format!("{dir}/fig6_viscosity.svg"), &panels, 2, (640, 480))
}

/// The zero-shear check: for each kBT and phi run at more than one rate, the spread of `eta_r`
/// between the lowest and every other rate in standard errors.
pub fn rate_check(rel: &[Relative]) -> String {
    let mut t = String::new();
    for r in rel.iter().filter(|r| r.p.n_colloids > 0) {
        let lowest = rel
            .iter()
            .filter(|o| o.p.kbt == r.p.kbt && o.p.n_colloids == r.p.n_colloids)
            .min_by(|a, b| a.p.rate.total_cmp(&b.p.rate));
        let Some(low) = lowest else { continue };
        if low.p.rate == r.p.rate {
            continue;
        }
        let diff = r.eta_r - low.eta_r;
        let se = (r.eta_r_stderr.powi(2) + low.eta_r_stderr.powi(2)).sqrt();
        let _ = writeln!(
            t,
            "zero-shear check, kBT {} phi_ex {:.3}: eta_r {:.3} ± {:.3} at rate {} against {:.3} ± {:.3} at rate {}: difference {:+.3} ({:.1} standard errors)",
            r.p.kbt,
            r.phi_ex,
            r.eta_r,
            r.eta_r_stderr,
            r.p.rate,
            low.eta_r,
            low.eta_r_stderr,
            low.p.rate,
            diff,
            diff.abs() / se
        );
    }
    t
}
