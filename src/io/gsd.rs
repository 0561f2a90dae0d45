//! GSD trajectories: the file layer of GSD 2.x (the format of HOOMD-blue, read by OVITO, the
//! `gsd` Python package and freud), written to its published specification, with the HOOMD
//! schema's chunks and types.
//!
//! # File layer (GSD 2.1)
//!
//! A 256-byte header (magic `0x65DF65DF65DF65DF`, the locations and sizes of the index and
//! the name list, the file-layer version 2.1, the application, the schema `hoomd` and its
//! version 1.4), an index of 32-byte entries (frame, `N`, location, `M`, name id, type,
//! flags) sorted by frame and then by name id and ended by the first entry at location 0, a
//! name list of NUL-terminated chunk names (allocated in 64-byte units, ended by an empty
//! name), and the data chunks, each `N x M` values of one type in row-major order. Numbers are
//! little-endian.
//!
//! A frame is written in the order that keeps the file valid if the run is killed at any
//! point: the frame's data at the end of the file, new names into the name list (or a larger
//! name list at the end of the file, then the header pointing at it), a flush to the disk,
//! the index entries (after moving the index to a larger block at the end of the file when it
//! is full, flushed before the header points at it), and a flush. Until the index entries are
//! written the frame is not part of the file, and every earlier frame stays readable.
//!
//! # Flushing to the disk
//!
//! A process that is killed loses nothing the writer handed to the operating system, in
//! whatever order it reaches the disk; only a machine that fails loses what was not yet
//! flushed. Flushing every frame (`fsync`, twice per frame) doubled the cost of a run writing
//! a frame every 50 steps, so by default a [`GsdWriter`] flushes at most every
//! [`FLUSH_SECONDS`] seconds of wall time (checked when a frame is written), whenever
//! [`GsdWriter::flush`] is called (a run's output plan calls it before every checkpoint, so
//! the frames a checkpoint follows are on the disk before it), and when it is dropped.
//! [`GsdWriter::set_durable`] restores the flush of every frame, in the order above.
//!
//! # Continuing a file
//!
//! [`GsdWriter::append`] adds frames after those a file has; [`GsdWriter::resume`] first drops
//! every frame written after a given step (those a killed run wrote after its last
//! checkpoint), so that a run restarted from that checkpoint writes the file the
//! uninterrupted run writes, frame for frame.
//!
//! # HOOMD schema
//!
//! Each frame holds, with exactly the schema's types (OVITO's reader rejects others):
//!
//! | chunk | type | size |
//! |---|---|---|
//! | `configuration/step` | `uint64` | 1 x 1 |
//! | `configuration/dimensions` | `uint8` | 1 x 1 |
//! | `configuration/box` | `float32` | 6 x 1: `Lx, Ly, Lz, xy, xz, yz` |
//! | `particles/N` | `uint32` | 1 x 1 |
//! | `particles/types` | `int8` | NT x M, NUL-padded UTF-8 names |
//! | `particles/typeid` | `uint32` | N x 1 |
//! | `particles/body` | `int32` | N x 1, -1 for no body |
//! | `particles/position` | `float32` | N x 3 |
//! | `particles/velocity` | `float32` | N x 3 |
//! | `particles/image` | `int32` | N x 3 |
//! | `log/...` | `float64` | rows x columns |
//!
//! Particles are listed by id (the schema's tag order), not in storage order. How positions,
//! the box and the images follow from a state is in [`super::frames`].

use super::{At, expect_magic, malformed, truncated};
use crate::error::{DpdError, Result, invalid};
use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Seconds of wall time between two flushes of a [`GsdWriter`] that is not durable (module
/// docs).
pub const FLUSH_SECONDS: u64 = 5;

/// The magic number of every GSD file.
pub const GSD_MAGIC: u64 = 0x65DF_65DF_65DF_65DF;

/// The file-layer version written, 2.1 (`major << 16 | minor`).
pub const GSD_VERSION: u32 = (2 << 16) | 1;

/// The HOOMD schema version written, 1.4.
pub const HOOMD_SCHEMA_VERSION: u32 = (1 << 16) | 4;

const HEADER_SIZE: u64 = 256;
const ENTRY_SIZE: u64 = 32;
const NAME_BLOCK: u64 = 64;
const INITIAL_INDEX_ENTRIES: u64 = 128;
const INITIAL_NAME_BYTES: u64 = 1024;

/// A number type a [`Chunk`] holds: `u8` to `u64`, `i8` to `i64`, `f32`, `f64`.
pub trait ChunkValue: Copy {
    /// Its GSD type.
    const KIND: GsdType;
    /// The value of its little-endian bytes (`KIND.size()` of them).
    fn from_le(bytes: &[u8]) -> Self;
    /// Its little-endian bytes, appended to `out`.
    fn put_le(self, out: &mut Vec<u8>);
}

/// [`GsdType`] (the file layer's type ids), its numbers' [`ChunkValue`]s and
/// [`Chunk::to_f64s`], from one list.
macro_rules! gsd_types {
    ($($kind:ident = $id:literal $t:ty, $doc:literal;)*) => {
        /// The type of a chunk's values (the GSD type ids).
        #[derive(Clone, Copy, Debug, PartialEq, Eq)]
        pub enum GsdType {
            $(#[doc = $doc] $kind = $id,)*
            /// UTF-8 characters (file layer 2.1)
            Character = 11,
        }

        impl GsdType {
            /// Bytes per value.
            pub fn size(self) -> u64 {
                match self {
                    $(Self::$kind => std::mem::size_of::<$t>() as u64,)*
                    Self::Character => 1,
                }
            }

            /// The type of id `id`, if there is one.
            pub fn from_id(id: u8) -> Option<Self> {
                match id {
                    $($id => Some(Self::$kind),)*
                    11 => Some(Self::Character),
                    _ => None,
                }
            }
        }

        $(impl ChunkValue for $t {
            const KIND: GsdType = GsdType::$kind;
            fn from_le(bytes: &[u8]) -> Self {
                Self::from_le_bytes(le(bytes, 0))
            }
            fn put_le(self, out: &mut Vec<u8>) {
                out.extend_from_slice(&self.to_le_bytes());
            }
        })*

        impl Chunk {
            /// Any numeric chunk as `f64` (log values of any type; integers beyond 2^53
            /// rounded).
            pub fn to_f64s(&self, path: &str) -> Result<Vec<f64>> {
                match self.kind {
                    $(GsdType::$kind => {
                        Ok(self.values::<$t>(path)?.into_iter().map(|v| v as f64).collect())
                    })*
                    GsdType::Character => {
                        Err(malformed(path, &self.name, "type Character is not read as numbers"))
                    }
                }
            }
        }
    };
}

gsd_types! {
    U8 = 1 u8, "`uint8`";
    U16 = 2 u16, "`uint16`";
    U32 = 3 u32, "`uint32`";
    U64 = 4 u64, "`uint64`";
    I8 = 5 i8, "`int8`";
    I16 = 6 i16, "`int16`";
    I32 = 7 i32, "`int32`";
    I64 = 8 i64, "`int64`";
    F32 = 9 f32, "`float32`";
    F64 = 10 f64, "`float64`";
}

/// The `N` bytes of `b` at `at`.
fn le<const N: usize>(b: &[u8], at: usize) -> [u8; N] {
    let mut a = [0u8; N];
    a.copy_from_slice(&b[at..at + N]);
    a
}

/// One chunk: a named `n x m` array of one type, as little-endian bytes.
#[derive(Clone, Debug, PartialEq)]
pub struct Chunk {
    /// Name (`"particles/position"`).
    pub name: String,
    /// Type of the values.
    pub kind: GsdType,
    /// Rows.
    pub n: u64,
    /// Columns.
    pub m: u32,
    /// `n * m * kind.size()` bytes.
    pub data: Vec<u8>,
}

impl Chunk {
    /// A chunk of `values` in rows of `m` (`Chunk::new("particles/N", &[n], 1)`).
    pub fn new<T: ChunkValue>(name: &str, values: &[T], m: u32) -> Self {
        let mut data = Vec::with_capacity(values.len() * T::KIND.size() as usize);
        values.iter().for_each(|v| v.put_le(&mut data));
        let n = values.len() as u64 / u64::from(m.max(1));
        let (name, kind) = (name.into(), T::KIND);
        Self {
            name,
            kind,
            n,
            m,
            data,
        }
    }

    /// The values as `T`, or [`DpdError::MalformedSection`] (naming `path`) when the chunk is
    /// of another type.
    pub fn values<T: ChunkValue>(&self, path: &str) -> Result<Vec<T>> {
        if self.kind != T::KIND {
            let reason = format!("type {:?}, the HOOMD schema has {:?}", self.kind, T::KIND);
            return Err(malformed(path, &self.name, reason));
        }
        let size = T::KIND.size() as usize;
        Ok(self.data.chunks_exact(size).map(T::from_le).collect())
    }
}

/// One `log/...` entry of a frame: `rows x columns` values.
#[derive(Clone, Debug, PartialEq)]
pub struct LogEntry {
    /// Full chunk name (`"log/kbt"`).
    pub name: String,
    /// Rows (1 for a scalar).
    pub rows: u64,
    /// Columns (1 for a scalar or a column vector).
    pub columns: u32,
    /// The values, row-major.
    pub values: Vec<f64>,
}

impl LogEntry {
    /// A scalar `log/NAME`.
    pub fn scalar(name: &str, value: f64) -> Self {
        Self::column(name, &[value])
    }

    /// `log/NAME` as a column of values.
    pub fn column(name: &str, values: &[f64]) -> Self {
        let (name, rows) = (format!("log/{name}"), values.len() as u64);
        let values = values.to_vec();
        Self {
            name,
            rows,
            columns: 1,
            values,
        }
    }
}

/// One frame of the HOOMD schema, as stored (float32 positions and velocities, particles in
/// id order).
#[derive(Clone, Debug, PartialEq)]
pub struct GsdFrame {
    /// `configuration/step`.
    pub step: u64,
    /// `configuration/dimensions`, 2 or 3.
    pub dimensions: u8,
    /// `configuration/box`: `Lx, Ly, Lz, xy, xz, yz`.
    pub cell: [f32; 6],
    /// `particles/types`.
    pub types: Vec<String>,
    /// `particles/typeid`.
    pub typeid: Vec<u32>,
    /// `particles/body`.
    pub body: Vec<i32>,
    /// `particles/position`, inside the box centred on the origin.
    pub position: Vec<[f32; 3]>,
    /// `particles/velocity`.
    pub velocity: Vec<[f32; 3]>,
    /// `particles/image`.
    pub image: Vec<[i32; 3]>,
    /// `log/...` chunks.
    pub log: Vec<LogEntry>,
}

impl GsdFrame {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.position.len()
    }

    /// True when the frame has no particles.
    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }

    /// The log entry `name` (with or without the `log/` prefix).
    pub fn log_value(&self, name: &str) -> Option<&LogEntry> {
        let name = name.strip_prefix("log/").unwrap_or(name);
        (self.log.iter()).find(|e| e.name.strip_prefix("log/") == Some(name))
    }

    /// The chunks of the frame. Rejects arrays of unequal lengths, no types, a type id
    /// without a type, a type name with a NUL, a log entry that is not `log/...` or whose
    /// values are not `rows x columns`.
    pub fn to_chunks(&self) -> Result<Vec<Chunk>> {
        let n = self.position.len();
        for (name, found) in [
            ("velocity", self.velocity.len()),
            ("typeid", self.typeid.len()),
            ("body", self.body.len()),
            ("image", self.image.len()),
        ] {
            if found != n {
                return Err(DpdError::LengthMismatch {
                    name,
                    found,
                    expected: n,
                });
            }
        }
        let n32 = u32::try_from(n)
            .map_err(|_| invalid("particles/N", n, "the HOOMD schema stores N as uint32"))?;
        super::frames::check_type_names(&self.types)?;
        let nt = self.types.len();
        if let Some(&t) = self.typeid.iter().find(|&&t| t as usize >= nt) {
            let reason = "every type id must name one of the frame's types";
            return Err(invalid("typeid", t, reason));
        }
        let width = self.types.iter().map(|t| t.len()).max().unwrap_or(0) + 1;
        let mut names = vec![0i8; width * nt];
        for (row, t) in self.types.iter().enumerate() {
            for (k, &b) in t.as_bytes().iter().enumerate() {
                names[row * width + k] = b as i8;
            }
        }
        let mut chunks = vec![
            Chunk::new("configuration/step", &[self.step], 1),
            Chunk::new("configuration/dimensions", &[self.dimensions], 1),
            Chunk::new("configuration/box", &self.cell, 1),
            Chunk::new("particles/N", &[n32], 1),
            Chunk::new("particles/types", &names, width as u32),
            Chunk::new("particles/typeid", &self.typeid, 1),
            Chunk::new("particles/body", &self.body, 1),
            Chunk::new("particles/position", self.position.as_flattened(), 3),
            Chunk::new("particles/velocity", self.velocity.as_flattened(), 3),
            Chunk::new("particles/image", self.image.as_flattened(), 3),
        ];
        for e in &self.log {
            let values = e.rows.checked_mul(u64::from(e.columns));
            if !e.name.starts_with("log/")
                || e.name.len() == 4
                || e.columns == 0
                || values != Some(e.values.len() as u64)
            {
                let (r, c, k) = (e.rows, e.columns, e.values.len());
                let value = format!("{} ({r} x {c}, {k} values)", e.name);
                let reason = "a log entry is named log/... and holds rows x columns values";
                return Err(invalid("log entry", value, reason));
            }
            chunks.push(Chunk::new(&e.name, &e.values, e.columns));
        }
        Ok(chunks)
    }
}

/// One index entry of the file layer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct IndexEntry {
    /// Frame of the chunk.
    pub frame: u64,
    /// Rows.
    pub n: u64,
    /// Location of the data in the file.
    pub location: u64,
    /// Columns.
    pub m: u32,
    /// Index of the chunk's name in the name list.
    pub id: u16,
    /// Type of the values.
    pub kind: GsdType,
}

impl IndexEntry {
    /// Bytes of the entry's data.
    fn bytes(&self) -> u64 {
        self.n * u64::from(self.m) * self.kind.size()
    }

    fn to_bytes(self) -> Vec<u8> {
        let words = [self.frame, self.n, self.location];
        let mut b: Vec<u8> = words.iter().flat_map(|v| v.to_le_bytes()).collect();
        b.extend_from_slice(&self.m.to_le_bytes());
        b.extend_from_slice(&self.id.to_le_bytes());
        b.extend_from_slice(&[self.kind as u8, 0]);
        b
    }
}

/// The header of a GSD file.
#[derive(Clone, Debug, PartialEq, Eq)]
struct Header {
    index_location: u64,
    index_allocated: u64,
    namelist_location: u64,
    namelist_allocated: u64,
    schema_version: u32,
    gsd_version: u32,
    application: String,
    schema: String,
}

impl Header {
    fn to_bytes(&self) -> [u8; HEADER_SIZE as usize] {
        let mut b = [0u8; HEADER_SIZE as usize];
        let words = [
            GSD_MAGIC,
            self.index_location,
            self.index_allocated,
            self.namelist_location,
            self.namelist_allocated,
        ];
        for (k, v) in words.into_iter().enumerate() {
            b[8 * k..8 * k + 8].copy_from_slice(&v.to_le_bytes());
        }
        b[40..44].copy_from_slice(&self.schema_version.to_le_bytes());
        b[44..48].copy_from_slice(&self.gsd_version.to_le_bytes());
        // names of at most 63 bytes, NUL-terminated
        for (at, s) in [(48, &self.application), (112, &self.schema)] {
            let n = s.len().min(63);
            b[at..at + n].copy_from_slice(&s.as_bytes()[..n]);
        }
        b
    }

    fn from_bytes(b: &[u8; HEADER_SIZE as usize]) -> Self {
        let word = |at: usize| u64::from_le_bytes(le(b, at));
        let name = |at: usize| String::from_utf8_lossy(until_nul(&b[at..at + 64])).into_owned();
        Self {
            index_location: word(8),
            index_allocated: word(16),
            namelist_location: word(24),
            namelist_allocated: word(32),
            schema_version: u32::from_le_bytes(le(b, 40)),
            gsd_version: u32::from_le_bytes(le(b, 44)),
            application: name(48),
            schema: name(112),
        }
    }
}

/// The bytes of `b` before its first NUL.
fn until_nul(b: &[u8]) -> &[u8] {
    &b[..b.iter().position(|&c| c == 0).unwrap_or(b.len())]
}

/// An open GSD file, what [`GsdReader`] and [`GsdWriter`] share: its header, its names (in
/// id order) and its length.
#[derive(Debug)]
struct GsdFile {
    file: File,
    path: PathBuf,
    /// The path, for messages.
    name: String,
    header: Header,
    names: Vec<String>,
    len: u64,
}

impl GsdFile {
    /// The `count * size` bytes at `at`, which must lie inside the file (else
    /// [`DpdError::Truncated`] naming `what`).
    fn block(&mut self, what: &str, at: u64, count: u64, size: u64) -> Result<Vec<u8>> {
        let end = count.checked_mul(size).and_then(|b| b.checked_add(at));
        let Some(end) = end.filter(|&end| end <= self.len) else {
            return Err(truncated(
                &self.name,
                what,
                end.unwrap_or(u64::MAX),
                self.len,
            ));
        };
        let mut b = vec![0u8; (end - at) as usize];
        let r = self.file.seek(SeekFrom::Start(at));
        r.and_then(|_| self.file.read_exact(&mut b))
            .at(&self.path)?;
        Ok(b)
    }

    fn write_at(&mut self, at: u64, bytes: &[u8]) -> Result<()> {
        let r = self.file.seek(SeekFrom::Start(at));
        r.and_then(|_| self.file.write_all(bytes)).at(&self.path)
    }

    /// `bytes` at the end of the file; returns where they start.
    fn push(&mut self, bytes: &[u8]) -> Result<u64> {
        let at = self.len;
        self.write_at(at, bytes)?;
        self.len += bytes.len() as u64;
        Ok(at)
    }

    fn sync(&self) -> Result<()> {
        self.file.sync_all().at(&self.path)
    }

    fn write_header(&mut self) -> Result<()> {
        let h = self.header.to_bytes();
        self.write_at(0, &h)
    }
}

/// Writes a GSD file frame by frame (module docs: the order that keeps it valid).
#[derive(Debug)]
pub struct GsdWriter {
    g: GsdFile,
    /// Index entries in use.
    n_index: u64,
    frames: u64,
    durable: bool,
    /// When the file was last flushed to the disk.
    flushed: Instant,
}

impl GsdWriter {
    fn of(g: GsdFile, n_index: u64, frames: u64) -> Self {
        let flushed = Instant::now();
        Self {
            g,
            n_index,
            frames,
            durable: false,
            flushed,
        }
    }

    /// Create (or overwrite) the GSD file `path` with the HOOMD schema, naming `application` as
    /// its writer (at most 63 bytes are kept).
    pub fn create(path: impl AsRef<Path>, application: &str) -> Result<Self> {
        let path = path.as_ref();
        let header = Header {
            index_location: HEADER_SIZE,
            index_allocated: INITIAL_INDEX_ENTRIES,
            namelist_location: HEADER_SIZE + ENTRY_SIZE * INITIAL_INDEX_ENTRIES,
            namelist_allocated: INITIAL_NAME_BYTES / NAME_BLOCK,
            schema_version: HOOMD_SCHEMA_VERSION,
            gsd_version: GSD_VERSION,
            application: application.into(),
            schema: "hoomd".into(),
        };
        let len = header.namelist_location + INITIAL_NAME_BYTES;
        let mut options = OpenOptions::new();
        let file = options.read(true).write(true).create(true).truncate(true);
        let mut file = file.open(path).at(path)?;
        file.write_all(&header.to_bytes()).at(path)?;
        // the empty index and name list: zeros
        file.set_len(len).at(path)?;
        let (name, names) = (path.display().to_string(), Vec::new());
        let g = GsdFile {
            file,
            path: path.into(),
            name,
            header,
            names,
            len,
        };
        g.sync()?;
        Ok(Self::of(g, 0, 0))
    }

    /// Open the GSD file `path` to append frames after those it has (a run restarted from a
    /// checkpoint continues its trajectory). The file is checked as [`GsdReader::open`] checks
    /// it; a file of file layer 1.x is refused, since appending would mix name layouts.
    pub fn append(path: impl AsRef<Path>) -> Result<Self> {
        Self::append_keeping(GsdReader::open_with(path.as_ref(), true)?, None)
    }

    /// [`Self::append`] to the file `r` read, its frames from `keep` on dropped (their index
    /// entries cleared, the file cut after the data it keeps).
    fn append_keeping(r: GsdReader, keep: Option<u64>) -> Result<Self> {
        if r.g.header.gsd_version >> 16 != 2 {
            let reason = "frames are appended to GSD 2.x files only";
            return Err(malformed(&r.g.name, "header", reason));
        }
        let n = r.n_frames();
        let kept = keep.map_or(r.index.len(), |k| r.index.partition_point(|e| e.frame < k));
        let end_of_data = r.index[..kept].iter().map(|e| e.location + e.bytes()).max();
        let dropped = (r.index.len() - kept) as u64;
        let mut w = Self::of(r.g, kept as u64, keep.map_or(n, |k| k.min(n)));
        w.g.header.gsd_version = GSD_VERSION;
        w.g.write_header()?;
        if dropped > 0 {
            let h = &w.g.header;
            let new_len = [
                HEADER_SIZE,
                h.index_location + h.index_allocated * ENTRY_SIZE,
                h.namelist_location + h.namelist_allocated * NAME_BLOCK,
                end_of_data.unwrap_or(0),
            ];
            let new_len = new_len
                .into_iter()
                .max()
                .unwrap_or(HEADER_SIZE)
                .min(w.g.len);
            // the index ends at its first zero entry
            let at = h.index_location + kept as u64 * ENTRY_SIZE;
            w.g.write_at(at, &vec![0u8; (dropped * ENTRY_SIZE) as usize])?;
            w.g.file.set_len(new_len).at(&w.g.path)?;
            w.g.sync()?;
            w.g.len = new_len;
        }
        Ok(w)
    }

    /// Open the GSD file `path` to continue it after step `step`: the first frame whose
    /// `configuration/step` is after `step` and every frame after it are dropped (their index
    /// entries cleared, the file cut after the data it keeps), then frames are appended as by
    /// [`Self::append`]. A run restarted from a checkpoint of step `step` so continues the
    /// trajectory it wrote before it was killed as if it had never stopped. A frame without
    /// `configuration/step` is [`DpdError::MalformedSection`].
    pub fn resume(path: impl AsRef<Path>, step: u64) -> Result<Self> {
        let mut r = GsdReader::open_with(path.as_ref(), true)?;
        let mut keep = 0;
        for f in 0..r.n_frames() {
            let Some(at) = r.scalar::<u64>(f, "configuration/step", false)? else {
                let reason =
                    format!("frame {f} has no step: the file cannot be continued at a step");
                return Err(malformed(&r.g.name, "configuration/step", reason));
            };
            if at > step {
                break;
            }
            keep = f + 1;
        }
        Self::append_keeping(r, Some(keep))
    }

    /// Flush every frame to the disk before the next call returns (a frame is then kept even
    /// if the machine fails). Without it (the default), frames are still written in an order
    /// that survives a killed process, and the file is flushed every [`FLUSH_SECONDS`]
    /// seconds, by [`Self::flush`] and on drop (module docs).
    pub fn set_durable(&mut self, durable: bool) {
        self.durable = durable;
    }

    /// Flush every frame written so far to the disk.
    pub fn flush(&mut self) -> Result<()> {
        self.g.sync()?;
        self.flushed = Instant::now();
        Ok(())
    }

    /// Frames in the file.
    pub fn n_frames(&self) -> u64 {
        self.frames
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.g.path
    }

    /// Flush to the disk if durable (a step of the frame's order).
    fn sync(&mut self) -> Result<()> {
        if self.durable {
            self.g.sync()?;
        }
        Ok(())
    }

    /// Write one frame of the HOOMD schema.
    pub fn write_frame(&mut self, frame: &GsdFrame) -> Result<()> {
        self.write_chunks(&frame.to_chunks()?)
    }

    /// Write one frame made of `chunks` (any schema). Rejects two chunks of one name and more
    /// than 65,535 names in a file.
    pub fn write_chunks(&mut self, chunks: &[Chunk]) -> Result<()> {
        let known = self.g.names.len();
        let result = self.commit(chunks, known);
        if result.is_err() {
            // the names were not recorded in the file: forget them too
            self.g.names.truncate(known);
        }
        result
    }

    /// [`Self::write_chunks`] in the order of the module docs; the file has `known` names.
    fn commit(&mut self, chunks: &[Chunk], known: usize) -> Result<()> {
        // 1. name ids, new names
        let mut entries = Vec::with_capacity(chunks.len());
        let mut data = Vec::with_capacity(chunks.iter().map(|c| c.data.len()).sum());
        for (k, c) in chunks.iter().enumerate() {
            if chunks[..k].iter().any(|o| o.name == c.name) {
                let reason = "a frame holds one chunk of each name";
                return Err(invalid("chunk name", &c.name, reason));
            }
            if c.name.is_empty() || c.name.contains('\0') {
                let reason = "a chunk name is non-empty and has no NUL byte";
                return Err(invalid("chunk name", format!("{:?}", c.name), reason));
            }
            let names = &mut self.g.names;
            let id = names.iter().position(|n| *n == c.name).unwrap_or_else(|| {
                names.push(c.name.clone());
                names.len() - 1
            });
            if id >= usize::from(u16::MAX) {
                let reason = "a GSD file holds at most 65,535 chunk names";
                return Err(invalid("chunk name", &c.name, reason));
            }
            let entry = IndexEntry {
                frame: self.frames,
                n: c.n,
                // 2. the data, at the end of the file
                location: self.g.len + data.len() as u64,
                m: c.m,
                id: id as u16,
                kind: c.kind,
            };
            if c.data.len() as u64 != entry.bytes() {
                let (found, expected) = (c.data.len(), entry.bytes() as usize);
                return Err(DpdError::LengthMismatch {
                    name: "chunk data",
                    found,
                    expected,
                });
            }
            entries.push(entry);
            data.extend_from_slice(&c.data);
        }
        self.g.push(&data)?;
        // 3. the new names: in place while a NUL still ends the block, else a larger block
        let list = |names: &[String]| -> Vec<u8> {
            names.iter().flat_map(|n| n.bytes().chain([0])).collect()
        };
        let new_names = list(&self.g.names[known..]);
        if !new_names.is_empty() {
            let in_use: u64 = self.g.names[..known]
                .iter()
                .map(|n| n.len() as u64 + 1)
                .sum();
            let used = in_use + new_names.len() as u64;
            if used < self.g.header.namelist_allocated * NAME_BLOCK {
                let at = self.g.header.namelist_location + in_use;
                self.g.write_at(at, &new_names)?;
            } else {
                let blocks = (2 * used).div_ceil(NAME_BLOCK).max(1);
                let mut block = list(&self.g.names);
                block.resize((blocks * NAME_BLOCK) as usize, 0);
                let at = self.g.push(&block)?;
                self.sync()?;
                self.g.header.namelist_location = at;
                self.g.header.namelist_allocated = blocks;
                self.g.write_header()?;
            }
        }
        self.sync()?;
        // 4. the index entries, sorted by name id, after moving a full index
        entries.sort_by_key(|e| e.id);
        let needed = self.n_index + entries.len() as u64;
        let h = &self.g.header;
        if needed > h.index_allocated {
            let mut allocated = h.index_allocated.max(1) * 2;
            while allocated <= needed {
                allocated *= 2;
            }
            let old = self
                .g
                .block("the index", h.index_location, self.n_index, ENTRY_SIZE)?;
            let at = self.g.push(&old)?;
            self.g.len = at + allocated * ENTRY_SIZE;
            self.g.file.set_len(self.g.len).at(&self.g.path)?;
            self.sync()?;
            self.g.header.index_location = at;
            self.g.header.index_allocated = allocated;
            self.g.write_header()?;
            self.sync()?;
        }
        let bytes: Vec<u8> = entries.iter().flat_map(|e| e.to_bytes()).collect();
        let at = self.g.header.index_location + self.n_index * ENTRY_SIZE;
        self.g.write_at(at, &bytes)?;
        self.sync()?;
        self.n_index = needed;
        self.frames += 1;
        if !self.durable && self.flushed.elapsed() >= Duration::from_secs(FLUSH_SECONDS) {
            self.flush()?;
        }
        Ok(())
    }
}

impl Drop for GsdWriter {
    fn drop(&mut self) {
        let _ = self.g.file.sync_all();
    }
}

/// Reads a GSD file: the index and names at [`GsdReader::open`], chunks on demand.
#[derive(Debug)]
pub struct GsdReader {
    g: GsdFile,
    index: Vec<IndexEntry>,
}

impl GsdReader {
    /// Open `path` and check it: the magic number ([`DpdError::WrongMagic`]), the file-layer
    /// version (3.0 and later: [`DpdError::NewerVersion`]), that the index, the name list and
    /// every chunk lie inside the file ([`DpdError::Truncated`]), and the structure (a valid
    /// type, a known name, frames in order, zero flags: else [`DpdError::MalformedSection`]).
    pub fn open(path: impl AsRef<Path>) -> Result<Self> {
        Self::open_with(path.as_ref(), false)
    }

    /// [`Self::open`], the file opened for writing too if `write`.
    fn open_with(p: &Path, write: bool) -> Result<Self> {
        let name = p.display().to_string();
        let mut file = OpenOptions::new().read(true).write(write).open(p).at(p)?;
        let len = file.metadata().at(p)?.len();
        let mut head = [0u8; HEADER_SIZE as usize];
        let got = len.min(HEADER_SIZE);
        file.read_exact(&mut head[..got as usize]).at(p)?;
        expect_magic(
            &name,
            "GSD",
            &head[..got as usize],
            &GSD_MAGIC.to_le_bytes(),
        )?;
        if got < HEADER_SIZE {
            return Err(truncated(&name, "the GSD header", HEADER_SIZE, got));
        }
        let header = Header::from_bytes(&head);
        let v = header.gsd_version;
        let version = format!("{}.{}", v >> 16, v & 0xFFFF);
        if v >= 3 << 16 {
            let (what, found, supported) = ("GSD file layer".into(), version, "2.1".into());
            return Err(DpdError::NewerVersion {
                path: name,
                what,
                found,
                supported,
            });
        }
        let bad = |section: &str, reason: String| malformed(&name, section, reason);
        if v < 1 << 16 && v != 3 {
            return Err(bad(
                "header",
                format!("file-layer version {version} does not exist"),
            ));
        }
        if header.namelist_allocated == 0 {
            return Err(bad("name list", "no bytes allocated".into()));
        }
        let (at, count) = (header.namelist_location, header.namelist_allocated);
        let names = Vec::new();
        let mut g = GsdFile {
            file,
            path: p.into(),
            name: name.clone(),
            header,
            names,
            len,
        };
        let list = g.block("the name list", at, count, NAME_BLOCK)?;
        if list.last() != Some(&0) {
            return Err(bad("name list", "does not end with a NUL byte".into()));
        }
        let fields: Vec<&[u8]> = if v < 2 << 16 {
            // file layer 1.x: names in fixed 64-byte fields
            list.chunks(NAME_BLOCK as usize).map(until_nul).collect()
        } else {
            list.split(|&c| c == 0).collect()
        };
        for f in fields.into_iter().take_while(|f| !f.is_empty()) {
            let k = g.names.len();
            let s = std::str::from_utf8(f)
                .map_err(|_| bad("name list", format!("name {k} is not UTF-8")))?;
            g.names.push(s.into());
        }
        if g.header.index_allocated == 0 {
            return Err(bad("index", "no entries allocated".into()));
        }
        let (at, count) = (g.header.index_location, g.header.index_allocated);
        let raw = g.block("the index", at, count, ENTRY_SIZE)?;
        let mut index: Vec<IndexEntry> = Vec::new();
        for (k, b) in raw.chunks_exact(ENTRY_SIZE as usize).enumerate() {
            let word = |at: usize| u64::from_le_bytes(le(b, at));
            if word(16) == 0 {
                break;
            }
            let error = |reason: String| bad("index", format!("entry {k}: {reason}"));
            let kind =
                GsdType::from_id(b[30]).ok_or_else(|| error(format!("unknown type {}", b[30])))?;
            if b[31] != 0 {
                return Err(error(format!("flags {} (must be 0)", b[31])));
            }
            let (m, id) = (u32::from_le_bytes(le(b, 24)), u16::from_le_bytes(le(b, 28)));
            let e = IndexEntry {
                frame: word(0),
                n: word(8),
                location: word(16),
                m,
                id,
                kind,
            };
            let Some(chunk) = g.names.get(usize::from(id)) else {
                return Err(error(format!("name id {id} of {} names", g.names.len())));
            };
            if let Some(last) = index.last().filter(|l| e.frame < l.frame) {
                return Err(error(format!(
                    "frame {} after frame {}",
                    e.frame, last.frame
                )));
            }
            let values =
                (e.n.checked_mul(u64::from(m))).ok_or_else(|| error("size overflows".into()))?;
            let end = values.checked_mul(kind.size());
            let end = end.and_then(|b| b.checked_add(e.location));
            if end.is_none_or(|end| end > len) {
                let what = format!("chunk `{chunk}` of frame {}", e.frame);
                return Err(truncated(&name, what, end.unwrap_or(u64::MAX), len));
            }
            index.push(e);
        }
        Ok(Self { g, index })
    }

    /// Frames in the file.
    pub fn n_frames(&self) -> u64 {
        self.index.last().map_or(0, |e| e.frame + 1)
    }

    /// The application that wrote the file.
    pub fn application(&self) -> &str {
        &self.g.header.application
    }

    /// The schema (`"hoomd"`) and its version as `(major, minor)`.
    pub fn schema(&self) -> (&str, (u32, u32)) {
        let v = self.g.header.schema_version;
        (&self.g.header.schema, (v >> 16, v & 0xFFFF))
    }

    /// The file-layer version as `(major, minor)`.
    pub fn file_version(&self) -> (u32, u32) {
        let v = self.g.header.gsd_version;
        (v >> 16, v & 0xFFFF)
    }

    /// Every chunk name in the file.
    pub fn chunk_names(&self) -> &[String] {
        &self.g.names
    }

    /// The index entries, in file order.
    pub fn index(&self) -> &[IndexEntry] {
        &self.index
    }

    /// The entry of chunk `name` in frame `frame`, if the frame has it.
    pub fn find(&self, frame: u64, name: &str) -> Option<&IndexEntry> {
        let id = self.g.names.iter().position(|n| n == name)?;
        let start = self.index.partition_point(|e| e.frame < frame);
        let mut entries = self.index[start..].iter().take_while(|e| e.frame == frame);
        entries.find(|e| usize::from(e.id) == id)
    }

    /// Chunk `name` of frame `frame`, `None` if the frame does not have it.
    pub fn read_chunk(&mut self, frame: u64, name: &str) -> Result<Option<Chunk>> {
        let Some(&e) = self.find(frame, name) else {
            return Ok(None);
        };
        // inside the file: checked at open
        let data = self.g.block(name, e.location, e.bytes(), 1)?;
        let (name, kind, n, m) = (name.into(), e.kind, e.n, e.m);
        Ok(Some(Chunk {
            name,
            kind,
            n,
            m,
            data,
        }))
    }

    /// The values and shape of chunk `name` of `frame`, or of frame 0 when `frame` leaves it
    /// out and `inherit` (the schema's rule for chunks left out, which holds when frame 0 has
    /// as many particles), `None` without the chunk.
    fn values<T: ChunkValue>(
        &mut self,
        frame: u64,
        name: &str,
        inherit: bool,
    ) -> Result<Option<(Vec<T>, u64, u32)>> {
        let c = match self.read_chunk(frame, name)? {
            None if frame > 0 && inherit => self.read_chunk(0, name)?,
            c => c,
        };
        c.map(|c| Ok((c.values::<T>(&self.g.name)?, c.n, c.m)))
            .transpose()
    }

    /// The first value of [`Self::values`].
    fn scalar<T: ChunkValue>(
        &mut self,
        frame: u64,
        name: &str,
        inherit: bool,
    ) -> Result<Option<T>> {
        let v = self.values::<T>(frame, name, inherit)?;
        Ok(v.and_then(|(v, ..)| v.first().copied()))
    }

    /// Per-particle chunk `name` of [`Self::values`]: `n` rows of `m` values (else
    /// [`DpdError::MalformedSection`]), or `n` rows of `default`.
    fn per_particle<T: ChunkValue>(
        &mut self,
        frame: u64,
        name: &str,
        (n, m, inherit): (u64, u32, bool),
        default: T,
    ) -> Result<Vec<T>> {
        match self.values::<T>(frame, name, inherit)? {
            Some((v, rows, cols)) if (rows, cols) == (n, m) => Ok(v),
            Some((_, rows, cols)) => {
                let reason = format!("{rows} x {cols}, expected {n} x {m}");
                Err(malformed(&self.g.name, name, reason))
            }
            None => Ok(vec![default; (n * u64::from(m)) as usize]),
        }
    }

    /// Frame `frame` in the HOOMD schema, chunks that the frame leaves out taken from frame 0
    /// and then the schema's defaults. Errors: no such frame, a chunk of another type or size
    /// than the schema's ([`DpdError::MalformedSection`]).
    pub fn read_frame(&mut self, frame: u64) -> Result<GsdFrame> {
        if frame >= self.n_frames() {
            return Err(invalid("frame", frame, "beyond the last frame of the file"));
        }
        let n_here = self.scalar::<u32>(frame, "particles/N", false)?;
        let n_first = self.scalar::<u32>(0, "particles/N", false)?;
        let n = n_here.or(n_first).unwrap_or(0);
        let same_n = frame == 0 || n_first.unwrap_or(0) == n;
        let step = self.scalar::<u64>(frame, "configuration/step", false)?;
        let dimensions = self.scalar::<u8>(frame, "configuration/dimensions", true)?;
        let cell = match self.values::<f32>(frame, "configuration/box", true)? {
            Some((v, ..)) => <[f32; 6]>::try_from(v.as_slice()).map_err(|_| {
                let reason = format!("{} values, not 6", v.len());
                malformed(&self.g.name, "configuration/box", reason)
            })?,
            None => [1.0, 1.0, 1.0, 0.0, 0.0, 0.0],
        };
        let types = match self.values::<i8>(frame, "particles/types", true)? {
            Some((v, _, m)) => (v.chunks(m.max(1) as usize))
                .map(|row| {
                    let row: Vec<u8> = row.iter().map(|&b| b as u8).collect();
                    String::from_utf8_lossy(until_nul(&row)).into_owned()
                })
                .collect(),
            None => vec!["A".to_string()],
        };
        let (n1, n3) = ((u64::from(n), 1, same_n), (u64::from(n), 3, same_n));
        let typeid = self.per_particle(frame, "particles/typeid", n1, 0u32)?;
        let body = self.per_particle(frame, "particles/body", n1, -1i32)?;
        let position = rows(self.per_particle(frame, "particles/position", n3, 0f32)?);
        let velocity = rows(self.per_particle(frame, "particles/velocity", n3, 0f32)?);
        let image = rows(self.per_particle(frame, "particles/image", n3, 0i32)?);
        let mut log = Vec::new();
        let names: Vec<String> = self
            .g
            .names
            .iter()
            .filter(|s| s.starts_with("log/"))
            .cloned()
            .collect();
        for name in names {
            if let Some(c) = self.read_chunk(frame, &name)? {
                let (rows, columns, values) = (c.n, c.m, c.to_f64s(&self.g.name)?);
                log.push(LogEntry {
                    name,
                    rows,
                    columns,
                    values,
                });
            }
        }
        Ok(GsdFrame {
            step: step.unwrap_or(0),
            dimensions: dimensions.unwrap_or(3),
            cell,
            types,
            typeid,
            body,
            position,
            velocity,
            image,
            log,
        })
    }
}

/// Rows of three.
fn rows<T: Copy>(v: Vec<T>) -> Vec<[T; 3]> {
    v.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect()
}
