//! Grasps drawn as gripper markers (palm, finger bases, fingers, as line strips in the hand
//! frame), grouped and coloured by outcome ([`Outcome`]), each labelled with its id, source and
//! what happened; the outcome counts and the legend as text.

use nalgebra::Point3;

use super::palette::{self, Outcome};
use super::{log_err, log_text, paths};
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

/// The outcome of a relabelled candidate: held (and passing the filter), held but filtered out,
/// or dropped. Candidates are sampled clear of the object, so none starts in collision.
pub fn outcome(r: &GraspRecord) -> Outcome {
    match (r.success, r.positive_filtered()) {
        (true, true) => Outcome::Held,
        (true, false) => Outcome::FilteredOut,
        (false, _) => Outcome::Dropped,
    }
}

/// Logs markers at `poses` (in `path`'s parent frame) at `path`, coloured `color`, labelled
/// `labels` (shown on hover), static.
pub fn log_markers(
    rec: &rerun::RecordingStream,
    path: &str,
    poses: &[Pose],
    color: rerun::Color,
    labels: Vec<String>,
) -> Result<()> {
    let strips = rerun::LineStrips3D::new(poses.iter().map(marker))
        .with_colors([color])
        .with_radii([rerun::Radius::new_ui_points(1.5)])
        .with_labels(labels)
        .with_show_labels(false);
    rec.log_static(path, &strips).map_err(|e| log_err(path, e))
}

/// Logs `records` (object frame, the object at the identity) under `{root}/grasps/<outcome>`,
/// so each group can be shown alone, and `summary` with the legend under `text/`.
pub fn log_grasps(
    rec: &rerun::RecordingStream,
    root: &str,
    records: &[GraspRecord],
    summary: &GraspSummary,
) -> Result<()> {
    let mut counts = Vec::new();
    for o in [Outcome::Held, Outcome::FilteredOut, Outcome::Dropped] {
        let chosen: Vec<&GraspRecord> = records.iter().filter(|r| outcome(r) == o).collect();
        counts.push((o, chosen.len()));
        if chosen.is_empty() {
            continue;
        }
        let labels = chosen
            .iter()
            .map(|r| {
                let what = match r.failed_stage {
                    Some(stage) => format!("dropped at {}", stage.name()),
                    None => o.name().replace('_', " "),
                };
                let cosine = r.contact_cosine.map_or(String::new(), |c| format!(", contact cosine {c:.3}"));
                format!("grasp {} ({}): {what}{cosine}", r.id, r.source.name())
            })
            .collect();
        let poses: Vec<Pose> = chosen.iter().map(|r| r.pose).collect();
        let path = format!("{}/{}", paths::under(root, paths::GRASPS), o.name());
        log_markers(rec, &path, &poses, o.color(), labels)?;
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
    text.push_str("\n## Colours\n\n");
    text.push_str(&palette::legend(&counts));
    log_text(rec, &format!("{}/summary", paths::TEXT), text)
}

/// The grasp recording's layout: the object with its grasps beside the summary and legend.
pub fn blueprint() -> rerun::blueprint::Blueprint {
    let root = rerun::blueprint::Horizontal::new([
        super::world_view("grasps by outcome", paths::WORLD, &[]).into(),
        super::text_view("outcomes", &format!("/{}/summary", paths::TEXT)).into(),
    ])
    .with_column_shares([3.0, 1.0]);
    super::blueprint(root, None)
}
