//! The checkpoint container: a versioned binary file of named sections with a magic number and
//! a checksum, written atomically.
//!
//! A component writes its state into a section ([`Checkpoint::put`], any `serde` type,
//! encoded with [`encode`]; or raw bytes through [`Checkpoint::put_section`]) and reads it back
//! by name; the container knows nothing of what a section holds. The encoding is postcard's
//! (a compact, documented serde format): every `f64` is its eight little-endian bytes, so a
//! state read back is the state saved, bit for bit.
//!
//! # Format (version 2)
//!
//! | offset | size | field |
//! |---|---|---|
//! | 0 | 8 | magic number `b"DPDCKPT\0"` ([`CHECKPOINT_MAGIC`]) |
//! | 8 | 4 | format version, `u32` little-endian ([`CHECKPOINT_VERSION`]) |
//! | 12 | 4 | flags, `u32`, 0 |
//! | 16 | 8 | length of the whole file in bytes, checksum included, `u64` |
//! | 24 | | the header and the sections, one postcard value: writer (string), dimension (`u32`), counts (name, `u64`), sections (name, kind, layout version `u32`, bytes) |
//! | end - 4 | 4 | CRC-32 (IEEE 802.3, the polynomial of zlib and PNG) of every byte before it |
//!
//! Python's `zlib.crc32` of all but the last four bytes equals the stored checksum. Version 1
//! (hand-written sections, before the state went through serde) is refused by name.
//!
//! # Reading a bad file
//!
//! [`Checkpoint::load`] checks, in this order, and returns the first error found: the magic
//! number ([`DpdError::WrongMagic`]), the format version ([`DpdError::NewerVersion`], or
//! [`DpdError::Incompatible`] for version 1), the length ([`DpdError::Truncated`]; trailing
//! bytes are [`DpdError::MalformedSection`]), the checksum ([`DpdError::ChecksumMismatch`]),
//! then the structure. Reading a section that is not there is [`DpdError::MissingSection`];
//! a section whose bytes are not a valid value of the type asked for (too few, too many, or a
//! value no valid state has) is [`DpdError::MalformedSection`]. No input makes the reader
//! panic or allocate more than the file's size.
//!
//! # Writing atomically
//!
//! [`Checkpoint::save_atomic`] writes `PATH.tmp`, flushes it to the disk, renames it over
//! `PATH` (atomic on POSIX file systems) and flushes the directory. A run killed at any moment
//! leaves either the previous checkpoint or the new one at `PATH`, never a mixture; a stale
//! `PATH.tmp` from a killed write is overwritten by the next save and never read.

use super::{At, expect_magic, malformed, truncated};
use crate::error::{DpdError, Result};
use crate::geometry::Dim;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};

/// The first eight bytes of every checkpoint.
pub const CHECKPOINT_MAGIC: [u8; 8] = *b"DPDCKPT\0";

/// The format version this build writes, and the only one it reads.
pub const CHECKPOINT_VERSION: u32 = 2;

/// Bytes before the header: magic, version, flags, length.
const PREAMBLE: usize = 24;

/// `value` in the crate's binary encoding (postcard): what every checkpoint section holds.
pub fn encode<T: Serialize + ?Sized>(value: &T) -> Result<Vec<u8>> {
    postcard::to_stdvec(value).map_err(|e| crate::error::invalid("state", e, "cannot be encoded"))
}

/// A value read back from [`encode`]'s bytes; `what` names it in the error
/// ([`DpdError::MalformedSection`]) when the bytes are not a valid value (too few, too many,
/// or failing the type's own checks).
pub fn decode<T: DeserializeOwned>(bytes: &[u8], what: &str) -> Result<T> {
    let reason = match postcard::take_from_bytes::<T>(bytes) {
        Ok((value, [])) => return Ok(value),
        Ok((_, rest)) => format!("{} bytes left after its content", rest.len()),
        // postcard keeps no message of a type's own check
        Err(postcard::Error::SerdeDeCustom) => {
            "a value no valid state has (the type's own check refused it)".into()
        }
        Err(e) => e.to_string(),
    };
    Err(malformed("<state>", what, reason))
}

/// CRC-32 (IEEE 802.3; the checksum of zlib, gzip and PNG) of `data`.
pub fn crc32(data: &[u8]) -> u32 {
    crc32fast::hash(data)
}

/// One named section: its kind, the layout version of its bytes, and the bytes.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Section {
    name: String,
    kind: String,
    version: u32,
    data: Vec<u8>,
}

impl Section {
    /// Name of the section.
    pub fn name(&self) -> &str {
        &self.name
    }
    /// What the section holds (`"postcard"` for a [`Checkpoint::put`] value, a body type's
    /// name, ...).
    pub fn kind(&self) -> &str {
        &self.kind
    }
    /// Layout version of its bytes.
    pub fn version(&self) -> u32 {
        self.version
    }
    /// Its bytes.
    pub fn data(&self) -> &[u8] {
        &self.data
    }
}

/// What follows the preamble.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
struct Body {
    writer: String,
    dimension: u32,
    counts: Vec<(String, u64)>,
    sections: Vec<Section>,
}

/// A checkpoint in memory: a header (what wrote it, the dimension, counts) and named sections.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Checkpoint {
    source: String,
    body: Body,
}

impl Checkpoint {
    /// An empty checkpoint of a state of dimension `D`, written by this crate's version.
    pub fn new<D: Dim>() -> Self {
        Self {
            source: "<checkpoint in memory>".into(),
            body: Body {
                writer: concat!("dpd-core ", env!("CARGO_PKG_VERSION")).into(),
                dimension: D::D as u32,
                counts: Vec::new(),
                sections: Vec::new(),
            },
        }
    }

    /// The file this checkpoint was loaded from (a placeholder for one built in memory); every
    /// error names it.
    pub fn source(&self) -> &str {
        &self.source
    }

    /// What wrote the file (`"dpd-core 0.2.0"`).
    pub fn writer(&self) -> &str {
        &self.body.writer
    }

    /// The spatial dimension of the saved state.
    pub fn dimension(&self) -> u32 {
        self.body.dimension
    }

    /// [`DpdError::Incompatible`] unless the checkpoint is of dimension `D`.
    pub fn expect_dimension<D: Dim>(&self) -> Result<()> {
        self.expect_equal("dimension", D::D as u64, u64::from(self.body.dimension))
    }

    /// [`DpdError::Incompatible`] naming `what` unless `expected == found`.
    pub fn expect_equal(&self, what: &str, expected: u64, found: u64) -> Result<()> {
        if expected == found {
            return Ok(());
        }
        Err(self.incompatible(what, expected.to_string(), found.to_string()))
    }

    /// The error of a checkpoint that holds `found` for `what` where `expected` is needed.
    pub fn incompatible(&self, what: &str, expected: String, found: String) -> DpdError {
        DpdError::Incompatible {
            path: self.source.clone(),
            what: what.into(),
            expected,
            found,
        }
    }

    /// Record a count in the header (replacing one of the same name).
    pub fn set_count(&mut self, name: &str, value: u64) {
        match self.body.counts.iter_mut().find(|(n, _)| n == name) {
            Some(c) => c.1 = value,
            None => self.body.counts.push((name.into(), value)),
        }
    }

    /// A count of the header.
    pub fn count(&self, name: &str) -> Option<u64> {
        self.body
            .counts
            .iter()
            .find(|(n, _)| n == name)
            .map(|c| c.1)
    }

    /// Every count of the header, in the order they were set.
    pub fn counts(&self) -> &[(String, u64)] {
        &self.body.counts
    }

    /// Store `data` as section `name` of kind `kind` and layout version `version`, replacing a
    /// section of the same name. Rejects an empty name.
    pub fn put_section(
        &mut self,
        name: &str,
        kind: &str,
        version: u32,
        data: Vec<u8>,
    ) -> Result<()> {
        if name.is_empty() {
            return Err(crate::error::invalid(
                "section name",
                "\"\"",
                "must not be empty",
            ));
        }
        let (name, kind) = (name.to_string(), kind.to_string());
        let section = Section {
            name,
            kind,
            version,
            data,
        };
        match self
            .body
            .sections
            .iter_mut()
            .find(|s| s.name == section.name)
        {
            Some(s) => *s = section,
            None => self.body.sections.push(section),
        }
        Ok(())
    }

    /// Section `name`, or [`DpdError::MissingSection`].
    pub fn section(&self, name: &str) -> Result<&Section> {
        let found = self.body.sections.iter().find(|s| s.name == name);
        found.ok_or_else(|| DpdError::MissingSection {
            path: self.source.clone(),
            section: name.into(),
        })
    }

    /// Every section, in the order they were put.
    pub fn sections(&self) -> &[Section] {
        &self.body.sections
    }

    /// Store `value` as section `name` ([`encode`], kind `"postcard"`).
    pub fn put<T: Serialize + ?Sized>(&mut self, name: &str, value: &T) -> Result<()> {
        self.put_section(name, "postcard", 1, encode(value)?)
    }

    /// Read section `name` as a `T` ([`decode`]): [`DpdError::MissingSection`] if it is not
    /// there, [`DpdError::NewerVersion`] if its layout is newer than [`Self::put`]'s,
    /// [`DpdError::MalformedSection`] naming the file and the section if its bytes are not a
    /// valid `T`.
    pub fn get<T: DeserializeOwned>(&self, name: &str) -> Result<T> {
        let s = self.section(name)?;
        if s.version > 1 {
            return Err(DpdError::NewerVersion {
                path: self.source.clone(),
                what: format!("layout of section `{name}`"),
                found: s.version.to_string(),
                supported: "1".into(),
            });
        }
        decode(&s.data, name).map_err(|e| self.located(e))
    }

    /// `e` with this checkpoint's file named in it.
    pub fn located(&self, e: DpdError) -> DpdError {
        located(&self.source, e)
    }

    /// The file's bytes.
    pub fn to_bytes(&self) -> Result<Vec<u8>> {
        let mut out = Vec::with_capacity(PREAMBLE + 64);
        out.extend_from_slice(&CHECKPOINT_MAGIC);
        out.extend_from_slice(&CHECKPOINT_VERSION.to_le_bytes());
        // the flags, 0, and the length, filled in below
        out.extend_from_slice(&[0; 12]);
        out.extend_from_slice(&encode(&self.body)?);
        let total = out.len() as u64 + 4;
        out[16..24].copy_from_slice(&total.to_le_bytes());
        let crc = crc32(&out);
        out.extend_from_slice(&crc.to_le_bytes());
        Ok(out)
    }

    /// Parse a checkpoint from `bytes`; `source` names it in errors (see the module docs for
    /// the checks and their order).
    pub fn from_bytes(bytes: &[u8], source: &str) -> Result<Self> {
        let path = || source.to_string();
        expect_magic(source, "dpd-core checkpoint", bytes, &CHECKPOINT_MAGIC)?;
        let truncated = |what: &str, needed| truncated(source, what, needed, bytes.len() as u64);
        if bytes.len() < PREAMBLE {
            return Err(truncated("the checkpoint's preamble", PREAMBLE as u64));
        }
        let word = |at: usize| {
            u32::from_le_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]])
        };
        let version = word(8);
        if version > CHECKPOINT_VERSION {
            return Err(DpdError::NewerVersion {
                path: path(),
                what: "checkpoint format".into(),
                found: version.to_string(),
                supported: CHECKPOINT_VERSION.to_string(),
            });
        }
        if version < CHECKPOINT_VERSION {
            return Err(DpdError::Incompatible {
                path: path(),
                what: "checkpoint format version".into(),
                expected: CHECKPOINT_VERSION.to_string(),
                found: format!(
                    "{version} (written before the state went through serde; continue it with the dpd-core that wrote it)"
                ),
            });
        }
        let total = u64::from(word(16)) | u64::from(word(20)) << 32;
        let found = bytes.len() as u64;
        if found < total {
            return Err(truncated("the checkpoint", total));
        }
        let bad = |reason: String| malformed(source, "preamble", reason);
        if found > total {
            let more = found - total;
            return Err(bad(format!(
                "the file has {found} bytes, {more} more than its header announces"
            )));
        }
        if total < (PREAMBLE + 4) as u64 {
            return Err(bad(format!(
                "announced length {total} is shorter than a checkpoint"
            )));
        }
        let body = &bytes[..bytes.len() - 4];
        let (stored, computed) = (word(bytes.len() - 4), crc32(body));
        if stored != computed {
            return Err(DpdError::ChecksumMismatch {
                path: path(),
                stored,
                computed,
            });
        }
        if word(12) != 0 {
            return Err(bad(format!("unknown flags {:#x}", word(12))));
        }
        let body: Body = decode(&body[PREAMBLE..], "header").map_err(|e| located(source, e))?;
        for (k, s) in body.sections.iter().enumerate() {
            if body.sections[..k].iter().any(|t| t.name == s.name) {
                let reason = format!("two sections are named `{}`", s.name);
                return Err(malformed(source, "header", reason));
            }
        }
        Ok(Self {
            source: source.into(),
            body,
        })
    }

    /// Read the checkpoint at `path` (module docs: the checks and the errors).
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).at(path)?;
        Self::from_bytes(&bytes, &path.display().to_string())
    }

    /// Write the checkpoint to `path` atomically: `PATH.tmp` first, flushed to the disk, then
    /// renamed over `path`, then the directory flushed (where the platform allows it; a
    /// failure there is ignored, since the rename has happened). A failure before the rename
    /// leaves any previous file at `path` untouched and removes the temporary file.
    pub fn save_atomic(&self, path: impl AsRef<Path>) -> Result<()> {
        write_atomic(path.as_ref(), &self.to_bytes()?)
    }
}

/// `e` with the file `source` named in it.
fn located(source: &str, e: DpdError) -> DpdError {
    match e {
        DpdError::MalformedSection {
            section, reason, ..
        } => malformed(source, &section, reason),
        other => other,
    }
}

/// [`Checkpoint::save_atomic`] of `bytes`.
fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    let written =
        File::create(&tmp).and_then(|mut f| f.write_all(bytes).and_then(|_| f.sync_all()));
    // nothing half-written is left behind; the previous file was never touched
    let done = written
        .at(&tmp)
        .and_then(|_| std::fs::rename(&tmp, path).at(path));
    if done.is_err() {
        let _ = std::fs::remove_file(&tmp);
        return done;
    }
    // flush the directory, so that the rename survives a power cut (POSIX only)
    #[cfg(unix)]
    {
        let dir = path.parent().filter(|d| !d.as_os_str().is_empty());
        if let Ok(d) = File::open(dir.unwrap_or(Path::new("."))) {
            let _ = d.sync_all();
        }
    }
    Ok(())
}
