//! The crate's error type.
//!
//! Every fallible public function returns [`Result<T>`]. Errors that come from user input name the
//! parameter and the value that was rejected, so that a message is enough to fix the call.

use thiserror::Error;

/// Everything that can go wrong in `dpd-core`.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum DpdError {
    /// A parameter is outside its allowed range (non-positive, non-finite, out of bounds).
    #[error("invalid parameter `{name}` = {value}: {reason}")]
    InvalidParameter {
        /// Name of the parameter as the user sees it (builder method, field, flag).
        name: &'static str,
        /// The rejected value, formatted.
        value: String,
        /// What the value should have been.
        reason: &'static str,
    },
    /// The box is too small for the interaction range plus the neighbour skin.
    #[error(
        "box length along axis {axis} is {length}, smaller than the {required} the interaction range needs (2 (r_c + skin))"
    )]
    BoxTooSmall {
        /// Axis index (0 = x, 1 = y, 2 = z).
        axis: usize,
        /// Box length along that axis.
        length: f64,
        /// Smallest admissible length.
        required: f64,
    },
    /// A particle lies outside the primary box or has a non-finite coordinate.
    #[error("particle {index} has position {position}, outside the box [0, L) or not finite")]
    ParticleOutsideBox {
        /// Index of the particle in the order it was given.
        index: usize,
        /// Its position, formatted.
        position: String,
    },
    /// `kBT`, `sigma` and `gamma` do not satisfy the fluctuation-dissipation relation
    /// `kBT = sigma^2 / (2 gamma)` (paper eq. 10).
    #[error(
        "kBT = {kbt}, sigma = {sigma} and gamma = {gamma} contradict kBT = sigma^2 / (2 gamma) (eq. 10)"
    )]
    InconsistentThermostat {
        /// Requested temperature.
        kbt: f64,
        /// Random-force amplitude.
        sigma: f64,
        /// Dissipative-force amplitude.
        gamma: f64,
    },
    /// Two collections that must have the same length do not.
    #[error("`{name}` has length {found}, expected {expected}")]
    LengthMismatch {
        /// Name of the collection.
        name: &'static str,
        /// Length that was given.
        found: usize,
        /// Length that was required.
        expected: usize,
    },
    /// A species index refers to no row of the parameter table.
    #[error("particle {index} has species {species}, but the table has {n_species} species")]
    UnknownSpecies {
        /// Index of the particle.
        index: usize,
        /// Its species.
        species: usize,
        /// Number of species in the table.
        n_species: usize,
    },
    /// The run went numerically unstable and was stopped before writing garbage.
    #[error("unstable at step {step}, particle id {particle}: {what}")]
    Unstable {
        /// Step at which the problem was seen.
        step: u64,
        /// Id (not storage index) of the particle concerned.
        particle: u32,
        /// What was seen.
        what: String,
    },
    /// Two sites of a rigid-body layout are closer than the layout's minimum separation.
    #[error(
        "sites {first} and {second} of the layout are {distance} apart, closer than the minimum {minimum}"
    )]
    OverlappingSites {
        /// Index of the first site, in the order the offsets were given.
        first: usize,
        /// Index of the second site.
        second: usize,
        /// Their distance.
        distance: f64,
        /// The smallest distance allowed.
        minimum: f64,
    },
    /// An I/O operation failed.
    #[error("i/o error on {path}: {message}")]
    Io {
        /// File concerned.
        path: String,
        /// The operating system's message.
        message: String,
    },
    /// A file ends before the data it announces (a write that was cut short, a partial copy).
    #[error("{path}: truncated: {what} needs {needed} bytes, the file has {found}")]
    Truncated {
        /// File concerned.
        path: String,
        /// What was being read.
        what: String,
        /// Bytes needed to read it.
        needed: u64,
        /// Bytes there are.
        found: u64,
    },
    /// A file does not start with the magic number of the format it is read as.
    #[error("{path}: not a {format} file (it starts with {found})")]
    WrongMagic {
        /// File concerned.
        path: String,
        /// The format expected (`"dpd-core checkpoint"`, `"GSD"`).
        format: &'static str,
        /// The first bytes found, in hexadecimal.
        found: String,
    },
    /// A file, or a section of it, was written by a newer version of its format than this
    /// build reads.
    #[error("{path}: {what} has version {found}, newer than the {supported} this build reads")]
    NewerVersion {
        /// File concerned.
        path: String,
        /// The format or section.
        what: String,
        /// The version in the file.
        found: String,
        /// The newest version this build reads.
        supported: String,
    },
    /// A file's checksum does not match its content (the file is corrupt).
    #[error(
        "{path}: checksum mismatch: stored {stored:#010x}, computed {computed:#010x} (the file is corrupt)"
    )]
    ChecksumMismatch {
        /// File concerned.
        path: String,
        /// The CRC-32 stored in the file.
        stored: u32,
        /// The CRC-32 of the content.
        computed: u32,
    },
    /// A section a reader needs is not in the file.
    #[error("{path}: no section `{section}`")]
    MissingSection {
        /// File concerned.
        path: String,
        /// Name of the section.
        section: String,
    },
    /// A section of a file is malformed: shorter or longer than its content, an array of the
    /// wrong length, a value that no valid state has.
    #[error("{path}: section `{section}`: {reason}")]
    MalformedSection {
        /// File concerned.
        path: String,
        /// Name of the section (or the part of the file).
        section: String,
        /// What is wrong.
        reason: String,
    },
    /// A file describes another kind of simulation than the one it is loaded into (another
    /// dimension, boundary, body type, integrator or species count).
    #[error("{path}: {what} is {found} in the file but {expected} here")]
    Incompatible {
        /// File concerned.
        path: String,
        /// What differs.
        what: String,
        /// What the simulation has.
        expected: String,
        /// What the file holds.
        found: String,
    },
    /// A run of a study on another MPI rank failed ([`crate::study::farm`]).
    #[error("rank {rank}: {message}")]
    Remote {
        /// The rank that ran it.
        rank: usize,
        /// Its error.
        message: String,
    },
    /// The run was interrupted ([`crate::simulation::Simulation::set_interrupt`]) and stopped
    /// at a step boundary; the simulation is usable and can be checkpointed.
    #[error("interrupted at step {step}")]
    Interrupted {
        /// The step reached.
        step: u64,
    },
    /// A scene file ([`crate::scene`]) does not describe a valid scene: a syntax error, an
    /// unknown key, a value of the wrong type or out of range.
    #[error("{path}:{line}: `{key}`: {message}")]
    SceneFile {
        /// File concerned.
        path: String,
        /// Line of the offending key or value (1-based; 0 when it cannot be told).
        line: usize,
        /// The key, dotted with its table (`bodies.stiffness`).
        key: String,
        /// What is wrong.
        message: String,
    },
}

/// Shorthand for `Result<T, DpdError>`.
pub type Result<T> = std::result::Result<T, DpdError>;

/// [`DpdError::InvalidParameter`]: `name` and its `value` are refused because of `reason`
/// (also for types written in other crates, whose errors then read like the library's).
pub fn invalid(
    name: &'static str,
    value: impl std::fmt::Display,
    reason: &'static str,
) -> DpdError {
    DpdError::InvalidParameter {
        name,
        value: value.to_string(),
        reason,
    }
}

/// Reject a value that is not finite and strictly positive.
pub(crate) fn positive(name: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(DpdError::InvalidParameter {
            name,
            value: format!("{value}"),
            reason: "must be finite and > 0",
        })
    }
}

/// Reject a value that is not finite or negative.
pub(crate) fn non_negative(name: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(DpdError::InvalidParameter {
            name,
            value: format!("{value}"),
            reason: "must be finite and >= 0",
        })
    }
}

/// Reject a value that is not finite.
pub(crate) fn finite(name: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(DpdError::InvalidParameter {
            name,
            value: format!("{value}"),
            reason: "must be finite",
        })
    }
}
