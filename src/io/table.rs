//! The one Parquet codec of the toolkit's tables (grasp tables, training sets, the training log,
//! level-set results): pose columns `px py pz qw qx qy qz` (position in m, w-first unit
//! quaternion) and typed column getters. One null policy: a null where a value is required is an
//! error naming the table, the row and the column; a column that may hold nulls is read as
//! `Option`s by the getters named `optional_*`. One quaternion tolerance: the pose module's
//! ([`crate::geometry::pose::UNIT_QUATERNION_TOLERANCE`]), loose enough for single precision.

use polars::prelude::{Column, DataFrame, DataType};

use crate::geometry::Pose;
use crate::geometry::pose::{from_pos_quat_wxyz, to_pos_quat_wxyz};
use crate::{Error, Result};

/// The names of a pose's seven columns.
pub const POSE_COLUMNS: [&str; 7] = ["px", "py", "pz", "qw", "qx", "qy", "qz"];

/// How pose columns are stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Precision {
    /// Single precision (training sets: a million rows and more).
    F32,
    /// Double precision (grasp tables, results).
    F64,
}

/// The seven pose columns of `poses`.
pub fn pose_columns(poses: &[Pose], precision: Precision) -> Vec<Column> {
    let pq: Vec<([f64; 3], [f64; 4])> = poses.iter().map(to_pos_quat_wxyz).collect();
    let value = |i: usize, k: usize| if k < 3 { pq[i].0[k] } else { pq[i].1[k - 3] };
    POSE_COLUMNS
        .iter()
        .enumerate()
        .map(|(k, name)| match precision {
            Precision::F32 => {
                Column::new((*name).into(), (0..pq.len()).map(|i| value(i, k) as f32).collect::<Vec<f32>>())
            }
            Precision::F64 => {
                Column::new((*name).into(), (0..pq.len()).map(|i| value(i, k)).collect::<Vec<f64>>())
            }
        })
        .collect()
}

/// The poses of a table's pose columns (either precision). A quaternion further from unit norm
/// than the tolerance is an error naming the row; one within it is normalised.
pub fn read_poses(df: &DataFrame, what: &str) -> Result<Vec<Pose>> {
    let cols: Vec<Vec<f64>> = POSE_COLUMNS.iter().map(|c| f64s(df, c, what)).collect::<Result<_>>()?;
    let single = df.column("qw").map(|c| c.dtype() == &DataType::Float32).unwrap_or(false);
    (0..df.height())
        .map(|i| {
            let pos = [cols[0][i], cols[1][i], cols[2][i]];
            let q = [cols[3][i], cols[4][i], cols[5][i], cols[6][i]];
            let pose = from_pos_quat_wxyz(&format!("{what} row {i}"), pos, q)?;
            if single {
                // Stored in single precision: always renormalised in double.
                let quat = nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]);
                return Ok(Pose::from_parts(pose.translation, nalgebra::UnitQuaternion::new_normalize(quat)));
            }
            Ok(pose)
        })
        .collect()
}

fn column<'a>(df: &'a DataFrame, name: &str, what: &str) -> Result<&'a Column> {
    df.column(name).map_err(Error::table(format!("{what}: column {name}")))
}

fn required<T>(values: impl Iterator<Item = Option<T>>, name: &str, what: &str) -> Result<Vec<T>> {
    values
        .enumerate()
        .map(|(i, v)| v.ok_or_else(|| Error::invalid(what.to_string(), format!("row {i}: {name} is null"))))
        .collect()
}

/// A floating-point column (f32 or f64) as f64s; a null is an error.
pub fn f64s(df: &DataFrame, name: &str, what: &str) -> Result<Vec<f64>> {
    required(optional_f64s(df, name, what)?.into_iter(), name, what)
}

/// A floating-point column (f32 or f64) that may hold nulls.
pub fn optional_f64s(df: &DataFrame, name: &str, what: &str) -> Result<Vec<Option<f64>>> {
    let c = column(df, name, what)?;
    let bad = Error::table(format!("{what}: column {name}"));
    match c.dtype() {
        DataType::Float32 => Ok(c.f32().map_err(bad)?.iter().map(|v| v.map(f64::from)).collect()),
        _ => Ok(c.f64().map_err(bad)?.iter().collect()),
    }
}

/// A single-precision column; a null is an error.
pub fn f32s(df: &DataFrame, name: &str, what: &str) -> Result<Vec<f32>> {
    let c = column(df, name, what)?.f32().map_err(Error::table(format!("{what}: column {name}")))?;
    required(c.iter(), name, what)
}

/// A u32 column; a null is an error.
pub fn u32s(df: &DataFrame, name: &str, what: &str) -> Result<Vec<u32>> {
    let c = column(df, name, what)?.u32().map_err(Error::table(format!("{what}: column {name}")))?;
    required(c.iter(), name, what)
}

/// A u64 column; a null is an error.
pub fn u64s(df: &DataFrame, name: &str, what: &str) -> Result<Vec<u64>> {
    let c = column(df, name, what)?.u64().map_err(Error::table(format!("{what}: column {name}")))?;
    required(c.iter(), name, what)
}

/// A boolean column; a null is an error.
pub fn bools(df: &DataFrame, name: &str, what: &str) -> Result<Vec<bool>> {
    let c = column(df, name, what)?.bool().map_err(Error::table(format!("{what}: column {name}")))?;
    required(c.iter(), name, what)
}

/// A string column that may hold nulls.
pub fn optional_strs(df: &DataFrame, name: &str, what: &str) -> Result<Vec<Option<String>>> {
    let c = column(df, name, what)?.str().map_err(Error::table(format!("{what}: column {name}")))?;
    Ok(c.iter().map(|v| v.map(str::to_string)).collect())
}

/// A string column; a null is an error.
pub fn strs(df: &DataFrame, name: &str, what: &str) -> Result<Vec<String>> {
    required(optional_strs(df, name, what)?.into_iter(), name, what)
}

/// A table of `n` rows from `columns`; `what` names it in errors.
pub fn frame(n: usize, columns: Vec<Column>, what: &str) -> Result<DataFrame> {
    DataFrame::new(n, columns).map_err(Error::table(what.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use polars::prelude::NamedFrom;

    #[test]
    fn poses_round_trip_in_both_precisions_and_nulls_are_named() {
        let poses = vec![
            crate::geometry::pose::from_xyz_rpy([0.1, -0.2, 0.3], [0.4, 0.5, -0.6]),
            crate::geometry::pose::from_xyz_rpy([0.0, 0.0, 0.0], [3.0, 0.0, 1.0]),
        ];
        for (precision, tol) in [(Precision::F64, 1e-15), (Precision::F32, 1e-6)] {
            let df = frame(2, pose_columns(&poses, precision), "poses").unwrap();
            let back = read_poses(&df, "poses").unwrap();
            for (a, b) in poses.iter().zip(&back) {
                assert!((a.translation.vector - b.translation.vector).norm() < tol);
                assert!(a.rotation.angle_to(&b.rotation) < 10.0 * tol);
            }
        }
        let mut cols = pose_columns(&poses, Precision::F64);
        cols[1] = polars::prelude::Series::new("py".into(), vec![Some(0.0), None::<f64>]).into();
        let df = frame(2, cols, "grasp table g").unwrap();
        let e = read_poses(&df, "grasp table g").unwrap_err().to_string();
        assert!(e.contains("grasp table g") && e.contains("row 1") && e.contains("py is null"), "{e}");
        let mut cols = pose_columns(&poses, Precision::F64);
        cols[3] = Column::new("qw".into(), vec![2.0f64, 1.0]);
        let e = read_poses(&frame(2, cols, "t").unwrap(), "t").unwrap_err().to_string();
        assert!(e.contains("t row 0") && e.contains("norm"), "{e}");
    }
}
