//! The DPD pair force (paper eqs. 3-12), composed from a weight function, a coefficient table and
//! three terms chosen by type.

use super::coefficients::{Coefficients, OneSpecies, PairCoefficients};
use super::kernel::PairKernel;
use super::terms::{Conservative, Dissipative, Off, PairGeometry, PairTerm, RandomTerm};
use super::weight::{WeightFunction, WeightGeneral, WeightS1, WeightS2, WeightSHalf};
use super::{FluctuationDissipation, PairContext, PairForce, PairIds, PairValue};
use crate::error::invalid;
use crate::error::{DpdError, Result, non_negative, positive};
use crate::geometry::{Dim, Vect, Vector};
use std::marker::PhantomData;

/// `F_ij = (F_C + F_D + F_R)` for `r < r_c` (eqs. 3-6).
///
/// - `W`: the weight function ([`WeightS2`], [`WeightSHalf`], ...);
/// - `T`: where coefficients come from ([`OneSpecies`] or [`super::SpeciesTable`]);
/// - `C`, `Di`, `R`: [`Conservative`], [`Dissipative`], [`RandomTerm`] or [`Off`] each.
///
/// ```
/// use dpd_core::forces::*;
/// use dpd_core::geometry::D2;
/// let c = PairCoefficients::from_sigma_kbt(18.75, 3.0, 1.0)?;
/// let f: Dpd<WeightSHalf, OneSpecies, Conservative, Dissipative, RandomTerm> =
///     Dpd::new(WeightSHalf, OneSpecies(c), 1.0)?;
/// assert_eq!(PairForce::<D2>::cutoff(&f), 1.0);
/// # Ok::<(), dpd_core::DpdError>(())
/// ```
#[derive(Clone, Copy, Debug)]
pub struct Dpd<W, T, C = Conservative, Di = Dissipative, R = RandomTerm> {
    weight: W,
    coefficients: T,
    rc: f64,
    inv_rc: f64,
    terms: PhantomData<(C, Di, R)>,
}

impl<W: WeightFunction, T: Coefficients, C: PairTerm, Di: PairTerm, R: PairTerm>
    Dpd<W, T, C, Di, R>
{
    /// The force with cutoff `rc`. The coefficients are validated
    /// ([`Coefficients::validate`]); a coefficient that is non-zero for a term switched [`Off`]
    /// is an error (it would be silently ignored otherwise).
    pub fn new(weight: W, coefficients: T, rc: f64) -> Result<Self> {
        positive("r_c", rc)?;
        coefficients.validate()?;
        let off = |name: &'static str, active: bool, present: bool| {
            if !active && present {
                Err(invalid(
                    name,
                    "non-zero",
                    "the force was built with this term Off",
                ))
            } else {
                Ok(())
            }
        };
        off("a", C::ACTIVE, coefficients.any_conservative())?;
        off("gamma", Di::ACTIVE, coefficients.any_dissipative())?;
        off("sigma", R::ACTIVE, coefficients.any_random())?;
        Ok(Self {
            weight,
            coefficients,
            rc,
            inv_rc: 1.0 / rc,
            terms: PhantomData,
        })
    }

    /// The weight function.
    pub fn weight(&self) -> W {
        self.weight
    }

    /// The coefficient table.
    pub fn coefficients(&self) -> &T {
        &self.coefficients
    }
}

/// Distance-only quantities of a DPD pair.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DpdRadial {
    /// `1 / r`.
    pub inv_r: f64,
    /// `x = 1 - r / r_c` (= `w_C`, eq. 11).
    pub x: f64,
    /// `w_R(r)` (eq. 12).
    pub w_r: f64,
}

impl<D: Dim, W: WeightFunction, T: Coefficients, C: PairTerm, Di: PairTerm, R: PairTerm>
    PairForce<D> for Dpd<W, T, C, Di, R>
{
    type Radial = DpdRadial;
    const USES_VELOCITY: bool = Di::ACTIVE;

    fn cutoff(&self) -> f64 {
        self.rc
    }

    fn n_species(&self) -> usize {
        self.coefficients.n_species()
    }

    fn temperature(&self) -> Option<f64> {
        if Di::ACTIVE {
            self.coefficients.kbt()
        } else {
            None
        }
    }

    fn spec(&self) -> ForceSpec {
        ForceSpec::Dpd(DpdSpec {
            s: self.weight.s(),
            rc: self.rc,
            coefficients: self.coefficients.spec(),
        })
    }

    #[inline(always)]
    fn radial(&self, r2: f64) -> DpdRadial {
        let r = r2.sqrt();
        let x = 1.0 - r * self.inv_rc;
        DpdRadial {
            inv_r: 1.0 / r,
            x,
            w_r: if Di::ACTIVE || R::ACTIVE {
                self.weight.w_r(x)
            } else {
                0.0
            },
        }
    }

    #[inline(always)]
    fn evaluate(
        &self,
        radial: DpdRadial,
        d: Vect<D>,
        dv: Vect<D>,
        ids: PairIds,
        ctx: &PairContext,
    ) -> PairValue {
        let DpdRadial { inv_r, x, w_r } = radial;
        let c = self.coefficients.get(ids.species_i, ids.species_j);
        let g = PairGeometry {
            x,
            w_r,
            ev: if Di::ACTIVE { d.dot(dv) * inv_r } else { 0.0 },
            theta: if R::ACTIVE {
                ctx.noise.theta(ids.id_i, ids.id_j)
            } else {
                0.0
            },
            inv_sqrt_dt: ctx.inv_sqrt_dt,
        };
        PairValue {
            conservative: C::default().magnitude(&c, &g) * inv_r,
            dissipative: Di::default().magnitude(&c, &g) * inv_r,
            random: R::default().magnitude(&c, &g) * inv_r,
            energy: if C::ACTIVE {
                0.5 * c.a * self.rc * x * x
            } else {
                0.0
            },
        }
    }

    #[inline(always)]
    fn fluctuation_dissipation(&self, radial: DpdRadial, ids: PairIds) -> FluctuationDissipation {
        if !(Di::ACTIVE || R::ACTIVE) {
            return FluctuationDissipation::default();
        }
        let c = self.coefficients.get(ids.species_i, ids.species_j);
        let w_r = radial.w_r;
        FluctuationDissipation {
            gamma_wd: if Di::ACTIVE { c.gamma * w_r * w_r } else { 0.0 },
            sigma_wr: if R::ACTIVE { c.sigma * w_r } else { 0.0 },
        }
    }
}

/// The runtime description of a one-species DPD fluid; [`DpdParams::kernel`] turns it into the
/// statically composed [`Dpd`] kernel that has exactly the terms the values need.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DpdParams {
    /// Conservative amplitude `a` (eq. 4).
    pub a: f64,
    /// Random amplitude `sigma` (eq. 6).
    pub sigma: f64,
    /// Temperature `kBT`; `gamma = sigma^2 / (2 kBT)` (eq. 10).
    pub kbt: f64,
    /// Exponent `s` of `w_D = (1 - r/r_c)^s` (eq. 12).
    pub s: f64,
    /// Cutoff `r_c`.
    pub rc: f64,
}

impl DpdParams {
    /// The paper's 2D fluid: `a = 18.75`, `sigma = 3`, `kBT = 1`, `s = 1/2`, `r_c = 1`.
    pub fn paper() -> Self {
        Self {
            a: 18.75,
            sigma: 3.0,
            kbt: 1.0,
            s: 0.5,
            rc: 1.0,
        }
    }

    /// The standard 3D fluid of Groot and Warren: `a = 25`, `sigma = 3`, `kBT = 1`, `s = 2`.
    pub fn groot_warren() -> Self {
        Self {
            a: 25.0,
            sigma: 3.0,
            kbt: 1.0,
            s: 2.0,
            rc: 1.0,
        }
    }

    /// The coefficients these values imply (validated).
    pub fn coefficients(&self) -> Result<PairCoefficients> {
        PairCoefficients::from_sigma_kbt(self.a, self.sigma, self.kbt)
    }

    /// The force these values describe, as data ([`DpdSpec`]; the values are checked).
    pub fn spec(&self) -> Result<DpdSpec> {
        let c = self.coefficients()?;
        positive("s", self.s)?;
        positive("r_c", self.rc)?;
        non_negative("kbt", self.kbt)?;
        Ok(DpdSpec {
            s: self.s,
            rc: self.rc,
            coefficients: CoefficientSpec::Uniform(c),
        })
    }

    /// The statically composed force these values describe ([`DpdSpec::kernel`]).
    pub fn kernel<D: Dim>(&self) -> Result<Box<dyn PairKernel<D>>> {
        self.spec()?.kernel()
    }

    /// [`Self::spec`] with per-species coefficients: the weight exponent `s` and the cutoff
    /// `r_c` from `self`, the coefficients from `table` (`a`, `sigma` and `kBT` of `self` are
    /// not used).
    ///
    /// ```
    /// use dpd_core::prelude::*;
    /// use dpd_core::forces::PairKernel;
    /// let solvent = PairCoefficients::from_sigma_kbt(18.75, 3.0, 1.0)?;
    /// let mut table = SpeciesTable::new(2, solvent)?;
    /// table.set(0, 1, PairCoefficients::from_sigma_kbt(30.0, 3.0, 1.0)?)?;
    /// let kernel = DpdParams::paper().with_table(table)?.kernel::<D2>()?;
    /// assert_eq!(kernel.n_species(), 2);
    /// # Ok::<(), dpd_core::DpdError>(())
    /// ```
    pub fn with_table(&self, table: super::SpeciesTable) -> Result<DpdSpec> {
        positive("s", self.s)?;
        positive("r_c", self.rc)?;
        table.validate()?;
        Ok(DpdSpec {
            s: self.s,
            rc: self.rc,
            coefficients: CoefficientSpec::Table(table),
        })
    }
}

/// A simulation's pair force as data: what a checkpoint holds and a restart compares, and what
/// [`ForceSpec::kernel`] turns back into the statically composed force.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ForceSpec {
    /// The DPD force of eqs. 3-12.
    Dpd(DpdSpec),
    /// A [`PairForce`] written outside the crate, by its type name: a restart needs the force
    /// itself ([`crate::simulation::Simulation::continue_from`]).
    Custom {
        /// The type's name.
        name: String,
    },
}

impl ForceSpec {
    /// The force as the simulation drives it; [`DpdError::Incompatible`] for a force written
    /// outside the crate, which only its own code can build.
    pub fn kernel<D: Dim>(&self) -> Result<Box<dyn PairKernel<D>>> {
        match self {
            ForceSpec::Dpd(spec) => spec.kernel(),
            ForceSpec::Custom { name } => Err(DpdError::Incompatible {
                path: "pair force".into(),
                what: "a pair force the crate can build".into(),
                expected: "a DPD force".into(),
                found: format!(
                    "`{name}`, written outside the crate (build the simulation with it and continue it with `continue_from`)"
                ),
            }),
        }
    }
}

/// The DPD force as data: weight exponent `s` (eq. 12), cutoff `r_c` and the coefficients of
/// eqs. 4-6, uniform or per species.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DpdSpec {
    /// Exponent `s` of `w_D = (1 - r/r_c)^s`.
    pub s: f64,
    /// Cutoff `r_c`.
    pub rc: f64,
    /// `a`, `gamma`, `sigma`, for every pair or per species.
    pub coefficients: CoefficientSpec,
}

/// The coefficients of a [`DpdSpec`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CoefficientSpec {
    /// One set for every pair ([`OneSpecies`]).
    Uniform(PairCoefficients),
    /// Per pair of species ([`super::SpeciesTable`]).
    Table(super::SpeciesTable),
}

impl DpdSpec {
    /// The force with only the terms present (`a = 0` everywhere drops the conservative term,
    /// `gamma = sigma = 0` the thermostat) and the specialised weight for `s` in {2, 1, 1/2}:
    /// the statically composed [`Dpd`] behind a [`PairKernel`]. This is how runtime parameters
    /// reach the compiled pair loop: once per simulation, not per pair.
    pub fn kernel<D: Dim>(&self) -> Result<Box<dyn PairKernel<D>>> {
        positive("s", self.s)?;
        match &self.coefficients {
            CoefficientSpec::Uniform(c) => kernel_with(self.s, self.rc, OneSpecies(*c)),
            CoefficientSpec::Table(t) => kernel_with(self.s, self.rc, t.clone()),
        }
    }
}

/// The force of weight exponent `s`, cutoff `rc` and coefficients `u`, with the terms the
/// coefficients have.
fn kernel_with<D: Dim, T: Coefficients>(s: f64, rc: f64, u: T) -> Result<Box<dyn PairKernel<D>>> {
    let thermostat = u.any_dissipative() || u.any_random();
    let conservative = u.any_conservative();
    macro_rules! with_weight {
        ($w:expr) => {{
            let w = $w;
            Ok(match (conservative, thermostat) {
                (true, true) => Box::new(Dpd::<_, _, Conservative, Dissipative, RandomTerm>::new(
                    w, u, rc,
                )?),
                (false, true) => {
                    Box::new(Dpd::<_, _, Off, Dissipative, RandomTerm>::new(w, u, rc)?)
                }
                (true, false) => {
                    Box::new(Dpd::<_, _, Conservative, Off, Off>::new(WeightS2, u, rc)?)
                }
                (false, false) => Box::new(Dpd::<_, _, Off, Off, Off>::new(WeightS2, u, rc)?),
            })
        }};
    }
    if !thermostat {
        // the weight only enters the thermostat
        return with_weight!(WeightS2);
    }
    if s == 2.0 {
        with_weight!(WeightS2)
    } else if s == 0.5 {
        with_weight!(WeightSHalf)
    } else if s == 1.0 {
        with_weight!(WeightS1)
    } else {
        with_weight!(WeightGeneral::new(s)?)
    }
}

/// The paper's pair force (`s = 1/2`, every term), the type of
/// [`DpdParams::paper`]'s fluid: `Dpd<WeightSHalf, OneSpecies>`.
pub type PaperDpd = Dpd<WeightSHalf, OneSpecies>;

/// The standard pair force of Groot and Warren (`s = 2`, every term).
pub type StandardDpd = Dpd<WeightS2, OneSpecies>;

impl Dpd<WeightSHalf, OneSpecies> {
    /// The paper's fluid at `kbt`: `a = 18.75`, `sigma = 3`, `gamma = sigma^2 / (2 kBT)`
    /// (eq. 10), `s = 1/2`, `r_c = 1`.
    ///
    /// ```
    /// use dpd_core::prelude::*;
    /// let force = PaperDpd::paper(1.0)?;
    /// assert_eq!(PairForce::<D2>::temperature(&force), Some(1.0));
    /// # Ok::<(), dpd_core::DpdError>(())
    /// ```
    pub fn paper(kbt: f64) -> Result<Self> {
        let p = DpdParams::paper();
        Dpd::new(
            WeightSHalf,
            OneSpecies(PairCoefficients::from_sigma_kbt(p.a, p.sigma, kbt)?),
            p.rc,
        )
    }
}
