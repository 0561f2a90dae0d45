//! Trajectories, a thermo log and a checkpoint of a small run: the paper's fluid (2D or 3D)
//! with a few spring colloids, in a periodic box or under Lees-Edwards shear.
//!
//! Writes a GSD trajectory (`--gsd`, HOOMD schema: OVITO, the `gsd` Python package and freud
//! read it) and extended XYZ (`--xyz`), both with the state before the first step and a frame
//! every `--trajectory-every` steps, and, as every example does, the output flags' files:
//! `--trajectory` (either format), a CSV thermo log (`--log`, a row every `--log-every` steps,
//! default 10 here, shown live in the progress line), checkpoints (`--checkpoint`) and
//! `--restart`; and a JSON sidecar (`--json`) with what was written: frame count, N, the
//! first and last frames' boxes and positions, file sizes. `.ci/check_trajectories.py` reads
//! the files with the `gsd` package and checks them against the sidecar.
//!
//! ```text
//! cargo run --release --example trajectory -- --gsd target/t.gsd --xyz target/t.xyz \
//!     --log target/t.csv --json target/t.json
//! cargo run --release --example trajectory -- --shear 0.5 --gsd target/shear.gsd
//! ```

mod common;

use clap::Parser;
use common::{fail, finite, non_negative, or_fail, positive, progress, Json, ThreadsArg};
use dpd_core::bodies::{SiteLayout, SitePolicy};
use dpd_core::io::{frames::placed_by_id, GsdFrame, GsdTrajectory, Labels, StateDim, XyzWriter};
use dpd_core::prelude::*;
use std::fmt::Write as _;

/// The paper's force: a = 18.75, sigma = 3, s = 1/2.
type Force = Dpd<WeightSHalf, Uniform>;

/// The colloid's layout per dimension: the paper's square of 4 in 2D, a tetrahedron in 3D.
trait Scene: StateDim {
    fn layout() -> Result<SiteLayout<Self>>;
}

impl Scene for D2 {
    fn layout() -> Result<SiteLayout<D2>> {
        SiteLayout::square(dpd_core::bodies::PAPER_SQUARE_SIDE)
    }
}

impl Scene for D3 {
    fn layout() -> Result<SiteLayout<D3>> {
        SiteLayout::tetrahedron(0.2)
    }
}

struct Setup {
    l: f64,
    density: f64,
    colloids: usize,
    kbt: f64,
    dt: f64,
    steps: u64,
    every: u64,
    seed: u64,
    gsd: Option<String>,
    xyz: Option<String>,
    plan: dpd_core::io::Outputs,
    json: Option<String>,
    quiet: bool,
    threads: Option<usize>,
}

/// A number list for JSON.
fn json_array(values: impl IntoIterator<Item = f64>) -> String {
    let mut s = String::from("[");
    for (k, v) in values.into_iter().enumerate() {
        if k > 0 {
            s.push_str(", ");
        }
        let _ = write!(s, "{v}");
    }
    s.push(']');
    s
}

fn json_rows(rows: &[[f64; 3]]) -> String {
    let inner: Vec<String> = rows.iter().map(|r| json_array(r.iter().copied())).collect();
    format!("[{}]", inner.join(", "))
}

fn frame_rows(f: &GsdFrame) -> Vec<[f64; 3]> {
    f.position.iter().map(|p| p.map(f64::from)).collect()
}

fn file_size(path: &Option<String>) -> u64 {
    path.as_ref()
        .and_then(|p| std::fs::metadata(p).ok())
        .map_or(0, |m| m.len())
}

fn run<D: Scene, B: Boundary<D> + dpd_core::io::Persist>(
    s: &Setup,
    boundary: B,
    sheared: bool,
) -> Result<()> {
    let layout = D::layout()?;
    let (mut particles, bodies) = dpd_core::bodies::SuspensionSpec {
        density: s.density,
        n_bodies: s.colloids,
        min_distance: 2.0,
        stiffness: 3000.0,
        policy: SitePolicy::Balanced,
        kbt: s.kbt,
        seed: s.seed,
        placement: dpd_core::bodies::Placement::Random,
        ..dpd_core::bodies::SuspensionSpec::new(layout.clone())
    }
    .springs(&boundary)?;
    if sheared {
        particles.add_streaming_velocity(&boundary);
    }
    let coefficients = PairCoefficients::from_sigma_kbt(18.75, 3.0, s.kbt)?;
    let force: Force = Dpd::new(WeightSHalf, Uniform(coefficients), 1.0)?;
    let integrator = GrootWarren::velocity_verlet();
    let fresh = SimulationBuilder::new(boundary, particles, force)
        .bodies(bodies)
        .integrator(integrator)
        .dt(s.dt)
        .seed(s.seed);
    // a restart continues the run saved in the checkpoint, and its files after its step
    let mut builder = s.plan.builder(fresh, force)?;
    if let Some(n) = s.threads {
        builder = builder.threads(n);
    }
    let mut sim = builder.build()?;
    let done = sim.step_count();
    let labels = Labels::by_species(sim.particles(), &["solvent", "constituent"])?
        .with_bodies(sim.bodies())?;
    let n = sim.particles().len();
    let mut files = s.plan.open_at::<D>(labels.clone(), done)?;
    let resumed = s.plan.restart.is_some();
    let mut gsd = match &s.gsd {
        Some(p) if resumed => Some(GsdTrajectory::<D>::resume(
            p,
            labels.clone(),
            s.every,
            done,
        )?),
        Some(p) => Some(GsdTrajectory::<D>::create(p, labels.clone(), s.every)?),
        None => None,
    };
    let mut xyz = match &s.xyz {
        Some(p) if resumed => Some(XyzWriter::<D>::resume(p, labels.clone(), s.every, done)?),
        Some(p) => Some(XyzWriter::<D>::create(p, labels.clone(), s.every)?),
        None => None,
    };
    // the first frame is the state before the first step, written by hand
    if done == 0 {
        let snapshot = sim.snapshot();
        if let Some(g) = gsd.as_mut() {
            g.write(&snapshot)?;
        }
        if let Some(x) = xyz.as_mut() {
            x.write(
                snapshot.step,
                snapshot.time,
                snapshot.particles,
                snapshot.boundary,
            )?;
        }
    }
    let first = match (&s.gsd, done) {
        (Some(_), 0) => gsd.as_ref().and_then(|g| g.last_frame().cloned()),
        (Some(p), _) => Some(dpd_core::io::GsdReader::open(p)?.read_frame(0)?),
        (None, _) => None,
    };
    let first_offset = first.as_ref().map_or(sim.boundary().image_offset(), |f| {
        f64::from(f.cell[3]) * sim.boundary().lengths().get(1)
    });

    progress::start(s.steps, s.quiet);
    progress::tick(done.min(s.steps));
    let chunk = s.every.max(1);
    while sim.step_count() < s.steps {
        let k = chunk.min(s.steps - sim.step_count());
        {
            let mut observers: Vec<&mut dyn Observer<D, B>> = Vec::new();
            if let Some(g) = gsd.as_mut() {
                observers.push(g);
            }
            if let Some(x) = xyz.as_mut() {
                observers.push(x);
            }
            files.run(&mut sim, k, &mut observers)?;
        }
        files.checkpoint_if_due(&sim, &[])?;
        progress::tick(k);
        if let Some(t) = files.log_summary() {
            progress::message(&t);
        }
    }
    progress::finish();
    // everything an exact restart needs (SimulationBuilder::restore_file), at the end
    files.finish(&sim, &[])?;

    let frames = gsd.as_ref().map_or(0, |g| g.n_frames());
    let xyz_frames = xyz.as_ref().map_or(0, |x| x.n_frames());
    let per = |bytes: u64, count: u64| {
        if count == 0 || n == 0 {
            0.0
        } else {
            bytes as f64 / count as f64 / n as f64
        }
    };
    let ckpt = s.plan.checkpoint.as_ref().map(|p| p.display().to_string());
    let (gsd_bytes, xyz_bytes, ckpt_bytes) =
        (file_size(&s.gsd), file_size(&s.xyz), file_size(&ckpt));
    // the empty file: header, the first index and name list
    let gsd_data = gsd_bytes.saturating_sub(256 + 128 * 32 + 1024);
    let mut line = format!(
        "{}D, N = {n} ({} colloids), {} steps{}: ",
        D::D,
        s.colloids,
        s.steps,
        if sheared { ", sheared" } else { "" }
    );
    if frames > 0 {
        let _ = write!(
            line,
            "GSD {frames} frames, {:.1} B per particle and frame; ",
            per(gsd_data, frames)
        );
    }
    if xyz_frames > 0 {
        let _ = write!(
            line,
            "XYZ {:.1} B per particle and frame; ",
            per(xyz_bytes, xyz_frames)
        );
    }
    if ckpt_bytes > 0 {
        let _ = write!(
            line,
            "checkpoint {:.1} B per particle; ",
            per(ckpt_bytes, 1)
        );
    }
    if let Some(t) = files.log_summary() {
        let _ = write!(line, "last log row: {t}");
    }
    println!("{line}");

    if let Some(path) = &s.json {
        let mut j = Json::new();
        j.int("dimensions", D::D as u64)
            .int("n", n as u64)
            .int("steps", s.steps)
            .int("every", s.every)
            .str("sheared", if sheared { "true" } else { "false" })
            .int("frames", frames)
            .int("xyz_frames", xyz_frames)
            .int("thermo_rows", files.log_rows())
            .num("gsd_bytes_per_particle_frame", per(gsd_data, frames))
            .num("xyz_bytes_per_particle_frame", per(xyz_bytes, xyz_frames))
            .num("checkpoint_bytes_per_particle", per(ckpt_bytes, 1))
            .raw(
                "types",
                &format!(
                    "[{}]",
                    labels
                        .types()
                        .iter()
                        .map(|t| format!("\"{t}\""))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            )
            .int("n_bodies", s.colloids as u64)
            .num("offset_first", first_offset)
            .num("offset_last", sim.boundary().image_offset())
            .raw(
                "box_length",
                &json_array((0..D::D).map(|a| sim.boundary().lengths().get(a))),
            );
        if let (Some(f0), Some(g)) = (first.as_ref(), gsd.as_ref()) {
            let last = g.last_frame().ok_or(DpdError::InvalidParameter {
                name: "gsd",
                value: "no frame".into(),
                reason: "internal: a trajectory without frames",
            })?;
            j.raw(
                "gsd_steps_first_last",
                &json_array([f0.step as f64, last.step as f64]),
            )
            .raw(
                "box_first",
                &json_array(f0.cell.iter().map(|&x| f64::from(x))),
            )
            .raw(
                "box_last",
                &json_array(last.cell.iter().map(|&x| f64::from(x))),
            )
            .raw("positions_first", &json_rows(&frame_rows(f0)))
            .raw("positions_last", &json_rows(&frame_rows(last)));
        }
        if xyz_frames > 0 {
            let cell = dpd_core::io::Cell::of::<D, B>(sim.boundary());
            j.raw(
                "xyz_lattice_last",
                &json_array(cell.vectors().iter().flatten().copied()),
            )
            .raw(
                "xyz_positions_last",
                &json_rows(&placed_by_id(sim.particles(), sim.boundary(), 0.0)),
            );
        }
        j.write(path);
    }
    Ok(())
}

/// Trajectories (GSD, extended XYZ), a thermo log and a checkpoint of a small run: the
/// paper's fluid with spring colloids.
#[derive(Parser, Debug)]
#[command(about, allow_negative_numbers = true)]
struct Cli {
    /// Spatial dimension, 2 or 3.
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u64).range(2..=3))]
    dim: u64,
    /// Side L of the square or cube.
    #[arg(long = "box", default_value_t = 10.0, value_parser = positive)]
    l: f64,
    /// Number density n.
    #[arg(long, default_value_t = 4.0, value_parser = positive)]
    density: f64,
    /// Spring colloids (the paper's square in 2D, a tetrahedron in 3D).
    #[arg(long, default_value_t = 4)]
    colloids: usize,
    /// Lees-Edwards shear rate (0: periodic box).
    #[arg(long, default_value_t = 0.0, value_parser = finite)]
    shear: f64,
    /// Temperature kBT.
    #[arg(long, default_value_t = 1.0, value_parser = non_negative)]
    kbt: f64,
    /// Time step.
    #[arg(long, default_value_t = 0.01, value_parser = positive)]
    dt: f64,
    /// Steps.
    #[arg(long, default_value_t = 1000, value_parser = clap::value_parser!(u64).range(1..))]
    steps: u64,
    /// Seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Write a GSD trajectory here.
    #[arg(long, value_name = "PATH")]
    gsd: Option<String>,
    /// Write an extended XYZ trajectory here.
    #[arg(long, value_name = "PATH")]
    xyz: Option<String>,
    /// Write a JSON sidecar describing the files here.
    #[arg(long, value_name = "PATH")]
    json: Option<String>,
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
    // the scene's checks before any work: box against the range, density, colloid count
    let scene = dpd_core::scene::Scene {
        dim: cli.dim as usize,
        box_length: cli.l,
        density: cli.density,
        dt: cli.dt,
        fluid: dpd_core::scene::FluidSpec {
            kbt: cli.kbt,
            ..Default::default()
        },
        bodies: Some(dpd_core::scene::BodiesSpec {
            layout: if cli.dim == 2 {
                dpd_core::compose::LayoutKind::Paper
            } else {
                dpd_core::compose::LayoutKind::Tetrahedron(0.2)
            },
            count: Some(cli.colloids),
            ..Default::default()
        }),
        ..Default::default()
    };
    or_fail(scene.validate());
    let mut plan = cli.files.plan();
    // a log row every 10 steps here unless --log-every says otherwise
    plan.log_every = cli.files.log_every.unwrap_or(10);
    let s = Setup {
        l: cli.l,
        density: cli.density,
        colloids: cli.colloids,
        kbt: cli.kbt,
        dt: cli.dt,
        steps: cli.steps,
        every: plan.trajectory_every,
        seed: cli.seed,
        gsd: cli.gsd.clone(),
        xyz: cli.xyz.clone(),
        plan,
        json: cli.json.clone(),
        quiet: cli.quiet,
        threads: cli.threads.get(),
    };
    let rate = cli.shear;
    let result = match (cli.dim, rate != 0.0) {
        (2, false) => Periodic::<D2>::cube(s.l).and_then(|b| run::<D2, _>(&s, b, false)),
        (2, true) => LeesEdwards::<D2>::steady(s.l, rate).and_then(|b| run::<D2, _>(&s, b, true)),
        (3, false) => Periodic::<D3>::cube(s.l).and_then(|b| run::<D3, _>(&s, b, false)),
        _ => LeesEdwards::<D3>::steady(s.l, rate).and_then(|b| run::<D3, _>(&s, b, true)),
    };
    if let Err(e) = result {
        fail(&common::message(&e));
    }
}
