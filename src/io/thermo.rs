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
//! The pressure and the potential energy come from the step's measured virial: observers run
//! by [`crate::simulation::Simulation::run`] get it on the steps they are due.

use super::checkpoint::io_error;
use crate::boundary::Boundary;
use crate::error::{DpdError, Result};
use crate::geometry::{Dim, Vector};
use crate::observe::{
    kinetic_energy, kinetic_temperature, kinetic_temperature_where, pressure_tensor,
};
use crate::simulation::{Observer, Snapshot};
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

/// A CSV thermo log (module docs).
#[derive(Debug)]
pub struct ThermoLog {
    file: File,
    path: PathBuf,
    names: Vec<String>,
    columns: Vec<Quantity>,
    interval: u64,
    last: Vec<f64>,
    rows: u64,
    line: String,
}

impl ThermoLog {
    /// Create (or overwrite) the log `path` with columns `columns` (names of
    /// [`THERMO_COLUMNS`]), a row every `interval` steps (at least 1), and write the header.
    /// Rejects an unknown or repeated column name.
    pub fn create(path: impl AsRef<Path>, columns: &[&str], interval: u64) -> Result<Self> {
        let parsed = Self::parse_columns(columns)?;
        let path = path.as_ref().to_path_buf();
        let mut file = File::create(&path).map_err(|e| io_error(&path, &e))?;
        let header = format!("{}\n", columns.join(","));
        file.write_all(header.as_bytes())
            .map_err(|e| io_error(&path, &e))?;
        Ok(Self::with(file, path, columns, parsed, interval))
    }

    /// Open the existing log `path` to add rows (a run restarted from a checkpoint continues
    /// its log). Rejects a log whose header is not `columns`.
    pub fn append(path: impl AsRef<Path>, columns: &[&str], interval: u64) -> Result<Self> {
        let parsed = Self::parse_columns(columns)?;
        let path = path.as_ref().to_path_buf();
        let mut first = String::new();
        let f = File::open(&path).map_err(|e| io_error(&path, &e))?;
        BufReader::new(f)
            .read_line(&mut first)
            .map_err(|e| io_error(&path, &e))?;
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
            .open(&path)
            .map_err(|e| io_error(&path, &e))?;
        Ok(Self::with(file, path, columns, parsed, interval))
    }

    /// Continue the log `path` after step `step` (a run restarted from a checkpoint of that
    /// step): the rows before the first whose `step` is after `step` are kept, the rest of the
    /// file (later rows, and a row a killed run left unfinished) is cut off, and rows are
    /// appended from there. A missing file is created with its header. Rejects a log whose
    /// header is not `columns` ([`DpdError::Incompatible`]) and columns without `step`
    /// (rows could not be matched to the checkpoint).
    pub fn resume(
        path: impl AsRef<Path>,
        columns: &[&str],
        interval: u64,
        step: u64,
    ) -> Result<Self> {
        let parsed = Self::parse_columns(columns)?;
        let Some(at_step) = columns.iter().position(|&c| c == "step") else {
            return Err(DpdError::InvalidParameter {
                name: "thermo columns",
                value: columns.join(","),
                reason: "a log continued after a restart needs a `step` column",
            });
        };
        let path = path.as_ref().to_path_buf();
        if !path.exists() {
            return Self::create(&path, columns, interval);
        }
        let bytes = std::fs::read(&path).map_err(|e| io_error(&path, &e))?;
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
            .open(&path)
            .map_err(|e| io_error(&path, &e))?;
        file.set_len(keep as u64)
            .and_then(|_| file.seek(SeekFrom::End(0)).map(|_| ()))
            .map_err(|e| io_error(&path, &e))?;
        Ok(Self::with(file, path, columns, parsed, interval))
    }

    /// Flush the rows written so far to the disk.
    pub fn flush(&mut self) -> Result<()> {
        self.file.sync_all().map_err(|e| io_error(&self.path, &e))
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

    fn with(
        file: File,
        path: PathBuf,
        names: &[&str],
        columns: Vec<Quantity>,
        interval: u64,
    ) -> Self {
        Self {
            file,
            path,
            names: names.iter().map(|s| s.to_string()).collect(),
            columns,
            interval: interval.max(1),
            last: Vec::new(),
            rows: 0,
            line: String::new(),
        }
    }

    /// The column names.
    pub fn columns(&self) -> &[String] {
        &self.names
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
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
        for (name, v) in self.names.iter().zip(&self.last) {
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
    pub fn row<D: Dim, B: Boundary<D>>(&self, s: &Snapshot<'_, D, B>) -> Result<Vec<f64>> {
        let needs_tensor = self
            .columns
            .iter()
            .any(|q| matches!(q, Quantity::Pressure | Quantity::Tensor(..)));
        let tensor = if needs_tensor {
            pressure_tensor(s.particles, s.boundary, s.pair)
        } else {
            [[0.0; 3]; 3]
        };
        let mut out = Vec::with_capacity(self.columns.len());
        for (q, name) in self.columns.iter().zip(&self.names) {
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
                Quantity::PotentialEnergy => s.pair.energy,
                Quantity::KineticEnergy => kinetic_energy(p),
                Quantity::Momentum(a) => p.momentum().get(a),
            });
        }
        Ok(out)
    }

    /// Compute and write the row of `snapshot` (one write to the operating system).
    pub fn write<D: Dim, B: Boundary<D>>(&mut self, s: &Snapshot<'_, D, B>) -> Result<()> {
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
        self.file
            .write_all(self.line.as_bytes())
            .map_err(|e| io_error(&self.path, &e))?;
        self.last = row;
        self.rows += 1;
        Ok(())
    }
}

impl<D: Dim, B: Boundary<D>> Observer<D, B> for ThermoLog {
    fn interval(&self) -> u64 {
        self.interval
    }
    fn observe(&mut self, snapshot: &Snapshot<'_, D, B>) -> Result<()> {
        self.write(snapshot)
    }
}
