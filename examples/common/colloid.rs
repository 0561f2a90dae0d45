//! The flags of the one-colloid examples (`single_colloid`, `colloid_rdf`) and the files of a
//! one-colloid run; the run is the library's (`dpd_core::study::colloid`).

use super::{Json, Sampling, ThreadsArg, fail, or_fail, positive};
use clap::Args;
use dpd_core::DpdError;
use dpd_core::bodies::{BodyModel, LayoutKind};
use dpd_core::study::colloid::{Measured, OneColloid, Summary};
use std::fmt::Write as _;

/// The flags of the one-colloid examples (the production length, `--steps`, is each
/// example's own).
#[derive(Args, Clone, Debug)]
pub struct ColloidArgs {
    /// 2 (the paper's square of 4) or 3 (an octahedron of 6).
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u64).range(2..=3))]
    pub dim: u64,
    /// Side of the square or cube.
    #[arg(long = "box", default_value_t = 10.0, value_parser = positive)]
    pub l: f64,
    /// Number density, colloid constituents included.
    #[arg(long, default_value_t = 4.0, value_parser = positive)]
    pub density: f64,
    /// Time step.
    #[arg(long, default_value_t = 0.01, value_parser = positive)]
    pub dt: f64,
    /// spring | spring-newton-euler | frozen.
    #[arg(long, default_value = "spring")]
    pub model: BodyModel,
    /// Spring stiffness H.
    #[arg(long, default_value_t = 3000.0, value_parser = positive)]
    pub stiffness: f64,
    #[command(flatten)]
    pub sampling: Sampling,
    #[command(flatten)]
    pub threads: ThreadsArg,
}

/// The run of the flags at `kbt`; checks every value before any work (the colloid's
/// constituents must fit among the particles, the box must hold the range).
pub fn from_args(a: &ColloidArgs, kbt: f64, steps: u64, rdf: bool) -> OneColloid {
    a.sampling.check_steps(steps);
    let s = OneColloid {
        dim: a.dim as usize,
        box_length: a.l,
        density: a.density,
        dt: a.dt,
        equilibrate: a.sampling.equilibrate,
        stiffness: a.stiffness,
        every: a.sampling.sample_every,
        shape: LayoutKind::Paper,
        threads: a.threads.get(),
        ..OneColloid::paper(kbt, steps, a.sampling.seed, a.model, rdf)
    };
    match s.scene().validate() {
        // one colloid: too few particles for it is the density's fault
        Err(DpdError::InvalidParameter {
            name: "bodies.count",
            reason,
            ..
        }) => fail(&format!("--density {}: {reason}", a.density)),
        other => or_fail(other),
    }
    s
}

/// The spring-force series as CSV: `step,fx,fy,sum_x,sum_y` (every `stride`-th step).
pub fn spring_csv(m: &Measured, stride: usize) -> String {
    let mut csv = String::from("step,fx,fy,sum_x,sum_y\n");
    for (k, r) in m.spring.iter().enumerate().step_by(stride.max(1)) {
        let _ = writeln!(csv, "{k},{},{},{},{}", r[0], r[1], r[2], r[3]);
    }
    csv
}

/// The radial distributions as CSV: `q,g_colloid,g_solvent`.
pub fn rdf_csv(m: &Measured) -> String {
    let mut csv = String::from("q,g_colloid,g_solvent\n");
    for ((q, gb), (_, gf)) in m.g_body.iter().zip(&m.g_fluid) {
        let _ = writeln!(csv, "{q},{gb},{gf}");
    }
    csv
}

/// Add the summary's keys to `j`.
pub fn summary_json(sum: &Summary, j: &mut Json) {
    j.mean("kbt_solvent", &sum.kbt_solvent)
        .stderr("kbt_solvent_stderr", &sum.kbt_solvent)
        .mean("kbt_constituents", &sum.kbt_constituents)
        .stderr("kbt_constituents_stderr", &sum.kbt_constituents)
        .mean("kbt_domain", &sum.kbt_domain)
        .stderr("kbt_domain_stderr", &sum.kbt_domain)
        .value("spring_force_mean", &sum.spring_mean)
        .value("spring_force_rms", &sum.spring_rms)
        .value("spring_sum_rms", &sum.sum_rms);
}
