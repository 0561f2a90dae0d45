//! The crate's tests, in one binary: cargo builds and links one executable instead of one per
//! file, which was most of the time `cargo test` spent before running anything. Each module
//! is one subject (its own doc comment says which); `tests/mpi.rs` stays apart, since it runs
//! under `mpirun`.
//!
//! The global allocator counts each thread's heap ([`counting`]) for the tests that bound
//! memory, and refuses any single request above 1 GiB so that a runaway allocation fails at
//! once instead of swapping the machine.

mod bodies_math;
mod body_stress;
mod common;
mod composition;
mod conservation;
mod counting;
mod determinism;
mod examples_bin;
mod group_temperature;
mod hardening;
mod integrators;
mod lees_edwards;
mod noise;
mod pair_forces;
mod properties;
mod spring_colloid;
mod temperature;
mod threads;

#[global_allocator]
static ALLOCATOR: counting::Counting = counting::Counting;
