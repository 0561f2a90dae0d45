//! The vector paths chosen at run time (`dpd_core::simd`): the neighbour filters select exactly
//! the points a direct distance test selects, in increasing order, for every tail length of a
//! vector; the detected set is one the processor has; and the pair forces of the portable path
//! (`DPD_SIMD=portable`) and of the AVX2 cap (`DPD_SIMD=avx2`) are the bits of the path this
//! processor chooses (the module promises the same IEEE operations in the same order on every
//! path). The choice is made once per process, so the capped paths run in child processes of
//! this test binary. The list builds' range filters (single ranges and runs) and the point
//! filters keep exactly what the scalar path keeps, on this process's path and on each capped
//! one.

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

// ---------------------------------------------------------------- the filters against the scalar path

/// The scalar range filter, one candidate at a time (the crate's portable path, and its
/// vector paths' tails): the `j` in `lo..hi` with `|c - p_j|^2 < r2` (the squared distance
/// summed axis by axis) and, with keys, `keys[j - lo] > key_min`.
#[allow(clippy::too_many_arguments)]
fn select_range_scalar<const DIM: usize>(
    c: [f64; DIM],
    coords: [&[f64]; DIM],
    lo: usize,
    hi: usize,
    keys: Option<&[u32]>,
    key_min: u32,
    r2: f64,
    out: &mut [u32],
) -> usize {
    let mut m = 0usize;
    for j in lo..hi {
        let mut d2 = 0.0;
        for a in 0..DIM {
            let d = c[a] - coords[a][j];
            d2 += d * d;
        }
        out[m] = j as u32;
        let key_ok = keys.is_none_or(|k| k[j - lo] > key_min);
        m += (key_ok & (d2 < r2)) as usize;
    }
    m
}

/// The scalar filter: branch-free compaction of the `j` in `lo..hi` that `keep`.
fn select_scalar(lo: usize, hi: usize, out: &mut [u32], keep: impl Fn(usize) -> bool) -> usize {
    let mut m = 0usize;
    for j in lo..hi {
        out[m] = j as u32;
        m += keep(j) as usize;
    }
    m
}

/// The range filter of the list builds: the path this process chose keeps exactly the
/// candidates of the scalar path, with and without keys, whole vectors and tails, including
/// points exactly on the range (`<` is strict) and the top key bit
/// ([`the_filters_agree_on_every_capped_path`] runs it on the AVX2 and portable paths too).
#[test]
fn range_filters_agree() {
    let mut seed = 777u64;
    let mut next = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        seed >> 11
    };
    let n = 203;
    let mut axes: Vec<Vec<f64>> = (0..3)
        .map(|_| (0..n).map(|_| (next() % 3000) as f64 * 1e-3).collect())
        .collect();
    // a point at distance exactly 1 from the centre (1.5, 1.5, 1.5) on x
    for (a, axis) in axes.iter_mut().enumerate() {
        axis[17] = if a == 0 { 0.5 } else { 1.5 };
    }
    let keys: Vec<u32> = (0..n)
        .map(|_| (next() as u32) | ((next() as u32) << 31))
        .collect();
    let mut kept = 0;
    for (lo, hi) in [(0, n), (3, 4), (5, 5), (7, 30), (16, 19), (190, n)] {
        for (key_min, with_keys) in [(0, false), (u32::MAX / 2, true), (7, true)] {
            let ks = with_keys.then(|| &keys[lo..hi]);
            let mut want = vec![0u32; hi - lo + SELECT_SLACK];
            let mut got = want.clone();
            let c2 = [1.5, 1.5];
            let c3 = [1.5, 1.5, 1.5];
            let (x, y, z) = (&axes[0][..], &axes[1][..], &axes[2][..]);
            let w = select_range_scalar(c2, [x, y], lo, hi, ks, key_min, 1.0, &mut want);
            let g = simd::select_range(c2, [x, y], lo, hi, ks, key_min, 1.0, &mut got);
            assert_eq!(got[..g], want[..w], "2D {lo}..{hi} keys {with_keys}");
            kept += w;
            let w = select_range_scalar(c3, [x, y, z], lo, hi, ks, key_min, 1.0, &mut want);
            let g = simd::select_range(c3, [x, y, z], lo, hi, ks, key_min, 1.0, &mut got);
            assert_eq!(got[..g], want[..w], "3D {lo}..{hi} keys {with_keys}");
        }
    }
    // the filter kept some and dropped some: the comparison was not between empty lists
    assert!(kept > 0 && kept < 6 * n, "kept {kept}");
}

/// Several runs in one call keep what one call per run keeps, in the same order, with runs
/// clipped at `from` (empty, partly and wholly cut) and keys offset by their base.
#[test]
fn runs_filter_as_single_ranges() {
    let mut seed = 99u64;
    let mut next = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        seed >> 11
    };
    let n = 160;
    let axes: Vec<Vec<f64>> = (0..3)
        .map(|_| (0..n).map(|_| (next() % 2000) as f64 * 1e-3).collect())
        .collect();
    let base = 40;
    let keys: Vec<u32> = (0..n - base).map(|_| (next() % 200) as u32).collect();
    let runs = [[40, 47], [50, 50], [60, 90], [100, 103], [120, 160]];
    let (x, y, z) = (&axes[0][..], &axes[1][..], &axes[2][..]);
    let c = [1.0, 1.1, 0.9];
    let mut kept = 0;
    for from in [0, 45, 70, 101, 200] {
        for with_keys in [false, true] {
            let k = with_keys.then_some((&keys[..], base));
            let mut want = Vec::new();
            for &[lo, hi] in &runs {
                let lo = lo.max(from);
                if lo < hi {
                    let mut one = vec![0u32; hi - lo + SELECT_SLACK];
                    let ks = k.map(|(k, b)| &k[lo - b..hi - b]);
                    let m = select_range_scalar(c, [x, y, z], lo, hi, ks, 100, 0.8, &mut one);
                    want.extend_from_slice(&one[..m]);
                }
            }
            let mut got = vec![0u32; n + SELECT_SLACK];
            let m = simd::select_runs(c, [x, y, z], &runs, from, k, 100, 0.8, &mut got);
            assert_eq!(got[..m], want[..], "from {from} keys {with_keys}");
            kept += m;
        }
    }
    assert!(kept > 0, "nothing kept: the comparison was empty");
}

#[test]
fn vector_and_scalar_filters_agree() {
    let mut seed = 12345u64;
    let mut next = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 3.0
    };
    let p2: Vec<[f64; 2]> = (0..101).map(|_| [next(), next()]).collect();
    let p3: Vec<[f64; 3]> = (0..101).map(|_| [next(), next(), next()]).collect();
    for (lo, hi) in [(0, 101), (3, 4), (5, 5), (7, 30), (90, 101)] {
        let mut a = vec![0u32; hi - lo + SELECT_SLACK];
        let mut b = a.clone();
        let n = simd::select_within_2d([1.5, 1.5], &p2, lo, hi, 1.0, &mut a);
        let m = select_scalar(lo, hi, &mut b, |j| {
            let (dx, dy) = (1.5 - p2[j][0], 1.5 - p2[j][1]);
            dx * dx + dy * dy < 1.0
        });
        assert_eq!(a[..n], b[..m]);
        let n = simd::select_within_3d([1.5, 1.5, 1.5], &p3, lo, hi, 1.7, &mut a);
        let m = select_scalar(lo, hi, &mut b, |j| {
            let q = p3[j];
            let (dx, dy, dz) = (1.5 - q[0], 1.5 - q[1], 1.5 - q[2]);
            dx * dx + dy * dy + dz * dz < 1.7
        });
        assert_eq!(a[..n], b[..m]);
    }
}

/// The three filter tests above again in child processes of this test binary under
/// `DPD_SIMD=avx2` and `DPD_SIMD=portable` (the choice is made once per process): on a
/// processor with AVX-512 this is what runs the AVX2 kernels against the scalar path.
#[test]
fn the_filters_agree_on_every_capped_path() {
    let exe = std::env::current_exe().expect("test binary");
    for cap in ["avx2", "portable"] {
        let out = Command::new(&exe)
            .args([
                "--exact",
                "simd_paths::range_filters_agree",
                "simd_paths::runs_filter_as_single_ranges",
                "simd_paths::vector_and_scalar_filters_agree",
                "--test-threads",
                "1",
            ])
            .env("DPD_SIMD", cap)
            .output()
            .expect("run the test binary");
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success() && text.contains("test result: ok. 3 passed"),
            "DPD_SIMD={cap}: the filters disagree (or did not run):\n{text}"
        );
    }
}
