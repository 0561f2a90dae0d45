//! What the examples share: their flags (clap, derive), one-line errors with status 2, flat
//! JSON objects, the figures' plots and tables, and the progress bar. Every computation is the
//! library's (`dpd_core::study`, `dpd_core::scene`, `dpd_core::rheology`).
#![allow(dead_code)]

pub mod colloid;
pub mod figures;
#[cfg(feature = "mpi")]
pub mod mpi;
pub mod plot;
pub mod progress;

use clap::error::ErrorKind;
use clap::{Args, Parser};
use dpd_core::DpdError;
use dpd_core::integrators::Scheme;
use dpd_core::observe::Estimate;

/// Whether this process prints and writes files: rank 0 (every process outside MPI).
pub fn is_root() -> bool {
    dpd_core::study::farm::ranks().0 == 0
}

/// Parse the command line into `T`: `--help` exits with 0, a bad flag or value with one line
/// naming it and status 2, before any work starts.
pub fn parse<T: Parser>() -> T {
    T::try_parse().unwrap_or_else(|e| match e.kind() {
        ErrorKind::DisplayHelp
        | ErrorKind::DisplayVersion
        | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => {
            let _ = e.print();
            std::process::exit(0)
        }
        _ => {
            let text = e.to_string();
            let first = text.lines().next().unwrap_or("error: bad command line");
            eprintln!("{first} (try --help)");
            std::process::exit(2)
        }
    })
}

/// Print `error: msg` and exit with status 2.
pub fn fail(msg: &str) -> ! {
    eprintln!("error: {msg}");
    std::process::exit(2)
}

/// The library's error in the words of the command line: a rejected parameter is named by
/// its flag (`run.sample_every` is `--sample-every`).
pub fn message(e: &DpdError) -> String {
    let DpdError::InvalidParameter {
        name,
        value,
        reason,
    } = e
    else {
        return e.to_string();
    };
    // a scene's placement has no flag: name its key
    if *name == "bodies.placement" {
        return format!("{name} ({value}): {reason}");
    }
    let flag = match name.rsplit('.').next().unwrap_or(name) {
        "box_length" => "--box".into(),
        "count" | "n_bodies" => "--colloids".into(),
        "fractions" => "--phis".into(),
        "radius" => "--r-eff".into(),
        other => format!("--{}", other.replace('_', "-")),
    };
    format!("{flag} {value}: {reason}")
}

/// The value, or a one-line error naming the flag and exit status 2.
pub fn or_fail<T>(r: dpd_core::Result<T>) -> T {
    r.unwrap_or_else(|e| fail(&message(&e)))
}

/// Why a value has no error bar, in the words every table, CSV note and JSON reason uses.
pub const NO_ERROR_BAR: &str = "no error bar: fewer than 2 blocks";

/// Why an estimate has no value at all.
pub const NO_SAMPLES: &str = "no estimate: no samples";

/// `mean ± stderr` with `prec` decimals for a table cell, or why there is none (no `NaN`).
pub fn pm(mean: f64, stderr: Option<f64>, prec: usize) -> String {
    match stderr.filter(|s| s.is_finite()) {
        _ if !mean.is_finite() => NO_SAMPLES.into(),
        Some(s) => format!("{mean:.prec$} ± {s:.prec$}"),
        None => format!("{mean:.prec$} ({NO_ERROR_BAR})"),
    }
}

/// An estimate as a table cell (see [`pm`]).
pub fn pm_est(e: &Estimate, prec: usize) -> String {
    match e.blocks {
        0 => NO_SAMPLES.into(),
        _ => pm(e.mean, e.stderr, prec),
    }
}

/// A CSV cell: the number, or empty where there is none (the row's `note` column says why).
pub fn cell(x: Option<f64>) -> String {
    x.filter(|v| v.is_finite())
        .map_or(String::new(), |v| v.to_string())
}

/// A number that is finite and passes `ok`, else `why`.
fn number(s: &str, ok: fn(f64) -> bool, why: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(x) if x.is_finite() && ok(x) => Ok(x),
        Ok(_) => Err(why.into()),
        Err(e) => Err(e.to_string()),
    }
}

/// A number that is finite and `> 0`.
pub fn positive(s: &str) -> Result<f64, String> {
    number(s, |x| x > 0.0, "must be finite and > 0")
}

/// A number that is finite and `>= 0`.
pub fn non_negative(s: &str) -> Result<f64, String> {
    number(s, |x| x >= 0.0, "must be finite and >= 0")
}

/// A finite number.
pub fn finite(s: &str) -> Result<f64, String> {
    number(s, |_| true, "must be finite")
}

/// A list of numbers from the command line.
#[derive(Clone, Debug, PartialEq)]
pub struct List(pub Vec<f64>);

/// A comma-separated list of numbers, each checked by `each`.
fn list_of(s: &str, each: fn(&str) -> Result<f64, String>) -> Result<List, String> {
    let v = (s.split(',').map(str::trim).filter(|t| !t.is_empty()))
        .map(|t| each(t).map_err(|e| format!("`{t}`: {e}")))
        .collect::<Result<Vec<f64>, String>>()?;
    match v.is_empty() {
        true => Err("needs at least one number".into()),
        false => Ok(List(v)),
    }
}

/// Positive numbers, comma-separated.
pub fn positive_list(s: &str) -> Result<List, String> {
    list_of(s, positive)
}

/// Fractions in `[0, 1)`, comma-separated.
pub fn fraction_list(s: &str) -> Result<List, String> {
    list_of(s, |t| {
        number(
            t,
            |x| (0.0..1.0).contains(&x),
            "a fraction must be in [0, 1)",
        )
    })
}

/// Non-zero finite numbers, comma-separated.
pub fn nonzero_list(s: &str) -> Result<List, String> {
    list_of(s, |t| {
        number(t, |x| x != 0.0, "must be finite and non-zero")
    })
}

/// Sampling and run lengths shared by every example that averages (the production length,
/// `--steps`, is each example's own: its default differs).
#[derive(Args, Clone, Copy, Debug)]
pub struct Sampling {
    /// Steps before sampling (per run).
    #[arg(long, default_value_t = 2000)]
    pub equilibrate: u64,
    /// Seed of the initial state and of the pair noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Steps between samples (at least 1).
    #[arg(long = "sample-every", default_value_t = 10, value_parser = clap::value_parser!(u64).range(1..))]
    pub sample_every: u64,
    /// Blocks for the standard errors (at least 2).
    #[arg(long, default_value_t = 20, value_parser = clap::value_parser!(u64).range(2..))]
    pub blocks: u64,
}

impl Sampling {
    /// Blocks as a count.
    pub fn blocks(&self) -> usize {
        self.blocks as usize
    }

    /// Refuse production lengths that cannot give `blocks` block means.
    pub fn check_steps(&self, steps: u64) {
        let samples = steps / self.sample_every;
        if samples < self.blocks {
            fail(&format!(
                "--steps {steps}: gives {samples} samples (every {} steps), fewer than the {} blocks of --blocks",
                self.sample_every, self.blocks
            ));
        }
    }
}

/// Trajectory, thermo log and checkpoint files, the same flags in every example that runs a
/// simulation. Values are checked before any work (`dpd_core::io::Outputs::validate`).
#[derive(Args, Clone, Debug, Default)]
pub struct RunFiles {
    /// Trajectory file: GSD (.gsd) or extended XYZ (.xyz), by extension (OVITO opens both).
    #[arg(long, value_name = "PATH")]
    pub trajectory: Option<std::path::PathBuf>,
    /// Steps between trajectory frames (at least 1; default 100).
    #[arg(long = "trajectory-every", value_name = "N",
          value_parser = clap::value_parser!(u64).range(1..))]
    pub trajectory_every: Option<u64>,
    /// Thermo log (CSV: step, time, kBT of all, solvent and constituents, pressure, P_xy, shear
    /// offset).
    #[arg(long, value_name = "PATH")]
    pub log: Option<std::path::PathBuf>,
    /// Steps between log rows (at least 1; default 100).
    #[arg(long = "log-every", value_name = "N",
          value_parser = clap::value_parser!(u64).range(1..))]
    pub log_every: Option<u64>,
    /// Checkpoint for an exact restart, rewritten atomically every --checkpoint-every steps
    /// and at the end, with the run's averages so far.
    #[arg(long, value_name = "PATH")]
    pub checkpoint: Option<std::path::PathBuf>,
    /// Steps between checkpoints (at least 1; default 10,000, soak 1,000,000, paper 100,000).
    #[arg(long = "checkpoint-every", value_name = "N",
          value_parser = clap::value_parser!(u64).range(1..))]
    pub checkpoint_every: Option<u64>,
    /// Continue the run saved in this checkpoint (give the same flags): the run, its averages,
    /// its trajectory and its log continue as if it had not stopped (frames and rows written
    /// after the checkpoint are dropped); the numbers are those of the uninterrupted run.
    #[arg(long, value_name = "PATH")]
    pub restart: Option<std::path::PathBuf>,
}

/// What the --help of an example of several runs says of their files.
pub const SWEEP_FILES: &str = "Files of several runs: run K writes the --trajectory, --log and --checkpoint \
paths with .runK before the extension (t.gsd: t.run0.gsd, t.run1.gsd, ...) and --restart PATH \
continues run K from PATH.runK; a run without a checkpoint of its own starts afresh, a finished \
one comes back from its last checkpoint without stepping.";

impl RunFiles {
    /// The library's output plan, unchecked (`checkpoint_every` unless the flag gives it).
    pub fn outputs(&self, checkpoint_every: u64) -> dpd_core::io::Outputs {
        let d = dpd_core::io::Outputs::default();
        dpd_core::io::Outputs {
            trajectory: self.trajectory.clone(),
            trajectory_every: self.trajectory_every.unwrap_or(d.trajectory_every),
            log: self.log.clone(),
            log_every: self.log_every.unwrap_or(d.log_every),
            checkpoint: self.checkpoint.clone(),
            checkpoint_every: self.checkpoint_every.unwrap_or(checkpoint_every),
            restart: self.restart.clone(),
        }
    }

    /// The plan of an example of one run (checkpoints every 10,000 steps by default), checked.
    pub fn plan(&self) -> dpd_core::io::Outputs {
        let plan = self.outputs(10_000);
        or_fail(plan.validate());
        plan
    }

    /// The plan of several runs, checked as a sweep; run `k` takes `plan.for_run_continuing(k)`.
    pub fn sweep(&self, checkpoint_every: u64) -> dpd_core::io::Outputs {
        let plan = self.outputs(checkpoint_every);
        or_fail(plan.validate_sweep());
        plan
    }
}

/// Threads.
#[derive(Args, Clone, Copy, Debug, Default)]
pub struct ThreadsArg {
    /// Threads to run on (default: all cores; results do not depend on it).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    pub threads: Option<u64>,
}

impl ThreadsArg {
    /// As the scene wants it.
    pub fn get(&self) -> Option<usize> {
        self.threads.map(|n| n as usize)
    }

    /// Apply to a builder.
    pub fn apply<D: dpd_core::geometry::Dim>(
        &self,
        b: dpd_core::simulation::SimulationBuilder<D>,
    ) -> dpd_core::simulation::SimulationBuilder<D> {
        match self.get() {
            Some(n) => b.threads(n),
            None => b,
        }
    }
}

/// A flat JSON object (keys in order of name); a list of them serializes as a list.
#[derive(Default, serde::Serialize)]
#[serde(transparent)]
pub struct Json(serde_json::Map<String, serde_json::Value>);

impl Json {
    pub fn new() -> Self {
        Self::default()
    }
    /// Any serde value (a number, a string, an object of the library's results, a list).
    pub fn value(&mut self, k: &str, v: &impl serde::Serialize) -> &mut Self {
        let v = serde_json::to_value(v).unwrap_or_else(|e| fail(&format!("{k}: {e}")));
        self.0.insert(k.to_string(), v);
        self
    }
    /// A number (a non-finite one as [`Json::opt`] writes a missing one).
    pub fn num(&mut self, k: &str, v: f64) -> &mut Self {
        self.opt(k, Some(v), "not a finite number")
    }
    /// A number that may be missing: `null` and a key `<k>_reason` with `why` when it is `None`
    /// or not finite.
    pub fn opt(&mut self, k: &str, v: Option<f64>, why: &str) -> &mut Self {
        match v.filter(|x| x.is_finite()) {
            Some(x) => self.value(k, &x),
            None => self.value(k, &()).str(&format!("{k}_reason"), why),
        }
    }
    /// The standard error of `e` under key `k` (`null` and the reason without one).
    pub fn stderr(&mut self, k: &str, e: &Estimate) -> &mut Self {
        let why = match e.blocks {
            0 => NO_SAMPLES,
            _ => NO_ERROR_BAR,
        };
        self.opt(k, e.stderr, why)
    }
    /// The mean of `e` under key `k` (`null` and the reason without samples).
    pub fn mean(&mut self, k: &str, e: &Estimate) -> &mut Self {
        self.opt(k, Some(e.mean), NO_SAMPLES)
    }
    /// An integer.
    pub fn int(&mut self, k: &str, v: u64) -> &mut Self {
        self.value(k, &v)
    }
    /// A string.
    pub fn str(&mut self, k: &str, v: &str) -> &mut Self {
        self.value(k, &v)
    }
    /// The object as text.
    pub fn finish(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default() + "\n"
    }
    /// Write to `path` (rank 0), exiting with a message on failure.
    pub fn write(&self, path: &str) {
        write_json(path, self);
    }
}

/// Write `v` (a [`Json`], a list of them) to `path` (rank 0); exits with a message on failure.
pub fn write_json(path: &str, v: &impl serde::Serialize) {
    if is_root() {
        let text = serde_json::to_string_pretty(v).unwrap_or_default() + "\n";
        std::fs::write(path, text).unwrap_or_else(|e| fail(&format!("cannot write {path}: {e}")));
    }
}

/// Write `text` to `dir/name` (rank 0), creating `dir`; exits with a message on failure.
pub fn write_file(dir: &str, name: &str, text: &str) {
    let path = format!("{dir}/{name}");
    if is_root() {
        std::fs::create_dir_all(dir)
            .and_then(|_| std::fs::write(&path, text))
            .unwrap_or_else(|e| fail(&format!("cannot write {path}: {e}")));
    }
}

/// An integrator name ([`dpd_core::integrators::IntegratorKind`]), checked when parsed.
pub fn integrator_name(s: &str) -> Result<String, String> {
    s.parse::<dpd_core::integrators::IntegratorKind>()
        .map(|_| s.to_string())
        .map_err(|e| message(&e))
}

/// The flags of the fluid examples; defaults are the paper's 2D fluid.
#[derive(Args, Clone, Debug)]
pub struct FluidArgs {
    /// Spatial dimension, 2 or 3.
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u64).range(2..=3))]
    pub dim: u64,
    /// Side L of the square or cube.
    #[arg(long = "box", default_value_t = 10.0, value_parser = positive)]
    pub l: f64,
    /// Number density n.
    #[arg(long, default_value_t = 4.0, value_parser = positive)]
    pub density: f64,
    /// Conservative amplitude a (eq. 4).
    #[arg(long, default_value_t = 18.75, value_parser = finite)]
    pub a: f64,
    /// Random amplitude sigma (eq. 6).
    #[arg(long, default_value_t = 3.0, value_parser = non_negative)]
    pub sigma: f64,
    /// Temperature kBT; gamma = sigma^2 / (2 kBT) (eq. 10).
    #[arg(long, default_value_t = 1.0, value_parser = non_negative)]
    pub kbt: f64,
    /// Weight exponent s, w_D = (1 - r/rc)^s (eq. 12).
    #[arg(long, default_value_t = 0.5, value_parser = positive)]
    pub s: f64,
    /// Time step.
    #[arg(long, default_value_t = 0.01, value_parser = positive)]
    pub dt: f64,
    /// velocity-verlet | groot-warren (lambda from --lambda) | groot-warren-LAMBDA | dpd-vv |
    /// shardlow-s1.
    #[arg(long, default_value = "groot-warren", value_parser = integrator_name)]
    pub integrator: String,
    /// Lambda of plain `groot-warren` (0.5 = velocity Verlet).
    #[arg(long, default_value_t = 0.5, value_parser = finite)]
    pub lambda: f64,
    /// Verlet-list skin (default: chosen at every list build from the measured motion).
    #[arg(long, value_parser = non_negative)]
    pub skin: Option<f64>,
}

impl FluidArgs {
    /// The integrator: plain `groot-warren` takes `--lambda`.
    pub fn integrator(&self) -> dpd_core::integrators::IntegratorKind {
        let mut kind: dpd_core::integrators::IntegratorKind = or_fail(self.integrator.parse());
        if self.integrator == "groot-warren" {
            kind.scheme = Scheme::GrootWarren {
                lambda: self.lambda,
            };
        }
        kind
    }

    /// The fluid's parameters.
    pub fn params(&self) -> dpd_core::forces::DpdParams {
        self.scene().fluid.params()
    }

    /// The run as a scene, for its checks (with the smallest skin the list starts from).
    fn scene(&self) -> dpd_core::scene::Scene {
        dpd_core::scene::Scene {
            dim: self.dim as usize,
            box_length: self.l,
            density: self.density,
            dt: self.dt,
            skin: self.skin.unwrap_or(0.3),
            fluid: dpd_core::scene::FluidSpec {
                a: self.a,
                sigma: self.sigma,
                kbt: self.kbt,
                s: self.s,
            },
            ..Default::default()
        }
    }

    /// The particle count `round(n L^d)`, the scene checked before any work.
    pub fn n_particles(&self) -> usize {
        let scene = self.scene();
        or_fail(scene.validate());
        scene.n_particles()
    }

    /// One line describing the run.
    pub fn describe(&self, n: usize, steps: u64) -> String {
        let (name, lambda) = match self.integrator().scheme {
            Scheme::VelocityVerlet => ("GrootWarren", 0.5),
            Scheme::GrootWarren { lambda } => ("GrootWarren", lambda),
            Scheme::DpdVv => ("DpdVv", self.lambda),
            Scheme::Shardlow => ("Shardlow", self.lambda),
        };
        format!(
            "{}D, N = {}, box {}, n = {}, a = {}, sigma = {}, kBT = {}, s = {}, dt = {}, {} (lambda = {}), {} steps",
            self.dim,
            n,
            self.l,
            self.density,
            self.a,
            self.sigma,
            self.kbt,
            self.s,
            self.dt,
            name,
            lambda,
            steps
        )
    }
}

/// Run `scene` (read from `path`) and write its CSV and JSON report (`json`): checkpoints go
/// beside the report every 20,000 steps, and a run interrupted earlier continues from them.
pub fn run_scene_with_checkpoints(scene: &dpd_core::scene::Scene, path: &str, json: &str) {
    use dpd_core::scene::RunEvent;
    for f in [&scene.output.csv, &scene.output.json] {
        if let Some(dir) = f.as_ref().and_then(|f| std::path::Path::new(f).parent()) {
            std::fs::create_dir_all(dir)
                .unwrap_or_else(|e| fail(&format!("{}: {e}", dir.display())));
        }
    }
    // checkpoints beside the report, and a run interrupted earlier continues from them
    let mut plan = scene.output.plan();
    plan.checkpoint = Some(std::path::Path::new(&json).with_extension("ckpt"));
    plan.checkpoint_every = 20_000;
    if let Some(c) = &plan.checkpoint {
        let runs = or_fail(scene.body_counts()).len();
        let first = if runs > 1 {
            dpd_core::io::run_path(c, 0)
        } else {
            c.clone()
        };
        if first.exists() {
            plan.restart = Some(c.clone());
        }
    }
    eprintln!("running {path} ({} steps)", scene.total_steps());
    let events: dpd_core::scene::ProgressFn = std::sync::Arc::new(|p| {
        if let RunEvent::Run { n_bodies, of } = p {
            eprintln!("  run with {n_bodies} bodies (of {of})");
        }
    });
    let report = or_fail(scene.run_with(&plan, &events));
    for (target, text) in [
        (&scene.output.csv, report.to_csv()),
        (&scene.output.json, report.to_json()),
    ] {
        if let Some(t) = target {
            std::fs::write(t, text).unwrap_or_else(|e| fail(&format!("{t}: {e}")));
        }
    }
}

/// The flags of the study examples (`spheres`, `hard_spheres`): where the scene files are,
/// whether to run those whose reports are missing, and on how many threads.
#[derive(clap::Args, Debug)]
pub struct StudyArgs {
    /// Folder of the scene files.
    #[arg(long, default_value = "examples/scenes")]
    pub scenes: String,
    /// Run every scene whose report is missing (continuing from its checkpoints).
    #[arg(long, num_args = 0..=1, default_missing_value = "true", default_value = "false",
          value_parser = clap::builder::BoolishValueParser::new())]
    pub run: bool,
    #[command(flatten)]
    pub threads: ThreadsArg,
}

impl StudyArgs {
    /// The scene `file` (under `--scenes`) and its report read by `read` from the scene's JSON
    /// path; with `--run` a scene whose report is missing is run first
    /// ([`run_scene_with_checkpoints`]). A report still missing is said on stderr.
    pub fn load<R>(
        &self,
        file: &str,
        read: impl Fn(&str) -> Option<R>,
    ) -> Option<(dpd_core::scene::Scene, R)> {
        let path = format!("{}/{file}", self.scenes);
        let mut scene =
            dpd_core::scene::Scene::from_file(&path).unwrap_or_else(|e| fail(&e.to_string()));
        let json = scene
            .output
            .json
            .clone()
            .unwrap_or_else(|| fail(&format!("{path}: the scene writes no JSON report")));
        if read(&json).is_none() && self.run {
            scene.threads = self.threads.get();
            run_scene_with_checkpoints(&scene, &path, &json);
        }
        match read(&json) {
            Some(r) => Some((scene, r)),
            None => {
                eprintln!("missing: {json} (run {path}, or pass --run)");
                None
            }
        }
    }
}
