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
use common::{Json, ThreadsArg, fail, finite, non_negative, or_fail, positive, progress};
use dpd_core::bodies::{SiteLayout, SitePolicy};
use dpd_core::io::DEFAULT_TYPE_NAMES;
use dpd_core::io::frames::placed_by_id;
use dpd_core::io::{GsdFrame, GsdTrajectory, Labels, ThermoLog, XyzWriter};
use dpd_core::prelude::*;
use std::fmt::Write as _;

/// The paper's force: a = 18.75, sigma = 3, s = 1/2.
type Force = Dpd<WeightSHalf, OneSpecies>;

/// The colloid's layout per dimension: the paper's square of 4 in 2D, a tetrahedron in 3D.
trait Scene: dpd_core::bodies::RigidDim {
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

fn frame_rows(f: &GsdFrame) -> Vec<[f64; 3]> {
    f.position.iter().map(|p| p.map(f64::from)).collect()
}

fn file_size(path: &Option<String>) -> u64 {
    path.as_ref()
        .and_then(|p| std::fs::metadata(p).ok())
        .map_or(0, |m| m.len())
}

fn run<D: Scene>(s: &Setup, boundary: SimBox<D>) -> Result<()> {
    let sheared = boundary.sheared();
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
    let force: Force = Dpd::new(WeightSHalf, OneSpecies(coefficients), 1.0)?;
    let mut builder = SimulationBuilder::new(boundary, particles, force)
        .bodies(bodies)
        .dt(s.dt)
        .seed(s.seed);
    if let Some(n) = s.threads {
        builder = builder.threads(n);
    }
    let mut sim = builder.build()?;
    let labels = Labels::of(
        sim.particles(),
        sim.bodies(),
        &DEFAULT_TYPE_NAMES.map(String::from),
    )?;
    let n = sim.particles().len();
    let gsd = match &s.gsd {
        Some(p) => Some(sim.attach(
            "gsd",
            Trigger::every(s.every),
            GsdTrajectory::<D>::new(p, s.every)?.with_labels(labels.clone()),
        )?),
        None => None,
    };
    let xyz = match &s.xyz {
        Some(p) => Some(sim.attach(
            "xyz",
            Trigger::every(s.every),
            XyzWriter::<D>::new(p, s.every)?.with_labels(labels.clone()),
        )?),
        None => None,
    };
    // the log, the checkpoints; a restart continues the run saved in the checkpoint, and its
    // files after its step
    s.plan.prepare(&mut sim)?;
    let done = sim.step_count();
    // the first frame is the state before the first step, written by hand
    if done == 0 {
        if let Some(h) = gsd.clone() {
            let mut g = sim.remove(h)?;
            g.write(&sim.snapshot())?;
            sim.attach("gsd", Trigger::every(s.every), g)?;
        }
        if let Some(h) = xyz.clone() {
            let mut x = sim.remove(h)?;
            x.write(&sim.snapshot())?;
            sim.attach("xyz", Trigger::every(s.every), x)?;
        }
    }
    let first = match &s.gsd {
        Some(p) => Some(dpd_core::io::GsdReader::open(p)?.read_frame(0)?),
        None => None,
    };
    let first_offset = first.as_ref().map_or(sim.boundary().image_offset(), |f| {
        f64::from(f.cell[3]) * sim.boundary().lengths().get(1)
    });

    progress::start(s.steps, s.quiet);
    progress::tick(done.min(s.steps));
    sim.add(progress::counting(s.every.max(1), done));
    sim.run_until(s.steps)?;
    progress::finish();
    let gsd = gsd.and_then(|h| sim.find::<GsdTrajectory<D>>(h.name()));
    let xyz = xyz.and_then(|h| sim.find::<XyzWriter<D>>(h.name()));
    let log = sim.find::<ThermoLog>("thermo-log");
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
    if let Some(t) = log.filter(|l| l.last().is_some()).map(|l| l.summary()) {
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
            .int("thermo_rows", log.map_or(0, |l| l.rows()))
            .num("gsd_bytes_per_particle_frame", per(gsd_data, frames))
            .num("xyz_bytes_per_particle_frame", per(xyz_bytes, xyz_frames))
            .num("checkpoint_bytes_per_particle", per(ckpt_bytes, 1))
            .value("types", &labels.types())
            .int("n_bodies", s.colloids as u64)
            .num("offset_first", first_offset)
            .num("offset_last", sim.boundary().image_offset())
            .value(
                "box_length",
                &(0..D::D)
                    .map(|a| sim.boundary().lengths().get(a))
                    .collect::<Vec<_>>(),
            );
        if let (Some(f0), Some(g)) = (first.as_ref(), gsd.as_ref()) {
            let last = g.last_frame().ok_or(DpdError::InvalidParameter {
                name: "gsd",
                value: "no frame".into(),
                reason: "internal: a trajectory without frames",
            })?;
            let cell = |f: &GsdFrame| f.cell.iter().map(|&x| f64::from(x)).collect::<Vec<_>>();
            j.value("gsd_steps_first_last", &[f0.step, last.step])
                .value("box_first", &cell(f0))
                .value("box_last", &cell(last))
                .value("positions_first", &frame_rows(f0))
                .value("positions_last", &frame_rows(last));
        }
        if xyz_frames > 0 {
            let cell = dpd_core::io::Cell::of::<D, _>(sim.boundary());
            j.value(
                "xyz_lattice_last",
                &cell.vectors().iter().flatten().copied().collect::<Vec<_>>(),
            )
            .value(
                "xyz_positions_last",
                &placed_by_id(sim.particles(), sim.boundary(), 0.0),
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
                dpd_core::bodies::LayoutKind::Paper
            } else {
                dpd_core::bodies::LayoutKind::Tetrahedron(0.2)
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
    fn boundary<D: Dim>(l: f64, rate: f64) -> Result<SimBox<D>> {
        Ok(if rate != 0.0 {
            LeesEdwards::<D>::steady(l, rate)?.into()
        } else {
            Periodic::<D>::cube(l)?.into()
        })
    }
    let result = match cli.dim {
        2 => boundary::<D2>(s.l, rate).and_then(|b| run::<D2>(&s, b)),
        _ => boundary::<D3>(s.l, rate).and_then(|b| run::<D3>(&s, b)),
    };
    if let Err(e) = result {
        fail(&common::message(&e));
    }
}
