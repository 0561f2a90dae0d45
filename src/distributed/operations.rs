//! Operations of a distributed run and its one loop, [`DistributedSimulation::run`]: how each
//! operation acts (on rank 0 on the gathered state, or on every rank from reductions; the
//! module docs of [`crate::distributed`] say which and why), the crate's reductions
//! ([`DistributedOperation`] for the sampler, the checkpointer and the progress callback),
//! and the loop that steps, gathers when a rank-0 operation is due, and shares rank 0's
//! requests (checkpoints, stop) with every rank.

use super::domain::DistributedSimulation;
use super::gather::Gathered;
use crate::bodies::{BodyState, RigidDim};
use crate::boundary::Boundary;
use crate::error::{Result, invalid};
use crate::forces::VirialEnergy;
use crate::geometry::{Vect, Vector};
use crate::io::{Checkpointer, Outputs, Progress};
use crate::parallel::Threads;
use crate::rheology::RheologySampler;
use crate::simulation::operations::{Entry, Operations, Requests, downcast_mut};
use crate::simulation::{Flow, Handle, Operation, Snapshot, Trigger};
use std::any::Any;

/// An operation that acts on every rank of a [`DistributedSimulation`] from whole-box sums
/// reduced over the ranks, without gathering the state: a sampler of temperatures and
/// stresses, a conservation check. Every rank calls it at the same steps with its own share
/// ([`RankView`]); the collectives ([`DistributedSimulation::thermo`],
/// [`DistributedSimulation::sum_in_rank_order`]) give every rank the same bits, so every
/// rank's copy holds the same state. Call them on every rank alike (not after an early
/// return on one rank only): a rank that skips a collective leaves the others waiting.
///
/// A type that is both an [`Operation`] (its serial behaviour, from a [`Snapshot`]) and a
/// `DistributedOperation` runs in one process and under MPI alike.
///
/// ```ignore
/// use dpd_core::distributed::{DistributedOperation, RankView};
/// impl DistributedOperation<D2> for MomentumLog {
///     fn act_on_ranks(&mut self, v: &RankView<'_, D2>) -> Result<Flow> {
///         self.0.push(v.thermo().momentum);        // the same bits on every rank
///         Ok(Flow::Continue)
///     }
/// }
/// sim.attach_on_ranks("momentum", Trigger::every(10), MomentumLog::default())?;
/// ```
pub trait DistributedOperation<D: RigidDim>: Operation<D> {
    /// At the start of every run, before the first step (the serial [`Operation::start`]).
    fn start_on_ranks(&mut self, _view: &RankView<'_, D>) -> Result<()> {
        Ok(())
    }

    /// Act on the state after a step its trigger names. What it returns counts on rank 0.
    fn act_on_ranks(&mut self, view: &RankView<'_, D>) -> Result<Flow>;
}

/// What a [`DistributedOperation`] sees of a distributed run: the simulation itself (it
/// dereferences to [`DistributedSimulation`]: the clock, this rank's share, the whole-box
/// reductions), with the steps taken and the owned particles under names of their own.
#[derive(Debug)]
pub struct RankView<'a, D: RigidDim> {
    sim: &'a DistributedSimulation<D>,
}

impl<D: RigidDim> std::ops::Deref for RankView<'_, D> {
    type Target = DistributedSimulation<D>;

    fn deref(&self) -> &DistributedSimulation<D> {
        self.sim
    }
}

impl<'a, D: RigidDim> RankView<'a, D> {
    /// Steps taken.
    pub fn step(&self) -> u64 {
        self.sim.step_count()
    }

    /// Storage indices of the particles this rank owns, in storage order.
    pub fn owned(&self) -> Vec<usize> {
        self.sim.owned_indices()
    }

    /// A snapshot of this rank's share: its particles and halo copies, its bodies (with no
    /// states) and its share of the measure. For operations that read only the clock.
    pub fn local_snapshot(&self) -> Snapshot<'a, D> {
        let sim = self.sim;
        Snapshot {
            step: sim.step_count(),
            time: sim.time(),
            dt: sim.dt(),
            particles: sim.local_particles(),
            boundary: sim.boundary(),
            measured: sim.local_measured(),
            bodies: &[],
            body_set: sim.local_bodies(),
            interactions: sim.interactions(),
            thermostat: sim.interactions().kernel().temperature(),
            threads: sim.threads(),
            pool: None,
        }
    }
}

/// A [`DistributedOperation`]'s hooks behind a boxed [`Operation`]: its start (`true`) or
/// its act.
type Hooks<D> = fn(&mut dyn Operation<D>, &RankView<'_, D>, bool) -> Result<Flow>;

/// How an operation of a distributed run acts.
#[derive(Clone, Copy)]
pub(super) enum Mode<D: RigidDim> {
    /// On rank 0, with a snapshot of the whole state gathered there.
    Root,
    /// On every rank, through its [`DistributedOperation`] hooks.
    EveryRank(Hooks<D>),
}

fn on_ranks<D: RigidDim, T: DistributedOperation<D>>(
    op: &mut dyn Operation<D>,
    view: &RankView<'_, D>,
    starting: bool,
) -> Result<Flow> {
    let Some(op) = downcast_mut::<D, T>(op) else {
        let name = std::any::type_name::<T>();
        return Err(invalid(
            "operation",
            name,
            "is not of the type it was attached as",
        ));
    };
    match starting {
        true => op.start_on_ranks(view).map(|()| Flow::Continue),
        false => op.act_on_ranks(view),
    }
}

fn every_rank<D: RigidDim, T: DistributedOperation<D>>() -> Mode<D> {
    Mode::EveryRank(on_ranks::<D, T>)
}

/// How the crate's operations act under MPI: the sampler (without an RDF, whose pairs of
/// bodies and particles cross ranks), the checkpointer and the progress callback on every
/// rank, everything else on rank 0.
fn mode_of<D: RigidDim>(op: &dyn Operation<D>) -> Mode<D> {
    let any = op as &dyn Any;
    if let Some(s) = any.downcast_ref::<RheologySampler<D>>() {
        if s.rdf.is_none() {
            return every_rank::<D, RheologySampler<D>>();
        }
        return Mode::Root;
    }
    if any.is::<Checkpointer>() {
        return every_rank::<D, Checkpointer>();
    }
    if any.is::<Progress>() {
        return every_rank::<D, Progress>();
    }
    Mode::Root
}

impl<D: RigidDim> DistributedOperation<D> for Checkpointer {
    fn act_on_ranks(&mut self, _view: &RankView<'_, D>) -> Result<Flow> {
        Ok(Flow::Checkpoint(self.path().to_path_buf()))
    }
}

impl<D: RigidDim> DistributedOperation<D> for Progress {
    fn act_on_ranks(&mut self, view: &RankView<'_, D>) -> Result<Flow> {
        Operation::<D>::act(self, &view.local_snapshot())
    }
}

impl<D: RigidDim> DistributedOperation<D> for RheologySampler<D> {
    /// One sample from reductions: the whole-box kBT, pressure tensor and pressure
    /// ([`DistributedSimulation::thermo`]), and in one more sum over the ranks the groups'
    /// temperatures (`sum_S m |u - U|^2 / (d (N_S - M_S / M))`, `U` the whole box's drift,
    /// expanded so that one reduction serves), the velocity profile's slab sums (positions as
    /// stored, as the serial sampler bins them) and the bodies' kinetic energies.
    fn act_on_ranks(&mut self, view: &RankView<'_, D>) -> Result<Flow> {
        let t = view.thermo();
        let d = D::D;
        let p = view.local_particles();
        let boundary = view.boundary();
        let owned = view.owned();
        let n_bins = self.profile.as_ref().map_or(0, |p| p.centres().len());
        // [M, sum m u (d)], per group [sum m |u|^2, sum m u (d), n, m], the slabs' sums and
        // counts, the bodies' [sum M |V - u|^2, sum w . I w, count]
        let groups = self.groups.len();
        let mut local = vec![0.0; 1 + d + groups * (3 + d) + 2 * n_bins + 3];
        let slabs = 1 + d + groups * (3 + d);
        for &k in &owned {
            let m = p.masses()[k];
            let u = p.velocities()[k] - boundary.streaming_velocity(p.positions()[k]);
            local[0] += m;
            for a in 0..d {
                local[1 + a] += m * u.get(a);
            }
            let species = p.species()[k];
            for (g, group) in self.groups.iter().enumerate() {
                if group.species.contains(&species) {
                    let at = 1 + d + g * (3 + d);
                    local[at] += m * u.length_squared();
                    for a in 0..d {
                        local[at + 1 + a] += m * u.get(a);
                    }
                    local[at + 1 + d] += 1.0;
                    local[at + 2 + d] += m;
                }
            }
            if let Some(profile) = &self.profile {
                let b = profile.slab(p.positions()[k].get(1));
                local[slabs + b] += p.velocities()[k].get(0);
                local[slabs + n_bins + b] += 1.0;
            }
        }
        let mut states: Vec<BodyState<D>> = Vec::new();
        view.local_bodies().states(boundary, &mut states);
        let at = slabs + 2 * n_bins;
        for s in &states {
            local[at] += s.twice_translational;
            local[at + 1] += s.twice_rotational;
            local[at + 2] += 1.0;
        }
        let all = view.sum_in_rank_order(&local);
        // the collectives are done: what follows is the same on every rank
        self.kbt.push(t.kbt);
        let mass = all[0];
        let mean = Vect::<D>::from_fn(|a| if mass > 0.0 { all[1 + a] / mass } else { 0.0 });
        for (g, group) in self.groups.iter_mut().enumerate() {
            let at = 1 + d + g * (3 + d);
            let b = Vect::<D>::from_fn(|a| all[at + 1 + a]);
            let (n, m) = (all[at + 1 + d], all[at + 2 + d]);
            let twice_ke = all[at] - 2.0 * mean.dot(b) + mean.length_squared() * m;
            let share = if mass > 0.0 { n - m / mass } else { 0.0 };
            group.kbt.push(if n > 0.0 && share > 0.0 {
                twice_ke / (d as f64 * share)
            } else {
                0.0
            });
        }
        for (series, row) in self.tensor.iter_mut().zip(&t.pressure_tensor).take(d) {
            for (s, &x) in series.iter_mut().zip(row).take(d) {
                s.push(x);
            }
        }
        self.pressure.push(t.pressure);
        if let Some(profile) = self.profile.as_mut() {
            profile.sample_sums(&all[slabs..slabs + n_bins], &all[slabs + n_bins..at])?;
        }
        let n_bodies = all[at + 2];
        if n_bodies > 0.0 {
            let n_rot = if d == 2 { 1.0 } else { 3.0 };
            self.body_kbt.0.push(all[at] / (d as f64 * n_bodies));
            self.body_kbt.1.push(all[at + 1] / (n_rot * n_bodies));
        }
        Ok(Flow::Continue)
    }
}

/// FNV-1a of `bytes`, folded to 32 bits (exact in an `f64`): the operations' fingerprint the
/// ranks compare.
fn fingerprint(bytes: &[u8]) -> f64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    ((h >> 32) ^ (h & 0xffff_ffff)) as f64
}

impl<D: RigidDim> DistributedSimulation<D> {
    /// How `e` acts: on every rank when attached by [`Self::attach_on_ranks`], else as its
    /// type says ([`mode_of`]).
    fn mode(&self, e: &Entry<D>) -> Mode<D> {
        let attached = self.modes.iter().find(|(id, _)| *id == e.id);
        attached.map_or_else(|| mode_of(&*e.op), |(_, m)| *m)
    }

    /// Add `op` with its own trigger ([`Operation::trigger`]) under a name made from its kind,
    /// after the operations already there. It acts on rank 0 on the gathered state, or on
    /// every rank for the crate's sampler, checkpointer and progress callback (module docs of
    /// [`crate::distributed`]).
    pub fn add<T: Operation<D>>(&mut self, op: T) -> Handle<T> {
        self.ops.add(op)
    }

    /// Add `op` under `name` with `trigger`, acting as [`Self::add`] says. A saved state of
    /// that name waiting from a restart is loaded into it; a name already taken, or a saved
    /// state of another kind, is an error.
    pub fn attach<T: Operation<D>>(
        &mut self,
        name: &str,
        trigger: Trigger,
        op: T,
    ) -> Result<Handle<T>> {
        self.ops.insert(name.to_string(), trigger, op)
    }

    /// Add `op` under `name` with `trigger`, acting on every rank through its
    /// [`DistributedOperation`] hooks (a saved state of that name is loaded as by
    /// [`Self::attach`]).
    pub fn attach_on_ranks<T: DistributedOperation<D>>(
        &mut self,
        name: &str,
        trigger: Trigger,
        op: T,
    ) -> Result<Handle<T>> {
        let h = self.ops.insert(name.to_string(), trigger, op)?;
        self.modes.push((h.id, every_rank::<D, T>()));
        Ok(h)
    }

    /// The operation `handle` names. An operation that acts on rank 0 holds its results
    /// there only.
    pub fn operation<T: Operation<D>>(&self, handle: &Handle<T>) -> Result<&T> {
        self.ops.get(handle)
    }

    /// The operation `handle` names, mutably.
    pub fn operation_mut<T: Operation<D>>(&mut self, handle: &Handle<T>) -> Result<&mut T> {
        self.ops.get_mut(handle)
    }

    /// The operation of type `T` named `name` (one a restart re-attached).
    pub fn find<T: Operation<D>>(&self, name: &str) -> Option<&T> {
        self.ops.find(name)
    }

    /// A handle to the operation of type `T` named `name`.
    pub fn handle<T: Operation<D>>(&self, name: &str) -> Option<Handle<T>> {
        self.ops.handle(name)
    }

    /// Remove the operation `handle` names and hand it back.
    pub fn remove<T: Operation<D>>(&mut self, handle: Handle<T>) -> Result<T> {
        self.ops.remove(handle)
    }

    /// The names and kinds of the operations, in the order they act.
    pub fn operation_names(&self) -> Vec<(String, &'static str)> {
        self.ops.names()
    }

    /// Attach the writers of `outputs` as [`Outputs::attach`] attaches them to a serial run
    /// (the trajectory, `thermo-log`, `checkpoint`): the trajectory and the log act on rank 0
    /// on the gathered state, the checkpointer on every rank.
    pub fn attach_outputs(&mut self, outputs: &Outputs) -> Result<()> {
        outputs.attach_to(&mut self.ops)
    }

    /// [`Self::attach_outputs`] and, with a restart file, [`Self::continue_from`] it: what
    /// [`Outputs::prepare`] does for a serial run, so that a program builds its run and its
    /// operations alike in one process and under MPI and continues either's checkpoints.
    /// Collective.
    pub fn prepare(&mut self, outputs: &Outputs) -> Result<()> {
        self.attach_outputs(outputs)?;
        if let Some(r) = &outputs.restart {
            self.continue_from(r)?;
        }
        Ok(())
    }

    /// One step, and the operations due after it (collective).
    pub fn step(&mut self) -> Result<()> {
        self.run(1)
    }

    /// One step that also measures the virial and energy, and the operations due after it;
    /// returns the whole box's measure ([`Self::measured`]; collective).
    pub fn step_measured(&mut self) -> Result<VirialEnergy> {
        let end = self.step + 1;
        self.run_to(end, true)?;
        Ok(self.measured())
    }

    /// Run `steps` steps, carrying out every operation at the steps its trigger names (those
    /// at the end of a run after the last one): the one loop of a distributed run, as
    /// [`crate::simulation::Simulation::run`] is of a serial one. An operation may end the run
    /// early ([`Flow::Stop`]); every operation's files are flushed either way. Collective.
    pub fn run(&mut self, steps: u64) -> Result<()> {
        let end = self.step.saturating_add(steps);
        self.run_to(end, false)
    }

    /// Run until the step count reaches `step` (nothing when it has; collective).
    pub fn run_until(&mut self, step: u64) -> Result<()> {
        self.run_to(step, false)
    }

    fn run_to(&mut self, end: u64, measure_all: bool) -> Result<()> {
        if self.step >= end {
            return Ok(());
        }
        self.check_same_operations()?;
        let all: Vec<usize> = (0..self.ops.entries.len()).collect();
        if !all.is_empty() {
            self.operate(&all, true)?;
        }
        let result = self.steps_to(end, measure_all);
        let flushed = self.flush_operations();
        result.and(flushed)
    }

    fn steps_to(&mut self, end: u64, measure_all: bool) -> Result<()> {
        while self.step < end {
            let next = self.step + 1;
            let last = next == end;
            let (any, measure) = self.ops.due(next, last);
            self.advance(measure || measure_all)?;
            if !any {
                continue;
            }
            let entries = &self.ops.entries;
            let due: Vec<usize> = (0..entries.len())
                .filter(|&k| entries[k].trigger.acts(next, last))
                .collect();
            let asked = self.operate(&due, false)?;
            for path in &asked.checkpoints {
                self.checkpoint(path)?;
            }
            if asked.stop {
                break;
            }
        }
        Ok(())
    }

    /// Fail on every rank unless every rank holds the same operations (names, kinds,
    /// triggers): they decide together when to gather and when to checkpoint.
    fn check_same_operations(&self) -> Result<()> {
        let listed: Vec<(&str, &str, &Trigger)> = self
            .ops
            .entries
            .iter()
            .map(|e| (e.name.as_str(), e.op.kind(), &e.trigger))
            .collect();
        let mine = [
            listed.len() as f64,
            fingerprint(&crate::io::encode(&listed)?),
        ];
        let all = self.comm.all_gather(&mine);
        if all.chunks(2).any(|c| c != mine) {
            return Err(invalid(
                "operations",
                format!("{} on rank {}", listed.len(), self.rank()),
                "every rank must attach the same operations (names, kinds, triggers)",
            ));
        }
        Ok(())
    }

    /// The operations `due` (indices) start (`starting`: a run begins) or act after a step:
    /// on rank 0 with a snapshot of the state gathered there when one of them acts there,
    /// and on every rank through their hooks. A failure on any rank is every rank's once all
    /// acted; what rank 0's asked of the loop is sent to every rank (collective).
    fn operate(&mut self, due: &[usize], starting: bool) -> Result<Requests> {
        let mut ops = std::mem::take(&mut self.ops);
        let outcome = self.operate_on(&mut ops, due, starting);
        self.ops = ops;
        let asked = self.comm.agree(outcome)?;
        // rank 0's word, so that every rank checkpoints and stops alike
        let word = self
            .comm
            .broadcast_from_root(|| crate::io::encode(&asked))?;
        crate::io::decode(&word, "the operations' requests")
    }

    fn operate_on(
        &self,
        ops: &mut Operations<D>,
        due: &[usize],
        starting: bool,
    ) -> Result<Requests> {
        let root_due = due
            .iter()
            .any(|&k| matches!(self.mode(&ops.entries[k]), Mode::Root));
        let gathered = if root_due {
            let measured = self.measured(); // collective, as the gather is
            self.gather_state()?.map(|g| (g, measured))
        } else {
            None
        };
        let mut states = Vec::new();
        if let Some((g, _)) = &gathered {
            g.bodies.states(&self.boundary, &mut states);
        }
        let view = RankView { sim: self };
        let mut asked = Requests::default();
        let mut outcome = Ok(());
        for &k in due {
            let e = &mut ops.entries[k];
            let flow = match (self.mode(e), &gathered) {
                (Mode::EveryRank(hooks), _) => hooks(&mut *e.op, &view, starting),
                (Mode::Root, Some((g, m))) => {
                    let snapshot = self.snapshot_of(g, m, &states);
                    match starting {
                        true => e.op.start(&snapshot).map(|()| Flow::Continue),
                        false => e.op.act(&snapshot),
                    }
                }
                (Mode::Root, None) => Ok(Flow::Continue),
            };
            // every operation still runs after a failure: the others' collectives must match
            match flow {
                Ok(f) => asked.add(f),
                Err(e) if outcome.is_ok() => outcome = Err(e),
                Err(_) => {}
            }
        }
        outcome.map(|()| asked)
    }

    /// The snapshot rank 0's operations see of the gathered state.
    fn snapshot_of<'a>(
        &'a self,
        g: &'a Gathered<D>,
        measured: &'a VirialEnergy,
        states: &'a [BodyState<D>],
    ) -> Snapshot<'a, D> {
        Snapshot {
            step: self.step,
            time: self.time(),
            dt: self.dt(),
            particles: &g.particles,
            boundary: &self.boundary,
            measured,
            bodies: states,
            body_set: &*g.bodies,
            interactions: &g.interactions,
            thermostat: self.interactions.kernel().temperature(),
            threads: Threads::serial(),
            pool: None,
        }
    }

    /// Hand every operation's buffered output to the operating system: rank 0's operations
    /// and every rank's own.
    pub(super) fn flush_operations(&mut self) -> Result<()> {
        let root = self.rank() == 0;
        let mut outcome = Ok(());
        let modes: Vec<Mode<D>> = self.ops.entries.iter().map(|e| self.mode(e)).collect();
        for (e, mode) in self.ops.entries.iter_mut().zip(modes) {
            if root || matches!(mode, Mode::EveryRank(_)) {
                let flushed = e.op.flush();
                if outcome.is_ok() {
                    outcome = flushed;
                }
            }
        }
        self.comm.agree(outcome)
    }
}
