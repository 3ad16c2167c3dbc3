//! Objects and what the cameras see: meshes, convex parts, camera frustums, point clouds.

use nalgebra::Point3;

use super::{log_err, transform};
use crate::Result;
use crate::objects::TriMesh;
use crate::perception::Camera;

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

/// Logs an object's mesh under `{path}/mesh` and its convex parts, each its own colour,
/// under `{path}/parts/NNN`.
pub fn log_object(rec: &rerun::RecordingStream, path: &str, mesh: &TriMesh, parts: &[TriMesh]) -> Result<()> {
    rec.log(format!("{path}/mesh"), &mesh3d(mesh, [200, 170, 120])).map_err(|e| log_err(path, e))?;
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
        rec.log(format!("{path}/parts/{i:03}"), &mesh3d(p, rgb)).map_err(|e| log_err(path, e))?;
    }
    Ok(())
}

/// Logs each camera as a frustum under `{path}/{i}`.
pub fn log_cameras(rec: &rerun::RecordingStream, path: &str, cameras: &[Camera]) -> Result<()> {
    for (i, c) in cameras.iter().enumerate() {
        let p = format!("{path}/{i}");
        rec.log(p.as_str(), &transform(&c.pose)).map_err(|e| log_err(&p, e))?;
        let k = c.intrinsics;
        let pinhole = rerun::Pinhole::from_focal_length_and_resolution(
            [k.fx as f32, k.fy as f32],
            [k.width as f32, k.height as f32],
        )
        .with_image_plane_distance(0.1);
        rec.log(p.as_str(), &pinhole).map_err(|e| log_err(&p, e))?;
    }
    Ok(())
}

/// Logs a point cloud at `path`.
pub fn log_cloud(rec: &rerun::RecordingStream, path: &str, points: &[Point3<f64>]) -> Result<()> {
    let pts = rerun::Points3D::new(points.iter().map(|p| [p.x as f32, p.y as f32, p.z as f32]))
        .with_radii([0.002f32])
        .with_colors([rerun::Color::from_rgb(60, 160, 255)]);
    rec.log(path, &pts).map_err(|e| log_err(path, e))
}
