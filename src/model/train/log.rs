//! The training log, `train_log.parquet`: a row every ~2000 samples and one at each epoch's end
//! (`step`, `epoch`, `loss`, `val_loss` (null between epochs' ends), `lr`, `samples_per_s`).

use std::path::Path;

use polars::prelude::{Column, DataFrame, NamedFrom, Series};

use crate::Result;

/// One row of the training log.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LogRow {
    /// Optimiser step.
    pub step: u64,
    /// Epoch (1-based).
    pub epoch: usize,
    /// Mean training L1 loss since the last row (m).
    pub loss: f64,
    /// Validation L1 (m), at the end of each epoch.
    pub val_loss: Option<f64>,
    /// Learning rate.
    pub lr: f64,
    /// Training samples per second since the last row.
    pub samples_per_s: f64,
}

pub(crate) fn log_frame(rows: &[LogRow]) -> Result<DataFrame> {
    let n = rows.len();
    let cols = vec![
        Column::new("step".into(), rows.iter().map(|r| r.step).collect::<Vec<u64>>()),
        Column::new("epoch".into(), rows.iter().map(|r| r.epoch as u64).collect::<Vec<u64>>()),
        Column::new("loss".into(), rows.iter().map(|r| r.loss).collect::<Vec<f64>>()),
        Series::new("val_loss".into(), rows.iter().map(|r| r.val_loss).collect::<Vec<Option<f64>>>()).into(),
        Column::new("lr".into(), rows.iter().map(|r| r.lr).collect::<Vec<f64>>()),
        Column::new("samples_per_s".into(), rows.iter().map(|r| r.samples_per_s).collect::<Vec<f64>>()),
    ];
    crate::io::table::frame(n, cols, "training log")
}

/// Reads a log written by [`crate::model::train::trainer::Trainer::train`] (`val_loss` is null between epochs' ends; every
/// other column is required).
pub fn read_log(path: &Path) -> Result<Vec<LogRow>> {
    use crate::io::table;
    let df = crate::io::read_parquet(path)?;
    let what = format!("training log {}", path.display());
    let (step, epoch) = (table::u64s(&df, "step", &what)?, table::u64s(&df, "epoch", &what)?);
    let (loss, lr, sps) = (
        table::f64s(&df, "loss", &what)?,
        table::f64s(&df, "lr", &what)?,
        table::f64s(&df, "samples_per_s", &what)?,
    );
    let val = table::optional_f64s(&df, "val_loss", &what)?;
    Ok((0..df.height())
        .map(|i| LogRow {
            step: step[i],
            epoch: epoch[i] as usize,
            loss: loss[i],
            val_loss: val[i],
            lr: lr[i],
            samples_per_s: sps[i],
        })
        .collect())
}

/// The samples since the last log row: their summed loss, count and start time.
pub(crate) struct LogWindow {
    loss: f64,
    n: usize,
    start: std::time::Instant,
}

impl LogWindow {
    pub(crate) fn new() -> Self {
        LogWindow { loss: 0.0, n: 0, start: std::time::Instant::now() }
    }

    /// Adds a batch of `rows` samples of mean loss `loss`.
    pub(crate) fn add(&mut self, loss: f64, rows: usize) {
        self.loss += loss * rows as f64;
        self.n += rows;
    }

    /// The window's row, if it holds 2000 samples or more (the window starts again).
    pub(crate) fn take_full(&mut self, step: u64, epoch: usize, lr: f64) -> Option<LogRow> {
        (self.n >= 2000).then(|| {
            let row = LogRow {
                step,
                epoch,
                loss: self.loss / self.n as f64,
                val_loss: None,
                lr,
                samples_per_s: self.n as f64 / self.start.elapsed().as_secs_f64(),
            };
            *self = LogWindow::new();
            row
        })
    }

    /// The epoch's last row: the window's mean loss (the epoch's if the window is empty) and
    /// the validation loss.
    pub(crate) fn epoch_row(&self, step: u64, epoch: usize, lr: f64, epoch_loss: f64, val: f64) -> LogRow {
        LogRow {
            step,
            epoch,
            loss: if self.n > 0 { self.loss / self.n as f64 } else { epoch_loss },
            val_loss: Some(val),
            lr,
            samples_per_s: self.n.max(1) as f64 / self.start.elapsed().as_secs_f64(),
        }
    }
}
