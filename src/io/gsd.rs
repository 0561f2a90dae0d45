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

use super::{hex, io_error, malformed};
use crate::error::{invalid, DpdError, Result};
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

/// The type of a chunk's values (the GSD type ids).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GsdType {
    /// `uint8`
    U8 = 1,
    /// `uint16`
    U16 = 2,
    /// `uint32`
    U32 = 3,
    /// `uint64`
    U64 = 4,
    /// `int8`
    I8 = 5,
    /// `int16`
    I16 = 6,
    /// `int32`
    I32 = 7,
    /// `int64`
    I64 = 8,
    /// `float32`
    F32 = 9,
    /// `float64`
    F64 = 10,
    /// UTF-8 characters (file layer 2.1)
    Character = 11,
}

impl GsdType {
    /// Every type, in id order.
    const ALL: [GsdType; 11] = [
        Self::U8,
        Self::U16,
        Self::U32,
        Self::U64,
        Self::I8,
        Self::I16,
        Self::I32,
        Self::I64,
        Self::F32,
        Self::F64,
        Self::Character,
    ];

    /// Bytes per value.
    pub fn size(self) -> u64 {
        [1, 2, 4, 8, 1, 2, 4, 8, 4, 8, 1][self as usize - 1]
    }

    /// The type of id `id`, if there is one.
    pub fn from_id(id: u8) -> Option<Self> {
        Self::ALL.get(usize::from(id).checked_sub(1)?).copied()
    }
}

/// A number type a [`Chunk`] holds: `u8` to `u64`, `i8` to `i64`, `f32`, `f64`.
pub trait ChunkValue: Copy {
    /// Its GSD type.
    const KIND: GsdType;
    /// The value of its little-endian bytes (`KIND.size()` of them).
    fn from_le(bytes: &[u8]) -> Self;
    /// Its little-endian bytes, appended to `out`.
    fn put_le(self, out: &mut Vec<u8>);
    /// As an `f64` (rounded beyond 2^53).
    fn to_f64(self) -> f64;
}

macro_rules! chunk_value {
    ($($t:ty => $kind:ident),*) => {$(
        impl ChunkValue for $t {
            const KIND: GsdType = GsdType::$kind;
            fn from_le(bytes: &[u8]) -> Self {
                Self::from_le_bytes(le(bytes, 0))
            }
            fn put_le(self, out: &mut Vec<u8>) {
                out.extend_from_slice(&self.to_le_bytes());
            }
            fn to_f64(self) -> f64 {
                self as f64
            }
        }
    )*};
}

chunk_value!(u8 => U8, u16 => U16, u32 => U32, u64 => U64, i8 => I8, i16 => I16, i32 => I32,
    i64 => I64, f32 => F32, f64 => F64);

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
        Self {
            name: name.into(),
            kind: T::KIND,
            n: values.len() as u64 / u64::from(m.max(1)),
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

    /// Any numeric chunk as `f64` (log values of any type).
    pub fn to_f64s(&self, path: &str) -> Result<Vec<f64>> {
        fn all<T: ChunkValue>(c: &Chunk, path: &str) -> Result<Vec<f64>> {
            Ok(c.values::<T>(path)?.into_iter().map(T::to_f64).collect())
        }
        match self.kind {
            GsdType::U8 => all::<u8>(self, path),
            GsdType::U16 => all::<u16>(self, path),
            GsdType::U32 => all::<u32>(self, path),
            GsdType::U64 => all::<u64>(self, path),
            GsdType::I8 => all::<i8>(self, path),
            GsdType::I16 => all::<i16>(self, path),
            GsdType::I32 => all::<i32>(self, path),
            GsdType::I64 => all::<i64>(self, path),
            GsdType::F32 => all::<f32>(self, path),
            GsdType::F64 => all::<f64>(self, path),
            GsdType::Character => Err(malformed(
                path,
                &self.name,
                "type Character is not read as numbers",
            )),
        }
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
        Self {
            name: format!("log/{name}"),
            rows: values.len() as u64,
            columns: 1,
            values: values.to_vec(),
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
        self.log
            .iter()
            .find(|e| e.name.strip_prefix("log/") == Some(name))
    }

    /// The chunks of the frame. Rejects arrays of unequal lengths, no types, a type id
    /// without a type, a type name with a NUL, a log entry that is not `log/...` or whose
    /// values are not `rows x columns`.
    pub fn to_chunks(&self) -> Result<Vec<Chunk>> {
        let n = self.position.len();
        for (name, len) in [
            ("velocity", self.velocity.len()),
            ("typeid", self.typeid.len()),
            ("body", self.body.len()),
            ("image", self.image.len()),
        ] {
            if len != n {
                return Err(DpdError::LengthMismatch {
                    name,
                    found: len,
                    expected: n,
                });
            }
        }
        let n32 = u32::try_from(n)
            .map_err(|_| invalid("particles/N", n, "the HOOMD schema stores N as uint32"))?;
        super::frames::check_type_names(&self.types)?;
        if let Some(&t) = self
            .typeid
            .iter()
            .find(|&&t| t as usize >= self.types.len())
        {
            let reason = "every type id must name one of the frame's types";
            return Err(invalid("typeid", t, reason));
        }
        let width = self.types.iter().map(|t| t.len()).max().unwrap_or(0) + 1;
        let mut names = vec![0i8; width * self.types.len()];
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
            let ok = e.name.starts_with("log/")
                && e.name.len() > 4
                && e.columns > 0
                && e.rows.checked_mul(u64::from(e.columns)) == Some(e.values.len() as u64);
            if !ok {
                let value = format!(
                    "{} ({} x {}, {} values)",
                    e.name,
                    e.rows,
                    e.columns,
                    e.values.len()
                );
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
        let mut b = Vec::with_capacity(ENTRY_SIZE as usize);
        for v in [self.frame, self.n, self.location] {
            b.extend_from_slice(&v.to_le_bytes());
        }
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
        let name = |at: usize| {
            let field = &b[at..at + 64];
            let end = field.iter().position(|&c| c == 0).unwrap_or(64);
            String::from_utf8_lossy(&field[..end]).into_owned()
        };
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

/// Writes a GSD file frame by frame (module docs: the order that keeps it valid).
#[derive(Debug)]
pub struct GsdWriter {
    file: File,
    path: PathBuf,
    header: Header,
    /// Index entries in use.
    n_index: u64,
    /// Names in the name list, in id order.
    names: Vec<String>,
    /// Bytes of the name list in use.
    names_bytes: u64,
    file_len: u64,
    frames: u64,
    durable: bool,
    /// When the file was last flushed to the disk.
    flushed: Instant,
}

impl GsdWriter {
    /// Create (or overwrite) the GSD file `path` with the HOOMD schema, naming `application` as
    /// its writer (at most 63 bytes are kept).
    pub fn create(path: impl AsRef<Path>, application: &str) -> Result<Self> {
        let path = path.as_ref().to_path_buf();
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
        let file_len = header.namelist_location + INITIAL_NAME_BYTES;
        let e = |err: std::io::Error| io_error(&path, &err);
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(true)
            .open(&path)
            .map_err(e)?;
        file.write_all(&header.to_bytes()).map_err(e)?;
        // the empty index and name list: zeros
        file.set_len(file_len).map_err(e)?;
        file.sync_all().map_err(e)?;
        Ok(Self {
            file,
            header,
            n_index: 0,
            names: Vec::new(),
            names_bytes: 0,
            file_len,
            frames: 0,
            durable: false,
            flushed: Instant::now(),
            path,
        })
    }

    /// Open the GSD file `path` to append frames after those it has (a run restarted from a
    /// checkpoint continues its trajectory). The file is checked as [`GsdReader::open`] checks
    /// it; a file of file layer 1.x is refused, since appending would mix name layouts.
    pub fn append(path: impl AsRef<Path>) -> Result<Self> {
        Self::append_keeping(GsdReader::open(path.as_ref())?, None)
    }

    /// [`Self::append`] to the file `reader` read, its frames from `keep` on dropped (their
    /// index entries cleared, the file cut after the data it keeps).
    fn append_keeping(reader: GsdReader, keep: Option<u64>) -> Result<Self> {
        if reader.header.gsd_version >> 16 != 2 {
            let reason = "frames are appended to GSD 2.x files only";
            return Err(malformed(&reader.path, "header", reason));
        }
        let path = PathBuf::from(&reader.path);
        let file = OpenOptions::new()
            .read(true)
            .write(true)
            .open(&path)
            .map_err(|e| io_error(&path, &e))?;
        let mut header = reader.header.clone();
        header.gsd_version = GSD_VERSION;
        let mut w = Self {
            file,
            path,
            n_index: reader.index.len() as u64,
            names_bytes: reader.names.iter().map(|n| n.len() as u64 + 1).sum(),
            names: reader.names,
            file_len: reader.file_len,
            frames: reader.index.last().map_or(0, |e| e.frame + 1),
            durable: false,
            flushed: Instant::now(),
            header,
        };
        w.write_header()?;
        let Some(keep) = keep else { return Ok(w) };
        let kept = reader.index.partition_point(|e| e.frame < keep);
        let dropped = (reader.index.len() - kept) as u64;
        if dropped > 0 {
            let h = &w.header;
            let end_of_data = reader.index[..kept]
                .iter()
                .map(|e| e.location + e.bytes())
                .max()
                .unwrap_or(0);
            let new_len = [
                HEADER_SIZE,
                h.index_location + h.index_allocated * ENTRY_SIZE,
                h.namelist_location + h.namelist_allocated * NAME_BLOCK,
                end_of_data,
            ]
            .into_iter()
            .max()
            .unwrap_or(HEADER_SIZE)
            .min(reader.file_len);
            // the index ends at its first zero entry
            let at = h.index_location + kept as u64 * ENTRY_SIZE;
            w.write_at(at, &vec![0u8; (dropped * ENTRY_SIZE) as usize])?;
            w.file.set_len(new_len).map_err(|e| w.io(e))?;
            w.file.sync_all().map_err(|e| w.io(e))?;
            (w.n_index, w.file_len, w.frames) = (kept as u64, new_len, keep);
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
        let mut reader = GsdReader::open(path.as_ref())?;
        let mut keep = 0;
        for f in 0..reader.n_frames() {
            let at = match reader.read_chunk(f, "configuration/step")? {
                Some(c) => c.values::<u64>(&reader.path)?.first().copied(),
                None => None,
            };
            let at = at.ok_or_else(|| {
                let reason =
                    format!("frame {f} has no step: the file cannot be continued at a step");
                malformed(&reader.path, "configuration/step", reason)
            })?;
            if at > step {
                break;
            }
            keep = f + 1;
        }
        Self::append_keeping(reader, Some(keep))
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
        self.file.sync_all().map_err(|e| self.io(e))?;
        self.flushed = Instant::now();
        Ok(())
    }

    /// Frames in the file.
    pub fn n_frames(&self) -> u64 {
        self.frames
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn io(&self, e: std::io::Error) -> DpdError {
        io_error(&self.path, &e)
    }

    fn write_at(&mut self, at: u64, bytes: &[u8]) -> Result<()> {
        let r = self.file.seek(SeekFrom::Start(at));
        r.and_then(|_| self.file.write_all(bytes))
            .map_err(|e| self.io(e))
    }

    /// Flush to the disk if durable (a step of the frame's order).
    fn sync(&mut self) -> Result<()> {
        if self.durable {
            self.file.sync_all().map_err(|e| self.io(e))?;
        }
        Ok(())
    }

    fn write_header(&mut self) -> Result<()> {
        let h = self.header.to_bytes();
        self.write_at(0, &h)
    }

    /// `bytes` at the end of the file; returns where they start.
    fn push(&mut self, bytes: &[u8]) -> Result<u64> {
        let at = self.file_len;
        self.write_at(at, bytes)?;
        self.file_len += bytes.len() as u64;
        Ok(at)
    }

    /// Write one frame of the HOOMD schema.
    pub fn write_frame(&mut self, frame: &GsdFrame) -> Result<()> {
        self.write_chunks(&frame.to_chunks()?)
    }

    /// Write one frame made of `chunks` (any schema). Rejects two chunks of one name and more
    /// than 65,535 names in a file.
    pub fn write_chunks(&mut self, chunks: &[Chunk]) -> Result<()> {
        // 1. name ids, new names
        let known = self.names.len();
        let result = self.commit(chunks);
        if result.is_err() {
            // the names were not recorded in the file: forget them too
            self.names.truncate(known);
        }
        result
    }

    fn commit(&mut self, chunks: &[Chunk]) -> Result<()> {
        let known = self.names.len();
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
            let entry = IndexEntry {
                frame: self.frames,
                n: c.n,
                // 2. the data, at the end of the file
                location: self.file_len + data.len() as u64,
                m: c.m,
                id: 0,
                kind: c.kind,
            };
            if c.data.len() as u64 != entry.bytes() {
                return Err(DpdError::LengthMismatch {
                    name: "chunk data",
                    found: c.data.len(),
                    expected: entry.bytes() as usize,
                });
            }
            let id = match self.names.iter().position(|n| *n == c.name) {
                Some(id) => id,
                None => {
                    self.names.push(c.name.clone());
                    self.names.len() - 1
                }
            };
            if id >= usize::from(u16::MAX) {
                let reason = "a GSD file holds at most 65,535 chunk names";
                return Err(invalid("chunk name", &c.name, reason));
            }
            entries.push(IndexEntry {
                id: id as u16,
                ..entry
            });
            data.extend_from_slice(&c.data);
        }
        self.push(&data)?;
        // 3. the new names: in place while a NUL still ends the block, else a larger block
        let new_names: Vec<u8> = self.names[known..]
            .iter()
            .flat_map(|n| n.bytes().chain([0]))
            .collect();
        if !new_names.is_empty() {
            let capacity = self.header.namelist_allocated * NAME_BLOCK;
            let used = self.names_bytes + new_names.len() as u64;
            if used < capacity {
                let at = self.header.namelist_location + self.names_bytes;
                self.write_at(at, &new_names)?;
            } else {
                let blocks = (2 * used).div_ceil(NAME_BLOCK).max(1);
                let mut block: Vec<u8> = self
                    .names
                    .iter()
                    .flat_map(|n| n.bytes().chain([0]))
                    .collect();
                block.resize((blocks * NAME_BLOCK) as usize, 0);
                let at = self.push(&block)?;
                self.sync()?;
                self.header.namelist_location = at;
                self.header.namelist_allocated = blocks;
                self.write_header()?;
            }
            self.names_bytes = used;
        }
        self.sync()?;
        // 4. the index entries, sorted by name id, after moving a full index
        entries.sort_by_key(|e| e.id);
        let needed = self.n_index + entries.len() as u64;
        if needed > self.header.index_allocated {
            let mut allocated = self.header.index_allocated.max(1) * 2;
            while allocated <= needed {
                allocated *= 2;
            }
            let mut old = vec![0u8; (self.n_index * ENTRY_SIZE) as usize];
            let r = self.file.seek(SeekFrom::Start(self.header.index_location));
            r.and_then(|_| self.file.read_exact(&mut old))
                .map_err(|e| self.io(e))?;
            let at = self.push(&old)?;
            self.file_len = at + allocated * ENTRY_SIZE;
            self.file.set_len(self.file_len).map_err(|e| self.io(e))?;
            self.sync()?;
            self.header.index_location = at;
            self.header.index_allocated = allocated;
            self.write_header()?;
            self.sync()?;
        }
        let bytes: Vec<u8> = entries.iter().flat_map(|e| e.to_bytes()).collect();
        let at = self.header.index_location + self.n_index * ENTRY_SIZE;
        self.write_at(at, &bytes)?;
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
        let _ = self.file.sync_all();
    }
}

/// Reads a GSD file: the index and names at [`GsdReader::open`], chunks on demand.
#[derive(Debug)]
pub struct GsdReader {
    file: File,
    path: String,
    header: Header,
    names: Vec<String>,
    index: Vec<IndexEntry>,
    file_len: u64,
}

impl GsdReader {
    /// Open `path` and check it: the magic number ([`DpdError::WrongMagic`]), the file-layer
    /// version (3.0 and later: [`DpdError::NewerVersion`]), that the index, the name list and
    /// every chunk lie inside the file ([`DpdError::Truncated`]), and the structure (a valid
    /// type, a known name, frames in order, zero flags: else [`DpdError::MalformedSection`]).
    pub fn open(path: impl AsRef<Path>) -> Result<Self> {
        let p = path.as_ref();
        let name = p.display().to_string();
        let e = |err: std::io::Error| io_error(p, &err);
        let mut file = File::open(p).map_err(e)?;
        let file_len = file.metadata().map_err(e)?.len();
        let mut head = [0u8; HEADER_SIZE as usize];
        let got = read_up_to(&mut file, &mut head).map_err(e)?;
        let k = got.min(8);
        if head[..k] != GSD_MAGIC.to_le_bytes()[..k] {
            let found = hex(&head[..k]);
            return Err(DpdError::WrongMagic {
                path: name,
                format: "GSD",
                found,
            });
        }
        let truncated = |what: String, needed: u64, found: u64| DpdError::Truncated {
            path: name.clone(),
            what,
            needed,
            found,
        };
        if (got as u64) < HEADER_SIZE {
            return Err(truncated("the GSD header".into(), HEADER_SIZE, got as u64));
        }
        let header = Header::from_bytes(&head);
        let v = header.gsd_version;
        let version = format!("{}.{}", v >> 16, v & 0xFFFF);
        if v >= 3 << 16 {
            return Err(DpdError::NewerVersion {
                path: name,
                what: "GSD file layer".into(),
                found: version,
                supported: "2.1".into(),
            });
        }
        let bad = |section: &str, reason: String| malformed(&name, section, reason);
        if v < 1 << 16 && v != 3 {
            let reason = format!("file-layer version {version} does not exist");
            return Err(bad("header", reason));
        }
        // the bytes of `count` items of `size` at `at`, which must lie inside the file
        let mut block = |what: &str, at: u64, count: u64, size: u64| -> Result<Vec<u8>> {
            let end = count.checked_mul(size).and_then(|b| b.checked_add(at));
            match end {
                Some(end) if end <= file_len => {
                    let mut b = vec![0u8; (count * size) as usize];
                    let r = file.seek(SeekFrom::Start(at));
                    r.and_then(|_| file.read_exact(&mut b)).map_err(e)?;
                    Ok(b)
                }
                _ => Err(truncated(what.into(), end.unwrap_or(u64::MAX), file_len)),
            }
        };
        if header.namelist_allocated == 0 {
            return Err(bad("name list", "no bytes allocated".into()));
        }
        let (at, count) = (header.namelist_location, header.namelist_allocated);
        let list = block("the name list", at, count, NAME_BLOCK)?;
        if list.last() != Some(&0) {
            return Err(bad("name list", "does not end with a NUL byte".into()));
        }
        let mut names = Vec::new();
        let mut at = 0usize;
        while at < list.len() && list[at] != 0 {
            let end = at
                + list[at..]
                    .iter()
                    .position(|&c| c == 0)
                    .unwrap_or(list.len() - at);
            let s = std::str::from_utf8(&list[at..end])
                .map_err(|_| bad("name list", format!("name {} is not UTF-8", names.len())))?;
            names.push(s.to_string());
            // file layer 1.x: names in fixed 64-byte fields
            at = if v < 2 << 16 {
                at + NAME_BLOCK as usize
            } else {
                end + 1
            };
        }
        if header.index_allocated == 0 {
            return Err(bad("index", "no entries allocated".into()));
        }
        let (at, count) = (header.index_location, header.index_allocated);
        let raw = block("the index", at, count, ENTRY_SIZE)?;
        let mut index: Vec<IndexEntry> = Vec::new();
        for (k, b) in raw.chunks_exact(ENTRY_SIZE as usize).enumerate() {
            let word = |at: usize| u64::from_le_bytes(le(b, at));
            if word(16) == 0 {
                break;
            }
            let entry_error = |reason: String| bad("index", format!("entry {k}: {reason}"));
            let kind = GsdType::from_id(b[30])
                .ok_or_else(|| entry_error(format!("unknown type {}", b[30])))?;
            if b[31] != 0 {
                return Err(entry_error(format!("flags {} (must be 0)", b[31])));
            }
            let e = IndexEntry {
                frame: word(0),
                n: word(8),
                location: word(16),
                m: u32::from_le_bytes(le(b, 24)),
                id: u16::from_le_bytes(le(b, 28)),
                kind,
            };
            let chunk_name = names
                .get(usize::from(e.id))
                .ok_or_else(|| entry_error(format!("name id {} of {} names", e.id, names.len())))?;
            if let Some(last) = index.last().filter(|l| e.frame < l.frame) {
                let reason = format!("frame {} after frame {}", e.frame, last.frame);
                return Err(entry_error(reason));
            }
            let values = (e.n.checked_mul(u64::from(e.m)))
                .ok_or_else(|| entry_error("size overflows".into()))?;
            let end = values.checked_mul(kind.size());
            let end = end.and_then(|b| b.checked_add(e.location));
            if end.is_none_or(|end| end > file_len) {
                let what = format!("chunk `{chunk_name}` of frame {}", e.frame);
                return Err(truncated(what, end.unwrap_or(u64::MAX), file_len));
            }
            index.push(e);
        }
        Ok(Self {
            file,
            path: name,
            header,
            names,
            index,
            file_len,
        })
    }

    /// Frames in the file.
    pub fn n_frames(&self) -> u64 {
        self.index.last().map_or(0, |e| e.frame + 1)
    }

    /// The application that wrote the file.
    pub fn application(&self) -> &str {
        &self.header.application
    }

    /// The schema (`"hoomd"`) and its version as `(major, minor)`.
    pub fn schema(&self) -> (&str, (u32, u32)) {
        let v = self.header.schema_version;
        (&self.header.schema, (v >> 16, v & 0xFFFF))
    }

    /// The file-layer version as `(major, minor)`.
    pub fn file_version(&self) -> (u32, u32) {
        let v = self.header.gsd_version;
        (v >> 16, v & 0xFFFF)
    }

    /// Every chunk name in the file.
    pub fn chunk_names(&self) -> &[String] {
        &self.names
    }

    /// The index entries, in file order.
    pub fn index(&self) -> &[IndexEntry] {
        &self.index
    }

    /// The entry of chunk `name` in frame `frame`, if the frame has it.
    pub fn find(&self, frame: u64, name: &str) -> Option<&IndexEntry> {
        let id = self.names.iter().position(|n| n == name)?;
        let start = self.index.partition_point(|e| e.frame < frame);
        self.index[start..]
            .iter()
            .take_while(|e| e.frame == frame)
            .find(|e| usize::from(e.id) == id)
    }

    /// Chunk `name` of frame `frame`, `None` if the frame does not have it.
    pub fn read_chunk(&mut self, frame: u64, name: &str) -> Result<Option<Chunk>> {
        let Some(&e) = self.find(frame, name) else {
            return Ok(None);
        };
        // inside the file: checked at open
        let mut data = vec![0u8; e.bytes() as usize];
        let r = self.file.seek(SeekFrom::Start(e.location));
        r.and_then(|_| self.file.read_exact(&mut data))
            .map_err(|err| io_error(Path::new(&self.path), &err))?;
        Ok(Some(Chunk {
            name: name.into(),
            kind: e.kind,
            n: e.n,
            m: e.m,
            data,
        }))
    }

    /// Chunk `name` of `frame`, or of frame 0 when `frame` does not have it and frame 0 has as
    /// many particles (`same_n`, the schema's rule for chunks left out), or `None`.
    fn chunk_or_first(&mut self, frame: u64, name: &str, same_n: bool) -> Result<Option<Chunk>> {
        match self.read_chunk(frame, name)? {
            None if frame > 0 && same_n => self.read_chunk(0, name),
            c => Ok(c),
        }
    }

    /// The values of [`Self::chunk_or_first`], `None` without the chunk.
    fn values_or_first<T: ChunkValue>(
        &mut self,
        frame: u64,
        name: &str,
        same_n: bool,
    ) -> Result<Option<Vec<T>>> {
        let c = self.chunk_or_first(frame, name, same_n)?;
        c.map(|c| c.values::<T>(&self.path)).transpose()
    }

    /// The first value of chunk `name` of `frame` (or of frame 0, `same_n`).
    fn scalar<T: ChunkValue>(&mut self, frame: u64, name: &str, same_n: bool) -> Result<Option<T>> {
        let v = self.values_or_first::<T>(frame, name, same_n)?;
        Ok(v.and_then(|v| v.first().copied()))
    }

    /// Per-particle chunk `name` of `frame` (or of frame 0, `same_n`): `n` rows of `m` values
    /// (else [`DpdError::MalformedSection`]), or `n` rows of `default`.
    fn per_particle<T: ChunkValue>(
        &mut self,
        frame: u64,
        name: &str,
        (n, m, same_n): (usize, usize, bool),
        default: T,
    ) -> Result<Vec<T>> {
        match self.chunk_or_first(frame, name, same_n)? {
            Some(c) if c.n as usize == n && c.m as usize == m => c.values(&self.path),
            Some(c) => {
                let reason = format!("{} x {}, expected {n} x {m}", c.n, c.m);
                Err(malformed(&self.path, name, reason))
            }
            None => Ok(vec![default; n * m]),
        }
    }

    /// Frame `frame` in the HOOMD schema, chunks that the frame leaves out taken from frame 0
    /// and then the schema's defaults. Errors: no such frame, a chunk of another type or size
    /// than the schema's ([`DpdError::MalformedSection`]).
    pub fn read_frame(&mut self, frame: u64) -> Result<GsdFrame> {
        if frame >= self.n_frames() {
            let reason = "beyond the last frame of the file";
            return Err(invalid("frame", frame, reason));
        }
        let n_here = self.scalar::<u32>(frame, "particles/N", false)?;
        let n_first = self.scalar::<u32>(0, "particles/N", false)?;
        let n = n_here.or(n_first).unwrap_or(0);
        let same_n = frame == 0 || n_first.unwrap_or(0) == n;
        let step = self.scalar::<u64>(frame, "configuration/step", false)?;
        let dimensions = self.scalar::<u8>(frame, "configuration/dimensions", true)?;
        let cell = match self.values_or_first::<f32>(frame, "configuration/box", true)? {
            Some(v) => <[f32; 6]>::try_from(v.as_slice()).map_err(|_| {
                let reason = format!("{} values, not 6", v.len());
                malformed(&self.path, "configuration/box", reason)
            })?,
            None => [1.0, 1.0, 1.0, 0.0, 0.0, 0.0],
        };
        let types = match self.chunk_or_first(frame, "particles/types", true)? {
            Some(c) => (c.values::<i8>(&self.path)?)
                .chunks(c.m.max(1) as usize)
                .map(|row| {
                    let row: Vec<u8> = row.iter().map(|&b| b as u8).collect();
                    let end = row.iter().position(|&b| b == 0).unwrap_or(row.len());
                    String::from_utf8_lossy(&row[..end]).into_owned()
                })
                .collect(),
            None => vec!["A".to_string()],
        };
        let (n1, n3) = ((n as usize, 1, same_n), (n as usize, 3, same_n));
        let typeid = self.per_particle(frame, "particles/typeid", n1, 0u32)?;
        let body = self.per_particle(frame, "particles/body", n1, -1i32)?;
        let position = rows(self.per_particle(frame, "particles/position", n3, 0f32)?);
        let velocity = rows(self.per_particle(frame, "particles/velocity", n3, 0f32)?);
        let image = rows(self.per_particle(frame, "particles/image", n3, 0i32)?);
        let mut log = Vec::new();
        let names: Vec<String> = self
            .names
            .iter()
            .filter(|s| s.starts_with("log/"))
            .cloned()
            .collect();
        for name in names {
            if let Some(c) = self.read_chunk(frame, &name)? {
                log.push(LogEntry {
                    values: c.to_f64s(&self.path)?,
                    name,
                    rows: c.n,
                    columns: c.m,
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

/// Read as many bytes as there are, up to `buf.len()`.
fn read_up_to(file: &mut File, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut got = 0;
    while got < buf.len() {
        match file.read(&mut buf[got..])? {
            0 => break,
            n => got += n,
        }
    }
    Ok(got)
}
