//! Operations: what a simulation does besides stepping, on the steps their triggers name, as
//! HOOMD-blue's operations do. Writers (GSD, XYZ, thermo log), samplers (thermo, rheology,
//! radial distribution, diffusion, leak check), the checkpointer and the progress line are all
//! [`Operation`]s held by the simulation; [`super::Simulation::run`] is the only loop, and a
//! checkpoint saves the state of every operation that has one, by name, so that a restart
//! continues each where it stood.

use super::Snapshot;
use crate::error::{DpdError, Result, invalid};
use crate::geometry::Dim;
use std::any::Any;
use std::marker::PhantomData;
use std::path::PathBuf;

/// When an operation acts: every `period` steps (at the steps equal to `phase` modulo it) after
/// step `after`, at the listed steps, and at the end of every [`super::Simulation::run`].
///
/// ```
/// use dpd_core::simulation::Trigger;
/// let sampler = Trigger::every(10).after(2000);
/// assert!(!sampler.due(2000) && sampler.due(2010) && !sampler.due(2015));
/// assert!(Trigger::at(&[5, 7]).due(7));
/// ```
#[derive(Clone, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Trigger {
    /// Act at the steps that are `phase` modulo this (0: never periodically).
    pub period: u64,
    /// The remainder of the periodic steps (0: the multiples of `period`).
    #[serde(default)]
    pub phase: u64,
    /// Act periodically only at steps after this one (the end of an equilibration).
    pub after: u64,
    /// Act at these steps too.
    pub at: Vec<u64>,
    /// Act at the last step of every run.
    pub at_end: bool,
}

impl Trigger {
    /// Every `period` steps (a period of 0 is read as 1).
    pub fn every(period: u64) -> Self {
        Self {
            period: period.max(1),
            ..Self::default()
        }
    }

    /// At the given steps only.
    pub fn at(steps: &[u64]) -> Self {
        Self {
            at: steps.to_vec(),
            ..Self::default()
        }
    }

    /// At the last step of every run only.
    pub fn at_end() -> Self {
        Self {
            at_end: true,
            ..Self::default()
        }
    }

    /// This trigger, periodic only after step `step`.
    pub fn after(self, step: u64) -> Self {
        Self {
            after: step,
            ..self
        }
    }

    /// This trigger, and at the last step of every run.
    pub fn and_at_end(self) -> Self {
        Self {
            at_end: true,
            ..self
        }
    }

    /// Whether the trigger names step `step` (its periodic steps and its list; the end of a
    /// run is the loop's to know).
    pub fn due(&self, step: u64) -> bool {
        (self.period > 0 && step > self.after && step % self.period == self.phase % self.period)
            || self.at.contains(&step)
    }

    /// Whether it acts after step `step` of a run (`last`: the run's last step).
    pub(crate) fn acts(&self, step: u64, last: bool) -> bool {
        self.due(step) || (last && self.at_end)
    }
}

/// What an operation asks of the loop after it acted.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Flow {
    /// Go on.
    Continue,
    /// Write a checkpoint of the whole simulation, every operation's state included, to this
    /// file (after every operation of this step acted and every file was flushed).
    Checkpoint(PathBuf),
    /// End the run after this step (the simulation stays usable at a step boundary).
    Stop,
}

/// What the operations of one step asked of the loop: the checkpoints to write (each file
/// once, in the order first asked) and whether to stop.
#[derive(Debug, Default, serde::Serialize, serde::Deserialize)]
pub(crate) struct Requests {
    pub(crate) checkpoints: Vec<PathBuf>,
    pub(crate) stop: bool,
}

impl Requests {
    pub(crate) fn add(&mut self, flow: Flow) {
        match flow {
            Flow::Continue => {}
            Flow::Checkpoint(path) if self.checkpoints.contains(&path) => {}
            Flow::Checkpoint(path) => self.checkpoints.push(path),
            Flow::Stop => self.stop = true,
        }
    }
}

/// Something a simulation does at the steps its trigger names.
///
/// An operation sees the state through a [`Snapshot`] (it cannot change the run). One whose
/// state matters for a restart saves it ([`Operation::save`]); a checkpoint holds it under the
/// operation's name, and a restart gives it back ([`Operation::load`]). The crate's own
/// operations are rebuilt from a checkpoint by their [`Operation::kind`]
/// ([`super::Simulation::restore`]); one written elsewhere is attached again by its program
/// and takes its state from the checkpoint by name.
///
/// ```
/// use dpd_core::prelude::*;
/// use dpd_core::simulation::{Flow, Operation, Snapshot, Trigger};
///
/// /// The largest speed seen.
/// #[derive(Debug, Default)]
/// struct FastestSpeed(f64);
///
/// impl<D: Dim> Operation<D> for FastestSpeed {
///     fn trigger(&self) -> Trigger { Trigger::every(10) }
///     fn needs_virial(&self) -> bool { false }
///     fn act(&mut self, s: &Snapshot<'_, D>) -> Result<Flow> {
///         for v in s.particles.velocities() {
///             self.0 = self.0.max(v.length_squared().sqrt());
///         }
///         Ok(Flow::Continue)
///     }
/// }
///
/// let boundary = Periodic::<D2>::cube(6.0)?;
/// let particles = Particles::random_fluid(&boundary, 144, 1.0, 1.0, 4)?;
/// let mut sim = SimulationBuilder::new(boundary, particles, PaperDpd::paper(1.0)?).build()?;
/// let fastest = sim.add(FastestSpeed::default());
/// sim.run(100)?;
/// assert!(sim.operation(&fastest)?.0 > 1.0);
/// # Ok::<(), dpd_core::DpdError>(())
/// ```
pub trait Operation<D: Dim>: Any + Send {
    /// When it acts, if added without a trigger of its own ([`super::Simulation::add`]).
    fn trigger(&self) -> Trigger;

    /// What it is, for checkpoints: the crate rebuilds its own kinds from their saved state.
    /// The default, `"custom"`, marks an operation only its program can attach again.
    fn kind(&self) -> &'static str {
        "custom"
    }

    /// Whether the steps it acts on must measure the virial and energy (default: yes). A
    /// writer of positions alone says no, and its steps skip that work.
    fn needs_virial(&self) -> bool {
        true
    }

    /// At the start of every run, before the first step (open files, size tables).
    fn start(&mut self, _snapshot: &Snapshot<'_, D>) -> Result<()> {
        Ok(())
    }

    /// Act on the state after a step its trigger names.
    fn act(&mut self, snapshot: &Snapshot<'_, D>) -> Result<Flow>;

    /// Hand buffered output to the operating system (before every checkpoint and at the end
    /// of every run).
    fn flush(&mut self) -> Result<()> {
        Ok(())
    }

    /// Its state for a checkpoint ([`crate::io::encode`]), `None` (the default) when it has
    /// none worth keeping.
    fn save(&self) -> Result<Option<Vec<u8>>> {
        Ok(None)
    }

    /// Take the state [`Self::save`] wrote, of a checkpoint written at step `step` (a writer
    /// continues its file after that step; the crate's writers keep their own path, the one
    /// the program gave them).
    fn load(&mut self, _bytes: &[u8], _step: u64) -> Result<()> {
        Ok(())
    }
}

/// A typed reference to an operation a simulation holds ([`super::Simulation::add`]).
#[derive(Debug)]
pub struct Handle<T> {
    pub(crate) id: u64,
    pub(crate) name: String,
    pub(crate) kind: PhantomData<fn() -> T>,
}

impl<T> Clone for Handle<T> {
    fn clone(&self) -> Self {
        Self {
            id: self.id,
            name: self.name.clone(),
            kind: PhantomData,
        }
    }
}

impl<T> Handle<T> {
    /// The operation's name in the simulation (and in its checkpoints).
    pub fn name(&self) -> &str {
        &self.name
    }
}

/// An operation's saved state, by name (what a checkpoint's `operations` section holds).
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct SavedOperation {
    /// Its name in the simulation.
    pub name: String,
    /// Its [`Operation::kind`].
    pub kind: String,
    /// Its trigger.
    pub trigger: Trigger,
    /// Its state ([`Operation::save`]).
    pub state: Vec<u8>,
}

pub(crate) struct Entry<D: Dim> {
    pub(crate) id: u64,
    pub(crate) name: String,
    pub(crate) trigger: Trigger,
    pub(crate) op: Box<dyn Operation<D>>,
}

impl<D: Dim> std::fmt::Debug for Entry<D> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Operation")
            .field("name", &self.name)
            .field("kind", &self.op.kind())
            .field("trigger", &self.trigger)
            .finish()
    }
}

/// The operations of a simulation, in the order they act, and the saved states of operations
/// a restart found but no one has attached yet.
#[derive(Debug)]
pub(crate) struct Operations<D: Dim> {
    pub(crate) entries: Vec<Entry<D>>,
    next_id: u64,
    /// Saved states waiting for an operation of their name ([`super::Simulation::attach`]).
    pub(crate) pending: Vec<SavedOperation>,
    /// The step of the checkpoint `pending` came from.
    pub(crate) pending_step: u64,
}

impl<D: Dim> Default for Operations<D> {
    fn default() -> Self {
        Self {
            entries: Vec::new(),
            next_id: 1,
            pending: Vec::new(),
            pending_step: 0,
        }
    }
}

impl<D: Dim> Operations<D> {
    /// A name not taken yet: `base`, or `base#2`, `base#3`, ...
    pub(crate) fn free_name(&self, base: &str) -> String {
        let taken = |n: &str| self.entries.iter().any(|e| e.name == n);
        if !taken(base) {
            return base.to_string();
        }
        (2..)
            .map(|k| format!("{base}#{k}"))
            .find(|n| !taken(n))
            .unwrap_or_default()
    }

    /// Add `op` under the free name `name` with `trigger` (no saved state is looked for).
    pub(crate) fn push<T: Operation<D>>(
        &mut self,
        name: String,
        trigger: Trigger,
        op: T,
    ) -> Handle<T> {
        let id = self.next_id;
        self.next_id += 1;
        self.entries.push(Entry {
            id,
            name: name.clone(),
            trigger,
            op: Box::new(op),
        });
        Handle {
            id,
            name,
            kind: PhantomData,
        }
    }

    /// [`Self::push`] of an operation already behind a box (one a registry rebuilt).
    pub(crate) fn push_boxed(&mut self, name: String, trigger: Trigger, op: Box<dyn Operation<D>>) {
        let id = self.next_id;
        self.next_id += 1;
        self.entries.push(Entry {
            id,
            name,
            trigger,
            op,
        });
    }

    /// Add `op` under `name` (which must be free) with `trigger`; a saved state of that name
    /// waiting from a restart is loaded into it.
    pub(crate) fn insert<T: Operation<D>>(
        &mut self,
        name: String,
        trigger: Trigger,
        mut op: T,
    ) -> Result<Handle<T>> {
        if self.entries.iter().any(|e| e.name == name) {
            return Err(invalid(
                "operation",
                format!("`{name}`"),
                "the simulation has an operation of this name already",
            ));
        }
        if let Some(k) = self.pending.iter().position(|s| s.name == name) {
            let saved = self.pending.remove(k);
            if saved.kind != op.kind() {
                return Err(DpdError::Incompatible {
                    path: format!("operation `{name}`"),
                    what: "the kind of the operation saved under this name".into(),
                    expected: op.kind().into(),
                    found: saved.kind,
                });
            }
            op.load(&saved.state, self.pending_step)?;
        }
        Ok(self.push(name, trigger, op))
    }

    pub(crate) fn position(&self, id: u64) -> Option<usize> {
        self.entries.iter().position(|e| e.id == id)
    }

    /// Add `op` with its own trigger under a name made from its kind ([`Self::free_name`]).
    pub(crate) fn add<T: Operation<D>>(&mut self, op: T) -> Handle<T> {
        let name = self.free_name(op.kind());
        let trigger = op.trigger();
        self.push(name, trigger, op)
    }

    /// The operation `handle` names.
    pub(crate) fn get<T: Operation<D>>(&self, handle: &Handle<T>) -> Result<&T> {
        self.position(handle.id)
            .and_then(|k| downcast::<D, T>(&*self.entries[k].op))
            .ok_or_else(|| missing(handle.name()))
    }

    /// The operation `handle` names, mutably.
    pub(crate) fn get_mut<T: Operation<D>>(&mut self, handle: &Handle<T>) -> Result<&mut T> {
        let k = self.position(handle.id);
        k.and_then(|k| downcast_mut::<D, T>(&mut *self.entries[k].op))
            .ok_or_else(|| missing(handle.name()))
    }

    /// The operation of type `T` named `name`.
    pub(crate) fn find<T: Operation<D>>(&self, name: &str) -> Option<&T> {
        let e = self.entries.iter().find(|e| e.name == name)?;
        downcast::<D, T>(&*e.op)
    }

    /// A handle to the operation of type `T` named `name`.
    pub(crate) fn handle<T: Operation<D>>(&self, name: &str) -> Option<Handle<T>> {
        let e = self.entries.iter().find(|e| e.name == name)?;
        downcast::<D, T>(&*e.op)?;
        Some(Handle {
            id: e.id,
            name: e.name.clone(),
            kind: PhantomData,
        })
    }

    /// Remove the operation `handle` names and hand it back.
    pub(crate) fn remove<T: Operation<D>>(&mut self, handle: Handle<T>) -> Result<T> {
        let k = self
            .position(handle.id)
            .ok_or_else(|| missing(handle.name()))?;
        let any: Box<dyn Any> = self.entries.remove(k).op;
        any.downcast::<T>()
            .map(|b| *b)
            .map_err(|_| missing(handle.name()))
    }

    /// The names and kinds of the operations, in the order they act.
    pub(crate) fn names(&self) -> Vec<(String, &'static str)> {
        let named = self.entries.iter().map(|e| (e.name.clone(), e.op.kind()));
        named.collect()
    }

    /// Whether some operation acts at `step` (`last`: the run's last step), and whether one
    /// of those needs the virial measured.
    pub(crate) fn due(&self, step: u64, last: bool) -> (bool, bool) {
        let mut any = false;
        let mut measure = false;
        for e in &self.entries {
            if e.trigger.acts(step, last) {
                any = true;
                measure |= e.op.needs_virial();
            }
        }
        (any, measure)
    }

    /// Every operation's state, in order.
    pub(crate) fn saved(&self) -> Result<Vec<SavedOperation>> {
        let mut out = Vec::new();
        for e in &self.entries {
            if let Some(state) = e.op.save()? {
                out.push(SavedOperation {
                    name: e.name.clone(),
                    kind: e.op.kind().into(),
                    trigger: e.trigger.clone(),
                    state,
                });
            }
        }
        // states restored but never attached stay in the file, so a program that attaches
        // them later still finds them
        out.extend(self.pending.iter().cloned());
        Ok(out)
    }

    /// Refuse the saved states of a checkpoint (`c`) whose operation of the same name here is
    /// of another kind (before a restart changes anything).
    pub(crate) fn check_saved(
        &self,
        saved: &[SavedOperation],
        c: &crate::io::Checkpoint,
    ) -> Result<()> {
        for s in saved {
            if let Some(e) = self.entries.iter().find(|e| e.name == s.name)
                && e.op.kind() != s.kind
            {
                return Err(c.incompatible(
                    &format!("operation `{}`", s.name),
                    e.op.kind().into(),
                    s.kind.clone(),
                ));
            }
        }
        Ok(())
    }

    /// Give each operation its saved state (of a checkpoint `c` written at step `step`) by
    /// name, with its saved trigger; states no operation here has wait for one attached
    /// later.
    pub(crate) fn load_saved(
        &mut self,
        saved: Vec<SavedOperation>,
        step: u64,
        c: &crate::io::Checkpoint,
    ) -> Result<()> {
        self.pending.clear();
        self.pending_step = step;
        for s in saved {
            match self.entries.iter_mut().find(|e| e.name == s.name) {
                Some(e) => {
                    e.trigger = s.trigger;
                    e.op.load(&s.state, step).map_err(|e| c.located(e))?;
                }
                None => self.pending.push(s),
            }
        }
        Ok(())
    }

    /// Rebuild by `registry` the operations saved in `c` (a checkpoint of step `step`), after
    /// those here; the states of kinds it does not know wait for [`Self::insert`].
    pub(crate) fn restore(
        &mut self,
        c: &crate::io::Checkpoint,
        registry: super::OperationRegistry<D>,
        step: u64,
    ) -> Result<()> {
        let saved: Vec<SavedOperation> = c.get("operations")?;
        self.pending_step = step;
        for s in saved {
            match registry(&s.kind, &s.state, step) {
                Some(op) => self.push_boxed(s.name, s.trigger, op.map_err(|e| c.located(e))?),
                None => self.pending.push(s),
            }
        }
        Ok(())
    }

    pub(crate) fn flush(&mut self) -> Result<()> {
        for e in &mut self.entries {
            e.op.flush()?;
        }
        Ok(())
    }
}

fn missing(name: &str) -> DpdError {
    invalid(
        "operation",
        format!("`{name}`"),
        "the simulation holds no operation of this name and type",
    )
}

/// Downcast an operation to its type.
pub(crate) fn downcast<D: Dim, T: Operation<D>>(op: &dyn Operation<D>) -> Option<&T> {
    (op as &dyn Any).downcast_ref::<T>()
}

/// Downcast an operation to its type, mutably.
pub(crate) fn downcast_mut<D: Dim, T: Operation<D>>(op: &mut dyn Operation<D>) -> Option<&mut T> {
    (op as &mut dyn Any).downcast_mut::<T>()
}
