//! The integration suite: one test binary (each binary links the whole stack, so one is cheaper
//! to build than many), one module per pipeline stage.

ngdf::use_mimalloc!();

mod cli;
mod dataset;
mod docs;
mod eval;
mod experiments;
mod grasps;
mod jobs;
mod layers;
mod model;
mod notebooks;
mod objects;
mod objects_io;
mod perception;
mod plan;
mod probe;
mod realworld;
mod recordings;
mod robot;
mod sim;
