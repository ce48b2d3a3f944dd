//! The core's integration tests, built as one test binary: each binary of its own would link the
//! core and instantiate its lane-generic engine again (Cargo's release builds share no generic
//! code between crates), several minutes of a fresh clone's build on two cores.

mod actuator;
mod common;
mod limits;
mod paper;
mod physics;
mod restraint;
mod robust_readers;
mod views;
mod wen_map;
