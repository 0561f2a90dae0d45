//! Half Verlet list with a skin over ghost images, rows by particle, in blocks of cells.

use super::cell_grid::CellGrid;
use crate::boundary::Boundary;
use crate::error::invalid;
use crate::error::{DpdError, Result, non_negative, positive};
use crate::geometry::{Dim, Vect, Vector};
use crate::parallel::{self, Disjoint, Threads};
use crate::system::Particles;

/// The periodic images of particles near the faces ("ghosts"), made at each build.
///
/// A ghost is an image of a particle of the box (its source): its source's position plus a
/// lattice vector of the boundary, `(k delta + m_x L_x, k L_y, n_z L_z)` with `k` the y image,
/// `delta` the Lees-Edwards image offset and `m_x`, `n_z` whole numbers; it moves with its
/// source (and, across a sliding face, with the image velocity `k U`). Ghosts stand at the index
/// `n + g` of the extended arrays the pair loop reads (`n` particles first, then the ghosts), so
/// a pair across a face needs no search for its image. The pair loop forms the separation to a
/// ghost as `((r_i - r_src) + s_1) + s_2` with the same shifts, in the same order, as the
/// boundary's minimum image, so the list's forces equal a brute-force minimum-image sum to
/// round-off even for pairs a hair apart across a face.
#[derive(Clone, Debug, Default)]
pub(crate) struct Ghosts<D: Dim> {
    /// Storage index of each ghost's source.
    pub(crate) src: Vec<u32>,
    /// The ghost's position minus its source's at the build (for the search).
    pub(crate) shift: Vec<Vect<D>>,
    /// `k`: `-1`, `0` or `+1`, the y image.
    pub(crate) face: Vec<f64>,
    /// `m_x`: whole periods along x at the build's image offset.
    pub(crate) periods_x: Vec<f64>,
    /// `n_z`: whole periods along z (3D).
    pub(crate) periods_z: Vec<f64>,
}

/// A ghost before the sort by cell.
#[derive(Clone, Copy, Debug)]
struct GhostDraft<D: Dim> {
    src: u32,
    shift: Vect<D>,
    face: f64,
    periods: [f64; 2],
    cell: u32,
}

/// The boundary's sliding state a build is made for.
#[derive(Clone, Copy, Debug)]
struct BuildFrame {
    strain: f64,
    offset: f64,
    wraps: f64,
}

/// What rebuilds a [`VerletList`] exactly as it was ([`VerletList::state`],
/// [`VerletList::restore`]): what a checkpoint keeps of it.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(bound = "")]
pub struct ListState<D: Dim> {
    /// Positions at the last build, in storage order (wrapped into the box).
    pub reference: Vec<Vect<D>>,
    /// The boundary's shear strain at the last build (0 in a periodic box).
    pub strain_at_build: f64,
    /// The boundary's image offset at the last build, as it represents it.
    pub offset_at_build: f64,
    /// Whole periods of `L_x` between the unwrapped offset `strain L_y` and that offset.
    pub wraps_at_build: f64,
    /// Builds made until then.
    pub builds: u64,
    /// The skin of that build.
    pub skin: f64,
    /// Steps since that build, and the displacement rate the automatic skin uses.
    pub steps_since_build: u64,
    /// Largest displacement per step over the lifetime before that build.
    pub displacement_rate: f64,
}

/// The pairs within `cutoff + skin` at the last build, each once, in rows by particle.
///
/// Row `i` lists, in a fixed scan order, the neighbours `j` of particle `i` (storage order) in
/// the extended index space: `j < n` is a particle of the box with `j > i`, and `j >= n` is the
/// ghost `j - n` whose source comes after `i` in storage. Each pair within range of the box's
/// periodic (or Lees-Edwards) geometry therefore appears exactly once, either directly or
/// through one ghost.
///
/// Between builds the positions are not wrapped into the box: a particle may stand outside it
/// by up to what the skin allows, and its ghosts follow it. Each build wraps every particle back
/// (applying the Lees-Edwards velocity shift of a particle that crossed a sliding face), sorts
/// the particles by cell, remakes the ghosts and the rows.
///
/// The particles' cells are grouped into blocks, one slab of cells across the last axis each,
/// coloured by the slab's parity: the rows of a slab touch only particles (and ghosts) of that
/// slab and of the next, so the blocks of one colour write disjoint particles and run in
/// parallel, colour after colour, in an order that does not depend on the thread count (see
/// [`crate::forces::pair_loop`]).
#[derive(Clone, Debug)]
pub struct VerletList<D: Dim> {
    cutoff: f64,
    skin: f64,
    lengths: Vect<D>,
    grid: Option<CellGrid<D>>,
    row_start: Vec<u32>,
    /// Where the ghosts of row `i` begin in [`Self::neighbours`] (its particles come first).
    row_ghosts: Vec<u32>,
    nbrs: Vec<u32>,
    pub(crate) ghosts: Ghosts<D>,
    /// Ids and species in the extended index space (particles, then ghosts).
    pub(crate) ext_id: Vec<u32>,
    pub(crate) ext_species: Vec<u16>,
    /// Particle runs `[first, end)` of every block, block after block.
    block_runs: Vec<[u32; 2]>,
    /// `block_runs[block_start[b]..block_start[b + 1]]` are block `b`'s runs.
    block_start: Vec<u32>,
    /// Particles per block.
    block_work: Vec<u32>,
    /// The blocks of each colour, in block order.
    colours: Vec<Vec<u32>>,
    reference: Vec<Vect<D>>,
    /// Choose the skin at each build from the measured displacement rate (see
    /// [`Self::set_auto_skin`]).
    auto_skin: bool,
    /// Refreshes (steps) since the last build, and the displacement rate measured when the
    /// last lifetime ended (largest displacement per step, streaming frame).
    steps_since_build: u64,
    displacement_rate: f64,
    strain_at_build: f64,
    /// The boundary's image offset at the build, and its whole periods ([`Self::offset_wraps`]).
    offset_at_build: f64,
    wraps_at_build: f64,
    builds: u64,
    /// [`Particles::version`] of the set the list was built for.
    version: u64,
    // build scratch, kept to avoid allocating at every build
    cell: Vec<u32>,
    cell_start: Vec<u32>,
    order: Vec<u32>,
    /// Over the extended cells in their order: particles, and ghosts, in the cells before
    /// each (prefix sums, one more entry than cells). Both are sorted by extended cell, so a
    /// run of consecutive cells holds a contiguous range of each.
    ext_owned: Vec<u32>,
    ext_ghost: Vec<u32>,
    ext_pos: Vec<Vect<D>>,
    /// The same positions one axis at a time.
    ext_axes: [Vec<f64>; 3],
    ghost_tmp: Vec<GhostDraft<D>>,
    ghost_start: Vec<u32>,
    ghost_cell: Vec<u32>,
    /// Per piece of cells: its rows' lengths (then its length) and its candidates.
    pieces: Vec<(Vec<[u32; 2]>, Vec<u32>)>,
}

impl<D: Dim> VerletList<D> {
    /// A list for interaction range `cutoff` with extra `skin`, for the box of `boundary`.
    /// Not built until [`Self::update`] first runs. Rejects a box smaller than twice
    /// `cutoff + skin` on some axis.
    pub fn new<B: Boundary<D>>(boundary: &B, cutoff: f64, skin: f64) -> Result<Self> {
        positive("r_c", cutoff)?;
        non_negative("skin", skin)?;
        boundary.check_range(cutoff + skin)?;
        Ok(Self {
            cutoff,
            skin,
            lengths: boundary.lengths(),
            grid: None,
            row_start: Vec::new(),
            row_ghosts: Vec::new(),
            nbrs: Vec::new(),
            ghosts: Ghosts::default(),
            ext_id: Vec::new(),
            ext_species: Vec::new(),
            block_runs: Vec::new(),
            block_start: Vec::new(),
            block_work: Vec::new(),
            colours: Vec::new(),
            reference: Vec::new(),
            auto_skin: false,
            steps_since_build: 0,
            displacement_rate: 0.0,
            strain_at_build: 0.0,
            offset_at_build: 0.0,
            wraps_at_build: 0.0,
            builds: 0,
            version: 0,
            cell: Vec::new(),
            cell_start: Vec::new(),
            order: Vec::new(),
            ext_owned: Vec::new(),
            ext_ghost: Vec::new(),
            ext_pos: Vec::new(),
            ext_axes: Default::default(),
            ghost_tmp: Vec::new(),
            ghost_start: Vec::new(),
            ghost_cell: Vec::new(),
            pieces: Vec::new(),
        })
    }

    /// The skin now.
    pub fn skin(&self) -> f64 {
        self.skin
    }

    /// Let every build choose the skin for the list's next lifetime (or keep it fixed).
    ///
    /// A larger skin means more candidate pairs in every pass, a smaller one more frequent
    /// builds. With `u` the largest displacement per step measured over the last lifetime,
    /// a list of skin `s` lasts about `s / (2 u)` steps, so the cost per particle and step is
    /// modelled as `c_p n V_d (r_c + s)^d / 2 + c_b 2 u / s` (`V_d` the unit ball's volume,
    /// `n` the number density): the candidates' share of a pass plus a build spread over the
    /// lifetime. The costs `c_p` (one candidate) and `c_b` (a build, per particle) are the
    /// ratios measured on an AVX-512 machine (`c_b / c_p` = 28 in 2D, 77 in 3D); the optimum is
    /// flat, so they need not be exact. The skin is kept within `[0.05 r_c, r_c]` and what the
    /// box allows. The choice depends only on the particles' motion, so it is the same for every
    /// thread count.
    pub fn set_auto_skin(&mut self, auto: bool) {
        self.auto_skin = auto;
    }

    /// The skin that minimises the cost model of [`Self::set_auto_skin`] for displacement rate
    /// `u` at number density `density`.
    fn best_skin(&self, u: f64, density: f64) -> f64 {
        let rc = self.cutoff;
        let (ball, ratio) = if D::D == 2 {
            (std::f64::consts::PI, 28.0)
        } else {
            (4.0 / 3.0 * std::f64::consts::PI, 77.0)
        };
        let s_max = (0.5 * self.lengths.min_element() - rc).min(rc);
        let s_min = (0.05 * rc).min(s_max);
        let cost = |s: f64| 0.5 * density * ball * (rc + s).powi(D::D as i32) + ratio * 2.0 * u / s;
        let mut best = (cost(s_min), s_min);
        for k in 1..=64 {
            let s = s_min + (s_max - s_min) * k as f64 / 64.0;
            let c = cost(s);
            if c < best.0 {
                best = (c, s);
            }
        }
        best.1
    }

    /// The interaction range the list guarantees.
    pub fn cutoff(&self) -> f64 {
        self.cutoff
    }

    /// Number of builds so far.
    pub fn builds(&self) -> u64 {
        self.builds
    }

    /// Number of stored pairs (candidates within `cutoff + skin` at the last build).
    pub fn n_pairs(&self) -> usize {
        self.nbrs.len()
    }

    /// Number of particles the list was built for (0 before the first build).
    pub fn n_particles(&self) -> usize {
        self.reference.len()
    }

    /// Number of ghost images.
    pub fn n_ghosts(&self) -> usize {
        self.ghosts.src.len()
    }

    /// Number of blocks and of colours.
    pub fn blocks(&self) -> (usize, usize) {
        (self.block_work.len(), self.colours.len())
    }

    /// Whole periods of `L_x` between the boundary's unwrapped image offset `gamma L_y` and the
    /// offset it represents (in `[-L_x/2, L_x/2)`).
    pub(crate) fn offset_wraps<B: Boundary<D>>(&self, boundary: &B) -> f64 {
        let raw = boundary.strain() * self.lengths.get(1);
        ((raw - boundary.image_offset()) / self.lengths.get(0)).round()
    }

    /// Whole periods of the image offset at the last build.
    pub(crate) fn wraps_at_build(&self) -> f64 {
        self.wraps_at_build
    }

    /// The candidate pairs `[i, j]` as storage indices (a ghost replaced by its source), each
    /// pair once, row by row.
    pub fn pairs(&self) -> impl Iterator<Item = [u32; 2]> + '_ {
        let n = self.n_particles() as u32;
        (0..self.n_particles()).flat_map(move |i| {
            self.row(i).iter().map(move |&j| {
                let j = if j < n {
                    j
                } else {
                    self.ghosts.src[(j - n) as usize]
                };
                [i as u32, j]
            })
        })
    }

    /// Row `i`: extended indices of `i`'s neighbours.
    #[inline(always)]
    pub(crate) fn row(&self, i: usize) -> &[u32] {
        &self.nbrs[self.row_start[i] as usize..self.row_start[i + 1] as usize]
    }

    /// Row `i` split into its particles of the box and its ghosts.
    #[inline(always)]
    pub(crate) fn row_parts(&self, i: usize) -> (&[u32], &[u32]) {
        let (a, g, b) = (
            self.row_start[i] as usize,
            self.row_ghosts[i] as usize,
            self.row_start[i + 1] as usize,
        );
        (&self.nbrs[a..g], &self.nbrs[g..b])
    }

    /// Row starts (`n + 1` offsets into [`Self::neighbours`]).
    #[inline(always)]
    pub(crate) fn row_starts(&self) -> &[u32] {
        &self.row_start
    }

    /// Where each row's ghosts start in [`Self::neighbours`].
    #[inline(always)]
    pub(crate) fn row_ghost_starts(&self) -> &[u32] {
        &self.row_ghosts
    }

    /// Every row, concatenated.
    #[inline(always)]
    pub(crate) fn neighbours(&self) -> &[u32] {
        &self.nbrs
    }

    /// Block `b`'s particle runs.
    #[inline(always)]
    pub(crate) fn block(&self, b: u32) -> &[[u32; 2]] {
        let b = b as usize;
        &self.block_runs[self.block_start[b] as usize..self.block_start[b + 1] as usize]
    }

    /// The colours, each the list of its blocks.
    pub(crate) fn colours(&self) -> &[Vec<u32>] {
        &self.colours
    }

    /// Particles of the blocks `blocks`.
    pub(crate) fn work(&self, blocks: &[u32]) -> usize {
        blocks
            .iter()
            .map(|&b| self.block_work[b as usize] as usize)
            .sum()
    }

    /// Bytes held by the list (for memory accounting).
    pub fn memory_bytes(&self) -> usize {
        let v = std::mem::size_of::<Vect<D>>();
        4 * (self.row_start.capacity()
            + self.nbrs.capacity()
            + self.row_ghosts.capacity()
            + self.ghosts.src.capacity()
            + self.ext_id.capacity()
            + 2 * self.block_runs.capacity()
            + self.block_start.capacity()
            + self.block_work.capacity()
            + self.cell.capacity()
            + self.cell_start.capacity()
            + self.order.capacity()
            + self.ext_owned.capacity()
            + self.ext_ghost.capacity()
            + self.ghost_cell.capacity())
            + 2 * self.ext_species.capacity()
            + 8 * (self.ghosts.face.capacity()
                + self.ghosts.periods_x.capacity()
                + self.ghosts.periods_z.capacity())
            + v * (self.reference.capacity()
                + self.ghosts.shift.capacity()
                + self.ext_pos.capacity())
    }

    /// Check that the list belongs to `particles` as they are (built for this set, in this
    /// order) and to a box of the boundary's size.
    pub(crate) fn check_current<B: Boundary<D>>(
        &self,
        particles: &Particles<D>,
        boundary: &B,
    ) -> Result<()> {
        if self.builds == 0 || self.version != particles.version() {
            return Err(invalid(
                "neighbour list",
                format!("built for particle set version {}", self.version),
                "is not current for these particles (refresh it first)",
            ));
        }
        self.check_box(boundary)
    }

    fn check_box<B: Boundary<D>>(&self, boundary: &B) -> Result<()> {
        if boundary.lengths() != self.lengths {
            return Err(invalid(
                "boundary",
                format!("{}", boundary.lengths()),
                "has other side lengths than the box the neighbour list was made for",
            ));
        }
        Ok(())
    }

    /// Largest displacement since the last build, squared, measured in the frame that moves
    /// with the streaming flow (under shear the flow carries neighbours along together; only
    /// the departure from it changes pair distances); `Err(k)` when position `k` is not finite.
    fn max_displacement_squared<B: Boundary<D>>(
        &self,
        particles: &Particles<D>,
        boundary: &B,
        threads: Threads,
    ) -> std::result::Result<f64, usize> {
        let strain = boundary.strain() - self.strain_at_build;
        let mid = 0.5 * self.lengths.get(1);
        let (pos, reference) = (&particles.pos, &self.reference);
        let maxima = parallel::map_chunks(threads, pos.len(), |range| {
            let mut max = 0.0f64;
            let mut bad = None;
            for k in range {
                // no wrapping since the build: the difference is the displacement itself
                let mut d = pos[k] - reference[k];
                if B::SHEARED {
                    *d.get_mut(0) -= strain * (reference[k].get(1) - mid);
                }
                let d2 = d.length_squared();
                if !d2.is_finite() && bad.is_none() {
                    bad = Some(k);
                }
                max = max.max(d2);
            }
            (max, bad)
        });
        let mut max = 0.0f64;
        for (m, bad) in maxima {
            if let Some(k) = bad {
                return Err(k);
            }
            max = max.max(m);
        }
        Ok(max)
    }

    /// True when the list must be rebuilt before it serves `particles`: never built, another
    /// particle set (or a changed one), or a pair may have come from beyond `cutoff + skin` to
    /// within `cutoff` since the build. With displacements `d_i` measured in the frame of the
    /// streaming flow, a pair's separation changes by at most `|d_i| + |d_j|` plus the flow's
    /// shearing of the pair, `|strain change| (cutoff + skin)` (across a Lees-Edwards face too:
    /// the image offset moves with the same strain); the list is stale when that can exceed
    /// the skin.
    pub fn is_stale<B: Boundary<D>>(
        &self,
        particles: &Particles<D>,
        boundary: &B,
        step: u64,
        threads: Threads,
    ) -> Result<bool> {
        self.check_box(boundary)?;
        if self.builds == 0 || self.version != particles.version() {
            return Ok(true);
        }
        match self.max_displacement_squared(particles, boundary, threads) {
            Ok(d2) => {
                let shearing = if B::SHEARED {
                    (boundary.strain() - self.strain_at_build).abs() * (self.cutoff + self.skin)
                } else {
                    0.0
                };
                Ok(2.0 * d2.sqrt() + shearing > self.skin)
            }
            Err(k) => Err(DpdError::Unstable {
                step,
                particle: particles.id[k],
                what: format!("non-finite position {}", particles.pos[k]),
            }),
        }
    }

    /// Rebuild the list if it is stale ([`Self::is_stale`]); reorders `particles` by cell
    /// when it rebuilds. Returns whether it rebuilt. A non-finite position is reported as
    /// [`DpdError::Unstable`].
    pub fn update<B: Boundary<D>>(
        &mut self,
        particles: &mut Particles<D>,
        boundary: &B,
        step: u64,
        threads: Threads,
    ) -> Result<bool> {
        self.steps_since_build += 1;
        if self.is_stale(particles, boundary, step, threads)? {
            if self.auto_skin && self.builds > 0 && self.version == particles.version() {
                // the lifetime that ends: its largest displacement per step
                if let Ok(d2) = self.max_displacement_squared(particles, boundary, threads) {
                    self.displacement_rate = d2.sqrt() / self.steps_since_build.max(1) as f64;
                    let density = particles.len() as f64 / self.lengths.product();
                    self.skin = self.best_skin(self.displacement_rate, density);
                }
            }
            self.build(particles, boundary, step, threads)?;
            return Ok(true);
        }
        Ok(false)
    }

    /// Wrap the particles into the box, sort them by cell and build the list unconditionally.
    pub fn build<B: Boundary<D>>(
        &mut self,
        particles: &mut Particles<D>,
        boundary: &B,
        step: u64,
        threads: Threads,
    ) -> Result<()> {
        let frame = BuildFrame {
            strain: boundary.strain(),
            offset: boundary.image_offset(),
            wraps: self.offset_wraps(boundary),
        };
        self.build_at(particles, boundary, step, threads, frame)
    }

    /// What [`Self::restore`] needs to rebuild this list exactly as it was: the positions and
    /// the boundary's sliding state at the last build (`None` before the first build).
    pub fn state(&self) -> Option<ListState<D>> {
        (self.builds > 0).then(|| ListState {
            reference: self.reference.clone(),
            strain_at_build: self.strain_at_build,
            offset_at_build: self.offset_at_build,
            wraps_at_build: self.wraps_at_build,
            builds: self.builds,
            skin: self.skin,
            steps_since_build: self.steps_since_build,
            displacement_rate: self.displacement_rate,
        })
    }

    /// Rebuild the list as it was when `state` was taken, for `particles` as they are now
    /// (their storage order must be the one of that build, as a checkpoint keeps it): the
    /// rows, ghosts and blocks come from the reference positions and the boundary's sliding
    /// state of that build, so a restored run continues bit for bit. Fails when the state does
    /// not fit the particles (count, or an order the build would have changed).
    pub fn restore<B: Boundary<D>>(
        &mut self,
        particles: &Particles<D>,
        boundary: &B,
        state: &ListState<D>,
        threads: Threads,
    ) -> Result<()> {
        if state.reference.len() != particles.len() {
            return Err(DpdError::LengthMismatch {
                name: "reference positions",
                found: state.reference.len(),
                expected: particles.len(),
            });
        }
        non_negative("skin", state.skin)?;
        boundary.check_range(self.cutoff + state.skin)?;
        self.skin = state.skin;
        let mut at_build = particles.clone();
        at_build.pos.clone_from(&state.reference);
        let frame = BuildFrame {
            strain: state.strain_at_build,
            offset: state.offset_at_build,
            wraps: state.wraps_at_build,
        };
        self.build_at(&mut at_build, boundary, 0, threads, frame)?;
        if at_build.id != particles.id {
            return Err(invalid(
                "reference positions",
                format!("{} particles", particles.len()),
                "are not in the cell order of their build (not the state of this list)",
            ));
        }
        self.builds = state.builds;
        self.steps_since_build = state.steps_since_build;
        self.displacement_rate = state.displacement_rate;
        self.version = particles.version();
        Ok(())
    }

    fn build_at<B: Boundary<D>>(
        &mut self,
        particles: &mut Particles<D>,
        boundary: &B,
        step: u64,
        threads: Threads,
        frame: BuildFrame,
    ) -> Result<()> {
        self.check_box(boundary)?;
        let n = particles.len();
        if n > (u32::MAX / 4) as usize {
            return Err(invalid(
                "n_particles",
                n.to_string(),
                "a neighbour list serves at most 2^30 particles",
            ));
        }
        let range = self.cutoff + self.skin;
        let remake = match &self.grid {
            Some(g) => {
                // the cell budget follows the particle count, the cells the range (the skin
                // may have changed)
                g.range() != range
                    || g.n_cells() != CellGrid::<D>::new(self.lengths, range, n)?.n_cells()
            }
            None => true,
        };
        if remake {
            self.grid = Some(CellGrid::new(self.lengths, range, n)?);
        }
        let Some(grid) = self.grid.as_ref() else {
            return Err(invalid("neighbour grid", "none", "could not be made"));
        };
        let grid = grid.clone();
        // 1. wrap into the box (a particle crossing a sliding face picks up its velocity
        // shift now), and the cell of each particle
        let n_cells = grid.n_cells();
        self.cell.clear();
        self.cell_start.clear();
        self.cell_start.resize(n_cells + 1, 0);
        self.cell.resize(n, 0);
        let (pos, vel, cell) = (
            Disjoint::new(&mut particles.pos),
            Disjoint::new(&mut particles.vel),
            Disjoint::new(&mut self.cell),
        );
        // pieces in parallel; each reports its first particle outside the box, if any
        let bad = parallel::map_chunks(threads, n, |range| {
            let mut first = None;
            for k in range {
                // SAFETY: the ranges of `map_chunks` are disjoint and below n, the length of
                // the three arrays
                let (p, v, c) = unsafe { (pos.get_mut(k), vel.get_mut(k), cell.get_mut(k)) };
                let mut r = *p;
                let shift = boundary.wrap(&mut r);
                if !boundary.contains(r) {
                    first = first.or(Some((k, *p)));
                    continue;
                }
                *p = r;
                if B::SHEARED {
                    *v += shift;
                }
                *c = grid.cell_in_box(r) as u32;
            }
            first
        });
        if let Some((k, r)) = bad.into_iter().flatten().next() {
            return Err(DpdError::Unstable {
                step,
                particle: particles.id[k],
                what: format!("position {r} outside the box or not finite"),
            });
        }
        for &c in &self.cell {
            self.cell_start[c as usize + 1] += 1;
        }
        for c in 0..n_cells {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        // 2. stable counting sort by cell
        self.order.clear();
        self.order.resize(n, 0);
        {
            let mut fill = self.cell_start.clone();
            for (k, &c) in self.cell.iter().enumerate() {
                let slot = &mut fill[c as usize];
                self.order[*slot as usize] = k as u32;
                *slot += 1;
            }
        }
        // (an order that is already sorted, as at a restore, keeps the particle set's version)
        if self.order.iter().enumerate().any(|(k, &o)| o as usize != k) {
            particles.permute(&self.order, threads);
        }
        self.reference.clear();
        self.reference.extend_from_slice(&particles.pos);
        self.steps_since_build = 0;
        self.strain_at_build = frame.strain;
        self.offset_at_build = frame.offset;
        self.wraps_at_build = frame.wraps;
        self.version = particles.version();

        // 3. ghosts: the images within `range` of the box
        self.make_ghosts(particles, frame.offset, &grid, range);
        let g = self.ghosts.src.len();
        if n + g > u32::MAX as usize {
            return Err(invalid(
                "n_particles",
                n.to_string(),
                "too many particles and ghost images for 32-bit indices",
            ));
        }

        // 4. extended arrays at the build, and the extended cells' ranges
        self.ext_pos.clear();
        self.ext_pos.extend_from_slice(&particles.pos);
        self.ext_id.clear();
        self.ext_id.extend_from_slice(&particles.id);
        self.ext_species.clear();
        self.ext_species.extend_from_slice(&particles.species);
        for k in 0..g {
            let s = self.ghosts.src[k] as usize;
            self.ext_pos.push(particles.pos[s] + self.ghosts.shift[k]);
            self.ext_id.push(particles.id[s]);
            self.ext_species.push(particles.species[s]);
        }
        let n_ext = grid.n_extended_cells();
        self.ext_owned.clear();
        self.ext_owned.resize(n_ext + 1, 0);
        self.ext_ghost.clear();
        self.ext_ghost.resize(n_ext + 1, 0);
        for c in 0..n_cells {
            let e = grid.extended_of(grid.coords(c));
            self.ext_owned[e + 1] = self.cell_start[c + 1] - self.cell_start[c];
        }
        for &e in &self.ghost_cell {
            self.ext_ghost[e as usize + 1] += 1;
        }
        for e in 0..n_ext {
            self.ext_owned[e + 1] += self.ext_owned[e];
            self.ext_ghost[e + 1] += self.ext_ghost[e];
        }

        // 5. the rows, cell by cell (pieces of cells in parallel, concatenated in order)
        self.make_rows(particles, &grid, range, threads);

        // 6. blocks and colours
        self.make_blocks(&grid, n);
        self.builds += 1;
        Ok(())
    }

    /// Images of the particles within `range` of the box, sorted (stably) by extended cell.
    fn make_ghosts(
        &mut self,
        particles: &Particles<D>,
        offset: f64,
        grid: &CellGrid<D>,
        range: f64,
    ) {
        let l = self.lengths;
        // under Lees-Edwards the image above is shifted by +offset along x
        let tmp = &mut self.ghost_tmp;
        tmp.clear();
        let near = |x: f64, len: f64| -> [bool; 3] {
            // which of the images n = -1, 0, +1 along an axis land within range of the box
            [x >= len - range, true, x < range]
        };
        let zs: &[i32] = if D::D == 3 { &[-1, 0, 1] } else { &[0] };
        let lx = l.get(0);
        // only particles in the cells along the faces can have images within range (cells are
        // at least range / CELLS_PER_RANGE wide)
        let counts = grid.counts();
        let layer = super::cell_grid::CELLS_PER_RANGE;
        let on_face = |c: usize| {
            let k = grid.coords(c);
            (0..D::D).any(|a| k[a] < layer || k[a] + layer >= counts[a])
        };
        for c in (0..grid.n_cells()).filter(|&c| on_face(c)) {
            let (first, last) = (self.cell_start[c] as usize, self.cell_start[c + 1] as usize);
            for (k, &r) in particles.pos.iter().enumerate().take(last).skip(first) {
                let ny_ok = near(r.get(1), l.get(1));
                for ny in [-1i32, 0, 1] {
                    if !ny_ok[(ny + 1) as usize] {
                        continue;
                    }
                    // the y image with the sliding offset, then back into the box along x by
                    // whole periods q
                    let shifted = r.get(0) + ny as f64 * offset;
                    let mut q = (shifted / lx).floor();
                    if shifted - q * lx >= lx {
                        q += 1.0;
                    }
                    let x = shifted - q * lx;
                    let nx_ok = near(x, lx);
                    for nx in [-1i32, 0, 1] {
                        if !nx_ok[(nx + 1) as usize] {
                            continue;
                        }
                        let mx = nx as f64 - q;
                        for &nz in zs {
                            if D::D == 3 && !near(r.get(2), l.get(2))[(nz + 1) as usize] {
                                continue;
                            }
                            if ny == 0 && nz == 0 && mx == 0.0 {
                                continue; // the particle itself
                            }
                            let mut s = Vect::<D>::ZERO;
                            *s.get_mut(0) = ny as f64 * offset + mx * lx;
                            *s.get_mut(1) = ny as f64 * l.get(1);
                            if D::D == 3 {
                                *s.get_mut(2) = nz as f64 * l.get(2);
                            }
                            let cell = grid.extended_cell(r + s) as u32;
                            tmp.push(GhostDraft {
                                src: k as u32,
                                shift: s,
                                face: ny as f64,
                                periods: [mx, nz as f64],
                                cell,
                            });
                        }
                    }
                }
            }
        }
        // stable counting sort by extended cell
        let n_ext = grid.n_extended_cells();
        let start = &mut self.ghost_start;
        start.clear();
        start.resize(n_ext + 1, 0);
        for t in tmp.iter() {
            start[t.cell as usize + 1] += 1;
        }
        for c in 0..n_ext {
            start[c + 1] += start[c];
        }
        let g = tmp.len();
        let gh = &mut self.ghosts;
        gh.src.clear();
        gh.src.resize(g, 0);
        gh.shift.clear();
        gh.shift.resize(g, Vect::<D>::ZERO);
        gh.face.clear();
        gh.face.resize(g, 0.0);
        gh.periods_x.clear();
        gh.periods_x.resize(g, 0.0);
        gh.periods_z.clear();
        gh.periods_z.resize(g, 0.0);
        self.ghost_cell.clear();
        self.ghost_cell.resize(g, 0);
        for t in tmp.iter() {
            let slot = &mut start[t.cell as usize];
            let o = *slot as usize;
            *slot += 1;
            gh.src[o] = t.src;
            gh.shift[o] = t.shift;
            gh.face[o] = t.face;
            gh.periods_x[o] = t.periods[0];
            gh.periods_z[o] = t.periods[1];
            self.ghost_cell[o] = t.cell;
        }
    }

    /// The rows of every particle: candidates within `range` in the stencil of its cell.
    fn make_rows(
        &mut self,
        particles: &Particles<D>,
        grid: &CellGrid<D>,
        range: f64,
        threads: Threads,
    ) {
        let n = particles.len();
        let range2 = range * range;
        let (ext_pos, ext_owned, ext_ghost, cell_start) = (
            &self.ext_pos,
            &self.ext_owned,
            &self.ext_ghost,
            &self.cell_start,
        );
        let ghost_src = &self.ghosts.src;
        let grouped = particles.grouped;
        let group = &particles.group;
        let n_cells = grid.n_cells();
        for (a, axis) in self.ext_axes.iter_mut().enumerate() {
            axis.clear();
            if a < D::D {
                axis.extend(ext_pos.iter().map(|r| r.get(a)));
            }
        }
        let ext_axes = [
            &self.ext_axes[0][..],
            &self.ext_axes[1][..],
            &self.ext_axes[2][..],
        ];
        // fixed pieces of consecutive cells (about CHUNK particles each): the rows do not depend
        // on how the pieces are shared out
        let cells_per_piece = (parallel::CHUNK * n_cells / n.max(1)).clamp(1, n_cells.max(1));
        let pieces = n_cells.div_ceil(cells_per_piece);
        let width = 2 * super::cell_grid::MARGIN + 1;
        self.pieces.resize_with(pieces, Default::default);
        parallel::for_each_mut(
            threads,
            &mut self.pieces[..pieces],
            n,
            |piece, (lens, out)| {
                let (c0, c1) = (
                    piece * cells_per_piece,
                    ((piece + 1) * cells_per_piece).min(n_cells),
                );
                lens.clear();
                let mut len = 0usize;
                let mut owned_runs: Vec<[usize; 2]> = Vec::with_capacity(32);
                let mut ghost_runs: Vec<[usize; 2]> = Vec::with_capacity(32);
                // the extended positions one axis at a time, for the vectorised range test
                let select = |ri: Vect<D>,
                              runs: &[[usize; 2]],
                              from: usize,
                              keys: Option<(&[u32], usize)>,
                              i: usize,
                              out: &mut [u32]| {
                    let [x, y, z] = ext_axes;
                    if D::D == 2 {
                        crate::simd::select_runs::<2>(
                            [ri.get(0), ri.get(1)],
                            [x, y],
                            runs,
                            from,
                            keys,
                            i as u32,
                            range2,
                            out,
                        )
                    } else {
                        crate::simd::select_runs::<3>(
                            [ri.get(0), ri.get(1), ri.get(D::D - 1)],
                            [x, y, z],
                            runs,
                            from,
                            keys,
                            i as u32,
                            range2,
                            out,
                        )
                    }
                };
                for c in c0..c1 {
                    let (first, last) = (cell_start[c] as usize, cell_start[c + 1] as usize);
                    if first == last {
                        continue;
                    }
                    // the stencil's runs of consecutive extended indices, particles and ghosts
                    // apart
                    owned_runs.clear();
                    ghost_runs.clear();
                    grid.for_each_stencil_row(c, |e0| {
                        let e1 = e0 + width;
                        let (a, b) = (ext_owned[e0] as usize, ext_owned[e1] as usize);
                        if a < b {
                            owned_runs.push([a, b]);
                        }
                        let (a, b) = (ext_ghost[e0] as usize, ext_ghost[e1] as usize);
                        if a < b {
                            ghost_runs.push([n + a, n + b]);
                        }
                    });
                    let candidates: usize = owned_runs
                        .iter()
                        .chain(&ghost_runs)
                        .map(|r| r[1] - r[0])
                        .sum();
                    // room for every candidate of the cell (and the vector filter's slack)
                    let need = len + candidates * (last - first) + crate::simd::SELECT_SLACK;
                    if out.len() < need {
                        out.resize(need.max(2 * out.len()), 0);
                    }
                    for i in first..last {
                        let ri = ext_pos[i];
                        let before = len;
                        // the particles of the box after i (cells are in storage order, so a
                        // run ends before i or holds the particles after it at its end), then
                        // the ghosts of particles after i: each pair once
                        len += select(ri, &owned_runs, i + 1, None, i, &mut out[len..]);
                        let mut n_owned = len - before;
                        if !ghost_runs.is_empty() {
                            let keys = Some((&ghost_src[..], n));
                            len += select(ri, &ghost_runs, 0, keys, i, &mut out[len..]);
                        }
                        if grouped {
                            // pairs inside one rigid group never interact: drop them here
                            let gi = group[i];
                            if gi != crate::system::NO_GROUP {
                                let mut kept = before;
                                for k in before..len {
                                    let j = out[k] as usize;
                                    let s = if j < n { j } else { ghost_src[j - n] as usize };
                                    if group[s] != gi {
                                        out[kept] = out[k];
                                        kept += 1;
                                    } else if j < n {
                                        n_owned -= 1;
                                    }
                                }
                                len = kept;
                            }
                        }
                        lens.push([(len - before) as u32, n_owned as u32]);
                    }
                }
                // the buffer keeps its length (no refill of zeros at the next build)
                lens.push([len as u32, u32::MAX]);
            },
        );
        self.row_start.clear();
        self.row_start.push(0);
        self.row_ghosts.clear();
        self.nbrs.clear();
        let mut total = 0u32;
        for (lens, out) in &self.pieces[..pieces] {
            // the last entry is the piece's length, the others its rows
            let (rows, end) = lens.split_at(lens.len() - 1);
            for &[len, owned] in rows {
                self.row_ghosts.push(total + owned);
                total += len;
                self.row_start.push(total);
            }
            self.nbrs.extend_from_slice(&out[..end[0][0] as usize]);
        }
    }

    /// Group the cells into blocks and colour them: each block is one slab of cells across
    /// the last axis (y in 2D, z in 3D), one cell (at least `cutoff + skin`) thick, and the
    /// slabs alternate between two colours.
    ///
    /// Why two colours suffice: the particles are stored sorted by cell with the last axis
    /// slowest, and row `i` lists only `j > i` (a particle stored later, so in the same slab or
    /// a later one, and within range, so at most the next slab) or ghosts whose source is
    /// stored later (a ghost across a side face stands level with its source: the same or the
    /// next slab; a ghost across the last axis's low face, of a particle of the top slab, is
    /// reached only from slab 0). So slab `s` writes slabs `s` and `s + 1` only, and slabs of
    /// one parity write disjoint particles and ghosts. Two colours mean two hand-overs to the
    /// threads per pass (instead of the `3^d` of blocks coloured in every axis) and slabs as
    /// evenly shared as their count allows.
    fn make_blocks(&mut self, grid: &CellGrid<D>, _n: usize) {
        let counts = grid.counts();
        let last = D::D - 1;
        let mut per = [1usize; 3];
        let mut nb = [1usize; 3];
        for a in 0..D::D {
            if a == last {
                per[a] = super::cell_grid::CELLS_PER_RANGE;
                nb[a] = (counts[a] / per[a]).max(1);
            } else {
                per[a] = counts[a].max(1);
                nb[a] = 1;
            }
        }
        let block_of = |k: [usize; 3]| -> usize {
            let b = |a: usize| (k[a] / per[a]).min(nb[a] - 1);
            b(0) + nb[0] * (b(1) + nb[1] * b(2))
        };
        let n_blocks = nb[0] * nb[1] * nb[2];
        self.block_runs.clear();
        self.block_start.clear();
        self.block_work.clear();
        let cell_index = |x: usize, y: usize, z: usize| x + counts[0] * (y + counts[1] * z);
        for b in 0..n_blocks {
            let bk = [b % nb[0], (b / nb[0]) % nb[1], b / (nb[0] * nb[1])];
            let span = |a: usize| {
                let lo = bk[a] * per[a];
                let hi = if bk[a] + 1 == nb[a] {
                    counts[a]
                } else {
                    lo + per[a]
                };
                (lo, hi)
            };
            let ((x0, x1), (y0, y1), (z0, z1)) = (span(0), span(1), span(2));
            self.block_start.push(self.block_runs.len() as u32);
            let mut work = 0u32;
            for z in z0..z1 {
                for y in y0..y1 {
                    let lo = self.cell_start[cell_index(x0, y, z)];
                    let hi = self.cell_start[cell_index(x1 - 1, y, z) + 1];
                    if hi > lo {
                        self.block_runs.push([lo, hi]);
                        work += hi - lo;
                    }
                }
            }
            self.block_work.push(work);
            debug_assert_eq!(block_of([x0, y0, z0]), b);
        }
        self.block_start.push(self.block_runs.len() as u32);
        self.colours.clear();
        self.colours.resize(nb[last].min(2), Vec::new());
        for b in 0..n_blocks {
            // one block per slab: the block index is the slab's
            self.colours[b % 2].push(b as u32);
        }
        self.colours.retain(|c| !c.is_empty());
    }
}
