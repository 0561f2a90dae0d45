//! Counter-based, symmetric pair noise.
//!
//! The random force of paper eq. 6 needs one variable `theta_ij = theta_ji` per pair and step, with
//! zero mean and unit variance (eqs. 7-8). Instead of drawing from a stream (whose order would
//! depend on the loop order and the thread count), `theta_ij` is a hash of
//! `(seed, step, min(id_i, id_j), max(id_i, id_j))`: stateless, symmetric by construction, and the
//! same whatever order pairs are visited in. This is what makes runs reproducible bit for bit and
//! restarts exact.
//!
//! Distribution: **uniform** on `[-sqrt 3, sqrt 3)`, variance 1. A uniform variable is a valid
//! choice for DPD (only the first two moments enter the Fokker-Planck limit) and is cheaper than a
//! Gaussian.

/// rrmxmx (Pelle Evensen), a 64-bit finaliser that behaves well on counter-like input.
#[inline(always)]
fn mix64(mut v: u64) -> u64 {
    v ^= v.rotate_right(49) ^ v.rotate_right(24);
    v = v.wrapping_mul(0x9FB2_1C65_1E98_DF25);
    v ^= v >> 28;
    v = v.wrapping_mul(0x9FB2_1C65_1E98_DF25);
    v ^ (v >> 28)
}

/// `sqrt(3) / 2^52`: maps a signed 53-bit integer onto `[-sqrt 3, sqrt 3)`.
const UNIFORM_SCALE: f64 = 1.732_050_807_568_877_2 / 4_503_599_627_370_496.0;

/// `2^32` and `2^52`, for [`StepNoise::theta`]'s exact conversion.
const TWO_32: f64 = 4_294_967_296.0;
const TWO_52: f64 = 4_503_599_627_370_496.0;

/// The noise source of a simulation: a seed, nothing else.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PairNoise {
    seed: u64,
}

impl PairNoise {
    /// Noise keyed by `seed`.
    pub fn new(seed: u64) -> Self {
        Self { seed }
    }

    /// The seed.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The noise of one time step; hashing the step once here keeps the per-pair work small.
    #[inline]
    pub fn at_step(&self, step: u64) -> StepNoise {
        let k = mix64(self.seed ^ 0x6A09_E667_F3BC_C909);
        StepNoise {
            key: mix64(k.wrapping_add(step.wrapping_mul(0x9E37_79B9_7F4A_7C15))),
        }
    }
}

/// The noise of one time step (and one stream; see [`StepNoise::stream`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct StepNoise {
    key: u64,
}

impl StepNoise {
    /// An independent stream for the same step, for integrators that need more than one
    /// variable per pair and step (stream 0 is `self`).
    pub fn stream(&self, stream: u64) -> StepNoise {
        if stream == 0 {
            *self
        } else {
            StepNoise {
                key: mix64(self.key ^ mix64(stream)),
            }
        }
    }

    /// `theta_ij` for the particles with ids `i` and `j` (order irrelevant): uniform on
    /// `[-sqrt 3, sqrt 3)`, mean 0, variance 1.
    #[inline(always)]
    pub fn theta(&self, i: u32, j: u32) -> f64 {
        let (lo, hi) = if i < j { (i, j) } else { (j, i) };
        let pair = ((hi as u64) << 32) | lo as u64;
        let h = mix64(pair ^ self.key);
        // `((h as i64) >> 11) as f64`, the top 53 bits as a signed integer, formed exactly from
        // its signed high and unsigned low 32-bit halves: AVX2 has neither a 64-bit arithmetic
        // shift nor a 64-bit integer conversion, and the vectorised pair loop would otherwise
        // leave the vector registers for four scalar conversions
        let high = (((h >> 32) as u32 as i32) >> 11) as f64 * TWO_32;
        let low = f64::from_bits(TWO_52.to_bits() | ((h >> 11) & 0xFFFF_FFFF)) - TWO_52;
        (high + low) * UNIFORM_SCALE
    }
}
