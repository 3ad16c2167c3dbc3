//! Grasp data: candidate grasps sampled on an object, labelled by shaking them in MuJoCo, the
//! contact-normal filter, and grasp tables on disk.
//!
//! The stages: [`candidates`] (antipodal, perturbed and random poses, open-hand collisions
//! rejected with [`hand`]) or [`import`] (published grasp sets) -> [`relabel`] (the
//! [`shake`] trial on every core, resumable) -> [`table::GraspTable`] (Parquet + manifest),
//! each grasp carrying its [`contact`] cosine for the filter.
//!
//! Grasps are hand poses (the Panda `hand` frame: +z approach, fingers along y) in the object
//! frame.

pub mod candidates;
pub mod contact;
pub mod detect;
pub mod hand;
pub mod import;
pub mod relabel;
pub mod shake;
pub mod table;

pub use candidates::{Candidate, CandidateOptions, GraspSource, sample_candidates};
pub use contact::{FILTER_MAX_COSINE, finger_contacts, passes_filter};
pub use hand::HandCollider;
pub use relabel::{RelabelOutcome, RunOptions, relabel};
pub use shake::{ShakeOptions, ShakeScene, Stage, TrialOutcome};
pub use table::{GraspOrigin, GraspRecord, GraspTable, Positives};
