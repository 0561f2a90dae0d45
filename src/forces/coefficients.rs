//! Per-pair DPD coefficients `a_ij`, `gamma_ij`, `sigma_ij`, uniform or by species.

use crate::error::invalid;
use crate::error::{DpdError, Result, finite, non_negative};
use std::fmt::Debug;

/// The coefficients of one pair of species: conservative amplitude `a` (eq. 4), friction
/// `gamma` (eq. 5) and noise amplitude `sigma` (eq. 6), with `sigma^2 = 2 gamma kBT` (eq. 10).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PairCoefficients {
    /// Conservative amplitude `a_ij`.
    pub a: f64,
    /// Dissipative amplitude `gamma_ij`.
    pub gamma: f64,
    /// Random amplitude `sigma_ij`.
    pub sigma: f64,
}

impl PairCoefficients {
    /// Coefficients from `a`, `sigma` and the temperature: `gamma = sigma^2 / (2 kBT)` (eq. 10).
    /// At `kBT = 0` the pair has no thermostat (`sigma` must then be 0, and `gamma` is 0).
    pub fn from_sigma_kbt(a: f64, sigma: f64, kbt: f64) -> Result<Self> {
        finite("a", a)?;
        non_negative("sigma", sigma)?;
        non_negative("kbt", kbt)?;
        if kbt == 0.0 {
            if sigma != 0.0 {
                return Err(DpdError::InconsistentThermostat {
                    kbt,
                    sigma,
                    gamma: f64::INFINITY,
                });
            }
            return Ok(Self {
                a,
                gamma: 0.0,
                sigma: 0.0,
            });
        }
        // gamma can overflow (a huge sigma, a subnormal kBT) or vanish: checked as a whole
        let c = Self {
            a,
            gamma: sigma * sigma / (2.0 * kbt),
            sigma,
        };
        c.validate()?;
        Ok(c)
    }

    /// Coefficients from `a`, `gamma` and the temperature: `sigma = sqrt(2 gamma kBT)` (eq. 10).
    /// `kBT = 0` with `gamma > 0` is a purely dissipative (zero-temperature) pair.
    pub fn from_gamma_kbt(a: f64, gamma: f64, kbt: f64) -> Result<Self> {
        finite("a", a)?;
        non_negative("gamma", gamma)?;
        non_negative("kbt", kbt)?;
        // sigma can overflow for a huge gamma kBT: checked as a whole
        let c = Self {
            a,
            gamma,
            sigma: (2.0 * gamma * kbt).sqrt(),
        };
        c.validate()?;
        Ok(c)
    }

    /// All three given: checked against eq. 10 to a relative `1e-12`.
    pub fn checked(a: f64, gamma: f64, sigma: f64, kbt: f64) -> Result<Self> {
        let c = Self::from_gamma_kbt(a, gamma, kbt)?;
        non_negative("sigma", sigma)?;
        if (c.sigma - sigma).abs() > 1e-12 * sigma.max(c.sigma) {
            return Err(DpdError::InconsistentThermostat { kbt, sigma, gamma });
        }
        Ok(Self { sigma, ..c })
    }

    /// Check the values: `a` finite, `gamma` and `sigma` finite and `>= 0`, and no noise without
    /// friction, nor a temperature `sigma^2 / (2 gamma)` that overflows (both would be an
    /// infinite temperature, eq. 10).
    pub fn validate(&self) -> Result<()> {
        finite("a", self.a)?;
        non_negative("gamma", self.gamma)?;
        non_negative("sigma", self.sigma)?;
        if self.gamma == 0.0 && self.sigma != 0.0 {
            return Err(DpdError::InconsistentThermostat {
                kbt: f64::INFINITY,
                sigma: self.sigma,
                gamma: self.gamma,
            });
        }
        // finite sigma and gamma can still imply an infinite temperature
        if !self.kbt().is_finite() {
            return Err(invalid(
                "sigma",
                format!("{}", self.sigma),
                "the temperature it implies, sigma^2 / (2 gamma), overflows",
            ));
        }
        Ok(())
    }

    /// The temperature these coefficients imply, `sigma^2 / (2 gamma)`; `0` without a thermostat.
    pub fn kbt(&self) -> f64 {
        if self.gamma > 0.0 {
            self.sigma * self.sigma / (2.0 * self.gamma)
        } else {
            0.0
        }
    }
}

/// Where the pair loop finds the coefficients of a pair of species.
pub trait Coefficients: Clone + Debug + Send + Sync + 'static {
    /// Coefficients of species `si` with species `sj` (symmetric).
    fn get(&self, si: u16, sj: u16) -> PairCoefficients;
    /// Number of species covered; particles must have species `< n_species()`.
    fn n_species(&self) -> usize;
    /// True when some pair has `a != 0`.
    fn any_conservative(&self) -> bool;
    /// True when some pair has `gamma != 0`.
    fn any_dissipative(&self) -> bool;
    /// True when some pair has `sigma != 0`.
    fn any_random(&self) -> bool;
    /// Check every entry ([`PairCoefficients::validate`]) and that all thermostatted pairs
    /// imply one temperature.
    fn validate(&self) -> Result<()>;
    /// The temperature the thermostatted pairs imply (eq. 10), `None` without a thermostat.
    fn kbt(&self) -> Option<f64>;
    /// The coefficients as data (for [`super::ForceSpec`]).
    fn spec(&self) -> super::CoefficientSpec;
}

/// Validate `entries` and check that those with a thermostat agree on `kBT` (eq. 10).
fn validate_all<'a>(entries: impl Iterator<Item = &'a PairCoefficients>) -> Result<()> {
    let mut kbt: Option<f64> = None;
    for c in entries {
        c.validate()?;
        if c.gamma > 0.0 {
            let t = c.kbt();
            match kbt {
                None => kbt = Some(t),
                Some(t0) if (t - t0).abs() > 1e-12 * t0.max(t) => {
                    return Err(DpdError::InconsistentThermostat {
                        kbt: t,
                        sigma: c.sigma,
                        gamma: c.gamma,
                    });
                }
                _ => {}
            }
        }
    }
    Ok(())
}

/// The same coefficients for every pair (one fluid, or the paper's suspension where colloid
/// constituents interact like solvent). No table lookup in the pair loop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OneSpecies(pub PairCoefficients);

impl Coefficients for OneSpecies {
    #[inline(always)]
    fn get(&self, _si: u16, _sj: u16) -> PairCoefficients {
        self.0
    }
    fn n_species(&self) -> usize {
        u16::MAX as usize + 1
    }
    fn any_conservative(&self) -> bool {
        self.0.a != 0.0
    }
    fn any_dissipative(&self) -> bool {
        self.0.gamma != 0.0
    }
    fn any_random(&self) -> bool {
        self.0.sigma != 0.0
    }
    fn validate(&self) -> Result<()> {
        self.0.validate()
    }
    fn kbt(&self) -> Option<f64> {
        (self.0.gamma > 0.0).then(|| self.0.kbt())
    }
    fn spec(&self) -> super::CoefficientSpec {
        super::CoefficientSpec::Uniform(self.0)
    }
}

/// Most species a [`SpeciesTable`] may have: the table holds `n^2` entries of 24 bytes, so
/// 256 species take 1.5 MB, where the 65,535 that the `u16` species index allows would take
/// about 100 GB.
pub const MAX_SPECIES: usize = 256;

/// A symmetric table of coefficients indexed by species.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "TableData")]
pub struct SpeciesTable {
    n: usize,
    table: Vec<PairCoefficients>,
}

impl SpeciesTable {
    /// A table of `n` species (1 to [`MAX_SPECIES`]), every entry `default` (checked).
    pub fn new(n: usize, default: PairCoefficients) -> Result<Self> {
        default.validate()?;
        if n == 0 || n > MAX_SPECIES {
            return Err(invalid(
                "n_species",
                n.to_string(),
                "must be between 1 and MAX_SPECIES (256)",
            ));
        }
        Ok(Self {
            n,
            table: vec![default; n * n],
        })
    }

    /// Set the coefficients of the pair `(si, sj)` and `(sj, si)` (checked with
    /// [`PairCoefficients::validate`]; the table as a whole is checked when a force is built).
    pub fn set(&mut self, si: usize, sj: usize, c: PairCoefficients) -> Result<()> {
        c.validate()?;
        for (name, s) in [("si", si), ("sj", sj)] {
            if s >= self.n {
                return Err(invalid(
                    name,
                    s.to_string(),
                    "species index out of the table",
                ));
            }
        }
        self.table[si * self.n + sj] = c;
        self.table[sj * self.n + si] = c;
        Ok(())
    }

    /// The coefficients of the pair `(si, sj)`, checked: a species outside the table is
    /// [`DpdError::UnknownSpecies`] (with `index` the offending species' position in the
    /// pair, 0 or 1). The pair loop uses the unchecked [`Coefficients::get`].
    pub fn pair(&self, si: usize, sj: usize) -> Result<PairCoefficients> {
        for (index, species) in [(0, si), (1, sj)] {
            if species >= self.n {
                return Err(DpdError::UnknownSpecies {
                    index,
                    species,
                    n_species: self.n,
                });
            }
        }
        Ok(self.table[si * self.n + sj])
    }
}

/// What [`Coefficients::get`] of a [`SpeciesTable`] returns for a species outside the table:
/// NaN everywhere, so that a force computed from it is not finite and the run stops with
/// [`DpdError::Unstable`] rather than using another pair's entry.
/// A [`SpeciesTable`] as read from a file, checked before use.
#[derive(serde::Deserialize)]
struct TableData {
    n: usize,
    table: Vec<PairCoefficients>,
}

impl TryFrom<TableData> for SpeciesTable {
    type Error = DpdError;
    fn try_from(d: TableData) -> Result<Self> {
        if d.n == 0 || d.n > MAX_SPECIES || d.table.len() != d.n * d.n {
            return Err(invalid(
                "species table",
                format!("{} species, {} entries", d.n, d.table.len()),
                "must have n^2 entries for 1 <= n <= MAX_SPECIES (256)",
            ));
        }
        let t = SpeciesTable {
            n: d.n,
            table: d.table,
        };
        t.validate()?;
        Ok(t)
    }
}

const UNKNOWN_PAIR: PairCoefficients = PairCoefficients {
    a: f64::NAN,
    gamma: f64::NAN,
    sigma: f64::NAN,
};

impl Coefficients for SpeciesTable {
    /// Species outside the table (which a simulation refuses at its build and when particles
    /// are added, [`DpdError::UnknownSpecies`]) give NaN coefficients, never a panic and never
    /// another pair's entry; [`SpeciesTable::pair`] is the checked lookup.
    #[inline(always)]
    fn get(&self, si: u16, sj: u16) -> PairCoefficients {
        let (si, sj) = (si as usize, sj as usize);
        if si < self.n && sj < self.n {
            self.table[si * self.n + sj]
        } else {
            UNKNOWN_PAIR
        }
    }
    fn n_species(&self) -> usize {
        self.n
    }
    fn any_conservative(&self) -> bool {
        self.table.iter().any(|c| c.a != 0.0)
    }
    fn any_dissipative(&self) -> bool {
        self.table.iter().any(|c| c.gamma != 0.0)
    }
    fn any_random(&self) -> bool {
        self.table.iter().any(|c| c.sigma != 0.0)
    }
    fn validate(&self) -> Result<()> {
        validate_all(self.table.iter())
    }
    fn kbt(&self) -> Option<f64> {
        self.table
            .iter()
            .find(|c| c.gamma > 0.0)
            .map(PairCoefficients::kbt)
    }
    fn spec(&self) -> super::CoefficientSpec {
        super::CoefficientSpec::Table(self.clone())
    }
}
