//! Training curves: the training loss and the validation loss in one plot, named, with units,
//! on a `step` timeline.

use super::{log_err, palette, paths};
use crate::Result;
use crate::model::train::run::TrainObserver;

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

/// A training run's curves into a recording, as a [`TrainObserver`]: the training loss every
/// ten steps, the validation loss each epoch at the step it followed. A failed write is kept
/// (the first one) and surfaces from [`TrainingRecorder::finish`], after training.
pub struct TrainingRecorder<'a> {
    stream: &'a rerun::RecordingStream,
    last_step: u64,
    error: Option<crate::Error>,
}

impl<'a> TrainingRecorder<'a> {
    /// Curves into `stream` (its series styled first).
    pub fn new(stream: &'a rerun::RecordingStream) -> Result<Self> {
        log_series_styles(stream)?;
        Ok(TrainingRecorder { stream, last_step: 0, error: None })
    }

    /// The first failed write, if any.
    pub fn finish(self) -> Result<()> {
        self.error.map_or(Ok(()), Err)
    }
}

impl TrainObserver for TrainingRecorder<'_> {
    fn step(&mut self, step: u64, loss: f64) {
        self.last_step = step;
        if step.is_multiple_of(10)
            && let Err(e) = log_scalar(self.stream, &training_loss(), step, loss)
        {
            self.error.get_or_insert(e);
        }
    }

    fn epoch(&mut self, _epoch: usize, validation: f64) {
        if let Err(e) = log_scalar(self.stream, &validation_loss(), self.last_step, validation) {
            self.error.get_or_insert(e);
        }
    }
}
