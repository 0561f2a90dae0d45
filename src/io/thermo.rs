//! A thermo log in the manner of LAMMPS's `thermo` output: one CSV row of chosen quantities
//! every `interval` steps, written and handed to the operating system row by row, so a run
//! that is killed keeps its log up to its last row.
//!
//! Columns are chosen by name ([`THERMO_COLUMNS`] lists them):
//!
//! | name | quantity |
//! |---|---|
//! | `step`, `time` | step count, simulated time |
//! | `kbt` | kinetic temperature of all particles ([`crate::observe::kinetic_temperature`]) |
//! | `kbt_solvent`, `kbt_constituents` | of species 0, and of every other species (the bodies' constituents in the crate's suspensions; [`crate::observe::kinetic_temperature_where`]) |
//! | `kbt_species_S` | of species `S` |
//! | `pressure` | `tr(P) / d` ([`crate::observe::pressure`]) |
//! | `p_xx`, `p_yy`, `p_zz`, `p_xy`, `p_xz`, `p_yz` | components of the pressure tensor (`z` ones in 3D only) |
//! | `shear_offset`, `strain` | Lees-Edwards image offset and accumulated strain (0 when periodic) |
//! | `potential_energy`, `kinetic_energy` | conservative pair energy, `sum m v^2 / 2` |
//! | `momentum_x`, `momentum_y`, `momentum_z` | total momentum |
//!
//! The pressure and the potential energy come from the step's measured virial, which the
//! simulation measures on the steps a log is due.

use super::writer::{
    Format, TextFile, Writer, WriterPlan, Writes, check_output_path, incompatible, line_end,
};
use crate::boundary::Boundary;
use crate::error::{Result, invalid};
use crate::geometry::{Dim, Vector};
use crate::observe::{
    kinetic_energy, kinetic_temperature, kinetic_temperature_where, pressure_tensor,
};
use crate::simulation::Snapshot;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Every column name a thermo log knows (`kbt_species_S` stands for any species `S`).
pub const THERMO_COLUMNS: &[&str] = &[
    "step",
    "time",
    "kbt",
    "kbt_solvent",
    "kbt_constituents",
    "kbt_species_S",
    "pressure",
    "p_xx",
    "p_yy",
    "p_zz",
    "p_xy",
    "p_xz",
    "p_yz",
    "shear_offset",
    "strain",
    "potential_energy",
    "kinetic_energy",
    "momentum_x",
    "momentum_y",
    "momentum_z",
];

/// The columns of the examples' logs: step, time, the three temperatures, pressure, `P_xy`,
/// shear offset.
pub const DEFAULT_THERMO_COLUMNS: &[&str] = &[
    "step",
    "time",
    "kbt",
    "kbt_solvent",
    "kbt_constituents",
    "pressure",
    "p_xy",
    "shear_offset",
];

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Quantity {
    Step,
    Time,
    Kbt,
    KbtSolvent,
    KbtConstituents,
    KbtSpecies(u16),
    Pressure,
    Tensor(usize, usize),
    ShearOffset,
    Strain,
    PotentialEnergy,
    KineticEnergy,
    Momentum(usize),
}

impl Quantity {
    fn parse(name: &str) -> Option<Self> {
        use Quantity::*;
        let fixed = [
            ("step", Step),
            ("time", Time),
            ("kbt", Kbt),
            ("kbt_solvent", KbtSolvent),
            ("kbt_constituents", KbtConstituents),
            ("pressure", Pressure),
            ("shear_offset", ShearOffset),
            ("strain", Strain),
            ("potential_energy", PotentialEnergy),
            ("kinetic_energy", KineticEnergy),
        ];
        if let Some(&(_, q)) = fixed.iter().find(|(n, _)| *n == name) {
            return Some(q);
        }
        let axis = |c: &u8| b"xyz".iter().position(|a| a == c);
        if let Some(s) = name.strip_prefix("kbt_species_") {
            return s.parse().ok().map(KbtSpecies);
        }
        if let Some(c) = name.strip_prefix("momentum_") {
            return match c.as_bytes() {
                [a] => axis(a).map(Momentum),
                _ => None,
            };
        }
        match name.strip_prefix("p_")?.as_bytes() {
            // the tensor is symmetric: one name per pair, as listed
            [a, b] => Some((axis(a)?, axis(b)?))
                .filter(|(a, b)| a <= b)
                .map(|(a, b)| Tensor(a, b)),
            _ => None,
        }
    }

    /// The largest axis the quantity reads (a `z` component needs 3D).
    fn axis(self) -> usize {
        match self {
            Self::Tensor(a, b) => a.max(b),
            Self::Momentum(a) => a,
            _ => 0,
        }
    }
}

/// What a thermo log is without its open file: its path (none for a log kept in memory), its
/// columns and interval.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LogPlan {
    path: Option<PathBuf>,
    names: Vec<String>,
    interval: u64,
}

impl WriterPlan for LogPlan {
    fn interval(&self) -> u64 {
        self.interval
    }

    /// The path (none for a log kept in memory).
    fn keep_own(&mut self, own: &Self) {
        self.path = own.path.clone();
    }
}

impl LogPlan {
    /// The plan of a log of `columns`, checked: rejects no columns and an unknown or repeated
    /// column name.
    fn new(path: Option<PathBuf>, columns: &[&str], interval: u64) -> Result<Self> {
        let (names, interval) = (
            columns.iter().map(|s| s.to_string()).collect(),
            interval.max(1),
        );
        let plan = Self {
            path,
            names,
            interval,
        };
        LogFile::check(&plan)?;
        Ok(plan)
    }

    /// The quantities of the columns (checked when the plan was made).
    fn quantities(&self) -> impl Iterator<Item = Quantity> + '_ {
        self.names.iter().filter_map(|n| Quantity::parse(n))
    }

    /// The row of `s`. Rejects a `z` column in 2D.
    fn row<D: Dim>(&self, s: &Snapshot<'_, D>) -> Result<Vec<f64>> {
        let (p, b) = (s.particles, s.boundary);
        let mut tensor = [[0.0; 3]; 3];
        if (self.quantities()).any(|q| matches!(q, Quantity::Pressure | Quantity::Tensor(..))) {
            tensor = pressure_tensor(p, b, s.measured);
        }
        let mut out = Vec::with_capacity(self.names.len());
        for (q, name) in self.quantities().zip(&self.names) {
            if q.axis() >= D::D {
                return Err(invalid(
                    "thermo column",
                    name,
                    "a z component exists in 3D only",
                ));
            }
            out.push(match q {
                Quantity::Step => s.step as f64,
                Quantity::Time => s.time,
                Quantity::Kbt => kinetic_temperature(p, b),
                Quantity::KbtSolvent => kinetic_temperature_where(p, b, |sp| sp == 0),
                Quantity::KbtConstituents => kinetic_temperature_where(p, b, |sp| sp != 0),
                Quantity::KbtSpecies(x) => kinetic_temperature_where(p, b, |sp| sp == x),
                Quantity::Pressure => (0..D::D).map(|a| tensor[a][a]).sum::<f64>() / D::D as f64,
                Quantity::Tensor(a, c) => tensor[a][c],
                Quantity::ShearOffset => b.image_offset(),
                Quantity::Strain => b.strain(),
                Quantity::PotentialEnergy => s.measured.energy,
                Quantity::KineticEnergy => kinetic_energy(p),
                Quantity::Momentum(a) => p.momentum().get(a),
            });
        }
        Ok(out)
    }

    /// The length of the header `bytes` (a log's contents) start with, or
    /// [`crate::DpdError::Incompatible`] unless it is the header of these columns.
    fn check_header(&self, path: &Path, bytes: &[u8]) -> Result<usize> {
        let end = line_end(bytes).unwrap_or(bytes.len());
        let (want, found) = (self.names.join(","), String::from_utf8_lossy(&bytes[..end]));
        if found.trim_end() == want {
            return Ok(end);
        }
        let found = found.trim_end().into();
        Err(incompatible(path, "thermo log columns", want, found))
    }
}

/// The open file of a [`ThermoLog`] (none for a log kept in memory), and its last row.
#[derive(Debug)]
pub struct LogFile {
    file: Option<TextFile>,
    last: Vec<f64>,
    rows: u64,
}

impl LogFile {
    fn new(file: Option<TextFile>) -> Self {
        let (last, rows) = (Vec::new(), 0);
        Self { file, last, rows }
    }

    /// The file of `plan`: created with its header, or continued after step `after` (the rows
    /// before the first whose `step` is after it are kept, the rest of the file cut off).
    fn open_plan(plan: &LogPlan, after: Option<u64>) -> Result<Self> {
        let Some(path) = plan.path.as_deref() else {
            return Ok(Self::new(None));
        };
        let at_step = plan.names.iter().position(|c| c == "step");
        if after.is_some() && at_step.is_none() && path.exists() {
            let reason = "a log continued after a restart needs a `step` column";
            return Err(invalid("thermo columns", plan.names.join(","), reason));
        }
        let row = |rest: &[u8]| {
            let Some(end) = line_end(rest) else {
                return Ok(None);
            };
            let text = String::from_utf8_lossy(&rest[..end]);
            let mut values = text.trim_end().split(',');
            let step = values
                .nth(at_step.unwrap_or(0))
                .and_then(|v| v.parse().ok());
            Ok(step.map(|s| (end, s)))
        };
        // a fresh log (or a missing one continued) starts with its header
        let header = format!("{}\n", plan.names.join(","));
        let check = |bytes: &[u8]| plan.check_header(path, bytes);
        let file = TextFile::open(path, after, &header, check, row)?;
        Ok(Self::new(Some(file)))
    }
}

impl Format for LogFile {
    const KIND: &'static str = "thermo-log";
    type Plan = LogPlan;

    fn check(plan: &LogPlan) -> Result<()> {
        if plan.names.is_empty() {
            return Err(invalid(
                "thermo columns",
                "[]",
                "a log needs at least one column",
            ));
        }
        for (k, c) in plan.names.iter().enumerate() {
            if Quantity::parse(c).is_none() {
                return Err(invalid(
                    "thermo column",
                    c,
                    "unknown; the columns are step, time, kbt, kbt_solvent, kbt_constituents, kbt_species_S, pressure, p_xx, p_yy, p_zz, p_xy, p_xz, p_yz, shear_offset, strain, potential_energy, kinetic_energy, momentum_x, momentum_y, momentum_z",
                ));
            }
            if plan.names[..k].contains(c) {
                return Err(invalid("thermo column", c, "named twice"));
            }
        }
        Ok(())
    }

    fn flush(&mut self) -> Result<()> {
        self.file.as_ref().map_or(Ok(()), TextFile::sync)
    }
}

impl<D: Dim> Writes<D> for LogFile {
    fn needs_virial(plan: &LogPlan) -> bool {
        use Quantity::*;
        plan.quantities()
            .any(|q| matches!(q, Pressure | Tensor(..) | PotentialEnergy))
    }

    fn open(plan: &mut LogPlan, after: Option<u64>, _s: Option<&Snapshot<'_, D>>) -> Result<Self> {
        Self::open_plan(plan, after)
    }

    /// Compute and write the row of `s` (one write to the operating system).
    fn write(&mut self, plan: &LogPlan, s: &Snapshot<'_, D>) -> Result<()> {
        let row = plan.row(s)?;
        if let Some(f) = self.file.as_mut() {
            f.write(|t| {
                for (k, (v, q)) in row.iter().zip(plan.quantities()).enumerate() {
                    let sep = if k > 0 { "," } else { "" };
                    let _ = match q {
                        Quantity::Step => write!(t, "{sep}{}", s.step),
                        _ => write!(t, "{sep}{v}"),
                    };
                }
                t.push('\n');
                Ok(())
            })?;
        }
        self.last = row;
        self.rows += 1;
        Ok(())
    }
}

/// A CSV thermo log (module docs), as an operation: [`ThermoLog::new`] opens its file when the
/// run starts (afresh, or, in a run restarted from a checkpoint, continued after the
/// checkpoint's step), and a checkpoint holds its path, columns and interval, so a restart
/// re-attaches it. Without a file ([`ThermoLog::in_memory`]) it keeps only its last row.
pub type ThermoLog = Writer<LogFile>;

impl ThermoLog {
    /// A log `path` (in a folder that exists) with columns `columns` (names of
    /// [`THERMO_COLUMNS`]), a row every `interval` steps (at least 1); the file is opened
    /// when the run starts. Rejects an unknown or repeated column name.
    pub fn new(path: impl AsRef<Path>, columns: &[&str], interval: u64) -> Result<Self> {
        let path = path.as_ref().to_path_buf();
        check_output_path("log", &path)?;
        LogPlan::new(Some(path), columns, interval).map(Self::planned)
    }

    /// A log of [`DEFAULT_THERMO_COLUMNS`] that writes no file: its last row
    /// ([`Self::last`], [`Self::summary`]) and row count only.
    pub fn in_memory(interval: u64) -> Result<Self> {
        LogPlan::new(None, DEFAULT_THERMO_COLUMNS, interval).map(Self::planned)
    }

    /// Create (or overwrite) the log `path` with columns `columns` (names of
    /// [`THERMO_COLUMNS`]), a row every `interval` steps (at least 1), and write the header,
    /// now. Rejects an unknown or repeated column name.
    pub fn create(path: impl AsRef<Path>, columns: &[&str], interval: u64) -> Result<Self> {
        Self::opened_now(path.as_ref(), columns, interval, None)
    }

    /// Continue the log `path` after step `step` (a run restarted from a checkpoint of that
    /// step), now: the rows before the first whose `step` is after `step` are kept, the rest
    /// of the file (later rows, and a row a killed run left unfinished) is cut off, and rows
    /// are appended from there. A missing file is created with its header. Rejects a log
    /// whose header is not `columns` ([`crate::DpdError::Incompatible`]) and columns without
    /// `step` (rows could not be matched to the checkpoint).
    pub fn resume(
        path: impl AsRef<Path>,
        columns: &[&str],
        interval: u64,
        step: u64,
    ) -> Result<Self> {
        Self::opened_now(path.as_ref(), columns, interval, Some(step))
    }

    fn opened_now(
        path: &Path,
        columns: &[&str],
        interval: u64,
        after: Option<u64>,
    ) -> Result<Self> {
        let mut log = Self::planned(LogPlan::new(Some(path.into()), columns, interval)?);
        log.file = Some(LogFile::open_plan(&log.plan, after)?);
        Ok(log)
    }

    /// Open the existing log `path` to add rows, now. Rejects a log whose header is not
    /// `columns` ([`crate::DpdError::Incompatible`]).
    pub fn append(path: impl AsRef<Path>, columns: &[&str], interval: u64) -> Result<Self> {
        let path = path.as_ref().to_path_buf();
        let mut log = Self::planned(LogPlan::new(Some(path.clone()), columns, interval)?);
        let file = TextFile::append(&path, |bytes| log.plan.check_header(&path, bytes))?;
        log.file = Some(LogFile::new(Some(file)));
        Ok(log)
    }

    /// The column names.
    pub fn columns(&self) -> &[String] {
        &self.plan.names
    }

    /// The file (`None` for a log kept in memory).
    pub fn path(&self) -> Option<&Path> {
        self.plan.path.as_deref()
    }

    /// Rows written since the log was opened.
    pub fn rows(&self) -> u64 {
        self.file.as_ref().map_or(0, |f| f.rows)
    }

    /// The values of the last row written.
    pub fn last(&self) -> Option<&[f64]> {
        let last = self.file.as_ref().map(|f| f.last.as_slice());
        last.filter(|l| !l.is_empty())
    }

    /// The last row as `name value` pairs, for a progress line (`"kbt 1.0021 pressure
    /// 40.53"`), without step and time.
    pub fn summary(&self) -> String {
        let last = self.last().unwrap_or_default();
        let pairs = self
            .plan
            .names
            .iter()
            .zip(last)
            .filter(|(n, _)| *n != "step" && *n != "time");
        let pairs: Vec<String> = pairs.map(|(name, v)| format!("{name} {v:.4}")).collect();
        pairs.join(" ")
    }

    /// The row of `snapshot`. Rejects a `z` column in 2D.
    pub fn row<D: Dim>(&self, s: &Snapshot<'_, D>) -> Result<Vec<f64>> {
        self.plan.row(s)
    }
}
