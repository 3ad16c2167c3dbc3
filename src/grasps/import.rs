//! Published grasp sets: 4x4 hand transforms (object frame) read from CSV or Parquet, so that
//! they can be relabelled by the same shaking trial.
//!
//! A file holds one grasp per row in 16 numeric columns, the matrix row by row (a CSV's first
//! line is a header when any of its fields is not a number; the names do not matter, their
//! order does). Any other columns are refused, so
//! that a shifted column cannot pass unnoticed.
//!
//! A published set gives its grasps in its mesh file's frame, and the import of that mesh
//! re-centres (and may scale) it: [`read_grasp_file`] moves grasps given in the mesh's frame by
//! the same transform ([`SourceFrame`], recorded in the object's manifest). [`grasp_fit`] then
//! tells whether the set fits its object at all: a set whose pads mostly close on nothing
//! belongs to another object or another frame, and relabelling it would only yield failures.

use std::path::Path;

use nalgebra::Matrix4;
use polars::prelude::{CsvReadOptions, DataType, SerReader};

use super::candidates::{Candidate, GraspSource};
use super::contact::finger_contacts;
use super::hand::HandCollider;
use super::table::GraspOrigin;
use crate::geometry::grasp::from_fingers_along_x;
use crate::geometry::pose::from_matrix;
use crate::io::{file_sha256, read_parquet};
use crate::objects::asset::ObjectAsset;
use crate::objects::import::SourceFrame;
use crate::{Error, Result};

/// The frame a grasp file's poses are given in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GraspsGivenIn {
    /// The source mesh file's frame, as published sets give them: moved by the object's
    /// [`SourceFrame`] (scale and re-centring of its import).
    SourceMesh,
    /// The object frame of the asset (already moved): taken as they are.
    Object,
}

/// How well a grasp set fits its object, before any simulation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct GraspFit {
    /// Grasps looked at.
    pub grasps: usize,
    /// Grasps with a pad that would close on nothing (its sweep from fully open misses the
    /// mesh).
    pub closing_on_nothing: usize,
}

impl GraspFit {
    /// Whether most grasps have the object between their pads.
    pub fn fits(&self) -> bool {
        2 * self.closing_on_nothing <= self.grasps
    }

    /// An error naming the file and the count when the set does not fit its object.
    pub fn check(&self, what: &str, object: &str) -> Result<()> {
        if self.fits() {
            return Ok(());
        }
        Err(Error::invalid(
            what,
            format!(
                "does not fit object {object}: {} of {} grasps would close a pad on nothing \
                 (another object, another frame, or grasps given in the object frame; see --grasp-frame, \
                 or force it)",
                self.closing_on_nothing, self.grasps
            ),
        ))
    }
}

/// Counts the grasps (hand poses, object frame) whose pads would close on nothing.
pub fn grasp_fit(asset: &ObjectAsset, candidates: &[Candidate]) -> Result<GraspFit> {
    let collider = HandCollider::new(asset)?;
    let closing_on_nothing =
        candidates.iter().filter(|c| finger_contacts(&collider, &c.pose).is_none()).count();
    Ok(GraspFit { grasps: candidates.len(), closing_on_nothing })
}

/// The frame convention of a grasp file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GraspFrame {
    /// This toolkit's: the Panda `hand` frame, fingers along y.
    Ngdf,
    /// ACRONYM's and the original NGDF's: fingers closing along x (`T_hand = T * Rz(-pi/2)`).
    Acronym,
}

impl GraspFrame {
    fn name(self) -> &'static str {
        match self {
            GraspFrame::Ngdf => "ngdf",
            GraspFrame::Acronym => "acronym",
        }
    }
}

/// Whether a CSV file's first line is a header: any field that is not a number makes it one.
/// A file of bare numbers has none, and its first line is its first grasp.
fn csv_has_header(path: &Path) -> Result<bool> {
    use std::io::BufRead;
    let file = crate::io::input::open_input(path, crate::io::input::InputKind::Grasps)?;
    let mut first = String::new();
    std::io::BufReader::new(file).read_line(&mut first).map_err(|e| Error::io(path, e))?;
    Ok(first.trim().split(',').any(|f| f.trim().parse::<f64>().is_err()))
}

/// Reads the grasps of `path` (`.csv` or `.parquet`), converted to the hand frame and, when
/// `given_in` is the source mesh's frame, moved into the object frame by `source`.
pub fn read_grasp_file(
    path: impl AsRef<Path>,
    frame: GraspFrame,
    given_in: GraspsGivenIn,
    source: &SourceFrame,
) -> Result<(Vec<Candidate>, GraspOrigin)> {
    let path = path.as_ref();
    crate::io::input::check_input(path, crate::io::input::InputKind::Grasps)?;
    let what = format!("grasp file {}", path.display());
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    let df = match ext.as_str() {
        "parquet" => read_parquet(path)?,
        "csv" => CsvReadOptions::default()
            .with_has_header(csv_has_header(path)?)
            .try_into_reader_with_file_path(Some(path.to_path_buf()))
            .and_then(|r| r.finish())
            .map_err(Error::table(what.clone()))?,
        _ => return Err(Error::invalid(what, "must end in .csv or .parquet")),
    };
    if df.width() != 16 {
        return Err(Error::invalid(
            what,
            format!("has {} columns; a 4x4 transform per row needs exactly 16, row by row", df.width()),
        ));
    }
    if df.height() == 0 {
        return Err(Error::invalid(what, "holds no grasps"));
    }
    // Every grasp becomes a shaking trial: the same cap as sampled candidates, with the cost.
    let max = super::candidates::MAX_CANDIDATES;
    if df.height() > max {
        return Err(Error::invalid(
            what,
            format!(
                "holds {} grasps, more than {max}: each is a shaking trial in MuJoCo, about {:.0} core-hours at {} trials/s a core; split the file",
                df.height(),
                df.height() as f64 / super::relabel::TRIALS_PER_CORE_S / 3600.0,
                super::relabel::TRIALS_PER_CORE_S
            ),
        ));
    }
    // Any numeric column type, as f64 (a text cell is a null after the cast: refused below).
    if let Some(c) = df.columns().iter().find(|c| !(c.dtype().is_primitive_numeric() || c.dtype().is_null()))
    {
        let table = df.columns().iter().any(|c| c.name().as_str() == "positive_filtered");
        return Err(Error::invalid(
            what,
            format!(
                "column {:?} holds {}, not numbers: a grasp file is 16 numbers per row, a 4x4 transform row by row{}",
                c.name().as_str(),
                c.dtype(),
                if table {
                    " (this is a grasp table, a folder's grasps.parquet: load it as a table, or export its poses)"
                } else {
                    ""
                }
            ),
        ));
    }
    let mut cols = Vec::with_capacity(16);
    for c in df.columns() {
        let cast = c
            .cast(&DataType::Float64)
            .map_err(|e| Error::invalid(what.clone(), format!("column {:?}: {e}", c.name())))?;
        let v: Vec<Option<f64>> = cast.f64().map_err(Error::table(what.clone()))?.iter().collect();
        cols.push(v);
    }
    let mut out = Vec::with_capacity(df.height());
    for row in 0..df.height() {
        let mut m = Matrix4::zeros();
        for (k, col) in cols.iter().enumerate() {
            m[(k / 4, k % 4)] = col[row].filter(|v| v.is_finite()).ok_or_else(|| {
                Error::invalid(what.clone(), format!("row {} column {}: not a finite number", row + 1, k + 1))
            })?;
        }
        let pose = from_matrix(&format!("{what} row {}", row + 1), &m)?;
        let pose = match frame {
            GraspFrame::Ngdf => pose,
            GraspFrame::Acronym => from_fingers_along_x(&pose),
        };
        let pose = match given_in {
            GraspsGivenIn::SourceMesh => source.pose(&pose),
            GraspsGivenIn::Object => pose,
        };
        out.push(Candidate { pose, source: GraspSource::Imported });
    }
    let origin = GraspOrigin::Imported {
        path: path.display().to_string(),
        sha256: file_sha256(path)?,
        frame: frame.name().to_string(),
        moved_by: match given_in {
            GraspsGivenIn::SourceMesh => Some(*source),
            GraspsGivenIn::Object => None,
        },
    };
    Ok((out, origin))
}
