//! What every file writer shares: [`Writer`] holds a plan (path, interval, names: what a
//! checkpoint holds of it) and the open file, opens the file when the run starts (afresh, or,
//! in a run restarted from a checkpoint, continued after the checkpoint's step: what was
//! written after it is dropped) and is an [`Operation`] that writes a record every `interval`
//! steps. A [`Format`] is the rest: how its file is opened, continued, written and flushed.
//! The crate's formats are GSD ([`super::GsdTrajectory`]), extended XYZ
//! ([`super::XyzWriter`]) and the thermo log ([`super::ThermoLog`]).

use super::{At, decode, encode};
use crate::error::{DpdError, Result};
use crate::geometry::Dim;
use crate::simulation::{Flow, Operation, Snapshot, Trigger};
use std::fs::{File, OpenOptions};
use std::io::{Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

/// What a [`Writer`] is without its open file: what a checkpoint holds of it.
pub trait WriterPlan:
    Clone + std::fmt::Debug + Send + serde::Serialize + serde::de::DeserializeOwned
{
    /// Steps between two records.
    fn interval(&self) -> u64;
    /// Keep what of `own` is the program's rather than the run's: its file (and how it is
    /// written). A program that continues a run ([`crate::simulation::Simulation::continue_from`])
    /// takes the saved plan into the writer it attached, which keeps the path the program gave.
    fn keep_own(&mut self, own: &Self);
}

/// A file format of a [`Writer`]: its open file, and what its plan is.
pub trait Format: Sized + Send + 'static {
    /// The operation's kind ([`Operation::kind`]), by which a restore rebuilds it.
    const KIND: &'static str;
    /// What the writer is without its open file.
    type Plan: WriterPlan;
    /// Check a plan read back from a checkpoint (the checks its constructor makes).
    fn check(_plan: &Self::Plan) -> Result<()> {
        Ok(())
    }
    /// Hand what was written to the disk.
    fn flush(&mut self) -> Result<()>;
}

/// How a [`Format`] writes the states of a simulation of dimension `D`.
pub trait Writes<D: Dim>: Format {
    /// Whether a record needs the step's measured virial.
    fn needs_virial(_plan: &Self::Plan) -> bool {
        true
    }
    /// Open the file of `plan`: afresh, or continued after step `after` (a missing file is
    /// created). `s` is the state at the start of the run (`None` when opened before one).
    fn open(plan: &mut Self::Plan, after: Option<u64>, s: Option<&Snapshot<'_, D>>)
    -> Result<Self>;
    /// Write the record of `s`.
    fn write(&mut self, plan: &Self::Plan, s: &Snapshot<'_, D>) -> Result<()>;
}

/// A file writer as an operation (module docs): the plan of format `F`, its open file once
/// the run started (or [`Writer`]'s `create` and `resume` constructors opened it), and the
/// step after which a restarted run continues the file.
#[derive(Debug)]
pub struct Writer<F: Format> {
    pub(crate) plan: F::Plan,
    pub(crate) file: Option<F>,
    /// Continue the file after this step when it is opened.
    resume_at: Option<u64>,
}

impl<F: Format> Writer<F> {
    /// A writer of `plan`, its file opened when the run starts.
    pub(crate) fn planned(plan: F::Plan) -> Self {
        Self {
            plan,
            file: None,
            resume_at: None,
        }
    }

    /// Open the file now: afresh, or continued after step `after`.
    pub(crate) fn opened<D: Dim>(mut self, after: Option<u64>) -> Result<Self>
    where
        F: Writes<D>,
    {
        self.resume_at = after;
        self.open::<D>(None)?;
        Ok(self)
    }

    /// Open the file if it is not open (see [`Writes::open`]).
    pub(crate) fn open<D: Dim>(&mut self, s: Option<&Snapshot<'_, D>>) -> Result<()>
    where
        F: Writes<D>,
    {
        if self.file.is_none() {
            let after = self.resume_at.take();
            self.file = Some(F::open(&mut self.plan, after, s)?);
        }
        Ok(())
    }

    /// Write the record of `s` (opening the file first if it is not open).
    pub fn write<D: Dim>(&mut self, s: &Snapshot<'_, D>) -> Result<()>
    where
        F: Writes<D>,
    {
        self.open(Some(s))?;
        match self.file.as_mut() {
            Some(f) => f.write(&self.plan, s),
            None => Ok(()),
        }
    }

    /// Hand what was written so far to the disk.
    pub fn flush(&mut self) -> Result<()> {
        self.file.as_mut().map_or(Ok(()), F::flush)
    }

    /// Rebuild from a checkpoint's state, to continue its file after step `step`.
    pub(crate) fn from_saved(bytes: &[u8], step: u64) -> Result<Self> {
        let plan: F::Plan = decode(bytes, F::KIND)?;
        F::check(&plan)?;
        Ok(Self {
            resume_at: Some(step),
            ..Self::planned(plan)
        })
    }
}

impl<D: Dim, F: Writes<D>> Operation<D> for Writer<F> {
    fn trigger(&self) -> Trigger {
        Trigger::every(self.plan.interval())
    }

    fn kind(&self) -> &'static str {
        F::KIND
    }

    fn needs_virial(&self) -> bool {
        F::needs_virial(&self.plan)
    }

    fn start(&mut self, s: &Snapshot<'_, D>) -> Result<()> {
        self.open(Some(s))
    }

    fn act(&mut self, s: &Snapshot<'_, D>) -> Result<Flow> {
        self.write(s)?;
        Ok(Flow::Continue)
    }

    fn flush(&mut self) -> Result<()> {
        Writer::flush(self)
    }

    fn save(&self) -> Result<Option<Vec<u8>>> {
        encode(&self.plan).map(Some)
    }

    /// The saved plan, but the file this writer names ([`WriterPlan::keep_own`]), continued after
    /// step `step` when the run starts.
    fn load(&mut self, bytes: &[u8], step: u64) -> Result<()> {
        let mut saved = Self::from_saved(bytes, step)?;
        saved.plan.keep_own(&self.plan);
        *self = saved;
        Ok(())
    }
}

/// [`DpdError::InvalidParameter`] naming `name` unless `path` names a file (not a folder) in
/// a folder that exists.
pub(crate) fn check_output_path(name: &'static str, path: &Path) -> Result<()> {
    let reason = if path.file_name().is_none() || path.is_dir() {
        "must name a file, not a folder"
    } else if path
        .parent()
        .is_some_and(|d| !d.as_os_str().is_empty() && !d.is_dir())
    {
        "its folder does not exist"
    } else {
        return Ok(());
    };
    Err(crate::error::invalid(name, path.display(), reason))
}

/// A text file of records (extended XYZ frames, thermo log rows), each handed to the
/// operating system in one write, so a killed run leaves every record but the last whole.
#[derive(Debug)]
pub(crate) struct TextFile {
    file: File,
    path: PathBuf,
    /// Records in the file.
    pub(crate) records: u64,
    text: String,
}

impl TextFile {
    fn new(file: File, path: &Path, records: u64) -> Self {
        let (path, text) = (path.to_path_buf(), String::new());
        Self {
            file,
            path,
            records,
            text,
        }
    }

    /// The file `path`, created with `header`; or, with `after` and a file there, continued
    /// after step `after`: `check(bytes)` checks the file's header and returns its length,
    /// `record(rest)` reads the record at the start of `rest` as its length and step (`None`
    /// at the end of the records, or at a record a killed run left unfinished). The records
    /// up to the last of a step `<= after` are kept, the rest of the file is cut off.
    pub(crate) fn open(
        path: &Path,
        after: Option<u64>,
        header: &str,
        check: impl FnOnce(&[u8]) -> Result<usize>,
        mut record: impl FnMut(&[u8]) -> Result<Option<(usize, u64)>>,
    ) -> Result<Self> {
        let Some(step) = after.filter(|_| path.exists()) else {
            let mut file = File::create(path).at(path)?;
            file.write_all(header.as_bytes()).at(path)?;
            return Ok(Self::new(file, path, 0));
        };
        let bytes = std::fs::read(path).at(path)?;
        let (mut keep, mut kept) = (check(&bytes)?, 0);
        while let Some((len, s)) = record(&bytes[keep..])? {
            if s > step {
                break;
            }
            (keep, kept) = (keep + len, kept + 1);
        }
        let mut file = OpenOptions::new().write(true).open(path).at(path)?;
        file.set_len(keep as u64).at(path)?;
        file.seek(SeekFrom::End(0)).at(path)?;
        Ok(Self::new(file, path, kept))
    }

    /// The existing file `path` opened to add records after those it has; `check(bytes)`
    /// checks its header.
    pub(crate) fn append(path: &Path, check: impl FnOnce(&[u8]) -> Result<usize>) -> Result<Self> {
        check(&std::fs::read(path).at(path)?)?;
        let file = OpenOptions::new().append(true).open(path).at(path)?;
        Ok(Self::new(file, path, 0))
    }

    /// Append the record `fill` writes (one write to the operating system).
    pub(crate) fn write(&mut self, fill: impl FnOnce(&mut String) -> Result<()>) -> Result<()> {
        self.text.clear();
        fill(&mut self.text)?;
        self.file.write_all(self.text.as_bytes()).at(&self.path)?;
        self.records += 1;
        Ok(())
    }

    /// Flush what was written to the disk.
    pub(crate) fn sync(&self) -> Result<()> {
        self.file.sync_all().at(&self.path)
    }
}

/// The end of the line that starts `bytes` (after its `\n`), if it is complete.
pub(crate) fn line_end(bytes: &[u8]) -> Option<usize> {
    bytes.iter().position(|&b| b == b'\n').map(|k| k + 1)
}

/// [`DpdError::Incompatible`] of file `path`.
pub(crate) fn incompatible(path: &Path, what: &str, expected: String, found: String) -> DpdError {
    DpdError::Incompatible {
        path: path.display().to_string(),
        what: what.into(),
        expected,
        found,
    }
}
