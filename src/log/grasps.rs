//! Grasps drawn as gripper markers (palm, finger bases, fingers, as line strips in the hand
//! frame) coloured by outcome, and a text summary of the outcomes.

use nalgebra::Point3;

use super::log_err;
use crate::Result;
use crate::geometry::Pose;
use crate::grasps::table::{GraspRecord, GraspSummary};

/// The marker in the hand frame: a stem from the origin to the finger bases, the bar across,
/// both fingers up to their tips (fully open).
pub fn marker(pose: &Pose) -> Vec<[f32; 3]> {
    let (base, tip, half) = (0.0584, 0.1123, 0.04);
    [[0.0, half, tip], [0.0, half, base], [0.0, -half, base], [0.0, -half, tip]]
        .iter()
        .chain([[0.0, 0.0, base], [0.0, 0.0, 0.0]].iter())
        .map(|p| {
            let w = pose * Point3::new(p[0], p[1], p[2]);
            [w.x as f32, w.y as f32, w.z as f32]
        })
        .collect()
}

/// Colour of an outcome: green a positive after the filter, amber a positive the filter drops,
/// red a failure.
pub fn outcome_rgb(r: &GraspRecord) -> [u8; 3] {
    if r.positive_filtered() {
        [40, 200, 70]
    } else if r.success {
        [240, 170, 30]
    } else {
        [220, 50, 50]
    }
}

/// Logs `records` (object frame) under `{path}/positive_filtered`, `{path}/positive_unfiltered`
/// and `{path}/failed`, so each group can be shown alone, and `summary` as a text document.
pub fn log_grasps(
    rec: &rerun::RecordingStream,
    path: &str,
    records: &[GraspRecord],
    summary: &GraspSummary,
) -> Result<()> {
    for (name, group) in [("positive_filtered", 0), ("positive_unfiltered", 1), ("failed", 2)] {
        let group_of = |r: &GraspRecord| match (r.success, r.positive_filtered()) {
            (true, true) => 0,
            (true, false) => 1,
            (false, _) => 2,
        };
        let chosen: Vec<&GraspRecord> = records.iter().filter(|r| group_of(r) == group).collect();
        if chosen.is_empty() {
            continue;
        }
        let strips = rerun::LineStrips3D::new(chosen.iter().map(|r| marker(&r.pose)))
            .with_colors(chosen.iter().map(|r| {
                let c = outcome_rgb(r);
                rerun::Color::from_rgb(c[0], c[1], c[2])
            }))
            .with_radii([0.0008f32]);
        let p = format!("{path}/{name}");
        rec.log(p.as_str(), &strips).map_err(|e| log_err(&p, e))?;
    }
    let mut text = format!(
        "# Grasp outcomes\n\n| | count |\n|---|---|\n| candidates | {} |\n| positives | {} |\n| positives after the filter | {} |\n",
        summary.candidates, summary.positives, summary.positives_filtered
    );
    for (stage, n) in &summary.failures_by_stage {
        text.push_str(&format!(
            "| failed at {stage} | {n} {} |\n",
            "#".repeat((40 * n).div_ceil(summary.candidates.max(1)))
        ));
    }
    let p = format!("{path}/summary");
    rec.log(p.as_str(), &rerun::TextDocument::from_markdown(text)).map_err(|e| log_err(&p, e))
}
