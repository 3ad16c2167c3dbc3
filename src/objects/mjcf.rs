//! An object as MJCF: its convex parts as inline mesh assets (no files needed) and a free body
//! of one mass, for the grasp and planning scenes.

use std::fmt::Write;

use super::mesh::TriMesh;
use crate::geometry::{Pose, pose::to_pos_quat_wxyz};
use crate::{Error, Result};

/// Physical properties of a simulated object.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ObjectPhysics {
    /// Total mass (kg).
    pub mass_kg: f64,
    /// Sliding friction coefficient.
    pub friction: f64,
}

impl Default for ObjectPhysics {
    /// 0.5 kg and friction 0.9, as the original shaking trials (PROTOCOL.md).
    fn default() -> Self {
        ObjectPhysics { mass_kg: 0.5, friction: 0.9 }
    }
}

/// MJCF for an object made of convex `parts` (object frame), named `name`, placed at `pose`:
/// returns (the `<asset>` element, the `<body>` element). The body has a free joint
/// `{name}_free`; its geoms collide with the robot (contype 2, conaffinity 1). The density is
/// set so the parts weigh `physics.mass_kg` in total.
pub fn object_mjcf(
    name: &str,
    parts: &[TriMesh],
    physics: &ObjectPhysics,
    pose: &Pose,
) -> Result<(String, String)> {
    if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-') {
        return Err(Error::invalid(
            format!("object name {name:?}"),
            "must be non-empty ASCII letters, digits, _ or -",
        ));
    }
    if !(physics.mass_kg > 0.0 && physics.mass_kg.is_finite()) {
        return Err(Error::invalid("object mass", format!("{} kg is not positive", physics.mass_kg)));
    }
    if !(physics.friction >= 0.0 && physics.friction.is_finite()) {
        return Err(Error::invalid(
            "object friction",
            format!("{} is not a friction coefficient", physics.friction),
        ));
    }
    let volume: f64 = parts.iter().map(TriMesh::signed_volume).sum();
    if parts.is_empty() || volume.is_nan() || volume <= 0.0 {
        return Err(Error::invalid(format!("parts of object {name}"), "enclose no volume"));
    }
    let density = physics.mass_kg / volume;
    let mut asset = String::from("<asset>\n");
    let mut body = String::new();
    let (p, q) = to_pos_quat_wxyz(pose);
    writeln!(
        body,
        "<body name=\"{name}\" pos=\"{} {} {}\" quat=\"{} {} {} {}\">",
        p[0], p[1], p[2], q[0], q[1], q[2], q[3]
    )
    .unwrap();
    writeln!(body, "  <freejoint name=\"{name}_free\"/>").unwrap();
    for (i, part) in parts.iter().enumerate() {
        let verts: Vec<String> =
            part.vertices.iter().map(|v| format!("{:.7} {:.7} {:.7}", v.x, v.y, v.z)).collect();
        let faces: Vec<String> =
            part.triangles.iter().map(|t| format!("{} {} {}", t[0], t[1], t[2])).collect();
        writeln!(
            asset,
            "  <mesh name=\"{name}_part{i}\" vertex=\"{}\" face=\"{}\"/>",
            verts.join(" "),
            faces.join(" ")
        )
        .unwrap();
        writeln!(
            body,
            "  <geom name=\"{name}_part{i}\" type=\"mesh\" mesh=\"{name}_part{i}\" density=\"{density}\" \
             contype=\"2\" conaffinity=\"1\" condim=\"4\" friction=\"{} 0.005 0.0001\"/>",
            physics.friction
        )
        .unwrap();
    }
    asset.push_str("</asset>");
    body.push_str("</body>");
    Ok((asset, body))
}
