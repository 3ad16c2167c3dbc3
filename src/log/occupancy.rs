//! A pretrained encoder's reconstruction beside the truth: the object's mesh where it stands,
//! the cloud the encoder saw, and the surface its occupancy decoder reads from the latent (the
//! grid nodes above p = 0.5 with a neighbour below it, coloured by probability), one run per
//! shape under `world/<run>` with its summary (the IoU against the true shape) under `text/<run>`.

use nalgebra::Point3;

use super::{log_err, palette, paths};
use crate::Result;
use crate::geometry::Pose;
use crate::objects::TriMesh;

/// Where the decoded surface goes under a run's root.
pub const RECONSTRUCTION: &str = "reconstruction";

/// One shape's reconstruction.
pub struct ReconstructionScene<'a> {
    /// The true mesh (object frame).
    pub mesh: &'a TriMesh,
    /// Its pose in the world.
    pub object_pose: Pose,
    /// The cloud the encoder saw (world frame).
    pub cloud: &'a [Point3<f64>],
    /// The decoded surface nodes and their probabilities (world frame).
    pub surface: &'a [(Point3<f64>, f32)],
    /// Markdown for the summary panel.
    pub summary: String,
}

/// Logs `scene` under `root` (`world` or `world/<run>`), all static.
pub fn log_reconstruction(
    rec: &rerun::RecordingStream,
    root: &str,
    scene: &ReconstructionScene,
) -> Result<()> {
    super::object::log_object(rec, root, &scene.object_pose, scene.mesh, &[])?;
    super::object::log_cloud(rec, root, scene.cloud)?;
    let path = paths::under(root, RECONSTRUCTION);
    // Sky blue at p = 0.5 to vermilion at p = 1: how sure the decoder is of each surface node.
    let (a, b) = (palette::SKY_BLUE, palette::VERMILION);
    let colors = scene.surface.iter().map(|(_, p)| {
        let t = ((p - 0.5) * 2.0).clamp(0.0, 1.0);
        let mix = |i: usize| (a[i] as f32 + (b[i] as f32 - a[i] as f32) * t) as u8;
        rerun::Color::from_rgb(mix(0), mix(1), mix(2))
    });
    let pts = rerun::Points3D::new(scene.surface.iter().map(|(p, _)| [p.x as f32, p.y as f32, p.z as f32]))
        .with_radii([rerun::Radius::new_ui_points(2.0)])
        .with_colors(colors);
    rec.log_static(path.as_str(), &pts).map_err(|e| log_err(&path, e))?;
    super::log_text(rec, &paths::text_of(root), scene.summary.clone())
}

/// The layout: per run, the decoded surface with the cloud | the true mesh with the cloud, over
/// the summary.
pub fn blueprint(roots: &[String]) -> rerun::blueprint::Blueprint {
    use rerun::blueprint::{Horizontal, Vertical};
    let layout = |root: &str, name: String| -> rerun::blueprint::ContainerLike {
        let under = |what: &str| paths::under(&format!("/{root}"), what);
        Vertical::new([
            Horizontal::new([
                super::world_view(
                    "decoded surface (p > 0.5) and the cloud",
                    root,
                    &[under(RECONSTRUCTION), under(paths::CLOUD)],
                )
                .into(),
                super::world_view(
                    "true mesh and the cloud",
                    root,
                    &[format!("{}/**", under(paths::OBJECT)), under(paths::CLOUD)],
                )
                .into(),
            ])
            .into(),
            super::text_view(&format!("{name}: summary"), &paths::text_of(root)).into(),
        ])
        .with_row_shares([3.0, 1.0])
        .with_name(name)
        .into()
    };
    super::blueprint(super::per_run(roots, "reconstruction", layout), None)
}
