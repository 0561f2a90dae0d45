//! Vector instructions chosen at run time, and the hand-vectorised filters of the neighbour
//! search.
//!
//! The crate is compiled for the baseline of its target (SSE2 on x86-64), so the binary runs on
//! any machine; the hot loops are compiled a second and a third time for AVX2 and AVX-512 and
//! picked once, at the first use, by feature detection ([`Simd::detect`]). Every vectorised
//! path performs the same IEEE operations in the same order as the scalar one (no fused
//! multiply-add, correctly rounded square roots and divisions, order-preserving compaction), so
//! all paths give the same bits.

/// The instruction set the kernels use, chosen at run time.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Simd {
    /// AVX-512 (F, DQ, VL, BW, CD): eight doubles per instruction.
    Avx512,
    /// AVX2 with FMA units (no fused multiply-add is emitted): four doubles.
    Avx2,
    /// Whatever the target guarantees (SSE2 on x86-64, NEON on aarch64).
    Portable,
}

impl Simd {
    /// The best set this processor has. The environment variable `DPD_SIMD=portable|avx2` caps
    /// it (to compare the paths; the results are the same).
    pub fn detect() -> Simd {
        static CHOSEN: std::sync::OnceLock<Simd> = std::sync::OnceLock::new();
        *CHOSEN.get_or_init(|| {
            let cap = std::env::var("DPD_SIMD").ok();
            let allow = |name: &str| match cap.as_deref() {
                Some("portable") => false,
                Some("avx2") => name == "avx2",
                _ => true,
            };
            #[cfg(target_arch = "x86_64")]
            {
                use std::arch::is_x86_feature_detected as has;
                let avx2 = has!("avx2") && has!("fma") && has!("bmi2") && has!("lzcnt");
                if allow("avx512")
                    && avx2
                    && has!("avx512f")
                    && has!("avx512dq")
                    && has!("avx512vl")
                    && has!("avx512bw")
                    && has!("avx512cd")
                {
                    return Simd::Avx512;
                }
                if allow("avx2") && avx2 {
                    return Simd::Avx2;
                }
            }
            let _ = allow;
            Simd::Portable
        })
    }
}

/// Room a caller must leave in `out` beyond `hi - lo` for the `select_*` filters (a vector
/// path stores whole vectors).
pub const SELECT_SLACK: usize = 8;

/// Write the indices `j` in `lo..hi` (in increasing order) of the points with
/// `|c - p_j|^2 < r2` into `out`, returning how many there are. `points` are 2D points as
/// `[x, y]`; `out.len() >= hi - lo + SELECT_SLACK` and `hi <= points.len()`, else it panics.
pub fn select_within_2d(
    c: [f64; 2],
    points: &[[f64; 2]],
    lo: usize,
    hi: usize,
    r2: f64,
    out: &mut [u32],
) -> usize {
    assert!(hi <= points.len() && lo <= hi && out.len() >= hi - lo + SELECT_SLACK);
    #[cfg(target_arch = "x86_64")]
    if Simd::detect() == Simd::Avx512 {
        // SAFETY: the features were detected; the bounds were checked above
        return unsafe { x86::select_2d(c, points.as_ptr().cast(), lo, hi, r2, out.as_mut_ptr()) };
    }
    select_scalar(lo, hi, out, |j| {
        let (dx, dy) = (c[0] - points[j][0], c[1] - points[j][1]);
        dx * dx + dy * dy < r2
    })
}

/// [`select_within_2d`] for 3D points `[x, y, z]`.
pub fn select_within_3d(
    c: [f64; 3],
    points: &[[f64; 3]],
    lo: usize,
    hi: usize,
    r2: f64,
    out: &mut [u32],
) -> usize {
    assert!(hi <= points.len() && lo <= hi && out.len() >= hi - lo + SELECT_SLACK);
    #[cfg(target_arch = "x86_64")]
    if Simd::detect() == Simd::Avx512 {
        // SAFETY: the features were detected; the bounds were checked above
        return unsafe { x86::select_3d(c, points.as_ptr().cast(), lo, hi, r2, out.as_mut_ptr()) };
    }
    select_scalar(lo, hi, out, |j| {
        let p = points[j];
        let (dx, dy, dz) = (c[0] - p[0], c[1] - p[1], c[2] - p[2]);
        dx * dx + dy * dy + dz * dz < r2
    })
}

/// Write the `j` in `lo..hi` (increasing) with `|c - p_j|^2 < r2` and, when `keys` is given,
/// `keys[j - lo] > key_min`, into `out`, returning how many. The points' coordinates are in
/// `coords[0..DIM]`, one slice per axis; needs every `coords[a].len() >= hi`,
/// `keys.len() >= hi - lo` and `out.len() >= hi - lo + SELECT_SLACK`, else it panics.
#[allow(clippy::too_many_arguments)]
pub fn select_range<const DIM: usize>(
    c: [f64; DIM],
    coords: [&[f64]; DIM],
    lo: usize,
    hi: usize,
    keys: Option<&[u32]>,
    key_min: u32,
    r2: f64,
    out: &mut [u32],
) -> usize {
    assert!(
        (DIM == 2 || DIM == 3)
            && lo <= hi
            && coords.iter().all(|x| x.len() >= hi)
            && keys.is_none_or(|k| k.len() >= hi - lo)
            && out.len() >= hi - lo + SELECT_SLACK
            && hi <= u32::MAX as usize
    );
    #[cfg(target_arch = "x86_64")]
    if Simd::detect() == Simd::Avx512 {
        // SAFETY: the features were detected; the lengths were checked above
        return unsafe {
            x86::select_range::<DIM>(
                c,
                coords.map(|x| x.as_ptr()),
                lo,
                hi,
                keys.map_or(std::ptr::null(), |k| k.as_ptr()),
                key_min,
                r2,
                out.as_mut_ptr(),
            )
        };
    }
    #[cfg(target_arch = "x86_64")]
    if Simd::detect() == Simd::Avx2 {
        // SAFETY: the features were detected; the lengths were checked above
        return unsafe {
            x86::select_range_avx2::<DIM>(
                c,
                coords.map(|x| x.as_ptr()),
                lo,
                hi,
                keys.map_or(std::ptr::null(), |k| k.as_ptr()),
                key_min,
                r2,
                out.as_mut_ptr(),
            )
        };
    }
    select_range_scalar(c, coords, lo, hi, keys, key_min, r2, out)
}

/// [`select_range`] over several runs `[lo, hi)` of candidates, each clipped below at `from`,
/// their kept indices one run after another: one call per particle instead of one per run
/// (a list build's stencil has 3 to 9 runs, most of them short). With `keys = Some((k, base))`
/// candidate `j` is kept only if also `k[j - base] > key_min`. Needs every run's
/// `base <= lo <= hi <= coords[a].len()` (and `hi - base <= k.len()`), and `out` room for
/// all the runs' candidates plus [`SELECT_SLACK`], else it panics.
#[allow(clippy::too_many_arguments)]
pub fn select_runs<const DIM: usize>(
    c: [f64; DIM],
    coords: [&[f64]; DIM],
    runs: &[[usize; 2]],
    from: usize,
    keys: Option<(&[u32], usize)>,
    key_min: u32,
    r2: f64,
    out: &mut [u32],
) -> usize {
    let len = coords.iter().map(|x| x.len()).min().unwrap_or(0);
    let mut total = 0usize;
    for &[lo, hi] in runs {
        assert!(lo <= hi && hi <= len && hi <= u32::MAX as usize);
        if let Some((k, base)) = keys {
            assert!(base <= lo && hi - base <= k.len());
        }
        total += hi - lo.max(from).min(hi);
    }
    assert!((DIM == 2 || DIM == 3) && out.len() >= total + SELECT_SLACK);
    #[cfg(target_arch = "x86_64")]
    if Simd::detect() == Simd::Avx2 {
        let (k, base) = keys.map_or((std::ptr::null(), 0), |(k, b)| (k.as_ptr(), b));
        // SAFETY: the features were detected; the runs and lengths were checked above
        return unsafe {
            x86::select_runs_avx2::<DIM>(
                c,
                coords.map(|x| x.as_ptr()),
                runs,
                from,
                k,
                base,
                key_min,
                r2,
                out.as_mut_ptr(),
            )
        };
    }
    let mut m = 0;
    for &[lo, hi] in runs {
        let lo = lo.max(from);
        if lo < hi {
            let k = keys.map(|(k, base)| &k[lo - base..hi - base]);
            m += select_range(c, coords, lo, hi, k, key_min, r2, &mut out[m..]);
        }
    }
    m
}

/// [`select_range`] one candidate at a time (the portable path, and the vector paths' tails).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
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

/// Write `ids[k]` for the `k` (in increasing order) with `keys[k] > key_min` and
/// `|c - points[k]|^2 < r2` into `out`, returning how many. `points` are 2D points `[x, y]`
/// (`D = 2`) or 3D points `[x, y, z]` (`D = 3`) laid out flat, `DIM` numbers each; `ids` and
/// `keys` have one entry per point and `out.len() >= ids.len() + SELECT_SLACK`, else it panics.
pub fn select_keyed<const DIM: usize>(
    c: [f64; DIM],
    points: &[f64],
    ids: &[u32],
    keys: &[u32],
    key_min: u32,
    r2: f64,
    out: &mut [u32],
) -> usize {
    let n = ids.len();
    assert!(
        (DIM == 2 || DIM == 3)
            && points.len() == DIM * n
            && keys.len() == n
            && out.len() >= n + SELECT_SLACK
    );
    #[cfg(target_arch = "x86_64")]
    if Simd::detect() == Simd::Avx512 {
        // SAFETY: the features were detected; the lengths were checked above
        return unsafe {
            x86::select_keyed::<DIM>(
                c,
                points.as_ptr(),
                ids.as_ptr(),
                keys.as_ptr(),
                n,
                key_min,
                r2,
                out.as_mut_ptr(),
            )
        };
    }
    let mut m = 0usize;
    for k in 0..n {
        let p = &points[DIM * k..DIM * k + DIM];
        let mut d2 = 0.0;
        for a in 0..DIM {
            let d = c[a] - p[a];
            d2 += d * d;
        }
        out[m] = ids[k];
        m += ((keys[k] > key_min) & (d2 < r2)) as usize;
    }
    m
}

/// The scalar filter: branch-free compaction (the test is close to a coin flip).
#[inline(always)]
fn select_scalar(lo: usize, hi: usize, out: &mut [u32], keep: impl Fn(usize) -> bool) -> usize {
    let mut m = 0usize;
    for j in lo..hi {
        out[m] = j as u32;
        m += keep(j) as usize;
    }
    m
}

#[cfg(target_arch = "x86_64")]
pub(crate) mod x86 {
    use std::arch::x86_64::*;

    /// # Safety
    /// AVX-512 F and VL are available; `pts` holds `2 hi` doubles; `out` has room for
    /// `hi - lo + 8` indices.
    #[target_feature(enable = "avx512f,avx512vl,popcnt,bmi2")]
    pub(super) unsafe fn select_2d(
        c: [f64; 2],
        pts: *const f64,
        lo: usize,
        hi: usize,
        r2: f64,
        out: *mut u32,
    ) -> usize {
        let (cx, cy, r2v) = (
            _mm512_set1_pd(c[0]),
            _mm512_set1_pd(c[1]),
            _mm512_set1_pd(r2),
        );
        let ix = _mm512_setr_epi64(0, 2, 4, 6, 8, 10, 12, 14);
        let iy = _mm512_setr_epi64(1, 3, 5, 7, 9, 11, 13, 15);
        let lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
        let (mut m, mut j) = (0usize, lo);
        while j < hi {
            let rem = hi - j;
            let take: u8 = if rem >= 8 { 0xff } else { (1u8 << rem) - 1 };
            // SAFETY: the lanes loaded are below 2 hi (masked tail); caller's contract
            unsafe {
                let p = pts.add(2 * j);
                let (ma, mb) = (take_lanes(take, 0), take_lanes(take, 4));
                let a = _mm512_maskz_loadu_pd(ma, p);
                let b = _mm512_maskz_loadu_pd(mb, p.add(8));
                let x = _mm512_permutex2var_pd(a, ix, b);
                let y = _mm512_permutex2var_pd(a, iy, b);
                let dx = _mm512_sub_pd(cx, x);
                let dy = _mm512_sub_pd(cy, y);
                let d2 = _mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy));
                let k = _mm512_mask_cmp_pd_mask::<_CMP_LT_OQ>(take, d2, r2v);
                let js = _mm256_add_epi32(_mm256_set1_epi32(j as i32), lane);
                _mm256_storeu_si256(out.add(m).cast(), _mm256_maskz_compress_epi32(k, js));
                m += k.count_ones() as usize;
            }
            j += 8;
        }
        m
    }

    /// # Safety
    /// As [`select_2d`], with `3 hi` doubles.
    #[target_feature(enable = "avx512f,avx512vl,popcnt,bmi2")]
    pub(super) unsafe fn select_3d(
        c: [f64; 3],
        pts: *const f64,
        lo: usize,
        hi: usize,
        r2: f64,
        out: *mut u32,
    ) -> usize {
        let (cx, cy, cz) = (
            _mm512_set1_pd(c[0]),
            _mm512_set1_pd(c[1]),
            _mm512_set1_pd(c[2]),
        );
        let r2v = _mm512_set1_pd(r2);
        // de-interleave 8 points [x y z] held in three vectors a (0-7), b (8-15), c (16-23)
        let (x1, x2) = (
            _mm512_setr_epi64(0, 3, 6, 9, 12, 15, 0, 0),
            _mm512_setr_epi64(0, 1, 2, 3, 4, 5, 10, 13),
        );
        let (y1, y2) = (
            _mm512_setr_epi64(1, 4, 7, 10, 13, 0, 0, 0),
            _mm512_setr_epi64(0, 1, 2, 3, 4, 8, 11, 14),
        );
        let (z1, z2) = (
            _mm512_setr_epi64(2, 5, 8, 11, 14, 0, 0, 0),
            _mm512_setr_epi64(0, 1, 2, 3, 4, 9, 12, 15),
        );
        let lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
        let (mut m, mut j) = (0usize, lo);
        while j < hi {
            let rem = hi - j;
            let take: u8 = if rem >= 8 { 0xff } else { (1u8 << rem) - 1 };
            // SAFETY: the lanes loaded are below 3 hi (masked tail); caller's contract
            unsafe {
                let p = pts.add(3 * j);
                let n = 3 * rem.min(8);
                let m0 = lanes_below(n);
                let m1 = lanes_below(n.saturating_sub(8));
                let m2 = lanes_below(n.saturating_sub(16));
                let a = _mm512_maskz_loadu_pd(m0, p);
                let b = _mm512_maskz_loadu_pd(m1, p.add(8));
                let cc = _mm512_maskz_loadu_pd(m2, p.add(16));
                let x = _mm512_permutex2var_pd(_mm512_permutex2var_pd(a, x1, b), x2, cc);
                let y = _mm512_permutex2var_pd(_mm512_permutex2var_pd(a, y1, b), y2, cc);
                let z = _mm512_permutex2var_pd(_mm512_permutex2var_pd(a, z1, b), z2, cc);
                let dx = _mm512_sub_pd(cx, x);
                let dy = _mm512_sub_pd(cy, y);
                let dz = _mm512_sub_pd(cz, z);
                let d2 = _mm512_add_pd(
                    _mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy)),
                    _mm512_mul_pd(dz, dz),
                );
                let k = _mm512_mask_cmp_pd_mask::<_CMP_LT_OQ>(take, d2, r2v);
                let js = _mm256_add_epi32(_mm256_set1_epi32(j as i32), lane);
                _mm256_storeu_si256(out.add(m).cast(), _mm256_maskz_compress_epi32(k, js));
                m += k.count_ones() as usize;
            }
            j += 8;
        }
        m
    }

    /// # Safety
    /// AVX-512 F and VL are available; `pts` holds `DIM n` doubles, `ids` and `keys` `n`
    /// indices, `out` room for `n + 8`.
    #[allow(clippy::too_many_arguments)]
    #[target_feature(enable = "avx512f,avx512vl,popcnt,bmi2")]
    pub(super) unsafe fn select_keyed<const DIM: usize>(
        c: [f64; DIM],
        pts: *const f64,
        ids: *const u32,
        keys: *const u32,
        n: usize,
        key_min: u32,
        r2: f64,
        out: *mut u32,
    ) -> usize {
        let centre: [__m512d; 3] = [
            _mm512_set1_pd(c[0]),
            _mm512_set1_pd(c[1]),
            _mm512_set1_pd(if DIM == 3 { c[DIM - 1] } else { 0.0 }),
        ];
        let r2v = _mm512_set1_pd(r2);
        let kmin = _mm256_set1_epi32(key_min as i32);
        // de-interleave 8 points laid out [x y] or [x y z]
        let i2 = [
            _mm512_setr_epi64(0, 2, 4, 6, 8, 10, 12, 14),
            _mm512_setr_epi64(1, 3, 5, 7, 9, 11, 13, 15),
        ];
        let i3a = [
            _mm512_setr_epi64(0, 3, 6, 9, 12, 15, 0, 0),
            _mm512_setr_epi64(1, 4, 7, 10, 13, 0, 0, 0),
            _mm512_setr_epi64(2, 5, 8, 11, 14, 0, 0, 0),
        ];
        let i3b = [
            _mm512_setr_epi64(0, 1, 2, 3, 4, 5, 10, 13),
            _mm512_setr_epi64(0, 1, 2, 3, 4, 8, 11, 14),
            _mm512_setr_epi64(0, 1, 2, 3, 4, 9, 12, 15),
        ];
        let (mut m, mut k) = (0usize, 0usize);
        while k < n {
            let rem = n - k;
            let take: u8 = if rem >= 8 { 0xff } else { (1u8 << rem) - 1 };
            // SAFETY: lanes loaded are below the lengths (masked tail); caller's contract
            unsafe {
                let p = pts.add(DIM * k);
                let words = DIM * rem.min(8);
                let v0 = _mm512_maskz_loadu_pd(lanes_below(words), p);
                let v1 = _mm512_maskz_loadu_pd(lanes_below(words.saturating_sub(8)), p.add(8));
                let mut d2;
                if DIM == 2 {
                    let dx = _mm512_sub_pd(centre[0], _mm512_permutex2var_pd(v0, i2[0], v1));
                    let dy = _mm512_sub_pd(centre[1], _mm512_permutex2var_pd(v0, i2[1], v1));
                    d2 = _mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy));
                } else {
                    let v2 =
                        _mm512_maskz_loadu_pd(lanes_below(words.saturating_sub(16)), p.add(16));
                    let coord = |a: usize| {
                        _mm512_permutex2var_pd(_mm512_permutex2var_pd(v0, i3a[a], v1), i3b[a], v2)
                    };
                    let dx = _mm512_sub_pd(centre[0], coord(0));
                    let dy = _mm512_sub_pd(centre[1], coord(1));
                    let dz = _mm512_sub_pd(centre[2], coord(2));
                    d2 = _mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy));
                    d2 = _mm512_add_pd(d2, _mm512_mul_pd(dz, dz));
                }
                let key = _mm256_maskz_loadu_epi32(take, keys.add(k).cast());
                let id = _mm256_maskz_loadu_epi32(take, ids.add(k).cast());
                let keep = _mm512_mask_cmp_pd_mask::<_CMP_LT_OQ>(take, d2, r2v)
                    & _mm256_cmpgt_epu32_mask(key, kmin);
                _mm256_storeu_si256(out.add(m).cast(), _mm256_maskz_compress_epi32(keep, id));
                m += keep.count_ones() as usize;
            }
            k += 8;
        }
        m
    }

    /// # Safety
    /// AVX-512 F and VL are available; each `coords[a]` holds `hi` doubles, `keys` (unless
    /// null) `hi - lo` indices, `out` room for `hi - lo + 8`.
    #[allow(clippy::too_many_arguments)]
    #[target_feature(enable = "avx512f,avx512vl,popcnt,bmi2")]
    pub(super) unsafe fn select_range<const DIM: usize>(
        c: [f64; DIM],
        coords: [*const f64; DIM],
        lo: usize,
        hi: usize,
        keys: *const u32,
        key_min: u32,
        r2: f64,
        out: *mut u32,
    ) -> usize {
        let r2v = _mm512_set1_pd(r2);
        let kmin = _mm256_set1_epi32(key_min as i32);
        let lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
        let (mut m, mut j) = (0usize, lo);
        while j < hi {
            let rem = hi - j;
            let take: u8 = if rem >= 8 { 0xff } else { (1u8 << rem) - 1 };
            // SAFETY: lanes loaded are below the lengths (masked tail); caller's contract
            unsafe {
                let mut d2 = _mm512_setzero_pd();
                for a in 0..DIM {
                    let x = _mm512_maskz_loadu_pd(take, coords[a].add(j));
                    let d = _mm512_sub_pd(_mm512_set1_pd(c[a]), x);
                    // the first term as a product alone, as the scalar sum 0 + d^2 is d^2
                    d2 = if a == 0 {
                        _mm512_mul_pd(d, d)
                    } else {
                        _mm512_add_pd(d2, _mm512_mul_pd(d, d))
                    };
                }
                let mut keep = _mm512_mask_cmp_pd_mask::<_CMP_LT_OQ>(take, d2, r2v);
                if !keys.is_null() {
                    let key = _mm256_maskz_loadu_epi32(take, keys.add(j - lo).cast());
                    keep &= _mm256_cmpgt_epu32_mask(key, kmin);
                }
                let js = _mm256_add_epi32(_mm256_set1_epi32(j as i32), lane);
                _mm256_storeu_si256(out.add(m).cast(), _mm256_maskz_compress_epi32(keep, js));
                m += keep.count_ones() as usize;
            }
            j += 8;
        }
        m
    }

    /// For each 4-bit mask, the byte shuffle that packs the kept 32-bit lanes to the front
    /// (AVX2 has no compress instruction); the pair loop packs its doubles by the same table.
    pub(crate) const PACK: [[u8; 16]; 16] = {
        let mut t = [[0x80u8; 16]; 16];
        let mut mask = 0;
        while mask < 16 {
            let (mut lane, mut to) = (0, 0);
            while lane < 4 {
                if mask & (1 << lane) != 0 {
                    let mut b = 0;
                    while b < 4 {
                        t[mask][4 * to + b] = (4 * lane + b) as u8;
                        b += 1;
                    }
                    to += 1;
                }
                lane += 1;
            }
            mask += 1;
        }
        t
    };

    /// [`super::select_range`] four candidates at a time: the same products and sums in the
    /// same order as the scalar path, so the same candidates are kept.
    ///
    /// # Safety
    /// AVX2 is available; each `coords[a]` holds `hi` doubles, `keys` (unless null) `hi - lo`
    /// indices, `out` room for `hi - lo + 4`.
    #[allow(clippy::too_many_arguments)]
    #[target_feature(enable = "avx2,popcnt")]
    #[inline]
    pub(super) unsafe fn select_range_avx2<const DIM: usize>(
        c: [f64; DIM],
        coords: [*const f64; DIM],
        lo: usize,
        hi: usize,
        keys: *const u32,
        key_min: u32,
        r2: f64,
        out: *mut u32,
    ) -> usize {
        let r2v = _mm256_set1_pd(r2);
        // unsigned `key > key_min` as a signed compare of both with the top bit flipped
        let flip = _mm_set1_epi32(i32::MIN);
        let kmin = _mm_xor_si128(_mm_set1_epi32(key_min as i32), flip);
        let lane = _mm_setr_epi32(0, 1, 2, 3);
        let (mut m, mut j) = (0usize, lo);
        while j + 4 <= hi {
            // SAFETY: lanes j..j + 4 are below hi; caller's contract
            unsafe {
                let mut d2 = _mm256_setzero_pd();
                for a in 0..DIM {
                    let x = _mm256_loadu_pd(coords[a].add(j));
                    let d = _mm256_sub_pd(_mm256_set1_pd(c[a]), x);
                    // the first term as a product alone, as the scalar sum 0 + d^2 is d^2
                    d2 = if a == 0 {
                        _mm256_mul_pd(d, d)
                    } else {
                        _mm256_add_pd(d2, _mm256_mul_pd(d, d))
                    };
                }
                let mut keep = _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_LT_OQ>(d2, r2v)) as usize;
                if !keys.is_null() {
                    let key = _mm_loadu_si128(keys.add(j - lo).cast());
                    let above = _mm_cmpgt_epi32(_mm_xor_si128(key, flip), kmin);
                    keep &= _mm_movemask_ps(_mm_castsi128_ps(above)) as usize;
                }
                let js = _mm_add_epi32(_mm_set1_epi32(j as i32), lane);
                let pack = _mm_loadu_si128(PACK[keep].as_ptr().cast());
                _mm_storeu_si128(out.add(m).cast(), _mm_shuffle_epi8(js, pack));
                m += keep.count_ones() as usize;
            }
            j += 4;
        }
        while j < hi {
            // SAFETY: j < hi; caller's contract
            unsafe {
                let mut d2 = 0.0;
                for a in 0..DIM {
                    let d = c[a] - *coords[a].add(j);
                    d2 += d * d;
                }
                *out.add(m) = j as u32;
                let key_ok = keys.is_null() || *keys.add(j - lo) > key_min;
                m += (key_ok & (d2 < r2)) as usize;
            }
            j += 1;
        }
        m
    }

    /// [`super::select_runs`]: [`select_range_avx2`] over each run, clipped below at `from`.
    ///
    /// # Safety
    /// AVX2 is available; every run is within `coords` (and, when `keys` is not null, within
    /// `keys` offset by `base`); `out` has room for all the runs' candidates plus 4.
    #[allow(clippy::too_many_arguments)]
    #[target_feature(enable = "avx2,popcnt")]
    pub(super) unsafe fn select_runs_avx2<const DIM: usize>(
        c: [f64; DIM],
        coords: [*const f64; DIM],
        runs: &[[usize; 2]],
        from: usize,
        keys: *const u32,
        base: usize,
        key_min: u32,
        r2: f64,
        out: *mut u32,
    ) -> usize {
        let mut m = 0;
        for &[lo, hi] in runs {
            let lo = lo.max(from);
            if lo < hi {
                // SAFETY: the caller's contract, run by run
                m += unsafe {
                    let k = if keys.is_null() {
                        keys
                    } else {
                        keys.add(lo - base)
                    };
                    select_range_avx2::<DIM>(c, coords, lo, hi, k, key_min, r2, out.add(m))
                };
            }
        }
        m
    }

    /// The lanes of doubles `4 first .. 4 first + 8` (two per point) to load for the points of
    /// mask `take`.
    #[inline(always)]
    fn take_lanes(take: u8, first: u32) -> u8 {
        let mut m = 0u8;
        for p in 0..4 {
            if take & (1 << (first + p)) != 0 {
                m |= 0b11 << (2 * p);
            }
        }
        m
    }

    /// A mask of the lowest `n` of 8 lanes.
    #[inline(always)]
    fn lanes_below(n: usize) -> u8 {
        if n >= 8 {
            0xff
        } else {
            ((1u16 << n) - 1) as u8
        }
    }
}
