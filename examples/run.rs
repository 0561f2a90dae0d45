//! Run a scene file: the box, fluid, boundary, integrator, bodies, run lengths and outputs of a
//! run described in TOML (`dpd_core::scene::Scene`), as LAMMPS and HOOMD users describe theirs
//! in an input script. Prints the report and writes what the scene's `[output]` asks for.
//!
//! ```text
//! cargo run --release --example run -- examples/scenes/fig6.toml
//! cargo run --release --example run -- examples/scenes/fig5.toml --steps 2000 --quiet
//! ```
//!
//! `--steps`, `--equilibrate`, `--seed`, `--threads` and `--json` override the file, and so do
//! `--trajectory`, `--trajectory-every`, `--log`, `--log-every`, `--checkpoint` and
//! `--checkpoint-every` the `[output]` keys of the same names; `--restart PATH` continues the
//! run saved there (a scene of several runs: run K from PATH with `.runK` before its
//! extension), and the report is that of the uninterrupted run.

mod common;

use clap::Parser;
use common::{ThreadsArg, fail, or_fail, progress};
use dpd_core::scene::{RunEvent, Scene};

/// Run the scene described in a TOML file (see examples/scenes/).
#[derive(Parser, Debug)]
#[command(about, allow_negative_numbers = true, after_help = common::SWEEP_FILES)]
struct Cli {
    /// The scene file.
    #[arg(value_name = "SCENE.toml")]
    scene: String,
    /// Production steps per run (overrides `run.steps`).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    steps: Option<u64>,
    /// Steps before sampling (overrides `run.equilibrate`).
    #[arg(long)]
    equilibrate: Option<u64>,
    /// Seed (overrides `seed`).
    #[arg(long)]
    seed: Option<u64>,
    /// Write the report as JSON here (overrides `output.json`).
    #[arg(long, value_name = "PATH")]
    json: Option<String>,
    /// Only check the scene file, run nothing (`--check`, or `--check true|false`).
    #[arg(long, num_args = 0..=1, default_missing_value = "true", default_value = "false",
          value_parser = clap::builder::BoolishValueParser::new())]
    check: bool,
    /// No progress bar (`--quiet`, or `--quiet true|false`).
    #[arg(long, num_args = 0..=1, default_missing_value = "true", default_value = "false",
          value_parser = clap::builder::BoolishValueParser::new())]
    quiet: bool,
    #[command(flatten)]
    threads: ThreadsArg,
    #[command(flatten)]
    files: common::RunFiles,
}

fn main() {
    let cli: Cli = common::parse();
    // a bad file is reported as path:line: `key`: what is wrong
    let mut scene = Scene::from_file(&cli.scene).unwrap_or_else(|e| fail(&e.to_string()));
    if let Some(n) = cli.steps {
        scene.run.steps = n;
    }
    if let Some(n) = cli.equilibrate {
        scene.run.equilibrate = n;
    }
    if let Some(s) = cli.seed {
        scene.seed = s;
    }
    if let Some(n) = cli.threads.get() {
        scene.threads = Some(n);
    }
    if let Some(p) = &cli.json {
        scene.output.json = Some(p.clone());
    }
    // the files: the scene's [output] keys, each overridden by its flag
    let f = &cli.files;
    let out = &mut scene.output;
    let path = |p: &Option<std::path::PathBuf>| p.as_ref().map(|p| p.display().to_string());
    if f.trajectory.is_some() {
        out.trajectory = path(&f.trajectory);
    }
    if f.log.is_some() {
        out.log = path(&f.log);
    }
    if f.checkpoint.is_some() {
        out.checkpoint = path(&f.checkpoint);
    }
    out.trajectory_every = f.trajectory_every.or(out.trajectory_every);
    out.log_every = f.log_every.or(out.log_every);
    out.checkpoint_every = f.checkpoint_every.or(out.checkpoint_every);
    or_fail(scene.validate());
    let mut plan = scene.output.plan();
    plan.restart = f.restart.clone();
    let runs = or_fail(scene.body_counts()).len();
    or_fail(if runs > 1 {
        plan.validate_sweep()
    } else {
        plan.validate()
    });
    if cli.check {
        println!(
            "{}: a valid scene of {} steps",
            cli.scene,
            scene.total_steps()
        );
        return;
    }
    progress::start(scene.total_steps(), cli.quiet);
    let events: dpd_core::scene::ProgressFn = std::sync::Arc::new(|p| match p {
        RunEvent::Steps(n) => progress::tick(n),
        RunEvent::Run { n_bodies, of } => {
            progress::message(&format!("run with {n_bodies} bodies (of {of} runs)"))
        }
        RunEvent::Note(m) => progress::message(m),
    });
    let report = or_fail(scene.run_with(&plan, &events));
    progress::finish();
    println!(
        "{}: {}D, box {}, {} particles, {}, {}, dt = {}, {} steps per run",
        cli.scene,
        scene.dim,
        scene.box_length,
        scene.n_particles(),
        scene.boundary.kind,
        scene.integrator,
        scene.dt,
        scene.run.steps
    );
    print!("{}", report.summary());
    if let Some(path) = &scene.output.json {
        write(path, &report.to_json());
    }
    if let Some(path) = &scene.output.csv {
        write(path, &report.to_csv());
    }
}

/// Write `text` to `path`, creating its directory.
fn write(path: &str, text: &str) {
    if let Some(dir) = std::path::Path::new(path).parent()
        && !dir.as_os_str().is_empty()
    {
        std::fs::create_dir_all(dir)
            .unwrap_or_else(|e| fail(&format!("cannot create {}: {e}", dir.display())));
    }
    std::fs::write(path, text).unwrap_or_else(|e| fail(&format!("cannot write {path}: {e}")));
    println!("wrote {path}");
}
