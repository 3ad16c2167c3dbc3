//! Point clouds: farthest-point sampling.

use nalgebra::Point3;

use crate::{Error, Result};

/// Farthest-point sampling: `n` distinct points of `points`, each the farthest from those
/// already taken, starting from index `start`. Deterministic; O(len * n).
pub fn farthest_point_sample(points: &[Point3<f64>], n: usize, start: usize) -> Result<Vec<Point3<f64>>> {
    if n > points.len() {
        return Err(Error::invalid(
            "farthest-point sampling",
            format!("asked for {n} of {} points", points.len()),
        ));
    }
    if n == 0 {
        return Ok(Vec::new());
    }
    if start >= points.len() {
        return Err(Error::invalid(
            "farthest-point sampling",
            format!("start {start} of {} points", points.len()),
        ));
    }
    let mut nearest = vec![f64::INFINITY; points.len()];
    let mut out = Vec::with_capacity(n);
    let mut current = start;
    for _ in 0..n {
        out.push(points[current]);
        let c = points[current];
        let mut best = (0usize, -1.0f64);
        for (i, p) in points.iter().enumerate() {
            let d = (p - c).norm_squared();
            if d < nearest[i] {
                nearest[i] = d;
            }
            if nearest[i] > best.1 {
                best = (i, nearest[i]);
            }
        }
        current = best.0;
    }
    Ok(out)
}
