//! Training curves: the training loss and the validation loss in one plot, named, with units,
//! on a `step` timeline.

use super::{log_err, palette, paths};
use crate::Result;

/// Where the loss series go.
pub fn loss_root() -> String {
    format!("{}/loss", paths::PLOTS)
}

/// The training loss's entity (one value every few optimiser steps).
pub fn training_loss() -> String {
    format!("{}/training", loss_root())
}

/// The validation loss's entity (one value per epoch).
pub fn validation_loss() -> String {
    format!("{}/validation", loss_root())
}

/// Names and colours the two series (static): call once before [`log_scalar`].
pub fn log_series_styles(rec: &rerun::RecordingStream) -> Result<()> {
    for (path, name, rgb, width) in [
        (training_loss(), "training loss (L1 of control-point distances, m)", palette::BLUE, 1.0),
        (validation_loss(), "validation loss (L1 of control-point distances, m)", palette::ORANGE, 2.5),
    ] {
        let style = rerun::SeriesLines::new()
            .with_names([name])
            .with_colors([palette::color(rgb)])
            .with_widths([width]);
        rec.log_static(path.as_str(), &style).map_err(|e| log_err(&path, e))?;
    }
    Ok(())
}

/// Logs `value` at `path` for optimiser step `step`.
pub fn log_scalar(rec: &rerun::RecordingStream, path: &str, step: u64, value: f64) -> Result<()> {
    rec.set_time_sequence("step", step as i64);
    rec.log(path, &rerun::Scalars::new([value])).map_err(|e| log_err(path, e))
}

/// The training layout: one plot of both losses, on `step`.
pub fn blueprint() -> rerun::blueprint::Blueprint {
    let view = rerun::blueprint::TimeSeriesView::new("loss (m) per optimiser step")
        .with_origin(format!("/{}", loss_root()));
    super::blueprint(view, Some("step"))
}
