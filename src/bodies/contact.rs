//! A direct force between bodies: a steep repulsion between their centres of mass that makes
//! them hard spheres (disks in 2D) of a chosen diameter, whatever their constituents and the
//! solvent do between them.
//!
//! The spring and frozen colloids are soft: two of them meet through the conservative force of
//! their constituents, which starts a cut-off beyond their outer sites, and a suspension of
//! them crowds at the exclusion radius rather than at the hydrodynamic one (docs/spheres.md).
//! A centre-to-centre core is the colloid-colloid interaction DPD suspension studies add for
//! that reason (a hard-core or steep repulsion between colloid centres, as in Pryamitsyn and
//! Ganesan, J. Chem. Phys. 122, 104906, 2005, and the colloid models compared by Bolintineanu
//! et al., Comp. Part. Mech. 1, 321, 2014). [`CentreContact`] is that core; the measured effect
//! is in docs/hard_spheres.md.

use crate::boundary::{Boundary, SimBox};
use crate::error::{Result, invalid, positive};
use crate::geometry::{Dim, Tensor, Vect, Vector};

/// Repulsive exponent of the pseudo-hard-sphere potential.
pub const PHS_REPULSIVE: i32 = 50;
/// Attractive exponent of the pseudo-hard-sphere potential.
pub const PHS_ATTRACTIVE: i32 = 49;
/// `kBT / epsilon` at which the pseudo-hard-sphere potential reproduces hard spheres of
/// diameter `sigma` (Jover et al. 2012).
pub const PHS_TEMPERATURE: f64 = 1.5;

/// The pseudo-hard-sphere potential of Jover, Haslam, Galindo, Jackson and Müller
/// (J. Chem. Phys. 137, 144505, 2012) between the centres of mass of two bodies: the (50, 49)
/// Mie potential cut at its minimum and shifted up by its depth,
///
/// `U(r) = C eps [(d/r)^50 - (d/r)^49] + eps` for `r < (50/49) d`, and 0 beyond,
///
/// with `C = 50 (50/49)^49 = 134.56`. At `kBT = 1.5 eps` it behaves as hard spheres of
/// diameter `d` (the paper compares its equation of state, structure and transport with
/// hard-sphere data; in 2D the same potential acts between disks, its hard-disk equivalence
/// not measured here); its range is `0.0204 d`, so a
/// body moving `sqrt(kBT/M) dt` per step crosses it in several steps at the crate's time steps.
///
/// The force on body `I` from body `J` is `-dU/dr` along `R_I - R_J` (minimum image), shared
/// among `I`'s particles in proportion to their masses: the total momentum is kept, no torque
/// arises about the centre of mass, and `U` is a function of the particles' positions, so
/// velocity Verlet keeps its energy. Its virial `sum (R_I - R_J) (x) F_IJ` enters the stress.
///
/// A tabulated correction `U_c(r)` may be added beyond the core ([`Self::with_correction`]):
/// the potential of mean force the solvent and the constituents add between two bodies is not
/// that of hard spheres, and iterative Boltzmann inversion (Reith, Pütz and Müller-Plathe,
/// J. Comput. Chem. 24, 1624, 2003) finds the centre potential that brings the bodies' `g(r)`
/// to a target's: `U_c <- U_c + kBT ln(g / g_target)`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CentreContact {
    /// The hard-sphere diameter `d` (twice the hydrodynamic radius to make the bodies hard
    /// spheres of that radius).
    pub diameter: f64,
    /// The energy scale `eps`.
    pub epsilon: f64,
    /// `U_c` at `r = d + k h`, `k = 0, 1, ...`, the last value 0 (empty: no correction).
    pub correction: Vec<f64>,
    /// The table's step `h`.
    pub correction_step: f64,
}

impl CentreContact {
    /// A core of diameter `diameter` and energy `epsilon`; errors name a value that is not
    /// positive and finite.
    pub fn new(diameter: f64, epsilon: f64) -> Result<Self> {
        positive("contact.diameter", diameter)?;
        positive("contact.epsilon", epsilon)?;
        Ok(Self {
            diameter,
            epsilon,
            correction: Vec::new(),
            correction_step: 0.0,
        })
    }

    /// This core with the correction `values` (`U_c` at `d + k step`, linear between them, 0
    /// beyond the last, which must be 0 so that `U_c` is continuous); `U_c(r < d)` is
    /// `values[0]`. Errors name a step that is not positive, a value that is not finite, a
    /// last value other than 0 and a table of fewer than 2 values.
    pub fn with_correction(mut self, step: f64, values: Vec<f64>) -> Result<Self> {
        positive("contact.correction_step", step)?;
        if values.len() < 2 {
            return Err(invalid(
                "contact.correction",
                values.len(),
                "needs at least 2 values",
            ));
        }
        if let Some(v) = values.iter().find(|v| !v.is_finite()) {
            return Err(invalid("contact.correction", v, "values must be finite"));
        }
        if values.last() != Some(&0.0) {
            return Err(invalid(
                "contact.correction",
                values.last().copied().unwrap_or(0.0),
                "must end at 0 (the potential is continuous at its range)",
            ));
        }
        self.correction = values;
        self.correction_step = step;
        Ok(self)
    }

    /// The core that acts as a hard sphere of diameter `diameter` at temperature `kbt`:
    /// `eps = kBT / 1.5` ([`PHS_TEMPERATURE`]).
    pub fn hard_sphere(diameter: f64, kbt: f64) -> Result<Self> {
        positive("kbt", kbt)?;
        Self::new(diameter, kbt / PHS_TEMPERATURE)
    }

    /// Check the values (a core read from a file).
    pub fn validate(&self) -> Result<()> {
        let core = Self::new(self.diameter, self.epsilon)?;
        if !self.correction.is_empty() {
            core.with_correction(self.correction_step, self.correction.clone())?;
        }
        Ok(())
    }

    /// The distance beyond which the core exerts no force, `(50/49) d`.
    pub fn core_range(&self) -> f64 {
        self.diameter * PHS_REPULSIVE as f64 / PHS_ATTRACTIVE as f64
    }

    /// The distance beyond which neither the core nor the correction acts.
    pub fn range(&self) -> f64 {
        let table =
            self.diameter + self.correction_step * self.correction.len().saturating_sub(1) as f64;
        self.core_range().max(table)
    }

    /// The correction's energy and `-dU_c/dr` at `r` (linear interpolation: the force is
    /// constant between two values, and exactly minus the derivative of the energy).
    fn corrected(&self, r: f64) -> (f64, f64) {
        let n = self.correction.len();
        if n == 0 {
            return (0.0, 0.0);
        }
        let x = (r - self.diameter) / self.correction_step;
        if x <= 0.0 {
            return (self.correction[0], 0.0);
        }
        let k = x.floor() as usize;
        if k + 1 >= n {
            return (0.0, 0.0);
        }
        let (u0, u1) = (self.correction[k], self.correction[k + 1]);
        let t = x - k as f64;
        (u0 + t * (u1 - u0), -(u1 - u0) / self.correction_step)
    }

    /// `C = 50 (50/49)^49`.
    fn prefactor() -> f64 {
        let (n, m) = (PHS_REPULSIVE as f64, PHS_ATTRACTIVE as f64);
        n * (n / m).powi(PHS_ATTRACTIVE)
    }

    /// The energy `U(r)` and the repulsion `-dU/dr` at centre distance `r` (both 0 from
    /// [`Self::range`] on).
    pub fn energy_and_force(&self, r: f64) -> (f64, f64) {
        let (u, f) = self.corrected(r);
        if r >= self.core_range() {
            return (u, f);
        }
        let x = self.diameter / r;
        let x49 = x.powi(PHS_ATTRACTIVE);
        let x50 = x49 * x;
        let c = Self::prefactor() * self.epsilon;
        let energy = c * (x50 - x49) + self.epsilon;
        let force = c * (PHS_REPULSIVE as f64 * x50 - PHS_ATTRACTIVE as f64 * x49) / r;
        (energy + u, force + f)
    }
}

/// The pairs of bodies that may be within a core's range, kept between rebuilds: pairs
/// `(I, J)`, `I < J`, in order, whose centres were within `range + skin` at the last build.
/// Only pairs within `range` contribute, and they are summed in this order, so the forces do
/// not depend on when the list was built (a restart rebuilds it and continues bit for bit).
#[derive(Clone, Debug, Default)]
pub(crate) struct ContactList {
    pairs: Vec<(u32, u32)>,
    /// The centres at the last build, flat (`D` values per body).
    at_build: Vec<f64>,
    /// The boundary's image offset at the last build (Lees-Edwards).
    offset_at_build: f64,
}

/// The contact forces between bodies whose centres of mass (and masses) are `centres`: per body
/// the total force, the virial and the energy (added to `forces`, `virial` and returned).
pub(crate) fn contact_forces<D: Dim>(
    contact: &CentreContact,
    list: &mut ContactList,
    centres: &[(Vect<D>, f64)],
    boundary: &SimBox<D>,
    forces: &mut [Vect<D>],
    virial: &mut Tensor,
) -> f64 {
    refresh(list, contact, centres, boundary);
    let mut energy = 0.0;
    for &(i, j) in &list.pairs {
        let (i, j) = (i as usize, j as usize);
        let (d, _) = boundary.minimum_image(centres[i].0 - centres[j].0);
        let r = d.length_squared().sqrt();
        if r >= contact.range() {
            continue;
        }
        let (u, f) = contact.energy_and_force(r);
        let fi = d * (f / r);
        forces[i] += fi;
        forces[j] -= fi;
        Vect::<D>::add_outer(virial, d, fi);
        energy += u;
    }
    energy
}

/// Rebuild the list when a pair outside it may have come within range: twice the largest
/// displacement since the build plus the slide of the Lees-Edwards images reaches the skin.
fn refresh<D: Dim>(
    list: &mut ContactList,
    contact: &CentreContact,
    centres: &[(Vect<D>, f64)],
    boundary: &SimBox<D>,
) {
    let skin = 0.5 * contact.diameter;
    let stale = list.at_build.len() != centres.len() * D::D || {
        let moved = centres
            .iter()
            .enumerate()
            .map(|(k, &(c, _))| {
                let then = Vect::<D>::from_fn(|a| list.at_build[k * D::D + a]);
                boundary.minimum_image(c - then).0.length_squared()
            })
            .fold(0.0f64, f64::max)
            .sqrt();
        let lx = boundary.lengths().get(0);
        let slid = (boundary.image_offset() - list.offset_at_build).abs() % lx;
        2.0 * moved + slid.min(lx - slid) >= skin
    };
    if !stale {
        return;
    }
    let reach = contact.range() + skin;
    list.pairs.clear();
    for i in 0..centres.len() {
        for j in i + 1..centres.len() {
            let (d, _) = boundary.minimum_image(centres[i].0 - centres[j].0);
            if d.length_squared() < reach * reach {
                list.pairs.push((i as u32, j as u32));
            }
        }
    }
    list.at_build.clear();
    list.at_build
        .extend(centres.iter().flat_map(|c| (0..D::D).map(|a| c.0.get(a))));
    list.offset_at_build = boundary.image_offset();
}
