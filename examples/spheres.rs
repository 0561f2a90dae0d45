//! Beyond the paper: 3D suspensions of spherical spring colloids in the standard DPD fluid, and
//! what the 2D study left open at kBT = 0.5. The runs are the scene files of
//! `examples/scenes/spheres/` and `examples/scenes/kbt0.5/` (each readable and runnable alone
//! with the `run` example); this example runs those whose results are missing (`--run`,
//! continuing any that were interrupted from their checkpoints) and then reads every scene's
//! CSV and writes the tables and figures:
//!
//! - the fluid's viscosity at s = 2 (two rates) and s = 1/2;
//! - per sphere layout: sites, exclusion radius (g >= 0.01), self-diffusion D of one sphere,
//!   hydrodynamic radius from the dilute Einstein slope `eta_r = 1 + 2.5 phi_h`, the leak check,
//!   and the calibration line `r_h = c0 + c1 R`;
//! - eta_r(phi) of the spring and frozen spheres at two shear rates, phi from r_h and from
//!   r_ex, with the Peclet number `rate r_h^2 / D` and the particle Reynolds number
//!   `rho rate r_h^2 / eta_0` of each point, against Einstein, Batchelor, Krieger-Dougherty and
//!   Quemada (phi_m = 0.64) and the best-fit phi_m of each;
//! - Fig. 5 in 3D: the kBT error of the domain, the solvent and the constituents against phi;
//! - 2D, kBT = 0.5: the ring calibration and the zero-shear plateau of the paper's colloid.
//!
//! ```text
//! cargo run --release --example spheres -- --run --out docs/spheres
//! cargo run --release --example spheres -- --out target/spheres/report   # tables from the CSVs
//! ```

mod common;

use clap::Parser;
use common::plot::{Mark, Panel, Series, write_svg};
use common::{StudyArgs, fail, or_fail, pm, write_file};
use dpd_core::bodies::weighted_line;
use dpd_core::observe::Estimate;
use dpd_core::rheology::{
    DilutePoint, INTRINSIC_3D, PackingCurve, PackingFit, SPHERE_RANDOM_CLOSE_PACKING, batchelor,
    einstein, fit_max_packing, fraction_of, hydrodynamic_radius, krieger_dougherty, quemada,
};
use dpd_core::scene::{RunReport, Scene, SceneReport};
use std::collections::HashMap;
use std::fmt::Write as _;

/// The 3D sphere study and the 2D kBT = 0.5 study: run the scene files, then tabulate.
#[derive(Parser, Debug)]
#[command(about, allow_negative_numbers = true)]
struct Cli {
    #[command(flatten)]
    study: StudyArgs,
    /// Where the tables (tables.md, CSV) and figures (SVG) go.
    #[arg(long, default_value = "target/spheres/report")]
    out: String,
}

/// The scenes, by file (relative to `--scenes`).
const SIZES: [(&str, f64); 3] = [
    ("spheres/size_r0.6.toml", 0.6),
    ("spheres/size_r1.0.toml", 1.0),
    ("spheres/size_r1.4.toml", 1.4),
];
const DILUTE: [(&str, f64); 2] = [
    ("spheres/dilute_r1.0.toml", 1.0),
    ("spheres/dilute_r1.4.toml", 1.4),
];
/// The eta_r(phi) sweeps of filled-sphere:0.6: (file, model, rate).
const SWEEPS: [(&str, &str, f64); 4] = [
    ("spheres/viscosity_spring_rate0.05.toml", "spring", 0.05),
    ("spheres/viscosity_spring_rate0.2.toml", "spring", 0.2),
    ("spheres/viscosity_frozen_rate0.05.toml", "frozen", 0.05),
    ("spheres/viscosity_frozen_rate0.2.toml", "frozen", 0.2),
];
const FLUID_S_HALF: &str = "spheres/fluid_s0.5.toml";
const RINGS: [(&str, usize, f64); 3] = [
    ("kbt0.5/ring_r0.25.toml", 6, 0.25),
    ("kbt0.5/ring_r0.35.toml", 8, 0.35),
    ("kbt0.5/ring_r0.5.toml", 12, 0.5),
];
const PLATEAU: [(&str, f64); 2] = [
    ("kbt0.5/plateau_rate0.025.toml", 0.025),
    ("kbt0.5/plateau_rate0.05.toml", 0.05),
];

/// One row of a scene's CSV, by column.
type Row = HashMap<String, f64>;

/// A scene and the rows of its CSV.
struct Results {
    scene: Scene,
    rows: Vec<Row>,
}

impl Results {
    fn est(row: &Row, key: &str) -> Option<Estimate> {
        row.get(key).map(|&mean| Estimate {
            mean,
            stderr: row.get(&format!("{key}_stderr")).copied(),
            blocks: 20,
        })
    }
    fn fluid(&self) -> Option<&Row> {
        self.rows.iter().find(|r| r.get("n_bodies") == Some(&0.0))
    }
    fn suspensions(&self) -> impl Iterator<Item = &Row> {
        self.rows.iter().filter(|r| r.get("n_bodies") != Some(&0.0))
    }
    fn eta0(&self) -> Option<Estimate> {
        self.fluid().and_then(|r| Self::est(r, "viscosity"))
    }
    /// The dilute fit of r_h on the runs at nominal phi <= 0.12.
    fn hydrodynamic(&self) -> Option<(f64, Option<f64>)> {
        let eta0 = self.eta0()?;
        let points: Vec<DilutePoint> = self
            .suspensions()
            .filter(|r| r.get("fraction").is_some_and(|&f| f <= 0.12 + 1e-9))
            .filter_map(|r| {
                Some(DilutePoint {
                    n_bodies: *r.get("n_bodies")? as usize,
                    eta: Self::est(r, "viscosity")?,
                })
            })
            .collect();
        hydrodynamic_radius(self.scene.dim, self.scene.volume(), &points, eta0)
            .ok()
            .map(|h| (h.radius, h.radius_stderr))
    }
}

/// A run's report as a row of named numbers (an estimate `x` as `x` and `x_stderr`).
fn row(r: &RunReport) -> Row {
    let mut row = Row::new();
    let mut est = |k: &str, e: Option<&Estimate>| {
        if let Some(e) = e {
            row.insert(k.to_string(), e.mean);
            if let Some(se) = e.stderr {
                row.insert(format!("{k}_stderr"), se);
            }
        }
    };
    est("kbt", Some(&r.kbt));
    est("pressure", Some(&r.pressure));
    est("viscosity", r.viscosity.as_ref());
    est("relative_viscosity", r.relative_viscosity.as_ref());
    est("kbt_solvent", r.kbt_solvent.as_ref());
    est("kbt_constituents", r.kbt_constituents.as_ref());
    est("diffusion", r.diffusion.as_ref());
    let mut put = |k: &str, x: Option<f64>| {
        if let Some(x) = x {
            row.insert(k.to_string(), x);
        }
    };
    put("n_bodies", Some(r.n_bodies as f64));
    put("n_particles", Some(r.n_particles as f64));
    put("fraction", r.fraction);
    put("exclusion_radius", r.exclusion_radius);
    put("excess_volume", r.excess_volume);
    put("leak_samples", r.leaks.as_ref().map(|l| l.samples() as f64));
    put(
        "leaking_samples",
        r.leaks.as_ref().map(|l| l.leaking_samples() as f64),
    );
    row
}

/// The rows of the report at `path` (`None`: no report there yet).
fn read_report(path: &str) -> Option<Vec<Row>> {
    let text = std::fs::read_to_string(path).ok()?;
    let report = or_fail(SceneReport::from_json(&text, path));
    Some(report.runs.iter().map(row).collect())
}

/// Load a scene, run it when asked and its report is missing, and read its report.
fn load(cli: &Cli, file: &str) -> Option<Results> {
    let (scene, rows) = cli.study.load(file, read_report)?;
    Some(Results { scene, rows })
}

fn opt(x: Option<f64>, prec: usize) -> String {
    x.filter(|x| x.is_finite())
        .map_or("-".into(), |x| format!("{x:.prec$}"))
}

fn est_cell(e: Option<Estimate>, prec: usize) -> String {
    e.map_or("-".into(), |e| pm(e.mean, e.stderr, prec))
}

/// A sphere's measured size.
#[derive(Clone, Copy, Debug, Default)]
struct Size {
    shell: f64,
    exclusion: Option<f64>,
    diffusion: Option<Estimate>,
    hydrodynamic: Option<(f64, Option<f64>)>,
}

fn packing_cell(f: Result<PackingFit, dpd_core::DpdError>) -> String {
    match f {
        Ok(f) => format!(
            "{} (chi^2 {:.1} / {} points)",
            f.stderr
                .map_or(format!("{:.3} (unbounded)", f.phi_m), |s| pm(
                    f.phi_m,
                    Some(s),
                    3
                )),
            f.chi2,
            f.points
        ),
        Err(_) => "-".into(),
    }
}

fn main() {
    let cli: Cli = common::parse();
    let mut md = String::from("# 3D spheres and 2D kBT = 0.5: the tables\n\n");
    let _ = writeln!(
        md,
        "Written by `cargo run --release --example spheres`, from the scene files in `examples/scenes/spheres/` and `examples/scenes/kbt0.5/` (each states its run lengths). Errors are one standard error from 20 block averages.\n"
    );

    // --- sizes
    let mut sizes: Vec<Size> = Vec::new();
    let size_runs: Vec<Option<Results>> = SIZES.iter().map(|(f, _)| load(&cli, f)).collect();
    let dilute_runs: Vec<Option<Results>> = DILUTE.iter().map(|(f, _)| load(&cli, f)).collect();
    let sweeps: Vec<Option<Results>> = SWEEPS.iter().map(|(f, _, _)| load(&cli, f)).collect();
    let s_half = load(&cli, FLUID_S_HALF);
    for (k, (_, shell)) in SIZES.iter().enumerate() {
        let row = size_runs[k].as_ref().and_then(|r| r.rows.first());
        let hydro = match shell {
            // filled-sphere:0.6 from its spring sweep at the lower rate
            x if (*x - 0.6).abs() < 1e-9 => sweeps[0].as_ref().and_then(Results::hydrodynamic),
            x => DILUTE
                .iter()
                .position(|d| (d.1 - x).abs() < 1e-9)
                .and_then(|j| dilute_runs[j].as_ref())
                .and_then(Results::hydrodynamic),
        };
        sizes.push(Size {
            shell: *shell,
            exclusion: row.and_then(|r| r.get("exclusion_radius").copied()),
            diffusion: row.and_then(|r| Results::est(r, "diffusion")),
            hydrodynamic: hydro,
        });
    }

    // --- the fluid
    md.push_str("## The 3D standard fluid (density 3, a = 25, sigma = 3, kBT = 1, dt = 0.01)\n\n| weight | shear rate | eta | kBT |\n|---|---|---|---|\n");
    let mut fluid_csv = String::from("s,rate,eta,eta_stderr,kbt,kbt_stderr\n");
    let mut fluid_row = |s: f64, rate: f64, r: Option<&Results>| {
        if let Some(row) = r.and_then(|r| r.fluid()) {
            let eta = Results::est(row, "viscosity");
            let kbt = Results::est(row, "kbt");
            let _ = writeln!(
                md,
                "| s = {s} | {rate} | {} | {} |",
                est_cell(eta, 4),
                est_cell(kbt, 5)
            );
            let e = |x: Option<Estimate>| {
                x.map_or(",".into(), |e| {
                    format!("{},{}", e.mean, e.stderr.unwrap_or(f64::NAN))
                })
            };
            let _ = writeln!(fluid_csv, "{s},{rate},{},{}", e(eta), e(kbt));
        }
    };
    fluid_row(2.0, 0.05, sweeps[0].as_ref());
    fluid_row(2.0, 0.2, sweeps[1].as_ref());
    fluid_row(0.5, 0.2, s_half.as_ref());
    md.push('\n');

    // --- sizes table and calibration
    let eta0_low = sweeps[0].as_ref().and_then(Results::eta0);
    md.push_str("## The size of a sphere\n\n`filled-sphere:R` is the geodesic shell of radius R at site spacing 0.55 (`sphere:R`) with inner shells every 0.55 and a centre site, which keep the solvent out (the hollow shells let it in under shear: docs/spheres.md). Exclusion radius from the solvent's g(q) around one sphere (g >= 0.01, box 8, 100,000 steps); D from the same run (periodic box 8, no finite-size correction); r_h from the dilute slope at rate 0.05 (fluid and phi_ex about 0.05 and 0.1; filled-sphere:0.6 from its eta_r sweep).\n\n| layout | sites | r_ex | D | r_h | r_h / r_ex | solvent inside (samples) |\n|---|---|---|---|---|---|---|\n");
    let mut calibration = Vec::new();
    for (k, s) in sizes.iter().enumerate() {
        let sites = dpd_core::bodies::SiteLayout::<dpd_core::geometry::D3>::filled_sphere(s.shell)
            .map_or(0, |l| l.len());
        let leak = size_runs[k]
            .as_ref()
            .and_then(|r| r.rows.first())
            .map_or("-".into(), |r| {
                format!(
                    "{} of {}",
                    r.get("leaking_samples").copied().unwrap_or(f64::NAN),
                    r.get("leak_samples").copied().unwrap_or(f64::NAN)
                )
            });
        let rh = s.hydrodynamic.map(|(r, se)| pm(r, se, 3));
        let ratio = match (s.hydrodynamic, s.exclusion) {
            (Some((h, _)), Some(x)) => Some(h / x),
            _ => None,
        };
        let _ = writeln!(
            md,
            "| filled-sphere:{} | {sites} | {} | {} | {} | {} | {leak} |",
            s.shell,
            opt(s.exclusion, 2),
            est_cell(s.diffusion, 4),
            rh.unwrap_or("-".into()),
            opt(ratio, 2)
        );
        if let Some((h, Some(se))) = s.hydrodynamic {
            calibration.push((s.shell, h, se));
        }
    }
    let (c0, c1) = weighted_line(calibration.iter().copied());
    if c1.is_finite() {
        let _ = writeln!(
            md,
            "\nCalibration (weighted line through the {} spheres): r_h = {c0:.3} + {c1:.3} R.\n",
            calibration.len()
        );
    }

    // --- eta_r(phi)
    let small = sizes[0];
    let r_ex = small.exclusion;
    let r_h = small.hydrodynamic.map(|h| h.0);
    let d0 = small.diffusion.map(|d| d.mean);
    md.push_str("## eta_r(phi) of filled-sphere:0.6\n\nphi_h from r_h of the spring spheres at rate 0.05, phi_ex from the measured r_ex; Pe = rate r_h^2 / D (D of one sphere, box 8), Re = rho rate r_h^2 / eta_0. Curves at phi_h (Krieger-Dougherty and Quemada with phi_m = 0.64). 100,000 steps (1,000 time units) per run, box 10, 3,000 particles.\n\n");
    let mut panels_h = Panel::new(
        "eta_r against phi_h (3D, filled-sphere:0.6)",
        "phi_h",
        "eta_r",
    );
    let mut panels_x = Panel::new("eta_r against phi_ex", "phi_ex", "eta_r");
    let mut temp_panel = Panel::new(
        "Fig. 5 in 3D: kBT error against phi_ex",
        "phi_ex",
        "kBT error (%)",
    );
    let mut sweep_csv = String::from(
        "model,rate,n_bodies,phi_ex,phi_h,eta_r,eta_r_stderr,pe,re,kbt_domain_error_pct,kbt_domain_error_stderr,kbt_solvent_error_pct,kbt_solvent_error_stderr,kbt_constituents_error_pct,kbt_constituents_error_stderr,leaking_samples\n",
    );
    let mut temp_md = String::from(
        "## Fig. 5 in 3D: kBT error (%) of domain, solvent and constituents\n\n| model | rate | phi_ex | domain | solvent | constituents |\n|---|---|---|---|---|---|\n",
    );
    for (k, (_, model, rate)) in SWEEPS.iter().enumerate() {
        let Some(res) = &sweeps[k] else { continue };
        let eta0 = res.eta0();
        let own = res.hydrodynamic();
        let _ = writeln!(
            md,
            "### {model}, rate {rate}\n\nfluid eta {}; this series' own dilute r_h {}.\n\n| N | phi_ex | phi_h | eta_r | Pe | Re | Einstein | Batchelor | K-D 0.64 | Quemada 0.64 | K-D 0.64 (phi_ex) | Quemada 0.64 (phi_ex) |\n|---|---|---|---|---|---|---|---|---|---|---|---|",
            est_cell(eta0, 4),
            own.map_or("-".into(), |(r, se)| pm(r, se, 3))
        );
        let mut points = Vec::new();
        let mut points_ex = Vec::new();
        let mut sh = Series::new(format!("{model}, rate {rate}"), Mark::Points, k);
        let mut sx = Series::new(format!("{model}, rate {rate}"), Mark::Points, k);
        let volume = res.scene.volume();
        for row in &res.rows {
            let n = row.get("n_bodies").copied().unwrap_or(0.0) as usize;
            let phi_ex = r_ex.and_then(|r| fraction_of(3, n, r, volume).ok());
            let phi_h = r_h.and_then(|r| fraction_of(3, n, r, volume).ok());
            let eta_r = Results::est(row, "relative_viscosity");
            let pe = match (r_h, d0) {
                (Some(r), Some(d)) if d > 0.0 => Some(rate * r * r / d),
                _ => None,
            };
            let re = match (r_h, eta0) {
                (Some(r), Some(e)) => Some(3.0 * rate * r * r / e.mean),
                _ => None,
            };
            let curve = |f: &dyn Fn(f64) -> Option<f64>| phi_h.and_then(f);
            let ein = curve(&|p| einstein(p, 3).ok());
            let bat = curve(&|p| batchelor(p).ok());
            let kd =
                curve(&|p| krieger_dougherty(p, SPHERE_RANDOM_CLOSE_PACKING, INTRINSIC_3D).ok());
            let qu = curve(&|p| quemada(p, SPHERE_RANDOM_CLOSE_PACKING).ok());
            let kd_ex = phi_ex
                .and_then(|p| krieger_dougherty(p, SPHERE_RANDOM_CLOSE_PACKING, INTRINSIC_3D).ok());
            let qu_ex = phi_ex.and_then(|p| quemada(p, SPHERE_RANDOM_CLOSE_PACKING).ok());
            let _ = writeln!(
                md,
                "| {n} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                opt(phi_ex, 3),
                opt(phi_h, 3),
                est_cell(eta_r, 3),
                opt(pe, 2),
                opt(re, 2),
                opt(ein, 3),
                opt(bat, 3),
                opt(kd, 3),
                opt(qu, 3),
                opt(kd_ex, 3),
                opt(qu_ex, 3)
            );
            if let (Some(ph), Some(px), Some(e)) = (phi_h, phi_ex, eta_r) {
                let se = e.stderr.unwrap_or(0.0);
                sh.points.push((ph, e.mean, se));
                sx.points.push((px, e.mean, se));
                if n > 0 && se > 0.0 {
                    points.push((ph, e.mean, se));
                    points_ex.push((px, e.mean, se));
                }
            }
            // Fig. 5: the errors in percent
            let pct = |key: &str| {
                Results::est(row, key).map(|e| Estimate {
                    mean: 100.0 * (e.mean - 1.0),
                    stderr: e.stderr.map(|s| 100.0 * s),
                    blocks: e.blocks,
                })
            };
            let (dom, sol) = (pct("kbt"), pct("kbt_solvent"));
            // the fluid has no constituents
            let con = if n > 0 { pct("kbt_constituents") } else { None };
            let _ = writeln!(
                temp_md,
                "| {model} | {rate} | {} | {} | {} | {} |",
                opt(phi_ex, 3),
                est_cell(dom, 3),
                est_cell(sol, 3),
                est_cell(con, 3)
            );
            let e2 = |x: Option<Estimate>| {
                x.map_or(",".into(), |e| {
                    format!("{},{}", e.mean, e.stderr.unwrap_or(f64::NAN))
                })
            };
            let _ = writeln!(
                sweep_csv,
                "{model},{rate},{n},{},{},{},{},{},{},{},{},{}",
                opt(phi_ex, 6),
                opt(phi_h, 6),
                e2(eta_r),
                opt(pe, 4),
                opt(re, 4),
                e2(dom),
                e2(sol),
                e2(con),
                row.get("leaking_samples")
                    .map_or(String::new(), |x| x.to_string())
            );
            if *rate == 0.2
                && n > 0
                && let (Some(px), Some(d), Some(s), Some(c)) = (phi_ex, dom, sol, con)
            {
                for (j, (what, e)) in [("domain", d), ("solvent", s), ("constituents", c)]
                    .into_iter()
                    .enumerate()
                {
                    let label = format!("{model} {what}");
                    let idx = temp_panel.series.iter().position(|s| s.label == label);
                    let idx = idx.unwrap_or_else(|| {
                        temp_panel.series.push(Series::new(
                            label,
                            Mark::Points,
                            3 * usize::from(*model == "frozen") + j,
                        ));
                        temp_panel.series.len() - 1
                    });
                    temp_panel.series[idx]
                        .points
                        .push((px, e.mean, e.stderr.unwrap_or(0.0)));
                }
            }
        }
        let _ = writeln!(
            md,
            "\nBest-fit phi_m (suspensions only): with phi_h Krieger-Dougherty {}, Quemada {}; with phi_ex Krieger-Dougherty {}, Quemada {}.\n",
            packing_cell(fit_max_packing(3, &points, PackingCurve::KriegerDougherty)),
            packing_cell(fit_max_packing(3, &points, PackingCurve::Quemada)),
            packing_cell(fit_max_packing(
                3,
                &points_ex,
                PackingCurve::KriegerDougherty
            )),
            packing_cell(fit_max_packing(3, &points_ex, PackingCurve::Quemada))
        );
        panels_h.series.push(sh);
        panels_x.series.push(sx);
    }
    let top = 0.45;
    panels_h.series.extend([
        Series::curve("Einstein", Mark::Dashed, 7, (0.0, top), |p| {
            einstein(p, 3).unwrap_or(f64::NAN)
        }),
        Series::curve("Batchelor", Mark::Dashed, 6, (0.0, top), |p| {
            batchelor(p).unwrap_or(f64::NAN)
        }),
        Series::curve("Krieger-Dougherty 0.64", Mark::Line, 5, (0.0, top), |p| {
            krieger_dougherty(p, SPHERE_RANDOM_CLOSE_PACKING, INTRINSIC_3D).unwrap_or(f64::NAN)
        }),
        Series::curve("Quemada 0.64", Mark::Line, 4, (0.0, top), |p| {
            quemada(p, SPHERE_RANDOM_CLOSE_PACKING).unwrap_or(f64::NAN)
        }),
    ]);
    panels_h.y_range = Some((0.9, 9.5));
    panels_x.y_range = Some((0.9, 9.5));
    md.push_str(&temp_md);
    md.push('\n');

    // --- 2D, kBT = 0.5
    md.push_str("## 2D, kBT = 0.5 (the paper's fluid and colloids, box 10)\n\n### Ring calibration (rate 0.05, 2,000,000 steps per run)\n\n| layout | sites | r_h |\n|---|---|---|\n");
    let plateau: Vec<Option<Results>> = PLATEAU.iter().map(|(f, _)| load(&cli, f)).collect();
    let mut ring_points = Vec::new();
    if let Some((h, se)) = plateau[1].as_ref().and_then(Results::hydrodynamic) {
        let _ = writeln!(
            md,
            "| paper square (ring of 4, R = 0.177) | 4 | {} |",
            pm(h, se, 3)
        );
        if let Some(se) = se {
            ring_points.push((0.25 / 2f64.sqrt(), h, se));
        }
    }
    for (file, n, radius) in RINGS {
        if let Some((h, se)) = load(&cli, file).as_ref().and_then(Results::hydrodynamic) {
            let _ = writeln!(md, "| ring of {n}, R = {radius} | {n} | {} |", pm(h, se, 3));
            if let Some(se) = se {
                ring_points.push((radius, h, se));
            }
        }
    }
    let (a0, a1) = weighted_line(ring_points.iter().copied());
    if a1.is_finite() {
        let _ = writeln!(
            md,
            "\nCalibration at kBT = 0.5: r_h = {a0:.3} + {a1:.3} R.\n"
        );
    }
    md.push_str("### The zero-shear plateau (paper's colloid, phi_ex from r_ex = 0.48)\n\n| phi_ex | N | eta_r, rate 0.025 (3,000,000 steps) | eta_r, rate 0.05 (2,000,000 steps) | difference / combined s.e. |\n|---|---|---|---|---|\n");
    if let (Some(lo), Some(hi)) = (&plateau[0], &plateau[1]) {
        let same = |a: &Row, b: &Row| match (a.get("fraction"), b.get("fraction")) {
            (Some(x), Some(y)) => (x - y).abs() < 1e-9,
            _ => false,
        };
        for b in hi.suspensions() {
            let Some(a) = lo.suspensions().find(|a| same(a, b)) else {
                continue;
            };
            let ea = Results::est(a, "relative_viscosity");
            let eb = Results::est(b, "relative_viscosity");
            let z = match (ea, eb) {
                (Some(x), Some(y)) => match (x.stderr, y.stderr) {
                    (Some(s), Some(t)) => Some((x.mean - y.mean) / (s * s + t * t).sqrt()),
                    _ => None,
                },
                _ => None,
            };
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} | {} |",
                opt(a.get("fraction").copied(), 2),
                a.get("n_bodies").copied().unwrap_or(f64::NAN),
                est_cell(ea, 3),
                est_cell(eb, 3),
                opt(z, 2)
            );
        }
        let _ = writeln!(
            md,
            "\nFluid: eta {} (rate 0.025), {} (rate 0.05).",
            est_cell(lo.eta0(), 3),
            est_cell(hi.eta0(), 3)
        );
    }
    let _ = eta0_low;

    println!("{md}");
    write_file(&cli.out, "tables.md", &md);
    write_file(&cli.out, "spheres_fluid.csv", &fluid_csv);
    write_file(&cli.out, "spheres_viscosity.csv", &sweep_csv);
    let svg = |name: &str| format!("{}/{name}", cli.out);
    write_svg(
        &svg("spheres_viscosity.svg"),
        &[panels_h, panels_x],
        2,
        (560, 420),
    )
    .unwrap_or_else(|e| fail(&e));
    write_svg(
        &svg("spheres_temperature.svg"),
        &[temp_panel],
        1,
        (640, 420),
    )
    .unwrap_or_else(|e| fail(&e));
    eprintln!("wrote {}/tables.md, CSV and SVG", cli.out);
}
