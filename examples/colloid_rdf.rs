//! Paper Fig. 4: the radial distribution of the solvent around itself and around one colloid,
//! for kBT = 1 and 0.5, and the colloid's exclusion radius (the smallest q with
//! g(q) >= 0.01, `EXCLUSION_THRESHOLD`; the paper reads 0.4 at kBT = 1 and 0.5 at kBT = 0.5).
//!
//! Without `--kbt` both temperatures run; the paper's length is `--steps 300000`.
//!
//! ```text
//! cargo run --release --example colloid_rdf -- --help
//! cargo run --release --example colloid_rdf -- --steps 300000 --out target/rdf
//! ```

mod common;

use common::colloid::{colloid_flags, run, Setup};
use common::{fail, write_file, write_json_rows, Flags, Json};

fn main() {
    let mut spec = colloid_flags("100000");
    for f in spec.iter_mut() {
        if f.name == "kbt" {
            *f = common::flag("kbt", "", "one temperature (default: both 1 and 0.5)");
        }
    }
    let f = Flags::parse(
        "Radial distribution of the solvent around one colloid (paper Fig. 4) and exclusion radii.",
        &spec,
    );
    let temperatures: Vec<f64> = match f.opt("kbt") {
        Some(t) => vec![t.parse().unwrap_or_else(|_| fail("--kbt must be a number"))],
        None => vec![1.0, 0.5],
    };
    let blocks: usize = f.get("blocks");
    let mut rows = Vec::new();
    for &kbt in &temperatures {
        let mut s = Setup::from_flags(&f, true);
        s.kbt = kbt;
        let m = run(s);
        let sum = m.summary(blocks);
        let (ts, tc, td) = (sum.kbt_solvent, sum.kbt_constituents, sum.kbt_domain);
        let r = m.exclusion_radius.unwrap_or(f64::NAN);
        println!(
            "kBT = {kbt}: exclusion radius {r:.2} (g >= 0.01), kBT solvent {ts}, constituents {tc}, domain {td}"
        );
        if let Some(dir) = f.opt("out") {
            write_file(&dir, &format!("rdf_kbt{kbt}.csv"), &m.rdf_csv());
        }
        let mut j = Json::new();
        j.num("kbt_target", kbt)
            .str("model", &f.get::<String>("model"))
            .int("steps", s.steps)
            .num("exclusion_radius", r);
        sum.write_json(&mut j);
        rows.push(j.finish());
    }
    if let Some(path) = f.opt("json") {
        write_json_rows(&path, &rows);
    }
}
