//! Suspensions against the hard-sphere curve (docs/hard_spheres.md): how the spring spheres
//! meet, what a centre contact does to them, and eta_r(phi_h) with and without it against de
//! Kruif's measured hard spheres; and the 2D zero-shear plateau at kBT = 0.5. The runs are the
//! scene files of `examples/scenes/hard_spheres/` and `examples/scenes/kbt0.5/plateau_*.toml`
//! (each runnable alone with the `run` example); this example runs those whose reports are
//! missing (`--run`), computes the hard-sphere reference g(r) by Monte Carlo
//! (`study::hard_spheres`) and writes the tables and figures.
//!
//! ```text
//! cargo run --release --example hard_spheres -- --run --out docs/hard_spheres
//! ```

mod common;

use clap::Parser;
use common::plot::{Mark, Panel, Series, write_svg};
use common::{StudyArgs, fail, or_fail, pm, pm_est, write_file};
use dpd_core::geometry::D3;
use dpd_core::observe::{BodyPairsReport, Estimate};
use dpd_core::rheology::{
    DilutePoint, INTRINSIC_3D, PackingCurve, batchelor, de_kruif, fit_max_packing,
    hasimoto_diffusion, hydrodynamic_radius_second_order, krieger_dougherty, relative_viscosity,
    stokes_einstein_radius,
};
use dpd_core::scene::{RunReport, Scene, SceneReport};
use dpd_core::study::fill::{FillSpec, osmotic_target, pressure_matched_fill};
use dpd_core::study::hard_spheres::{HardSphereRdf, HardSphereSpec, hard_sphere_rdf};
use dpd_core::study::inversion::{InversionSpec, boltzmann_inversion, interpolate};
use std::fmt::Write as _;

/// The hard-sphere study: run the scene files, then tabulate.
#[derive(Parser, Debug)]
#[command(about)]
struct Cli {
    #[command(flatten)]
    study: StudyArgs,
    /// Find the centre potential's correction by iterative Boltzmann inversion from
    /// `hard_spheres/inversion_start.toml` towards hard spheres at phi 0.2 (13 runs), print it
    /// and write it to `correction.json` in `--out`; the core scenes hold its result.
    #[arg(long)]
    invert: bool,
    /// Find, for each fraction of this scene file (relative to the scenes folder), the
    /// excluded volume per body whose solvent gives the pressure of the pure solvent plus the
    /// hard spheres' osmotic pressure (`study::fill`, short runs at the scene's rate), print
    /// the `excluded_volumes` line and write `fill.json` to `--out`.
    #[arg(long, value_name = "SCENE")]
    fill: Option<String>,
    /// Where the tables (tables.md) and figures (SVG) go.
    #[arg(long, default_value = "target/hard_spheres/report")]
    out: String,
}

/// The hydrodynamic radius that defines phi_h (filled-sphere:0.6 at rate 0.2, docs/spheres.md)
/// and the core's diameter `2 r_h`.
const R_H: f64 = 0.69;
/// The self-diffusion of one filled-sphere:0.6 (box 8, docs/spheres.md), for Peclet numbers.
const D_ONE: f64 = 0.073;
/// de Kruif et al.'s maximum packing at low shear.
const PHI_M_LOW_SHEAR: f64 = 0.63;
/// The eta_r(phi_h) series: (file, model, rate).
const SERIES: [(&str, &str, f64); 4] = [
    (
        "hard_spheres/viscosity_spring_rate0.05.toml",
        "spring",
        0.05,
    ),
    ("hard_spheres/viscosity_spring_rate0.1.toml", "spring", 0.1),
    ("hard_spheres/viscosity_core_rate0.05.toml", "core", 0.05),
    ("hard_spheres/viscosity_core_rate0.1.toml", "core", 0.1),
];
/// eta_r(phi_h) to phi_h 0.45 from a lattice start with the pressure-matched fill: (file,
/// model, rate).
const MATCHED: [(&str, &str, f64); 4] = [
    ("hard_spheres/matched_spring_rate0.05.toml", "spring", 0.05),
    ("hard_spheres/matched_spring_rate0.1.toml", "spring", 0.1),
    ("hard_spheres/matched_core_rate0.05.toml", "core", 0.05),
    ("hard_spheres/matched_core_rate0.1.toml", "core", 0.1),
];
/// The constituents' own repulsion lowered under a bare core, at phi_h 0.2 and rate 0.1.
const LOWERED: [(&str, f64); 5] = [
    ("hard_spheres/contact_a25.toml", 25.0),
    ("hard_spheres/contact_a20.toml", 20.0),
    ("hard_spheres/contact_a15.toml", 15.0),
    ("hard_spheres/contact_a10.toml", 10.0),
    ("hard_spheres/contact_a0.toml", 0.0),
];
/// Dilute sets at rate 0.1 for r_h: two independent ones in the box of 10, one in the box
/// of 15.
const CALIBRATION: [&str; 3] = [
    "hard_spheres/calibration_r0.6_seed1.toml",
    "hard_spheres/calibration_r0.6_seed2.toml",
    "hard_spheres/calibration_r0.6_box15.toml",
];
const PLATEAU: [(&str, f64); 3] = [
    ("hard_spheres/plateau_kbt0.5_rate0.0125.toml", 0.0125),
    ("kbt0.5/plateau_rate0.025.toml", 0.025),
    ("kbt0.5/plateau_rate0.05.toml", 0.05),
];

/// A scene and its report, when there is one.
fn load(cli: &Cli, file: &str) -> Option<(Scene, SceneReport)> {
    cli.study.load(file, |json| {
        let text = std::fs::read_to_string(json).ok()?;
        SceneReport::from_json(&text, json).ok()
    })
}

/// Where `g` peaks, and its value there.
fn peak(p: &BodyPairsReport) -> (f64, f64) {
    p.rdf.iter().fold(
        (f64::NAN, 0.0),
        |(r, g), &(q, h, _)| if h > g { (q, h) } else { (r, g) },
    )
}

/// The reference's `(r, g)` bins.
fn points(hs: &HardSphereRdf) -> Vec<(f64, f64)> {
    hs.r.iter().zip(&hs.g).map(|(&r, g)| (r, g.mean)).collect()
}

/// The largest `|g / g_hs - 1|` for `r` in `[lo, hi]`, the reference interpolated to the
/// report's bins.
fn largest_departure(p: &BodyPairsReport, hs: &HardSphereRdf, lo: f64, hi: f64) -> f64 {
    let reference = points(hs);
    p.rdf
        .iter()
        .filter(|&&(r, _, _)| r >= lo && r <= hi)
        .map(|&(r, g, _)| (g / interpolate(&reference, r) - 1.0).abs())
        .fold(0.0, f64::max)
}

/// The bodies' g(r) as points with their errors.
fn rdf_series(label: &str, color: usize, p: &BodyPairsReport) -> Series {
    let mut s = Series::new(label, Mark::Points, color);
    s.points = p
        .rdf
        .iter()
        .map(|&(q, g, e)| (q, g, e.unwrap_or(0.0)))
        .collect();
    s
}

/// The hard-sphere g(r) of diameter `2 R_H` at `phi` (500 spheres).
fn hard_spheres(phi: f64) -> HardSphereRdf {
    let spec = HardSphereSpec {
        n: 512,
        phi,
        sigma: 2.0 * R_H,
        sweeps: 6000,
        equilibrate: 1000,
        sample_every: 5,
        dq: 0.02,
        q_max: 4.0,
        blocks: 20,
        seed: 7,
    };
    or_fail(hard_sphere_rdf::<D3>(&spec))
}

fn run_with(report: &SceneReport, fraction: f64) -> Option<&RunReport> {
    let near = |r: &&RunReport| r.fraction.is_some_and(|f| (f - fraction).abs() < 0.01);
    report.runs.iter().find(near)
}

/// Iterative Boltzmann inversion towards hard spheres at phi 0.2; writes `correction.json`.
fn invert(cli: &Cli, target: &HardSphereRdf) {
    let path = format!("{}/hard_spheres/inversion_start.toml", cli.study.scenes);
    let mut scene = Scene::from_file(&path).unwrap_or_else(|e| fail(&e.to_string()));
    scene.threads = cli.study.threads.get();
    let target = points(target);
    let spec = InversionSpec::default();
    eprintln!(
        "inverting {path}: {} runs of {} steps",
        spec.alphas.len(),
        scene.total_steps_per_run()
    );
    let inv = or_fail(boltzmann_inversion::<D3>(&scene, &target, &spec));
    for (k, it) in inv.iterations.iter().enumerate() {
        let worst = it.ratio[..it.ratio.len() - 5]
            .iter()
            .map(|q| (q - 1.0).abs())
            .fold(0.0, f64::max);
        println!(
            "iteration {:>2}: U_c(d) = {:.3}, largest abs(g / g_hs - 1) below r = 2.0: {worst:.3}",
            k + 1,
            it.correction[0]
        );
    }
    let values: Vec<String> = inv.correction.iter().map(|v| format!("{v:.4}")).collect();
    println!("correction = [{}]", values.join(", "));
    write_file(
        &cli.out,
        "correction.json",
        &format!("[{}]\n", values.join(", ")),
    );
}

/// The pressure-matched fill of every fraction of `file`; writes `fill.json`.
fn fill(cli: &Cli, file: &str) {
    let path = format!("{}/{file}", cli.study.scenes);
    let mut scene = Scene::from_file(&path).unwrap_or_else(|e| fail(&e.to_string()));
    scene.threads = cli.study.threads.get();
    let spec = FillSpec::default();
    // the pure solvent's pressure, by the same short run
    let mut fluid = scene.clone();
    fluid.bodies = None;
    fluid.run.steps = spec.steps;
    fluid.run.equilibrate = spec.equilibrate;
    fluid.output = Default::default();
    let p0 = or_fail(fluid.run()).runs[0].pressure;
    eprintln!("the solvent alone: pressure {}", pm_est(&p0, 3));
    let counts = or_fail(scene.body_counts());
    let fractions = scene
        .bodies
        .as_ref()
        .map_or(vec![], |b| b.fractions.clone());
    let mut volumes = Vec::new();
    let mut fills = Vec::new();
    for (k, (&n, &phi)) in counts.iter().zip(&fractions).enumerate() {
        if n == 0 {
            volumes.push(0.0);
            continue;
        }
        let target = or_fail(osmotic_target(
            p0.mean,
            n,
            scene.volume(),
            scene.fluid.kbt,
            3,
            phi,
        ));
        let f = or_fail(pressure_matched_fill(&scene, k, target, &spec));
        for t in &f.trials {
            eprintln!(
                "phi_h {phi}: excluded volume {:.4} ({} particles): pressure {} (target {target:.3})",
                t.excluded_volume,
                t.n_particles,
                pm_est(&t.pressure, 3)
            );
        }
        volumes.push(f.excluded_volume);
        fills.push(f);
    }
    let values: Vec<String> = volumes.iter().map(|v| format!("{v:.4}")).collect();
    println!("excluded_volumes = [{}]", values.join(", "));
    let json = serde_json::to_string_pretty(&(p0, &fills)).unwrap_or_else(|e| fail(&e.to_string()));
    write_file(&cli.out, "fill.json", &json);
}

/// The bodies' self-diffusion across the flow in the calibration sets, extrapolated to phi_h
/// 0 and against Stokes-Einstein with Hasimoto's box correction, for the viscosity radii
/// `radii` (with the second order, Einstein alone).
fn stokes_einstein(cli: &Cli, md: &mut String, radii: [f64; 2]) {
    if !radii.iter().all(|r| r.is_finite()) {
        md.push_str("## Stokes-Einstein with Hasimoto's correction, two box sizes\n\nNo viscosity radius yet (the calibration sets' reports are missing).\n\n");
        return;
    }
    md.push_str("## Stokes-Einstein with Hasimoto's correction, two box sizes\n\nD across the flow (windows of 20 time units) at phi_h 0.05 and 0.1, extrapolated linearly to 0; the Stokes-Einstein radius (stick) that gives it in the set's box with Hasimoto's correction (`rheology::stokes_einstein_radius`, errors of D and eta_0 combined); D_L that the viscosity radii predict.\n\n| set | box | eta_0 | D, phi_h 0.05 | D, phi_h 0.1 | D, phi_h -> 0 | r_h by Stokes-Einstein | D_L by r_h = RH2 | D_L by r_h = RH1 |\n|---|---|---|---|---|---|---|---|---|\n".replace("RH2", &format!("{:.3}", radii[0])).replace("RH1", &format!("{:.3}", radii[1])).as_str());
    let mut by_box: Vec<(f64, f64, f64, f64)> = Vec::new();
    for file in CALIBRATION {
        let Some((scene, rep)) = load(cli, file) else {
            continue;
        };
        let (Some(eta0), Some(kbt)) = (
            rep.runs.first().and_then(|r| r.viscosity),
            Some(scene.fluid.kbt),
        ) else {
            continue;
        };
        let d: Vec<(f64, Estimate)> = rep
            .runs
            .iter()
            .filter_map(|r| Some((r.fraction?, r.diffusion?)))
            .filter(|(f, _)| *f > 0.0)
            .collect();
        let [(f1, d1), (f2, d2)] = d[..] else {
            continue;
        };
        let (Some(s1), Some(s2), Some(se_eta)) = (d1.stderr, d2.stderr, eta0.stderr) else {
            continue;
        };
        let d0 = (f2 * d1.mean - f1 * d2.mean) / (f2 - f1);
        let se0 = ((f2 * s1).powi(2) + (f1 * s2).powi(2)).sqrt() / (f2 - f1);
        let l = scene.box_length;
        let radius = |d: f64, eta: f64| or_fail(stokes_einstein_radius(kbt, eta, d, l));
        let r = radius(d0, eta0.mean);
        let se_r = ((radius(d0 + se0, eta0.mean) - r).powi(2)
            + (radius(d0, eta0.mean + se_eta) - r).powi(2))
        .sqrt();
        let predict = |rh: f64| or_fail(hasimoto_diffusion(kbt, eta0.mean, rh, l));
        let _ = writeln!(
            md,
            "| {file} | {l} | {} | {} | {} | {} | {} | {:.4} | {:.4} |",
            pm_est(&eta0, 3),
            pm_est(&d1, 4),
            pm_est(&d2, 4),
            pm(d0, Some(se0), 4),
            pm(r, Some(se_r), 3),
            predict(radii[0]),
            predict(radii[1]),
        );
        by_box.push((l, d0, se0, eta0.mean));
    }
    md.push('\n');
    // Hasimoto's 1/L term alone: the difference between the boxes, free of r_h
    let small: Vec<_> = by_box.iter().filter(|b| b.0 < 12.0).collect();
    let large = by_box.iter().find(|b| b.0 >= 12.0);
    if let (Some(big), false) = (large, small.is_empty()) {
        let (w, dw) = small.iter().fold((0.0, 0.0), |(a, b), s| {
            (a + s.1 / (s.2 * s.2), b + 1.0 / (s.2 * s.2))
        });
        let (d_small, se_small) = (w / dw, dw.powf(-0.5));
        let eta = small.iter().map(|s| s.3).sum::<f64>() / small.len() as f64;
        let l_small = small[0].0;
        let predicted =
            2.837 * 1.0 / (6.0 * std::f64::consts::PI * eta) * (1.0 / l_small - 1.0 / big.0);
        let _ = writeln!(
            md,
            "The box's own term, free of r_h: D(phi_h -> 0) in the box of {} minus the box of {l_small} (weighted over its sets) is {}; Hasimoto's `2.837 kBT / (6 pi eta_0) (1/{l_small} - 1/{})` predicts {predicted:.4}.\n",
            big.0,
            pm(
                big.1 - d_small,
                Some((big.2 * big.2 + se_small * se_small).sqrt()),
                4
            ),
            big.0,
        );
    }
}

/// A panel of eta_r against phi_h with de Kruif et al.'s curve (to 0.35, its range) and
/// Krieger-Dougherty at phi_m 0.63 (to `kd_to`).
fn eta_panel(title: &str, kd_to: f64) -> Panel {
    let mut panel = Panel::new(title, "phi_h", "eta_r");
    panel.series.push(Series::curve(
        "de Kruif et al. 1985",
        Mark::Line,
        7,
        (0.0, 0.35),
        |x| de_kruif(x).unwrap_or(f64::NAN),
    ));
    panel.series.push(Series::curve(
        "K-D, phi_m 0.63",
        Mark::Dashed,
        7,
        (0.0, kd_to),
        |x| krieger_dougherty(x, PHI_M_LOW_SHEAR, INTRINSIC_3D).unwrap_or(f64::NAN),
    ));
    panel
}

/// The best-fit phi_m of Krieger-Dougherty through `points` (phi_h, eta_r, error), in words.
fn kd_fit(points: &[(f64, f64, f64)]) -> String {
    match fit_max_packing(3, points, PackingCurve::KriegerDougherty) {
        Ok(f) => format!(
            "phi_m = {} (chi^2 {:.1} for {} points)",
            pm(f.phi_m, f.stderr, 3),
            f.chi2,
            f.points
        ),
        Err(e) => format!("no fit ({e})"),
    }
}

/// The series of [`MATCHED`]: a table with each point's pressure against the fill's target,
/// the best-fit phi_m of each series, and their figure.
fn matched(cli: &Cli, md: &mut String) -> Panel {
    md.push_str("## eta_r(phi_h) to 0.45: lattice start, pressure-matched fill\n\nThe bodies start on a lattice that melts in the first 10,000 steps; each fraction's solvent is the excluded volume per body (`excluded_volumes` of the scene) at which short runs of the core's suspension at rate 0.1 reach the pure solvent's pressure plus the hard spheres' osmotic pressure `n kBT Z_CS(phi_h)` (`--fill`). The spring spheres have the same bodies, seeds and solvent. Pe and Re as above; `target` is the fill's target from this series' own fluid run.\n\n| model | rate | Pe | Re | phi_h | bodies | particles | pressure | target | eta_r | de Kruif | K-D 0.63 | D | closest | leaking samples |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    let mut panel = eta_panel("eta_r against phi_h (3D), to 0.45", 0.5);
    let mut fits = String::new();
    for (k, (file, model, rate)) in MATCHED.iter().enumerate() {
        let Some((scene, rep)) = load(cli, file) else {
            continue;
        };
        let Some(fluid) = rep.runs.first() else {
            continue;
        };
        let (pe, re) = (
            rate * R_H * R_H / D_ONE,
            fluid
                .viscosity
                .map_or(f64::NAN, |e| 3.0 * rate * R_H * R_H / e.mean),
        );
        let mut points = Vec::new();
        let mut s = Series::new(format!("{model}, rate {rate}"), Mark::Points, k);
        for r in rep.runs.iter().filter(|r| r.n_bodies > 0) {
            let (Some(phi), Some(e)) = (r.fraction, r.relative_viscosity.as_ref()) else {
                continue;
            };
            let target = or_fail(osmotic_target(
                fluid.pressure.mean,
                r.n_bodies,
                scene.volume(),
                scene.fluid.kbt,
                3,
                phi,
            ));
            let kruif = if phi <= 0.35 {
                format!("{:.3}", or_fail(de_kruif(phi)))
            } else {
                "-".into()
            };
            let _ = writeln!(
                md,
                "| {model} | {rate} | {pe:.2} | {re:.3} | {phi:.3} | {} | {} | {} | {target:.3} | {} | {kruif} | {:.3} | {} | {} | {} |",
                r.n_bodies,
                r.n_particles,
                pm_est(&r.pressure, 3),
                pm_est(e, 3),
                or_fail(krieger_dougherty(phi, PHI_M_LOW_SHEAR, INTRINSIC_3D)),
                r.diffusion.as_ref().map_or("-".into(), |d| pm_est(d, 4)),
                r.pairs
                    .as_ref()
                    .map_or("-".into(), |p| format!("{:.3}", p.closest_ever)),
                r.leaks.as_ref().map_or("-".into(), |l| format!(
                    "{} of {}",
                    l.leaking_samples(),
                    l.samples()
                )),
            );
            if let Some(se) = e.stderr {
                points.push((phi, e.mean, se));
            }
            s.points.push((phi, e.mean, e.stderr.unwrap_or(0.0)));
        }
        panel.series.push(s);
        for (label, upto) in [("every fraction", 1.0), ("phi_h <= 0.35", 0.351)] {
            let chosen: Vec<_> = points.iter().copied().filter(|p| p.0 <= upto).collect();
            let _ = writeln!(fits, "- {model}, rate {rate}, {label}: {}", kd_fit(&chosen));
        }
    }
    md.push_str("\nBest-fit phi_m of Krieger-Dougherty (phi_h):\n\n");
    md.push_str(&fits);
    md.push('\n');
    // the corrected core's structure against hard spheres at every fraction (rate 0.1)
    md.push_str("The corrected core's g(r) against hard spheres (matched series, rate 0.1):\n\n| phi_h | g peak at | g peak | hard spheres' g at contact | largest abs(g / g_hs - 1), r in [1.40, 2.00] |\n|---|---|---|---|---|\n");
    if let Some((_, rep)) = load(cli, MATCHED[3].0) {
        for r in rep.runs.iter().filter(|r| r.n_bodies > 0) {
            let (Some(phi), Some(p)) = (r.fraction, r.pairs.as_ref()) else {
                continue;
            };
            let hs = hard_spheres(phi);
            let (at, height) = peak(p);
            let _ = writeln!(
                md,
                "| {phi:.2} | {at:.2} | {height:.2} | {} | {:.2} |",
                pm_est(&or_fail(hs.contact(0.06)).value, 3),
                largest_departure(p, &hs, 1.40, 2.0)
            );
        }
    }
    md.push('\n');
    panel
}

fn main() {
    let cli: Cli = common::parse();
    if cli.invert {
        invert(&cli, &hard_spheres(0.2));
        return;
    }
    if let Some(file) = &cli.fill {
        fill(&cli, file);
        return;
    }
    let mut md = String::from("# Suspensions against the hard-sphere curve: the tables\n\n");
    md.push_str("Written by `cargo run --release --example hard_spheres`, from the scene files in `examples/scenes/hard_spheres/` and `examples/scenes/kbt0.5/` (each states its run lengths). Errors are one standard error from 20 block averages. phi_h is by r_h = 0.69; the hard-sphere reference is a Monte Carlo of 512 hard spheres of diameter 1.38 (`study::hard_spheres`, 6,000 sweeps).\n\n");
    let phis = [0.1, 0.2, 0.3];
    let hs: Vec<HardSphereRdf> = phis.iter().map(|&p| hard_spheres(p)).collect();
    let series: Vec<Option<(Scene, SceneReport)>> =
        SERIES.iter().map(|(f, _, _)| load(&cli, f)).collect();
    let pairs_spring = load(&cli, "hard_spheres/pairs_spring.toml");

    // --- how the spheres meet
    md.push_str("## How the spring spheres meet (rate 0.1, 50,000 steps per run)\n\n| phi_h | bodies | eta_r | g onset (g >= 0.01) | g peak at | g peak | hard spheres' g at contact | closest approach | direct P_xy / P_xy |\n|---|---|---|---|---|---|---|---|---|\n");
    let mut g_panel = Panel::new("body-body g(r), phi_h 0.2", "r", "g(r)");
    let mut hs0 = Series::new("hard spheres, d = 1.38 (MC)", Mark::Line, 7);
    hs0.points = hs[1]
        .r
        .iter()
        .zip(&hs[1].g)
        .map(|(&r, g)| (r, g.mean, 0.0))
        .collect();
    g_panel.series.push(hs0);
    if let Some((_, rep)) = &pairs_spring {
        for (k, &phi) in phis.iter().enumerate() {
            let Some(r) = run_with(rep, phi) else {
                continue;
            };
            let Some(p) = &r.pairs else { continue };
            let (at, height) = peak(p);
            let contact = or_fail(hs[k].contact(0.06)).value;
            let share = p.constituent_stress.mean / r.pxy.mean;
            let _ = writeln!(
                md,
                "| {:.3} | {} | {} | {} | {at:.2} | {height:.2} | {} | {:.3} | {share:.2} |",
                r.fraction.unwrap_or(f64::NAN),
                r.n_bodies,
                r.relative_viscosity
                    .as_ref()
                    .map_or("-".into(), |e| pm_est(e, 3)),
                p.onset.map_or("-".into(), |x| format!("{x:.2}")),
                pm_est(&contact, 3),
                p.closest_ever,
            );
            if k == 1 {
                g_panel.series.push(rdf_series("spring spheres", 0, p));
            }
        }
    }
    md.push('\n');

    // --- the constituents' repulsion lowered under a bare core
    let eta0_01 = pairs_spring
        .as_ref()
        .and_then(|(_, r)| r.runs.first())
        .and_then(|r| r.viscosity);
    md.push_str("## A bare core (diameter 1.38) with the constituents' repulsion lowered (phi_h 0.2, rate 0.1, 30,000 steps)\n\n| a between constituents | eta_r | pressure | g peak at | g peak | closest | D | direct P_xy | contact P_xy | P_xy |\n|---|---|---|---|---|---|---|---|---|---|\n");
    for (file, a) in LOWERED {
        let Some((_, rep)) = load(&cli, file) else {
            continue;
        };
        let Some(r) = rep.runs.first() else { continue };
        let Some(p) = &r.pairs else { continue };
        let eta_r = match (r.viscosity, eta0_01) {
            (Some(e), Some(e0)) => relative_viscosity(e, e0).ok(),
            _ => None,
        };
        let (at, height) = peak(p);
        let _ = writeln!(
            md,
            "| {a} | {} | {} | {at:.2} | {height:.2} | {:.3} | {} | {} | {} | {} |",
            eta_r.as_ref().map_or("-".into(), |e| pm_est(e, 3)),
            pm_est(&r.pressure, 3),
            p.closest_ever,
            r.diffusion.as_ref().map_or("-".into(), |e| pm_est(e, 4)),
            pm_est(&p.constituent_stress, 4),
            pm_est(&p.contact_stress, 4),
            pm_est(&r.pxy, 4),
        );
    }
    md.push('\n');

    // --- the corrected core: its g(r) against hard spheres at three fractions
    md.push_str("## The corrected core against hard spheres (rate 0.1, 100,000 steps)\n\nThe correction was found at phi_h 0.2 and is used unchanged at 0.1 and 0.3.\n\n| phi_h | g peak at | g peak | hard spheres' g at contact | largest abs(g / g_hs - 1), r in [1.40, 2.00] | the spring spheres' |\n|---|---|---|---|---|---|\n");
    let core_01 = series[3].as_ref();
    for (k, &phi) in phis.iter().enumerate() {
        let Some(r) = core_01.and_then(|(_, rep)| run_with(rep, phi)) else {
            continue;
        };
        let Some(p) = &r.pairs else { continue };
        let (at, height) = peak(p);
        let contact = or_fail(hs[k].contact(0.06)).value;
        let spring = series[1]
            .as_ref()
            .and_then(|(_, rep)| run_with(rep, phi))
            .and_then(|r| r.pairs.as_ref())
            .map_or("-".into(), |s| {
                format!("{:.2}", largest_departure(s, &hs[k], 1.40, 2.0))
            });
        let _ = writeln!(
            md,
            "| {phi} | {at:.2} | {height:.2} | {} | {:.2} | {spring} |",
            pm_est(&contact, 3),
            largest_departure(p, &hs[k], 1.40, 2.0)
        );
        if k == 1 {
            g_panel.series.push(rdf_series("corrected core", 1, p));
        }
    }
    md.push('\n');

    // --- eta_r(phi_h)
    md.push_str("## eta_r(phi_h), with and without the corrected core\n\nPe = rate r_h^2 / D with D = 0.073 of one sphere; Re = rho rate r_h^2 / eta_0 (rho = 3).\n\n| model | rate | Pe | Re | phi_h | eta_r | de Kruif | Batchelor | K-D 0.63 | direct + contact P_xy / P_xy |\n|---|---|---|---|---|---|---|---|---|---|\n");
    let mut eta_panel = eta_panel("eta_r against phi_h (3D)", 0.35);
    let mut fits = String::new();
    for (k, (file, model, rate)) in SERIES.iter().enumerate() {
        let Some((_, rep)) = &series[k] else { continue };
        let eta0 = rep.runs.first().and_then(|r| r.viscosity);
        let (pe, re) = (
            rate * R_H * R_H / D_ONE,
            eta0.map_or(f64::NAN, |e| 3.0 * rate * R_H * R_H / e.mean),
        );
        let mut points = Vec::new();
        let mut s = Series::new(format!("{model}, rate {rate}"), Mark::Points, k);
        for r in rep.runs.iter().filter(|r| r.n_bodies > 0) {
            let (Some(phi), Some(e)) = (r.fraction, r.relative_viscosity.as_ref()) else {
                continue;
            };
            let share = r.pairs.as_ref().map_or(f64::NAN, |p| {
                (p.constituent_stress.mean + p.contact_stress.mean) / r.pxy.mean
            });
            let _ = writeln!(
                md,
                "| {model} | {rate} | {pe:.2} | {re:.3} | {phi:.3} | {} | {:.3} | {:.3} | {:.3} | {share:.2} |",
                pm_est(e, 3),
                or_fail(de_kruif(phi)),
                or_fail(batchelor(phi)),
                or_fail(krieger_dougherty(phi, PHI_M_LOW_SHEAR, INTRINSIC_3D)),
            );
            if let Some(se) = e.stderr {
                points.push((phi, e.mean, se));
            }
            s.points.push((phi, e.mean, e.stderr.unwrap_or(0.0)));
        }
        eta_panel.series.push(s);
        let _ = writeln!(fits, "- {model}, rate {rate} ({file}): {}", kd_fit(&points));
    }
    md.push_str("\nBest-fit phi_m of Krieger-Dougherty (phi_h):\n\n");
    md.push_str(&fits);
    md.push('\n');

    // --- eta_r(phi_h) to 0.45: lattice start, pressure-matched fill
    let dense_panel = matched(&cli, &mut md);

    // --- r_h: the two dilute sets at rate 0.1, and the spring series' fluid and phi_h 0.1
    md.push_str("## The hydrodynamic radius (dilute fits)\n\nEinstein alone (the scene report's fit) and with Batchelor's second-order term 6.2 phi^2 (`rheology::hydrodynamic_radius_second_order`). The calibration sets have the fluid and phi_h 0.05 and 0.1 at 300,000 steps per run; the matched spring series add their fluid and phi_h 0.1 at 100,000 (rate 0.1) and 200,000 steps (rate 0.05).\n\n| set | rate | Pe | points | r_h, Einstein | r_h, with 6.2 phi^2 |\n|---|---|---|---|---|---|\n");
    let mut sums = [(0.0, 0.0); 2];
    let sets = CALIBRATION.iter().map(|f| (*f, 0.1, 0.12)).chain(
        MATCHED
            .iter()
            .filter(|m| m.1 == "spring")
            .map(|m| (m.0, m.2, 0.12)),
    );
    for (file, rate, dilute) in sets {
        let Some((scene, rep)) = load(&cli, file) else {
            continue;
        };
        let Some(fluid) = rep.runs.first().and_then(|r| r.viscosity) else {
            continue;
        };
        let points: Vec<DilutePoint> = rep
            .runs
            .iter()
            .filter(|r| r.n_bodies > 0 && r.fraction.is_some_and(|f| f <= dilute))
            .filter_map(|r| {
                r.viscosity.map(|eta| DilutePoint {
                    n_bodies: r.n_bodies,
                    eta,
                })
            })
            .collect();
        let mut cells = Vec::new();
        for (k, c2) in [0.0, 6.2].into_iter().enumerate() {
            match hydrodynamic_radius_second_order(3, scene.volume(), &points, fluid, c2) {
                Ok(h) => {
                    if let Some(se) = h.radius_stderr {
                        sums[k].0 += h.radius / (se * se);
                        sums[k].1 += 1.0 / (se * se);
                    }
                    cells.push(pm(h.radius, h.radius_stderr, 3));
                }
                Err(e) => cells.push(format!("no fit ({e})")),
            }
        }
        let _ = writeln!(
            md,
            "| {file} | {rate} | {:.2} | {} | {} | {} |",
            rate * R_H * R_H / D_ONE,
            points.len(),
            cells[0],
            cells[1]
        );
    }
    for (k, label) in ["Einstein alone", "with 6.2 phi^2"].iter().enumerate() {
        if sums[k].1 > 0.0 {
            let (r, se) = (sums[k].0 / sums[k].1, sums[k].1.powf(-0.5));
            let _ = writeln!(
                md,
                "\nWeighted over the sets, {label}: r_h = {} ({:.1} %).",
                pm(r, Some(se), 3),
                100.0 * se / r
            );
        }
    }
    md.push('\n');

    // --- Stokes-Einstein with Hasimoto's correction, two boxes
    stokes_einstein(
        &cli,
        &mut md,
        [sums[1].0 / sums[1].1, sums[0].0 / sums[0].1],
    );

    // --- 2D plateau
    md.push_str("## 2D, kBT = 0.5: the zero-shear plateau at phi_ex 0.4 (paper's colloid)\n\n| rate | steps per run | eta_0 | eta_r at phi_ex 0.4 |\n|---|---|---|---|\n");
    let mut weighted = (0.0, 0.0);
    for (file, rate) in PLATEAU {
        let Some((scene, rep)) = load(&cli, file) else {
            continue;
        };
        let eta0 = rep.runs.first().and_then(|r| r.viscosity);
        let Some(e) = run_with(&rep, 0.4).and_then(|r| r.relative_viscosity) else {
            continue;
        };
        if let Some(se) = e.stderr {
            weighted.0 += e.mean / (se * se);
            weighted.1 += 1.0 / (se * se);
        }
        let _ = writeln!(
            md,
            "| {rate} | {} | {} | {} |",
            scene.run.steps,
            eta0.as_ref().map_or("-".into(), |e| pm_est(e, 3)),
            pm_est(&e, 3)
        );
    }
    if weighted.1 > 0.0 {
        let mean = weighted.0 / weighted.1;
        let _ = writeln!(
            md,
            "\nWeighted mean of these rates: eta_r = {}.\n",
            pm(mean, Some(weighted.1.powf(-0.5)), 3)
        );
    }

    let out = &cli.out;
    write_file(out, "tables.md", &md);
    g_panel.y_range = Some((0.0, 3.0));
    eta_panel.y_range = Some((0.9, 7.0));
    for (name, panel) in [
        ("g_of_r.svg", g_panel),
        ("viscosity.svg", eta_panel),
        ("viscosity_dense.svg", dense_panel),
    ] {
        write_svg(&format!("{out}/{name}"), &[panel], 1, (640, 440)).unwrap_or_else(|e| fail(&e));
    }
    println!("{md}");
}
