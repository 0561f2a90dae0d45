//! Extended XYZ for quick looks, as OVITO and ASE read it, and a parser of it.
//!
//! Each frame is the particle count, a comment line of `key=value` pairs, and one line per
//! particle (by id):
//!
//! ```text
//! 400
//! Lattice="10 0 0 0.25 10 0 0 0 1" Properties=species:S:1:pos:R:3:velo:R:3:id:I:1:body:I:1 pbc="T T F" Time=0.5 Step=50
//! solvent 1.25 3.5 0 0.1 -0.3 0 0 -1
//! ...
//! ```
//!
//! `Lattice` holds the three cell vectors, the cell's corner at the origin: `(L_x, 0, 0)`,
//! `(delta, L_y, 0)` with `delta` the Lees-Edwards offset (so a sheared box is its triclinic
//! cell) and `(0, 0, L_z)`, which is `(0, 0, 1)` in 2D, where `pbc="T T F"`. Positions are
//! placed inside that cell (see [`super::frames`]); numbers are written in the shortest form
//! that reads back to the same `f64`, so the parser returns the positions bit for bit.

use super::checkpoint::io_error;
use super::frames::{placed_by_id, Cell, Labels};
use crate::boundary::Boundary;
use crate::error::{DpdError, Result};
use crate::geometry::{Dim, Vector};
use crate::simulation::{Flow, Operation, Snapshot, Trigger};
use crate::system::Particles;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::fs::{File, OpenOptions};
use std::io::{Seek, SeekFrom, Write};
use std::marker::PhantomData;
use std::path::{Path, PathBuf};

/// The `Properties` of the frames written.
pub const XYZ_PROPERTIES: &str = "species:S:1:pos:R:3:velo:R:3:id:I:1:body:I:1";

/// Writes an extended XYZ trajectory, a frame every `interval` steps (as an operation) or
/// whenever [`XyzWriter::write`] is called. [`XyzWriter::new`] opens its file when the run
/// starts (afresh, or continued after a restart's step), and a checkpoint holds its path,
/// interval and labels.
#[derive(Debug)]
pub struct XyzWriter<D: Dim> {
    plan: XyzPlan,
    file: Option<File>,
    frames: u64,
    text: String,
    resume_at: Option<u64>,
    _dim: PhantomData<D>,
}

/// What an XYZ writer is, without its open file: what a checkpoint holds of it.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
struct XyzPlan {
    path: PathBuf,
    interval: u64,
    names: Vec<String>,
    labels: Option<Labels>,
}

impl<D: Dim> XyzWriter<D> {
    /// A trajectory `path` (`.xyz`, in a folder that exists), a frame every `interval` steps,
    /// labelled at the first frame by species ([`super::DEFAULT_TYPE_NAMES`]) and body; the
    /// file is opened when the run starts.
    pub fn new(path: impl AsRef<Path>, interval: u64) -> Result<Self> {
        let path = path.as_ref().to_path_buf();
        super::outputs::check_output_path("trajectory", &path)?;
        Ok(Self {
            plan: XyzPlan {
                path,
                interval: interval.max(1),
                names: super::DEFAULT_TYPE_NAMES.map(String::from).to_vec(),
                labels: None,
            },
            file: None,
            frames: 0,
            text: String::new(),
            resume_at: None,
            _dim: PhantomData,
        })
    }

    /// Create (or overwrite) `path` for the particles `labels` describes, now.
    pub fn create(path: impl AsRef<Path>, labels: Labels, interval: u64) -> Result<Self> {
        let mut w = Self::new(path, interval)?;
        w.plan.labels = Some(labels);
        w.open_file()?;
        Ok(w)
    }

    /// Continue the file `path` after step `step` (a run restarted from a checkpoint of that
    /// step), now: the frames before the first whose `Step=` is after `step` are kept, the rest
    /// of the file (later frames, and a frame a killed run left unfinished) is cut off, and
    /// frames are appended from there. A missing file is created. Rejects a kept frame of
    /// another particle count than `labels` ([`DpdError::Incompatible`]).
    pub fn resume(
        path: impl AsRef<Path>,
        labels: Labels,
        interval: u64,
        step: u64,
    ) -> Result<Self> {
        let mut w = Self::new(path, interval)?;
        w.plan.labels = Some(labels);
        w.resume_at = Some(step);
        w.open_file()?;
        Ok(w)
    }

    fn open_file(&mut self) -> Result<()> {
        let Some(labels) = &self.plan.labels else {
            return Ok(());
        };
        let path = &self.plan.path;
        let (file, frames) = match self.resume_at.take() {
            Some(step) if path.exists() => continue_after(path, labels, step)?,
            _ => (File::create(path).map_err(|e| io_error(path, &e))?, 0),
        };
        self.file = Some(file);
        self.frames = frames;
        Ok(())
    }

    /// Rebuild from a checkpoint's state, to continue its file after step `step`.
    pub(crate) fn from_saved(bytes: &[u8], step: u64) -> Result<Self> {
        let plan: XyzPlan = super::decode(bytes, "xyz")?;
        Ok(Self {
            plan,
            file: None,
            frames: 0,
            text: String::new(),
            resume_at: Some(step),
            _dim: PhantomData,
        })
    }

    /// Flush the frames written so far to the disk.
    pub fn flush(&mut self) -> Result<()> {
        match &self.file {
            Some(f) => f.sync_all().map_err(|e| io_error(&self.plan.path, &e)),
            None => Ok(()),
        }
    }

    /// Frames in the file.
    pub fn n_frames(&self) -> u64 {
        self.frames
    }

    /// Append the frame of `particles` in `boundary` at `step` and `time` (one write to the
    /// operating system). Rejects a particle count other than the labels'.
    pub fn write<B: Boundary<D>>(
        &mut self,
        step: u64,
        time: f64,
        particles: &Particles<D>,
        boundary: &B,
    ) -> Result<()> {
        let n = particles.len();
        if self.plan.labels.is_none() {
            self.plan.labels = Some(Labels::uniform(&["X"], n)?);
        }
        if self.file.is_none() {
            self.open_file()?;
        }
        let (Some(labels), Some(file)) = (&self.plan.labels, self.file.as_mut()) else {
            return Ok(());
        };
        labels.check_len(n)?;
        let cell = Cell::of::<D, B>(boundary);
        let lattice = cell.vectors();
        let pos = placed_by_id(particles, boundary, 0.0);
        let mut vel = vec![[0.0; 3]; n];
        for (k, &id) in particles.ids().iter().enumerate() {
            let v = particles
                .wrapped(boundary, k)
                .map_or(particles.velocities()[k], |w| w.1);
            vel[id as usize] = [v.get(0), v.get(1), if D::D == 3 { v.get(2) } else { 0.0 }];
        }
        let t = &mut self.text;
        t.clear();
        let _ = writeln!(t, "{n}");
        t.push_str("Lattice=\"");
        for (k, x) in lattice.iter().flatten().enumerate() {
            if k > 0 {
                t.push(' ');
            }
            let _ = write!(t, "{x}");
        }
        let pbc = if D::D == 3 { "T T T" } else { "T T F" };
        let _ = writeln!(
            t,
            "\" Properties={XYZ_PROPERTIES} pbc=\"{pbc}\" Time={time} Step={step}"
        );
        for id in 0..n {
            let (p, v) = (pos[id], vel[id]);
            let name = labels.type_name(id as u32).unwrap_or("X");
            let body = labels.bodies()[id];
            let _ = writeln!(
                t,
                "{name} {} {} {} {} {} {} {id} {body}",
                p[0], p[1], p[2], v[0], v[1], v[2]
            );
        }
        file.write_all(self.text.as_bytes())
            .map_err(|e| io_error(&self.plan.path, &e))?;
        self.frames += 1;
        Ok(())
    }
}

impl<D: Dim> Operation<D> for XyzWriter<D> {
    fn trigger(&self) -> Trigger {
        Trigger::every(self.plan.interval)
    }

    fn kind(&self) -> &'static str {
        "xyz"
    }

    fn needs_virial(&self) -> bool {
        false
    }

    fn start(&mut self, s: &Snapshot<'_, D>) -> Result<()> {
        if self.file.is_none() {
            if self.plan.labels.is_none() {
                self.plan.labels = Some(Labels::of(s.particles, s.body_set, &self.plan.names)?);
            }
            self.open_file()?;
        }
        Ok(())
    }

    fn act(&mut self, s: &Snapshot<'_, D>) -> Result<Flow> {
        self.write(s.step, s.time, s.particles, s.boundary)?;
        Ok(Flow::Continue)
    }

    fn flush(&mut self) -> Result<()> {
        XyzWriter::flush(self)
    }

    fn save(&self) -> Result<Option<Vec<u8>>> {
        super::encode(&self.plan).map(Some)
    }

    fn load(&mut self, bytes: &[u8], step: u64) -> Result<()> {
        *self = Self::from_saved(bytes, step)?;
        Ok(())
    }
}

/// The file `path` opened to continue after step `step` ([`XyzWriter::resume`]), and the
/// frames it keeps.
fn continue_after(path: &Path, labels: &Labels, step: u64) -> Result<(File, u64)> {
    let bytes = std::fs::read(path).map_err(|e| io_error(path, &e))?;
    let (mut at, mut keep, mut frames) = (0usize, 0usize, 0u64);
    let line_end = |from: usize| {
        bytes[from..]
            .iter()
            .position(|&b| b == b'\n')
            .map(|k| from + k + 1)
    };
    while at < bytes.len() {
        let Some(after_count) = line_end(at) else {
            break;
        };
        let count = String::from_utf8_lossy(&bytes[at..after_count]);
        let Ok(n) = count.trim().parse::<usize>() else {
            break;
        };
        let Some(after_comment) = line_end(after_count) else {
            break;
        };
        let comment = String::from_utf8_lossy(&bytes[after_count..after_comment]);
        let frame_step = comment
            .split_whitespace()
            .find_map(|t| t.strip_prefix("Step="))
            .and_then(|v| v.parse::<u64>().ok());
        let mut end = Some(after_comment);
        for _ in 0..n {
            end = end.and_then(line_end);
        }
        let (Some(end), Some(frame_step)) = (end, frame_step) else {
            break;
        };
        if frame_step > step {
            break;
        }
        if n != labels.len() {
            return Err(DpdError::Incompatible {
                path: path.display().to_string(),
                what: "particles in a frame".into(),
                expected: labels.len().to_string(),
                found: n.to_string(),
            });
        }
        (at, keep, frames) = (end, end, frames + 1);
    }
    let mut file = OpenOptions::new()
        .write(true)
        .open(path)
        .map_err(|e| io_error(path, &e))?;
    file.set_len(keep as u64).map_err(|e| io_error(path, &e))?;
    file.seek(SeekFrom::End(0))
        .map_err(|e| io_error(path, &e))?;
    Ok((file, frames))
}

/// One column of an extended XYZ frame: a `Properties` entry and its values, row by row
/// (numbers for `R`, `I` and `L` columns, `L` as 1 or 0; text for `S`).
#[derive(Clone, Debug, PartialEq)]
pub struct XyzColumn {
    /// Property name (`"pos"`).
    pub name: String,
    /// Its type letter: `S`, `R`, `I` or `L`.
    pub kind: char,
    /// Values per particle.
    pub width: usize,
    /// The numbers, `width` per particle (empty for `S`).
    pub numbers: Vec<f64>,
    /// The strings, `width` per particle (empty unless `S`).
    pub strings: Vec<String>,
}

/// One frame of an extended XYZ file.
#[derive(Clone, Debug, PartialEq)]
pub struct XyzFrame {
    /// The cell vectors, as rows (zeros when the frame has no `Lattice`).
    pub lattice: [[f64; 3]; 3],
    /// Periodicity along each cell vector (`pbc`, default all true with a lattice).
    pub pbc: [bool; 3],
    /// Every `key=value` pair of the comment line, quotes removed.
    pub info: BTreeMap<String, String>,
    /// The columns, in `Properties` order.
    pub columns: Vec<XyzColumn>,
    /// Number of particles.
    pub n: usize,
}

impl XyzFrame {
    /// Column `name`.
    pub fn column(&self, name: &str) -> Option<&XyzColumn> {
        self.columns.iter().find(|c| c.name == name)
    }

    /// Column `name` as rows of three numbers (`pos`, `velo`).
    pub fn vectors(&self, name: &str) -> Option<Vec<[f64; 3]>> {
        let c = self.column(name)?;
        if c.width != 3 || c.kind == 'S' {
            return None;
        }
        Some(
            c.numbers
                .chunks_exact(3)
                .map(|r| [r[0], r[1], r[2]])
                .collect(),
        )
    }
}

/// Split a comment line into `key=value` pairs (values may be double-quoted).
fn key_values(line: &str) -> std::result::Result<BTreeMap<String, String>, String> {
    let mut out = BTreeMap::new();
    let mut rest = line.trim();
    while !rest.is_empty() {
        let eq = rest
            .find('=')
            .ok_or_else(|| format!("`{rest}` is not key=value"))?;
        let key = rest[..eq].trim().to_string();
        let after = &rest[eq + 1..];
        let (value, next) = if let Some(q) = after.strip_prefix('"') {
            let end = q.find('"').ok_or("an unterminated quote")?;
            (q[..end].to_string(), &q[end + 1..])
        } else {
            let end = after.find(char::is_whitespace).unwrap_or(after.len());
            (after[..end].to_string(), &after[end..])
        };
        if key.is_empty() || key.contains(char::is_whitespace) {
            return Err(format!("bad key `{key}`"));
        }
        out.insert(key, value);
        rest = next.trim_start();
    }
    Ok(out)
}

/// Parse the extended XYZ text `text`; `source` names it in errors. Every problem is a
/// [`DpdError::MalformedSection`] naming the frame and the line: a count that is not a
/// number, a missing line, a malformed `Lattice`, `Properties` or value.
pub fn parse_xyz(text: &str, source: &str) -> Result<Vec<XyzFrame>> {
    let lines: Vec<&str> = text.lines().collect();
    let mut frames = Vec::new();
    let mut at = 0;
    while at < lines.len() {
        if lines[at].trim().is_empty() {
            at += 1;
            continue;
        }
        let frame_no = frames.len();
        let bad = |line: usize, reason: String| DpdError::MalformedSection {
            path: source.into(),
            section: format!("frame {frame_no}, line {}", line + 1),
            reason,
        };
        let n: usize = lines[at].trim().parse().map_err(|_| {
            bad(
                at,
                format!("`{}` is not a particle count", lines[at].trim()),
            )
        })?;
        let comment = lines
            .get(at + 1)
            .ok_or_else(|| bad(at + 1, "the comment line is missing".into()))?;
        let info = key_values(comment).map_err(|r| bad(at + 1, r))?;
        let mut lattice = [[0.0; 3]; 3];
        if let Some(l) = info.get("Lattice") {
            let v: Vec<f64> = l
                .split_whitespace()
                .map(str::parse)
                .collect::<std::result::Result<_, _>>()
                .map_err(|_| bad(at + 1, format!("Lattice `{l}` is not nine numbers")))?;
            if v.len() != 9 {
                return Err(bad(
                    at + 1,
                    format!("Lattice has {} numbers, not 9", v.len()),
                ));
            }
            for (k, x) in v.into_iter().enumerate() {
                lattice[k / 3][k % 3] = x;
            }
        }
        let mut pbc = [info.contains_key("Lattice"); 3];
        if let Some(p) = info.get("pbc") {
            let flags: Vec<&str> = p.split_whitespace().collect();
            if flags.len() != 3 {
                return Err(bad(at + 1, format!("pbc `{p}` is not three flags")));
            }
            for (k, f) in flags.iter().enumerate() {
                pbc[k] = match *f {
                    "T" | "t" | "True" | "true" | "1" => true,
                    "F" | "f" | "False" | "false" | "0" => false,
                    other => return Err(bad(at + 1, format!("pbc flag `{other}`"))),
                };
            }
        }
        let props = info
            .get("Properties")
            .map(String::as_str)
            .unwrap_or("species:S:1:pos:R:3");
        let parts: Vec<&str> = props.split(':').collect();
        if !parts.len().is_multiple_of(3) {
            return Err(bad(
                at + 1,
                format!("Properties `{props}` is not name:type:count triples"),
            ));
        }
        let mut columns = Vec::new();
        for t in parts.chunks(3) {
            let kind = match t[1] {
                "S" | "R" | "I" | "L" => t[1].chars().next().unwrap_or('S'),
                other => return Err(bad(at + 1, format!("property type `{other}`"))),
            };
            let width: usize = t[2]
                .parse()
                .ok()
                .filter(|&w| w > 0)
                .ok_or_else(|| bad(at + 1, format!("property count `{}`", t[2])))?;
            columns.push(XyzColumn {
                name: t[0].into(),
                kind,
                width,
                numbers: Vec::new(),
                strings: Vec::new(),
            });
        }
        let per_line: usize = columns.iter().map(|c| c.width).sum();
        for row in 0..n {
            let line_no = at + 2 + row;
            let line = lines.get(line_no).ok_or_else(|| {
                bad(
                    line_no,
                    format!("the file ends after {row} of {n} particles"),
                )
            })?;
            let fields: Vec<&str> = line.split_whitespace().collect();
            if fields.len() != per_line {
                return Err(bad(
                    line_no,
                    format!("{} fields, Properties has {per_line}", fields.len()),
                ));
            }
            let mut f = fields.iter();
            for c in columns.iter_mut() {
                for _ in 0..c.width {
                    let s = f.next().copied().unwrap_or("");
                    match c.kind {
                        'S' => c.strings.push(s.into()),
                        'L' => c.numbers.push(match s {
                            "T" | "True" | "true" | "1" => 1.0,
                            "F" | "False" | "false" | "0" => 0.0,
                            _ => return Err(bad(line_no, format!("`{s}` is not a logical"))),
                        }),
                        _ => c.numbers.push(
                            s.parse()
                                .map_err(|_| bad(line_no, format!("`{s}` is not a number")))?,
                        ),
                    }
                }
            }
        }
        frames.push(XyzFrame {
            lattice,
            pbc,
            info,
            columns,
            n,
        });
        at += 2 + n;
    }
    Ok(frames)
}

/// Read and parse the extended XYZ file `path` ([`parse_xyz`]).
pub fn read_xyz(path: impl AsRef<Path>) -> Result<Vec<XyzFrame>> {
    let p = path.as_ref();
    let text = std::fs::read_to_string(p).map_err(|e| io_error(p, &e))?;
    parse_xyz(&text, &p.display().to_string())
}
