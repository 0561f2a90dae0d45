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

use super::frames::{Cell, Labels, by_id};
use super::trajectory::TrajectoryPlan;
use super::writer::{Format, TextFile, Writer, Writes, incompatible, line_end};
use super::{At, malformed};
use crate::boundary::Boundary;
use crate::error::Result;
use crate::geometry::Dim;
use crate::simulation::Snapshot;
use crate::system::Particles;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::marker::PhantomData;
use std::path::Path;

/// The `Properties` of the frames written.
pub const XYZ_PROPERTIES: &str = "species:S:1:pos:R:3:velo:R:3:id:I:1:body:I:1";

/// The open file of an [`XyzWriter`].
#[derive(Debug)]
pub struct XyzFile<D: Dim> {
    file: TextFile,
    labels: Labels,
    _dim: PhantomData<D>,
}

impl<D: Dim> Format for XyzFile<D> {
    const KIND: &'static str = "xyz";
    type Plan = TrajectoryPlan;

    fn flush(&mut self) -> Result<()> {
        self.file.sync()
    }
}

impl<D: Dim> Writes<D> for XyzFile<D> {
    fn needs_virial(_plan: &TrajectoryPlan) -> bool {
        false
    }

    fn open(
        plan: &mut TrajectoryPlan,
        after: Option<u64>,
        s: Option<&Snapshot<'_, D>>,
    ) -> Result<Self> {
        let labels = plan.labels(s)?;
        let (path, step) = (&plan.path, after.unwrap_or(0));
        let frame = |rest: &[u8]| frame_end(rest, step, &labels, path);
        let file = TextFile::open(path, after, "", |_| Ok(0), frame)?;
        Ok(Self {
            file,
            labels,
            _dim: PhantomData,
        })
    }

    fn write(&mut self, _plan: &TrajectoryPlan, s: &Snapshot<'_, D>) -> Result<()> {
        self.frame(s.step, s.time, s.particles, s.boundary)
    }
}

/// The length and step of the frame that starts `rest` (`None` for an unfinished frame, or
/// one without `Step=`); an incompatible frame is one to keep (of a step `<= step`) of another
/// particle count than `labels`.
fn frame_end(rest: &[u8], step: u64, labels: &Labels, path: &Path) -> Result<Option<(usize, u64)>> {
    let line = |at: usize| {
        line_end(&rest[at..]).map(|k| (at + k, String::from_utf8_lossy(&rest[at..at + k])))
    };
    let Some((count, n)) = line(0) else {
        return Ok(None);
    };
    let (Ok(n), Some((mut end, comment))) = (n.trim().parse::<usize>(), line(count)) else {
        return Ok(None);
    };
    let steps = comment
        .split_whitespace()
        .find_map(|t| t.strip_prefix("Step="));
    let Some(frame_step) = steps.and_then(|v| v.parse::<u64>().ok()) else {
        return Ok(None);
    };
    for _ in 0..n {
        let Some((next, _)) = line(end) else {
            return Ok(None);
        };
        end = next;
    }
    if frame_step <= step && n != labels.len() {
        let (expected, found) = (labels.len().to_string(), n.to_string());
        return Err(incompatible(path, "particles in a frame", expected, found));
    }
    Ok(Some((end, frame_step)))
}

impl<D: Dim> XyzFile<D> {
    /// Append the frame of `particles` in `boundary` at `step` and `time` (one write to the
    /// operating system).
    fn frame<B: Boundary<D>>(
        &mut self,
        step: u64,
        time: f64,
        p: &Particles<D>,
        b: &B,
    ) -> Result<()> {
        let n = p.len();
        let labels = &self.labels;
        labels.check_len(n)?;
        let lattice = Cell::of::<D, B>(b)
            .vectors()
            .map(|r| r.map(|x| x.to_string()).join(" "));
        let pbc = if D::D == 3 { "T T T" } else { "T T F" };
        self.file.write(|t| {
            let _ = writeln!(t, "{n}");
            let _ = writeln!(
                t,
                "Lattice=\"{}\" Properties={XYZ_PROPERTIES} pbc=\"{pbc}\" Time={time} Step={step}",
                lattice.join(" ")
            );
            for (id, (r, v)) in by_id(p, b, 0.0).into_iter().enumerate() {
                let name = labels.type_name(id as u32).unwrap_or("X");
                let body = labels.bodies()[id];
                let [x, y, z, vx, vy, vz] = [r[0], r[1], r[2], v[0], v[1], v[2]];
                let _ = writeln!(t, "{name} {x} {y} {z} {vx} {vy} {vz} {id} {body}");
            }
            Ok(())
        })
    }
}

/// Writes an extended XYZ trajectory, a frame every `interval` steps (as an operation) or
/// whenever [`Writer::write`] or [`XyzWriter::write_frame`] is called. [`Writer::new`] opens
/// its file when the run starts (afresh, or continued after a restart's step), and a
/// checkpoint holds its path, interval and labels.
pub type XyzWriter<D> = Writer<XyzFile<D>>;

impl<D: Dim> XyzWriter<D> {
    /// Frames in the file.
    pub fn n_frames(&self) -> u64 {
        self.file.as_ref().map_or(0, |f| f.file.records)
    }

    /// Append the frame of `particles` in `boundary` at `step` and `time` (one write to the
    /// operating system), without a simulation: particles without labels are all of type `X`.
    /// Rejects a particle count other than the labels'.
    pub fn write_frame<B: Boundary<D>>(
        &mut self,
        step: u64,
        time: f64,
        particles: &Particles<D>,
        boundary: &B,
    ) -> Result<()> {
        if self.plan.labels.is_none() {
            self.plan.labels = Some(Labels::uniform(&["X"], particles.len())?);
        }
        self.open::<D>(None)?;
        match self.file.as_mut() {
            Some(f) => f.frame(step, time, particles, boundary),
            None => Ok(()),
        }
    }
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
        let c = self
            .column(name)
            .filter(|c| c.width == 3 && c.kind != 'S')?;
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
        let (value, next) = match after.strip_prefix('"') {
            Some(q) => q.split_once('"').ok_or("an unterminated quote")?,
            None => after.split_at(after.find(char::is_whitespace).unwrap_or(after.len())),
        };
        if key.is_empty() || key.contains(char::is_whitespace) {
            return Err(format!("bad key `{key}`"));
        }
        out.insert(key, value.to_string());
        rest = next.trim_start();
    }
    Ok(out)
}

/// An `L` value: `T`, `True`, `true`, `1` or `F`, `False`, `false`, `0`.
fn logical(s: &str) -> Option<bool> {
    match s {
        "T" | "True" | "true" | "1" => Some(true),
        "F" | "False" | "false" | "0" => Some(false),
        _ => None,
    }
}

/// Parse the extended XYZ text `text`; `source` names it in errors. Every problem is a
/// [`DpdError::MalformedSection`] naming the frame and the line: a count that is not a
/// number, a missing line, a malformed `Lattice`, `Properties` or value.
///
/// [`DpdError::MalformedSection`]: crate::DpdError::MalformedSection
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
        let bad = |line: usize, reason: String| {
            malformed(
                source,
                &format!("frame {frame_no}, line {}", line + 1),
                reason,
            )
        };
        let head = lines[at].trim();
        let n: usize =
            (head.parse()).map_err(|_| bad(at, format!("`{head}` is not a particle count")))?;
        let comment = lines
            .get(at + 1)
            .ok_or_else(|| bad(at + 1, "the comment line is missing".into()))?;
        let info = key_values(comment).map_err(|r| bad(at + 1, r))?;
        let mut lattice = [[0.0; 3]; 3];
        if let Some(l) = info.get("Lattice") {
            let v: Vec<f64> = (l
                .split_whitespace()
                .map(str::parse)
                .collect::<std::result::Result<_, _>>())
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
            for (k, f) in flags.into_iter().enumerate() {
                let flag = match f {
                    "t" => Some(true),
                    "f" => Some(false),
                    f => logical(f),
                };
                pbc[k] = flag.ok_or_else(|| bad(at + 1, format!("pbc flag `{f}`")))?;
            }
        }
        let props = info
            .get("Properties")
            .map_or("species:S:1:pos:R:3", String::as_str);
        let parts: Vec<&str> = props.split(':').collect();
        if !parts.len().is_multiple_of(3) {
            let reason = format!("Properties `{props}` is not name:type:count triples");
            return Err(bad(at + 1, reason));
        }
        let mut columns = Vec::new();
        for t in parts.chunks(3) {
            let kind = match t[1] {
                "S" | "R" | "I" | "L" => t[1].chars().next().unwrap_or('S'),
                other => return Err(bad(at + 1, format!("property type `{other}`"))),
            };
            let width: usize = (t[2].parse().ok().filter(|&w| w > 0))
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
            let k = at + 2 + row;
            let ends = || bad(k, format!("the file ends after {row} of {n} particles"));
            let fields: Vec<&str> = lines.get(k).ok_or_else(ends)?.split_whitespace().collect();
            if fields.len() != per_line {
                let reason = format!("{} fields, Properties has {per_line}", fields.len());
                return Err(bad(k, reason));
            }
            let mut f = fields.into_iter();
            for c in columns.iter_mut() {
                for s in f.by_ref().take(c.width) {
                    match c.kind {
                        'S' => c.strings.push(s.into()),
                        'L' => c.numbers.push(match logical(s) {
                            Some(b) => f64::from(u8::from(b)),
                            None => return Err(bad(k, format!("`{s}` is not a logical"))),
                        }),
                        _ => c.numbers.push(
                            s.parse()
                                .map_err(|_| bad(k, format!("`{s}` is not a number")))?,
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
    let text = std::fs::read_to_string(p).at(p)?;
    parse_xyz(&text, &p.display().to_string())
}
