//! Helpers shared by the examples: flag parsing and a tiny JSON writer.
//! (Kept dependency-free; each example declares its flags with defaults and help text.)
#![allow(dead_code)]

pub mod colloid;
pub mod plot;
pub mod progress;
pub mod schemes;
pub mod suspension;
pub mod temperature;
pub mod viscosity;

use dpd_core::forces::DpdParams;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::str::FromStr;

/// One command-line flag: `--name VALUE`, or a switch when `default` is "false".
pub struct Flag {
    pub name: &'static str,
    pub default: &'static str,
    pub help: &'static str,
}

/// Shorthand constructor.
pub const fn flag(name: &'static str, default: &'static str, help: &'static str) -> Flag {
    Flag {
        name,
        default,
        help,
    }
}

/// Parsed flags.
pub struct Flags {
    values: BTreeMap<&'static str, String>,
}

impl Flags {
    /// Parse `std::env::args`; prints help and exits on `--help`, exits with 2 on a bad flag.
    pub fn parse(about: &str, spec: &[Flag]) -> Flags {
        let mut values: BTreeMap<&'static str, String> = spec
            .iter()
            .map(|f| (f.name, f.default.to_string()))
            .collect();
        let mut args = std::env::args().skip(1);
        while let Some(arg) = args.next() {
            if arg == "--help" || arg == "-h" {
                println!("{about}\n\nFlags:");
                for f in spec {
                    let d = if f.default.is_empty() {
                        "(none)"
                    } else {
                        f.default
                    };
                    println!("  --{:<22} {} [default: {}]", f.name, f.help, d);
                }
                std::process::exit(0);
            }
            let (name, inline) = match arg.strip_prefix("--") {
                Some(rest) => match rest.split_once('=') {
                    Some((n, v)) => (n.to_string(), Some(v.to_string())),
                    None => (rest.to_string(), None),
                },
                None => fail(&format!("unexpected argument `{arg}` (try --help)")),
            };
            let Some(f) = spec.iter().find(|f| f.name == name) else {
                fail(&format!("unknown flag `--{name}` (try --help)"))
            };
            let value = if f.default == "false" && inline.is_none() {
                "true".to_string()
            } else {
                match inline.or_else(|| args.next()) {
                    Some(v) => v,
                    None => fail(&format!("flag `--{name}` needs a value")),
                }
            };
            values.insert(f.name, value);
        }
        Flags { values }
    }

    /// The value of `name` parsed as `T` (exits with a message if it does not parse).
    pub fn get<T: FromStr>(&self, name: &str) -> T {
        let raw = self
            .values
            .get(name)
            .unwrap_or_else(|| fail(&format!("internal: flag `{name}` not declared")));
        raw.parse()
            .unwrap_or_else(|_| fail(&format!("flag `--{name}`: cannot parse `{raw}`")))
    }

    /// The value of `name` as a string; `None` when empty.
    pub fn opt(&self, name: &str) -> Option<String> {
        self.values.get(name).filter(|v| !v.is_empty()).cloned()
    }

    /// A switch.
    pub fn on(&self, name: &str) -> bool {
        self.get::<bool>(name)
    }
}

/// Print a message and exit with status 2.
pub fn fail(msg: &str) -> ! {
    eprintln!("error: {msg}");
    std::process::exit(2)
}

/// A flat JSON object written in insertion order.
#[derive(Default)]
pub struct Json {
    body: String,
}

impl Json {
    pub fn new() -> Self {
        Self::default()
    }
    fn key(&mut self, k: &str) {
        if !self.body.is_empty() {
            self.body.push_str(",\n");
        }
        let _ = write!(self.body, "  \"{k}\": ");
    }
    /// A number (non-finite values become `null`).
    pub fn num(&mut self, k: &str, v: f64) -> &mut Self {
        self.key(k);
        if v.is_finite() {
            let _ = write!(self.body, "{v}");
        } else {
            self.body.push_str("null");
        }
        self
    }
    /// An integer.
    pub fn int(&mut self, k: &str, v: u64) -> &mut Self {
        self.key(k);
        let _ = write!(self.body, "{v}");
        self
    }
    /// A string (no escaping beyond quotes and backslashes).
    pub fn str(&mut self, k: &str, v: &str) -> &mut Self {
        self.key(k);
        let _ = write!(
            self.body,
            "\"{}\"",
            v.replace('\\', "\\\\").replace('"', "\\\"")
        );
        self
    }
    /// A raw JSON value (array or object built elsewhere).
    pub fn raw(&mut self, k: &str, v: &str) -> &mut Self {
        self.key(k);
        self.body.push_str(v);
        self
    }
    /// The object as text.
    pub fn finish(&self) -> String {
        format!("{{\n{}\n}}\n", self.body)
    }
    /// Write to `path`, exiting with a message on failure.
    pub fn write(&self, path: &str) {
        std::fs::write(path, self.finish())
            .unwrap_or_else(|e| fail(&format!("cannot write {path}: {e}")));
    }
}

/// Flags of every run of the body examples: lengths, seed, stiffness, sampling, outputs.
pub fn run_flags(steps: &'static str) -> Vec<Flag> {
    vec![
        flag("steps", steps, "production steps (per run)"),
        flag("equilibrate", "2000", "steps before sampling (per run)"),
        flag("seed", "1", "seed"),
        flag("stiffness", "3000", "spring stiffness H"),
        flag("sample-every", "10", "steps between samples"),
        flag("blocks", "20", "blocks for the standard errors"),
        flag("out", "", "directory for the CSV (and SVG) files"),
        flag("json", "", "write the results as JSON to this path"),
    ]
}

/// The flags every fluid example takes; defaults are the paper's 2D fluid.
pub fn fluid_flags() -> Vec<Flag> {
    vec![
        flag("dim", "2", "spatial dimension, 2 or 3"),
        flag("box", "10", "side L of the square or cube"),
        flag("density", "4", "number density n"),
        flag("a", "18.75", "conservative amplitude a (eq. 4)"),
        flag("sigma", "3", "random amplitude sigma (eq. 6)"),
        flag(
            "kbt",
            "1",
            "temperature kBT; gamma = sigma^2 / (2 kBT) (eq. 10)",
        ),
        flag("s", "0.5", "weight exponent s, w_D = (1 - r/rc)^s (eq. 12)"),
        flag("dt", "0.01", "time step"),
        flag("steps", "10000", "production steps"),
        flag("equilibrate", "2000", "steps before sampling"),
        flag(
            "integrator",
            "groot-warren",
            "groot-warren (with --lambda) | dpd-vv | shardlow-s1",
        ),
        flag(
            "lambda",
            "0.5",
            "Groot-Warren lambda (0.5 = velocity Verlet)",
        ),
        flag("seed", "1", "seed of the initial state and the pair noise"),
        flag("skin", "0.3", "Verlet-list skin"),
        flag("sample-every", "10", "steps between samples"),
        flag("blocks", "20", "blocks for the standard errors"),
        flag("json", "", "write the results as JSON to this path"),
        flag(
            "threads",
            "0",
            "threads (0: all cores; results do not depend on it)",
        ),
    ]
}

/// The integrator a fluid example runs (`--integrator`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FluidScheme {
    GrootWarren,
    DpdVv,
    Shardlow,
}

/// What a fluid example does with its simulation once built, whatever the integrator.
pub trait WithSimulation<D: dpd_core::geometry::Dim, B, F> {
    type Output;
    fn run<I: dpd_core::integrators::Integrator<D>>(
        self,
        sim: dpd_core::simulation::Simulation<D, B, F, I>,
    ) -> dpd_core::Result<Self::Output>;
}

impl FluidSetup {
    /// Build `builder` with the chosen integrator (and this setup's dt, seed, skin) and hand
    /// the simulation to `then`.
    pub fn build<D, B, F, W>(
        &self,
        builder: dpd_core::simulation::SimulationBuilder<D, B, F>,
        then: W,
    ) -> dpd_core::Result<W::Output>
    where
        D: dpd_core::geometry::Dim,
        B: dpd_core::boundary::Boundary<D>,
        F: dpd_core::forces::PairForce<D>,
        W: WithSimulation<D, B, F>,
    {
        use dpd_core::integrators::{DpdVv, GrootWarren, Shardlow};
        let mut b = builder.dt(self.dt).seed(self.seed).skin(self.skin);
        if self.threads > 0 {
            b = b.threads(self.threads);
        }
        match self.integrator {
            FluidScheme::GrootWarren => {
                then.run(b.integrator(GrootWarren::new(self.lambda)?).build()?)
            }
            FluidScheme::DpdVv => then.run(b.integrator(DpdVv::new()).build()?),
            FluidScheme::Shardlow => then.run(b.integrator(Shardlow::new()).build()?),
        }
    }
}

/// The values of [`fluid_flags`].
#[derive(Clone, Copy, Debug)]
pub struct FluidSetup {
    pub dim: usize,
    pub l: f64,
    pub density: f64,
    pub n: usize,
    pub params: DpdParams,
    pub dt: f64,
    pub steps: u64,
    pub equilibrate: u64,
    pub integrator: FluidScheme,
    pub lambda: f64,
    pub seed: u64,
    pub skin: f64,
    pub every: u64,
    pub blocks: usize,
    pub threads: usize,
}

impl FluidSetup {
    /// Read the fluid flags.
    pub fn from_flags(f: &Flags) -> Self {
        let dim: usize = f.get("dim");
        if dim != 2 && dim != 3 {
            fail("--dim must be 2 or 3");
        }
        let l: f64 = f.get("box");
        let density: f64 = f.get("density");
        if !(density > 0.0 && density.is_finite() && l > 0.0 && l.is_finite()) {
            fail("--density and --box must be positive");
        }
        Self {
            dim,
            l,
            density,
            n: (density * l.powi(dim as i32)).round() as usize,
            params: DpdParams {
                a: f.get("a"),
                sigma: f.get("sigma"),
                kbt: f.get("kbt"),
                s: f.get("s"),
                rc: 1.0,
            },
            dt: f.get("dt"),
            steps: f.get("steps"),
            equilibrate: f.get("equilibrate"),
            integrator: match f.get::<String>("integrator").as_str() {
                "groot-warren" => FluidScheme::GrootWarren,
                "dpd-vv" => FluidScheme::DpdVv,
                "shardlow-s1" => FluidScheme::Shardlow,
                other => fail(&format!(
                    "unknown --integrator {other} (groot-warren | dpd-vv | shardlow-s1)"
                )),
            },
            lambda: f.get("lambda"),
            seed: f.get("seed"),
            skin: f.get("skin"),
            every: f.get::<u64>("sample-every").max(1),
            blocks: f.get("blocks"),
            threads: f.get("threads"),
        }
    }

    /// One line describing the run.
    pub fn describe(&self) -> String {
        let p = self.params;
        format!(
            "{}D, N = {}, box {}, n = {}, a = {}, sigma = {}, kBT = {}, s = {}, dt = {}, {:?} (lambda = {}), {} steps",
            self.dim, self.n, self.l, self.density, p.a, p.sigma, p.kbt, p.s, self.dt, self.integrator, self.lambda, self.steps
        )
    }
}

/// A comma-separated list of numbers (exits with a message naming `flag` if one does not parse).
pub fn parse_list(s: &str, flag: &str) -> Vec<f64> {
    s.split(',')
        .filter(|t| !t.trim().is_empty())
        .map(|t| {
            t.trim()
                .parse()
                .unwrap_or_else(|_| fail(&format!("--{flag}: cannot parse `{t}`")))
        })
        .collect()
}

/// Write JSON objects (each from [`Json::finish`]) as one array.
pub fn write_json_rows(path: &str, rows: &[String]) {
    let body = format!("[\n{}]\n", rows.join(",\n"));
    std::fs::write(path, body).unwrap_or_else(|e| fail(&format!("cannot write {path}: {e}")));
}

/// Write `text` to `dir/name`, creating `dir`; exits with a message on failure.
pub fn write_file(dir: &str, name: &str, text: &str) {
    let path = format!("{dir}/{name}");
    std::fs::create_dir_all(dir)
        .and_then(|_| std::fs::write(&path, text))
        .unwrap_or_else(|e| fail(&format!("cannot write {path}: {e}")));
}
