//! Objects and what the cameras see: meshes, convex parts, cameras with their depth images,
//! point clouds. Everything here is scene: logged static.

use nalgebra::Point3;

use super::palette;
use super::{log_err, paths, transform};
use crate::Result;
use crate::geometry::Pose;
use crate::objects::TriMesh;
use crate::perception::{Camera, DepthImage};

fn mesh3d(mesh: &TriMesh, rgb: [u8; 3]) -> rerun::Mesh3D {
    let normals = vertex_normals(mesh);
    rerun::Mesh3D::new(mesh.vertices.iter().map(|p| [p.x as f32, p.y as f32, p.z as f32]))
        .with_triangle_indices(
            mesh.triangles.iter().map(|t| rerun::components::TriangleIndices(rerun::datatypes::UVec3D(*t))),
        )
        .with_vertex_normals(normals)
        .with_albedo_factor(rerun::datatypes::Rgba32::from_rgb(rgb[0], rgb[1], rgb[2]))
}

/// Area-weighted vertex normals, for shading.
fn vertex_normals(mesh: &TriMesh) -> Vec<[f32; 3]> {
    let mut n = vec![nalgebra::Vector3::zeros(); mesh.vertices.len()];
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|i| mesh.vertices[i as usize]);
        let face = (b - a).cross(&(c - a));
        for &i in t {
            n[i as usize] += face;
        }
    }
    n.iter()
        .map(|v| v.try_normalize(0.0).map_or([0.0, 0.0, 1.0], |u| [u.x as f32, u.y as f32, u.z as f32]))
        .collect()
}

/// Logs an object at `{root}/object` placed at `pose` (object frame to `root`'s): its mesh
/// under `mesh` and its convex parts, each its own colour, under `parts/NNN`.
pub fn log_object(
    rec: &rerun::RecordingStream,
    root: &str,
    pose: &Pose,
    mesh: &TriMesh,
    parts: &[TriMesh],
) -> Result<()> {
    let path = paths::under(root, paths::OBJECT);
    rec.log_static(path.as_str(), &transform(pose)).map_err(|e| log_err(&path, e))?;
    rec.log_static(format!("{path}/mesh"), &mesh3d(mesh, palette::OBJECT)).map_err(|e| log_err(&path, e))?;
    for (i, p) in parts.iter().enumerate() {
        // Golden-angle hues keep neighbouring parts apart.
        let h = (i as f64 * 137.508).rem_euclid(360.0) / 60.0;
        let x = (1.0 - (h % 2.0 - 1.0).abs()) * 200.0;
        let rgb = match h as u32 {
            0 => [200.0, x, 40.0],
            1 => [x, 200.0, 40.0],
            2 => [40.0, 200.0, x],
            3 => [40.0, x, 200.0],
            4 => [x, 40.0, 200.0],
            _ => [200.0, 40.0, x],
        }
        .map(|v: f64| v as u8);
        rec.log_static(format!("{path}/parts/{i:03}"), &mesh3d(p, rgb)).map_err(|e| log_err(&path, e))?;
    }
    Ok(())
}

/// Logs each camera under `{root}/cameras/k`: its pose, a pinhole (OpenCV's frame: x right, y
/// down, z forward) and, when given, its depth image in metres.
pub fn log_cameras(
    rec: &rerun::RecordingStream,
    root: &str,
    cameras: &[Camera],
    images: Option<&[DepthImage]>,
) -> Result<()> {
    for (i, c) in cameras.iter().enumerate() {
        let p = format!("{}/{i}", paths::under(root, paths::CAMERAS));
        rec.log_static(p.as_str(), &transform(&c.pose)).map_err(|e| log_err(&p, e))?;
        let k = c.intrinsics;
        let pinhole = rerun::Pinhole::from_focal_length_and_resolution(
            [k.fx as f32, k.fy as f32],
            [k.width as f32, k.height as f32],
        )
        .with_principal_point([k.cx as f32, k.cy as f32])
        .with_camera_xyz(rerun::components::ViewCoordinates::RDF)
        .with_image_plane_distance(0.1);
        rec.log_static(p.as_str(), &pinhole).map_err(|e| log_err(&p, e))?;
        if let Some(image) = images.and_then(|im| im.get(i)) {
            let bytes: Vec<u8> = image.depth.iter().flat_map(|d| d.to_le_bytes()).collect();
            let depth = rerun::DepthImage::from_data_type_and_bytes(
                bytes,
                [image.width, image.height],
                rerun::datatypes::ChannelDatatype::F32,
            )
            .with_meter(1.0);
            let q = format!("{p}/depth");
            rec.log_static(q.as_str(), &depth).map_err(|e| log_err(&q, e))?;
        }
    }
    Ok(())
}

/// Logs a point cloud at `{root}/cloud` (points in `root`'s frame), grey, 2 UI points wide.
pub fn log_cloud(rec: &rerun::RecordingStream, root: &str, points: &[Point3<f64>]) -> Result<()> {
    let path = paths::under(root, paths::CLOUD);
    let pts = rerun::Points3D::new(points.iter().map(|p| [p.x as f32, p.y as f32, p.z as f32]))
        .with_radii([rerun::Radius::new_ui_points(1.5)])
        .with_colors([palette::color(palette::CLOUD)]);
    rec.log_static(path.as_str(), &pts).map_err(|e| log_err(&path, e))
}

/// The object command's layout: mesh and cloud beside the convex parts, the cameras' depth
/// images below.
pub fn blueprint(cameras: usize) -> rerun::blueprint::Blueprint {
    use rerun::blueprint::{Horizontal, Spatial2DView, Vertical};
    let object = paths::under(&format!("/{}", paths::WORLD), paths::OBJECT);
    let cloud = paths::under(&format!("/{}", paths::WORLD), paths::CLOUD);
    let top = Horizontal::new([
        super::world_view("mesh and cloud", paths::WORLD, &[format!("{object}/mesh"), cloud]).into(),
        super::world_view(
            "convex parts (what MuJoCo simulates)",
            paths::WORLD,
            &[format!("{object}/parts/**")],
        )
        .into(),
    ]);
    let depth: Vec<rerun::blueprint::ContainerLike> = (0..cameras)
        .map(|k| {
            let cam = format!("{}/{k}", paths::under(&format!("/{}", paths::WORLD), paths::CAMERAS));
            Spatial2DView::new(format!("camera {k} depth (m)")).with_origin(cam).into()
        })
        .collect();
    let root: rerun::blueprint::ContainerLike = if depth.is_empty() {
        top.into()
    } else {
        Vertical::new([top.into(), Horizontal::new(depth).into()]).with_row_shares([2.0, 1.0]).into()
    };
    super::blueprint(root, None)
}
