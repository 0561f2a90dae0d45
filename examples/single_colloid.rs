//! One colloid in the paper's fluid (paper Fig. 3): spring forces on a constituent and on the
//! whole body, and the temperatures of the solvent, the constituents and the domain.
//!
//! ```text
//! cargo run --release --example single_colloid -- --help
//! cargo run --release --example single_colloid -- --model spring-newton-euler --kbt 0.5
//! ```

mod common;

use common::colloid::{colloid_flags, run, Setup};
use common::{write_file, Flags, Json};

fn main() {
    let f = Flags::parse(
        "One colloid in the paper's DPD fluid (Fig. 3): spring forces and temperatures.",
        &colloid_flags("20000"),
    );
    let s = Setup::from_flags(&f, false);
    let m = run(s);
    let sum = m.summary(f.get("blocks"));
    let (ts, tc, td) = (sum.kbt_solvent, sum.kbt_constituents, sum.kbt_domain);
    let ([fx_mean, fy_mean], [fx_rms, fy_rms]) = (sum.spring_mean, sum.spring_rms);
    let [sx_rms, sy_rms] = sum.sum_rms;
    println!(
        "One colloid ({:?}), {}D box {}, kBT = {}, dt = {}, H = {}, {} steps",
        s.model, s.dim, s.l, s.kbt, s.dt, s.stiffness, s.steps
    );
    println!("  kBT solvent      = {ts}");
    println!("  kBT constituents = {tc}");
    println!("  kBT domain       = {td}");
    if !m.spring.is_empty() {
        println!(
            "  spring force on constituent 0: mean ({fx_mean:.3}, {fy_mean:.3}), rms ({fx_rms:.3}, {fy_rms:.3})"
        );
        println!("  sum over the body: rms ({sx_rms:.3e}, {sy_rms:.3e})");
    }
    if let Some(dir) = f.opt("out") {
        write_file(&dir, "spring_forces.csv", &m.spring_csv(1));
    }
    if let Some(path) = f.opt("json") {
        let mut j = Json::new();
        j.str("model", &f.get::<String>("model"))
            .num("kbt_target", s.kbt)
            .num("dt", s.dt)
            .int("steps", s.steps);
        sum.write_json(&mut j);
        j.write(&path);
    }
}
