//! Training curves as Rerun scalars on a `step` timeline.

use super::log_err;
use crate::Result;

/// Logs `value` at `path` for optimiser step `step`.
pub fn log_scalar(rec: &rerun::RecordingStream, path: &str, step: u64, value: f64) -> Result<()> {
    rec.set_time_sequence("step", step as i64);
    rec.log(path, &rerun::Scalars::new([value])).map_err(|e| log_err(path, e))
}
