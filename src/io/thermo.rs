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

use super::checkpoint::io_error;
use crate::boundary::Boundary;
use crate::error::{DpdError, Result};
use crate::geometry::{Dim, Vector};
use crate::observe::{
    kinetic_energy, kinetic_temperature, kinetic_temperature_where, pressure_tensor,
};
use crate::simulation::{Flow, Operation, Snapshot, Trigger};
use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, Seek, SeekFrom, Write};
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
        let axis = |c: u8| match c {
            b'x' => Some(0),
            b'y' => Some(1),
            b'z' => Some(2),
            _ => None,
        };
        Some(match name {
            "step" => Self::Step,
            "time" => Self::Time,
            "kbt" => Self::Kbt,
            "kbt_solvent" => Self::KbtSolvent,
            "kbt_constituents" => Self::KbtConstituents,
            "pressure" => Self::Pressure,
            "shear_offset" => Self::ShearOffset,
            "strain" => Self::Strain,
            "potential_energy" => Self::PotentialEnergy,
            "kinetic_energy" => Self::KineticEnergy,
            _ => {
                if let Some(s) = name.strip_prefix("kbt_species_") {
                    Self::KbtSpecies(s.parse().ok()?)
                } else if let Some(c) = name.strip_prefix("momentum_") {
                    match c.as_bytes() {
                        [a] => Self::Momentum(axis(*a)?),
                        _ => return None,
                    }
                } else if let Some(ab) = name.strip_prefix("p_") {
                    match ab.as_bytes() {
                        [a, b] => {
                            let (a, b) = (axis(*a)?, axis(*b)?);
                            // the tensor is symmetric: one name per pair, as listed
                            if a > b {
                                return None;
                            }
                            Self::Tensor(a, b)
                        }
                        _ => return None,
                    }
                } else {
                    return None;
                }
            }
        })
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

/// A CSV thermo log (module docs), as an operation: [`ThermoLog::new`] opens its file when the
/// run starts (afresh, or, in a run restarted from a checkpoint, continued after the
/// checkpoint's step), and a checkpoint holds its path, columns and interval, so a restart
/// re-attaches it. Without a file ([`ThermoLog::in_memory`]) it keeps only its last row.
#[derive(Debug)]
pub struct ThermoLog {
    plan: LogPlan,
    file: Option<File>,
    columns: Vec<Quantity>,
    last: Vec<f64>,
    rows: u64,
    line: String,
    /// Continue the file after this step when it is opened.
    resume_at: Option<u64>,
}

/// What a log is, without its open file: what a checkpoint holds of it.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
struct LogPlan {
    path: Option<PathBuf>,
    names: Vec<String>,
    interval: u64,
}

impl ThermoLog {
    /// A log `path` (in a folder that exists) with columns `columns` (names of
    /// [`THERMO_COLUMNS`]), a row every `interval` steps (at least 1); the file is opened
    /// when the run starts. Rejects an unknown or repeated column name.
    pub fn new(path: impl AsRef<Path>, columns: &[&str], interval: u64) -> Result<Self> {
        let path = path.as_ref().to_path_buf();
        super::outputs::check_output_path("log", &path)?;
        Self::planned(Some(path), columns, interval)
    }

    /// A log of [`DEFAULT_THERMO_COLUMNS`] that writes no file: its last row
    /// ([`Self::last`], [`Self::summary`]) and row count only.
    pub fn in_memory(interval: u64) -> Result<Self> {
        Self::planned(None, DEFAULT_THERMO_COLUMNS, interval)
    }

    fn planned(path: Option<PathBuf>, columns: &[&str], interval: u64) -> Result<Self> {
        let parsed = Self::parse_columns(columns)?;
        Ok(Self {
            plan: LogPlan {
                path,
                names: columns.iter().map(|s| s.to_string()).collect(),
                interval: interval.max(1),
            },
            file: None,
            columns: parsed,
            last: Vec::new(),
            rows: 0,
            line: String::new(),
            resume_at: None,
        })
    }

    /// Create (or overwrite) the log `path` with columns `columns` (names of
    /// [`THERMO_COLUMNS`]), a row every `interval` steps (at least 1), and write the header,
    /// now. Rejects an unknown or repeated column name.
    pub fn create(path: impl AsRef<Path>, columns: &[&str], interval: u64) -> Result<Self> {
        let mut log = Self::planned(Some(path.as_ref().to_path_buf()), columns, interval)?;
        log.open_file()?;
        Ok(log)
    }

    /// Open the existing log `path` to add rows, now. Rejects a log whose header is not
    /// `columns` ([`DpdError::Incompatible`]).
    pub fn append(path: impl AsRef<Path>, columns: &[&str], interval: u64) -> Result<Self> {
        let mut log = Self::planned(Some(path.as_ref().to_path_buf()), columns, interval)?;
        let path = path.as_ref();
        let mut first = String::new();
        let f = File::open(path).map_err(|e| io_error(path, &e))?;
        BufReader::new(f)
            .read_line(&mut first)
            .map_err(|e| io_error(path, &e))?;
        let want = columns.join(",");
        if first.trim_end() != want {
            return Err(DpdError::Incompatible {
                path: path.display().to_string(),
                what: "thermo log columns".into(),
                expected: want,
                found: first.trim_end().to_string(),
            });
        }
        let file = OpenOptions::new()
            .append(true)
            .open(path)
            .map_err(|e| io_error(path, &e))?;
        log.file = Some(file);
        Ok(log)
    }

    /// Continue the log `path` after step `step` (a run restarted from a checkpoint of that
    /// step), now: the rows before the first whose `step` is after `step` are kept, the rest
    /// of the file (later rows, and a row a killed run left unfinished) is cut off, and rows
    /// are appended from there. A missing file is created with its header. Rejects a log
    /// whose header is not `columns` ([`DpdError::Incompatible`]) and columns without `step`
    /// (rows could not be matched to the checkpoint).
    pub fn resume(
        path: impl AsRef<Path>,
        columns: &[&str],
        interval: u64,
        step: u64,
    ) -> Result<Self> {
        let mut log = Self::planned(Some(path.as_ref().to_path_buf()), columns, interval)?;
        log.resume_at = Some(step);
        log.open_file()?;
        Ok(log)
    }

    /// Open the file: created with its header, or continued after [`Self::resume_at`].
    fn open_file(&mut self) -> Result<()> {
        let Some(path) = self.plan.path.clone() else {
            return Ok(());
        };
        let names: Vec<&str> = self.plan.names.iter().map(String::as_str).collect();
        let file = match self.resume_at.take() {
            Some(step) if path.exists() => continue_after(&path, &names, step)?,
            // a fresh log (or a missing one continued) starts with its header
            Some(_) | None => {
                let mut file = File::create(&path).map_err(|e| io_error(&path, &e))?;
                let header = format!("{}\n", names.join(","));
                file.write_all(header.as_bytes())
                    .map_err(|e| io_error(&path, &e))?;
                file
            }
        };
        self.file = Some(file);
        Ok(())
    }

    /// Flush the rows written so far to the disk.
    pub fn flush(&mut self) -> Result<()> {
        match (&self.file, &self.plan.path) {
            (Some(f), Some(p)) => f.sync_all().map_err(|e| io_error(p, &e)),
            _ => Ok(()),
        }
    }

    /// Rebuild from a checkpoint's state, to continue its file after step `step`.
    pub(crate) fn from_saved(bytes: &[u8], step: u64) -> Result<Self> {
        let plan: LogPlan = super::decode(bytes, "thermo log")?;
        let names: Vec<&str> = plan.names.iter().map(String::as_str).collect();
        let mut log = Self::planned(plan.path.clone(), &names, plan.interval)?;
        log.resume_at = Some(step);
        Ok(log)
    }

    fn parse_columns(columns: &[&str]) -> Result<Vec<Quantity>> {
        if columns.is_empty() {
            return Err(DpdError::InvalidParameter {
                name: "thermo columns",
                value: "[]".into(),
                reason: "a log needs at least one column",
            });
        }
        let mut out = Vec::with_capacity(columns.len());
        for (k, &c) in columns.iter().enumerate() {
            let q = Quantity::parse(c).ok_or_else(|| DpdError::InvalidParameter {
                name: "thermo column",
                value: c.into(),
                reason: "unknown; the columns are step, time, kbt, kbt_solvent, kbt_constituents, kbt_species_S, pressure, p_xx, p_yy, p_zz, p_xy, p_xz, p_yz, shear_offset, strain, potential_energy, kinetic_energy, momentum_x, momentum_y, momentum_z",
            })?;
            if columns[..k].contains(&c) {
                return Err(DpdError::InvalidParameter {
                    name: "thermo column",
                    value: c.into(),
                    reason: "named twice",
                });
            }
            out.push(q);
        }
        Ok(out)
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
        self.rows
    }

    /// The values of the last row written.
    pub fn last(&self) -> Option<&[f64]> {
        if self.last.is_empty() {
            None
        } else {
            Some(&self.last)
        }
    }

    /// The last row as `name value` pairs, for a progress line (`"kbt 1.0021 pressure
    /// 40.53"`), without step and time.
    pub fn summary(&self) -> String {
        let mut s = String::new();
        for (name, v) in self.plan.names.iter().zip(&self.last) {
            if name == "step" || name == "time" {
                continue;
            }
            if !s.is_empty() {
                s.push(' ');
            }
            s.push_str(&format!("{name} {v:.4}"));
        }
        s
    }

    /// The row of `snapshot`. Rejects a `z` column in 2D.
    pub fn row<D: Dim>(&self, s: &Snapshot<'_, D>) -> Result<Vec<f64>> {
        let needs_tensor = self
            .columns
            .iter()
            .any(|q| matches!(q, Quantity::Pressure | Quantity::Tensor(..)));
        let tensor = if needs_tensor {
            pressure_tensor(s.particles, s.boundary, s.measured)
        } else {
            [[0.0; 3]; 3]
        };
        let mut out = Vec::with_capacity(self.columns.len());
        for (q, name) in self.columns.iter().zip(&self.plan.names) {
            if q.axis() >= D::D {
                return Err(DpdError::InvalidParameter {
                    name: "thermo column",
                    value: name.clone(),
                    reason: "a z component exists in 3D only",
                });
            }
            let p = s.particles;
            out.push(match *q {
                Quantity::Step => s.step as f64,
                Quantity::Time => s.time,
                Quantity::Kbt => kinetic_temperature(p, s.boundary),
                Quantity::KbtSolvent => kinetic_temperature_where(p, s.boundary, |sp| sp == 0),
                Quantity::KbtConstituents => kinetic_temperature_where(p, s.boundary, |sp| sp != 0),
                Quantity::KbtSpecies(x) => kinetic_temperature_where(p, s.boundary, |sp| sp == x),
                Quantity::Pressure => (0..D::D).map(|a| tensor[a][a]).sum::<f64>() / D::D as f64,
                Quantity::Tensor(a, b) => tensor[a][b],
                Quantity::ShearOffset => s.boundary.image_offset(),
                Quantity::Strain => s.boundary.strain(),
                Quantity::PotentialEnergy => s.measured.energy,
                Quantity::KineticEnergy => kinetic_energy(p),
                Quantity::Momentum(a) => p.momentum().get(a),
            });
        }
        Ok(out)
    }

    /// Compute and write the row of `snapshot` (one write to the operating system).
    pub fn write<D: Dim>(&mut self, s: &Snapshot<'_, D>) -> Result<()> {
        let row = self.row(s)?;
        self.line.clear();
        for (k, (v, q)) in row.iter().zip(&self.columns).enumerate() {
            if k > 0 {
                self.line.push(',');
            }
            match q {
                Quantity::Step => self.line.push_str(&s.step.to_string()),
                _ => self.line.push_str(&format!("{v}")),
            }
        }
        self.line.push('\n');
        if self.file.is_none() && self.plan.path.is_some() {
            self.open_file()?;
        }
        if let (Some(f), Some(p)) = (self.file.as_mut(), &self.plan.path) {
            f.write_all(self.line.as_bytes())
                .map_err(|e| io_error(p, &e))?;
        }
        self.last = row;
        self.rows += 1;
        Ok(())
    }
}

impl<D: Dim> Operation<D> for ThermoLog {
    fn trigger(&self) -> Trigger {
        Trigger::every(self.plan.interval)
    }

    fn kind(&self) -> &'static str {
        "thermo-log"
    }

    fn needs_virial(&self) -> bool {
        self.columns.iter().any(|q| {
            matches!(
                q,
                Quantity::Pressure | Quantity::Tensor(..) | Quantity::PotentialEnergy
            )
        })
    }

    fn start(&mut self, _s: &Snapshot<'_, D>) -> Result<()> {
        if self.file.is_none() {
            self.open_file()?;
        }
        Ok(())
    }

    fn act(&mut self, s: &Snapshot<'_, D>) -> Result<Flow> {
        self.write(s)?;
        Ok(Flow::Continue)
    }

    fn flush(&mut self) -> Result<()> {
        ThermoLog::flush(self)
    }

    fn save(&self) -> Result<Option<Vec<u8>>> {
        super::encode(&self.plan).map(Some)
    }

    fn load(&mut self, bytes: &[u8], step: u64) -> Result<()> {
        *self = Self::from_saved(bytes, step)?;
        Ok(())
    }
}

/// The log `path` opened to continue after step `step` (see [`ThermoLog::resume`]).
fn continue_after(path: &Path, columns: &[&str], step: u64) -> Result<File> {
    let Some(at_step) = columns.iter().position(|&c| c == "step") else {
        return Err(DpdError::InvalidParameter {
            name: "thermo columns",
            value: columns.join(","),
            reason: "a log continued after a restart needs a `step` column",
        });
    };
    let bytes = std::fs::read(path).map_err(|e| io_error(path, &e))?;
    let mut lines = bytes.split_inclusive(|&b| b == b'\n');
    let header = lines.next().unwrap_or_default();
    let want = columns.join(",");
    let found = String::from_utf8_lossy(header);
    if found.trim_end() != want {
        return Err(DpdError::Incompatible {
            path: path.display().to_string(),
            what: "thermo log columns".into(),
            expected: want,
            found: found.trim_end().to_string(),
        });
    }
    let mut keep = header.len();
    for line in lines {
        if line.last() != Some(&b'\n') {
            break;
        }
        let text = String::from_utf8_lossy(line);
        let row_step = text
            .trim_end()
            .split(',')
            .nth(at_step)
            .and_then(|v| v.parse::<u64>().ok());
        match row_step {
            Some(s) if s <= step => keep += line.len(),
            _ => break,
        }
    }
    let mut file = OpenOptions::new()
        .write(true)
        .open(path)
        .map_err(|e| io_error(path, &e))?;
    file.set_len(keep as u64)
        .and_then(|_| file.seek(SeekFrom::End(0)).map(|_| ()))
        .map_err(|e| io_error(path, &e))?;
    Ok(file)
}
