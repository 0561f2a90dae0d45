//! The main job's output holds only finite numbers: `paper --steps 300` (the built example
//! binary, as `tests/suite/cli.rs` runs it) writes CSV files, a JSON file and `summary.md` in which
//! no number is NaN or infinite, a missing value is said in words (an empty CSV cell with a
//! note, `null` with a `_reason` key in JSON), and the summary opens with its five-line
//! verdict. 300 steps per run give error bars of one sample per block and dilute fits that
//! may fail: the output must say so rather than print `NaN`. The figures' numbers are checked
//! against their physics too (`figures_hold_their_physics`), within their error bars at these
//! lengths.
//!
//! The binary is the one cargo builds next to this test (`cargo test` builds every example
//! in the same profile); when it is missing, the test builds the examples first.

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::examples_bin::binary;

/// Every token of `text` that reads as a number but is not finite (`NaN`, `inf`, `-inf`,
/// `1e999`), with its line.
fn non_finite(text: &str) -> Vec<(usize, String)> {
    let mut bad = Vec::new();
    for (k, line) in text.lines().enumerate() {
        let tokens = line.split(|c: char| !(c.is_ascii_alphanumeric() || "+-._".contains(c)));
        for t in tokens.filter(|t| !t.is_empty()) {
            // Rust reads "NaN", "inf", "infinity" (any case, signed) as numbers
            if let Ok(x) = t.parse::<f64>()
                && !x.is_finite()
            {
                bad.push((k + 1, line.to_string()));
            }
        }
    }
    bad
}

fn files_with(dir: &Path, ext: &str) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .expect("output directory")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == ext))
        .collect();
    v.sort();
    v
}

#[test]
fn checker_finds_non_finite_numbers() {
    // the scan itself must be able to fail
    assert_eq!(non_finite("a,NaN,1").len(), 1);
    assert_eq!(non_finite("r_h 0.000 ± NaN").len(), 1);
    assert_eq!(non_finite("\"eta\": inf,").len(), 1);
    assert_eq!(non_finite("x = -inf").len(), 1);
    assert_eq!(non_finite("1e999").len(), 1);
    assert!(non_finite("1.5e-3, -2, +0.19 ± 0.03, information, infinite, nano, null").is_empty());
}

#[test]
fn paper_on_tiny_lengths_writes_only_finite_numbers() {
    let dir = std::env::temp_dir().join(format!("dpd_core_paper_output_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temporary directory");
    let json = dir.join("paper.json");
    let out = Command::new(binary("paper"))
        .args(["--steps", "300", "--quiet", "--out"])
        .arg(&dir)
        .arg("--json")
        .arg(&json)
        .current_dir(&dir)
        .output()
        .expect("run paper");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "paper failed: {stderr}");

    let csvs = files_with(&dir, "csv");
    let mut checked = csvs.clone();
    checked.push(json.clone());
    checked.push(dir.join("summary.md"));
    // every figure's table
    for name in [
        "fig3_spring_forces.csv",
        "fig4_rdf_kbt1.csv",
        "fig5_temperature.csv",
        "fig6_viscosity.csv",
    ] {
        assert!(
            csvs.iter().any(|p| p.ends_with(name)),
            "{name} missing among {csvs:?}"
        );
    }
    let mut failures = Vec::new();
    for path in &checked {
        let text = std::fs::read_to_string(path)
            .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
        assert!(!text.trim().is_empty(), "{} is empty", path.display());
        for (line, content) in non_finite(&text) {
            failures.push(format!("{}:{line}: {content}", path.display()));
        }
    }
    assert!(
        failures.is_empty(),
        "non-finite numbers in the output:\n{}",
        failures.join("\n")
    );

    // a null in JSON comes with its reason
    let text = std::fs::read_to_string(&json).expect("json");
    for line in text.lines().filter(|l| l.contains(": null")) {
        let key = line.trim().split('"').nth(1).expect("a key");
        assert!(
            text.contains(&format!("\"{key}_reason\"")),
            "{key} is null without a reason"
        );
    }
    // the summary opens with the verdict, one line per figure
    let summary = std::fs::read_to_string(dir.join("summary.md")).expect("summary");
    let verdict: Vec<&str> = summary
        .lines()
        .skip_while(|l| !l.starts_with("## Verdict"))
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .take_while(|l| !l.starts_with('#') && !l.starts_with("Steps per run"))
        .collect();
    assert_eq!(verdict.len(), 5, "verdict: {verdict:?}");
    for (k, fig) in ["Fig. 3", "Fig. 4", "Fig. 5", "Fig. 6", "Fig. 6"]
        .iter()
        .enumerate()
    {
        assert!(verdict[k].contains(fig), "line {k}: {}", verdict[k]);
    }
    let first_table = summary.find('|').expect("a table");
    let verdict_at = summary.find("## Verdict").expect("a verdict");
    assert!(
        verdict_at < first_table,
        "the verdict comes before the tables"
    );
    figures_hold_their_physics(&dir);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The rows of a CSV file written by `paper`, by column name (no quoted commas there).
fn csv_rows(path: &Path) -> Vec<std::collections::HashMap<String, String>> {
    let text = std::fs::read_to_string(path).expect("csv");
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .expect("header")
        .split(',')
        .map(str::to_string)
        .collect();
    lines
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            header
                .iter()
                .cloned()
                .zip(l.split(',').map(str::to_string))
                .collect()
        })
        .collect()
}

fn num(row: &std::collections::HashMap<String, String>, key: &str) -> f64 {
    row[key]
        .parse()
        .unwrap_or_else(|e| panic!("{key} = {:?}: {e}", row[key]))
}

/// The figures' numbers at `paper --steps 300` (300 steps per run after 300 of equilibration:
/// error bars of about 1 % on a domain kBT, far wider on the viscosities), each against what the
/// physics says and within 5 of its own standard errors, so that a broken model fails:
///
/// - Fig. 3: the balanced base's springs sum to round-off over the body at every step, and a
///   constituent's mean squared spring force is the tethers' equipartition `H kBT (d p - d -
///   n_rot) / p` (the best rigid fit takes `d + n_rot` of the `d p` coordinates; p = 4, H =
///   3000) times velocity Verlet's harmonic distortion 1.077 at dt = 0.01 (docs/integrators.md),
///   within 30 % (about 2.5 standard errors of a mean square over the 300 correlated steps).
/// - Fig. 4: no solvent within 0.2 of the colloid's centre (the constituents sit at 0.177), and
///   far from it (2 <= q < 3, the end of its range) g(q) is 1 within 6 % (about 4 standard errors of the pooled
///   counts), around the colloid and between solvent particles.
/// - Fig. 5: the spring suspensions' domain kBT is 1; the frozen suspensions' is the
///   equipartition value of rigid bodies of 4 constituents (each body's d translational degrees
///   of freedom with the share 1 - M_b / M and one rotational, the solvent's N_s - M_s / M,
///   over d (N - 1)); the Newton-Euler base heats its constituents.
/// - Fig. 6: eta_r is eta / eta(0) of the rows' own numbers, and the fluids' viscosity agrees
///   with its long-run values (kBT = 1: 3.08, docs/viscosity.md; kBT = 0.5: 6.02,
///   docs/measurements.md), which at these lengths only catches gross errors.
fn figures_hold_their_physics(dir: &Path) {
    let within = |label: &str, x: f64, target: f64, se: f64| {
        assert!(se.is_finite() && se > 0.0, "{label}: standard error {se}");
        assert!(
            (x - target).abs() < 5.0 * se,
            "{label}: {x} +- {se}, expected {target}"
        );
    };
    // Fig. 3
    let rows = csv_rows(&dir.join("fig3_spring_forces.csv"));
    assert!(rows.len() >= 300, "{} rows", rows.len());
    let mut f2 = 0.0;
    for r in &rows {
        let f = num(r, "fx").hypot(num(r, "fy"));
        let sum = num(r, "sum_x").hypot(num(r, "sum_y"));
        assert!(
            sum <= 1e-10 * f.max(1.0),
            "step {}: sum {sum}, one {f}",
            r["step"]
        );
        f2 += f * f;
    }
    f2 /= rows.len() as f64;
    let expected = 3000.0 * 1.0 * (8.0 - 3.0) / 4.0 * 1.077;
    assert!(
        (f2 / expected - 1.0).abs() < 0.3,
        "Fig. 3: mean squared spring force {f2}, equipartition {expected}"
    );
    // Fig. 4
    for kbt in ["1", "0.5"] {
        let rows = csv_rows(&dir.join(format!("fig4_rdf_kbt{kbt}.csv")));
        let (mut far, mut n) = ([0.0; 2], 0);
        for r in &rows {
            let q = num(r, "q");
            let g = [num(r, "g_colloid"), num(r, "g_solvent")];
            if q < 0.2 {
                assert_eq!(
                    g[0], 0.0,
                    "Fig. 4, kBT {kbt}: solvent at q = {q} from the centre"
                );
            } else if (2.0..3.0).contains(&q) {
                far[0] += g[0];
                far[1] += g[1];
                n += 1;
            }
        }
        for (what, g) in ["around the colloid", "solvent-solvent"].iter().zip(far) {
            let g = g / n as f64;
            assert!(
                n >= 90 && (g - 1.0).abs() < 0.06,
                "Fig. 4, kBT {kbt}: far g {what} {g}"
            );
        }
    }
    // Fig. 5 (box 10 x 10, N = 400, 4 constituents of mass 1 per colloid)
    let (n_all, d) = (400.0, 2.0);
    for r in csv_rows(&dir.join("fig5_temperature.csv")) {
        let (model, bodies) = (r["model"].as_str(), num(&r, "n_colloids"));
        let label = format!("Fig. 5, {model}, {bodies} colloids");
        let (kbt, se) = (num(&r, "kbt_domain"), num(&r, "kbt_domain_stderr"));
        assert!(se < 0.02, "{label}: kBT error bar {se}");
        match model {
            "frozen" => {
                let solvent = n_all - 4.0 * bodies;
                let twice_ke =
                    d * (solvent - solvent / n_all) + bodies * (d * (1.0 - 4.0 / n_all) + 1.0);
                within(&label, kbt, twice_ke / (d * (n_all - 1.0)), se);
            }
            "spring" => within(&label, kbt, 1.0, se),
            _ if bodies > 0.0 => {
                let (c, se) = (
                    num(&r, "kbt_constituents"),
                    num(&r, "kbt_constituents_stderr"),
                );
                assert!(
                    c > 1.0 + 5.0 * se,
                    "{label}: constituents {c} +- {se} not heated"
                );
            }
            _ => within(&label, kbt, 1.0, se),
        }
    }
    // Fig. 6
    let rows = csv_rows(&dir.join("fig6_viscosity.csv"));
    for kbt in ["1", "0.5"] {
        let runs: Vec<_> = rows.iter().filter(|r| r["kbt"] == kbt).collect();
        let fluid = runs
            .iter()
            .find(|r| r["n_colloids"] == "0")
            .expect("the fluid's run");
        let eta0 = num(fluid, "eta");
        let reference = if kbt == "1" { 3.08 } else { 6.02 };
        within(
            &format!("Fig. 6, kBT {kbt}: fluid"),
            eta0,
            reference,
            num(fluid, "eta_stderr"),
        );
        for r in &runs {
            let eta_r = num(r, "eta_r");
            assert!(
                (eta_r - num(r, "eta") / eta0).abs() <= 1e-12 * eta_r.abs().max(1.0),
                "Fig. 6, kBT {kbt}, {} colloids: eta_r {eta_r}",
                r["n_colloids"]
            );
        }
    }
}

/// Every file under `dir` (relative paths, sorted), but those under the folders `skip`.
fn tree(dir: &Path, skip: &[&str]) -> Vec<PathBuf> {
    fn walk(root: &Path, at: &Path, skip: &[&str], out: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(at)
            .expect("read dir")
            .filter_map(|e| e.ok())
        {
            let p = e.path();
            let rel = p.strip_prefix(root).expect("inside").to_path_buf();
            if p.is_dir() {
                if !skip.iter().any(|s| rel == Path::new(s)) {
                    walk(root, &p, skip, out);
                }
            } else {
                out.push(rel);
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, dir, skip, &mut out);
    out.sort();
    out
}

/// `paper` killed three times (a hidden flag stops it as a kill would, status 3: in Fig. 3's
/// production, where the spring-force series and the sampler come back from a checkpoint of
/// step 3,000 with frames and rows written up to 4,000; in Fig. 5's first run at the same
/// place; in Fig. 6, whose runs go side by side) and started again with the same flags each
/// time writes, bit for bit, the CSV, SVG, JSON and summary files of a run that was never
/// interrupted, the same thermo logs and the same trajectories frame for frame, and removes
/// its checkpoints at the end.
#[test]
fn paper_killed_and_started_again_writes_the_files_of_an_uninterrupted_run() {
    let base = std::env::temp_dir().join(format!("dpd_core_paper_restart_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&base);
    let run = |out: &Path, extra: &[&str]| -> Option<i32> {
        std::fs::create_dir_all(out.join("files")).expect("dir");
        let o = Command::new(binary("paper"))
            .args(["--steps", "2500", "--quiet", "--checkpoint-every", "1500"])
            .args(["--trajectory-every", "500", "--log-every", "250"])
            .arg("--out")
            .arg(out)
            .arg("--json")
            .arg(out.join("paper.json"))
            .arg("--trajectory")
            .arg(out.join("files/t.gsd"))
            .arg("--log")
            .arg(out.join("files/log.csv"))
            .args(extra)
            .current_dir(&base)
            .output()
            .expect("run paper");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!err.contains("panicked"), "{err}");
        o.status.code()
    };
    std::fs::create_dir_all(&base).expect("dir");
    let (whole, killed) = (base.join("whole"), base.join("killed"));
    assert_eq!(run(&whole, &["--threads", "1"]), Some(0));
    for stop in ["4000", "16000", "100000"] {
        let code = run(&killed, &["--threads", "2", "--stop-after-steps", stop]);
        assert_eq!(code, Some(3), "stopped after {stop} steps");
        assert!(killed.join("checkpoints").is_dir(), "checkpoints kept");
    }
    assert!(
        !killed.join("summary.md").exists(),
        "the killed runs wrote no summary"
    );
    assert_eq!(run(&killed, &[]), Some(0));
    assert!(
        !killed.join("checkpoints").exists(),
        "checkpoints removed at the end"
    );
    let files = tree(&whole, &["files"]);
    assert_eq!(files, tree(&killed, &["files"]), "the same files");
    assert!(files.len() >= 10, "{files:?}");
    for f in &files {
        let (a, b) = (
            std::fs::read(whole.join(f)).expect("whole"),
            std::fs::read(killed.join(f)).expect("killed"),
        );
        assert!(a == b, "{} differs", f.display());
    }
    let logs = tree(&whole.join("files"), &[]);
    assert_eq!(logs, tree(&killed.join("files"), &[]));
    // 31 runs (Figs. 3 and 4: 3, Fig. 5: 16, Fig. 6: 12), a trajectory and a log each
    assert_eq!(logs.len(), 62, "{logs:?}");
    for f in &logs {
        let (a, b) = (whole.join("files").join(f), killed.join("files").join(f));
        if f.extension().is_some_and(|e| e == "gsd") {
            let frames = |p: &Path| {
                let mut r = dpd_core::io::GsdReader::open(p).expect("gsd");
                (0..r.n_frames())
                    .map(|k| r.read_frame(k).expect("frame"))
                    .collect::<Vec<_>>()
            };
            let (fa, fb) = (frames(&a), frames(&b));
            assert_eq!(
                fa.len(),
                9,
                "{}: a frame every 500 of 4,500 steps",
                f.display()
            );
            assert!(fa == fb, "{}: the trajectories differ", f.display());
        } else {
            let (ta, tb) = (std::fs::read(&a).expect("a"), std::fs::read(&b).expect("b"));
            assert!(ta == tb, "{} differs", f.display());
        }
    }
    let _ = std::fs::remove_dir_all(&base);
}
