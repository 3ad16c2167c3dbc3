//! Pretraining the shape encoder on occupancy ([`run`]): the clouds and queries it learns from
//! ([`data`]), what it reconstructs and its IoU ([`eval`]), and the pretrained encoder as an
//! artifact ([`artifact`]).

pub mod artifact;
pub mod data;
pub mod eval;
pub mod run;
