//! The crate's tests, in one binary: cargo builds and links one executable instead of one per
//! file, which was most of the time `cargo test` spent before running anything. Each module
//! is one subject (its own doc comment says which); `tests/mpi.rs` stays apart, since it runs
//! under `mpirun`.
//!
//! The global allocator counts each thread's heap ([`counting`]) for the tests that bound
//! memory, and refuses any single request above 1 GiB so that a runaway allocation fails at
//! once instead of swapping the machine.

mod anchors;
mod bodies_math;
mod body_contact;
mod body_stress;
mod calibration;
mod cli;
mod common;
mod composition;
mod conservation;
mod counting;
mod dense_start;
mod determinism;
mod errors;
mod examples_bin;
mod extension;
mod group_temperature;
mod hard_spheres;
mod hardening;
mod integrators;
mod io_checkpoint;
mod io_gsd;
mod io_observers;
mod io_state;
mod io_thermo;
mod io_xyz;
mod lees_edwards;
mod neighbours;
mod noise;
mod observe_estimators;
mod observe_rdf;
mod observe_springs;
mod pair_coefficients;
mod pair_forces;
mod paper_output;
mod periodic;
mod properties;
mod rank_grid;
mod restart;
mod rheology;
mod scenes;
mod simd_paths;
mod site_layouts;
mod spheres;
mod spring_colloid;
mod study;
mod study_colloid;
mod study_farm;
mod temperature;
mod threads;
mod viscosity_two_ways;
mod weights;

#[global_allocator]
static ALLOCATOR: counting::Counting = counting::Counting;
