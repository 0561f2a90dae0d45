//! The vector paths chosen at run time (`dpd_core::simd`): the neighbour filters select exactly
//! the points a direct distance test selects, in increasing order, for every tail length of a
//! vector; the detected set is one the processor has; and the pair forces of the portable path
//! (`DPD_SIMD=portable`) and of the AVX2 cap (`DPD_SIMD=avx2`) are the bits of the path this
//! processor chooses (the module promises the same IEEE operations in the same order on every
//! path). The choice is made once per process, so the capped paths run in child processes of
//! this test binary.

use crate::common::*;
use dpd_core::io::encode;
use dpd_core::prelude::*;
use dpd_core::simd::{self, SELECT_SLACK, Simd};
use std::process::Command;

/// 2D and 3D points in [0, 3)^d from a fixed linear congruential sequence, with points placed
/// exactly at distance 1 of the centre (1.5, 1.5[, 1.5]) (not within: the test is strict) and
/// one with a NaN coordinate (never within).
fn points() -> (Vec<[f64; 2]>, Vec<[f64; 3]>) {
    let mut seed = 987654321u64;
    let mut next = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 3.0
    };
    let mut p2: Vec<[f64; 2]> = (0..61).map(|_| [next(), next()]).collect();
    let mut p3: Vec<[f64; 3]> = (0..61).map(|_| [next(), next(), next()]).collect();
    p2[5] = [2.5, 1.5];
    p2[12] = [1.5, 0.5];
    p2[20] = [f64::NAN, 1.5];
    p3[5] = [2.5, 1.5, 1.5];
    p3[12] = [1.5, 1.5, 0.5];
    p3[20] = [1.5, f64::NAN, 1.5];
    (p2, p3)
}

/// The indices `j` in `lo..hi` with `|c - p_j|^2 < r2` and `keep(j)`, by a direct loop.
fn direct<const N: usize>(
    c: [f64; N],
    p: &[[f64; N]],
    lo: usize,
    hi: usize,
    r2: f64,
    keep: impl Fn(usize) -> bool,
) -> Vec<u32> {
    (lo..hi)
        .filter(|&j| {
            let d2: f64 = (0..N).map(|a| (c[a] - p[j][a]).powi(2)).sum();
            d2 < r2 && keep(j)
        })
        .map(|j| j as u32)
        .collect()
}

/// Every filter (`select_within_2d/3d`, `select_range` with and without keys, `select_keyed`)
/// returns the direct loop's indices in increasing order, for ranges of every length 0 to 17
/// (vectors of 8 with every tail) at offsets 0, 1, 3, 8 and 9; points at exactly the range
/// and with a NaN coordinate are left out; keys must exceed `key_min` strictly.
#[test]
fn the_filters_select_exactly_the_points_within_range() {
    let (p2, p3) = points();
    let (c2, c3, r2) = ([1.5, 1.5], [1.5, 1.5, 1.5], 1.0);
    let keys: Vec<u32> = (0..61).map(|j| (j * 7 % 5) as u32).collect();
    let key_min = 2;
    let x2: [Vec<f64>; 2] = [0, 1].map(|a| p2.iter().map(|p| p[a]).collect());
    let x3: [Vec<f64>; 3] = [0, 1, 2].map(|a| p3.iter().map(|p| p[a]).collect());
    let mut found = 0;
    for lo in [0, 1, 3, 8, 9] {
        for len in 0..=17 {
            let hi = lo + len;
            let mut out = vec![u32::MAX; len + SELECT_SLACK];
            let all = |_: usize| true;
            let keyed = |j: usize| keys[j] > key_min;
            let want2 = direct(c2, &p2, lo, hi, r2, all);
            let want3 = direct(c3, &p3, lo, hi, r2, all);
            found += want2.len() + want3.len();
            let label = format!("lo {lo}, hi {hi}");
            let n = simd::select_within_2d(c2, &p2, lo, hi, r2, &mut out);
            assert_eq!(out[..n], want2[..], "select_within_2d, {label}");
            let n = simd::select_within_3d(c3, &p3, lo, hi, r2, &mut out);
            assert_eq!(out[..n], want3[..], "select_within_3d, {label}");
            let coords2 = [&x2[0][..], &x2[1][..]];
            let coords3 = [&x3[0][..], &x3[1][..], &x3[2][..]];
            let n = simd::select_range::<2>(c2, coords2, lo, hi, None, 0, r2, &mut out);
            assert_eq!(out[..n], want2[..], "select_range 2D, {label}");
            let n = simd::select_range::<3>(c3, coords3, lo, hi, None, 0, r2, &mut out);
            assert_eq!(out[..n], want3[..], "select_range 3D, {label}");
            let range_keys = &keys[lo..hi];
            let n = simd::select_range::<2>(
                c2,
                coords2,
                lo,
                hi,
                Some(range_keys),
                key_min,
                r2,
                &mut out,
            );
            let want = direct(c2, &p2, lo, hi, r2, keyed);
            assert_eq!(out[..n], want[..], "select_range 2D with keys, {label}");
            let n = simd::select_range::<3>(
                c3,
                coords3,
                lo,
                hi,
                Some(range_keys),
                key_min,
                r2,
                &mut out,
            );
            let want = direct(c3, &p3, lo, hi, r2, keyed);
            assert_eq!(out[..n], want[..], "select_range 3D with keys, {label}");
            // select_keyed: the points of lo..hi laid out flat, reported by an id of their own
            let ids: Vec<u32> = (lo..hi).map(|j| 1000 + j as u32).collect();
            let flat2: Vec<f64> = p2[lo..hi].iter().flatten().copied().collect();
            let flat3: Vec<f64> = p3[lo..hi].iter().flatten().copied().collect();
            let as_ids = |v: Vec<u32>| v.into_iter().map(|j| 1000 + j).collect::<Vec<_>>();
            let n = simd::select_keyed::<2>(c2, &flat2, &ids, range_keys, key_min, r2, &mut out);
            let want = as_ids(direct(c2, &p2, lo, hi, r2, keyed));
            assert_eq!(out[..n], want[..], "select_keyed 2D, {label}");
            let n = simd::select_keyed::<3>(c3, &flat3, &ids, range_keys, key_min, r2, &mut out);
            let want = as_ids(direct(c3, &p3, lo, hi, r2, keyed));
            assert_eq!(out[..n], want[..], "select_keyed 3D, {label}");
        }
    }
    assert!(
        found > 100,
        "the ranges should hold points within range: {found}"
    );
}

/// A filter given less room than `hi - lo + SELECT_SLACK` refuses (panics) instead of
/// writing past the end of `out`, as its contract says.
#[test]
#[should_panic]
fn a_filter_without_its_slack_refuses() {
    let (p2, _) = points();
    let mut out = vec![0u32; 10 + SELECT_SLACK - 1];
    simd::select_within_2d([1.5, 1.5], &p2, 0, 10, 1.0, &mut out);
}

/// The detected set is the same at every call, is capped by `DPD_SIMD`, and is one this
/// processor has (AVX-512 F, DQ, VL, BW and CD; AVX2 with FMA, BMI2 and LZCNT); without a cap
/// a processor with AVX2 gets a vector path.
#[test]
fn the_detected_set_is_one_this_processor_has() {
    let chosen = Simd::detect();
    assert_eq!(chosen, Simd::detect());
    let cap = std::env::var("DPD_SIMD").ok();
    match cap.as_deref() {
        Some("portable") => assert_eq!(chosen, Simd::Portable),
        Some("avx2") => assert_ne!(chosen, Simd::Avx512),
        _ => {}
    }
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::is_x86_feature_detected as has;
        let avx2 = has!("avx2") && has!("fma") && has!("bmi2") && has!("lzcnt");
        let avx512 = avx2
            && has!("avx512f")
            && has!("avx512dq")
            && has!("avx512vl")
            && has!("avx512bw")
            && has!("avx512cd");
        match chosen {
            Simd::Avx512 => assert!(avx512),
            Simd::Avx2 => assert!(avx2),
            Simd::Portable => assert!(cap.is_some() || !avx2),
        }
        if cap.is_none() {
            assert_eq!(avx512, chosen == Simd::Avx512);
        }
    }
}

/// What the pair loop computes on this process's path, as bytes: the 2D paper fluid periodic
/// and under Lees-Edwards shear and the 3D standard fluid, 30 steps each (the stress measured
/// every 10th), every particle array and the last measured virial. Checks on the way that the
/// list's forces equal the brute-force O(N^2) forces (which use no vector path) to 1e-12.
fn pair_loop_bytes() -> Vec<u8> {
    let mut bytes = Vec::new();
    fn run<D: Dim>(mut sim: Simulation<D>, bytes: &mut Vec<u8>) {
        for s in 0..30 {
            if s % 10 == 9 {
                sim.step_measured().expect("step");
            } else {
                sim.step().expect("step");
            }
        }
        bytes.extend(encode(sim.particles()).expect("particles"));
        bytes.extend(encode(&sim.measured().virial).expect("virial"));
    }
    let (b, p) = fluid::<D2>(8.0, 4.0, 1.0, 21);
    check_list_against_brute_force(paper_force(1.0), &b, p.clone(), 0.3, "2D periodic");
    let sim = SimulationBuilder::new(b, p, paper_force(1.0))
        .seed(3)
        .threads(1)
        .build()
        .expect("sim");
    run(sim, &mut bytes);
    let sheared = LeesEdwards::<D2>::steady(8.0, 0.5).expect("box");
    let mut p = Particles::random_fluid(&sheared, 256, 1.0, 1.0, 22).expect("fluid");
    p.add_streaming_velocity(&sheared);
    let sim = SimulationBuilder::new(sheared, p, paper_force(1.0))
        .seed(4)
        .threads(1)
        .build()
        .expect("sim");
    run(sim, &mut bytes);
    let (b, p) = fluid::<D3>(5.0, 3.0, 1.0, 23);
    check_list_against_brute_force(standard_force(25.0), &b, p.clone(), 0.3, "3D periodic");
    let sim = SimulationBuilder::new(b, p, standard_force(25.0))
        .seed(5)
        .threads(1)
        .build()
        .expect("sim");
    run(sim, &mut bytes);
    bytes
}

/// Where a child process of [`every_simd_path_gives_the_same_bits`] writes its path and bytes.
const OUT: &str = "DPD_SUITE_SIMD_OUT";

/// The pair forces of the path this process detected equal the brute-force forces to 1e-12;
/// when `DPD_SUITE_SIMD_OUT` names a file (a child of
/// [`every_simd_path_gives_the_same_bits`]), the detected set and the pair loop's bytes are
/// written there.
#[test]
fn pair_forces_on_this_path_equal_brute_force() {
    let bytes = pair_loop_bytes();
    if let Some(path) = std::env::var_os(OUT) {
        let mut file = format!("{:?}\n", Simd::detect()).into_bytes();
        file.extend(bytes);
        std::fs::write(path, file).expect("write the child's bytes");
    }
}

/// The same 90 steps on the portable path and under the AVX2 cap (this test binary again, in a
/// child process with `DPD_SIMD` set, running only the test above) give the bits of the path
/// this process chose, and each child ran the path its cap allows.
#[test]
fn every_simd_path_gives_the_same_bits() {
    let mine = pair_loop_bytes();
    let exe = std::env::current_exe().expect("test binary");
    for cap in ["portable", "avx2"] {
        let out =
            std::env::temp_dir().join(format!("dpd-core-simd-{}-{cap}.bin", std::process::id()));
        let _ = std::fs::remove_file(&out);
        let status = Command::new(&exe)
            .args([
                "--exact",
                "simd_paths::pair_forces_on_this_path_equal_brute_force",
                "--test-threads",
                "1",
                "--quiet",
            ])
            .env("DPD_SIMD", cap)
            .env(OUT, &out)
            .status()
            .expect("run the test binary");
        assert!(status.success(), "DPD_SIMD={cap}: the child failed");
        let file = std::fs::read(&out).expect("the child's bytes");
        let _ = std::fs::remove_file(&out);
        let split = file.iter().position(|&b| b == b'\n').expect("a path line");
        let path = std::str::from_utf8(&file[..split]).expect("text");
        match cap {
            "portable" => assert_eq!(path, "Portable"),
            _ => assert_ne!(path, "Avx512", "DPD_SIMD=avx2 caps the set"),
        }
        assert!(
            file[split + 1..] == mine[..],
            "DPD_SIMD={cap} ({path}) differs from {:?}",
            Simd::detect()
        );
    }
}
